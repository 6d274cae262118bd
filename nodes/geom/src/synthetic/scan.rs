//! Terrestrial laser scan simulation: rays from each station over a jittered spherical grid,
//! first hit by BVH ray casting (so density falls with range and occlusion is natural), range
//! noise along the ray, a small fraction of outliers, intensity from incidence and material.

use super::church::{ChurchModel, PartKind};
use crate::ops::merge::{MergeError, merge_meshes};
use crate::rng::Rng;
use crate::spatial::TriangleBvh;
use crate::{Mesh, PointCloud, ScalarField};
use glam::DVec3;
use rayon::prelude::*;

/// Scanner settings.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanParams {
    /// Seed of the jitter, noise and outlier streams. Default 1.
    pub seed: u64,
    /// Station positions (the scanner's optical centre). Default: empty, meaning the scene's
    /// default stations ([`ChurchModel::default_stations`]).
    pub stations: Vec<DVec3>,
    /// Angular step of the grid in azimuth and elevation, degrees. Default 0.7 (about 400 k
    /// points for the default church); range 0.02 – 10.
    pub angular_step_deg: f64,
    /// Lowest elevation scanned (the tripod hides the rest), degrees. Default −60.
    pub min_elevation_deg: f64,
    /// Jitter of each ray, as a fraction of the step (uniform ±half). Default 0.3; range 0 – 1.
    pub jitter: f64,
    /// Standard deviation of the range noise, metres. Default 0.003.
    pub range_noise_sigma: f64,
    /// Maximum range, metres. Default 60.
    pub max_range: f64,
    /// Minimum range (closer returns are dropped), metres. Default 0.3.
    pub min_range: f64,
    /// Fraction of returns replaced by outliers (mixed pixels behind edges, passers-by and
    /// birds in front of the surface). Default 0.002; range 0 – 1.
    pub outlier_fraction: f64,
}

impl Default for ScanParams {
    fn default() -> Self {
        Self {
            seed: 1,
            stations: Vec::new(),
            angular_step_deg: 0.7,
            min_elevation_deg: -60.0,
            jitter: 0.3,
            range_noise_sigma: 0.003,
            max_range: 60.0,
            min_range: 0.3,
            outlier_fraction: 0.002,
        }
    }
}

/// Why a scan could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScanError {
    /// A parameter is out of range.
    #[error("scan parameter `{name}` = {value} is out of range")]
    Parameter {
        /// Parameter name.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// No station was given.
    #[error("no scanner station")]
    NoStation,
    /// The scene meshes could not be merged.
    #[error(transparent)]
    Merge(#[from] MergeError),
}

/// ASPRS classes written by the scan: ground, building, low noise (outliers).
const CLASS_GROUND: u8 = 2;
const CLASS_BUILDING: u8 = 6;
const CLASS_NOISE: u8 = 7;

/// Scans `meshes` (with per-mesh diffuse `reflectance` and "is ground" flags) from
/// `params.stations`.
///
/// The cloud has `scan_id` = station index, `intensity` (0 – 65535 scale:
/// `reflectance · |cos incidence| / (1 + (range / 40 m)²)`), ASPRS `classification`
/// (2 ground, 6 building, 7 outlier), and scalar fields `part` (index of the mesh hit, −1 for
/// outliers) and `range`. Normals are not set. Deterministic whatever the thread count.
pub fn scan(
    meshes: &[&Mesh],
    reflectance: &[f32],
    ground: &[bool],
    params: &ScanParams,
) -> Result<PointCloud, ScanError> {
    let p = params;
    let bad = |name, value: f64, lo: f64, hi: f64| {
        if value.is_finite() && value >= lo && value <= hi {
            Ok(())
        } else {
            Err(ScanError::Parameter { name, value })
        }
    };
    bad("angular_step_deg", p.angular_step_deg, 0.02, 10.0)?;
    bad("min_elevation_deg", p.min_elevation_deg, -90.0, 80.0)?;
    bad("jitter", p.jitter, 0.0, 1.0)?;
    bad("range_noise_sigma", p.range_noise_sigma, 0.0, 1.0)?;
    bad("max_range", p.max_range, 0.1, 1.0e4)?;
    bad("min_range", p.min_range, 0.0, p.max_range)?;
    bad("outlier_fraction", p.outlier_fraction, 0.0, 1.0)?;
    if p.stations.is_empty() {
        return Err(ScanError::NoStation);
    }
    if let Some(s) = p.stations.iter().find(|s| !s.is_finite()) {
        return Err(ScanError::Parameter {
            name: "stations",
            value: s.x + s.y + s.z,
        });
    }
    let scene = merge_meshes(meshes)?;
    let mut face_start = Vec::with_capacity(meshes.len());
    let mut acc = 0;
    for m in meshes {
        face_start.push(acc);
        acc += m.face_count();
    }
    let bvh = TriangleBvh::new(&scene);
    let step = p.angular_step_deg.to_radians();
    let n_az = (std::f64::consts::TAU / step).round().max(1.0) as u64;
    let el_min = p.min_elevation_deg.to_radians();
    let n_el = ((std::f64::consts::FRAC_PI_2 - el_min) / step)
        .floor()
        .max(1.0) as u64;
    let rows: Vec<(u32, u64)> = (0..p.stations.len() as u32)
        .flat_map(|s| (0..n_el).map(move |r| (s, r)))
        .collect();
    type Return = (DVec3, f32, u8, u32, f64, f64);
    let out: Vec<Vec<Return>> = rows
        .par_iter()
        .map(|&(s, r)| {
            let station = p.stations[s as usize];
            let mut rng =
                Rng::new(p.seed ^ (u64::from(s) << 40) ^ r.wrapping_mul(0x9E37_79B9_7F4A_7C15));
            let mut pts = Vec::new();
            for c in 0..n_az {
                let ja = (rng.uniform() - 0.5) * p.jitter;
                let je = (rng.uniform() - 0.5) * p.jitter;
                let noise = rng.normal();
                let u_out = rng.uniform();
                let u_kind = rng.uniform();
                let u_where = rng.uniform();
                let az = (c as f64 + ja) * step;
                let el = (el_min + (r as f64 + 0.5 + je) * step).min(std::f64::consts::FRAC_PI_2);
                let dir = DVec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
                let Some(hit) = bvh.ray_cast(station, dir, p.max_range) else {
                    continue;
                };
                if hit.t < p.min_range {
                    continue;
                }
                let part = face_start
                    .partition_point(|&f| f <= hit.face)
                    .saturating_sub(1);
                let (range, class, part_id) = if u_out < p.outlier_fraction {
                    let range = if u_kind < 0.5 {
                        hit.t + 0.05 + 1.45 * u_where // mixed pixel behind the edge
                    } else {
                        p.min_range + (hit.t - p.min_range) * u_where // something in front
                    };
                    (range, CLASS_NOISE, -1.0)
                } else {
                    let class = if ground.get(part).copied().unwrap_or(false) {
                        CLASS_GROUND
                    } else {
                        CLASS_BUILDING
                    };
                    (hit.t + p.range_noise_sigma * noise, class, part as f64)
                };
                let refl = f64::from(reflectance.get(part).copied().unwrap_or(0.5));
                let cosi = hit.normal.dot(dir).abs();
                let intensity = 65535.0 * refl * cosi / (1.0 + (hit.t / 40.0).powi(2));
                pts.push((
                    station + dir * range,
                    intensity as f32,
                    class,
                    s,
                    part_id,
                    range,
                ));
            }
            pts
        })
        .collect();
    let total: usize = out.iter().map(Vec::len).sum();
    let mut cloud = PointCloud {
        positions: Vec::with_capacity(total),
        intensity: Some(Vec::with_capacity(total)),
        classification: Some(Vec::with_capacity(total)),
        scan_id: Some(Vec::with_capacity(total)),
        ..Default::default()
    };
    let mut part = Vec::with_capacity(total);
    let mut range = Vec::with_capacity(total);
    let (mut ints, mut classes, mut ids) = (Vec::new(), Vec::new(), Vec::new());
    for row in out {
        for (q, i, c, s, pid, r) in row {
            cloud.positions.push(q);
            ints.push(i);
            classes.push(c);
            ids.push(s);
            part.push(pid);
            range.push(r);
        }
    }
    cloud.intensity = Some(ints);
    cloud.classification = Some(classes);
    cloud.scan_id = Some(ids);
    cloud.scalars = vec![
        ScalarField {
            name: "part".into(),
            values: part,
        },
        ScalarField {
            name: "range".into(),
            values: range,
        },
    ];
    Ok(cloud)
}

impl ChurchModel {
    /// Scans the church's parts (materials by [`PartKind`]); empty `params.stations` means
    /// [`ChurchModel::default_stations`]. The `part` scalar indexes [`ChurchModel::parts`].
    pub fn scan(&self, params: &ScanParams) -> Result<PointCloud, ScanError> {
        let meshes: Vec<&Mesh> = self.parts.iter().map(|p| &p.mesh).collect();
        let refl: Vec<f32> = self.parts.iter().map(|p| p.kind.reflectance()).collect();
        let ground: Vec<bool> = self
            .parts
            .iter()
            .map(|p| p.kind == PartKind::Site)
            .collect();
        if params.stations.is_empty() {
            let mut p = params.clone();
            p.stations = self.default_stations();
            scan(&meshes, &refl, &ground, &p)
        } else {
            scan(&meshes, &refl, &ground, params)
        }
    }
}
