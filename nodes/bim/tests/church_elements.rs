//! The church's elements modelled from its scan: walls, roof pitches, the portal arch and the
//! altar. Each produced mesh is checked against the scan points of the part it models by C2M
//! (mean |d| and p95 reported and asserted within a few scan-noise sigmas), and solids are closed.

// A test that meets an unexpected error should stop right there.
#![allow(clippy::unwrap_used)]

use glam::DVec3;
use montedoro_bim::*;
use montedoro_geom::c2m::{C2mOptions, cloud_to_mesh};
use montedoro_geom::ops::mesh_stats::mesh_stats;
use montedoro_geom::synthetic::church::{ChurchModel, ChurchParams};
use montedoro_geom::synthetic::scan::ScanParams;
use montedoro_geom::{Aabb, Mesh, Plane, PointCloud};

const SIGMA: f64 = 0.003;

fn parts(model: &ChurchModel, cloud: &PointCloud, names: &[&str]) -> PointCloud {
    let part = &cloud.scalar("part").unwrap().values;
    cloud.filter_by_index(|i| {
        part[i] >= 0.0 && names.contains(&model.parts[part[i] as usize].name.as_str())
    })
}

/// (mean |d|, p95 |d|) of the points against the mesh.
fn c2m(points: &PointCloud, mesh: &Mesh) -> (f64, f64) {
    let r = cloud_to_mesh(points, mesh, &C2mOptions::default()).unwrap();
    let mut u = r.unsigned.clone();
    u.sort_by(f64::total_cmp);
    (r.unsigned_stats.mean, u[(u.len() as f64 * 0.95) as usize])
}

fn report(name: &str, points: &PointCloud, mesh: &Mesh) -> (f64, f64) {
    let (mean, p95) = c2m(points, mesh);
    eprintln!(
        "{name:>14}: {:>6} points  mean |d| {:.2} mm  p95 {:.2} mm",
        points.len(),
        mean * 1e3,
        p95 * 1e3
    );
    (mean, p95)
}

#[test]
fn church_elements_lie_within_the_scan_noise_of_the_ground_truth() {
    let model = ChurchModel::new(&ChurchParams::default()).unwrap();
    let cloud = model
        .scan(&ScanParams {
            angular_step_deg: 0.7,
            ..Default::default()
        })
        .unwrap();
    let l = &model.layout;
    let t = l.wall_thickness;

    // Walls: one per ground-truth wall, with its thickness and centre plane.
    let walls = walls_from_sections(&cloud, &WallOptions::default()).unwrap();
    assert_eq!(
        walls.len(),
        4,
        "{:?}",
        walls.iter().map(|w| w.mesh.bbox()).collect::<Vec<_>>()
    );
    for gt in &l.walls {
        let mid = 0.5 * (gt.inner + gt.outer);
        let w = walls
            .iter()
            .min_by(|a, b| {
                let c = |m: &Mesh| (m.bbox().center()[gt.axis] - mid).abs();
                c(&a.mesh).total_cmp(&c(&b.mesh))
            })
            .unwrap();
        let st = mesh_stats(&w.mesh).unwrap();
        assert!(
            st.is_closed && st.is_consistently_oriented && st.volume > 0.0,
            "{}",
            gt.name
        );
        let bb = w.mesh.bbox();
        assert!(
            (bb.size()[gt.axis] - t).abs() < 0.02,
            "{}: thickness {}",
            gt.name,
            bb.size()[gt.axis]
        );
        assert!(
            (bb.center()[gt.axis] - mid).abs() < 0.02,
            "{}: centre {}",
            gt.name,
            bb.center()[gt.axis]
        );
        let names: &[&str] = if gt.name == "wall_facade" {
            &["wall_facade", "bell_gable"]
        } else {
            &[gt.name.as_str()]
        };
        let pts = parts(&model, &cloud, names);
        let (mean, p95) = report(&gt.name, &pts, &w.mesh);
        assert!(
            mean < 2.0 * SIGMA && p95 < 3.0 * SIGMA,
            "{}: mean {mean} p95 {p95}",
            gt.name
        );
    }
    // The façade has its three openings (door, lunette, rose) and the bell gable's two.
    let facade = walls
        .iter()
        .min_by(|a, b| {
            (a.mesh.bbox().center().x + 0.5 * t)
                .abs()
                .total_cmp(&(b.mesh.bbox().center().x + 0.5 * t).abs())
        })
        .unwrap();
    assert_eq!(mesh_stats(&facade.mesh).unwrap().genus, Some(5));

    // Roof pitches from vertical sections across the ridge.
    let roof = roof_from_sections(
        &cloud,
        &RoofOptions {
            planes: SectionPlanes::Family {
                axis: SectionAxis::X,
                origin: DVec3::new(0.5, 0.0, 0.0),
                spacing: 1.0,
                range: SectionRange::Count(5),
            },
            min_height: l.interior.max.z - 0.5,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(roof.len(), 2);
    for (name, r) in ["roof_south", "roof_north"].iter().zip(&roof) {
        let pts = parts(&model, &cloud, &[name]);
        let (mean, p95) = report(name, &pts, &r.mesh);
        assert!(
            mean < 2.0 * SIGMA && p95 < 3.0 * SIGMA,
            "{name}: mean {mean} p95 {p95}"
        );
        // The slab's top reaches the ridge.
        assert!(
            (r.mesh.bbox().max.z - l.ridge_top).abs() < 0.03,
            "{name}: top {}",
            r.mesh.bbox().max.z
        );
        let st = mesh_stats(&r.mesh).unwrap();
        assert!(
            st.is_closed && st.is_consistently_oriented && st.volume > 0.0,
            "{name}"
        );
    }

    // The portal arch from a vertical section through the archivolt.
    let depth = 0.15; // ChurchParams::archivolt_depth
    let plane = Plane::new(DVec3::new(-t - 0.5 * depth, 0.0, 0.0), DVec3::X).unwrap();
    let arch = arch_from_section(
        &cloud,
        &ArchOptions {
            depth: (-0.5 * depth, 0.5 * depth),
            ..ArchOptions::new(plane)
        },
    )
    .unwrap();
    assert!(arch.closed);
    let st = mesh_stats(&arch.mesh).unwrap();
    assert!(st.is_closed && st.is_consistently_oriented && st.volume > 0.0);
    let pts = parts(&model, &cloud, &["portal_arch"]);
    let (mean, p95) = report("portal_arch", &pts, &arch.mesh);
    assert!(
        mean < 2.0 * SIGMA && p95 < 3.0 * SIGMA,
        "arch: mean {mean} p95 {p95}"
    );
    assert!((arch.mesh.bbox().max.z - (l.arch_apex + 0.25)).abs() < 0.05);

    // The altar from the points in a box drawn around it.
    let gt = model.part("altar").unwrap().mesh.bbox();
    let region = Aabb::new(
        gt.min - DVec3::new(0.3, 0.3, 0.1),
        gt.max + DVec3::new(0.3, 0.3, 0.3),
    );
    let altar = box_from_region(
        &cloud,
        &BoxOptions {
            name: "altar".into(),
            ..BoxOptions::new(region)
        },
    )
    .unwrap();
    let st = mesh_stats(&altar.mesh).unwrap();
    let v = gt.size().x * gt.size().y * gt.size().z;
    // The faces the stations saw (front, south side, top) are where they are; the back is
    // hidden behind the altar (the box ends where the last seen point is).
    let bb = altar.mesh.bbox();
    assert!(st.is_closed && st.is_consistently_oriented);
    assert!(
        (bb.min.x - gt.min.x).abs() < 0.02 && (bb.min.y - gt.min.y).abs() < 0.02,
        "{bb:?} vs {gt:?}"
    );
    assert!(
        (bb.max.y - gt.max.y).abs() < 0.02
            && (bb.max.z - gt.max.z).abs() < 0.02
            && bb.min.z.abs() < 0.02,
        "{bb:?} vs {gt:?}"
    );
    assert!(
        st.volume < v * 1.02 && st.volume > 0.85 * v,
        "altar volume {} vs {v}",
        st.volume
    );
    let pts = parts(&model, &cloud, &["altar"]);
    let (mean, p95) = report("altar", &pts, &altar.mesh);
    assert!(
        mean < 2.0 * SIGMA && p95 < 3.0 * SIGMA,
        "altar: mean {mean} p95 {p95}"
    );
}
