//! Survey file formats: readers and writers for clouds (PLY, LAS/LAZ, E57, PCD, XYZ/PTS/ASC)
//! and meshes (PLY, OBJ, OFF, STL).
//!
//! # Conventions shared by every reader
//! - Coordinates are read in `f64`. When the first finite point (or the LAS header offset) is
//!   large, the result gets a round [`PointCloud::origin`] from
//!   [`crate::tolerance::suggested_origin`] and positions are stored relative to it.
//!   Files written by this module carry their origin (`comment origin x y z` in PLY,
//!   `# origin x y z` in OBJ/OFF/XYZ) and readers reuse it, so `origin + position` survives a
//!   write/read round trip bit for bit whenever the format stores `f64` (PLY `double`, the
//!   shortest round-trip decimals of OBJ/OFF/XYZ). STL stores `f32` only.
//! - A NaN or infinite coordinate is a [`IoError::Parse`] naming the element index, except where
//!   the format marks missing points (E57 invalid points, NaN points of organised PCD clouds,
//!   empty `range_grid` cells): those are skipped.
//! - Declared counts never drive allocations beyond what the file's size can hold.
//! - Writers go through [`atomic::write_atomic`]: temporary file in the same directory, fsync,
//!   rename. A failed write leaves any existing file untouched.

use crate::{Mesh, PointCloud};
use std::fmt;
use std::path::{Path, PathBuf};

pub mod atomic;
mod e57;
mod las;
mod obj;
mod off;
mod pcd;
mod ply;
mod stl;
mod text;
mod xyz;

/// A file format this module reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Format {
    /// Stanford polygon file (ascii, binary little/big endian).
    Ply,
    /// Wavefront OBJ.
    Obj,
    /// Object File Format (OFF, COFF, NOFF, CNOFF).
    Off,
    /// Stereolithography, ascii or binary.
    Stl,
    /// ASPRS LAS 1.0–1.4.
    Las,
    /// LASzip-compressed LAS (COPC files read as plain LAZ).
    Laz,
    /// ASTM E57.
    E57,
    /// Point Cloud Library PCD (ascii, binary, binary_compressed).
    Pcd,
    /// Plain text columns (`.xyz`, `.txt`, `.asc`).
    Xyz,
    /// Leica PTS text (a point-count line, then columns).
    Pts,
}

impl Format {
    /// The format named by the file extension (case-insensitive), if any.
    pub fn from_path(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        Some(match ext.as_str() {
            "ply" => Format::Ply,
            "obj" => Format::Obj,
            "off" => Format::Off,
            "stl" => Format::Stl,
            "las" => Format::Las,
            "laz" => Format::Laz,
            "e57" => Format::E57,
            "pcd" => Format::Pcd,
            "xyz" | "txt" | "asc" | "csv" => Format::Xyz,
            "pts" => Format::Pts,
            _ => return None,
        })
    }

    /// Guesses the format from the first bytes of a file (a few hundred bytes are enough).
    ///
    /// Magic numbers are checked first (`ply`, `LASF`, `ASTM-E57`, PCD header keywords, OFF
    /// keywords, `solid`); then text heuristics: a first data line with a single integer followed
    /// by numeric lines is PTS, numeric columns are XYZ, `v `/`f `/`o `/`g ` lines are OBJ.
    /// Binary STL has no magic number and is not sniffed.
    pub fn sniff(head: &[u8]) -> Option<Format> {
        if head.starts_with(b"ply\n") || head.starts_with(b"ply\r") {
            return Some(Format::Ply);
        }
        if head.starts_with(b"LASF") {
            // Bit 7 (or 6) of the point format id marks LASzip compression.
            return Some(match head.get(104) {
                Some(b) if b & 0xC0 != 0 => Format::Laz,
                _ => Format::Las,
            });
        }
        if head.starts_with(b"ASTM-E57") {
            return Some(Format::E57);
        }
        let text = String::from_utf8_lossy(&head[..head.len().min(4096)]);
        let mut lines = text
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty())
            .peekable();
        let first = lines.peek().copied()?;
        if first.starts_with("# .PCD")
            || first.starts_with("VERSION")
            || first.starts_with("FIELDS")
        {
            return Some(Format::Pcd);
        }
        let word = first.split_whitespace().next().unwrap_or("");
        if ["OFF", "COFF", "NOFF", "CNOFF", "STOFF", "4OFF"].contains(&word) {
            return Some(Format::Off);
        }
        if word == "solid" {
            return Some(Format::Stl);
        }
        let data: Vec<&str> = text
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty() && !l.starts_with('#') && !l.starts_with("//"))
            .take(3)
            .collect();
        let first = *data.first()?;
        let obj_word = first.split_whitespace().next().unwrap_or("");
        if ["v", "vn", "vt", "f", "o", "g", "mtllib", "usemtl", "s"].contains(&obj_word) {
            return Some(Format::Obj);
        }
        let numeric = |l: &str| {
            let toks: Vec<&str> = l
                .split(|c: char| c.is_whitespace() || c == ',' || c == ';')
                .filter(|t| !t.is_empty())
                .collect();
            if toks.iter().all(|t| t.parse::<f64>().is_ok()) {
                toks.len()
            } else {
                0
            }
        };
        let n0 = numeric(first);
        if n0 == 1 && first.parse::<u64>().is_ok() && data.get(1).is_some_and(|l| numeric(l) >= 3) {
            return Some(Format::Pts);
        }
        if n0 >= 3 || data.get(1).is_some_and(|l| numeric(l) >= 3) {
            return Some(Format::Xyz);
        }
        None
    }

    /// Short human-readable name, e.g. `"PLY"`.
    pub fn name(&self) -> &'static str {
        match self {
            Format::Ply => "PLY",
            Format::Obj => "OBJ",
            Format::Off => "OFF",
            Format::Stl => "STL",
            Format::Las => "LAS",
            Format::Laz => "LAZ",
            Format::E57 => "E57",
            Format::Pcd => "PCD",
            Format::Xyz => "XYZ",
            Format::Pts => "PTS",
        }
    }

    /// True for the formats [`read_mesh`] accepts.
    pub fn is_mesh(&self) -> bool {
        matches!(self, Format::Ply | Format::Obj | Format::Off | Format::Stl)
    }
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Where in a file a problem was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Position {
    /// 1-based line number (text formats and text headers).
    Line(u64),
    /// 0-based byte offset (binary formats).
    Byte(u64),
    /// 0-based point index, for formats read through a library that reports no offsets.
    Point(u64),
}

impl fmt::Display for Position {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Position::Line(n) => write!(f, "line {n}"),
            Position::Byte(n) => write!(f, "byte {n}"),
            Position::Point(n) => write!(f, "point {n}"),
        }
    }
}

/// An error reading or writing a survey file.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    /// The operating system refused a read or write.
    #[error("{}: {source}", path.display())]
    Io {
        /// File concerned.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file's content is malformed.
    #[error("{}: {position}: {message}", path.display())]
    Parse {
        /// File concerned (`<memory>` for byte buffers).
        path: PathBuf,
        /// Format being read.
        format: Format,
        /// Where the problem is.
        position: Position,
        /// What was expected or found.
        message: String,
    },
    /// A valid file uses a feature this reader or writer does not handle.
    #[error("{}: unsupported: {what}", path.display())]
    Unsupported {
        /// File concerned.
        path: PathBuf,
        /// The feature.
        what: String,
    },
    /// Neither the extension nor the first bytes identify a known format.
    #[error("{}: unknown file format", path.display())]
    UnknownFormat {
        /// File concerned.
        path: PathBuf,
    },
    /// The `las` crate reported an error (LAS/LAZ).
    #[error("{}: {source}", path.display())]
    Las {
        /// File concerned.
        path: PathBuf,
        /// The underlying error.
        source: Box<::las::Error>,
    },
    /// The `e57` crate reported an error.
    #[error("{}: {source}", path.display())]
    E57 {
        /// File concerned.
        path: PathBuf,
        /// The underlying error.
        source: Box<::e57::Error>,
    },
}

impl IoError {
    pub(crate) fn parse(
        path: &Path,
        format: Format,
        position: Position,
        message: impl Into<String>,
    ) -> IoError {
        IoError::Parse {
            path: path.to_path_buf(),
            format,
            position,
            message: message.into(),
        }
    }
    pub(crate) fn io(path: &Path, source: std::io::Error) -> IoError {
        IoError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
    pub(crate) fn unsupported(path: &Path, what: impl Into<String>) -> IoError {
        IoError::Unsupported {
            path: path.to_path_buf(),
            what: what.into(),
        }
    }
}

const MEMORY: &str = "<memory>";

fn detect(path: &Path, bytes: &[u8]) -> Result<Format, IoError> {
    Format::from_path(path)
        .or_else(|| Format::sniff(bytes))
        .ok_or_else(|| IoError::UnknownFormat {
            path: path.to_path_buf(),
        })
}

fn read_all(path: &Path) -> Result<Vec<u8>, IoError> {
    #[cfg(unix)]
    {
        use rayon::prelude::*;
        use std::os::unix::fs::FileExt;
        // Large files are read in parallel slices: the copy out of the page cache and the first
        // touch of the buffer's pages are most of the cost of reading a binary cloud.
        const PARALLEL_FROM: u64 = 64 << 20;
        const SLICE: usize = 16 << 20;
        let file = std::fs::File::open(path).map_err(|e| IoError::io(path, e))?;
        let meta = file.metadata().map_err(|e| IoError::io(path, e))?;
        let len = meta.len();
        if len >= PARALLEL_FROM && meta.is_file() {
            let n = usize::try_from(len).map_err(|_| {
                IoError::io(
                    path,
                    std::io::Error::other("file too large for this machine"),
                )
            })?;
            let mut buf = vec![0u8; n];
            buf.par_chunks_mut(SLICE)
                .enumerate()
                .try_for_each(|(i, part)| file.read_exact_at(part, (i * SLICE) as u64))
                .map_err(|e| IoError::io(path, e))?;
            return Ok(buf);
        }
    }
    std::fs::read(path).map_err(|e| IoError::io(path, e))
}

/// Reads a point cloud from any supported format. For mesh formats the result is the
/// vertices with their attributes (PLY keeps intensity and scalar properties too).
pub fn read_cloud(path: &Path) -> Result<PointCloud, IoError> {
    let bytes = read_all(path)?;
    let format = detect(path, &bytes)?;
    match format {
        // The las reader owns its source: hand it the buffer instead of a copy.
        Format::Las | Format::Laz => las::read_owned(bytes, path, format),
        _ => cloud_from(&bytes, format, path),
    }
}

/// Reads a mesh from PLY, OBJ, OFF or STL.
pub fn read_mesh(path: &Path) -> Result<Mesh, IoError> {
    let bytes = read_all(path)?;
    let format = detect(path, &bytes)?;
    mesh_from(&bytes, format, path)
}

/// Reads a point cloud from bytes in `format` (errors name the path `<memory>`).
pub fn read_cloud_bytes(bytes: &[u8], format: Format) -> Result<PointCloud, IoError> {
    cloud_from(bytes, format, Path::new(MEMORY))
}

/// Reads a mesh from bytes in `format` (errors name the path `<memory>`).
pub fn read_mesh_bytes(bytes: &[u8], format: Format) -> Result<Mesh, IoError> {
    mesh_from(bytes, format, Path::new(MEMORY))
}

fn cloud_from(bytes: &[u8], format: Format, path: &Path) -> Result<PointCloud, IoError> {
    match format {
        Format::Ply => ply::read(bytes, path, false).map(|d| d.cloud),
        Format::Obj | Format::Off | Format::Stl => {
            mesh_from(bytes, format, path).map(mesh_vertices)
        }
        Format::Las | Format::Laz => las::read(bytes, path, format),
        Format::E57 => e57::read(bytes, path),
        Format::Pcd => pcd::read(bytes, path),
        Format::Xyz | Format::Pts => xyz::read(bytes, path, format),
    }
}

fn mesh_from(bytes: &[u8], format: Format, path: &Path) -> Result<Mesh, IoError> {
    match format {
        Format::Ply => ply::read(bytes, path, true).map(ply::PlyData::into_mesh),
        Format::Obj => obj::read(bytes, path),
        Format::Off => off::read(bytes, path),
        Format::Stl => stl::read(bytes, path),
        other => Err(IoError::unsupported(
            path,
            format!(
                "{} files hold no faces; read them with read_cloud",
                other.name()
            ),
        )),
    }
}

fn mesh_vertices(m: Mesh) -> PointCloud {
    PointCloud {
        origin: m.origin,
        positions: m.positions,
        normals: m.normals,
        colors: m.colors,
        ..Default::default()
    }
}

fn ext_lower(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

/// Writes a cloud, format chosen by extension: `.ply` (binary little endian; `double`
/// x/y/z and normals, `uchar` colours, `float` intensity, `uchar` classification, `uint`
/// scan_id, one `double scalar_<name>` per scalar field) or `.xyz`/`.txt`/`.asc` (text columns
/// `x y z [r g b] [intensity]`, shortest round-trip decimals).
pub fn write_cloud(path: &Path, cloud: &PointCloud) -> Result<(), IoError> {
    let ext = ext_lower(path);
    let res = match ext.as_str() {
        "ply" => atomic::write_atomic(path, |w| ply::write_cloud(w, cloud)),
        "xyz" | "txt" | "asc" => atomic::write_atomic(path, |w| xyz::write(w, cloud)),
        _ => {
            return Err(IoError::unsupported(
                path,
                format!("writing clouds as `.{ext}` (use .ply or .xyz)"),
            ));
        }
    };
    res.map_err(|e| IoError::io(path, e))
}

/// Writes a mesh, format chosen by extension: `.ply` (binary little endian, `double`
/// positions, face groups as a `uint group` face property), `.obj` (groups as `g`), `.stl`
/// (binary, faces fan-triangulated, `f32`), `.off`.
pub fn write_mesh(path: &Path, mesh: &Mesh) -> Result<(), IoError> {
    let ext = ext_lower(path);
    let res = match ext.as_str() {
        "ply" => atomic::write_atomic(path, |w| ply::write_mesh(w, mesh)),
        "obj" => atomic::write_atomic(path, |w| obj::write(w, mesh)),
        "stl" => atomic::write_atomic(path, |w| stl::write(w, mesh)),
        "off" => atomic::write_atomic(path, |w| off::write(w, mesh)),
        _ => {
            return Err(IoError::unsupported(
                path,
                format!("writing meshes as `.{ext}` (use .ply, .obj, .stl or .off)"),
            ));
        }
    };
    res.map_err(|e| IoError::io(path, e))
}

/// Absolute coordinate of a local position; with a zero origin the local value is written as
/// it is (so `-0.0` keeps its sign through a round trip).
pub(crate) fn absolute(origin: glam::DVec3, p: glam::DVec3) -> glam::DVec3 {
    if origin == glam::DVec3::ZERO {
        p
    } else {
        origin + p
    }
}
