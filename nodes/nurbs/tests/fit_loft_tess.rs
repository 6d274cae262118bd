//! Property tests for fitting, compatibility, lofting, grid fitting and tessellation: interpolation passes through
//! its points, approximation meets its tolerance, compatible curves share knots and keep their shapes, lofts pass
//! through their sections, and tessellations keep their chord error within tolerance.

#![allow(clippy::unwrap_used)] // A failing unwrap is a failing test.

mod common;

use common::{arb_curve, arb_surface, curve_distance};
use glam::DVec3;
use montedoro_nurbs::compat::make_compatible;
use montedoro_nurbs::fit::{
    approximate, approximate_sections_to_tolerance, approximate_to_tolerance, interpolate,
    parametrize,
};
use montedoro_nurbs::skin::{approximate_grid_to_tolerance, interpolate_grid, loft};
use montedoro_nurbs::tess::{tessellate_curve, tessellate_surface, triangle_chord_error};
use montedoro_nurbs::{NurbsCurve, NurbsError, NurbsSurface, Parametrization};
use proptest::prelude::*;

fn arb_points(min: usize, max: usize) -> impl Strategy<Value = Vec<DVec3>> {
    prop::collection::vec((-5.0f64..5.0, -5.0f64..5.0, -5.0f64..5.0), min..max).prop_map(|v| {
        // A random walk keeps consecutive points apart.
        let mut p = DVec3::ZERO;
        v.into_iter()
            .map(|(x, y, z)| {
                p += DVec3::new(x, y, z) + DVec3::new(0.5, 0.0, 0.0);
                p
            })
            .collect()
    })
}

fn method() -> impl Strategy<Value = Parametrization> {
    prop_oneof![
        Just(Parametrization::ChordLength),
        Just(Parametrization::Centripetal)
    ]
}

/// A noisy closed profile (like a section through a vault): `n` points on a wavy ellipse, first = last.
fn profile(n: usize, phase: f64, z: f64) -> Vec<DVec3> {
    (0..n)
        .map(|i| {
            let t = std::f64::consts::TAU * (i % (n - 1)) as f64 / (n - 1) as f64;
            let r = 3.0 + 0.3 * (5.0 * t + phase).sin() + 0.1 * (13.0 * t).cos();
            DVec3::new(
                r * t.cos() * 1.4,
                r * t.sin(),
                z + 0.2 * (2.0 * t + phase).sin(),
            )
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn interpolation_passes_through_points(pts in arb_points(2, 60), p in 1usize..=5, m in method()) {
        let c = interpolate(&pts, p, m).unwrap();
        let t = parametrize(&pts, m).unwrap();
        prop_assert_eq!(c.degree(), p.min(pts.len() - 1));
        for (q, &u) in pts.iter().zip(&t) {
            prop_assert!(c.point(u).distance(*q) <= 1e-10, "{}", c.point(u).distance(*q));
        }
    }

    #[test]
    fn approximation_meets_tolerance(pts in arb_points(3, 120), p in 2usize..=4, tol in 0.01f64..1.0) {
        let f = approximate_to_tolerance(&pts, p, tol, Parametrization::ChordLength).unwrap();
        prop_assert!(f.max_deviation <= tol);
        prop_assert!(f.mean_deviation <= f.max_deviation);
        // Re-measure independently of the reported numbers.
        for (q, &u) in pts.iter().zip(&f.params) {
            prop_assert!(f.curve.point(u).distance(*q) <= tol * (1.0 + 1e-12));
        }
        prop_assert!(f.curve.point(0.0).distance(pts[0]) <= 1e-12 * (1.0 + pts[0].length()));
    }

    #[test]
    fn fixed_count_least_squares_interpolates_ends(pts in arb_points(10, 80), p in 1usize..=4, extra in 0usize..6) {
        let count = (p + 1 + extra).min(pts.len() - 1);
        let f = approximate(&pts, p, count, Parametrization::ChordLength).unwrap();
        prop_assert_eq!(f.curve.control_points().len(), count.max(p.min(pts.len() - 1) + 1));
        prop_assert!(f.curve.point(0.0).distance(pts[0]) < 1e-12);
        prop_assert!(f.curve.point(1.0).distance(*pts.last().unwrap()) < 1e-9);
    }

    #[test]
    fn compatibility_equalises_knots_keeping_shapes(cs in prop::collection::vec(arb_curve(), 2..5)) {
        let out = make_compatible(&cs).unwrap();
        for (a, b) in cs.iter().zip(&out) {
            prop_assert_eq!(b.knots(), out[0].knots());
            prop_assert_eq!(b.degree(), out[0].degree());
            let s = a.control_points().iter().map(|p| p.abs().max_element()).fold(1.0, f64::max);
            prop_assert!(curve_distance(a, b, 200) <= 1e-12 * s, "{}", curve_distance(a, b, 200));
        }
    }

    #[test]
    fn loft_passes_through_sections(cs in prop::collection::vec(arb_curve(), 2..6), q in 1usize..=3) {
        // Space the sections out along z so that the chord-length parameters are well defined.
        let cs: Vec<NurbsCurve> = cs.iter().enumerate().map(|(k, c)| {
            let pts = c.control_points().iter().map(|p| *p + DVec3::new(0.0, 0.0, 30.0 * k as f64)).collect();
            NurbsCurve::new(c.degree(), c.knots().to_vec(), pts, c.weights().map(<[f64]>::to_vec)).unwrap()
        }).collect();
        match loft(&cs, q) {
            Ok((s, tv)) => {
                prop_assert_eq!(s.degree_v(), q.min(cs.len() - 1));
                for (c, &v) in cs.iter().zip(&tv) {
                    let sc = c.control_points().iter().map(|p| p.abs().max_element()).fold(1.0, f64::max);
                    for i in 0..=50 {
                        let u = i as f64 / 50.0;
                        prop_assert!(s.point(u, v).distance(c.point(u)) <= 1e-9 * sc);
                    }
                }
            }
            // Interpolating weights across very different rational sections may leave the positive cone.
            Err(NurbsError::LoftWeight { .. }) => {}
            Err(e) => prop_assert!(false, "{e}"),
        }
    }

    #[test]
    fn curve_tessellation_chord_error(c in arb_curve(), tol in 0.001f64..0.5) {
        let pl = tessellate_curve(&c, tol).unwrap();
        prop_assert_eq!(pl.params[0], 0.0);
        prop_assert_eq!(*pl.params.last().unwrap(), 1.0);
        for w in pl.params.windows(2) {
            prop_assert!(w[1] > w[0]);
            let (a, b) = (c.point(w[0]), c.point(w[1]));
            for k in 1..16 {
                let p = c.point(w[0] + (w[1] - w[0]) * k as f64 / 16.0);
                let ab = b - a;
                let t = if ab.length_squared() > 0.0 { ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0) } else { 0.0 };
                prop_assert!(p.distance(a + t * ab) <= tol * 1.05, "{} > {}", p.distance(a + t * ab), tol);
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]

    #[test]
    fn surface_tessellation_chord_error(s in arb_surface(), tol in 0.01f64..0.5, seed in any::<u64>()) {
        let m = tessellate_surface(&s, tol).unwrap();
        prop_assert_eq!(m.positions.len(), m.grid_u.len() * m.grid_v.len());
        prop_assert_eq!(m.triangles.len(), 2 * m.quads().len());
        let mut x = seed | 1;
        let mut rnd = || { x ^= x << 13; x ^= x >> 7; x ^= x << 17; (x >> 11) as f64 / (1u64 << 53) as f64 };
        for &t in m.triangles.iter().step_by(7) {
            let (a, b) = (rnd(), rnd());
            let (a, b) = if a + b > 1.0 { (1.0 - a, 1.0 - b) } else { (a, b) };
            let e = triangle_chord_error(&s, &m, t, [1.0 - a - b, a, b]);
            prop_assert!(e <= tol * 1.05, "{e} > {tol}");
        }
        for (p, uv) in m.positions.iter().zip(&m.params) {
            prop_assert!(p.distance(s.point(uv[0], uv[1])) < 1e-12 * (1.0 + p.length()));
        }
    }

    #[test]
    fn grid_interpolation_and_fit(nu in 3usize..12, nv in 3usize..12, p in 1usize..=3, q in 1usize..=3, amp in 0.0f64..2.0) {
        let f = |x: f64, y: f64| DVec3::new(x, y + 0.3 * x * x, amp * (x * 1.3).sin() * (y * 0.7).cos());
        let pts: Vec<DVec3> = (0..nu).flat_map(|i| (0..nv).map(move |j| f(i as f64, j as f64 * 1.5))).collect();
        let s = interpolate_grid(&pts, nu, nv, p, q, Parametrization::ChordLength).unwrap();
        let fit = approximate_grid_to_tolerance(&pts, nu, nv, p, q, 0.05).unwrap();
        prop_assert!(fit.max_deviation <= 0.05, "{}", fit.max_deviation);
        // Interpolation: the surface passes through the grid at the averaged parameters used by the fit.
        for i in 0..nu {
            for j in 0..nv {
                let (u, v) = (fit.params_u[i], fit.params_v[j]);
                prop_assert!(s.point(u, v).distance(pts[i * nv + j]) <= 1e-10);
                prop_assert!(fit.surface.point(u, v).distance(pts[i * nv + j]) <= 0.05);
            }
        }
    }
}

#[test]
fn sections_fit_with_common_knots_then_loft() {
    let sections: Vec<Vec<DVec3>> = (0..12)
        .map(|k| profile(300, 0.3 * k as f64, 0.5 * k as f64))
        .collect();
    let tol = 0.01;
    let fits =
        approximate_sections_to_tolerance(&sections, 3, tol, Parametrization::ChordLength).unwrap();
    assert!(fits.iter().all(|f| f.max_deviation <= tol));
    assert!(
        fits.iter()
            .all(|f| f.curve.knots() == fits[0].curve.knots())
    );
    let n = fits[0].curve.control_points().len();
    assert!(n < 150, "{n} control points");
    let curves: Vec<NurbsCurve> = fits.iter().map(|f| f.curve.clone()).collect();
    let (s, tv) = loft(&curves, 3).unwrap();
    assert_eq!(s.count_u(), n);
    for (k, f) in fits.iter().enumerate() {
        // Every section point is within tol of the loft at its fitted parameter.
        for (q, &u) in sections[k].iter().zip(&f.params) {
            assert!(s.point(u, tv[k]).distance(*q) <= tol + 1e-9);
        }
    }
    // Closed rings give a closed surface: the seam columns coincide.
    for j in 0..=10 {
        let v = j as f64 / 10.0;
        assert!(s.point(0.0, v).distance(s.point(1.0, v)) < 1e-9);
    }
}

#[test]
fn loft_of_circles_is_a_cylinder_and_extrusion_matches() {
    let rings: Vec<NurbsCurve> = (0..4)
        .map(|k| {
            NurbsCurve::circle(DVec3::new(0.0, 0.0, k as f64), DVec3::X, DVec3::Y, 2.0).unwrap()
        })
        .collect();
    let (s, _) = loft(&rings, 3).unwrap();
    let e = NurbsSurface::extrude(&rings[0], DVec3::new(0.0, 0.0, 3.0)).unwrap();
    for i in 0..=20 {
        for j in 0..=20 {
            let (u, v) = (i as f64 / 20.0, j as f64 / 20.0);
            let p = s.point(u, v);
            assert!((p.truncate().length() - 2.0).abs() < 1e-12);
            assert!((p.z - 3.0 * v).abs() < 1e-12);
            let n = s.normal(u, v).unwrap();
            assert!(
                (n - p.truncate().extend(0.0) / 2.0).length() < 1e-9
                    || (n + p.truncate().extend(0.0) / 2.0).length() < 1e-9
            );
            assert!(e.point(u, v).distance(p) < 1e-12);
        }
    }
    let b =
        NurbsSurface::bilinear(DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::new(1.0, 1.0, 1.0)).unwrap();
    assert!(b.point(0.5, 0.5).distance(DVec3::new(0.5, 0.5, 0.25)) < 1e-15);
    let m = tessellate_surface(&e, 1e-3).unwrap();
    // A cylinder of radius 2 with chord error 1e-3 needs about pi / acos(1 - 1e-3/2) ~ 70 segments around.
    assert!(
        m.grid_u.len() > 50 && m.grid_u.len() < 400,
        "{}",
        m.grid_u.len()
    );
    assert_eq!(m.grid_v.len(), 2);
}

#[test]
fn fitting_rejects_bad_input() {
    let nan = vec![DVec3::ZERO, DVec3::new(f64::NAN, 0.0, 0.0), DVec3::X];
    assert_eq!(
        interpolate(&nan, 3, Parametrization::ChordLength),
        Err(NurbsError::NonFinitePoint { index: 1 })
    );
    let dup = vec![DVec3::ZERO, DVec3::X, DVec3::X, DVec3::Y];
    assert_eq!(
        interpolate(&dup, 3, Parametrization::ChordLength),
        Err(NurbsError::CoincidentPoints { index: 1 })
    );
    // Approximation drops consecutive duplicates instead.
    assert!(approximate_to_tolerance(&dup, 3, 0.1, Parametrization::ChordLength).is_ok());
    assert_eq!(
        approximate_to_tolerance(&dup, 3, -1.0, Parametrization::ChordLength),
        Err(NurbsError::InvalidTolerance { value: -1.0 })
    );
    assert_eq!(
        interpolate(&[DVec3::ZERO], 3, Parametrization::ChordLength),
        Err(NurbsError::TooFewPoints {
            count: 1,
            needed: 2
        })
    );
    assert!(matches!(
        interpolate_grid(&[DVec3::ZERO; 5], 2, 3, 1, 1, Parametrization::ChordLength),
        Err(NurbsError::GridSize { .. })
    ));
}
