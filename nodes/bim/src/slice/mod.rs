//! Section planes and slicing: a family of parallel planes (or explicit planes) cuts a point
//! cloud into slabs; the points of each slab, projected into its plane, become **ordered profile
//! polylines** (several per section where it crosses several walls, openings or objects),
//! simplified to a tolerance and optionally fitted with NURBS curves.
//!
//! Points are bucketed by plane once (O(N log P) for parallel planes), and sections are traced
//! in parallel; results are identical whatever the thread count.
//!
//! How a slab becomes profiles ([`SliceOptions`] names the knobs):
//! 1. points within `±slab_thickness / 2` of the plane are projected to plane coordinates;
//! 2. isolated returns are rejected by k-NN density: a point whose k-th neighbour is more than
//!    `outlier_ratio` times farther than its neighbours' k-th neighbours;
//! 3. the rest is thinned to the centroids of square cells of side `resolution`;
//! 4. centroids closer than `gap` are linked; the minimum spanning tree of each linked group
//!    is split into paths: its longest path (diameter) first, then every branch longer than
//!    `min_branch_length` as a profile of its own, starting at the junction; shorter spurs
//!    (noise) are dropped;
//! 5. a path whose ends are within `2 gap` of each other (and at least five times that apart
//!    along the path) is a closed loop;
//! 6. paths are smoothed (`[1 2 1]` weighted by the cells' point counts, `smoothing_iterations`
//!    times, ends fixed), simplified
//!    by Douglas–Peucker to `simplify_tolerance` and optionally fitted.
//!
//! A scan sees surfaces, not solids: a horizontal section through a wall gives one profile for
//! its inner face (seen from inside) and one for its outer face, joined where a reveal (door
//! jamb) or an end face was scanned. Gaps wider than `gap` (openings, occlusions) split profiles.

mod trace;

use crate::geom2d::{Rect2, simplify_closed, simplify_open};
use glam::{DVec2, DVec3};
use montedoro_geom::{Aabb, Plane, PointCloud, Polyline};
use montedoro_nurbs::fit::{approximate_to_tolerance, interpolate};
use montedoro_nurbs::{NurbsCurve, NurbsError, Parametrization};
use rayon::prelude::*;

/// Largest number of planes a family may produce.
pub const MAX_SECTIONS: usize = 100_000;

/// Direction of a family of parallel section planes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SectionAxis {
    /// Planes normal to X (in-plane coordinates: y, z).
    X,
    /// Planes normal to Y (in-plane coordinates: −x, z).
    Y,
    /// Horizontal planes, normal to Z (in-plane coordinates: x, y).
    Z,
    /// Planes normal to the given vector (normalised; in-plane frame as [`Plane::new`]).
    Normal(DVec3),
}

impl SectionAxis {
    fn normal(self) -> DVec3 {
        match self {
            SectionAxis::X => DVec3::X,
            SectionAxis::Y => DVec3::Y,
            SectionAxis::Z => DVec3::Z,
            SectionAxis::Normal(n) => n,
        }
    }
}

/// Which planes of a family.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SectionRange {
    /// `count` planes at offsets `0, spacing, 2 spacing, …` from the origin along the normal.
    Count(usize),
    /// Planes at offsets `from, from + spacing, …` up to `to` (inclusive), along the normal.
    Between {
        /// First offset (metres along the normal from the origin).
        from: f64,
        /// Last offset (inclusive).
        to: f64,
    },
}

/// A set of section planes.
#[derive(Debug, Clone, PartialEq)]
pub enum SectionPlanes {
    /// Parallel, equally spaced planes.
    Family {
        /// Normal direction.
        axis: SectionAxis,
        /// A point on the first (offset 0) plane.
        origin: DVec3,
        /// Distance between planes (> 0 metres).
        spacing: f64,
        /// Which planes.
        range: SectionRange,
    },
    /// Planes given one by one.
    Explicit(Vec<Plane>),
}

/// How each profile is fitted with a NURBS curve.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum ProfileFit {
    /// No curve (polyline only). Default.
    #[default]
    None,
    /// Least-squares approximation of the ordered skeleton to a tolerance (metres, > 0).
    Approximate {
        /// Maximum deviation at the skeleton points.
        tolerance: f64,
    },
    /// Interpolation through the simplified polyline's vertices.
    Interpolate,
}

/// Slicing options. Lengths in metres.
#[derive(Debug, Clone, PartialEq)]
pub struct SliceOptions {
    /// Thickness of the slab of points taken around each plane. Default 0.02; range (0, 10].
    pub slab_thickness: f64,
    /// Cell size of the thinning grid (the skeleton's point spacing). Default 0.02; range
    /// [1e-4, gap].
    pub resolution: f64,
    /// Douglas–Peucker tolerance of the output polylines. Default 0.005; range [0, 1].
    pub simplify_tolerance: f64,
    /// Largest gap bridged inside one profile; wider gaps split profiles. Must stay below the
    /// distance between surfaces that should stay apart (e.g. a wall's two faces). Default
    /// 0.15; range (resolution, 10].
    pub gap: f64,
    /// Fewest slab points a profile must have. Default 10; range ≥ 1.
    pub min_points: usize,
    /// Branches of the spanning tree shorter than this are noise and dropped; longer ones become
    /// profiles of their own. Default 0.3; range ≥ 0.
    pub min_branch_length: f64,
    /// Neighbours for the density outlier test (0 turns it off). Default 4; range 0 – 64.
    pub outlier_k: usize,
    /// A point is an outlier when its k-th neighbour distance exceeds this many times the median
    /// of its neighbours' (and the resolution). Default 3.0; range > 1.
    pub outlier_ratio: f64,
    /// Count-weighted `[1 2 1]` smoothing passes over the skeleton. Default 2; range 0 – 100.
    pub smoothing_iterations: usize,
    /// NURBS fit of each profile. Default [`ProfileFit::None`].
    pub fit: ProfileFit,
    /// Degree of the fitted curves. Default 3; range 1 – 15.
    pub degree: usize,
}

impl Default for SliceOptions {
    fn default() -> Self {
        Self {
            slab_thickness: 0.02,
            resolution: 0.02,
            simplify_tolerance: 0.005,
            gap: 0.15,
            min_points: 10,
            min_branch_length: 0.3,
            outlier_k: 4,
            outlier_ratio: 3.0,
            smoothing_iterations: 2,
            fit: ProfileFit::None,
            degree: 3,
        }
    }
}

/// Why slicing failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SliceError {
    /// An option is out of its range.
    #[error("option `{name}` = {value} is out of range")]
    Option {
        /// Option name.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// A point of the cloud has a NaN or infinite coordinate.
    #[error("point {index} has a non-finite coordinate")]
    NonFinitePoint {
        /// Index of the first such point.
        index: usize,
    },
    /// The plane set is empty.
    #[error("no section planes")]
    NoPlanes,
    /// A family would produce more than [`MAX_SECTIONS`] planes.
    #[error("{count} section planes requested, at most {max} allowed")]
    TooManyPlanes {
        /// Requested count.
        count: f64,
        /// Maximum.
        max: usize,
    },
    /// A plane has a zero or non-finite normal or origin.
    #[error("section plane {index} is degenerate")]
    DegeneratePlane {
        /// Plane index.
        index: usize,
    },
    /// Fitting a profile's curve failed.
    #[error("section {section}, profile {profile}: curve fit failed: {source}")]
    Fit {
        /// Section index.
        section: usize,
        /// Profile index in the section.
        profile: usize,
        /// Why.
        source: NurbsError,
    },
}

/// One ordered profile of a section. Coordinates are the cloud's local coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    /// The section plane.
    pub plane: Plane,
    /// The simplified polyline in 3D, on the plane (`plane.to_3d(points_2d[i])`).
    pub polyline: Polyline,
    /// The simplified polyline's vertices in plane coordinates.
    pub points_2d: Vec<DVec2>,
    /// The dense ordered skeleton (cell centroids, smoothed) in plane coordinates; what curves are
    /// fitted to.
    pub skeleton_2d: Vec<DVec2>,
    /// Whether the profile is a closed loop (its last point joins the first).
    pub closed: bool,
    /// Number of slab points the profile was traced from.
    pub source_points: usize,
    /// Fitted curve, when asked for (closed profiles give a curve whose ends coincide).
    pub curve: Option<NurbsCurve>,
    /// Largest deviation of the skeleton from the curve (0 without a curve).
    pub fit_max_deviation: f64,
    /// Mean deviation of the skeleton from the curve (0 without a curve).
    pub fit_mean_deviation: f64,
    /// Bounding rectangle in plane coordinates.
    pub bbox_2d: Rect2,
}

impl Profile {
    /// The dense skeleton in 3D, closed profiles with their first point repeated at the end.
    pub fn skeleton_3d(&self) -> Vec<DVec3> {
        let mut v: Vec<DVec3> = self
            .skeleton_2d
            .iter()
            .map(|&q| self.plane.to_3d(q))
            .collect();
        if self.closed
            && let Some(&f) = v.first()
        {
            v.push(f);
        }
        v
    }
    /// Centroid of the polyline's vertices in 3D.
    pub fn centroid(&self) -> DVec3 {
        let n = self.polyline.points.len().max(1) as f64;
        self.polyline.points.iter().copied().sum::<DVec3>() / n
    }
    /// Length of the simplified polyline (closing segment included when closed).
    pub fn length(&self) -> f64 {
        self.polyline.length()
    }
}

/// The profiles of one section plane.
#[derive(Debug, Clone, PartialEq)]
pub struct Section {
    /// The plane.
    pub plane: Plane,
    /// Index of the plane in the plane set.
    pub index: usize,
    /// Profiles, ordered by their bounding rectangles (smallest u, then smallest v).
    pub profiles: Vec<Profile>,
    /// Points found in the slab.
    pub slab_points: usize,
    /// Slab points rejected as outliers.
    pub rejected_points: usize,
}

fn opt(name: &'static str, value: f64, ok: bool) -> Result<(), SliceError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(SliceError::Option { name, value })
    }
}

impl SectionPlanes {
    /// The planes of the set.
    pub fn planes(&self) -> Result<Vec<Plane>, SliceError> {
        match self {
            SectionPlanes::Explicit(p) => {
                for (index, pl) in p.iter().enumerate() {
                    if !(pl.origin.is_finite() && pl.normal.is_finite())
                        || (pl.normal.length() - 1.0).abs() > 1e-6
                    {
                        return Err(SliceError::DegeneratePlane { index });
                    }
                }
                if p.is_empty() {
                    return Err(SliceError::NoPlanes);
                }
                Ok(p.clone())
            }
            SectionPlanes::Family {
                axis,
                origin,
                spacing,
                range,
            } => {
                opt("spacing", *spacing, *spacing > 0.0)?;
                let base = Plane::new(*origin, axis.normal())
                    .ok_or(SliceError::DegeneratePlane { index: 0 })?;
                let (first, count) = match *range {
                    SectionRange::Count(c) => (0.0, c as f64),
                    SectionRange::Between { from, to } => {
                        opt("from", from, true)?;
                        opt("to", to, to >= from)?;
                        (from, ((to - from) / spacing + 1e-9).floor() + 1.0)
                    }
                };
                if count.is_nan() || count > MAX_SECTIONS as f64 {
                    return Err(SliceError::TooManyPlanes {
                        count,
                        max: MAX_SECTIONS,
                    });
                }
                if count < 1.0 {
                    return Err(SliceError::NoPlanes);
                }
                Ok((0..count as usize)
                    .map(|i| {
                        let d = first + i as f64 * spacing;
                        Plane {
                            origin: base.origin + base.normal * d,
                            ..base
                        }
                    })
                    .collect())
            }
        }
    }
}

impl SliceOptions {
    /// Checks every option against its range.
    pub fn validate(&self) -> Result<(), SliceError> {
        let o = self;
        opt(
            "slab_thickness",
            o.slab_thickness,
            o.slab_thickness > 0.0 && o.slab_thickness <= 10.0,
        )?;
        opt("gap", o.gap, o.gap > 0.0 && o.gap <= 10.0)?;
        opt(
            "resolution",
            o.resolution,
            o.resolution >= 1e-4 && o.resolution <= o.gap,
        )?;
        opt(
            "simplify_tolerance",
            o.simplify_tolerance,
            (0.0..=1.0).contains(&o.simplify_tolerance),
        )?;
        opt("min_points", o.min_points as f64, o.min_points >= 1)?;
        opt(
            "min_branch_length",
            o.min_branch_length,
            o.min_branch_length >= 0.0,
        )?;
        opt("outlier_k", o.outlier_k as f64, o.outlier_k <= 64)?;
        opt("outlier_ratio", o.outlier_ratio, o.outlier_ratio > 1.0)?;
        opt(
            "smoothing_iterations",
            o.smoothing_iterations as f64,
            o.smoothing_iterations <= 100,
        )?;
        opt(
            "degree",
            o.degree as f64,
            (1..=montedoro_nurbs::MAX_DEGREE).contains(&o.degree),
        )?;
        if let ProfileFit::Approximate { tolerance } = o.fit {
            opt("fit.tolerance", tolerance, tolerance > 0.0)?;
        }
        Ok(())
    }
}

/// Buckets point indices by plane: for each plane, the indices (ascending) of the points within
/// `half` of it. Planes are grouped by normal; each group is one pass with a binary search.
fn bucket(points: &[DVec3], planes: &[Plane], half: f64) -> Vec<Vec<u32>> {
    let mut groups: Vec<(DVec3, Vec<(f64, usize)>)> = Vec::new();
    for (i, p) in planes.iter().enumerate() {
        let off = p.origin.dot(p.normal);
        match groups
            .iter_mut()
            .find(|g| g.0.distance_squared(p.normal) < 1e-24)
        {
            Some(g) => g.1.push((off, i)),
            None => groups.push((p.normal, vec![(off, i)])),
        }
    }
    for g in &mut groups {
        g.1.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    }
    const CHUNK: usize = 1 << 16;
    let pairs: Vec<Vec<(u32, u32)>> = points
        .par_chunks(CHUNK)
        .enumerate()
        .map(|(c, chunk)| {
            let mut out = Vec::new();
            for (k, p) in chunk.iter().enumerate() {
                let idx = (c * CHUNK + k) as u32;
                for (n, offs) in &groups {
                    let t = p.dot(*n);
                    let mut s = offs.partition_point(|o| o.0 < t - half);
                    while s < offs.len() && offs[s].0 <= t + half {
                        out.push((offs[s].1 as u32, idx));
                        s += 1;
                    }
                }
            }
            out
        })
        .collect();
    let mut counts = vec![0usize; planes.len()];
    for chunk in &pairs {
        for &(pl, _) in chunk {
            counts[pl as usize] += 1;
        }
    }
    let mut out: Vec<Vec<u32>> = counts.iter().map(|&c| Vec::with_capacity(c)).collect();
    for chunk in &pairs {
        for &(pl, i) in chunk {
            out[pl as usize].push(i);
        }
    }
    out
}

fn fit_profile(p: &mut Profile, o: &SliceOptions) -> Result<(), NurbsError> {
    match o.fit {
        ProfileFit::None => {}
        ProfileFit::Approximate { tolerance } => {
            let pts = p.skeleton_3d();
            let f =
                approximate_to_tolerance(&pts, o.degree, tolerance, Parametrization::ChordLength)?;
            p.fit_max_deviation = f.max_deviation;
            p.fit_mean_deviation = f.mean_deviation;
            p.curve = Some(f.curve);
        }
        ProfileFit::Interpolate => {
            let mut pts = p.polyline.points.clone();
            if p.closed
                && let Some(&f) = pts.first()
            {
                pts.push(f);
            }
            let c = interpolate(&pts, o.degree, Parametrization::ChordLength)?;
            let sk = p.skeleton_3d();
            let step = (sk.len() / 256).max(1);
            let (mut max, mut sum, mut n) = (0.0f64, 0.0, 0usize);
            for q in sk.iter().step_by(step) {
                let d = c.closest_point(*q).distance;
                max = max.max(d);
                sum += d;
                n += 1;
            }
            p.fit_max_deviation = max;
            p.fit_mean_deviation = sum / n.max(1) as f64;
            p.curve = Some(c);
        }
    }
    Ok(())
}

fn section_of(
    cloud: &PointCloud,
    plane: &Plane,
    index: usize,
    ids: &[u32],
    o: &SliceOptions,
) -> Result<Section, SliceError> {
    let pts2: Vec<DVec2> = ids
        .iter()
        .map(|&i| plane.to_2d(cloud.positions[i as usize]))
        .collect();
    let traced = trace::trace(&pts2, o);
    let mut profiles = Vec::with_capacity(traced.profiles.len());
    for raw in traced.profiles {
        let points_2d = if raw.closed {
            simplify_closed(&raw.skeleton, o.simplify_tolerance)
        } else {
            simplify_open(&raw.skeleton, o.simplify_tolerance)
        };
        let closed = raw.closed && points_2d.len() >= 3;
        profiles.push(Profile {
            plane: *plane,
            polyline: Polyline {
                points: points_2d.iter().map(|&q| plane.to_3d(q)).collect(),
                closed,
            },
            bbox_2d: Rect2::from_points(&raw.skeleton),
            points_2d,
            skeleton_2d: raw.skeleton,
            closed,
            source_points: raw.source_points,
            curve: None,
            fit_max_deviation: 0.0,
            fit_mean_deviation: 0.0,
        });
    }
    profiles.sort_by(|a, b| {
        a.bbox_2d
            .min
            .x
            .total_cmp(&b.bbox_2d.min.x)
            .then(a.bbox_2d.min.y.total_cmp(&b.bbox_2d.min.y))
            .then(b.source_points.cmp(&a.source_points))
    });
    for (k, p) in profiles.iter_mut().enumerate() {
        fit_profile(p, o).map_err(|source| SliceError::Fit {
            section: index,
            profile: k,
            source,
        })?;
    }
    Ok(Section {
        plane: *plane,
        index,
        profiles,
        slab_points: ids.len(),
        rejected_points: traced.rejected,
    })
}

/// Slices `cloud` (local coordinates; planes are in the same frame) with `planes` and traces the
/// profiles of every section. Sections come in plane order, one per plane (possibly with no
/// profile). Fails on out-of-range options, degenerate planes or non-finite points.
pub fn slice_cloud(
    cloud: &PointCloud,
    planes: &SectionPlanes,
    options: &SliceOptions,
) -> Result<Vec<Section>, SliceError> {
    options.validate()?;
    let planes = planes.planes()?;
    slice_with_planes(cloud, &planes, options)
}

/// [`slice_cloud`] with the planes already listed.
pub fn slice_with_planes(
    cloud: &PointCloud,
    planes: &[Plane],
    options: &SliceOptions,
) -> Result<Vec<Section>, SliceError> {
    options.validate()?;
    if planes.is_empty() {
        return Err(SliceError::NoPlanes);
    }
    if let Some(index) = cloud.positions.iter().position(|p| !p.is_finite()) {
        return Err(SliceError::NonFinitePoint { index });
    }
    if cloud.positions.len() > u32::MAX as usize {
        return Err(SliceError::Option {
            name: "cloud size",
            value: cloud.positions.len() as f64,
        });
    }
    let buckets = bucket(&cloud.positions, planes, 0.5 * options.slab_thickness);
    let results: Vec<Result<Section, SliceError>> = planes
        .par_iter()
        .zip(buckets.par_iter())
        .enumerate()
        .map(|(i, (pl, ids))| section_of(cloud, pl, i, ids, options))
        .collect();
    results.into_iter().collect()
}

/// A side to pick a profile by: the profile whose centroid is most extreme in that direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Largest world x.
    PlusX,
    /// Smallest world x.
    MinusX,
    /// Largest world y.
    PlusY,
    /// Smallest world y.
    MinusY,
    /// Largest world z.
    PlusZ,
    /// Smallest world z.
    MinusZ,
    /// Largest in-plane u.
    PlusU,
    /// Smallest in-plane u.
    MinusU,
    /// Largest in-plane v.
    PlusV,
    /// Smallest in-plane v.
    MinusV,
}

/// Which profiles of a section to pick.
#[derive(Debug, Clone, PartialEq)]
pub enum ProfileSelector {
    /// Every profile.
    All,
    /// The profile at this index (sections ordered as [`Section::profiles`]).
    Index(usize),
    /// The profile most extreme towards a side.
    Side(Side),
    /// Profiles in a 3D box: wholly inside (`whole`) or with at least one vertex inside.
    Region {
        /// The box (cloud-local coordinates).
        region: Aabb,
        /// Require every vertex inside.
        whole: bool,
    },
    /// The profile with the longest polyline.
    Longest,
    /// The profile with the largest bounding rectangle area in the plane.
    Largest,
}

fn side_key(p: &Profile, side: Side) -> f64 {
    let c = p.centroid();
    let q = p.plane.to_2d(c);
    match side {
        Side::PlusX => c.x,
        Side::MinusX => -c.x,
        Side::PlusY => c.y,
        Side::MinusY => -c.y,
        Side::PlusZ => c.z,
        Side::MinusZ => -c.z,
        Side::PlusU => q.x,
        Side::MinusU => -q.x,
        Side::PlusV => q.y,
        Side::MinusV => -q.y,
    }
}

fn argmax(profiles: &[Profile], key: impl Fn(&Profile) -> f64) -> Option<usize> {
    let mut best: Option<(f64, usize)> = None;
    for (i, p) in profiles.iter().enumerate() {
        let k = key(p);
        if best.is_none_or(|b| k > b.0) {
            best = Some((k, i));
        }
    }
    best.map(|b| b.1)
}

/// Indices of the profiles of `section` that `selector` picks (ascending; ties go to the lower
/// index).
pub fn select_profiles(section: &Section, selector: &ProfileSelector) -> Vec<usize> {
    let ps = &section.profiles;
    match selector {
        ProfileSelector::All => (0..ps.len()).collect(),
        ProfileSelector::Index(i) => (*i < ps.len()).then_some(*i).into_iter().collect(),
        ProfileSelector::Side(s) => argmax(ps, |p| side_key(p, *s)).into_iter().collect(),
        ProfileSelector::Region { region, whole } => (0..ps.len())
            .filter(|&i| {
                let pts = &ps[i].polyline.points;
                if *whole {
                    pts.iter().all(|&q| region.contains(q))
                } else {
                    pts.iter().any(|&q| region.contains(q))
                }
            })
            .collect(),
        ProfileSelector::Longest => argmax(ps, Profile::length).into_iter().collect(),
        ProfileSelector::Largest => argmax(ps, |p| {
            let s = p.bbox_2d.size();
            s.x * s.y
        })
        .into_iter()
        .collect(),
    }
}

/// The picked profiles of every section, in section order: one list per section.
pub fn select_from_sections<'a>(
    sections: &'a [Section],
    selector: &ProfileSelector,
) -> Vec<Vec<&'a Profile>> {
    sections
        .iter()
        .map(|s| {
            select_profiles(s, selector)
                .into_iter()
                .map(|i| &s.profiles[i])
                .collect()
        })
        .collect()
}
