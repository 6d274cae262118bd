//! VoxelDownsample, StatisticalOutlierRemoval and EstimateNormals.

use crate::values::{CloudValue, POINT_CLOUD};
use montedoro_engine::builtin::FnNode;
use montedoro_engine::{NodeError, NodeSpec, NodeType, Outputs, ParamSpec};
use montedoro_geom::DVec3;
use montedoro_geom::ops::normals::{Orientation, estimate_normals_with};
use std::sync::Arc;

/// VoxelDownsample.
pub fn voxel_node() -> Arc<dyn NodeType> {
    FnNode::new(
        NodeSpec::new("VoxelDownsample", 1)
            .name("Voxel downsample")
            .category("Cloud")
            .doc("One point per occupied voxel: the centroid of its points, attributes averaged (classification by majority).")
            .input("cloud", POINT_CLOUD, "The cloud.")
            .param(ParamSpec::float("size", 0.02, 1e-6, 1e4, "Voxel edge length in metres. Default 0.02."))
            .output("cloud", POINT_CLOUD, "The thinned cloud."),
        |_, i, p| {
            let c = montedoro_geom::ops::voxel::voxel_downsample(&i.get::<CloudValue>("cloud")?.0, p.f64("size")).map_err(|e| NodeError::Input(e.to_string()))?;
            Ok(Outputs::new().with("cloud", CloudValue(c)))
        },
    )
}

/// StatisticalOutlierRemoval.
pub fn sor_node() -> Arc<dyn NodeType> {
    FnNode::new(
        NodeSpec::new("StatisticalOutlierRemoval", 1)
            .name("Statistical outlier removal")
            .category("Cloud")
            .doc("Removes points whose mean distance to their k nearest neighbours exceeds the cloud's mean by `std_ratio` standard deviations (as PCL and Open3D do).")
            .input("cloud", POINT_CLOUD, "The cloud.")
            .param(ParamSpec::int("k", 16, 1, 1000, "Neighbours per point. Default 16."))
            .param(ParamSpec::float("std_ratio", 2.0, 0.0, 100.0, "Standard deviations above the mean beyond which a point is an outlier. Default 2."))
            .output("cloud", POINT_CLOUD, "The kept points."),
        |ctx, i, p| {
            let c = &i.get::<CloudValue>("cloud")?.0;
            c.validate().map_err(|e| NodeError::Input(e.to_string()))?;
            let (out, removed) = montedoro_geom::ops::outliers::statistical_outlier_removal(c, p.usize("k"), p.f64("std_ratio"));
            ctx.metric("removed", serde_json::json!(removed));
            Ok(Outputs::new().with("cloud", CloudValue(out)))
        },
    )
}

/// EstimateNormals.
pub fn normals_node() -> Arc<dyn NodeType> {
    FnNode::new(
        NodeSpec::new("EstimateNormals", 1)
            .name("Estimate normals")
            .category("Cloud")
            .doc("k-NN PCA normals with a consistent orientation.")
            .input("cloud", POINT_CLOUD, "The cloud.")
            .param(ParamSpec::int("k", 16, 3, 500, "Neighbours per point. Default 16."))
            .param(ParamSpec::choice(
                "orientation",
                &["outward", "upward", "viewpoint", "none"],
                "outward",
                "`outward` (MST propagation, outward on closed surfaces), `upward` (+Z), `viewpoint` (towards `viewpoint`), or `none`. Default outward.",
            ))
            .param(ParamSpec::floats("viewpoint", &[0.0, 0.0, 0.0], Some(3), "Scanner position in absolute coordinates (orientation `viewpoint`). Default 0."))
            .output("cloud", POINT_CLOUD, "The cloud with normals."),
        |_, i, p| {
            let c = &i.get::<CloudValue>("cloud")?.0;
            c.validate().map_err(|e| NodeError::Input(e.to_string()))?;
            let orient = match p.str("orientation") {
                "upward" => Orientation::Upward,
                "viewpoint" => Orientation::TowardsViewpoint(DVec3::from(p.vec3("viewpoint")) - c.origin),
                "none" => Orientation::Unoriented,
                _ => Orientation::Outward,
            };
            Ok(Outputs::new().with("cloud", CloudValue(estimate_normals_with(c, p.usize("k"), &orient))))
        },
    )
}
