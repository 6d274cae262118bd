//! Marching tetrahedra over a regular grid (each cube split into the six Kuhn tetrahedra
//! around its main diagonal), evaluated block by block only near the surface.
//!
//! The Kuhn split is the same in every cube, so neighbouring cubes agree on their shared face
//! diagonals and the result is crack-free; a tetrahedron has no ambiguous case, so with no
//! grid value exactly zero (zeros are nudged to the smallest positive float) the surface is a
//! closed 2-manifold whenever the field is positive on the grid's outer layer. Vertices live on
//! grid edges and are shared through a global edge key, so the mesh is indexed, not a soup.
//! Triangles are oriented from negative (inside) to positive (outside) values.

use crate::{Aabb, Mesh};
use glam::DVec3;
use rayon::prelude::*;

/// Cells per block edge.
const BLOCK: usize = 16;

/// The six Kuhn tetrahedra of a unit cube, as corner bit sets (x = 1, y = 2, z = 4).
const TETS: [[u8; 4]; 6] = [
    [0, 1, 3, 7],
    [0, 1, 5, 7],
    [0, 2, 3, 7],
    [0, 2, 6, 7],
    [0, 4, 5, 7],
    [0, 4, 6, 7],
];

/// A regular grid: node `(i, j, k)` sits at `origin + h·(i, j, k)`, `0 ≤ i ≤ n[0]` etc.
#[derive(Debug, Clone, Copy)]
struct Grid {
    origin: DVec3,
    h: f64,
    n: [usize; 3],
}

impl Grid {
    fn node(&self, i: usize, j: usize, k: usize) -> DVec3 {
        self.origin + DVec3::new(i as f64, j as f64, k as f64) * self.h
    }
    fn index(&self, i: usize, j: usize, k: usize) -> u64 {
        (i + (self.n[0] + 1) * (j + (self.n[1] + 1) * k)) as u64
    }
}

/// Triangles (as edge keys) and edge vertices of one block.
type BlockOut = (Vec<[u64; 3]>, Vec<(u64, DVec3)>);

/// Meshes the zero set of `f` (negative inside) inside `bbox`, with grid spacing `h`.
///
/// The grid extends two cells beyond `bbox`; `f` must be positive there. A block of cells is
/// skipped when `|f(centre)| > lipschitz · half_diagonal + margin`, so `lipschitz` and `margin`
/// must bound how fast `f` can change (a true distance has `lipschitz = 1, margin = 0`).
/// NaN values count as outside. Returns an empty mesh for a non-positive `h` or empty box.
pub fn marching_tetrahedra<F>(f: &F, bbox: &Aabb, h: f64, lipschitz: f64, margin: f64) -> Mesh
where
    F: Fn(DVec3) -> f64 + Sync,
{
    if !(h.is_finite() && h > 0.0) || bbox.is_empty() {
        return Mesh::default();
    }
    let origin = bbox.min - DVec3::splat(2.0 * h);
    let cells = ((bbox.size() / h).ceil() + DVec3::splat(4.0)).max(DVec3::ONE);
    let grid = Grid {
        origin,
        h,
        n: [cells.x as usize, cells.y as usize, cells.z as usize],
    };
    let nb = grid.n.map(|n| n.div_ceil(BLOCK));
    let blocks: Vec<[usize; 3]> = (0..nb[2])
        .flat_map(|k| (0..nb[1]).flat_map(move |j| (0..nb[0]).map(move |i| [i, j, k])))
        .collect();
    let outs: Vec<BlockOut> = blocks
        .par_iter()
        .map(|b| block(f, &grid, *b, lipschitz, margin))
        .collect();
    let mut verts: Vec<(u64, DVec3)> = Vec::with_capacity(outs.iter().map(|o| o.1.len()).sum());
    for o in &outs {
        verts.extend_from_slice(&o.1);
    }
    verts.par_sort_unstable_by_key(|v| v.0);
    verts.dedup_by_key(|v| v.0);
    let keys: Vec<u64> = verts.iter().map(|v| v.0).collect();
    let positions: Vec<DVec3> = verts.into_iter().map(|v| v.1).collect();
    let tris: Vec<[u32; 3]> = outs
        .par_iter()
        .flat_map_iter(|o| {
            o.0.iter()
                .map(|t| t.map(|k| keys.binary_search(&k).map_or(0, |i| i as u32)))
        })
        .collect();
    Mesh::from_triangles(positions, &tris)
}

fn block<F>(f: &F, g: &Grid, b: [usize; 3], lipschitz: f64, margin: f64) -> BlockOut
where
    F: Fn(DVec3) -> f64 + Sync,
{
    let lo = b.map(|x| x * BLOCK);
    let hi = [0, 1, 2].map(|a| (lo[a] + BLOCK).min(g.n[a]));
    let size = [0, 1, 2].map(|a| hi[a] - lo[a]);
    if size.contains(&0) {
        return (Vec::new(), Vec::new());
    }
    let c0 = g.node(lo[0], lo[1], lo[2]);
    let c1 = g.node(hi[0], hi[1], hi[2]);
    let centre = (c0 + c1) * 0.5;
    let half_diag = (c1 - c0).length() * 0.5;
    let dc = f(centre);
    if dc.abs() > lipschitz * half_diag + margin {
        return (Vec::new(), Vec::new());
    }
    let m = size.map(|s| s + 1);
    let at = |i: usize, j: usize, k: usize| i + m[0] * (j + m[1] * k);
    let mut vals = vec![0.0f64; m[0] * m[1] * m[2]];
    for k in 0..m[2] {
        for j in 0..m[1] {
            for i in 0..m[0] {
                let v = f(g.node(lo[0] + i, lo[1] + j, lo[2] + k));
                vals[at(i, j, k)] = if v.is_nan() {
                    1.0
                } else if v == 0.0 {
                    f64::MIN_POSITIVE
                } else {
                    v
                };
            }
        }
    }
    let mut tris = Vec::new();
    let mut verts = Vec::new();
    let corner = |c: u8| {
        (
            (c & 1) as usize,
            ((c >> 1) & 1) as usize,
            ((c >> 2) & 1) as usize,
        )
    };
    for k in 0..size[2] {
        for j in 0..size[1] {
            for i in 0..size[0] {
                let cv: [f64; 8] = std::array::from_fn(|c| {
                    let (dx, dy, dz) = corner(c as u8);
                    vals[at(i + dx, j + dy, k + dz)]
                });
                let all_neg = cv.iter().all(|&v| v < 0.0);
                let all_pos = cv.iter().all(|&v| v > 0.0);
                if all_neg || all_pos {
                    continue;
                }
                let (gi, gj, gk) = (lo[0] + i, lo[1] + j, lo[2] + k);
                let pos = |c: u8| {
                    let (dx, dy, dz) = corner(c);
                    g.node(gi + dx, gj + dy, gk + dz)
                };
                // Vertex on the tet edge between corners u ⊂ v (bit sets).
                let edge = |u: u8, v: u8, verts: &mut Vec<(u64, DVec3)>| -> (u64, DVec3) {
                    let (u, v) = if u & v == u { (u, v) } else { (v, u) };
                    let (dx, dy, dz) = corner(u);
                    let key = g.index(gi + dx, gj + dy, gk + dz) * 8 + u64::from(v ^ u);
                    let (a, b) = (cv[u as usize], cv[v as usize]);
                    let t = (a / (a - b)).clamp(1e-3, 1.0 - 1e-3);
                    let p = pos(u) + (pos(v) - pos(u)) * t;
                    verts.push((key, p));
                    (key, p)
                };
                for tet in &TETS {
                    let (mut neg, mut nn) = ([0u8; 4], 0);
                    let (mut posv, mut np) = ([0u8; 4], 0);
                    for &c in tet {
                        if cv[c as usize] < 0.0 {
                            neg[nn] = c;
                            nn += 1;
                        } else {
                            posv[np] = c;
                            np += 1;
                        }
                    }
                    if nn == 0 || np == 0 {
                        continue;
                    }
                    let (neg, posv) = (&neg[..nn], &posv[..np]);
                    let mean = |s: &[u8]| s.iter().map(|&c| pos(c)).sum::<DVec3>() / s.len() as f64;
                    let dir = mean(posv) - mean(neg);
                    let mut emit = |q: [(u64, DVec3); 3]| {
                        let n = (q[1].1 - q[0].1).cross(q[2].1 - q[0].1);
                        if n.dot(dir) >= 0.0 {
                            tris.push([q[0].0, q[1].0, q[2].0]);
                        } else {
                            tris.push([q[0].0, q[2].0, q[1].0]);
                        }
                    };
                    match (neg.len(), posv.len()) {
                        (1, 3) | (3, 1) => {
                            let (iso, others) = if neg.len() == 1 {
                                (neg[0], posv)
                            } else {
                                (posv[0], neg)
                            };
                            let q = [
                                edge(iso, others[0], &mut verts),
                                edge(iso, others[1], &mut verts),
                                edge(iso, others[2], &mut verts),
                            ];
                            emit(q);
                        }
                        _ => {
                            let (a, b, c, d) = (neg[0], neg[1], posv[0], posv[1]);
                            let ac = edge(a, c, &mut verts);
                            let ad = edge(a, d, &mut verts);
                            let bd = edge(b, d, &mut verts);
                            let bc = edge(b, c, &mut verts);
                            emit([ac, ad, bd]);
                            emit([ac, bd, bc]);
                        }
                    }
                }
            }
        }
    }
    verts.sort_unstable_by_key(|v| v.0);
    verts.dedup_by_key(|v| v.0);
    (tris, verts)
}
