//! Canonical binary encoding of geometry values.
//!
//! The same bytes serve two purposes: their blake3 hash is the value's content hash (so floats
//! are canonicalised, see [`crate::tolerance`]) and they are what the disk cache stores.
//! Decoding checks every length against the remaining input and never panics.

use crate::tolerance::{canonical_f32, canonical_f64};
use crate::{Faces, Mesh, PointCloud, ScalarField};
use glam::DVec3;

/// Why bytes could not be decoded.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DecodeError {
    /// Input ended before the value did.
    #[error("truncated input at byte {at}")]
    Truncated {
        /// Byte offset where more input was needed.
        at: usize,
    },
    /// Wrong leading tag.
    #[error("not a {expected} encoding")]
    BadTag {
        /// What was expected.
        expected: &'static str,
    },
    /// A structural invariant failed (bad face offsets, non-UTF-8 name…).
    #[error("invalid encoding: {0}")]
    Invalid(&'static str),
}

/// Appends canonical little-endian bytes.
#[derive(Default)]
pub struct Encoder {
    /// The bytes written so far.
    pub out: Vec<u8>,
}

impl Encoder {
    /// Writes a `u8`.
    pub fn u8(&mut self, v: u8) {
        self.out.push(v);
    }
    /// Writes a `u32`.
    pub fn u32(&mut self, v: u32) {
        self.out.extend_from_slice(&v.to_le_bytes());
    }
    /// Writes a `u64`.
    pub fn u64(&mut self, v: u64) {
        self.out.extend_from_slice(&v.to_le_bytes());
    }
    /// Writes a canonical `f64`.
    pub fn f64(&mut self, v: f64) {
        self.u64(canonical_f64(v));
    }
    /// Writes a canonical `f32`.
    pub fn f32(&mut self, v: f32) {
        self.u32(canonical_f32(v));
    }
    /// Writes a vector.
    pub fn vec3(&mut self, v: DVec3) {
        self.f64(v.x);
        self.f64(v.y);
        self.f64(v.z);
    }
    /// Writes a length-prefixed string.
    pub fn str(&mut self, s: &str) {
        self.u64(s.len() as u64);
        self.out.extend_from_slice(s.as_bytes());
    }
    /// Writes a length-prefixed slice of vectors.
    pub fn vec3s(&mut self, v: &[DVec3]) {
        self.u64(v.len() as u64);
        self.out.reserve(v.len() * 24);
        for p in v {
            self.vec3(*p);
        }
    }
    /// Writes an optional vector: a presence byte, then its elements.
    pub fn opt<T>(&mut self, v: &Option<Vec<T>>, mut each: impl FnMut(&mut Self, &T)) {
        match v {
            None => self.u8(0),
            Some(v) => {
                self.u8(1);
                self.u64(v.len() as u64);
                for x in v {
                    each(self, x);
                }
            }
        }
    }
}

/// Reads what [`Encoder`] wrote.
pub struct Decoder<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Decoder<'a> {
    /// Starts at the beginning of `bytes`.
    pub fn new(bytes: &'a [u8]) -> Self {
        Self { bytes, at: 0 }
    }
    fn take(&mut self, n: usize) -> Result<&'a [u8], DecodeError> {
        let end = self
            .at
            .checked_add(n)
            .ok_or(DecodeError::Truncated { at: self.at })?;
        let s = self
            .bytes
            .get(self.at..end)
            .ok_or(DecodeError::Truncated { at: self.at })?;
        self.at = end;
        Ok(s)
    }
    /// True when all input was consumed.
    pub fn is_done(&self) -> bool {
        self.at == self.bytes.len()
    }
    /// Reads a `u8`.
    pub fn u8(&mut self) -> Result<u8, DecodeError> {
        Ok(self.take(1)?[0])
    }
    /// Reads a `u32`.
    pub fn u32(&mut self) -> Result<u32, DecodeError> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    /// Reads a `u64`.
    pub fn u64(&mut self) -> Result<u64, DecodeError> {
        let b = self.take(8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(u64::from_le_bytes(a))
    }
    /// Reads an `f64`.
    pub fn f64(&mut self) -> Result<f64, DecodeError> {
        Ok(f64::from_bits(self.u64()?))
    }
    /// Reads an `f32`.
    pub fn f32(&mut self) -> Result<f32, DecodeError> {
        Ok(f32::from_bits(self.u32()?))
    }
    /// Reads a vector.
    pub fn vec3(&mut self) -> Result<DVec3, DecodeError> {
        Ok(DVec3::new(self.f64()?, self.f64()?, self.f64()?))
    }
    /// Reads a length that must fit in the remaining input at `elem_size` bytes an element.
    pub fn len(&mut self, elem_size: usize) -> Result<usize, DecodeError> {
        let n = self.u64()?;
        let remaining = (self.bytes.len() - self.at) as u64;
        if n.saturating_mul(elem_size.max(1) as u64) > remaining {
            return Err(DecodeError::Truncated { at: self.at });
        }
        Ok(n as usize)
    }
    /// Reads a string.
    pub fn str(&mut self) -> Result<String, DecodeError> {
        let n = self.len(1)?;
        let b = self.take(n)?;
        String::from_utf8(b.to_vec()).map_err(|_| DecodeError::Invalid("string is not UTF-8"))
    }
    /// Reads a slice of vectors.
    pub fn vec3s(&mut self) -> Result<Vec<DVec3>, DecodeError> {
        let n = self.len(24)?;
        (0..n).map(|_| self.vec3()).collect()
    }
    /// Reads an optional vector written by [`Encoder::opt`].
    pub fn opt<T>(
        &mut self,
        elem_size: usize,
        mut each: impl FnMut(&mut Self) -> Result<T, DecodeError>,
    ) -> Result<Option<Vec<T>>, DecodeError> {
        match self.u8()? {
            0 => Ok(None),
            1 => {
                let n = self.len(elem_size)?;
                (0..n)
                    .map(|_| each(self))
                    .collect::<Result<Vec<_>, _>>()
                    .map(Some)
            }
            _ => Err(DecodeError::Invalid("bad option tag")),
        }
    }
}

const CLOUD_TAG: &[u8; 8] = b"MDCLOUD1";
const MESH_TAG: &[u8; 8] = b"MDMESH01";

/// Canonical bytes of a point cloud.
pub fn encode_cloud(c: &PointCloud) -> Vec<u8> {
    let mut e = Encoder::default();
    e.out.reserve(16 + c.len() * 24);
    e.out.extend_from_slice(CLOUD_TAG);
    e.vec3(c.origin);
    e.vec3s(&c.positions);
    e.opt(&c.normals, |e, v| e.vec3(*v));
    e.opt(&c.colors, |e, v| e.out.extend_from_slice(v));
    e.opt(&c.intensity, |e, v| e.f32(*v));
    e.opt(&c.classification, |e, v| e.u8(*v));
    e.opt(&c.scan_id, |e, v| e.u32(*v));
    e.u64(c.scalars.len() as u64);
    for s in &c.scalars {
        e.str(&s.name);
        e.u64(s.values.len() as u64);
        for v in &s.values {
            e.f64(*v);
        }
    }
    e.out
}

/// Inverse of [`encode_cloud`].
pub fn decode_cloud(bytes: &[u8]) -> Result<PointCloud, DecodeError> {
    let mut d = Decoder::new(bytes);
    if d.take(8)? != CLOUD_TAG {
        return Err(DecodeError::BadTag {
            expected: "point cloud",
        });
    }
    let origin = d.vec3()?;
    let positions = d.vec3s()?;
    let normals = d.opt(24, |d| d.vec3())?;
    let colors = d.opt(3, |d| Ok([d.u8()?, d.u8()?, d.u8()?]))?;
    let intensity = d.opt(4, |d| d.f32())?;
    let classification = d.opt(1, |d| d.u8())?;
    let scan_id = d.opt(4, |d| d.u32())?;
    let ns = d.len(16)?;
    let mut scalars = Vec::with_capacity(ns);
    for _ in 0..ns {
        let name = d.str()?;
        let n = d.len(8)?;
        let values = (0..n).map(|_| d.f64()).collect::<Result<_, _>>()?;
        scalars.push(ScalarField { name, values });
    }
    if !d.is_done() {
        return Err(DecodeError::Invalid("trailing bytes"));
    }
    let c = PointCloud {
        origin,
        positions,
        normals,
        colors,
        intensity,
        classification,
        scan_id,
        scalars,
    };
    c.validate()
        .map_err(|_| DecodeError::Invalid("attribute lengths disagree"))?;
    Ok(c)
}

/// Canonical bytes of a mesh.
pub fn encode_mesh(m: &Mesh) -> Vec<u8> {
    let mut e = Encoder::default();
    e.out
        .reserve(16 + m.positions.len() * 24 + m.faces.indices().len() * 4 + m.faces.len() * 4);
    e.out.extend_from_slice(MESH_TAG);
    e.vec3(m.origin);
    e.vec3s(&m.positions);
    e.u64(m.faces.len() as u64);
    for w in m.faces.offsets().windows(2) {
        e.u32(w[1] - w[0]);
    }
    for &i in m.faces.indices() {
        e.u32(i);
    }
    e.opt(&m.normals, |e, v| e.vec3(*v));
    e.opt(&m.colors, |e, v| e.out.extend_from_slice(v));
    e.opt(&m.face_groups, |e, v| e.u32(*v));
    e.u64(m.group_names.len() as u64);
    for g in &m.group_names {
        e.str(g);
    }
    e.out
}

/// Inverse of [`encode_mesh`].
pub fn decode_mesh(bytes: &[u8]) -> Result<Mesh, DecodeError> {
    let mut d = Decoder::new(bytes);
    if d.take(8)? != MESH_TAG {
        return Err(DecodeError::BadTag { expected: "mesh" });
    }
    let origin = d.vec3()?;
    let positions = d.vec3s()?;
    let nf = d.len(4)?;
    let arities = (0..nf).map(|_| d.u32()).collect::<Result<Vec<_>, _>>()?;
    let mut faces = Faces::with_capacity(nf, 3);
    let mut buf = Vec::new();
    for k in arities {
        if k < 3 || k as usize > bytes.len() {
            return Err(DecodeError::Invalid("face with fewer than 3 vertices"));
        }
        buf.clear();
        for _ in 0..k {
            buf.push(d.u32()?);
        }
        faces.push(&buf);
    }
    let normals = d.opt(24, |d| d.vec3())?;
    let colors = d.opt(3, |d| Ok([d.u8()?, d.u8()?, d.u8()?]))?;
    let face_groups = d.opt(4, |d| d.u32())?;
    let ng = d.len(8)?;
    let group_names = (0..ng).map(|_| d.str()).collect::<Result<_, _>>()?;
    if !d.is_done() {
        return Err(DecodeError::Invalid("trailing bytes"));
    }
    let m = Mesh {
        origin,
        positions,
        faces,
        normals,
        colors,
        face_groups,
        group_names,
    };
    m.validate()
        .map_err(|_| DecodeError::Invalid("mesh invariants do not hold"))?;
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cloud_round_trip_and_canonical_zero() {
        let mut c =
            PointCloud::from_positions(vec![DVec3::new(-0.0, 1.0, 2.0), DVec3::new(3.0, 4.0, 5.0)]);
        c.intensity = Some(vec![1.0, 2.0]);
        c.scalars.push(ScalarField {
            name: "d".into(),
            values: vec![0.5, -0.5],
        });
        let b = encode_cloud(&c);
        let back = decode_cloud(&b).unwrap();
        assert_eq!(back.positions[1], c.positions[1]);
        assert_eq!(back.scalars, c.scalars);
        let mut c2 = c.clone();
        c2.positions[0].x = 0.0;
        assert_eq!(encode_cloud(&c2), b, "-0.0 and 0.0 must encode the same");
        assert!(decode_cloud(&b[..b.len() - 1]).is_err());
    }

    #[test]
    fn mesh_round_trip_mixed_faces() {
        let mut m = Mesh::from_triangles(
            vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::ONE],
            &[[0, 1, 2]],
        );
        m.faces.push(&[0, 1, 3, 2]);
        let b = encode_mesh(&m);
        assert_eq!(decode_mesh(&b).unwrap(), m);
        for cut in [0, 7, 20, b.len() - 3] {
            assert!(decode_mesh(&b[..cut]).is_err());
        }
    }
}
