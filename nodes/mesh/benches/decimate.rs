//! Decimation of a 1.5M-triangle synthetic statue TIN to 10 % (quadric edge collapse).

use montedoro_geom::Mesh;
use montedoro_geom::synthetic::statue::{StatueParams, statue_mesh};
use montedoro_mesh::decimate::{DecimateOptions, Target, decimate};
use std::sync::OnceLock;

fn statue() -> &'static Mesh {
    static M: OnceLock<Mesh> = OnceLock::new();
    M.get_or_init(|| {
        statue_mesh(&StatueParams {
            target_triangles: 1_500_000,
            ..Default::default()
        })
    })
}

#[divan::bench(sample_count = 3)]
fn statue_1_5m_to_10_percent(bencher: divan::Bencher) {
    let m = statue();
    let opts = DecimateOptions {
        target: Target::Ratio(0.1),
        ..Default::default()
    };
    bencher.bench(|| decimate(divan::black_box(m), &opts).map(|r| r.0.face_count()));
}

fn main() {
    divan::main();
}
