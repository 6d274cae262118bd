//! ToNURBS benchmarks: 24k- and 98k-quad Catmull–Clark cubes and a 27k-quad sphere layout with 56 singularities,
//! per-face and patches modes (conversion only, no deviation measurement).

use montedoro_geom::Mesh;
use montedoro_surfacing::shapes::{cc_cube, quad_sphere};
use montedoro_surfacing::{ToNurbsMode, ToNurbsOptions, to_nurbs};
use std::sync::OnceLock;

fn main() {
    divan::main();
}

fn model(name: &str) -> &'static Mesh {
    static CUBE6: OnceLock<Mesh> = OnceLock::new();
    static CUBE7: OnceLock<Mesh> = OnceLock::new();
    static SPHERE: OnceLock<Mesh> = OnceLock::new();
    match name {
        "cube_24k" => CUBE6.get_or_init(|| cc_cube(6)),
        "cube_98k" => CUBE7.get_or_init(|| cc_cube(7)),
        _ => SPHERE.get_or_init(|| quad_sphere(6, 4, 4)),
    }
}

#[divan::bench(args = ["cube_24k", "sphere_27k", "cube_98k"], sample_count = 5)]
fn per_face(name: &str) -> usize {
    let o = ToNurbsOptions {
        mode: ToNurbsMode::PerFace,
        measure: false,
        ..Default::default()
    };
    to_nurbs(model(name), &o)
        .map(|r| r.surfaces.len())
        .unwrap_or(0)
}

#[divan::bench(args = ["cube_24k", "sphere_27k", "cube_98k"], sample_count = 5)]
fn patches(name: &str) -> usize {
    let o = ToNurbsOptions {
        mode: ToNurbsMode::Patches,
        measure: false,
        ..Default::default()
    };
    to_nurbs(model(name), &o)
        .map(|r| r.report.control_points)
        .unwrap_or(0)
}
