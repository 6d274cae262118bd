//! ToNURBS: quad mesh → B-spline surfaces, one bicubic patch per quad or merged fitted patches.

use crate::bim_values::{SURFACE, SurfaceValue};
use crate::values::{MESH, MeshValue};
use montedoro_engine::builtin::FnNode;
use montedoro_engine::{NodeError, NodeSpec, NodeType, Outputs, ParamSpec};
use montedoro_nurbs::NurbsSurface;
use montedoro_surfacing::{ToNurbsMode, ToNurbsOptions, surfaces_to_mesh, to_nurbs};
use std::sync::Arc;

/// The node type.
pub fn node() -> Arc<dyn NodeType> {
    FnNode::new(
        NodeSpec::new("ToNURBS", 5)
            .name("To NURBS")
            .category("Surface")
            .doc("Quad mesh → B-spline surfaces. `per_face`: one bicubic patch per quad from the Catmull–Clark limit surface (exact where regular, Loop–Schaefer approximation around extraordinary vertices) — what Rhino does. `patches`: the quad layout split at its singularities into rectangular regions, each fitted to `tolerance` — far fewer surfaces and far less data. Reports surface and control-point counts and the deviation from the mesh.")
            .input("mesh", MESH, "A quad mesh (e.g. from QuadRemesh); other polygons are split into quads first.")
            .param(ParamSpec::choice("mode", &["patches", "per_face"], "patches", "`patches` (merged fitted regions, default) or `per_face` (one patch per quad)."))
            .param(ParamSpec::float("tolerance", 0.001, 1e-6, 1.0, "Fitting tolerance of `patches` mode, metres. Default 0.001."))
            .param(ParamSpec::float("tessellation", 0.002, 1e-5, 1.0, "Chordal tolerance of the tessellated preview mesh, metres. Default 0.002."))
            .output("surface", SURFACE, "The surfaces (absolute coordinates) with their tessellation."),
        |ctx, i, p| {
            let input = &i.get::<MeshValue>("mesh")?.0;
            // Quad-dominant input (e.g. triangles from hole filling) is split into a pure quad layout first.
            let non_quads = input.faces.iter().filter(|f| f.len() != 4).count();
            let split;
            let mesh = if non_quads > 0 {
                ctx.warn(format!("{non_quads} faces are not quads: every face was split into quads first (4× the faces)"));
                split = montedoro_surfacing::subdivide::split_polygons(input);
                &split
            } else {
                input
            };
            let opts = ToNurbsOptions {
                mode: if p.str("mode") == "per_face" { ToNurbsMode::PerFace } else { ToNurbsMode::Patches },
                tolerance: p.f64("tolerance"),
                ..Default::default()
            };
            let r = to_nurbs(mesh, &opts).map_err(|e| NodeError::Input(e.to_string()))?;
            let mut tess = surfaces_to_mesh(&r, p.f64("tessellation")).map_err(|e| NodeError::Failed(e.to_string()))?;
            tess.origin = r.origin;
            // Surfaces leave in absolute coordinates, as exchange formats expect.
            let surfaces = if r.origin == glam::DVec3::ZERO {
                r.surfaces.clone()
            } else {
                r.surfaces
                    .iter()
                    .map(|s| {
                        let cps = s.control_points().iter().map(|c| *c + r.origin).collect();
                        NurbsSurface::new(s.degree_u(), s.degree_v(), s.knots_u().to_vec(), s.knots_v().to_vec(), cps, s.count_u(), s.count_v(), s.weights().map(<[f64]>::to_vec))
                    })
                    .collect::<Result<Vec<_>, _>>()
                    .map_err(|e| NodeError::Failed(e.to_string()))?
            };
            let rep = &r.report;
            ctx.metric(
                "to_nurbs",
                serde_json::json!({
                    "mode": p.str("mode"), "quads": rep.quads, "singular_vertices": rep.singular_vertices, "surfaces": rep.surfaces,
                    "control_points": rep.control_points, "max_deviation": rep.max_deviation, "mean_deviation": rep.mean_deviation, "max_boundary_gap": rep.max_boundary_gap,
                    "surface_to_mesh_max": rep.surface_to_mesh_max, "mesh_to_surface_max": rep.mesh_to_surface_max,
                }),
            );
            let closed = montedoro_geom::ops::mesh_stats::mesh_stats(mesh).map(|s| s.is_closed).unwrap_or(false);
            Ok(Outputs::new().with("surface", SurfaceValue { surfaces, mesh: tess, closed }))
        },
    )
}
