//! ExportTable: one row per export (surfaces, control points, STEP size), the shape of the
//! export tables of the scan-to-FEM method (surfaces and file size per decimation level).

use crate::values::{REPORT, ReportValue};
use montedoro_engine::builtin::FnNode;
use montedoro_engine::value::Text;
use montedoro_engine::{DataType, NodeError, NodeSpec, NodeType, Outputs, ParamSpec};
use std::sync::Arc;

/// Renders the table (Markdown).
pub fn render(rows: &[&serde_json::Value], labels: &[String]) -> String {
    let mut s = String::from(
        "| export | surfaces | control points | STEP size (MB) | bytes per surface |\n|---|---:|---:|---:|---:|\n",
    );
    for (k, r) in rows.iter().enumerate() {
        let label = labels
            .get(k)
            .cloned()
            .unwrap_or_else(|| format!("export {}", k + 1));
        let surfaces = r["surfaces"].as_u64().unwrap_or(0);
        let bytes = r["bytes"].as_u64().unwrap_or(0);
        let per = bytes.checked_div(surfaces).unwrap_or(0);
        s.push_str(&format!(
            "| {label} | {surfaces} | {} | {:.2} | {per} |\n",
            r["control_points"],
            bytes as f64 / 1e6
        ));
    }
    s
}

/// The node type.
pub fn node() -> Arc<dyn NodeType> {
    FnNode::new(
        NodeSpec::new("ExportTable", 1)
            .name("Export table")
            .category("Validation")
            .doc("A table of STEP exports (surfaces, control points, file size, bytes per surface), printed after the run and given as Markdown; write times are in each ExportSTEP node's report entry.")
            .multi_input("exports", REPORT, "The `report` outputs of ExportSTEP nodes, in row order.")
            .param(ParamSpec::text("labels", "", "Row labels separated by commas; empty (default) numbers the rows."))
            .output("table", DataType::TEXT, "The table as Markdown."),
        |ctx, i, p| {
            let rows: Vec<&serde_json::Value> = i.all::<ReportValue>("exports")?.into_iter().map(|r| &r.0).collect();
            if rows.iter().any(|r| r.get("surfaces").is_none()) {
                return Err(NodeError::Input("every row must be the `report` output of an ExportSTEP node".into()));
            }
            let labels: Vec<String> = p.str("labels").split(',').map(|s| s.trim().to_string()).filter(|s| !s.is_empty()).collect();
            let table = render(&rows, &labels);
            ctx.metric("table", serde_json::Value::String(table.clone()));
            Ok(Outputs::new().with("table", Text(table)))
        },
    )
}
