//! Property tests of `ops::transform`: origin handling, precision, normals, mirroring, errors.

// A test that meets an unexpected error should stop right there.
#![allow(clippy::unwrap_used)]

use glam::DVec3;
use montedoro_geom::ops::mesh_stats::mesh_stats;
use montedoro_geom::ops::transform::{
    TransformError, rigid_cloud, transform_cloud, transform_mesh,
};
use montedoro_geom::synthetic::shapes::uv_sphere;
use montedoro_geom::{DMat4, DQuat, PointCloud, RigidTransform};
use proptest::prelude::*;

fn vec3() -> impl Strategy<Value = DVec3> {
    prop::array::uniform3(-50.0f64..50.0).prop_map(DVec3::from)
}

proptest! {
    #[test]
    fn rigid_transform_keeps_distances_and_maps_absolute_points(
        pts in prop::collection::vec(vec3(), 2..40),
        axis in vec3(), angle in -3.0f64..3.0, t in vec3(),
        big in any::<bool>(),
    ) {
        let axis = axis.try_normalize().unwrap_or(DVec3::Z);
        let mut c = PointCloud::from_positions(pts.clone());
        if big { c.origin = DVec3::new(2_500_000.0, 4_700_000.0, 300.0); }
        let rt = RigidTransform { rotation: DQuat::from_axis_angle(axis, angle), scale: 1.0, translation: t };
        let out = rigid_cloud(&c, &rt).unwrap();
        for i in 0..pts.len() {
            // Absolute image equals the transform of the absolute point (computed in parts).
            let expect_abs = rt.apply(c.origin) + rt.rotation * pts[i];
            let got_abs = out.origin + out.positions[i];
            prop_assert!((got_abs - expect_abs).length() < 1e-6);
            // Local precision: distances between points preserved to 1e-9 m even when georeferenced.
            let d0 = (pts[i] - pts[0]).length();
            let d1 = (out.positions[i] - out.positions[0]).length();
            prop_assert!((d0 - d1).abs() < 1e-9, "{} {}", d0, d1);
        }
        // Large absolute results get a round origin, so local coordinates stay small.
        if big { prop_assert!(out.origin != DVec3::ZERO); prop_assert!(out.positions[0].abs().max_element() < 1.0e4); }
    }

    #[test]
    fn mirror_flips_winding_and_normals_stay_unit_and_outward(sx in prop_oneof![-3.0f64..-0.2, 0.2f64..3.0], sy in 0.2f64..3.0) {
        let mut m = uv_sphere(DVec3::new(1.0, 2.0, 3.0), 1.0, 12, 8);
        let c = DVec3::new(1.0, 2.0, 3.0);
        m.normals = Some(m.positions.iter().map(|p| (*p - c).normalize()).collect());
        let mat = DMat4::from_scale(DVec3::new(sx, sy, 1.0));
        let out = transform_mesh(&m, &mat).unwrap();
        let s = mesh_stats(&out).unwrap();
        prop_assert!(s.volume > 0.0, "volume {}", s.volume);
        prop_assert!(s.is_consistently_oriented);
        let centre = out.bbox().center();
        for (p, n) in out.positions.iter().zip(out.normals.as_ref().unwrap()) {
            prop_assert!((n.length() - 1.0).abs() < 1e-12);
            prop_assert!(n.dot(*p - centre) > 0.0);
        }
    }
}

#[test]
fn bad_matrices_and_points_are_rejected() {
    let c = PointCloud::from_positions(vec![DVec3::ONE]);
    let singular = DMat4::from_scale(DVec3::new(1.0, 0.0, 1.0));
    assert!(matches!(
        transform_cloud(&c, &singular),
        Err(TransformError::Singular { .. })
    ));
    let mut nan = DMat4::IDENTITY;
    nan.x_axis.x = f64::NAN;
    assert_eq!(
        transform_cloud(&c, &nan),
        Err(TransformError::NonFiniteMatrix)
    );
    let mut proj = DMat4::IDENTITY;
    proj.x_axis.w = 0.5;
    assert!(matches!(
        transform_cloud(&c, &proj),
        Err(TransformError::NotAffine { .. })
    ));
    let bad = PointCloud::from_positions(vec![DVec3::ONE, DVec3::new(f64::NAN, 0.0, 0.0)]);
    assert_eq!(
        transform_cloud(&bad, &DMat4::IDENTITY),
        Err(TransformError::NonFiniteInput { index: 1 })
    );
}
