//! 4-RoSy orientation field on the working mesh (Instant Meshes' intrinsic smoothing, Jakob et
//! al. 2015, §4): one unit tangent per vertex standing for four directions 90° apart,
//! initialised by breadth-first propagation, then smoothed by Gauss–Seidel sweeps, optionally
//! coarse to fine on a hierarchy of matched neighbours. Vertices on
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
        Self::from_pairs(n, pairs)
    }

    /// Adjacency from directed vertex pairs (both directions listed; repeats allowed).
    pub fn from_pairs(n: usize, mut pairs: Vec<(u32, u32)>) -> Self {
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

/// Computes the field. `h` is the typical edge length, `iterations` the Gauss–Seidel sweeps
/// (on every level with `hierarchy`: initialised on the coarsest, each finer level starting
/// from its parents' directions).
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
    hierarchy: bool,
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
    // Coarse levels by greedy matching of neighbours (Instant Meshes' hierarchy, §4): a field
    // smoothed on one level alone moves its singular points only a few edges per thousand
    // sweeps, so they stay where the breadth-first fronts met (on the statue's plinth, on its
    // flat faces, which the field then turned across by up to 30°).
    let finest = Level {
        normal: &normal,
        adj,
        fixed: &fixed,
        curv: &curv,
    };
    let mut coarse: Vec<Coarse> = Vec::new();
    if hierarchy {
        loop {
            let last = coarse.last().map_or(finest, Coarse::level);
            if last.normal.len() <= COARSEST {
                break;
            }
            let Some(c) = coarsen(last) else { break };
            coarse.push(c);
        }
    }
    let top = coarse.last().map_or(finest, Coarse::level);
    let mut dir = init_bfs(top);
    if !coarse.is_empty() {
        smooth(&mut dir, top, iterations, curvature_weight);
    }
    for k in (0..coarse.len()).rev() {
        let parent = &coarse[k].parent;
        let l = if k == 0 {
            finest
        } else {
            coarse[k - 1].level()
        };
        let mut fine: Vec<DVec3> = (0..l.normal.len())
            .map(|v| {
                l.fixed[v].unwrap_or_else(|| {
                    let nv = l.normal[v];
                    let d = dir[parent[v] as usize];
                    let d = (d - nv * nv.dot(d)).normalize_or_zero();
                    if d == DVec3::ZERO { any_tangent(nv) } else { d }
                })
            })
            .collect();
        if k > 0 {
            smooth(&mut fine, l, iterations, curvature_weight);
        }
        dir = fine;
    }
    smooth(&mut dir, finest, iterations, curvature_weight);
    OrientationField { dir, normal }
}

/// Levels stop coarsening at this many vertices.
const COARSEST: usize = 32;

/// One level of the field's graph, as the smoothing reads it: normals, adjacency, held
/// directions and curvature directions per vertex.
#[derive(Clone, Copy)]
struct Level<'a> {
    normal: &'a [DVec3],
    adj: &'a Adjacency,
    fixed: &'a [Option<DVec3>],
    curv: &'a [Option<(DVec3, f64)>],
}

/// One coarse level of the field hierarchy.
struct Coarse {
    normal: Vec<DVec3>,
    adj: Adjacency,
    fixed: Vec<Option<DVec3>>,
    curv: Vec<Option<(DVec3, f64)>>,
    /// For each vertex of the finer level, its vertex here.
    parent: Vec<u32>,
}

impl Coarse {
    fn level(&self) -> Level<'_> {
        Level {
            normal: &self.normal,
            adj: &self.adj,
            fixed: &self.fixed,
            curv: &self.curv,
        }
    }
}

/// The next coarser level: neighbours matched greedily, most alike normals first (never two
/// facing apart, nor two feature vertices held to different lines), each pair one vertex.
/// `None` when that would leave more than nine tenths of the vertices.
fn coarsen(level: Level<'_>) -> Option<Coarse> {
    let Level {
        normal,
        adj,
        fixed,
        curv,
    } = level;
    let n = normal.len();
    let mut edges: Vec<(f64, u32, u32)> = Vec::new();
    for v in 0..n {
        for &w in adj.of(v) {
            let wu = w as usize;
            if wu <= v {
                continue;
            }
            let score = normal[v].dot(normal[wu]);
            if score <= 0.0 {
                continue;
            }
            if let (Some(a), Some(b)) = (fixed[v], fixed[wu]) {
                let q = normal[wu].cross(b);
                if a.dot(b).abs().max(a.dot(q).abs()) < 0.9 {
                    continue;
                }
            }
            edges.push((score, v as u32, w));
        }
    }
    edges.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let mut mate = vec![u32::MAX; n];
    for &(_, a, b) in &edges {
        if mate[a as usize] == u32::MAX && mate[b as usize] == u32::MAX {
            mate[a as usize] = b;
            mate[b as usize] = a;
        }
    }
    // Coarse vertices numbered by their first child, so the order stays spatially coherent.
    let mut parent = vec![u32::MAX; n];
    let mut m = 0u32;
    for v in 0..n {
        if parent[v] == u32::MAX {
            parent[v] = m;
            if mate[v] != u32::MAX {
                parent[mate[v] as usize] = m;
            }
            m += 1;
        }
    }
    let m = m as usize;
    if m * 10 > n * 9 {
        return None;
    }
    let mut cnormal = vec![DVec3::ZERO; m];
    let mut cfixed: Vec<Option<DVec3>> = vec![None; m];
    let mut ccurv: Vec<Option<(DVec3, f64)>> = vec![None; m];
    for v in 0..n {
        let p = parent[v] as usize;
        cnormal[p] += normal[v];
        if cfixed[p].is_none() {
            cfixed[p] = fixed[v];
        }
        if let Some(c) = curv[v]
            && ccurv[p].is_none_or(|k| c.1 > k.1)
        {
            ccurv[p] = Some(c);
        }
    }
    for cn in &mut cnormal {
        *cn = cn.normalize_or_zero();
    }
    // Held directions and curvature directions into the plane of the coarse normal.
    for p in 0..m {
        let nn = cnormal[p];
        if let Some(t) = cfixed[p] {
            let t = (t - nn * nn.dot(t)).normalize_or_zero();
            cfixed[p] = (t != DVec3::ZERO).then_some(t);
        }
        if let Some((c, w)) = ccurv[p] {
            let c = (c - nn * nn.dot(c)).normalize_or_zero();
            ccurv[p] = (c != DVec3::ZERO).then_some((c, w));
        }
    }
    let mut pairs = Vec::new();
    for v in 0..n {
        for &w in adj.of(v) {
            let (a, b) = (parent[v], parent[w as usize]);
            if a != b {
                pairs.push((a, b));
            }
        }
    }
    Some(Coarse {
        normal: cnormal,
        adj: Adjacency::from_pairs(m, pairs),
        fixed: cfixed,
        curv: ccurv,
        parent,
    })
}

/// Breadth-first initialisation from a seed per component: a constrained vertex, else the most
/// anisotropic vertex, else the first.
fn init_bfs(level: Level<'_>) -> Vec<DVec3> {
    let Level {
        normal,
        adj,
        fixed,
        curv,
    } = level;
    let n = normal.len();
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
    dir
}

/// Gauss–Seidel smoothing, alternating sweep direction; held vertices keep their direction,
/// and anisotropic ones are pulled to their curvature direction by `curvature_weight`.
fn smooth(dir: &mut [DVec3], level: Level<'_>, iterations: usize, curvature_weight: f64) {
    let Level {
        normal,
        adj,
        fixed,
        curv,
    } = level;
    let n = dir.len();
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
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flat `w` × `w` grid of unit squares split by one diagonal each.
    fn grid(w: u32) -> (Vec<DVec3>, Vec<[u32; 3]>) {
        let pos = (0..w * w)
            .map(|k| DVec3::new((k % w) as f64, (k / w) as f64, 0.0))
            .collect();
        let mut tris = Vec::new();
        for j in 0..w - 1 {
            for i in 0..w - 1 {
                let a = j * w + i;
                tris.push([a, a + 1, a + w + 1]);
                tris.push([a, a + w + 1, a + w]);
            }
        }
        (pos, tris)
    }

    /// A coarse level pairs neighbours (never more than two children a vertex), at most nine
    /// tenths of the count, keeps held directions and the adjacency of its children.
    #[test]
    fn coarsening_pairs_neighbours() {
        let (pos, tris) = grid(20);
        let n = pos.len();
        let adj = Adjacency::new(n, &tris);
        let normal = vec![DVec3::Z; n];
        let mut fixed = vec![None; n];
        fixed[0] = Some(DVec3::X);
        let curv = vec![None; n];
        let level = Level {
            normal: &normal,
            adj: &adj,
            fixed: &fixed,
            curv: &curv,
        };
        let c = coarsen(level).expect("a grid coarsens");
        let m = c.normal.len();
        assert!(
            m * 10 <= n * 9 && m * 2 >= n,
            "{m} coarse vertices from {n}"
        );
        let mut children = vec![Vec::new(); m];
        for (v, &p) in c.parent.iter().enumerate() {
            children[p as usize].push(v as u32);
        }
        for (p, ch) in children.iter().enumerate() {
            assert!(
                (1..=2).contains(&ch.len()),
                "coarse vertex {p} has {} children",
                ch.len()
            );
            if let [a, b] = ch[..] {
                assert!(
                    adj.of(a as usize).contains(&b),
                    "children {a} and {b} are not neighbours"
                );
            }
        }
        assert_eq!(c.fixed[c.parent[0] as usize], Some(DVec3::X));
        // Coarse neighbours are exactly the parents of the children's neighbours.
        for v in 0..n {
            for &w in adj.of(v) {
                let (a, b) = (c.parent[v], c.parent[w as usize]);
                assert!(a == b || c.adj.of(a as usize).contains(&b));
            }
        }
    }

    /// The hierarchy changes nothing where the field is held everywhere it matters: a flat grid
    /// with no curvature comes out one direction, with or without it.
    #[test]
    fn a_flat_grid_gets_one_direction_with_or_without_the_hierarchy() {
        let (pos, tris) = grid(40);
        let n = pos.len();
        let adj = Adjacency::new(n, &tris);
        let class = vec![0u8; n];
        for hierarchy in [false, true] {
            let f = orientation_field(
                &pos,
                &tris,
                &class,
                &HashSet::new(),
                &adj,
                1.0,
                10,
                1.0,
                hierarchy,
            );
            let d0 = f.dir[0];
            for d in &f.dir {
                // Some one of the four directions is within a degree of the first vertex's.
                let best = [*d, DVec3::Z.cross(*d)]
                    .iter()
                    .map(|x| x.dot(d0).abs())
                    .fold(0.0, f64::max);
                assert!(
                    best > 1f64.to_radians().cos(),
                    "hierarchy {hierarchy}: {d} against {d0}"
                );
            }
        }
    }
}
