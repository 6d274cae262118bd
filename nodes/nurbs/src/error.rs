//! Error type shared by every NURBS constructor and algorithm.

use thiserror::Error;

/// Everything that can go wrong when building or processing NURBS geometry.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum NurbsError {
    /// The degree is zero or above [`crate::MAX_DEGREE`].
    #[error("degree {degree} is outside 1..={max}")]
    InvalidDegree {
        /// The requested degree.
        degree: usize,
        /// The largest supported degree.
        max: usize,
    },
    /// Fewer control points than `degree + 1`.
    #[error("{count} control points are too few for degree {degree} (need at least {})", degree + 1)]
    TooFewControlPoints {
        /// Number of control points given.
        count: usize,
        /// Degree of the curve or surface direction.
        degree: usize,
    },
    /// The knot vector length is not `count + degree + 1`.
    #[error("knot vector has {found} knots, expected {expected} (control points + degree + 1)")]
    KnotCount {
        /// Required number of knots.
        expected: usize,
        /// Number of knots given.
        found: usize,
    },
    /// A knot is NaN or infinite.
    #[error("knot {index} is not finite")]
    NonFiniteKnot {
        /// Index into the knot vector.
        index: usize,
    },
    /// `knots[index] < knots[index - 1]`.
    #[error("knot {index} is smaller than the knot before it")]
    DecreasingKnots {
        /// Index of the offending knot.
        index: usize,
    },
    /// A knot value is repeated more than `degree + 1` times.
    #[error(
        "knot value starting at index {index} repeats {multiplicity} times, at most {max} allowed"
    )]
    KnotMultiplicity {
        /// Index of the first occurrence.
        index: usize,
        /// How many times it repeats.
        multiplicity: usize,
        /// The largest allowed multiplicity (`degree + 1`).
        max: usize,
    },
    /// The parametric domain `[knots[p], knots[n+1]]` has zero length.
    #[error("parametric domain [{start}, {end}] is empty")]
    EmptyDomain {
        /// Domain start.
        start: f64,
        /// Domain end.
        end: f64,
    },
    /// A control point or data point has a NaN or infinite coordinate.
    #[error("point {index} has a non-finite coordinate")]
    NonFinitePoint {
        /// Index of the point.
        index: usize,
    },
    /// The weights vector length differs from the control point count.
    #[error("{found} weights given for {expected} control points")]
    WeightCount {
        /// Number of control points.
        expected: usize,
        /// Number of weights.
        found: usize,
    },
    /// A weight is zero, negative or not finite.
    #[error("weight {index} = {value} is not a finite positive number")]
    InvalidWeight {
        /// Index of the weight.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// The surface control grid size does not match the point count.
    #[error("control grid {count_u} x {count_v} needs {} points, {found} given", count_u * count_v)]
    GridSize {
        /// Count in u.
        count_u: usize,
        /// Count in v.
        count_v: usize,
        /// Number of points given.
        found: usize,
    },
    /// Not enough data points for the requested fit.
    #[error("{count} points are too few, at least {needed} needed")]
    TooFewPoints {
        /// Points given.
        count: usize,
        /// Points needed.
        needed: usize,
    },
    /// Two consecutive data points coincide, so they cannot get distinct parameters.
    #[error("data points {index} and {} coincide", index + 1)]
    CoincidentPoints {
        /// Index of the first of the two points.
        index: usize,
    },
    /// A linear system had a (numerically) zero pivot.
    #[error("linear system is singular at row {row}")]
    SingularSystem {
        /// Row of the zero pivot.
        row: usize,
    },
    /// A tolerance is not a finite positive number.
    #[error("tolerance {value} is not a finite positive number")]
    InvalidTolerance {
        /// The value given.
        value: f64,
    },
    /// A parameter (knot to insert, domain bound) is NaN, infinite or outside the domain.
    #[error("parameter {value} is not finite or lies outside [{start}, {end}]")]
    InvalidParameter {
        /// The value given.
        value: f64,
        /// Domain start.
        start: f64,
        /// Domain end.
        end: f64,
    },
    /// Inserting a knot would exceed the multiplicity `degree` (interior) allowed.
    #[error("knot {value} would reach multiplicity {multiplicity}, above {max}")]
    InsertMultiplicity {
        /// The knot value.
        value: f64,
        /// Resulting multiplicity.
        multiplicity: usize,
        /// Largest allowed.
        max: usize,
    },
    /// The operation needs a clamped knot vector (first and last knots repeated `degree + 1` times).
    #[error("operation needs a clamped knot vector")]
    NotClamped,
    /// An empty list of curves or sections was given.
    #[error("no curves given")]
    NoCurves,
    /// Lofting produced a non-positive weight when interpolating weighted sections.
    #[error(
        "lofting the weighted sections produced a non-positive weight at control point {index}"
    )]
    LoftWeight {
        /// Flat index of the surface control point.
        index: usize,
    },
}
