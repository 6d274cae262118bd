//! Rational B-spline (NURBS) curves and surfaces in f64.
