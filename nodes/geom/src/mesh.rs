//! Polygon meshes as indexed face sets (triangles, quads or mixed) with optional face groups.
//! Adjacency structures are built by the algorithms that need them, not stored here.

use crate::Aabb;
use glam::DVec3;

/// Faces in compressed-row form: face `i` is `indices[offsets[i]..offsets[i + 1]]`.
/// Invariant: `offsets[0] == 0`, offsets ascend, the last equals `indices.len()`,
/// every face has at least 3 vertices.
#[derive(Debug, Clone, PartialEq)]
pub struct Faces {
    indices: Vec<u32>,
    offsets: Vec<u32>,
}

impl Default for Faces {
    fn default() -> Self {
        Self {
            indices: Vec::new(),
            offsets: vec![0],
        }
    }
}

impl Faces {
    /// Empty face list.
    pub fn new() -> Self {
        Self::default()
    }
    /// Empty face list with room for `faces` faces of `arity` vertices.
    pub fn with_capacity(faces: usize, arity: usize) -> Self {
        let mut offsets = Vec::with_capacity(faces + 1);
        offsets.push(0);
        Self {
            indices: Vec::with_capacity(faces * arity),
            offsets,
        }
    }
    /// All-triangle face list (one copy of the corners, offsets counted out: pushing face by
    /// face took a tenth of canonicalising a 1.5M-triangle scan).
    pub fn from_triangles(tris: &[[u32; 3]]) -> Self {
        Self {
            indices: tris.as_flattened().to_vec(),
            offsets: (0..=tris.len() as u32).map(|i| 3 * i).collect(),
        }
    }
    /// All-quad face list.
    pub fn from_quads(quads: &[[u32; 4]]) -> Self {
        let mut f = Self::with_capacity(quads.len(), 4);
        for q in quads {
            f.push(q);
        }
        f
    }
    /// Appends a face. Faces with fewer than 3 vertices are the caller's bug.
    pub fn push(&mut self, face: &[u32]) {
        debug_assert!(face.len() >= 3, "a face needs at least 3 vertices");
        self.indices.extend_from_slice(face);
        self.offsets.push(self.indices.len() as u32);
    }
    /// Number of faces.
    pub fn len(&self) -> usize {
        self.offsets.len() - 1
    }
    /// True when there are no faces.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Vertex indices of face `i`.
    pub fn face(&self, i: usize) -> &[u32] {
        &self.indices[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }
    /// Iterator over faces.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = &[u32]> + '_ {
        self.offsets
            .windows(2)
            .map(move |w| &self.indices[w[0] as usize..w[1] as usize])
    }
    /// All vertex indices, face after face.
    pub fn indices(&self) -> &[u32] {
        &self.indices
    }
    /// Face start offsets (`len() + 1` entries).
    pub fn offsets(&self) -> &[u32] {
        &self.offsets
    }
    /// `Some(k)` when every face has exactly `k` vertices.
    pub fn uniform_arity(&self) -> Option<usize> {
        let mut it = self.offsets.windows(2).map(|w| (w[1] - w[0]) as usize);
        let first = it.next()?;
        it.all(|k| k == first).then_some(first)
    }
    /// Fan triangulation of every face, with the index of the face each triangle came from.
    pub fn triangles(&self) -> impl Iterator<Item = ([u32; 3], usize)> + '_ {
        self.iter()
            .enumerate()
            .flat_map(|(fi, f)| (1..f.len() - 1).map(move |k| ([f[0], f[k], f[k + 1]], fi)))
    }
}

/// A polygon mesh. Absolute coordinates are `origin + positions[i]`, as for
/// [`crate::PointCloud`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Mesh {
    /// Project origin in absolute coordinates (metres).
    pub origin: DVec3,
    /// Local vertex positions (metres).
    pub positions: Vec<DVec3>,
    /// Faces, indexing `positions`.
    pub faces: Faces,
    /// Optional per-vertex normals.
    pub normals: Option<Vec<DVec3>>,
    /// Optional per-vertex colours.
    pub colors: Option<Vec<[u8; 3]>>,
    /// Optional per-face group index into `group_names` (OBJ `g`, PLY face property).
    pub face_groups: Option<Vec<u32>>,
    /// Names of the face groups.
    pub group_names: Vec<String>,
}

/// A broken [`Mesh`] invariant.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    /// A face refers to a vertex that does not exist.
    #[error("face {face} refers to vertex {vertex}, but the mesh has {vertices} vertices")]
    IndexOutOfRange {
        /// Face index.
        face: usize,
        /// Offending vertex index.
        vertex: u32,
        /// Vertex count.
        vertices: usize,
    },
    /// A position is NaN or infinite.
    #[error("vertex {index} has a non-finite coordinate")]
    NonFinite {
        /// Index of the first bad vertex.
        index: usize,
    },
    /// A per-vertex or per-face attribute has the wrong length.
    #[error("attribute `{attribute}` has {len} values, expected {expected}")]
    AttributeLength {
        /// Attribute name.
        attribute: &'static str,
        /// Its length.
        len: usize,
        /// Expected length.
        expected: usize,
    },
}

impl Mesh {
    /// Triangle mesh from positions and triangles.
    pub fn from_triangles(positions: Vec<DVec3>, tris: &[[u32; 3]]) -> Self {
        Self {
            positions,
            faces: Faces::from_triangles(tris),
            ..Default::default()
        }
    }
    /// Quad mesh from positions and quads.
    pub fn from_quads(positions: Vec<DVec3>, quads: &[[u32; 4]]) -> Self {
        Self {
            positions,
            faces: Faces::from_quads(quads),
            ..Default::default()
        }
    }
    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }
    /// Number of faces.
    pub fn face_count(&self) -> usize {
        self.faces.len()
    }
    /// Bounding box of the local positions.
    pub fn bbox(&self) -> Aabb {
        Aabb::from_points(&self.positions)
    }
    /// Checks indices, finiteness and attribute lengths.
    pub fn validate(&self) -> Result<(), MeshError> {
        let n = self.positions.len();
        for (fi, f) in self.faces.iter().enumerate() {
            if let Some(&v) = f.iter().find(|&&v| v as usize >= n) {
                return Err(MeshError::IndexOutOfRange {
                    face: fi,
                    vertex: v,
                    vertices: n,
                });
            }
        }
        if let Some(index) = self.positions.iter().position(|p| !p.is_finite()) {
            return Err(MeshError::NonFinite { index });
        }
        let check = |attribute, len: Option<usize>, expected| match len {
            Some(len) if len != expected => Err(MeshError::AttributeLength {
                attribute,
                len,
                expected,
            }),
            _ => Ok(()),
        };
        check("normals", self.normals.as_ref().map(Vec::len), n)?;
        check("colors", self.colors.as_ref().map(Vec::len), n)?;
        check(
            "face_groups",
            self.face_groups.as_ref().map(Vec::len),
            self.faces.len(),
        )?;
        Ok(())
    }
    /// Triangles (fan-triangulated faces) as position triples.
    pub fn triangle_positions(&self) -> impl Iterator<Item = [DVec3; 3]> + '_ {
        self.faces.triangles().map(|(t, _)| {
            [
                self.positions[t[0] as usize],
                self.positions[t[1] as usize],
                self.positions[t[2] as usize],
            ]
        })
    }
    /// Moves the origin to `new_origin`, keeping absolute positions.
    pub fn set_origin(&mut self, new_origin: glam::DVec3) {
        let shift = self.origin - new_origin;
        if shift != glam::DVec3::ZERO {
            for p in &mut self.positions {
                *p += shift;
            }
        }
        self.origin = new_origin;
    }
}
