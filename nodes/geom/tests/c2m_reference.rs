//! C2M agrees with an exact brute-force f64 reference, signs like CloudCompare, is thread-count
//! independent, and draws a readable histogram.

use montedoro_geom::c2m::{C2mError, C2mOptions, C2mStats, SignMode, cloud_to_mesh};
use montedoro_geom::render::{histogram_png, write_histogram_png};
use montedoro_geom::rng::Rng;
use montedoro_geom::{DVec3, Mesh, PointCloud};
use proptest::prelude::*;

/// Reference: minimum over all triangles of a plane-projection / segment distance, and the sign
/// of the first triangle (fan order) reaching it.
fn reference(mesh: &Mesh, p: DVec3) -> (f64, f64) {
    let mut best = (f64::INFINITY, 1.0);
    for [a, b, c] in mesh.triangle_positions() {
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
        let mut d2 = seg(a, b).min(seg(b, c)).min(seg(c, a));
        let n = (b - a).cross(c - a);
        let nl = n.length_squared();
        if nl > 1e-20 * (b - a).length_squared() * (c - a).length_squared() && nl > 0.0 {
            let q = p - n * ((p - a).dot(n) / nl);
            if [(a, b), (b, c), (c, a)]
                .iter()
                .all(|&(s, e)| (e - s).cross(q - s).dot(n) >= 0.0)
            {
                d2 = d2.min(q.distance_squared(p));
            }
        }
        let d = d2.sqrt();
        if d < best.0 {
            best = (d, if (p - a).dot(n) < 0.0 { -1.0 } else { 1.0 });
        }
    }
    best
}

fn coord() -> impl Strategy<Value = f64> {
    prop_oneof![(-2i32..3).prop_map(|i| i as f64 * 0.5), -1.5f64..1.5]
}
fn vec3() -> impl Strategy<Value = DVec3> {
    (coord(), coord(), coord()).prop_map(|(x, y, z)| DVec3::new(x, y, z))
}
fn soup() -> impl Strategy<Value = Mesh> {
    proptest::collection::vec((vec3(), vec3(), vec3(), 0u8..8), 1..50).prop_map(|tris| {
        let mut pos = Vec::new();
        let mut idx = Vec::new();
        for (a, b, c, kind) in tris {
            let c = match kind {
                0 => b,
                1 => a + (b - a) * 0.75,
                _ => c,
            };
            let base = pos.len() as u32;
            pos.extend([a, b, c]);
            idx.push([base, base + 1, base + 2]);
        }
        Mesh::from_triangles(pos, &idx)
    })
}

/// Closed, consistently outward-wound box (12 triangles) with random half-sizes.
fn closed_box(h: DVec3) -> Mesh {
    let v: Vec<DVec3> = (0..8)
        .map(|i| {
            DVec3::new(
                if i & 1 == 0 { -h.x } else { h.x },
                if i & 2 == 0 { -h.y } else { h.y },
                if i & 4 == 0 { -h.z } else { h.z },
            )
        })
        .collect();
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    Mesh::from_quads(v, &quads)
}

fn check(mesh: &Mesh, pts: Vec<DVec3>) -> Result<(), TestCaseError> {
    let mut pts = pts;
    for [a, b, c] in mesh.triangle_positions().take(8) {
        pts.extend([a, b, (a + c) * 0.5]);
    }
    let cloud = PointCloud::from_positions(pts.clone());
    let r = cloud_to_mesh(&cloud, mesh, &C2mOptions::default())
        .map_err(|e| TestCaseError::fail(e.to_string()))?;
    let diag = mesh.bbox().union(&cloud.bbox()).diagonal().max(1e-9);
    for (i, &p) in pts.iter().enumerate() {
        let (d, _) = reference(mesh, p);
        prop_assert!(
            (r.unsigned[i] - d).abs() <= 1e-9 * diag,
            "point {p:?}: {} vs {d}",
            r.unsigned[i]
        );
        prop_assert_eq!(r.signed[i].abs(), r.unsigned[i]);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]
    #[test]
    fn unsigned_matches_brute_force_on_soups(mesh in soup(), pts in proptest::collection::vec(vec3(), 1..40)) {
        check(&mesh, pts)?;
    }
    #[test]
    fn closed_box_matches_brute_force_and_signs_inside_negative(
        hx in 0.2f64..2.0, hy in 0.2f64..2.0, hz in 0.2f64..2.0,
        pts in proptest::collection::vec(vec3(), 1..40),
    ) {
        let h = DVec3::new(hx, hy, hz);
        let mesh = closed_box(h);
        check(&mesh, pts.clone())?;
        let r = cloud_to_mesh(&PointCloud::from_positions(pts.clone()), &mesh, &C2mOptions::default())
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        for (i, p) in pts.iter().enumerate() {
            // Strictly inside the box → negative; strictly outside → positive (a convex closed
            // surface with outward winding has no ambiguous sign).
            let inside = p.abs().cmplt(h).all();
            let outside = p.abs().cmpgt(h).any();
            if inside { prop_assert!(r.signed[i] < 0.0, "{p:?} {}", r.signed[i]); }
            if outside { prop_assert!(r.signed[i] > 0.0, "{p:?} {}", r.signed[i]); }
        }
    }
}

#[test]
fn origins_are_reconciled_in_f64() {
    // Mesh and cloud with different, large origins.
    let mut mesh = closed_box(DVec3::splat(1.0));
    mesh.origin = DVec3::new(651_000.0, 6_862_000.0, 120.0);
    let mut cloud =
        PointCloud::from_positions(vec![DVec3::new(0.0, 0.0, 2.5), DVec3::new(0.25, 0.0, 0.0)]);
    cloud.origin = mesh.origin;
    cloud.set_origin(DVec3::new(650_000.0, 6_860_000.0, 0.0));
    let r = cloud_to_mesh(&cloud, &mesh, &C2mOptions::default()).expect("c2m");
    assert!((r.signed[0] - 1.5).abs() < 1e-9, "{}", r.signed[0]);
    assert!((r.signed[1] + 0.75).abs() < 1e-9, "{}", r.signed[1]);
}

#[test]
fn sign_at_edges_follows_the_closest_triangle_plane() {
    // A single triangle in z=0 (normal +z): a point beyond edge v1–v2 but below the plane is
    // negative even though its closest feature is the edge, as in CloudCompare.
    let mesh = Mesh::from_triangles(vec![DVec3::ZERO, DVec3::X, DVec3::Y], &[[0, 1, 2]]);
    let cloud = PointCloud::from_positions(vec![
        DVec3::new(1.0, 1.0, -0.1),
        DVec3::new(1.0, 1.0, 0.1),
        DVec3::new(0.2, 0.2, 0.0),
    ]);
    let r = cloud_to_mesh(&cloud, &mesh, &C2mOptions::default()).expect("c2m");
    let e = (0.5f64 * 0.5 * 2.0 + 0.01).sqrt();
    assert!((r.signed[0] + e).abs() < 1e-12);
    assert!((r.signed[1] - e).abs() < 1e-12);
    assert!(r.signed[2].abs() < 1e-15);
    let u = cloud_to_mesh(
        &cloud,
        &mesh,
        &C2mOptions {
            sign: SignMode::Unsigned,
            ..Default::default()
        },
    )
    .expect("c2m");
    assert!(u.signed.iter().all(|&d| d >= 0.0));
}

#[test]
fn statistics_are_exact_on_known_values() {
    let d = [-2.0, -1.0, 0.0, 1.0, 2.0, 4.0, 3.0, -3.0, 0.5, 0.5];
    let s = C2mStats::compute(&d, &[0.5, 1.0, 10.0]);
    assert_eq!(s.count, 10);
    assert!((s.mean - 0.5).abs() < 1e-15);
    let var = d.iter().map(|x| (x - 0.5) * (x - 0.5)).sum::<f64>() / 10.0;
    assert!((s.std - var.sqrt()).abs() < 1e-15);
    assert_eq!((s.min, s.max), (-3.0, 4.0));
    // Sorted |d|: 0 .5 .5 1 1 2 2 3 3 4 → nearest rank.
    assert_eq!((s.p50, s.p90, s.p95, s.p99), (1.0, 3.0, 4.0, 4.0));
    assert_eq!(s.within, vec![(0.5, 0.3), (1.0, 0.5), (10.0, 1.0)]);
    assert!((s.mean_abs - 1.7).abs() < 1e-15);
    assert!((s.rms - (d.iter().map(|x| x * x).sum::<f64>() / 10.0).sqrt()).abs() < 1e-15);
}

#[test]
fn errors_are_reported() {
    let mesh = closed_box(DVec3::ONE);
    let bad = PointCloud::from_positions(vec![DVec3::new(f64::NAN, 0.0, 0.0)]);
    assert!(matches!(
        cloud_to_mesh(&bad, &mesh, &C2mOptions::default()),
        Err(C2mError::Cloud(_))
    ));
    let empty = PointCloud::default();
    assert_eq!(
        cloud_to_mesh(&empty, &mesh, &C2mOptions::default()),
        Err(C2mError::EmptyCloud)
    );
    let one = PointCloud::from_positions(vec![DVec3::ZERO]);
    assert_eq!(
        cloud_to_mesh(&one, &Mesh::default(), &C2mOptions::default()),
        Err(C2mError::EmptyMesh)
    );
    let o = C2mOptions {
        histogram_bins: 0,
        ..Default::default()
    };
    assert!(matches!(
        cloud_to_mesh(&one, &mesh, &o),
        Err(C2mError::InvalidOption {
            option: "histogram_bins",
            ..
        })
    ));
    let o = C2mOptions {
        max_distance: Some(-1.0),
        ..Default::default()
    };
    assert!(matches!(
        cloud_to_mesh(&one, &mesh, &o),
        Err(C2mError::InvalidOption {
            option: "max_distance",
            ..
        })
    ));
    let mut broken = mesh.clone();
    broken.faces.push(&[0, 1, 99]);
    assert!(matches!(
        cloud_to_mesh(&one, &broken, &C2mOptions::default()),
        Err(C2mError::Mesh(_))
    ));
}

#[test]
fn max_distance_clamps_far_points() {
    let mesh = closed_box(DVec3::ONE);
    let cloud =
        PointCloud::from_positions(vec![DVec3::new(0.0, 0.0, 1.2), DVec3::new(0.0, 0.0, 9.0)]);
    let r = cloud_to_mesh(
        &cloud,
        &mesh,
        &C2mOptions {
            max_distance: Some(0.5),
            ..Default::default()
        },
    )
    .expect("c2m");
    assert!((r.signed[0] - 0.2).abs() < 1e-12);
    assert_eq!(r.signed[1], 0.5);
    assert_eq!(r.triangle[1], u32::MAX);
}

/// A noisy cloud around a sphere-like closed mesh (subdivided box pushed onto a sphere).
fn sphere_scene(n_points: usize, seed: u64) -> (Mesh, PointCloud) {
    let k = 24u32;
    let mut pos = Vec::new();
    let mut quads = Vec::new();
    // Cube sphere: 6 faces of k×k quads, vertices duplicated along seams (a soup of grids).
    let axes = [
        (DVec3::X, DVec3::Y, DVec3::Z),
        (DVec3::Y, DVec3::X, -DVec3::Z),
        (DVec3::Y, DVec3::Z, DVec3::X),
        (DVec3::Z, DVec3::Y, -DVec3::X),
        (DVec3::Z, DVec3::X, DVec3::Y),
        (DVec3::X, DVec3::Z, -DVec3::Y),
    ];
    for (u, v, w) in axes {
        let base = pos.len() as u32;
        for i in 0..=k {
            for j in 0..=k {
                let a = -1.0 + 2.0 * i as f64 / k as f64;
                let b = -1.0 + 2.0 * j as f64 / k as f64;
                pos.push((u * a + v * b + w).normalize() * 2.0);
            }
        }
        for i in 0..k {
            for j in 0..k {
                let id = |i: u32, j: u32| base + i * (k + 1) + j;
                quads.push([id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
    }
    let mesh = Mesh::from_quads(pos, &quads);
    let mut rng = Rng::new(seed);
    let pts = (0..n_points)
        .map(|_| {
            let d = DVec3::new(rng.normal(), rng.normal(), rng.normal()).normalize_or(DVec3::Z);
            d * (2.0 + 0.05 * rng.normal())
        })
        .collect();
    (mesh, PointCloud::from_positions(pts))
}

#[test]
fn identical_for_one_and_many_threads_and_matches_brute_force() {
    let (mesh, cloud) = sphere_scene(3000, 11);
    let run = |t: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build()
            .expect("pool")
            .install(|| cloud_to_mesh(&cloud, &mesh, &C2mOptions::default()).expect("c2m"))
    };
    let one = run(1);
    let many = run(4);
    assert_eq!(one, many);
    let diag = mesh.bbox().diagonal();
    for i in (0..cloud.len()).step_by(7) {
        let (d, s) = reference(&mesh, cloud.positions[i]);
        assert!((one.unsigned[i] - d).abs() <= 1e-9 * diag);
        if d > 1e-9 {
            assert_eq!(one.signed[i].signum(), s);
        }
    }
    // The mesh's winding is outward on some faces and inward on others depending on the axis
    // frame; count that both signs are present with the noise.
    assert!(one.stats.min < 0.0 && one.stats.max > 0.0);
    assert!(
        one.stats.rms > 0.02 && one.stats.rms < 0.08,
        "{}",
        one.stats.rms
    );
    let colored = one.colored_cloud(&cloud);
    assert_eq!(
        colored.scalar("c2m_signed").map(|s| s.values.clone()),
        Some(one.signed.clone())
    );
    assert_eq!(colored.colors.as_ref().map(Vec::len), Some(cloud.len()));
}

#[test]
fn histogram_png_is_written_atomically_and_decodes() {
    let (mesh, cloud) = sphere_scene(5000, 5);
    let r = cloud_to_mesh(&cloud, &mesh, &C2mOptions::default()).expect("c2m");
    assert_eq!(r.histogram.counts.iter().sum::<u64>(), 5000);
    let dir = tempfile::tempdir().expect("tmp");
    let path = dir.path().join("hist.png");
    histogram_png(&r.histogram, &path, 800, 400).expect("png");
    if let Ok(keep) = std::env::var("C2M_KEEP_PNG") {
        let _ = std::fs::copy(&path, keep);
    }
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .expect("dir")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name())
        .collect();
    assert_eq!(names.len(), 1, "no temporary left behind: {names:?}");
    let dec = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(&path).expect("open"),
    ));
    let mut rd = dec.read_info().expect("info");
    let mut buf = vec![0; rd.output_buffer_size().expect("size")];
    let info = rd.next_frame(&mut buf).expect("frame");
    assert_eq!((info.width, info.height), (800, 400));
    // Bars use ramp colours: find pure-ish blue and red pixels.
    let px: Vec<&[u8]> = buf.chunks(3).collect();
    assert!(px.iter().any(|p| p[2] > 200 && p[0] < 60 && p[1] < 100));
    assert!(px.iter().any(|p| p[0] > 200 && p[1] < 100 && p[2] < 60));
    let mut small = Vec::new();
    assert!(write_histogram_png(&r.histogram, &mut small, 10, 10).is_err());
}
