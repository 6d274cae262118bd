//! Geometry values as engine values: data types, canonical encodings (the geometry codec),
//! decoders for the disk cache, and report summaries.

use montedoro_engine::{DataType, Value, ValueCodec, ValueRef};
use montedoro_geom::codec::{decode_cloud, decode_mesh, encode_cloud, encode_mesh};
use montedoro_geom::{Aabb, Mesh, PointCloud};
use std::any::Any;
use std::borrow::Cow;
use std::sync::Arc;

/// A point cloud.
pub const POINT_CLOUD: DataType = DataType("PointCloud");
/// A polygon mesh.
pub const MESH: DataType = DataType("Mesh");
/// A structured report (statistics, metrics) as canonical JSON.
pub const REPORT: DataType = DataType("Report");

/// A point cloud flowing between nodes.
#[derive(Debug, Clone, PartialEq)]
pub struct CloudValue(pub PointCloud);

/// A mesh flowing between nodes.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshValue(pub Mesh);

/// Statistics or metrics as JSON (object keys sorted, so the encoding is canonical).
#[derive(Debug, Clone, PartialEq)]
pub struct ReportValue(pub serde_json::Value);

fn bbox_json(b: &Aabb, origin: glam::DVec3) -> serde_json::Value {
    if b.is_empty() {
        return serde_json::Value::Null;
    }
    let (lo, hi) = (b.min + origin, b.max + origin);
    serde_json::json!({ "min": [lo.x, lo.y, lo.z], "max": [hi.x, hi.y, hi.z] })
}

impl Value for CloudValue {
    fn data_type(&self) -> DataType {
        POINT_CLOUD
    }
    fn encode(&self) -> Cow<'_, [u8]> {
        Cow::Owned(encode_cloud(&self.0))
    }
    fn summary(&self) -> serde_json::Value {
        let c = &self.0;
        let mut attrs = Vec::new();
        for (name, present) in [
            ("normals", c.normals.is_some()),
            ("colors", c.colors.is_some()),
            ("intensity", c.intensity.is_some()),
            ("classification", c.classification.is_some()),
            ("scan_id", c.scan_id.is_some()),
        ] {
            if present {
                attrs.push(name.to_string());
            }
        }
        attrs.extend(c.scalars.iter().map(|s| s.name.clone()));
        serde_json::json!({ "points": c.len(), "bbox": bbox_json(&c.bbox(), c.origin), "attributes": attrs })
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
}

impl Value for MeshValue {
    fn data_type(&self) -> DataType {
        MESH
    }
    fn encode(&self) -> Cow<'_, [u8]> {
        Cow::Owned(encode_mesh(&self.0))
    }
    fn summary(&self) -> serde_json::Value {
        let m = &self.0;
        let (mut tris, mut quads, mut other) = (0usize, 0usize, 0usize);
        for f in m.faces.iter() {
            match f.len() {
                3 => tris += 1,
                4 => quads += 1,
                _ => other += 1,
            }
        }
        serde_json::json!({
            "vertices": m.vertex_count(), "faces": m.face_count(),
            "triangles": tris, "quads": quads, "other_polygons": other,
            "bbox": bbox_json(&m.bbox(), m.origin),
        })
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
}

impl Value for ReportValue {
    fn data_type(&self) -> DataType {
        REPORT
    }
    fn encode(&self) -> Cow<'_, [u8]> {
        Cow::Owned(self.0.to_string().into_bytes())
    }
    fn summary(&self) -> serde_json::Value {
        self.0.clone()
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
}

/// Decoders of the geometry value types, for the disk cache.
pub fn codecs() -> Vec<ValueCodec> {
    vec![
        ValueCodec {
            data_type: POINT_CLOUD,
            decode: |b| {
                decode_cloud(b)
                    .map(|c| Arc::new(CloudValue(c)) as ValueRef)
                    .map_err(|e| e.to_string())
            },
        },
        ValueCodec {
            data_type: MESH,
            decode: |b| {
                decode_mesh(b)
                    .map(|m| Arc::new(MeshValue(m)) as ValueRef)
                    .map_err(|e| e.to_string())
            },
        },
        ValueCodec {
            data_type: REPORT,
            decode: |b| {
                serde_json::from_slice(b)
                    .map(|v| Arc::new(ReportValue(v)) as ValueRef)
                    .map_err(|e| e.to_string())
            },
        },
    ]
}
