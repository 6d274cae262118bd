//! Prints, for each test model, per-face and patches results side by side: surfaces, control points, largest
//! deviation (surface samples to mesh and mesh vertices to surfaces) and conversion time.
//! Usage: `cargo run --release -p montedoro-surfacing --example to_nurbs_table [tolerance_m]`.

use glam::DVec3;
use montedoro_geom::Mesh;
use montedoro_surfacing::shapes::{cc_cube, quad_sphere, quad_torus, split_box};
use montedoro_surfacing::{ToNurbsMode, ToNurbsOptions, ToNurbsReport, to_nurbs};

fn run(mesh: &Mesh, mode: ToNurbsMode, tolerance: f64) -> Option<ToNurbsReport> {
    let o = ToNurbsOptions {
        mode,
        tolerance,
        ..Default::default()
    };
    match to_nurbs(mesh, &o) {
        Ok(r) => Some(r.report),
        Err(e) => {
            eprintln!("error: {e}");
            None
        }
    }
}

fn main() {
    let tol: f64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1e-3);
    let models: Vec<(&str, Mesh)> = vec![
        ("cc cube L4", cc_cube(4)),
        ("cc cube L6", cc_cube(6)),
        (
            "split box L5",
            split_box(DVec3::ZERO, DVec3::new(2.0, 1.0, 0.5), 5),
        ),
        ("torus 256x128", quad_torus(256, 128, 3.0, 1.0)),
        ("quad sphere L4", quad_sphere(6, 4, 4)),
        ("quad sphere L5", quad_sphere(6, 4, 5)),
    ];
    println!(
        "tolerance {tol} m; dev = max(surface→mesh, mesh→surface), m; gap = max boundary gap, m"
    );
    println!(
        "{:<16} {:>7} | {:>7} {:>8} {:>9} {:>7} | {:>6} {:>7} {:>9} {:>9} {:>7}",
        "model",
        "quads",
        "pf surf",
        "pf cp",
        "pf dev",
        "pf s",
        "p surf",
        "p cp",
        "p dev",
        "p gap",
        "p s"
    );
    for (name, mesh) in &models {
        let (Some(a), Some(b)) = (
            run(mesh, ToNurbsMode::PerFace, tol),
            run(mesh, ToNurbsMode::Patches, tol),
        ) else {
            continue;
        };
        println!(
            "{:<16} {:>7} | {:>7} {:>8} {:>9.2e} {:>7.3} | {:>6} {:>7} {:>9.2e} {:>9.2e} {:>7.3}",
            name,
            a.quads,
            a.surfaces,
            a.control_points,
            a.max_deviation,
            a.convert_seconds,
            b.surfaces,
            b.control_points,
            b.max_deviation,
            b.max_boundary_gap,
            b.convert_seconds
        );
    }
}
