//! Benchmarks of C2M (1M points against a 1M-triangle mesh), BVH build and k-NN normals (1M points).
//! Sizes can be reduced with `MONTEDORO_BENCH_SCALE` (a divisor, default 1).

use montedoro_geom::c2m::{C2mOptions, cloud_to_bvh};
use montedoro_geom::ops::normals::{Orientation, estimate_normals};
use montedoro_geom::rng::Rng;
use montedoro_geom::spatial::TriangleBvh;
use montedoro_geom::{DVec3, Mesh, PointCloud};
use std::sync::OnceLock;

fn main() {
    divan::main();
}

fn scale() -> usize {
    std::env::var("MONTEDORO_BENCH_SCALE")
        .ok()
        .and_then(|s| s.parse().ok())
        .filter(|&s: &usize| s >= 1)
        .unwrap_or(1)
}

/// Displaced torus grid mesh with about `tris` triangles and a noisy cloud of `points` near it.
pub fn torus_scene(tris: usize, points: usize, seed: u64) -> (Mesh, PointCloud) {
    let nv = ((tris / 2) as f64 / 4.0).sqrt().max(4.0) as usize; // minor segments
    let nu = 4 * nv; // major segments
    let (big_r, r) = (3.0, 1.0);
    let bump = |u: f64, v: f64| 0.05 * (7.0 * u).sin() * (5.0 * v).cos();
    let at = |u: f64, v: f64| {
        let rr = r + bump(u, v);
        DVec3::new(
            (big_r + rr * v.cos()) * u.cos(),
            (big_r + rr * v.cos()) * u.sin(),
            rr * v.sin(),
        )
    };
    let tau = std::f64::consts::TAU;
    let mut pos = Vec::with_capacity(nu * nv);
    for i in 0..nu {
        for j in 0..nv {
            pos.push(at(tau * i as f64 / nu as f64, tau * j as f64 / nv as f64));
        }
    }
    let mut idx = Vec::with_capacity(2 * nu * nv);
    for i in 0..nu {
        for j in 0..nv {
            let id = |i: usize, j: usize| ((i % nu) * nv + (j % nv)) as u32;
            idx.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            idx.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    let mesh = Mesh::from_triangles(pos, &idx);
    let mut rng = Rng::new(seed);
    let pts = (0..points)
        .map(|_| {
            let (u, v) = (rng.range(0.0, tau), rng.range(0.0, tau));
            let p = at(u, v);
            p + DVec3::new(rng.normal(), rng.normal(), rng.normal()) * 0.01
        })
        .collect();
    (mesh, PointCloud::from_positions(pts))
}

fn scene() -> &'static (Mesh, PointCloud, TriangleBvh) {
    static S: OnceLock<(Mesh, PointCloud, TriangleBvh)> = OnceLock::new();
    S.get_or_init(|| {
        let n = 1_000_000 / scale();
        let (m, c) = torus_scene(n, n, 1);
        let b = TriangleBvh::new(&m);
        (m, c, b)
    })
}

#[divan::bench(sample_count = 3)]
fn bvh_build_1m_triangles() -> TriangleBvh {
    TriangleBvh::new(&scene().0)
}

#[divan::bench(sample_count = 3)]
fn c2m_1m_points_1m_triangles() -> f64 {
    let (m, c, b) = scene();
    cloud_to_bvh(c, m.origin, b, &C2mOptions::default())
        .map(|r| r.stats.mean)
        .unwrap_or(f64::NAN)
}

#[divan::bench(sample_count = 3)]
fn knn_normals_1m_points() -> usize {
    let c = &scene().1;
    estimate_normals(c, 10, Orientation::Outward)
        .normals
        .map_or(0, |n| n.len())
}

/// PCA only (open3d's `estimate_normals` without `orient_normals_consistent_tangent_plane`).
#[divan::bench(sample_count = 3)]
fn knn_normals_1m_points_unoriented() -> usize {
    let c = &scene().1;
    estimate_normals(c, 10, Orientation::Unoriented)
        .normals
        .map_or(0, |n| n.len())
}
