//! Outlier removal for point clouds: statistical (mean distance to the k nearest neighbours, as in
//! PCL's `StatisticalOutlierRemoval`) and radius-count based. Deterministic and parallel.

use crate::PointCloud;
use crate::spatial::PointIndex;
use rayon::prelude::*;

/// Mean distance of each point to its `k` nearest other points (the point itself excluded).
pub fn mean_knn_distances(cloud: &PointCloud, k: usize) -> Vec<f64> {
    let index = PointIndex::new(&cloud.positions);
    cloud
        .positions
        .par_iter()
        .enumerate()
        .with_min_len(512)
        .map(|(i, &p)| {
            if !p.is_finite() {
                return f64::INFINITY;
            }
            let mut nb = index.knn(p, k + 1);
            match nb.iter().position(|x| x.0 == i) {
                Some(at) => {
                    nb.remove(at);
                }
                None => {
                    nb.pop();
                }
            }
            if nb.is_empty() {
                return 0.0;
            }
            nb.iter().map(|x| x.1.sqrt()).sum::<f64>() / nb.len() as f64
        })
        .collect()
}

/// Removes points whose mean distance to their `k` nearest neighbours exceeds
/// `mean + std_ratio · std` of those mean distances over the cloud (sample standard deviation,
/// as PCL). Non-finite points are always removed. Returns the kept cloud (all attributes) and the
/// number of removed points.
pub fn statistical_outlier_removal(
    cloud: &PointCloud,
    k: usize,
    std_ratio: f64,
) -> (PointCloud, usize) {
    let k = k.max(1);
    let d = mean_knn_distances(cloud, k);
    let finite: Vec<f64> = d.iter().copied().filter(|x| x.is_finite()).collect();
    let n = finite.len();
    if n == 0 {
        return (cloud.filter_by_index(|_| false), cloud.len());
    }
    let mean = finite.iter().sum::<f64>() / n as f64;
    let var = if n > 1 {
        finite.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1) as f64
    } else {
        0.0
    };
    let limit = mean + std_ratio * var.sqrt();
    let kept = cloud.filter_by_index(|i| d[i] <= limit);
    let removed = cloud.len() - kept.len();
    (kept, removed)
}

/// Removes points with fewer than `min_neighbors` other points within `radius`. Non-finite points
/// are always removed. Returns the kept cloud and the number of removed points.
pub fn radius_outlier_removal(
    cloud: &PointCloud,
    radius: f64,
    min_neighbors: usize,
) -> (PointCloud, usize) {
    let index = PointIndex::new(&cloud.positions);
    let keep: Vec<bool> = cloud
        .positions
        .par_iter()
        .with_min_len(512)
        .map(|&p| {
            p.is_finite() && index.within_radius(p, radius).len().saturating_sub(1) >= min_neighbors
        })
        .collect();
    let kept = cloud.filter_by_index(|i| keep[i]);
    let removed = cloud.len() - kept.len();
    (kept, removed)
}
