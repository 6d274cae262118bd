//! Building elements of a church from its scan, the way a heritage modeller works in
//! Rhino/Grasshopper, but parametric: walls from horizontal sections (inner and outer faces as
//! parallel profile pairs, extruded to the height the scan shows, with openings found on the
//! faces), roof pitches lofted from vertical sections across the ridge, an arch from a vertical
//! section through it, and a box (altar) from the points in a region. One function per element
//! kind, each with its options struct.

use crate::geom2d::{Rect2, convex_hull, min_area_rect, simplify_closed, simplify_open};
use crate::loft::{
    ExtrudeSpan, LoftError, LoftOptions, PlanarFace, box_solid, extrude_curve, loft_curves,
    solid_from_profile,
};
use crate::slice::{Profile, SectionPlanes, SliceError, SliceOptions, slice_cloud};
use glam::{DVec2, DVec3};
use montedoro_geom::{Aabb, Mesh, Plane, PointCloud};
use montedoro_nurbs::fit::approximate_to_tolerance;
use montedoro_nurbs::{NurbsCurve, NurbsError, NurbsSurface, Parametrization};

/// BIM category of an element (the exporter maps it to an IFC class).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ElementKind {
    /// IfcWall.
    Wall,
    /// IfcRoof / IfcSlab (roof).
    Roof,
    /// IfcSlab.
    Slab,
    /// An arch or archivolt (IfcBuildingElementProxy or IfcBeam).
    Arch,
    /// IfcFurniture (altar).
    Furniture,
    /// IfcColumn.
    Column,
    /// IfcBuildingElementProxy.
    Proxy,
}

/// Geometry of one building element.
#[derive(Debug, Clone, PartialEq)]
pub struct BimElementGeometry {
    /// Element name (`wall_0`, `roof_0`, `arch`, `box` …).
    pub name: String,
    /// Category.
    pub kind: ElementKind,
    /// NURBS faces.
    pub surfaces: Vec<NurbsSurface>,
    /// Planar faces with polygon bounds (caps), for exporters writing bounded planes.
    pub planar_faces: Vec<PlanarFace>,
    /// Tessellation (closed for solids).
    pub mesh: Mesh,
    /// Whether `mesh` bounds a closed solid.
    pub closed: bool,
}

/// Why an element could not be modelled.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// Slicing failed.
    #[error(transparent)]
    Slice(#[from] SliceError),
    /// Building the geometry failed.
    #[error(transparent)]
    Loft(#[from] LoftError),
    /// Fitting a curve failed.
    #[error(transparent)]
    Nurbs(#[from] NurbsError),
    /// An option is out of range.
    #[error("option `{name}` = {value} is out of range")]
    Option {
        /// Option name.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// The scan shows too little of the element.
    #[error("not found in the scan: {what}")]
    NotFound {
        /// What was looked for.
        what: &'static str,
    },
}

fn check(name: &'static str, value: f64, ok: bool) -> Result<(), ModelError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(ModelError::Option { name, value })
    }
}

/// Value at quantile `q` in [0, 1] of `v` (sorted in place); NaN for empty.
fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// Options of [`walls_from_sections`]. Lengths in metres.
#[derive(Debug, Clone, PartialEq)]
pub struct WallOptions {
    /// Heights (z, cloud-local) of the horizontal sections; pick them above furniture and below
    /// the eaves. Default [1.2, 1.8].
    pub heights: Vec<f64>,
    /// Slicing options. Default: slab 0.06, gap 0.2, others as [`SliceOptions::default`].
    pub slice: SliceOptions,
    /// Douglas–Peucker tolerance used to split profiles into straight face segments. Default
    /// 0.02; range (0, 0.5].
    pub segment_tolerance: f64,
    /// Shortest face segment considered. Default 0.4; range > 0.
    pub min_segment_length: f64,
    /// Thinnest wall. Default 0.2; range > 0.
    pub min_thickness: f64,
    /// Thickest wall. Default 1.5; range > min_thickness.
    pub max_thickness: f64,
    /// Two faces pair into a wall only where they overlap over at least this many times their
    /// distance (walls are longer than thick; the jambs of an opening are not). Default 1.0;
    /// range ≥ 0.
    pub min_length_to_thickness: f64,
    /// Largest angle between the two faces of a wall, degrees. Default 3; range (0, 30].
    pub parallel_tolerance_deg: f64,
    /// Longest gap along a wall line (an opening) still joined into one wall. Default 4.
    pub max_opening_width: f64,
    /// Points within this distance of a face plane belong to the face. Default 0.03.
    pub face_band: f64,
    /// Cell size of the face raster that finds the top outline and the openings. Default 0.1.
    pub raster_cell: f64,
    /// Smallest opening kept (m²). Default 0.1.
    pub min_opening_area: f64,
    /// Walls rising above this height are split there into the wall and a separate upper
    /// element named `…_upper` (a bell gable on a façade). Default `None` (no split).
    pub split_height: Option<f64>,
}

impl Default for WallOptions {
    fn default() -> Self {
        Self {
            heights: vec![1.2, 1.8],
            slice: SliceOptions {
                slab_thickness: 0.06,
                gap: 0.2,
                ..SliceOptions::default()
            },
            segment_tolerance: 0.02,
            min_segment_length: 0.4,
            min_thickness: 0.2,
            max_thickness: 1.5,
            min_length_to_thickness: 1.0,
            parallel_tolerance_deg: 3.0,
            max_opening_width: 4.0,
            face_band: 0.03,
            raster_cell: 0.1,
            min_opening_area: 0.1,
            split_height: None,
        }
    }
}

/// Sutherland–Hodgman clip of a polygon (in a wall plane's coordinates, `y` = height) to the
/// half-plane below (`below`) or above `h`. Exact for outlines whose part on each side is one
/// piece, like a façade with a bell gable standing on its flat top.
fn clip_at_height(poly: &[DVec2], h: f64, below: bool) -> Vec<DVec2> {
    let inside = |q: DVec2| if below { q.y <= h } else { q.y >= h };
    let mut out = Vec::with_capacity(poly.len() + 2);
    for k in 0..poly.len() {
        let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
        let (ia, ib) = (inside(a), inside(b));
        if ia {
            out.push(a);
        }
        if ia != ib && (b.y - a.y).abs() > 1e-12 {
            let t = (h - a.y) / (b.y - a.y);
            out.push(a + (b - a) * t);
        }
    }
    out.dedup_by(|x, y| x.distance(*y) < 1e-9);
    if out.len() > 1 && out[0].distance(out[out.len() - 1]) < 1e-9 {
        out.pop();
    }
    out
}

/// The area of a polygon (shoelace).
fn polygon_area(poly: &[DVec2]) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|k| poly[k].perp_dot(poly[(k + 1) % n]))
        .sum::<f64>()
        .abs()
        * 0.5
}

/// A straight wall found in plan: centre line, thickness and extent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallLine {
    /// Unit direction along the wall (horizontal).
    pub direction: DVec2,
    /// Offset of the centre line along the left normal `direction.perp()`.
    pub offset: f64,
    /// Distance between the faces.
    pub thickness: f64,
    /// Extent along `direction`: `[from, to]`.
    pub from: f64,
    /// End of the extent.
    pub to: f64,
}

#[derive(Debug, Clone, Copy)]
struct Seg {
    c: f64,
    t0: f64,
    t1: f64,
}

fn segments(p: &Profile, tol: f64, min_len: f64) -> Vec<(DVec2, DVec2)> {
    let v = if p.closed {
        simplify_closed(&p.skeleton_2d, tol)
    } else {
        simplify_open(&p.skeleton_2d, tol)
    };
    let n = v.len();
    let m = if p.closed { n } else { n.saturating_sub(1) };
    (0..m)
        .map(|i| (v[i], v[(i + 1) % n]))
        .filter(|(a, b)| a.distance(*b) >= min_len)
        .collect()
}

fn seg_along(a: DVec2, b: DVec2, d: DVec2) -> Seg {
    let n = d.perp();
    let (ta, tb) = (a.dot(d), b.dot(d));
    Seg {
        c: 0.5 * (a + b).dot(n),
        t0: ta.min(tb),
        t1: ta.max(tb),
    }
}

/// Wall lines from the profiles of horizontal sections: in each section, face segments are
/// paired with their nearest parallel, overlapping neighbour at a wall-thickness distance
/// (mutually nearest, overlapping over at least `min_length_to_thickness` times the distance); pairs on one line are joined across openings and section heights.
pub fn wall_lines(sections: &[Vec<&Profile>], o: &WallOptions) -> Vec<WallLine> {
    let cos_tol = o.parallel_tolerance_deg.to_radians().cos();
    let mut pieces: Vec<(WallLine, f64)> = Vec::new();
    for profiles in sections {
        let segs: Vec<(DVec2, DVec2)> = profiles
            .iter()
            .flat_map(|p| segments(p, o.segment_tolerance, o.min_segment_length))
            .collect();
        let dir = |s: &(DVec2, DVec2)| (s.1 - s.0).normalize_or_zero();
        let best: Vec<Option<(usize, f64)>> = (0..segs.len())
            .map(|i| {
                let di = dir(&segs[i]);
                let si = seg_along(segs[i].0, segs[i].1, di);
                let mut best: Option<(usize, f64)> = None;
                for (j, sj) in segs.iter().enumerate() {
                    if i == j || dir(sj).dot(di).abs() < cos_tol {
                        continue;
                    }
                    let sj = seg_along(sj.0, sj.1, di);
                    let gap = (sj.c - si.c).abs();
                    let overlap = si.t1.min(sj.t1) - si.t0.max(sj.t0);
                    if gap < o.min_thickness || gap > o.max_thickness {
                        continue;
                    }
                    if overlap < 0.5 * (si.t1 - si.t0).min(sj.t1 - sj.t0)
                        || overlap < o.min_length_to_thickness * gap
                    {
                        continue;
                    }
                    if best.is_none_or(|b| gap < b.1) {
                        best = Some((j, gap));
                    }
                }
                best
            })
            .collect();
        for (i, b) in best.iter().enumerate() {
            let Some((j, _)) = *b else { continue };
            if j < i || best[j].map(|x| x.0) != Some(i) {
                continue;
            }
            let (li, lj) = (segs[i].0.distance(segs[i].1), segs[j].0.distance(segs[j].1));
            let mut d = if li >= lj {
                dir(&segs[i])
            } else {
                dir(&segs[j])
            };
            // Canonical direction: angle in [0, π).
            if d.y < 0.0 || (d.y == 0.0 && d.x < 0.0) {
                d = -d;
            }
            let (a, b2) = (
                seg_along(segs[i].0, segs[i].1, d),
                seg_along(segs[j].0, segs[j].1, d),
            );
            pieces.push((
                WallLine {
                    direction: d,
                    offset: 0.5 * (a.c + b2.c),
                    thickness: (a.c - b2.c).abs(),
                    from: a.t0.min(b2.t0),
                    to: a.t1.max(b2.t1),
                },
                li + lj,
            ));
        }
    }
    // Join pieces on one line, longest first.
    pieces.sort_by(|a, b| b.1.total_cmp(&a.1));
    let mut walls: Vec<(WallLine, f64)> = Vec::new();
    for (p, w) in pieces {
        let found = walls.iter_mut().find(|(q, _)| {
            q.direction.dot(p.direction).abs() >= cos_tol
                && (q.offset - p.offset * q.direction.dot(p.direction).signum()).abs() < 0.1
                && (q.thickness - p.thickness).abs() < 0.1
                && p.from.max(q.from) - p.to.min(q.to) <= o.max_opening_width
        });
        match found {
            Some((q, qw)) => {
                let s = q.direction.dot(p.direction).signum();
                let (f, t) = if s > 0.0 {
                    (p.from, p.to)
                } else {
                    (-p.to, -p.from)
                };
                q.offset = (q.offset * *qw + s * p.offset * w) / (*qw + w);
                q.thickness = (q.thickness * *qw + p.thickness * w) / (*qw + w);
                q.from = q.from.min(f);
                q.to = q.to.max(t);
                *qw += w;
            }
            None => walls.push((p, w)),
        }
    }
    let mut out: Vec<WallLine> = walls.into_iter().map(|w| w.0).collect();
    out.sort_by(|a, b| {
        let ka = a.direction.y.atan2(a.direction.x);
        let kb = b.direction.y.atan2(b.direction.x);
        (ka * 100.0)
            .round()
            .total_cmp(&(kb * 100.0).round())
            .then(a.offset.total_cmp(&b.offset))
    });
    out
}

/// Top outline and openings of a wall from its face points in the wall plane's (s, z)
/// coordinates: `(outline, openings)`.
fn wall_outline(
    pts: &[DVec2],
    reveal: &[DVec2],
    s0: f64,
    s1: f64,
    o: &WallOptions,
) -> Option<(Vec<DVec2>, Vec<Vec<DVec2>>)> {
    let c = o.raster_cell;
    let mut zs: Vec<f64> = pts.iter().map(|q| q.y).collect();
    let zb = quantile(&mut zs, 0.001);
    let ncols = (((s1 - s0) / c).ceil() as usize).max(1);
    let col_of = |s: f64| (((s - s0) / c).floor().max(0.0) as usize).min(ncols - 1);
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); ncols];
    for q in pts {
        cols[col_of(q.x)].push(q.y);
    }
    // Top of each column: the highest z with two more points within three cells below it.
    let mut top: Vec<Option<f64>> = cols
        .iter_mut()
        .map(|v| {
            v.sort_by(|a, b| b.total_cmp(a));
            (0..v.len().saturating_sub(2))
                .find(|&k| v[k] - v[k + 2] <= 3.0 * c)
                .map(|k| v[k])
        })
        .collect();
    // Fill empty columns from their neighbours.
    let known: Vec<(usize, f64)> = top
        .iter()
        .enumerate()
        .filter_map(|(i, t)| t.map(|t| (i, t)))
        .collect();
    if known.is_empty() {
        return None;
    }
    for (i, t) in top.iter_mut().enumerate() {
        if t.is_none() {
            let k = known.partition_point(|k| k.0 < i).min(known.len() - 1);
            *t = Some(known[k].1);
        }
    }
    let raw: Vec<f64> = top.into_iter().map(|t| t.unwrap_or(zb)).collect();
    // Median of three neighbouring columns: one sparse column does not notch the top.
    let top: Vec<f64> = (0..ncols)
        .map(|i| {
            let mut w = [
                raw[i.saturating_sub(1)],
                raw[i],
                raw[(i + 1).min(ncols - 1)],
            ];
            w.sort_by(f64::total_cmp);
            w[1]
        })
        .collect();
    let mut sky: Vec<DVec2> = Vec::with_capacity(ncols + 2);
    sky.push(DVec2::new(s0, top[0]));
    for (i, &t) in top.iter().enumerate() {
        sky.push(DVec2::new(s0 + (i as f64 + 0.5) * c, t));
    }
    sky.push(DVec2::new(s1, top[ncols - 1]));
    let sky = simplify_open(&sky, 0.5 * c);
    let mut outline = vec![DVec2::new(s0, zb), DVec2::new(s1, zb)];
    outline.extend(sky.iter().rev());
    outline.dedup_by(|a, b| a.distance(*b) < 1e-9);
    // Occupancy raster below the skyline; closing fills scan gaps of a cell.
    let zmax = top.iter().copied().fold(zb, f64::max);
    let nrows = (((zmax - zb) / c).ceil() as usize).max(1);
    let mut occ = vec![false; ncols * nrows];
    for q in pts {
        let r = (((q.y - zb) / c).floor().max(0.0) as usize).min(nrows - 1);
        occ[r * ncols + col_of(q.x)] = true;
    }
    let morph = |g: &[bool], dilate: bool| -> Vec<bool> {
        let mut out = g.to_vec();
        for r in 0..nrows {
            for i in 0..ncols {
                let mut v = g[r * ncols + i];
                for (dr, di) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
                    let (rr, ii) = (r as i64 + dr, i as i64 + di);
                    if rr < 0 || ii < 0 || rr >= nrows as i64 || ii >= ncols as i64 {
                        continue;
                    }
                    let w = g[rr as usize * ncols + ii as usize];
                    v = if dilate { v || w } else { v && w };
                }
                out[r * ncols + i] = v;
            }
        }
        out
    };
    let occ = morph(&morph(&occ, true), false);
    let below_sky = |r: usize, i: usize| zb + (r as f64 + 1.0) * c < top[i] - 0.5 * c;
    let mut seen = vec![false; ncols * nrows];
    let mut openings = Vec::new();
    for start in 0..ncols * nrows {
        if occ[start] || seen[start] {
            continue;
        }
        let mut stack = vec![start];
        seen[start] = true;
        let mut cells = Vec::new();
        let mut border = false;
        while let Some(k) = stack.pop() {
            let (r, i) = (k / ncols, k % ncols);
            cells.push((r, i));
            if r == 0 || i == 0 || i == ncols - 1 || !below_sky(r, i) {
                border = true;
            }
            for (dr, di) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
                let (rr, ii) = (r as i64 + dr, i as i64 + di);
                if rr < 0 || ii < 0 || rr >= nrows as i64 || ii >= ncols as i64 {
                    continue;
                }
                let kk = rr as usize * ncols + ii as usize;
                if !occ[kk] && !seen[kk] {
                    seen[kk] = true;
                    stack.push(kk);
                }
            }
        }
        if border || (cells.len() as f64) * c * c < o.min_opening_area {
            continue;
        }
        let corners: Vec<DVec2> = cells
            .iter()
            .flat_map(|&(r, i)| {
                let (x, y) = (s0 + i as f64 * c, zb + r as f64 * c);
                [
                    DVec2::new(x, y),
                    DVec2::new(x + c, y),
                    DVec2::new(x, y + c),
                    DVec2::new(x + c, y + c),
                ]
            })
            .collect();
        // Reveal points (inside the wall's thickness) near the opening lie on its outline:
        // they push the raster's hull out to the real edge where the scan saw them.
        let hull = convex_hull(&corners);
        let bb = Rect2::from_points(&hull);
        let near: Vec<DVec2> = reveal
            .iter()
            .copied()
            .filter(|q| {
                q.x >= bb.min.x - c
                    && q.x <= bb.max.x + c
                    && q.y >= bb.min.y - c
                    && q.y <= bb.max.y + c
            })
            .collect();
        // Only reveal points with neighbours (stray returns inside the wall stay out).
        let grid = crate::geom2d::Grid2::new(&near, 0.05);
        let mut all = hull.clone();
        for q in &near {
            let mut k = 0;
            grid.for_near(*q, 1, |j| {
                if near[j as usize].distance_squared(*q) <= 0.0025 {
                    k += 1;
                }
            });
            if k >= 4 {
                all.push(*q);
            }
        }
        openings.push(convex_hull(&all));
    }
    Some((outline, openings))
}

/// Refines a wall line on its face points (within `face_band` of either face, away from the
/// ends): the direction by a pooled principal axis of both faces, then each face's offset by
/// the median.
fn refine_wall(cloud: &PointCloud, w: &WallLine, o: &WallOptions) -> WallLine {
    let mut w = *w;
    for _ in 0..2 {
        let n2 = w.direction.perp();
        let (ca, cb) = (w.offset - 0.5 * w.thickness, w.offset + 0.5 * w.thickness);
        let (mut fa, mut fb) = (Vec::new(), Vec::new());
        let (lo, hi) = (w.from + o.max_thickness, w.to - o.max_thickness);
        for p in &cloud.positions {
            let q = p.truncate();
            let t = q.dot(w.direction);
            if t < lo || t > hi {
                continue;
            }
            let c = q.dot(n2);
            if (c - ca).abs() <= o.face_band {
                fa.push(q);
            } else if (c - cb).abs() <= o.face_band {
                fb.push(q);
            }
        }
        if fa.len() < 10 || fb.len() < 10 {
            return w;
        }
        // Pooled covariance of both faces about their own centroids.
        let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
        for f in [&fa, &fb] {
            let m = f.iter().copied().sum::<DVec2>() / f.len() as f64;
            for q in f.iter() {
                let d = *q - m;
                sxx += d.x * d.x;
                sxy += d.x * d.y;
                syy += d.y * d.y;
            }
        }
        let a = 0.5 * (2.0 * sxy).atan2(sxx - syy);
        let mut d = DVec2::new(a.cos(), a.sin());
        if d.dot(w.direction) < 0.0 {
            d = -d;
        }
        let n = d.perp();
        let mut ma: Vec<f64> = fa.iter().map(|q| q.dot(n)).collect();
        let mut mb: Vec<f64> = fb.iter().map(|q| q.dot(n)).collect();
        let (ra, rb) = (quantile(&mut ma, 0.5), quantile(&mut mb, 0.5));
        // Keep the extent: the old centre line's ends projected on the new direction.
        let old_n = w.direction.perp();
        let e0 = w.direction * w.from + old_n * w.offset;
        let e1 = w.direction * w.to + old_n * w.offset;
        w = WallLine {
            direction: d,
            offset: 0.5 * (ra + rb),
            thickness: (rb - ra).abs(),
            from: e0.dot(d).min(e1.dot(d)),
            to: e0.dot(d).max(e1.dot(d)),
        };
    }
    w
}

/// Widens `[u0, u1]` over the neighbouring raster columns whose face points rise at least a
/// metre (wall, not ground), up to `max_thickness` on each side: the section segments stop
/// short of the corners.
fn extend_to_tall_columns(pts: &[DVec2], u0: f64, u1: f64, o: &WallOptions) -> (f64, f64) {
    let c = o.raster_cell.min(0.05);
    let n = ((o.max_thickness / c).ceil() as usize).max(1);
    let tall = |a: f64, b: f64| {
        let mut z: Vec<f64> = pts
            .iter()
            .filter(|q| q.x >= a && q.x < b)
            .map(|q| q.y)
            .collect();
        z.len() >= 10 && quantile(&mut z, 0.95) - quantile(&mut z, 0.05) >= 1.0
    };
    let (mut a, mut b) = (u0, u1);
    for _ in 0..n {
        if tall(a - c, a) {
            a -= c;
        } else {
            break;
        }
    }
    for _ in 0..n {
        if tall(b, b + c) {
            b += c;
        } else {
            break;
        }
    }
    // Snap to the end points of the outermost columns (a low quantile: outliers stay out).
    let mut first: Vec<f64> = pts
        .iter()
        .map(|q| q.x)
        .filter(|&x| x >= a && x < a + c)
        .collect();
    let mut last: Vec<f64> = pts
        .iter()
        .map(|q| q.x)
        .filter(|&x| x <= b && x > b - c)
        .collect();
    let lo = if first.is_empty() {
        a
    } else {
        quantile(&mut first, 0.01)
    };
    let hi = if last.is_empty() {
        b
    } else {
        quantile(&mut last, 0.99)
    };
    (lo.min(u0), hi.max(u1))
}

/// Walls of a building from horizontal sections of its scan: wall lines ([`wall_lines`]), face
/// planes refined from the points (median offset of the points within `face_band` of each
/// face), the top outline (highest points along the wall) and the openings (empty regions of
/// the faces' occupancy raster) → closed solids `wall_0`, `wall_1`, … (extruded outline across
/// the thickness). Cloud-local coordinates.
pub fn walls_from_sections(
    cloud: &PointCloud,
    o: &WallOptions,
) -> Result<Vec<BimElementGeometry>, ModelError> {
    check(
        "segment_tolerance",
        o.segment_tolerance,
        o.segment_tolerance > 0.0 && o.segment_tolerance <= 0.5,
    )?;
    check(
        "min_segment_length",
        o.min_segment_length,
        o.min_segment_length > 0.0,
    )?;
    check("min_thickness", o.min_thickness, o.min_thickness > 0.0)?;
    check(
        "max_thickness",
        o.max_thickness,
        o.max_thickness > o.min_thickness,
    )?;
    check(
        "min_length_to_thickness",
        o.min_length_to_thickness,
        o.min_length_to_thickness >= 0.0,
    )?;
    check(
        "parallel_tolerance_deg",
        o.parallel_tolerance_deg,
        o.parallel_tolerance_deg > 0.0 && o.parallel_tolerance_deg <= 30.0,
    )?;
    check("face_band", o.face_band, o.face_band > 0.0)?;
    check("raster_cell", o.raster_cell, o.raster_cell > 0.0)?;
    check(
        "max_opening_width",
        o.max_opening_width,
        o.max_opening_width >= 0.0,
    )?;
    check(
        "min_opening_area",
        o.min_opening_area,
        o.min_opening_area >= 0.0,
    )?;
    let planes: Vec<Plane> = o
        .heights
        .iter()
        .map(|&z| Plane::new(DVec3::new(0.0, 0.0, z), DVec3::Z))
        .collect::<Option<_>>()
        .ok_or(ModelError::Option {
            name: "heights",
            value: f64::NAN,
        })?;
    let sections = slice_cloud(cloud, &SectionPlanes::Explicit(planes), &o.slice)?;
    let lists: Vec<Vec<&Profile>> = sections
        .iter()
        .map(|s| s.profiles.iter().collect())
        .collect();
    let lines = wall_lines(&lists, o);
    let mut out = Vec::new();
    for (k, w) in lines.iter().enumerate() {
        let w = &refine_wall(cloud, w, o);
        let n2 = w.direction.perp();
        let (s0, s1) = (w.from, w.to);
        let (offset, thickness) = (w.offset, w.thickness);
        let near = |p: &DVec3| {
            let t = p.truncate().dot(w.direction);
            t >= s0 - o.max_thickness && t <= s1 + o.max_thickness
        };
        let n3 = DVec3::new(n2.x, n2.y, 0.0);
        let origin = DVec3::new(n2.x * offset, n2.y * offset, 0.0);
        let plane = Plane::new(origin, n3).ok_or(ModelError::NotFound { what: "wall plane" })?;
        // Face points in the wall plane's (s, z) coordinates.
        let face_pts: Vec<DVec2> = cloud
            .positions
            .iter()
            .filter(|p| near(p))
            .filter(|p| {
                let c = plane.signed_distance(**p).abs();
                (c - 0.5 * thickness).abs() <= o.face_band
            })
            .map(|p| plane.to_2d(*p))
            .collect();
        // Extent in plane coordinates (the plane's u may run against `direction`).
        let ends = [
            plane.to_2d(origin + DVec3::new(w.direction.x, w.direction.y, 0.0) * s0),
            plane.to_2d(origin + DVec3::new(w.direction.x, w.direction.y, 0.0) * s1),
        ];
        let (u0, u1) = (ends[0].x.min(ends[1].x), ends[0].x.max(ends[1].x));
        let (u0, u1) = extend_to_tall_columns(&face_pts, u0, u1, o);
        let face_pts: Vec<DVec2> = face_pts
            .into_iter()
            .filter(|q| q.x >= u0 && q.x <= u1)
            .collect();
        let reveal: Vec<DVec2> = cloud
            .positions
            .iter()
            .filter(|p| plane.signed_distance(**p).abs() < 0.5 * thickness - o.face_band)
            .map(|p| plane.to_2d(*p))
            .filter(|q| q.x > u0 && q.x < u1)
            .collect();
        let Some((outline, openings)) = wall_outline(&face_pts, &reveal, u0, u1, o) else {
            continue;
        };
        let depth = (-0.5 * thickness, 0.5 * thickness);
        let build = |outline: &[DVec2],
                     openings: &[Vec<DVec2>]|
         -> Result<crate::loft::Surface, ModelError> {
            match solid_from_profile(&plane, outline, openings, depth) {
                Ok(s) => Ok(s),
                // Openings that touch each other or the outline: model the wall without them.
                Err(LoftError::Outline { .. }) => {
                    Ok(solid_from_profile(&plane, outline, &[], depth)?)
                }
                Err(e) => Err(e.into()),
            }
        };
        let top = outline
            .iter()
            .map(|q| q.y)
            .fold(f64::NEG_INFINITY, f64::max);
        let bottom = outline.iter().map(|q| q.y).fold(f64::INFINITY, f64::min);
        let split = o
            .split_height
            .filter(|&h| h > bottom + 0.1 && h < top - 0.1);
        let mut parts = Vec::new();
        match split {
            None => parts.push((format!("wall_{k}"), build(&outline, &openings)?)),
            Some(h) => {
                let (lower, upper) = (
                    clip_at_height(&outline, h, true),
                    clip_at_height(&outline, h, false),
                );
                let side = |hole: &Vec<DVec2>, below: bool| {
                    let (lo, hi) = hole
                        .iter()
                        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), q| {
                            (a.min(q.y), b.max(q.y))
                        });
                    if below { hi < h } else { lo > h }
                };
                let holes_lower: Vec<Vec<DVec2>> =
                    openings.iter().filter(|x| side(x, true)).cloned().collect();
                let holes_upper: Vec<Vec<DVec2>> = openings
                    .iter()
                    .filter(|x| side(x, false))
                    .cloned()
                    .collect();
                parts.push((format!("wall_{k}"), build(&lower, &holes_lower)?));
                if upper.len() >= 3 && polygon_area(&upper) > 0.01 {
                    parts.push((format!("wall_{k}_upper"), build(&upper, &holes_upper)?));
                }
            }
        }
        for (name, solid) in parts {
            out.push(BimElementGeometry {
                name,
                kind: ElementKind::Wall,
                surfaces: solid.nurbs,
                planar_faces: solid.planar_faces,
                mesh: solid.mesh,
                closed: true,
            });
        }
    }
    Ok(out)
}

/// Options of [`roof_from_sections`].
#[derive(Debug, Clone, PartialEq)]
pub struct RoofOptions {
    /// Vertical section planes across the ridge (e.g. an X family along a hall whose ridge runs
    /// along x). No default planes: [`SectionPlanes::Explicit`] with none is an error.
    pub planes: SectionPlanes,
    /// Slicing options. Default: slab 0.06, gap 0.2, branches from 0.1 (short overhangs).
    pub slice: SliceOptions,
    /// Points of a section below this height (z) are not roof. Default 0.
    pub min_height: f64,
    /// Pitch angles accepted, degrees `(min, max)`. Default (10, 60).
    pub pitch_range_deg: (f64, f64),
    /// Douglas–Peucker tolerance splitting profiles into straight segments. Default 0.03.
    pub segment_tolerance: f64,
    /// Shortest pitch segment. Default 0.3.
    pub min_segment_length: f64,
    /// Extend each pitch along the section normal to the extreme points lying on it. Default true.
    pub extend_to_points: bool,
    /// Points within this distance of a pitch plane are on it (for the extension). Default 0.05.
    pub plane_band: f64,
    /// Largest gap along the section normal between points on the pitch that the extension
    /// walks across (wall tops under the roof are not seen). Default 0.8; range > 0.
    pub extension_gap: f64,
    /// Chordal tolerance of the tessellation. Default 0.005.
    pub mesh_tolerance: f64,
    /// Slab thickness measured perpendicular to the pitch (the scan rarely sees the top of a
    /// roof, so it is a parameter): > 0 gives a closed prismatic slab on the fitted underside,
    /// 0 the open underside surface. Default 0.2; range [0, 2].
    pub thickness: f64,
}

impl Default for RoofOptions {
    fn default() -> Self {
        Self {
            planes: SectionPlanes::Explicit(Vec::new()),
            slice: SliceOptions {
                slab_thickness: 0.06,
                gap: 0.2,
                min_branch_length: 0.1,
                ..SliceOptions::default()
            },
            min_height: 0.0,
            pitch_range_deg: (10.0, 60.0),
            segment_tolerance: 0.03,
            min_segment_length: 0.3,
            extend_to_points: true,
            plane_band: 0.05,
            extension_gap: 0.8,
            mesh_tolerance: 0.005,
            thickness: 0.2,
        }
    }
}

/// Total least-squares line through points: (centroid, unit direction).
fn fit_line(pts: &[DVec2]) -> Option<(DVec2, DVec2)> {
    if pts.len() < 2 {
        return None;
    }
    let c = pts.iter().copied().sum::<DVec2>() / pts.len() as f64;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in pts {
        let d = *p - c;
        sxx += d.x * d.x;
        sxy += d.x * d.y;
        syy += d.y * d.y;
    }
    let a = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    Some((c, DVec2::new(a.cos(), a.sin())))
}

/// Roof pitches from vertical sections across the ridge: in every section the sloped straight
/// segments above `min_height` (the underside seen from inside and the overhang seen from
/// outside) are fitted with one line per pitch (rising and falling); the lines meet at the
/// ridge; each pitch's segments (eave end to ridge) are lofted across the sections and, with
/// `extend_to_points`, extended to the first and last points on the pitch. Returns `roof_0`
/// (the pitch rising with the section's u) and `roof_1`: closed prismatic slabs of `thickness`
/// on the fitted underside (its lofted NURBS first in `surfaces`), or the open underside.
pub fn roof_from_sections(
    cloud: &PointCloud,
    o: &RoofOptions,
) -> Result<Vec<BimElementGeometry>, ModelError> {
    let (lo, hi) = o.pitch_range_deg;
    check("pitch_range_deg", lo, lo >= 0.0 && hi > lo && hi < 90.0)?;
    check(
        "segment_tolerance",
        o.segment_tolerance,
        o.segment_tolerance > 0.0,
    )?;
    check("plane_band", o.plane_band, o.plane_band > 0.0)?;
    check("extension_gap", o.extension_gap, o.extension_gap > 0.0)?;
    check("thickness", o.thickness, (0.0..=2.0).contains(&o.thickness))?;
    let sections = slice_cloud(cloud, &o.planes, &o.slice)?;
    let (tlo, thi) = (lo.to_radians().tan(), hi.to_radians().tan());
    // Per section: the two pitch segments (3D end points: eave, ridge).
    let mut pitches: [Vec<(DVec3, DVec3)>; 2] = [Vec::new(), Vec::new()];
    let mut normal = DVec3::X;
    for s in &sections {
        normal = s.plane.normal;
        let mut sides: [Vec<DVec2>; 2] = [Vec::new(), Vec::new()];
        for p in &s.profiles {
            for (a, b) in segments(p, o.segment_tolerance, o.min_segment_length) {
                let za = s.plane.to_3d(a).z.min(s.plane.to_3d(b).z);
                if za < o.min_height {
                    continue;
                }
                let d = b - a;
                let slope = d.y / d.x;
                if !(slope.abs() >= tlo && slope.abs() <= thi) {
                    continue;
                }
                let side = usize::from(slope < 0.0);
                // Skeleton points along the segment.
                let seg = b - a;
                let l2 = seg.length_squared();
                sides[side].extend(p.skeleton_2d.iter().filter(|q| {
                    let t = (**q - a).dot(seg) / l2;
                    (-0.05..=1.05).contains(&t)
                        && (**q - a).perp_dot(seg).abs() / l2.sqrt() <= 2.0 * o.segment_tolerance
                }));
            }
        }
        let (Some(l0), Some(l1)) = (fit_line(&sides[0]), fit_line(&sides[1])) else {
            continue;
        };
        // Ridge: intersection of the two lines.
        let den = l0.1.perp_dot(l1.1);
        if den.abs() < 1e-9 {
            continue;
        }
        let t = (l1.0 - l0.0).perp_dot(l1.1) / den;
        let ridge = l0.0 + l0.1 * t;
        let proj = |l: (DVec2, DVec2), u: f64| l.0 + l.1 * ((u - l.0.x) / l.1.x);
        // Eave ends: the farthest slab points on each line (short stretches such as an overhang
        // seen from outside count even when too short to be segments).
        let band = 2.0 * o.segment_tolerance;
        let on = |l: (DVec2, DVec2), q: &DVec2| (*q - l.0).perp_dot(l.1).abs() <= band;
        // Slab points themselves: sparse stretches may not have made a profile.
        let half = 0.5 * o.slice.slab_thickness;
        let all: Vec<DVec2> = cloud
            .positions
            .iter()
            .filter(|p| s.plane.signed_distance(**p).abs() <= half)
            .map(|p| s.plane.to_2d(*p))
            .filter(|q| s.plane.to_3d(*q).z >= o.min_height)
            .collect();
        let u_min = all
            .iter()
            .filter(|q| on(l0, q) && q.x <= ridge.x)
            .map(|q| q.x)
            .fold(f64::INFINITY, f64::min);
        let u_max = all
            .iter()
            .filter(|q| on(l1, q) && q.x >= ridge.x)
            .map(|q| q.x)
            .fold(f64::NEG_INFINITY, f64::max);
        if !(u_min < ridge.x && u_max > ridge.x) {
            continue;
        }
        pitches[0].push((s.plane.to_3d(proj(l0, u_min)), s.plane.to_3d(ridge)));
        pitches[1].push((s.plane.to_3d(proj(l1, u_max)), s.plane.to_3d(ridge)));
    }
    let mut out = Vec::new();
    for (k, segs) in pitches.iter_mut().enumerate() {
        if segs.len() < 2 {
            return Err(ModelError::NotFound {
                what: "roof pitch in two sections",
            });
        }
        if o.extend_to_points {
            // Plane of the pitch through the first and last segments.
            let (a, b) = (segs[0], segs[segs.len() - 1]);
            let pn = (a.1 - a.0).cross(b.0 - a.0).normalize_or_zero();
            if pn != DVec3::ZERO {
                let dir = (a.1 - a.0).normalize_or_zero();
                let (w0, w1) = (a.0.dot(dir), a.1.dot(dir));
                let (wl, wh) = (w0.min(w1), w0.max(w1));
                let mut along: Vec<f64> = cloud
                    .positions
                    .iter()
                    .filter(|p| (**p - a.0).dot(pn).abs() <= o.plane_band)
                    .filter(|p| {
                        let w = p.dot(dir);
                        w >= wl && w <= wh
                    })
                    .map(|p| p.dot(normal))
                    .collect();
                if along.len() >= 20 {
                    along.sort_by(f64::total_cmp);
                    segs.sort_by(|a, b| a.0.dot(normal).total_cmp(&b.0.dot(normal)));
                    let shift = |s: (DVec3, DVec3), to: f64| {
                        let by = to - s.0.dot(normal);
                        (s.0 + normal * by, s.1 + normal * by)
                    };
                    // Walk outwards from the end sections while the points stay contiguous.
                    let step = o.extension_gap;
                    let f0 = segs[0].0.dot(normal);
                    let mut first = f0;
                    for &a in along.iter().rev().filter(|&&a| a < f0) {
                        if first - a > step {
                            break;
                        }
                        first = a;
                    }
                    let end = segs[segs.len() - 1];
                    let f1 = end.0.dot(normal);
                    let mut last = f1;
                    for &a in along.iter().filter(|&&a| a > f1) {
                        if a - last > step {
                            break;
                        }
                        last = a;
                    }
                    if first < f0 - 0.01 {
                        segs.insert(0, shift(segs[0], first));
                    }
                    if last > f1 + 0.01 {
                        segs.push(shift(end, last));
                    }
                }
            }
        }
        let curves: Vec<NurbsCurve> = segs
            .iter()
            .map(|s| NurbsCurve::line(s.0, s.1))
            .collect::<Result<_, _>>()?;
        let l = loft_curves(
            &curves,
            &LoftOptions {
                degree_across: 1,
                mesh_tolerance: o.mesh_tolerance,
                ..LoftOptions::default()
            },
        )?;
        if o.thickness <= 0.0 {
            out.push(BimElementGeometry {
                name: format!("roof_{k}"),
                kind: ElementKind::Roof,
                surfaces: l.surface.nurbs,
                planar_faces: Vec::new(),
                mesh: l.surface.mesh,
                closed: false,
            });
            continue;
        }
        // Prismatic slab: the mean section quad (underside segment and the same raised by the
        // vertical thickness) extruded between the first and last sections.
        let first = segs[0];
        let last = segs[segs.len() - 1];
        let plane = Plane::new(first.0, normal).ok_or(ModelError::NotFound {
            what: "roof section plane",
        })?;
        let m = segs.len() as f64;
        let e_mean = segs.iter().map(|s| plane.to_2d(s.0)).sum::<DVec2>() / m;
        let r = segs.iter().map(|s| plane.to_2d(s.1)).sum::<DVec2>() / m;
        // The eave is as far down the pitch as any section saw it (overhangs are seen sparsely).
        let down = (e_mean - r).normalize_or_zero();
        let reach = segs
            .iter()
            .map(|s| (plane.to_2d(s.0) - r).dot(down))
            .fold(0.0, f64::max);
        let e = r + down * reach;
        let cos = ((r - e).x.abs() / (r - e).length()).max(0.1);
        let up = DVec2::new(0.0, o.thickness / cos);
        let quad = [e, r, r + up, e + up];
        let len = (last.0 - first.0).dot(normal);
        let solid = solid_from_profile(&plane, &quad, &[], (len.min(0.0), len.max(0.0)))?;
        let mut surfaces = l.surface.nurbs;
        surfaces.extend(solid.nurbs);
        out.push(BimElementGeometry {
            name: format!("roof_{k}"),
            kind: ElementKind::Roof,
            surfaces,
            planar_faces: solid.planar_faces,
            mesh: solid.mesh,
            closed: true,
        });
    }
    Ok(out)
}

/// Options of [`arch_from_section`].
#[derive(Debug, Clone, PartialEq)]
pub struct ArchOptions {
    /// Section plane through the arch, normal to its depth (e.g. x = constant through a portal
    /// archivolt on a façade normal to x).
    pub plane: Plane,
    /// Slicing options. Default: slab 0.06, gap 0.2.
    pub slice: SliceOptions,
    /// Only profiles within this rectangle (plane coordinates) are considered. Default: all.
    pub region: Option<Rect2>,
    /// Shortest vertical extent of a profile taken as the intrados or an extrados leg.
    /// Default 1.0.
    pub min_height: f64,
    /// The solid spans these offsets along the plane normal. Default (−0.075, 0.075).
    pub depth: (f64, f64),
    /// Width of the arch band (archivolt) outside the intrados; `None` (default) measures it
    /// from the extrados legs seen beside the intrados.
    pub width: Option<f64>,
    /// Tolerance of the intrados and extrados curve fits. Default 0.01.
    pub fit_tolerance: f64,
    /// Chordal tolerance of the tessellation of the fitted faces. Default 0.005.
    pub mesh_tolerance: f64,
}

impl ArchOptions {
    /// Options for an arch cut by `plane`, other fields at their defaults.
    pub fn new(plane: Plane) -> Self {
        Self {
            plane,
            slice: SliceOptions {
                slab_thickness: 0.06,
                gap: 0.2,
                ..SliceOptions::default()
            },
            region: None,
            min_height: 1.0,
            depth: (-0.075, 0.075),
            width: None,
            fit_tolerance: 0.01,
            mesh_tolerance: 0.005,
        }
    }
}

/// Offsets an open polyline by `w` to the side where `outward(q, n)` is positive for the
/// segment normal `n` (mitred joints, miters capped at 2 w).
fn offset_open(pts: &[DVec2], w: f64, center: DVec2) -> Vec<DVec2> {
    let n = pts.len();
    let seg_n = |i: usize| -> DVec2 {
        let d = (pts[i + 1] - pts[i]).normalize_or_zero();
        let mut nn = d.perp();
        let mid = 0.5 * (pts[i] + pts[i + 1]);
        if nn.dot(mid - center) < 0.0 {
            nn = -nn;
        }
        nn
    };
    (0..n)
        .map(|k| {
            let a = if k > 0 { Some(seg_n(k - 1)) } else { None };
            let b = if k + 1 < n { Some(seg_n(k)) } else { None };
            let m = match (a, b) {
                (Some(a), Some(b)) => {
                    let m = (a + b).normalize_or_zero();
                    m / m.dot(a).max(0.5)
                }
                (Some(a), None) => a,
                (None, Some(b)) => b,
                (None, None) => DVec2::ZERO,
            };
            pts[k] + m * w
        })
        .collect()
}

/// An arch from one vertical section through it: the intrados is the tallest profile in the
/// region (its hidden or broken half is completed by mirroring the better-seen half about the
/// vertical through the apex, as arches are symmetric); the band of `width` (given, or measured
/// from the extrados legs beside the intrados) outside it is extruded over `depth` into a
/// closed solid. `surfaces` starts with the smooth intrados (fitted curve, extruded).
pub fn arch_from_section(
    cloud: &PointCloud,
    o: &ArchOptions,
) -> Result<BimElementGeometry, ModelError> {
    check(
        "depth",
        o.depth.1 - o.depth.0,
        o.depth.1 > o.depth.0 && o.depth.0.is_finite(),
    )?;
    if let Some(w) = o.width {
        check("width", w, w > 0.0)?;
    }
    let sec = slice_cloud(cloud, &SectionPlanes::Explicit(vec![o.plane]), &o.slice)?.remove(0);
    let tall: Vec<&Profile> = sec
        .profiles
        .iter()
        .filter(|p| p.bbox_2d.size().y >= o.min_height)
        .filter(|p| {
            o.region.is_none_or(|r| {
                p.bbox_2d.min.cmpge(r.min).all() && p.bbox_2d.max.cmple(r.max).all()
            })
        })
        .collect();
    let Some(intr) = tall.iter().copied().max_by(|a, b| {
        let (sa, sb) = (a.bbox_2d.size(), b.bbox_2d.size());
        (sa.x * sa.y).total_cmp(&(sb.x * sb.y))
    }) else {
        return Err(ModelError::NotFound {
            what: "arch profile",
        });
    };
    // Mirror the better-seen half about the apex.
    let sk = &intr.skeleton_2d;
    let apex = sk
        .iter()
        .copied()
        .max_by(|a, b| a.y.total_cmp(&b.y))
        .ok_or(ModelError::NotFound { what: "arch apex" })?;
    let mut left: Vec<DVec2> = sk.iter().copied().filter(|q| q.x < apex.x).collect();
    let mut right: Vec<DVec2> = sk.iter().copied().filter(|q| q.x > apex.x).collect();
    let low = |h: &[DVec2]| h.iter().map(|q| q.y).fold(f64::INFINITY, f64::min);
    let half = if low(&left) <= low(&right) {
        left.sort_by(|a, b| a.y.total_cmp(&b.y));
        left
    } else {
        right.sort_by(|a, b| a.y.total_cmp(&b.y));
        right
            .into_iter()
            .map(|q| DVec2::new(2.0 * apex.x - q.x, q.y))
            .collect()
    };
    // Left half from the foot up to the apex, then its mirror down to the other foot.
    let mut left_half = simplify_open(&half, o.slice.simplify_tolerance);
    left_half.push(apex);
    let mut outline_in = left_half.clone();
    outline_in.extend(
        left_half
            .iter()
            .rev()
            .skip(1)
            .map(|q| DVec2::new(2.0 * apex.x - q.x, q.y)),
    );
    let foot = outline_in.first().map_or(apex.y, |q| q.y);
    let span = Rect2::from_points(&outline_in);
    let width = match o.width {
        Some(w) => w,
        None => {
            // Extrados legs: tall profiles just outside the intrados.
            let mut gaps: Vec<f64> = tall
                .iter()
                .filter(|p| !std::ptr::eq(**p, intr))
                .filter_map(|p| {
                    let b = p.bbox_2d;
                    if b.max.x <= span.min.x + 0.05 && b.min.x > span.min.x - 1.0 {
                        Some(span.min.x - b.min.x)
                    } else if b.min.x >= span.max.x - 0.05 && b.max.x < span.max.x + 1.0 {
                        Some(b.max.x - span.max.x)
                    } else {
                        None
                    }
                })
                .filter(|g| *g > 0.02)
                .collect();
            if gaps.is_empty() {
                return Err(ModelError::NotFound {
                    what: "extrados legs (give the arch width)",
                });
            }
            quantile(&mut gaps, 0.5)
        }
    };
    let center = DVec2::new(apex.x, foot);
    let mut outer = offset_open(&outline_in, width, center);
    outer.reverse();
    let mut band = outline_in.clone();
    band.extend(outer);
    let solid = solid_from_profile(&o.plane, &band, &[], o.depth)?;
    let n = o.plane.normal;
    let pts: Vec<DVec3> = outline_in
        .iter()
        .map(|&q| o.plane.to_3d(q) + n * o.depth.0)
        .collect();
    let f = approximate_to_tolerance(&pts, 3, o.fit_tolerance, Parametrization::ChordLength)?;
    let intrados = extrude_curve(
        &f.curve,
        ExtrudeSpan::Direction(n * (o.depth.1 - o.depth.0)),
        o.mesh_tolerance,
    )?;
    let mut surfaces = intrados.nurbs;
    surfaces.extend(solid.nurbs);
    Ok(BimElementGeometry {
        name: "arch".into(),
        kind: ElementKind::Arch,
        surfaces,
        planar_faces: solid.planar_faces,
        mesh: solid.mesh,
        closed: true,
    })
}

/// Options of [`box_from_region`].
#[derive(Debug, Clone, PartialEq)]
pub struct BoxOptions {
    /// The region (cloud-local) holding the object and the floor it stands on.
    pub region: Aabb,
    /// Points less than this above the lowest ones are floor, not object. Default 0.05.
    pub floor_clearance: f64,
    /// Quantile trimmed at the ends of every extent (outliers). Default 0.002; range [0, 0.2].
    pub trim: f64,
    /// Element name. Default "box".
    pub name: String,
    /// Element kind. Default [`ElementKind::Furniture`].
    pub kind: ElementKind,
}

impl BoxOptions {
    /// Options for a box in `region`, other fields at their defaults.
    pub fn new(region: Aabb) -> Self {
        Self {
            region,
            floor_clearance: 0.05,
            trim: 0.002,
            name: "box".into(),
            kind: ElementKind::Furniture,
        }
    }
}

/// A box-shaped object (altar, pier, plinth) from the points in a region: bottom at the floor
/// (the lowest points), top at the highest, footprint the rectangle (aligned with the longest
/// straight face) around the profiles of a thick horizontal section through it (faces the scanner did not see are bounded by the
/// ones it did).
pub fn box_from_region(
    cloud: &PointCloud,
    o: &BoxOptions,
) -> Result<BimElementGeometry, ModelError> {
    check("trim", o.trim, (0.0..=0.2).contains(&o.trim))?;
    check(
        "floor_clearance",
        o.floor_clearance,
        o.floor_clearance >= 0.0,
    )?;
    let pts = region_points(cloud, &o.region, "points in the box region")?;
    let mut z: Vec<f64> = pts.iter().map(|p| p.z).collect();
    let z0 = quantile(&mut z, o.trim);
    let z1 = quantile(&mut z, 1.0 - o.trim);
    // Footprint from a thick horizontal section of the object (its profiles reject stray
    // returns): the minimum-area rectangle around their skeletons.
    let above = PointCloud::from_positions(
        pts.iter()
            .copied()
            .filter(|p| p.z > z0 + o.floor_clearance)
            .collect(),
    );
    let zc = 0.5 * (z0 + o.floor_clearance + z1);
    let slab = (0.8 * (z1 - z0 - o.floor_clearance)).max(0.01);
    let plane = Plane::new(DVec3::new(0.0, 0.0, zc), DVec3::Z).ok_or(ModelError::NotFound {
        what: "object height",
    })?;
    let sec = slice_cloud(
        &above,
        &SectionPlanes::Explicit(vec![plane]),
        &SliceOptions {
            slab_thickness: slab,
            gap: 0.3,
            min_points: 4,
            ..SliceOptions::default()
        },
    )?;
    let foot: Vec<DVec2> = sec
        .iter()
        .flat_map(|s| s.profiles.iter())
        .flat_map(|p| p.skeleton_2d.iter().map(|&q| plane.to_3d(q).truncate()))
        .collect();
    // Orientation from the longest straight face seen (a partial view's hull would tilt a
    // minimum-area rectangle); the minimum-area rectangle only when no face is straight.
    let longest = sec
        .iter()
        .flat_map(|s| s.profiles.iter())
        .flat_map(|p| segments(p, 0.02, 0.2))
        .max_by(|a, b| a.0.distance(a.1).total_cmp(&b.0.distance(b.1)));
    let rect = match longest {
        Some((a, b)) => {
            let d = (plane.to_3d(b) - plane.to_3d(a))
                .truncate()
                .normalize_or_zero();
            let n = d.perp();
            let (mut s0, mut s1, mut t0, mut t1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
            for q in &foot {
                s0 = s0.min(q.dot(d));
                s1 = s1.max(q.dot(d));
                t0 = t0.min(q.dot(n));
                t1 = t1.max(q.dot(n));
            }
            let c = |s: f64, t: f64| d * s + n * t;
            [c(s0, t0), c(s1, t0), c(s1, t1), c(s0, t1)]
        }
        None => min_area_rect(&foot).ok_or(ModelError::NotFound {
            what: "object footprint",
        })?,
    };
    let s = box_solid(&rect, z0, z1)?;
    Ok(BimElementGeometry {
        name: o.name.clone(),
        kind: o.kind,
        surfaces: s.nurbs,
        planar_faces: s.planar_faces,
        mesh: s.mesh,
        closed: true,
    })
}

/// The cloud's points inside `region`; at least 10, else `NotFound { what }`.
fn region_points(
    cloud: &PointCloud,
    region: &Aabb,
    what: &'static str,
) -> Result<Vec<DVec3>, ModelError> {
    let pts: Vec<DVec3> = cloud
        .positions
        .iter()
        .copied()
        .filter(|p| region.contains(*p))
        .collect();
    if pts.len() < 10 {
        return Err(ModelError::NotFound { what });
    }
    Ok(pts)
}

/// Options of [`slab_from_region`].
#[derive(Debug, Clone, PartialEq)]
pub struct SlabOptions {
    /// The region holding the slab's top surface points (a floor seen from above).
    pub region: Aabb,
    /// Slab thickness below the seen top, metres (scanners see only the top). Default 0.2.
    pub thickness: f64,
    /// Quantile trimmed at the ends of every extent (outliers). Default 0.002; range [0, 0.2].
    pub trim: f64,
}

impl SlabOptions {
    /// Options for a slab seen in `region`, other fields at their defaults.
    pub fn new(region: Aabb) -> Self {
        Self {
            region,
            thickness: 0.2,
            trim: 0.002,
        }
    }
}

/// A horizontal slab (floor, platform) from its top surface points in a region: the top at the
/// median height of the points, the extent their trimmed range, `thickness` below.
pub fn slab_from_region(
    cloud: &PointCloud,
    o: &SlabOptions,
) -> Result<BimElementGeometry, ModelError> {
    check("trim", o.trim, (0.0..=0.2).contains(&o.trim))?;
    check(
        "thickness",
        o.thickness,
        o.thickness > 0.0 && o.thickness.is_finite(),
    )?;
    let pts = region_points(cloud, &o.region, "points in the slab region")?;
    let axis = |k: usize| -> Vec<f64> { pts.iter().map(|p| p[k]).collect() };
    let (mut xs, mut ys, mut zs) = (axis(0), axis(1), axis(2));
    let (x0, x1) = (quantile(&mut xs, o.trim), quantile(&mut xs, 1.0 - o.trim));
    let (y0, y1) = (quantile(&mut ys, o.trim), quantile(&mut ys, 1.0 - o.trim));
    let top = quantile(&mut zs, 0.5);
    let corners = [
        DVec2::new(x0, y0),
        DVec2::new(x1, y0),
        DVec2::new(x1, y1),
        DVec2::new(x0, y1),
    ];
    let s = box_solid(&corners, top - o.thickness, top)?;
    Ok(BimElementGeometry {
        name: "slab".into(),
        kind: ElementKind::Slab,
        surfaces: s.nurbs,
        planar_faces: s.planar_faces,
        mesh: s.mesh,
        closed: s.closed,
    })
}
