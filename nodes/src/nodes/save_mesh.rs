//! SaveMesh: writes a mesh (binary PLY, OBJ with groups, binary STL, OFF), atomically.

use crate::values::{MESH, MeshValue};
use montedoro_engine::builtin::FnNode;
use montedoro_engine::{NodeError, NodeSpec, NodeType, Outputs, ParamSpec};
use std::sync::Arc;

/// The node type.
pub fn node() -> Arc<dyn NodeType> {
    FnNode::new(
        NodeSpec::new("SaveMesh", 1)
            .name("Save mesh")
            .category("Output")
            .doc("Writes a mesh by extension: .ply (binary), .obj (groups kept, quads stay quads), .stl (binary, triangulated), .off.")
            .input("mesh", MESH, "The mesh to write.")
            .param(ParamSpec::output_path("path", "out/mesh.ply", "Output file, relative to the graph file. Default out/mesh.ply.")),
        |ctx, i, p| {
            let path = ctx.resolve(p.str("path"));
            montedoro_geom::io::write_mesh(&path, &i.get::<MeshValue>("mesh")?.0).map_err(|e| NodeError::File { path: path.clone(), message: e.to_string() })?;
            ctx.wrote(path);
            Ok(Outputs::new())
        },
    )
}
