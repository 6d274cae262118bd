//! Benchmarks of the synthetic scenes: the statue TIN at 2 M triangles and a church scan of
//! about 2 M points.

use montedoro_geom::synthetic::church::{ChurchModel, ChurchParams};
use montedoro_geom::synthetic::scan::ScanParams;
use montedoro_geom::synthetic::statue::{StatueParams, statue_mesh};

fn main() {
    divan::main();
}

/// Statue TIN at 2 M triangles (two calibration passes included).
#[divan::bench(sample_count = 3)]
fn statue_2m_triangles() -> usize {
    statue_mesh(&StatueParams {
        target_triangles: 2_000_000,
        ..Default::default()
    })
    .face_count()
}

/// Church scan from the six default stations at 0.3° (about 2 M points).
#[divan::bench(sample_count = 3)]
fn church_scan_2m_points(b: divan::Bencher) {
    let Ok(model) = ChurchModel::new(&ChurchParams::default()) else {
        return;
    };
    let params = ScanParams {
        angular_step_deg: 0.3,
        ..Default::default()
    };
    b.bench(|| model.scan(&params).map(|c| c.len()).unwrap_or(0));
}
