//! Quad remeshing: topology guarantees (closed, manifold, oriented, same genus, boundaries and
//! creases kept), face-count targets, quad shares, adaptive density, errors and byte-identical
//! output across runs, thread counts and input orders, on reference shapes, random perturbations and a real
//! genus-4 scan.

use glam::DVec3;
use montedoro_geom::Mesh;
use montedoro_geom::codec::encode_mesh;
use montedoro_geom::ops::mesh_stats::{MeshStats, mesh_stats};
use montedoro_geom::rng::Rng;
use montedoro_geom::spatial::TriangleBvh;
use montedoro_geom::synthetic::shapes::{box_mesh, torus, uv_sphere};
use montedoro_mesh::quadremesh::{
    FACE_COUNT_TOLERANCE, QuadRemeshError, QuadRemeshOptions, auto_subdivisions, quad_remesh,
};
use proptest::prelude::*;

mod common;
use common::{shared_mesh, shuffled};

fn opts(target: usize) -> QuadRemeshOptions {
    QuadRemeshOptions {
        target_faces: target,
        ..Default::default()
    }
}

fn stats(m: &Mesh) -> MeshStats {
    mesh_stats(m).expect("valid output")
}

/// Checks that hold for every output; returns the output stats.
fn check_sound(input: &Mesh, out: &Mesh, target: usize, tol: f64) -> MeshStats {
    let si = stats(input);
    let so = stats(out);
    assert_eq!(so.non_manifold_edges, 0, "non-manifold edges");
    assert_eq!(so.non_manifold_vertices, 0, "non-manifold vertices");
    assert!(so.is_consistently_oriented, "orientation");
    assert_eq!(so.degenerate_faces, 0, "degenerate faces");
    assert_eq!(so.unreferenced_vertices, 0);
    assert_eq!(so.components, si.components);
    if si.boundary_edges == 0 {
        assert_eq!(so.boundary_edges, 0, "closed in, closed out");
        assert_eq!(so.genus, si.genus, "genus");
        // Same orientation as the input: the enclosed volume keeps its sign.
        assert!(so.volume * si.volume > 0.0);
        assert!((so.volume - si.volume).abs() < 0.1 * si.volume.abs());
    } else {
        assert_eq!(so.boundary_loops, si.boundary_loops, "boundary loops");
    }
    // No flipped face: each face's normal agrees with the input's normal where it lies.
    let bvh = TriangleBvh::new(input);
    let sheet = sheet_normals(input);
    let mut flipped = 0;
    let mut normals = Vec::with_capacity(out.face_count());
    for f in out.faces.iter() {
        let p: Vec<DVec3> = f.iter().map(|&i| out.positions[i as usize]).collect();
        let mut n = DVec3::ZERO;
        for k in 0..p.len() {
            n += p[k].cross(p[(k + 1) % p.len()]);
        }
        normals.push(n.normalize_or_zero());
        let c = p.iter().sum::<DVec3>() / p.len() as f64;
        // The input's area-weighted normal under the face (noise-proof), else the closest one.
        let r = p.iter().map(|q| q.distance(c)).fold(0.0, f64::max);
        // Only triangles facing the closest one's sheet: not the far side of a thin part, nor
        // a sliver folded over.
        let n0 = sheet[bvh.closest(c).expect("closest").triangle];
        // (The closest triangle's unit normal is only the fallback: added to the area-weighted
        // sum it outweighed it, and one sliver standing on edge under a sound quad of the
        // armadillo counted as a flip.)
        let mut sn = DVec3::ZERO;
        for t in bvh.triangles_within(c, r) {
            let [a, b, d] = bvh.triangle(t).expect("triangle");
            let nt = (b - a).cross(d - a);
            if nt.dot(n0) > 0.0 {
                sn += nt;
            }
        }
        if sn == DVec3::ZERO {
            sn = n0;
        }
        if n.dot(sn) <= 0.0 {
            flipped += 1;
        }
    }
    // No fold-over: no two faces sharing an edge more than 150° apart.
    let mut by_edge: std::collections::HashMap<(u32, u32), Vec<usize>> = Default::default();
    for (fi, f) in out.faces.iter().enumerate() {
        for k in 0..f.len() {
            let (a, b) = (f[k], f[(k + 1) % f.len()]);
            by_edge.entry((a.min(b), a.max(b))).or_default().push(fi);
        }
    }
    let fold_overs = by_edge
        .values()
        .filter(|fs| fs.len() == 2 && normals[fs[0]].dot(normals[fs[1]]) < -0.866)
        .count();
    assert_eq!(fold_overs, 0, "fold-overs");
    assert_eq!(flipped, 0, "flipped faces");
    let off = (so.faces as f64 - target as f64).abs() / target as f64;
    assert!(off <= tol, "{} faces for target {target}", so.faces);
    so
}

/// Which way the input faces at each of its triangles (fan order): the area-weighted normal of
/// the triangles sharing a corner with it, so that a sliver folded over does not decide it.
fn sheet_normals(m: &Mesh) -> Vec<DVec3> {
    let tris: Vec<[u32; 3]> = m.faces.triangles().map(|(t, _)| t).collect();
    let area = |t: &[u32; 3]| {
        let [a, b, c] = t.map(|v| m.positions[v as usize]);
        (b - a).cross(c - a)
    };
    let mut at = vec![DVec3::ZERO; m.positions.len()];
    for t in &tris {
        for &v in t {
            at[v as usize] += area(t);
        }
    }
    tris.iter()
        .map(|t| {
            t.iter()
                .map(|&v| at[v as usize])
                .sum::<DVec3>()
                .normalize_or_zero()
        })
        .collect()
}

#[test]
fn sphere_closed_pure_quad_on_target() {
    let m = uv_sphere(DVec3::ZERO, 1.0, 32, 16);
    let (out, rep) = quad_remesh(&m, &opts(1500)).expect("remesh");
    assert_eq!(rep.self_intersecting_faces, 0, "{rep:?}");
    let s = check_sound(&m, &out, 1500, FACE_COUNT_TOLERANCE);
    assert_eq!(s.quads, s.faces);
    assert_eq!(rep.quad_share, 1.0);
    assert_eq!(s.genus, Some(0));
    // Vertices lie on the input surface (within the chord error of the 32×16 sphere).
    for p in &out.positions {
        assert!((p.length() - 1.0).abs() < 0.02, "{p}");
    }
    assert!(rep.valence4_share > 0.85, "{}", rep.valence4_share);
    // A closed genus-0 quad mesh has Σ(4 − valence) = 8 over its vertices.
    assert!(rep.singularities >= 8);
}

#[test]
fn torus_keeps_genus_one() {
    let m = torus(DVec3::ZERO, 2.0, 0.7, 48, 20);
    let (out, rep) = quad_remesh(&m, &opts(2000)).expect("remesh");
    assert_eq!(rep.self_intersecting_faces, 0, "{rep:?}");
    let s = check_sound(&m, &out, 2000, FACE_COUNT_TOLERANCE);
    assert_eq!(s.genus, Some(1));
    assert_eq!(rep.quads, rep.faces);
    assert!(rep.valence4_share > 0.9, "{}", rep.valence4_share);
}

#[test]
fn a_thin_ring_stays_round_below_its_thickness() {
    // Tube radius 0.06 on a ring of radius 2: at 400 quads the uniform quad side (≈ 0.11) is
    // wider than the tube, which would be flattened onto one side. Thin parts keep at least six
    // working edges around instead, so the count may exceed the target here.
    let (major, minor) = (2.0, 0.06);
    let m = torus(DVec3::ZERO, major, minor, 400, 12);
    let (out, rep) = quad_remesh(&m, &opts(400)).expect("remesh");
    assert_eq!(rep.self_intersecting_faces, 0, "{rep:?}");
    let s = check_sound(&m, &out, 400, f64::INFINITY);
    assert_eq!(s.genus, Some(1));
    assert!(rep.faces >= 400);
    let tube = |p: DVec3| {
        let ring = DVec3::new(p.x, p.y, 0.0).normalize_or_zero() * major;
        p.distance(ring)
    };
    // On the tube: all but a few vertices whose projection a flip check undid (they stay within
    // a third of the radius).
    let off: Vec<f64> = out
        .positions
        .iter()
        .map(|p| (tube(*p) - minor).abs() / minor)
        .filter(|d| *d >= 0.1)
        .collect();
    assert!(off.len() * 1000 <= out.positions.len(), "{off:?}");
    assert!(off.iter().all(|d| *d < 0.35), "{off:?}");
    // Round, not flat: every input vertex is near the output surface.
    let bvh = TriangleBvh::new(&out);
    for p in &m.positions {
        let d = bvh.closest(*p).expect("closest").distance_squared.sqrt();
        assert!(d < 0.3 * minor, "{p} is {d} from the output");
    }
}

#[test]
fn two_subdivisions_leave_fewer_singular_vertices() {
    let m = torus(DVec3::ZERO, 2.0, 0.7, 96, 40);
    let (one, r1) = quad_remesh(&m, &opts(6000)).expect("remesh");
    let two_opts = QuadRemeshOptions {
        subdivisions: 2,
        ..opts(6000)
    };
    let (two, r2) = quad_remesh(&m, &two_opts).expect("remesh");
    check_sound(&m, &one, 6000, FACE_COUNT_TOLERANCE);
    let s = check_sound(&m, &two, 6000, FACE_COUNT_TOLERANCE);
    assert_eq!(s.genus, Some(1));
    assert_eq!((r1.subdivisions, r2.subdivisions), (1, 2));
    assert_eq!(r2.quad_share, 1.0);
    assert!(
        2 * r2.singularities <= r1.singularities,
        "{} singular vertices with two splits, {} with one",
        r2.singularities,
        r1.singularities
    );
    // Vertices stay on the torus (within the chord error of the 96×40 input).
    for p in &two.positions {
        let ring = DVec3::new(p.x, p.y, 0.0).normalize_or_zero() * 2.0;
        assert!((p.distance(ring) - 0.7).abs() < 0.01, "{p}");
    }
    let again = quad_remesh(&m, &two_opts).expect("remesh").0;
    assert_eq!(encode_mesh(&two), encode_mesh(&again));
}

#[test]
fn the_default_splits_follow_the_target() {
    // Small targets keep one split (the layout must follow the shape); large ones split more.
    let o = |target_faces, pure_quad| QuadRemeshOptions {
        target_faces,
        pure_quad,
        ..Default::default()
    };
    assert_eq!(o(1, true).subdivisions, 0, "automatic by default");
    let auto: Vec<u32> = [6, 10_000, 32_000, 40_000, 130_000, 140_000, 1_000_000]
        .map(|t| auto_subdivisions(&o(t, true)))
        .to_vec();
    assert_eq!(auto, [1, 1, 1, 2, 2, 3, 3]);
    assert_eq!(
        auto_subdivisions(&o(1_000_000, false)),
        1,
        "quad dominant: no split"
    );
    // A default run at a large target uses two splits and keeps the torus sound.
    let m = torus(DVec3::ZERO, 2.0, 0.7, 192, 80);
    let (out, rep) = quad_remesh(&m, &opts(40_000)).expect("remesh");
    assert_eq!(rep.subdivisions, 2);
    check_sound(&m, &out, 40_000, FACE_COUNT_TOLERANCE);
}

#[test]
fn thin_parts_take_two_subdivisions_back_to_one() {
    // The thin ring of the test above needs its working edges; split twice they would give about
    // four times the target, so one split is used.
    let m = torus(DVec3::ZERO, 2.0, 0.06, 400, 12);
    let o = QuadRemeshOptions {
        subdivisions: 2,
        ..opts(400)
    };
    let (_, rep) = quad_remesh(&m, &o).expect("remesh");
    assert_eq!(rep.subdivisions, 1);
    let (_, one) = quad_remesh(&m, &opts(400)).expect("remesh");
    assert_eq!(rep.faces, one.faces);
}

fn on_box_face(p: DVec3, axis: usize, value: f64) -> bool {
    (p[axis] - value).abs() < 1e-9
}

#[test]
fn cube_creases_are_edges_of_the_output() {
    let m = box_mesh(DVec3::ZERO, DVec3::ONE);
    let (out, rep) = quad_remesh(&m, &opts(600)).expect("remesh");
    let s = check_sound(&m, &out, 600, FACE_COUNT_TOLERANCE);
    assert_eq!(s.genus, Some(0));
    assert_eq!(rep.feature_edges, 12);
    // Every vertex on the cube, every face flat on one side of it.
    for p in &out.positions {
        let d = (0..3)
            .map(|a| p[a].abs().min((p[a] - 1.0).abs()))
            .fold(f64::INFINITY, f64::min);
        assert!(d < 1e-9, "{p} off the cube");
    }
    for f in out.faces.iter() {
        let flat = (0..3).any(|a| {
            [0.0, 1.0].iter().any(|&v| {
                f.iter()
                    .all(|&i| on_box_face(out.positions[i as usize], a, v))
            })
        });
        assert!(flat, "face {f:?} folds over a crease");
    }
    // The twelve edges of the cube are covered by output edges: total length 12.
    let mut along = 0.0;
    for f in out.faces.iter() {
        for k in 0..f.len() {
            let (a, b) = (
                out.positions[f[k] as usize],
                out.positions[f[(k + 1) % f.len()] as usize],
            );
            let on_edge = |p: DVec3| {
                (0..3)
                    .filter(|&ax| p[ax].abs() < 1e-9 || (p[ax] - 1.0).abs() < 1e-9)
                    .count()
                    >= 2
            };
            // Both ends on the same cube edge: they share two extreme coordinates.
            let shared = (0..3)
                .filter(|&ax| {
                    (a[ax] - b[ax]).abs() < 1e-12
                        && (a[ax].abs() < 1e-9 || (a[ax] - 1.0).abs() < 1e-9)
                })
                .count();
            if on_edge(a) && on_edge(b) && shared >= 2 {
                along += a.distance(b);
            }
        }
    }
    // Each crease edge is seen once from each side.
    assert!(
        (along / 2.0 - 12.0).abs() < 1e-6,
        "crease length {}",
        along / 2.0
    );
}

/// Open cylinder of radius 1 and height 2 (two boundary loops), outward.
fn open_cylinder(nu: u32, nv: u32) -> Mesh {
    let mut pos = Vec::new();
    for j in 0..=nv {
        for i in 0..nu {
            let a = std::f64::consts::TAU * f64::from(i) / f64::from(nu);
            pos.push(DVec3::new(
                a.cos(),
                a.sin(),
                2.0 * f64::from(j) / f64::from(nv),
            ));
        }
    }
    let id = |i: u32, j: u32| j * nu + i % nu;
    let mut tris = Vec::new();
    for j in 0..nv {
        for i in 0..nu {
            tris.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            tris.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    Mesh::from_triangles(pos, &tris)
}

/// Flat square sheet [−1, 1]² (a topological disc: one boundary loop with four corners),
/// normal +Z, `n × n` squares each split along alternating diagonals.
fn sheet(n: u32) -> Mesh {
    let mut pos = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let f = |k: u32| 2.0 * f64::from(k) / f64::from(n) - 1.0;
            pos.push(DVec3::new(f(i), f(j), 0.0));
        }
    }
    let id = |i: u32, j: u32| j * (n + 1) + i;
    let mut tris = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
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

#[test]
fn open_cylinder_keeps_both_rims() {
    let m = open_cylinder(40, 20);
    let si = stats(&m);
    assert_eq!(si.boundary_loops, 2);
    let (out, rep) = quad_remesh(&m, &opts(1200)).expect("remesh");
    let s = check_sound(&m, &out, 1200, FACE_COUNT_TOLERANCE);
    assert_eq!(s.boundary_loops, 2);
    assert_eq!(rep.quads, rep.faces);
    // Boundary vertices stay on the rims; the rims stay at full length (2π each, less chords).
    let bstats = boundary_vertices(&out);
    assert!(!bstats.is_empty());
    for v in bstats {
        let z = out.positions[v].z;
        assert!(
            z.abs() < 1e-9 || (z - 2.0).abs() < 1e-9,
            "boundary vertex at z = {z}"
        );
    }
    for p in &out.positions {
        assert!((p.truncate().length() - 1.0).abs() < 0.01);
    }
}

#[test]
fn open_sheet_stays_a_disc_with_its_corners() {
    let m = sheet(16);
    let si = stats(&m);
    assert_eq!((si.boundary_loops, si.euler_characteristic), (1, 1));
    let (out, _) = quad_remesh(&m, &opts(800)).expect("remesh");
    let s = check_sound(&m, &out, 800, FACE_COUNT_TOLERANCE);
    assert_eq!(s.euler_characteristic, 1);
    for p in &out.positions {
        assert!(p.z.abs() < 1e-12 && p.x.abs().max(p.y.abs()) <= 1.0 + 1e-9);
    }
    // The four corners of the sheet are output vertices.
    for c in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
        let c = DVec3::new(c.0, c.1, 0.0);
        assert!(
            out.positions.iter().any(|p| p.distance(c) < 1e-12),
            "corner {c} lost"
        );
    }
    // Every output face faces +Z like the input.
    for f in out.faces.iter() {
        let (a, b, c) = (
            out.positions[f[0] as usize],
            out.positions[f[1] as usize],
            out.positions[f[2] as usize],
        );
        assert!((b - a).cross(c - a).z > 0.0);
    }
}

#[test]
fn a_sliver_folded_over_in_the_input_leaves_no_fold() {
    // Scans fold over in places (the Chinese dragon in 176 triangles, Max Planck in 70): here
    // one vertex of a flat sheet is pushed past the far side of one of its triangles, which
    // turns two of its triangles face down under their neighbours. Judged by such a sliver's
    // own normal, the quads lying flat over it were folds that no retry could clear (two were
    // reported after eight retries).
    let mut m = sheet(16);
    let v = 8 * 17 + 8;
    let t = m
        .faces
        .iter()
        .find(|f| f.contains(&v))
        .map(|f| f.to_vec())
        .expect("a face at the centre");
    let k = t.iter().position(|&x| x == v).expect("corner");
    let (x, y) = (
        m.positions[t[(k + 1) % 3] as usize],
        m.positions[t[(k + 2) % 3] as usize],
    );
    let mid = 0.5 * (x + y);
    m.positions[v as usize] = mid + 0.6 * (mid - m.positions[v as usize]);
    let down = m
        .faces
        .iter()
        .filter(|f| {
            let [a, b, c] = [f[0], f[1], f[2]].map(|i| m.positions[i as usize]);
            (b - a).cross(c - a).z < 0.0
        })
        .count();
    assert_eq!(down, 2, "two triangles folded over");
    let (out, rep) = quad_remesh(&m, &opts(800)).expect("remesh");
    assert_eq!(rep.folded_faces, 0, "{rep:?}");
    check_sound(&m, &out, 800, FACE_COUNT_TOLERANCE);
    for f in out.faces.iter() {
        let p: Vec<DVec3> = f.iter().map(|&i| out.positions[i as usize]).collect();
        let n: DVec3 = (0..p.len()).map(|i| p[i].cross(p[(i + 1) % p.len()])).sum();
        assert!(n.z > 0.0, "a face turned down");
    }
}

#[test]
fn a_hole_in_a_sheet_gives_each_of_its_corners_two_quads() {
    // The hole's corners are wide, 270° of the sheet around each: one quad spanning such a
    // corner has a reflex corner there, folded whatever the smoothing does.
    let full = sheet(24);
    let tris: Vec<[u32; 3]> = full
        .faces
        .iter()
        .filter(|f| {
            let c = f.iter().map(|&v| full.positions[v as usize]).sum::<DVec3>() / 3.0;
            c.x.abs().max(c.y.abs()) > 0.25
        })
        .map(|f| [f[0], f[1], f[2]])
        .collect();
    let m = Mesh::from_triangles(full.positions.clone(), &tris);
    assert_eq!(stats(&m).boundary_loops, 2);
    for subdivisions in [1, 2] {
        for target in [400, 700, 1000] {
            let o = QuadRemeshOptions {
                subdivisions,
                ..opts(target)
            };
            let (out, rep) = quad_remesh(&m, &o).expect("remesh");
            check_sound(&m, &out, target, FACE_COUNT_TOLERANCE);
            assert_eq!(
                rep.folded_faces, 0,
                "s={subdivisions}, {target} faces: {rep:?}"
            );
            for c in [(-0.25, -0.25), (0.25, -0.25), (0.25, 0.25), (-0.25, 0.25)] {
                let c = DVec3::new(c.0, c.1, 0.0);
                let v = out
                    .positions
                    .iter()
                    .position(|p| p.distance(c) < 1e-12)
                    .unwrap_or_else(|| {
                        panic!(
                            "s={subdivisions}, {target}: corner {c} lost, nearest {:?}",
                            out.positions
                                .iter()
                                .map(|p| p.distance(c))
                                .fold(f64::MAX, f64::min)
                        )
                    }) as u32;
                let around = out.faces.iter().filter(|f| f.contains(&v)).count();
                assert!(
                    around >= 2,
                    "s={subdivisions}, {target} faces: corner {c} in {around} face"
                );
            }
        }
    }
}

fn boundary_vertices(m: &Mesh) -> Vec<usize> {
    let mut e: Vec<(u32, u32)> = Vec::new();
    for f in m.faces.iter() {
        for k in 0..f.len() {
            let (a, b) = (f[k], f[(k + 1) % f.len()]);
            e.push((a.min(b), a.max(b)));
        }
    }
    e.sort_unstable();
    let mut out = Vec::new();
    for (i, x) in e.iter().enumerate() {
        let dup = (i > 0 && e[i - 1] == *x) || (i + 1 < e.len() && e[i + 1] == *x);
        if !dup {
            out.push(x.0 as usize);
            out.push(x.1 as usize);
        }
    }
    out.sort_unstable();
    out.dedup();
    out
}

#[test]
fn quad_dominant_keeps_few_triangles() {
    let m = torus(DVec3::ZERO, 2.0, 0.7, 48, 20);
    let o = QuadRemeshOptions {
        pure_quad: false,
        ..opts(1500)
    };
    let (out, rep) = quad_remesh(&m, &o).expect("remesh");
    let s = check_sound(&m, &out, 1500, FACE_COUNT_TOLERANCE);
    assert!(rep.quad_share >= 0.95, "{}", rep.quad_share);
    assert!(s.triangles > 0 || rep.quad_share == 1.0);
}

#[test]
fn adaptive_puts_small_quads_where_curvature_is_high() {
    // An ellipsoid: the tips at |x| = 2 are far more curved than the flat middle.
    let mut m = uv_sphere(DVec3::ZERO, 1.0, 64, 32);
    for p in &mut m.positions {
        *p = DVec3::new(2.0 * p.x, 0.6 * p.y, 0.6 * p.z);
    }
    let mean_edge = |out: &Mesh, tip: bool| {
        let (mut s, mut n) = (0.0, 0);
        for f in out.faces.iter() {
            let a = out.positions[f[0] as usize];
            if (a.x.abs() > 1.7) == tip && (tip || a.x.abs() < 0.5) {
                s += a.distance(out.positions[f[1] as usize]);
                n += 1;
            }
        }
        s / f64::from(n.max(1))
    };
    let (uni, _) = quad_remesh(&m, &opts(2000)).expect("uniform");
    let o = QuadRemeshOptions {
        adaptive: 100.0,
        ..opts(2000)
    };
    let (ada, _) = quad_remesh(&m, &o).expect("adaptive");
    check_sound(&m, &ada, 2000, FACE_COUNT_TOLERANCE);
    let r_uni = mean_edge(&uni, true) / mean_edge(&uni, false);
    let r_ada = mean_edge(&ada, true) / mean_edge(&ada, false);
    assert!(
        r_ada < 0.8 * r_uni,
        "tip/middle edge ratio {r_ada} vs uniform {r_uni}"
    );
}

#[test]
fn same_bytes_across_runs_and_thread_counts() {
    let m = torus(DVec3::ZERO, 2.0, 0.5, 40, 16);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| encode_mesh(&quad_remesh(&m, &opts(1000)).expect("remesh").0))
    };
    let a = run(1);
    assert_eq!(a, run(1));
    assert_eq!(a, run(3));
    // A different seed gives a different (still sound) mesh: the seed is really used.
    let o = QuadRemeshOptions {
        seed: 45,
        ..opts(1000)
    };
    let (other, _) = quad_remesh(&m, &o).expect("remesh");
    check_sound(&m, &other, 1000, FACE_COUNT_TOLERANCE);
    assert_ne!(a, encode_mesh(&other));
}

#[test]
fn quad_input_is_accepted() {
    let m = montedoro_geom::synthetic::shapes::box_quads(DVec3::ZERO, DVec3::splat(2.0));
    let (out, _) = quad_remesh(&m, &opts(300)).expect("remesh");
    check_sound(&m, &out, 300, FACE_COUNT_TOLERANCE);
}

#[test]
fn bad_inputs_are_errors() {
    let mut m = uv_sphere(DVec3::ZERO, 1.0, 8, 4);
    assert!(matches!(
        quad_remesh(&m, &opts(2)),
        Err(QuadRemeshError::TargetTooSmall { target: 2, .. })
    ));
    m.positions[3].y = f64::NAN;
    assert!(matches!(
        quad_remesh(&m, &opts(100)),
        Err(QuadRemeshError::Invalid(_))
    ));
    // Three triangles on one edge.
    let p = vec![
        DVec3::ZERO,
        DVec3::X,
        DVec3::Y,
        DVec3::Z,
        DVec3::new(1.0, 1.0, 1.0),
    ];
    let nm = Mesh::from_triangles(p, &[[0, 1, 2], [1, 0, 3], [0, 1, 4]]);
    assert!(matches!(
        quad_remesh(&nm, &opts(100)),
        Err(QuadRemeshError::NonManifoldEdges { count: 1 })
    ));
    let flipped = Mesh::from_triangles(
        vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::new(1.0, 1.0, 0.0)],
        &[[0, 1, 2], [1, 2, 3]],
    );
    assert!(matches!(
        quad_remesh(&flipped, &opts(100)),
        Err(QuadRemeshError::InconsistentOrientation)
    ));
    assert!(matches!(
        quad_remesh(&Mesh::default(), &opts(100)),
        Err(QuadRemeshError::Empty)
    ));
}

#[test]
fn fertility_genus_four() {
    let Some(m) = shared_mesh("statues/fertility.off") else {
        return;
    };
    let (out, rep) = quad_remesh(&m, &opts(8000)).expect("remesh");
    assert_eq!(rep.self_intersecting_faces, 0, "{rep:?}");
    let s = check_sound(&m, &out, 8000, FACE_COUNT_TOLERANCE);
    assert_eq!(s.genus, Some(4));
    assert_eq!(rep.quad_share, 1.0);
    assert!(rep.valence4_share > 0.88, "{}", rep.valence4_share);
    let again = quad_remesh(&m, &opts(8000)).expect("remesh").0;
    assert_eq!(encode_mesh(&out), encode_mesh(&again));
    let shuffled = quad_remesh(&shuffled(&m, 11), &opts(8000))
        .expect("remesh")
        .0;
    assert_eq!(encode_mesh(&out), encode_mesh(&shuffled), "input order");
}

#[test]
fn armadillo_two_splits_leave_no_fold() {
    // Squashed quads bent over the rim of its thin ear folded 51 faces before the fold
    // collapses; smoothing alone could not unfold them.
    let Some(m) = shared_mesh("meshes/armadillo_libigl.obj") else {
        return;
    };
    let o = QuadRemeshOptions {
        target_faces: 40_000,
        subdivisions: 2,
        ..Default::default()
    };
    let (out, rep) = quad_remesh(&m, &o).expect("remesh");
    assert_eq!(rep.self_intersecting_faces, 0, "{rep:?}");
    assert_eq!(rep.folded_faces, 0, "{rep:?}");
    assert_eq!(rep.quad_share, 1.0);
    check_sound(&m, &out, 40_000, FACE_COUNT_TOLERANCE);
}

#[test]
fn max_planck_folded_over_input_gives_no_fold_over() {
    // The decimated bust folds over in 70 triangles. Judged by those slivers' own normals,
    // quads lying flat over them were folds, and untangling bent them over to match: 29 faces
    // more than 150° from a neighbour, 25 reported folded and 19 crossing others at 40k quads.
    // It also has triangles turned over against all three neighbours: at Instant Meshes' count
    // for it (40,318 quads), quads projected onto one doubled up on one spot, one fold and two
    // crossing faces after eight retries, until they left the projection surface.
    let Some(m) = shared_mesh("statues/decimated-max.obj") else {
        return;
    };
    for target in [40_000, 40_318] {
        let (out, rep) = quad_remesh(&m, &opts(target)).expect("remesh");
        assert_eq!(rep.folded_faces, 0, "{target}: {rep:?}");
        assert_eq!(rep.self_intersecting_faces, 0, "{target}: {rep:?}");
        check_sound(&m, &out, target, FACE_COUNT_TOLERANCE);
    }
}

#[test]
fn chinese_dragon_leaves_no_vertex_off_the_surface() {
    // At 39,542 quads one vertex whose faces stood almost on edge to the surface stayed 1.25
    // units (0.6 of a quad side) off it: landing it alone folded two of its faces, so it was
    // left. Now it lands and its neighbourhood is untangled.
    let Some(m) = shared_mesh("meshes/cgal_ChineseDragon-10kv.off") else {
        return;
    };
    let (out, rep) = quad_remesh(&m, &opts(39_542)).expect("remesh");
    assert_eq!(rep.folded_faces, 0, "{rep:?}");
    let off = farthest(&out.positions, &m);
    let side = mean_side(&out);
    assert!(
        off < 0.1 * side,
        "a vertex {off} off the surface (mean side {side})"
    );
}

#[test]
fn chinese_dragon_two_splits_meet_the_count() {
    // Between two scales known to give too many and too few faces, rescaling alone drifted:
    // each round at the coarser scale collapsed vertices that the finer one never split back
    // (0.94 of the target, then down to 0.84 over sixteen rounds).
    let Some(m) = shared_mesh("meshes/cgal_ChineseDragon-10kv.off") else {
        return;
    };
    let o = QuadRemeshOptions {
        target_faces: 39_002,
        subdivisions: 2,
        crease_angle_deg: 180.0,
        ..Default::default()
    };
    let (out, rep) = quad_remesh(&m, &o).expect("remesh");
    let off = (rep.faces as f64 / 39_002.0 - 1.0).abs();
    assert!(off <= FACE_COUNT_TOLERANCE, "{} faces: {rep:?}", rep.faces);
    let s = stats(&out);
    assert_eq!((s.non_manifold_edges, s.non_manifold_vertices), (0, 0));
    assert!(s.is_consistently_oriented);
    assert_eq!(rep.quad_share, 1.0);
}

/// Largest distance from an input vertex to the output surface, and the output's mean side.
fn missed_by(input: &Mesh, out: &Mesh) -> (f64, f64) {
    (farthest(&input.positions, out), mean_side(out))
}

/// Largest distance from one of `points` to the surface `to`.
fn farthest(points: &[DVec3], to: &Mesh) -> f64 {
    let bvh = TriangleBvh::new(to);
    points
        .iter()
        .map(|&p| bvh.closest(p).expect("closest").point.distance(p))
        .fold(0.0, f64::max)
}

/// Mean side of the faces of `m`.
fn mean_side(m: &Mesh) -> f64 {
    let (mut sum, mut n) = (0.0, 0);
    for f in m.faces.iter() {
        for k in 0..f.len() {
            sum += m.positions[f[k] as usize].distance(m.positions[f[(k + 1) % f.len()] as usize]);
            n += 1;
        }
    }
    sum / n as f64
}

#[test]
fn a_spike_thinner_than_a_quad_keeps_its_tip() {
    // A sphere whose pole is pulled out into a needle about two quads long and much thinner
    // than one: the faces around it cut it off unless a vertex goes onto the tip.
    let mut m = uv_sphere(DVec3::ZERO, 1.0, 48, 32);
    m.positions[0] = DVec3::Z * 1.35;
    for s in [1, 2] {
        let o = QuadRemeshOptions {
            target_faces: 800,
            subdivisions: s,
            ..Default::default()
        };
        let (out, rep) = quad_remesh(&m, &o).expect("remesh");
        check_sound(&m, &out, 800, FACE_COUNT_TOLERANCE);
        let (worst, side) = missed_by(&m, &out);
        assert!(rep.snapped_vertices > 0, "{rep:?}");
        assert!(
            worst < 0.25 * side,
            "s={s}: tip missed by {worst} with sides of {side}"
        );
    }
}

fn noisy(mut m: Mesh, amp: f64, seed: u64) -> Mesh {
    let mut rng = Rng::new(seed);
    for p in &mut m.positions {
        *p += DVec3::new(rng.normal(), rng.normal(), rng.normal()) * amp;
    }
    m
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 6, ..ProptestConfig::default() })]
    #[test]
    fn random_shapes_stay_sound(
        seed in 0u64..1000,
        torus_shape in any::<bool>(),
        amp in 0.0f64..0.02,
        target in 300usize..1500,
        adaptive in 0.0f64..100.0,
        pure in any::<bool>(),
    ) {
        let base = if torus_shape {
            torus(DVec3::ZERO, 1.5, 0.6, 36, 16)
        } else {
            uv_sphere(DVec3::ZERO, 1.0, 24, 12)
        };
        let m = noisy(base, amp, seed);
        // The torus's tube keeps about six working edges around whatever the target (the
        // thin-part cap), which is about 450 faces: below that the count may not be met.
        let target = if torus_shape { target.max(600) } else { target };
        let o = QuadRemeshOptions { target_faces: target, adaptive, pure_quad: pure, seed, ..Default::default() };
        let (out, rep) = quad_remesh(&m, &o).expect("remesh");
        check_sound(&m, &out, target, FACE_COUNT_TOLERANCE);
        // Vertices, faces and corners in another order: the same bytes.
        let (again, _) = quad_remesh(&shuffled(&m, seed ^ 5), &o).expect("remesh");
        prop_assert!(encode_mesh(&out) == encode_mesh(&again), "input order changed the output");
        if pure {
            prop_assert_eq!(rep.quad_share, 1.0);
        } else {
            prop_assert!(rep.quad_share >= 0.9, "{}", rep.quad_share);
        }
    }
}
