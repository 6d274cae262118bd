//! Quad test models: open grids over a height function, closed tori (no singularities), and Catmull–Clark
//! refined cubes (eight valence-3 vertices), for tests, benchmarks and the example table.

use crate::subdivide::catmull_clark;
use glam::DVec3;
use montedoro_geom::Mesh;
use montedoro_geom::synthetic::shapes::box_quads;
use std::f64::consts::TAU;

/// Open `nu x nv` grid of quads with vertex `(i, j)` at `at(i / nu, j / nv)` (index `i * (nv + 1) + j`),
/// counter-clockwise seen from +z when `at` is the identity on the plane.
pub fn quad_grid(nu: u32, nv: u32, at: impl Fn(f64, f64) -> DVec3) -> Mesh {
    let (nu, nv) = (nu.max(1), nv.max(1));
    let mut pos = Vec::with_capacity(((nu + 1) * (nv + 1)) as usize);
    for i in 0..=nu {
        for j in 0..=nv {
            pos.push(at(
                f64::from(i) / f64::from(nu),
                f64::from(j) / f64::from(nv),
            ));
        }
    }
    let id = |i: u32, j: u32| i * (nv + 1) + j;
    let mut quads = Vec::with_capacity((nu * nv) as usize);
    for i in 0..nu {
        for j in 0..nv {
            quads.push([id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    Mesh::from_quads(pos, &quads)
}

/// Closed torus of `nu x nv` quads around the z axis (major radius `major`, tube radius `minor`), outward; every
/// vertex has valence 4.
pub fn quad_torus(nu: u32, nv: u32, major: f64, minor: f64) -> Mesh {
    let (nu, nv) = (nu.max(3), nv.max(3));
    let mut pos = Vec::with_capacity((nu * nv) as usize);
    for i in 0..nu {
        let u = TAU * f64::from(i) / f64::from(nu);
        for j in 0..nv {
            let v = TAU * f64::from(j) / f64::from(nv);
            let r = major + minor * v.cos();
            pos.push(DVec3::new(r * u.cos(), r * u.sin(), minor * v.sin()));
        }
    }
    let id = |i: u32, j: u32| (i % nu) * nv + j % nv;
    let mut quads = Vec::with_capacity((nu * nv) as usize);
    for i in 0..nu {
        for j in 0..nv {
            quads.push([id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    Mesh::from_quads(pos, &quads)
}

/// The cube `[-1, 1]³` as 6 quads, Catmull–Clark subdivided `levels` times (`6 · 4^levels` quads).
pub fn cc_cube(levels: u32) -> Mesh {
    let mut m = box_quads(DVec3::splat(-1.0), DVec3::splat(1.0));
    for _ in 0..levels {
        match catmull_clark(&m) {
            Ok(n) => m = n,
            Err(_) => break,
        }
    }
    m
}

/// A sphere-like quad layout with singularities of valence 3, 5 and 6: a coarse triangle UV sphere
/// (`segments` around, `rings` pole to pole) split into quads, then Catmull–Clark subdivided `levels` times.
pub fn quad_sphere(segments: u32, rings: u32, levels: u32) -> Mesh {
    let t = montedoro_geom::synthetic::shapes::uv_sphere(DVec3::ZERO, 1.0, segments, rings);
    let mut m = crate::subdivide::split_polygons(&t);
    for _ in 0..levels {
        match catmull_clark(&m) {
            Ok(n) => m = n,
            Err(_) => break,
        }
    }
    m
}

/// The box `[min, max]` as 6 quads, each split linearly `levels` times (`6 · 4^levels` flat quads, sharp edges).
pub fn split_box(min: DVec3, max: DVec3, levels: u32) -> Mesh {
    let mut m = box_quads(min, max);
    for _ in 0..levels {
        m = crate::subdivide::split_polygons(&m);
    }
    m
}
