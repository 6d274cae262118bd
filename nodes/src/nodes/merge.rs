//! MergeClouds and MergeMeshes: many inputs into one, brought to the first input's origin.

use crate::values::{CloudValue, MESH, MeshValue, POINT_CLOUD};
use montedoro_engine::builtin::FnNode;
use montedoro_engine::{NodeError, NodeSpec, NodeType, Outputs, ParamSpec};
use montedoro_geom::ops::merge::{ScanIdPolicy, merge_clouds, merge_meshes};
use std::sync::Arc;

/// MergeClouds.
pub fn cloud_node() -> Arc<dyn NodeType> {
    FnNode::new(
        NodeSpec::new("MergeClouds", 1)
            .name("Merge clouds")
            .category("Cloud")
            .doc("Concatenates clouds in connection order. Attributes present in every input are kept; scalar fields by name.")
            .multi_input("clouds", POINT_CLOUD, "Clouds to merge.")
            .param(ParamSpec::choice("scan_ids", &["keep", "per_input"], "keep", "`keep` the inputs' scan ids, or number the inputs 0, 1, 2… (`per_input`). Default keep."))
            .output("cloud", POINT_CLOUD, "The merged cloud."),
        |_, i, p| {
            let clouds: Vec<_> = i.all::<CloudValue>("clouds")?.into_iter().map(|c| &c.0).collect();
            let policy = if p.str("scan_ids") == "per_input" { ScanIdPolicy::PerInput } else { ScanIdPolicy::Keep };
            Ok(Outputs::new().with("cloud", CloudValue(merge_clouds(&clouds, policy))))
        },
    )
}

/// MergeMeshes.
pub fn mesh_node() -> Arc<dyn NodeType> {
    FnNode::new(
        NodeSpec::new("MergeMeshes", 1)
            .name("Merge meshes")
            .category("Mesh")
            .doc(
                "Concatenates meshes in connection order; face groups are kept and merged by name.",
            )
            .multi_input("meshes", MESH, "Meshes to merge.")
            .output("mesh", MESH, "The merged mesh."),
        |_, i, _| {
            let meshes: Vec<_> = i
                .all::<MeshValue>("meshes")?
                .into_iter()
                .map(|m| &m.0)
                .collect();
            let m = merge_meshes(&meshes).map_err(|e| NodeError::Input(e.to_string()))?;
            Ok(Outputs::new().with("mesh", MeshValue(m)))
        },
    )
}
