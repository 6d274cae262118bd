//! Closed, outward-oriented reference shapes (box, UV sphere, torus) with known topology,
//! area and volume, for tests and as building blocks of larger scenes.

use crate::Mesh;
use glam::DVec3;
use std::f64::consts::TAU;

/// Closed triangle mesh of the box `[min, max]` (8 vertices, 12 triangles, outward normals).
pub fn box_mesh(min: DVec3, max: DVec3) -> Mesh {
    let (a, b) = (min.min(max), min.max(max));
    let p = |i: u32| {
        DVec3::new(
            if i & 1 != 0 { b.x } else { a.x },
            if i & 2 != 0 { b.y } else { a.y },
            if i & 4 != 0 { b.z } else { a.z },
        )
    };
    let positions = (0..8).map(p).collect();
    // Quads (outward, counter-clockwise seen from outside), split into triangles.
    let quads: [[u32; 4]; 6] = [
        [0, 2, 3, 1], // z = min
        [4, 5, 7, 6], // z = max
        [0, 1, 5, 4], // y = min
        [2, 6, 7, 3], // y = max
        [0, 4, 6, 2], // x = min
        [1, 3, 7, 5], // x = max
    ];
    let tris: Vec<[u32; 3]> = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    Mesh::from_triangles(positions, &tris)
}

/// Closed quad mesh of the box `[min, max]` (8 vertices, 6 quads, outward).
pub fn box_quads(min: DVec3, max: DVec3) -> Mesh {
    let t = box_mesh(min, max);
    let quads: [[u32; 4]; 6] = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    Mesh::from_quads(t.positions, &quads)
}

/// Closed triangle UV sphere: `segments ≥ 3` around, `rings ≥ 2` from pole to pole, outward.
pub fn uv_sphere(center: DVec3, radius: f64, segments: u32, rings: u32) -> Mesh {
    let (segments, rings) = (segments.max(3), rings.max(2));
    let mut positions = vec![center + DVec3::Z * radius];
    for r in 1..rings {
        let theta = std::f64::consts::PI * f64::from(r) / f64::from(rings);
        for s in 0..segments {
            let phi = TAU * f64::from(s) / f64::from(segments);
            positions.push(
                center
                    + radius
                        * DVec3::new(
                            theta.sin() * phi.cos(),
                            theta.sin() * phi.sin(),
                            theta.cos(),
                        ),
            );
        }
    }
    positions.push(center - DVec3::Z * radius);
    let south = positions.len() as u32 - 1;
    let ring = |r: u32, s: u32| 1 + (r - 1) * segments + s % segments;
    let mut tris = Vec::new();
    for s in 0..segments {
        tris.push([0, ring(1, s), ring(1, s + 1)]);
        tris.push([south, ring(rings - 1, s + 1), ring(rings - 1, s)]);
    }
    for r in 1..rings - 1 {
        for s in 0..segments {
            let (a, b, c, d) = (
                ring(r, s),
                ring(r, s + 1),
                ring(r + 1, s),
                ring(r + 1, s + 1),
            );
            tris.push([a, c, d]);
            tris.push([a, d, b]);
        }
    }
    Mesh::from_triangles(positions, &tris)
}

/// Closed triangle torus around the Z axis through `center` (genus 1), outward:
/// tube radius `minor` around a circle of radius `major`, `nu ≥ 3` × `nv ≥ 3` quads split.
pub fn torus(center: DVec3, major: f64, minor: f64, nu: u32, nv: u32) -> Mesh {
    let (nu, nv) = (nu.max(3), nv.max(3));
    let mut positions = Vec::with_capacity((nu * nv) as usize);
    for i in 0..nu {
        let u = TAU * f64::from(i) / f64::from(nu);
        for j in 0..nv {
            let v = TAU * f64::from(j) / f64::from(nv);
            let r = major + minor * v.cos();
            positions.push(center + DVec3::new(r * u.cos(), r * u.sin(), minor * v.sin()));
        }
    }
    let id = |i: u32, j: u32| (i % nu) * nv + j % nv;
    let mut tris = Vec::new();
    for i in 0..nu {
        for j in 0..nv {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            tris.push([a, b, c]);
            tris.push([a, c, d]);
        }
    }
    Mesh::from_triangles(positions, &tris)
}
