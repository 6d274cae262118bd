//! Patches mode: layouts of known shape give the expected handful of surfaces within tolerance and watertight
//! boundaries; far fewer surfaces than per-face; deterministic output.

use glam::DVec3;
use montedoro_geom::Mesh;
use montedoro_surfacing::layout::partition;
use montedoro_surfacing::shapes::{cc_cube, quad_sphere, quad_torus, split_box};
use montedoro_surfacing::topology::QuadTopology;
use montedoro_surfacing::{NurbsResult, ToNurbsMode, ToNurbsOptions, surfaces_to_mesh, to_nurbs};

fn patches(mesh: &Mesh, tol: f64) -> NurbsResult {
    let o = ToNurbsOptions {
        mode: ToNurbsMode::Patches,
        tolerance: tol,
        ..Default::default()
    };
    to_nurbs(mesh, &o).expect("to_nurbs")
}

fn check_cells(mesh: &Mesh, r: &NurbsResult) {
    // Every quad belongs to exactly one surface, and the sizes add up.
    let mut seen = vec![0u32; mesh.face_count()];
    for p in &r.patches {
        assert_eq!(p.faces.len() as u32, p.size[0] * p.size[1]);
        for &f in &p.faces {
            seen[f as usize] += 1;
        }
    }
    assert!(seen.iter().all(|&c| c == 1));
    // No surface turns against its quads: inside every cell the surface normal keeps one side of
    // the quad's normal, the same side for all cells of a surface.
    let mut side = vec![0.0f64; r.surfaces.len()];
    let mut dots: Vec<(usize, f64)> = Vec::new();
    for (f, c) in r.face_cells.iter().enumerate() {
        let q = mesh.faces.face(f);
        let p = |k: usize| mesh.positions[q[k] as usize];
        let qn = (p(2) - p(0)).cross(p(3) - p(1)).normalize();
        let s = &r.surfaces[c.surface as usize];
        for a in [0.1, 0.5, 0.9] {
            for b in [0.1, 0.5, 0.9] {
                let n = s
                    .normal(
                        c.u[0] + a * (c.u[1] - c.u[0]),
                        c.v[0] + b * (c.v[1] - c.v[0]),
                    )
                    .expect("normal");
                side[c.surface as usize] += n.dot(qn);
                dots.push((c.surface as usize, n.dot(qn)));
            }
        }
    }
    let folded = dots.iter().filter(|&&(s, d)| d * side[s] <= 0.0).count();
    assert_eq!(folded, 0, "samples where a surface turns against its quad");
    assert!(
        r.face_cells
            .iter()
            .all(|c| (c.surface as usize) < r.surfaces.len())
    );
}

#[test]
fn subdivided_cube_gives_six_surfaces() {
    let mesh = cc_cube(4);
    let tol = 1e-3;
    let r = patches(&mesh, tol);
    check_cells(&mesh, &r);
    assert_eq!(r.report.singular_vertices, 8);
    assert_eq!(r.surfaces.len(), 6);
    assert!(r.patches.iter().all(|p| p.size == [16, 16]));
    assert!(r.report.max_boundary_gap <= 1e-9, "{:?}", r.report);
    // Far less data than per-face, at about the same distance from the faceted mesh (checked below).
    let pf = to_nurbs(
        &mesh,
        &ToNurbsOptions {
            mode: ToNurbsMode::PerFace,
            ..Default::default()
        },
    )
    .expect("per face");
    assert_eq!(pf.surfaces.len(), 1536);
    // The patches approximate the faceted mesh (corners and faces) at least as closely as the
    // per-face limit surface does, in both directions.
    assert!(
        r.report.max_deviation <= pf.report.max_deviation,
        "{:?} vs {:?}",
        r.report,
        pf.report
    );
    assert!(
        r.report.mean_deviation <= pf.report.mean_deviation,
        "{:?} vs {:?}",
        r.report,
        pf.report
    );
    assert!(
        r.report.control_points * 10 <= pf.report.control_points,
        "{:?}",
        r.report
    );
}

#[test]
fn torus_without_singularities_is_cut_into_rectangles() {
    let mesh = quad_torus(48, 24, 3.0, 1.0);
    let tol = 2e-3;
    let r = patches(&mesh, tol);
    check_cells(&mesh, &r);
    assert_eq!(r.report.singular_vertices, 0);
    // Cut open into 4 rectangles that do not touch themselves, halved where the fit nearly interpolates.
    assert!((4..=8).contains(&r.surfaces.len()), "{:?}", r.report);
    // The faceting (8.6 mm, see below) exceeds the tolerance: the fit is the compromise between
    // the vertices and the faces, within the faceting of both.
    assert!(
        r.report.mesh_to_surface_max <= 0.0087 + tol
            && r.report.surface_to_mesh_max <= 0.0087 + tol,
        "{:?}",
        r.report
    );
    assert!(r.report.max_boundary_gap <= 1e-9, "{:?}", r.report);
    // The tessellated surfaces stay close to the torus.
    let t = surfaces_to_mesh(&r, 1e-4).expect("tessellate");
    let worst = t
        .positions
        .iter()
        .map(|p| {
            let rho = (p.x * p.x + p.y * p.y).sqrt();
            ((rho - 3.0).powi(2) + p.z * p.z).sqrt() - 1.0
        })
        .fold(0.0f64, |a, d| a.max(d.abs()));
    // The mesh itself is a polyhedron inside the torus (sagitta of 24 segments of radius 1 is 8.6 mm,
    // of 48 segments of radius 4 as much again at the quad centres); the fit approximates it.
    assert!(
        worst < 2.0 * 0.0087 + tol,
        "tessellation off the torus by {worst}"
    );
}

#[test]
fn flat_box_gives_six_planar_surfaces() {
    let mesh = split_box(DVec3::new(0.0, 0.0, 0.0), DVec3::new(2.0, 1.0, 0.5), 3);
    let tol = 1e-4;
    let r = patches(&mesh, tol);
    check_cells(&mesh, &r);
    assert_eq!(r.surfaces.len(), 6);
    assert!(r.report.max_deviation < 1e-9, "{:?}", r.report);
    assert!(r.report.max_boundary_gap < 1e-9, "{:?}", r.report);
    // Planar faces need no interior knots.
    assert!(
        r.surfaces.iter().all(|s| s.control_points().len() == 16),
        "{:?}",
        r.report
    );
}

#[test]
fn sphere_layout_with_many_singularities() {
    let mesh = quad_sphere(6, 4, 4);
    let tol = 1e-3;
    let r = patches(&mesh, tol);
    check_cells(&mesh, &r);
    assert!(r.report.quads >= 10_000, "{}", r.report.quads);
    assert!(r.report.singular_vertices >= 20);
    assert!(r.surfaces.len() * 10 <= r.report.quads, "{:?}", r.report);
    assert!(
        r.report.control_points * 10 <= 16 * r.report.quads,
        "{:?}",
        r.report
    );
    assert!(
        r.report.mesh_to_surface_max <= tol + 1e-12,
        "{:?}",
        r.report
    );
    // Sampled surface points stay as close to the faceted mesh as the per-face limit patches do (2.3 mm here).
    assert!(
        r.report.surface_to_mesh_max <= 2.3e-3 + tol,
        "{:?}",
        r.report
    );
    // Neighbours share their boundary curves (also across T-junctions): the gap is rounding.
    assert!(r.report.max_boundary_gap <= 1e-9, "{:?}", r.report);
}

#[test]
fn layout_regions_are_grids_of_the_mesh() {
    let mesh = quad_sphere(5, 3, 2);
    let topo = QuadTopology::new(&mesh).expect("topology");
    for merge in [false, true] {
        let regions = partition(&topo, merge);
        let total: u32 = regions.iter().map(|r| r.w * r.h).sum();
        assert_eq!(total as usize, mesh.face_count());
        for r in &regions {
            for &(f, rot, i, j) in &r.faces {
                let q = topo.quads[f as usize];
                let g = |a: u32, b: u32| r.grid[(a * (r.h + 1) + b) as usize];
                assert_eq!(q[rot as usize], g(i, j));
                assert_eq!(q[(rot as usize + 1) % 4], g(i + 1, j));
                assert_eq!(q[(rot as usize + 2) % 4], g(i + 1, j + 1));
                assert_eq!(q[(rot as usize + 3) % 4], g(i, j + 1));
            }
            // Singular vertices never sit inside a region.
            for a in 1..r.w {
                for b in 1..r.h {
                    assert!(!topo.is_singular(r.grid[(a * (r.h + 1) + b) as usize]));
                }
            }
        }
    }
}

#[test]
fn patches_are_deterministic() {
    let mesh = quad_sphere(6, 4, 2);
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool")
            .install(|| patches(&mesh, 1e-3))
    };
    let (a, b) = (run(1), run(3));
    assert_eq!(a.surfaces, b.surfaces);
    assert_eq!(a.patches, b.patches);
}
