//! OFF (Object File Format) reader and writer: `OFF`, `COFF`, `NOFF`, `CNOFF`, `NCOFF` and
//! `STOFF` variants (texture coordinates ignored), `#` comments, counts on the keyword line or
//! the next one, a missing keyword (file starting with the counts). Vertex colours are 3 or 4
//! components, integers 0..255 or floats 0..1. Per-face colours after the indices are ignored.
//! One vertex or face per line, as every writer does. 4D (`4OFF`) and `nOFF` are unsupported.
//! `# origin X Y Z` (written by us) sets the origin.

use super::text::{lines, parse_f64, parse_i64, write_f64};
use super::{Format, IoError, Position};
use crate::tolerance::suggested_origin;
use crate::{Faces, Mesh};
use glam::DVec3;
use std::io::Write;
use std::path::Path;

fn perr(path: &Path, line: u64, message: impl Into<String>) -> IoError {
    IoError::parse(path, Format::Off, Position::Line(line), message)
}

/// Reads an OFF mesh.
pub(crate) fn read(bytes: &[u8], path: &Path) -> Result<Mesh, IoError> {
    let origin = std::cell::Cell::new(None);
    let mut data = lines(bytes).filter_map(|(no, l)| {
        let text = String::from_utf8_lossy(l);
        if let Some(c) = text.trim().strip_prefix('#') {
            let mut w = c.split_whitespace();
            if w.next() == Some("origin") {
                let v: Vec<f64> = w.filter_map(|t| t.parse().ok()).collect();
                if let [x, y, z] = v[..] {
                    return Some((no, Err(DVec3::new(x, y, z))));
                }
            }
            return None;
        }
        let text = text.split('#').next().unwrap_or("").trim().to_string();
        (!text.is_empty()).then_some((no, Ok(text)))
    });
    let mut next_line = || -> Option<(u64, String)> {
        loop {
            match data.next()? {
                (_, Err(o)) => {
                    if o.is_finite() {
                        origin.set(Some(o));
                    }
                }
                (no, Ok(t)) => return Some((no, t)),
            }
        }
    };
    let Some((no, first)) = next_line() else {
        return Err(perr(path, 1, "empty file: expected `OFF` and counts"));
    };
    let mut toks: Vec<String> = first.split_whitespace().map(str::to_string).collect();
    let (mut normals, mut colors, mut texcoords) = (false, false, false);
    let mut header_line = no;
    if let Some(kw) = toks.first().cloned()
        && parse_i64(kw.as_bytes()).is_none()
    {
        let Some(prefix) = kw.strip_suffix("OFF") else {
            return Err(perr(path, no, format!("expected `OFF`, found `{kw}`")));
        };
        for ch in prefix.chars() {
            match ch {
                'C' => colors = true,
                'N' => normals = true,
                'S' | 'T' => texcoords = true,
                '4' | 'n' => {
                    return Err(IoError::unsupported(
                        path,
                        format!("`{kw}` files (4D / nD)"),
                    ));
                }
                _ => return Err(perr(path, no, format!("unknown OFF keyword `{kw}`"))),
            }
        }
        toks.remove(0);
    }
    while toks.len() < 2 {
        let Some((no, more)) = next_line() else {
            return Err(perr(
                path,
                header_line,
                "expected vertex and face counts, file ends",
            ));
        };
        header_line = no;
        toks.extend(more.split_whitespace().map(str::to_string));
    }
    let count = |t: &str, what: &str| -> Result<u64, IoError> {
        t.parse::<u64>().map_err(|_| {
            perr(
                path,
                header_line,
                format!("{what} count `{t}` is not a non-negative integer"),
            )
        })
    };
    let nv = count(&toks[0], "vertex")?;
    let nf = count(&toks[1], "face")?;
    let cap = |n: u64| n.min(bytes.len() as u64 / 6) as usize;
    let mut positions = Vec::with_capacity(cap(nv));
    let mut nrm = Vec::with_capacity(if normals { cap(nv) } else { 0 });
    let mut col = Vec::with_capacity(if colors { cap(nv) } else { 0 });
    let mut o: Option<DVec3> = None;
    for i in 0..nv {
        let Some((no, l)) = next_line() else {
            return Err(perr(
                path,
                lines(bytes).count() as u64,
                format!("expected {nv} vertices, file ends after {i}"),
            ));
        };
        let mut vals = Vec::with_capacity(10);
        let toks: Vec<&str> = l.split_whitespace().collect();
        for t in &toks {
            vals.push(
                parse_f64(t.as_bytes())
                    .ok_or_else(|| perr(path, no, format!("vertex {i}: `{t}` is not a number")))?,
            );
        }
        let need = 3
            + if normals { 3 } else { 0 }
            + if colors { 3 } else { 0 }
            + if texcoords { 2 } else { 0 };
        if vals.len() < need {
            return Err(perr(
                path,
                no,
                format!("vertex {i}: expected {need} numbers, found {}", vals.len()),
            ));
        }
        let p = DVec3::new(vals[0], vals[1], vals[2]);
        if !p.is_finite() {
            return Err(perr(
                path,
                no,
                format!("vertex {i} has a non-finite coordinate"),
            ));
        }
        let org = *o.get_or_insert_with(|| origin.get().unwrap_or_else(|| suggested_origin(p)));
        positions.push(p - org);
        let mut k = 3;
        if normals {
            nrm.push(DVec3::new(vals[3], vals[4], vals[5]));
            k = 6;
        }
        if colors {
            let c = [vals[k], vals[k + 1], vals[k + 2]];
            let float = toks
                .get(k..k + 3)
                .is_some_and(|t| t.iter().any(|t| t.contains(['.', 'e', 'E'])));
            col.push(c.map(|x| {
                let x = if float { x * 255.0 } else { x };
                if x.is_nan() {
                    0
                } else {
                    x.round().clamp(0.0, 255.0) as u8
                }
            }));
        }
    }
    let mut faces = Faces::with_capacity(cap(nf), 3);
    let mut idx = Vec::new();
    for i in 0..nf {
        let Some((no, l)) = next_line() else {
            return Err(perr(
                path,
                lines(bytes).count() as u64,
                format!("expected {nf} faces, file ends after {i}"),
            ));
        };
        let mut w = l.split_whitespace();
        let k = w
            .next()
            .and_then(|t| t.parse::<u64>().ok())
            .ok_or_else(|| perr(path, no, format!("face {i}: expected a vertex count")))?;
        if k < 3 {
            return Err(perr(
                path,
                no,
                format!("face {i} has {k} vertices; a face needs at least 3"),
            ));
        }
        idx.clear();
        for _ in 0..k {
            let Some(t) = w.next() else {
                return Err(perr(
                    path,
                    no,
                    format!("face {i}: expected {k} vertex indices"),
                ));
            };
            let v = t
                .parse::<u64>()
                .ok()
                .filter(|&v| v < nv && v <= u32::MAX as u64)
                .ok_or_else(|| {
                    perr(
                        path,
                        no,
                        format!("face {i}: vertex index `{t}` out of range ({nv} vertices)"),
                    )
                })?;
            idx.push(v as u32);
        }
        faces.push(&idx);
    }
    Ok(Mesh {
        origin: o.unwrap_or(DVec3::ZERO),
        positions,
        faces,
        normals: normals.then_some(nrm),
        colors: colors.then_some(col),
        face_groups: None,
        group_names: Vec::new(),
    })
}

/// Writes a mesh as OFF (`NOFF`/`COFF`/`CNOFF` when normals or colours exist).
pub(crate) fn write(w: &mut impl Write, m: &Mesh) -> std::io::Result<()> {
    m.validate()
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e.to_string()))?;
    let kw = match (m.colors.is_some(), m.normals.is_some()) {
        (false, false) => "OFF",
        (true, false) => "COFF",
        (false, true) => "NOFF",
        (true, true) => "CNOFF",
    };
    writeln!(w, "{kw}")?;
    w.write_all(b"# origin")?;
    for x in m.origin.to_array() {
        w.write_all(b" ")?;
        write_f64(w, x)?;
    }
    writeln!(w)?;
    writeln!(w, "{} {} 0", m.vertex_count(), m.face_count())?;
    for (i, p) in m.positions.iter().enumerate() {
        let a = super::absolute(m.origin, *p);
        write_f64(w, a.x)?;
        for x in [a.y, a.z] {
            w.write_all(b" ")?;
            write_f64(w, x)?;
        }
        if let Some(n) = &m.normals {
            for x in n[i].to_array() {
                w.write_all(b" ")?;
                write_f64(w, x)?;
            }
        }
        if let Some(c) = &m.colors {
            write!(w, " {} {} {} 255", c[i][0], c[i][1], c[i][2])?;
        }
        writeln!(w)?;
    }
    for f in m.faces.iter() {
        write!(w, "{}", f.len())?;
        for v in f {
            write!(w, " {v}")?;
        }
        writeln!(w)?;
    }
    Ok(())
}
