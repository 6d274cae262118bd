//! TransformCloud and TransformMesh: a 4×4 matrix, or translation + quaternion rotation + scale.

use crate::values::{CloudValue, MESH, MeshValue, POINT_CLOUD};
use montedoro_engine::builtin::FnNode;
use montedoro_engine::{NodeError, NodeSpec, NodeType, Outputs, ParamSpec, Params};
use montedoro_geom::{DMat4, DQuat, DVec3};
use std::sync::Arc;

fn params(spec: NodeSpec) -> NodeSpec {
    spec.param(ParamSpec::choice(
        "mode",
        &["trs", "matrix"],
        "trs",
        "`trs`: scale, then rotate, then translate; `matrix`: the 4×4 `matrix`. Default trs.",
    ))
    .param(ParamSpec::floats(
        "translation",
        &[0.0, 0.0, 0.0],
        Some(3),
        "Translation in metres (x, y, z). Default 0.",
    ))
    .param(ParamSpec::floats(
        "rotation",
        &[0.0, 0.0, 0.0, 1.0],
        Some(4),
        "Rotation quaternion (x, y, z, w), normalised; default identity.",
    ))
    .param(ParamSpec::float(
        "scale",
        1.0,
        1e-9,
        1e9,
        "Uniform scale. Default 1.",
    ))
    .param(ParamSpec::floats(
        "matrix",
        &[
            1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
        ],
        Some(16),
        "Row-major 4×4 affine matrix (mode `matrix`). Default identity.",
    ))
}

/// The matrix the parameters describe.
fn matrix(p: &Params) -> Result<DMat4, NodeError> {
    if p.str("mode") == "matrix" {
        let m = p.floats("matrix");
        let mut cols = [0.0; 16];
        for r in 0..4 {
            for c in 0..4 {
                cols[c * 4 + r] = m[r * 4 + c];
            }
        }
        return Ok(DMat4::from_cols_array(&cols));
    }
    let t = p.vec3("translation");
    let q = p.floats("rotation");
    let q = DQuat::from_xyzw(q[0], q[1], q[2], q[3]);
    if q.length() < 1e-12 {
        return Err(NodeError::Input("rotation quaternion is zero".into()));
    }
    Ok(DMat4::from_scale_rotation_translation(
        DVec3::splat(p.f64("scale")),
        q.normalize(),
        DVec3::from(t),
    ))
}

/// TransformCloud.
pub fn cloud_node() -> Arc<dyn NodeType> {
    FnNode::new(
        params(
            NodeSpec::new("TransformCloud", 1)
                .name("Transform cloud")
                .category("Cloud")
                .doc("Applies an affine transform to absolute coordinates (normals by the inverse transpose); the project origin is re-picked so precision is kept.")
                .input("cloud", POINT_CLOUD, "The cloud.")
                .output("cloud", POINT_CLOUD, "The transformed cloud."),
        ),
        |_, i, p| {
            let c = montedoro_geom::ops::transform::transform_cloud(&i.get::<CloudValue>("cloud")?.0, &matrix(p)?).map_err(|e| NodeError::Input(e.to_string()))?;
            Ok(Outputs::new().with("cloud", CloudValue(c)))
        },
    )
}

/// TransformMesh.
pub fn mesh_node() -> Arc<dyn NodeType> {
    FnNode::new(
        params(
            NodeSpec::new("TransformMesh", 1)
                .name("Transform mesh")
                .category("Mesh")
                .doc("Applies an affine transform to absolute coordinates; a mirroring matrix flips face winding so normals stay outward.")
                .input("mesh", MESH, "The mesh.")
                .output("mesh", MESH, "The transformed mesh."),
        ),
        |_, i, p| {
            let m = montedoro_geom::ops::transform::transform_mesh(&i.get::<MeshValue>("mesh")?.0, &matrix(p)?).map_err(|e| NodeError::Input(e.to_string()))?;
            Ok(Outputs::new().with("mesh", MeshValue(m)))
        },
    )
}
