//! Curve fitting (The NURBS Book ch. 9): data parametrisation (chord length, centripetal), averaging knots,
//! global interpolation (A9.1) and least-squares approximation with end-point interpolation (§9.4.1, eq. 9.63–9.68),
//! both solved with banded LU; approximation to a tolerance by knot insertion where the deviation is too large;
//! and fitting many point sets (sections) to one common knot vector so that they loft without knot explosion.

use crate::banded::BandedMatrix;
use crate::basis::{MAXP1, basis_funs, find_span};
use crate::knots::validate_points;
use crate::{MAX_DEGREE, NurbsCurve, NurbsError};
use glam::DVec3;

/// How data points get their parameters in `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Parametrization {
    /// Proportional to cumulative chord length (eq. 9.5). Default.
    #[default]
    ChordLength,
    /// Proportional to the cumulative square root of chord length (eq. 9.6); better on sharp turns.
    Centripetal,
    /// Equally spaced.
    Uniform,
}

/// A fitted curve with the data parameters and its deviations `|C(t_k) - Q_k|` at those parameters (an upper
/// bound of the distance from each data point to the curve).
#[derive(Debug, Clone, PartialEq)]
pub struct CurveFit {
    /// The fitted curve, domain `[0, 1]`.
    pub curve: NurbsCurve,
    /// Parameter of each data point.
    pub params: Vec<f64>,
    /// Largest deviation.
    pub max_deviation: f64,
    /// Mean deviation.
    pub mean_deviation: f64,
}

fn check_degree(degree: usize) -> Result<(), NurbsError> {
    if degree == 0 || degree > MAX_DEGREE {
        return Err(NurbsError::InvalidDegree {
            degree,
            max: MAX_DEGREE,
        });
    }
    Ok(())
}

fn check_tolerance(tol: f64) -> Result<(), NurbsError> {
    if tol.is_finite() && tol > 0.0 {
        Ok(())
    } else {
        Err(NurbsError::InvalidTolerance { value: tol })
    }
}

/// Parameters in `[0, 1]` for the points (first 0, last 1). Fails on non-finite points, fewer than 2 points, or
/// two consecutive coincident points (which would get equal parameters).
pub fn parametrize(points: &[DVec3], method: Parametrization) -> Result<Vec<f64>, NurbsError> {
    validate_points(points)?;
    if points.len() < 2 {
        return Err(NurbsError::TooFewPoints {
            count: points.len(),
            needed: 2,
        });
    }
    let mut t = Vec::with_capacity(points.len());
    t.push(0.0);
    let mut acc = 0.0;
    for (i, w) in points.windows(2).enumerate() {
        let d = w[0].distance(w[1]);
        if d == 0.0 {
            return Err(NurbsError::CoincidentPoints { index: i });
        }
        acc += match method {
            Parametrization::ChordLength => d,
            Parametrization::Centripetal => d.sqrt(),
            Parametrization::Uniform => 1.0,
        };
        t.push(acc);
    }
    for v in &mut t {
        *v /= acc;
    }
    if let Some(l) = t.last_mut() {
        *l = 1.0;
    }
    Ok(t)
}

/// Clamped knot vector by averaging `degree` consecutive parameters (eq. 9.8), for `params.len()` control points.
pub fn averaging_knots(params: &[f64], degree: usize) -> Vec<f64> {
    let n = params.len() - 1;
    let p = degree;
    let mut k = vec![0.0; p + 1];
    for j in 1..=n.saturating_sub(p) {
        let s: f64 = params[j..j + p].iter().sum();
        k.push(s / p as f64);
    }
    k.extend(std::iter::repeat_n(1.0, p + 1));
    k
}

/// Clamped knot vector for a least-squares fit with `count` control points to data with parameters `params`
/// (eq. 9.68/9.69: every knot span receives data).
pub fn approximation_knots(params: &[f64], degree: usize, count: usize) -> Vec<f64> {
    let m = params.len() - 1;
    let n = count - 1;
    let p = degree;
    let d = (m + 1) as f64 / (n - p + 1) as f64;
    let mut k = vec![0.0; p + 1];
    for j in 1..=(n - p) {
        let jd = j as f64 * d;
        let i = (jd.floor() as usize).clamp(1, m);
        let alpha = jd - i as f64;
        k.push((1.0 - alpha) * params[i - 1] + alpha * params[i]);
    }
    k.extend(std::iter::repeat_n(1.0, p + 1));
    k
}

/// The factored collocation matrix of global interpolation (A9.1): solve it for many right-hand sides sharing
/// parameters and knots (surface interpolation does).
#[derive(Debug, Clone)]
pub struct InterpolationSystem {
    matrix: BandedMatrix,
}

impl InterpolationSystem {
    /// Builds and factors the `(n+1) x (n+1)` banded matrix `N_j(t_k)` for a clamped knot vector.
    pub fn new(params: &[f64], degree: usize, knots: &[f64]) -> Result<Self, NurbsError> {
        let n = params.len() - 1;
        let p = degree;
        let mut rows = Vec::with_capacity(n + 1);
        let (mut kl, mut ku) = (0usize, 0usize);
        for (k, &t) in params.iter().enumerate() {
            let span = find_span(n, p, t, knots);
            let mut nb = [0.0; MAXP1];
            basis_funs(span, t, p, knots, &mut nb);
            kl = kl.max(k.saturating_sub(span - p));
            ku = ku.max(span.saturating_sub(k));
            rows.push((span, nb));
        }
        let mut m = BandedMatrix::zeros(n + 1, kl, ku);
        for (k, (span, nb)) in rows.iter().enumerate() {
            for j in 0..=p {
                if nb[j] != 0.0 {
                    m.add(k, span - p + j, nb[j]);
                }
            }
        }
        m.factor()?;
        Ok(Self { matrix: m })
    }

    /// Control points through `points` (one per parameter).
    pub fn solve(&self, points: &[DVec3]) -> Vec<DVec3> {
        let mut b = points.to_vec();
        self.matrix.solve_in_place(&mut b);
        b
    }
}

/// Global interpolation (A9.1) of `points` with a curve of degree `min(degree, points.len() - 1)`, parameters by
/// `method` and averaging knots. Open curves through closed point loops (first = last point) work.
pub fn interpolate(
    points: &[DVec3],
    degree: usize,
    method: Parametrization,
) -> Result<NurbsCurve, NurbsError> {
    check_degree(degree)?;
    let params = parametrize(points, method)?;
    interpolate_with_params(points, &params, degree)
}

/// Global interpolation with given parameters (strictly increasing, first 0, last 1).
pub fn interpolate_with_params(
    points: &[DVec3],
    params: &[f64],
    degree: usize,
) -> Result<NurbsCurve, NurbsError> {
    check_degree(degree)?;
    validate_points(points)?;
    if points.len() < 2 || params.len() != points.len() {
        return Err(NurbsError::TooFewPoints {
            count: points.len().min(params.len()),
            needed: 2,
        });
    }
    let p = degree.min(points.len() - 1);
    let knots = averaging_knots(params, p);
    let sys = InterpolationSystem::new(params, p, &knots)?;
    NurbsCurve::new(p, knots, sys.solve(points), None)
}

/// Schoenberg–Whitney check for the interior least-squares problem: every interior control point `i` (1..n-1)
/// can be matched to its own interior data parameter with `knots[i] < t < knots[i+p+1]`.
fn schoenberg_whitney(params: &[f64], degree: usize, knots: &[f64], count: usize) -> bool {
    let m = params.len() - 1;
    let mut k = 1;
    for i in 1..count.saturating_sub(1) {
        while k < m && !(params[k] > knots[i]) {
            k += 1;
        }
        if k >= m || !(params[k] < knots[i + degree + 1]) {
            return false;
        }
        k += 1;
    }
    true
}

/// The factored normal equations `(N^T N) P = R` of least squares with interpolated end points (§9.4.1). The
/// normal matrix is banded with bandwidth `p`.
#[derive(Debug, Clone)]
pub struct LeastSquaresSystem {
    matrix: Option<BandedMatrix>,
    basis: Vec<(usize, [f64; MAXP1])>,
    degree: usize,
    count: usize,
}

impl LeastSquaresSystem {
    /// Builds and factors the system for `count` control points, data parameters `params` (first 0, last 1,
    /// non-decreasing) and a clamped knot vector. Fails when the data do not determine the control points.
    pub fn new(
        params: &[f64],
        degree: usize,
        knots: &[f64],
        count: usize,
    ) -> Result<Self, NurbsError> {
        let p = degree;
        let n = count - 1;
        let m = params.len() - 1;
        if count < 2 || m < n {
            return Err(NurbsError::TooFewPoints {
                count: params.len(),
                needed: count,
            });
        }
        if !schoenberg_whitney(params, p, knots, count) {
            return Err(NurbsError::SingularSystem { row: 0 });
        }
        let basis: Vec<(usize, [f64; MAXP1])> = params
            .iter()
            .map(|&t| {
                let span = find_span(n, p, t, knots);
                let mut nb = [0.0; MAXP1];
                basis_funs(span, t, p, knots, &mut nb);
                (span, nb)
            })
            .collect();
        let matrix = if n >= 2 {
            let mut mat = BandedMatrix::zeros(n - 1, p, p);
            for (span, nb) in &basis[1..m] {
                for a in 0..=p {
                    let ia = span - p + a;
                    if ia == 0 || ia == n || nb[a] == 0.0 {
                        continue;
                    }
                    for b in 0..=p {
                        let ib = span - p + b;
                        if ib == 0 || ib == n {
                            continue;
                        }
                        mat.add(ia - 1, ib - 1, nb[a] * nb[b]);
                    }
                }
            }
            mat.factor()?;
            Some(mat)
        } else {
            None
        };
        Ok(Self {
            matrix,
            basis,
            degree,
            count,
        })
    }

    /// Control points fitting `points` (one per parameter); first and last equal the first and last point.
    pub fn solve(&self, points: &[DVec3]) -> Vec<DVec3> {
        let p = self.degree;
        let n = self.count - 1;
        let m = points.len().min(self.basis.len()) - 1;
        let (q0, qm) = (points[0], points[m]);
        let mut ctrl = vec![DVec3::ZERO; n + 1];
        ctrl[0] = q0;
        ctrl[n] = qm;
        if let Some(mat) = &self.matrix {
            let mut rhs = vec![DVec3::ZERO; n - 1];
            for k in 1..m {
                let (span, nb) = &self.basis[k];
                let mut r = points[k];
                for a in 0..=p {
                    let i = span - p + a;
                    if i == 0 {
                        r -= nb[a] * q0;
                    } else if i == n {
                        r -= nb[a] * qm;
                    }
                }
                for a in 0..=p {
                    let i = span - p + a;
                    if i != 0 && i != n {
                        rhs[i - 1] += nb[a] * r;
                    }
                }
            }
            mat.solve_in_place(&mut rhs);
            ctrl[1..n].copy_from_slice(&rhs);
        }
        ctrl
    }
}

fn deviations(curve: &NurbsCurve, points: &[DVec3], params: &[f64]) -> (f64, f64, Vec<f64>) {
    let dev: Vec<f64> = points
        .iter()
        .zip(params)
        .map(|(q, &t)| curve.point(t).distance(*q))
        .collect();
    let max = dev.iter().copied().fold(0.0, f64::max);
    let mean = dev.iter().sum::<f64>() / dev.len().max(1) as f64;
    (max, mean, dev)
}

fn make_fit(curve: NurbsCurve, points: &[DVec3], params: Vec<f64>) -> CurveFit {
    let (max_deviation, mean_deviation, _) = deviations(&curve, points, &params);
    CurveFit {
        curve,
        params,
        max_deviation,
        mean_deviation,
    }
}

/// Least-squares approximation (§9.4.1) of `points` by a curve of degree `degree` with `count` control points,
/// interpolating the first and last point; knots by eq. 9.68. `count >= points.len()` interpolates instead.
pub fn approximate(
    points: &[DVec3],
    degree: usize,
    count: usize,
    method: Parametrization,
) -> Result<CurveFit, NurbsError> {
    check_degree(degree)?;
    let params = parametrize(points, method)?;
    let p = degree.min(points.len() - 1);
    let count = count.max(p + 1);
    if count >= points.len() {
        let curve = interpolate_with_params(points, &params, p)?;
        return Ok(make_fit(curve, points, params));
    }
    let knots = approximation_knots(&params, p, count);
    let sys = LeastSquaresSystem::new(&params, p, &knots, count)?;
    let curve = NurbsCurve::new(p, knots, sys.solve(points), None)?;
    Ok(make_fit(curve, points, params))
}

/// Removes consecutive exact duplicates (they carry no shape and would get equal parameters).
fn dedup(points: &[DVec3]) -> Vec<DVec3> {
    let mut v: Vec<DVec3> = Vec::with_capacity(points.len());
    for &p in points {
        if v.last() != Some(&p) {
            v.push(p);
        }
    }
    v
}

/// New interior knots: the median data parameter of every knot span that holds a point deviating more than `tol`
/// (or the span midpoint when that would coincide with a knot).
fn split_knots(knots: &[f64], degree: usize, sets: &[(&[f64], Vec<f64>)], tol: f64) -> Vec<f64> {
    let bp: Vec<f64> = {
        let mut v: Vec<f64> = knots[degree..knots.len() - degree].to_vec();
        v.dedup();
        v
    };
    let mut bad = vec![false; bp.len() - 1];
    let mut in_span: Vec<Vec<f64>> = vec![Vec::new(); bp.len() - 1];
    for (params, dev) in sets {
        let mut s = 0;
        for (&t, &d) in params.iter().zip(dev) {
            while s + 2 < bp.len() && t >= bp[s + 1] {
                s += 1;
            }
            in_span[s].push(t);
            if d > tol {
                bad[s] = true;
            }
        }
    }
    let mut out = Vec::new();
    for (s, ts) in in_span.iter_mut().enumerate() {
        if !bad[s] {
            continue;
        }
        let (a, b) = (bp[s], bp[s + 1]);
        ts.sort_by(f64::total_cmp);
        let med = ts.get(ts.len() / 2).copied().unwrap_or(0.5 * (a + b));
        let k = if med > a && med < b {
            med
        } else {
            0.5 * (a + b)
        };
        if k > a && k < b {
            out.push(k);
        }
    }
    out
}

fn merge_knots(knots: &[f64], add: &[f64]) -> Vec<f64> {
    let mut k = knots.to_vec();
    k.extend_from_slice(add);
    k.sort_by(f64::total_cmp);
    k
}

/// Least-squares approximation to a tolerance: starts with `degree + 1` control points and inserts a knot (at the
/// median data parameter) in every span where a deviation exceeds `tol`, until the maximum deviation is at most
/// `tol`; when the control-point count would reach the data count it interpolates (deviation 0).
/// Consecutive duplicate points are dropped first.
pub fn approximate_to_tolerance(
    points: &[DVec3],
    degree: usize,
    tol: f64,
    method: Parametrization,
) -> Result<CurveFit, NurbsError> {
    check_degree(degree)?;
    check_tolerance(tol)?;
    let pts = dedup(points);
    let params = parametrize(&pts, method)?;
    let p = degree.min(pts.len() - 1);
    let mut count = p + 1;
    let mut knots = approximation_knots(&params, p, count);
    loop {
        if count >= pts.len() {
            let curve = interpolate_with_params(&pts, &params, p)?;
            return Ok(make_fit(curve, &pts, params));
        }
        let sys = match LeastSquaresSystem::new(&params, p, &knots, count) {
            Ok(s) => s,
            Err(_) => {
                knots = approximation_knots(&params, p, count);
                LeastSquaresSystem::new(&params, p, &knots, count)?
            }
        };
        let curve = NurbsCurve::new(p, knots.clone(), sys.solve(&pts), None)?;
        let (max, mean, dev) = deviations(&curve, &pts, &params);
        if max <= tol {
            return Ok(CurveFit {
                curve,
                params,
                max_deviation: max,
                mean_deviation: mean,
            });
        }
        let add = split_knots(&knots, p, &[(&params, dev)], tol);
        if add.is_empty() {
            count = (count * 2).min(pts.len());
            knots = approximation_knots(&params, p, count.min(pts.len() - 1).max(p + 1));
        } else {
            count += add.len();
            knots = merge_knots(&knots, &add);
        }
    }
}

/// Fits every point set (e.g. the profiles of a series of sections) to a tolerance with **one common knot vector**
/// and degree, so the curves are compatible for lofting as they are. Each set gets its own parameters by `method`;
/// knots are inserted where any set deviates more than `tol`. If the control-point count would exceed the
/// smallest set's point count, the last fit is returned even if some deviation exceeds `tol` (check the reports).
pub fn approximate_sections_to_tolerance(
    sets: &[Vec<DVec3>],
    degree: usize,
    tol: f64,
    method: Parametrization,
) -> Result<Vec<CurveFit>, NurbsError> {
    check_degree(degree)?;
    check_tolerance(tol)?;
    if sets.is_empty() {
        return Err(NurbsError::NoCurves);
    }
    let pts: Vec<Vec<DVec3>> = sets.iter().map(|s| dedup(s)).collect();
    let params: Vec<Vec<f64>> = pts
        .iter()
        .map(|s| parametrize(s, method))
        .collect::<Result<_, _>>()?;
    fit_common_knots(&pts, &params, degree, tol)
}

/// Core of [`approximate_sections_to_tolerance`] with given parameters (each set: first 0, last 1, increasing).
pub(crate) fn fit_common_knots(
    pts: &[Vec<DVec3>],
    params: &[Vec<f64>],
    degree: usize,
    tol: f64,
) -> Result<Vec<CurveFit>, NurbsError> {
    let min_len = pts.iter().map(Vec::len).min().unwrap_or(0);
    if min_len < 2 {
        return Err(NurbsError::TooFewPoints {
            count: min_len,
            needed: 2,
        });
    }
    let p = degree.min(min_len - 1);
    // Pooled parameters for the fallback knot placement.
    let mut pooled: Vec<f64> = params.iter().flatten().copied().collect();
    pooled.sort_by(f64::total_cmp);
    let mut count = p + 1;
    let mut knots = approximation_knots(&pooled, p, count);
    loop {
        let mut fits = Vec::with_capacity(pts.len());
        let mut devs = Vec::with_capacity(pts.len());
        let mut solved = true;
        for (q, t) in pts.iter().zip(params) {
            let Ok(sys) = LeastSquaresSystem::new(t, p, &knots, count) else {
                solved = false;
                break;
            };
            let curve = NurbsCurve::new(p, knots.clone(), sys.solve(q), None)?;
            let (max, mean, dev) = deviations(&curve, q, t);
            fits.push(CurveFit {
                curve,
                params: t.clone(),
                max_deviation: max,
                mean_deviation: mean,
            });
            devs.push(dev);
        }
        if !solved {
            // The inserted knots left a set without data in some span: fall back to pooled knot placement.
            let fallback = approximation_knots(&pooled, p, count);
            if fallback == knots {
                return Err(NurbsError::SingularSystem { row: 0 });
            }
            knots = fallback;
            continue;
        }
        if fits.iter().all(|f| f.max_deviation <= tol) || count >= min_len {
            return Ok(fits);
        }
        let sets: Vec<(&[f64], Vec<f64>)> = params.iter().map(Vec::as_slice).zip(devs).collect();
        let add = split_knots(&knots, p, &sets, tol);
        if add.is_empty() || count + add.len() > min_len {
            count = (count * 2).min(min_len);
            knots = approximation_knots(&pooled, p, count);
        } else {
            count += add.len();
            knots = merge_knots(&knots, &add);
        }
    }
}
