//! STL reader (ascii and binary) and binary writer.
//!
//! Binary is recognised by its size (`84 + 50 × count` bytes) or by not starting with `solid`.
//! Identical vertices (same `f32` coordinates, `-0 == 0`) are welded on read, numbered in order
//! of first appearance, so the result is deterministic. Ascii facets with more than 3 vertices
//! are fan-triangulated. Facet normals are ignored on read and recomputed on write. STL stores
//! `f32` absolute coordinates: large survey coordinates lose precision, which is why the writer
//! is for exchange, not archiving.

use super::text::{Tokens, parse_f64};
use super::{Format, IoError, Position};
use crate::tolerance::{canonical_f64, suggested_origin};
use crate::{Faces, Mesh};
use glam::DVec3;
use std::collections::HashMap;
use std::io::Write;
use std::path::Path;

struct Welder {
    map: HashMap<[u64; 3], u32>,
    positions: Vec<DVec3>,
    origin: Option<DVec3>,
}

impl Welder {
    fn new(cap: usize) -> Self {
        Welder {
            map: HashMap::with_capacity(cap),
            positions: Vec::with_capacity(cap),
            origin: None,
        }
    }
    fn add(&mut self, p: DVec3) -> u32 {
        let key = [canonical_f64(p.x), canonical_f64(p.y), canonical_f64(p.z)];
        let n = self.positions.len() as u32;
        let o = *self.origin.get_or_insert_with(|| suggested_origin(p));
        *self.map.entry(key).or_insert_with(|| {
            self.positions.push(p - o);
            n
        })
    }
    fn finish(self, faces: Faces) -> Mesh {
        Mesh {
            origin: self.origin.unwrap_or(DVec3::ZERO),
            positions: self.positions,
            faces,
            ..Default::default()
        }
    }
}

/// Reads an STL mesh.
pub(crate) fn read(bytes: &[u8], path: &Path) -> Result<Mesh, IoError> {
    let declared = bytes
        .get(80..84)
        .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as u64);
    let size_matches = declared.is_some_and(|n| 84 + 50 * n == bytes.len() as u64);
    let ascii_start = bytes
        .iter()
        .position(|b| !b.is_ascii_whitespace())
        .is_some_and(|i| bytes[i..].starts_with(b"solid"));
    if size_matches || !ascii_start {
        read_binary(bytes, path)
    } else {
        read_ascii(bytes, path)
    }
}

fn read_binary(bytes: &[u8], path: &Path) -> Result<Mesh, IoError> {
    let Some(n) = bytes
        .get(80..84)
        .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
    else {
        return Err(IoError::parse(
            path,
            Format::Stl,
            Position::Byte(bytes.len() as u64),
            "binary STL: expected an 84-byte header, file ends",
        ));
    };
    let room = (bytes.len() - 84) / 50;
    if room < n {
        return Err(IoError::parse(
            path,
            Format::Stl,
            Position::Byte((84 + room * 50) as u64),
            format!("binary STL declares {n} triangles, file ends after {room}"),
        ));
    }
    let mut w = Welder::new(n / 2 + 3);
    let mut faces = Faces::with_capacity(n, 3);
    for (i, rec) in bytes[84..84 + n * 50].chunks_exact(50).enumerate() {
        let f = |k: usize| {
            let o = 12 + 4 * k;
            f32::from_le_bytes([rec[o], rec[o + 1], rec[o + 2], rec[o + 3]]) as f64
        };
        let mut tri = [0u32; 3];
        for (v, t) in tri.iter_mut().enumerate() {
            let p = DVec3::new(f(3 * v), f(3 * v + 1), f(3 * v + 2));
            if !p.is_finite() {
                return Err(IoError::parse(
                    path,
                    Format::Stl,
                    Position::Byte((84 + i * 50 + 12 + 12 * v) as u64),
                    format!("triangle {i} has a non-finite coordinate"),
                ));
            }
            *t = w.add(p);
        }
        faces.push(&tri);
    }
    Ok(w.finish(faces))
}

fn read_ascii(bytes: &[u8], path: &Path) -> Result<Mesh, IoError> {
    let perr = |line: u64, m: String| IoError::parse(path, Format::Stl, Position::Line(line), m);
    let mut t = Tokens::new(bytes, 1, false);
    let mut w = Welder::new(bytes.len() / 200);
    let mut faces = Faces::with_capacity(bytes.len() / 250, 3);
    let mut poly: Vec<u32> = Vec::new();
    let mut in_loop = false;
    while let Some((tok, line)) = t.next_token() {
        match tok {
            b"outer" => {
                poly.clear();
                in_loop = true;
            }
            b"vertex" => {
                if !in_loop {
                    return Err(perr(line, "`vertex` outside `outer loop`".into()));
                }
                let mut c = [0.0; 3];
                for x in &mut c {
                    let (tok, l) = t.next_token().ok_or_else(|| {
                        perr(line, "`vertex`: expected 3 numbers, file ends".into())
                    })?;
                    *x = parse_f64(tok).ok_or_else(|| {
                        perr(
                            l,
                            format!(
                                "`vertex`: `{}` is not a number",
                                String::from_utf8_lossy(tok)
                            ),
                        )
                    })?;
                }
                let p = DVec3::new(c[0], c[1], c[2]);
                if !p.is_finite() {
                    return Err(perr(
                        line,
                        format!("triangle {} has a non-finite coordinate", faces.len()),
                    ));
                }
                poly.push(w.add(p));
            }
            b"endloop" => {
                in_loop = false;
                if poly.len() < 3 {
                    return Err(perr(
                        line,
                        format!("facet {} has {} vertices", faces.len(), poly.len()),
                    ));
                }
                for k in 1..poly.len() - 1 {
                    faces.push(&[poly[0], poly[k], poly[k + 1]]);
                }
            }
            _ => {}
        }
    }
    if in_loop {
        return Err(perr(t.line(), "file ends inside a facet".into()));
    }
    Ok(w.finish(faces))
}

/// Writes a mesh as binary STL (faces fan-triangulated, `f32` absolute coordinates).
pub(crate) fn write(w: &mut impl Write, m: &Mesh) -> std::io::Result<()> {
    m.validate()
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e.to_string()))?;
    let n: usize = m.faces.iter().map(|f| f.len() - 2).sum();
    let n = u32::try_from(n).map_err(|_| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "more than 2^32 triangles for STL",
        )
    })?;
    let mut head = [b' '; 80];
    let tag = b"binary STL written by montedoro";
    head[..tag.len()].copy_from_slice(tag);
    w.write_all(&head)?;
    w.write_all(&n.to_le_bytes())?;
    let mut buf = Vec::with_capacity(50 * 4096);
    for tri in m.triangle_positions() {
        let [a, b, c] = tri.map(|p| super::absolute(m.origin, p));
        let nrm = (b - a).cross(c - a).normalize_or_zero();
        for v in [nrm, a, b, c] {
            for x in v.to_array() {
                buf.extend_from_slice(&(x as f32).to_le_bytes());
            }
        }
        buf.extend_from_slice(&[0, 0]);
        if buf.len() >= 50 * 4096 {
            w.write_all(&buf)?;
            buf.clear();
        }
    }
    w.write_all(&buf)
}
