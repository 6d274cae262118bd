//! Triangle BVH closest points and ray casts agree with an independent brute-force reference.

use montedoro_geom::spatial::{Feature, TriangleBvh, closest_point_on_triangle};
use montedoro_geom::{DVec3, Mesh};
use proptest::prelude::*;

/// Reference point–triangle squared distance: plane projection when inside, else the best of the
/// three segments (a different method from the BVH's Voronoi-region code).
fn ref_dist2(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> f64 {
    let seg = |s: DVec3, e: DVec3| {
        let d = e - s;
        let l = d.length_squared();
        let t = if l > 0.0 {
            ((p - s).dot(d) / l).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (s + d * t).distance_squared(p)
    };
    let mut best = seg(a, b).min(seg(b, c)).min(seg(c, a));
    let n = (b - a).cross(c - a);
    let nl = n.length_squared();
    if nl > 1e-20 * (b - a).length_squared() * (c - a).length_squared() && nl > 0.0 {
        let q = p - n * ((p - a).dot(n) / nl);
        let inside = [(a, b), (b, c), (c, a)]
            .iter()
            .all(|&(s, e)| (e - s).cross(q - s).dot(n) >= 0.0);
        if inside {
            best = best.min(q.distance_squared(p));
        }
    }
    best
}

fn brute(mesh: &Mesh, p: DVec3) -> f64 {
    mesh.triangle_positions()
        .map(|[a, b, c]| ref_dist2(p, a, b, c))
        .fold(f64::INFINITY, f64::min)
}

fn coord() -> impl Strategy<Value = f64> {
    prop_oneof![(-2i32..3).prop_map(|i| i as f64 * 0.5), -1.5f64..1.5]
}

fn vec3() -> impl Strategy<Value = DVec3> {
    (coord(), coord(), coord()).prop_map(|(x, y, z)| DVec3::new(x, y, z))
}

/// Random soup: some triangles degenerate (repeated or collinear vertices).
fn soup() -> impl Strategy<Value = Mesh> {
    proptest::collection::vec((vec3(), vec3(), vec3(), 0u8..6), 1..60).prop_map(|tris| {
        let mut pos = Vec::new();
        let mut idx = Vec::new();
        for (a, b, c, kind) in tris {
            let c = match kind {
                0 => a,                  // two equal vertices
                1 => a + (b - a) * 0.25, // collinear
                _ => c,
            };
            let base = pos.len() as u32;
            pos.extend([a, b, c]);
            idx.push([base, base + 1, base + 2]);
        }
        Mesh::from_triangles(pos, &idx)
    })
}

/// A closed octahedron-like mesh with jittered vertices, subdivided by shared vertices.
fn closed() -> impl Strategy<Value = Mesh> {
    proptest::collection::vec(0.5f64..1.5, 6).prop_map(|r| {
        let pos = vec![
            DVec3::X * r[0],
            -DVec3::X * r[1],
            DVec3::Y * r[2],
            -DVec3::Y * r[3],
            DVec3::Z * r[4],
            -DVec3::Z * r[5],
        ];
        let tris = [
            [0, 2, 4],
            [2, 1, 4],
            [1, 3, 4],
            [3, 0, 4],
            [2, 0, 5],
            [1, 2, 5],
            [3, 1, 5],
            [0, 3, 5],
        ];
        Mesh::from_triangles(pos, &tris)
    })
}

fn check(mesh: &Mesh, queries: &[DVec3]) -> Result<(), TestCaseError> {
    let bvh = TriangleBvh::new(mesh);
    let diag = mesh.bbox().diagonal().max(1.0);
    // Points exactly on vertices and edge midpoints, plus the random ones.
    let mut qs: Vec<DVec3> = queries.to_vec();
    for [a, b, c] in mesh.triangle_positions().take(10) {
        qs.extend([a, (a + b) * 0.5, (b + c) * 0.5, (a + b + c) / 3.0]);
    }
    for q in qs {
        let got = bvh
            .closest(q)
            .ok_or_else(|| TestCaseError::fail("no result"))?;
        let want = brute(mesh, q);
        prop_assert!(
            (got.distance_squared.sqrt() - want.sqrt()).abs() <= 1e-9 * diag,
            "q={q:?} got {} want {}",
            got.distance_squared.sqrt(),
            want.sqrt()
        );
        // The reported point lies on the reported triangle at the reported distance.
        prop_assert!(
            (got.point.distance_squared(q) - got.distance_squared).abs() <= 1e-12 * diag * diag
        );
        let [a, b, c] = bvh
            .triangle(got.triangle)
            .ok_or_else(|| TestCaseError::fail("tri"))?;
        prop_assert!(ref_dist2(got.point, a, b, c) <= 1e-20 * diag * diag + 1e-24);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]
    #[test]
    fn closest_matches_brute_force_on_soups(mesh in soup(), qs in proptest::collection::vec(vec3(), 1..20)) {
        check(&mesh, &qs)?;
    }
    #[test]
    fn closest_matches_brute_force_on_closed_meshes(mesh in closed(), qs in proptest::collection::vec(vec3(), 1..20)) {
        check(&mesh, &qs)?;
    }
}

#[test]
fn features_are_reported() {
    let (a, b, c) = (DVec3::ZERO, DVec3::X, DVec3::Y);
    let (p, f) = closest_point_on_triangle(DVec3::new(0.2, 0.2, 1.0), a, b, c);
    assert_eq!(f, Feature::Face);
    assert!(p.distance(DVec3::new(0.2, 0.2, 0.0)) < 1e-15);
    assert_eq!(
        closest_point_on_triangle(DVec3::new(-1.0, -1.0, 0.0), a, b, c).1,
        Feature::Vertex(0)
    );
    assert_eq!(
        closest_point_on_triangle(DVec3::new(2.0, -0.1, 0.0), a, b, c).1,
        Feature::Vertex(1)
    );
    assert_eq!(
        closest_point_on_triangle(DVec3::new(0.5, -1.0, 0.0), a, b, c).1,
        Feature::Edge(0)
    );
    assert_eq!(
        closest_point_on_triangle(DVec3::new(1.0, 1.0, 0.0), a, b, c).1,
        Feature::Edge(1)
    );
    assert_eq!(
        closest_point_on_triangle(DVec3::new(-1.0, 0.5, 0.0), a, b, c).1,
        Feature::Edge(2)
    );
    // Degenerate: all three vertices on a line.
    let (p, f) = closest_point_on_triangle(DVec3::new(0.5, 1.0, 0.0), a, b, DVec3::X * 0.5);
    assert_eq!(p, DVec3::new(0.5, 0.0, 0.0));
    assert!(matches!(f, Feature::Edge(_)));
}

#[test]
fn quads_report_faces_and_rays_hit_nearest() {
    // Two parallel unit quads at z=0 and z=1, wound so normals point +z.
    let pos = vec![
        DVec3::new(0.0, 0.0, 0.0),
        DVec3::new(1.0, 0.0, 0.0),
        DVec3::new(1.0, 1.0, 0.0),
        DVec3::new(0.0, 1.0, 0.0),
        DVec3::new(0.0, 0.0, 1.0),
        DVec3::new(1.0, 0.0, 1.0),
        DVec3::new(1.0, 1.0, 1.0),
        DVec3::new(0.0, 1.0, 1.0),
    ];
    let mesh = Mesh::from_quads(pos, &[[0, 1, 2, 3], [4, 5, 6, 7]]);
    let bvh = TriangleBvh::new(&mesh);
    assert_eq!(bvh.len(), 4);
    let cp = bvh.closest(DVec3::new(0.2, 0.7, 0.9)).expect("closest");
    assert_eq!(cp.face, 1);
    assert!((cp.distance_squared - 0.01).abs() < 1e-15);
    let hit = bvh
        .ray_cast(DVec3::new(0.3, 0.6, 5.0), -DVec3::Z, 100.0)
        .expect("hit");
    assert_eq!(hit.face, 1);
    assert!((hit.t - 4.0).abs() < 1e-12);
    assert_eq!(hit.normal, DVec3::Z);
    let hit = bvh
        .ray_cast(DVec3::new(0.3, 0.6, 0.5), -DVec3::Z, 100.0)
        .expect("hit");
    assert_eq!(hit.face, 0);
    assert!(
        bvh.ray_cast(DVec3::new(0.3, 0.6, 0.5), -DVec3::Z, 0.4)
            .is_none()
    );
    assert!(
        bvh.ray_cast(DVec3::new(3.0, 0.6, 0.5), -DVec3::Z, 100.0)
            .is_none()
    );
    assert_eq!(bvh.triangle_normal(0), DVec3::Z);
    // Both triangles of the lower quad touch its corner; only the upper quad is 1 away.
    assert_eq!(
        bvh.triangles_within(DVec3::new(0.0, 0.0, -0.5), 0.5),
        vec![0, 1]
    );
    assert_eq!(
        bvh.triangles_within(DVec3::new(1.0, 1.0, 0.5), 0.5).len(),
        4
    );
}

#[test]
fn ray_cast_matches_brute_force() {
    let mut rng = montedoro_geom::rng::Rng::new(3);
    let pos: Vec<DVec3> = (0..300)
        .map(|_| {
            DVec3::new(
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
            )
        })
        .collect();
    let tris: Vec<[u32; 3]> = (0..100).map(|i| [3 * i, 3 * i + 1, 3 * i + 2]).collect();
    let mesh = Mesh::from_triangles(pos, &tris);
    let bvh = TriangleBvh::new(&mesh);
    let mut hits = 0;
    for _ in 0..200 {
        let o = DVec3::new(
            rng.range(-2.0, 2.0),
            rng.range(-2.0, 2.0),
            rng.range(-2.0, 2.0),
        );
        let d = DVec3::new(rng.normal(), rng.normal(), rng.normal());
        let mut best = f64::INFINITY;
        for [a, b, c] in mesh.triangle_positions() {
            // Plane intersection then inside test.
            let n = (b - a).cross(c - a);
            let den = n.dot(d);
            if den == 0.0 {
                continue;
            }
            let t = n.dot(a - o) / den;
            if t < 0.0 {
                continue;
            }
            let q = o + d * t;
            let s = [(a, b), (b, c), (c, a)].map(|(s, e)| (e - s).cross(q - s).dot(n));
            if s.iter().all(|&x| x >= 0.0) {
                best = best.min(t);
            }
        }
        match bvh.ray_cast(o, d, f64::INFINITY) {
            Some(h) => {
                hits += 1;
                assert!(
                    (h.t - best).abs() <= 1e-9 * (1.0 + best),
                    "{} vs {best}",
                    h.t
                )
            }
            None => assert!(best.is_infinite()),
        }
    }
    assert!(hits > 10);
}
