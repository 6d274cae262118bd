//! Decimate: quadric-error edge collapse that keeps the mesh sound (triangles), to a face count or a ratio.

use crate::values::{MESH, MeshValue};
use montedoro_engine::builtin::FnNode;
use montedoro_engine::{NodeError, NodeSpec, NodeType, Outputs, ParamSpec};
use montedoro_mesh::decimate::{BoundaryMode, DecimateOptions, Target, decimate};
use std::sync::Arc;

/// The node type.
pub fn node() -> Arc<dyn NodeType> {
    FnNode::new(
        NodeSpec::new("Decimate", 16)
            .name("Decimate")
            .category("Mesh")
            .doc("Garland–Heckbert quadric edge collapse with the checks that keep a mesh sound: link condition, no normal flips or fold-overs, no new boundary, triangle quality; optional boundary locking and sharp-feature preservation. Deterministic and independent of vertex order.")
            .input("mesh", MESH, "The mesh.")
            .param(ParamSpec::float("ratio", 0.5, 0.0, 1.0, "Target as a fraction of the input faces (used when `faces` is 0). Default 0.5."))
            .param(ParamSpec::int("faces", 0, 0, i64::from(u32::MAX), "Target face count; 0 (default) uses `ratio`."))
            .param(ParamSpec::choice("boundary", &["weighted", "locked"], "weighted", "Open boundaries: `weighted` (kept by heavy quadrics) or `locked` (never moved). Default weighted."))
            .param(ParamSpec::float("feature_angle", 0.0, 0.0, 180.0, "Dihedral angle in degrees above which edges are sharp features to preserve; 0 (default) for none."))
            .param(ParamSpec::float("max_normal_angle", 60.0, 1.0, 180.0, "Largest rotation of a face normal a collapse may cause, degrees. Default 60."))
            .param(ParamSpec::int("subdivisions", 0, 0, 3, "Pure quad meshes only (they are re-meshed into quads at the target): the QuadRemesh `subdivisions` of the new layout. Default 0 (chosen by the target, as in QuadRemesh)."))
            .output("mesh", MESH, "The decimated mesh."),
        |ctx, i, p| {
            let mesh = &i.get::<MeshValue>("mesh")?.0;
            let opts = DecimateOptions {
                target: if p.i64("faces") > 0 { Target::Faces(p.usize("faces")) } else { Target::Ratio(p.f64("ratio")) },
                boundary: if p.str("boundary") == "locked" { BoundaryMode::Locked } else { BoundaryMode::Weighted(100.0) },
                feature_angle: (p.f64("feature_angle") > 0.0).then(|| p.f64("feature_angle")),
                max_normal_angle: p.f64("max_normal_angle"),
                quad_subdivisions: p.usize("subdivisions") as u32,
                ..Default::default()
            };
            let (out, rep) = decimate(mesh, &opts).map_err(|e| NodeError::Input(e.to_string()))?;
            if rep.folded_faces > 0 {
                ctx.warn(format!(
                    "{} quads stay folded against the input (parts thinner than the quads there); more faces follow them better",
                    rep.folded_faces
                ));
            }
            if !rep.target_met {
                ctx.warn(format!("target of {} faces not reached: stopped at {} (further collapses would break the mesh)", rep.target_faces, rep.output_faces));
            }
            ctx.metric(
                "decimate",
                serde_json::json!({ "input_faces": rep.input_faces, "target_faces": rep.target_faces, "output_faces": rep.output_faces, "target_met": rep.target_met, "collapses": rep.collapses, "max_error": rep.max_error, "folded_faces": rep.folded_faces }),
            );
            Ok(Outputs::new().with("mesh", MeshValue(out)))
        },
    )
}
