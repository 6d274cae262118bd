//! Quad remeshing benchmark: a bumpy 1M-triangle torus to 40k pure quads, the size the issue
//! sets against Instant Meshes (about 10 s for 40k quads from a 270k-triangle scan here).

use glam::DVec3;
use montedoro_geom::Mesh;
use montedoro_geom::synthetic::shapes::torus;
use montedoro_mesh::quadremesh::{QuadRemeshOptions, quad_remesh};

fn main() {
    divan::main();
}

/// Torus of 1,000,000 triangles with a bump pattern so curvature varies.
fn bumpy_torus() -> Mesh {
    let mut m = torus(DVec3::ZERO, 3.0, 1.0, 1000, 500);
    for p in &mut m.positions {
        let u = p.y.atan2(p.x);
        let ring = DVec3::new(3.0 * u.cos(), 3.0 * u.sin(), 0.0);
        let d = *p - ring;
        let v = d.z.atan2(
            d.truncate().length()
                * if d.x * u.cos() + d.y * u.sin() >= 0.0 {
                    1.0
                } else {
                    -1.0
                },
        );
        *p = ring + d * (1.0 + 0.05 * (7.0 * u).sin() * (5.0 * v).cos());
    }
    m
}

#[divan::bench(sample_count = 3, sample_size = 1)]
fn torus_1m_to_40k_quads(bencher: divan::Bencher) {
    let m = bumpy_torus();
    let opts = QuadRemeshOptions {
        target_faces: 40_000,
        ..Default::default()
    };
    bencher.bench(|| quad_remesh(divan::black_box(&m), &opts).map(|r| r.1.faces));
}

#[divan::bench(sample_count = 3, sample_size = 1)]
fn torus_1m_to_100k_quads_adaptive(bencher: divan::Bencher) {
    let m = bumpy_torus();
    let opts = QuadRemeshOptions {
        target_faces: 100_000,
        adaptive: 50.0,
        ..Default::default()
    };
    bencher.bench(|| quad_remesh(divan::black_box(&m), &opts).map(|r| r.1.faces));
}
