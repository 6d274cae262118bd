//! Closed prisms from 2D outlines with holes: the caps are triangulated with a constrained
//! Delaunay triangulation (`spade`), the sides are quads split in two, all sharing vertices,
//! so the result is a closed, outward-oriented triangle mesh.

use crate::Mesh;
use crate::rings::{orient_rings, triangulate_rings};
use glam::{DVec2, DVec3};

/// Why an outline cannot be extruded.
pub use crate::rings::RingError as ExtrudeError;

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
    let rings = orient_rings(outer, holes)?;
    let cap = triangulate_rings(&rings)?;
    let all: Vec<DVec2> = rings.iter().flatten().copied().collect();
    let n = all.len();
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
