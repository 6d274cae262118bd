//! Property tests: knot insertion, refinement, degree elevation, reparametrisation and reversal keep curves and
//! surfaces geometrically unchanged; derivatives match finite differences; arc length of a circle and a line.

#![allow(clippy::unwrap_used)] // A failing unwrap is a failing test.

mod common;

use common::{arb_curve, arb_surface, curve_distance};
use glam::DVec3;
use montedoro_nurbs::{NurbsCurve, NurbsError};
use proptest::prelude::*;

fn scale(c: &NurbsCurve) -> f64 {
    c.control_points()
        .iter()
        .map(|p| p.abs().max_element())
        .fold(1.0, f64::max)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn knot_insertion_keeps_shape(c in arb_curve(), t in 0.01f64..0.99, times in 1usize..3) {
        let s = c.knots().iter().filter(|&&k| k == t).count();
        prop_assume!(s + times <= c.degree());
        let d = c.insert_knot(t, times).unwrap();
        prop_assert_eq!(d.control_points().len(), c.control_points().len() + times);
        prop_assert!(curve_distance(&c, &d, 200) <= 1e-12 * scale(&c));
    }

    #[test]
    fn split_pieces_are_the_curve(c in arb_curve(), f in 0.01f64..0.99) {
        let (a, b) = c.domain();
        let t = a + f * (b - a);
        let (l, r) = c.split_at(t).expect("split");
        prop_assert_eq!(l.domain(), (a, t));
        prop_assert_eq!(r.domain(), (t, b));
        let s = scale(&c);
        for k in 0..=20 {
            let x = k as f64 / 20.0;
            prop_assert!(l.point(a + x * (t - a)).distance(c.point(a + x * (t - a))) <= 1e-9 * s);
            prop_assert!(r.point(t + x * (b - t)).distance(c.point(t + x * (b - t))) <= 1e-9 * s);
        }
    }

    #[test]
    fn refinement_keeps_shape(c in arb_curve(), xs in prop::collection::vec(0.01f64..0.99, 1..12)) {
        match c.refine_knots(&xs) {
            Ok(d) => {
                prop_assert_eq!(d.control_points().len(), c.control_points().len() + xs.len());
                prop_assert!(curve_distance(&c, &d, 200) <= 1e-12 * scale(&c));
            }
            Err(NurbsError::InsertMultiplicity { .. }) => {}
            Err(e) => prop_assert!(false, "{e}"),
        }
    }

    #[test]
    fn degree_elevation_keeps_shape(c in arb_curve(), t in 1usize..4) {
        let d = c.elevate_degree(t).unwrap();
        prop_assert_eq!(d.degree(), c.degree() + t);
        prop_assert!(curve_distance(&c, &d, 200) <= 1e-12 * scale(&c), "dist {}", curve_distance(&c, &d, 200));
    }

    #[test]
    fn reparametrise_and_reverse(c in arb_curve(), a in -5.0f64..5.0, w in 0.1f64..10.0) {
        let d = c.reparametrize(a, a + w).unwrap();
        prop_assert_eq!(d.domain(), (a, a + w));
        prop_assert!(curve_distance(&c, &d, 100) <= 1e-12 * scale(&c));
        let r = c.reversed();
        for i in 0..=50 {
            let u = i as f64 / 50.0;
            prop_assert!(r.point(1.0 - u).distance(c.point(u)) <= 1e-12 * scale(&c));
        }
    }

    #[test]
    fn derivatives_match_finite_differences(c in arb_curve(), u in 0.05f64..0.95) {
        // Stay inside one span so the derivative is smooth at the sample.
        let h = 1e-6;
        prop_assume!(c.knots().iter().all(|&k| (k - u).abs() > 2.0 * h));
        let d = c.derivatives(u, 2);
        let fd = (c.point(u + h) - c.point(u - h)) / (2.0 * h);
        prop_assert!((d[0] - c.point(u)).length() <= 1e-12 * scale(&c));
        prop_assert!((d[1] - fd).length() <= 1e-5 * (1.0 + d[1].length()), "{:?} vs {:?}", d[1], fd);
        let d1p = c.derivatives(u + h, 1)[1];
        let d1m = c.derivatives(u - h, 1)[1];
        let fd2 = (d1p - d1m) / (2.0 * h);
        prop_assert!((d[2] - fd2).length() <= 1e-4 * (1.0 + d[2].length()));
    }

    #[test]
    fn closest_point_is_no_worse_than_samples(c in arb_curve(), q in (-10.0f64..10.0, -10.0f64..10.0, -10.0f64..10.0)) {
        let q = DVec3::new(q.0, q.1, q.2);
        let cp = c.closest_point(q);
        prop_assert!((c.point(cp.param) - cp.point).length() < 1e-12 * scale(&c));
        let best_sample = (0..=2000).map(|i| c.point(i as f64 / 2000.0).distance(q)).fold(f64::INFINITY, f64::min);
        prop_assert!(cp.distance <= best_sample + 1e-12 * scale(&c), "{} > {}", cp.distance, best_sample);
    }

    #[test]
    fn surface_knot_ops_keep_shape(s in arb_surface(), xu in prop::collection::vec(0.01f64..0.99, 0..4),
                                   xv in prop::collection::vec(0.01f64..0.99, 0..4), tu in 0usize..3, tv in 0usize..3) {
        let sc = s.control_points().iter().map(|p| p.abs().max_element()).fold(1.0, f64::max);
        let Ok(r) = s.refine_knots_u(&xu).and_then(|r| r.refine_knots_v(&xv)) else { return Ok(()) };
        let e = r.elevate_degree_u(tu).unwrap().elevate_degree_v(tv).unwrap();
        let t = e.transposed();
        for i in 0..=12 {
            for j in 0..=12 {
                let (u, v) = (i as f64 / 12.0, j as f64 / 12.0);
                let p = s.point(u, v);
                prop_assert!(p.distance(r.point(u, v)) <= 1e-12 * sc);
                prop_assert!(p.distance(e.point(u, v)) <= 1e-12 * sc);
                prop_assert!(p.distance(t.point(v, u)) <= 1e-12 * sc);
            }
        }
    }
}

#[test]
fn circle_arc_length_and_curvature() {
    let r = 2.5;
    let c = NurbsCurve::circle(DVec3::new(1.0, -2.0, 0.5), DVec3::X, DVec3::Y, r).unwrap();
    for tol in [1e-6, 1e-9, 1e-11] {
        let l = c.length(tol);
        assert!(
            (l - 2.0 * std::f64::consts::PI * r).abs() <= tol,
            "tol {tol}: {l}"
        );
    }
    for i in 0..20 {
        let u = i as f64 / 20.0;
        assert!((c.point(u).distance(DVec3::new(1.0, -2.0, 0.5)) - r).abs() < 1e-12);
        assert!((c.curvature_radius(u) - r).abs() < 1e-10);
    }
    // Quarter of the length is the quarter point (the circle is traversed at non-uniform speed).
    let quarter = c.param_at_length(0.5 * std::f64::consts::PI * r, 1e-11);
    assert!((quarter - 0.25).abs() < 1e-9, "{quarter}");
    let third = c.param_at_length(2.0 * std::f64::consts::PI * r / 3.0, 1e-11);
    let p = c.point(third) - DVec3::new(1.0, -2.0, 0.5);
    let angle = p.y.atan2(p.x);
    assert!(
        (angle - 2.0 * std::f64::consts::PI / 3.0).abs() < 1e-9,
        "{angle}"
    );
}

#[test]
fn line_arc_length_after_elevation() {
    let l = NurbsCurve::line(DVec3::ZERO, DVec3::new(3.0, 4.0, 12.0)).unwrap();
    // Elevate and insert knots so that the parametrisation is non-trivial.
    let e = l
        .elevate_degree(3)
        .unwrap()
        .refine_knots(&[0.2, 0.5, 0.5])
        .unwrap();
    assert!((e.length(1e-12) - 13.0).abs() < 1e-11);
    let u = e.param_at_length(6.5, 1e-12);
    assert!(e.point(u).distance(DVec3::new(1.5, 2.0, 6.0)) < 1e-10);
    assert!(e.curvature(0.3) < 1e-12);
    assert_eq!(l.curvature_radius(0.3), f64::INFINITY);
}

#[test]
fn constructor_errors_are_concrete() {
    let p = vec![DVec3::ZERO, DVec3::X, DVec3::Y];
    assert_eq!(
        NurbsCurve::new(2, vec![0.0, 0.0, 0.0, 1.0, 1.0], p.clone(), None),
        Err(NurbsError::KnotCount {
            expected: 6,
            found: 5
        })
    );
    assert_eq!(
        NurbsCurve::new(2, vec![0.0, 0.0, 0.0, 1.0, 0.5, 1.0], p.clone(), None),
        Err(NurbsError::DecreasingKnots { index: 4 })
    );
    assert_eq!(
        NurbsCurve::new(1, vec![0.0, 0.0, 0.0, 1.0, 1.0], p.clone(), None),
        Err(NurbsError::KnotMultiplicity {
            index: 0,
            multiplicity: 3,
            max: 2
        })
    );
    assert_eq!(
        NurbsCurve::new(
            2,
            vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0],
            p.clone(),
            Some(vec![1.0, -1.0, 1.0])
        ),
        Err(NurbsError::InvalidWeight {
            index: 1,
            value: -1.0
        })
    );
    assert_eq!(
        NurbsCurve::new(2, vec![0.0, 0.0, 0.0, f64::NAN, 1.0, 1.0], p.clone(), None),
        Err(NurbsError::NonFiniteKnot { index: 3 })
    );
    let mut q = p.clone();
    q[2].z = f64::INFINITY;
    assert_eq!(
        NurbsCurve::new(2, vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0], q, None),
        Err(NurbsError::NonFinitePoint { index: 2 })
    );
    assert_eq!(
        NurbsCurve::new(2, vec![1.0; 6], p.clone(), None),
        Err(NurbsError::KnotMultiplicity {
            index: 0,
            multiplicity: 4,
            max: 3
        })
    );
    assert!(matches!(
        NurbsCurve::new(0, vec![0.0, 1.0, 2.0, 3.0], p, None),
        Err(NurbsError::InvalidDegree { .. })
    ));
}
