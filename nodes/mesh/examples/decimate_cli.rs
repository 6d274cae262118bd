//! Command-line decimation (and repair) of a mesh file, printing one JSON line of numbers for
//! the peer comparison in `tests/interop/bench_decimate_peers.py`.
//!
//! `decimate_cli IN OUT [--ratio R | --faces N] [--locked-boundary] [--area-weighted] [--min-quality Q] [--max-normal-angle DEG] [--repair]`
//! `decimate_cli --synthetic TRIANGLES OUT [--ratio R]` decimates the synthetic statue.
//! Times cover the algorithm only (not reading or writing).

use montedoro_geom::ops::mesh_stats::mesh_stats;
use montedoro_mesh::decimate::{
    BoundaryMode, DecimateOptions, Target, count_boundary_edges, count_foldovers, decimate,
};
use montedoro_mesh::repair::{RepairOptions, repair};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1).map(str::to_owned))
        })
        .and_then(|kb| kb.parse::<f64>().ok())
        .map_or(0.0, |kb| kb / 1024.0)
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut pos = Vec::new();
    let mut opts = DecimateOptions::default();
    let mut do_repair = false;
    let mut synthetic: Option<usize> = None;
    let mut i = 0;
    while i < args.len() {
        let next = |i: usize| args.get(i + 1).cloned().unwrap_or_default();
        match args[i].as_str() {
            "--ratio" => {
                opts.target = Target::Ratio(next(i).parse().unwrap_or(0.5));
                i += 1;
            }
            "--faces" => {
                opts.target = Target::Faces(next(i).parse().unwrap_or(1000));
                i += 1;
            }
            "--synthetic" => {
                synthetic = next(i).parse().ok();
                i += 1;
            }
            "--locked-boundary" => opts.boundary = BoundaryMode::Locked,
            "--area-weighted" => opts.area_weighted = true,
            "--min-quality" => {
                opts.min_quality = next(i).parse().unwrap_or(opts.min_quality);
                i += 1;
            }
            "--max-normal-angle" => {
                opts.max_normal_angle = next(i).parse().unwrap_or(opts.max_normal_angle);
                i += 1;
            }
            "--repair" => do_repair = true,
            a => pos.push(PathBuf::from(a)),
        }
        i += 1;
    }
    let (input, output) = match (synthetic, pos.as_slice()) {
        (Some(_), [out]) => (None, out.clone()),
        (None, [inp, out]) => (Some(inp.clone()), out.clone()),
        _ => {
            eprintln!(
                "usage: decimate_cli IN OUT [--ratio R | --faces N] [--locked-boundary] [--repair]"
            );
            return ExitCode::from(2);
        }
    };
    let mesh = match (&input, synthetic) {
        (Some(p), _) => match montedoro_geom::io::read_mesh(p) {
            Ok(m) => m,
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::FAILURE;
            }
        },
        (None, Some(n)) => montedoro_geom::synthetic::statue::statue_mesh(
            &montedoro_geom::synthetic::statue::StatueParams {
                target_triangles: n,
                ..Default::default()
            },
        ),
        _ => return ExitCode::from(2),
    };
    let rss_loaded = peak_rss_mb();
    let t0 = Instant::now();
    let (out, summary) = if do_repair {
        match repair(&mesh, &RepairOptions::default()) {
            Ok((m, r)) => (m, format!("{r:?}")),
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::FAILURE;
            }
        }
    } else {
        match decimate(&mesh, &opts) {
            Ok((m, r)) => (m, format!("{r:?}")),
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::FAILURE;
            }
        }
    };
    let seconds = t0.elapsed().as_secs_f64();
    let rss = peak_rss_mb();
    let stats = match mesh_stats(&out) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    if let Err(e) = montedoro_geom::io::write_mesh(&output, &out) {
        eprintln!("error: {e}");
        return ExitCode::FAILURE;
    }
    println!(
        "{{\"input_faces\": {}, \"output_faces\": {}, \"seconds\": {:.4}, \"peak_rss_mb\": {:.1}, \"rss_after_load_mb\": {:.1}, \"non_manifold_edges\": {}, \"non_manifold_vertices\": {}, \"foldovers\": {}, \"boundary_in\": {}, \"boundary_out\": {}, \"oriented\": {}, \"report\": {:?}}}",
        mesh.face_count(),
        out.face_count(),
        seconds,
        rss,
        rss_loaded,
        stats.non_manifold_edges,
        stats.non_manifold_vertices,
        count_foldovers(&out, 150.0),
        count_boundary_edges(&mesh),
        stats.boundary_edges,
        stats.is_consistently_oriented,
        summary
    );
    ExitCode::SUCCESS
}
