//! Turning the 2D points of one slab into ordered profile skeletons: k-NN density outlier
//! rejection, thinning to cell centroids, a Euclidean minimum spanning tree restricted to the gap
//! distance, and its decomposition into paths (the tree's diameter first, then long branches),
//! with closed-loop detection and light smoothing.

use super::SliceOptions;
use crate::geom2d::Grid2;
use glam::DVec2;
use montedoro_geom::union_find::UnionFind;

/// An ordered skeleton of one profile, before simplification.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RawProfile {
    /// Ordered, smoothed points (no repeated end point when closed).
    pub skeleton: Vec<DVec2>,
    /// Whether the skeleton is a closed loop.
    pub closed: bool,
    /// Slab points in the cells the skeleton passes through.
    pub source_points: usize,
}

/// Result of tracing one slab.
pub(crate) struct Traced {
    pub profiles: Vec<RawProfile>,
    pub rejected: usize,
}

/// Marks points whose k-th neighbour distance exceeds `ratio` times the median of their
/// neighbours' k-th distances (and the resolution): isolated returns in front of or behind
/// a surface. Points with fewer than k neighbours within the gap are kept here (they end up in
/// small components that `min_points` drops, or bridge sparse stretches).
fn reject_outliers(pts: &[DVec2], o: &SliceOptions) -> Vec<bool> {
    let n = pts.len();
    let k = o.outlier_k;
    let mut keep = vec![true; n];
    if k == 0 || n <= k {
        return keep;
    }
    let grid = Grid2::new(pts, o.resolution.max(o.gap / 8.0));
    let mut dk = vec![f64::INFINITY; n];
    let mut nbrs = vec![u32::MAX; n * k];
    let mut buf = Vec::new();
    for i in 0..n {
        grid.knn_excluding(pts, i, k, o.gap, &mut buf);
        for (s, &(_, j)) in buf.iter().enumerate() {
            nbrs[i * k + s] = j;
        }
        if buf.len() == k {
            dk[i] = buf[k - 1].0.sqrt();
        }
    }
    let floor = o.resolution;
    let mut m = Vec::with_capacity(k);
    for i in 0..n {
        if !dk[i].is_finite() {
            continue;
        }
        m.clear();
        m.extend(
            nbrs[i * k..(i + 1) * k]
                .iter()
                .filter(|&&j| j != u32::MAX)
                .map(|&j| dk[j as usize])
                .filter(|d| d.is_finite()),
        );
        if m.is_empty() {
            continue;
        }
        m.sort_by(f64::total_cmp);
        let med = m[m.len() / 2].max(floor);
        if dk[i] > o.outlier_ratio * med {
            keep[i] = false;
        }
    }
    keep
}

/// Cell centroids (sorted by cell) and their point counts.
fn thin(pts: &[DVec2], keep: &[bool], h: f64) -> (Vec<DVec2>, Vec<u32>) {
    let mut keyed: Vec<((i32, i32), u32)> = pts
        .iter()
        .zip(keep)
        .enumerate()
        .filter(|(_, (_, k))| **k)
        .map(|(i, (&q, _))| (crate::geom2d::cell_of(q, h), i as u32))
        .collect();
    keyed.sort_unstable();
    let mut cent = Vec::new();
    let mut count = Vec::new();
    let mut s = 0;
    while s < keyed.len() {
        let mut e = s;
        let mut sum = DVec2::ZERO;
        while e < keyed.len() && keyed[e].0 == keyed[s].0 {
            sum += pts[keyed[e].1 as usize];
            e += 1;
        }
        cent.push(sum / (e - s) as f64);
        count.push((e - s) as u32);
        s = e;
    }
    (cent, count)
}

/// Farthest alive node from `start` in the forest (by path length), filling `parent`.
fn farthest(
    start: u32,
    adj: &[Vec<(u32, f64)>],
    alive: &[bool],
    parent: &mut [u32],
    dist: &mut [f64],
    stack: &mut Vec<u32>,
) -> u32 {
    stack.clear();
    stack.push(start);
    parent[start as usize] = u32::MAX;
    dist[start as usize] = 0.0;
    let mut best = (0.0, start);
    while let Some(x) = stack.pop() {
        let dx = dist[x as usize];
        if dx > best.0 || (dx == best.0 && x < best.1) {
            best = (dx, x);
        }
        for &(y, w) in &adj[x as usize] {
            if alive[y as usize] && y != parent[x as usize] {
                parent[y as usize] = x;
                dist[y as usize] = dx + w;
                stack.push(y);
            }
        }
    }
    best.1
}

/// `[1 2 1]` smoothing weighted by the cells' point counts (a sparse cell, such as a stray
/// return the path passes through, is pulled onto its denser neighbours); open ends stay put.
fn smooth(p: &mut Vec<DVec2>, w: &[f64], closed: bool, iterations: usize) {
    let n = p.len();
    if n < 3 || w.len() != n {
        return;
    }
    let mut tmp = p.clone();
    for _ in 0..iterations {
        for i in 0..n {
            let (a, b) = if closed {
                ((i + n - 1) % n, (i + 1) % n)
            } else if i == 0 || i == n - 1 {
                tmp[i] = p[i];
                continue;
            } else {
                (i - 1, i + 1)
            };
            let (wa, wi, wb) = (w[a], 2.0 * w[i], w[b]);
            tmp[i] = (wa * p[a] + wi * p[i] + wb * p[b]) / (wa + wi + wb);
        }
        std::mem::swap(p, &mut tmp);
    }
}

/// Traces the profiles of one slab's 2D points.
pub(crate) fn trace(pts: &[DVec2], o: &SliceOptions) -> Traced {
    let keep = reject_outliers(pts, o);
    let rejected = keep.iter().filter(|k| !**k).count();
    let (cent, count) = thin(pts, &keep, o.resolution);
    let n = cent.len();
    if n == 0 {
        return Traced {
            profiles: Vec::new(),
            rejected,
        };
    }
    // Edges of the gap graph, then Kruskal.
    let grid = Grid2::new(&cent, o.gap);
    let g2 = o.gap * o.gap;
    let mut edges: Vec<(f64, u32, u32)> = Vec::new();
    for (i, &q) in cent.iter().enumerate() {
        grid.for_near(q, 1, |j| {
            if (j as usize) > i {
                let d2 = cent[j as usize].distance_squared(q);
                if d2 <= g2 {
                    edges.push((d2, i as u32, j));
                }
            }
        });
    }
    edges.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let mut uf = UnionFind::new(n);
    let mut adj: Vec<Vec<(u32, f64)>> = vec![Vec::new(); n];
    for &(d2, a, b) in &edges {
        if uf.union(a, b) {
            let w = d2.sqrt();
            adj[a as usize].push((b, w));
            adj[b as usize].push((a, w));
        }
    }
    for a in &mut adj {
        a.sort_by_key(|e| e.0);
    }
    // Component sizes (in slab points).
    let mut comp_points = vec![0usize; n];
    for (i, &c) in count.iter().enumerate() {
        let r = uf.find(i as u32) as usize;
        comp_points[r] += c as usize;
    }
    let mut alive = vec![true; n];
    let mut parent = vec![u32::MAX; n];
    let mut dist = vec![0.0; n];
    let mut stack = Vec::new();
    let mut profiles = Vec::new();
    for root in 0..n {
        // Roots of union-find are the smallest index of each component.
        if uf.find(root as u32) as usize != root || !alive[root] {
            continue;
        }
        if comp_points[root] < o.min_points {
            continue;
        }
        let mut work: Vec<(u32, Option<u32>)> = vec![(root as u32, None)];
        while let Some((r, junction)) = work.pop() {
            if !alive[r as usize] {
                continue;
            }
            let (a, b) = match junction {
                None => {
                    let a = farthest(r, &adj, &alive, &mut parent, &mut dist, &mut stack);
                    let b = farthest(a, &adj, &alive, &mut parent, &mut dist, &mut stack);
                    (a, b)
                }
                Some(_) => {
                    let b = farthest(r, &adj, &alive, &mut parent, &mut dist, &mut stack);
                    (r, b)
                }
            };
            // Path from b back to a through the parents of the last search (rooted at a).
            let length = dist[b as usize];
            let mut path = Vec::new();
            let mut x = b;
            loop {
                path.push(x);
                if x == a {
                    break;
                }
                x = parent[x as usize];
                if x == u32::MAX {
                    break;
                }
            }
            path.reverse(); // a .. b
            let branch_len =
                length + junction.map_or(0.0, |j| cent[j as usize].distance(cent[a as usize]));
            if junction.is_some() && branch_len < o.min_branch_length {
                // The whole subtree is shorter than its longest path from the junction: drop it.
                let mut st = vec![r];
                while let Some(x) = st.pop() {
                    if alive[x as usize] {
                        alive[x as usize] = false;
                        st.extend(adj[x as usize].iter().map(|e| e.0));
                    }
                }
                continue;
            }
            for &x in &path {
                alive[x as usize] = false;
            }
            for &x in path.iter().rev() {
                for &(y, _) in adj[x as usize].iter().rev() {
                    if alive[y as usize] {
                        work.push((y, Some(x)));
                    }
                }
            }
            let source_points: usize = path.iter().map(|&x| count[x as usize] as usize).sum();
            if source_points < o.min_points {
                continue;
            }
            let nodes: Vec<u32> = junction.iter().chain(path.iter()).copied().collect();
            let mut skeleton: Vec<DVec2> = nodes.iter().map(|&x| cent[x as usize]).collect();
            let weights: Vec<f64> = nodes
                .iter()
                .map(|&x| f64::from(count[x as usize]))
                .collect();
            let ends = skeleton[0].distance(skeleton[skeleton.len() - 1]);
            let closed = junction.is_none()
                && skeleton.len() >= 4
                && length >= (3.0 * o.gap).max(5.0 * ends)
                && ends <= 2.0 * o.gap;
            smooth(&mut skeleton, &weights, closed, o.smoothing_iterations);
            skeleton.dedup();
            if skeleton.len() < 2 {
                continue;
            }
            profiles.push(RawProfile {
                skeleton,
                closed,
                source_points,
            });
        }
    }
    Traced { profiles, rejected }
}
