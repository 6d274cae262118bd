//! Repair: weld, clean, make manifold and consistently oriented, fill holes, resolve self-intersections.

use crate::values::{MESH, MeshValue};
use montedoro_engine::builtin::FnNode;
use montedoro_engine::{NodeError, NodeSpec, NodeType, Outputs, ParamSpec};
use montedoro_mesh::repair::{RepairOptions, repair};
use std::sync::Arc;

/// The node type.
pub fn node() -> Arc<dyn NodeType> {
    FnNode::new(
        NodeSpec::new("Repair", 7)
            .name("Repair mesh")
            .category("Mesh")
            .doc("Welds near-coincident vertices, removes degenerate and duplicate faces, splits non-manifold edges and vertices, orients consistently (outward when closed), removes self-intersecting faces, drops small components and fills holes up to a size with fair patches (quads in a quad mesh), keeping the outer boundary of open scans such as façades. Reports what it found and fixed.")
            .input("mesh", MESH, "The mesh.")
            .param(ParamSpec::float("weld_tolerance", 1e-7, 0.0, 0.01, "Weld distance, metres. Default 1e-7."))
            .param(ParamSpec::int("max_hole_edges", 1000, 0, 100_000, "Largest hole filled, in boundary edges (0 fills none). Default 1000."))
            .param(ParamSpec::float("max_hole_diameter", 0.25, 0.0, 1.0, "Largest hole filled, diameter as a fraction of the bounding-box diagonal. Default 0.25."))
            .param(ParamSpec::bool("self_intersections", true, "Find and resolve self-intersections. Default true."))
            .param(ParamSpec::int("min_component_faces", 10, 0, i64::MAX, "Components with fewer faces are dropped. Default 10."))
            .output("mesh", MESH, "The repaired mesh."),
        |ctx, i, p| {
            let opts = RepairOptions {
                weld_tolerance: p.f64("weld_tolerance"),
                max_hole_edges: p.usize("max_hole_edges"),
                max_hole_diameter: p.f64("max_hole_diameter"),
                resolve_self_intersections: p.bool("self_intersections"),
                min_component_faces: p.usize("min_component_faces"),
                ..Default::default()
            };
            let (out, r) = repair(&i.get::<MeshValue>("mesh")?.0, &opts).map_err(|e| NodeError::Input(e.to_string()))?;
            ctx.metric(
                "repair",
                serde_json::json!({
                    "welded_vertices": r.welded_vertices, "degenerate_faces": r.degenerate_faces, "duplicate_faces": r.duplicate_faces,
                    "non_manifold_edges": r.non_manifold_edges, "overlapping_faces_removed": r.overlapping_faces_removed,
                    "non_manifold_faces_removed": r.non_manifold_faces_removed, "split_vertices": r.split_vertices, "self_intersections": r.self_intersections,
                    "twisted_quads": r.twisted_quads, "intersecting_faces_removed": r.intersecting_faces_removed, "flipped_faces": r.flipped_faces,
                    "small_components": r.small_components, "holes_filled": r.holes_filled, "holes_too_large": r.holes_too_large,
                    "outer_boundaries_kept": r.outer_boundaries_kept, "odd_holes_evened": r.odd_holes_evened,
                }),
            );
            if r.holes_too_large > 0 {
                ctx.warn(format!("{} holes were larger than the threshold and left open", r.holes_too_large));
            }
            Ok(Outputs::new().with("mesh", MeshValue(out)))
        },
    )
}
