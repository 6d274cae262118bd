//! SavePointCloud: writes a cloud (binary PLY with every scalar field, or XYZ text), atomically.

use crate::values::{CloudValue, POINT_CLOUD};
use montedoro_engine::builtin::FnNode;
use montedoro_engine::{NodeError, NodeSpec, NodeType, Outputs, ParamSpec};
use std::sync::Arc;

/// The node type.
pub fn node() -> Arc<dyn NodeType> {
    FnNode::new(
        NodeSpec::new("SavePointCloud", 1)
            .name("Save point cloud")
            .category("Output")
            .doc("Writes a cloud: .ply (binary, with normals, colours, intensity and scalar fields such as C2M distances — opens in CloudCompare) or .xyz/.txt/.asc text.")
            .input("cloud", POINT_CLOUD, "The cloud to write.")
            .param(ParamSpec::output_path("path", "out/cloud.ply", "Output file, relative to the graph file. Default out/cloud.ply.")),
        |ctx, i, p| {
            let path = ctx.resolve(p.str("path"));
            montedoro_geom::io::write_cloud(&path, &i.get::<CloudValue>("cloud")?.0).map_err(|e| NodeError::File { path: path.clone(), message: e.to_string() })?;
            ctx.wrote(path);
            Ok(Outputs::new())
        },
    )
}
