//! Topological and metric statistics of a polygon mesh: counts, area, signed volume, boundary
//! loops, manifoldness, orientation, components, Euler characteristic and genus.
//!
//! The edge map is built on demand from the faces (undirected edges, sorted), nothing is
//! stored on the mesh. Counting conventions:
//! - `edges` are the distinct undirected edges between consecutive face vertices
//!   (self-edges of faces with a repeated vertex are skipped);
//! - `euler_characteristic` is `V − E + F` with `V` the **referenced** vertices;
//! - `components` are connected components of faces (sharing a vertex joins them);
//!   unreferenced vertices are counted in `unreferenced_vertices`, not as components;
//! - a vertex is non-manifold when it lies on a non-manifold edge or when its faces form more
//!   than one fan (e.g. two cones touching at their tips);
//! - `volume` is `Σ (p0 · (p1 × p2)) / 6` over the fan triangles, with positions taken
//!   relative to the bounding-box centre; it is independent of that choice only when closed.

use crate::mesh::MeshError;
use crate::union_find::UnionFind;
use crate::{Aabb, Mesh};
use glam::DVec3;
use rayon::prelude::*;

/// Statistics of a mesh; see the module docs for the counting conventions.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MeshStats {
    /// Number of vertices (referenced or not).
    pub vertices: usize,
    /// Number of faces.
    pub faces: usize,
    /// Faces with 3 vertices.
    pub triangles: usize,
    /// Faces with 4 vertices.
    pub quads: usize,
    /// Faces with more than 4 vertices.
    pub other_polygons: usize,
    /// Distinct undirected edges.
    pub edges: usize,
    /// Total area (m²), fan-triangulating polygons.
    pub area: f64,
    /// Signed enclosed volume (m³), positive for outward-oriented closed meshes.
    pub volume: f64,
    /// Edges used by exactly one face.
    pub boundary_edges: usize,
    /// Closed loops formed by the boundary edges.
    pub boundary_loops: usize,
    /// Edges used by three or more faces.
    pub non_manifold_edges: usize,
    /// Vertices whose neighbourhood is not a single disc or half-disc.
    pub non_manifold_vertices: usize,
    /// Connected components of faces.
    pub components: usize,
    /// `V − E + F` over referenced vertices.
    pub euler_characteristic: i64,
    /// Total genus, when the mesh is closed, manifold and consistently oriented.
    pub genus: Option<u64>,
    /// No boundary and no non-manifold edge (and at least one face).
    pub is_closed: bool,
    /// Every edge shared by two faces is traversed in opposite directions by them.
    pub is_consistently_oriented: bool,
    /// Faces with a repeated vertex index or an area below 1e-12 m².
    pub degenerate_faces: usize,
    /// Vertices no face refers to.
    pub unreferenced_vertices: usize,
    /// Bounding box of the (local) positions.
    pub bbox: Aabb,
}

/// One face side of an undirected edge: endpoints `lo < hi`, the face corners at `lo` and at
/// `hi`, and whether the face runs `lo → hi`.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
struct HalfEdge {
    lo: u32,
    hi: u32,
    corner_lo: u32,
    corner_hi: u32,
    forward: bool,
}

/// Statistics of `mesh`. Fails only on faces referring to missing vertices.
pub fn mesh_stats(mesh: &Mesh) -> Result<MeshStats, MeshError> {
    let n = mesh.positions.len();
    for (fi, f) in mesh.faces.iter().enumerate() {
        if let Some(&v) = f.iter().find(|&&v| v as usize >= n) {
            return Err(MeshError::IndexOutOfRange {
                face: fi,
                vertex: v,
                vertices: n,
            });
        }
    }
    let bbox = mesh.bbox();
    let centre = if bbox.is_empty() {
        DVec3::ZERO
    } else {
        bbox.center()
    };
    let (mut triangles, mut quads, mut other_polygons) = (0, 0, 0);
    let mut degenerate_faces = 0;
    let mut referenced = vec![false; n];
    let mut half: Vec<HalfEdge> = Vec::with_capacity(mesh.faces.indices().len());
    let offsets = mesh.faces.offsets();
    let (mut area, mut volume) = (0.0, 0.0);
    for (fi, f) in mesh.faces.iter().enumerate() {
        match f.len() {
            3 => triangles += 1,
            4 => quads += 1,
            _ => other_polygons += 1,
        }
        let base = offsets[fi];
        let p0 = mesh.positions[f[0] as usize] - centre;
        let mut face_area = 0.0;
        for k in 1..f.len() - 1 {
            let p1 = mesh.positions[f[k] as usize] - centre;
            let p2 = mesh.positions[f[k + 1] as usize] - centre;
            face_area += 0.5 * (p1 - p0).cross(p2 - p0).length();
            volume += p0.dot(p1.cross(p2)) / 6.0;
        }
        area += face_area;
        let mut repeated = false;
        for (k, &a) in f.iter().enumerate() {
            referenced[a as usize] = true;
            let k1 = (k + 1) % f.len();
            let b = f[k1];
            if f[..k].contains(&a) {
                repeated = true;
            }
            if a == b {
                continue;
            }
            let (ca, cb) = (base + k as u32, base + k1 as u32);
            half.push(if a < b {
                HalfEdge {
                    lo: a,
                    hi: b,
                    corner_lo: ca,
                    corner_hi: cb,
                    forward: true,
                }
            } else {
                HalfEdge {
                    lo: b,
                    hi: a,
                    corner_lo: cb,
                    corner_hi: ca,
                    forward: false,
                }
            });
        }
        if repeated || face_area.is_nan() || face_area < 1e-12 {
            degenerate_faces += 1;
        }
    }
    half.par_sort_unstable();

    let ncorners = mesh.faces.indices().len();
    let mut fans = UnionFind::new(ncorners);
    let mut on_bad_edge = vec![false; n];
    let (mut edges, mut boundary_edges, mut non_manifold_edges) = (0, 0, 0);
    let mut oriented = true;
    let mut boundary: Vec<(u32, u32)> = Vec::new();
    let mut s = 0;
    while s < half.len() {
        let mut e = s + 1;
        while e < half.len() && half[e].lo == half[s].lo && half[e].hi == half[s].hi {
            e += 1;
        }
        edges += 1;
        let (h0, h1) = (half[s], half[e - 1]);
        match e - s {
            1 => {
                boundary_edges += 1;
                boundary.push((h0.lo, h0.hi));
            }
            2 => {
                if h0.forward == h1.forward {
                    oriented = false;
                }
                fans.union(h0.corner_lo, h1.corner_lo);
                fans.union(h0.corner_hi, h1.corner_hi);
            }
            _ => {
                non_manifold_edges += 1;
                on_bad_edge[h0.lo as usize] = true;
                on_bad_edge[h0.hi as usize] = true;
            }
        }
        s = e;
    }

    // Fans per vertex: distinct union-find roots among its corners.
    let mut corner_roots: Vec<(u32, u32)> = (0..ncorners as u32)
        .map(|c| (mesh.faces.indices()[c as usize], fans.find(c)))
        .collect();
    corner_roots.par_sort_unstable();
    corner_roots.dedup();
    let mut fan_count = vec![0u32; n];
    for &(v, _) in &corner_roots {
        fan_count[v as usize] += 1;
    }
    let non_manifold_vertices = (0..n)
        .filter(|&v| on_bad_edge[v] || fan_count[v] > 1)
        .count();

    // Components of faces via their vertices.
    let mut comps = UnionFind::new(n);
    for f in mesh.faces.iter() {
        for w in f.windows(2) {
            comps.union(w[0], w[1]);
        }
    }
    let mut roots: Vec<u32> = (0..n as u32)
        .filter(|&v| referenced[v as usize])
        .map(|v| comps.find(v))
        .collect();
    roots.sort_unstable();
    roots.dedup();
    let components = roots.len();

    let boundary_loops = count_loops(&boundary);
    let referenced_count = referenced.iter().filter(|&&r| r).count();
    let faces = mesh.faces.len();
    let euler_characteristic = referenced_count as i64 - edges as i64 + faces as i64;
    let is_closed = faces > 0 && boundary_edges == 0 && non_manifold_edges == 0;
    let genus = (is_closed && oriented && non_manifold_vertices == 0)
        .then(|| 2 * components as i64 - euler_characteristic)
        .filter(|g| *g >= 0 && g % 2 == 0)
        .map(|g| (g / 2) as u64);
    Ok(MeshStats {
        vertices: n,
        faces,
        triangles,
        quads,
        other_polygons,
        edges,
        area,
        volume,
        boundary_edges,
        boundary_loops,
        non_manifold_edges,
        non_manifold_vertices,
        components,
        euler_characteristic,
        genus,
        is_closed,
        is_consistently_oriented: oriented,
        degenerate_faces,
        unreferenced_vertices: n - referenced_count,
        bbox,
    })
}

/// Number of closed walks that use every boundary edge once (each walk is one loop; where
/// several loops touch at a vertex the walk takes the smallest unused neighbour).
fn count_loops(edges: &[(u32, u32)]) -> usize {
    if edges.is_empty() {
        return 0;
    }
    // Adjacency in CSR over the vertices that occur, sorted for determinism.
    let mut adj: Vec<(u32, u32, usize)> = Vec::with_capacity(edges.len() * 2);
    for (i, &(a, b)) in edges.iter().enumerate() {
        adj.push((a, b, i));
        adj.push((b, a, i));
    }
    adj.sort_unstable();
    let mut used = vec![false; edges.len()];
    let first_of = |v: u32, adj: &[(u32, u32, usize)]| adj.partition_point(|x| x.0 < v);
    let mut loops = 0;
    for start in 0..edges.len() {
        if used[start] {
            continue;
        }
        loops += 1;
        used[start] = true;
        let (origin, mut cur) = edges[start];
        // Walk until we come back to the start vertex or get stuck (an open chain).
        while cur != origin {
            let mut k = first_of(cur, &adj);
            let mut next = None;
            while k < adj.len() && adj[k].0 == cur {
                if !used[adj[k].2] {
                    next = Some(adj[k]);
                    break;
                }
                k += 1;
            }
            match next {
                Some((_, w, ei)) => {
                    used[ei] = true;
                    cur = w;
                }
                None => break,
            }
        }
    }
    loops
}
