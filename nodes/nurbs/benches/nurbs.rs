//! Benchmarks: fitting 100 sections of 500 points to a tolerance and lofting them (independent fits vs one common
//! knot vector), and curve/surface evaluation throughput.

#![allow(clippy::unwrap_used)] // Benchmark inputs are fixed and valid.

use divan::{Bencher, black_box};
use glam::DVec3;
use montedoro_nurbs::fit::{approximate_sections_to_tolerance, approximate_to_tolerance};
use montedoro_nurbs::skin::loft;
use montedoro_nurbs::tess::tessellate_surface;
use montedoro_nurbs::{NurbsCurve, Parametrization};

fn main() {
    divan::main();
}

/// Noisy closed vault-like profile: `n` points, first = last, about 8.4 m across.
fn profile(n: usize, k: usize) -> Vec<DVec3> {
    let phase = 0.05 * k as f64;
    (0..n)
        .map(|i| {
            let t = std::f64::consts::TAU * (i % (n - 1)) as f64 / (n - 1) as f64;
            let noise = 0.002 * ((i * 7919 + k * 104729) % 1000) as f64 / 1000.0;
            let r = 3.0 + 0.3 * (5.0 * t + phase).sin() + 0.1 * (13.0 * t).cos() + noise;
            DVec3::new(
                1.4 * r * t.cos(),
                r * t.sin(),
                0.1 * k as f64 + 0.2 * (2.0 * t + phase).sin(),
            )
        })
        .collect()
}

fn sections() -> Vec<Vec<DVec3>> {
    (0..100).map(|k| profile(500, k)).collect()
}

const TOL: f64 = 0.005;

/// 100 sections x 500 points, fitted to 5 mm with one common knot vector, then lofted (cubic in v).
#[divan::bench(sample_count = 10)]
fn fit_common_and_loft_100x500(b: Bencher) {
    let s = sections();
    b.bench(|| {
        let fits =
            approximate_sections_to_tolerance(black_box(&s), 3, TOL, Parametrization::ChordLength)
                .unwrap();
        let curves: Vec<NurbsCurve> = fits.into_iter().map(|f| f.curve).collect();
        loft(&curves, 3).unwrap()
    });
}

/// The same, but each section fitted independently (the loft then merges all their knot vectors).
#[divan::bench(sample_count = 5)]
fn fit_each_and_loft_100x500(b: Bencher) {
    let s = sections();
    b.bench(|| {
        let curves: Vec<NurbsCurve> = black_box(&s)
            .iter()
            .map(|p| {
                approximate_to_tolerance(p, 3, TOL, Parametrization::ChordLength)
                    .unwrap()
                    .curve
            })
            .collect();
        loft(&curves, 3).unwrap()
    });
}

fn test_curve() -> NurbsCurve {
    approximate_to_tolerance(&profile(500, 0), 3, TOL, Parametrization::ChordLength)
        .unwrap()
        .curve
}

/// 100 000 point evaluations of a cubic curve (non-rational).
#[divan::bench]
fn curve_point_100k(b: Bencher) {
    let c = test_curve();
    b.counter(divan::counter::ItemsCount::new(100_000usize))
        .bench(|| {
            let mut s = DVec3::ZERO;
            for i in 0..100_000 {
                s += c.point(black_box(i as f64 / 100_000.0));
            }
            s
        });
}

/// 100 000 evaluations of point + 2 derivatives of a rational circle.
#[divan::bench]
fn rational_curve_derivs2_100k(b: Bencher) {
    let c = NurbsCurve::circle(DVec3::ZERO, DVec3::X, DVec3::Y, 2.0).unwrap();
    b.counter(divan::counter::ItemsCount::new(100_000usize))
        .bench(|| {
            let mut s = DVec3::ZERO;
            for i in 0..100_000 {
                s += c.derivatives(black_box(i as f64 / 100_000.0), 2)[2];
            }
            s
        });
}

/// 100 000 point evaluations of a bicubic lofted surface.
#[divan::bench]
fn surface_point_100k(b: Bencher) {
    let s = sections();
    let fits =
        approximate_sections_to_tolerance(&s[..20], 3, TOL, Parametrization::ChordLength).unwrap();
    let curves: Vec<NurbsCurve> = fits.into_iter().map(|f| f.curve).collect();
    let (surf, _) = loft(&curves, 3).unwrap();
    b.counter(divan::counter::ItemsCount::new(100_000usize))
        .bench(|| {
            let mut acc = DVec3::ZERO;
            for i in 0..100_000usize {
                acc += surf.point(
                    black_box((i % 317) as f64 / 317.0),
                    (i / 317) as f64 / 316.0,
                );
            }
            acc
        });
}

/// Tessellating that surface to 1 mm chord error.
#[divan::bench(sample_count = 5)]
fn tessellate_loft_1mm(b: Bencher) {
    let s = sections();
    let fits =
        approximate_sections_to_tolerance(&s[..20], 3, TOL, Parametrization::ChordLength).unwrap();
    let curves: Vec<NurbsCurve> = fits.into_iter().map(|f| f.curve).collect();
    let (surf, _) = loft(&curves, 3).unwrap();
    b.bench(|| {
        tessellate_surface(black_box(&surf), 1e-3)
            .unwrap()
            .triangles
            .len()
    });
}
