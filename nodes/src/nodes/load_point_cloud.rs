//! LoadPointCloud: reads a survey cloud (PLY, LAS/LAZ, E57, PCD, XYZ/PTS/ASC; mesh files give their vertices).

use crate::values::{CloudValue, POINT_CLOUD};
use montedoro_engine::builtin::FnNode;
use montedoro_engine::{NodeError, NodeSpec, NodeType, Outputs, ParamSpec};
use std::sync::Arc;

/// The node type.
pub fn node() -> Arc<dyn NodeType> {
    FnNode::new(
        NodeSpec::new("LoadPointCloud", 1)
            .name("Load point cloud")
            .category("Input")
            .doc("Reads a point cloud; the format comes from the extension or, failing that, the file's content. Georeferenced coordinates are kept in f64 relative to a round project origin.")
            .param(ParamSpec::input_path("path", "Scan file, relative to the graph file. Required."))
            .output("cloud", POINT_CLOUD, "The points with every attribute the file has."),
        |ctx, _, p| {
            let path = ctx.resolve(p.str("path"));
            let cloud = montedoro_geom::io::read_cloud(&path).map_err(|e| NodeError::Input(e.to_string()))?;
            if cloud.is_empty() {
                ctx.warn(format!("{} holds no points", path.display()));
            }
            Ok(Outputs::new().with("cloud", CloudValue(cloud)))
        },
    )
}
