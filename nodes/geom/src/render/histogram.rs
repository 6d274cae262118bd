//! C2M histogram pictures as PNG: bars coloured by the distance ramp, axes, tick labels and a
//! summary line, written atomically (temporary file in the same folder, then rename).

use super::font::{ADVANCE, HEIGHT, glyph};
use super::ramp;
use crate::c2m::C2mHistogram;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Why a picture could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The requested size is too small to draw on, or too large.
    #[error("picture size {width}×{height} is outside 160×120 ..= 8192×8192")]
    BadSize {
        /// Requested width.
        width: u32,
        /// Requested height.
        height: u32,
    },
    /// The PNG encoder failed.
    #[error("PNG encoding failed: {0}")]
    Png(#[from] png::EncodingError),
    /// Writing the file failed.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

/// An RGB canvas.
struct Canvas {
    w: usize,
    h: usize,
    px: Vec<u8>,
}

impl Canvas {
    fn new(w: usize, h: usize) -> Self {
        Self {
            w,
            h,
            px: vec![255; w * h * 3],
        }
    }
    fn set(&mut self, x: usize, y: usize, c: [u8; 3]) {
        if x < self.w && y < self.h {
            let i = (y * self.w + x) * 3;
            self.px[i..i + 3].copy_from_slice(&c);
        }
    }
    fn rect(&mut self, x0: usize, y0: usize, x1: usize, y1: usize, c: [u8; 3]) {
        for y in y0..y1.min(self.h) {
            for x in x0..x1.min(self.w) {
                self.set(x, y, c);
            }
        }
    }
    /// Draws `s` with its top-left corner at (x, y), `scale` pixels per font unit.
    fn text(&mut self, x: usize, y: usize, s: &str, scale: usize, c: [u8; 3]) {
        for (k, ch) in s.chars().enumerate() {
            let Some(g) = glyph(ch) else { continue };
            let ox = x + k * ADVANCE * scale;
            for (row, bits) in g.iter().enumerate() {
                for col in 0..5 {
                    if bits & (0x10 >> col) != 0 {
                        self.rect(
                            ox + col * scale,
                            y + row * scale,
                            ox + (col + 1) * scale,
                            y + (row + 1) * scale,
                            c,
                        );
                    }
                }
            }
        }
    }
    fn text_width(s: &str, scale: usize) -> usize {
        (s.chars().count() * ADVANCE).saturating_sub(1) * scale
    }
}

/// Compact label for a tick value: fixed decimals in [0.01, 10 000), else `1.23e-4` style.
fn label(v: f64, step: f64) -> String {
    if v == 0.0 || v.abs() < step.abs() * 1e-9 {
        return "0".into();
    }
    let a = v.abs().max(step.abs());
    if (0.01..10_000.0).contains(&a) {
        let dec = (-(step.abs().log10().floor()) as i32).clamp(0, 6) as usize;
        format!("{v:.dec$}")
    } else {
        format!("{v:.2e}")
    }
}

/// A "nice" tick step (1, 2 or 5 × 10^k) giving about `n` ticks over `span`.
fn nice_step(span: f64, n: f64) -> f64 {
    if span.is_nan() || span <= 0.0 || !span.is_finite() {
        return 1.0;
    }
    let raw = span / n;
    let mag = 10f64.powf(raw.log10().floor());
    let f = raw / mag;
    let m = if f < 1.5 {
        1.0
    } else if f < 3.5 {
        2.0
    } else if f < 7.5 {
        5.0
    } else {
        10.0
    };
    m * mag
}

/// Encodes the histogram picture as PNG into `w`.
pub fn write_histogram_png<W: Write>(
    hist: &C2mHistogram,
    w: W,
    width: u32,
    height: u32,
) -> Result<(), RenderError> {
    if !(160..=8192).contains(&width) || !(120..=8192).contains(&height) {
        return Err(RenderError::BadSize { width, height });
    }
    let (cw, ch) = (width as usize, height as usize);
    let mut cv = Canvas::new(cw, ch);
    let scale = if cw >= 900 && ch >= 500 { 2 } else { 1 };
    let th = HEIGHT * scale;
    let black = [0, 0, 0];
    let grey = [200, 200, 200];
    let max_count = hist.counts.iter().copied().max().unwrap_or(0);
    let max_label = max_count.to_string();
    let (left, right) = (
        Canvas::text_width(&max_label, scale) + 14 * scale,
        12 * scale,
    );
    let (top, bottom) = (th * 2 + 8 * scale, th * 2 + 14 * scale);
    if left + right + 20 >= cw || top + bottom + 20 >= ch {
        return Err(RenderError::BadSize { width, height });
    }
    let (px0, px1, py0, py1) = (left, cw - right, top, ch - bottom);
    let pw = px1 - px0;
    let ph = py1 - py0;
    // Title.
    let total: u64 = hist.counts.iter().sum();
    let title = format!("C2M distance (m)   n={total}");
    cv.text(px0, 4 * scale, &title, scale, black);
    // Y grid and ticks.
    let ystep = nice_step(max_count as f64, 4.0).max(1.0);
    let mut yv = 0.0;
    while max_count > 0 && yv <= max_count as f64 + 1e-9 {
        let y = py1 - ((yv / max_count as f64) * ph as f64).round() as usize;
        cv.rect(px0, y, px1, y + 1, grey);
        let s = format!("{}", yv as u64);
        let tw = Canvas::text_width(&s, scale);
        cv.text(
            px0.saturating_sub(tw + 6 * scale),
            y.saturating_sub(th / 2),
            &s,
            scale,
            black,
        );
        yv += ystep;
    }
    // Bars.
    let n = hist.counts.len().max(1);
    for (i, &c) in hist.counts.iter().enumerate() {
        let x0 = px0 + i * pw / n;
        let x1 = (px0 + (i + 1) * pw / n).max(x0 + 1);
        let hgt = if max_count > 0 {
            ((c as f64 / max_count as f64) * ph as f64).round() as usize
        } else {
            0
        };
        let colour = ramp((i as f64 + 0.5) / n as f64);
        cv.rect(x0, py1 - hgt, x1, py1, colour);
        if x1 - x0 > 3 && hgt > 0 {
            cv.rect(x1 - 1, py1 - hgt, x1, py1, [255, 255, 255]);
        }
    }
    // Axes.
    cv.rect(px0, py0, px0 + scale, py1 + scale, black);
    cv.rect(px0, py1, px1, py1 + scale, black);
    // X ticks at nice values inside [lo, hi].
    let (lo, hi) = (hist.lo, hist.hi);
    let span = hi - lo;
    if span > 0.0 && span.is_finite() {
        let step = nice_step(span, (pw as f64 / (90.0 * scale as f64)).clamp(2.0, 10.0));
        let mut v = (lo / step).ceil() * step;
        let mut last_right = 0usize;
        while v <= hi + step * 1e-9 {
            let x = px0 + (((v - lo) / span) * pw as f64).round() as usize;
            cv.rect(x, py1, x + scale, py1 + 4 * scale, black);
            let s = label(v, step);
            let tw = Canvas::text_width(&s, scale);
            let lx = x.saturating_sub(tw / 2);
            if lx >= last_right && lx + tw < cw {
                cv.text(lx, py1 + 6 * scale, &s, scale, black);
                last_right = lx + tw + 4 * scale;
            }
            v += step;
        }
    } else {
        let s = label(lo, 1.0);
        cv.text(px0 + pw / 2, py1 + 6 * scale, &s, scale, black);
    }
    let xl = "signed distance (m)";
    let tw = Canvas::text_width(xl, scale);
    cv.text(
        px0 + pw.saturating_sub(tw) / 2,
        ch - th - 3 * scale,
        xl,
        scale,
        black,
    );
    let mut enc = png::Encoder::new(w, width, height);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut wr = enc.write_header()?;
    wr.write_image_data(&cv.px)?;
    wr.finish()?;
    Ok(())
}

/// Writes the histogram picture to `path` atomically.
pub fn histogram_png(
    hist: &C2mHistogram,
    path: &Path,
    width: u32,
    height: u32,
) -> Result<(), RenderError> {
    let io = |source| RenderError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut buf = Vec::new();
    write_histogram_png(hist, &mut buf, width, height)?;
    crate::io::atomic::write_atomic(path, |w| w.write_all(&buf)).map_err(io)
}
