//! C2MTable: one row per level (faces, mean, std, max, p95 of the C2M distances), the shape of a
//! decimation repeatability study's table.

use crate::values::{REPORT, ReportValue};
use montedoro_engine::builtin::FnNode;
use montedoro_engine::value::Text;
use montedoro_engine::{DataType, NodeError, NodeSpec, NodeType, Outputs, ParamSpec};
use std::sync::Arc;

/// Renders the table (Markdown) from C2M statistics reports and their labels.
pub fn render(levels: &[&serde_json::Value], labels: &[String], unit_mm: bool) -> String {
    let (scale, unit) = if unit_mm { (1e3, "mm") } else { (1.0, "m") };
    let mut s = format!(
        "| level | faces | quads | mean ({unit}) | std ({unit}) | max ({unit}) | p95 abs ({unit}) |\n|---|---:|---:|---:|---:|---:|---:|\n"
    );
    for (k, l) in levels.iter().enumerate() {
        let sg = &l["signed"];
        let f = |v: &serde_json::Value| {
            v.as_f64()
                .map_or("-".to_string(), |x| format!("{:.4}", x * scale))
        };
        let label = labels
            .get(k)
            .cloned()
            .unwrap_or_else(|| format!("level {}", k + 1));
        s.push_str(&format!(
            "| {label} | {} | {} | {} | {} | {} | {} |\n",
            l["mesh"]["faces"],
            l["mesh"]["quads"],
            f(&sg["mean"]),
            f(&sg["std"]),
            f(&sg["max"]),
            f(&sg["p95"])
        ));
    }
    s
}

/// The node type.
pub fn node() -> Arc<dyn NodeType> {
    FnNode::new(
        NodeSpec::new("C2MTable", 1)
            .name("C2M table")
            .category("Validation")
            .doc("A table of C2M statistics per level (faces, quads, mean, std, max, p95 of |d|), printed after the run and given as Markdown text (write it with WriteText).")
            .multi_input("levels", REPORT, "The `stats` outputs of C2M nodes, one per level, in row order.")
            .param(ParamSpec::text("labels", "", "Row labels separated by commas (e.g. \"TIN, quad, 70%, 30%\"); empty (default) numbers the rows."))
            .param(ParamSpec::bool("millimetres", true, "Distances in millimetres (true, default) or metres."))
            .output("table", DataType::TEXT, "The table as Markdown."),
        |ctx, i, p| {
            let levels: Vec<&serde_json::Value> = i.all::<ReportValue>("levels")?.into_iter().map(|r| &r.0).collect();
            if levels.iter().any(|l| l.get("signed").is_none()) {
                return Err(NodeError::Input("every level must be the `stats` output of a C2M node".into()));
            }
            let labels: Vec<String> = p.str("labels").split(',').map(|s| s.trim().to_string()).filter(|s| !s.is_empty()).collect();
            let table = render(&levels, &labels, p.bool("millimetres"));
            ctx.metric("table", serde_json::Value::String(table.clone()));
            Ok(Outputs::new().with("table", Text(table)))
        },
    )
}
