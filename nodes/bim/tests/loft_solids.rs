//! Lofts pass through their sections; extrusions, caps and solids from profiles are closed,
//! consistently oriented and have the analytic volume.

// A test that meets an unexpected error should stop right there.
#![allow(clippy::unwrap_used)]

use glam::{DVec2, DVec3};
use montedoro_bim::geom2d::signed_area;
use montedoro_bim::loft::*;
use montedoro_geom::ops::mesh_stats::mesh_stats;
use montedoro_geom::rng::Rng;
use montedoro_geom::{Plane, Polyline};
use proptest::prelude::*;
use std::f64::consts::TAU;

/// A noisy ellipse ring at height z with `n` points, starting at angle `phase`, clockwise when
/// `cw`.
fn ring(z: f64, a: f64, b: f64, n: usize, phase: f64, cw: bool, rng: &mut Rng) -> Vec<DVec3> {
    (0..n)
        .map(|i| {
            let mut t = phase + TAU * i as f64 / n as f64;
            if cw {
                t = -t;
            }
            DVec3::new(a * t.cos(), b * t.sin(), z)
                + DVec3::new(rng.normal(), rng.normal(), 0.0) * 0.001
        })
        .collect()
}

fn max_dist_to_iso(l: &Loft, sections: &[Vec<DVec3>]) -> f64 {
    let s = &l.surface.nurbs[0];
    let mut worst = 0.0f64;
    for (k, sec) in sections.iter().enumerate() {
        let iso = s.iso_curve_v(l.section_params[k]).unwrap();
        for p in sec.iter().step_by(7) {
            worst = worst.max(iso.closest_point(*p).distance);
        }
    }
    worst
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 8, .. ProptestConfig::default() })]

    /// Closed rings with different point counts, seams and windings loft into a surface whose
    /// iso-curves at the section parameters pass within the fit tolerance of every section point.
    #[test]
    fn loft_of_closed_rings_passes_through_its_sections(seed in 0u64..1000, k in 3usize..7) {
        let mut rng = Rng::new(seed);
        let sections: Vec<Vec<DVec3>> = (0..k)
            .map(|i| {
                let n = 60 + rng.below(80) as usize;
                let a = 2.0 + 0.3 * (i as f64).sin();
                ring(i as f64 * 0.7, a, 1.2 + 0.1 * i as f64, n, rng.range(0.0, TAU), rng.uniform() < 0.5, &mut rng)
            })
            .collect();
        let o = LoftOptions { fit_tolerance: 0.004, ..Default::default() };
        let l = loft_point_sections(&sections, true, &o).unwrap();
        prop_assert!(l.fit_max_deviation <= 0.004 + 1e-12);
        let d = max_dist_to_iso(&l, &sections);
        prop_assert!(d <= 0.004 + 1e-6, "section point {} from the surface", d);
        // Aligned: the surface does not twist, so its mid iso-curve stays an ellipse-like ring
        // (no point near the axis).
        let s = &l.surface.nurbs[0];
        for j in 0..40 {
            let p = s.point(j as f64 / 40.0, 0.5);
            prop_assert!(p.truncate().length() > 1.0, "twisted loft at {}", p);
        }
        // The preview mesh is welded along the seam: only the two end rings are boundaries.
        let st = mesh_stats(&l.surface.mesh).unwrap();
        prop_assert_eq!(st.boundary_loops, 2);
    }
}

#[test]
fn loft_of_open_arcs_and_of_curves() {
    let mut rng = Rng::new(4);
    let sections: Vec<Vec<DVec3>> = (0..5)
        .map(|i| {
            let x = i as f64 * 0.5;
            let mut v: Vec<DVec3> = (0..=100)
                .map(|j| {
                    let t = std::f64::consts::PI * j as f64 / 100.0;
                    DVec3::new(x, 2.0 * t.cos(), 3.0 + 1.5 * t.sin() + 0.001 * rng.normal())
                })
                .collect();
            if i % 2 == 1 {
                v.reverse(); // alignment must flip these back
            }
            v
        })
        .collect();
    let l = loft_point_sections(&sections, false, &LoftOptions::default()).unwrap();
    assert!(max_dist_to_iso(&l, &sections) <= 0.005 + 1e-6);
    let s = &l.surface.nurbs[0];
    // u runs the same way on every section: S(0, v) stays at y = +2.
    for k in 0..5 {
        assert!((s.point(0.0, l.section_params[k]).y - 2.0).abs() < 0.01);
    }
    let st = mesh_stats(&l.surface.mesh).unwrap();
    assert_eq!(st.boundary_loops, 1);
    assert!(
        (st.area
            - std::f64::consts::PI
                * 0.5
                * (3.0 * 3.5 - ((3.0 * 2.0 + 1.5) * (2.0 + 4.5f64)).sqrt())
                * 2.0)
            .abs()
            < 0.1,
        "area {}",
        st.area
    );
    // Curves given directly.
    let c: Vec<_> = (0..3)
        .map(|i| {
            montedoro_nurbs::NurbsCurve::line(
                DVec3::new(0.0, 0.0, i as f64),
                DVec3::new(1.0, 0.0, i as f64),
            )
            .unwrap()
        })
        .collect();
    let l = loft_curves(&c, &LoftOptions::default()).unwrap();
    let st = mesh_stats(&l.surface.mesh).unwrap();
    assert!((st.area - 2.0).abs() < 1e-9);
    assert!(matches!(
        loft_curves(&c[..1], &LoftOptions::default()),
        Err(LoftError::TooFewSections { .. })
    ));
}

#[test]
fn aligning_rings_rotates_and_reverses() {
    let mut rng = Rng::new(1);
    let a = ring(0.0, 1.0, 1.0, 40, 0.0, false, &mut rng);
    let b = ring(1.0, 1.0, 1.0, 40, 2.0, true, &mut rng);
    let mut v = vec![a.clone(), b];
    align_sections(&mut v, true);
    assert!(v[1][0].truncate().distance(a[0].truncate()) < 0.2);
    // Same winding now: the second point goes the same way round.
    assert!((v[1][1] - v[1][0]).truncate().dot((a[1] - a[0]).truncate()) > 0.0);
}

fn wall_outline() -> (Vec<DVec2>, Vec<Vec<DVec2>>) {
    // A 6 m × 5 m gabled wall with a door and a round window.
    let outer = vec![
        DVec2::new(0.0, 0.0),
        DVec2::new(6.0, 0.0),
        DVec2::new(6.0, 4.0),
        DVec2::new(3.0, 5.0),
        DVec2::new(0.0, 4.0),
    ];
    let door = vec![
        DVec2::new(2.3, 0.3),
        DVec2::new(3.7, 0.3),
        DVec2::new(3.7, 2.5),
        DVec2::new(2.3, 2.5),
    ];
    let window: Vec<DVec2> = (0..48)
        .map(|i| DVec2::new(3.0, 3.6) + 0.4 * DVec2::from_angle(TAU * i as f64 / 48.0))
        .collect();
    (outer, vec![door, window])
}

#[test]
fn wall_solid_with_openings_is_closed_with_the_analytic_volume() {
    let (outer, holes) = wall_outline();
    let area = signed_area(&outer) - holes.iter().map(|h| signed_area(h).abs()).sum::<f64>();
    // A vertical wall plane at an angle, like a façade not aligned with the axes.
    let plane = Plane::new(DVec3::new(10.0, -3.0, 0.5), DVec3::new(0.6, 0.8, 0.0)).unwrap();
    let s = solid_from_profile(&plane, &outer, &holes, (-0.3, 0.35)).unwrap();
    assert!(s.closed);
    let st = mesh_stats(&s.mesh).unwrap();
    assert_eq!(st.boundary_edges, 0);
    assert_eq!(st.non_manifold_edges, 0);
    assert!(st.is_consistently_oriented);
    assert!(
        (st.volume - area * 0.65).abs() < 1e-9 * area,
        "volume {} vs {}",
        st.volume,
        area * 0.65
    );
    // Genus 2: the two openings go through.
    assert_eq!(st.genus, Some(2));
    // Three side faces (outer ring, two holes) + two cap supports; two planar faces.
    assert_eq!(s.nurbs.len(), 5);
    assert_eq!(s.planar_faces.len(), 2);
    assert_eq!(s.planar_faces[0].holes.len(), 2);
    for f in &s.planar_faces {
        for p in &f.outer {
            assert!(f.plane.signed_distance(*p).abs() < 1e-9);
        }
    }
    // The side NURBS of the outer ring passes through the outline's corners at both depths.
    let side = &s.nurbs[0];
    let c = side.point(0.0, 0.0);
    assert!(c.distance(plane.to_3d(outer[0]) - plane.normal * 0.3) < 1e-9);
    let c = side.point(0.0, 1.0);
    assert!(c.distance(plane.to_3d(outer[0]) + plane.normal * 0.35) < 1e-9);
    // Holes touching the outer ring are rejected.
    let bad = vec![
        DVec2::new(-1.0, 1.0),
        DVec2::new(1.0, 1.0),
        DVec2::new(1.0, 2.0),
    ];
    assert!(matches!(
        solid_from_profile(&plane, &outer, &[bad], (0.0, 1.0)),
        Err(LoftError::Outline { .. })
    ));
    assert!(matches!(
        solid_from_profile(&plane, &outer, &[], (1.0, 1.0)),
        Err(LoftError::Degenerate { .. })
    ));
}

#[test]
fn caps_face_the_plane_normal_and_extrusions_close_with_caps() {
    let (outer, holes) = wall_outline();
    let plane = Plane::new(DVec3::new(0.0, 0.0, 2.0), DVec3::Z).unwrap();
    let cap = cap_planar(&plane, &outer, &holes).unwrap();
    let st = mesh_stats(&cap).unwrap();
    let area = signed_area(&outer) - holes.iter().map(|h| signed_area(h).abs()).sum::<f64>();
    assert!((st.area - area).abs() < 1e-9);
    assert_eq!(st.boundary_loops, 3);
    for t in cap.triangle_positions() {
        assert!((t[1] - t[0]).cross(t[2] - t[0]).z > 0.0);
    }
    // An extruded closed polyline between two heights: open tube with two boundary loops and
    // the lateral area perimeter × height.
    let poly = Polyline {
        points: outer.iter().map(|q| DVec3::new(q.x, q.y, 7.0)).collect(),
        closed: true,
    };
    let tube = extrude_polyline(&poly, ExtrudeSpan::Heights { from: 1.0, to: 3.5 }).unwrap();
    let st = mesh_stats(&tube.mesh).unwrap();
    assert_eq!(st.boundary_loops, 2);
    assert_eq!(st.quads, 5);
    let perim: f64 = (0..5).map(|i| outer[i].distance(outer[(i + 1) % 5])).sum();
    assert!((st.area - perim * 2.5).abs() < 1e-9);
    assert!((tube.nurbs[0].point(0.0, 0.0).z - 1.0).abs() < 1e-12);
    // A NURBS curve extruded: a quarter circle arc of radius 2, 3 m high.
    let arc = montedoro_nurbs::NurbsCurve::circle(DVec3::ZERO, DVec3::X, DVec3::Y, 2.0).unwrap();
    let s = extrude_curve(&arc, ExtrudeSpan::Direction(DVec3::Z * 3.0), 0.001).unwrap();
    let st = mesh_stats(&s.mesh).unwrap();
    assert!(
        (st.area - TAU * 2.0 * 3.0).abs() < 0.01 * TAU * 6.0,
        "area {}",
        st.area
    );
    assert_eq!(st.boundary_loops, 2);
    assert!(matches!(
        extrude_polyline(&poly, ExtrudeSpan::Direction(DVec3::ZERO)),
        Err(LoftError::Degenerate { .. })
    ));
    // A box.
    let b = box_solid(
        &[
            DVec2::ZERO,
            DVec2::new(2.0, 0.0),
            DVec2::new(2.0, 1.0),
            DVec2::new(0.0, 1.0),
        ],
        0.0,
        0.5,
    )
    .unwrap();
    let st = mesh_stats(&b.mesh).unwrap();
    assert!(st.is_closed && st.is_consistently_oriented && (st.volume - 1.0).abs() < 1e-12);
}
