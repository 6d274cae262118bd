//! PCD (Point Cloud Library) reader: `DATA ascii`, `binary` and `binary_compressed` (LZF, with
//! a bounds-checked decompressor written here).
//!
//! Fields: `x y z` (required), `normal_x normal_y normal_z`, `rgb`/`rgba` (packed into a
//! 4-byte float or unsigned int as `0xAARRGGBB`), `intensity`; `_` padding is skipped; any other
//! single-count field becomes a scalar field of that name; multi-count fields (descriptors) are
//! skipped. Any SIZE/TYPE (I/U 1,2,4,8; F 4,8) and COUNT. Points with a NaN coordinate are
//! skipped in organised clouds (`HEIGHT` > 1, PCL's marker for a missing return) and are an
//! error otherwise. The origin comes from the first valid point.

use super::text::parse_f64;
use super::{Format, IoError, Position};
use crate::tolerance::suggested_origin;
use crate::{PointCloud, ScalarField};
use glam::DVec3;
use std::path::Path;

#[derive(Debug, Clone)]
struct Field {
    name: String,
    size: usize,
    ty: u8,
    count: usize,
    /// Byte offset inside an AoS record.
    offset: usize,
}

fn perr(path: &Path, position: Position, message: impl Into<String>) -> IoError {
    IoError::parse(path, Format::Pcd, position, message)
}

/// Decodes one value of `f` from `b` (little endian); `None` for an unknown type/size.
fn value(b: &[u8], ty: u8, size: usize) -> Option<f64> {
    let a = |n: usize| b.get(..n);
    Some(match (ty, size) {
        (b'F', 4) => f32::from_le_bytes(a(4)?.try_into().ok()?) as f64,
        (b'F', 8) => f64::from_le_bytes(a(8)?.try_into().ok()?),
        (b'U', 1) => *b.first()? as f64,
        (b'U', 2) => u16::from_le_bytes(a(2)?.try_into().ok()?) as f64,
        (b'U', 4) => u32::from_le_bytes(a(4)?.try_into().ok()?) as f64,
        (b'U', 8) => u64::from_le_bytes(a(8)?.try_into().ok()?) as f64,
        (b'I', 1) => *b.first()? as i8 as f64,
        (b'I', 2) => i16::from_le_bytes(a(2)?.try_into().ok()?) as f64,
        (b'I', 4) => i32::from_le_bytes(a(4)?.try_into().ok()?) as f64,
        (b'I', 8) => i64::from_le_bytes(a(8)?.try_into().ok()?) as f64,
        _ => return None,
    })
}

/// Packed colour bits of an `rgb`/`rgba` field value as stored.
fn rgb_bits(b: &[u8]) -> [u8; 3] {
    match b.get(..4) {
        Some(s) => [s[2], s[1], s[0]],
        None => [0; 3],
    }
}

/// LZF decompression (liblzf format) into exactly `out_len` bytes. Every read and back
/// reference is bounds-checked; `Err` carries the input offset of the problem.
pub(crate) fn lzf_decompress(
    input: &[u8],
    out_len: usize,
) -> Result<Vec<u8>, (usize, &'static str)> {
    let mut out = Vec::with_capacity(out_len);
    let mut ip = 0usize;
    while ip < input.len() {
        let ctrl = input[ip] as usize;
        ip += 1;
        if ctrl < 32 {
            let len = ctrl + 1;
            let lit = input
                .get(ip..ip + len)
                .ok_or((ip, "literal run past the end of the compressed data"))?;
            if out.len() + len > out_len {
                return Err((ip, "decompressed data longer than declared"));
            }
            out.extend_from_slice(lit);
            ip += len;
        } else {
            let mut len = ctrl >> 5;
            if len == 7 {
                len += *input.get(ip).ok_or((ip, "back reference cut short"))? as usize;
                ip += 1;
            }
            let low = *input.get(ip).ok_or((ip, "back reference cut short"))? as usize;
            ip += 1;
            len += 2;
            let dist = ((ctrl & 0x1f) << 8) + low + 1;
            if dist > out.len() {
                return Err((ip, "back reference before the start of the output"));
            }
            if out.len() + len > out_len {
                return Err((ip, "decompressed data longer than declared"));
            }
            let start = out.len() - dist;
            for k in 0..len {
                let b = out[start + k];
                out.push(b);
            }
        }
    }
    if out.len() != out_len {
        return Err((ip, "decompressed data shorter than declared"));
    }
    Ok(out)
}

/// Reads a PCD cloud.
pub(crate) fn read(bytes: &[u8], path: &Path) -> Result<PointCloud, IoError> {
    let mut names: Vec<String> = Vec::new();
    let mut sizes: Vec<usize> = Vec::new();
    let mut types: Vec<u8> = Vec::new();
    let mut counts: Vec<usize> = Vec::new();
    let (mut width, mut height, mut points) = (None::<u64>, None::<u64>, None::<u64>);
    let mut data = None;
    let mut pos = 0usize;
    let mut line_no = 0u64;
    while data.is_none() {
        line_no += 1;
        let rest = bytes.get(pos..).unwrap_or(&[]);
        if rest.is_empty() {
            return Err(perr(
                path,
                Position::Line(line_no),
                "header ends without a DATA line",
            ));
        }
        let nl = rest.iter().position(|&b| b == b'\n').unwrap_or(rest.len());
        let line = String::from_utf8_lossy(&rest[..nl]).trim().to_string();
        pos += (nl + 1).min(rest.len());
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut w = line.split_whitespace();
        let kw = w.next().unwrap_or("");
        let vals: Vec<&str> = w.collect();
        let at = Position::Line(line_no);
        let nums = |what: &str| -> Result<Vec<usize>, IoError> {
            vals.iter()
                .map(|v| {
                    v.parse::<usize>()
                        .map_err(|_| perr(path, at, format!("{what}: `{v}` is not a count")))
                })
                .collect()
        };
        let one = |what: &str| -> Result<u64, IoError> {
            vals.first()
                .and_then(|v| v.parse::<u64>().ok())
                .ok_or_else(|| perr(path, at, format!("{what}: expected a count")))
        };
        match kw {
            "VERSION" | "VIEWPOINT" => {}
            "FIELDS" | "COLUMNS" => names = vals.iter().map(|s| s.to_string()).collect(),
            "SIZE" => sizes = nums("SIZE")?,
            "TYPE" => {
                types = vals
                    .iter()
                    .map(|s| s.bytes().next().unwrap_or(b'?'))
                    .collect()
            }
            "COUNT" => counts = nums("COUNT")?,
            "WIDTH" => width = Some(one("WIDTH")?),
            "HEIGHT" => height = Some(one("HEIGHT")?),
            "POINTS" => points = Some(one("POINTS")?),
            "DATA" => data = Some(vals.first().map(|s| s.to_string()).unwrap_or_default()),
            other => return Err(perr(path, at, format!("unknown header keyword `{other}`"))),
        }
    }
    let header_line = line_no;
    let at = Position::Line(header_line);
    if counts.is_empty() {
        counts = vec![1; names.len()];
    }
    if sizes.len() != names.len() || types.len() != names.len() || counts.len() != names.len() {
        return Err(perr(
            path,
            at,
            format!(
                "FIELDS has {} entries but SIZE {}, TYPE {}, COUNT {}",
                names.len(),
                sizes.len(),
                types.len(),
                counts.len()
            ),
        ));
    }
    let height = height.unwrap_or(1);
    let n = match (points, width) {
        (Some(p), _) => p,
        (None, Some(w)) => w.saturating_mul(height),
        _ => return Err(perr(path, at, "header gives neither POINTS nor WIDTH")),
    };
    let organised = height > 1;
    let mut fields = Vec::new();
    let mut offset = 0usize;
    for i in 0..names.len() {
        let f = Field {
            name: names[i].clone(),
            size: sizes[i],
            ty: types[i],
            count: counts[i],
            offset,
        };
        if value(&[0u8; 8], f.ty, f.size).is_none() {
            return Err(perr(
                path,
                at,
                format!(
                    "field `{}`: unsupported TYPE/SIZE {} {}",
                    f.name, f.ty as char, f.size
                ),
            ));
        }
        offset = offset
            .checked_add(f.size.saturating_mul(f.count))
            .ok_or_else(|| perr(path, at, "record size overflows"))?;
        fields.push(f);
    }
    let record = offset;
    let find = |name: &str| fields.iter().position(|f| f.name == name && f.count >= 1);
    let (Some(fx), Some(fy), Some(fz)) = (find("x"), find("y"), find("z")) else {
        return Err(perr(path, at, "FIELDS lacks one of x, y, z"));
    };
    let normals = match (find("normal_x"), find("normal_y"), find("normal_z")) {
        (Some(a), Some(b), Some(c)) => Some([a, b, c]),
        _ => None,
    };
    let fcol = find("rgb").or_else(|| find("rgba"));
    let fint = find("intensity");
    let scalar_fields: Vec<usize> = (0..fields.len())
        .filter(|&i| {
            let f = &fields[i];
            f.count == 1
                && f.name != "_"
                && ![Some(fx), Some(fy), Some(fz), fcol, fint].contains(&Some(i))
                && normals.is_none_or(|nn| !nn.contains(&i))
        })
        .collect();
    let body = bytes.get(pos..).unwrap_or(&[]);
    let enc = data.unwrap_or_default();
    let cap = (n as usize).min(body.len() / record.max(1)).min(body.len());

    // Accessor: the bytes of field `fi`, element 0, of point `i`.
    enum Layout<'a> {
        Aos(&'a [u8]),
        Soa(Vec<u8>, Vec<usize>),
    }
    let layout = match enc.as_str() {
        "binary" => {
            let need = (n as u128) * (record as u128);
            if (body.len() as u128) < need {
                let whole = body.len() / record.max(1);
                return Err(perr(
                    path,
                    Position::Byte((pos + whole * record) as u64),
                    format!("expected {n} records of {record} bytes, file ends after {whole}"),
                ));
            }
            Layout::Aos(&body[..need as usize])
        }
        "binary_compressed" => {
            let word = |k: usize| {
                body.get(k..k + 4)
                    .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
            };
            let (Some(csize), Some(usize_)) = (word(0), word(4)) else {
                return Err(perr(
                    path,
                    Position::Byte(pos as u64),
                    "binary_compressed: expected compressed and uncompressed sizes, file ends",
                ));
            };
            let need = (n as u128) * (record as u128);
            if usize_ as u128 != need {
                return Err(perr(
                    path,
                    Position::Byte(pos as u64 + 4),
                    format!(
                        "binary_compressed: uncompressed size {usize_} does not match {n} points of {record} bytes"
                    ),
                ));
            }
            let Some(comp) = body.get(8..8 + csize) else {
                return Err(perr(
                    path,
                    Position::Byte(pos as u64),
                    format!(
                        "binary_compressed: {csize} compressed bytes declared, {} present",
                        body.len().saturating_sub(8)
                    ),
                ));
            };
            if usize_ > csize.saturating_mul(140).saturating_add(1024) {
                return Err(perr(
                    path,
                    Position::Byte(pos as u64 + 4),
                    format!("binary_compressed: {usize_} bytes cannot come from {csize} LZF bytes"),
                ));
            }
            let raw = lzf_decompress(comp, usize_).map_err(|(off, msg)| {
                perr(
                    path,
                    Position::Byte((pos + 8 + off) as u64),
                    format!("LZF: {msg}"),
                )
            })?;
            // Field-major: field k's block starts after all earlier fields' blocks.
            let mut starts = Vec::with_capacity(fields.len());
            let mut s = 0usize;
            for f in &fields {
                starts.push(s);
                s += f.size * f.count * n as usize;
            }
            Layout::Soa(raw, starts)
        }
        "ascii" => return read_ascii(body, path, &fields, n, organised, header_line + 1, cap),
        other => {
            return Err(perr(
                path,
                at,
                format!("DATA `{other}` (expected ascii, binary or binary_compressed)"),
            ));
        }
    };
    let get = |i: usize, fi: usize| -> &[u8] {
        let f = &fields[fi];
        match &layout {
            Layout::Aos(b) => b.get(i * record + f.offset..).unwrap_or(&[]),
            Layout::Soa(raw, starts) => raw.get(starts[fi] + i * f.size * f.count..).unwrap_or(&[]),
        }
    };
    let num = |i: usize, fi: usize| {
        let f = &fields[fi];
        value(get(i, fi), f.ty, f.size).unwrap_or(f64::NAN)
    };
    let mut b = Builder::new(
        cap,
        normals.is_some(),
        fcol.is_some(),
        fint.is_some(),
        &scalar_fields,
        &fields,
    );
    for i in 0..n as usize {
        let p = DVec3::new(num(i, fx), num(i, fy), num(i, fz));
        let nrm = normals.map(|[a, bb, c]| DVec3::new(num(i, a), num(i, bb), num(i, c)));
        let col = fcol.map(|c| rgb_bits(get(i, c)));
        let int = fint.map(|k| num(i, k));
        let sc: Vec<f64> = scalar_fields.iter().map(|&k| num(i, k)).collect();
        b.push(p, nrm, col, int, &sc, organised)
            .map_err(|m| perr(path, Position::Point(i as u64), m))?;
    }
    Ok(b.finish())
}

struct Builder {
    origin: Option<DVec3>,
    cloud: PointCloud,
    scalars: Vec<Vec<f64>>,
    names: Vec<String>,
    index: usize,
}

impl Builder {
    fn new(
        cap: usize,
        normals: bool,
        colors: bool,
        intensity: bool,
        sf: &[usize],
        fields: &[Field],
    ) -> Self {
        Builder {
            origin: None,
            cloud: PointCloud {
                positions: Vec::with_capacity(cap),
                normals: normals.then(|| Vec::with_capacity(cap)),
                colors: colors.then(|| Vec::with_capacity(cap)),
                intensity: intensity.then(|| Vec::with_capacity(cap)),
                ..Default::default()
            },
            scalars: sf.iter().map(|_| Vec::with_capacity(cap)).collect(),
            names: sf.iter().map(|&k| fields[k].name.clone()).collect(),
            index: 0,
        }
    }
    fn push(
        &mut self,
        p: DVec3,
        n: Option<DVec3>,
        c: Option<[u8; 3]>,
        int: Option<f64>,
        sc: &[f64],
        organised: bool,
    ) -> Result<(), String> {
        let i = self.index;
        self.index += 1;
        if !p.is_finite() {
            if organised && (p.x.is_nan() || p.y.is_nan() || p.z.is_nan()) {
                return Ok(());
            }
            return Err(format!("point {i} has a non-finite coordinate"));
        }
        let o = *self.origin.get_or_insert_with(|| suggested_origin(p));
        self.cloud.positions.push(p - o);
        if let (Some(v), Some(n)) = (self.cloud.normals.as_mut(), n) {
            v.push(n);
        }
        if let (Some(v), Some(c)) = (self.cloud.colors.as_mut(), c) {
            v.push(c);
        }
        if let (Some(v), Some(x)) = (self.cloud.intensity.as_mut(), int) {
            v.push(x as f32);
        }
        for (s, &x) in self.scalars.iter_mut().zip(sc) {
            s.push(x);
        }
        Ok(())
    }
    fn finish(mut self) -> PointCloud {
        self.cloud.origin = self.origin.unwrap_or(DVec3::ZERO);
        self.cloud.scalars = self
            .names
            .into_iter()
            .zip(self.scalars)
            .map(|(name, values)| ScalarField { name, values })
            .collect();
        self.cloud
    }
}

fn read_ascii(
    body: &[u8],
    path: &Path,
    fields: &[Field],
    n: u64,
    organised: bool,
    first_line: u64,
    cap: usize,
) -> Result<PointCloud, IoError> {
    // Column of element 0 of each field.
    let mut col = Vec::with_capacity(fields.len());
    let mut c = 0;
    for f in fields {
        col.push(c);
        c += f.count;
    }
    let width = c;
    let find = |name: &str| fields.iter().position(|f| f.name == name && f.count >= 1);
    let (fx, fy, fz) = (find("x"), find("y"), find("z"));
    let normals = match (find("normal_x"), find("normal_y"), find("normal_z")) {
        (Some(a), Some(b), Some(c)) => Some([a, b, c]),
        _ => None,
    };
    let fcol = find("rgb").or_else(|| find("rgba"));
    let fint = find("intensity");
    let sf: Vec<usize> = (0..fields.len())
        .filter(|&i| {
            fields[i].count == 1
                && fields[i].name != "_"
                && ![fx, fy, fz, fcol, fint].contains(&Some(i))
                && normals.is_none_or(|nn| !nn.contains(&i))
        })
        .collect();
    let mut b = Builder::new(
        cap,
        normals.is_some(),
        fcol.is_some(),
        fint.is_some(),
        &sf,
        fields,
    );
    let mut read = 0u64;
    let mut vals: Vec<f64> = Vec::with_capacity(width);
    for (k, line) in super::text::lines(body) {
        if read >= n {
            break;
        }
        let no = first_line + k - 1;
        let toks: Vec<&[u8]> = line
            .split(|b| b.is_ascii_whitespace())
            .filter(|t| !t.is_empty())
            .collect();
        if toks.is_empty() {
            continue;
        }
        if toks.len() < width {
            return Err(perr(
                path,
                Position::Line(no),
                format!(
                    "point {read}: expected {width} values, found {}",
                    toks.len()
                ),
            ));
        }
        vals.clear();
        for t in &toks[..width] {
            vals.push(parse_f64(t).ok_or_else(|| {
                perr(
                    path,
                    Position::Line(no),
                    format!(
                        "point {read}: `{}` is not a number",
                        String::from_utf8_lossy(t)
                    ),
                )
            })?);
        }
        let v = |fi: Option<usize>| {
            fi.and_then(|f| vals.get(col[f]).copied())
                .unwrap_or(f64::NAN)
        };
        let p = DVec3::new(v(fx), v(fy), v(fz));
        let nrm = normals.map(|[a, bb, c]| DVec3::new(v(Some(a)), v(Some(bb)), v(Some(c))));
        let color = fcol.map(|fc| {
            let x = v(Some(fc));
            let bits = if fields[fc].ty == b'F' {
                (x as f32).to_bits()
            } else {
                x as u32
            };
            rgb_bits(&bits.to_le_bytes())
        });
        let int = fint.map(|f| v(Some(f)));
        let sc: Vec<f64> = sf.iter().map(|&f| v(Some(f))).collect();
        b.push(p, nrm, color, int, &sc, organised)
            .map_err(|m| perr(path, Position::Line(no), m))?;
        read += 1;
    }
    if read < n {
        return Err(perr(
            path,
            Position::Line(first_line + super::text::lines(body).count() as u64),
            format!("expected {n} points, file ends after {read}"),
        ));
    }
    Ok(b.finish())
}
