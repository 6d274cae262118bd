//! PLY reader (ascii, binary little and big endian) and binary little-endian writer.
//!
//! Reading:
//! - Any element order and property layout; all scalar types and their `int8`… aliases; list
//!   properties with any count/item types. Unknown elements (e.g. `camera`) are walked and
//!   skipped, so truncation anywhere is detected.
//! - Vertex properties: `x y z` (required), `nx ny nz` (or `normal_x`…) normals,
//!   `red green blue` (or `r g b`, `diffuse_*`; integer types as 0..255, 16-bit ones scaled
//!   down, float types as 0..1), `intensity`, `classification`, `scan_id`; `alpha` is dropped;
//!   every other scalar property becomes a scalar field (`scalar_NAME` is named `NAME`,
//!   `quality`, `confidence`, `flags`… keep their names). List properties of vertices are skipped.
//! - Faces: the `face` element's `vertex_indices` (or `vertex_index`) list; a `group` face
//!   property gives face groups, named by `comment group_name INDEX NAME` lines.
//!   A `tristrips` element (strips restarted by `-1`, winding alternating) becomes triangles,
//!   degenerate ones (repeated vertex) dropped.
//! - `range_grid` (Stanford/Cyberware raw scans): for a cloud, only the vertices count. For a
//!   mesh without faces, the grid of `obj_info num_cols`×`num_rows` cells is triangulated:
//!   every 2×2 block of cells that all hold a vertex gives two triangles, split along the
//!   (r,c)–(r+1,c+1) diagonal, wound (r,c),(r+1,c),(r+1,c+1) and (r,c),(r+1,c+1),(r,c+1).
//!   No edge-length filter is applied across depth jumps.
//! - `comment origin X Y Z` (written by us) sets the origin; otherwise it comes from the
//!   first vertex via [`crate::tolerance::suggested_origin`].
//! - Binary vertex elements made only of scalars are parsed as fixed-stride records, in
//!   parallel chunks for large files (results do not depend on the thread count).
//!
//! Writing: binary little endian, `double` positions (survey precision; lossless with the
//! origin comment) and normals, `uchar` colours, `float` intensity, `uchar` classification,
//! `uint` scan_id, `double scalar_NAME` per scalar field (characters other than letters, digits,
//! `_`, `-`, `.` in names become `_`).

use super::text::{Tokens, parse_f64, parse_i64};
use super::{Format, IoError, Position};
use crate::tolerance::suggested_origin;
use crate::{Faces, Mesh, PointCloud, ScalarField};
use glam::DVec3;
use rayon::prelude::*;
use std::io::Write;
use std::path::Path;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Ty {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Ty {
    fn parse(s: &str) -> Option<Ty> {
        Some(match s {
            "char" | "int8" => Ty::I8,
            "uchar" | "uint8" => Ty::U8,
            "short" | "int16" => Ty::I16,
            "ushort" | "uint16" => Ty::U16,
            "int" | "int32" => Ty::I32,
            "uint" | "uint32" => Ty::U32,
            "float" | "float32" => Ty::F32,
            "double" | "float64" => Ty::F64,
            _ => return None,
        })
    }
    fn size(self) -> usize {
        match self {
            Ty::I8 | Ty::U8 => 1,
            Ty::I16 | Ty::U16 => 2,
            Ty::I32 | Ty::U32 | Ty::F32 => 4,
            Ty::F64 => 8,
        }
    }
    fn is_float(self) -> bool {
        matches!(self, Ty::F32 | Ty::F64)
    }
}

#[derive(Debug, Clone)]
enum Prop {
    Scalar { name: String, ty: Ty },
    List { name: String, count: Ty, item: Ty },
}

#[derive(Debug, Clone)]
struct Element {
    name: String,
    count: u64,
    props: Vec<Prop>,
}

impl Element {
    /// Record size when every property is a scalar.
    fn fixed_stride(&self) -> Option<usize> {
        self.props
            .iter()
            .map(|p| match p {
                Prop::Scalar { ty, .. } => Some(ty.size()),
                Prop::List { .. } => None,
            })
            .sum()
    }
    /// Fewest bytes one record can take (binary: sizes; ascii: one byte per token).
    fn min_record(&self, ascii: bool) -> usize {
        if ascii {
            return self.props.len().max(1);
        }
        self.props
            .iter()
            .map(|p| match p {
                Prop::Scalar { ty, .. } => ty.size(),
                Prop::List { count, .. } => count.size(),
            })
            .sum::<usize>()
            .max(1)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Encoding {
    Ascii,
    Le,
    Be,
}

struct Header {
    encoding: Encoding,
    elements: Vec<Element>,
    origin: Option<DVec3>,
    group_names: Vec<(u32, String)>,
    num_cols: Option<u64>,
    num_rows: Option<u64>,
    body_start: usize,
    /// Line number of the first body line (for ascii positions).
    body_line: u64,
}

fn perr(path: &Path, position: Position, message: impl Into<String>) -> IoError {
    IoError::parse(path, Format::Ply, position, message)
}

fn parse_header(bytes: &[u8], path: &Path) -> Result<Header, IoError> {
    if !(bytes.starts_with(b"ply\n") || bytes.starts_with(b"ply\r")) {
        return Err(perr(
            path,
            Position::Line(1),
            "not a PLY file: the first line must be `ply`",
        ));
    }
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    let mut origin = None;
    let mut group_names = Vec::new();
    let mut num_cols = None;
    let mut num_rows = None;
    let mut pos = 0usize;
    let mut line_no = 0u64;
    loop {
        line_no += 1;
        let rest = bytes.get(pos..).unwrap_or(&[]);
        let Some(nl) = rest.iter().position(|&b| b == b'\n') else {
            return Err(perr(
                path,
                Position::Line(line_no),
                "header ends without an `end_header` line",
            ));
        };
        let raw = &rest[..nl];
        pos += nl + 1;
        let raw = raw.strip_suffix(b"\r").unwrap_or(raw);
        let line = String::from_utf8_lossy(raw);
        let mut words = line.split_whitespace();
        let Some(kw) = words.next() else { continue };
        let at = Position::Line(line_no);
        match kw {
            "ply" if line_no == 1 => {}
            "format" => {
                let enc = match words.next() {
                    Some("ascii") => Encoding::Ascii,
                    Some("binary_little_endian") => Encoding::Le,
                    Some("binary_big_endian") => Encoding::Be,
                    other => {
                        return Err(perr(
                            path,
                            at,
                            format!(
                                "unknown PLY format `{}` (expected ascii, binary_little_endian or binary_big_endian)",
                                other.unwrap_or("")
                            ),
                        ));
                    }
                };
                encoding = Some(enc);
            }
            "comment" => {
                let mut w = words.clone();
                match w.next() {
                    Some("origin") => {
                        let v: Vec<f64> = w.filter_map(|t| t.parse::<f64>().ok()).collect();
                        if let [x, y, z] = v[..] {
                            let o = DVec3::new(x, y, z);
                            if o.is_finite() {
                                origin = Some(o);
                            }
                        }
                    }
                    Some("group_name") => {
                        if let Some(Ok(i)) = w.next().map(str::parse::<u32>) {
                            let name: Vec<&str> = w.collect();
                            group_names.push((i, name.join(" ")));
                        }
                    }
                    _ => {}
                }
            }
            "obj_info" => {
                let mut w = words.clone();
                let key = w.next();
                let val = w.next().and_then(|v| v.parse::<u64>().ok());
                match key {
                    Some("num_cols") => num_cols = val,
                    Some("num_rows") => num_rows = val,
                    _ => {}
                }
            }
            "element" => {
                let (Some(name), Some(count)) = (words.next(), words.next()) else {
                    return Err(perr(path, at, "expected `element NAME COUNT`"));
                };
                let Ok(count) = count.parse::<u64>() else {
                    return Err(perr(
                        path,
                        at,
                        format!("element `{name}`: count `{count}` is not a non-negative integer"),
                    ));
                };
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    props: Vec::new(),
                });
            }
            "property" => {
                let Some(el) = elements.last_mut() else {
                    return Err(perr(path, at, "`property` before any `element`"));
                };
                let w: Vec<&str> = words.collect();
                let bad_ty = |t: &str| {
                    perr(
                        path,
                        at,
                        format!("unknown property type `{t}` in element `{}`", el.name),
                    )
                };
                let prop = match w[..] {
                    ["list", ct, it, name] => Prop::List {
                        name: name.to_string(),
                        count: Ty::parse(ct).ok_or_else(|| bad_ty(ct))?,
                        item: Ty::parse(it).ok_or_else(|| bad_ty(it))?,
                    },
                    [ty, name] if ty != "list" => Prop::Scalar {
                        name: name.to_string(),
                        ty: Ty::parse(ty).ok_or_else(|| bad_ty(ty))?,
                    },
                    _ => {
                        return Err(perr(
                            path,
                            at,
                            "expected `property TYPE NAME` or `property list COUNT_TYPE ITEM_TYPE NAME`",
                        ));
                    }
                };
                if let Prop::List { count, .. } = &prop
                    && count.is_float()
                {
                    return Err(perr(path, at, "a list count type must be an integer type"));
                }
                el.props.push(prop);
            }
            "end_header" => break,
            other => {
                return Err(perr(path, at, format!("unknown header keyword `{other}`")));
            }
        }
    }
    let Some(encoding) = encoding else {
        return Err(perr(path, Position::Line(2), "header has no `format` line"));
    };
    Ok(Header {
        encoding,
        elements,
        origin,
        group_names,
        num_cols,
        num_rows,
        body_start: pos,
        body_line: line_no + 1,
    })
}

/// Why a value could not be read.
enum Miss {
    End,
    Bad(String, Position),
}

/// A record source: ascii tokens or a binary cursor.
trait Src {
    fn position(&mut self) -> Position;
    fn scalar(&mut self, ty: Ty) -> Result<f64, Miss>;
    fn int(&mut self, ty: Ty) -> Result<i64, Miss>;
    fn skip_scalar(&mut self, ty: Ty) -> Result<(), Miss> {
        self.scalar(ty).map(|_| ())
    }
    /// Binary sources: claims the next `len` bytes as one block and returns their start in the
    /// body (`Err(start)` when the body is shorter). Text sources return `None`.
    fn region(&mut self, _len: u64) -> Option<Result<usize, usize>> {
        None
    }
}

struct Ascii<'a> {
    t: Tokens<'a>,
}

impl Src for Ascii<'_> {
    fn position(&mut self) -> Position {
        Position::Line(self.t.line())
    }
    fn scalar(&mut self, _ty: Ty) -> Result<f64, Miss> {
        let (tok, line) = self.t.next_token().ok_or(Miss::End)?;
        parse_f64(tok).ok_or_else(|| {
            Miss::Bad(
                String::from_utf8_lossy(tok).into_owned(),
                Position::Line(line),
            )
        })
    }
    fn int(&mut self, _ty: Ty) -> Result<i64, Miss> {
        let (tok, line) = self.t.next_token().ok_or(Miss::End)?;
        parse_i64(tok).ok_or_else(|| {
            Miss::Bad(
                String::from_utf8_lossy(tok).into_owned(),
                Position::Line(line),
            )
        })
    }
    fn skip_scalar(&mut self, _ty: Ty) -> Result<(), Miss> {
        self.t.next_token().map(|_| ()).ok_or(Miss::End)
    }
}

struct Bin<'a> {
    b: &'a [u8],
    pos: usize,
    base: usize,
    be: bool,
}

impl Bin<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], Miss> {
        let s = self.b.get(self.pos..self.pos + n).ok_or(Miss::End)?;
        self.pos += n;
        Ok(s)
    }
}

#[inline]
fn arr<const N: usize>(b: &[u8], off: usize) -> [u8; N] {
    let mut a = [0u8; N];
    if let Some(s) = b.get(off..off + N) {
        a.copy_from_slice(s);
    }
    a
}

/// Decodes a scalar of type `ty` at `off` in `b` (zero if out of range; callers check ranges).
#[inline]
fn decode(b: &[u8], off: usize, ty: Ty, be: bool) -> f64 {
    macro_rules! num {
        ($t:ty, $n:literal) => {{
            let a = arr::<$n>(b, off);
            (if be {
                <$t>::from_be_bytes(a)
            } else {
                <$t>::from_le_bytes(a)
            }) as f64
        }};
    }
    match ty {
        Ty::I8 => num!(i8, 1),
        Ty::U8 => num!(u8, 1),
        Ty::I16 => num!(i16, 2),
        Ty::U16 => num!(u16, 2),
        Ty::I32 => num!(i32, 4),
        Ty::U32 => num!(u32, 4),
        Ty::F32 => num!(f32, 4),
        Ty::F64 => num!(f64, 8),
    }
}

impl Src for Bin<'_> {
    fn position(&mut self) -> Position {
        Position::Byte((self.base + self.pos) as u64)
    }
    fn scalar(&mut self, ty: Ty) -> Result<f64, Miss> {
        let be = self.be;
        let s = self.take(ty.size())?;
        Ok(decode(s, 0, ty, be))
    }
    fn int(&mut self, ty: Ty) -> Result<i64, Miss> {
        let v = self.scalar(ty)?;
        if ty.is_float() && (v.fract() != 0.0 || !v.is_finite()) {
            let at = Position::Byte((self.base + self.pos - ty.size()) as u64);
            return Err(Miss::Bad(format!("{v}"), at));
        }
        Ok(v as i64)
    }
    fn skip_scalar(&mut self, ty: Ty) -> Result<(), Miss> {
        self.take(ty.size()).map(|_| ())
    }
    fn region(&mut self, len: u64) -> Option<Result<usize, usize>> {
        let start = self.pos;
        let fits = (self.b.len() - start.min(self.b.len())) as u64 >= len;
        Some(if fits {
            self.pos += len as usize;
            Ok(start)
        } else {
            Err(start)
        })
    }
}

fn miss_err(path: &Path, at: Position, what: &str, m: Miss) -> IoError {
    match m {
        Miss::End => perr(path, at, format!("{what}: file ends")),
        Miss::Bad(tok, at) => perr(
            path,
            at,
            format!("{what}: expected a number, found `{tok}`"),
        ),
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Target {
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
    Skip,
}

struct VertexLayout {
    targets: Vec<(Target, Ty)>,
    normals: bool,
    colors: bool,
    intensity: bool,
    class: bool,
    scan_id: bool,
    scalar_names: Vec<String>,
}

fn vertex_layout(el: &Element, path: &Path) -> Result<VertexLayout, IoError> {
    let mut l = VertexLayout {
        targets: Vec::new(),
        normals: false,
        colors: false,
        intensity: false,
        class: false,
        scan_id: false,
        scalar_names: Vec::new(),
    };
    let mut seen = [false; 9];
    for p in &el.props {
        let (name, ty) = match p {
            Prop::Scalar { name, ty } => (name.as_str(), *ty),
            Prop::List { count, .. } => {
                l.targets.push((Target::Skip, *count));
                continue;
            }
        };
        let t = match name {
            "x" => Target::X,
            "y" => Target::Y,
            "z" => Target::Z,
            "nx" | "normal_x" => Target::Nx,
            "ny" | "normal_y" => Target::Ny,
            "nz" | "normal_z" => Target::Nz,
            "red" | "r" | "diffuse_red" => Target::R,
            "green" | "g" | "diffuse_green" => Target::G,
            "blue" | "b" | "diffuse_blue" => Target::B,
            "alpha" | "a" | "diffuse_alpha" => Target::Skip,
            "intensity" => Target::Intensity,
            "classification" => Target::Class,
            "scan_id" => Target::ScanId,
            other => {
                let name = other.strip_prefix("scalar_").unwrap_or(other);
                l.scalar_names.push(name.to_string());
                Target::Scalar(l.scalar_names.len() - 1)
            }
        };
        let slot = match t {
            Target::X => Some(0),
            Target::Y => Some(1),
            Target::Z => Some(2),
            Target::Nx => Some(3),
            Target::Ny => Some(4),
            Target::Nz => Some(5),
            Target::R => Some(6),
            Target::G => Some(7),
            Target::B => Some(8),
            _ => None,
        };
        // A repeated standard property is kept as a scalar field rather than overwriting.
        let t = match slot {
            Some(s) if seen[s] => {
                l.scalar_names.push(name.to_string());
                Target::Scalar(l.scalar_names.len() - 1)
            }
            Some(s) => {
                seen[s] = true;
                t
            }
            None => t,
        };
        match t {
            Target::Intensity if l.intensity => {
                l.scalar_names.push(name.to_string());
                l.targets
                    .push((Target::Scalar(l.scalar_names.len() - 1), ty));
                continue;
            }
            Target::Intensity => l.intensity = true,
            Target::Class => l.class = true,
            Target::ScanId => l.scan_id = true,
            _ => {}
        }
        l.targets.push((t, ty));
    }
    if !(seen[0] && seen[1] && seen[2]) {
        return Err(perr(
            path,
            Position::Line(1),
            format!("element `{}` lacks one of the properties x, y, z", el.name),
        ));
    }
    l.normals = seen[3] && seen[4] && seen[5];
    l.colors = seen[6] && seen[7] && seen[8];
    if !l.normals {
        for t in &mut l.targets {
            if matches!(t.0, Target::Nx | Target::Ny | Target::Nz) {
                t.0 = Target::Skip;
            }
        }
    }
    if !l.colors {
        for t in &mut l.targets {
            if matches!(t.0, Target::R | Target::G | Target::B) {
                t.0 = Target::Skip;
            }
        }
    }
    Ok(l)
}

fn color_u8(v: f64, ty: Ty) -> u8 {
    let v = match ty {
        Ty::F32 | Ty::F64 => v * 255.0,
        Ty::U16 | Ty::I16 => v / 257.0,
        _ => v,
    };
    if v.is_nan() {
        0
    } else {
        v.round().clamp(0.0, 255.0) as u8
    }
}

/// Per-vertex outputs (absolute positions are converted to local on store).
#[derive(Default)]
struct VertexOut {
    pos: Vec<DVec3>,
    nrm: Vec<DVec3>,
    col: Vec<[u8; 3]>,
    int: Vec<f32>,
    cls: Vec<u8>,
    sid: Vec<u32>,
    scal: Vec<Vec<f64>>,
}

impl VertexOut {
    fn with_capacity(l: &VertexLayout, n: usize) -> Self {
        let c = |on: bool| if on { n } else { 0 };
        VertexOut {
            pos: Vec::with_capacity(n),
            nrm: Vec::with_capacity(c(l.normals)),
            col: Vec::with_capacity(c(l.colors)),
            int: Vec::with_capacity(c(l.intensity)),
            cls: Vec::with_capacity(c(l.class)),
            sid: Vec::with_capacity(c(l.scan_id)),
            scal: l
                .scalar_names
                .iter()
                .map(|_| Vec::with_capacity(n))
                .collect(),
        }
    }
    /// Stores one record given its property values; returns false when the position is not finite.
    #[inline]
    fn store(&mut self, l: &VertexLayout, vals: &[f64], origin: DVec3) -> bool {
        let mut p = DVec3::ZERO;
        let mut n = DVec3::ZERO;
        let mut c = [0u8; 3];
        for (&(t, ty), &v) in l.targets.iter().zip(vals) {
            match t {
                Target::X => p.x = v,
                Target::Y => p.y = v,
                Target::Z => p.z = v,
                Target::Nx => n.x = v,
                Target::Ny => n.y = v,
                Target::Nz => n.z = v,
                Target::R => c[0] = color_u8(v, ty),
                Target::G => c[1] = color_u8(v, ty),
                Target::B => c[2] = color_u8(v, ty),
                Target::Intensity => self.int.push(v as f32),
                Target::Class => self.cls.push(v.clamp(0.0, 255.0) as u8),
                Target::ScanId => self.sid.push(v.clamp(0.0, u32::MAX as f64) as u32),
                Target::Scalar(k) => {
                    if let Some(s) = self.scal.get_mut(k) {
                        s.push(v);
                    }
                }
                Target::Skip => {}
            }
        }
        self.pos.push(p - origin);
        if l.normals {
            self.nrm.push(n);
        }
        if l.colors {
            self.col.push(c);
        }
        p.is_finite()
    }
    fn append(&mut self, o: VertexOut) {
        self.pos.extend_from_slice(&o.pos);
        self.nrm.extend_from_slice(&o.nrm);
        self.col.extend_from_slice(&o.col);
        self.int.extend_from_slice(&o.int);
        self.cls.extend_from_slice(&o.cls);
        self.sid.extend_from_slice(&o.sid);
        for (a, b) in self.scal.iter_mut().zip(o.scal) {
            a.extend_from_slice(&b);
        }
    }
    fn into_cloud(self, l: &VertexLayout, origin: DVec3) -> PointCloud {
        PointCloud {
            origin,
            positions: self.pos,
            normals: l.normals.then_some(self.nrm),
            colors: l.colors.then_some(self.col),
            intensity: l.intensity.then_some(self.int),
            classification: l.class.then_some(self.cls),
            scan_id: l.scan_id.then_some(self.sid),
            scalars: l
                .scalar_names
                .iter()
                .cloned()
                .zip(self.scal)
                .map(|(name, values)| ScalarField { name, values })
                .collect(),
        }
    }
}

fn abs_of(l: &VertexLayout, vals: &[f64]) -> DVec3 {
    let mut p = DVec3::ZERO;
    for (&(t, _), &v) in l.targets.iter().zip(vals) {
        match t {
            Target::X => p.x = v,
            Target::Y => p.y = v,
            Target::Z => p.z = v,
            _ => {}
        }
    }
    p
}

/// Everything read from a PLY file.
pub(crate) struct PlyData {
    pub(crate) cloud: PointCloud,
    faces: Faces,
    face_groups: Option<Vec<u32>>,
    group_names: Vec<String>,
    grid: Option<(u64, u64, Vec<i64>)>,
}

impl PlyData {
    /// The mesh: vertices with normals/colours, faces (or the triangulated range grid).
    pub(crate) fn into_mesh(self) -> Mesh {
        let mut faces = self.faces;
        if faces.is_empty()
            && let Some((cols, rows, cells)) = &self.grid
        {
            faces = triangulate_grid(*cols as usize, *rows as usize, cells);
        }
        Mesh {
            origin: self.cloud.origin,
            positions: self.cloud.positions,
            faces,
            normals: self.cloud.normals,
            colors: self.cloud.colors,
            face_groups: self.face_groups,
            group_names: self.group_names,
        }
    }
}

fn triangulate_grid(cols: usize, rows: usize, cells: &[i64]) -> Faces {
    let mut f = Faces::new();
    let at = |r: usize, c: usize| -> Option<u32> {
        let v = *cells.get(r.checked_mul(cols)?.checked_add(c)?)?;
        (v >= 0).then_some(v as u32)
    };
    for r in 0..rows.saturating_sub(1) {
        for c in 0..cols.saturating_sub(1) {
            if let (Some(a), Some(b), Some(d), Some(e)) =
                (at(r, c), at(r, c + 1), at(r + 1, c), at(r + 1, c + 1))
            {
                f.push(&[a, d, e]);
                f.push(&[a, e, b]);
            }
        }
    }
    f
}

fn cap(count: u64, remaining: usize, min_record: usize) -> usize {
    (count.min((remaining / min_record.max(1)) as u64)) as usize
}

const PAR_MIN: usize = 200_000;
const CHUNK: usize = 1 << 16;

/// Reads a PLY file. With `want_faces` false, face-like elements are walked but not stored.
pub(crate) fn read(bytes: &[u8], path: &Path, want_faces: bool) -> Result<PlyData, IoError> {
    let h = parse_header(bytes, path)?;
    let body = bytes.get(h.body_start..).unwrap_or(&[]);
    match h.encoding {
        Encoding::Ascii => {
            let mut src = Ascii {
                t: Tokens::new(body, h.body_line, false),
            };
            read_body(&mut src, &h, body, path, want_faces)
        }
        Encoding::Le | Encoding::Be => {
            let mut src = Bin {
                b: body,
                pos: 0,
                base: h.body_start,
                be: h.encoding == Encoding::Be,
            };
            read_body(&mut src, &h, body, path, want_faces)
        }
    }
}

fn read_body<S: Src>(
    src: &mut S,
    h: &Header,
    body: &[u8],
    path: &Path,
    want_faces: bool,
) -> Result<PlyData, IoError> {
    let ascii = h.encoding == Encoding::Ascii;
    let Some(vertex_idx) = h.elements.iter().position(|e| e.name == "vertex") else {
        return Err(perr(path, Position::Line(1), "no `vertex` element"));
    };
    let layout = vertex_layout(&h.elements[vertex_idx], path)?;
    let n_vertices = h.elements[vertex_idx].count;
    let mut data = PlyData {
        cloud: PointCloud::default(),
        faces: Faces::new(),
        face_groups: None,
        group_names: Vec::new(),
        grid: None,
    };
    let mut vertex_cloud = None;
    for (ei, el) in h.elements.iter().enumerate() {
        if ei == vertex_idx {
            let fixed = el.fixed_stride().filter(|_| !ascii).and_then(|stride| {
                let len = (stride as u64).checked_mul(el.count)?;
                src.region(len).map(|r| (stride, r))
            });
            let cloud = match fixed {
                Some((stride, Ok(start))) => {
                    read_vertices_fixed(body, start, stride, el.count as usize, &layout, h, path)?
                }
                Some((stride, Err(start))) => {
                    let avail = body.len().saturating_sub(start);
                    let rec = avail / stride;
                    return Err(perr(
                        path,
                        Position::Byte((h.body_start + start + rec * stride) as u64),
                        format!(
                            "vertex {rec} of {}: expected a {stride}-byte record, file ends",
                            el.count
                        ),
                    ));
                }
                None => read_vertices_seq(src, el, &layout, h.origin, path, body.len())?,
            };
            vertex_cloud = Some(cloud);
            continue;
        }
        let kind = match el.name.as_str() {
            "face" => Some(FaceKind::Face),
            "tristrips" => Some(FaceKind::Strips),
            "range_grid" => Some(FaceKind::Grid),
            _ => None,
        };
        let list_idx = el.props.iter().position(|p| {
            matches!(p, Prop::List { name, .. } if name == "vertex_indices" || name == "vertex_index")
        });
        match (want_faces, kind, list_idx) {
            (true, Some(kind), Some(li)) => read_face_like(
                src,
                el,
                kind,
                li,
                n_vertices,
                ascii,
                &mut data,
                path,
                body.len(),
            )?,
            _ => skip_element(src, el, path, ascii)?,
        }
    }
    data.cloud = vertex_cloud.unwrap_or_default();
    if let Some(grid) = &mut data.grid {
        grid.0 = h.num_cols.unwrap_or(0);
        grid.1 = h.num_rows.unwrap_or(0);
    }
    if let Some(groups) = &data.face_groups {
        if groups.len() != data.faces.len() {
            data.face_groups = None;
        } else if let Some(mg) = groups.iter().max().copied() {
            let mut names: Vec<String> = (0..=mg).map(|i| format!("group{i}")).collect();
            for (i, n) in &h.group_names {
                if let Some(slot) = names.get_mut(*i as usize) {
                    slot.clone_from(n);
                }
            }
            data.group_names = names;
        }
    }
    Ok(data)
}

#[allow(clippy::too_many_arguments)] // internal helper; the arguments are the parse context
/// The error for vertex `i` (record at byte `at`) with the non-finite position `p`.
fn non_finite(path: &Path, at: usize, i: usize, p: DVec3) -> IoError {
    perr(
        path,
        Position::Byte(at as u64),
        format!(
            "vertex {i} has a non-finite coordinate ({}, {}, {})",
            p.x, p.y, p.z
        ),
    )
}

fn read_vertices_fixed(
    body: &[u8],
    start: usize,
    stride: usize,
    count: usize,
    layout: &VertexLayout,
    h: &Header,
    path: &Path,
) -> Result<PointCloud, IoError> {
    let be = h.encoding == Encoding::Be;
    let recs = body.get(start..start + stride * count).unwrap_or(&[]);
    let el_props = layout.targets.len();
    let mut offsets = Vec::with_capacity(el_props);
    let mut off = 0;
    for &(_, ty) in &layout.targets {
        offsets.push((off, ty));
        off += ty.size();
    }
    let decode_rec = |rec: &[u8], vals: &mut [f64]| {
        for (v, &(off, ty)) in vals.iter_mut().zip(&offsets) {
            *v = decode(rec, off, ty, be);
        }
    };
    let origin = h.origin.unwrap_or_else(|| match recs.get(..stride) {
        Some(rec) => {
            let mut vals = vec![0.0; el_props];
            decode_rec(rec, &mut vals);
            suggested_origin(abs_of(layout, &vals))
        }
        None => DVec3::ZERO,
    });
    // Fast path for the usual scanner layout: little-endian float x y z, optional uchar rgb,
    // nothing else kept.
    let find = |t: Target| {
        layout
            .targets
            .iter()
            .zip(&offsets)
            .find(|((tt, _), _)| *tt == t)
            .map(|(&(_, ty), &(off, _))| (off, ty))
    };
    let fast_xyz = match (find(Target::X), find(Target::Y), find(Target::Z)) {
        (Some((ox, Ty::F32)), Some((oy, Ty::F32)), Some((oz, Ty::F32))) if !be => {
            Some([ox, oy, oz])
        }
        _ => None,
    };
    let fast_rgb = match (find(Target::R), find(Target::G), find(Target::B)) {
        (Some((or, Ty::U8)), Some((og, Ty::U8)), Some((ob, Ty::U8))) => Some(Some([or, og, ob])),
        (None, None, None) => Some(None),
        _ => None,
    };
    let only_simple = layout.targets.iter().all(|(t, _)| {
        matches!(
            t,
            Target::X | Target::Y | Target::Z | Target::R | Target::G | Target::B | Target::Skip
        )
    });
    let fast = match (fast_xyz, fast_rgb, only_simple) {
        (Some(xyz), Some(rgb), true) => Some((xyz, rgb)),
        _ => None,
    };
    let decode_chunk = |ci: usize, chunk: &[u8]| -> Result<VertexOut, (usize, DVec3)> {
        let mut out = VertexOut::with_capacity(layout, chunk.len() / stride);
        if let Some(([ox, oy, oz], rgb)) = fast {
            let f = |rec: &[u8], o: usize| f32::from_le_bytes(arr::<4>(rec, o)) as f64;
            for (k, rec) in chunk.chunks_exact(stride).enumerate() {
                let p = DVec3::new(f(rec, ox), f(rec, oy), f(rec, oz));
                if !p.is_finite() {
                    return Err((ci * CHUNK + k, p));
                }
                out.pos.push(p - origin);
                if let Some([or, og, ob]) = rgb {
                    let c = |o: usize| rec.get(o).copied().unwrap_or(0);
                    out.col.push([c(or), c(og), c(ob)]);
                }
            }
            return Ok(out);
        }
        let mut vals = vec![0.0; el_props];
        for (k, rec) in chunk.chunks_exact(stride).enumerate() {
            decode_rec(rec, &mut vals);
            if !out.store(layout, &vals, origin) {
                return Err((ci * CHUNK + k, abs_of(layout, &vals)));
            }
        }
        Ok(out)
    };
    if let Some(([ox, oy, oz], rgb)) = fast
        && count >= PAR_MIN
    {
        // Large scanner clouds: decode straight into the final arrays in parallel (an indexed
        // collect writes each slot once; no per-chunk vectors to append, no zero-fill pass).
        let f = |rec: &[u8], o: usize| f32::from_le_bytes(arr::<4>(rec, o)) as f64;
        let mut out = VertexOut::with_capacity(layout, 0);
        let bad = std::sync::atomic::AtomicUsize::new(usize::MAX);
        out.pos = recs
            .par_chunks_exact(stride)
            .enumerate()
            .map(|(i, rec)| {
                let p = DVec3::new(f(rec, ox), f(rec, oy), f(rec, oz));
                if !p.is_finite() {
                    bad.fetch_min(i, std::sync::atomic::Ordering::Relaxed);
                }
                p - origin
            })
            .collect();
        let i = bad.into_inner();
        if i != usize::MAX {
            return Err(non_finite(
                path,
                h.body_start + start + i * stride,
                i,
                out.pos[i] + origin,
            ));
        }
        if let Some([or, og, ob]) = rgb {
            out.col = recs
                .par_chunks_exact(stride)
                .map(|rec| {
                    let g = |o: usize| rec.get(o).copied().unwrap_or(0);
                    [g(or), g(og), g(ob)]
                })
                .collect();
        }
        return Ok(out.into_cloud(layout, origin));
    }
    let results: Vec<Result<VertexOut, (usize, DVec3)>> = if count >= PAR_MIN {
        recs.par_chunks(CHUNK * stride)
            .enumerate()
            .map(|(ci, c)| decode_chunk(ci, c))
            .collect()
    } else {
        vec![decode_chunk(0, recs)]
    };
    let mut all: Option<VertexOut> = None;
    for r in results {
        match r {
            Err((i, p)) => {
                return Err(non_finite(path, h.body_start + start + i * stride, i, p));
            }
            Ok(o) => match &mut all {
                None => {
                    let mut first = VertexOut::with_capacity(layout, 0);
                    if count < PAR_MIN {
                        first = o;
                    } else {
                        first.pos.reserve_exact(count);
                        first.append(o);
                    }
                    all = Some(first);
                }
                Some(a) => a.append(o),
            },
        }
    }
    Ok(all
        .unwrap_or_else(|| VertexOut::with_capacity(layout, 0))
        .into_cloud(layout, origin))
}

fn read_vertices_seq<S: Src>(
    src: &mut S,
    el: &Element,
    layout: &VertexLayout,
    origin: Option<DVec3>,
    path: &Path,
    remaining: usize,
) -> Result<PointCloud, IoError> {
    let ascii = src.region(0).is_none();
    let n = cap(el.count, remaining, el.min_record(ascii));
    let mut out = VertexOut::with_capacity(layout, n);
    let mut vals = vec![0.0; el.props.len()];
    let mut origin = origin;
    for i in 0..el.count {
        let at = src.position();
        for (k, p) in el.props.iter().enumerate() {
            match p {
                Prop::Scalar { name, ty } => {
                    let v = src.scalar(*ty).map_err(|m| {
                        miss_err(
                            path,
                            src.position(),
                            &format!("vertex {i}: property `{name}`"),
                            m,
                        )
                    })?;
                    if let Some(slot) = vals.get_mut(k) {
                        *slot = v;
                    }
                }
                Prop::List { name, count, item } => {
                    let what = || format!("vertex {i}: list `{name}`");
                    let c = src
                        .int(*count)
                        .map_err(|m| miss_err(path, src.position(), &what(), m))?;
                    if c < 0 {
                        return Err(perr(
                            path,
                            src.position(),
                            format!("{}: negative count {c}", what()),
                        ));
                    }
                    for _ in 0..c {
                        src.skip_scalar(*item)
                            .map_err(|m| miss_err(path, src.position(), &what(), m))?;
                    }
                }
            }
        }
        let o = *origin.get_or_insert_with(|| suggested_origin(abs_of(layout, &vals)));
        if !out.store(layout, &vals, o) {
            let p = abs_of(layout, &vals);
            return Err(perr(
                path,
                at,
                format!(
                    "vertex {i} has a non-finite coordinate ({}, {}, {})",
                    p.x, p.y, p.z
                ),
            ));
        }
    }
    Ok(out.into_cloud(layout, origin.unwrap_or(DVec3::ZERO)))
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum FaceKind {
    Face,
    Strips,
    Grid,
}

#[allow(clippy::too_many_arguments)] // internal helper; the arguments are the parse context
fn read_face_like<S: Src>(
    src: &mut S,
    el: &Element,
    kind: FaceKind,
    li: usize,
    n_vertices: u64,
    ascii: bool,
    data: &mut PlyData,
    path: &Path,
    remaining: usize,
) -> Result<(), IoError> {
    let n = cap(el.count, remaining, el.min_record(ascii));
    let group_idx = (kind == FaceKind::Face)
        .then(|| {
            el.props.iter().position(
                |p| matches!(p, Prop::Scalar { name, .. } if name == "group" || name == "face_group"),
            )
        })
        .flatten();
    let mut groups = Vec::new();
    match kind {
        FaceKind::Face => {
            if data.faces.is_empty() {
                data.faces = Faces::with_capacity(n, 3);
            }
            if group_idx.is_some() {
                groups.reserve(n);
            }
        }
        FaceKind::Grid => {}
        FaceKind::Strips => {}
    }
    let mut cells: Vec<i64> = Vec::new();
    if kind == FaceKind::Grid {
        cells.reserve(n);
    }
    let label = match kind {
        FaceKind::Face => "face",
        FaceKind::Strips => "strip",
        FaceKind::Grid => "range_grid cell",
    };
    let max_index = n_vertices.min(u32::MAX as u64 + 1);
    let mut idx: Vec<i64> = Vec::new();
    for i in 0..el.count {
        for (k, p) in el.props.iter().enumerate() {
            match p {
                Prop::List { count, item, .. } if k == li => {
                    let c = src.int(*count).map_err(|m| {
                        miss_err(
                            path,
                            src.position(),
                            &format!("{label} {i}: vertex count"),
                            m,
                        )
                    })?;
                    if c < 0 {
                        return Err(perr(
                            path,
                            src.position(),
                            format!("{label} {i}: negative vertex count {c}"),
                        ));
                    }
                    idx.clear();
                    for _ in 0..c {
                        let at = src.position();
                        let v = src.int(*item).map_err(|m| {
                            miss_err(
                                path,
                                src.position(),
                                &format!("{label} {i}: expected {c} vertex indices"),
                                m,
                            )
                        })?;
                        let restart = kind == FaceKind::Strips && v == -1;
                        if !restart && (v < 0 || v as u64 >= max_index) {
                            return Err(perr(
                                path,
                                at,
                                format!(
                                    "{label} {i}: vertex index {v} out of range ({n_vertices} vertices)"
                                ),
                            ));
                        }
                        idx.push(v);
                    }
                    match kind {
                        FaceKind::Face => {
                            if c < 3 {
                                return Err(perr(
                                    path,
                                    src.position(),
                                    format!(
                                        "face {i} has {c} vertex indices; a face needs at least 3"
                                    ),
                                ));
                            }
                            let f: Vec<u32> = idx.iter().map(|&v| v as u32).collect();
                            data.faces.push(&f);
                        }
                        FaceKind::Strips => push_strip(&idx, &mut data.faces),
                        FaceKind::Grid => cells.push(idx.first().copied().unwrap_or(-1)),
                    }
                }
                Prop::Scalar { ty, .. } if Some(k) == group_idx => {
                    let g = src.int(*ty).map_err(|m| {
                        miss_err(path, src.position(), &format!("face {i}: group"), m)
                    })?;
                    if !(0..=u32::MAX as i64 / 2).contains(&g) {
                        return Err(perr(
                            path,
                            src.position(),
                            format!("face {i}: group {g} is negative or too large"),
                        ));
                    }
                    groups.push(g as u32);
                }
                Prop::Scalar { ty, name } => src.skip_scalar(*ty).map_err(|m| {
                    miss_err(
                        path,
                        src.position(),
                        &format!("{label} {i}: property `{name}`"),
                        m,
                    )
                })?,
                Prop::List { count, item, name } => skip_list(
                    src,
                    *count,
                    *item,
                    path,
                    &format!("{label} {i}: list `{name}`"),
                )?,
            }
        }
    }
    if group_idx.is_some() {
        data.face_groups = Some(groups);
    }
    if kind == FaceKind::Grid {
        data.grid = Some((0, 0, cells));
    }
    Ok(())
}

fn push_strip(idx: &[i64], faces: &mut Faces) {
    for strip in idx.split(|&v| v == -1) {
        for (j, w) in strip.windows(3).enumerate() {
            let (a, b, c) = (w[0] as u32, w[1] as u32, w[2] as u32);
            if a == b || b == c || a == c {
                continue;
            }
            if j % 2 == 0 {
                faces.push(&[a, b, c]);
            } else {
                faces.push(&[b, a, c]);
            }
        }
    }
}

fn skip_list<S: Src>(
    src: &mut S,
    count: Ty,
    item: Ty,
    path: &Path,
    what: &str,
) -> Result<(), IoError> {
    let c = src
        .int(count)
        .map_err(|m| miss_err(path, src.position(), what, m))?;
    if c < 0 {
        return Err(perr(
            path,
            src.position(),
            format!("{what}: negative count {c}"),
        ));
    }
    for _ in 0..c {
        src.skip_scalar(item)
            .map_err(|m| miss_err(path, src.position(), what, m))?;
    }
    Ok(())
}

fn skip_element<S: Src>(
    src: &mut S,
    el: &Element,
    path: &Path,
    ascii: bool,
) -> Result<(), IoError> {
    if el.props.is_empty() || el.count == 0 {
        return Ok(());
    }
    if !ascii
        && let Some(stride) = el.fixed_stride()
        && let Some(len) = (stride as u64).checked_mul(el.count)
        && let Some(r) = src.region(len)
    {
        return match r {
            Ok(_) => Ok(()),
            Err(start) => Err(perr(
                path,
                src.position(),
                format!(
                    "element `{}` ({} records of {stride} bytes from body byte {start}): file ends",
                    el.name, el.count
                ),
            )),
        };
    }
    for i in 0..el.count {
        for p in &el.props {
            match p {
                Prop::Scalar { ty, name } => src.skip_scalar(*ty).map_err(|m| {
                    miss_err(
                        path,
                        src.position(),
                        &format!("{} {i}: property `{name}`", el.name),
                        m,
                    )
                })?,
                Prop::List { count, item, name } => skip_list(
                    src,
                    *count,
                    *item,
                    path,
                    &format!("{} {i}: list `{name}`", el.name),
                )?,
            }
        }
    }
    Ok(())
}

fn invalid(msg: String) -> std::io::Error {
    std::io::Error::new(std::io::ErrorKind::InvalidInput, msg)
}

fn sanitize(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

fn write_origin(w: &mut impl Write, o: DVec3) -> std::io::Result<()> {
    w.write_all(b"comment origin ")?;
    super::text::write_f64(w, o.x)?;
    w.write_all(b" ")?;
    super::text::write_f64(w, o.y)?;
    w.write_all(b" ")?;
    super::text::write_f64(w, o.z)?;
    w.write_all(b"\n")
}

/// Writes a cloud as binary little-endian PLY (see the module docs for the layout).
pub(crate) fn write_cloud(w: &mut impl Write, c: &PointCloud) -> std::io::Result<()> {
    c.validate().map_err(|e| invalid(e.to_string()))?;
    let n = c.len();
    let mut head = Vec::new();
    head.extend_from_slice(b"ply\nformat binary_little_endian 1.0\ncomment written by montedoro\n");
    write_origin(&mut head, c.origin)?;
    writeln!(head, "element vertex {n}")?;
    head.extend_from_slice(b"property double x\nproperty double y\nproperty double z\n");
    if c.normals.is_some() {
        head.extend_from_slice(b"property double nx\nproperty double ny\nproperty double nz\n");
    }
    if c.colors.is_some() {
        head.extend_from_slice(b"property uchar red\nproperty uchar green\nproperty uchar blue\n");
    }
    if c.intensity.is_some() {
        head.extend_from_slice(b"property float intensity\n");
    }
    if c.classification.is_some() {
        head.extend_from_slice(b"property uchar classification\n");
    }
    if c.scan_id.is_some() {
        head.extend_from_slice(b"property uint scan_id\n");
    }
    for s in &c.scalars {
        writeln!(head, "property double scalar_{}", sanitize(&s.name))?;
    }
    head.extend_from_slice(b"end_header\n");
    w.write_all(&head)?;
    let mut buf: Vec<u8> = Vec::with_capacity(1 << 20);
    for i in 0..n {
        let p = super::absolute(c.origin, c.positions[i]);
        for v in [p.x, p.y, p.z] {
            buf.extend_from_slice(&v.to_le_bytes());
        }
        if let Some(nr) = &c.normals {
            for v in nr[i].to_array() {
                buf.extend_from_slice(&v.to_le_bytes());
            }
        }
        if let Some(col) = &c.colors {
            buf.extend_from_slice(&col[i]);
        }
        if let Some(it) = &c.intensity {
            buf.extend_from_slice(&it[i].to_le_bytes());
        }
        if let Some(cl) = &c.classification {
            buf.push(cl[i]);
        }
        if let Some(s) = &c.scan_id {
            buf.extend_from_slice(&s[i].to_le_bytes());
        }
        for s in &c.scalars {
            buf.extend_from_slice(&s.values[i].to_le_bytes());
        }
        if buf.len() >= (1 << 20) - 256 {
            w.write_all(&buf)?;
            buf.clear();
        }
    }
    w.write_all(&buf)
}

/// Writes a mesh as binary little-endian PLY.
pub(crate) fn write_mesh(w: &mut impl Write, m: &Mesh) -> std::io::Result<()> {
    m.validate().map_err(|e| invalid(e.to_string()))?;
    let n = m.vertex_count();
    let mut head = Vec::new();
    head.extend_from_slice(b"ply\nformat binary_little_endian 1.0\ncomment written by montedoro\n");
    write_origin(&mut head, m.origin)?;
    if m.face_groups.is_some() {
        for (i, name) in m.group_names.iter().enumerate() {
            let name: String = name
                .chars()
                .map(|c| if c.is_control() { ' ' } else { c })
                .collect();
            writeln!(head, "comment group_name {i} {name}")?;
        }
    }
    writeln!(head, "element vertex {n}")?;
    head.extend_from_slice(b"property double x\nproperty double y\nproperty double z\n");
    if m.normals.is_some() {
        head.extend_from_slice(b"property double nx\nproperty double ny\nproperty double nz\n");
    }
    if m.colors.is_some() {
        head.extend_from_slice(b"property uchar red\nproperty uchar green\nproperty uchar blue\n");
    }
    let max_arity = m.faces.iter().map(<[u32]>::len).max().unwrap_or(3);
    let wide = max_arity > 255;
    writeln!(head, "element face {}", m.face_count())?;
    if wide {
        head.extend_from_slice(b"property list uint uint vertex_indices\n");
    } else {
        head.extend_from_slice(b"property list uchar uint vertex_indices\n");
    }
    if m.face_groups.is_some() {
        head.extend_from_slice(b"property uint group\n");
    }
    head.extend_from_slice(b"end_header\n");
    w.write_all(&head)?;
    let mut buf: Vec<u8> = Vec::with_capacity(1 << 20);
    let flush = |buf: &mut Vec<u8>, w: &mut dyn Write| -> std::io::Result<()> {
        if buf.len() >= (1 << 20) - 256 {
            w.write_all(buf)?;
            buf.clear();
        }
        Ok(())
    };
    for i in 0..n {
        let p = super::absolute(m.origin, m.positions[i]);
        for v in [p.x, p.y, p.z] {
            buf.extend_from_slice(&v.to_le_bytes());
        }
        if let Some(nr) = &m.normals {
            for v in nr[i].to_array() {
                buf.extend_from_slice(&v.to_le_bytes());
            }
        }
        if let Some(col) = &m.colors {
            buf.extend_from_slice(&col[i]);
        }
        flush(&mut buf, w)?;
    }
    for (fi, f) in m.faces.iter().enumerate() {
        if wide {
            buf.extend_from_slice(&(f.len() as u32).to_le_bytes());
        } else {
            buf.push(f.len() as u8);
        }
        for &v in f {
            buf.extend_from_slice(&v.to_le_bytes());
            if buf.len() >= (1 << 20) - 8 {
                w.write_all(&buf)?;
                buf.clear();
            }
        }
        if let Some(g) = &m.face_groups {
            buf.extend_from_slice(&g[fi].to_le_bytes());
        }
        flush(&mut buf, w)?;
    }
    w.write_all(&buf)
}
