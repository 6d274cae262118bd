//! ProfileLoft and Extrude: NURBS surfaces through section profiles.

use crate::bim_values::{SURFACE, SurfaceValue};
use crate::section_values::{SECTIONS, SectionsValue};
use montedoro_bim::loft::{ExtrudeSpan, LoftOptions, Surface, extrude_polyline, loft_profiles};
use montedoro_bim::slice::{Profile, ProfileSelector, Section, Side, select_profiles};
use montedoro_engine::builtin::FnNode;
use montedoro_engine::{NodeError, NodeSpec, NodeType, Outputs, ParamSpec, Params};
use montedoro_geom::DVec3;
use std::sync::Arc;

const PICKS: &[&str] = &[
    "longest", "largest", "index", "region", "+x", "-x", "+y", "-y", "+z", "-z",
];

fn pick_param(spec: NodeSpec) -> NodeSpec {
    spec.param(ParamSpec::choice("pick", PICKS, "longest", "Which profile of each section: the `longest`, the `largest` (bounding box), by `index`, the longest lying wholly inside a `region` box, or the one farthest towards a side (+x, -x, +y, -y, +z, -z). Default longest."))
        .param(ParamSpec::int("index", 0, 0, 100_000, "Profile index when pick is `index`. Default 0."))
        .param(ParamSpec::floats("region_min", &[-1e9, -1e9, -1e9], Some(3), "Smallest corner of the region (pick `region`), in the cloud's coordinates. Default unbounded."))
        .param(ParamSpec::floats("region_max", &[1e9, 1e9, 1e9], Some(3), "Largest corner of the region (pick `region`). Default unbounded."))
}

fn selector(p: &Params) -> ProfileSelector {
    match p.str("pick") {
        "largest" => ProfileSelector::Largest,
        "index" => ProfileSelector::Index(p.usize("index")),
        "+x" => ProfileSelector::Side(Side::PlusX),
        "-x" => ProfileSelector::Side(Side::MinusX),
        "+y" => ProfileSelector::Side(Side::PlusY),
        "-y" => ProfileSelector::Side(Side::MinusY),
        "+z" => ProfileSelector::Side(Side::PlusZ),
        "-z" => ProfileSelector::Side(Side::MinusZ),
        _ => ProfileSelector::Longest,
    }
}

fn picked<'a>(sections: &'a [Section], p: &Params) -> Vec<&'a Profile> {
    if p.str("pick") == "region" {
        let region = montedoro_geom::Aabb::new(
            DVec3::from(p.vec3("region_min")),
            DVec3::from(p.vec3("region_max")),
        );
        let sel = ProfileSelector::Region {
            region,
            whole: true,
        };
        return sections
            .iter()
            .filter_map(|s| {
                select_profiles(s, &sel)
                    .into_iter()
                    .filter_map(|k| s.profiles.get(k))
                    .max_by(|a, b| a.length().total_cmp(&b.length()))
            })
            .collect();
    }
    let sel = selector(p);
    sections
        .iter()
        .filter_map(|s| {
            select_profiles(s, &sel)
                .first()
                .and_then(|&k| s.profiles.get(k))
        })
        .collect()
}

/// A bim surface as a node value (NURBS `closed` means the NURBS alone bound a solid).
pub fn surface_value(s: Surface, nurbs_closed: bool) -> SurfaceValue {
    SurfaceValue {
        surfaces: s.nurbs,
        mesh: s.mesh,
        closed: nurbs_closed && s.closed,
    }
}

/// ProfileLoft.
pub fn loft_node() -> Arc<dyn NodeType> {
    FnNode::new(
        pick_param(
            NodeSpec::new("ProfileLoft", 1)
                .name("Profile loft")
                .category("BIM")
                .doc("Skins one NURBS surface through one profile of each section, in section order (open or closed profiles; seams and winding aligned; all sections fitted with a common knot vector). Vaults, arches and mouldings.")
                .input("sections", SECTIONS, "Sections from a Slice node.")
                .param(ParamSpec::int("degree", 3, 1, 5, "Degree across the sections (clamped to sections − 1). Default 3."))
                .param(ParamSpec::float("tolerance", 0.005, 1e-6, 1.0, "Fitting tolerance of the sections, metres. Default 0.005."))
                .param(ParamSpec::float("mesh_tolerance", 0.005, 1e-5, 1.0, "Chordal tolerance of the tessellation, metres. Default 0.005."))
                .output("surface", SURFACE, "The lofted surface with its tessellation."),
        ),
        |_, i, p| {
            let sections = &i.get::<SectionsValue>("sections")?.0;
            let profiles = picked(sections, p);
            if profiles.len() < 2 {
                return Err(NodeError::Input(format!("a loft needs profiles from at least two sections; {} found", profiles.len())));
            }
            let o = LoftOptions { degree_across: p.usize("degree"), fit_tolerance: p.f64("tolerance"), mesh_tolerance: p.f64("mesh_tolerance"), ..Default::default() };
            let loft = loft_profiles(&profiles, &o).map_err(|e| NodeError::Failed(e.to_string()))?;
            Ok(Outputs::new().with("surface", surface_value(loft.surface, false)))
        },
    )
}

/// Extrude.
pub fn extrude_node() -> Arc<dyn NodeType> {
    FnNode::new(
        pick_param(
            NodeSpec::new("Extrude", 1)
                .name("Extrude")
                .category("BIM")
                .doc("Extrudes one profile of the first section vertically between two heights, or along a direction: walls, jambs, plinths.")
                .input("sections", SECTIONS, "Sections from a Slice node (the first section's profile is used).")
                .param(ParamSpec::choice("mode", &["heights", "direction"], "heights", "`heights`: vertically from `from` to `to`; `direction`: along `direction`. Default heights."))
                .param(ParamSpec::float("from", 0.0, -1e5, 1e5, "Bottom height (absolute z), metres. Default 0."))
                .param(ParamSpec::float("to", 3.0, -1e5, 1e5, "Top height (absolute z), metres. Default 3."))
                .param(ParamSpec::floats("direction", &[0.0, 0.0, 3.0], Some(3), "Extrusion vector, metres. Default (0, 0, 3)."))
                .output("surface", SURFACE, "The extruded surface with its tessellation."),
        ),
        |_, i, p| {
            let sections = &i.get::<SectionsValue>("sections")?.0;
            let profile = picked(sections, p).into_iter().next().ok_or_else(|| NodeError::Input("the first section has no profile to extrude".into()))?;
            // The sections' polylines are local to the cloud; heights are absolute. The cloud's origin is not
            // carried by sections, so heights apply to local z (equal to absolute z for clouds with origin zero).
            let span = if p.str("mode") == "direction" {
                ExtrudeSpan::Direction(DVec3::from(p.vec3("direction")))
            } else {
                ExtrudeSpan::Heights { from: p.f64("from"), to: p.f64("to") }
            };
            let s = extrude_polyline(&profile.polyline, span).map_err(|e| NodeError::Failed(e.to_string()))?;
            Ok(Outputs::new().with("surface", surface_value(s, false)))
        },
    )
}
