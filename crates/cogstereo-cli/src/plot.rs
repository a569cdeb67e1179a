//! Figures drawn by plotters into memory and written as PNG by `image`, so plotters needs no
//! image encoder of its own (it would pull in a second version of the `image` crate).

use std::path::Path;

use anyhow::Context;
use plotters::coord::Shift;
use plotters::prelude::{BitMapBackend, DrawingArea, IntoDrawingArea};

/// Draws a `size` (width, height) figure with `draw` and writes it to `path` as PNG.
pub fn write_png(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let (w, h) = size;
    let mut buffer = vec![0u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, size).into_drawing_area();
        draw(&root)?;
        root.present().context("cannot draw the figure")?;
    }
    let image = image::RgbImage::from_raw(w, h, buffer).context("figure buffer has the wrong size")?;
    image
        .save(path)
        .with_context(|| format!("cannot write {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use plotters::prelude::*;

    #[test]
    fn a_figure_is_written_as_a_png_of_its_size() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.png");
        write_png(&path, (120, 80), |root| {
            root.fill(&WHITE)?;
            root.draw(&Rectangle::new([(10, 10), (50, 40)], RED.filled()))?;
            Ok(())
        })
        .unwrap();
        let back = image::open(&path).unwrap().to_rgb8();
        assert_eq!(back.dimensions(), (120, 80));
        assert_eq!(back.get_pixel(30, 20).0, [255, 0, 0]);
        assert_eq!(back.get_pixel(100, 70).0, [255, 255, 255]);
    }

    #[test]
    fn an_unwritable_path_is_an_error_naming_it() {
        let err = write_png(Path::new("/nonexistent-dir/f.png"), (10, 10), |root| {
            root.fill(&WHITE)?;
            Ok(())
        })
        .unwrap_err();
        assert!(format!("{err:#}").contains("/nonexistent-dir/f.png"), "{err:#}");
    }
}
