//! One bicubic Bézier patch per quad from the Catmull–Clark limit surface: the exact uniform bicubic B-spline
//! where the quad's neighbourhood is regular, Loop & Schaefer's ACC geometry patches around extraordinary
//! vertices, and the phantom-vertex boundary rules of Catmull–Clark (boundary curves are the cubic B-splines of
//! the boundary polygon, valence-2 boundary vertices are corners).
//!
//! The 16 Bézier points of a face come from three stencils:
//! - interior point at corner `v` (valence `n`, 4 on the boundary): `(n v + 2 a + 2 c + b) / (n + 5)` with `a`,
//!   `c` the face's neighbours of `v` and `b` its opposite corner;
//! - edge point: the mean of the interior points of the two faces on the edge next to the same corner, or
//!   `(2 v + w) / 3` on a boundary edge `v`–`w`;
//! - corner point: the limit position, the mean of the interior points around an interior vertex (equal to
//!   `(n² v + 4 Σ e + Σ f) / (n (n + 5))`), `(u + 4 v + w) / 6` on a smooth boundary, `v` at a corner.
//!
//! For regular vertices these are exactly the uniform B-spline to Bézier conversion, so patches reproduce the
//! limit surface; edge and corner points depend only on the edge and the vertex, so neighbouring patches share
//! their boundary curves exactly (the same floating-point operations in the same order).

use crate::ToNurbsError;
use crate::topology::{NONE, QuadTopology, VertexKind, face, prev};
use glam::DVec3;
use montedoro_nurbs::NurbsSurface;
use rayon::prelude::*;

/// Clamped cubic Bézier knot vector `[0, 0, 0, 0, 1, 1, 1, 1]`.
pub fn bezier_knots() -> Vec<f64> {
    vec![0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0]
}

/// Stencil valence of a vertex for interior points (4 everywhere but at extraordinary interior vertices).
fn stencil_valence(kind: VertexKind) -> f64 {
    match kind {
        VertexKind::Interior { valence } => f64::from(valence),
        _ => 4.0,
    }
}

/// Interior Bézier points of every face, indexed `[face][corner]`.
pub(crate) fn interior_points(topo: &QuadTopology) -> Vec<[DVec3; 4]> {
    let p = &topo.positions;
    topo.quads
        .par_iter()
        .map(|q| {
            let mut out = [DVec3::ZERO; 4];
            for (k, o) in out.iter_mut().enumerate() {
                let v = q[k] as usize;
                let a = p[q[(k + 1) % 4] as usize];
                let b = p[q[(k + 2) % 4] as usize];
                let c = p[q[(k + 3) % 4] as usize];
                let n = stencil_valence(topo.kind[v]);
                *o = (n * p[v] + 2.0 * a + 2.0 * c + b) / (n + 5.0);
            }
            out
        })
        .collect()
}

/// Limit (corner) point of every vertex.
pub(crate) fn corner_points(topo: &QuadTopology, q: &[[DVec3; 4]]) -> Vec<DVec3> {
    let p = &topo.positions;
    (0..p.len() as u32)
        .into_par_iter()
        .map(|v| match topo.kind[v as usize] {
            VertexKind::Interior { valence } => {
                let ring = topo.ring(v);
                let mut s = DVec3::ZERO;
                for h in &ring {
                    s += q[face(*h) as usize][(h & 3) as usize];
                }
                s / f64::from(valence)
            }
            VertexKind::Boundary { faces } if faces >= 2 => {
                let ring = topo.ring(v);
                let (Some(&h0), Some(&hl)) = (ring.first(), ring.last()) else {
                    return p[v as usize];
                };
                let w = p[topo.dest(h0) as usize];
                let u = p[topo.origin(prev(hl)) as usize];
                (u + 4.0 * p[v as usize] + w) / 6.0
            }
            _ => p[v as usize],
        })
        .collect()
}

/// Bézier points near the start and the end of half-edge `h` on its boundary curve.
fn edge_points(topo: &QuadTopology, q: &[[DVec3; 4]], h: u32) -> (DVec3, DVec3) {
    let f = face(h) as usize;
    let k = (h & 3) as usize;
    let t = topo.twin[h as usize];
    if t == NONE {
        let a = topo.positions[topo.origin(h) as usize];
        let b = topo.positions[topo.dest(h) as usize];
        return ((2.0 * a + b) / 3.0, (a + 2.0 * b) / 3.0);
    }
    let g = face(t) as usize;
    let kt = (t & 3) as usize;
    (
        (q[f][k] + q[g][(kt + 1) % 4]) * 0.5,
        (q[f][(k + 1) % 4] + q[g][kt]) * 0.5,
    )
}

/// The 4 x 4 Bézier control grid of face `f`, `[i * 4 + j]` with `i` along corner 0 → 1 (u) and `j` along
/// corner 0 → 3 (v).
pub(crate) fn face_control_grid(
    topo: &QuadTopology,
    q: &[[DVec3; 4]],
    corners: &[DVec3],
    f: usize,
) -> [DVec3; 16] {
    let quad = topo.quads[f];
    let mut b = [DVec3::ZERO; 16];
    let at = |i: usize, j: usize| i * 4 + j;
    b[at(0, 0)] = corners[quad[0] as usize];
    b[at(3, 0)] = corners[quad[1] as usize];
    b[at(3, 3)] = corners[quad[2] as usize];
    b[at(0, 3)] = corners[quad[3] as usize];
    b[at(1, 1)] = q[f][0];
    b[at(2, 1)] = q[f][1];
    b[at(2, 2)] = q[f][2];
    b[at(1, 2)] = q[f][3];
    let h = 4 * f as u32;
    let (s, e) = edge_points(topo, q, h);
    b[at(1, 0)] = s;
    b[at(2, 0)] = e;
    let (s, e) = edge_points(topo, q, h + 1);
    b[at(3, 1)] = s;
    b[at(3, 2)] = e;
    let (s, e) = edge_points(topo, q, h + 2);
    b[at(2, 3)] = s;
    b[at(1, 3)] = e;
    let (s, e) = edge_points(topo, q, h + 3);
    b[at(0, 2)] = s;
    b[at(0, 1)] = e;
    b
}

/// One clamped bicubic patch per quad (knots `[0,0,0,0,1,1,1,1]` both ways), in face order; the patch of face
/// `f` has `S(0,0)`, `S(1,0)`, `S(1,1)`, `S(0,1)` at the limit points of its corners 0, 1, 2, 3.
pub fn per_face_surfaces(topo: &QuadTopology) -> Result<Vec<NurbsSurface>, ToNurbsError> {
    let q = interior_points(topo);
    let corners = corner_points(topo, &q);
    (0..topo.quads.len())
        .into_par_iter()
        .map(|f| {
            let b = face_control_grid(topo, &q, &corners, f);
            NurbsSurface::new(3, 3, bezier_knots(), bezier_knots(), b.to_vec(), 4, 4, None)
                .map_err(|source| ToNurbsError::Surface { surface: f, source })
        })
        .collect()
}
