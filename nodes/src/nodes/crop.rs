//! CropCloud and CropMesh: keep what lies inside/outside a box or on one side of a plane.
//! Regions are given in absolute (survey) coordinates, like every coordinate in a graph file.

use crate::values::{CloudValue, MESH, MeshValue, POINT_CLOUD};
use montedoro_engine::builtin::FnNode;
use montedoro_engine::{NodeError, NodeSpec, NodeType, Outputs, ParamSpec, Params};
use montedoro_geom::ops::crop::{self, BoxSide, PlaneSide};
use montedoro_geom::{Aabb, DVec3, Plane};
use std::sync::Arc;

fn params(spec: NodeSpec) -> NodeSpec {
    spec.param(ParamSpec::choice("region", &["box", "plane"], "box", "Crop by an axis-aligned `box` or a `plane`. Default box."))
        .param(ParamSpec::floats("min", &[-1e9, -1e9, -1e9], Some(3), "Box corner with the smallest coordinates (m). Default unbounded."))
        .param(ParamSpec::floats("max", &[1e9, 1e9, 1e9], Some(3), "Box corner with the largest coordinates (m). Default unbounded."))
        .param(ParamSpec::choice("keep", &["inside", "outside"], "inside", "Keep what is `inside` the box or `outside` it. Default inside."))
        .param(ParamSpec::floats("origin", &[0.0, 0.0, 0.0], Some(3), "A point on the plane (m). Default 0."))
        .param(ParamSpec::floats("normal", &[0.0, 0.0, 1.0], Some(3), "Plane normal; the positive side (the normal's side) is kept unless `keep_negative`. Default +Z."))
        .param(ParamSpec::bool("keep_negative", false, "Keep the side opposite the normal. Default false."))
}

enum Region {
    Box(Aabb, BoxSide),
    Plane(Plane, PlaneSide),
}

fn region(p: &Params, origin: DVec3) -> Result<Region, NodeError> {
    if p.str("region") == "plane" {
        let pl = Plane::new(
            DVec3::from(p.vec3("origin")) - origin,
            DVec3::from(p.vec3("normal")),
        )
        .ok_or_else(|| NodeError::Input("the plane normal is zero".into()))?;
        Ok(Region::Plane(
            pl,
            if p.bool("keep_negative") {
                PlaneSide::Negative
            } else {
                PlaneSide::Positive
            },
        ))
    } else {
        let (a, b) = (DVec3::from(p.vec3("min")), DVec3::from(p.vec3("max")));
        if a.cmpgt(b).any() {
            return Err(NodeError::Input(format!("box min {a:?} exceeds max {b:?}")));
        }
        Ok(Region::Box(
            Aabb::new(a - origin, b - origin),
            if p.str("keep") == "outside" {
                BoxSide::Outside
            } else {
                BoxSide::Inside
            },
        ))
    }
}

/// CropCloud.
pub fn cloud_node() -> Arc<dyn NodeType> {
    FnNode::new(
        params(
            NodeSpec::new("CropCloud", 1)
                .name("Crop cloud")
                .category("Cloud")
                .doc("Keeps the points in a box or on one side of a plane.")
                .input("cloud", POINT_CLOUD, "The cloud.")
                .output("cloud", POINT_CLOUD, "The kept points."),
        ),
        |_, i, p| {
            let c = &i.get::<CloudValue>("cloud")?.0;
            let out = match region(p, c.origin)? {
                Region::Box(b, s) => crop::crop_cloud_box(c, &b, s),
                Region::Plane(pl, s) => crop::crop_cloud_plane(c, &pl, s),
            }
            .map_err(|e| NodeError::Input(e.to_string()))?;
            Ok(Outputs::new().with("cloud", CloudValue(out)))
        },
    )
}

/// CropMesh.
pub fn mesh_node() -> Arc<dyn NodeType> {
    FnNode::new(
        params(NodeSpec::new("CropMesh", 1).name("Crop mesh").category("Mesh").doc("Keeps the faces whose vertices all lie in the box or on the kept side of the plane.").input("mesh", MESH, "The mesh.").output("mesh", MESH, "The kept faces.")),
        |_, i, p| {
            let m = &i.get::<MeshValue>("mesh")?.0;
            let out = match region(p, m.origin)? {
                Region::Box(b, s) => crop::crop_mesh_box(m, &b, s),
                Region::Plane(pl, s) => crop::crop_mesh_plane(m, &pl, s),
            }
            .map_err(|e| NodeError::Input(e.to_string()))?;
            Ok(Outputs::new().with("mesh", MeshValue(out)))
        },
    )
}
