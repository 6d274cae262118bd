//! Normal estimation for point clouds: k-nearest-neighbour PCA (smallest eigenvector of the
//! neighbourhood covariance, by cyclic Jacobi rotations) and consistent orientation, either towards
//! a viewpoint or by minimum-spanning-tree propagation over the k-NN graph (Hoppe et al. 1992).
//! Parallel and deterministic: the same normals for any thread count.

use crate::PointCloud;
use crate::spatial::PointIndex;
use glam::{DMat3, DVec3};
use rayon::prelude::*;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// How estimated normals are oriented.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Orientation {
    /// Minimum-spanning-tree propagation over the symmetric k-NN graph (weight `1 − |nᵢ·nⱼ|`);
    /// each connected component is seeded at its point farthest from the component centroid,
    /// pointing away from that centroid — outward on closed surfaces. Default.
    #[default]
    Outward,
    /// MST propagation seeded at each component's highest point, pointing up (+Z): upward on
    /// terrain and floors.
    Upward,
    /// Every normal points towards this viewpoint (a scanner position, in the cloud's frame).
    TowardsViewpoint(DVec3),
    /// Per-point scanner stations (cloud frame): point `i` points towards `stations[scan_id[i]]`.
    /// Points of a cloud without `scan_id`, or with an id beyond `stations`, keep the PCA sign.
    TowardsStations(Vec<DVec3>),
    /// Leave the PCA sign as computed (deterministic but arbitrary).
    Unoriented,
}

/// Eigen-decomposition of a symmetric 3×3 matrix by cyclic Jacobi rotations: eigenvalues in
/// ascending order with their unit eigenvectors (columns).
pub fn symmetric_eigen3(m: DMat3) -> ([f64; 3], [DVec3; 3]) {
    let mut a = [[0.0f64; 3]; 3];
    for (i, row) in a.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = m.col(j)[i];
        }
    }
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _sweep in 0..50 {
        let off = a[0][1].abs() + a[0][2].abs() + a[1][2].abs();
        let diag = a[0][0].abs() + a[1][1].abs() + a[2][2].abs();
        if off <= 1e-300 || off <= diag * 1e-18 {
            break;
        }
        for (p, q) in [(0usize, 1usize), (0, 2), (1, 2)] {
            if a[p][q] == 0.0 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            for row in a.iter_mut() {
                let (akp, akq) = (row[p], row[q]);
                row[p] = c * akp - s * akq;
                row[q] = s * akp + c * akq;
            }
            let (rp, rq) = (a[p], a[q]);
            for k in 0..3 {
                a[p][k] = c * rp[k] - s * rq[k];
                a[q][k] = s * rp[k] + c * rq[k];
            }
            for row in v.iter_mut() {
                let (vkp, vkq) = (row[p], row[q]);
                row[p] = c * vkp - s * vkq;
                row[q] = s * vkp + c * vkq;
            }
        }
    }
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| a[i][i].total_cmp(&a[j][j]).then(i.cmp(&j)));
    let vals = order.map(|i| a[i][i]);
    let vecs = order.map(|i| DVec3::new(v[0][i], v[1][i], v[2][i]).normalize_or_zero());
    (vals, vecs)
}

/// Unoriented PCA normal of the points at `idx`, with a deterministic sign (largest component
/// positive).
fn pca_normal(points: &[DVec3], idx: &[(usize, f64)]) -> DVec3 {
    if idx.len() < 3 {
        return DVec3::Z;
    }
    let n = idx.len() as f64;
    let c = idx.iter().map(|&(i, _)| points[i]).sum::<DVec3>() / n;
    let mut cov = [0.0f64; 6];
    for &(i, _) in idx {
        let d = points[i] - c;
        cov[0] += d.x * d.x;
        cov[1] += d.x * d.y;
        cov[2] += d.x * d.z;
        cov[3] += d.y * d.y;
        cov[4] += d.y * d.z;
        cov[5] += d.z * d.z;
    }
    let m = DMat3::from_cols(
        DVec3::new(cov[0], cov[1], cov[2]),
        DVec3::new(cov[1], cov[3], cov[4]),
        DVec3::new(cov[2], cov[4], cov[5]),
    );
    let (_, vecs) = symmetric_eigen3(m);
    let nrm = vecs[0];
    if nrm == DVec3::ZERO {
        return DVec3::Z;
    }
    let a = nrm.abs();
    let k = if a.x >= a.y && a.x >= a.z {
        0
    } else if a.y >= a.z {
        1
    } else {
        2
    };
    if nrm[k] < 0.0 { -nrm } else { nrm }
}

/// Estimates unit normals from the `k` nearest neighbours of each point (the point included;
/// `k` is raised to at least 3) and orients them. Returns a copy of `cloud` with `normals` set.
/// Non-finite points get the normal `+Z`.
pub fn estimate_normals(cloud: &PointCloud, k: usize, orient: Orientation) -> PointCloud {
    estimate_normals_with(cloud, k, &orient)
}

/// [`estimate_normals`] taking the orientation by reference.
pub fn estimate_normals_with(cloud: &PointCloud, k: usize, orient: &Orientation) -> PointCloud {
    let k = k.max(3);
    let pts = &cloud.positions;
    let index = PointIndex::new(pts);
    let neighbours: Vec<Vec<(usize, f64)>> = pts
        .par_iter()
        .with_min_len(512)
        .map(|&p| index.knn(p, k))
        .collect();
    let mut normals: Vec<DVec3> = neighbours
        .par_iter()
        .with_min_len(512)
        .map(|nb| pca_normal(pts, nb))
        .collect();
    match orient {
        Orientation::Unoriented => {}
        &Orientation::TowardsViewpoint(v) => {
            normals
                .par_iter_mut()
                .zip(pts.par_iter())
                .for_each(|(n, &p)| {
                    if n.dot(v - p) < 0.0 {
                        *n = -*n;
                    }
                });
        }
        Orientation::TowardsStations(stations) => {
            if let Some(ids) = &cloud.scan_id {
                for ((n, &p), &s) in normals.iter_mut().zip(pts).zip(ids) {
                    if let Some(&v) = stations.get(s as usize)
                        && n.dot(v - p) < 0.0
                    {
                        *n = -*n;
                    }
                }
            }
        }
        Orientation::Outward => propagate(pts, &neighbours, &mut normals, false),
        Orientation::Upward => propagate(pts, &neighbours, &mut normals, true),
    }
    let mut out = cloud.clone();
    out.normals = Some(normals);
    out
}

/// Prim-queue entry ordered by (weight, target, source), smallest first.
#[derive(Debug, PartialEq)]
struct Edge(f64, usize, usize);
impl Eq for Edge {}
impl PartialOrd for Edge {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Edge {
    fn cmp(&self, o: &Self) -> Ordering {
        o.0.total_cmp(&self.0)
            .then(o.1.cmp(&self.1))
            .then(o.2.cmp(&self.2))
    }
}

/// Hoppe-style orientation: MST over the symmetric k-NN graph, flipping each normal to agree with
/// its tree parent; one seed per connected component.
fn propagate(pts: &[DVec3], nb: &[Vec<(usize, f64)>], normals: &mut [DVec3], upward: bool) {
    let n = pts.len();
    // Symmetric adjacency in CSR form.
    let mut deg = vec![0u32; n + 1];
    for (i, l) in nb.iter().enumerate() {
        for &(j, _) in l {
            if j != i {
                deg[i] += 1;
                deg[j] += 1;
            }
        }
    }
    let mut off = vec![0usize; n + 1];
    for i in 0..n {
        off[i + 1] = off[i] + deg[i] as usize;
    }
    let mut fill = off.clone();
    let mut adj = vec![0u32; off[n]];
    for (i, l) in nb.iter().enumerate() {
        for &(j, _) in l {
            if j != i {
                adj[fill[i]] = j as u32;
                fill[i] += 1;
                adj[fill[j]] = i as u32;
                fill[j] += 1;
            }
        }
    }
    // Components (BFS in index order) to choose one seed each.
    let mut comp = vec![u32::MAX; n];
    let mut members: Vec<usize> = Vec::new();
    let mut visited = vec![false; n];
    let mut heap = BinaryHeap::new();
    for start in 0..n {
        if comp[start] != u32::MAX || !pts[start].is_finite() {
            continue;
        }
        members.clear();
        comp[start] = start as u32;
        members.push(start);
        let mut h = 0;
        while h < members.len() {
            let i = members[h];
            h += 1;
            for &j in &adj[off[i]..off[i + 1]] {
                let j = j as usize;
                if comp[j] == u32::MAX {
                    comp[j] = start as u32;
                    members.push(j);
                }
            }
        }
        let seed = if upward {
            members
                .iter()
                .copied()
                .max_by(|&a, &b| pts[a].z.total_cmp(&pts[b].z).then(b.cmp(&a)))
        } else {
            let c = members.iter().map(|&i| pts[i]).sum::<DVec3>() / members.len() as f64;
            members
                .iter()
                .copied()
                .max_by(|&a, &b| {
                    pts[a]
                        .distance_squared(c)
                        .total_cmp(&pts[b].distance_squared(c))
                        .then(b.cmp(&a))
                })
                .inspect(|&s| {
                    if normals[s].dot(pts[s] - c) < 0.0 {
                        normals[s] = -normals[s];
                    }
                })
        };
        let Some(seed) = seed else { continue };
        if upward && normals[seed].z < 0.0 {
            normals[seed] = -normals[seed];
        }
        heap.clear();
        heap.push(Edge(0.0, seed, seed));
        while let Some(Edge(_, i, parent)) = heap.pop() {
            if visited[i] {
                continue;
            }
            visited[i] = true;
            if i != parent && normals[i].dot(normals[parent]) < 0.0 {
                normals[i] = -normals[i];
            }
            for &j in &adj[off[i]..off[i + 1]] {
                let j = j as usize;
                if !visited[j] {
                    let w = 1.0 - normals[i].dot(normals[j]).abs();
                    heap.push(Edge(w, j, i));
                }
            }
        }
    }
}
