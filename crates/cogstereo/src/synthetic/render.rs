//! Ray casting of the synthetic maritime world.
//!
//! The world is made of fronto-parallel billboards (buoys, dock, placards, posts), a horizontal
//! water plane and a sky at infinity. Every surface is painted by a function of its own world
//! coordinates (never of the pixel), so that both cameras see exactly the same colour at the same
//! world point; that is what makes the ground truth exact. Billboards have one depth each, hence
//! one disparity; the layout picks depths whose disparity is a whole number of pixels.

/// An RGB colour on the 0..255 scale, before illumination and camera response.
pub(super) type Rgb = [f32; 3];

/// Sky colour at the horizon and at the zenith.
const SKY_HORIZON: Rgb = [205.0, 218.0, 232.0];
const SKY_ZENITH: Rgb = [80.0, 130.0, 205.0];
/// Elevation (ray slope) at which the sky reaches the zenith colour.
const SKY_GRADIENT_SLOPE: f64 = 0.6;
/// Clouds: contrast and scale (in ray slope units).
const CLOUD_CONTRAST: f32 = 28.0;
const CLOUD_SCALE: f64 = 9.0;

const WATER: Rgb = [28.0, 72.0, 98.0];
/// Relative brightness swing of the waves.
const WAVE_CONTRAST: f32 = 0.35;
/// Wave crests above this height (in -1..1) catch the sky.
const GLINT_LEVEL: f32 = 0.55;
/// Distance (m) over which the water fades into the horizon haze.
const HAZE_M: f64 = 60.0;
/// Wave lengths (m) of the three swells and of the fine chop.
const SWELLS_M: [f64; 3] = [3.1, 1.4, 0.65];
const CHOP_M: f64 = 0.22;
/// Standard gravity (m/s^2): deep-water swells of wave number k run at angular speed sqrt(g k).
const GRAVITY_M_S2: f64 = 9.81;

const PLACARD_WHITE: Rgb = [236.0, 236.0, 230.0];
const PLACARD_BORDER: Rgb = [30.0, 30.0, 30.0];
/// The placard's black border, as a fraction of its half side.
const PLACARD_BORDER_FROM: f64 = 0.9;
const DOCK_WOOD: Rgb = [122.0, 100.0, 78.0];
const DOCK_PLANK_M: f64 = 0.3;
const POST_YELLOW: Rgb = [222.0, 188.0, 40.0];
const POST_BLACK: Rgb = [35.0, 35.0, 35.0];
const POST_BAND_M: f64 = 0.4;

/// Buoy shading: direction towards the sun (camera frame, y down), ambient and diffuse shares,
/// and a highlight.
const SUN: [f64; 3] = [-0.45, -0.75, -0.48];
const AMBIENT: f32 = 0.35;
const DIFFUSE: f32 = 0.75;
const HIGHLIGHT: f32 = 90.0;
const HIGHLIGHT_POWER: i32 = 40;

/// A symbol painted on a dock placard.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Symbol {
    Triangle,
    Cross,
    Circle,
}

impl Symbol {
    /// Whether the placard-local point (x, y), both in -1..1 with y down, is inside the symbol.
    fn contains(self, x: f64, y: f64) -> bool {
        const HALF: f64 = 0.62;
        const BAR: f64 = 0.2;
        match self {
            Symbol::Triangle => {
                // Apex up at y = -HALF, base at y = +HALF.
                let t = (y + HALF) / (2.0 * HALF);
                (0.0..=1.0).contains(&t) && x.abs() <= t * HALF * 1.1
            }
            Symbol::Cross => (x.abs() <= BAR && y.abs() <= HALF) || (y.abs() <= BAR && x.abs() <= HALF),
            Symbol::Circle => x * x + y * y <= HALF * HALF,
        }
    }
}

/// The outline of a billboard in its plane (world metres, y down).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Shape {
    Disc { x: f64, y: f64, r: f64 },
    Box { x0: f64, y0: f64, x1: f64, y1: f64 },
}

impl Shape {
    pub(super) fn contains(&self, px: f64, py: f64) -> bool {
        match *self {
            Shape::Disc { x, y, r } => (px - x).powi(2) + (py - y).powi(2) <= r * r,
            Shape::Box { x0, y0, x1, y1 } => (x0..x1).contains(&px) && (y0..y1).contains(&py),
        }
    }

    /// `[x0, y0, x1, y1]` in world metres.
    pub(super) fn bounds(&self) -> [f64; 4] {
        match *self {
            Shape::Disc { x, y, r } => [x - r, y - r, x + r, y + r],
            Shape::Box { x0, y0, x1, y1 } => [x0, y0, x1, y1],
        }
    }

    /// The same outline moved by (dx, dy) metres.
    pub(super) fn moved(&self, dx: f64, dy: f64) -> Self {
        match *self {
            Shape::Disc { x, y, r } => Shape::Disc {
                x: x + dx,
                y: y + dy,
                r,
            },
            Shape::Box { x0, y0, x1, y1 } => Shape::Box {
                x0: x0 + dx,
                y0: y0 + dy,
                x1: x1 + dx,
                y1: y1 + dy,
            },
        }
    }
}

/// How a billboard is coloured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Paint {
    /// A ball seen as a shaded disc: Lambert shading of the sphere the disc stands for.
    Buoy { colour: Rgb },
    /// A white square with a black border and a coloured symbol.
    Placard { symbol: Symbol, colour: Rgb },
    /// Horizontal wooden planks.
    Dock,
    /// A round mooring post with yellow and black bands.
    Post,
}

/// One fronto-parallel surface at depth `z`, belonging to scene object `object`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Billboard {
    pub z: f64,
    pub shape: Shape,
    pub paint: Paint,
    pub object: usize,
}

impl Billboard {
    fn colour(&self, px: f64, py: f64, seed: u64) -> Rgb {
        let [x0, y0, x1, y1] = self.shape.bounds();
        let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
        let (hx, hy) = ((x1 - x0) / 2.0, (y1 - y0) / 2.0);
        let (lx, ly) = ((px - cx) / hx, (py - cy) / hy);
        match self.paint {
            Paint::Buoy { colour } => {
                let nz = -(1.0 - (lx * lx + ly * ly)).max(0.0).sqrt();
                let n = [lx, ly, nz];
                let sun = normalise(SUN);
                let lambert = dot(n, sun).max(0.0) as f32;
                // Half vector between the sun and the view direction (0, 0, -1).
                let half = normalise([sun[0], sun[1], sun[2] - 1.0]);
                let spec = (dot(n, half).max(0.0) as f32).powi(HIGHLIGHT_POWER) * HIGHLIGHT;
                colour.map(|c| c * (AMBIENT + DIFFUSE * lambert) + spec)
            }
            Paint::Placard { symbol, colour } => {
                if lx.abs().max(ly.abs()) >= PLACARD_BORDER_FROM {
                    PLACARD_BORDER
                } else if symbol.contains(lx / PLACARD_BORDER_FROM, ly / PLACARD_BORDER_FROM) {
                    colour
                } else {
                    PLACARD_WHITE
                }
            }
            Paint::Dock => {
                let seam = (py / DOCK_PLANK_M).rem_euclid(1.0) < 0.08;
                let grain = 0.85 + 0.3 * value_noise(px * 6.0, py * 40.0, seed ^ 0xD0C);
                let shade = if seam { 0.55 } else { grain };
                DOCK_WOOD.map(|c| c * shade)
            }
            Paint::Post => {
                let round = 0.55 + 0.45 * (1.0 - lx * lx).max(0.0).sqrt() as f32;
                let band = if (py / POST_BAND_M).rem_euclid(2.0) < 1.0 {
                    POST_YELLOW
                } else {
                    POST_BLACK
                };
                band.map(|c| c * round)
            }
        }
    }
}

/// The wave field of the water plane: three swells with random directions and phases.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Water {
    /// Per swell: wave vector (rad/m along x and z) and phase.
    swells: [([f64; 2], f64); 3],
    seed: u64,
}

impl Water {
    /// Swell directions and phases from three uniform numbers in 0..1 per swell.
    pub(super) fn new(randoms: [[f64; 2]; 3], seed: u64) -> Self {
        let swells = std::array::from_fn(|i| {
            // Mostly crossing the view (waves roll towards the camera), within +-50 degrees.
            let angle = (randoms[i][0] - 0.5) * 1.75;
            let k = std::f64::consts::TAU / SWELLS_M[i];
            (
                [k * angle.sin(), k * angle.cos()],
                randoms[i][1] * std::f64::consts::TAU,
            )
        });
        Self { swells, seed }
    }

    /// The same water `seconds` later: each swell has run on at its deep-water speed.
    pub(super) fn advanced(&self, seconds: f64) -> Self {
        let swells = self.swells.map(|([kx, kz], phase)| {
            let omega = (GRAVITY_M_S2 * kx.hypot(kz)).sqrt();
            ([kx, kz], phase - omega * seconds)
        });
        Self {
            swells,
            seed: self.seed,
        }
    }

    /// Wave height in about -1..1 at world (x, z).
    fn height(&self, x: f64, z: f64) -> f32 {
        let swell: f64 = self
            .swells
            .iter()
            .map(|([kx, kz], ph)| (kx * x + kz * z + ph).sin())
            .sum::<f64>()
            / 3.0;
        let chop = value_noise(x / CHOP_M, z / (2.0 * CHOP_M), self.seed) * 2.0 - 1.0;
        (0.75 * swell) as f32 + 0.25 * chop
    }

    fn colour(&self, x: f64, z: f64) -> Rgb {
        let h = self.height(x, z);
        let mut c = WATER.map(|v| v * (1.0 + WAVE_CONTRAST * h));
        if h > GLINT_LEVEL {
            let t = ((h - GLINT_LEVEL) / (1.0 - GLINT_LEVEL)).min(1.0) * 0.6;
            c = mix(c, SKY_HORIZON, t);
        }
        mix(c, SKY_HORIZON, (1.0 - (-z / HAZE_M).exp()) as f32 * 0.8)
    }
}

/// Sky colour of a ray of slopes (dx, dy): a gradient with elevation and soft clouds. A function of
/// the direction only, so both cameras see it at disparity 0.
fn sky(dx: f64, dy: f64, seed: u64) -> Rgb {
    let t = ((-dy) / SKY_GRADIENT_SLOPE).clamp(0.0, 1.0).powf(0.7) as f32;
    let base = mix(SKY_HORIZON, SKY_ZENITH, t);
    let cloud = value_noise(dx * CLOUD_SCALE, dy * CLOUD_SCALE * 2.5, seed ^ 0xC10D);
    let c = (cloud - 0.55).max(0.0) * 2.2 * CLOUD_CONTRAST;
    base.map(|v| v + c)
}

/// What a ray sees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Hit {
    pub colour: Rgb,
    /// Depth along the optical axis (m); infinite for the sky.
    pub depth: f64,
    /// The billboard's scene object, if any.
    pub object: Option<usize>,
}

/// Where a camera's centre of projection is, in the world frame (m, y down). The world frame is the
/// left camera's at rest; a single scene's left camera stays at [`Eye::ORIGIN`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Eye {
    pub x: f64,
    pub y: f64,
}

impl Eye {
    pub(super) const ORIGIN: Eye = Eye { x: 0.0, y: 0.0 };
}

/// The whole world: billboards sorted by depth, water at `camera_height` below the cameras' rest
/// position.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct World {
    pub billboards: Vec<Billboard>,
    pub water: Water,
    pub camera_height: f64,
    pub seed: u64,
}

impl World {
    /// Casts the ray from (origin.x, origin.y, 0) with direction (dx, dy, 1): nearest surface
    /// first.
    pub(super) fn trace(&self, origin: Eye, dx: f64, dy: f64) -> Hit {
        let water_z = if dy > 0.0 {
            (self.camera_height - origin.y) / dy
        } else {
            f64::INFINITY
        };
        for b in self.billboards.iter().take_while(|b| b.z < water_z) {
            let (px, py) = (origin.x + b.z * dx, origin.y + b.z * dy);
            if b.shape.contains(px, py) {
                return Hit {
                    colour: b.colour(px, py, self.seed),
                    depth: b.z,
                    object: Some(b.object),
                };
            }
        }
        if water_z.is_finite() {
            let x = origin.x + water_z * dx;
            return Hit {
                colour: self.water.colour(x, water_z),
                depth: water_z,
                object: None,
            };
        }
        Hit {
            colour: sky(dx, dy, self.seed),
            depth: f64::INFINITY,
            object: None,
        }
    }
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn normalise(v: [f64; 3]) -> [f64; 3] {
    let n = dot(v, v).sqrt();
    v.map(|c| c / n)
}

fn mix(a: Rgb, b: Rgb, t: f32) -> Rgb {
    std::array::from_fn(|i| a[i] + (b[i] - a[i]) * t)
}

/// A hash of a lattice point and a seed, uniform in 0..1 (SplitMix64 finaliser).
fn lattice(ix: i64, iy: i64, seed: u64) -> f32 {
    let mut v =
        (ix as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (iy as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F) ^ seed;
    v ^= v >> 30;
    v = v.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    v ^= v >> 27;
    v = v.wrapping_mul(0x94D0_49BB_1331_11EB);
    v ^= v >> 31;
    (v >> 40) as f32 / (1u64 << 24) as f32
}

/// Smooth value noise in 0..1: lattice values blended with a smoothstep.
fn value_noise(x: f64, y: f64, seed: u64) -> f32 {
    let (fx, fy) = (x.floor(), y.floor());
    let (ix, iy) = (fx as i64, fy as i64);
    let s = |t: f64| (t * t * (3.0 - 2.0 * t)) as f32;
    let (tx, ty) = (s(x - fx), s(y - fy));
    let top = lattice(ix, iy, seed) * (1.0 - tx) + lattice(ix + 1, iy, seed) * tx;
    let bottom = lattice(ix, iy + 1, seed) * (1.0 - tx) + lattice(ix + 1, iy + 1, seed) * tx;
    top * (1.0 - ty) + bottom * ty
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_noise_is_in_range_and_continuous() {
        for i in 0..200 {
            let x = i as f64 * 0.173;
            let v = value_noise(x, 2.0 * x, 7);
            assert!((0.0..1.0).contains(&v));
            assert!((value_noise(x + 1e-7, 2.0 * x, 7) - v).abs() < 1e-4);
        }
    }

    #[test]
    fn symbols_are_distinct() {
        let pts: Vec<(f64, f64)> = (0..400)
            .map(|i| ((i % 20) as f64 / 10.0 - 0.95, (i / 20) as f64 / 10.0 - 0.95))
            .collect();
        let mask = |s: Symbol| pts.iter().map(|&(x, y)| s.contains(x, y)).collect::<Vec<_>>();
        let (t, c, o) = (mask(Symbol::Triangle), mask(Symbol::Cross), mask(Symbol::Circle));
        assert_ne!(t, c);
        assert_ne!(c, o);
        assert_ne!(t, o);
    }
}
