//! Boundary topology for a set of NURBS patches: every patch becomes a face bounded by its four boundary
//! iso-curves; corners are welded into shared vertices and coincident boundary curves into shared edges by
//! position within a tolerance; faces are oriented consistently across shared edges (outward for closed shells),
//! and connected components become shells, closed when every edge is used by exactly two faces.
//! Also the measures the exporters report: volume and area by Gauss–Legendre quadrature on the patches.

use glam::DVec3;
use montedoro_geom::Aabb;
use montedoro_nurbs::{NurbsCurve, NurbsError, NurbsSurface};
use std::collections::HashMap;

/// An edge: a boundary curve between two vertices (`curve(start of domain)` at `start`, end at `end`).
#[derive(Debug, Clone)]
pub struct Edge {
    /// Start vertex index.
    pub start: usize,
    /// End vertex index.
    pub end: usize,
    /// The edge geometry, from the first face that used it.
    pub curve: NurbsCurve,
}

/// One use of an edge in a face loop: the edge index and whether the loop runs along the curve direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EdgeUse {
    /// Index into [`Topology::edges`].
    pub edge: usize,
    /// True when the loop goes from the edge's start to its end.
    pub forward: bool,
}

/// A face: one input surface with its outer loop, counter-clockwise seen from the face normal.
#[derive(Debug, Clone)]
pub struct Face {
    /// Index of the surface in the input slice.
    pub surface: usize,
    /// True when the face normal is the surface normal `S_u x S_v`; false when it is reversed.
    pub same_sense: bool,
    /// The outer loop (degenerate, point-like boundaries left out).
    pub bound: Vec<EdgeUse>,
}

/// A connected set of faces.
#[derive(Debug, Clone)]
pub struct Shell {
    /// Face indices (ascending).
    pub faces: Vec<usize>,
    /// True when every edge of the shell is used by exactly two of its faces, in opposite directions.
    pub closed: bool,
}

/// Welded topology of a patch set.
#[derive(Debug, Clone)]
pub struct Topology {
    /// Vertex positions.
    pub vertices: Vec<DVec3>,
    /// Edges.
    pub edges: Vec<Edge>,
    /// Faces, one per input surface, in input order.
    pub faces: Vec<Face>,
    /// Connected components.
    pub shells: Vec<Shell>,
    /// Edges used by one face only (or by more than two).
    pub open_edges: usize,
}

/// Errors building a topology.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TopologyError {
    /// The weld tolerance is not finite and positive.
    #[error("weld tolerance {0} is not a finite positive number")]
    Tolerance(f64),
    /// Extracting a boundary curve of a surface failed.
    #[error("surface {surface}: {source}")]
    Nurbs {
        /// Surface index.
        surface: usize,
        /// The NURBS error.
        source: NurbsError,
    },
    /// Shared edges cannot be oriented consistently (a one-sided surface such as a Möbius band).
    #[error("surfaces around face {face} cannot be oriented consistently")]
    NonOrientable {
        /// A face where the conflict was found.
        face: usize,
    },
}

struct Welder {
    tol: f64,
    cells: HashMap<[i64; 3], Vec<usize>>,
    points: Vec<DVec3>,
}

impl Welder {
    fn cell(&self, p: DVec3) -> [i64; 3] {
        let c = (p / self.tol).floor();
        [c.x as i64, c.y as i64, c.z as i64]
    }
    /// The existing vertex within `tol` of `p`, if any.
    fn find(&self, p: DVec3) -> Option<usize> {
        let c = self.cell(p);
        let mut best: Option<(f64, usize)> = None;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    for &i in self
                        .cells
                        .get(&[c[0] + dx, c[1] + dy, c[2] + dz])
                        .into_iter()
                        .flatten()
                    {
                        let d = self.points[i].distance(p);
                        if d <= self.tol && best.is_none_or(|(bd, _)| d < bd) {
                            best = Some((d, i));
                        }
                    }
                }
            }
        }
        best.map(|(_, i)| i)
    }
    fn weld(&mut self, p: DVec3) -> usize {
        if let Some(i) = self.find(p) {
            return i;
        }
        let i = self.points.len();
        self.points.push(p);
        self.cells.entry(self.cell(p)).or_default().push(i);
        i
    }
}

/// The four boundary curves of a surface in counter-clockwise parameter order, each with the direction the loop
/// runs along it: `v = v0` (u increasing), `u = u1` (v increasing), `v = v1` (u decreasing), `u = u0` (v decreasing).
pub fn boundary_curves(s: &NurbsSurface) -> Result<[(NurbsCurve, bool); 4], NurbsError> {
    let (u0, u1) = s.domain_u();
    let (v0, v1) = s.domain_v();
    let t = s.transposed();
    Ok([
        (s.iso_curve_v(v0)?, true),
        (t.iso_curve_v(u1)?, true),
        (s.iso_curve_v(v1)?, false),
        (t.iso_curve_v(u0)?, false),
    ])
}

fn curve_ends(c: &NurbsCurve) -> (DVec3, DVec3) {
    let (a, b) = c.domain();
    (c.point(a), c.point(b))
}

/// Does `c` coincide with `e` within `tol`? `Some(true)` in the same direction, `Some(false)` reversed.
fn same_curve(e: &NurbsCurve, c: &NurbsCurve, tol: f64) -> Option<bool> {
    let (ep, cp) = (e.control_points(), c.control_points());
    if ep.len() == cp.len() && e.degree() == c.degree() {
        let w =
            |c: &NurbsCurve, i: usize| c.weights().and_then(|w| w.get(i).copied()).unwrap_or(1.0);
        let n = ep.len();
        let (ke, kc) = (e.knots(), c.knots());
        let (a, b) = (kc[0], kc[kc.len() - 1]);
        let kfw = ke == kc;
        let kbw = ke.len() == kc.len()
            && (0..ke.len())
                .all(|i| (ke[i] - (a + b - kc[ke.len() - 1 - i])).abs() <= 1e-12 * (1.0 + b.abs()));
        let fw = kfw
            && (0..n).all(|i| ep[i].distance(cp[i]) <= tol && (w(e, i) - w(c, i)).abs() <= 1e-12);
        if fw {
            return Some(true);
        }
        let bw = kbw
            && (0..n).all(|i| {
                ep[i].distance(cp[n - 1 - i]) <= tol && (w(e, i) - w(c, n - 1 - i)).abs() <= 1e-12
            });
        if bw {
            return Some(false);
        }
    }
    // Different parametrisations: compare points of `c` against `e` by closest points, then tell the direction
    // from where `c`'s start lies on `e`.
    let (a, b) = c.domain();
    for f in [0.25, 0.5, 0.75] {
        let q = c.point(a + f * (b - a));
        if e.closest_point(q).point.distance(q) > tol {
            return None;
        }
    }
    let (es, ee) = curve_ends(e);
    let (cs, _) = curve_ends(c);
    if es.distance(ee) > tol {
        return Some(cs.distance(es) <= tol);
    }
    // A closed edge: compare directions at a quarter of the way.
    let (ea, eb) = e.domain();
    let q = c.point(a + 0.25 * (b - a));
    let tq = e.closest_point(q).param;
    Some(tq - ea < 0.5 * (eb - ea))
}

fn is_degenerate(c: &NurbsCurve, tol: f64) -> bool {
    let p0 = c.control_points().first().copied().unwrap_or(DVec3::ZERO);
    c.control_points().iter().all(|p| p.distance(p0) <= tol)
}

/// Interior knots of full multiplicity (the curve passes through a control point there).
fn full_knots(curve: &NurbsCurve) -> Vec<f64> {
    let p = curve.degree();
    let (a, b) = curve.domain();
    let k = curve.knots();
    let mut out = Vec::new();
    let mut i = 0;
    while i < k.len() {
        let m = k[i..].iter().take_while(|&&x| x == k[i]).count();
        if k[i] > a && k[i] < b && m >= p {
            out.push(k[i]);
        }
        i += m;
    }
    out
}

/// Pieces of a boundary curve between the vertices lying on it: where a neighbour's corner meets the side (a
/// T-junction), the side becomes several edges, one per neighbour. Cut at the interior knots of full
/// multiplicity whose point welds to an existing vertex (a corner, or a point on two faces' boundaries), and at
/// the parameters in `extra` (vertices found on the curve by [`VertexGrid::on_curve`]).
fn split_at_vertices(
    curve: NurbsCurve,
    welder: &Welder,
    extra: &[f64],
) -> Result<Vec<NurbsCurve>, NurbsError> {
    let (a, b) = curve.domain();
    let mut cuts: Vec<f64> = full_knots(&curve)
        .into_iter()
        .filter(|&t| welder.find(curve.point(t)).is_some())
        .collect();
    cuts.extend(extra.iter().copied().filter(|&t| t > a && t < b));
    cuts.sort_by(f64::total_cmp);
    // Drop cuts that would leave a piece shorter than the weld tolerance.
    let mut kept: Vec<f64> = Vec::with_capacity(cuts.len());
    for t in cuts {
        let prev = kept.last().map_or(curve.point(a), |&p| curve.point(p));
        let here = curve.point(t);
        if prev.distance(here) > welder.tol && here.distance(curve.point(b)) > welder.tol {
            kept.push(t);
        }
    }
    let mut out = Vec::with_capacity(kept.len() + 1);
    let mut rest = curve;
    for t in kept {
        let (l, r) = rest.split_at(t)?;
        out.push(l);
        rest = r;
    }
    out.push(rest);
    Ok(out)
}

/// Welded vertices bucketed on a coarse grid, to find the ones lying on a boundary curve.
struct VertexGrid {
    cell: f64,
    cells: HashMap<[i64; 3], Vec<usize>>,
}

impl VertexGrid {
    fn new(points: &[DVec3], curves: usize) -> Self {
        // Cells about the size of a typical side.
        let size = Aabb::from_points(points).size().max_element().max(1e-9);
        let cell = size / (curves.max(1) as f64).sqrt().max(1.0);
        let mut cells: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
        for (i, p) in points.iter().enumerate() {
            let c = (*p / cell).floor();
            cells
                .entry([c.x as i64, c.y as i64, c.z as i64])
                .or_default()
                .push(i);
        }
        Self { cell, cells }
    }

    /// Parameters on `curve` of welded vertices within `tol` of its interior (T-junction corners of neighbours).
    fn on_curve(&self, curve: &NurbsCurve, points: &[DVec3], tol: f64) -> Vec<f64> {
        let (a, b) = curve.domain();
        let (pa, pb) = (curve.point(a), curve.point(b));
        // Polyline samples (16 per knot span) bound the search: a point on the curve is near the polyline.
        let bp = curve.breakpoints();
        let mut poly = Vec::with_capacity(bp.len() * 16);
        for w in bp.windows(2) {
            for i in 0..16 {
                poly.push(curve.point(w[0] + (w[1] - w[0]) * i as f64 / 16.0));
            }
        }
        poly.push(pb);
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = DVec3::splat(f64::NEG_INFINITY);
        let mut chord = 0.0f64;
        for w in poly.windows(2) {
            lo = lo.min(w[0]).min(w[1]);
            hi = hi.max(w[0]).max(w[1]);
            chord = chord.max(w[0].distance(w[1]));
        }
        let slack = 0.25 * chord + tol;
        let (c0, c1) = (
            ((lo - slack) / self.cell).floor(),
            ((hi + slack) / self.cell).floor(),
        );
        let mut out = Vec::new();
        for x in c0.x as i64..=c1.x as i64 {
            for y in c0.y as i64..=c1.y as i64 {
                for z in c0.z as i64..=c1.z as i64 {
                    for &i in self.cells.get(&[x, y, z]).into_iter().flatten() {
                        let q = points[i];
                        if q.distance(pa) <= tol || q.distance(pb) <= tol {
                            continue;
                        }
                        if !poly
                            .windows(2)
                            .any(|w| segment_distance(q, w[0], w[1]) <= slack)
                        {
                            continue;
                        }
                        let cp = curve.closest_point(q);
                        if cp.distance <= tol && cp.param > a && cp.param < b {
                            out.push(cp.param);
                        }
                    }
                }
            }
        }
        out
    }
}

fn segment_distance(q: DVec3, a: DVec3, b: DVec3) -> f64 {
    let ab = b - a;
    let t = if ab.length_squared() > 0.0 {
        ((q - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    q.distance(a + t * ab)
}

/// Welds `surfaces` into faces, edges and vertices within `tol` and orients them (see the module docs).
pub fn build(surfaces: &[NurbsSurface], tol: f64) -> Result<Topology, TopologyError> {
    if !(tol.is_finite() && tol > 0.0) {
        return Err(TopologyError::Tolerance(tol));
    }
    let mut welder = Welder {
        tol,
        cells: HashMap::new(),
        points: Vec::new(),
    };
    let mut edges: Vec<Edge> = Vec::new();
    let mut by_ends: HashMap<(usize, usize), Vec<usize>> = HashMap::new();
    let mut faces = Vec::with_capacity(surfaces.len());
    // Boundary curves in parallel (each depends on its surface only); welding stays serial, in input order.
    let all_curves: Vec<_> = {
        use rayon::prelude::*;
        surfaces.par_iter().map(boundary_curves).collect()
    };
    let all_curves: Vec<[(NurbsCurve, bool); 4]> = all_curves
        .into_iter()
        .enumerate()
        .map(|(si, c)| {
            c.map_err(|source| TopologyError::Nurbs {
                surface: si,
                source,
            })
        })
        .collect::<Result<_, _>>()?;
    // Every corner first, so that a side can be split where another face's corner lies on it.
    for curves in &all_curves {
        for (curve, _) in curves {
            if !is_degenerate(curve, tol) {
                let (ps, pe) = curve_ends(curve);
                welder.weld(ps);
                welder.weld(pe);
            }
        }
    }
    // Points where boundaries of two or more faces pass through a full-multiplicity knot are vertices too: where
    // watertight patches diverge mid-side (a layout line leaving a side), both sides are cut there.
    {
        let mut seen = Welder {
            tol,
            cells: HashMap::new(),
            points: Vec::new(),
        };
        let mut faces_at: Vec<Vec<usize>> = Vec::new();
        for (si, curves) in all_curves.iter().enumerate() {
            for (curve, _) in curves {
                if is_degenerate(curve, tol) {
                    continue;
                }
                for t in full_knots(curve) {
                    let i = seen.weld(curve.point(t));
                    if i == faces_at.len() {
                        faces_at.push(Vec::new());
                    }
                    if faces_at[i].last() != Some(&si) {
                        faces_at[i].push(si);
                    }
                }
            }
        }
        for (p, f) in seen.points.iter().zip(&faces_at) {
            if f.len() >= 2 {
                welder.weld(*p);
            }
        }
    }
    // T-junction corners lying inside other faces' sides (curves in parallel; welding stays serial).
    let grid = VertexGrid::new(&welder.points, all_curves.len() * 4);
    let extra: Vec<[Vec<f64>; 4]> = {
        use rayon::prelude::*;
        all_curves
            .par_iter()
            .map(|curves| {
                std::array::from_fn(|k| {
                    let c = &curves[k].0;
                    if is_degenerate(c, tol) {
                        Vec::new()
                    } else {
                        grid.on_curve(c, &welder.points, tol)
                    }
                })
            })
            .collect()
    };
    for ((si, curves), extra) in all_curves.into_iter().enumerate().zip(extra) {
        let mut bound = Vec::with_capacity(4);
        for ((curve, along), extra) in curves.into_iter().zip(extra) {
            if is_degenerate(&curve, tol) {
                continue;
            }
            let pieces = split_at_vertices(curve, &welder, &extra).map_err(|source| {
                TopologyError::Nurbs {
                    surface: si,
                    source,
                }
            })?;
            let mut side = Vec::with_capacity(pieces.len());
            for curve in pieces {
                let (ps, pe) = curve_ends(&curve);
                let (vs, ve) = (welder.weld(ps), welder.weld(pe));
                let key = (vs.min(ve), vs.max(ve));
                let cands = by_ends.entry(key).or_default();
                let mut found = None;
                for &ei in cands.iter() {
                    if let Some(fw) = same_curve(&edges[ei].curve, &curve, tol) {
                        found = Some((ei, fw));
                        break;
                    }
                }
                let (ei, fw) = match found {
                    Some(x) => x,
                    None => {
                        let ei = edges.len();
                        edges.push(Edge {
                            start: vs,
                            end: ve,
                            curve,
                        });
                        cands.push(ei);
                        (ei, true)
                    }
                };
                side.push(EdgeUse {
                    edge: ei,
                    forward: fw == along,
                });
            }
            // The loop runs the side backwards when `along` is false: its pieces too.
            if !along {
                side.reverse();
            }
            bound.extend(side);
        }
        faces.push(Face {
            surface: si,
            same_sense: true,
            bound,
        });
    }
    // Edge uses.
    let mut uses: Vec<Vec<(usize, bool)>> = vec![Vec::new(); edges.len()];
    for (fi, f) in faces.iter().enumerate() {
        for u in &f.bound {
            uses[u.edge].push((fi, u.forward));
        }
    }
    // Orientation propagation over manifold edges, component by component (faces in input order).
    let mut flip: Vec<Option<bool>> = vec![None; faces.len()];
    let mut shells = Vec::new();
    let mut stack = Vec::new();
    for seed in 0..faces.len() {
        if flip[seed].is_some() {
            continue;
        }
        flip[seed] = Some(false);
        stack.push(seed);
        let mut members = vec![seed];
        while let Some(f) = stack.pop() {
            let ff = flip[f].unwrap_or(false);
            for u in &faces[f].bound {
                let eu = &uses[u.edge];
                if eu.len() != 2 {
                    continue;
                }
                for &(g, gfw) in eu {
                    if g == f {
                        continue;
                    }
                    // Effective directions must differ: (u.forward ^ ff) != (gfw ^ fg).
                    let want = ff ^ (u.forward == gfw);
                    match flip[g] {
                        None => {
                            flip[g] = Some(want);
                            members.push(g);
                            stack.push(g);
                        }
                        Some(have) if have != want => {
                            return Err(TopologyError::NonOrientable { face: g });
                        }
                        Some(_) => {}
                    }
                }
            }
        }
        members.sort_unstable();
        shells.push(Shell {
            faces: members,
            closed: false,
        });
    }
    for (f, face) in faces.iter_mut().enumerate() {
        if flip[f].unwrap_or(false) {
            face.same_sense = false;
            face.bound.reverse();
            for u in &mut face.bound {
                u.forward = !u.forward;
            }
        }
    }
    let open_edges = uses.iter().filter(|u| u.len() != 2).count();
    for shell in &mut shells {
        let closed = shell.faces.iter().all(|&f| {
            !faces[f].bound.is_empty() && faces[f].bound.iter().all(|u| uses[u.edge].len() == 2)
        });
        shell.closed = closed;
        if closed {
            let v: f64 = shell
                .faces
                .iter()
                .map(|&f| {
                    let s = volume_integral(&surfaces[faces[f].surface]);
                    if faces[f].same_sense { s } else { -s }
                })
                .sum();
            if v < 0.0 {
                for &f in &shell.faces {
                    let face = &mut faces[f];
                    face.same_sense = !face.same_sense;
                    face.bound.reverse();
                    for u in &mut face.bound {
                        u.forward = !u.forward;
                    }
                }
            }
        }
    }
    Ok(Topology {
        vertices: welder.points,
        edges,
        faces,
        shells,
        open_edges,
    })
}

impl Topology {
    /// Enclosed volume of the closed shells (m³), with the faces' orientations.
    pub fn volume(&self, surfaces: &[NurbsSurface]) -> f64 {
        self.shells
            .iter()
            .filter(|s| s.closed)
            .flat_map(|s| s.faces.iter())
            .map(|&f| {
                let face = &self.faces[f];
                let v = surfaces.get(face.surface).map_or(0.0, volume_integral);
                if face.same_sense { v } else { -v }
            })
            .sum()
    }
}

/// Gauss–Legendre nodes and weights on [-1, 1] (Newton iteration on P_n).
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
            let dx = p1 / dp;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        out.push((x, 2.0 / ((1.0 - x * x) * dp * dp)));
    }
    out
}

fn spans(knots: &[f64], lo: f64, hi: f64) -> Vec<f64> {
    let mut v: Vec<f64> = knots
        .iter()
        .copied()
        .filter(|&k| k >= lo && k <= hi)
        .collect();
    v.dedup();
    v
}

/// `∫∫ g(S, S_u x S_v) du dv` over the domain by `n`-point Gauss–Legendre per knot span pair.
fn integrate(s: &NurbsSurface, n: usize, g: impl Fn(DVec3, DVec3) -> f64) -> f64 {
    let gl = gauss_legendre(n);
    let (u0, u1) = s.domain_u();
    let (v0, v1) = s.domain_v();
    let bu = spans(s.knots_u(), u0, u1);
    let bv = spans(s.knots_v(), v0, v1);
    let mut total = 0.0;
    for wu in bu.windows(2) {
        let (hu, cu) = (0.5 * (wu[1] - wu[0]), 0.5 * (wu[1] + wu[0]));
        for wv in bv.windows(2) {
            let (hv, cv) = (0.5 * (wv[1] - wv[0]), 0.5 * (wv[1] + wv[0]));
            let mut acc = 0.0;
            for &(xu, au) in &gl {
                for &(xv, av) in &gl {
                    let d = s.derivatives(cu + hu * xu, cv + hv * xv, 1);
                    acc += au * av * g(d[0][0], d[1][0].cross(d[0][1]));
                }
            }
            total += acc * hu * hv;
        }
    }
    total
}

/// `1/3 ∫∫ S · (S_u x S_v) du dv`: the patch's contribution to the enclosed volume (divergence theorem).
/// For polynomial patches the integrand has degree `3p - 1` per direction, so `ceil(3p / 2)` points per span are
/// exact; rational patches get 12.
fn volume_integral(s: &NurbsSurface) -> f64 {
    let n = if s.is_rational() {
        12
    } else {
        (3 * s.degree_u().max(s.degree_v())).div_ceil(2).max(1)
    };
    integrate(s, n, |p, n| p.dot(n)) / 3.0
}

/// Surface area of a patch (`max(p, q) + 3` points per span; 12 for rational patches).
pub fn area(s: &NurbsSurface) -> f64 {
    let n = if s.is_rational() {
        12
    } else {
        s.degree_u().max(s.degree_v()) + 3
    };
    integrate(s, n, |_, n| n.length())
}

/// Total area of many patches, in parallel, summed in input order.
pub fn total_area(surfaces: &[NurbsSurface]) -> f64 {
    use rayon::prelude::*;
    let a: Vec<f64> = surfaces.par_iter().map(area).collect();
    a.iter().sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes;

    #[test]
    fn gauss_legendre_is_exact_for_polynomials() {
        let gl = gauss_legendre(12);
        let w: f64 = gl.iter().map(|&(_, w)| w).sum();
        assert!((w - 2.0).abs() < 1e-14);
        // ∫ x^22 dx over [-1,1] = 2/23 (degree 2n-1 = 23 is the exact limit).
        let i: f64 = gl.iter().map(|&(x, w)| w * x.powi(22)).sum();
        assert!((i - 2.0 / 23.0).abs() < 1e-14);
    }

    #[test]
    fn box_welds_into_a_closed_shell() {
        let s = shapes::box_patches(DVec3::ZERO, DVec3::new(2.0, 1.0, 0.5), 3);
        let t = build(&s, 1e-7).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(t.vertices.len(), 8);
        assert_eq!(t.edges.len(), 12);
        assert_eq!(t.shells.len(), 1);
        assert!(t.shells[0].closed);
        assert_eq!(t.open_edges, 0);
        assert!((t.volume(&s) - 1.0).abs() < 1e-12, "{}", t.volume(&s));
        let a: f64 = s.iter().map(area).sum();
        assert!((a - 2.0 * (2.0 + 1.0 + 0.5)).abs() < 1e-12);
    }

    #[test]
    fn flipped_patches_are_reoriented_outward() {
        let mut s = shapes::box_patches(DVec3::ZERO, DVec3::ONE, 3);
        s[2] = s[2].transposed();
        s[4] = s[4].transposed();
        let t = build(&s, 1e-7).unwrap_or_else(|e| panic!("{e}"));
        assert!(t.shells[0].closed);
        assert!(!t.faces[2].same_sense && !t.faces[4].same_sense && t.faces[0].same_sense);
        assert!((t.volume(&s) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn cylinder_volume_is_exact() {
        let s = shapes::cylinder_patches(DVec3::ZERO, 0.5, 2.0);
        let t = build(&s, 1e-7).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(t.edges.len(), 12);
        assert!(t.shells[0].closed);
        let v = t.volume(&s);
        assert!((v - std::f64::consts::PI * 0.25 * 2.0).abs() < 1e-10, "{v}");
    }

    /// A flat bilinear patch over `[x0, x1] × [y0, y1]`, normal +z.
    fn flat(x0: f64, x1: f64, y0: f64, y1: f64) -> NurbsSurface {
        let k = vec![0.0, 0.0, 1.0, 1.0];
        let p = vec![
            DVec3::new(x0, y0, 0.0),
            DVec3::new(x0, y1, 0.0),
            DVec3::new(x1, y0, 0.0),
            DVec3::new(x1, y1, 0.0),
        ];
        NurbsSurface::new(1, 1, k.clone(), k, p, 2, 2, None).expect("flat")
    }

    #[test]
    fn t_junction_splits_the_long_side_into_shared_edges() {
        // A tall patch on the left, two stacked on the right: B's and C's shared corner lies in
        // the middle of A's right side.
        let s = [
            flat(0.0, 1.0, 0.0, 2.0),
            flat(1.0, 2.0, 0.0, 1.0),
            flat(1.0, 2.0, 1.0, 2.0),
        ];
        let t = build(&s, 1e-9).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(t.faces[0].bound.len(), 5, "A's right side in two pieces");
        assert_eq!(t.edges.len(), 10);
        assert_eq!(t.open_edges, 7, "only the outer boundary is open");
        assert_eq!(t.shells.len(), 1);
    }

    #[test]
    fn open_patch_set_is_open() {
        let s = shapes::wavy_sheet(3, 2, 1.0);
        let t = build(&s, 1e-7).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(t.shells.len(), 1);
        assert!(!t.shells[0].closed);
        // 3x2 grid of patches: vertices 4x3, edges 3*3 + 4*2.
        assert_eq!(t.vertices.len(), 12);
        assert_eq!(t.edges.len(), 17);
        assert_eq!(t.open_edges, 10);
    }
}
