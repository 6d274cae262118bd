//! SyntheticStatue: a closed statue-like TIN (figure on a plinth) and a noisy survey cloud of it.

use crate::values::{CloudValue, MESH, MeshValue, POINT_CLOUD};
use montedoro_engine::builtin::FnNode;
use montedoro_engine::{NodeSpec, NodeType, Outputs, ParamSpec};
use montedoro_geom::synthetic::statue::{StatueParams, statue_cloud_with_outliers, statue_mesh};
use std::sync::Arc;

/// The node type.
pub fn node() -> Arc<dyn NodeType> {
    FnNode::new(
        NodeSpec::new("SyntheticStatue", 1)
            .name("Synthetic statue")
            .category("Input")
            .doc("A standing draped figure on a plinth as a watertight, outward-oriented TIN of the requested density, and a survey cloud sampled from it with Gaussian noise along the normal. Deterministic from the seed.")
            .param(ParamSpec::int("triangles", 200_000, 1_000, 20_000_000, "Target triangle count of the TIN. Default 200 000."))
            .param(ParamSpec::int("points", 200_000, 0, 50_000_000, "Points in the survey cloud. Default 200 000."))
            .param(ParamSpec::float("noise", 0.001, 0.0, 0.1, "Standard deviation of the cloud's noise, metres. Default 0.001."))
            .param(ParamSpec::float("outliers", 0.0, 0.0, 0.5, "Fraction of points replaced by outliers. Default 0."))
            .param(ParamSpec::float("height", 1.8, 0.1, 20.0, "Figure height in metres (plinth excluded). Default 1.8."))
            .param(ParamSpec::int("seed", 1, 0, i64::MAX, "Random seed of the cloud. Default 1."))
            .output("mesh", MESH, "The ground-truth TIN.")
            .output("cloud", POINT_CLOUD, "The noisy survey cloud."),
        |ctx, _, p| {
            let params = StatueParams { target_triangles: p.usize("triangles"), figure_height: p.f64("height"), ..Default::default() };
            ctx.progress(0.0, "meshing the statue");
            let mesh = statue_mesh(&params);
            ctx.check_cancelled()?;
            ctx.progress(0.6, "sampling the survey cloud");
            let cloud = statue_cloud_with_outliers(&params, p.usize("points"), p.f64("noise"), p.f64("outliers"), p.i64("seed") as u64);
            Ok(Outputs::new().with("mesh", MeshValue(mesh)).with("cloud", CloudValue(cloud)))
        },
    )
}
