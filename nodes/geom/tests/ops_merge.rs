//! Tests of `ops::merge`: origins, attribute policy, scan ids, index offsets, face groups.

// A test that meets an unexpected error should stop right there.
#![allow(clippy::unwrap_used)]

use glam::DVec3;
use montedoro_geom::ops::merge::{ScanIdPolicy, merge_clouds, merge_meshes};
use montedoro_geom::ops::mesh_stats::mesh_stats;
use montedoro_geom::synthetic::shapes::{box_mesh, torus};
use montedoro_geom::{PointCloud, ScalarField};
use proptest::prelude::*;

fn cloud(origin: DVec3, pts: Vec<DVec3>) -> PointCloud {
    let n = pts.len();
    PointCloud {
        origin,
        intensity: Some(vec![1.0; n]),
        scalars: vec![
            ScalarField {
                name: "a".into(),
                values: vec![1.0; n],
            },
            ScalarField {
                name: "b".into(),
                values: vec![2.0; n],
            },
        ],
        ..PointCloud::from_positions(pts)
    }
}

proptest! {
    #[test]
    fn merged_cloud_keeps_absolute_positions(
        a in prop::collection::vec(prop::array::uniform3(-10.0f64..10.0), 0..30),
        b in prop::collection::vec(prop::array::uniform3(-10.0f64..10.0), 0..30),
        ob in prop::array::uniform3(-1.0e6f64..1.0e6),
    ) {
        let ca = cloud(DVec3::new(1000.0, 2000.0, 0.0), a.iter().map(|p| DVec3::from(*p)).collect());
        let cb = cloud(DVec3::from(ob), b.iter().map(|p| DVec3::from(*p)).collect());
        let m = merge_clouds(&[&ca, &cb], ScanIdPolicy::PerInput);
        prop_assert_eq!(m.origin, ca.origin);
        prop_assert_eq!(m.len(), a.len() + b.len());
        for (i, p) in cb.positions.iter().enumerate() {
            let got = m.origin + m.positions[a.len() + i];
            prop_assert!((got - (cb.origin + *p)).length() < 1e-6);
        }
        let ids = m.scan_id.as_ref().unwrap();
        prop_assert!(ids[..a.len()].iter().all(|&i| i == 0) && ids[a.len()..].iter().all(|&i| i == 1));
        prop_assert!(m.validate().is_ok());
    }
}

#[test]
fn attributes_missing_in_one_input_are_dropped_scalars_matched_by_name() {
    let mut a = cloud(DVec3::ZERO, vec![DVec3::ZERO; 3]);
    let mut b = cloud(DVec3::ZERO, vec![DVec3::ONE; 2]);
    b.intensity = None;
    b.scalars.remove(0); // b lacks "a"
    a.scan_id = Some(vec![7; 3]);
    b.scan_id = Some(vec![9; 2]);
    b.scalars[0].values = vec![5.0; 2];
    let m = merge_clouds(&[&a, &b], ScanIdPolicy::Keep);
    assert!(m.intensity.is_none());
    assert_eq!(m.scalars.len(), 1);
    assert_eq!(m.scalars[0].name, "b");
    assert_eq!(m.scalars[0].values, vec![2.0, 2.0, 2.0, 5.0, 5.0]);
    assert_eq!(m.scan_id, Some(vec![7, 7, 7, 9, 9]));
    assert!(merge_clouds(&[], ScanIdPolicy::Keep).is_empty());
}

#[test]
fn merged_meshes_offset_indices_and_merge_groups() {
    let mut a = box_mesh(DVec3::ZERO, DVec3::ONE);
    a.face_groups = Some(vec![0; 12]);
    a.group_names = vec!["wall".into()];
    let mut b = torus(DVec3::ZERO, 3.0, 1.0, 8, 6);
    b.origin = DVec3::new(10.0, 0.0, 0.0);
    let mut c = box_mesh(DVec3::ZERO, DVec3::ONE);
    c.face_groups = Some(vec![0; 12]);
    c.group_names = vec!["wall".into()];
    let m = merge_meshes(&[&a, &b, &c]).unwrap();
    assert_eq!(m.vertex_count(), 8 + 48 + 8);
    assert_eq!(
        m.group_names,
        vec!["wall".to_string(), "input_1".to_string()]
    );
    let g = m.face_groups.as_ref().unwrap();
    assert_eq!(g.iter().filter(|&&x| x == 0).count(), 24);
    let s = mesh_stats(&m).unwrap();
    assert_eq!(s.genus, Some(1)); // 0 + 1 + 0
    assert_eq!(s.components, 3);
    // b's vertices moved into a's origin: absolute position unchanged.
    assert!((m.positions[8] - (b.positions[0] + b.origin)).length() < 1e-12);
    assert!(m.validate().is_ok());
}
