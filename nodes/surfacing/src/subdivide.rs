//! Catmull–Clark subdivision of quad meshes (interior rules, boundary edges as cubic B-spline creases, valence-2
//! boundary vertices as corners): the reference the per-face patches approximate, and a way to make quad models
//! of any size for tests and benchmarks.

use crate::ToNurbsError;
use crate::topology::{NONE, QuadTopology, VertexKind, face, prev};
use glam::DVec3;
use montedoro_geom::Mesh;
use rayon::prelude::*;

/// One Catmull–Clark step: every quad becomes four. New vertices: the old ones (moved) first, then one per
/// face, then one per edge (in half-edge order). Keeps the mesh's origin.
pub fn catmull_clark(mesh: &Mesh) -> Result<Mesh, ToNurbsError> {
    let topo = QuadTopology::new(mesh)?;
    let p = &topo.positions;
    let nv = p.len();
    let nf = topo.quads.len();
    let fp: Vec<DVec3> = topo
        .quads
        .iter()
        .map(|q| q.iter().map(|&v| p[v as usize]).sum::<DVec3>() * 0.25)
        .collect();
    let mut edge_id = vec![NONE; topo.twin.len()];
    let mut edges: Vec<u32> = Vec::new();
    for h in 0..topo.twin.len() as u32 {
        match topo.twin_of(h) {
            Some(t) if t < h => edge_id[h as usize] = edge_id[t as usize],
            _ => {
                edge_id[h as usize] = edges.len() as u32;
                edges.push(h);
            }
        }
    }
    let ep: Vec<DVec3> = edges
        .par_iter()
        .map(|&h| {
            let (a, b) = (p[topo.origin(h) as usize], p[topo.dest(h) as usize]);
            match topo.twin_of(h) {
                Some(t) => (a + b + fp[face(h) as usize] + fp[face(t) as usize]) * 0.25,
                None => (a + b) * 0.5,
            }
        })
        .collect();
    let vp: Vec<DVec3> = (0..nv as u32)
        .into_par_iter()
        .map(|v| {
            let pv = p[v as usize];
            match topo.kind[v as usize] {
                VertexKind::Interior { valence } => {
                    let n = f64::from(valence);
                    let ring = topo.ring(v);
                    let favg = ring.iter().map(|&h| fp[face(h) as usize]).sum::<DVec3>() / n;
                    let ravg = ring
                        .iter()
                        .map(|&h| (pv + p[topo.dest(h) as usize]) * 0.5)
                        .sum::<DVec3>()
                        / n;
                    (favg + 2.0 * ravg + (n - 3.0) * pv) / n
                }
                VertexKind::Boundary { faces } if faces >= 2 => {
                    let ring = topo.ring(v);
                    match (ring.first(), ring.last()) {
                        (Some(&h0), Some(&hl)) => {
                            let w = p[topo.dest(h0) as usize];
                            let u = p[topo.origin(prev(hl)) as usize];
                            (u + 6.0 * pv + w) / 8.0
                        }
                        _ => pv,
                    }
                }
                _ => pv,
            }
        })
        .collect();
    let mut positions = vp;
    positions.extend_from_slice(&fp);
    positions.extend_from_slice(&ep);
    let (f0, e0) = (nv as u32, (nv + nf) as u32);
    let mut quads = Vec::with_capacity(4 * nf);
    for (f, q) in topo.quads.iter().enumerate() {
        for (k, &vk) in q.iter().enumerate() {
            let h = 4 * f + k;
            let hp = 4 * f + (k + 3) % 4;
            quads.push([vk, e0 + edge_id[h], f0 + f as u32, e0 + edge_id[hp]]);
        }
    }
    let mut out = Mesh::from_quads(positions, &quads);
    out.origin = mesh.origin;
    Ok(out)
}

/// Splits every polygon (any number of sides) into quads without smoothing: each n-gon becomes n quads through
/// its centroid and edge midpoints. New vertices: the old ones, one per face, then one per undirected edge (in
/// order of first use). Turns triangle meshes into quad layouts.
pub fn split_polygons(mesh: &Mesh) -> Mesh {
    use std::collections::HashMap;
    let mut positions = mesh.positions.clone();
    let nv = positions.len() as u32;
    let mut edge_mid: HashMap<(u32, u32), u32> = HashMap::new();
    let mut quads = Vec::new();
    let n = positions.len();
    for f in mesh.faces.iter() {
        if f.iter().any(|&v| v as usize >= n) {
            continue;
        }
        let c = f.iter().map(|&v| mesh.positions[v as usize]).sum::<DVec3>() / f.len() as f64;
        let ci = positions.len() as u32;
        positions.push(c);
        let mut mid = |a: u32, b: u32, positions: &mut Vec<DVec3>| {
            *edge_mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                positions.push((mesh.positions[a as usize] + mesh.positions[b as usize]) * 0.5);
                positions.len() as u32 - 1
            })
        };
        let k = f.len();
        for i in 0..k {
            let (a, b, z) = (f[i], f[(i + 1) % k], f[(i + k - 1) % k]);
            let m_next = mid(a, b, &mut positions);
            let m_prev = mid(z, a, &mut positions);
            quads.push([a, m_next, ci, m_prev]);
        }
    }
    debug_assert!(nv as usize <= positions.len());
    let mut out = Mesh::from_quads(positions, &quads);
    out.origin = mesh.origin;
    out
}
