//! Command-line quad remesher for interop checks and benchmarks: reads a mesh, remeshes it and
//! writes the result, printing the report as one JSON line.
//!
//! `quadremesh_cli INPUT OUTPUT --faces N [--adaptive A] [--dominant] [--crease DEG] [--subdivisions S] [--valence-passes P] [--smoothing ITERATIONS]`

use montedoro_geom::io::{read_mesh, write_mesh};
use montedoro_mesh::quadremesh::{QuadRemeshOptions, quad_remesh};
use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut pos = Vec::new();
    let mut opts = QuadRemeshOptions::default();
    let mut i = 0;
    while i < args.len() {
        let a = args[i].as_str();
        let val = args.get(i + 1).cloned().unwrap_or_default();
        match a {
            "--faces" => {
                opts.target_faces = val.parse().unwrap_or(opts.target_faces);
                i += 1;
            }
            "--adaptive" => {
                opts.adaptive = val.parse().unwrap_or(0.0);
                i += 1;
            }
            "--crease" => {
                opts.crease_angle_deg = val.parse().unwrap_or(opts.crease_angle_deg);
                i += 1;
            }
            "--subdivisions" => {
                opts.subdivisions = val.parse().unwrap_or(0);
                i += 1;
            }
            "--valence-passes" => {
                opts.valence_passes = val.parse().unwrap_or(opts.valence_passes);
                i += 1;
            }
            "--smoothing" => {
                opts.smoothing_iterations = val.parse().unwrap_or(opts.smoothing_iterations);
                i += 1;
            }
            "--dominant" => opts.pure_quad = false,
            _ => pos.push(PathBuf::from(a)),
        }
        i += 1;
    }
    let [input, output] = match pos.as_slice() {
        [a, b] => [a.clone(), b.clone()],
        _ => {
            eprintln!("usage: quadremesh_cli INPUT OUTPUT --faces N [--adaptive A] [--dominant]");
            return ExitCode::from(2);
        }
    };
    let mesh = match read_mesh(&input) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    };
    let t = std::time::Instant::now();
    let (out, rep) = match quad_remesh(&mesh, &opts) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    };
    let secs = t.elapsed().as_secs_f64();
    if let Err(e) = write_mesh(&output, &out) {
        eprintln!("error: {e}");
        return ExitCode::from(1);
    }
    println!(
        "{{\"faces\":{},\"quad_share\":{:.6},\"valence4_share\":{:.6},\"singularities\":{},\"boundary_edges\":{},\"unpaired\":{},\"rounds\":{},\"folded\":{},\"fold_retries\":{},\"snapped\":{},\"self_intersecting\":{},\"seconds\":{:.3},\"prepare\":{:.3},\"remesh\":{:.3},\"field\":{:.3},\"extract\":{:.3},\"relax\":{:.3}}}",
        rep.faces,
        rep.quad_share,
        rep.valence4_share,
        rep.singularities,
        rep.boundary_edges,
        rep.unpaired_triangles,
        rep.calibration_rounds,
        rep.folded_faces,
        rep.fold_retries,
        rep.snapped_vertices,
        rep.self_intersecting_faces,
        secs,
        rep.times.prepare,
        rep.times.remesh,
        rep.times.field,
        rep.times.extract,
        rep.times.relax
    );
    ExitCode::SUCCESS
}
