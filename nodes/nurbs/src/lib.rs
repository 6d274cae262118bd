//! Rational B-spline (NURBS) curves and surfaces in f64: evaluation, knot operations, fitting, lofting and
//! tessellation, following the algorithms of The NURBS Book (Piegl & Tiller, 2nd ed.; algorithm numbers cited).
//!
//! The crate is a leaf: it knows only `glam` vectors. Tessellations return plain positions and index lists.

// The NURBS Book's algorithms index several arrays with one loop variable; keeping their index form makes the code
// checkable line by line against the book.
#![allow(clippy::needless_range_loop)]
// `!(a > b)` is used on purpose so that NaN takes the rejecting branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod banded;
pub mod basis;
pub mod compat;
pub mod curve;
mod error;
pub mod fit;
pub mod knots;
pub mod skin;
pub mod surface;
pub mod tess;

pub use curve::{CurvePoint, NurbsCurve};
pub use error::NurbsError;
pub use fit::{CurveFit, Parametrization};
pub use skin::SurfaceFit;
pub use surface::NurbsSurface;
pub use tess::{CurvePolyline, SurfaceMesh};

/// Largest supported degree. Basis evaluation uses fixed stack arrays of `MAX_DEGREE + 1` entries.
pub const MAX_DEGREE: usize = 15;
