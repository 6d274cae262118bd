//! C2M: cloud-to-mesh distances with statistics, a histogram picture and a coloured cloud.

use crate::values::{CloudValue, MESH, MeshValue, POINT_CLOUD, REPORT, ReportValue};
use montedoro_engine::builtin::FnNode;
use montedoro_engine::{NodeError, NodeSpec, NodeType, Outputs, ParamSpec};
use montedoro_geom::c2m::{C2mOptions, SignMode, cloud_to_mesh};
use std::sync::Arc;

/// The node type.
pub fn node() -> Arc<dyn NodeType> {
    FnNode::new(
        NodeSpec::new("C2M", 2)
            .name("Cloud-to-mesh distance")
            .category("Validation")
            .doc("Distance from every survey point to the closest point of the mesh, signed by the closest triangle's side as CloudCompare does. Reports count, mean, std, min, max, RMS, mean |d|, p50/p90/p95/p99 and the share within each threshold; draws a histogram PNG; outputs the cloud coloured by distance with scalar fields c2m_signed and c2m_abs.")
            .input("cloud", POINT_CLOUD, "The survey cloud.")
            .input("mesh", MESH, "The surface to validate.")
            .param(ParamSpec::floats("thresholds", &[0.001, 0.005, 0.01, 0.05], None, "Distances (m) for the 'share within' figures. Default 1, 5, 10, 50 mm."))
            .param(ParamSpec::float("max_distance", 0.0, 0.0, 1e6, "Search radius in metres; farther points get this distance (CloudCompare's -MAX_DIST). 0 = unbounded (default)."))
            .param(ParamSpec::int("bins", 64, 1, 100_000, "Histogram bins. Default 64."))
            .param(ParamSpec::float("only_within", 0.0, 0.0, 1e6, "Statistics only over points within this distance of the mesh, metres — the survey points of the element being validated, when the cloud covers a whole building (CloudCompare users crop first). 0 = every point (default)."))
            .param(ParamSpec::bool("signed", true, "Signed distances (true, default) or unsigned."))
            .param(ParamSpec::int("cc_octree_level", 0, 0, 10, "Where a point is equally close to triangles on both sides of an edge or vertex, sign it as CloudCompare's C2M does with this octree level (its -OCTREE_LEVEL; CloudCompare's GUI shows the level it chose), so signed statistics match CloudCompare's exactly. 0 (default): the lowest-numbered triangle decides."))
            .param(ParamSpec::text("histogram", "", "PNG file for the histogram picture, relative to the graph file; empty (default) for none."))
            .output("cloud", POINT_CLOUD, "The cloud coloured by distance, with scalar fields c2m_signed and c2m_abs.")
            .output("stats", REPORT, "The statistics (signed and unsigned)."),
        |ctx, i, p| {
            let cloud = &i.get::<CloudValue>("cloud")?.0;
            let mesh = &i.get::<MeshValue>("mesh")?.0;
            let opts = C2mOptions {
                thresholds: p.floats("thresholds"),
                max_distance: (p.f64("max_distance") > 0.0).then(|| p.f64("max_distance")),
                histogram_bins: p.usize("bins"),
                sign: match (p.bool("signed"), p.usize("cc_octree_level")) {
                    (false, _) => SignMode::Unsigned,
                    (true, 0) => SignMode::ClosestTriangle,
                    (true, l) => SignMode::CloudCompare { octree_level: l as u8 },
                },
            };
            ctx.progress(0.0, "building BVH and querying");
            let mut r = cloud_to_mesh(cloud, mesh, &opts).map_err(|e| NodeError::Input(e.to_string()))?;
            let within = p.f64("only_within");
            if within > 0.0 {
                use montedoro_geom::c2m::{C2mHistogram, C2mStats};
                let keep: Vec<usize> = (0..r.unsigned.len()).filter(|&k| r.unsigned[k] <= within).collect();
                let signed: Vec<f64> = keep.iter().map(|&k| r.signed[k]).collect();
                let unsigned: Vec<f64> = keep.iter().map(|&k| r.unsigned[k]).collect();
                r.stats = C2mStats::compute(&signed, &opts.thresholds);
                r.unsigned_stats = C2mStats::compute(&unsigned, &opts.thresholds);
                r.histogram = C2mHistogram::compute(if opts.sign == SignMode::Unsigned { &unsigned } else { &signed }, opts.histogram_bins);
                if keep.is_empty() {
                    ctx.warn(format!("no point lies within {within} m of the mesh"));
                }
            }
            let quads = mesh.faces.iter().filter(|f| f.len() == 4).count();
            let stats = serde_json::json!({
                "signed": r.stats, "unsigned": r.unsigned_stats,
                "mesh": { "faces": mesh.face_count(), "quads": quads, "vertices": mesh.vertex_count() },
            });
            ctx.metric("c2m", stats.clone());
            let hist = p.str("histogram");
            if !hist.is_empty() {
                let path = ctx.resolve(hist);
                montedoro_geom::render::histogram::histogram_png(&r.histogram, &path, 800, 450).map_err(|e| NodeError::File { path: path.clone(), message: e.to_string() })?;
                ctx.wrote(path);
            }
            Ok(Outputs::new().with("cloud", CloudValue(r.colored_cloud(cloud))).with("stats", ReportValue(stats)))
        },
    )
}
