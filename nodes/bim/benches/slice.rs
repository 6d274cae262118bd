//! Benchmarks: slicing a 5M-point cloud into 100 sections with profiles (target ≤ 2 s), and
//! fitting and lofting 100 sections of 500 points (target ≤ 1 s).

use divan::Bencher;
use glam::DVec3;
use montedoro_bim::{
    LoftOptions, SectionAxis, SectionPlanes, SectionRange, SliceOptions, loft_point_sections,
    slice_cloud,
};
use montedoro_geom::PointCloud;
use montedoro_geom::rng::Rng;
use std::sync::OnceLock;

fn main() {
    divan::main();
}

/// A 10 m-high round tower of radius 5 m with 0.6 m thick walls: 5M points on its inner and
/// outer faces, 3 mm noise, 0.2 % outliers.
fn tower() -> &'static PointCloud {
    static C: OnceLock<PointCloud> = OnceLock::new();
    C.get_or_init(|| {
        let mut rng = Rng::new(7);
        let n = 5_000_000;
        let mut pts = Vec::with_capacity(n);
        for i in 0..n {
            let th = rng.range(0.0, std::f64::consts::TAU);
            let r = if i % 2 == 0 { 5.0 } else { 5.6 } + 0.003 * rng.normal();
            let r = if rng.uniform() < 0.002 {
                r + rng.range(-1.0, 1.0)
            } else {
                r
            };
            pts.push(DVec3::new(r * th.cos(), r * th.sin(), rng.range(0.0, 10.0)));
        }
        PointCloud::from_positions(pts)
    })
}

#[divan::bench(sample_count = 5)]
fn slice_5m_points_100_sections(b: Bencher) {
    let cloud = tower();
    let planes = SectionPlanes::Family {
        axis: SectionAxis::Z,
        origin: DVec3::new(0.0, 0.0, 0.05),
        spacing: 0.1,
        range: SectionRange::Count(100),
    };
    let o = SliceOptions::default();
    b.bench(|| {
        let s = slice_cloud(cloud, &planes, &o).unwrap_or_default();
        assert_eq!(s.len(), 100);
        s
    });
}

fn rings() -> Vec<Vec<DVec3>> {
    let mut rng = Rng::new(3);
    (0..100)
        .map(|k| {
            let z = k as f64 * 0.1;
            let (a, b) = (3.0 + 0.5 * (z * 0.7).sin(), 2.0 + 0.3 * (z * 0.4).cos());
            (0..500)
                .map(|i| {
                    let t = std::f64::consts::TAU * i as f64 / 500.0;
                    DVec3::new(a * t.cos(), b * t.sin(), z)
                        + DVec3::new(rng.normal(), rng.normal(), 0.0) * 0.002
                })
                .collect()
        })
        .collect()
}

#[divan::bench(sample_count = 5)]
fn fit_and_loft_100_sections_of_500_points(b: Bencher) {
    let secs = rings();
    let o = LoftOptions {
        fit_tolerance: 0.01,
        ..Default::default()
    };
    b.bench(|| loft_point_sections(&secs, true, &o).map(|l| l.section_params.len()));
}
