//! Small raster outputs: the blue→green→yellow→red colour ramp and PNG pictures (C2M histograms)
//! drawn with a built-in bitmap font.

mod font;
pub mod histogram;

pub use histogram::{RenderError, histogram_png, write_histogram_png};

/// Colour at `t ∈ [0, 1]` (clamped; NaN gives grey) on the blue→green→yellow→red ramp.
pub fn ramp(t: f64) -> [u8; 3] {
    if t.is_nan() {
        return [128, 128, 128];
    }
    let t = t.clamp(0.0, 1.0);
    // Stops: blue (0), green (1/3), yellow (2/3), red (1).
    const STOPS: [[f64; 3]; 4] = [
        [0.0, 0.0, 255.0],
        [0.0, 255.0, 0.0],
        [255.0, 255.0, 0.0],
        [255.0, 0.0, 0.0],
    ];
    let x = t * 3.0;
    let i = (x.floor() as usize).min(2);
    let f = x - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    [0, 1, 2].map(|k| (a[k] + (b[k] - a[k]) * f).round() as u8)
}
