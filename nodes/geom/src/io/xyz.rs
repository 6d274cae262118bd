//! Text columns: XYZ / TXT / ASC / CSV and Leica PTS.
//!
//! Reading heuristics, in order:
//! - Separators are whitespace, `,` and `;`. Lines starting with `#` are comments (`# origin X Y Z`
//!   sets the origin). Empty lines are skipped.
//! - A header line is a line starting with `//`, or the first non-comment line when it holds a
//!   token that is not a number. Its names (case-insensitive) pick the columns: `x y z`,
//!   `nx ny nz`, `r g b` / `red green blue`, `intensity` / `i`, `classification`, `scan_id`;
//!   any other name becomes a scalar field of that name.
//! - A first data line holding one integer is a PTS point count (used only to size buffers).
//! - Without a header the column count of the first data line decides: 3 = `x y z`;
//!   4 = `x y z intensity`; 6 = `x y z r g b` when one of the last three exceeds 1, else
//!   `x y z nx ny nz`; 7 = `x y z intensity r g b` (the PTS layout); 9 = `x y z r g b nx ny nz`;
//!   any other count ≥ 3 = `x y z` then scalar fields `column_4`, `column_5`, ….
//! - Every data line must have at least as many columns as the layout; extra columns are ignored.
//!
//! Writing: `# origin`, a `//` header naming the columns, then one line per point with
//! shortest round-trip decimals: `x y z [r g b] [intensity] [classification] [scan_id]
//! [nx ny nz] [scalars…]`.

use super::text::{lines, parse_f64, write_f64};
use super::{Format, IoError, Position};
use crate::tolerance::suggested_origin;
use crate::{PointCloud, ScalarField};
use glam::DVec3;
use std::io::Write;
use std::path::Path;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Col {
    X,
    Y,
    Z,
    Nx,
    Ny,
    Nz,
    R,
    G,
    B,
    Intensity,
    Class,
    ScanId,
    Scalar(usize),
}

fn split(line: &str) -> impl Iterator<Item = &str> {
    line.split(|c: char| c.is_whitespace() || c == ',' || c == ';')
        .filter(|t| !t.is_empty())
}

fn layout_from_names(names: &[&str], scalar_names: &mut Vec<String>) -> Vec<Col> {
    names
        .iter()
        .map(|n| match n.to_ascii_lowercase().as_str() {
            "x" => Col::X,
            "y" => Col::Y,
            "z" => Col::Z,
            "nx" | "normal_x" => Col::Nx,
            "ny" | "normal_y" => Col::Ny,
            "nz" | "normal_z" => Col::Nz,
            "r" | "red" => Col::R,
            "g" | "green" => Col::G,
            "b" | "blue" => Col::B,
            "intensity" | "i" => Col::Intensity,
            "classification" => Col::Class,
            "scan_id" => Col::ScanId,
            _ => {
                scalar_names.push(n.to_string());
                Col::Scalar(scalar_names.len() - 1)
            }
        })
        .collect()
}

fn layout_from_values(vals: &[f64], scalar_names: &mut Vec<String>) -> Vec<Col> {
    use Col::*;
    match vals.len() {
        3 => vec![X, Y, Z],
        4 => vec![X, Y, Z, Intensity],
        6 if vals[3..6].iter().any(|&v| v > 1.0) => vec![X, Y, Z, R, G, B],
        6 => vec![X, Y, Z, Nx, Ny, Nz],
        7 => vec![X, Y, Z, Intensity, R, G, B],
        9 => vec![X, Y, Z, R, G, B, Nx, Ny, Nz],
        n => {
            let mut l = vec![X, Y, Z];
            for k in 3..n {
                scalar_names.push(format!("column_{}", k + 1));
                l.push(Scalar(scalar_names.len() - 1));
            }
            l
        }
    }
}

/// Reads an XYZ/PTS text cloud.
pub(crate) fn read(bytes: &[u8], path: &Path, format: Format) -> Result<PointCloud, IoError> {
    let perr = |line: u64, m: String| IoError::parse(path, format, Position::Line(line), m);
    let mut origin: Option<DVec3> = None;
    let mut layout: Option<Vec<Col>> = None;
    let mut scalar_names = Vec::new();
    let mut cloud = PointCloud::default();
    let (mut nrm, mut col, mut int, mut cls, mut sid) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut scal: Vec<Vec<f64>> = Vec::new();
    let mut seen_data = false;
    let mut vals: Vec<f64> = Vec::new();
    for (no, raw) in lines(bytes) {
        let line = String::from_utf8_lossy(raw);
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        if let Some(c) = line.strip_prefix('#') {
            let mut w = c.split_whitespace();
            if w.next() == Some("origin") && cloud.positions.is_empty() {
                let v: Vec<f64> = w.filter_map(|t| t.parse().ok()).collect();
                if let [x, y, z] = v[..]
                    && DVec3::new(x, y, z).is_finite()
                {
                    origin = Some(DVec3::new(x, y, z));
                }
            }
            continue;
        }
        if let Some(h) = line.strip_prefix("//") {
            if layout.is_none() && !seen_data {
                let names: Vec<&str> = split(h).collect();
                layout = Some(layout_from_names(&names, &mut scalar_names));
            }
            continue;
        }
        vals.clear();
        let mut non_numeric = None;
        for t in split(line) {
            match parse_f64(t.as_bytes()) {
                Some(v) => vals.push(v),
                None => {
                    non_numeric.get_or_insert(t);
                }
            }
        }
        if let Some(t) = non_numeric {
            if layout.is_none() && !seen_data {
                let names: Vec<&str> = split(line).collect();
                layout = Some(layout_from_names(&names, &mut scalar_names));
                continue;
            }
            return Err(perr(no, format!("`{t}` is not a number")));
        }
        if !seen_data && layout.is_none() && vals.len() == 1 && vals[0].fract() == 0.0 {
            // PTS point count.
            seen_data = true;
            let hint = (vals[0].max(0.0) as usize).min(bytes.len() / 6);
            cloud.positions.reserve(hint);
            continue;
        }
        seen_data = true;
        let l = layout.get_or_insert_with(|| layout_from_values(&vals, &mut scalar_names));
        if scal.len() != scalar_names.len() {
            scal.resize(scalar_names.len(), Vec::new());
        }
        if !l.contains(&Col::Z) || !l.contains(&Col::X) || !l.contains(&Col::Y) {
            return Err(perr(no, "the header names no x, y and z columns".into()));
        }
        if vals.len() < l.len() {
            return Err(perr(
                no,
                format!(
                    "point {}: expected {} columns, found {}",
                    cloud.positions.len(),
                    l.len(),
                    vals.len()
                ),
            ));
        }
        let (mut p, mut n, mut c) = (DVec3::ZERO, DVec3::ZERO, [0u8; 3]);
        let to_u8 = |v: f64| {
            if v.is_nan() {
                0
            } else {
                v.round().clamp(0.0, 255.0) as u8
            }
        };
        for (&k, &v) in l.iter().zip(&vals) {
            match k {
                Col::X => p.x = v,
                Col::Y => p.y = v,
                Col::Z => p.z = v,
                Col::Nx => n.x = v,
                Col::Ny => n.y = v,
                Col::Nz => n.z = v,
                Col::R => c[0] = to_u8(v),
                Col::G => c[1] = to_u8(v),
                Col::B => c[2] = to_u8(v),
                Col::Intensity => int.push(v as f32),
                Col::Class => cls.push(to_u8(v)),
                Col::ScanId => sid.push(v.clamp(0.0, u32::MAX as f64) as u32),
                Col::Scalar(s) => {
                    if let Some(f) = scal.get_mut(s) {
                        f.push(v);
                    }
                }
            }
        }
        if !p.is_finite() {
            return Err(perr(
                no,
                format!(
                    "point {} has a non-finite coordinate",
                    cloud.positions.len()
                ),
            ));
        }
        let o = *origin.get_or_insert_with(|| suggested_origin(p));
        cloud.positions.push(p - o);
        if l.contains(&Col::Nx) {
            nrm.push(n);
        }
        if l.contains(&Col::R) {
            col.push(c);
        }
    }
    let n = cloud.positions.len();
    let l = layout.unwrap_or_default();
    cloud.origin = origin.unwrap_or(DVec3::ZERO);
    let full = |len: usize| len == n && n > 0;
    cloud.normals = (l.contains(&Col::Nx) && full(nrm.len())).then_some(nrm);
    cloud.colors = (l.contains(&Col::R) && full(col.len())).then_some(col);
    cloud.intensity = full(int.len()).then_some(int);
    cloud.classification = full(cls.len()).then_some(cls);
    cloud.scan_id = full(sid.len()).then_some(sid);
    cloud.scalars = scalar_names
        .into_iter()
        .zip(scal)
        .filter(|(_, v)| v.len() == n)
        .map(|(name, values)| ScalarField { name, values })
        .collect();
    Ok(cloud)
}

/// Writes a cloud as text columns (see the module docs).
pub(crate) fn write(w: &mut impl Write, c: &PointCloud) -> std::io::Result<()> {
    c.validate()
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e.to_string()))?;
    w.write_all(b"# written by montedoro\n# origin")?;
    for x in c.origin.to_array() {
        w.write_all(b" ")?;
        write_f64(w, x)?;
    }
    w.write_all(b"\n//x y z")?;
    if c.colors.is_some() {
        w.write_all(b" r g b")?;
    }
    if c.intensity.is_some() {
        w.write_all(b" intensity")?;
    }
    if c.classification.is_some() {
        w.write_all(b" classification")?;
    }
    if c.scan_id.is_some() {
        w.write_all(b" scan_id")?;
    }
    if c.normals.is_some() {
        w.write_all(b" nx ny nz")?;
    }
    for s in &c.scalars {
        let name: String = s
            .name
            .chars()
            .map(|ch| {
                if ch.is_whitespace() || ch == ',' || ch == ';' {
                    '_'
                } else {
                    ch
                }
            })
            .collect();
        let name = if name.is_empty() {
            "scalar".to_string()
        } else {
            name
        };
        write!(w, " {name}")?;
    }
    w.write_all(b"\n")?;
    for i in 0..c.len() {
        let p = super::absolute(c.origin, c.positions[i]);
        write_f64(w, p.x)?;
        w.write_all(b" ")?;
        write_f64(w, p.y)?;
        w.write_all(b" ")?;
        write_f64(w, p.z)?;
        if let Some(col) = &c.colors {
            write!(w, " {} {} {}", col[i][0], col[i][1], col[i][2])?;
        }
        if let Some(v) = &c.intensity {
            w.write_all(b" ")?;
            write_f64(w, f64::from(v[i]))?;
        }
        if let Some(v) = &c.classification {
            write!(w, " {}", v[i])?;
        }
        if let Some(v) = &c.scan_id {
            write!(w, " {}", v[i])?;
        }
        if let Some(n) = &c.normals {
            for x in n[i].to_array() {
                w.write_all(b" ")?;
                write_f64(w, x)?;
            }
        }
        for s in &c.scalars {
            w.write_all(b" ")?;
            write_f64(w, s.values[i])?;
        }
        w.write_all(b"\n")?;
    }
    Ok(())
}
