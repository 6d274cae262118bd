//! QuadRemesh: triangle (or quad) mesh → field-aligned quad mesh at a target face count.

use crate::values::{MESH, MeshValue};
use montedoro_engine::builtin::FnNode;
use montedoro_engine::{NodeError, NodeSpec, NodeType, Outputs, ParamSpec};
use montedoro_mesh::quadremesh::{QuadRemeshOptions, quad_remesh};
use std::sync::Arc;

/// The node type.
pub fn node() -> Arc<dyn NodeType> {
    FnNode::new(
        NodeSpec::new("QuadRemesh", 15)
            .name("Quad remesh")
            .category("Mesh")
            .doc("Remeshes into quads aligned to principal curvature and sharp creases, at a target face count, with adaptive density like Rhino's adaptive size (0 = uniform, 100 = small quads where curvature is high). Closed stays closed; open boundaries and creases are kept; deterministic.")
            .input("mesh", MESH, "The mesh (manifold).")
            .param(ParamSpec::int("faces", 10_000, 6, 10_000_000, "Target face count, met within 1 %; parts thinner than about two quads get smaller quads so they stay round, which can raise the count. Default 10 000."))
            .param(ParamSpec::float("adaptive", 0.0, 0.0, 100.0, "Adaptive size 0–100: 0 = uniform quads, 100 = strongly smaller quads where curvature is high. Default 0."))
            .param(ParamSpec::bool("pure_quad", true, "Only quads (true, default); false allows a few triangles (quad-dominant)."))
            .param(ParamSpec::float("crease_angle", 45.0, 0.0, 180.0, "Dihedral angle in degrees above which an edge is a sharp crease to keep; crease lines shorter than about six quads (twelve with 2 subdivisions), or zigzagging with more corners than working edges, are scan noise and are not kept. Default 45."))
            .param(ParamSpec::int("subdivisions", 0, 0, 3, "Splits of the paired layout in pure-quad output. 0 (default) chooses by the target: 1 below about 33 000 faces, 2 up to about 131 000, 3 above (one fewer where thin parts would push the count past the target). 1 follows fine detail closest; each further split pairs at a quarter of the density, leaving about a third of the singular vertices (far fewer NURBS patches in ToNURBS `patches`)."))
            .output("mesh", MESH, "The quad mesh."),
        |ctx, i, p| {
            let opts = QuadRemeshOptions {
                target_faces: p.usize("faces"),
                adaptive: p.f64("adaptive"),
                pure_quad: p.bool("pure_quad"),
                crease_angle_deg: p.f64("crease_angle"),
                subdivisions: p.usize("subdivisions") as u32,
                ..Default::default()
            };
            let (out, r) = quad_remesh(&i.get::<MeshValue>("mesh")?.0, &opts).map_err(|e| NodeError::Input(e.to_string()))?;
            ctx.metric(
                "quad_remesh",
                serde_json::json!({
                    "faces": r.faces, "quads": r.quads, "triangles": r.triangles, "quad_share": r.quad_share,
                    "valence4_share": r.valence4_share, "singularities": r.singularities, "method": format!("{:?}", r.method), "subdivisions": r.subdivisions,
                    "folded_faces": r.folded_faces, "fold_retries": r.fold_retries, "snapped_vertices": r.snapped_vertices, "self_intersecting_faces": r.self_intersecting_faces,
                }),
            );
            if r.folded_faces > 0 {
                ctx.warn(format!(
                    "{} faces stay folded against the input (parts thinner than the quads there); more faces or subdivisions 1 follow them better",
                    r.folded_faces
                ));
            }
            Ok(Outputs::new().with("mesh", MeshValue(out)))
        },
    )
}
