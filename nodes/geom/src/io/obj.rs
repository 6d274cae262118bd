//! Wavefront OBJ reader and writer.
//!
//! Reading: `v x y z [w]` or `v x y z r g b` (colours as 0..1 floats, or 0..255 when any
//! component exceeds 1; kept only when every vertex has them), `vn`, `f` with `v`, `v/vt`,
//! `v/vt/vn`, `v//vn` corners and negative (relative) indices, polygons of any arity, `g`/`o`
//! groups → `face_groups` + `group_names` (faces before the first `g`/`o` go to `default`;
//! no `g`/`o` at all → no groups), `#` comments, `\` line continuation. `vt`, `l`, `p`,
//! materials and smoothing groups are ignored. Per-vertex normals come from the `vn` each vertex
//! is first referenced with; when no face references normals but there are as many `vn` as `v`,
//! they are taken in order. `# origin X Y Z` (written by us) sets the origin.
//!
//! Writing: `# origin`, `v` with shortest round-trip decimals (plus colours as 0..1), `vn` when
//! normals exist, `g NAME` whenever the face group changes, `f a b c` or `f a//a …`.

use super::text::{parse_f64, write_f64};
use super::{Format, IoError, Position};
use crate::tolerance::suggested_origin;
use crate::{Faces, Mesh};
use glam::DVec3;
use std::collections::HashMap;
use std::io::Write;
use std::path::Path;

fn perr(path: &Path, line: u64, message: impl Into<String>) -> IoError {
    IoError::parse(path, Format::Obj, Position::Line(line), message)
}

/// Logical lines: joined across `\` continuations, comments kept (the caller decides).
fn logical_lines(bytes: &[u8]) -> impl Iterator<Item = (u64, Vec<u8>)> + '_ {
    let mut it = super::text::lines(bytes).peekable();
    std::iter::from_fn(move || {
        let (no, first) = it.next()?;
        let mut line = first.to_vec();
        while line.last() == Some(&b'\\') {
            line.pop();
            line.push(b' ');
            match it.next() {
                Some((_, next)) => line.extend_from_slice(next),
                None => break,
            }
        }
        Some((no, line))
    })
}

fn resolve(tok: &str, len: usize, what: &str, path: &Path, line: u64) -> Result<usize, IoError> {
    let v: i64 = tok.parse().map_err(|_| {
        perr(
            path,
            line,
            format!("{what} index `{tok}` is not an integer"),
        )
    })?;
    let idx = if v > 0 {
        (v - 1) as u64
    } else if v < 0 {
        (len as i64 + v) as u64
    } else {
        return Err(perr(
            path,
            line,
            format!("{what} index 0 (OBJ indices start at 1)"),
        ));
    };
    if v < 0 && (len as i64) + v < 0 || idx >= len as u64 {
        return Err(perr(
            path,
            line,
            format!("{what} index {v} out of range ({len} defined so far)"),
        ));
    }
    Ok(idx as usize)
}

/// Reads an OBJ mesh.
pub(crate) fn read(bytes: &[u8], path: &Path) -> Result<Mesh, IoError> {
    let mut origin: Option<DVec3> = None;
    let mut positions: Vec<DVec3> = Vec::new();
    let mut colors_ok = true;
    let mut vn: Vec<DVec3> = Vec::new();
    let mut vertex_normal: Vec<u32> = Vec::new(); // index into vn + 1, 0 = none
    let mut any_ref_normal = false;
    let mut faces = Faces::new();
    let mut face_groups: Vec<u32> = Vec::new();
    let mut group_names: Vec<String> = Vec::new();
    let mut group_index: HashMap<String, u32> = HashMap::new();
    let mut current: Option<u32> = None;
    let mut saw_group = false;
    let mut corner: Vec<u32> = Vec::new();
    let mut raw_colors: Vec<[f64; 3]> = Vec::new();
    let mut colors_over_one = false;
    for (no, line) in logical_lines(bytes) {
        let text = String::from_utf8_lossy(&line);
        let text = text.trim();
        if let Some(c) = text.strip_prefix('#') {
            let mut w = c.split_whitespace();
            if w.next() == Some("origin") && positions.is_empty() {
                let v: Vec<f64> = w.filter_map(|t| t.parse().ok()).collect();
                if let [x, y, z] = v[..]
                    && DVec3::new(x, y, z).is_finite()
                {
                    origin = Some(DVec3::new(x, y, z));
                }
            }
            continue;
        }
        let text = text.split('#').next().unwrap_or("");
        let mut w = text.split_whitespace();
        let Some(kw) = w.next() else { continue };
        match kw {
            "v" => {
                let mut vals = [0.0f64; 7];
                let mut k = 0;
                for t in w {
                    let v = parse_f64(t.as_bytes())
                        .ok_or_else(|| perr(path, no, format!("`v`: `{t}` is not a number")))?;
                    if k < 7 {
                        vals[k] = v;
                    }
                    k += 1;
                }
                if k < 3 {
                    return Err(perr(
                        path,
                        no,
                        format!("`v` has {k} coordinates, expected 3"),
                    ));
                }
                let p = DVec3::new(vals[0], vals[1], vals[2]);
                if !p.is_finite() {
                    return Err(perr(
                        path,
                        no,
                        format!("vertex {} has a non-finite coordinate", positions.len()),
                    ));
                }
                let o = *origin.get_or_insert_with(|| suggested_origin(p));
                positions.push(p - o);
                vertex_normal.push(0);
                if k == 6 || k == 7 {
                    let c = [vals[3], vals[4], vals[5]];
                    colors_over_one |= c.iter().any(|&x| x > 1.0);
                    raw_colors.push(c);
                } else {
                    colors_ok = false;
                }
            }
            "vn" => {
                let v: Vec<f64> = w.filter_map(|t| parse_f64(t.as_bytes())).collect();
                let [x, y, z] = v[..] else {
                    return Err(perr(path, no, "`vn` needs 3 numbers"));
                };
                vn.push(DVec3::new(x, y, z));
            }
            "f" | "fo" => {
                corner.clear();
                for t in w {
                    let mut parts = t.split('/');
                    let vi = parts.next().unwrap_or("");
                    let v = resolve(vi, positions.len(), "vertex", path, no)?;
                    let _vt = parts.next();
                    if let Some(ni) = parts.next().filter(|s| !s.is_empty()) {
                        let n = resolve(ni, vn.len(), "normal", path, no)?;
                        any_ref_normal = true;
                        if let Some(slot) = vertex_normal.get_mut(v)
                            && *slot == 0
                        {
                            *slot = n as u32 + 1;
                        }
                    }
                    corner.push(v as u32);
                }
                if corner.len() < 3 {
                    return Err(perr(
                        path,
                        no,
                        format!(
                            "face {} has {} vertices; a face needs at least 3",
                            faces.len(),
                            corner.len()
                        ),
                    ));
                }
                faces.push(&corner);
                let g = match current {
                    Some(g) => g,
                    None => {
                        let g = intern("default", &mut group_names, &mut group_index);
                        current = Some(g);
                        g
                    }
                };
                face_groups.push(g);
            }
            "g" | "o" => {
                saw_group = true;
                let name: Vec<&str> = w.collect();
                let name = if name.is_empty() {
                    "default".to_string()
                } else {
                    name.join(" ")
                };
                current = Some(intern(&name, &mut group_names, &mut group_index));
            }
            _ => {}
        }
    }
    let n = positions.len();
    let colors = (colors_ok && n > 0 && raw_colors.len() == n).then(|| {
        raw_colors
            .iter()
            .map(|c| {
                c.map(|x| {
                    let x = if colors_over_one { x } else { x * 255.0 };
                    x.round().clamp(0.0, 255.0) as u8
                })
            })
            .collect()
    });
    let normals = if any_ref_normal {
        Some(
            vertex_normal
                .iter()
                .enumerate()
                .map(|(i, &k)| {
                    // Unreferenced vertices take the `vn` of the same index when counts match.
                    let same = (vn.len() == n).then(|| vn.get(i).copied()).flatten();
                    k.checked_sub(1)
                        .and_then(|k| vn.get(k as usize).copied())
                        .or(same)
                        .unwrap_or(DVec3::ZERO)
                })
                .collect(),
        )
    } else if !vn.is_empty() && vn.len() == n {
        Some(vn)
    } else {
        None
    };
    let (face_groups, group_names) = if saw_group {
        (Some(face_groups), group_names)
    } else {
        (None, Vec::new())
    };
    Ok(Mesh {
        origin: origin.unwrap_or(DVec3::ZERO),
        positions,
        faces,
        normals,
        colors,
        face_groups,
        group_names,
    })
}

fn intern(name: &str, names: &mut Vec<String>, index: &mut HashMap<String, u32>) -> u32 {
    if let Some(&g) = index.get(name) {
        return g;
    }
    let g = names.len() as u32;
    names.push(name.to_string());
    index.insert(name.to_string(), g);
    g
}

fn write_vec(w: &mut impl Write, kw: &[u8], v: DVec3) -> std::io::Result<()> {
    w.write_all(kw)?;
    for x in [v.x, v.y, v.z] {
        w.write_all(b" ")?;
        write_f64(w, x)?;
    }
    Ok(())
}

/// Writes a mesh as OBJ.
pub(crate) fn write(w: &mut impl Write, m: &Mesh) -> std::io::Result<()> {
    m.validate()
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e.to_string()))?;
    w.write_all(b"# written by montedoro\n")?;
    write_vec(w, b"# origin", m.origin)?;
    w.write_all(b"\n")?;
    for (i, p) in m.positions.iter().enumerate() {
        write_vec(w, b"v", super::absolute(m.origin, *p))?;
        if let Some(c) = &m.colors {
            for x in c[i] {
                w.write_all(b" ")?;
                write_f64(w, f64::from(x) / 255.0)?;
            }
        }
        w.write_all(b"\n")?;
    }
    if let Some(n) = &m.normals {
        for v in n {
            write_vec(w, b"vn", *v)?;
            w.write_all(b"\n")?;
        }
    }
    let mut current: Option<u32> = None;
    for (fi, f) in m.faces.iter().enumerate() {
        if let Some(g) = &m.face_groups
            && current != Some(g[fi])
        {
            current = Some(g[fi]);
            let name = m.group_names.get(g[fi] as usize).map_or("", String::as_str);
            let name: String = name
                .chars()
                .map(|c| if c.is_control() { ' ' } else { c })
                .collect();
            let name = name.trim();
            if name.is_empty() {
                writeln!(w, "g group{}", g[fi])?;
            } else {
                writeln!(w, "g {name}")?;
            }
        }
        w.write_all(b"f")?;
        for &v in f {
            if m.normals.is_some() {
                write!(w, " {}//{}", v + 1, v + 1)?;
            } else {
                write!(w, " {}", v + 1)?;
            }
        }
        w.write_all(b"\n")?;
    }
    Ok(())
}
