//! Repair on synthetic damage (holes, flipped faces, duplicate vertices and faces, non-manifold
//! fins) and on the real holed bunny and the open Sceaux façade.
#![allow(clippy::unwrap_used)] // A failing unwrap is a failing test.

use montedoro_geom::codec::encode_mesh;
use montedoro_geom::ops::mesh_stats::mesh_stats;
use montedoro_geom::rng::Rng;
use montedoro_geom::spatial::TriangleBvh;
use montedoro_geom::synthetic::shapes::uv_sphere;
use montedoro_geom::{DVec3, Faces, Mesh};
use montedoro_mesh::repair::{RepairOptions, repair};
use proptest::prelude::*;

mod common;
use common::{shared_mesh, shuffled};

fn rebuild(m: &Mesh, faces: &[Vec<u32>]) -> Mesh {
    let mut f = Faces::new();
    for x in faces {
        f.push(x);
    }
    Mesh {
        positions: m.positions.clone(),
        faces: f,
        ..Default::default()
    }
}

/// Options that keep every component, however small.
fn keep_small_parts() -> RepairOptions {
    RepairOptions {
        min_component_faces: 0,
        min_component_area: 0.0,
        ..Default::default()
    }
}

fn assert_clean(out: &Mesh) {
    let s = mesh_stats(out).unwrap();
    assert_eq!(s.non_manifold_edges, 0);
    assert_eq!(s.non_manifold_vertices, 0);
    assert!(s.is_consistently_oriented);
}

/// One face turned over and one hole, for every face turned: the sphere comes back closed and
/// outward. Orientation walks each component from its first face; with the hole the sphere is
/// open then, and when the face turned over came first, the whole sphere followed it and was
/// closed inward by the patch.
#[test]
fn a_sphere_with_a_hole_comes_back_outward_whichever_face_is_turned() {
    let m = uv_sphere(DVec3::ZERO, 1.0, 12, 6);
    let faces: Vec<Vec<u32>> = m.faces.iter().map(|f| f.to_vec()).collect();
    for turned in 0..faces.len() {
        let mut damaged = faces.clone();
        damaged[turned].reverse();
        damaged.remove((turned + faces.len() / 2) % faces.len());
        let (out, rep) = repair(&rebuild(&m, &damaged), &RepairOptions::default()).unwrap();
        assert_clean(&out);
        let s = mesh_stats(&out).unwrap();
        assert!(s.is_closed, "face {turned}: {rep:?}");
        assert!(s.volume > 0.0, "face {turned} turned: volume {}", s.volume);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, .. ProptestConfig::default() })]
    #[test]
    fn damaged_spheres_come_back_closed_and_outward(seed in 0u64..500, holes in 1usize..4, flips in 0usize..6) {
        let m = uv_sphere(DVec3::ZERO, 1.0, 24, 12);
        let mut rng = Rng::new(seed);
        let mut faces: Vec<Vec<u32>> = m.faces.iter().map(|f| f.to_vec()).collect();
        for _ in 0..flips {
            let i = rng.below(faces.len() as u64) as usize;
            faces[i].reverse();
        }
        for _ in 0..holes {
            let i = rng.below(faces.len() as u64) as usize;
            faces.remove(i);
        }
        let i = rng.below(faces.len() as u64) as usize;
        let dup = faces[i].clone();
        faces.push(dup);
        let damaged = rebuild(&m, &faces);
        let (out, rep) = repair(&damaged, &RepairOptions::default()).unwrap();
        assert_clean(&out);
        // Vertices, faces and corners in another order: the same bytes.
        let (again, _) = repair(&shuffled(&damaged, seed ^ 3), &RepairOptions::default()).unwrap();
        prop_assert!(encode_mesh(&out) == encode_mesh(&again), "input order changed the output");
        let s = mesh_stats(&out).unwrap();
        prop_assert!(s.is_closed, "{:?}", rep);
        prop_assert!(s.volume > 0.0);
        prop_assert_eq!(s.genus, Some(0));
        prop_assert_eq!(rep.duplicate_faces, 1);
    }
}

#[test]
fn welds_splits_fins_and_fills() {
    // Two triangles sharing an edge through duplicated vertices, plus a fin on that edge.
    let p = vec![
        DVec3::new(0.0, 0.0, 0.0),
        DVec3::new(1.0, 0.0, 0.0),
        DVec3::new(0.0, 1.0, 0.0),
        DVec3::new(1.0, 0.0, 0.0),
        DVec3::new(0.0, 1.0, 0.0),
        DVec3::new(1.0, 1.0, 0.0),
        DVec3::new(0.5, 0.5, 1.0),
    ];
    let m = Mesh {
        positions: p,
        faces: Faces::from_triangles(&[[0, 1, 2], [3, 5, 4], [1, 2, 6], [0, 0, 1]]),
        ..Default::default()
    };
    let opts = keep_small_parts();
    let (out, rep) = repair(&m, &opts).unwrap();
    assert_eq!(rep.welded_vertices, 2);
    assert_eq!(rep.degenerate_faces, 1);
    assert_eq!(rep.non_manifold_edges, 1);
    assert_clean(&out);
    assert!(out.face_count() >= 2);
}

/// A closed quad torus (major radius 2, minor 0.5), `nu` × `nv` quads; faces row by row.
fn quad_torus(nu: u32, nv: u32) -> Mesh {
    let id = |i: u32, j: u32| (i % nu) * nv + (j % nv);
    let mut pos = Vec::new();
    for i in 0..nu {
        for j in 0..nv {
            let (u, v) = (
                i as f64 * std::f64::consts::TAU / nu as f64,
                j as f64 * std::f64::consts::TAU / nv as f64,
            );
            let r = 2.0 + 0.5 * v.cos();
            pos.push(DVec3::new(r * u.cos(), r * u.sin(), 0.5 * v.sin()));
        }
    }
    let mut faces = Faces::new();
    for i in 0..nu {
        for j in 0..nv {
            faces.push(&[id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    Mesh {
        positions: pos,
        faces,
        ..Default::default()
    }
}

/// The faces of `m` but those in `gone`.
fn faces_without(m: &Mesh, gone: &[usize]) -> Vec<Vec<u32>> {
    m.faces
        .iter()
        .enumerate()
        .filter(|(f, _)| !gone.contains(f))
        .map(|(_, f)| f.to_vec())
        .collect()
}

#[test]
fn holes_in_a_quad_mesh_get_quad_patches() {
    let m = quad_torus(48, 16);
    let nv = 16;
    let at = |i: u32, j: u32| (i * nv + j) as usize;
    // One quad (a 4-loop), three in a row (8), and a 4 × 4 block (a 16-loop, which takes rings).
    let mut gone = vec![at(2, 3)];
    gone.extend((0..3).map(|k| at(10 + k, 5)));
    gone.extend((0..16).map(|k| at(20 + k / 4, 8 + k % 4)));
    let faces = faces_without(&m, &gone);
    let holed = rebuild(&m, &faces);
    let (out, rep) = repair(&holed, &RepairOptions::default()).unwrap();
    assert_eq!(rep.holes_filled, 3);
    assert_clean(&out);
    let s = mesh_stats(&out).unwrap();
    assert_eq!((s.boundary_edges, s.genus), (0, Some(1)));
    assert!(out.faces.iter().all(|f| f.len() == 4), "all quads");
    // The patches are as fair as the triangle patches of the same holes: no vertex further
    // from the torus (a membrane over the 16-loop sags by up to its sagitta, about 0.19).
    let off_torus = |m: &Mesh| {
        m.positions
            .iter()
            .map(|p| {
                let ring = DVec3::new(p.x, p.y, 0.0).normalize() * 2.0;
                (p.distance(ring) - 0.5).abs()
            })
            .fold(0.0, f64::max)
    };
    let tris: Vec<Vec<u32>> = faces
        .iter()
        .flat_map(|f| [vec![f[0], f[1], f[2]], vec![f[0], f[2], f[3]]])
        .collect();
    let (tri_out, _) = repair(&rebuild(&m, &tris), &RepairOptions::default()).unwrap();
    let (q, t) = (off_torus(&out), off_torus(&tri_out));
    assert!(
        q <= 1.1 * t + 1e-3,
        "quad patches {q}, triangle patches {t}"
    );
}

#[test]
fn odd_holes_in_a_quad_mesh_get_quad_patches() {
    // A row of seven quads removed from the torus and the strip of five in its middle closed
    // by merging its two rails: what is left is a pure quad mesh with two holes of three edges.
    let m = quad_torus(48, 16);
    let nv = 16;
    let id = |i: u32, j: u32| i * nv + j;
    let gone: Vec<usize> = (2..=8).map(|i| id(i, 5) as usize).collect();
    let merged = |v: u32| {
        let (i, j) = (v / nv, v % nv);
        if j == 6 && (3..=8).contains(&i) {
            id(i, 5)
        } else {
            v
        }
    };
    let faces: Vec<Vec<u32>> = faces_without(&m, &gone)
        .into_iter()
        .map(|f| f.into_iter().map(merged).collect())
        .collect();
    let holed = rebuild(&m, &faces);
    let s = mesh_stats(&holed).unwrap();
    assert_eq!(s.boundary_edges, 6, "two holes of three edges");
    assert!(holed.faces.iter().all(|f| f.len() == 4));
    let (out, rep) = repair(&holed, &RepairOptions::default()).unwrap();
    assert_eq!(rep.odd_holes_evened, 2, "{rep:?}");
    assert_eq!(rep.holes_filled, 2);
    assert_clean(&out);
    let s = mesh_stats(&out).unwrap();
    assert_eq!((s.boundary_edges, s.genus), (0, Some(1)));
    assert!(out.faces.iter().all(|f| f.len() == 4), "all quads");
    // The only strip from one hole to the other runs once around the torus (41 quads), each
    // cut in two. A hole's new vertex is a straight corner of its loop, so the patch is a
    // ring of four quads around one.
    assert_eq!(out.face_count(), holed.face_count() + 41 + rep.patch_faces);
    assert_eq!(rep.patch_faces, 10, "{rep:?}");
}

#[test]
fn small_faces_are_not_degenerate() {
    // A 1 mm cube beside a 5 m torus: its faces' area, 1e-6 m², is 2·10⁴ times the bound for
    // a degenerate face (1e-12 of the diagonal squared), though (2·area)² is under it.
    let mut m = quad_torus(48, 16);
    let cube = montedoro_geom::synthetic::shapes::box_quads(DVec3::ZERO, DVec3::splat(1e-3));
    let base = m.positions.len() as u32;
    m.positions.extend(&cube.positions);
    for f in cube.faces.iter() {
        let g: Vec<u32> = f.iter().map(|&v| v + base).collect();
        m.faces.push(&g);
    }
    let opts = keep_small_parts();
    let (out, rep) = repair(&m, &opts).unwrap();
    assert_eq!(rep.degenerate_faces, 0);
    assert_eq!(out.face_count(), m.face_count());
}

#[test]
fn a_pinched_hole_in_a_quad_mesh_is_two_quad_patches() {
    // Two quads that meet only at a corner: their hole passes twice through that vertex.
    let m = quad_torus(48, 16);
    let nv = 16;
    let at = |i: u32, j: u32| (i * nv + j) as usize;
    let faces = faces_without(&m, &[at(5, 5), at(6, 6)]);
    let (out, rep) = repair(&rebuild(&m, &faces), &RepairOptions::default()).unwrap();
    assert_eq!(rep.holes_filled, 2);
    assert_clean(&out);
    assert_eq!(mesh_stats(&out).unwrap().boundary_edges, 0);
    assert!(out.faces.iter().all(|f| f.len() == 4), "all quads");
    assert_eq!(out.face_count(), m.face_count());
}

#[test]
fn a_twisted_quad_is_replaced_by_a_sound_patch() {
    // One corner of a quad of the torus pulled across the quad's diagonal, past the opposite
    // corner: that quad and its neighbours at the corner turn both ways.
    let mut m = quad_torus(48, 16);
    let f = m.faces.face(100).to_vec();
    let (p1, p3) = (m.positions[f[1] as usize], m.positions[f[3] as usize]);
    m.positions[f[1] as usize] = p1 + 1.2 * (p3 - p1);
    let twisted = |m: &Mesh| {
        m.faces
            .iter()
            .filter(|f| f.len() == 4)
            .filter(|f| {
                let p: Vec<DVec3> = f.iter().map(|&v| m.positions[v as usize]).collect();
                let n = (0..4).fold(DVec3::ZERO, |n, k| n + p[k].cross(p[(k + 1) % 4]));
                (0..4).any(|k| (p[(k + 1) % 4] - p[k]).cross(p[(k + 3) % 4] - p[k]).dot(n) < 0.0)
            })
            .count()
    };
    assert!(twisted(&m) > 0);
    let (out, rep) = repair(&m, &RepairOptions::default()).unwrap();
    assert!(rep.twisted_quads > 0);
    assert_clean(&out);
    assert_eq!(mesh_stats(&out).unwrap().boundary_edges, 0);
    // The pulled corner stays on the hole's loop, where no quad layout is sound: the patch
    // there is triangles (fill_quads checks every quad corner against the triangle patch).
    assert_eq!(twisted(&out), 0);
}

#[test]
fn faces_touching_at_a_copied_corner_do_not_cross() {
    // Two faces that meet only at one corner position: touching there is no intersection. A
    // third face pierces the first.
    let p = vec![
        DVec3::new(0.0, 0.0, 0.0),
        DVec3::new(1.0, 0.0, 0.0),
        DVec3::new(0.0, 1.0, 0.0),
        DVec3::new(0.0, 0.0, 0.0),
        DVec3::new(-1.0, 0.0, 0.5),
        DVec3::new(0.0, -1.0, 0.5),
    ];
    let opts = RepairOptions {
        weld_tolerance: 0.0,
        max_hole_edges: 0,
        ..keep_small_parts()
    };
    let touching = Mesh {
        positions: p.clone(),
        faces: Faces::from_triangles(&[[0, 1, 2], [3, 4, 5]]),
        ..Default::default()
    };
    // The corners weld, and the vertex (two fans) is split again into copies before the
    // crossing test runs: the state a cut non-manifold part leaves.
    let (_, rep) = repair(&touching, &opts).unwrap();
    assert_eq!(rep.self_intersections, 0, "{rep:?}");
    let mut q = p;
    q.extend([
        DVec3::new(0.2, 0.2, -0.5),
        DVec3::new(0.3, 0.2, 0.5),
        DVec3::new(0.2, 0.3, 0.5),
    ]);
    let crossing = Mesh {
        positions: q,
        faces: Faces::from_triangles(&[[0, 1, 2], [3, 4, 5], [6, 7, 8]]),
        ..Default::default()
    };
    let (_, rep) = repair(&crossing, &opts).unwrap();
    assert_eq!(rep.self_intersections, 1, "{rep:?}");
}

#[test]
fn a_layer_folded_onto_a_non_manifold_edge_is_removed() {
    // Edge 0–1 has three faces: one on each side, and a third lying flat on the first (its
    // corner on the same side, in the same plane), as an overlapping retriangulation leaves.
    let p = vec![
        DVec3::new(0.0, 0.0, 0.0),
        DVec3::new(1.0, 0.0, 0.0),
        DVec3::new(0.3, 1.0, 0.0),
        DVec3::new(0.5, -1.0, 0.0),
        DVec3::new(0.6, 0.4, 0.0),
    ];
    let m = Mesh {
        positions: p,
        faces: Faces::from_triangles(&[[0, 1, 2], [1, 0, 3], [0, 1, 4]]),
        ..Default::default()
    };
    let opts = RepairOptions {
        max_hole_edges: 0,
        ..keep_small_parts()
    };
    let (out, rep) = repair(&m, &opts).unwrap();
    assert_eq!(rep.non_manifold_edges, 1, "{rep:?}");
    assert_eq!(rep.overlapping_faces_removed, 1, "{rep:?}");
    assert_eq!(out.face_count(), 2);
    assert_clean(&out);
}

#[test]
fn empty_stays_empty_and_nan_is_an_error() {
    let (out, _) = repair(&Mesh::default(), &RepairOptions::default()).unwrap();
    assert_eq!(out.face_count(), 0);
    let mut m = uv_sphere(DVec3::ZERO, 1.0, 8, 4);
    m.positions[0].y = f64::NAN;
    assert!(repair(&m, &RepairOptions::default()).is_err());
    // A tiny mesh is never emptied by the small-component rule.
    let t = Mesh::from_triangles(vec![DVec3::ZERO, DVec3::X, DVec3::Y], &[[0, 1, 2]]);
    assert_eq!(
        repair(&t, &RepairOptions::default())
            .unwrap()
            .0
            .face_count(),
        1
    );
}

#[test]
fn holed_bunny_is_closed_manifold_and_close_to_the_input() {
    let Some(m) = shared_mesh("meshes/pymeshfix_StanfordBunny_holes.ply") else {
        return;
    };
    let before = mesh_stats(&m).unwrap();
    assert!(before.non_manifold_edges > 0 && before.boundary_edges > 0);
    let (out, rep) = repair(&m, &RepairOptions::default()).unwrap();
    assert_clean(&out);
    let s = mesh_stats(&out).unwrap();
    assert_eq!(s.boundary_edges, 0, "{rep:?}");
    assert_eq!(rep.holes_too_large, 0);
    assert!(s.volume > 0.0, "outward");
    // Input vertices stay on the output surface.
    let bvh = TriangleBvh::new(&out);
    let diag = m.bbox().diagonal();
    let mut d: Vec<f64> = m
        .positions
        .iter()
        .map(|p| bvh.closest(*p).unwrap().distance_squared.sqrt())
        .collect();
    d.sort_by(f64::total_cmp);
    assert!(
        d[d.len() * 99 / 100] < 1e-9 * diag,
        "p99 {}",
        d[d.len() * 99 / 100]
    );
    assert!(
        d[d.len() - 1] < 0.01 * diag,
        "max {}",
        d[d.len() - 1] / diag
    );
}

#[test]
fn sceaux_facade_keeps_its_outer_boundary() {
    let Some(m) = shared_mesh("buildings/sceaux_castle_mesh_refine.ply") else {
        return;
    };
    let before = mesh_stats(&m).unwrap();
    let (out, rep) = repair(&m, &RepairOptions::default()).unwrap();
    assert_clean(&out);
    assert!(rep.outer_boundaries_kept >= 1);
    let s = mesh_stats(&out).unwrap();
    assert!(
        s.boundary_edges as f64 >= 0.9 * before.boundary_edges as f64,
        "{} vs {}",
        s.boundary_edges,
        before.boundary_edges
    );
    assert!(out.face_count() as f64 > 0.99 * m.face_count() as f64);
}
