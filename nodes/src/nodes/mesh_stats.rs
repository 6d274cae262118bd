//! MeshStats: counts, area, volume, boundary loops, non-manifold elements, genus.

use crate::values::{MESH, MeshValue, REPORT, ReportValue};
use montedoro_engine::builtin::FnNode;
use montedoro_engine::{NodeError, NodeSpec, NodeType, Outputs};
use std::sync::Arc;

/// The node type.
pub fn node() -> Arc<dyn NodeType> {
    FnNode::new(
        NodeSpec::new("MeshStats", 1)
            .name("Mesh statistics")
            .category("Validation")
            .doc("Vertex/face counts by kind, area, volume, boundary edges and loops, non-manifold edges and vertices, components, Euler characteristic, genus, orientation consistency.")
            .input("mesh", MESH, "The mesh.")
            .output("stats", REPORT, "The statistics."),
        |ctx, i, _| {
            let s = montedoro_geom::ops::mesh_stats::mesh_stats(&i.get::<MeshValue>("mesh")?.0).map_err(|e| NodeError::Input(e.to_string()))?;
            let json = serde_json::to_value(&s).map_err(|e| NodeError::Failed(e.to_string()))?;
            if s.non_manifold_edges > 0 || s.non_manifold_vertices > 0 {
                ctx.warn(format!("{} non-manifold edges, {} non-manifold vertices", s.non_manifold_edges, s.non_manifold_vertices));
            }
            ctx.metric("mesh", json.clone());
            Ok(Outputs::new().with("stats", ReportValue(json)))
        },
    )
}
