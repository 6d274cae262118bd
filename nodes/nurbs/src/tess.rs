//! Tessellation to a chordal tolerance: curves to polylines by adaptive chord-height subdivision; surfaces to a
//! structured grid (triangles and quads) refined per knot span from a curvature bound, then verified and refined
//! until the sampled chord error is within tolerance.

use crate::{NurbsCurve, NurbsError, NurbsSurface};
use glam::DVec3;

/// A curve tessellation: ordered parameters and points, first and last at the domain ends.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CurvePolyline {
    /// Curve parameter of each vertex (increasing).
    pub params: Vec<f64>,
    /// Vertex positions.
    pub points: Vec<DVec3>,
}

/// A surface tessellation on a structured `(nu + 1) x (nv + 1)` vertex grid: vertex `(a, b)` (u index `a`, v index
/// `b`) is at `a * (nv + 1) + b`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SurfaceMesh {
    /// Vertex positions.
    pub positions: Vec<DVec3>,
    /// Unit normals (`S_u x S_v`; zero where the surface is degenerate).
    pub normals: Vec<DVec3>,
    /// `(u, v)` parameters of each vertex.
    pub params: Vec<[f64; 2]>,
    /// Triangles, counter-clockwise seen from the normal side; every grid cell gives two.
    pub triangles: Vec<[u32; 3]>,
    /// Grid u parameters (`nu + 1` values).
    pub grid_u: Vec<f64>,
    /// Grid v parameters (`nv + 1` values).
    pub grid_v: Vec<f64>,
}

impl SurfaceMesh {
    /// Grid cells as quads `(a,b), (a+1,b), (a+1,b+1), (a,b+1)`, counter-clockwise seen from the normal side.
    pub fn quads(&self) -> Vec<[u32; 4]> {
        let (nu, nv) = (
            self.grid_u.len().saturating_sub(1),
            self.grid_v.len().saturating_sub(1),
        );
        let id = |a: usize, b: usize| (a * (nv + 1) + b) as u32;
        let mut q = Vec::with_capacity(nu * nv);
        for a in 0..nu {
            for b in 0..nv {
                q.push([id(a, b), id(a + 1, b), id(a + 1, b + 1), id(a, b + 1)]);
            }
        }
        q
    }
}

/// Largest number of grid intervals per direction (and curve subdivision depth 40): refinement stops there.
pub const MAX_GRID: usize = 4096;

fn check_tol(tol: f64) -> Result<(), NurbsError> {
    if tol.is_finite() && tol > 0.0 {
        Ok(())
    } else {
        Err(NurbsError::InvalidTolerance { value: tol })
    }
}

fn seg_dist(p: DVec3, a: DVec3, b: DVec3) -> f64 {
    let ab = b - a;
    let l2 = ab.length_squared();
    let t = if l2 > 0.0 {
        ((p - a).dot(ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    p.distance(a + t * ab)
}

/// Polyline with every chord within `tol` of the curve: each knot span starts with `max(2, degree)` pieces, and a
/// piece is halved while the curve at its quarter, half and three-quarter parameters lies farther than `tol` from
/// the chord.
pub fn tessellate_curve(curve: &NurbsCurve, tol: f64) -> Result<CurvePolyline, NurbsError> {
    check_tol(tol)?;
    let bp = curve.breakpoints();
    let pieces = curve.degree().max(2);
    let mut out = CurvePolyline::default();
    let first = bp[0];
    out.params.push(first);
    out.points.push(curve.point(first));
    for w in bp.windows(2) {
        for k in 0..pieces {
            let a = w[0] + (w[1] - w[0]) * k as f64 / pieces as f64;
            let b = if k + 1 == pieces {
                w[1]
            } else {
                w[0] + (w[1] - w[0]) * (k + 1) as f64 / pieces as f64
            };
            // Depth-first on a stack of right halves, emitting in order.
            let mut stack = vec![(a, b, curve.point(a), curve.point(b), 0u32)];
            while let Some((a, b, pa, pb, depth)) = stack.pop() {
                // Seven samples: with three, the true maximum between them could exceed `tol`
                // by a few per cent on strongly curved pieces.
                let err = [0.125, 0.25, 0.375, 0.5, 0.625, 0.75, 0.875]
                    .iter()
                    .map(|&f| seg_dist(curve.point(a + f * (b - a)), pa, pb))
                    .fold(0.0, f64::max);
                if err > tol && depth < 40 {
                    let m = 0.5 * (a + b);
                    let pm = curve.point(m);
                    stack.push((m, b, pm, pb, depth + 1));
                    stack.push((a, m, pa, pm, depth + 1));
                } else {
                    out.params.push(b);
                    out.points.push(pb);
                }
            }
        }
    }
    Ok(out)
}

fn spans(knots: &[f64], degree: usize, count: usize) -> Vec<f64> {
    let mut v: Vec<f64> = knots[degree..=count].to_vec();
    v.dedup();
    v
}

/// Uniform subdivision of each span `[b_i, b_{i+1}]` into `n_i` pieces.
fn grid(bp: &[f64], n: &[usize]) -> Vec<f64> {
    let mut g = vec![bp[0]];
    for (i, w) in bp.windows(2).enumerate() {
        for k in 1..=n[i] {
            g.push(if k == n[i] {
                w[1]
            } else {
                w[0] + (w[1] - w[0]) * k as f64 / n[i] as f64
            });
        }
    }
    g
}

/// Tessellates a surface so that the chord error (distance between the surface and the triangle at the same
/// parameters) is at most `tol` at the sampled points. Per knot span, second derivatives `|S_uu|, |S_uv|, |S_vv|`
/// are sampled (5 x 5 per span pair) to bound the error of a piece of size `h_u x h_v` by
/// `(h_u² M_uu + 2 h_u h_v M_uv + h_v² M_vv) / 8`, giving a uniform count per span; then every triangle is checked
/// at its centroid and edge midpoints and the spans of failing cells are doubled until none fails (or
/// [`MAX_GRID`] is reached).
pub fn tessellate_surface(surface: &NurbsSurface, tol: f64) -> Result<SurfaceMesh, NurbsError> {
    check_tol(tol)?;
    let bu = spans(surface.knots_u(), surface.degree_u(), surface.count_u());
    let bv = spans(surface.knots_v(), surface.degree_v(), surface.count_v());
    let (nsu, nsv) = (bu.len() - 1, bv.len() - 1);
    let mut muu = vec![0.0f64; nsu];
    let mut muv_u = vec![0.0f64; nsu];
    let mut mvv = vec![0.0f64; nsv];
    let mut muv_v = vec![0.0f64; nsv];
    const S: usize = 5;
    for i in 0..nsu {
        for j in 0..nsv {
            for a in 0..S {
                for b in 0..S {
                    let u = bu[i] + (bu[i + 1] - bu[i]) * a as f64 / (S - 1) as f64;
                    let v = bv[j] + (bv[j + 1] - bv[j]) * b as f64 / (S - 1) as f64;
                    let d = surface.derivatives(u, v, 2);
                    // Only the normal part of the second derivatives bends the surface away from
                    // a flat triangle; the tangential part only reparametrises it.
                    let (suu, suv, svv) = match d[1][0].cross(d[0][1]).try_normalize() {
                        Some(n) => (
                            d[2][0].dot(n).abs(),
                            d[1][1].dot(n).abs(),
                            d[0][2].dot(n).abs(),
                        ),
                        None => (d[2][0].length(), d[1][1].length(), d[0][2].length()),
                    };
                    muu[i] = muu[i].max(suu);
                    mvv[j] = mvv[j].max(svv);
                    muv_u[i] = muv_u[i].max(suv);
                    muv_v[j] = muv_v[j].max(suv);
                }
            }
        }
    }
    let safety = 1.5;
    let count = |h: f64, mdd: f64, mx: f64| -> usize {
        let r = (3.0 * safety * mdd / (8.0 * tol))
            .sqrt()
            .max((3.0 * safety * mx / (4.0 * tol)).sqrt());
        // The curvature bound is only a starting guess: on fitted patches, small ripples
        // (well inside the tolerance) have large second derivatives and would over-refine
        // tenfold. Start at most 4 pieces a span and let the checked refinement below double
        // exactly the spans whose triangles miss the tolerance.
        ((h * r).ceil() as usize).clamp(1, 4)
    };
    let mut nu: Vec<usize> = (0..nsu)
        .map(|i| count(bu[i + 1] - bu[i], muu[i], muv_u[i]))
        .collect();
    let mut nv: Vec<usize> = (0..nsv)
        .map(|j| count(bv[j + 1] - bv[j], mvv[j], muv_v[j]))
        .collect();
    loop {
        let mesh = build_mesh(surface, &grid(&bu, &nu), &grid(&bv, &nv));
        let (bad_u, bad_v) = check_mesh(surface, &mesh, &bu, &bv, tol);
        let total_u: usize = nu.iter().sum();
        let total_v: usize = nv.iter().sum();
        let mut changed = false;
        for (i, b) in bad_u.iter().enumerate() {
            if *b && total_u < MAX_GRID {
                nu[i] *= 2;
                changed = true;
            }
        }
        for (j, b) in bad_v.iter().enumerate() {
            if *b && total_v < MAX_GRID {
                nv[j] *= 2;
                changed = true;
            }
        }
        if !changed {
            return Ok(mesh);
        }
    }
}

fn build_mesh(surface: &NurbsSurface, gu: &[f64], gv: &[f64]) -> SurfaceMesh {
    let (nu, nv) = (gu.len() - 1, gv.len() - 1);
    let mut m = SurfaceMesh {
        positions: Vec::with_capacity(gu.len() * gv.len()),
        normals: Vec::with_capacity(gu.len() * gv.len()),
        params: Vec::with_capacity(gu.len() * gv.len()),
        triangles: Vec::with_capacity(2 * nu * nv),
        grid_u: gu.to_vec(),
        grid_v: gv.to_vec(),
    };
    for &u in gu {
        for &v in gv {
            let d = surface.derivatives(u, v, 1);
            m.positions.push(d[0][0]);
            m.normals.push(d[1][0].cross(d[0][1]).normalize_or_zero());
            m.params.push([u, v]);
        }
    }
    let id = |a: usize, b: usize| a * (nv + 1) + b;
    for a in 0..nu {
        for b in 0..nv {
            let (p00, p10, p11, p01) = (id(a, b), id(a + 1, b), id(a + 1, b + 1), id(a, b + 1));
            // Split along the shorter 3D diagonal.
            let d1 = m.positions[p00].distance_squared(m.positions[p11]);
            let d2 = m.positions[p10].distance_squared(m.positions[p01]);
            if d1 <= d2 {
                m.triangles.push([p00 as u32, p10 as u32, p11 as u32]);
                m.triangles.push([p00 as u32, p11 as u32, p01 as u32]);
            } else {
                m.triangles.push([p00 as u32, p10 as u32, p01 as u32]);
                m.triangles.push([p10 as u32, p11 as u32, p01 as u32]);
            }
        }
    }
    m
}

/// Chord error of one triangle at parameter-space barycentric coordinates `w`: the distance from
/// the surface point at those parameters to the triangle (a geometric error; the tangential
/// offset from uneven parametrisation does not count, as it does not move the surface).
pub fn triangle_chord_error(
    surface: &NurbsSurface,
    mesh: &SurfaceMesh,
    tri: [u32; 3],
    w: [f64; 3],
) -> f64 {
    let [a, b, c] = tri.map(|i| i as usize);
    let uv = |k: usize| mesh.params[k];
    let u = w[0] * uv(a)[0] + w[1] * uv(b)[0] + w[2] * uv(c)[0];
    let v = w[0] * uv(a)[1] + w[1] * uv(b)[1] + w[2] * uv(c)[1];
    let (pa, pb, pc) = (mesh.positions[a], mesh.positions[b], mesh.positions[c]);
    let p = surface.point(u, v);
    match (pb - pa).cross(pc - pa).try_normalize() {
        // Height above the triangle's plane where the point projects into the triangle;
        // the distance to the triangle elsewhere.
        Some(n) => {
            let q = p - n * (p - pa).dot(n);
            let inside = [(pa, pb), (pb, pc), (pc, pa)].iter().all(|(x, y)| {
                (*y - *x).cross(q - *x).dot(n) >= -1e-12 * (pb - pa).length_squared()
            });
            if inside {
                (p - pa).dot(n).abs()
            } else {
                point_triangle_distance(p, pa, pb, pc)
            }
        }
        None => point_triangle_distance(p, pa, pb, pc),
    }
}

/// Distance from `p` to the triangle `abc` (Ericson, Real-Time Collision Detection 5.1.5).
fn point_triangle_distance(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> f64 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return p.distance(a);
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return p.distance(b);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let t = d1 / (d1 - d3);
        return p.distance(a + ab * t);
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return p.distance(c);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let t = d2 / (d2 - d6);
        return p.distance(a + ac * t);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let t = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return p.distance(b + (c - b) * t);
    }
    let denom = va + vb + vc;
    if denom.abs() < f64::MIN_POSITIVE {
        // Degenerate triangle: nearest of its vertices.
        return p.distance(a).min(p.distance(b)).min(p.distance(c));
    }
    let (v, w) = (vb / denom, vc / denom);
    p.distance(a + ab * v + ac * w)
}

fn check_mesh(
    surface: &NurbsSurface,
    mesh: &SurfaceMesh,
    bu: &[f64],
    bv: &[f64],
    tol: f64,
) -> (Vec<bool>, Vec<bool>) {
    let mut bad_u = vec![false; bu.len() - 1];
    let mut bad_v = vec![false; bv.len() - 1];
    let samples = [
        [1.0 / 3.0; 3],
        [0.5, 0.5, 0.0],
        [0.0, 0.5, 0.5],
        [0.5, 0.0, 0.5],
    ];
    for &t in &mesh.triangles {
        if samples
            .iter()
            .any(|&w| triangle_chord_error(surface, mesh, t, w) > tol)
        {
            let c = t.map(|k| mesh.params[k as usize]);
            let um = (c[0][0] + c[1][0] + c[2][0]) / 3.0;
            let vm = (c[0][1] + c[1][1] + c[2][1]) / 3.0;
            let i = bu
                .partition_point(|&b| b <= um)
                .saturating_sub(1)
                .min(bad_u.len() - 1);
            let j = bv
                .partition_point(|&b| b <= vm)
                .saturating_sub(1)
                .min(bad_v.len() - 1);
            // Refine only the direction(s) that bend: compare each cell edge's midpoint with
            // its chord. A cylinder's straight rulings are then never split.
            let (u0, u1) = (
                c.iter().map(|q| q[0]).fold(f64::INFINITY, f64::min),
                c.iter().map(|q| q[0]).fold(f64::NEG_INFINITY, f64::max),
            );
            let (v0, v1) = (
                c.iter().map(|q| q[1]).fold(f64::INFINITY, f64::min),
                c.iter().map(|q| q[1]).fold(f64::NEG_INFINITY, f64::max),
            );
            let bend = |a: DVec3, m: DVec3, b: DVec3| seg_dist(m, a, b);
            let eu = bend(
                surface.point(u0, vm),
                surface.point(0.5 * (u0 + u1), vm),
                surface.point(u1, vm),
            );
            let ev = bend(
                surface.point(um, v0),
                surface.point(um, 0.5 * (v0 + v1)),
                surface.point(um, v1),
            );
            let (mark_u, mark_v) = match (eu > 0.25 * tol, ev > 0.25 * tol) {
                (false, false) => (true, true),
                other => other,
            };
            bad_u[i] |= mark_u;
            bad_v[j] |= mark_v;
        }
    }
    (bad_u, bad_v)
}
