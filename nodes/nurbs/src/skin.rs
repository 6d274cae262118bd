//! Surfaces from data: interpolation of a point grid (separable, A9.4 style), skinning/lofting through section
//! curves (§10.3), and least-squares fitting of a sample grid to a tolerance (separable least squares).

use crate::compat::make_compatible;
use crate::fit::{
    InterpolationSystem, Parametrization, averaging_knots, fit_common_knots, parametrize,
};
use crate::knots::validate_points;
use crate::{MAX_DEGREE, NurbsCurve, NurbsError, NurbsSurface};
use glam::{DVec3, DVec4};

/// A fitted surface and its deviations `|S(u_i, v_j) - Q_ij|` at the sample parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceFit {
    /// The fitted surface, domain `[0, 1] x [0, 1]`.
    pub surface: NurbsSurface,
    /// Parameters of the grid rows (u).
    pub params_u: Vec<f64>,
    /// Parameters of the grid columns (v).
    pub params_v: Vec<f64>,
    /// Largest deviation.
    pub max_deviation: f64,
    /// Mean deviation.
    pub mean_deviation: f64,
}

fn check_grid(points: &[DVec3], count_u: usize, count_v: usize) -> Result<(), NurbsError> {
    if count_u.checked_mul(count_v) != Some(points.len()) {
        return Err(NurbsError::GridSize {
            count_u,
            count_v,
            found: points.len(),
        });
    }
    if count_u < 2 || count_v < 2 {
        return Err(NurbsError::TooFewPoints {
            count: count_u.min(count_v),
            needed: 2,
        });
    }
    validate_points(points)
}

/// Averaged parameters of a family of point rows (each row parametrised by `method`, rows with zero length
/// skipped). Errors when every row is degenerate.
fn averaged_params(rows: &[Vec<DVec3>], method: Parametrization) -> Result<Vec<f64>, NurbsError> {
    let n = rows.first().map_or(0, Vec::len);
    let mut acc = vec![0.0; n];
    let mut used = 0usize;
    let mut first_err = None;
    for r in rows {
        match parametrize(r, method) {
            Ok(t) => {
                for (a, v) in acc.iter_mut().zip(t) {
                    *a += v;
                }
                used += 1;
            }
            Err(e) => {
                first_err.get_or_insert(e);
            }
        }
    }
    if used == 0 {
        return Err(first_err.unwrap_or(NurbsError::TooFewPoints {
            count: n,
            needed: 2,
        }));
    }
    for a in &mut acc {
        *a /= used as f64;
    }
    // Rows with coincident points are skipped but the average must still be strictly increasing.
    for i in 1..acc.len() {
        if acc[i] <= acc[i - 1] {
            return Err(NurbsError::CoincidentPoints { index: i - 1 });
        }
    }
    Ok(acc)
}

fn grid_lines(
    points: &[DVec3],
    count_u: usize,
    count_v: usize,
) -> (Vec<Vec<DVec3>>, Vec<Vec<DVec3>>) {
    let along_u = (0..count_v)
        .map(|j| (0..count_u).map(|i| points[i * count_v + j]).collect())
        .collect();
    let along_v = points.chunks(count_v).map(<[DVec3]>::to_vec).collect();
    (along_u, along_v)
}

/// Interpolates a `count_u x count_v` grid (point `(i, j)` at `points[i * count_v + j]`) with degrees
/// `min(degree, count - 1)`: averaged parameters per direction, averaging knots, curve interpolation in u then v.
pub fn interpolate_grid(
    points: &[DVec3],
    count_u: usize,
    count_v: usize,
    degree_u: usize,
    degree_v: usize,
    method: Parametrization,
) -> Result<NurbsSurface, NurbsError> {
    check_grid(points, count_u, count_v)?;
    for d in [degree_u, degree_v] {
        if d == 0 || d > MAX_DEGREE {
            return Err(NurbsError::InvalidDegree {
                degree: d,
                max: MAX_DEGREE,
            });
        }
    }
    let (along_u, along_v) = grid_lines(points, count_u, count_v);
    let tu = averaged_params(&along_u, method)?;
    let tv = averaged_params(&along_v, method)?;
    let (p, q) = (degree_u.min(count_u - 1), degree_v.min(count_v - 1));
    let ku = averaging_knots(&tu, p);
    let kv = averaging_knots(&tv, q);
    let su = InterpolationSystem::new(&tu, p, &ku)?;
    let sv = InterpolationSystem::new(&tv, q, &kv)?;
    let mut r = vec![DVec3::ZERO; points.len()];
    for (j, col) in along_u.iter().enumerate() {
        for (i, c) in su.solve(col).into_iter().enumerate() {
            r[i * count_v + j] = c;
        }
    }
    let mut ctrl = Vec::with_capacity(points.len());
    for row in r.chunks(count_v) {
        ctrl.extend(sv.solve(row));
    }
    NurbsSurface::new(p, q, ku, kv, ctrl, count_u, count_v, None)
}

/// Skinning (lofting) through ordered section curves (§10.3): the sections are made compatible
/// ([`make_compatible`]), then each column of homogeneous control points is interpolated across the sections
/// with degree `min(degree_v, sections - 1)`, v parameters from the averaged chord lengths between the sections'
/// control points. The surface's u direction runs along the sections and `S(u, v_k)` is section `k` (reparametrised
/// to `[0, 1]`); `v_k` are returned. Open curves and closed rings both work; sections should be oriented alike
/// and closed rings should start at corresponding seams.
pub fn loft(
    sections: &[NurbsCurve],
    degree_v: usize,
) -> Result<(NurbsSurface, Vec<f64>), NurbsError> {
    if sections.len() < 2 {
        return Err(NurbsError::TooFewPoints {
            count: sections.len(),
            needed: 2,
        });
    }
    if degree_v == 0 || degree_v > MAX_DEGREE {
        return Err(NurbsError::InvalidDegree {
            degree: degree_v,
            max: MAX_DEGREE,
        });
    }
    let cs = make_compatible(sections)?;
    let rational = cs.iter().any(NurbsCurve::is_rational);
    let count_u = cs[0].control_points().len();
    let k = cs.len();
    // Column i across the sections: control point i of every section.
    let cols: Vec<Vec<DVec3>> = (0..count_u)
        .map(|i| cs.iter().map(|c| c.control_points()[i]).collect())
        .collect();
    let tv = averaged_params(&cols, Parametrization::ChordLength)?;
    let q = degree_v.min(k - 1);
    let kv = averaging_knots(&tv, q);
    let sys = InterpolationSystem::new(&tv, q, &kv)?;
    let hom: Vec<Vec<DVec4>> = cs.iter().map(NurbsCurve::homogeneous_points).collect();
    let mut pw = vec![DVec4::ZERO; count_u * k];
    for i in 0..count_u {
        let xyz: Vec<DVec3> = hom.iter().map(|h| h[i].truncate()).collect();
        let sol = sys.solve(&xyz);
        let ws = if rational {
            let w: Vec<DVec3> = hom.iter().map(|h| DVec3::new(h[i].w, 0.0, 0.0)).collect();
            sys.solve(&w).into_iter().map(|v| v.x).collect()
        } else {
            vec![1.0; k]
        };
        for j in 0..k {
            if !(ws[j] > 0.0) {
                return Err(NurbsError::LoftWeight { index: i * k + j });
            }
            pw[i * k + j] = sol[j].extend(ws[j]);
        }
    }
    let (p, ku) = (cs[0].degree(), cs[0].knots().to_vec());
    let s = NurbsSurface::from_homogeneous(p, q, ku, kv, &pw, count_u, k, rational)?;
    Ok((s, tv))
}

/// Least-squares fit of a `count_u x count_v` sample grid (point `(i, j)` at `points[i * count_v + j]`) to
/// tolerance `tol`: every u line is fitted with one common u knot vector to `tol / 2` (adding knots where needed),
/// then every column of the resulting control points is fitted across v with one common v knot vector to
/// `tol / 2`. Because B-spline bases are a partition of unity, the surface then deviates at most about `tol` at
/// the samples; the deviation is measured, and the split is tightened (up to 4 times) if it is exceeded.
pub fn approximate_grid_to_tolerance(
    points: &[DVec3],
    count_u: usize,
    count_v: usize,
    degree_u: usize,
    degree_v: usize,
    tol: f64,
) -> Result<SurfaceFit, NurbsError> {
    check_grid(points, count_u, count_v)?;
    if !(tol.is_finite() && tol > 0.0) {
        return Err(NurbsError::InvalidTolerance { value: tol });
    }
    let (along_u, along_v) = grid_lines(points, count_u, count_v);
    let tu = averaged_params(&along_u, Parametrization::ChordLength)?;
    let tv = averaged_params(&along_v, Parametrization::ChordLength)?;
    let mut best: Option<SurfaceFit> = None;
    let mut part = 0.5 * tol;
    for _ in 0..5 {
        let params_u = vec![tu.clone(); count_v];
        let fu = fit_common_knots(&along_u, &params_u, degree_u, part)?;
        let nu = fu[0].curve.control_points().len();
        let ku = fu[0].curve.knots().to_vec();
        let p = fu[0].curve.degree();
        // Column i of the u-fits' control points, across v.
        let cols: Vec<Vec<DVec3>> = (0..nu)
            .map(|i| fu.iter().map(|f| f.curve.control_points()[i]).collect())
            .collect();
        let params_v = vec![tv.clone(); nu];
        let fv = fit_common_knots(&cols, &params_v, degree_v, part)?;
        let nv = fv[0].curve.control_points().len();
        let kv = fv[0].curve.knots().to_vec();
        let q = fv[0].curve.degree();
        let ctrl: Vec<DVec3> = fv
            .iter()
            .flat_map(|f| f.curve.control_points().iter().copied())
            .collect();
        let surface = NurbsSurface::new(p, q, ku, kv, ctrl, nu, nv, None)?;
        let mut max = 0.0f64;
        let mut sum = 0.0;
        for (i, &u) in tu.iter().enumerate() {
            for (j, &v) in tv.iter().enumerate() {
                let d = surface.point(u, v).distance(points[i * count_v + j]);
                max = max.max(d);
                sum += d;
            }
        }
        let fit = SurfaceFit {
            surface,
            params_u: tu.clone(),
            params_v: tv.clone(),
            max_deviation: max,
            mean_deviation: sum / points.len() as f64,
        };
        let done = max <= tol;
        if best
            .as_ref()
            .is_none_or(|b| fit.max_deviation < b.max_deviation)
        {
            best = Some(fit);
        }
        if done {
            break;
        }
        part *= 0.5;
    }
    best.ok_or(NurbsError::NoCurves)
}
