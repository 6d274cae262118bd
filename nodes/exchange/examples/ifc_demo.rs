//! Writes the IFC file the IfcOpenShell interop test reads and prints our numbers as JSON: per element its
//! GlobalId, class, volume, area and bounding box, and the materials and property sets we wrote.
//! Elements: a closed NURBS box wall, a closed rational NURBS column, an extruded open NURBS wall, a quad-mesh
//! statue base (survey coordinates), and an altar (IfcFurniture, triangle mesh) with a marble material,
//! property sets and a catalogue link.
//!
//! Usage: `cargo run --release -p montedoro-exchange --example ifc_demo -- OUT.ifc [--change]`
//! (`--change` alters one property value, for the clean-diff check).

use glam::DVec3;
use montedoro_exchange::ifc::{
    BimElement, BimModel, Body, CatalogueLink, IfcClass, IfcOptions, Material, PropValue,
    export_ifc,
};
use montedoro_exchange::shapes;
use montedoro_geom::Mesh;
use montedoro_nurbs::{NurbsCurve, NurbsSurface};
use std::collections::HashMap;
use std::fmt::Write as _;

/// A box `[lo, hi]` as a closed mesh of `n x n` quads per side (outward, shared vertices).
fn quad_box(lo: DVec3, hi: DVec3, n: usize) -> (Vec<DVec3>, Vec<[u32; 4]>) {
    let c = |x: bool, y: bool, z: bool| {
        DVec3::new(
            if x { hi.x } else { lo.x },
            if y { hi.y } else { lo.y },
            if z { hi.z } else { lo.z },
        )
    };
    let (f, t) = (false, true);
    let faces = [
        (c(f, f, f), c(f, t, f), c(t, f, f)),
        (c(f, f, t), c(t, f, t), c(f, t, t)),
        (c(f, f, f), c(t, f, f), c(f, f, t)),
        (c(f, t, f), c(f, t, t), c(t, t, f)),
        (c(f, f, f), c(f, f, t), c(f, t, f)),
        (c(t, f, f), c(t, t, f), c(t, f, t)),
    ];
    let mut pts = Vec::new();
    let mut index: HashMap<[u64; 3], u32> = HashMap::new();
    let mut quads = Vec::new();
    for (p00, p10, p01) in faces {
        let mut id = |a: usize, b: usize| {
            let p = p00 + (p10 - p00) * (a as f64 / n as f64) + (p01 - p00) * (b as f64 / n as f64);
            *index
                .entry([p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
                .or_insert_with(|| {
                    pts.push(p);
                    (pts.len() - 1) as u32
                })
        };
        for a in 0..n {
            for b in 0..n {
                quads.push([id(a, b), id(a + 1, b), id(a + 1, b + 1), id(a, b + 1)]);
            }
        }
    }
    (pts, quads)
}

fn limestone() -> Material {
    Material {
        name: "Limestone".into(),
        category: "stone".into(),
        colour: [0.85, 0.8, 0.7],
        young_modulus: Some(2.5e10),
        poisson_ratio: Some(0.25),
        density: Some(2300.0),
        compressive_strength: Some(4.0e7),
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let out = args.get(1).cloned().unwrap_or_else(|| "demo.ifc".into());
    let change = args.iter().any(|a| a == "--change");
    // `--polynomial`: a square pillar instead of the rational column (IfcOpenShell's rule checker cannot evaluate
    // IfcRationalBSplineSurfaceWithKnots weights: buildingSMART/validate#266).
    let polynomial = args.iter().any(|a| a == "--polynomial");

    let wall = shapes::box_patches(DVec3::new(0.0, 0.0, 0.0), DVec3::new(4.0, 0.6, 3.0), 3);
    let column = if polynomial {
        shapes::box_patches(DVec3::new(1.75, 2.75, 0.0), DVec3::new(2.25, 3.25, 3.0), 2)
    } else {
        shapes::cylinder_patches(DVec3::new(2.0, 3.0, 0.0), 0.25, 3.0)
    };
    let profile = NurbsCurve::new(
        3,
        vec![0.0, 0.0, 0.0, 0.0, 0.5, 1.0, 1.0, 1.0, 1.0],
        vec![
            DVec3::new(6.0, 0.0, 0.0),
            DVec3::new(7.0, 0.8, 0.0),
            DVec3::new(8.0, 1.6, 0.0),
            DVec3::new(8.5, 3.0, 0.0),
            DVec3::new(8.0, 4.5, 0.0),
        ],
        None,
    )?;
    let curved = NurbsSurface::extrude(&profile, DVec3::new(0.0, 0.0, 2.5))?;
    let (bp, bq) = quad_box(DVec3::new(0.0, 0.0, 0.0), DVec3::new(1.2, 0.8, 0.5), 3);
    let mut base = Mesh::from_quads(bp, &bq);
    base.origin = DVec3::new(2_500_000.0, 4_500_000.0, 120.0);
    let (ap, aq) = quad_box(DVec3::new(1.0, 5.0, 0.0), DVec3::new(2.8, 5.9, 1.1), 2);
    let tris: Vec<[u32; 3]> = aq
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    let altar_mesh = Mesh::from_triangles(ap, &tris);
    let marble = Material {
        name: "Marble".into(),
        category: "stone".into(),
        colour: [0.95, 0.93, 0.9],
        young_modulus: Some(5.0e10),
        poisson_ratio: Some(0.2),
        density: Some(2700.0),
        compressive_strength: Some(1.0e8),
    };
    let model = BimModel {
        project: "San Nicola in Montedoro".into(),
        site: "Montedoro".into(),
        building: "Chiesa di San Nicola".into(),
        storey: "Piano terra".into(),
        elements: vec![
            BimElement {
                name: "North wall".into(),
                class: IfcClass::Wall,
                predefined_type: Some("SOLIDWALL".into()),
                body: Body { surfaces: wall, mesh: None },
                material: Some(limestone()),
                psets: vec![(
                    "Pset_WallCommon".into(),
                    vec![("IsExternal".into(), PropValue::Bool(true)), ("Reference".into(), PropValue::Identifier("W-01".into()))],
                )],
                catalogue: None,
            },
            BimElement {
                name: "Column".into(),
                class: IfcClass::Column,
                predefined_type: Some("COLUMN".into()),
                body: Body { surfaces: column, mesh: None },
                material: Some(limestone()),
                psets: vec![],
                catalogue: None,
            },
            BimElement {
                name: "Apse wall".into(),
                class: IfcClass::Wall,
                predefined_type: None,
                body: Body { surfaces: vec![curved], mesh: None },
                material: None,
                psets: vec![],
                catalogue: None,
            },
            BimElement {
                name: "Statue base".into(),
                class: IfcClass::BuildingElementProxy,
                predefined_type: Some("pedestal".into()),
                body: Body { surfaces: vec![], mesh: Some(base) },
                material: None,
                psets: vec![],
                catalogue: None,
            },
            BimElement {
                name: "Altare maggiore".into(),
                class: IfcClass::Furniture,
                predefined_type: None,
                body: Body { surfaces: vec![], mesh: Some(altar_mesh) },
                material: Some(marble),
                psets: vec![(
                    "Montedoro_Heritage".into(),
                    vec![
                        ("Period".into(), PropValue::Label("XIV secolo".into())),
                        ("Description".into(), PropValue::Text(if change { "Altare restaurato".into() } else { "Altare in marmo, l'originale".into() })),
                        ("Height".into(), PropValue::Length(1.1)),
                        ("Inventory".into(), PropValue::Integer(42)),
                        ("Condition".into(), PropValue::Real(0.75)),
                    ],
                )],
                catalogue: Some(CatalogueLink {
                    url: "https://catalogo.beniculturali.it/detail/HistoricOrArtisticProperty/1800000001".into(),
                    identifier: "ICCD-1800000001".into(),
                    name: "Altare maggiore, San Nicola in Montedoro".into(),
                }),
            },
        ],
    };
    let t = std::time::Instant::now();
    let rep = export_ifc(
        std::path::Path::new(&out),
        &model,
        &IfcOptions {
            file_name: "demo.ifc".into(),
            ..Default::default()
        },
    )?;
    let secs = t.elapsed().as_secs_f64();
    let mut json = format!(
        "{{\"path\":{out:?},\"seconds\":{secs},\"entities\":{},\"elements\":[",
        rep.entities
    );
    for (i, (e, r)) in model.elements.iter().zip(&rep.elements).enumerate() {
        if i > 0 {
            json.push(',');
        }
        let vol = r.volume.map_or("null".to_string(), |v| format!("{v:?}"));
        let [lo, hi] = r.bbox;
        let _ = write!(
            json,
            "{{\"name\":{:?},\"class\":{:?},\"global_id\":{:?},\"volume\":{vol},\"area\":{:?},\"bbox\":[[{:?},{:?},{:?}],[{:?},{:?},{:?}]],\"nurbs\":{},\"fallback_triangles\":{},\"mesh_faces\":{}",
            e.name,
            e.class.entity(),
            r.global_id,
            r.area,
            lo.x,
            lo.y,
            lo.z,
            hi.x,
            hi.y,
            hi.z,
            !e.body.surfaces.is_empty(),
            r.fallback_triangles,
            r.mesh_faces
        );
        match &e.material {
            Some(m) => {
                let o = |v: Option<f64>| v.map_or("null".to_string(), |v| format!("{v:?}"));
                let _ = write!(
                    json,
                    ",\"material\":{{\"name\":{:?},\"category\":{:?},\"colour\":[{:?},{:?},{:?}],\"YoungModulus\":{},\"PoissonRatio\":{},\"MassDensity\":{},\"CompressiveStrength\":{}}}",
                    m.name,
                    m.category,
                    m.colour[0],
                    m.colour[1],
                    m.colour[2],
                    o(m.young_modulus),
                    o(m.poisson_ratio),
                    o(m.density),
                    o(m.compressive_strength)
                );
            }
            None => json.push_str(",\"material\":null"),
        }
        json.push_str(",\"psets\":{");
        for (k, (pset, props)) in e.psets.iter().enumerate() {
            if k > 0 {
                json.push(',');
            }
            let _ = write!(json, "{pset:?}:{{");
            for (j, (name, v)) in props.iter().enumerate() {
                if j > 0 {
                    json.push(',');
                }
                let val = match v {
                    PropValue::Text(s) | PropValue::Label(s) | PropValue::Identifier(s) => {
                        format!("{s:?}")
                    }
                    PropValue::Real(x)
                    | PropValue::Length(x)
                    | PropValue::Area(x)
                    | PropValue::Volume(x)
                    | PropValue::Pressure(x) => format!("{x:?}"),
                    PropValue::Integer(x) => format!("{x}"),
                    PropValue::Bool(b) => format!("{b}"),
                };
                let _ = write!(json, "{name:?}:{val}");
            }
            json.push('}');
        }
        json.push('}');
        match &e.catalogue {
            Some(c) => {
                let _ = write!(
                    json,
                    ",\"catalogue\":{{\"url\":{:?},\"identifier\":{:?},\"name\":{:?}}}",
                    c.url, c.identifier, c.name
                );
            }
            None => json.push_str(",\"catalogue\":null"),
        }
        json.push('}');
    }
    json.push_str("]}");
    println!("{json}");
    Ok(())
}
