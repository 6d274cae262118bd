//! Reads a survey file N times and prints the best and mean wall-clock seconds per read
//! (used by `tests/interop/bench_io_peers.py` to compare our readers with open3d and laspy).
//!
//! Usage: `io_read FILE [N] [--mesh]`. Prints `points=<n> faces=<f> best=<s> mean=<s>`.

use std::path::PathBuf;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(file) = args.first() else {
        eprintln!("usage: io_read FILE [N] [--mesh]");
        std::process::exit(2);
    };
    let path = PathBuf::from(file);
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1).max(1);
    let mesh = args.iter().any(|a| a == "--mesh");
    let mut times = Vec::with_capacity(n);
    let (mut points, mut faces) = (0, 0);
    for _ in 0..n {
        let t = Instant::now();
        if mesh {
            let m = montedoro_geom::io::read_mesh(&path)?;
            points = m.vertex_count();
            faces = m.face_count();
        } else {
            let c = montedoro_geom::io::read_cloud(&path)?;
            points = c.len();
        }
        times.push(t.elapsed().as_secs_f64());
    }
    let best = times.iter().copied().fold(f64::INFINITY, f64::min);
    let mean = times.iter().sum::<f64>() / n as f64;
    println!("points={points} faces={faces} best={best:.6} mean={mean:.6}");
    Ok(())
}
