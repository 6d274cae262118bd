//! AssignMaterial: geometry → a building element with a BIM class, a material with mechanical
//! properties, free property sets and a link to a heritage catalogue record.

use crate::bim_values::{CLASS_NAMES, ELEMENT, ElementValue, SURFACE, SurfaceValue, class_by_name};
use crate::values::{MESH, MeshValue};
use montedoro_engine::builtin::FnNode;
use montedoro_engine::{NodeError, NodeSpec, NodeType, Outputs, ParamSpec, Params};
use montedoro_exchange::ifc::{BimElement, Body, CatalogueLink, Material, PropValue};
use std::sync::Arc;

/// A material preset: (name, category, colour, E [Pa], ν, ρ [kg/m³], fc [Pa]).
type Preset = (&'static str, &'static str, [f64; 3], f64, f64, f64, f64);

/// Property sets as written in IFC: (set name, [(property, value)]).
pub type PropertySets = Vec<(String, Vec<(String, PropValue)>)>;

/// Typical values for heritage materials; every one can be overridden by the node's parameters.
const PRESETS: &[Preset] = &[
    (
        "limestone",
        "stone",
        [0.85, 0.80, 0.68],
        25e9,
        0.25,
        2400.0,
        50e6,
    ),
    (
        "plaster",
        "plaster",
        [0.93, 0.90, 0.85],
        5e9,
        0.2,
        1600.0,
        3e6,
    ),
    (
        "marble",
        "stone",
        [0.95, 0.95, 0.92],
        50e9,
        0.27,
        2700.0,
        100e6,
    ),
    (
        "brick",
        "masonry",
        [0.70, 0.35, 0.25],
        5e9,
        0.2,
        1800.0,
        10e6,
    ),
    (
        "bronze",
        "metal",
        [0.55, 0.40, 0.20],
        110e9,
        0.34,
        8800.0,
        250e6,
    ),
    ("timber", "wood", [0.60, 0.45, 0.30], 11e9, 0.3, 500.0, 25e6),
    ("custom", "", [0.7, 0.7, 0.7], 0.0, -1.0, 0.0, 0.0),
];

/// Parses `Pset_A.Prop=value; Pset_B.Other=3.5` into property sets (numbers become reals,
/// true/false booleans, the rest text), in written order.
pub fn parse_psets(text: &str) -> Result<PropertySets, NodeError> {
    let mut out: PropertySets = Vec::new();
    for item in text.split(';').map(str::trim).filter(|s| !s.is_empty()) {
        let (lhs, value) = item.split_once('=').ok_or_else(|| {
            NodeError::Input(format!("property `{item}`: expected Pset.Name=value"))
        })?;
        let (pset, prop) = lhs.trim().split_once('.').ok_or_else(|| {
            NodeError::Input(format!("property `{item}`: expected Pset.Name=value"))
        })?;
        let value = value.trim();
        let v = match value {
            "true" => PropValue::Bool(true),
            "false" => PropValue::Bool(false),
            v => match v.parse::<f64>() {
                Ok(x) if x.is_finite() => PropValue::Real(x),
                _ => PropValue::Text(v.trim_matches('"').to_string()),
            },
        };
        match out.iter_mut().find(|(n, _)| n == pset) {
            Some((_, props)) => props.push((prop.trim().to_string(), v)),
            None => out.push((pset.trim().to_string(), vec![(prop.trim().to_string(), v)])),
        }
    }
    Ok(out)
}

fn material(p: &Params) -> Option<Material> {
    let preset = p.str("material");
    if preset == "none" {
        return None;
    }
    let &(name, category, colour, e, nu, rho, fc) = PRESETS
        .iter()
        .find(|m| m.0 == preset)
        .unwrap_or(&PRESETS[0]);
    let pick = |param: &str, preset: f64| {
        let v = p.f64(param);
        if v > 0.0 {
            Some(v)
        } else if preset > 0.0 {
            Some(preset)
        } else {
            None
        }
    };
    let colour_param = p.floats("colour");
    Some(Material {
        name: if p.str("material_name").is_empty() {
            name.to_string()
        } else {
            p.str("material_name").to_string()
        },
        category: category.to_string(),
        colour: if colour_param.len() == 3 {
            [colour_param[0], colour_param[1], colour_param[2]]
        } else {
            colour
        },
        young_modulus: pick("young_modulus", e),
        poisson_ratio: if p.f64("poisson_ratio") >= 0.0 {
            Some(p.f64("poisson_ratio"))
        } else if nu >= 0.0 {
            Some(nu)
        } else {
            None
        },
        density: pick("density", rho),
        compressive_strength: pick("compressive_strength", fc),
    })
}

/// The node type.
pub fn node() -> Arc<dyn NodeType> {
    let mut presets: Vec<&'static str> = PRESETS.iter().map(|m| m.0).collect();
    presets.push("none");
    let presets: &'static [&'static str] = Box::leak(presets.into_boxed_slice());
    FnNode::new(
        NodeSpec::new("AssignMaterial", 1)
            .name("Assign material")
            .category("BIM")
            .doc("Makes a building element: geometry (NURBS surfaces with their tessellation, and/or a mesh) with a BIM class, a name, a material with mechanical properties (Pset_MaterialMechanical, Pset_MaterialCommon), free property sets and a link to a heritage catalogue record.")
            .optional_input("surface", SURFACE, "NURBS geometry (with its tessellation as fallback).")
            .optional_input("mesh", MESH, "Mesh geometry (quads stay quads in IFC). Used when no surface is connected, or in addition.")
            .param(ParamSpec::text("name", "", "Element name; empty (default) uses the node id."))
            .param(ParamSpec::choice("class", CLASS_NAMES, "IfcBuildingElementProxy", "BIM class. Default IfcBuildingElementProxy; IfcCovering for plaster with frescoes."))
            .param(ParamSpec::text("predefined_type", "", "IFC predefined type (e.g. SOLIDWALL, GABLE_ROOF, ARCH?); empty for none. Unknown values are written as USERDEFINED."))
            .param(ParamSpec::choice("material", presets, "limestone", "Material preset: typical E, ν, ρ, fc and colour. `custom` takes only the values given; `none` assigns no material. Default limestone."))
            .param(ParamSpec::text("material_name", "", "Material name; empty (default) uses the preset's."))
            .param(ParamSpec::float("young_modulus", 0.0, 0.0, 1e13, "Young's modulus, Pa; 0 (default) keeps the preset's."))
            .param(ParamSpec::float("poisson_ratio", -1.0, -1.0, 0.5, "Poisson ratio; −1 (default) keeps the preset's."))
            .param(ParamSpec::float("density", 0.0, 0.0, 1e5, "Mass density, kg/m³; 0 (default) keeps the preset's."))
            .param(ParamSpec::float("compressive_strength", 0.0, 0.0, 1e10, "Compressive strength, Pa; 0 (default) keeps the preset's."))
            .param(ParamSpec::floats("colour", &[], None, "RGB colour, three values in 0–1; empty (default) keeps the preset's."))
            .param(ParamSpec::text("properties", "", "Free properties: `Pset_Name.Prop=value; …` (numbers become reals, true/false booleans, the rest text). Default none."))
            .param(ParamSpec::text("catalogue_url", "", "URL of the heritage catalogue record (e.g. the regional cultural heritage catalogue). Default none."))
            .param(ParamSpec::text("catalogue_id", "", "Identifier of the catalogue record. Default none."))
            .param(ParamSpec::text("catalogue_name", "", "Name of the catalogue or record. Default none."))
            .output("element", ELEMENT, "The building element."),
        |ctx, i, p| {
            let surface = i.opt::<SurfaceValue>("surface")?;
            let mesh = i.opt::<MeshValue>("mesh")?;
            if surface.is_none() && mesh.is_none() {
                return Err(NodeError::Input("connect a `surface` or a `mesh`".into()));
            }
            let class = class_by_name(p.str("class")).ok_or_else(|| NodeError::Input(format!("unknown class {}", p.str("class"))))?;
            let body = Body {
                surfaces: surface.map(|s| s.surfaces.clone()).unwrap_or_default(),
                // A surface whose NURBS do not close a solid (planar caps, open lofts) brings its
                // tessellation along, so the element's solid is complete in the export.
                mesh: mesh.map(|m| m.0.clone()).or_else(|| surface.filter(|s| s.surfaces.is_empty() || !s.closed).map(|s| s.mesh.clone())),
            };
            let (url, id, cname) = (p.str("catalogue_url"), p.str("catalogue_id"), p.str("catalogue_name"));
            let catalogue = (!url.is_empty() || !id.is_empty())
                .then(|| CatalogueLink { url: url.to_string(), identifier: id.to_string(), name: cname.to_string() });
            let colour = p.floats("colour");
            if !colour.is_empty() && (colour.len() != 3 || colour.iter().any(|c| !(0.0..=1.0).contains(c))) {
                return Err(NodeError::Input("`colour` takes three values between 0 and 1".into()));
            }
            let el = BimElement {
                name: if p.str("name").is_empty() { ctx.node_id().to_string() } else { p.str("name").to_string() },
                class,
                predefined_type: (!p.str("predefined_type").is_empty()).then(|| p.str("predefined_type").to_string()),
                body,
                material: material(p),
                psets: parse_psets(p.str("properties"))?,
                catalogue,
            };
            Ok(Outputs::new().with("element", ElementValue(el)))
        },
    )
}
