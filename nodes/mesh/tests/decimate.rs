//! Decimation properties on random and real meshes: manifold output, no fold-overs, targets met
//! within 1 %, no new boundary, byte-identical results for the same input and for shuffled
//! vertex/face order.
#![allow(clippy::unwrap_used)] // A failing unwrap is a failing test.

use montedoro_geom::codec::encode_mesh;
use montedoro_geom::ops::mesh_stats::mesh_stats;
use montedoro_geom::rng::Rng;
use montedoro_geom::synthetic::shapes::{torus, uv_sphere};
use montedoro_geom::{DVec3, Mesh};
use montedoro_mesh::decimate::{
    BoundaryMode, DecimateError, DecimateOptions, Target, count_boundary_edges, count_foldovers,
    decimate,
};
use proptest::prelude::*;

mod common;
use common::{shared_mesh, shuffled};

/// Height field on an `nx × ny` grid with random heights (an open surface with one boundary).
fn grid(nx: u32, ny: u32, amp: f64, seed: u64) -> Mesh {
    let mut rng = Rng::new(seed);
    let mut pos = Vec::new();
    for j in 0..=ny {
        for i in 0..=nx {
            let (x, y) = (i as f64, j as f64);
            pos.push(DVec3::new(
                x,
                y,
                amp * rng.range(-1.0, 1.0) + 0.3 * (0.4 * x).sin(),
            ));
        }
    }
    let w = nx + 1;
    let mut tris = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let (a, b, c, d) = (
                j * w + i,
                j * w + i + 1,
                (j + 1) * w + i + 1,
                (j + 1) * w + i,
            );
            if (i + j) % 2 == 0 {
                tris.push([a, b, c]);
                tris.push([a, c, d]);
            } else {
                tris.push([a, b, d]);
                tris.push([b, c, d]);
            }
        }
    }
    Mesh::from_triangles(pos, &tris)
}

/// Closed surface with radial noise.
fn noisy_sphere(seg: u32, rings: u32, amp: f64, seed: u64) -> Mesh {
    let mut m = uv_sphere(DVec3::new(1.0, 2.0, 3.0), 2.0, seg, rings);
    let mut rng = Rng::new(seed);
    for p in &mut m.positions {
        let d = *p - DVec3::new(1.0, 2.0, 3.0);
        *p += d * amp * rng.range(-1.0, 1.0);
    }
    m
}

/// Every soundness property we promise, for one run.
fn check_sound(input: &Mesh, opts: &DecimateOptions) -> Mesh {
    let (out, rep) = decimate(input, opts).expect("decimate");
    let s_in = mesh_stats(input).expect("stats");
    let s = mesh_stats(&out).expect("stats");
    assert_eq!(s.non_manifold_edges, 0, "non-manifold edges");
    assert_eq!(s.non_manifold_vertices, 0, "non-manifold vertices");
    assert!(s.is_consistently_oriented, "orientation");
    assert!(out.face_count() <= input.face_count(), "face count grew");
    assert!(
        s.boundary_edges <= s_in.boundary_edges,
        "new boundary edges"
    );
    assert_eq!(s.boundary_loops.min(1), s_in.boundary_loops.min(1));
    assert!(
        count_foldovers(&out, 150.0) <= count_foldovers(input, 150.0),
        "fold-over created"
    );
    assert_eq!(rep.output_faces, out.face_count());
    if rep.target_met {
        let want = rep.target_faces as f64;
        assert!((out.face_count() as f64) <= want * 1.01 + 1.0);
    }
    if s_in.is_closed {
        assert!(s.is_closed, "closed input must stay closed");
        assert_eq!(s.genus, s_in.genus, "genus changed");
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, .. ProptestConfig::default() })]

    #[test]
    fn random_grids_stay_sound(nx in 4u32..18, ny in 4u32..18, amp in 0.0f64..0.4,
                               ratio in 0.1f64..0.95, seed in 0u64..1000, locked in any::<bool>()) {
        let m = grid(nx, ny, amp, seed);
        let opts = DecimateOptions {
            target: Target::Ratio(ratio),
            boundary: if locked { BoundaryMode::Locked } else { BoundaryMode::Weighted(100.0) },
            ..Default::default()
        };
        let out = check_sound(&m, &opts);
        if locked {
            // Locked boundary: every boundary edge of the input is still there.
            prop_assert_eq!(count_boundary_edges(&out), count_boundary_edges(&m));
        }
        // Same input, same bytes; shuffled input, same bytes.
        let again = decimate(&m, &opts).unwrap().0;
        prop_assert_eq!(encode_mesh(&out), encode_mesh(&again));
        let sh = decimate(&shuffled(&m, seed ^ 7), &opts).unwrap().0;
        prop_assert_eq!(encode_mesh(&out), encode_mesh(&sh));
    }

    #[test]
    fn random_closed_meshes_meet_targets(seg in 8u32..30, rings in 6u32..20, amp in 0.0f64..0.05,
                                         ratio in 0.1f64..0.9, seed in 0u64..1000) {
        let m = noisy_sphere(seg, rings, amp, seed);
        let opts = DecimateOptions { target: Target::Ratio(ratio), ..Default::default() };
        let (out, rep) = decimate(&m, &opts).unwrap();
        check_sound(&m, &opts);
        prop_assert!(rep.target_met, "{:?}", rep);
        let want = rep.target_faces as f64;
        prop_assert!((out.face_count() as f64 - want).abs() <= 0.01 * want + 1.0);
        let sh = decimate(&shuffled(&m, seed), &opts).unwrap().0;
        prop_assert_eq!(encode_mesh(&out), encode_mesh(&sh));
    }
}

#[test]
fn torus_keeps_genus_and_hits_face_target() {
    let m = torus(DVec3::ZERO, 3.0, 1.0, 60, 30);
    let opts = DecimateOptions {
        target: Target::Faces(500),
        ..Default::default()
    };
    let out = check_sound(&m, &opts);
    assert!(
        (out.face_count() as i64 - 500).abs() <= 5,
        "{}",
        out.face_count()
    );
    assert_eq!(mesh_stats(&out).unwrap().genus, Some(1));
    // Vertices stay near the true torus surface.
    for p in &out.positions {
        let r = (p.x * p.x + p.y * p.y).sqrt() - 3.0;
        let d = (r * r + p.z * p.z).sqrt() - 1.0;
        assert!(d.abs() < 0.1, "vertex {p} is {d} off the torus");
    }
}

#[test]
fn flat_grid_collapses_to_few_faces_exactly_in_plane() {
    let m = grid(20, 20, 0.0, 1);
    let mut flat = m.clone();
    for p in &mut flat.positions {
        p.z = 0.0;
    }
    let opts = DecimateOptions {
        target: Target::Ratio(0.1),
        ..Default::default()
    };
    let out = check_sound(&flat, &opts);
    assert!(out.positions.iter().all(|p| p.z.abs() < 1e-12));
    let s = mesh_stats(&out).unwrap();
    assert!((s.area - 400.0).abs() < 1e-6, "area {}", s.area);
}

#[test]
fn attributes_follow_the_collapse() {
    let mut m = noisy_sphere(24, 12, 0.0, 3);
    m.colors = Some(
        m.positions
            .iter()
            .map(|p| if p.z > 3.0 { [255, 0, 0] } else { [0, 0, 255] })
            .collect(),
    );
    m.normals = Some(
        m.positions
            .iter()
            .map(|p| (*p - DVec3::new(1.0, 2.0, 3.0)).normalize())
            .collect(),
    );
    let (out, _) = decimate(
        &m,
        &DecimateOptions {
            target: Target::Ratio(0.3),
            ..Default::default()
        },
    )
    .unwrap();
    let (c, n) = (out.colors.as_ref().unwrap(), out.normals.as_ref().unwrap());
    assert_eq!(c.len(), out.positions.len());
    for (p, nn) in out.positions.iter().zip(n) {
        let radial = (*p - DVec3::new(1.0, 2.0, 3.0)).normalize();
        assert!(nn.dot(radial) > 0.9 && (nn.length() - 1.0).abs() < 1e-9);
    }
    // Far from the equator the colour is the side's colour.
    for (p, cc) in out.positions.iter().zip(c) {
        if p.z > 4.0 {
            assert_eq!(*cc, [255, 0, 0]);
        }
        if p.z < 2.0 {
            assert_eq!(*cc, [0, 0, 255]);
        }
    }
}

#[test]
fn bad_input_is_an_error_and_empty_stays_empty() {
    let mut m = grid(3, 3, 0.1, 1);
    m.positions[2].x = f64::NAN;
    assert!(matches!(
        decimate(&m, &DecimateOptions::default()),
        Err(DecimateError::Invalid(_))
    ));
    let m = grid(3, 3, 0.1, 1);
    let opts = DecimateOptions {
        target: Target::Ratio(0.0),
        ..Default::default()
    };
    assert!(matches!(
        decimate(&m, &opts),
        Err(DecimateError::BadRatio(_))
    ));
    let (e, _) = decimate(&Mesh::default(), &DecimateOptions::default()).unwrap();
    assert_eq!(e.face_count(), 0);
    // Target above the input: nothing changes.
    let opts = DecimateOptions {
        target: Target::Faces(10_000),
        ..Default::default()
    };
    assert_eq!(decimate(&m, &opts).unwrap().0.face_count(), m.face_count());
}

#[test]
fn real_scans_decimate_soundly_and_order_independently() {
    for rel in [
        "statues/fertility.off",
        "buildings/sceaux_castle_mesh.ply",
        "meshes/cgal_ChineseDragon-10kv.off",
    ] {
        let Some(m) = shared_mesh(rel) else { return };
        for ratio in [0.7, 0.3] {
            let opts = DecimateOptions {
                target: Target::Ratio(ratio),
                ..Default::default()
            };
            let out = check_sound(&m, &opts);
            let want = (m.face_count() as f64 * ratio).round();
            assert!(
                (out.face_count() as f64 - want).abs() <= 0.01 * want,
                "{rel} {ratio}"
            );
            let sh = decimate(&shuffled(&m, 11), &opts).unwrap().0;
            assert_eq!(encode_mesh(&out), encode_mesh(&sh), "{rel} shuffled");
        }
    }
}

#[test]
fn full_density_statue_to_ten_percent_stays_on_the_surface() {
    // The marching-tetrahedra TIN is full of slivers; collapses that would create one are
    // penalised, not refused (refusing them left only expensive collapses: a 300× larger mean
    // distance at this size).
    use montedoro_geom::spatial::TriangleBvh;
    use montedoro_geom::synthetic::statue::{StatueParams, statue_mesh};
    let m = statue_mesh(&StatueParams {
        target_triangles: 1_500_000,
        ..Default::default()
    });
    let opts = DecimateOptions {
        target: Target::Ratio(0.1),
        ..Default::default()
    };
    let (out, report) = decimate(&m, &opts).unwrap();
    assert!(report.target_met, "{report:?}");
    let s = mesh_stats(&out).unwrap();
    assert_eq!(s.non_manifold_edges, 0);
    assert_eq!(count_foldovers(&out, 150.0), 0);
    let bbox = montedoro_geom::bbox::Aabb::from_points(&m.positions);
    let diag = bbox.diagonal();
    let bvh = TriangleBvh::new(&out);
    let sum: f64 = m
        .positions
        .iter()
        .map(|p| bvh.closest(*p).unwrap().distance_squared.sqrt())
        .sum();
    let mean = sum / m.positions.len() as f64 / diag;
    // Measured 1.2e-6 of the diagonal (pymeshlab 1.2e-6); refusing the collapses gave 3.3e-4.
    assert!(mean < 1e-5, "mean distance {mean:e} of the diagonal");
}
