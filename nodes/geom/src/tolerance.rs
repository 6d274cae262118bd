//! Units, axes and tolerances, written down once.
//!
//! - Units are metres; axes are right-handed with Z up.
//! - Coordinates are `f64`. Georeferenced surveys (national grids, 10^6 m) are stored relative
//!   to a per-object `origin` (see [`crate::PointCloud::origin`]) so that local coordinates stay
//!   small and differences and cross products keep sub-millimetre precision.
//! - Floats are canonicalised before hashing: `-0.0` becomes `0.0` and every NaN one pattern.

/// Distance below which two points are considered the same (1 µm).
pub const POINT_EPS: f64 = 1e-6;

/// Relative tolerance for comparisons scaled by a bounding-box diagonal.
pub const REL_EPS: f64 = 1e-9;

/// Local coordinates larger than this (in metres) trigger a project origin shift when reading.
pub const ORIGIN_SHIFT_THRESHOLD: f64 = 1.0e4;

/// Canonical bit pattern of a float for hashing: `-0.0 → 0.0`, every NaN → one quiet NaN.
#[inline]
pub fn canonical_f64(x: f64) -> u64 {
    if x.is_nan() {
        0x7ff8_0000_0000_0000
    } else if x == 0.0 {
        0
    } else {
        x.to_bits()
    }
}

/// Canonical bit pattern of an `f32` (same rules as [`canonical_f64`]).
#[inline]
pub fn canonical_f32(x: f32) -> u32 {
    if x.is_nan() {
        0x7fc0_0000
    } else if x == 0.0 {
        0
    } else {
        x.to_bits()
    }
}

/// A round origin for coordinates near `p`: whole kilometres, or zero when `p` is already small.
pub fn suggested_origin(p: glam::DVec3) -> glam::DVec3 {
    if p.abs().max_element() < ORIGIN_SHIFT_THRESHOLD || !p.is_finite() {
        glam::DVec3::ZERO
    } else {
        (p / 1000.0).floor() * 1000.0
    }
}
