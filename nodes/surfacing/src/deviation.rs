//! How far surfaces are from the quad mesh they came from: sampled surface points to the mesh (exact closest
//! points on the mesh's BVH), mesh vertices to the surfaces (Newton projection from the vertex's own parameter),
//! gaps between neighbouring surfaces along shared mesh edges, and tessellation of the surfaces back to a mesh
//! for cloud-to-mesh checks.

use crate::topology::{QuadTopology, face};
use crate::{FaceCell, NurbsResult};
use glam::DVec3;
use montedoro_geom::Mesh;
use montedoro_geom::spatial::TriangleBvh;
use montedoro_nurbs::tess::tessellate_surface;
use montedoro_nurbs::{NurbsError, NurbsSurface};
use rayon::prelude::*;

/// Deviations between surfaces and mesh (metres).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Deviations {
    /// Largest distance from sampled surface points to the mesh.
    pub surface_to_mesh_max: f64,
    /// Mean distance from sampled surface points to the mesh.
    pub surface_to_mesh_mean: f64,
    /// Largest distance from a mesh vertex to the surfaces (an upper bound: the projection found).
    pub mesh_to_surface_max: f64,
    /// Mean distance from mesh vertices to the surfaces.
    pub mesh_to_surface_mean: f64,
    /// Largest gap between neighbouring surfaces at the ends and midpoints of shared mesh edges.
    pub max_boundary_gap: f64,
}

/// Parameter of corner `k` of a quad in its cell.
pub(crate) fn corner_param(cell: &FaceCell, k: usize) -> (f64, f64) {
    match (k + 4 - cell.rot as usize) % 4 {
        0 => (cell.u[0], cell.v[0]),
        1 => (cell.u[1], cell.v[0]),
        2 => (cell.u[1], cell.v[1]),
        _ => (cell.u[0], cell.v[1]),
    }
}

/// Closest point search on a surface from a start parameter by Newton's method on `|S(u, v) - p|²` (at most 8
/// steps, clamped to the domain). Returns the best distance met and its parameters.
pub fn project_point(s: &NurbsSurface, p: DVec3, u: f64, v: f64) -> (f64, f64, f64) {
    let (u0, u1) = s.domain_u();
    let (v0, v1) = s.domain_v();
    let (mut u, mut v) = (u.clamp(u0, u1), v.clamp(v0, v1));
    let mut best = (f64::INFINITY, u, v);
    for _ in 0..8 {
        let d = s.derivatives(u, v, 2);
        let r = d[0][0] - p;
        let dist = r.length();
        if dist < best.0 {
            best = (dist, u, v);
        }
        let (su, sv) = (d[1][0], d[0][1]);
        let f = r.dot(su);
        let g = r.dot(sv);
        let a = su.dot(su) + r.dot(d[2][0]);
        let b = su.dot(sv) + r.dot(d[1][1]);
        let c = sv.dot(sv) + r.dot(d[0][2]);
        let det = a * c - b * b;
        if !(det > 1e-300 && a > 0.0) {
            break;
        }
        let du = -(c * f - b * g) / det;
        let dv = -(a * g - b * f) / det;
        let (nu, nv) = ((u + du).clamp(u0, u1), (v + dv).clamp(v0, v1));
        if (nu - u).abs() < 1e-14 && (nv - v).abs() < 1e-14 {
            break;
        }
        (u, v) = (nu, nv);
    }
    let last = s.point(u, v).distance(p);
    if last < best.0 {
        best = (last, u, v);
    }
    best
}

/// Measures [`Deviations`] for surfaces whose quads lie in `cells` (one per quad of `topo`). Surface points are
/// sampled on a 3 x 3 grid per quad cell.
pub fn measure(
    mesh: &Mesh,
    topo: &QuadTopology,
    surfaces: &[NurbsSurface],
    cells: &[FaceCell],
) -> Deviations {
    let nf = topo.quads.len();
    if nf == 0 || cells.len() != nf || surfaces.is_empty() {
        return Deviations::default();
    }
    let bvh = TriangleBvh::new(mesh);
    let surf = |c: &FaceCell| surfaces.get(c.surface as usize);
    // Surface to mesh.
    let s2m: Vec<(f64, f64, usize)> = (0..nf)
        .into_par_iter()
        .map(|f| {
            let c = &cells[f];
            let Some(s) = surf(c) else {
                return (0.0, 0.0, 0);
            };
            let (mut mx, mut sum, mut n) = (0.0f64, 0.0, 0);
            let mut hint = Some(2 * f);
            for a in 0..3 {
                for b in 0..3 {
                    let u = c.u[0] + (c.u[1] - c.u[0]) * a as f64 / 2.0;
                    let v = c.v[0] + (c.v[1] - c.v[0]) * b as f64 / 2.0;
                    let p = s.point(u, v);
                    if let Some(cp) = bvh.closest_hinted(p, f64::INFINITY, hint) {
                        let d = cp.distance_squared.sqrt();
                        mx = mx.max(d);
                        sum += d;
                        n += 1;
                        hint = Some(cp.triangle);
                    }
                }
            }
            (mx, sum, n)
        })
        .collect();
    // Mesh vertices to surfaces: best over the quads around each vertex.
    let corner_d: Vec<f64> = (0..nf * 4)
        .into_par_iter()
        .map(|hc| {
            let (f, k) = (hc / 4, hc % 4);
            let c = &cells[f];
            let Some(s) = surf(c) else {
                return f64::INFINITY;
            };
            let (u, v) = corner_param(c, k);
            let p = topo.positions[topo.quads[f][k] as usize];
            project_point(s, p, u, v).0
        })
        .collect();
    let mut vd = vec![f64::INFINITY; topo.positions.len()];
    for (hc, d) in corner_d.iter().enumerate() {
        let v = topo.quads[hc / 4][hc % 4] as usize;
        vd[v] = vd[v].min(*d);
    }
    // Gaps along edges between different surfaces.
    let gaps: Vec<f64> = (0..nf * 4)
        .into_par_iter()
        .map(|h| {
            let h = h as u32;
            let Some(t) = topo.twin_of(h) else {
                return 0.0;
            };
            let (cf, ct) = (&cells[face(h) as usize], &cells[face(t) as usize]);
            if t < h || cf.surface == ct.surface {
                return 0.0;
            }
            let (Some(sf), Some(st)) = (surf(cf), surf(ct)) else {
                return 0.0;
            };
            let k = (h & 3) as usize;
            let kt = (t & 3) as usize;
            // h runs corner k -> k+1 of its face; t runs the same edge backwards.
            let (a0, a1) = (corner_param(cf, k), corner_param(cf, (k + 1) % 4));
            let (b0, b1) = (corner_param(ct, (kt + 1) % 4), corner_param(ct, kt));
            let mut g = 0.0f64;
            for w in [0.0, 0.5, 1.0] {
                let pa = sf.point(a0.0 + w * (a1.0 - a0.0), a0.1 + w * (a1.1 - a0.1));
                let pb = st.point(b0.0 + w * (b1.0 - b0.0), b0.1 + w * (b1.1 - b0.1));
                g = g.max(pa.distance(pb));
            }
            g
        })
        .collect();
    let (mut smax, mut ssum, mut sn) = (0.0f64, 0.0, 0usize);
    for (m, s, n) in s2m {
        smax = smax.max(m);
        ssum += s;
        sn += n;
    }
    let (mut vmax, mut vsum, mut vn) = (0.0f64, 0.0, 0usize);
    for d in vd.into_iter().filter(|d| d.is_finite()) {
        vmax = vmax.max(d);
        vsum += d;
        vn += 1;
    }
    Deviations {
        surface_to_mesh_max: smax,
        surface_to_mesh_mean: ssum / sn.max(1) as f64,
        mesh_to_surface_max: vmax,
        mesh_to_surface_mean: vsum / vn.max(1) as f64,
        max_boundary_gap: gaps.into_iter().fold(0.0, f64::max),
    }
}

/// Tessellates every surface to chord tolerance `tol` (metres) and gathers the triangles into one mesh in the
/// result's frame (surfaces are not welded to each other).
pub fn surfaces_to_mesh(result: &NurbsResult, tol: f64) -> Result<Mesh, NurbsError> {
    let parts: Vec<_> = result
        .surfaces
        .par_iter()
        .map(|s| tessellate_surface(s, tol))
        .collect::<Result<_, _>>()?;
    let mut positions = Vec::new();
    let mut tris = Vec::new();
    for p in parts {
        let base = positions.len() as u32;
        positions.extend_from_slice(&p.positions);
        tris.extend(p.triangles.iter().map(|t| t.map(|i| i + base)));
    }
    let mut m = Mesh::from_triangles(positions, &tris);
    m.origin = result.origin;
    Ok(m)
}
