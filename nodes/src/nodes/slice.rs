//! Slice: section planes through a cloud → ordered profile polylines (several per section where it
//! crosses several walls, openings or objects), optionally fitted with NURBS curves.

use crate::section_values::{SECTIONS, SectionsValue};
use crate::values::{CloudValue, POINT_CLOUD};
use montedoro_bim::slice::{
    ProfileFit, SectionAxis, SectionPlanes, SectionRange, SliceOptions, slice_cloud,
};
use montedoro_engine::builtin::FnNode;
use montedoro_engine::{NodeError, NodeSpec, NodeType, Outputs, ParamSpec};
use montedoro_geom::DVec3;
use std::sync::Arc;

/// The node type.
pub fn node() -> Arc<dyn NodeType> {
    FnNode::new(
        NodeSpec::new("Slice", 1)
            .name("Slice")
            .category("BIM")
            .doc("Cuts the cloud with a family of parallel section planes. For each plane the points within the slab are projected into it and turned into ordered profile polylines — one per wall face, opening side or object crossed — robust to noise, outliers, uneven density and small gaps; simplified to a tolerance and optionally fitted with NURBS curves (approximation to a tolerance, or interpolation).")
            .input("cloud", POINT_CLOUD, "The survey cloud.")
            .param(ParamSpec::choice("axis", &["x", "y", "z", "normal"], "z", "Section planes normal to x, y, z (horizontal), or to `normal`. Default z."))
            .param(ParamSpec::floats("normal", &[0.0, 0.0, 1.0], Some(3), "Plane normal when axis is `normal`. Default +Z."))
            .param(ParamSpec::floats("origin", &[0.0, 0.0, 1.0], Some(3), "A point on the first plane, absolute coordinates (m). Default (0, 0, 1)."))
            .param(ParamSpec::float("spacing", 0.25, 0.001, 1000.0, "Distance between planes, metres. Default 0.25."))
            .param(ParamSpec::int("count", 5, 1, 100_000, "Number of planes. Default 5."))
            .param(ParamSpec::float("slab", 0.06, 0.0005, 10.0, "Slab thickness around each plane, metres: points within ±slab/2 belong to the section. Default 0.06 (a 2 cm slab misses scan rows of a 0.7° TLS scan)."))
            .param(ParamSpec::float("gap", 0.2, 0.001, 100.0, "Largest gap bridged inside one profile, metres; wider gaps (openings) split profiles. Default 0.2."))
            .param(ParamSpec::float("simplify", 0.005, 0.0, 1.0, "Douglas–Peucker tolerance of the profile polylines, metres. Default 0.005."))
            .param(ParamSpec::float("resolution", 0.02, 0.0005, 10.0, "Cell size of the thinning before ordering, metres. Default 0.02."))
            .param(ParamSpec::int("min_points", 10, 1, 1_000_000, "Fewest points a profile needs. Default 10."))
            .param(ParamSpec::choice("fit", &["none", "approximate", "interpolate"], "none", "NURBS fit of each profile: none, least-squares `approximate` to `fit_tolerance`, or `interpolate` the simplified vertices. Default none."))
            .param(ParamSpec::float("fit_tolerance", 0.005, 1e-6, 1.0, "Tolerance of the approximation, metres. Default 0.005."))
            .output("sections", SECTIONS, "The sections with their profiles, for ProfileLoft, Extrude and the element nodes."),
        |ctx, i, p| {
            let cloud = &i.get::<CloudValue>("cloud")?.0;
            let axis = match p.str("axis") {
                "x" => SectionAxis::X,
                "y" => SectionAxis::Y,
                "normal" => SectionAxis::Normal(DVec3::from(p.vec3("normal"))),
                _ => SectionAxis::Z,
            };
            let planes = SectionPlanes::Family {
                axis,
                origin: DVec3::from(p.vec3("origin")) - cloud.origin,
                spacing: p.f64("spacing"),
                range: SectionRange::Count(p.usize("count")),
            };
            let opts = SliceOptions {
                slab_thickness: p.f64("slab"),
                gap: p.f64("gap"),
                simplify_tolerance: p.f64("simplify"),
                resolution: p.f64("resolution"),
                min_points: p.usize("min_points"),
                fit: match p.str("fit") {
                    "approximate" => ProfileFit::Approximate { tolerance: p.f64("fit_tolerance") },
                    "interpolate" => ProfileFit::Interpolate,
                    _ => ProfileFit::None,
                },
                ..Default::default()
            };
            let sections = slice_cloud(cloud, &planes, &opts).map_err(|e| NodeError::Input(e.to_string()))?;
            let empty = sections.iter().filter(|s| s.profiles.is_empty()).count();
            if empty > 0 {
                ctx.warn(format!("{empty} of {} sections found no profile (no points in the slab?)", sections.len()));
            }
            Ok(Outputs::new().with("sections", SectionsValue(sections)))
        },
    )
}
