//! NURBS surfaces: construction, evaluation and partial derivatives (A3.5/A3.6, rational A4.4), normals,
//! knot insertion/refinement and degree elevation in u or v, and simple constructors (extrusion, bilinear patch).

use crate::basis::{MAXP1, basis_funs, binomial, ders_basis_funs, find_span};
use crate::curve::check_refinement;
use crate::knots::{
    self, from_homogeneous, to_homogeneous, validate_knots, validate_points, validate_weights,
};
use crate::{MAX_DEGREE, NurbsCurve, NurbsError};
use glam::{DVec3, DVec4};

/// A (rational) tensor-product B-spline surface.
///
/// Control points form a `count_u x count_v` grid stored row-major with the **u index major**: the point with
/// u index `i` (0..count_u) and v index `j` (0..count_v) is `control_points[i * count_v + j]` (the layout of
/// geomdl's flat `ctrlpts` and of STEP's `B_SPLINE_SURFACE` control lists). `knots_u` has `count_u + degree_u + 1`
/// entries and `knots_v` has `count_v + degree_v + 1`. `weights`, when present, uses the same layout.
#[derive(Debug, Clone, PartialEq)]
pub struct NurbsSurface {
    degree_u: usize,
    degree_v: usize,
    knots_u: Vec<f64>,
    knots_v: Vec<f64>,
    control_points: Vec<DVec3>,
    count_u: usize,
    count_v: usize,
    weights: Option<Vec<f64>>,
}

impl NurbsSurface {
    /// Builds a validated surface (knot vectors as for curves, grid size `count_u * count_v`, finite points,
    /// positive weights).
    #[allow(clippy::too_many_arguments)] // Mirrors the STEP/IFC entity fields one to one.
    pub fn new(
        degree_u: usize,
        degree_v: usize,
        knots_u: Vec<f64>,
        knots_v: Vec<f64>,
        control_points: Vec<DVec3>,
        count_u: usize,
        count_v: usize,
        weights: Option<Vec<f64>>,
    ) -> Result<Self, NurbsError> {
        let found = control_points.len();
        if count_u.checked_mul(count_v) != Some(found) {
            return Err(NurbsError::GridSize {
                count_u,
                count_v,
                found,
            });
        }
        validate_knots(&knots_u, degree_u, count_u)?;
        validate_knots(&knots_v, degree_v, count_v)?;
        validate_points(&control_points)?;
        if let Some(w) = &weights {
            validate_weights(w, found)?;
        }
        Ok(Self {
            degree_u,
            degree_v,
            knots_u,
            knots_v,
            control_points,
            count_u,
            count_v,
            weights,
        })
    }

    #[allow(clippy::too_many_arguments)] // Same fields as `new`, homogeneous points.
    pub(crate) fn from_homogeneous(
        degree_u: usize,
        degree_v: usize,
        knots_u: Vec<f64>,
        knots_v: Vec<f64>,
        pw: &[DVec4],
        count_u: usize,
        count_v: usize,
        rational: bool,
    ) -> Result<Self, NurbsError> {
        let (pts, w) = from_homogeneous(pw, rational);
        Self::new(
            degree_u, degree_v, knots_u, knots_v, pts, count_u, count_v, w,
        )
    }

    /// Degree in u.
    pub fn degree_u(&self) -> usize {
        self.degree_u
    }
    /// Degree in v.
    pub fn degree_v(&self) -> usize {
        self.degree_v
    }
    /// Knot vector in u.
    pub fn knots_u(&self) -> &[f64] {
        &self.knots_u
    }
    /// Knot vector in v.
    pub fn knots_v(&self) -> &[f64] {
        &self.knots_v
    }
    /// Control points, `[i * count_v + j]` for u index `i`, v index `j`.
    pub fn control_points(&self) -> &[DVec3] {
        &self.control_points
    }
    /// Number of control points in u.
    pub fn count_u(&self) -> usize {
        self.count_u
    }
    /// Number of control points in v.
    pub fn count_v(&self) -> usize {
        self.count_v
    }
    /// Weights in the control point layout, `None` when non-rational.
    pub fn weights(&self) -> Option<&[f64]> {
        self.weights.as_deref()
    }
    /// True when the surface carries weights.
    pub fn is_rational(&self) -> bool {
        self.weights.is_some()
    }
    /// Control point with u index `i` and v index `j`, `None` out of range.
    pub fn control_point(&self, i: usize, j: usize) -> Option<DVec3> {
        (i < self.count_u && j < self.count_v).then(|| self.control_points[i * self.count_v + j])
    }
    /// Domain in u.
    pub fn domain_u(&self) -> (f64, f64) {
        (self.knots_u[self.degree_u], self.knots_u[self.count_u])
    }
    /// Domain in v.
    pub fn domain_v(&self) -> (f64, f64) {
        (self.knots_v[self.degree_v], self.knots_v[self.count_v])
    }
    /// Homogeneous control points in the control point layout.
    pub fn homogeneous_points(&self) -> Vec<DVec4> {
        to_homogeneous(&self.control_points, self.weights.as_deref())
    }

    /// Point at `(u, v)` (clamped to the domain).
    pub fn point(&self, u: f64, v: f64) -> DVec3 {
        let (p, q) = (self.degree_u, self.degree_v);
        let su = find_span(self.count_u - 1, p, u, &self.knots_u);
        let sv = find_span(self.count_v - 1, q, v, &self.knots_v);
        let (u0, u1) = self.domain_u();
        let (v0, v1) = self.domain_v();
        let mut nu = [0.0; MAXP1];
        let mut nv = [0.0; MAXP1];
        basis_funs(su, u.clamp(u0, u1), p, &self.knots_u, &mut nu);
        basis_funs(sv, v.clamp(v0, v1), q, &self.knots_v, &mut nv);
        let mut s = DVec4::ZERO;
        for (k, &bu) in nu.iter().enumerate().take(p + 1) {
            let row = (su - p + k) * self.count_v + sv - q;
            let mut t = DVec4::ZERO;
            for (l, &bv) in nv.iter().enumerate().take(q + 1) {
                let idx = row + l;
                let w = self.weights.as_ref().map_or(1.0, |w| w[idx]);
                t += (bv * w) * self.control_points[idx].extend(1.0);
            }
            s += bu * t;
        }
        s.truncate() / s.w
    }

    /// Partial derivatives up to total order `order`: `d[k][l] = d^(k+l) S / du^k dv^l` for `k + l <= order`
    /// (entries with `k + l > order` are zero). A3.6 on homogeneous points, then A4.4 for rational surfaces.
    pub fn derivatives(&self, u: f64, v: f64, order: usize) -> Vec<Vec<DVec3>> {
        let (p, q) = (self.degree_u, self.degree_v);
        let su = find_span(self.count_u - 1, p, u, &self.knots_u);
        let sv = find_span(self.count_v - 1, q, v, &self.knots_v);
        let (u0, u1) = self.domain_u();
        let (v0, v1) = self.domain_v();
        let du = order.min(p);
        let dv = order.min(q);
        let nu = ders_basis_funs(su, u.clamp(u0, u1), p, du, &self.knots_u);
        let nv = ders_basis_funs(sv, v.clamp(v0, v1), q, dv, &self.knots_v);
        let d = order;
        let mut aders = vec![vec![DVec4::ZERO; d + 1]; d + 1];
        let mut temp = [DVec4::ZERO; MAXP1];
        for k in 0..=du {
            for (s, t) in temp.iter_mut().enumerate().take(q + 1) {
                *t = DVec4::ZERO;
                for r in 0..=p {
                    let idx = (su - p + r) * self.count_v + sv - q + s;
                    let w = self.weights.as_ref().map_or(1.0, |w| w[idx]);
                    *t += (nu[k][r] * w) * self.control_points[idx].extend(1.0);
                }
            }
            let dd = (d - k).min(dv);
            for l in 0..=dd {
                for s in 0..=q {
                    aders[k][l] += nv[l][s] * temp[s];
                }
            }
        }
        let mut skl = vec![vec![DVec3::ZERO; d + 1]; d + 1];
        if self.weights.is_none() {
            for k in 0..=d {
                for l in 0..=(d - k) {
                    skl[k][l] = aders[k][l].truncate();
                }
            }
            return skl;
        }
        let w00 = aders[0][0].w;
        for k in 0..=d {
            for l in 0..=(d - k) {
                let mut v = aders[k][l].truncate();
                for j in 1..=l {
                    v -= binomial(l, j) * aders[0][j].w * skl[k][l - j];
                }
                for i in 1..=k {
                    v -= binomial(k, i) * aders[i][0].w * skl[k - i][l];
                    let mut v2 = DVec3::ZERO;
                    for j in 1..=l {
                        v2 += binomial(l, j) * aders[i][j].w * skl[k - i][l - j];
                    }
                    v -= binomial(k, i) * v2;
                }
                skl[k][l] = v / w00;
            }
        }
        skl
    }

    /// Unit normal `S_u x S_v` normalised at `(u, v)`; `None` where the surface is degenerate (e.g. a pole).
    pub fn normal(&self, u: f64, v: f64) -> Option<DVec3> {
        let d = self.derivatives(u, v, 1);
        d[1][0].cross(d[0][1]).try_normalize()
    }

    /// The grid of homogeneous points as `count_v` curves along u (index `[j][i]`).
    fn columns(&self) -> Vec<Vec<DVec4>> {
        let pw = self.homogeneous_points();
        (0..self.count_v)
            .map(|j| {
                (0..self.count_u)
                    .map(|i| pw[i * self.count_v + j])
                    .collect()
            })
            .collect()
    }

    /// The grid of homogeneous points as `count_u` curves along v (index `[i][j]`).
    fn rows(&self) -> Vec<Vec<DVec4>> {
        self.homogeneous_points()
            .chunks(self.count_v)
            .map(<[DVec4]>::to_vec)
            .collect()
    }

    fn rebuild_from_columns(
        &self,
        degree_u: usize,
        knots_u: Vec<f64>,
        cols: &[Vec<DVec4>],
    ) -> Result<Self, NurbsError> {
        let cu = cols.first().map_or(0, Vec::len);
        let mut pw = vec![DVec4::ZERO; cu * self.count_v];
        for (j, col) in cols.iter().enumerate() {
            for (i, q) in col.iter().enumerate() {
                pw[i * self.count_v + j] = *q;
            }
        }
        Self::from_homogeneous(
            degree_u,
            self.degree_v,
            knots_u,
            self.knots_v.clone(),
            &pw,
            cu,
            self.count_v,
            self.is_rational(),
        )
    }

    fn rebuild_from_rows(
        &self,
        degree_v: usize,
        knots_v: Vec<f64>,
        rows: &[Vec<DVec4>],
    ) -> Result<Self, NurbsError> {
        let cv = rows.first().map_or(0, Vec::len);
        let pw: Vec<DVec4> = rows.iter().flatten().copied().collect();
        Self::from_homogeneous(
            self.degree_u,
            degree_v,
            self.knots_u.clone(),
            knots_v,
            &pw,
            self.count_u,
            cv,
            self.is_rational(),
        )
    }

    /// Inserts the u knots `x` (each strictly inside the u domain) into every column (A5.4 per column).
    pub fn refine_knots_u(&self, x: &[f64]) -> Result<Self, NurbsError> {
        let x = check_refinement(&self.knots_u, self.degree_u, self.domain_u(), x)?;
        if x.is_empty() {
            return Ok(self.clone());
        }
        let mut knots_u = Vec::new();
        let cols: Vec<Vec<DVec4>> = self
            .columns()
            .iter()
            .map(|c| {
                let (k, q) = knots::refine_knots(self.degree_u, &self.knots_u, c, &x);
                knots_u = k;
                q
            })
            .collect();
        self.rebuild_from_columns(self.degree_u, knots_u, &cols)
    }

    /// Inserts the v knots `x` (each strictly inside the v domain) into every row.
    pub fn refine_knots_v(&self, x: &[f64]) -> Result<Self, NurbsError> {
        let x = check_refinement(&self.knots_v, self.degree_v, self.domain_v(), x)?;
        if x.is_empty() {
            return Ok(self.clone());
        }
        let mut knots_v = Vec::new();
        let rows: Vec<Vec<DVec4>> = self
            .rows()
            .iter()
            .map(|r| {
                let (k, q) = knots::refine_knots(self.degree_v, &self.knots_v, r, &x);
                knots_v = k;
                q
            })
            .collect();
        self.rebuild_from_rows(self.degree_v, knots_v, &rows)
    }

    /// Inserts the knot `u` `times` times in the u direction.
    pub fn insert_knot_u(&self, u: f64, times: usize) -> Result<Self, NurbsError> {
        self.refine_knots_u(&vec![u; times])
    }

    /// Inserts the knot `v` `times` times in the v direction.
    pub fn insert_knot_v(&self, v: f64, times: usize) -> Result<Self, NurbsError> {
        self.refine_knots_v(&vec![v; times])
    }

    /// Raises the u degree by `t` (A5.9 per column; needs a clamped u knot vector).
    pub fn elevate_degree_u(&self, t: usize) -> Result<Self, NurbsError> {
        if t == 0 {
            return Ok(self.clone());
        }
        let ph = self.degree_u + t;
        if ph > MAX_DEGREE {
            return Err(NurbsError::InvalidDegree {
                degree: ph,
                max: MAX_DEGREE,
            });
        }
        if !knots::is_clamped(&self.knots_u, self.degree_u) {
            return Err(NurbsError::NotClamped);
        }
        let mut ku = Vec::new();
        let cols: Vec<Vec<DVec4>> = self
            .columns()
            .iter()
            .map(|c| {
                let (k, q) = knots::elevate_degree(self.degree_u, &self.knots_u, c, t);
                ku = k;
                q
            })
            .collect();
        self.rebuild_from_columns(ph, ku, &cols)
    }

    /// Raises the v degree by `t` (needs a clamped v knot vector).
    pub fn elevate_degree_v(&self, t: usize) -> Result<Self, NurbsError> {
        if t == 0 {
            return Ok(self.clone());
        }
        let ph = self.degree_v + t;
        if ph > MAX_DEGREE {
            return Err(NurbsError::InvalidDegree {
                degree: ph,
                max: MAX_DEGREE,
            });
        }
        if !knots::is_clamped(&self.knots_v, self.degree_v) {
            return Err(NurbsError::NotClamped);
        }
        let mut kv = Vec::new();
        let rows: Vec<Vec<DVec4>> = self
            .rows()
            .iter()
            .map(|r| {
                let (k, q) = knots::elevate_degree(self.degree_v, &self.knots_v, r, t);
                kv = k;
                q
            })
            .collect();
        self.rebuild_from_rows(ph, kv, &rows)
    }

    /// The same surface with u and v swapped (`transposed().point(v, u) == point(u, v)`).
    pub fn transposed(&self) -> Self {
        let (cu, cv) = (self.count_u, self.count_v);
        let idx = |k: usize| (k % cu) * cv + k / cu;
        let pts = (0..cu * cv).map(|k| self.control_points[idx(k)]).collect();
        let weights = self
            .weights
            .as_ref()
            .map(|w| (0..cu * cv).map(|k| w[idx(k)]).collect());
        Self {
            degree_u: self.degree_v,
            degree_v: self.degree_u,
            knots_u: self.knots_v.clone(),
            knots_v: self.knots_u.clone(),
            control_points: pts,
            count_u: cv,
            count_v: cu,
            weights,
        }
    }

    /// Extrusion of `curve` along `direction`: `S(u, v) = C(u) + v * direction`, v in `[0, 1]`, degree 1 in v.
    pub fn extrude(curve: &NurbsCurve, direction: DVec3) -> Result<Self, NurbsError> {
        if !direction.is_finite() {
            return Err(NurbsError::NonFinitePoint { index: 0 });
        }
        let cp = curve.control_points();
        let pts = cp.iter().flat_map(|&p| [p, p + direction]).collect();
        let weights = curve
            .weights()
            .map(|w| w.iter().flat_map(|&w| [w, w]).collect());
        Self::new(
            curve.degree(),
            1,
            curve.knots().to_vec(),
            vec![0.0, 0.0, 1.0, 1.0],
            pts,
            cp.len(),
            2,
            weights,
        )
    }

    /// Bilinear patch through four corners: `S(0,0) = p00`, `S(1,0) = p10`, `S(0,1) = p01`, `S(1,1) = p11`
    /// (planar when the corners are coplanar).
    pub fn bilinear(p00: DVec3, p10: DVec3, p01: DVec3, p11: DVec3) -> Result<Self, NurbsError> {
        let k = vec![0.0, 0.0, 1.0, 1.0];
        Self::new(1, 1, k.clone(), k, vec![p00, p01, p10, p11], 2, 2, None)
    }

    /// Iso-curve at fixed `v` (a curve in u with the u knots), exact.
    pub fn iso_curve_v(&self, v: f64) -> Result<NurbsCurve, NurbsError> {
        let q = self.degree_v;
        let sv = find_span(self.count_v - 1, q, v, &self.knots_v);
        let (v0, v1) = self.domain_v();
        let mut nv = [0.0; MAXP1];
        basis_funs(sv, v.clamp(v0, v1), q, &self.knots_v, &mut nv);
        let pw = self.homogeneous_points();
        let col: Vec<DVec4> = (0..self.count_u)
            .map(|i| {
                (0..=q)
                    .map(|l| nv[l] * pw[i * self.count_v + sv - q + l])
                    .sum()
            })
            .collect();
        NurbsCurve::from_homogeneous(
            self.degree_u,
            self.knots_u.clone(),
            &col,
            self.is_rational(),
        )
    }
}
