//! Writes the CalculiX input files the FEM interop test solves, and prints our numbers as JSON on stdout.
//!
//! Usage (`cargo run --release -p montedoro-exchange --example fem_demo -- CMD …`):
//! - `cantilever OUT.inp NX NY [linear|quadratic]`: a steel plate L = 2 m, b = 0.2 m, t = 0.02 m of NX × NY
//!   quads, clamped at x = 0, under its own weight; prints the tip node numbers and the Euler–Bernoulli deflection.
//! - `column-step OUT.step`: a 0.2 × 0.2 × 2 m box column as STEP AP214 (for the gmsh tetrahedra route).
//! - `column OUT.inp IN.msh`: the gmsh tetrahedra of the column as a steel solid fixed at z = 0, under its own
//!   weight; prints the top node numbers and the analytic shortening ρ g L² / (2E).
//! - `statue OUT.inp TRIANGLES THICKNESS`: the synthetic statue (45k-triangle TIN, welded at 1 cm and decimated to
//!   TRIANGLES) as a bronze shell (S6) fixed below the plinth top.
//! - `dat FILE.dat`: our reading of a CalculiX `.dat` (displacements and reaction totals).

use glam::DVec3;
use montedoro_exchange::fem::{
    Boundary, FemMaterial, FemModel, FemPart, FemSummary, PartKind, ShellOrder,
    read_dat_displacements, read_dat_totals, read_msh_tets, write_inp,
};
use montedoro_exchange::shapes;
use montedoro_exchange::step::{ShellKind, StepObject, StepOptions, export_step};
use montedoro_geom::Mesh;
use montedoro_geom::synthetic::statue::{StatueParams, statue_mesh};
use montedoro_mesh::decimate::{DecimateOptions, Target, decimate};
use montedoro_mesh::repair::{RepairOptions, repair};
use std::fmt::Write as _;
use std::path::PathBuf;

type Res = Result<(), Box<dyn std::error::Error>>;

const G: f64 = 9.81;

fn summary_json(s: &FemSummary, seconds: f64) -> String {
    let mut types = String::new();
    for (i, (t, n)) in s.elements.iter().enumerate() {
        if i > 0 {
            types.push(',');
        }
        let _ = write!(types, "\"{}\":{n}", t.as_str());
    }
    format!(
        "{{\"nodes\":{},\"midside_nodes\":{},\"elements\":{{{types}}},\"fixed_nodes\":{},\"total_mass\":{:?},\
         \"fixed_mass\":{:?},\"bytes\":{},\"write_seconds\":{seconds:?}}}",
        s.nodes, s.midside_nodes, s.fixed_nodes, s.total_mass, s.fixed_mass, s.bytes
    )
}

fn ids_json(ids: &[u32]) -> String {
    let v: Vec<String> = ids.iter().map(u32::to_string).collect();
    format!("[{}]", v.join(","))
}

fn write(path: &std::path::Path, model: &FemModel) -> Result<String, Box<dyn std::error::Error>> {
    let t = std::time::Instant::now();
    let s = write_inp(path, model)?;
    Ok(summary_json(&s, t.elapsed().as_secs_f64()))
}

fn cantilever(out: PathBuf, nx: usize, ny: usize, order: ShellOrder) -> Res {
    let (l, b, t) = (2.0, 0.2, 0.02);
    let mut pos = Vec::new();
    for j in 0..=ny {
        for i in 0..=nx {
            pos.push(DVec3::new(
                l * i as f64 / nx as f64,
                b * (j as f64 / ny as f64 - 0.5),
                0.0,
            ));
        }
    }
    let id = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
    let mut quads = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            quads.push([id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    let mut model = FemModel {
        parts: vec![FemPart {
            name: "plate".into(),
            mesh: Mesh::from_quads(pos, &quads),
            kind: PartKind::Shell { thickness: t },
            material: FemMaterial::steel(),
        }],
        shell_order: order,
        heading: "Cantilever plate under its own weight".into(),
        ..Default::default()
    };
    let node = |v: u32| model.node_id(0, v as usize).unwrap_or(0);
    let fixed: Vec<u32> = (0..=ny).map(|j| node(id(0, j))).collect();
    let tip: Vec<u32> = (0..=ny).map(|j| node(id(nx, j))).collect();
    model.boundary = Boundary::FixedNodeSet("clamp".into(), fixed);
    let m = FemMaterial::steel();
    let q = m.density * G * b * t;
    let i = b * t * t * t / 12.0;
    let w_beam = q * l.powi(4) / (8.0 * m.young_modulus * i);
    let summary = write(&out, &model)?;
    println!(
        "{{\"summary\":{summary},\"tip_nodes\":{},\"w_euler_bernoulli\":{w_beam:?},\"plate_factor\":{:?},\"weight\":{:?}}}",
        ids_json(&tip),
        1.0 - m.poisson_ratio * m.poisson_ratio,
        m.density * G * l * b * t
    );
    Ok(())
}

fn column_step(out: PathBuf) -> Res {
    let obj = StepObject {
        name: "column".into(),
        surfaces: shapes::box_patches(DVec3::new(-0.1, -0.1, 0.0), DVec3::new(0.1, 0.1, 2.0), 1),
        shell: ShellKind::Closed,
    };
    let opts = StepOptions {
        file_name: "column.step".into(),
        ..Default::default()
    };
    let rep = export_step(&out, &[obj], &opts)?;
    println!("{{\"entities\":{}}}", rep.entities);
    Ok(())
}

fn column(out: PathBuf, msh: PathBuf) -> Res {
    let volume = read_msh_tets(&msh)?;
    let len = 2.0;
    let top: Vec<u32> = volume
        .positions
        .iter()
        .enumerate()
        .filter(|(_, p)| (p.z - len).abs() < 1e-9)
        .map(|(i, _)| 1 + i as u32)
        .collect();
    let model = FemModel {
        parts: vec![FemPart {
            name: "column".into(),
            mesh: Mesh::default(),
            kind: PartKind::Solid { volume },
            material: FemMaterial::steel(),
        }],
        boundary: Boundary::FixedBelowZ(1e-9),
        heading: "Column under its own weight".into(),
        ..Default::default()
    };
    let m = FemMaterial::steel();
    let summary = write(&out, &model)?;
    println!(
        "{{\"summary\":{summary},\"top_nodes\":{},\"shortening\":{:?},\"weight\":{:?}}}",
        ids_json(&top),
        m.density * G * len * len / (2.0 * m.young_modulus),
        m.density * G * 0.2 * 0.2 * len
    );
    Ok(())
}

fn statue(out: PathBuf, faces: usize, thickness: f64) -> Res {
    // The marching-tetrahedra TIN (built at the 45k triangles that resolve the statue's topology) has slivers
    // and 0.1 mm triangles that make CalculiX's thickness expansion of shells fail (non-positive Jacobians):
    // welding vertices closer than 1 cm (Repair) and decimating with a triangle-quality floor of 0.2 gives a
    // mesh it expands cleanly.
    let params = StatueParams {
        target_triangles: 45_000,
        ..Default::default()
    };
    let t = std::time::Instant::now();
    let tin = statue_mesh(&params);
    let weld = RepairOptions {
        weld_tolerance: 0.01,
        ..Default::default()
    };
    let (welded, _) = repair(&tin, &weld)?;
    let opts = DecimateOptions {
        target: Target::Faces(faces),
        min_quality: 0.2,
        ..Default::default()
    };
    let (mesh, _) = decimate(&welded, &opts)?;
    let mesh_seconds = t.elapsed().as_secs_f64();
    let z_fix = params.plinth_height + 1e-3;
    let model = FemModel {
        parts: vec![FemPart {
            name: "statue".into(),
            mesh,
            kind: PartKind::Shell { thickness },
            material: FemMaterial::bronze(),
        }],
        boundary: Boundary::FixedBelowZ(z_fix),
        heading: "Synthetic statue, bronze shell, fixed plinth, gravity".into(),
        ..Default::default()
    };
    let faces = model.parts[0].mesh.face_count();
    let summary = write(&out, &model)?;
    println!(
        "{{\"summary\":{summary},\"faces\":{faces},\"mesh_seconds\":{mesh_seconds:?},\"z_fix\":{z_fix:?},\"g\":{G:?}}}"
    );
    Ok(())
}

fn dat(path: PathBuf) -> Res {
    let u = read_dat_displacements(&path)?;
    let totals = read_dat_totals(&path)?;
    let mut s = String::from("{\"displacements\":{");
    for (i, (n, d)) in u.iter().enumerate() {
        if i > 0 {
            s.push(',');
        }
        let _ = write!(s, "\"{n}\":[{:?},{:?},{:?}]", d[0], d[1], d[2]);
    }
    s.push_str("},\"totals\":[");
    for (i, (set, f)) in totals.iter().enumerate() {
        if i > 0 {
            s.push(',');
        }
        let _ = write!(s, "[{set:?},[{:?},{:?},{:?}]]", f[0], f[1], f[2]);
    }
    s.push_str("]}");
    println!("{s}");
    Ok(())
}

fn main() -> Res {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize| -> Result<&str, Box<dyn std::error::Error>> {
        args.get(i)
            .map(String::as_str)
            .ok_or_else(|| format!("missing argument {i}; see the file docs for usage").into())
    };
    match arg(0)? {
        "cantilever" => {
            let order = match args.get(4).map(String::as_str) {
                Some("quadratic") => ShellOrder::Quadratic,
                Some("linear") => ShellOrder::Linear,
                _ => ShellOrder::Auto,
            };
            cantilever(arg(1)?.into(), arg(2)?.parse()?, arg(3)?.parse()?, order)
        }
        "column-step" => column_step(arg(1)?.into()),
        "column" => column(arg(1)?.into(), arg(2)?.into()),
        "statue" => statue(arg(1)?.into(), arg(2)?.parse()?, arg(3)?.parse()?),
        "dat" => dat(arg(1)?.into()),
        other => Err(format!("unknown command `{other}`").into()),
    }
}
