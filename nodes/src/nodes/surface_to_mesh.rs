//! SurfaceToMesh: the tessellated mesh of a NURBS surface set (for C2M, preview and mesh export).

use crate::bim_values::{SURFACE, SurfaceValue};
use crate::values::{MESH, MeshValue};
use montedoro_engine::builtin::FnNode;
use montedoro_engine::{NodeSpec, NodeType, Outputs};
use std::sync::Arc;

/// The node type.
pub fn node() -> Arc<dyn NodeType> {
    FnNode::new(
        NodeSpec::new("SurfaceToMesh", 1)
            .name("Surface to mesh")
            .category("Surface")
            .doc("The tessellation that comes with every surface (chordal tolerance chosen by the node that made it).")
            .input("surface", SURFACE, "The surface.")
            .output("mesh", MESH, "Its tessellated mesh."),
        |_, i, _| Ok(Outputs::new().with("mesh", MeshValue(i.get::<SurfaceValue>("surface")?.mesh.clone()))),
    )
}
