//! LoadMesh: reads a triangle or polygon mesh (PLY, OBJ, OFF, STL).

use crate::values::{MESH, MeshValue};
use montedoro_engine::builtin::FnNode;
use montedoro_engine::{NodeError, NodeSpec, NodeType, Outputs, ParamSpec};
use std::sync::Arc;

/// The node type.
pub fn node() -> Arc<dyn NodeType> {
    FnNode::new(
        NodeSpec::new("LoadMesh", 1)
            .name("Load mesh")
            .category("Input")
            .doc("Reads a mesh (PLY, OBJ with groups, OFF, STL); the format comes from the extension or the content.")
            .param(ParamSpec::input_path("path", "Mesh file, relative to the graph file. Required."))
            .output("mesh", MESH, "The mesh."),
        |ctx, _, p| {
            let path = ctx.resolve(p.str("path"));
            let mesh = montedoro_geom::io::read_mesh(&path).map_err(|e| NodeError::Input(e.to_string()))?;
            Ok(Outputs::new().with("mesh", MeshValue(mesh)))
        },
    )
}
