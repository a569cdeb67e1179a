//! Annotated side-by-side pictures of the pipeline's output (`locate --overlay`, `demo`), and
//! the left frame of a stream with its tracks (`run --overlay-dir`).
//!
//! For each located entity the picture shows, on the left image, the recognised sample (and, for
//! the first entity only, so that the picture stays readable, the dv x dh grid it was taken from); on the right image, the epipolar band that
//! was scanned and the matched window, joined to the sample by a line. A short label gives the
//! entity, its possibility and the disparity. Text uses a built-in 3 x 5 bitmap font, so no font
//! file is needed.

use cogstereo::pipeline::Located;
use cogstereo::{ColorImage, Rect};
use cogstereo_stream::TrackedDetection;
use image::{Rgb, RgbImage};

/// Dark gap between the two images (px).
const GAP: u32 = 6;
const GAP_COLOUR: Rgb<u8> = Rgb([20, 20, 20]);
/// Per-entity colours, in order of the detections.
const PALETTE: [Rgb<u8>; 4] = [
    Rgb([255, 220, 0]),
    Rgb([0, 230, 255]),
    Rgb([255, 60, 220]),
    Rgb([255, 140, 0]),
];
const ACCEPTED: Rgb<u8> = Rgb([40, 255, 80]);
const REJECTED: Rgb<u8> = Rgb([255, 40, 40]);
const GRID_ALPHA: f32 = 0.45;
const BAND_ALPHA: f32 = 0.25;
const BAND_COLOUR: Rgb<u8> = Rgb([60, 140, 255]);
/// Width of the sample and match outlines (px).
const THICK: u32 = 2;
/// Font: glyphs of 3 x 5 dots, drawn at this many pixels per dot, one dot apart.
const GLYPH_W: u32 = 3;
const GLYPH_H: u32 = 5;
const TEXT_SCALE: u32 = 2;
const TEXT_PAD: u32 = 2;
const TEXT_BACKGROUND: Rgb<u8> = Rgb([0, 0, 0]);

/// Draws `items` over `left | right`, side by side. `max_disparity` is the range the matcher
/// scanned: the band drawn in the right image covers every candidate window, columns
/// `x - max_disparity .. x + w` of the sample's rows.
pub fn draw_overlay(left: &ColorImage, right: &ColorImage, items: &[Located], max_disparity: usize) -> RgbImage {
    let (l, r) = (left.to_rgb8(), right.to_rgb8());
    let offset = l.width() + GAP;
    let mut out = RgbImage::from_pixel(offset + r.width(), l.height().max(r.height()), GAP_COLOUR);
    image::imageops::replace(&mut out, &l, 0, 0);
    image::imageops::replace(&mut out, &r, i64::from(offset), 0);
    let canvas = Canvas { offset };
    for (i, item) in items.iter().enumerate() {
        // The grid of the first detection, when it is a top-down sample.
        if let Some(sample) = item.detection.sample.filter(|_| i == 0) {
            let whole = Rect::new(0, 0, l.width() as usize, l.height() as usize);
            for (_, cell) in sample.grid.cells(whole) {
                outline(&mut out, cell, 0, PALETTE[0], 1, GRID_ALPHA);
            }
        }
        canvas.item(&mut out, item, PALETTE[i % PALETTE.len()], max_disparity);
    }
    out
}

/// Draws a stream frame's tracked detections over its left image: each box in its track's
/// colour (accepted match: the track's colour; rejected or none: red text), with `T<id> label`
/// above it and `Z=<depth>` when it has a point.
pub fn draw_tracks(left: &ColorImage, items: &[TrackedDetection]) -> RgbImage {
    let mut out = left.to_rgb8();
    for d in items {
        let colour = PALETTE[(d.track.0 as usize).saturating_sub(1) % PALETTE.len()];
        outline(&mut out, d.rect, 0, colour, THICK, 1.0);
        let depth = d.point.map(|p| format!(" Z={:.2}", p.z)).unwrap_or_default();
        let verdict = if d.accepted { colour } else { REJECTED };
        text_near(
            &mut out,
            &format!("T{} {}{depth}", d.track.0, d.label),
            d.rect,
            0,
            verdict,
        );
    }
    out
}

/// Where the right image starts in the side-by-side picture.
struct Canvas {
    offset: u32,
}

impl Canvas {
    fn item(&self, out: &mut RgbImage, item: &Located, colour: Rgb<u8>, max_disparity: usize) {
        let rect = item.detection.rect;
        let m = &item.matched;
        let band_x = rect.x.saturating_sub(max_disparity);
        let band = Rect::new(band_x, rect.y, rect.right() - band_x, rect.h);
        fill(out, band, self.offset, BAND_COLOUR, BAND_ALPHA);
        outline(out, rect, 0, colour, THICK, 1.0);
        let verdict = if m.accepted { ACCEPTED } else { REJECTED };
        outline(out, m.match_rect, self.offset, verdict, THICK, 1.0);
        let (lx, ly) = rect.centre();
        let (rx, ry) = m.match_rect.centre();
        line(out, (lx, ly), (rx + f64::from(self.offset), ry), colour);
        let label = format!("{} P={:.2}", item.detection.label, item.detection.possibility.value());
        text_near(out, &label, rect, 0, colour);
        let matched = format!("D={:.1} P={:.2}", m.disparity, m.possibility.value());
        text_near(out, &matched, m.match_rect, self.offset, verdict);
    }
}

/// Blends `colour` into pixel (x, y) with opacity `alpha`; outside the picture it does nothing.
fn blend(out: &mut RgbImage, x: i64, y: i64, colour: Rgb<u8>, alpha: f32) {
    if x < 0 || y < 0 || x >= i64::from(out.width()) || y >= i64::from(out.height()) {
        return;
    }
    let px = out.get_pixel_mut(x as u32, y as u32);
    for (p, c) in px.0.iter_mut().zip(colour.0) {
        *p = (f32::from(*p) * (1.0 - alpha) + f32::from(c) * alpha).round() as u8;
    }
}

fn fill(out: &mut RgbImage, rect: Rect, dx: u32, colour: Rgb<u8>, alpha: f32) {
    for y in rect.y..rect.bottom() {
        for x in rect.x..rect.right() {
            blend(out, (x + dx as usize) as i64, y as i64, colour, alpha);
        }
    }
}

/// The border of `rect` (moved `dx` right), `thick` pixels wide, inside the rectangle.
fn outline(out: &mut RgbImage, rect: Rect, dx: u32, colour: Rgb<u8>, thick: u32, alpha: f32) {
    let t = (thick as usize).min(rect.w).min(rect.h);
    let x0 = rect.x + dx as usize;
    let strips = [
        Rect::new(x0, rect.y, rect.w, t),
        Rect::new(x0, rect.bottom() - t, rect.w, t),
        Rect::new(x0, rect.y + t, t, rect.h.saturating_sub(2 * t)),
        Rect::new(x0 + rect.w - t, rect.y + t, t, rect.h.saturating_sub(2 * t)),
    ];
    for s in strips {
        fill(out, s, 0, colour, alpha);
    }
}

/// A one-pixel line (DDA).
fn line(out: &mut RgbImage, (x0, y0): (f64, f64), (x1, y1): (f64, f64), colour: Rgb<u8>) {
    let steps = (x1 - x0).abs().max((y1 - y0).abs()).ceil().max(1.0) as usize;
    for i in 0..=steps {
        let t = i as f64 / steps as f64;
        blend(
            out,
            (x0 + t * (x1 - x0)).round() as i64,
            (y0 + t * (y1 - y0)).round() as i64,
            colour,
            1.0,
        );
    }
}

/// Writes `text` on a dark box just above `rect` (below it when there is no room above).
fn text_near(out: &mut RgbImage, text: &str, rect: Rect, dx: u32, colour: Rgb<u8>) {
    let advance = (GLYPH_W + 1) * TEXT_SCALE;
    let box_h = GLYPH_H * TEXT_SCALE + 2 * TEXT_PAD;
    let box_w = text.chars().count() as u32 * advance + 2 * TEXT_PAD;
    let x = (rect.x as u32 + dx).min(out.width().saturating_sub(box_w));
    let y = if rect.y as u32 > box_h {
        rect.y as u32 - box_h - 1
    } else {
        (rect.bottom() as u32 + 1).min(out.height().saturating_sub(box_h))
    };
    fill(
        out,
        Rect::new(x as usize, y as usize, box_w as usize, box_h as usize),
        0,
        TEXT_BACKGROUND,
        0.7,
    );
    for (i, ch) in text.chars().enumerate() {
        let Some(rows) = glyph(ch) else { continue };
        let gx = x + TEXT_PAD + i as u32 * advance;
        for (row, bits) in rows.iter().enumerate() {
            for col in 0..GLYPH_W {
                if bits & (1 << (GLYPH_W - 1 - col)) != 0 {
                    let dot = Rect::new(
                        (gx + col * TEXT_SCALE) as usize,
                        (y + TEXT_PAD + row as u32 * TEXT_SCALE) as usize,
                        TEXT_SCALE as usize,
                        TEXT_SCALE as usize,
                    );
                    fill(out, dot, 0, colour, 1.0);
                }
            }
        }
    }
}

/// The 3 x 5 dots of a character, one row per entry, most significant bit on the left. Letters
/// are drawn in capitals; a character without a glyph leaves a space.
fn glyph(c: char) -> Option<[u8; GLYPH_H as usize]> {
    Some(match c.to_ascii_uppercase() {
        '0' => [0b111, 0b101, 0b101, 0b101, 0b111],
        '1' => [0b010, 0b110, 0b010, 0b010, 0b111],
        '2' => [0b111, 0b001, 0b111, 0b100, 0b111],
        '3' => [0b111, 0b001, 0b111, 0b001, 0b111],
        '4' => [0b101, 0b101, 0b111, 0b001, 0b001],
        '5' => [0b111, 0b100, 0b111, 0b001, 0b111],
        '6' => [0b111, 0b100, 0b111, 0b101, 0b111],
        '7' => [0b111, 0b001, 0b001, 0b001, 0b001],
        '8' => [0b111, 0b101, 0b111, 0b101, 0b111],
        '9' => [0b111, 0b101, 0b111, 0b001, 0b111],
        'A' => [0b010, 0b101, 0b111, 0b101, 0b101],
        'B' => [0b110, 0b101, 0b110, 0b101, 0b110],
        'C' => [0b011, 0b100, 0b100, 0b100, 0b011],
        'D' => [0b110, 0b101, 0b101, 0b101, 0b110],
        'E' => [0b111, 0b100, 0b110, 0b100, 0b111],
        'F' => [0b111, 0b100, 0b110, 0b100, 0b100],
        'G' => [0b011, 0b100, 0b101, 0b101, 0b011],
        'H' => [0b101, 0b101, 0b111, 0b101, 0b101],
        'I' => [0b111, 0b010, 0b010, 0b010, 0b111],
        'J' => [0b001, 0b001, 0b001, 0b101, 0b010],
        'K' => [0b101, 0b101, 0b110, 0b101, 0b101],
        'L' => [0b100, 0b100, 0b100, 0b100, 0b111],
        'M' => [0b101, 0b111, 0b111, 0b101, 0b101],
        'N' => [0b110, 0b101, 0b101, 0b101, 0b101],
        'O' => [0b010, 0b101, 0b101, 0b101, 0b010],
        'P' => [0b110, 0b101, 0b110, 0b100, 0b100],
        'Q' => [0b010, 0b101, 0b101, 0b110, 0b011],
        'R' => [0b110, 0b101, 0b110, 0b101, 0b101],
        'S' => [0b011, 0b100, 0b010, 0b001, 0b110],
        'T' => [0b111, 0b010, 0b010, 0b010, 0b010],
        'U' => [0b101, 0b101, 0b101, 0b101, 0b111],
        'V' => [0b101, 0b101, 0b101, 0b101, 0b010],
        'W' => [0b101, 0b101, 0b111, 0b111, 0b101],
        'X' => [0b101, 0b101, 0b010, 0b101, 0b101],
        'Y' => [0b101, 0b101, 0b010, 0b010, 0b010],
        'Z' => [0b111, 0b001, 0b010, 0b100, 0b111],
        '-' => [0b000, 0b000, 0b111, 0b000, 0b000],
        '.' => [0b000, 0b000, 0b000, 0b000, 0b010],
        ',' => [0b000, 0b000, 0b000, 0b010, 0b100],
        '=' => [0b000, 0b111, 0b000, 0b111, 0b000],
        ':' => [0b000, 0b010, 0b000, 0b010, 0b000],
        '/' => [0b001, 0b001, 0b010, 0b100, 0b100],
        '+' => [0b000, 0b010, 0b111, 0b010, 0b000],
        '(' => [0b001, 0b010, 0b010, 0b010, 0b001],
        ')' => [0b100, 0b010, 0b010, 0b010, 0b100],
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use cogstereo::matching::{Match, MatchMethod};
    use cogstereo::recognition::{Detection, Possibility};
    use cogstereo::sampling::{Cell, Grid, Sample};

    fn located(rect: Rect, d: usize, accepted: bool) -> Located {
        Located {
            detection: Detection {
                label: "red-buoy".into(),
                possibility: Possibility(0.9),
                rect,
                sample: Some(Sample {
                    k: 4,
                    grid: Grid { dv: 2, dh: 2 },
                    cell: Cell { row: 1, col: 1 },
                    rect,
                }),
                turn: Default::default(),
            },
            matched: Match {
                rect,
                match_rect: Rect { x: rect.x - d, ..rect },
                disparity: d as f64,
                possibility: Possibility(0.8),
                accepted,
                method: MatchMethod::Forward,
                winner: None,
                agree: None,
                at_range_edge: false,
                margin: None,
                contrast: None,
            },
            point: None,
        }
    }

    #[test]
    fn draws_the_sample_band_and_match_side_by_side() {
        let (w, h) = (160, 120);
        let img = ColorImage::filled(w, h, [100.0; 3]);
        let rect = Rect::new(80, 60, 48, 40);
        let out = draw_overlay(&img, &img, &[located(rect, 10, true)], 20);
        assert_eq!(out.dimensions(), (2 * w as u32 + GAP, h as u32));
        // The sample's outline, in the first colour, on the left image.
        assert_eq!(*out.get_pixel(90, 99), PALETTE[0]);
        // The match outline (accepted: green) on the right image, at x - d.
        let right_x = w as u32 + GAP;
        assert_eq!(*out.get_pixel(right_x + 75, 99), ACCEPTED);
        // The band tints the sample's rows inside the scanned range, and only those rows.
        let band = out.get_pixel(right_x + 62, 70);
        assert!(band.0[2] > band.0[0], "{band:?}");
        assert_eq!(*out.get_pixel(right_x + 62, 20), Rgb([100, 100, 100]));
        // The gap.
        assert_eq!(*out.get_pixel(w as u32 + 1, 5), GAP_COLOUR);
    }

    #[test]
    fn tracks_are_drawn_in_their_colour_with_their_id() {
        use cogstereo::tracking::TrackId;
        let img = ColorImage::from_grey(120, 80, vec![100.0; 120 * 80]).unwrap();
        let d = TrackedDetection {
            track: TrackId(2),
            label: "buoy".into(),
            rect: Rect::new(40, 30, 20, 20),
            possibility: Possibility(0.9),
            disparity: Some(10.0),
            match_possibility: Some(Possibility(0.8)),
            match_rect: Some(Rect::new(30, 30, 20, 20)),
            accepted: true,
            point: Some(cogstereo::Point3 { x: 0.0, y: 0.0, z: 2.5 }),
            turn: cogstereo::image::QuarterTurn::None,
            followed: false,
        };
        // At the border too: nothing panics.
        let edge = TrackedDetection {
            rect: Rect::new(110, 75, 10, 5),
            accepted: false,
            point: None,
            ..d.clone()
        };
        let out = draw_tracks(&img, &[d, edge]);
        assert_eq!(out.dimensions(), (120, 80));
        assert_eq!(*out.get_pixel(40, 40), PALETTE[1], "the box's left edge");
        assert_eq!(*out.get_pixel(50, 40), Rgb([100, 100, 100]), "inside the box");
    }

    #[test]
    fn rejected_matches_and_edge_rects_do_not_panic() {
        let img = ColorImage::filled(20, 10, [0.0; 3]);
        let rect = Rect::new(0, 0, 20, 10);
        let out = draw_overlay(&img, &img, &[located(rect, 0, false)], 64);
        assert_eq!(out.dimensions(), (40 + GAP, 10));
        assert!(glyph('a').is_some() && glyph('~').is_none());
    }
}
