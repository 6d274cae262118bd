//! Making curves compatible (same degree, domain `[0, 1]` and knot vector) by degree elevation, reparametrisation
//! and knot refinement (The NURBS Book §10.3), the first step of skinning.

use crate::{NurbsCurve, NurbsError};

/// Knots closer than this (on the unit domain) are treated as one value when merging knot vectors.
pub const KNOT_MERGE_EPS: f64 = 1e-10;

/// Returns copies of `curves` with a common degree (the highest, by elevation), domain `[0, 1]` and knot vector
/// (the union of all knots with the largest multiplicity of each, by refinement). Shapes are unchanged up to
/// snapping knots closer than [`KNOT_MERGE_EPS`] to one value. Curves must be clamped.
pub fn make_compatible(curves: &[NurbsCurve]) -> Result<Vec<NurbsCurve>, NurbsError> {
    let first = curves.first().ok_or(NurbsError::NoCurves)?;
    let degree = curves
        .iter()
        .map(NurbsCurve::degree)
        .max()
        .unwrap_or(first.degree());
    let mut cs = Vec::with_capacity(curves.len());
    for c in curves {
        if !c.is_clamped() {
            return Err(NurbsError::NotClamped);
        }
        cs.push(
            c.elevate_degree(degree - c.degree())?
                .reparametrize(0.0, 1.0)?,
        );
    }
    // Cluster the interior knot values of all curves.
    let mut values: Vec<f64> = cs
        .iter()
        .flat_map(|c| {
            c.knots()[degree + 1..c.knots().len() - degree - 1]
                .iter()
                .copied()
        })
        .collect();
    values.sort_by(f64::total_cmp);
    let mut canon: Vec<f64> = Vec::new();
    for v in values {
        if canon.last().is_none_or(|&l| v - l > KNOT_MERGE_EPS) {
            canon.push(v);
        }
    }
    let snap = |v: f64| -> f64 {
        let i = canon.partition_point(|&c| c < v - KNOT_MERGE_EPS);
        canon
            .get(i)
            .copied()
            .filter(|&c| (c - v).abs() <= KNOT_MERGE_EPS)
            .unwrap_or(v)
    };
    // Snap each curve's knots, then find the largest multiplicity of each value.
    let mut snapped = Vec::with_capacity(cs.len());
    let mut max_mult = vec![0usize; canon.len()];
    for c in cs {
        let (p, mut knots, pts, w) = c.into_parts();
        let m = knots.len();
        for k in &mut knots[p + 1..m - p - 1] {
            *k = snap(*k);
        }
        for (i, &v) in canon.iter().enumerate() {
            max_mult[i] = max_mult[i].max(knots.iter().filter(|&&k| k == v).count());
        }
        snapped.push(NurbsCurve::new(p, knots, pts, w)?);
    }
    let mut out = Vec::with_capacity(snapped.len());
    for c in snapped {
        let mut add = Vec::new();
        for (i, &v) in canon.iter().enumerate() {
            let have = c.knots().iter().filter(|&&k| k == v).count();
            add.extend(std::iter::repeat_n(v, max_mult[i] - have));
        }
        out.push(c.refine_knots(&add)?);
    }
    Ok(out)
}
