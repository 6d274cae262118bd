//! ExportIFC: building elements → one IFC4 file (NURBS B-reps plus tessellated fallbacks).

use crate::bim_values::{ELEMENT, ElementValue};
use montedoro_engine::builtin::FnNode;
use montedoro_engine::{NodeError, NodeSpec, NodeType, Outputs, ParamSpec};
use montedoro_exchange::ifc::{BimModel, IfcOptions, export_ifc};
use std::sync::Arc;

/// The node type.
pub fn node() -> Arc<dyn NodeType> {
    FnNode::new(
        NodeSpec::new("ExportIFC", 4)
            .name("Export IFC")
            .category("Output")
            .doc("Writes an IFC4 (ADD2 TC1) file: project → site → building → storey, every element placed and contained; NURBS bodies as IfcAdvancedBrep on B-spline surfaces plus an IfcTriangulatedFaceSet fallback, meshes as IfcPolygonalFaceSet; materials with Pset_MaterialMechanical/Pset_MaterialCommon, property sets and catalogue links. GlobalIds are derived from names, so an unchanged graph writes a byte-identical file.")
            .multi_input("elements", ELEMENT, "Elements to export, in order.")
            .param(ParamSpec::output_path("path", "out/model.ifc", "Output file, relative to the graph file. Default out/model.ifc."))
            .param(ParamSpec::text("project", "Montedoro project", "Project name. Default \"Montedoro project\"."))
            .param(ParamSpec::text("site", "Site", "Site name. Default Site."))
            .param(ParamSpec::text("building", "Building", "Building name. Default Building."))
            .param(ParamSpec::text("storey", "Ground floor", "Storey name. Default \"Ground floor\"."))
            .param(ParamSpec::float("tessellation_tolerance", 0.002, 1e-5, 1.0, "Chordal tolerance of the fallback tessellation of NURBS bodies, metres. Default 0.002.")),
        |ctx, i, p| {
            let elements: Vec<_> = i.all::<ElementValue>("elements")?.into_iter().map(|e| e.0.clone()).collect();
            let model = BimModel {
                project: p.str("project").to_string(),
                site: p.str("site").to_string(),
                building: p.str("building").to_string(),
                storey: p.str("storey").to_string(),
                elements,
            };
            let path = ctx.resolve(p.str("path"));
            let opts = IfcOptions {
                tessellation_tolerance: p.f64("tessellation_tolerance"),
                file_name: path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
                ..Default::default()
            };
            let rep = export_ifc(&path, &model, &opts).map_err(|e| NodeError::File { path: path.clone(), message: e.to_string() })?;
            let bytes = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
            let per_element: Vec<serde_json::Value> = rep
                .elements
                .iter()
                .map(|e| {
                    let [lo, hi] = e.bbox;
                    serde_json::json!({ "name": e.name, "global_id": e.global_id, "volume": e.volume, "area": e.area, "bbox": [[lo.x, lo.y, lo.z], [hi.x, hi.y, hi.z]] })
                })
                .collect();
            ctx.metric("ifc", serde_json::json!({ "elements": rep.elements.len(), "entities": rep.entities, "bytes": bytes, "per_element": per_element }));
            ctx.wrote(path);
            Ok(Outputs::new())
        },
    )
}
