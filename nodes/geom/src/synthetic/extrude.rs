//! Closed prisms from 2D outlines with holes: the caps are triangulated with a constrained
//! Delaunay triangulation (`spade`), the sides are quads split in two, all sharing vertices,
//! so the result is a closed, outward-oriented triangle mesh.

use crate::Mesh;
use glam::{DVec2, DVec3};
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};

/// Why an outline could not be extruded.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExtrudeError {
    /// A ring has fewer than 3 vertices or zero area.
    #[error("ring {ring} is degenerate")]
    DegenerateRing {
        /// Ring index (0 = outer).
        ring: usize,
    },
    /// Two vertices coincide, or rings cross or touch each other.
    #[error("ring {ring} crosses or touches another ring (vertex {vertex})")]
    Intersecting {
        /// Ring index (0 = outer).
        ring: usize,
        /// Vertex index in the ring.
        vertex: usize,
    },
    /// A coordinate is not finite.
    #[error("non-finite coordinate in ring {ring}")]
    NonFinite {
        /// Ring index.
        ring: usize,
    },
}

fn signed_area(r: &[DVec2]) -> f64 {
    let mut a = 0.0;
    for i in 0..r.len() {
        let (p, q) = (r[i], r[(i + 1) % r.len()]);
        a += p.x * q.y - q.x * p.y;
    }
    0.5 * a
}

fn inside_even_odd(p: DVec2, rings: &[Vec<DVec2>]) -> bool {
    let mut inside = false;
    for r in rings {
        for i in 0..r.len() {
            let (a, b) = (r[i], r[(i + 1) % r.len()]);
            if (a.y > p.y) != (b.y > p.y) {
                let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
                if x > p.x {
                    inside = !inside;
                }
            }
        }
    }
    inside
}

/// Extrudes the region inside `outer` and outside every ring of `holes` from depth `d0` to
/// `d1 > d0`. `map(q, d)` places the 2D point `q` at depth `d` in 3D and must be an affine map
/// with `(∂u, ∂v, ∂d)` right-handed (e.g. `|q, d| (d, q.x, q.y)` for outlines in the Y–Z plane
/// extruded along X). Ring orientation does not matter.
pub fn extrude(
    outer: &[DVec2],
    holes: &[Vec<DVec2>],
    d0: f64,
    d1: f64,
    map: impl Fn(DVec2, f64) -> DVec3,
) -> Result<Mesh, ExtrudeError> {
    let mut rings: Vec<Vec<DVec2>> = Vec::with_capacity(holes.len() + 1);
    for (ri, r) in std::iter::once(outer)
        .chain(holes.iter().map(Vec::as_slice))
        .enumerate()
    {
        if r.iter().any(|p| !p.is_finite()) {
            return Err(ExtrudeError::NonFinite { ring: ri });
        }
        let a = signed_area(r);
        if r.len() < 3 || a.abs() < 1e-12 {
            return Err(ExtrudeError::DegenerateRing { ring: ri });
        }
        // Outer counter-clockwise, holes clockwise: the solid is then on the left of each edge.
        let mut r = r.to_vec();
        if (a > 0.0) != (ri == 0) {
            r.reverse();
        }
        rings.push(r);
    }
    let all: Vec<DVec2> = rings.iter().flatten().copied().collect();
    let n = all.len();
    let mut cdt: ConstrainedDelaunayTriangulation<Point2<f64>> =
        ConstrainedDelaunayTriangulation::new();
    let mut handles = Vec::with_capacity(n);
    for (ri, r) in rings.iter().enumerate() {
        for (vi, p) in r.iter().enumerate() {
            let h = cdt
                .insert(Point2::new(p.x, p.y))
                .map_err(|_| ExtrudeError::NonFinite { ring: ri })?;
            if h.index() != handles.len() {
                return Err(ExtrudeError::Intersecting {
                    ring: ri,
                    vertex: vi,
                });
            }
            handles.push(h);
        }
    }
    let mut base = 0;
    for (ri, r) in rings.iter().enumerate() {
        for vi in 0..r.len() {
            let (a, b) = (handles[base + vi], handles[base + (vi + 1) % r.len()]);
            if cdt.try_add_constraint(a, b).len() != 1 {
                return Err(ExtrudeError::Intersecting {
                    ring: ri,
                    vertex: vi,
                });
            }
        }
        base += r.len();
    }
    let mut cap: Vec<[u32; 3]> = Vec::new();
    for f in cdt.inner_faces() {
        let v = f.vertices().map(|v| v.fix().index());
        if v.iter().any(|&i| i >= n) {
            continue;
        }
        let p = v.map(|i| all[i]);
        if !inside_even_odd((p[0] + p[1] + p[2]) / 3.0, &rings) {
            continue;
        }
        let cross = (p[1] - p[0]).perp_dot(p[2] - p[0]);
        let t = v.map(|i| i as u32);
        cap.push(if cross > 0.0 { t } else { [t[0], t[2], t[1]] });
    }
    let mut positions: Vec<DVec3> = all.iter().map(|&q| map(q, d0)).collect();
    positions.extend(all.iter().map(|&q| map(q, d1)));
    let top = n as u32;
    let mut tris: Vec<[u32; 3]> = Vec::with_capacity(cap.len() * 2 + n * 2);
    for t in &cap {
        tris.push([t[0], t[2], t[1]]); // bottom cap faces −d
        tris.push([t[0] + top, t[1] + top, t[2] + top]);
    }
    let mut base = 0u32;
    for r in &rings {
        let len = r.len() as u32;
        for i in 0..len {
            let (a, b) = (base + i, base + (i + 1) % len);
            tris.push([a, b, b + top]);
            tris.push([a, b + top, a + top]);
        }
        base += len;
    }
    Ok(Mesh::from_triangles(positions, &tris))
}
