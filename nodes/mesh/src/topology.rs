//! Shared mesh plumbing for decimation, repair and quad remeshing: canonical vertex/face order, undirected edge
//! tables, triangle geometry helpers and the fold-over count used by tests and reports.

use glam::DVec3;
use montedoro_geom::spatial::TriangleBvh;
use montedoro_geom::{Faces, Mesh};
use rayon::prelude::*;

/// Key of `x` in IEEE total order as an unsigned integer (`-0.0` equal to `0.0`): keys compare
/// as `f64::total_cmp` does, so sorts run on plain integers instead of looking positions up.
fn total_key(x: f64) -> u64 {
    let x = if x == 0.0 { 0.0 } else { x };
    let b = x.to_bits() as i64;
    let t = b ^ ((((b >> 63) as u64) >> 1) as i64);
    (t as u64) ^ (1 << 63)
}

/// The low 21 bits of `x` spread to every third bit.
fn spread3(x: u64) -> u64 {
    let mut x = x & 0x1f_ffff;
    x = (x | x << 32) & 0x1f_0000_0000_ffff;
    x = (x | x << 16) & 0x1f_0000_ff00_00ff;
    x = (x | x << 8) & 0x100f_00f0_0f00_f00f;
    x = (x | x << 4) & 0x10c3_0c30_c30c_30c3;
    x = (x | x << 2) & 0x1249_2492_4924_9249;
    x
}

/// A mesh brought to canonical order, with the maps back to the input.
pub(crate) struct Canonical {
    /// The reordered mesh (attributes reordered alongside).
    pub mesh: Mesh,
}

/// Reorders `mesh` so the result does not depend on the input's vertex or face order:
/// vertices sorted by the Morton code of their position in the bounding box (21 bits an axis),
/// then by position (ties — exactly coincident vertices — by input index), each
/// face rotated to start at its smallest vertex index (orientation kept), faces sorted by
/// their rotated index tuples (ties by input index). Unreferenced vertices are dropped.
pub(crate) fn canonicalize(mesh: &Mesh) -> Canonical {
    let n = mesh.positions.len();
    let mut referenced = vec![false; n];
    for &v in mesh.faces.indices() {
        if let Some(r) = referenced.get_mut(v as usize) {
            *r = true;
        }
    }
    // Morton order keeps mesh neighbours near in memory, and a range of it is a compact chunk
    // of the surface (Decimate's parallel blocks; x-slabs had twice the frozen seam faces). The
    // keys are sorted by value: on a 1.4M-triangle scan in file order, the comparator sort that
    // looked positions up took a sixth of the decimation.
    let (lo, hi) = mesh
        .positions
        .iter()
        .zip(&referenced)
        .filter(|x| *x.1)
        .fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), (p, _)| (lo.min(*p), hi.max(*p)),
        );
    let scale = ((1u64 << 21) - 1) as f64 / (hi - lo).max_element().max(f64::MIN_POSITIVE);
    let code = |p: DVec3| -> u64 {
        if !scale.is_finite() {
            return 0;
        }
        let q = ((p - lo) * scale).clamp(DVec3::ZERO, DVec3::splat(((1u64 << 21) - 1) as f64));
        spread3(q.x as u64) | spread3(q.y as u64) << 1 | spread3(q.z as u64) << 2
    };
    // Code and index in one integer; the rare runs of one code are then ordered by position.
    let mut keys: Vec<u128> = (0..n as u32)
        .into_par_iter()
        .filter(|&v| referenced[v as usize])
        .map(|v| (code(mesh.positions[v as usize]) as u128) << 64 | v as u128)
        .collect();
    keys.par_sort_unstable();
    let mut order: Vec<u32> = keys.iter().map(|&k| k as u32).collect();
    let mut start = 0;
    for run in keys.chunk_by(|a, b| a >> 64 == b >> 64) {
        if run.len() > 1 {
            order[start..start + run.len()].sort_unstable_by_key(|&v| {
                let p = mesh.positions[v as usize];
                (total_key(p.x), total_key(p.y), total_key(p.z), v)
            });
        }
        start += run.len();
    }
    drop(keys);
    let mut new_of = vec![u32::MAX; n];
    for (i, &o) in order.iter().enumerate() {
        new_of[o as usize] = i as u32;
    }
    let positions: Vec<DVec3> = order.iter().map(|&o| mesh.positions[o as usize]).collect();
    let normals = mesh
        .normals
        .as_ref()
        .map(|v| order.iter().map(|&o| v[o as usize]).collect());
    let colors = mesh
        .colors
        .as_ref()
        .map(|v| order.iter().map(|&o| v[o as usize]).collect());
    // Faces: remap, rotate to min first, sort (flat arrays; no per-face allocation).
    let nfaces = mesh.faces.len() as u32;
    let (forder, faces): (Option<Vec<u32>>, Faces) = if mesh.faces.uniform_arity() == Some(3) {
        // Triangles (the scans), in parallel: the remapped corners rotated to the smallest
        // and the index packed in one integer, sorted by value, the faces read back from the
        // keys.
        let tris = mesh.faces.indices().as_chunks::<3>().0;
        let mut keys: Vec<u128> = tris
            .par_iter()
            .enumerate()
            .map(|(i, t)| {
                let f = t.map(|v| new_of[v as usize]);
                let k = (0..3).min_by_key(|&k| f[k]).unwrap_or(0);
                let (a, b, c) = (f[k], f[(k + 1) % 3], f[(k + 2) % 3]);
                (a as u128) << 96 | (b as u128) << 64 | (c as u128) << 32 | i as u128
            })
            .collect();
        keys.par_sort_unstable();
        let tris: Vec<[u32; 3]> = keys
            .par_iter()
            .map(|&k| [(k >> 96) as u32, (k >> 64) as u32, (k >> 32) as u32])
            .collect();
        let forder = mesh
            .face_groups
            .is_some()
            .then(|| keys.iter().map(|&k| k as u32).collect());
        (forder, Faces::from_triangles(&tris))
    } else {
        let offsets = mesh.faces.offsets();
        let mut flat: Vec<u32> = Vec::with_capacity(mesh.faces.indices().len());
        for f in mesh.faces.iter() {
            let k = (0..f.len())
                .min_by_key(|&i| new_of[f[i] as usize])
                .unwrap_or(0);
            flat.extend(
                f[k..]
                    .iter()
                    .chain(f[..k].iter())
                    .map(|&v| new_of[v as usize]),
            );
        }
        let face = |i: u32| &flat[offsets[i as usize] as usize..offsets[i as usize + 1] as usize];
        let mut forder: Vec<u32> = (0..nfaces).collect();
        forder.par_sort_by(|&a, &b| face(a).cmp(face(b)).then(a.cmp(&b)));
        let mut faces = Faces::with_capacity(forder.len(), 3);
        for &fi in &forder {
            faces.push(face(fi));
        }
        (Some(forder), faces)
    };
    let face_groups = mesh
        .face_groups
        .as_ref()
        .zip(forder)
        .map(|(g, forder)| forder.iter().map(|&fi| g[fi as usize]).collect());
    Canonical {
        mesh: Mesh {
            origin: mesh.origin,
            positions,
            faces,
            normals,
            colors,
            face_groups,
            group_names: mesh.group_names.clone(),
        },
    }
}

/// Unnormalised normal (twice the area vector) of a triangle.
#[inline]
pub(crate) fn tri_normal(a: DVec3, b: DVec3, c: DVec3) -> DVec3 {
    (b - a).cross(c - a)
}

/// Shape quality of a triangle in `[0, 1]`: `4√3·area / Σ edge²` (1 for equilateral, 0 for
/// degenerate), given the length of `tri_normal(a, b, c)` (which the callers have at hand).
#[inline]
pub(crate) fn tri_quality_of(a: DVec3, b: DVec3, c: DVec3, normal_length: f64) -> f64 {
    let l = (b - a).length_squared() + (c - b).length_squared() + (a - c).length_squared();
    if l <= 0.0 {
        return 0.0;
    }
    2.0 * 3f64.sqrt() * normal_length / l
}

/// Sorted list of undirected edges `(lo, hi, face)` of all faces (consecutive vertices;
/// self-edges skipped).
pub(crate) fn edge_faces(faces: &Faces) -> Vec<(u32, u32, u32)> {
    let mut e: Vec<(u32, u32, u32)> = Vec::with_capacity(faces.indices().len());
    for (fi, f) in faces.iter().enumerate() {
        for k in 0..f.len() {
            let (a, b) = (f[k], f[(k + 1) % f.len()]);
            if a != b {
                e.push((a.min(b), a.max(b), fi as u32));
            }
        }
    }
    e.par_sort_unstable();
    e
}

/// Number of fold-overs: edges shared by exactly two triangles whose unit normals are more
/// than `angle_deg` apart (150° is the conventional fold threshold). Polygons are fan
/// triangulated; only edges between different faces count.
pub fn count_foldovers(mesh: &Mesh, angle_deg: f64) -> usize {
    let cos = angle_deg.to_radians().cos();
    let normal = |fi: u32| -> DVec3 {
        let f = mesh.faces.face(fi as usize);
        let mut n = DVec3::ZERO;
        for k in 1..f.len() - 1 {
            n += tri_normal(
                mesh.positions[f[0] as usize],
                mesh.positions[f[k] as usize],
                mesh.positions[f[k + 1] as usize],
            );
        }
        n.normalize_or_zero()
    };
    let e = edge_faces(&mesh.faces);
    let mut count = 0;
    let mut s = 0;
    while s < e.len() {
        let mut t = s + 1;
        while t < e.len() && e[t].0 == e[s].0 && e[t].1 == e[s].1 {
            t += 1;
        }
        if t - s == 2 && e[s].2 != e[s + 1].2 {
            let (n0, n1) = (normal(e[s].2), normal(e[s + 1].2));
            if n0 != DVec3::ZERO && n1 != DVec3::ZERO && n0.dot(n1) < cos {
                count += 1;
            }
        }
        s = t;
    }
    count
}

/// Number of boundary edges (edges used by exactly one face).
pub fn count_boundary_edges(mesh: &Mesh) -> usize {
    let e = edge_faces(&mesh.faces);
    let mut count = 0;
    let mut s = 0;
    while s < e.len() {
        let mut t = s + 1;
        while t < e.len() && e[t].0 == e[s].0 && e[t].1 == e[s].1 {
            t += 1;
        }
        if t - s == 1 {
            count += 1;
        }
        s = t;
    }
    count
}

/// Faces (sorted indices) of `m` that cross a face they share no corner with, and the number of
/// crossing triangle pairs (polygons fan triangulated). Faces that meet at a corner position are
/// adjacent whatever their vertex ids.
pub(crate) fn intersecting_faces(m: &Mesh) -> (Vec<usize>, usize) {
    let pos = &m.positions;
    let bvh = TriangleBvh::new(m);
    let tris: Vec<([u32; 3], usize)> = m.faces.triangles().collect();
    let hits: Vec<(usize, usize)> = tris
        .par_iter()
        .enumerate()
        .flat_map_iter(|(ti, &(t, fi))| {
            let p = t.map(|v| pos[v as usize]);
            let c = (p[0] + p[1] + p[2]) / 3.0;
            let r = p.iter().map(|q| (*q - c).length()).fold(0.0, f64::max);
            let tris = &tris;
            bvh.triangles_within(c, r * 1.0000001)
                .into_iter()
                .filter_map(move |tj| {
                    if tj <= ti {
                        return None;
                    }
                    let (u, fj) = tris[tj];
                    if fj == fi || u.iter().any(|v| t.contains(v)) {
                        return None;
                    }
                    let q = u.map(|v| pos[v as usize]);
                    // Faces that meet at a corner position are adjacent, whatever their vertex
                    // ids: the fans of a split non-manifold vertex, and the sheets of a cut
                    // non-manifold edge, touch there (on the holed bunny, counting them removed
                    // 298 sound faces).
                    if q.iter().any(|x| p.contains(x)) {
                        return None;
                    }
                    tri_tri_intersect(p, q).then_some((fi, fj))
                })
        })
        .collect();
    let pairs = hits.len();
    let mut bad: Vec<usize> = hits.into_iter().flat_map(|(a, b)| [a, b]).collect();
    bad.sort_unstable();
    bad.dedup();
    (bad, pairs)
}

/// Whether two triangles with no shared vertex cross (segment–triangle tests both ways).
fn tri_tri_intersect(a: [DVec3; 3], b: [DVec3; 3]) -> bool {
    let seg_tri = |p: DVec3, q: DVec3, t: [DVec3; 3]| -> bool {
        let n = tri_normal(t[0], t[1], t[2]);
        let (dp, dq) = ((p - t[0]).dot(n), (q - t[0]).dot(n));
        if dp == 0.0 && dq == 0.0 || dp * dq > 0.0 {
            return false;
        }
        let x = p + (q - p) * (dp / (dp - dq));
        let inside = |u: DVec3, v: DVec3| tri_normal(u, v, x).dot(n) >= 0.0;
        inside(t[0], t[1]) && inside(t[1], t[2]) && inside(t[2], t[0])
    };
    (0..3).any(|k| seg_tri(a[k], a[(k + 1) % 3], b))
        || (0..3).any(|k| seg_tri(b[k], b[(k + 1) % 3], a))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn finite_or_special() -> impl Strategy<Value = f64> {
        prop_oneof![
            any::<f64>(),
            Just(0.0),
            Just(-0.0),
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
            Just(f64::MIN_POSITIVE),
            Just(-f64::MIN_POSITIVE),
        ]
    }

    proptest! {
        #[test]
        fn total_key_orders_as_total_cmp(a in finite_or_special(), b in finite_or_special()) {
            let z = |x: f64| if x == 0.0 { 0.0 } else { x };
            prop_assert_eq!(total_key(a).cmp(&total_key(b)), z(a).total_cmp(&z(b)));
        }
    }
}
