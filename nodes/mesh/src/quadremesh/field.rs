//! 4-RoSy orientation field on the working mesh (Instant Meshes' intrinsic smoothing, Jakob et
//! al. 2015, §4): one unit tangent per vertex standing for four directions 90° apart,
//! initialised by breadth-first propagation, then smoothed by Gauss–Seidel sweeps. Vertices on
//! creases and boundaries are held to the feature tangent; elsewhere the field is pulled towards
//! the principal curvature direction where curvature is clearly anisotropic.

use glam::DVec3;
use std::collections::{HashSet, VecDeque};

use super::work::{FEATURE, key};

/// Compressed vertex adjacency.
pub(crate) struct Adjacency {
    offsets: Vec<u32>,
    nbrs: Vec<u32>,
}

impl Adjacency {
    /// Adjacency of a triangle mesh with `n` vertices.
    pub fn new(n: usize, tris: &[[u32; 3]]) -> Self {
        let mut pairs: Vec<(u32, u32)> = Vec::with_capacity(tris.len() * 6);
        for t in tris {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                pairs.push((a, b));
                pairs.push((b, a));
            }
        }
        pairs.sort_unstable();
        pairs.dedup();
        let mut offsets = vec![0u32; n + 1];
        for &(a, _) in &pairs {
            offsets[a as usize + 1] += 1;
        }
        for i in 0..n {
            offsets[i + 1] += offsets[i];
        }
        Self {
            offsets,
            nbrs: pairs.into_iter().map(|p| p.1).collect(),
        }
    }
    /// Neighbours of `v`, ascending.
    pub fn of(&self, v: usize) -> &[u32] {
        &self.nbrs[self.offsets[v] as usize..self.offsets[v + 1] as usize]
    }
}

/// Area-weighted vertex normals of a triangle mesh.
pub(crate) fn vertex_normals(pos: &[DVec3], tris: &[[u32; 3]]) -> Vec<DVec3> {
    vertex_area_normals(pos, tris)
        .iter()
        .map(|x| x.normalize_or_zero())
        .collect()
}

/// Sum of the triangles' area vectors (twice their area, along their normal) at each vertex.
pub(crate) fn vertex_area_normals(pos: &[DVec3], tris: &[[u32; 3]]) -> Vec<DVec3> {
    let mut n = vec![DVec3::ZERO; pos.len()];
    for t in tris {
        let [a, b, c] = t.map(|v| pos[v as usize]);
        let fnorm = (b - a).cross(c - a);
        for &v in t {
            n[v as usize] += fnorm;
        }
    }
    n
}

/// Any unit tangent at normal `n`.
fn any_tangent(n: DVec3) -> DVec3 {
    let a = if n.x.abs() < 0.6 { DVec3::X } else { DVec3::Y };
    (a - n * n.dot(a)).normalize_or_zero()
}

/// Of the four directions `o`, `n×o`, `−o`, `−n×o` (projected to the plane of `ni`), the one
/// closest to `oi`.
pub(crate) fn compat(oi: DVec3, ni: DVec3, o: DVec3, n: DVec3) -> DVec3 {
    let p = (o - ni * ni.dot(o)).normalize_or_zero();
    let q = (n.cross(o) - ni * ni.dot(n.cross(o))).normalize_or_zero();
    let (dp, dq) = (oi.dot(p), oi.dot(q));
    if dp.abs() >= dq.abs() {
        if dp >= 0.0 { p } else { -p }
    } else if dq >= 0.0 {
        q
    } else {
        -q
    }
}

/// Principal direction of largest curvature and a confidence weight in `[0, 1]` that is high
/// where the two principal curvatures differ by a lot at the scale `h` of the mesh.
fn principal(v: usize, pos: &[DVec3], n: DVec3, adj: &Adjacency, h: f64) -> Option<(DVec3, f64)> {
    let nb = adj.of(v);
    if nb.len() < 3 || n == DVec3::ZERO {
        return None;
    }
    let t1 = any_tangent(n);
    let t2 = n.cross(t1);
    // Least squares κ(x) = a x₁² + 2 b x₁x₂ + c x₂² over the edge directions.
    let mut m = [[0.0f64; 3]; 3];
    let mut r = [0.0f64; 3];
    for &w in nb {
        let d = pos[w as usize] - pos[v];
        let l2 = d.length_squared();
        if l2 <= 0.0 {
            continue;
        }
        let k = -2.0 * n.dot(d) / l2;
        let (x1, x2) = (d.dot(t1), d.dot(t2));
        let s = (x1 * x1 + x2 * x2).sqrt();
        if s <= 0.0 {
            continue;
        }
        let (x1, x2) = (x1 / s, x2 / s);
        let row = [x1 * x1, 2.0 * x1 * x2, x2 * x2];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] += row[i] * row[j];
            }
            r[i] += row[i] * k;
        }
    }
    let [a, b, c] = solve3(m, r)?;
    // Eigen-decomposition of [[a, b], [b, c]].
    let tr = 0.5 * (a + c);
    let disc = (0.25 * (a - c) * (a - c) + b * b).sqrt();
    let (k1, k2) = (tr + disc, tr - disc);
    let (kmax, kmin) = if k1.abs() >= k2.abs() {
        (k1, k2)
    } else {
        (k2, k1)
    };
    // Eigenvector for kmax.
    let (ex, ey) = if b.abs() > 1e-300 {
        (kmax - c, b)
    } else if (a - kmax).abs() <= (c - kmax).abs() {
        (1.0, 0.0)
    } else {
        (0.0, 1.0)
    };
    let dir = (t1 * ex + t2 * ey).normalize_or_zero();
    if dir == DVec3::ZERO {
        return None;
    }
    let aniso = (kmax.abs() - kmin.abs()).abs() * h;
    Some((dir, (aniso / 0.15).clamp(0.0, 1.0)))
}

fn solve3(m: [[f64; 3]; 3], r: [f64; 3]) -> Option<[f64; 3]> {
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(m);
    let scale = m.iter().flatten().map(|x| x.abs()).fold(0.0, f64::max);
    if d.abs() <= 1e-9 * scale * scale * scale || !d.is_finite() {
        return None;
    }
    let mut out = [0.0; 3];
    for (i, o) in out.iter_mut().enumerate() {
        let mut mi = m;
        for row in 0..3 {
            mi[row][i] = r[row];
        }
        *o = det(mi) / d;
    }
    Some(out)
}

/// The orientation field: one representative unit tangent per vertex.
pub(crate) struct OrientationField {
    pub dir: Vec<DVec3>,
    pub normal: Vec<DVec3>,
}

/// Computes the field. `h` is the typical edge length, `iterations` the Gauss–Seidel sweeps.
#[allow(clippy::too_many_arguments)]
pub(crate) fn orientation_field(
    pos: &[DVec3],
    tris: &[[u32; 3]],
    class: &[u8],
    feat: &HashSet<(u32, u32)>,
    adj: &Adjacency,
    h: f64,
    iterations: usize,
    curvature_weight: f64,
) -> OrientationField {
    let n = pos.len();
    let normal = vertex_normals(pos, tris);
    // Hard constraints: tangent of the feature line.
    let mut fixed: Vec<Option<DVec3>> = vec![None; n];
    for v in 0..n {
        if class[v] != FEATURE {
            continue;
        }
        let f: Vec<u32> = adj
            .of(v)
            .iter()
            .copied()
            .filter(|&w| feat.contains(&key(v as u32, w)))
            .collect();
        if f.len() == 2 {
            let d = pos[f[1] as usize] - pos[f[0] as usize];
            let t = (d - normal[v] * normal[v].dot(d)).normalize_or_zero();
            if t != DVec3::ZERO {
                fixed[v] = Some(t);
            }
        }
    }
    let curv: Vec<Option<(DVec3, f64)>> = (0..n)
        .map(|v| principal(v, pos, normal[v], adj, h).filter(|c| c.1 > 0.05))
        .collect();
    // Breadth-first initialisation from a seed per component: a constrained vertex, else the
    // most anisotropic vertex, else the first.
    let mut dir = vec![DVec3::ZERO; n];
    let mut seen = vec![false; n];
    let mut order: Vec<usize> = (0..n).collect();
    let prio = |v: usize| -> f64 {
        if fixed[v].is_some() {
            2.0
        } else {
            curv[v].map_or(0.0, |c| c.1)
        }
    };
    order.sort_by(|&a, &b| prio(b).total_cmp(&prio(a)).then(a.cmp(&b)));
    let mut queue = VecDeque::new();
    for &s in &order {
        if seen[s] {
            continue;
        }
        seen[s] = true;
        dir[s] = fixed[s]
            .or(curv[s].map(|c| c.0))
            .unwrap_or_else(|| any_tangent(normal[s]));
        queue.push_back(s);
        while let Some(v) = queue.pop_front() {
            for &w in adj.of(v) {
                let w = w as usize;
                if seen[w] {
                    continue;
                }
                seen[w] = true;
                dir[w] = match fixed[w] {
                    Some(t) => t,
                    None => {
                        let mut sum = DVec3::ZERO;
                        for &u in adj.of(w) {
                            let u = u as usize;
                            if seen[u] && dir[u] != DVec3::ZERO {
                                let base = if sum == DVec3::ZERO { dir[u] } else { sum };
                                let base =
                                    (base - normal[w] * normal[w].dot(base)).normalize_or_zero();
                                sum += compat(base, normal[w], dir[u], normal[u]);
                            }
                        }
                        let s = (sum - normal[w] * normal[w].dot(sum)).normalize_or_zero();
                        if s == DVec3::ZERO {
                            any_tangent(normal[w])
                        } else {
                            s
                        }
                    }
                };
                queue.push_back(w);
            }
        }
    }
    // Gauss–Seidel smoothing, alternating sweep direction.
    for it in 0..iterations {
        let forward = it % 2 == 0;
        for k in 0..n {
            let v = if forward { k } else { n - 1 - k };
            if fixed[v].is_some() || normal[v] == DVec3::ZERO {
                continue;
            }
            let nv = normal[v];
            let mut sum = dir[v];
            for &w in adj.of(v) {
                let w = w as usize;
                sum += compat(dir[v], nv, dir[w], normal[w])
                    * if fixed[w].is_some() { 2.0 } else { 1.0 };
            }
            if let Some((c, wgt)) = curv[v] {
                let deg = adj.of(v).len() as f64;
                sum += compat(dir[v], nv, c, nv) * (curvature_weight * wgt * deg);
            }
            let s = (sum - nv * nv.dot(sum)).normalize_or_zero();
            if s != DVec3::ZERO {
                dir[v] = s;
            }
        }
    }
    OrientationField { dir, normal }
}
