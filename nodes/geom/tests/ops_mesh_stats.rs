//! Property tests of `ops::mesh_stats` on shapes of known topology and size.

// A test that meets an unexpected error should stop right there.
#![allow(clippy::unwrap_used)]

use glam::DVec3;
use montedoro_geom::ops::mesh_stats::mesh_stats;
use montedoro_geom::ops::transform::transform_mesh;
use montedoro_geom::synthetic::shapes::{box_mesh, box_quads, torus, uv_sphere};
use montedoro_geom::{DMat4, DQuat, Faces, Mesh};
use proptest::prelude::*;

fn without_faces(m: &Mesh, drop: &[usize]) -> Mesh {
    let mut faces = Faces::new();
    for (i, f) in m.faces.iter().enumerate() {
        if !drop.contains(&i) {
            faces.push(f);
        }
    }
    Mesh { faces, ..m.clone() }
}

proptest! {
    #[test]
    fn box_is_closed_genus_zero_with_exact_volume(
        a in prop::array::uniform3(-100.0f64..100.0),
        d in prop::array::uniform3(0.01f64..20.0),
        angle in 0.0f64..std::f64::consts::TAU,
        quads in any::<bool>(),
    ) {
        let min = DVec3::from(a);
        let size = DVec3::from(d);
        let m = if quads { box_quads(min, min + size) } else { box_mesh(min, min + size) };
        let rot = DMat4::from_quat(DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 3.0).normalize(), angle));
        let m = transform_mesh(&m, &rot).unwrap();
        let s = mesh_stats(&m).unwrap();
        let vol = size.x * size.y * size.z;
        let area = 2.0 * (size.x * size.y + size.y * size.z + size.x * size.z);
        prop_assert!((s.volume - vol).abs() <= 1e-9 * vol.max(1.0), "{} vs {}", s.volume, vol);
        prop_assert!((s.area - area).abs() <= 1e-9 * area.max(1.0));
        prop_assert_eq!(s.euler_characteristic, 2);
        prop_assert_eq!(s.genus, Some(0));
        prop_assert!(s.is_closed && s.is_consistently_oriented);
        prop_assert_eq!(s.edges, if quads { 12 } else { 18 });
        prop_assert_eq!(s.components, 1);
        prop_assert_eq!((s.boundary_edges, s.boundary_loops, s.non_manifold_edges, s.non_manifold_vertices), (0, 0, 0, 0));
    }

    #[test]
    fn sphere_and_torus_have_their_genus(seg in 3u32..40, rings in 2u32..30, nu in 3u32..40, nv in 3u32..30) {
        let s = mesh_stats(&uv_sphere(DVec3::ZERO, 2.0, seg, rings)).unwrap();
        prop_assert_eq!(s.genus, Some(0));
        prop_assert_eq!(s.euler_characteristic, 2);
        prop_assert!(s.volume > 0.0 && s.volume < 4.0 / 3.0 * std::f64::consts::PI * 8.0);
        let t = mesh_stats(&torus(DVec3::new(5.0, 0.0, 1.0), 3.0, 1.0, nu, nv)).unwrap();
        prop_assert_eq!(t.genus, Some(1));
        prop_assert_eq!(t.euler_characteristic, 0);
        prop_assert!(t.is_closed && t.is_consistently_oriented && t.volume > 0.0);
        prop_assert_eq!(t.triangles, (2 * nu * nv) as usize);
    }

    #[test]
    fn removing_faces_opens_boundary_loops(seg in 8u32..30, rings in 6u32..20) {
        let sphere = uv_sphere(DVec3::ZERO, 1.0, seg, rings);
        // One band triangle pair near the north pole, one near the south: two separate holes.
        let nf = sphere.face_count();
        let cut = without_faces(&sphere, &[2 * seg as usize, nf - 1]);
        let s = mesh_stats(&cut).unwrap();
        prop_assert_eq!(s.boundary_loops, 2);
        prop_assert_eq!(s.boundary_edges, 6);
        prop_assert!(!s.is_closed);
        prop_assert_eq!(s.genus, None);
        prop_assert_eq!(s.euler_characteristic, 0);
    }
}

#[test]
fn two_spheres_are_two_components_and_torus_volume_is_close() {
    let a = uv_sphere(DVec3::ZERO, 1.0, 64, 32);
    let b = uv_sphere(DVec3::X * 5.0, 1.0, 64, 32);
    let m = montedoro_geom::ops::merge::merge_meshes(&[&a, &b]).unwrap();
    let s = mesh_stats(&m).unwrap();
    assert_eq!(s.components, 2);
    assert_eq!(s.euler_characteristic, 4);
    assert_eq!(s.genus, Some(0));
    let t = mesh_stats(&torus(DVec3::ZERO, 3.0, 1.0, 256, 128)).unwrap();
    let exact = 2.0 * std::f64::consts::PI.powi(2) * 3.0;
    assert!((t.volume - exact).abs() / exact < 1e-3, "{}", t.volume);
}

#[test]
fn non_manifold_fan_and_bowtie_are_counted() {
    // Three triangles on the edge (0, 1).
    let p = vec![
        DVec3::ZERO,
        DVec3::X,
        DVec3::new(0.5, 1.0, 0.0),
        DVec3::new(0.5, -1.0, 0.0),
        DVec3::new(0.5, 0.0, 1.0),
    ];
    let m = Mesh::from_triangles(p, &[[0, 1, 2], [1, 0, 3], [0, 1, 4]]);
    let s = mesh_stats(&m).unwrap();
    assert_eq!(s.non_manifold_edges, 1);
    assert_eq!(s.non_manifold_vertices, 2);
    assert_eq!(s.boundary_edges, 6);
    assert!(!s.is_closed);
    // Two triangles touching at one vertex: a bowtie.
    let p = vec![
        DVec3::ZERO,
        DVec3::new(1.0, 1.0, 0.0),
        DVec3::new(1.0, -1.0, 0.0),
        DVec3::new(-1.0, 1.0, 0.0),
        DVec3::new(-1.0, -1.0, 0.0),
    ];
    let m = Mesh::from_triangles(p, &[[0, 2, 1], [0, 3, 4]]);
    let s = mesh_stats(&m).unwrap();
    assert_eq!(s.non_manifold_edges, 0);
    assert_eq!(s.non_manifold_vertices, 1);
    assert_eq!(s.components, 1);
    assert_eq!(s.boundary_loops, 2);
}

#[test]
fn flipped_face_degenerate_and_unreferenced_are_reported() {
    let mut m = box_mesh(DVec3::ZERO, DVec3::ONE);
    let mut faces = Faces::new();
    for (i, f) in m.faces.iter().enumerate() {
        if i == 0 {
            faces.push(&[f[0], f[2], f[1]]);
        } else {
            faces.push(f);
        }
    }
    faces.push(&[0, 0, 1]);
    m.faces = faces;
    m.positions.push(DVec3::splat(9.0));
    let s = mesh_stats(&m).unwrap();
    assert!(!s.is_consistently_oriented);
    assert_eq!(s.degenerate_faces, 1);
    assert_eq!(s.unreferenced_vertices, 1);
    assert_eq!(s.genus, None);
    let bad = Mesh::from_triangles(vec![DVec3::ZERO], &[[0, 1, 2]]);
    assert!(mesh_stats(&bad).is_err());
}
