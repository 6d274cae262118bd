//! Point clouds: f64 positions relative to a project origin, with optional per-point attributes.

use crate::Aabb;
use glam::DVec3;

/// A named per-point scalar field (intensity-like values, C2M distances, curvature…).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ScalarField {
    /// Field name as written to PLY (`scalar_<name>`) and shown in CloudCompare.
    pub name: String,
    /// One value per point.
    pub values: Vec<f64>,
}

/// A point cloud. Invariant: every present attribute vector has `positions.len()` entries.
///
/// `positions` are local coordinates; the absolute (survey) coordinate of point `i` is
/// `origin + positions[i]`. Readers pick a round origin for georeferenced data
/// ([`crate::tolerance::suggested_origin`]) so local coordinates stay small.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PointCloud {
    /// Project origin in absolute coordinates (metres).
    pub origin: DVec3,
    /// Local positions (metres).
    pub positions: Vec<DVec3>,
    /// Unit normals.
    pub normals: Option<Vec<DVec3>>,
    /// RGB colours, 8 bits per channel.
    pub colors: Option<Vec<[u8; 3]>>,
    /// Return intensity as stored by the scanner (not normalised).
    pub intensity: Option<Vec<f32>>,
    /// ASPRS classification code.
    pub classification: Option<Vec<u8>>,
    /// Index of the scan (station) each point came from.
    pub scan_id: Option<Vec<u32>>,
    /// Extra named scalar fields.
    pub scalars: Vec<ScalarField>,
}

/// A broken [`PointCloud`] invariant.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CloudError {
    /// An attribute vector's length differs from the point count.
    #[error("attribute `{attribute}` has {len} values for {points} points")]
    AttributeLength {
        /// Attribute name.
        attribute: String,
        /// Its length.
        len: usize,
        /// Number of points.
        points: usize,
    },
    /// A position is NaN or infinite.
    #[error("point {index} has a non-finite coordinate")]
    NonFinite {
        /// Index of the first bad point.
        index: usize,
    },
}

impl PointCloud {
    /// A cloud of bare positions with origin zero.
    pub fn from_positions(positions: Vec<DVec3>) -> Self {
        Self {
            positions,
            ..Default::default()
        }
    }
    /// Number of points.
    pub fn len(&self) -> usize {
        self.positions.len()
    }
    /// True when there are no points.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }
    /// Bounding box of the local positions.
    pub fn bbox(&self) -> Aabb {
        Aabb::from_points(&self.positions)
    }
    /// Checks attribute lengths and finiteness of positions.
    pub fn validate(&self) -> Result<(), CloudError> {
        let n = self.positions.len();
        let check = |name: &str, len: Option<usize>| match len {
            Some(len) if len != n => Err(CloudError::AttributeLength {
                attribute: name.to_string(),
                len,
                points: n,
            }),
            _ => Ok(()),
        };
        check("normals", self.normals.as_ref().map(Vec::len))?;
        check("colors", self.colors.as_ref().map(Vec::len))?;
        check("intensity", self.intensity.as_ref().map(Vec::len))?;
        check("classification", self.classification.as_ref().map(Vec::len))?;
        check("scan_id", self.scan_id.as_ref().map(Vec::len))?;
        for s in &self.scalars {
            check(&s.name, Some(s.values.len()))?;
        }
        if let Some(index) = self.positions.iter().position(|p| !p.is_finite()) {
            return Err(CloudError::NonFinite { index });
        }
        Ok(())
    }
    /// Moves the origin to `new_origin`, rewriting local positions so absolute ones are unchanged.
    pub fn set_origin(&mut self, new_origin: DVec3) {
        let shift = self.origin - new_origin;
        if shift != DVec3::ZERO {
            for p in &mut self.positions {
                *p += shift;
            }
        }
        self.origin = new_origin;
    }
    /// The scalar field called `name`, if any.
    pub fn scalar(&self, name: &str) -> Option<&ScalarField> {
        self.scalars.iter().find(|s| s.name == name)
    }
    /// Keeps the points whose index passes `keep`, with all their attributes.
    pub fn filter_by_index(&self, mut keep: impl FnMut(usize) -> bool) -> PointCloud {
        let idx: Vec<usize> = (0..self.len()).filter(|&i| keep(i)).collect();
        self.select(&idx)
    }
    /// The cloud made of the points at `indices` (in that order), with all their attributes.
    pub fn select(&self, indices: &[usize]) -> PointCloud {
        fn pick<T: Clone>(v: &Option<Vec<T>>, idx: &[usize]) -> Option<Vec<T>> {
            v.as_ref()
                .map(|v| idx.iter().map(|&i| v[i].clone()).collect())
        }
        PointCloud {
            origin: self.origin,
            positions: indices.iter().map(|&i| self.positions[i]).collect(),
            normals: pick(&self.normals, indices),
            colors: pick(&self.colors, indices),
            intensity: pick(&self.intensity, indices),
            classification: pick(&self.classification, indices),
            scan_id: pick(&self.scan_id, indices),
            scalars: self
                .scalars
                .iter()
                .map(|s| ScalarField {
                    name: s.name.clone(),
                    values: indices.iter().map(|&i| s.values[i]).collect(),
                })
                .collect(),
        }
    }
}
