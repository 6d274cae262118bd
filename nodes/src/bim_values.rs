//! BIM values: NURBS surfaces with their tessellation, and building elements (geometry + BIM
//! class + material + properties + catalogue link), with canonical encodings for the cache.

use montedoro_engine::{DataType, Value, ValueCodec, ValueRef};
use montedoro_exchange::ifc::{BimElement, Body, CatalogueLink, IfcClass, Material, PropValue};
use montedoro_geom::codec::{DecodeError, Decoder, Encoder, decode_mesh, encode_mesh};
use montedoro_geom::{DVec3, Mesh};
use montedoro_nurbs::NurbsSurface;
use std::any::Any;
use std::borrow::Cow;
use std::sync::Arc;

/// NURBS surfaces with a tessellated mesh (for preview, C2M and fallback export).
pub const SURFACE: DataType = DataType("Surface");
/// A building element ready for export.
pub const ELEMENT: DataType = DataType("Element");

/// A set of NURBS surfaces (one object) and its tessellation.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceValue {
    /// The surfaces.
    pub surfaces: Vec<NurbsSurface>,
    /// Their tessellation (absolute = origin + positions).
    pub mesh: Mesh,
    /// Whether the surfaces bound a closed solid.
    pub closed: bool,
}

/// A building element.
#[derive(Debug, Clone, PartialEq)]
pub struct ElementValue(pub BimElement);

/// Every IFC class name accepted in graph files, in menu order.
pub const CLASS_NAMES: &[&str] = &[
    "IfcWall",
    "IfcColumn",
    "IfcSlab",
    "IfcRoof",
    "IfcBeam",
    "IfcDoor",
    "IfcWindow",
    "IfcCovering",
    "IfcFurniture",
    "IfcBuildingElementProxy",
    "IfcStair",
    "IfcRailing",
    "IfcMember",
    "IfcPlate",
];

const CLASSES: &[IfcClass] = &[
    IfcClass::Wall,
    IfcClass::Column,
    IfcClass::Slab,
    IfcClass::Roof,
    IfcClass::Beam,
    IfcClass::Door,
    IfcClass::Window,
    IfcClass::Covering,
    IfcClass::Furniture,
    IfcClass::BuildingElementProxy,
    IfcClass::Stair,
    IfcClass::Railing,
    IfcClass::Member,
    IfcClass::Plate,
];

/// The class for a name of [`CLASS_NAMES`].
pub fn class_by_name(name: &str) -> Option<IfcClass> {
    CLASS_NAMES
        .iter()
        .position(|n| *n == name)
        .map(|i| CLASSES[i])
}

fn class_index(c: IfcClass) -> u8 {
    CLASSES.iter().position(|k| *k == c).unwrap_or(0) as u8
}

/// Appends the canonical bytes of a surface.
pub fn encode_surface(e: &mut Encoder, s: &NurbsSurface) {
    e.u32(s.degree_u() as u32);
    e.u32(s.degree_v() as u32);
    e.u64(s.count_u() as u64);
    e.u64(s.count_v() as u64);
    for k in [s.knots_u(), s.knots_v()] {
        e.u64(k.len() as u64);
        for x in k {
            e.f64(*x);
        }
    }
    e.vec3s(s.control_points());
    match s.weights() {
        None => e.u8(0),
        Some(w) => {
            e.u8(1);
            e.u64(w.len() as u64);
            for x in w {
                e.f64(*x);
            }
        }
    }
}

/// Reads a surface written by [`encode_surface`].
pub fn decode_surface(d: &mut Decoder<'_>) -> Result<NurbsSurface, DecodeError> {
    let (pu, pv) = (d.u32()? as usize, d.u32()? as usize);
    let (nu, nv) = (d.u64()? as usize, d.u64()? as usize);
    let floats = |d: &mut Decoder<'_>| -> Result<Vec<f64>, DecodeError> {
        let n = d.len(8)?;
        (0..n).map(|_| d.f64()).collect()
    };
    let ku = floats(d)?;
    let kv = floats(d)?;
    let cps: Vec<DVec3> = d.vec3s()?;
    let w = match d.u8()? {
        0 => None,
        _ => Some(floats(d)?),
    };
    NurbsSurface::new(pu, pv, ku, kv, cps, nu, nv, w)
        .map_err(|_| DecodeError::Invalid("not a valid NURBS surface"))
}

fn encode_bytes_of_mesh(e: &mut Encoder, m: &Mesh) {
    let b = encode_mesh(m);
    e.u64(b.len() as u64);
    e.out.extend_from_slice(&b);
}

fn decode_bytes_of_mesh(d: &mut Decoder<'_>) -> Result<Mesh, DecodeError> {
    let n = d.len(1)?;
    let mut buf = Vec::with_capacity(n);
    for _ in 0..n {
        buf.push(d.u8()?);
    }
    decode_mesh(&buf)
}

impl Value for SurfaceValue {
    fn data_type(&self) -> DataType {
        SURFACE
    }
    fn encode(&self) -> Cow<'_, [u8]> {
        let mut e = Encoder::default();
        e.out.extend_from_slice(b"MDSURF01");
        e.u8(self.closed as u8);
        e.u64(self.surfaces.len() as u64);
        for s in &self.surfaces {
            encode_surface(&mut e, s);
        }
        encode_bytes_of_mesh(&mut e, &self.mesh);
        Cow::Owned(e.out)
    }
    fn summary(&self) -> serde_json::Value {
        let cps: usize = self.surfaces.iter().map(|s| s.control_points().len()).sum();
        serde_json::json!({ "surfaces": self.surfaces.len(), "control_points": cps, "closed": self.closed, "mesh_faces": self.mesh.face_count() })
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
}

fn decode_surface_value(b: &[u8]) -> Result<ValueRef, String> {
    let mut d = Decoder::new(b);
    let run = |d: &mut Decoder<'_>| -> Result<SurfaceValue, DecodeError> {
        for &c in b"MDSURF01" {
            if d.u8()? != c {
                return Err(DecodeError::BadTag {
                    expected: "surface",
                });
            }
        }
        let closed = d.u8()? != 0;
        let n = d.len(8)?;
        let surfaces = (0..n)
            .map(|_| decode_surface(d))
            .collect::<Result<_, _>>()?;
        let mesh = decode_bytes_of_mesh(d)?;
        Ok(SurfaceValue {
            surfaces,
            mesh,
            closed,
        })
    };
    run(&mut d)
        .map(|v| Arc::new(v) as ValueRef)
        .map_err(|e| e.to_string())
}

fn opt_f64(e: &mut Encoder, v: Option<f64>) {
    match v {
        None => e.u8(0),
        Some(x) => {
            e.u8(1);
            e.f64(x);
        }
    }
}

fn read_opt_f64(d: &mut Decoder<'_>) -> Result<Option<f64>, DecodeError> {
    Ok(if d.u8()? == 0 { None } else { Some(d.f64()?) })
}

fn opt_str(e: &mut Encoder, v: &Option<String>) {
    match v {
        None => e.u8(0),
        Some(s) => {
            e.u8(1);
            e.str(s);
        }
    }
}

fn read_opt_str(d: &mut Decoder<'_>) -> Result<Option<String>, DecodeError> {
    Ok(if d.u8()? == 0 { None } else { Some(d.str()?) })
}

impl Value for ElementValue {
    fn data_type(&self) -> DataType {
        ELEMENT
    }
    fn encode(&self) -> Cow<'_, [u8]> {
        let el = &self.0;
        let mut e = Encoder::default();
        e.out.extend_from_slice(b"MDELEM01");
        e.str(&el.name);
        e.u8(class_index(el.class));
        opt_str(&mut e, &el.predefined_type);
        e.u64(el.body.surfaces.len() as u64);
        for s in &el.body.surfaces {
            encode_surface(&mut e, s);
        }
        match &el.body.mesh {
            None => e.u8(0),
            Some(m) => {
                e.u8(1);
                encode_bytes_of_mesh(&mut e, m);
            }
        }
        match &el.material {
            None => e.u8(0),
            Some(m) => {
                e.u8(1);
                e.str(&m.name);
                e.str(&m.category);
                for c in m.colour {
                    e.f64(c);
                }
                for v in [
                    m.young_modulus,
                    m.poisson_ratio,
                    m.density,
                    m.compressive_strength,
                ] {
                    opt_f64(&mut e, v);
                }
            }
        }
        e.u64(el.psets.len() as u64);
        for (name, props) in &el.psets {
            e.str(name);
            e.u64(props.len() as u64);
            for (k, v) in props {
                e.str(k);
                match v {
                    PropValue::Text(s) => {
                        e.u8(0);
                        e.str(s);
                    }
                    PropValue::Label(s) => {
                        e.u8(1);
                        e.str(s);
                    }
                    PropValue::Identifier(s) => {
                        e.u8(2);
                        e.str(s);
                    }
                    PropValue::Real(x) => {
                        e.u8(3);
                        e.f64(*x);
                    }
                    PropValue::Integer(i) => {
                        e.u8(4);
                        e.u64(*i as u64);
                    }
                    PropValue::Bool(b) => {
                        e.u8(5);
                        e.u8(*b as u8);
                    }
                    PropValue::Length(x) => {
                        e.u8(6);
                        e.f64(*x);
                    }
                    PropValue::Area(x) => {
                        e.u8(7);
                        e.f64(*x);
                    }
                    PropValue::Volume(x) => {
                        e.u8(8);
                        e.f64(*x);
                    }
                    PropValue::Pressure(x) => {
                        e.u8(9);
                        e.f64(*x);
                    }
                }
            }
        }
        match &el.catalogue {
            None => e.u8(0),
            Some(c) => {
                e.u8(1);
                e.str(&c.url);
                e.str(&c.identifier);
                e.str(&c.name);
            }
        }
        Cow::Owned(e.out)
    }
    fn summary(&self) -> serde_json::Value {
        let el = &self.0;
        serde_json::json!({
            "name": el.name, "class": CLASS_NAMES[class_index(el.class) as usize],
            "surfaces": el.body.surfaces.len(),
            "mesh_faces": el.body.mesh.as_ref().map_or(0, |m| m.face_count()),
            "material": el.material.as_ref().map(|m| m.name.clone()),
        })
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
}

fn decode_element(b: &[u8]) -> Result<ValueRef, String> {
    let run = |d: &mut Decoder<'_>| -> Result<BimElement, DecodeError> {
        for &c in b"MDELEM01" {
            if d.u8()? != c {
                return Err(DecodeError::BadTag {
                    expected: "element",
                });
            }
        }
        let name = d.str()?;
        let class = *CLASSES
            .get(d.u8()? as usize)
            .ok_or(DecodeError::Invalid("class"))?;
        let predefined_type = read_opt_str(d)?;
        let n = d.len(8)?;
        let surfaces = (0..n)
            .map(|_| decode_surface(d))
            .collect::<Result<_, _>>()?;
        let mesh = if d.u8()? == 0 {
            None
        } else {
            Some(decode_bytes_of_mesh(d)?)
        };
        let material = if d.u8()? == 0 {
            None
        } else {
            let name = d.str()?;
            let category = d.str()?;
            let colour = [d.f64()?, d.f64()?, d.f64()?];
            Some(Material {
                name,
                category,
                colour,
                young_modulus: read_opt_f64(d)?,
                poisson_ratio: read_opt_f64(d)?,
                density: read_opt_f64(d)?,
                compressive_strength: read_opt_f64(d)?,
            })
        };
        let np = d.len(8)?;
        let mut psets = Vec::with_capacity(np);
        for _ in 0..np {
            let pname = d.str()?;
            let nprops = d.len(9)?;
            let mut props = Vec::with_capacity(nprops);
            for _ in 0..nprops {
                let k = d.str()?;
                let v = match d.u8()? {
                    0 => PropValue::Text(d.str()?),
                    1 => PropValue::Label(d.str()?),
                    2 => PropValue::Identifier(d.str()?),
                    3 => PropValue::Real(d.f64()?),
                    4 => PropValue::Integer(d.u64()? as i64),
                    5 => PropValue::Bool(d.u8()? != 0),
                    6 => PropValue::Length(d.f64()?),
                    7 => PropValue::Area(d.f64()?),
                    8 => PropValue::Volume(d.f64()?),
                    9 => PropValue::Pressure(d.f64()?),
                    _ => return Err(DecodeError::Invalid("property kind")),
                };
                props.push((k, v));
            }
            psets.push((pname, props));
        }
        let catalogue = if d.u8()? == 0 {
            None
        } else {
            Some(CatalogueLink {
                url: d.str()?,
                identifier: d.str()?,
                name: d.str()?,
            })
        };
        if !d.is_done() {
            return Err(DecodeError::Invalid("trailing bytes"));
        }
        Ok(BimElement {
            name,
            class,
            predefined_type,
            body: Body { surfaces, mesh },
            material,
            psets,
            catalogue,
        })
    };
    run(&mut Decoder::new(b))
        .map(|e| Arc::new(ElementValue(e)) as ValueRef)
        .map_err(|e| e.to_string())
}

/// Decoders of the BIM value types.
pub fn codecs() -> Vec<ValueCodec> {
    vec![
        ValueCodec {
            data_type: SURFACE,
            decode: decode_surface_value,
        },
        ValueCodec {
            data_type: ELEMENT,
            decode: decode_element,
        },
    ]
}
