//! A synthetic statue: a robed standing figure on a plinth, with a staff held in the right
//! hand and the left hand on the hip, as an exact signed distance field ([`StatueSdf`]), a
//! watertight, manifold, outward-oriented TIN of chosen density ([`statue_mesh`]) and a noisy
//! dense cloud sampled from the true surface ([`statue_cloud`]).
//!
//! Topology by design: the staff (hand → staff → plinth → robe → body → arm) and the akimbo
//! left arm (shoulder → elbow → hand on the hip) each close a loop, so the surface has
//! genus [`StatueSdf::GENUS`] = 2, as long as the grid resolves the 44 mm staff and the gaps
//! beside the arms: keep `target_triangles ≥ 45 000` at the default size.

use super::mt::marching_tetrahedra;
use crate::rng::Rng;
use crate::{Aabb, Mesh, PointCloud, ScalarField};
use glam::DVec3;
use rayon::prelude::*;

/// Parameters of the statue.
#[derive(Debug, Clone, PartialEq)]
pub struct StatueParams {
    /// Number of triangles the TIN should have (within a few per cent). Default 200 000;
    /// range 45 000 – 20 000 000 (2 M for a "full density" survey mesh).
    pub target_triangles: usize,
    /// Height of the figure above the plinth, metres. Default 1.8; range 0.3 – 10.
    pub figure_height: f64,
    /// Height of the plinth, metres. Default 0.5; range 0.05 – 5.
    pub plinth_height: f64,
    /// Width (= depth) of the square plinth, metres. Default 0.7 (scaled with the figure is
    /// up to the caller); must exceed 0.7 × figure_height / 1.8 so the staff stands on it.
    pub plinth_width: f64,
    /// Amplitude of the drapery folds on the robe, metres at the default size. Default 0.008;
    /// range 0 – 0.015.
    pub drapery_amplitude: f64,
    /// Number of vertical folds around the robe. Default 10; range 0 – 14.
    pub drapery_folds: u32,
}

impl Default for StatueParams {
    fn default() -> Self {
        Self {
            target_triangles: 200_000,
            figure_height: 1.8,
            plinth_height: 0.5,
            plinth_width: 0.7,
            drapery_amplitude: 0.008,
            drapery_folds: 10,
        }
    }
}

/// Exact ground truth of the statue surface: negative inside, positive outside, the zero set
/// is the surface. Close to a Euclidean distance near the surface (smooth unions and the fold
/// displacement make it only approximately so away from it).
#[derive(Debug, Clone)]
pub struct StatueSdf {
    params: StatueParams,
    scale: f64,
}

fn smin(a: f64, b: f64, k: f64) -> f64 {
    let h = (k - (a - b).abs()).max(0.0);
    a.min(b) - h * h / (4.0 * k)
}

/// Exact distance to a round cone (capsule with radii `r1` at `a`, `r2` at `b`).
fn round_cone(p: DVec3, a: DVec3, b: DVec3, r1: f64, r2: f64) -> f64 {
    let ba = b - a;
    let l2 = ba.dot(ba);
    let rr = r1 - r2;
    let a2 = l2 - rr * rr;
    let il2 = 1.0 / l2;
    let pa = p - a;
    let y = pa.dot(ba);
    let z = y - l2;
    let x2 = (pa * l2 - ba * y).length_squared();
    let y2 = y * y * l2;
    let z2 = z * z * l2;
    let k = rr.signum() * rr * rr * x2;
    if z.signum() * a2 * z2 > k {
        return (x2 + z2).sqrt() * il2 - r2;
    }
    if y.signum() * a2 * y2 < k {
        return (x2 + y2).sqrt() * il2 - r1;
    }
    ((x2 * a2 * il2).sqrt() + y * rr) * il2 - r1
}

/// Near-surface distance approximation to an axis-aligned ellipsoid.
fn ellipsoid(p: DVec3, c: DVec3, r: DVec3) -> f64 {
    let q = p - c;
    let k0 = (q / r).length();
    let k1 = (q / (r * r)).length();
    if k1 < 1e-12 {
        return -r.min_element();
    }
    k0 * (k0 - 1.0) / k1
}

fn rounded_box(p: DVec3, c: DVec3, half: DVec3, r: f64) -> f64 {
    let q = (p - c).abs() - half + DVec3::splat(r);
    q.max(DVec3::ZERO).length() + q.max_element().min(0.0) - r
}

impl StatueSdf {
    /// Genus of the surface by design (the staff loop and the akimbo arm loop).
    pub const GENUS: u64 = 2;

    /// The field for `params`.
    pub fn new(params: &StatueParams) -> Self {
        Self {
            params: params.clone(),
            scale: params.figure_height / 1.8,
        }
    }

    /// Signed distance (metres) at `p`: negative inside.
    pub fn distance(&self, p: DVec3) -> f64 {
        let pp = &self.params;
        let ph = pp.plinth_height;
        let w = pp.plinth_width * 0.5;
        let plinth = rounded_box(
            p,
            DVec3::new(0.0, 0.0, ph * 0.5),
            DVec3::new(w, w, ph * 0.5),
            0.01_f64.min(w * 0.2).min(ph * 0.2),
        );
        let s = self.scale;
        let q = (p - DVec3::new(0.0, 0.0, ph)) / s;
        self.figure(q, plinth / s) * s
    }

    /// The figure in figure coordinates (z = 0 on the plinth top, 1.8 m tall), united with
    /// `plinth` (already in figure units).
    fn figure(&self, q: DVec3, plinth: f64) -> f64 {
        let v = DVec3::new;
        let pp = &self.params;
        // Robe: a round cone with vertical folds fading out towards the waist.
        let mut robe = round_cone(q, v(0.0, 0.0, 0.0), v(0.0, 0.0, 0.95), 0.27, 0.17);
        if pp.drapery_folds > 0 && pp.drapery_amplitude != 0.0 {
            let theta = q.y.atan2(q.x);
            let fade = ((0.85 - q.z) / 0.3).clamp(0.0, 1.0);
            let amp = pp.drapery_amplitude / self.scale;
            robe -= amp * fade * (f64::from(pp.drapery_folds) * theta).sin();
        }
        let torso = ellipsoid(q, v(0.0, 0.0, 1.1), v(0.19, 0.12, 0.3));
        let shoulders = round_cone(q, v(-0.18, 0.0, 1.32), v(0.18, 0.0, 1.32), 0.06, 0.06);
        let neck = round_cone(q, v(0.0, 0.0, 1.38), v(0.0, 0.0, 1.52), 0.05, 0.05);
        let head = ellipsoid(q, v(0.0, 0.0, 1.62), v(0.09, 0.1, 0.12));
        // Right arm forward, hand holding the staff.
        let r_upper = round_cone(q, v(-0.18, 0.0, 1.32), v(-0.38, 0.10, 1.10), 0.05, 0.045);
        let r_fore = round_cone(q, v(-0.38, 0.10, 1.10), v(-0.34, 0.30, 1.05), 0.045, 0.04);
        let r_hand = ellipsoid(q, v(-0.34, 0.30, 1.05), v(0.05, 0.05, 0.06));
        let staff = round_cone(q, v(-0.34, 0.30, -0.05), v(-0.34, 0.30, 1.75), 0.022, 0.022);
        // Left arm akimbo: elbow out, hand on the hip.
        let l_upper = round_cone(q, v(0.18, 0.0, 1.32), v(0.40, -0.04, 1.10), 0.05, 0.045);
        let l_fore = round_cone(q, v(0.40, -0.04, 1.10), v(0.19, -0.02, 0.93), 0.045, 0.04);
        let l_hand = ellipsoid(q, v(0.19, -0.02, 0.93), v(0.045, 0.05, 0.045));

        let k = 0.03;
        let mut body = smin(robe, torso, 0.06);
        body = smin(body, shoulders, k);
        body = smin(body, neck, k);
        body = smin(body, head, 0.02);
        let right = smin(smin(r_upper, r_fore, 0.02), r_hand, 0.015);
        let left = smin(smin(l_upper, l_fore, 0.02), l_hand, 0.015);
        body = smin(body, right, k);
        body = smin(body, left, 0.02);
        body = smin(body, staff, 0.01);
        smin(body, plinth, 0.02)
    }

    /// Central-difference gradient of [`Self::distance`].
    pub fn gradient(&self, p: DVec3) -> DVec3 {
        let e = 1e-6 * self.scale.max(1e-3);
        let d = |o: DVec3| self.distance(p + o) - self.distance(p - o);
        DVec3::new(d(DVec3::X * e), d(DVec3::Y * e), d(DVec3::Z * e)) / (2.0 * e)
    }

    /// First-order signed distance `f / |∇f|` (a better Euclidean estimate near the surface).
    pub fn normalized_distance(&self, p: DVec3) -> f64 {
        let g = self.gradient(p).length();
        if g > 1e-9 {
            self.distance(p) / g
        } else {
            self.distance(p)
        }
    }

    /// `p` moved onto the zero set by a few Newton steps along the gradient.
    pub fn project(&self, mut p: DVec3) -> DVec3 {
        for _ in 0..4 {
            let g = self.gradient(p);
            let g2 = g.length_squared();
            if g2 < 1e-18 {
                break;
            }
            p -= g * (self.distance(p) / g2);
        }
        p
    }

    /// A box that contains the whole statue.
    pub fn bbox(&self) -> Aabb {
        let s = self.scale;
        let w = (self.params.plinth_width * 0.5).max(0.47 * s);
        let top = self.params.plinth_height + 1.8 * s;
        Aabb::new(DVec3::new(-w, -w, 0.0), DVec3::new(w, w, top))
    }
}

/// Triangle count of the marching-tetrahedra mesh per (area / h²), measured; only the first
/// guess of the calibration pass uses it.
const TRIANGLES_PER_CELL_AREA: f64 = 7.0;

/// The statue as a closed, manifold, outward-oriented triangle mesh with about
/// `params.target_triangles` triangles (two coarse calibration passes fix the grid spacing),
/// its vertices projected onto the zero set of [`StatueSdf`].
pub fn statue_mesh(params: &StatueParams) -> Mesh {
    let sdf = StatueSdf::new(params);
    let bbox = sdf.bbox();
    let f = |p: DVec3| sdf.distance(p);
    let target = params.target_triangles.max(100) as f64;
    let area_guess = 5.4 * sdf.scale * sdf.scale;
    let calib = (target / 16.0).clamp(10_000.0_f64.min(target), 150_000.0);
    let h0 = (TRIANGLES_PER_CELL_AREA * area_guess / calib).sqrt();
    // Conservative skip bound: folds add at most their amplitude, smooth unions k/4.
    let margin = 2.0 * params.drapery_amplitude.abs() + 0.02 * sdf.scale;
    let lipschitz = 1.5;
    // Two coarse passes fit T(h) = a/h² + b/h (the 1/h term covers thin parts), then solve
    // for the spacing that gives the target.
    let t0 = marching_tetrahedra(&f, &bbox, h0, lipschitz, margin).face_count() as f64;
    let h1 = h0 / std::f64::consts::SQRT_2;
    let t1 = marching_tetrahedra(&f, &bbox, h1, lipschitz, margin).face_count() as f64;
    let (x0, x1) = (1.0 / h0, 1.0 / h1);
    let det = x0 * x0 * x1 - x1 * x1 * x0;
    let a = (t0 * x1 - t1 * x0) / det;
    let b = (x0 * x0 * t1 - x1 * x1 * t0) / det;
    let x = if a > 0.0 {
        (-b + (b * b + 4.0 * a * target).sqrt()) / (2.0 * a)
    } else {
        x1 * (target / t1.max(1.0)).sqrt()
    };
    let h = if x.is_finite() && x > 0.0 {
        1.0 / x
    } else {
        h1
    };
    let mut mesh = marching_tetrahedra(&f, &bbox, h, lipschitz, margin);
    // Move vertices onto the exact zero set (at most half a cell, so no vertex jumps).
    mesh.positions.par_iter_mut().for_each(|p| {
        let q = sdf.project(*p);
        if q.is_finite() && (q - *p).length() <= 0.5 * h {
            *p = q;
        }
    });
    mesh
}

/// A noisy dense cloud of the statue: `n_points` samples, uniform by area on the true surface
/// (sampled on the TIN of `params`, then projected onto the zero set of [`StatueSdf`]), each
/// moved along the true normal by a Gaussian of standard deviation `noise_sigma` metres.
///
/// The cloud carries the true unit normals and a scalar field `noise` with each point's
/// signed offset. Deterministic from `seed` whatever the thread count.
pub fn statue_cloud(
    params: &StatueParams,
    n_points: usize,
    noise_sigma: f64,
    seed: u64,
) -> PointCloud {
    statue_cloud_with_outliers(params, n_points, noise_sigma, 0.0, seed)
}

/// [`statue_cloud`] where a fraction `outlier_fraction` (0 – 1) of the points are replaced by
/// outliers uniform in the statue's bounding box grown by 0.2 m (their `noise` is NaN).
pub fn statue_cloud_with_outliers(
    params: &StatueParams,
    n_points: usize,
    noise_sigma: f64,
    outlier_fraction: f64,
    seed: u64,
) -> PointCloud {
    let sdf = StatueSdf::new(params);
    let mesh = statue_mesh(params);
    let tris: Vec<[DVec3; 3]> = mesh.triangle_positions().collect();
    let mut cum = Vec::with_capacity(tris.len());
    let mut acc = 0.0;
    for t in &tris {
        acc += 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length();
        cum.push(acc);
    }
    let bbox = sdf.bbox();
    let lo = bbox.min - DVec3::splat(0.2);
    let hi = bbox.max + DVec3::splat(0.2);
    let sigma = if noise_sigma.is_finite() {
        noise_sigma.abs()
    } else {
        0.0
    };
    let outlier_fraction = if outlier_fraction.is_finite() {
        outlier_fraction.clamp(0.0, 1.0)
    } else {
        0.0
    };
    const CHUNK: usize = 4096;
    let chunks: Vec<Vec<(DVec3, DVec3, f64)>> = (0..n_points.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut rng = Rng::new(seed ^ (c as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
            let n = CHUNK.min(n_points - c * CHUNK);
            (0..n)
                .map(|_| {
                    if cum.is_empty() || rng.uniform() < outlier_fraction {
                        let p = DVec3::new(
                            rng.range(lo.x, hi.x),
                            rng.range(lo.y, hi.y),
                            rng.range(lo.z, hi.z),
                        );
                        return (p, DVec3::Z, f64::NAN);
                    }
                    let r = rng.uniform() * acc;
                    let ti = cum.partition_point(|&x| x < r).min(tris.len() - 1);
                    let [a, b, cc] = tris[ti];
                    let (u, v) = (rng.uniform(), rng.uniform());
                    let su = u.sqrt();
                    let p = a * (1.0 - su) + b * (su * (1.0 - v)) + cc * (su * v);
                    let p = sdf.project(p);
                    let n = sdf.gradient(p).normalize_or_zero();
                    let e = sigma * rng.normal();
                    (p + n * e, n, e)
                })
                .collect()
        })
        .collect();
    let mut positions = Vec::with_capacity(n_points);
    let mut normals = Vec::with_capacity(n_points);
    let mut noise = Vec::with_capacity(n_points);
    for ch in chunks {
        for (p, n, e) in ch {
            positions.push(p);
            normals.push(n);
            noise.push(e);
        }
    }
    PointCloud {
        positions,
        normals: Some(normals),
        scalars: vec![ScalarField {
            name: "noise".into(),
            values: noise,
        }],
        ..Default::default()
    }
}
