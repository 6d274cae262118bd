//! Tests of the synthetic church: closed parts, real openings, interior dimensions, scan noise
//! along the ray, occlusion-driven density, determinism.

// A test that meets an unexpected error should stop right there.
#![allow(clippy::unwrap_used)]

use glam::DVec3;
use montedoro_geom::codec::{encode_cloud, encode_mesh};
use montedoro_geom::ops::merge::merge_meshes;
use montedoro_geom::ops::mesh_stats::mesh_stats;
use montedoro_geom::spatial::TriangleBvh;
use montedoro_geom::synthetic::church::{ChurchModel, ChurchParams};
use montedoro_geom::synthetic::scan::ScanParams;

fn scene(m: &ChurchModel) -> TriangleBvh {
    let meshes: Vec<_> = m.parts.iter().map(|p| &p.mesh).collect();
    TriangleBvh::new(&merge_meshes(&meshes).unwrap())
}

#[test]
fn parts_are_closed_manifold_solids_and_hall_has_its_size() {
    let p = ChurchParams::default();
    let m = ChurchModel::new(&p).unwrap();
    for name in [
        "wall_facade",
        "wall_north",
        "wall_south",
        "wall_apse",
        "roof_north",
        "roof_south",
        "portal_arch",
        "bell_gable",
        "altar",
        "floor",
        "ground",
    ] {
        let part = m.part(name).unwrap_or_else(|| panic!("missing {name}"));
        let s = mesh_stats(&part.mesh).unwrap();
        assert!(s.is_closed && s.is_consistently_oriented, "{name}: {s:?}");
        assert_eq!(s.non_manifold_vertices, 0, "{name}");
        assert!(s.volume > 0.0, "{name}");
        assert_eq!(s.components, 1, "{name}");
    }
    // Façade: door, lunette and rose are three tunnels through the wall (genus 3); the bell
    // gable has one per bell opening.
    let g = |n: &str| mesh_stats(&m.part(n).unwrap().mesh).unwrap().genus;
    assert_eq!(g("wall_facade"), Some(3));
    assert_eq!(g("bell_gable"), Some(u64::from(p.bell_openings)));
    assert_eq!(g("wall_north"), Some(0));
    // Volume of the south wall: its trapezoid section times the hall length.
    let t = p.wall_thickness;
    let tan = p.roof_pitch_deg.to_radians().tan();
    let section = t * (p.eaves_height + p.floor_thickness) + 0.5 * t * t * tan;
    let v = mesh_stats(&m.part("wall_south").unwrap().mesh)
        .unwrap()
        .volume;
    assert!((v - section * p.hall_length).abs() < 1e-9, "{v}");

    // Interior dimensions by ray casting from the hall centre at 1.5 m (beside the door).
    let bvh = scene(&m);
    let c = DVec3::new(p.hall_length * 0.5, p.hall_width * 0.5 + 1.5, 1.5);
    let hit = |d: DVec3| bvh.ray_cast(c, d, 100.0).unwrap().t;
    assert!((hit(DVec3::X) + hit(-DVec3::X) - p.hall_length).abs() < 1e-9);
    let c2 = DVec3::new(1.0, p.hall_width * 0.5, 1.5);
    let wy = bvh.ray_cast(c2, DVec3::Y, 100.0).unwrap().t
        + bvh.ray_cast(c2, -DVec3::Y, 100.0).unwrap().t;
    assert!((wy - p.hall_width).abs() < 1e-9);
    assert!((bvh.ray_cast(c2, -DVec3::Z, 100.0).unwrap().t - 1.5).abs() < 1e-9);
    assert!((m.layout.interior.size() - DVec3::new(5.95, 5.20, p.eaves_height)).length() < 1e-12);
}

#[test]
fn portal_lunette_rose_and_bells_are_real_openings() {
    let p = ChurchParams::default();
    let m = ChurchModel::new(&p).unwrap();
    let bvh = scene(&m);
    let mid = p.hall_width * 0.5;
    let out = -DVec3::X;
    // Through the door, the lunette and the rose window: nothing is hit (no ground at that
    // height, the archivolt is beside the opening).
    for z in [1.0, m.layout.arch_springing + 0.2, m.layout.rose_center.z] {
        let from = DVec3::new(2.0, mid, z);
        assert!(
            bvh.ray_cast(from, out, 100.0).is_none(),
            "opening at z = {z} is blocked"
        );
    }
    // Just beside each opening the façade stops the ray at its inner face.
    for (y, z) in [
        (mid + 0.5 * p.door_width + 0.05, 1.0),
        (mid, p.door_height + 0.5 * p.lintel_height), // the lintel
        (mid, m.layout.rose_center.z + p.rose_radius + 0.05),
    ] {
        let hit = bvh.ray_cast(DVec3::new(2.0, y, z), out, 100.0).unwrap();
        assert!((hit.t - 2.0).abs() < 1e-9, "at ({y}, {z}) t = {}", hit.t);
    }
    // Bell openings: a ray from in front passes through each.
    for ring in &m.layout.bell_openings {
        let (y, z) = ring.iter().fold((0.0, 0.0), |a, q| (a.0 + q.x, a.1 + q.y));
        let (y, z) = (y / ring.len() as f64, z / ring.len() as f64);
        let from = DVec3::new(-5.0, y, z);
        let hit = bvh.ray_cast(from, DVec3::X, 30.0);
        assert!(hit.is_none(), "bell opening at y = {y} blocked: {hit:?}");
    }
}

#[test]
fn scan_noise_is_along_the_ray_with_the_asked_sigma() {
    let m = ChurchModel::new(&ChurchParams::default()).unwrap();
    let sp = ScanParams {
        angular_step_deg: 2.0,
        outlier_fraction: 0.0,
        range_noise_sigma: 0.004,
        ..Default::default()
    };
    let cloud = m.scan(&sp).unwrap();
    assert!(cloud.len() > 20_000, "{}", cloud.len());
    let stations = m.default_stations();
    let bvh = scene(&m);
    let ids = cloud.scan_id.as_ref().unwrap();
    let mut err = Vec::new();
    for (q, &s) in cloud.positions.iter().zip(ids).step_by(3) {
        let st = stations[s as usize];
        let d = (*q - st).normalize();
        if let Some(h) = bvh.ray_cast(st, d, 100.0) {
            err.push((*q - st).length() - h.t);
        }
    }
    let n = err.len() as f64;
    let mean = err.iter().sum::<f64>() / n;
    let std = (err.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / n).sqrt();
    assert!(mean.abs() < 0.1 * sp.range_noise_sigma, "mean {mean}");
    assert!(
        (std - sp.range_noise_sigma).abs() < 0.1 * sp.range_noise_sigma,
        "std {std}"
    );
    // Every station contributes; inside stations see only the hall (occlusion by the walls).
    for s in 0..stations.len() as u32 {
        assert!(ids.contains(&s), "station {s} has no points");
    }
    let inside = m.layout.interior;
    let grown = montedoro_geom::Aabb::new(
        inside.min - DVec3::splat(0.05),
        inside.max + DVec3::new(0.05, 0.05, 3.0),
    );
    let through = cloud
        .positions
        .iter()
        .zip(ids)
        .filter(|(q, s)| **s == 0 && !grown.contains(**q))
        .count();
    let from_inside = ids.iter().filter(|&&s| s == 0).count();
    // Only the openings in the façade let rays out.
    assert!(through * 20 < from_inside, "{through} of {from_inside}");
    assert!(through > 0, "no ray left through the openings");
}

#[test]
fn scan_and_model_are_deterministic_and_outliers_present() {
    let m = ChurchModel::new(&ChurchParams::default()).unwrap();
    let again = ChurchModel::new(&ChurchParams::default()).unwrap();
    for (a, b) in m.parts.iter().zip(&again.parts) {
        assert_eq!(encode_mesh(&a.mesh), encode_mesh(&b.mesh));
    }
    let sp = ScanParams {
        angular_step_deg: 3.0,
        outlier_fraction: 0.01,
        ..Default::default()
    };
    let a = m.scan(&sp).unwrap();
    let b = m.scan(&sp).unwrap();
    assert_eq!(encode_cloud(&a), encode_cloud(&b));
    let c = m
        .scan(&ScanParams {
            seed: 2,
            ..sp.clone()
        })
        .unwrap();
    assert_ne!(encode_cloud(&a), encode_cloud(&c));
    let noise = a
        .classification
        .as_ref()
        .unwrap()
        .iter()
        .filter(|&&c| c == 7)
        .count();
    let frac = noise as f64 / a.len() as f64;
    assert!((0.005..0.02).contains(&frac), "outlier fraction {frac}");
    assert!(
        a.intensity
            .as_ref()
            .unwrap()
            .iter()
            .all(|i| i.is_finite() && *i >= 0.0)
    );
    assert!(a.validate().is_ok());
}

#[test]
fn bad_parameters_are_errors() {
    let bad = ChurchParams {
        wall_thickness: f64::NAN,
        ..Default::default()
    };
    assert!(ChurchModel::new(&bad).is_err());
    let bad = ChurchParams {
        rose_height: 2.0,
        ..Default::default()
    };
    assert!(ChurchModel::new(&bad).is_err());
    let m = ChurchModel::new(&ChurchParams::default()).unwrap();
    assert!(
        m.scan(&ScanParams {
            angular_step_deg: 0.0,
            ..Default::default()
        })
        .is_err()
    );
}
