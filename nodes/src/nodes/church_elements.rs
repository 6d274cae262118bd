//! Church element nodes: walls from horizontal sections, roof pitches from vertical sections,
//! an arch from one section, and a box (altar, plinth) from the points in a region — each the
//! parametric version of what a heritage modeller traces by hand in Rhino.

use crate::bim_values::{SURFACE, SurfaceValue};
use crate::values::{CloudValue, POINT_CLOUD};
use montedoro_bim::church_model::{
    ArchOptions, BimElementGeometry, BoxOptions, RoofOptions, SlabOptions, WallOptions,
    arch_from_section, box_from_region, roof_from_sections, slab_from_region, walls_from_sections,
};
use montedoro_bim::slice::{SectionAxis, SectionPlanes, SectionRange};
use montedoro_engine::builtin::FnNode;
use montedoro_engine::{NodeError, NodeSpec, NodeType, Outputs, ParamSpec};
use montedoro_geom::{Aabb, DVec3, Plane};
use std::sync::Arc;

/// An element's geometry as a surface value; its closed mesh carries the planar caps the NURBS
/// side faces lack, so `closed` (NURBS alone bound a solid) is false.
fn value(g: BimElementGeometry) -> SurfaceValue {
    SurfaceValue {
        surfaces: g.surfaces,
        mesh: g.mesh,
        closed: false,
    }
}

/// WallsFromSections.
pub fn walls_node() -> Arc<dyn NodeType> {
    FnNode::new(
        NodeSpec::new("WallsFromSections", 2)
            .name("Walls from sections")
            .category("BIM")
            .doc("Finds the walls of a hall from horizontal sections at a few heights: each wall's inner and outer faces as parallel profile pairs (its thickness), refined from the points, with its top outline and openings (doors, windows, rose) cut through; closed solids with NURBS side faces. A single hall gives four walls, output by side.")
            .input("cloud", POINT_CLOUD, "The survey cloud (local coordinates of a building near the origin).")
            .param(ParamSpec::floats("heights", &[1.2, 1.8], None, "Heights of the horizontal sections, metres (between floor and eaves). Default 1.2, 1.8."))
            .param(ParamSpec::float("slab", 0.06, 0.001, 1.0, "Slab thickness of the sections, metres. Default 0.06."))
            .param(ParamSpec::float("gap", 0.2, 0.01, 5.0, "Largest gap bridged inside a profile, metres. Default 0.2."))
            .param(ParamSpec::float("min_thickness", 0.2, 0.01, 5.0, "Thinnest wall, metres. Default 0.2."))
            .param(ParamSpec::float("max_thickness", 1.5, 0.02, 10.0, "Thickest wall, metres. Default 1.5."))
            .param(ParamSpec::float("split_height", 0.0, 0.0, 1e4, "Walls rising above this height are split there; the part above (a bell gable on the façade) comes out of `upper`. 0 (default) splits nothing."))
            .output("xmin", SURFACE, "The wall with the smallest x (the façade of the synthetic church).")
            .output("xmax", SURFACE, "The wall with the largest x (the apse wall).")
            .output("ymin", SURFACE, "The wall with the smallest y (south).")
            .output("ymax", SURFACE, "The wall with the largest y (north).")
            .output("upper", SURFACE, "The part above `split_height` of the wall that rises highest (the bell gable); empty when nothing is split."),
        |_, i, p| {
            let cloud = &i.get::<CloudValue>("cloud")?.0;
            let mut o = WallOptions { heights: p.floats("heights"), min_thickness: p.f64("min_thickness"), max_thickness: p.f64("max_thickness"), ..Default::default() };
            o.slice.slab_thickness = p.f64("slab");
            o.slice.gap = p.f64("gap");
            o.split_height = (p.f64("split_height") > 0.0).then(|| p.f64("split_height"));
            let all = walls_from_sections(cloud, &o).map_err(|e| NodeError::Input(e.to_string()))?;
            let (uppers, walls): (Vec<_>, Vec<_>) = all.into_iter().partition(|w| w.name.ends_with("_upper"));
            if o.split_height.is_some() && uppers.is_empty() {
                return Err(NodeError::Input(format!("no wall rises above split_height {} m", p.f64("split_height"))));
            }
            let upper = uppers
                .into_iter()
                .max_by(|a, b| a.mesh.bbox().max.z.total_cmp(&b.mesh.bbox().max.z))
                .map(value)
                .unwrap_or(SurfaceValue { surfaces: Vec::new(), mesh: montedoro_geom::Mesh::default(), closed: false });
            if walls.len() < 4 {
                return Err(NodeError::Input(format!("found {} walls; a hall needs 4 (check the section heights and slab)", walls.len())));
            }
            let centre = |w: &BimElementGeometry| w.mesh.bbox().center();
            let pick = |key: &dyn Fn(DVec3) -> f64| -> SurfaceValue {
                let best = walls.iter().min_by(|a, b| key(centre(a)).total_cmp(&key(centre(b))));
                value(best.cloned().unwrap_or_else(|| walls[0].clone()))
            };
            Ok(Outputs::new()
                .with("xmin", pick(&|c| c.x))
                .with("xmax", pick(&|c| -c.x))
                .with("ymin", pick(&|c| c.y))
                .with("ymax", pick(&|c| -c.y))
                .with("upper", upper))
        },
    )
}

/// RoofFromSections.
pub fn roof_node() -> Arc<dyn NodeType> {
    FnNode::new(
        NodeSpec::new("RoofFromSections", 1)
            .name("Roof from sections")
            .category("BIM")
            .doc("Vertical sections across the ridge → the two pitches of a gabled roof as closed slabs (the thickness is a parameter: ground scanners do not see the roof top).")
            .input("cloud", POINT_CLOUD, "The survey cloud.")
            .param(ParamSpec::floats("origin", &[0.5, 0.0, 0.0], Some(3), "A point on the first section plane (planes normal to x, across a ridge along x). Default (0.5, 0, 0)."))
            .param(ParamSpec::float("spacing", 1.0, 0.01, 100.0, "Distance between sections, metres. Default 1."))
            .param(ParamSpec::int("count", 5, 2, 1000, "Number of sections. Default 5."))
            .param(ParamSpec::float("min_height", 4.1, -1e4, 1e4, "Points below this height are not roof, metres. Default 4.1 (just under the eaves of the synthetic church)."))
            .output("pitch_a", SURFACE, "The first pitch (south, smaller y).")
            .output("pitch_b", SURFACE, "The second pitch (north, larger y)."),
        |_, i, p| {
            let cloud = &i.get::<CloudValue>("cloud")?.0;
            let o = RoofOptions {
                planes: SectionPlanes::Family { axis: SectionAxis::X, origin: DVec3::from(p.vec3("origin")), spacing: p.f64("spacing"), range: SectionRange::Count(p.usize("count")) },
                min_height: p.f64("min_height"),
                ..Default::default()
            };
            let mut roof = roof_from_sections(cloud, &o).map_err(|e| NodeError::Input(e.to_string()))?;
            if roof.len() != 2 {
                return Err(NodeError::Input(format!("found {} roof pitches; a gabled roof has 2", roof.len())));
            }
            roof.sort_by(|a, b| a.mesh.bbox().center().y.total_cmp(&b.mesh.bbox().center().y));
            let b = roof.pop().map(value);
            let a = roof.pop().map(value);
            match (a, b) {
                (Some(a), Some(b)) => Ok(Outputs::new().with("pitch_a", a).with("pitch_b", b)),
                _ => Err(NodeError::Failed("roof pitches lost".into())),
            }
        },
    )
}

/// ArchFromSection.
pub fn arch_node() -> Arc<dyn NodeType> {
    FnNode::new(
        NodeSpec::new("ArchFromSection", 1)
            .name("Arch from section")
            .category("BIM")
            .doc("A section in the plane of an arch (e.g. a portal's archivolt) → its intrados fitted as a NURBS curve, the hidden half mirrored, extruded through the arch's depth into a closed solid.")
            .input("cloud", POINT_CLOUD, "The survey cloud.")
            .param(ParamSpec::floats("origin", &[-0.675, 0.0, 0.0], Some(3), "A point on the arch's section plane. Default (−0.675, 0, 0): the archivolt of the synthetic church's portal."))
            .param(ParamSpec::floats("normal", &[1.0, 0.0, 0.0], Some(3), "Normal of the section plane. Default +X."))
            .param(ParamSpec::float("depth", 0.15, 0.001, 10.0, "Depth of the arch along the normal, metres (centred on the plane). Default 0.15."))
            .param(ParamSpec::float("min_height", 1.0, -1e4, 1e4, "Points below this height are ignored, metres. Default 1."))
            .output("arch", SURFACE, "The arch solid."),
        |_, i, p| {
            let cloud = &i.get::<CloudValue>("cloud")?.0;
            let plane = Plane::new(DVec3::from(p.vec3("origin")), DVec3::from(p.vec3("normal"))).ok_or_else(|| NodeError::Input("the normal is zero".into()))?;
            let d = p.f64("depth");
            let o = ArchOptions { depth: (-0.5 * d, 0.5 * d), min_height: p.f64("min_height"), ..ArchOptions::new(plane) };
            let g = arch_from_section(cloud, &o).map_err(|e| NodeError::Input(e.to_string()))?;
            Ok(Outputs::new().with("arch", value(g)))
        },
    )
}

/// BoxFromRegion.
pub fn box_node() -> Arc<dyn NodeType> {
    FnNode::new(
        NodeSpec::new("BoxFromRegion", 1)
            .name("Box from region")
            .category("BIM")
            .doc("The box (altar, plinth, block) fitted to the points inside a region drawn around the object, standing on the floor; extents trimmed against outliers.")
            .input("cloud", POINT_CLOUD, "The survey cloud.")
            .param(ParamSpec::floats("min", &[4.35, 1.4, -0.1], Some(3), "Region corner with the smallest coordinates. Default around the synthetic church's altar."))
            .param(ParamSpec::floats("max", &[5.85, 3.8, 1.3], Some(3), "Region corner with the largest coordinates."))
            .param(ParamSpec::float("floor_clearance", 0.05, 0.0, 1.0, "Points less than this above the lowest are floor, metres. Default 0.05."))
            .output("box", SURFACE, "The box solid."),
        |ctx, i, p| {
            let cloud = &i.get::<CloudValue>("cloud")?.0;
            let region = Aabb::new(DVec3::from(p.vec3("min")), DVec3::from(p.vec3("max")));
            let o = BoxOptions { floor_clearance: p.f64("floor_clearance"), name: ctx.node_id().to_string(), ..BoxOptions::new(region) };
            let g = box_from_region(cloud, &o).map_err(|e| NodeError::Input(e.to_string()))?;
            Ok(Outputs::new().with("box", value(g)))
        },
    )
}

/// SlabFromRegion.
pub fn slab_node() -> Arc<dyn NodeType> {
    FnNode::new(
        NodeSpec::new("SlabFromRegion", 1)
            .name("Slab from region")
            .category("BIM")
            .doc("A horizontal slab (floor, platform) from its top-surface points inside a region: top at their median height, extent their trimmed range, and a thickness below (scanners only see the top).")
            .input("cloud", POINT_CLOUD, "The survey cloud.")
            .param(ParamSpec::floats("min", &[0.0, 0.0, -0.15], Some(3), "Region corner with the smallest coordinates. Default: the synthetic church's hall floor."))
            .param(ParamSpec::floats("max", &[5.95, 5.2, 0.05], Some(3), "Region corner with the largest coordinates."))
            .param(ParamSpec::float("thickness", 0.2, 0.001, 10.0, "Slab thickness below the seen top, metres. Default 0.2."))
            .output("slab", SURFACE, "The slab solid."),
        |_, i, p| {
            let cloud = &i.get::<CloudValue>("cloud")?.0;
            let region = Aabb::new(DVec3::from(p.vec3("min")), DVec3::from(p.vec3("max")));
            let g = slab_from_region(cloud, &SlabOptions { thickness: p.f64("thickness"), ..SlabOptions::new(region) }).map_err(|e| NodeError::Input(e.to_string()))?;
            Ok(Outputs::new().with("slab", value(g)))
        },
    )
}
