//! Sections of the synthetic church's laser scan: the number and extent of the profiles match
//! the solid intervals of the façade that `ChurchLayout` describes (door, lunette, rose window).

// A test that meets an unexpected error should stop right there.
#![allow(clippy::unwrap_used)]

use glam::DVec3;
use montedoro_bim::*;
use montedoro_geom::synthetic::church::{ChurchModel, ChurchParams};
use montedoro_geom::synthetic::scan::ScanParams;
use montedoro_geom::{Plane, PointCloud};
use std::sync::OnceLock;

struct Scene {
    model: ChurchModel,
    cloud: PointCloud,
}

fn scene() -> &'static Scene {
    static S: OnceLock<Scene> = OnceLock::new();
    S.get_or_init(|| {
        let model = ChurchModel::new(&ChurchParams::default()).unwrap();
        let cloud = model
            .scan(&ScanParams {
                angular_step_deg: 0.7,
                ..Default::default()
            })
            .unwrap();
        Scene { model, cloud }
    })
}

/// The scan points hit on the named parts.
fn parts(s: &Scene, names: &[&str]) -> PointCloud {
    let part = &s.cloud.scalar("part").unwrap().values;
    s.cloud.filter_by_index(|i| {
        part[i] >= 0.0 && names.contains(&s.model.parts[part[i] as usize].name.as_str())
    })
}

/// A modeller's slab for this scan density (rows ~5 cm apart on the façade).
fn opts() -> SliceOptions {
    SliceOptions {
        slab_thickness: 0.06,
        gap: 0.2,
        ..Default::default()
    }
}

fn section(cloud: &PointCloud, plane: Plane) -> Section {
    slice_cloud(cloud, &SectionPlanes::Explicit(vec![plane]), &opts())
        .unwrap()
        .remove(0)
}

#[test]
fn horizontal_section_at_door_height_splits_the_facade_at_the_door() {
    let s = scene();
    let l = &s.model.layout;
    let (yl, yr) = (l.door[0].x, l.door[1].x);
    let z = 0.5 * l.door[2].y; // half the door height
    let sec = section(
        &parts(s, &["wall_facade", "portal_arch"]),
        Plane::new(DVec3::new(0.0, 0.0, z), DVec3::Z).unwrap(),
    );
    // In-plane coordinates of a horizontal plane are (x, y).
    assert_eq!(
        sec.profiles.len(),
        2,
        "{:?}",
        sec.profiles.iter().map(|p| p.bbox_2d).collect::<Vec<_>>()
    );
    let (left, right) = (&sec.profiles[0].bbox_2d, &sec.profiles[1].bbox_2d);
    let (left, right) = if left.min.y < right.min.y {
        (left, right)
    } else {
        (right, left)
    };
    let t = l.wall_thickness;
    let w = l.interior.max.y;
    // Each runs from the wall's end to the door jamb, across the whole wall thickness.
    assert!(
        (left.max.y - yl).abs() < 0.03 && (left.min.y + t).abs() < 0.05,
        "{left:?}"
    );
    assert!(
        (right.min.y - yr).abs() < 0.03 && (right.max.y - (w + t)).abs() < 0.05,
        "{right:?}"
    );
    for b in [left, right] {
        assert!(b.max.x > -0.03 && b.min.x < -t + 0.03, "{b:?}");
    }
    for p in &sec.profiles {
        for q in &p.polyline.points {
            assert!((q.z - z).abs() < 1e-9);
            assert!(
                !(q.y > yl + 0.03 && q.y < yr - 0.03),
                "profile crosses the door at {q}"
            );
        }
    }
}

#[test]
fn vertical_section_through_the_rose_window_gives_one_profile_per_solid_interval() {
    let s = scene();
    let l = &s.model.layout;
    let mid = l.rose_center.y;
    let z_flat = l.facade_outline[3].y;
    let ft = -l.facade_outline[0].y;
    // Solid intervals of the façade along z on its axis: below the door, the lintel, between the
    // lunette's apex and the rose, above the rose up to the bell gable.
    let intervals = [
        (-ft, 0.0),
        (l.door[2].y, l.arch_springing),
        (l.arch_apex, l.rose_center.z - l.rose_radius),
        (l.rose_center.z + l.rose_radius, z_flat),
    ];
    let sec = section(
        &parts(s, &["wall_facade"]),
        Plane::new(DVec3::new(0.0, mid, 0.0), DVec3::Y).unwrap(),
    );
    let mut got: Vec<(f64, f64)> = sec
        .profiles
        .iter()
        .map(|p| (p.bbox_2d.min.y, p.bbox_2d.max.y))
        .collect();
    got.sort_by(|a, b| a.0.total_cmp(&b.0));
    assert_eq!(got.len(), intervals.len(), "{got:?}");
    for (g, e) in got.iter().zip(&intervals) {
        assert!(
            (g.0 - e.0).abs() < 0.05 && (g.1 - e.1).abs() < 0.05,
            "profile {g:?} vs solid interval {e:?}"
        );
    }
    // Every profile spans the wall thickness (u = −x from 0 to t) and lies on the plane.
    for p in &sec.profiles {
        assert!(p.bbox_2d.min.x < 0.05 && p.bbox_2d.max.x > l.wall_thickness - 0.05);
        for q in &p.polyline.points {
            assert!((q.y - mid).abs() < 1e-9);
        }
    }
}

#[test]
fn horizontal_section_through_the_rose_splits_the_facade_at_the_window() {
    // At the rose's centre height its reveals face sideways and are seen only at grazing angles,
    // so the inner and outer faces may not join: the window must split every profile, and both
    // faces must reach the window's edges from both sides.
    let s = scene();
    let l = &s.model.layout;
    let (c, r) = (l.rose_center, l.rose_radius);
    let t = l.wall_thickness;
    let sec = section(
        &parts(s, &["wall_facade"]),
        Plane::new(DVec3::new(0.0, 0.0, c.z), DVec3::Z).unwrap(),
    );
    let b: Vec<_> = sec.profiles.iter().map(|p| p.bbox_2d).collect();
    for p in &sec.profiles {
        for q in &p.polyline.points {
            assert!(
                !(q.y > c.y - r + 0.03 && q.y < c.y + r - 0.03),
                "profile crosses the rose at {q}"
            );
        }
    }
    for face_x in [0.0, -t] {
        let on_face =
            |r: &&montedoro_bim::geom2d::Rect2| r.min.x < face_x + 0.03 && r.max.x > face_x - 0.03;
        let left = b
            .iter()
            .filter(on_face)
            .filter(|r| r.max.y < c.y)
            .map(|r| r.max.y)
            .fold(f64::MIN, f64::max);
        let right = b
            .iter()
            .filter(on_face)
            .filter(|r| r.min.y > c.y)
            .map(|r| r.min.y)
            .fold(f64::MAX, f64::min);
        // Within one scan spacing (~7 cm on the outer face from the front station).
        assert!(
            (left - (c.y - r)).abs() < 0.08,
            "face {face_x}: left edge {left}"
        );
        assert!(
            (right - (c.y + r)).abs() < 0.08,
            "face {face_x}: right edge {right}"
        );
    }
}

#[test]
fn cross_section_of_the_hall_is_one_closed_loop() {
    // Floor, side walls and roof underside seen from inside close into one ring at x = L/2.
    let s = scene();
    let l = &s.model.layout;
    let x = 0.5 * l.interior.max.x;
    let inside = parts(
        s,
        &[
            "floor",
            "wall_south",
            "wall_north",
            "roof_south",
            "roof_north",
        ],
    );
    let inside = inside.filter_by_index(|i| {
        let p = inside.positions[i];
        p.y > -0.05 && p.y < l.interior.max.y + 0.05 && p.z > -0.05
    });
    let sec = section(
        &inside,
        Plane::new(DVec3::new(x, 0.0, 0.0), DVec3::X).unwrap(),
    );
    let closed: Vec<_> = sec.profiles.iter().filter(|p| p.closed).collect();
    assert_eq!(closed.len(), 1);
    let b = closed[0].bbox_2d;
    assert!((b.max.y - l.ridge_underside).abs() < 0.05, "{b:?}");
    assert!(
        (b.max.x - l.interior.max.y).abs() < 0.05 && b.min.x.abs() < 0.05,
        "{b:?}"
    );
}
