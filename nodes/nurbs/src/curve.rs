//! NURBS curves: construction, evaluation and derivatives (A3.2, A4.2), differential geometry, arc length,
//! knot insertion and refinement, degree elevation, reparametrisation, reversal and closest point.

use crate::basis::{MAXP1, basis_funs, binomial, ders_basis_funs, find_span};
use crate::knots::{
    self, from_homogeneous, to_homogeneous, validate_knots, validate_points, validate_weights,
};
use crate::{MAX_DEGREE, NurbsError};
use glam::{DVec3, DVec4};

/// A (rational) B-spline curve in 3D.
///
/// `knots` has `control_points.len() + degree + 1` entries; the parametric domain is
/// `[knots[degree], knots[control_points.len()]]`. `weights` is `None` for a non-rational curve, otherwise one
/// positive weight per control point. Fields are private so every curve stays valid; read them with the accessors.
#[derive(Debug, Clone, PartialEq)]
pub struct NurbsCurve {
    degree: usize,
    knots: Vec<f64>,
    control_points: Vec<DVec3>,
    weights: Option<Vec<f64>>,
}

/// Result of [`NurbsCurve::closest_point`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurvePoint {
    /// Curve parameter of the closest point.
    pub param: f64,
    /// The closest point on the curve.
    pub point: DVec3,
    /// Distance from the query point.
    pub distance: f64,
}

impl NurbsCurve {
    /// Builds a validated curve (see [`validate_knots`]; points finite; weights finite and positive).
    pub fn new(
        degree: usize,
        knots: Vec<f64>,
        control_points: Vec<DVec3>,
        weights: Option<Vec<f64>>,
    ) -> Result<Self, NurbsError> {
        validate_knots(&knots, degree, control_points.len())?;
        validate_points(&control_points)?;
        if let Some(w) = &weights {
            validate_weights(w, control_points.len())?;
        }
        Ok(Self {
            degree,
            knots,
            control_points,
            weights,
        })
    }

    /// Builds from homogeneous control points `(w x, w y, w z, w)`; `rational = false` drops the weights
    /// (they must then all be 1).
    pub(crate) fn from_homogeneous(
        degree: usize,
        knots: Vec<f64>,
        pw: &[DVec4],
        rational: bool,
    ) -> Result<Self, NurbsError> {
        let (pts, w) = from_homogeneous(pw, rational);
        Self::new(degree, knots, pts, w)
    }

    /// A degree-1 segment from `a` to `b` on the domain `[0, 1]`.
    pub fn line(a: DVec3, b: DVec3) -> Result<Self, NurbsError> {
        Self::new(1, vec![0.0, 0.0, 1.0, 1.0], vec![a, b], None)
    }

    /// A full circle as a rational quadratic with 9 control points (The NURBS Book §7.5) on the domain `[0, 1]`,
    /// starting at `center + radius * x_axis` and turning towards `y_axis`. The axes should be orthonormal.
    pub fn circle(
        center: DVec3,
        x_axis: DVec3,
        y_axis: DVec3,
        radius: f64,
    ) -> Result<Self, NurbsError> {
        let w = std::f64::consts::FRAC_1_SQRT_2;
        let dirs = [
            (1.0, 0.0),
            (1.0, 1.0),
            (0.0, 1.0),
            (-1.0, 1.0),
            (-1.0, 0.0),
            (-1.0, -1.0),
            (0.0, -1.0),
            (1.0, -1.0),
            (1.0, 0.0),
        ];
        let pts = dirs
            .iter()
            .map(|&(a, b)| center + radius * (a * x_axis + b * y_axis))
            .collect();
        let weights = (0..9).map(|i| if i % 2 == 0 { 1.0 } else { w }).collect();
        let knots = vec![
            0.0, 0.0, 0.0, 0.25, 0.25, 0.5, 0.5, 0.75, 0.75, 1.0, 1.0, 1.0,
        ];
        Self::new(2, knots, pts, Some(weights))
    }

    /// Polynomial degree.
    pub fn degree(&self) -> usize {
        self.degree
    }
    /// Knot vector.
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }
    /// Control points (Euclidean, not weighted).
    pub fn control_points(&self) -> &[DVec3] {
        &self.control_points
    }
    /// Weights, `None` for a non-rational curve.
    pub fn weights(&self) -> Option<&[f64]> {
        self.weights.as_deref()
    }
    /// True when the curve carries weights.
    pub fn is_rational(&self) -> bool {
        self.weights.is_some()
    }
    /// Takes the curve apart: `(degree, knots, control_points, weights)`.
    pub fn into_parts(self) -> (usize, Vec<f64>, Vec<DVec3>, Option<Vec<f64>>) {
        (self.degree, self.knots, self.control_points, self.weights)
    }
    /// Parametric domain `(start, end)`.
    pub fn domain(&self) -> (f64, f64) {
        (
            self.knots[self.degree],
            self.knots[self.control_points.len()],
        )
    }
    /// True when the knot vector is clamped (end knots repeated `degree + 1` times).
    pub fn is_clamped(&self) -> bool {
        knots::is_clamped(&self.knots, self.degree)
    }
    /// Homogeneous control points `(w x, w y, w z, w)`.
    pub fn homogeneous_points(&self) -> Vec<DVec4> {
        to_homogeneous(&self.control_points, self.weights.as_deref())
    }
    /// Weight of control point `i` (1 for non-rational curves).
    fn weight(&self, i: usize) -> f64 {
        self.weights.as_ref().map_or(1.0, |w| w[i])
    }

    /// Point at parameter `u` (clamped to the domain; NaN gives NaN).
    pub fn point(&self, u: f64) -> DVec3 {
        let p = self.degree;
        let n = self.control_points.len() - 1;
        let span = find_span(n, p, u, &self.knots);
        let (a, b) = self.domain();
        let u = u.clamp(a, b);
        let mut nb = [0.0; MAXP1];
        basis_funs(span, u, p, &self.knots, &mut nb);
        match &self.weights {
            None => {
                let mut c = DVec3::ZERO;
                for j in 0..=p {
                    c += nb[j] * self.control_points[span - p + j];
                }
                c
            }
            Some(w) => {
                let mut c = DVec4::ZERO;
                for j in 0..=p {
                    let i = span - p + j;
                    c += (nb[j] * w[i]) * self.control_points[i].extend(1.0);
                }
                c.truncate() / c.w
            }
        }
    }

    /// Point and derivatives up to `order`: element `k` is the `k`-th derivative `C^(k)(u)` (A3.2 and, for rational
    /// curves, A4.2). Derivatives at a knot are the right-hand ones (left-hand at the domain end).
    pub fn derivatives(&self, u: f64, order: usize) -> Vec<DVec3> {
        let p = self.degree;
        let n = self.control_points.len() - 1;
        let (a, b) = self.domain();
        let span = find_span(n, p, u, &self.knots);
        let u = u.clamp(a, b);
        let du = order.min(p);
        let nders = ders_basis_funs(span, u, p, du, &self.knots);
        let mut aders = vec![DVec4::ZERO; order + 1];
        for k in 0..=du {
            for j in 0..=p {
                let i = span - p + j;
                let w = self.weight(i);
                aders[k] += (nders[k][j] * w) * self.control_points[i].extend(1.0);
            }
        }
        if self.weights.is_none() {
            return aders.iter().map(|a| a.truncate()).collect();
        }
        let mut ck: Vec<DVec3> = Vec::with_capacity(order + 1);
        for k in 0..=order {
            let mut v = aders[k].truncate();
            for i in 1..=k {
                v -= binomial(k, i) * aders[i].w * ck[k - i];
            }
            ck.push(v / aders[0].w);
        }
        ck
    }

    /// Unit tangent at `u`, `None` where the first derivative vanishes.
    pub fn tangent(&self, u: f64) -> Option<DVec3> {
        let d = self.derivatives(u, 1);
        d[1].try_normalize()
    }

    /// Curvature `|C' x C''| / |C'|^3` at `u` (0 where the first derivative vanishes).
    pub fn curvature(&self, u: f64) -> f64 {
        let d = self.derivatives(u, 2);
        let s = d[1].length();
        if s == 0.0 {
            0.0
        } else {
            d[1].cross(d[2]).length() / (s * s * s)
        }
    }

    /// Radius of curvature `1 / curvature` (infinite on straight parts).
    pub fn curvature_radius(&self, u: f64) -> f64 {
        let k = self.curvature(u);
        if k == 0.0 { f64::INFINITY } else { 1.0 / k }
    }

    /// Distinct knot values inside and at the ends of the domain, sorted: the breakpoints of the piecewise curve.
    pub fn breakpoints(&self) -> Vec<f64> {
        let (a, b) = self.domain();
        let mut v = vec![a];
        for &k in &self.knots {
            if k > a && k < b && v.last().is_some_and(|&l| k > l) {
                v.push(k);
            }
        }
        v.push(b);
        v
    }

    fn speed(&self, u: f64) -> f64 {
        self.derivatives(u, 1)[1].length()
    }

    /// Arc length of the whole curve, by adaptive Simpson per knot span to absolute tolerance `tol`.
    pub fn length(&self, tol: f64) -> f64 {
        let (a, b) = self.domain();
        self.length_between(a, b, tol)
    }

    /// Arc length between parameters `u0 <= u1` (clamped to the domain) to absolute tolerance `tol`.
    pub fn length_between(&self, u0: f64, u1: f64, tol: f64) -> f64 {
        let (a, b) = self.domain();
        let (u0, u1) = (u0.clamp(a, b), u1.clamp(a, b));
        if !(u1 > u0) {
            return 0.0;
        }
        let tol = if tol.is_finite() && tol > 0.0 {
            tol
        } else {
            1e-9
        };
        let mut pts = vec![u0];
        for &k in &self.breakpoints() {
            if k > u0 && k < u1 {
                pts.push(k);
            }
        }
        pts.push(u1);
        let total = u1 - u0;
        let mut sum = 0.0;
        for w in pts.windows(2) {
            // Two starting halves per span so that a symmetric integrand cannot fool the first estimate.
            let m = 0.5 * (w[0] + w[1]);
            let t = tol * (w[1] - w[0]) / total * 0.5;
            sum += self.simpson(w[0], m, t) + self.simpson(m, w[1], t);
        }
        sum
    }

    fn simpson(&self, a: f64, b: f64, tol: f64) -> f64 {
        let fa = self.speed(a);
        let fb = self.speed(b);
        let m = 0.5 * (a + b);
        let fm = self.speed(m);
        let whole = (b - a) / 6.0 * (fa + 4.0 * fm + fb);
        self.simpson_rec(a, b, fa, fm, fb, whole, tol, 40)
    }

    #[allow(clippy::too_many_arguments)] // Recursive state of adaptive Simpson; grouping it would only obscure it.
    fn simpson_rec(
        &self,
        a: f64,
        b: f64,
        fa: f64,
        fm: f64,
        fb: f64,
        whole: f64,
        tol: f64,
        depth: u32,
    ) -> f64 {
        let m = 0.5 * (a + b);
        let lm = 0.5 * (a + m);
        let rm = 0.5 * (m + b);
        let flm = self.speed(lm);
        let frm = self.speed(rm);
        let left = (m - a) / 6.0 * (fa + 4.0 * flm + fm);
        let right = (b - m) / 6.0 * (fm + 4.0 * frm + fb);
        let delta = left + right - whole;
        if depth == 0 || delta.abs() <= 15.0 * tol {
            return left + right + delta / 15.0;
        }
        self.simpson_rec(a, m, fa, flm, fm, left, tol * 0.5, depth - 1)
            + self.simpson_rec(m, b, fm, frm, fb, right, tol * 0.5, depth - 1)
    }

    /// Parameter at arc length `s` from the domain start (clamped to `[0, length]`), to length tolerance `tol`:
    /// span lengths by adaptive Simpson, then safeguarded Newton (bisection fallback) inside the span.
    pub fn param_at_length(&self, s: f64, tol: f64) -> f64 {
        let (a, b) = self.domain();
        let tol = if tol.is_finite() && tol > 0.0 {
            tol
        } else {
            1e-9
        };
        if !(s > 0.0) {
            return a;
        }
        let bp = self.breakpoints();
        let nspan = (bp.len() - 1) as f64;
        let mut acc = 0.0;
        for w in bp.windows(2) {
            let l = self.length_between(w[0], w[1], tol / nspan);
            if acc + l >= s {
                return self.invert_in_span(w[0], w[1], s - acc, tol);
            }
            acc += l;
        }
        b
    }

    fn invert_in_span(&self, ua: f64, ub: f64, target: f64, tol: f64) -> f64 {
        let (mut lo, mut hi) = (ua, ub);
        let span_len = self.length_between(ua, ub, tol * 0.1);
        let mut u = if span_len > 0.0 {
            ua + (ub - ua) * (target / span_len).clamp(0.0, 1.0)
        } else {
            ua
        };
        for _ in 0..100 {
            let g = self.length_between(ua, u, tol * 0.1) - target;
            if g.abs() <= tol {
                return u;
            }
            if g > 0.0 {
                hi = u;
            } else {
                lo = u;
            }
            let sp = self.speed(u);
            let mut next = if sp > 0.0 { u - g / sp } else { f64::NAN };
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            if (hi - lo) <= f64::EPSILON * (ub - ua).abs().max(1.0) {
                return next;
            }
            u = next;
        }
        u
    }

    /// Inserts the knot `u` (strictly inside the domain) `times` times (A5.1). The shape is unchanged.
    pub fn insert_knot(&self, u: f64, times: usize) -> Result<Self, NurbsError> {
        let (a, b) = self.domain();
        if !(u > a && u < b) {
            return Err(NurbsError::InvalidParameter {
                value: u,
                start: a,
                end: b,
            });
        }
        if times == 0 {
            return Ok(self.clone());
        }
        let s = knots::multiplicity(&self.knots, u);
        if s + times > self.degree {
            return Err(NurbsError::InsertMultiplicity {
                value: u,
                multiplicity: s + times,
                max: self.degree,
            });
        }
        let (uq, qw) = knots::insert_knot(
            self.degree,
            &self.knots,
            &self.homogeneous_points(),
            u,
            times,
        );
        Self::from_homogeneous(self.degree, uq, &qw, self.is_rational())
    }

    /// The two pieces of the curve on `[a, u]` and `[u, b]` (`u` strictly inside the domain), by inserting `u` up
    /// to full multiplicity. Each piece is the curve itself restricted, exactly.
    pub fn split_at(&self, u: f64) -> Result<(Self, Self), NurbsError> {
        let p = self.degree;
        let s = knots::multiplicity(&self.knots, u);
        let c = self.insert_knot(u, p.saturating_sub(s))?;
        let Some(k) = c.knots.iter().position(|&x| x == u) else {
            return Err(NurbsError::InvalidParameter {
                value: u,
                start: self.domain().0,
                end: self.domain().1,
            });
        };
        let pw = c.homogeneous_points();
        let mut left_knots = c.knots[..k + p].to_vec();
        left_knots.push(u);
        let mut right_knots = vec![u];
        right_knots.extend_from_slice(&c.knots[k..]);
        let rational = c.is_rational();
        let left = Self::from_homogeneous(p, left_knots, &pw[..k], rational)?;
        let right = Self::from_homogeneous(p, right_knots, &pw[k - 1..], rational)?;
        Ok((left, right))
    }

    /// Inserts all values of `x` (any order, each strictly inside the domain) at once (A5.4). Resulting interior
    /// multiplicities must stay at most `degree`.
    pub fn refine_knots(&self, x: &[f64]) -> Result<Self, NurbsError> {
        let x = check_refinement(&self.knots, self.degree, self.domain(), x)?;
        if x.is_empty() {
            return Ok(self.clone());
        }
        let (ub, qw) =
            knots::refine_knots(self.degree, &self.knots, &self.homogeneous_points(), &x);
        Self::from_homogeneous(self.degree, ub, &qw, self.is_rational())
    }

    /// Raises the degree by `t` without changing the shape (A5.9). Needs a clamped knot vector.
    pub fn elevate_degree(&self, t: usize) -> Result<Self, NurbsError> {
        if t == 0 {
            return Ok(self.clone());
        }
        let ph = self.degree + t;
        if ph > MAX_DEGREE {
            return Err(NurbsError::InvalidDegree {
                degree: ph,
                max: MAX_DEGREE,
            });
        }
        if !self.is_clamped() {
            return Err(NurbsError::NotClamped);
        }
        let (uh, qw) =
            knots::elevate_degree(self.degree, &self.knots, &self.homogeneous_points(), t);
        Self::from_homogeneous(ph, uh, &qw, self.is_rational())
    }

    /// The same curve with its domain mapped linearly onto `[a, b]` (`a < b`, both finite).
    pub fn reparametrize(&self, a: f64, b: f64) -> Result<Self, NurbsError> {
        let (s, e) = self.domain();
        let knots = remap_knots(&self.knots, (s, e), a, b)?;
        Self::new(
            self.degree,
            knots,
            self.control_points.clone(),
            self.weights.clone(),
        )
    }

    /// The same curve traversed backwards on the same domain: `reversed().point(a + b - u) == point(u)`.
    pub fn reversed(&self) -> Self {
        let (a, b) = self.domain();
        let knots = self.knots.iter().rev().map(|&k| a + b - k).collect();
        let mut pts = self.control_points.clone();
        pts.reverse();
        let weights = self.weights.clone().map(|mut w| {
            w.reverse();
            w
        });
        Self {
            degree: self.degree,
            knots,
            control_points: pts,
            weights,
        }
    }

    /// Closest point on the curve to `q`: the curve is sampled per knot span (`2 degree + 2` samples); around the best
    /// sample of each span and the 8 best local minima of the samples, a golden-section search followed by Newton
    /// steps on
    /// `C'(u) . (C(u) - q) = 0` refines the parameter; the best candidate (ends included) wins.
    pub fn closest_point(&self, q: DVec3) -> CurvePoint {
        let bp = self.breakpoints();
        let per_span = 2 * self.degree + 2;
        let mut samples: Vec<(f64, f64)> = Vec::with_capacity((bp.len() - 1) * per_span + 1);
        for w in bp.windows(2) {
            for i in 0..per_span {
                let u = w[0] + (w[1] - w[0]) * i as f64 / per_span as f64;
                samples.push((u, self.point(u).distance_squared(q)));
            }
        }
        let (a, b) = self.domain();
        samples.push((b, self.point(b).distance_squared(q)));
        // Seeds with their brackets: the best sample of every knot span (bracketed inside the span, as the curve
        // may turn sharply at a knot) and the 8 best local minima of all samples.
        let mut seeds: Vec<(usize, usize, usize)> = Vec::new();
        for sp in 0..bp.len() - 1 {
            let (i0, i1) = (sp * per_span, (sp + 1) * per_span);
            let best = (i0..=i1)
                .min_by(|&i, &j| samples[i].1.total_cmp(&samples[j].1))
                .unwrap_or(i0);
            seeds.push((best, best.saturating_sub(1).max(i0), (best + 1).min(i1)));
        }
        let mut minima: Vec<usize> = (0..samples.len())
            .filter(|&i| {
                let d = samples[i].1;
                (i == 0 || samples[i - 1].1 >= d)
                    && (i + 1 == samples.len() || samples[i + 1].1 >= d)
            })
            .collect();
        minima.sort_by(|&i, &j| samples[i].1.total_cmp(&samples[j].1));
        minima.truncate(8);
        seeds.extend(
            minima
                .iter()
                .map(|&i| (i, i.saturating_sub(1), (i + 1).min(samples.len() - 1))),
        );
        let mut best = CurvePoint {
            param: a,
            point: self.point(a),
            distance: f64::INFINITY,
        };
        let consider = |u: f64, best: &mut CurvePoint| {
            let p = self.point(u);
            let d = p.distance(q);
            if d < best.distance {
                *best = CurvePoint {
                    param: u,
                    point: p,
                    distance: d,
                };
            }
        };
        consider(a, &mut best);
        consider(b, &mut best);
        for &(si, ilo, ihi) in &seeds {
            let (lo, hi) = (samples[ilo].0, samples[ihi].0);
            // Golden-section search on the bracket around the seed, then Newton polish.
            let dist = |u: f64| self.point(u).distance_squared(q);
            let g = 0.5 * (5f64.sqrt() - 1.0);
            let (mut lo, mut hi) = (lo, hi);
            let mut x1 = hi - g * (hi - lo);
            let mut x2 = lo + g * (hi - lo);
            let (mut f1, mut f2) = (dist(x1), dist(x2));
            for _ in 0..40 {
                if f1 <= f2 {
                    hi = x2;
                    x2 = x1;
                    f2 = f1;
                    x1 = hi - g * (hi - lo);
                    f1 = dist(x1);
                } else {
                    lo = x1;
                    x1 = x2;
                    f1 = f2;
                    x2 = lo + g * (hi - lo);
                    f2 = dist(x2);
                }
            }
            let mut u = 0.5 * (lo + hi);
            for _ in 0..8 {
                let d = self.derivatives(u, 2);
                let r = d[0] - q;
                let fp = d[2].dot(r) + d[1].length_squared();
                if !(fp > 0.0 && fp.is_finite()) {
                    break;
                }
                let next = (u - d[1].dot(r) / fp).clamp(a, b);
                if dist(next) >= dist(u) {
                    break;
                }
                u = next;
            }
            consider(u, &mut best);
            consider(samples[si].0, &mut best);
        }
        best
    }
}

/// Maps a knot vector linearly so that `domain` becomes `[a, b]`.
pub(crate) fn remap_knots(
    knots: &[f64],
    domain: (f64, f64),
    a: f64,
    b: f64,
) -> Result<Vec<f64>, NurbsError> {
    if !(a.is_finite() && b.is_finite() && a < b) {
        return Err(NurbsError::InvalidParameter {
            value: b,
            start: a,
            end: b,
        });
    }
    let (s, e) = domain;
    let scale = (b - a) / (e - s);
    let mut out: Vec<f64> = knots.iter().map(|&k| a + (k - s) * scale).collect();
    // Pin the domain ends exactly despite rounding.
    for k in out.iter_mut().zip(knots) {
        if *k.1 == s {
            *k.0 = a;
        } else if *k.1 == e {
            *k.0 = b;
        }
    }
    Ok(out)
}

/// Sorts and checks knots to insert: strictly inside the domain, finite, resulting interior multiplicity <= degree.
pub(crate) fn check_refinement(
    knots: &[f64],
    degree: usize,
    (a, b): (f64, f64),
    x: &[f64],
) -> Result<Vec<f64>, NurbsError> {
    let mut x = x.to_vec();
    for &v in &x {
        if !(v > a && v < b) {
            return Err(NurbsError::InvalidParameter {
                value: v,
                start: a,
                end: b,
            });
        }
    }
    x.sort_by(f64::total_cmp);
    let mut i = 0;
    while i < x.len() {
        let v = x[i];
        let run = x[i..].iter().take_while(|&&y| y == v).count();
        let total = run + knots::multiplicity(knots, v);
        if total > degree {
            return Err(NurbsError::InsertMultiplicity {
                value: v,
                multiplicity: total,
                max: degree,
            });
        }
        i += run;
    }
    Ok(x)
}
