//! SyntheticChurch: a small single-hall church modelled on San Nicola in Montedoro, scanned like a
//! terrestrial laser survey from a few stations, with its exact ground-truth model.

use crate::values::{CloudValue, MESH, MeshValue, POINT_CLOUD};
use montedoro_engine::builtin::FnNode;
use montedoro_engine::{NodeError, NodeSpec, NodeType, Outputs, ParamSpec};
use montedoro_geom::Mesh;
use montedoro_geom::ops::merge::merge_meshes;
use montedoro_geom::synthetic::church::{ChurchModel, ChurchParams};
use montedoro_geom::synthetic::scan::ScanParams;
use std::sync::Arc;

/// The node type.
pub fn node() -> Arc<dyn NodeType> {
    FnNode::new(
        NodeSpec::new("SyntheticChurch", 1)
            .name("Synthetic church")
            .category("Input")
            .doc("A single-hall church after San Nicola in Montedoro (hall 5.95 × 5.20 m, 0.6 m limestone walls, gabled roof, pointed portal with lunette, rose window, bell gable, altar), scanned from stations inside and around it: range noise, density falling with distance, occlusion, outliers. Outputs the scan and the exact model (one face group per part). Deterministic from the seed.")
            .param(ParamSpec::float("hall_length", 5.95, 2.0, 60.0, "Interior length along x, metres. Default 5.95."))
            .param(ParamSpec::float("hall_width", 5.20, 2.0, 40.0, "Interior width along y, metres. Default 5.20."))
            .param(ParamSpec::float("wall_thickness", 0.6, 0.1, 3.0, "Wall thickness, metres. Default 0.6."))
            .param(ParamSpec::float("angular_step", 0.7, 0.05, 5.0, "Scanner angular step in degrees (smaller = denser). Default 0.7 (~390k points)."))
            .param(ParamSpec::float("noise", 0.003, 0.0, 0.1, "Range noise standard deviation, metres. Default 0.003."))
            .param(ParamSpec::float("outliers", 0.002, 0.0, 0.5, "Fraction of outlier returns. Default 0.002."))
            .param(ParamSpec::int("seed", 1, 0, i64::MAX, "Random seed of the scan. Default 1."))
            .output("cloud", POINT_CLOUD, "The laser scan, with scan_id, intensity, classification and scalar fields `part` and `range`.")
            .output("model", MESH, "The ground-truth model: every part's closed mesh, one face group per part."),
        |ctx, _, p| {
            let cp = ChurchParams { hall_length: p.f64("hall_length"), hall_width: p.f64("hall_width"), wall_thickness: p.f64("wall_thickness"), ..Default::default() };
            let model = ChurchModel::new(&cp).map_err(|e| NodeError::Input(e.to_string()))?;
            ctx.progress(0.1, "scanning");
            let sp = ScanParams {
                seed: p.i64("seed") as u64,
                angular_step_deg: p.f64("angular_step"),
                range_noise_sigma: p.f64("noise"),
                outlier_fraction: p.f64("outliers"),
                ..Default::default()
            };
            let cloud = model.scan(&sp).map_err(|e| NodeError::Input(e.to_string()))?;
            ctx.check_cancelled()?;
            let parts: Vec<Mesh> = model
                .parts
                .iter()
                .map(|part| {
                    let mut m = part.mesh.clone();
                    m.group_names = vec![part.name.clone()];
                    m.face_groups = Some(vec![0; m.face_count()]);
                    m
                })
                .collect();
            let refs: Vec<&Mesh> = parts.iter().collect();
            let merged = merge_meshes(&refs).map_err(|e| NodeError::Failed(e.to_string()))?;
            Ok(Outputs::new().with("cloud", CloudValue(cloud)).with("model", MeshValue(merged)))
        },
    )
}
