//! Per-face mode: exact reproduction of uniform bicubic B-splines on regular grids, linear precision with the
//! boundary rules, shared boundary curves, closeness to the Catmull–Clark limit near extraordinary vertices,
//! determinism across thread counts, and input errors.

use glam::DVec3;
use montedoro_geom::Mesh;
use montedoro_geom::rng::Rng;
use montedoro_nurbs::NurbsSurface;
use montedoro_surfacing::deviation::project_point;
use montedoro_surfacing::per_face::per_face_surfaces;
use montedoro_surfacing::shapes::{cc_cube, quad_grid, quad_torus};
use montedoro_surfacing::subdivide::catmull_clark;
use montedoro_surfacing::topology::QuadTopology;
use montedoro_surfacing::{ToNurbsError, ToNurbsMode, ToNurbsOptions, to_nurbs};

fn per_face(mesh: &Mesh) -> Vec<NurbsSurface> {
    per_face_surfaces(&QuadTopology::new(mesh).expect("topology")).expect("patches")
}

/// Uniform cubic B-spline basis on one span.
fn bspline_basis(t: f64) -> [f64; 4] {
    let s = 1.0 - t;
    [
        s * s * s / 6.0,
        (3.0 * t * t * t - 6.0 * t * t + 4.0) / 6.0,
        (-3.0 * t * t * t + 3.0 * t * t + 3.0 * t + 1.0) / 6.0,
        t * t * t / 6.0,
    ]
}

#[test]
fn periodic_grid_reproduces_the_uniform_bspline_exactly() {
    let (nu, nv) = (12u32, 9u32);
    let mut mesh = quad_torus(nu, nv, 3.0, 1.0);
    let mut rng = Rng::new(7);
    for p in &mut mesh.positions {
        *p += DVec3::new(
            rng.uniform() - 0.5,
            rng.uniform() - 0.5,
            rng.uniform() - 0.5,
        ) * 0.3;
    }
    let s = per_face(&mesh);
    assert_eq!(s.len(), (nu * nv) as usize);
    let at = |i: i64, j: i64| {
        let (i, j) = (
            i.rem_euclid(nu as i64) as u32,
            j.rem_euclid(nv as i64) as u32,
        );
        mesh.positions[(i * nv + j) as usize]
    };
    let mut worst = 0.0f64;
    for i in 0..nu as i64 {
        for j in 0..nv as i64 {
            let surf = &s[(i * nv as i64 + j) as usize];
            for (a, b) in [(0.0, 0.0), (0.3, 0.7), (1.0, 0.25), (0.5, 1.0), (0.9, 0.1)] {
                let (bu, bv) = (bspline_basis(a), bspline_basis(b));
                let mut want = DVec3::ZERO;
                for (x, wu) in bu.iter().enumerate() {
                    for (y, wv) in bv.iter().enumerate() {
                        want += wu * wv * at(i - 1 + x as i64, j - 1 + y as i64);
                    }
                }
                worst = worst.max(surf.point(a, b).distance(want));
            }
        }
    }
    assert!(worst < 1e-12, "largest difference {worst}");
}

#[test]
fn planar_open_grid_has_linear_precision_with_boundaries_and_corners() {
    let mesh = quad_grid(5, 4, |u, v| DVec3::new(5.0 * u, 4.0 * v, 0.0));
    let s = per_face(&mesh);
    for i in 0..5 {
        for j in 0..4 {
            let surf = &s[i * 4 + j];
            for (a, b) in [(0.0, 0.0), (0.5, 0.5), (1.0, 0.2), (0.1, 1.0)] {
                let want = DVec3::new(i as f64 + a, j as f64 + b, 0.0);
                let d = surf.point(a, b).distance(want);
                assert!(d < 1e-12, "face ({i},{j}) at ({a},{b}) off by {d}");
            }
        }
    }
}

#[test]
fn open_grid_boundary_curve_is_the_bspline_of_the_boundary_polygon() {
    let mesh = quad_grid(6, 3, |u, v| {
        DVec3::new(6.0 * u, 3.0 * v, (4.0 * u).sin() + v * v)
    });
    let s = per_face(&mesh);
    // Bottom boundary j = 0: polygon of vertices (i, 0); face (i, 0) spans vertices i..i+1.
    let row: Vec<DVec3> = (0..=6).map(|i| mesh.positions[i * 4]).collect();
    for i in 1..5 {
        let surf = &s[i * 3];
        for t in [0.0, 0.3, 0.8, 1.0] {
            let b = bspline_basis(t);
            let want = b[0] * row[i - 1] + b[1] * row[i] + b[2] * row[i + 1] + b[3] * row[i + 2];
            let d = surf.point(t, 0.0).distance(want);
            assert!(d < 1e-12, "boundary curve off by {d}");
        }
    }
    // Corner vertex interpolated.
    assert!(s[0].point(0.0, 0.0).distance(mesh.positions[0]) < 1e-12);
}

#[test]
fn neighbouring_patches_share_boundary_curves() {
    let mesh = cc_cube(2);
    let topo = QuadTopology::new(&mesh).expect("topology");
    let s = per_face_surfaces(&topo).expect("patches");
    // Parameter of corner k of a face patch.
    let corner = |k: u32| match k {
        0 => (0.0, 0.0),
        1 => (1.0, 0.0),
        2 => (1.0, 1.0),
        _ => (0.0, 1.0),
    };
    let mut worst = 0.0f64;
    let mut checked = 0;
    for h in 0..topo.twin.len() as u32 {
        let Some(t) = topo.twin_of(h) else { continue };
        let (f, g) = ((h / 4) as usize, (t / 4) as usize);
        let (a0, a1) = (corner(h & 3), corner((h + 1) & 3));
        let (b0, b1) = (corner(((t & 3) + 1) & 3), corner(t & 3));
        for w in [0.0, 0.2, 0.5, 0.77, 1.0] {
            let pa = s[f].point(a0.0 + w * (a1.0 - a0.0), a0.1 + w * (a1.1 - a0.1));
            let pb = s[g].point(b0.0 + w * (b1.0 - b0.0), b0.1 + w * (b1.1 - b0.1));
            worst = worst.max(pa.distance(pb));
        }
        checked += 1;
    }
    assert_eq!(checked, 96 * 4);
    assert!(worst < 1e-12, "gap {worst}");
    // Through the report too.
    let r = to_nurbs(
        &mesh,
        &ToNurbsOptions {
            mode: ToNurbsMode::PerFace,
            ..Default::default()
        },
    )
    .expect("to_nurbs");
    assert!(r.report.max_boundary_gap < 1e-12);
    assert_eq!(r.report.control_points, 96 * 16);
}

/// Limit positions of a mesh's vertices (points on the Catmull–Clark limit surface).
fn limit_points(mesh: &Mesh) -> Vec<DVec3> {
    let topo = QuadTopology::new(mesh).expect("topology");
    let s = per_face_surfaces(&topo).expect("patches");
    // Corner k of each face's patch is the limit point of that face's vertex k.
    let mut out = vec![DVec3::ZERO; mesh.positions.len()];
    let uv = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)];
    for (f, q) in topo.quads.iter().enumerate() {
        for k in 0..4 {
            out[q[k] as usize] = s[f].point(uv[k].0, uv[k].1);
        }
    }
    out
}

#[test]
fn close_to_the_limit_surface_around_extraordinary_vertices() {
    let coarse = cc_cube(1);
    let s = per_face(&coarse);
    let mut fine = coarse.clone();
    for _ in 0..3 {
        fine = catmull_clark(&fine).expect("subdivide");
    }
    let targets = limit_points(&fine);
    // Start points: a 9 x 9 sample grid per patch.
    let mut starts = Vec::new();
    for (k, surf) in s.iter().enumerate() {
        for a in 0..9 {
            for b in 0..9 {
                let (u, v) = (a as f64 / 8.0, b as f64 / 8.0);
                starts.push((surf.point(u, v), k, u, v));
            }
        }
    }
    let mut worst = 0.0f64;
    for p in targets {
        let mut near: Vec<_> = starts
            .iter()
            .map(|st| (st.0.distance_squared(p), st))
            .collect();
        near.sort_by(|a, b| a.0.total_cmp(&b.0));
        let d = near
            .iter()
            .take(4)
            .map(|(_, st)| project_point(&s[st.1], p, st.2, st.3).0)
            .fold(f64::INFINITY, f64::min);
        worst = worst.max(d);
    }
    eprintln!("ACC distance to the limit surface: {worst:.3e}");
    // The limit surface of the level-1 cube is about 1.2 across; ACC stays within a small fraction of that,
    // and nowhere near exact (a wrong stencil would be off by much more; an exact method would give ~0).
    assert!(worst < 5e-3, "ACC off the limit surface by {worst}");
    assert!(worst > 1e-7, "suspiciously exact: {worst}");
}

#[test]
fn same_result_on_any_thread_count() {
    let mesh = cc_cube(3);
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool")
            .install(|| per_face(&mesh))
    };
    assert_eq!(run(1), run(3));
}

#[test]
fn bad_input_gives_errors() {
    let tri = Mesh::from_triangles(vec![DVec3::ZERO, DVec3::X, DVec3::Y], &[[0, 1, 2]]);
    let o = ToNurbsOptions {
        mode: ToNurbsMode::PerFace,
        ..Default::default()
    };
    assert_eq!(
        to_nurbs(&tri, &o).err(),
        Some(ToNurbsError::NotQuad {
            face: 0,
            vertices: 3
        })
    );
    let mut nan = quad_grid(2, 2, |u, v| DVec3::new(u, v, 0.0));
    nan.positions[4].y = f64::NAN;
    assert_eq!(
        to_nurbs(&nan, &o).err(),
        Some(ToNurbsError::NonFinite { vertex: 4 })
    );
    let fin = quad_grid(1, 1, |u, v| DVec3::new(u, v, 0.0));
    let mut three = fin.clone();
    three
        .positions
        .extend([DVec3::new(0.0, -1.0, 0.0), DVec3::new(1.0, -1.0, 1.0)]);
    three
        .positions
        .extend([DVec3::new(0.0, -1.0, 2.0), DVec3::new(1.0, -1.0, 2.0)]);
    // Quad 0 is [0, 2, 3, 1]; two more faces on edge 0-2.
    let mut f = three.faces.clone();
    f.push(&[2, 0, 4, 5]);
    f.push(&[2, 0, 6, 7]);
    three.faces = f;
    assert!(matches!(
        to_nurbs(&three, &o),
        Err(ToNurbsError::NonManifoldEdge { faces: 3, .. })
    ));
    let mut flip = fin.clone();
    let mut f = flip.faces.clone();
    flip.positions
        .extend([DVec3::new(0.0, -1.0, 0.0), DVec3::new(1.0, -1.0, 0.0)]);
    f.push(&[0, 2, 5, 4]);
    flip.faces = f;
    assert!(matches!(
        to_nurbs(&flip, &o),
        Err(ToNurbsError::InconsistentOrientation { .. })
    ));
    let bad_tol = ToNurbsOptions {
        tolerance: -1.0,
        ..Default::default()
    };
    assert!(matches!(
        to_nurbs(&fin, &bad_tol),
        Err(ToNurbsError::InvalidTolerance { .. })
    ));
    let empty = Mesh::default();
    assert_eq!(to_nurbs(&empty, &o).map(|r| r.surfaces.len()), Ok(0));
}
