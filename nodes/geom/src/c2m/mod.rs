//! Cloud-to-mesh (C2M) distances and their statistics.
//!
//! For every point the exact closest point on the mesh (fan-triangulated faces) is found with a
//! [`TriangleBvh`], in f64, after bringing the cloud into the mesh's frame
//! (`p_mesh = p_cloud + (cloud.origin − mesh.origin)`).
//!
//! **Sign** ([`SignMode::ClosestTriangle`], the default) follows CloudCompare 2.11's C2M: the
//! distance is negative when the point lies behind the plane of the closest triangle
//! (`(p − v0)·((v1 − v0)×(v2 − v0)) < 0`), positive otherwise — also when the closest feature is an
//! edge or a vertex of that triangle. Among triangles at exactly the same distance the one with the
//! smallest fan-order index is taken. CloudCompare takes whichever its octree visits first, so the
//! two can differ in sign on points equidistant from triangles of a concave edge or vertex;
//! [`SignMode::CloudCompare`] reproduces CloudCompare's choice for a given octree level (see
//! `cc_ties`), so the signed statistics match it exactly.
//!
//! Results are identical for any thread count: per-point work is independent and every sum is
//! reduced in fixed-size chunks in a fixed order.

mod cc_ties;
mod stats;

pub use stats::{C2mHistogram, C2mStats};

use crate::cloud::CloudError;
use crate::mesh::MeshError;
use crate::render::ramp;
use crate::spatial::{Feature, TriangleBvh};
use crate::{PointCloud, ScalarField};
use rayon::prelude::*;

/// How C2M distances are signed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SignMode {
    /// Sign of the point's side of the closest triangle's plane (CloudCompare 2.11). Default.
    #[default]
    ClosestTriangle,
    /// As [`SignMode::ClosestTriangle`], but ties between equidistant triangles are broken the
    /// way CloudCompare 2.11's octree search at `octree_level` (1..=10, CloudCompare's
    /// `-OCTREE_LEVEL`) breaks them.
    CloudCompare {
        /// CloudCompare's octree level.
        octree_level: u8,
    },
    /// All distances positive.
    Unsigned,
}

/// C2M options.
#[derive(Debug, Clone, PartialEq)]
pub struct C2mOptions {
    /// Thresholds (metres) for the `within` shares of |d|. Default `[0.001, 0.005, 0.01, 0.05]`;
    /// every value must be finite and ≥ 0.
    pub thresholds: Vec<f64>,
    /// Search radius (metres). Points with no triangle within it get the distance
    /// `+max_distance` (as CloudCompare's `-MAX_DIST` does). Default `None` (unbounded); must be > 0.
    pub max_distance: Option<f64>,
    /// Number of histogram bins. Default 64, range 1..=100 000.
    pub histogram_bins: usize,
    /// Sign mode. Default [`SignMode::ClosestTriangle`].
    pub sign: SignMode,
}

impl Default for C2mOptions {
    fn default() -> Self {
        Self {
            thresholds: vec![0.001, 0.005, 0.01, 0.05],
            max_distance: None,
            histogram_bins: 64,
            sign: SignMode::ClosestTriangle,
        }
    }
}

/// Why C2M could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum C2mError {
    /// The cloud breaks an invariant (attribute length, NaN coordinate).
    #[error("invalid cloud: {0}")]
    Cloud(#[from] CloudError),
    /// The mesh breaks an invariant (index out of range, NaN coordinate).
    #[error("invalid mesh: {0}")]
    Mesh(#[from] MeshError),
    /// The cloud has no points.
    #[error("the cloud has no points")]
    EmptyCloud,
    /// The mesh has no faces.
    #[error("the mesh has no faces")]
    EmptyMesh,
    /// An option is out of range.
    #[error("option `{option}` is out of range: {value}")]
    InvalidOption {
        /// Option name.
        option: &'static str,
        /// Offending value.
        value: f64,
    },
}

/// Per-point C2M distances with their statistics and histogram.
#[derive(Debug, Clone, PartialEq)]
pub struct C2mResult {
    /// Signed distance per point (equal to `unsigned` in [`SignMode::Unsigned`]).
    pub signed: Vec<f64>,
    /// Unsigned distance per point.
    pub unsigned: Vec<f64>,
    /// Fan-order index of the closest triangle per point (`u32::MAX` when beyond `max_distance`).
    pub triangle: Vec<u32>,
    /// Feature of the closest triangle holding the closest point. Where it is an edge or a
    /// vertex shared by triangles whose planes disagree, the sign is ambiguous (see the module
    /// documentation).
    pub feature: Vec<Feature>,
    /// Statistics on the signed distances (mean, std, min, max signed; rms, mean_abs, percentiles
    /// and shares on |d|), comparable with CloudCompare's C2M statistics.
    pub stats: C2mStats,
    /// The same statistics computed on |d| (mean, std, min, max of the unsigned distance).
    pub unsigned_stats: C2mStats,
    /// Histogram of the signed distances (of |d| in unsigned mode).
    pub histogram: C2mHistogram,
}

/// Computes C2M distances of `cloud` to `mesh`.
pub fn cloud_to_mesh(
    cloud: &PointCloud,
    mesh: &Mesh,
    opts: &C2mOptions,
) -> Result<C2mResult, C2mError> {
    let bvh = prepare(cloud, mesh, opts)?;
    cloud_to_bvh(cloud, mesh.origin, &bvh, opts)
}

use crate::Mesh;

/// Per-point result: signed distance, unsigned distance, triangle, feature.
type PointResult = (f64, f64, u32, Feature);

/// Validates inputs and options and builds the mesh BVH.
fn prepare(cloud: &PointCloud, mesh: &Mesh, opts: &C2mOptions) -> Result<TriangleBvh, C2mError> {
    cloud.validate()?;
    mesh.validate()?;
    check_options(opts)?;
    if cloud.is_empty() {
        return Err(C2mError::EmptyCloud);
    }
    let bvh = TriangleBvh::new(mesh);
    if bvh.is_empty() {
        return Err(C2mError::EmptyMesh);
    }
    Ok(bvh)
}

fn check_options(opts: &C2mOptions) -> Result<(), C2mError> {
    if let Some(&t) = opts.thresholds.iter().find(|t| !t.is_finite() || **t < 0.0) {
        return Err(C2mError::InvalidOption {
            option: "thresholds",
            value: t,
        });
    }
    if let Some(m) = opts.max_distance
        && (m.is_nan() || m <= 0.0)
    {
        return Err(C2mError::InvalidOption {
            option: "max_distance",
            value: m,
        });
    }
    if let SignMode::CloudCompare { octree_level } = opts.sign
        && !(1..=10).contains(&octree_level)
    {
        return Err(C2mError::InvalidOption {
            option: "octree_level",
            value: f64::from(octree_level),
        });
    }
    if opts.histogram_bins == 0 || opts.histogram_bins > 100_000 {
        return Err(C2mError::InvalidOption {
            option: "histogram_bins",
            value: opts.histogram_bins as f64,
        });
    }
    Ok(())
}

/// C2M against a prebuilt BVH of a mesh whose origin is `mesh_origin` (reuse the BVH for several
/// clouds against one mesh).
pub fn cloud_to_bvh(
    cloud: &PointCloud,
    mesh_origin: glam::DVec3,
    bvh: &TriangleBvh,
    opts: &C2mOptions,
) -> Result<C2mResult, C2mError> {
    cloud.validate()?;
    check_options(opts)?;
    if cloud.is_empty() {
        return Err(C2mError::EmptyCloud);
    }
    if bvh.is_empty() {
        return Err(C2mError::EmptyMesh);
    }
    let shift = cloud.origin - mesh_origin;
    let max = opts.max_distance.unwrap_or(f64::INFINITY);
    // Visit points in Morton order (cache-friendly, and each query starts from the previous
    // point's triangle); results are scattered back and do not depend on the order.
    let order = morton_order(&cloud.positions);
    let cc_grid = match opts.sign {
        SignMode::CloudCompare { octree_level } => {
            let mut union = crate::Aabb::from_points(&cloud.positions);
            union.min += shift;
            union.max += shift;
            let mesh_box = bvh.bbox();
            union.grow(mesh_box.min);
            union.grow(mesh_box.max);
            Some(cc_ties::CcGrid::new(union, octree_level))
        }
        _ => None,
    };
    let mut per_point: Vec<PointResult> = vec![(0.0, 0.0, u32::MAX, Feature::Face); cloud.len()];
    let computed: Vec<Vec<(usize, PointResult)>> = order
        .par_chunks(512)
        .map(|chunk| {
            let mut hint = None;
            chunk
                .iter()
                .map(|&i| {
                    let q = cloud.positions[i] + shift;
                    let v = match bvh.closest_hinted(q, max, hint) {
                        Some(cp) => {
                            hint = Some(cp.triangle);
                            let d = cp.distance_squared.sqrt();
                            let side = |t: usize| match bvh.triangle(t) {
                                Some([a, b, c]) if (q - a).dot((b - a).cross(c - a)) < 0.0 => -d,
                                _ => d,
                            };
                            let s = match (opts.sign, &cc_grid) {
                                (SignMode::Unsigned, _) => d,
                                (SignMode::CloudCompare { .. }, Some(grid))
                                    if cp.feature != Feature::Face =>
                                {
                                    side(cc_tie_winner(bvh, grid, q, d, cp.triangle))
                                }
                                _ => side(cp.triangle),
                            };
                            (s, d, cp.triangle as u32, cp.feature)
                        }
                        None => (max, max, u32::MAX, Feature::Face),
                    };
                    (i, v)
                })
                .collect()
        })
        .collect();
    for (i, v) in computed.into_iter().flatten() {
        per_point[i] = v;
    }
    let signed: Vec<f64> = per_point.iter().map(|x| x.0).collect();
    let unsigned: Vec<f64> = per_point.iter().map(|x| x.1).collect();
    let triangle: Vec<u32> = per_point.iter().map(|x| x.2).collect();
    let feature: Vec<Feature> = per_point.iter().map(|x| x.3).collect();
    let stats = C2mStats::compute(&signed, &opts.thresholds);
    let unsigned_stats = C2mStats::compute(&unsigned, &opts.thresholds);
    let histogram = C2mHistogram::compute(&signed, opts.histogram_bins);
    Ok(C2mResult {
        signed,
        unsigned,
        triangle,
        feature,
        stats,
        unsigned_stats,
        histogram,
    })
}

/// The triangle CloudCompare keeps among those at distance `d` of `q` (`closest` is ours).
fn cc_tie_winner(
    bvh: &TriangleBvh,
    grid: &cc_ties::CcGrid,
    q: glam::DVec3,
    d: f64,
    closest: usize,
) -> usize {
    // CloudCompare compares 32-bit distances: triangles whose distance rounds to the same float
    // are tied for it.
    let tied = |t: usize| {
        bvh.triangle(t).is_some_and(|[a, b, c]| {
            let dt = crate::spatial::closest_point_on_triangle(q, a, b, c)
                .0
                .distance(q);
            dt as f32 == d as f32 || (dt - d).abs() <= 1e-12 * d.max(1.0)
        })
    };
    let pc = grid.cell_of(q);
    bvh.triangles_within(q, d * (1.0 + 1e-6) + 1e-12)
        .into_iter()
        .filter(|&t| tied(t))
        .filter_map(|t| {
            bvh.triangle(t)
                .map(|tri| (grid.tie_key(pc, &tri, t as u32), t))
        })
        .min()
        .map_or(closest, |(_, t)| t)
}

impl C2mResult {
    /// `cloud` with scalar fields `c2m_signed` and `c2m_abs` (replacing any of those names) and
    /// colours from the blue→green→yellow→red ramp over the histogram's range. `cloud` must be the
    /// cloud the result was computed for; extra points get no distance (NaN) and grey.
    pub fn colored_cloud(&self, cloud: &PointCloud) -> PointCloud {
        let mut out = cloud.clone();
        out.scalars
            .retain(|s| s.name != "c2m_signed" && s.name != "c2m_abs");
        let n = cloud.len();
        let get = |v: &[f64], i: usize| v.get(i).copied().unwrap_or(f64::NAN);
        out.scalars.push(ScalarField {
            name: "c2m_signed".into(),
            values: (0..n).map(|i| get(&self.signed, i)).collect(),
        });
        out.scalars.push(ScalarField {
            name: "c2m_abs".into(),
            values: (0..n).map(|i| get(&self.unsigned, i)).collect(),
        });
        let (lo, hi) = (self.histogram.lo, self.histogram.hi);
        out.colors = Some(
            (0..n)
                .map(|i| {
                    let d = get(&self.signed, i);
                    if d.is_nan() {
                        [128, 128, 128]
                    } else if hi > lo {
                        ramp((d - lo) / (hi - lo))
                    } else {
                        ramp(0.5)
                    }
                })
                .collect(),
        );
        out
    }
}

/// Point indices sorted by 21-bit-per-axis Morton code over the points' box (ties by index).
fn morton_order(points: &[glam::DVec3]) -> Vec<usize> {
    let b = crate::Aabb::from_points(points);
    let size = b.size().max(glam::DVec3::splat(1e-300));
    let spread = |mut x: u64| {
        x &= 0x1f_ffff;
        x = (x | x << 32) & 0x1f_0000_0000_ffff;
        x = (x | x << 16) & 0x1f_0000_ff00_00ff;
        x = (x | x << 8) & 0x100f_00f0_0f00_f00f;
        x = (x | x << 4) & 0x10c3_0c30_c30c_30c3;
        x = (x | x << 2) & 0x1249_2492_4924_9249;
        x
    };
    let mut keyed: Vec<(u64, usize)> = points
        .par_iter()
        .enumerate()
        .map(|(i, p)| {
            let t = ((*p - b.min) / size).clamp(glam::DVec3::ZERO, glam::DVec3::ONE) * 2_097_151.0;
            let code = spread(t.x as u64) | spread(t.y as u64) << 1 | spread(t.z as u64) << 2;
            (code, i)
        })
        .collect();
    keyed.par_sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}
