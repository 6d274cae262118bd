//! Writes the STEP files the Open CASCADE / gmsh interop test reads (a closed box, a closed rational cylinder,
//! an open bicubic patch set, two objects in one file) and prints our numbers as JSON: per object its volume,
//! area, face count and per surface sampled points `S(u, v)`.
//!
//! Usage: `cargo run --release -p montedoro-exchange --example step_demo -- OUT_DIR`

use glam::DVec3;
use montedoro_exchange::shapes;
use montedoro_exchange::step::{ShellKind, StepObject, StepOptions, export_step};
use montedoro_nurbs::NurbsSurface;
use std::fmt::Write as _;
use std::path::PathBuf;

fn samples(s: &NurbsSurface) -> String {
    let (u0, u1) = s.domain_u();
    let (v0, v1) = s.domain_v();
    let mut out = String::from("[");
    for a in 0..5 {
        for b in 0..5 {
            let u = u0 + (u1 - u0) * (a as f64 * 0.23 + 0.04);
            let v = v0 + (v1 - v0) * (b as f64 * 0.21 + 0.07);
            let p = s.point(u, v);
            if out.len() > 1 {
                out.push(',');
            }
            let _ = write!(out, "[{u:?},{v:?},{:?},{:?},{:?}]", p.x, p.y, p.z);
        }
    }
    out.push(']');
    out
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| ".".into()));
    std::fs::create_dir_all(&dir)?;
    let boxed = StepObject {
        name: "box".into(),
        surfaces: shapes::box_patches(DVec3::new(0.5, -0.25, 0.0), DVec3::new(2.5, 0.75, 0.5), 3),
        shell: ShellKind::Closed,
    };
    let cyl = StepObject {
        name: "column".into(),
        surfaces: shapes::cylinder_patches(DVec3::new(4.0, 0.0, 0.0), 0.3, 2.0),
        shell: ShellKind::Closed,
    };
    let sheet = StepObject {
        name: "sheet".into(),
        surfaces: shapes::wavy_sheet(4, 3, 0.5),
        shell: ShellKind::Auto,
    };
    let files: Vec<(&str, Vec<StepObject>)> = vec![
        ("box.step", vec![boxed.clone()]),
        ("cylinder.step", vec![cyl.clone()]),
        ("open.step", vec![sheet]),
        ("two.step", vec![boxed, cyl]),
    ];
    let mut json = String::from("{\"files\":[");
    for (fi, (name, objs)) in files.iter().enumerate() {
        let path = dir.join(name);
        let opts = StepOptions {
            file_name: name.to_string(),
            ..Default::default()
        };
        let t = std::time::Instant::now();
        let rep = export_step(&path, objs, &opts)?;
        let secs = t.elapsed().as_secs_f64();
        let bytes = std::fs::metadata(&path)?.len();
        if fi > 0 {
            json.push(',');
        }
        let _ = write!(
            json,
            "{{\"path\":{:?},\"bytes\":{bytes},\"seconds\":{secs},\"entities\":{},\"objects\":[",
            path.display().to_string(),
            rep.entities
        );
        for (oi, (o, r)) in objs.iter().zip(&rep.objects).enumerate() {
            if oi > 0 {
                json.push(',');
            }
            let mut lo = DVec3::splat(f64::INFINITY);
            let mut hi = DVec3::splat(f64::NEG_INFINITY);
            for s in &o.surfaces {
                for &p in s.control_points() {
                    lo = lo.min(p);
                    hi = hi.max(p);
                }
            }
            let _ = write!(
                json,
                "{{\"name\":{:?},\"solid\":{},\"volume\":{:?},\"area\":{:?},\"faces\":{},\"edges\":{},\"vertices\":{},\
                 \"control_bbox\":[[{:?},{:?},{:?}],[{:?},{:?},{:?}]],\"surfaces\":[",
                r.name,
                r.solid,
                r.volume,
                r.area,
                r.faces,
                r.edges,
                r.vertices,
                lo.x,
                lo.y,
                lo.z,
                hi.x,
                hi.y,
                hi.z
            );
            for (si, s) in o.surfaces.iter().enumerate() {
                if si > 0 {
                    json.push(',');
                }
                let _ = write!(json, "{{\"samples\":{}}}", samples(s));
            }
            json.push_str("]}");
        }
        json.push_str("]}");
    }
    json.push_str("]}");
    println!("{json}");
    Ok(())
}
