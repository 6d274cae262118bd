//! Section values: the profiles a Slice node cut from a cloud, with a canonical encoding.

use montedoro_bim::geom2d::Rect2;
use montedoro_bim::slice::{Profile, Section};
use montedoro_engine::{DataType, Value, ValueCodec, ValueRef};
use montedoro_geom::codec::{DecodeError, Decoder, Encoder};
use montedoro_geom::{DVec2, Plane, Polyline};
use montedoro_nurbs::NurbsCurve;
use std::any::Any;
use std::borrow::Cow;
use std::sync::Arc;

/// Sections with their ordered profiles.
pub const SECTIONS: DataType = DataType("Sections");

/// The sections of a cloud, in plane order.
#[derive(Debug, Clone, PartialEq)]
pub struct SectionsValue(pub Vec<Section>);

fn plane(e: &mut Encoder, p: &Plane) {
    for v in [p.origin, p.normal, p.u, p.v] {
        e.vec3(v);
    }
}

fn read_plane(d: &mut Decoder<'_>) -> Result<Plane, DecodeError> {
    Ok(Plane {
        origin: d.vec3()?,
        normal: d.vec3()?,
        u: d.vec3()?,
        v: d.vec3()?,
    })
}

fn vec2s(e: &mut Encoder, v: &[DVec2]) {
    e.u64(v.len() as u64);
    for p in v {
        e.f64(p.x);
        e.f64(p.y);
    }
}

fn read_vec2s(d: &mut Decoder<'_>) -> Result<Vec<DVec2>, DecodeError> {
    let n = d.len(16)?;
    (0..n).map(|_| Ok(DVec2::new(d.f64()?, d.f64()?))).collect()
}

fn floats(e: &mut Encoder, v: &[f64]) {
    e.u64(v.len() as u64);
    for x in v {
        e.f64(*x);
    }
}

fn read_floats(d: &mut Decoder<'_>) -> Result<Vec<f64>, DecodeError> {
    let n = d.len(8)?;
    (0..n).map(|_| d.f64()).collect()
}

fn curve(e: &mut Encoder, c: &NurbsCurve) {
    e.u32(c.degree() as u32);
    floats(e, c.knots());
    e.vec3s(c.control_points());
    match c.weights() {
        None => e.u8(0),
        Some(w) => {
            e.u8(1);
            floats(e, w);
        }
    }
}

fn read_curve(d: &mut Decoder<'_>) -> Result<NurbsCurve, DecodeError> {
    let p = d.u32()? as usize;
    let k = read_floats(d)?;
    let cps = d.vec3s()?;
    let w = if d.u8()? == 0 {
        None
    } else {
        Some(read_floats(d)?)
    };
    NurbsCurve::new(p, k, cps, w).map_err(|_| DecodeError::Invalid("not a valid NURBS curve"))
}

impl Value for SectionsValue {
    fn data_type(&self) -> DataType {
        SECTIONS
    }
    fn encode(&self) -> Cow<'_, [u8]> {
        let mut e = Encoder::default();
        e.out.extend_from_slice(b"MDSECT01");
        e.u64(self.0.len() as u64);
        for s in &self.0 {
            plane(&mut e, &s.plane);
            e.u64(s.index as u64);
            e.u64(s.slab_points as u64);
            e.u64(s.rejected_points as u64);
            e.u64(s.profiles.len() as u64);
            for p in &s.profiles {
                plane(&mut e, &p.plane);
                e.vec3s(&p.polyline.points);
                e.u8(p.polyline.closed as u8);
                vec2s(&mut e, &p.points_2d);
                vec2s(&mut e, &p.skeleton_2d);
                e.u8(p.closed as u8);
                e.u64(p.source_points as u64);
                match &p.curve {
                    None => e.u8(0),
                    Some(c) => {
                        e.u8(1);
                        curve(&mut e, c);
                    }
                }
                e.f64(p.fit_max_deviation);
                e.f64(p.fit_mean_deviation);
                vec2s(&mut e, &[p.bbox_2d.min, p.bbox_2d.max]);
            }
        }
        Cow::Owned(e.out)
    }
    fn summary(&self) -> serde_json::Value {
        let profiles: usize = self.0.iter().map(|s| s.profiles.len()).sum();
        let closed: usize = self
            .0
            .iter()
            .flat_map(|s| &s.profiles)
            .filter(|p| p.closed)
            .count();
        let per: Vec<usize> = self.0.iter().map(|s| s.profiles.len()).collect();
        serde_json::json!({ "sections": self.0.len(), "profiles": profiles, "closed_profiles": closed, "profiles_per_section": per })
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
}

fn decode(b: &[u8]) -> Result<ValueRef, String> {
    let run = |d: &mut Decoder<'_>| -> Result<Vec<Section>, DecodeError> {
        for &c in b"MDSECT01" {
            if d.u8()? != c {
                return Err(DecodeError::BadTag {
                    expected: "sections",
                });
            }
        }
        let n = d.len(8)?;
        let mut out = Vec::with_capacity(n);
        for _ in 0..n {
            let sp = read_plane(d)?;
            let index = d.u64()? as usize;
            let slab_points = d.u64()? as usize;
            let rejected_points = d.u64()? as usize;
            let np = d.len(8)?;
            let mut profiles = Vec::with_capacity(np);
            for _ in 0..np {
                let pl = read_plane(d)?;
                let points = d.vec3s()?;
                let pclosed = d.u8()? != 0;
                let points_2d = read_vec2s(d)?;
                let skeleton_2d = read_vec2s(d)?;
                let closed = d.u8()? != 0;
                let source_points = d.u64()? as usize;
                let curve = if d.u8()? == 0 {
                    None
                } else {
                    Some(read_curve(d)?)
                };
                let fit_max_deviation = d.f64()?;
                let fit_mean_deviation = d.f64()?;
                let bb = read_vec2s(d)?;
                let (min, max) = match bb.as_slice() {
                    [a, b] => (*a, *b),
                    _ => return Err(DecodeError::Invalid("profile bounding box")),
                };
                profiles.push(Profile {
                    plane: pl,
                    polyline: Polyline {
                        points,
                        closed: pclosed,
                    },
                    points_2d,
                    skeleton_2d,
                    closed,
                    source_points,
                    curve,
                    fit_max_deviation,
                    fit_mean_deviation,
                    bbox_2d: Rect2 { min, max },
                });
            }
            out.push(Section {
                plane: sp,
                index,
                profiles,
                slab_points,
                rejected_points,
            });
        }
        if !d.is_done() {
            return Err(DecodeError::Invalid("trailing bytes"));
        }
        Ok(out)
    };
    run(&mut Decoder::new(b))
        .map(|s| Arc::new(SectionsValue(s)) as ValueRef)
        .map_err(|e| e.to_string())
}

/// Decoder of the sections value.
pub fn codecs() -> Vec<ValueCodec> {
    vec![ValueCodec {
        data_type: SECTIONS,
        decode,
    }]
}
