//! Command-line C2M: distances from a cloud to a mesh, statistics as JSON, optional histogram
//! PNG, per-point distances and a coloured cloud. Used by the interop tests and peer benchmarks.
//!
//! ```text
//! c2m_cli CLOUD MESH [--conf bun.conf] [--json OUT.json] [--png OUT.png]
//!         [--distances OUT.f64] [--colored OUT.ply] [--max-dist M] [--bins N]
//!         [--cc-octree-level L]
//! ```
//! `--cc-octree-level` breaks ties between equidistant triangles as CloudCompare's C2M with
//! `-OCTREE_LEVEL L` does (see `SignMode::CloudCompare`).
//! `--conf` aligns the cloud with a Stanford `bun.conf` line for the cloud's file name
//! (`bmesh FILE tx ty tz qx qy qz qw`: aligned = R(q)⁻¹·p + t). `--distances` writes the signed
//! distances as little-endian f64 and, beside them (`.feature`), one byte per point for the closest
//! feature (0 face interior, 1 edge, 2 vertex). Several clouds may be given as `CLOUD1,CLOUD2,...`; they are
//! aligned one by one and merged.

use montedoro_geom::c2m::{C2mOptions, C2mResult, SignMode, cloud_to_mesh};
use montedoro_geom::spatial::Feature;
use montedoro_geom::{DQuat, DVec3, PointCloud, io, render};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Debug)]
struct Args {
    clouds: Vec<PathBuf>,
    mesh: PathBuf,
    conf: Option<PathBuf>,
    json: Option<PathBuf>,
    png: Option<PathBuf>,
    distances: Option<PathBuf>,
    colored: Option<PathBuf>,
    max_dist: Option<f64>,
    bins: usize,
    cc_level: Option<u8>,
}

fn parse() -> Result<Args, String> {
    let mut it = std::env::args().skip(1);
    let mut pos = Vec::new();
    let mut a = Args {
        clouds: vec![],
        mesh: PathBuf::new(),
        conf: None,
        json: None,
        png: None,
        distances: None,
        colored: None,
        max_dist: None,
        bins: 64,
        cc_level: None,
    };
    while let Some(s) = it.next() {
        let mut val = || it.next().ok_or_else(|| format!("{s} needs a value"));
        match s.as_str() {
            "--conf" => a.conf = Some(val()?.into()),
            "--json" => a.json = Some(val()?.into()),
            "--png" => a.png = Some(val()?.into()),
            "--distances" => a.distances = Some(val()?.into()),
            "--colored" => a.colored = Some(val()?.into()),
            "--max-dist" => a.max_dist = Some(val()?.parse().map_err(|e| format!("{e}"))?),
            "--bins" => a.bins = val()?.parse().map_err(|e| format!("{e}"))?,
            "--cc-octree-level" => a.cc_level = Some(val()?.parse().map_err(|e| format!("{e}"))?),
            _ if s.starts_with("--") => return Err(format!("unknown option {s}")),
            _ => pos.push(s),
        }
    }
    if pos.len() != 2 {
        return Err("usage: c2m_cli CLOUD[,CLOUD...] MESH [options]".into());
    }
    a.clouds = pos[0].split(',').map(PathBuf::from).collect();
    a.mesh = PathBuf::from(&pos[1]);
    Ok(a)
}

/// Translation and rotation for `file` in a bun.conf.
fn conf_pose(conf: &Path, file: &str) -> Result<(DVec3, DQuat), String> {
    let text = std::fs::read_to_string(conf).map_err(|e| format!("{}: {e}", conf.display()))?;
    for (ln, line) in text.lines().enumerate() {
        let w: Vec<&str> = line.split_whitespace().collect();
        if w.len() == 9 && w[0] == "bmesh" && w[1] == file {
            let v: Result<Vec<f64>, _> = w[2..].iter().map(|x| x.parse::<f64>()).collect();
            let v = v.map_err(|e| format!("{}:{}: {e}", conf.display(), ln + 1))?;
            return Ok((
                DVec3::new(v[0], v[1], v[2]),
                DQuat::from_xyzw(v[3], v[4], v[5], v[6]).normalize(),
            ));
        }
    }
    Err(format!("{} has no bmesh line for {file}", conf.display()))
}

fn run() -> Result<(), String> {
    let a = parse()?;
    let t0 = Instant::now();
    let mut cloud = PointCloud::default();
    for path in &a.clouds {
        let mut c = io::read_cloud(path).map_err(|e| e.to_string())?;
        if let Some(conf) = &a.conf {
            let name = path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            let (t, q) = conf_pose(conf, &name)?;
            let inv = q.inverse();
            let o = c.origin;
            for p in &mut c.positions {
                *p = inv * (*p + o) + t;
            }
            c.origin = DVec3::ZERO;
        }
        c.set_origin(DVec3::ZERO);
        cloud.positions.extend(c.positions);
    }
    let mesh = io::read_mesh(&a.mesh).map_err(|e| e.to_string())?;
    let read_s = t0.elapsed().as_secs_f64();
    let opts = C2mOptions {
        max_distance: a.max_dist,
        histogram_bins: a.bins,
        sign: match a.cc_level {
            Some(octree_level) => SignMode::CloudCompare { octree_level },
            None => SignMode::ClosestTriangle,
        },
        ..Default::default()
    };
    let t1 = Instant::now();
    let r = cloud_to_mesh(&cloud, &mesh, &opts).map_err(|e| e.to_string())?;
    let c2m_s = t1.elapsed().as_secs_f64();
    let diag = mesh.bbox().diagonal();
    eprintln!(
        "c2m: {} points, {} faces, mean {:.9} std {:.9} max {:.9} (read {read_s:.3}s, c2m {c2m_s:.3}s)",
        cloud.len(),
        mesh.face_count(),
        r.stats.mean,
        r.stats.std,
        r.stats.max
    );
    if let Some(p) = &a.json {
        let j = serde_json::json!({
            "points": cloud.len(),
            "faces": mesh.face_count(),
            "mesh_bbox_diagonal": diag,
            "threads": rayon::current_num_threads(),
            "read_seconds": read_s,
            "c2m_seconds": c2m_s,
            "stats": r.stats,
            "unsigned_stats": r.unsigned_stats,
            "histogram": r.histogram,
        });
        let text = serde_json::to_string_pretty(&j).map_err(|e| e.to_string())?;
        std::fs::write(p, text).map_err(|e| format!("{}: {e}", p.display()))?;
    }
    if let Some(p) = &a.png {
        render::histogram_png(&r.histogram, p, 900, 500).map_err(|e| e.to_string())?;
    }
    if let Some(p) = &a.distances {
        write_distances(p, &r)?;
        // Closest feature per point (0 face, 1 edge, 2 vertex) next to the distances.
        let f: Vec<u8> = r
            .feature
            .iter()
            .map(|f| match f {
                Feature::Face => 0,
                Feature::Edge(_) => 1,
                Feature::Vertex(_) => 2,
            })
            .collect();
        let fp = p.with_extension("feature");
        std::fs::write(&fp, f).map_err(|e| format!("{}: {e}", fp.display()))?;
    }
    if let Some(p) = &a.colored {
        io::write_cloud(p, &r.colored_cloud(&cloud)).map_err(|e| e.to_string())?;
    }
    Ok(())
}

fn write_distances(p: &Path, r: &C2mResult) -> Result<(), String> {
    let mut b = Vec::with_capacity(r.signed.len() * 8);
    for d in &r.signed {
        b.extend_from_slice(&d.to_le_bytes());
    }
    std::fs::write(p, b).map_err(|e| format!("{}: {e}", p.display()))
}

fn main() {
    if let Err(e) = run() {
        eprintln!("c2m_cli: {e}");
        std::process::exit(2);
    }
}
