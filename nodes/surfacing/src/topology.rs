//! Half-edge connectivity of an all-quad mesh: twins, vertex rings, and the kind of every vertex (interior with
//! its valence, boundary with its face count, or non-manifold), as needed by the patch builders.

use crate::ToNurbsError;
use glam::DVec3;
use montedoro_geom::Mesh;
use rayon::prelude::*;

/// No twin (boundary half-edge).
pub const NONE: u32 = u32::MAX;

/// What kind of vertex a mesh vertex is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VertexKind {
    /// Not used by any face.
    Unused,
    /// Interior manifold vertex surrounded by `valence` quads (regular when 4).
    Interior {
        /// Number of incident quads (= incident edges).
        valence: u32,
    },
    /// Boundary manifold vertex with `faces` incident quads (regular when 2, a corner when 1).
    Boundary {
        /// Number of incident quads.
        faces: u32,
    },
    /// Several fans of faces meet at the vertex.
    NonManifold,
}

/// Half-edge connectivity of a quad mesh. Half-edge `4 f + k` runs from corner `k` to corner `(k + 1) % 4` of face
/// `f`, so `next`/`prev` are arithmetic and only twins are stored.
#[derive(Debug, Clone)]
pub struct QuadTopology {
    /// Quads, counter-clockwise seen from the outside.
    pub quads: Vec<[u32; 4]>,
    /// Twin of each half-edge, [`NONE`] on the boundary.
    pub twin: Vec<u32>,
    /// Kind of each vertex.
    pub kind: Vec<VertexKind>,
    /// For every vertex, one outgoing half-edge that starts its ring walk (the boundary one for boundary
    /// vertices), [`NONE`] when unused.
    pub first_out: Vec<u32>,
    /// Vertex positions (local frame of the mesh).
    pub positions: Vec<DVec3>,
}

/// Next half-edge in the same face.
#[inline]
pub fn next(h: u32) -> u32 {
    (h & !3) | ((h + 1) & 3)
}

/// Previous half-edge in the same face.
#[inline]
pub fn prev(h: u32) -> u32 {
    (h & !3) | ((h + 3) & 3)
}

/// Face of a half-edge.
#[inline]
pub fn face(h: u32) -> u32 {
    h >> 2
}

impl QuadTopology {
    /// Builds the connectivity. Errors on non-quad faces, out-of-range indices, non-finite positions, edges shared
    /// by more than two faces, and neighbouring faces with opposite orientation.
    pub fn new(mesh: &Mesh) -> Result<Self, ToNurbsError> {
        let nv = mesh.positions.len();
        if let Some(index) = mesh.positions.iter().position(|p| !p.is_finite()) {
            return Err(ToNurbsError::NonFinite { vertex: index });
        }
        let mut quads = Vec::with_capacity(mesh.faces.len());
        for (fi, f) in mesh.faces.iter().enumerate() {
            if f.len() != 4 {
                return Err(ToNurbsError::NotQuad {
                    face: fi,
                    vertices: f.len(),
                });
            }
            if let Some(&v) = f.iter().find(|&&v| v as usize >= nv) {
                return Err(ToNurbsError::IndexOutOfRange {
                    face: fi,
                    vertex: v,
                });
            }
            let q = [f[0], f[1], f[2], f[3]];
            for k in 0..4 {
                if q[k] == q[(k + 1) % 4] {
                    return Err(ToNurbsError::DegenerateFace { face: fi });
                }
            }
            quads.push(q);
        }
        let nh = quads.len() * 4;
        if nh >= NONE as usize {
            return Err(ToNurbsError::TooLarge { faces: quads.len() });
        }
        let ends = |h: usize| {
            let q = &quads[h / 4];
            (q[h % 4], q[(h + 1) % 4])
        };
        // Undirected edge keys, sorted: equal keys are the half-edges of one edge.
        let mut keys: Vec<(u64, u32)> = (0..nh)
            .map(|h| {
                let (a, b) = ends(h);
                let (lo, hi) = (a.min(b), a.max(b));
                ((u64::from(lo) << 32) | u64::from(hi), h as u32)
            })
            .collect();
        keys.par_sort_unstable();
        let mut twin = vec![NONE; nh];
        let mut i = 0;
        while i < keys.len() {
            let mut j = i + 1;
            while j < keys.len() && keys[j].0 == keys[i].0 {
                j += 1;
            }
            let (a, b) = ends(keys[i].1 as usize);
            match j - i {
                1 => {}
                2 => {
                    let (h0, h1) = (keys[i].1, keys[i + 1].1);
                    if ends(h0 as usize) == ends(h1 as usize) {
                        return Err(ToNurbsError::InconsistentOrientation { a, b });
                    }
                    twin[h0 as usize] = h1;
                    twin[h1 as usize] = h0;
                }
                faces => return Err(ToNurbsError::NonManifoldEdge { a, b, faces }),
            }
            i = j;
        }
        // Outgoing half-edge counts, boundary starts.
        let mut out_count = vec![0u32; nv];
        let mut first_out = vec![NONE; nv];
        let mut boundary_out = vec![0u32; nv];
        for h in 0..nh {
            let (a, _) = ends(h);
            out_count[a as usize] += 1;
            if twin[h] == NONE {
                boundary_out[a as usize] += 1;
                if first_out[a as usize] == NONE || twin[first_out[a as usize] as usize] != NONE {
                    first_out[a as usize] = h as u32;
                }
            } else if first_out[a as usize] == NONE {
                first_out[a as usize] = h as u32;
            }
        }
        let kind: Vec<VertexKind> = (0..nv)
            .into_par_iter()
            .map(|v| {
                let h0 = first_out[v];
                if h0 == NONE {
                    return VertexKind::Unused;
                }
                if boundary_out[v] > 1 {
                    return VertexKind::NonManifold;
                }
                let mut h = h0;
                let mut count = 0u32;
                loop {
                    count += 1;
                    let t = twin[prev(h) as usize];
                    if t == NONE {
                        let ok = count == out_count[v] && boundary_out[v] == 1;
                        return if ok {
                            VertexKind::Boundary { faces: count }
                        } else {
                            VertexKind::NonManifold
                        };
                    }
                    h = t;
                    if h == h0 {
                        return if count == out_count[v] && boundary_out[v] == 0 {
                            VertexKind::Interior { valence: count }
                        } else {
                            VertexKind::NonManifold
                        };
                    }
                    if count > out_count[v] {
                        return VertexKind::NonManifold;
                    }
                }
            })
            .collect();
        Ok(Self {
            quads,
            twin,
            kind,
            first_out,
            positions: mesh.positions.clone(),
        })
    }

    /// Origin vertex of half-edge `h`.
    #[inline]
    pub fn origin(&self, h: u32) -> u32 {
        self.quads[(h >> 2) as usize][(h & 3) as usize]
    }

    /// Destination vertex of half-edge `h`.
    #[inline]
    pub fn dest(&self, h: u32) -> u32 {
        self.origin(next(h))
    }

    /// Twin of `h`, `None` on the boundary.
    #[inline]
    pub fn twin_of(&self, h: u32) -> Option<u32> {
        let t = self.twin[h as usize];
        (t != NONE).then_some(t)
    }

    /// True when `v` is an interior vertex of valence 4.
    #[inline]
    pub fn is_regular_interior(&self, v: u32) -> bool {
        self.kind[v as usize] == VertexKind::Interior { valence: 4 }
    }

    /// True for vertices where the quad grid is not regular: interior valence other than 4, boundary vertices
    /// with other than 2 faces, and non-manifold vertices.
    pub fn is_singular(&self, v: u32) -> bool {
        match self.kind[v as usize] {
            VertexKind::Unused => false,
            VertexKind::Interior { valence } => valence != 4,
            VertexKind::Boundary { faces } => faces != 2,
            VertexKind::NonManifold => true,
        }
    }

    /// Outgoing half-edges of a manifold vertex in ring order (empty for unused or non-manifold vertices).
    pub fn ring(&self, v: u32) -> Vec<u32> {
        let mut out = Vec::new();
        let h0 = self.first_out[v as usize];
        if h0 == NONE || self.kind[v as usize] == VertexKind::NonManifold {
            return out;
        }
        let mut h = h0;
        loop {
            out.push(h);
            match self.twin_of(prev(h)) {
                None => break,
                Some(t) if t == h0 => break,
                Some(t) => h = t,
            }
        }
        out
    }
}
