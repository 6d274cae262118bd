//! ExportSTEP: elements' NURBS surfaces → STEP AP214 (closed shells as solids, open as surface models).

use crate::bim_values::{ELEMENT, ElementValue};
use crate::values::{REPORT, ReportValue};
use montedoro_engine::builtin::FnNode;
use montedoro_engine::{NodeError, NodeSpec, NodeType, Outputs, ParamSpec};
use montedoro_exchange::step::{ShellKind, StepObject, StepOptions, export_step};
use std::sync::Arc;

/// The node type.
pub fn node() -> Arc<dyn NodeType> {
    FnNode::new(
        NodeSpec::new("ExportSTEP", 4)
            .name("Export STEP")
            .category("Output")
            .doc("Writes a STEP AP214 (AUTOMOTIVE_DESIGN) file in metres: one product per element, B_SPLINE_SURFACE_WITH_KNOTS in ADVANCED_FACEs, welded edges; a closed shell as MANIFOLD_SOLID_BREP, an open one as SHELL_BASED_SURFACE_MODEL. For FEM pre-processors (gmsh, Abaqus/CAE, Midas).")
            .multi_input("elements", ELEMENT, "Elements with NURBS surfaces (e.g. from ToNURBS → AssignMaterial).")
            .param(ParamSpec::output_path("path", "out/model.step", "Output file, relative to the graph file. Default out/model.step."))
            .param(ParamSpec::choice("shell", &["auto", "closed", "open"], "auto", "`auto` detects closed shells; `closed`/`open` force it. Default auto."))
            .param(ParamSpec::float("weld_tolerance", 1e-6, 0.0, 0.1, "Distance under which patch corners and edges are shared, metres. Default 1e-6."))
            .param(ParamSpec::float("precision", 1e-10, 0.0, 1e-3, "Resolution of point coordinates relative to the model's diagonal (1e-10 of a 3 m statue = 0.1 nm); 0 writes exact reals. Knots and weights are always exact. Default 1e-10."))
            .output("report", REPORT, "Objects, surfaces, control points, entities, bytes and write time (for ExportTable)."),
        |ctx, i, p| {
            let shell = match p.str("shell") {
                "closed" => ShellKind::Closed,
                "open" => ShellKind::Open,
                _ => ShellKind::Auto,
            };
            let mut objects = Vec::new();
            for e in i.all::<ElementValue>("elements")? {
                if e.0.body.surfaces.is_empty() {
                    ctx.warn(format!("element {} has no NURBS surfaces and is left out of the STEP file", e.0.name));
                    continue;
                }
                objects.push(StepObject { name: e.0.name.clone(), surfaces: e.0.body.surfaces.clone(), shell });
            }
            if objects.is_empty() {
                return Err(NodeError::Input("no element has NURBS surfaces to export".into()));
            }
            let path = ctx.resolve(p.str("path"));
            let opts = StepOptions {
                weld_tolerance: p.f64("weld_tolerance"),
                precision: p.f64("precision"),
                file_name: path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
            };
            let t0 = std::time::Instant::now();
            let rep = export_step(&path, &objects, &opts).map_err(|e| NodeError::File { path: path.clone(), message: e.to_string() })?;
            let bytes = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
            let seconds = t0.elapsed().as_secs_f64();
            let surfaces: usize = objects.iter().map(|o| o.surfaces.len()).sum();
            let cps: usize = objects.iter().flat_map(|o| &o.surfaces).map(|s| s.control_points().len()).sum();
            // The report (an output, hashed) leaves out the time so an unchanged model stays cached.
            let report = serde_json::json!({ "objects": rep.objects.len(), "surfaces": surfaces, "control_points": cps, "entities": rep.entities, "bytes": bytes });
            let mut metric = report.clone();
            metric["seconds"] = serde_json::json!(seconds);
            ctx.metric("step", metric);
            ctx.wrote(path);
            Ok(Outputs::new().with("report", ReportValue(report)))
        },
    )
}
