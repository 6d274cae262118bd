//! Voxel-grid downsampling of point clouds.
//!
//! The grid is anchored at the cloud's local origin (voxel `k` spans `[k·size, (k+1)·size)` in
//! local coordinates). Every occupied voxel gives one point: the centroid of its points.
//! Normals are averaged and renormalised (a zero average falls back to the first point's
//! normal), colours, intensity and scalar fields averaged, classification and scan id take
//! the most frequent value (ties: the smallest). Output order is sorted by voxel key
//! `(x, y, z)`, so the result does not depend on input order beyond floating-point summation
//! order, which follows input order within a voxel.

use crate::cloud::CloudError;
use crate::{PointCloud, ScalarField};
use glam::DVec3;
use rayon::prelude::*;

/// Why a downsample was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VoxelError {
    /// The voxel size is not a finite positive number.
    #[error("voxel size must be finite and > 0, got {size}")]
    InvalidSize {
        /// The size given.
        size: f64,
    },
    /// A point has a NaN or infinite coordinate.
    #[error("point {index} has a non-finite coordinate")]
    NonFinite {
        /// Index of the first bad point.
        index: usize,
    },
    /// An attribute has the wrong length.
    #[error("invalid cloud: {0}")]
    InvalidCloud(CloudError),
    /// A coordinate divided by the voxel size does not fit a voxel key.
    #[error("point {index} is too far from the origin for voxel size {size}")]
    OutOfRange {
        /// Index of the first such point.
        index: usize,
        /// The voxel size.
        size: f64,
    },
}

fn majority<T: Copy + Ord>(vals: impl Iterator<Item = T>, scratch: &mut Vec<T>) -> Option<T> {
    scratch.clear();
    scratch.extend(vals);
    scratch.sort_unstable();
    let mut best: Option<(T, usize)> = None;
    let mut i = 0;
    while i < scratch.len() {
        let mut j = i;
        while j < scratch.len() && scratch[j] == scratch[i] {
            j += 1;
        }
        if best.is_none_or(|(_, c)| j - i > c) {
            best = Some((scratch[i], j - i));
        }
        i = j;
    }
    best.map(|(v, _)| v)
}

/// Downsamples `cloud` to one point per occupied voxel of edge `size` metres.
pub fn voxel_downsample(cloud: &PointCloud, size: f64) -> Result<PointCloud, VoxelError> {
    if !(size.is_finite() && size > 0.0) {
        return Err(VoxelError::InvalidSize { size });
    }
    cloud.validate().map_err(|e| match e {
        CloudError::NonFinite { index } => VoxelError::NonFinite { index },
        other => VoxelError::InvalidCloud(other),
    })?;
    let limit = (1i64 << 52) as f64;
    let mut keyed: Vec<([i64; 3], u32)> = Vec::with_capacity(cloud.len());
    for (i, p) in cloud.positions.iter().enumerate() {
        if !p.is_finite() {
            return Err(VoxelError::NonFinite { index: i });
        }
        let k = (*p / size).floor();
        if k.abs().max_element() > limit {
            return Err(VoxelError::OutOfRange { index: i, size });
        }
        keyed.push(([k.x as i64, k.y as i64, k.z as i64], i as u32));
    }
    // (key, index) is a total order, so the unstable parallel sort is deterministic.
    keyed.par_sort_unstable();
    let mut groups: Vec<(usize, usize)> = Vec::new();
    let mut s = 0;
    while s < keyed.len() {
        let mut e = s + 1;
        while e < keyed.len() && keyed[e].0 == keyed[s].0 {
            e += 1;
        }
        groups.push((s, e));
        s = e;
    }
    let members = |g: &(usize, usize)| keyed[g.0..g.1].iter().map(|&(_, i)| i as usize);
    let mean3 = |g: &(usize, usize), v: &[DVec3]| -> DVec3 {
        let sum = members(g).fold(DVec3::ZERO, |a, i| a + v[i]);
        sum / (g.1 - g.0) as f64
    };
    let positions: Vec<DVec3> = groups
        .par_iter()
        .map(|g| mean3(g, &cloud.positions))
        .collect();
    let normals = cloud.normals.as_ref().map(|ns| {
        groups
            .par_iter()
            .map(|g| {
                let m = mean3(g, ns);
                m.try_normalize()
                    .unwrap_or_else(|| members(g).next().map_or(DVec3::ZERO, |i| ns[i]))
            })
            .collect()
    });
    let colors = cloud.colors.as_ref().map(|cs| {
        groups
            .par_iter()
            .map(|g| {
                let mut sum = [0u64; 3];
                for i in members(g) {
                    for (s, c) in sum.iter_mut().zip(cs[i]) {
                        *s += u64::from(c);
                    }
                }
                let n = (g.1 - g.0) as u64;
                sum.map(|s| ((s + n / 2) / n) as u8)
            })
            .collect()
    });
    let intensity = cloud.intensity.as_ref().map(|v| {
        groups
            .par_iter()
            .map(|g| {
                let sum: f64 = members(g).map(|i| f64::from(v[i])).sum();
                (sum / (g.1 - g.0) as f64) as f32
            })
            .collect()
    });
    let classification = cloud.classification.as_ref().map(|v| {
        groups
            .par_iter()
            .map_init(Vec::new, |s, g| {
                majority(members(g).map(|i| v[i]), s).unwrap_or(0)
            })
            .collect()
    });
    let scan_id = cloud.scan_id.as_ref().map(|v| {
        groups
            .par_iter()
            .map_init(Vec::new, |s, g| {
                majority(members(g).map(|i| v[i]), s).unwrap_or(0)
            })
            .collect()
    });
    let scalars = cloud
        .scalars
        .iter()
        .map(|f| ScalarField {
            name: f.name.clone(),
            values: groups
                .par_iter()
                .map(|g| members(g).map(|i| f.values[i]).sum::<f64>() / (g.1 - g.0) as f64)
                .collect(),
        })
        .collect();
    Ok(PointCloud {
        origin: cloud.origin,
        positions,
        normals,
        colors,
        intensity,
        classification,
        scan_id,
        scalars,
    })
}
