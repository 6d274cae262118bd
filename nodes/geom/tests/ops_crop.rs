//! Property tests of `ops::crop`: the two sides partition the input, meshes stay compact.

// A test that meets an unexpected error should stop right there.
#![allow(clippy::unwrap_used)]

use glam::DVec3;
use montedoro_geom::ops::crop::{
    BoxSide, PlaneSide, crop_cloud_box, crop_cloud_plane, crop_mesh_box, crop_mesh_plane,
};
use montedoro_geom::ops::mesh_stats::mesh_stats;
use montedoro_geom::synthetic::shapes::uv_sphere;
use montedoro_geom::{Aabb, Plane, PointCloud};
use proptest::prelude::*;

fn pts() -> impl Strategy<Value = Vec<DVec3>> {
    prop::collection::vec(
        prop::array::uniform3(-5.0f64..5.0).prop_map(DVec3::from),
        0..200,
    )
}

proptest! {
    #[test]
    fn box_and_plane_crops_partition_the_cloud(p in pts(), a in prop::array::uniform3(-4.0f64..4.0), n in prop::array::uniform3(-1.0f64..1.0)) {
        let mut c = PointCloud::from_positions(p.clone());
        c.scan_id = Some((0..p.len() as u32).collect());
        let b = Aabb::new(DVec3::from(a), DVec3::from(a) + DVec3::splat(2.0));
        let inside = crop_cloud_box(&c, &b, BoxSide::Inside).unwrap();
        let outside = crop_cloud_box(&c, &b, BoxSide::Outside).unwrap();
        prop_assert_eq!(inside.len() + outside.len(), p.len());
        prop_assert!(inside.positions.iter().all(|q| b.contains(*q)));
        prop_assert!(outside.positions.iter().all(|q| !b.contains(*q)));
        // Attributes follow their points.
        for (q, id) in inside.positions.iter().zip(inside.scan_id.as_ref().unwrap()) {
            prop_assert_eq!(*q, p[*id as usize]);
        }
        if let Some(plane) = Plane::new(DVec3::from(a), DVec3::from(n)) {
            let pos = crop_cloud_plane(&c, &plane, PlaneSide::Positive).unwrap();
            let neg = crop_cloud_plane(&c, &plane, PlaneSide::Negative).unwrap();
            prop_assert_eq!(pos.len() + neg.len(), p.len());
            prop_assert!(pos.positions.iter().all(|q| plane.signed_distance(*q) >= 0.0));
            prop_assert!(neg.positions.iter().all(|q| plane.signed_distance(*q) < 0.0));
        }
    }

    #[test]
    fn mesh_crop_keeps_whole_faces_and_no_unused_vertices(z in -0.9f64..0.9) {
        let m = uv_sphere(DVec3::ZERO, 1.0, 24, 12);
        let plane = Plane::new(DVec3::new(0.0, 0.0, z), DVec3::Z).unwrap();
        let top = crop_mesh_plane(&m, &plane, PlaneSide::Positive).unwrap();
        let bottom = crop_mesh_plane(&m, &plane, PlaneSide::Negative).unwrap();
        let s = mesh_stats(&top).unwrap();
        prop_assert_eq!(s.unreferenced_vertices, 0);
        prop_assert!(top.positions.iter().all(|p| p.z >= z));
        prop_assert!(bottom.positions.iter().all(|p| p.z < z));
        // Faces straddling the plane are dropped from both sides.
        prop_assert!(top.face_count() + bottom.face_count() <= m.face_count());
        prop_assert_eq!(s.boundary_loops, 1);
        prop_assert!(top.validate().is_ok());
        let inside = crop_mesh_box(&m, &Aabb::new(DVec3::splat(-2.0), DVec3::splat(2.0)), BoxSide::Inside).unwrap();
        prop_assert_eq!(inside.face_count(), m.face_count());
    }
}

#[test]
fn nan_and_bad_attribute_lengths_are_errors() {
    let b = Aabb::new(DVec3::ZERO, DVec3::ONE);
    let c = PointCloud::from_positions(vec![DVec3::new(f64::NAN, 0.0, 0.0)]);
    assert!(crop_cloud_box(&c, &b, BoxSide::Inside).is_err());
    let mut c = PointCloud::from_positions(vec![DVec3::ZERO; 3]);
    c.intensity = Some(vec![1.0]);
    assert!(crop_cloud_box(&c, &b, BoxSide::Outside).is_err());
}
