//! Property tests of `ops::voxel`: one point per occupied voxel, centroids, attribute rules,
//! deterministic order.

// A test that meets an unexpected error should stop right there.
#![allow(clippy::unwrap_used)]

use glam::DVec3;
use montedoro_geom::PointCloud;
use montedoro_geom::ops::voxel::{VoxelError, voxel_downsample};
use proptest::prelude::*;

proptest! {
    #[test]
    fn one_centroid_per_voxel_sorted_and_order_independent(
        p in prop::collection::vec(prop::array::uniform3(-3.0f64..3.0).prop_map(DVec3::from), 1..300),
        size in 0.3f64..2.0,
    ) {
        let mut c = PointCloud::from_positions(p.clone());
        c.classification = Some((0..p.len()).map(|i| (i % 3) as u8).collect());
        let out = voxel_downsample(&c, size).unwrap();
        let key = |q: DVec3| { let k = (q / size).floor(); (k.x as i64, k.y as i64, k.z as i64) };
        let mut keys: Vec<_> = p.iter().map(|q| key(*q)).collect();
        keys.sort(); keys.dedup();
        prop_assert_eq!(out.len(), keys.len());
        let got: Vec<_> = out.positions.iter().map(|q| key(*q)).collect();
        prop_assert_eq!(&got, &keys); // centroid lies in its voxel, output sorted by key
        for (q, k) in out.positions.iter().zip(&keys) {
            let members: Vec<DVec3> = p.iter().copied().filter(|x| key(*x) == *k).collect();
            let mean = members.iter().fold(DVec3::ZERO, |a, b| a + *b) / members.len() as f64;
            prop_assert!((*q - mean).length() < 1e-12);
        }
        // Reversed input gives the same points (up to summation order).
        let mut r = c.clone();
        r.positions.reverse();
        r.classification.as_mut().unwrap().reverse();
        let out2 = voxel_downsample(&r, size).unwrap();
        prop_assert_eq!(out2.len(), out.len());
        for (a, b) in out.positions.iter().zip(&out2.positions) {
            prop_assert!((*a - *b).length() < 1e-12);
        }
    }
}

#[test]
fn attributes_are_averaged_and_majority_voted() {
    let mut c = PointCloud::from_positions(vec![
        DVec3::new(0.1, 0.1, 0.1),
        DVec3::new(0.2, 0.1, 0.1),
        DVec3::new(0.3, 0.1, 0.1),
        DVec3::new(5.0, 0.0, 0.0),
    ]);
    c.classification = Some(vec![6, 2, 6, 1]);
    c.intensity = Some(vec![1.0, 2.0, 6.0, 4.0]);
    c.colors = Some(vec![[0, 0, 0], [255, 255, 255], [0, 0, 0], [9, 9, 9]]);
    c.normals = Some(vec![DVec3::Z, DVec3::Z, DVec3::X, DVec3::Y]);
    let out = voxel_downsample(&c, 1.0).unwrap();
    assert_eq!(out.len(), 2);
    assert_eq!(out.classification, Some(vec![6, 1]));
    assert_eq!(out.intensity, Some(vec![3.0, 4.0]));
    assert_eq!(out.colors.as_ref().unwrap()[0], [85, 85, 85]);
    let n = out.normals.as_ref().unwrap()[0];
    assert!((n - DVec3::new(1.0, 0.0, 2.0).normalize()).length() < 1e-12);
    assert!((out.positions[0] - DVec3::new(0.2, 0.1, 0.1)).length() < 1e-12);
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            voxel_downsample(&c, bad),
            Err(VoxelError::InvalidSize { .. })
        ));
    }
    let nan = PointCloud::from_positions(vec![DVec3::ZERO, DVec3::splat(f64::NAN)]);
    assert_eq!(
        voxel_downsample(&nan, 1.0),
        Err(VoxelError::NonFinite { index: 1 })
    );
}
