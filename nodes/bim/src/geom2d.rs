//! Small 2D helpers shared by slicing and modelling: a uniform hash grid for neighbour queries,
//! Douglas–Peucker simplification, polygon area, convex hull, minimum-area rectangle and
//! segment crossing tests.

use glam::DVec2;
use std::collections::HashMap;

/// An axis-aligned 2D rectangle; `empty()` has `min > max`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect2 {
    /// Smallest corner.
    pub min: DVec2,
    /// Largest corner.
    pub max: DVec2,
}

impl Rect2 {
    /// The empty rectangle.
    pub fn empty() -> Self {
        Self {
            min: DVec2::splat(f64::INFINITY),
            max: DVec2::splat(f64::NEG_INFINITY),
        }
    }
    /// Smallest rectangle around `points` (empty for none).
    pub fn from_points<'a>(points: impl IntoIterator<Item = &'a DVec2>) -> Self {
        let mut r = Self::empty();
        for p in points {
            r.min = r.min.min(*p);
            r.max = r.max.max(*p);
        }
        r
    }
    /// Centre point.
    pub fn center(&self) -> DVec2 {
        0.5 * (self.min + self.max)
    }
    /// Edge lengths (zero when empty).
    pub fn size(&self) -> DVec2 {
        (self.max - self.min).max(DVec2::ZERO)
    }
}

/// Cell coordinates of `q` on a grid of cell size `h` (clamped to the `i32` range).
#[inline]
pub(crate) fn cell_of(q: DVec2, h: f64) -> (i32, i32) {
    let f = |x: f64| {
        (x / h)
            .floor()
            .clamp(i32::MIN as f64 + 2.0, i32::MAX as f64 - 2.0) as i32
    };
    (f(q.x), f(q.y))
}

/// Uniform hash grid over 2D points (indices into the slice it was built from).
pub(crate) struct Grid2 {
    h: f64,
    order: Vec<u32>,
    cells: HashMap<(i32, i32), (u32, u32)>,
}

impl Grid2 {
    /// Grid of cell size `h > 0` over `pts`.
    pub(crate) fn new(pts: &[DVec2], h: f64) -> Self {
        let mut keyed: Vec<((i32, i32), u32)> = pts
            .iter()
            .enumerate()
            .map(|(i, &q)| (cell_of(q, h), i as u32))
            .collect();
        keyed.sort_unstable();
        let mut cells = HashMap::with_capacity(keyed.len() / 2 + 1);
        let mut start = 0usize;
        while start < keyed.len() {
            let key = keyed[start].0;
            let mut end = start + 1;
            while end < keyed.len() && keyed[end].0 == key {
                end += 1;
            }
            cells.insert(key, (start as u32, end as u32));
            start = end;
        }
        Self {
            h,
            order: keyed.into_iter().map(|k| k.1).collect(),
            cells,
        }
    }

    /// Indices in cell `c`.
    #[inline]
    pub(crate) fn cell(&self, c: (i32, i32)) -> &[u32] {
        match self.cells.get(&c) {
            Some(&(a, b)) => &self.order[a as usize..b as usize],
            None => &[],
        }
    }

    /// Calls `f(j)` for every point in the cells within `rings` cells of `q`'s cell.
    pub(crate) fn for_near(&self, q: DVec2, rings: i32, mut f: impl FnMut(u32)) {
        let (cx, cy) = cell_of(q, self.h);
        for dx in -rings..=rings {
            for dy in -rings..=rings {
                for &j in self.cell((cx + dx, cy + dy)) {
                    f(j);
                }
            }
        }
    }

    /// The `k` nearest points to `pts[i]` other than `i` itself, within `max_r`, sorted by
    /// (squared distance, index), written to `out`.
    pub(crate) fn knn_excluding(
        &self,
        pts: &[DVec2],
        i: usize,
        k: usize,
        max_r: f64,
        out: &mut Vec<(f64, u32)>,
    ) {
        out.clear();
        let q = pts[i];
        let (cx, cy) = cell_of(q, self.h);
        let max_rings = (max_r / self.h).ceil().max(1.0) as i32;
        let r2max = max_r * max_r;
        for ring in 0..=max_rings {
            // Visit the cells at Chebyshev distance exactly `ring`.
            for dx in -ring..=ring {
                for dy in -ring..=ring {
                    if dx.abs() != ring && dy.abs() != ring {
                        continue;
                    }
                    for &j in self.cell((cx + dx, cy + dy)) {
                        if j as usize == i {
                            continue;
                        }
                        let d2 = pts[j as usize].distance_squared(q);
                        if d2 <= r2max {
                            out.push((d2, j));
                        }
                    }
                }
            }
            // After this ring every point within `ring * h` of q has been seen.
            if out.len() >= k {
                out.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                let reach = ring as f64 * self.h;
                if out[k - 1].0 <= reach * reach {
                    out.truncate(k);
                    return;
                }
            }
        }
        out.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        out.truncate(k);
    }
}

fn seg_dist2(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let ab = b - a;
    let l2 = ab.length_squared();
    if l2 == 0.0 {
        return p.distance_squared(a);
    }
    let t = ((p - a).dot(ab) / l2).clamp(0.0, 1.0);
    p.distance_squared(a + ab * t)
}

/// Douglas–Peucker simplification of an open polyline: keeps the end points and every vertex
/// needed so that no dropped vertex is farther than `tol` from the result.
pub fn simplify_open(pts: &[DVec2], tol: f64) -> Vec<DVec2> {
    if pts.len() <= 2 {
        return pts.to_vec();
    }
    let mut keep = vec![false; pts.len()];
    keep[0] = true;
    keep[pts.len() - 1] = true;
    let tol2 = tol * tol;
    let mut stack = vec![(0usize, pts.len() - 1)];
    while let Some((a, b)) = stack.pop() {
        if b <= a + 1 {
            continue;
        }
        let mut best = (0.0, a);
        for (i, &p) in pts.iter().enumerate().take(b).skip(a + 1) {
            let d = seg_dist2(p, pts[a], pts[b]);
            if d > best.0 {
                best = (d, i);
            }
        }
        if best.0 > tol2 {
            keep[best.1] = true;
            stack.push((a, best.1));
            stack.push((best.1, b));
        }
    }
    pts.iter()
        .zip(&keep)
        .filter(|(_, k)| **k)
        .map(|(p, _)| *p)
        .collect()
}

/// Douglas–Peucker simplification of a closed ring (no repeated end point): split at the first
/// vertex and the vertex farthest from it, simplify both halves.
pub fn simplify_closed(pts: &[DVec2], tol: f64) -> Vec<DVec2> {
    if pts.len() <= 3 {
        return pts.to_vec();
    }
    let far = (1..pts.len())
        .max_by(|&i, &j| {
            pts[i]
                .distance_squared(pts[0])
                .total_cmp(&pts[j].distance_squared(pts[0]))
                .then(j.cmp(&i))
        })
        .unwrap_or(pts.len() / 2);
    let first = simplify_open(&pts[..=far], tol);
    let mut second: Vec<DVec2> = pts[far..].to_vec();
    second.push(pts[0]);
    let second = simplify_open(&second, tol);
    let mut out = first;
    out.extend_from_slice(&second[1..second.len() - 1]);
    out
}

pub use montedoro_geom::rings::{inside_even_odd, signed_area};

/// Convex hull (counter-clockwise, no collinear points) by the monotone chain.
pub fn convex_hull(points: &[DVec2]) -> Vec<DVec2> {
    let mut p: Vec<DVec2> = points.iter().copied().filter(|q| q.is_finite()).collect();
    p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: DVec2, a: DVec2, b: DVec2| (a - o).perp_dot(b - o);
    let mut h: Vec<DVec2> = Vec::with_capacity(2 * p.len());
    for &q in &p {
        while h.len() >= 2 && cross(h[h.len() - 2], h[h.len() - 1], q) <= 0.0 {
            h.pop();
        }
        h.push(q);
    }
    let lower = h.len() + 1;
    for &q in p.iter().rev().skip(1) {
        while h.len() >= lower && cross(h[h.len() - 2], h[h.len() - 1], q) <= 0.0 {
            h.pop();
        }
        h.push(q);
    }
    h.pop();
    h
}

/// Minimum-area enclosing rectangle of `points` (rotating edges of the convex hull): corners
/// counter-clockwise. `None` when the points span no area.
pub fn min_area_rect(points: &[DVec2]) -> Option<[DVec2; 4]> {
    let h = convex_hull(points);
    if h.len() < 3 {
        return None;
    }
    let mut best: Option<(f64, [DVec2; 4])> = None;
    for i in 0..h.len() {
        let e = h[(i + 1) % h.len()] - h[i];
        let Some(u) = e.try_normalize() else { continue };
        let v = u.perp();
        let (mut a0, mut a1, mut b0, mut b1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for &q in &h {
            let (a, b) = (q.dot(u), q.dot(v));
            a0 = a0.min(a);
            a1 = a1.max(a);
            b0 = b0.min(b);
            b1 = b1.max(b);
        }
        let area = (a1 - a0) * (b1 - b0);
        if best.as_ref().is_none_or(|b| area < b.0 - 1e-12) {
            let c = |a: f64, b: f64| u * a + v * b;
            best = Some((area, [c(a0, b0), c(a1, b0), c(a1, b1), c(a0, b1)]));
        }
    }
    best.filter(|b| b.0 > 0.0).map(|b| b.1)
}

/// True when segments `ab` and `cd` properly cross or touch (shared end points of consecutive
/// segments are the caller's to exclude).
pub fn segments_intersect(a: DVec2, b: DVec2, c: DVec2, d: DVec2) -> bool {
    let o = |p: DVec2, q: DVec2, r: DVec2| (q - p).perp_dot(r - p);
    let (d1, d2, d3, d4) = (o(c, d, a), o(c, d, b), o(a, b, c), o(a, b, d));
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    let on = |p: DVec2, q: DVec2, r: DVec2| {
        r.x >= p.x.min(q.x) && r.x <= p.x.max(q.x) && r.y >= p.y.min(q.y) && r.y <= p.y.max(q.y)
    };
    (d1 == 0.0 && on(c, d, a))
        || (d2 == 0.0 && on(c, d, b))
        || (d3 == 0.0 && on(a, b, c))
        || (d4 == 0.0 && on(a, b, d))
}

/// True when the polyline (closed: last joined to first) crosses itself. O(n²); for tests and
/// small outlines.
pub fn self_intersects(pts: &[DVec2], closed: bool) -> bool {
    let n = pts.len();
    let m = if closed { n } else { n.saturating_sub(1) };
    for i in 0..m {
        let (a, b) = (pts[i], pts[(i + 1) % n]);
        for j in i + 1..m {
            let adjacent = j == i + 1 || (closed && i == 0 && j == m - 1);
            if adjacent {
                continue;
            }
            let (c, d) = (pts[j], pts[(j + 1) % n]);
            if segments_intersect(a, b, c, d) {
                return true;
            }
        }
    }
    false
}
