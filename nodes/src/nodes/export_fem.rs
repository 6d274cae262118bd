//! ExportFEM: elements' meshes and materials → a CalculiX/Abaqus `.inp` model (shells with a
//! thickness, fixed base, gravity), ready for the solver.

use crate::bim_values::{ELEMENT, ElementValue};
use montedoro_engine::builtin::FnNode;
use montedoro_engine::{NodeError, NodeSpec, NodeType, Outputs, ParamSpec};
use montedoro_exchange::fem::{
    Boundary, FemMaterial, FemModel, FemPart, PartKind, ShellOrder, Step, write_inp,
};
use montedoro_geom::DVec3;
use std::sync::Arc;

/// Drops faces without area (solvers reject them; hole-filling patches over collinear boundary
/// vertices can leave such slivers), saying how many.
fn drop_degenerate(
    mesh: montedoro_geom::Mesh,
    name: &str,
    ctx: &mut montedoro_engine::EvalContext<'_>,
) -> montedoro_geom::Mesh {
    let d = mesh.bbox().diagonal();
    let tiny = 1e-12 * d * d;
    let area = |f: &[u32]| -> f64 {
        let p = |k: usize| mesh.positions[f[k] as usize];
        (1..f.len() - 1)
            .map(|k| 0.5 * (p(k) - p(0)).cross(p(k + 1) - p(0)).length())
            .sum()
    };
    let bad = mesh.faces.iter().filter(|f| area(f) <= tiny).count();
    if bad == 0 {
        return mesh;
    }
    ctx.warn(format!(
        "element {name}: {bad} faces without area were left out of the FEM model"
    ));
    let mut faces = montedoro_geom::Faces::new();
    for f in mesh.faces.iter().filter(|f| area(f) > tiny) {
        faces.push(f);
    }
    montedoro_geom::Mesh {
        faces,
        face_groups: None,
        ..mesh
    }
}

/// Keeps the connected pieces of `mesh` that reach below `z_fix` (absolute), saying how many
/// faces were dropped: a piece with no support makes the static problem singular.
fn supported_only(
    mesh: montedoro_geom::Mesh,
    z_fix: f64,
    name: &str,
    ctx: &mut montedoro_engine::EvalContext<'_>,
) -> montedoro_geom::Mesh {
    let n = mesh.positions.len();
    let mut sets = montedoro_geom::union_find::UnionFind::new(n);
    for f in mesh.faces.iter() {
        for &v in &f[1..] {
            sets.union(f[0], v);
        }
    }
    let mut supported = vec![false; n];
    for v in 0..n {
        if mesh.origin.z + mesh.positions[v].z < z_fix {
            supported[sets.find(v as u32) as usize] = true;
        }
    }
    let keep: Vec<bool> = mesh
        .faces
        .iter()
        .map(|f| supported[sets.find(f[0]) as usize])
        .collect();
    let dropped = keep.iter().filter(|k| !**k).count();
    if dropped == 0 {
        return mesh;
    }
    ctx.warn(format!("element {name}: {dropped} faces in pieces that do not reach the fixed base were left out of the FEM model"));
    let mut faces = montedoro_geom::Faces::new();
    for (f, k) in mesh.faces.iter().zip(&keep) {
        if *k {
            faces.push(f);
        }
    }
    montedoro_geom::Mesh {
        faces,
        face_groups: None,
        ..mesh
    }
}

/// The node type.
pub fn node() -> Arc<dyn NodeType> {
    FnNode::new(
        NodeSpec::new("ExportFEM", 2)
            .name("Export FEM")
            .category("Output")
            .doc("Writes a CalculiX/Abaqus .inp: shell elements (S4 on quads; S6/S8R with midside nodes where there are triangles, since S3 locks) on each element's mesh with a thickness, the element's material (E, ν, ρ from AssignMaterial), one element set per element, the nodes near the base fixed, and gravity in a linear static step. Run it with `ccx -i NAME`. For solid tetrahedra, mesh the STEP export with gmsh (see ARCHITECTURE.md).")
            .multi_input("elements", ELEMENT, "Elements with a mesh and a material with E, ν and ρ.")
            .param(ParamSpec::output_path("path", "out/model.inp", "Output file, relative to the graph file. Default out/model.inp."))
            .param(ParamSpec::float("thickness", 0.02, 1e-5, 10.0, "Shell thickness, metres. Default 0.02."))
            .param(ParamSpec::float("fix_base", 0.01, 0.0, 1e3, "Nodes less than this above the model's lowest point are fixed (all six dofs), metres. Default 0.01."))
            .param(ParamSpec::floats("gravity", &[0.0, 0.0, -9.81], Some(3), "Gravity, m/s². Default (0, 0, −9.81)."))
            .param(ParamSpec::choice("order", &["auto", "linear", "quadratic"], "auto", "Shell order: `auto` (S4 on all-quad parts, quadratic where there are triangles), `linear`, `quadratic`. Default auto.")),
        |ctx, i, p| {
            let mut parts = Vec::new();
            let mut zmin = f64::INFINITY;
            for e in i.all::<ElementValue>("elements")? {
                let el = &e.0;
                let mesh = el.body.mesh.clone().ok_or_else(|| NodeError::Input(format!("element {} has no mesh: connect a mesh to its AssignMaterial node", el.name)))?;
                let m = el.material.as_ref().ok_or_else(|| NodeError::Input(format!("element {} has no material", el.name)))?;
                let need = |v: Option<f64>, what: &str| v.ok_or_else(|| NodeError::Input(format!("material {} of element {} has no {what}", m.name, el.name)));
                let material = FemMaterial { name: m.name.clone(), young_modulus: need(m.young_modulus, "Young's modulus")?, poisson_ratio: need(m.poisson_ratio, "Poisson ratio")?, density: need(m.density, "density")? };
                let mesh = drop_degenerate(mesh, &el.name, ctx);
                for q in &mesh.positions {
                    zmin = zmin.min(mesh.origin.z + q.z);
                }
                parts.push(FemPart { name: el.name.clone(), mesh, kind: PartKind::Shell { thickness: p.f64("thickness") }, material });
            }
            let z_fix = zmin + p.f64("fix_base");
            let parts: Vec<FemPart> = parts.into_iter().map(|part| FemPart { mesh: supported_only(part.mesh, z_fix, &part.name, ctx), ..part }).collect();
            let model = FemModel {
                parts,
                boundary: Boundary::FixedBelowZ(z_fix),
                gravity: Some(DVec3::from(p.vec3("gravity"))),
                step: Step::StaticLinear,
                shell_order: match p.str("order") {
                    "linear" => ShellOrder::Linear,
                    "quadratic" => ShellOrder::Quadratic,
                    _ => ShellOrder::Auto,
                },
                heading: format!("Montedoro FEM model ({})", ctx.node_id()),
            };
            let path = ctx.resolve(p.str("path"));
            let s = write_inp(&path, &model).map_err(|e| NodeError::File { path: path.clone(), message: e.to_string() })?;
            let elements: Vec<String> = s.elements.iter().map(|(t, n)| format!("{t:?}: {n}")).collect();
            ctx.metric("fem", serde_json::json!({ "nodes": s.nodes, "elements": elements, "fixed_nodes": s.fixed_nodes, "total_mass_kg": s.total_mass, "free_weight_n": (s.total_mass - s.fixed_mass) * 9.81 }));
            ctx.wrote(path);
            Ok(Outputs::new())
        },
    )
}
