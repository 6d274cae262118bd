//! Bounding-volume hierarchy over a mesh's triangles (fan-triangulated faces): exact f64 closest
//! point (Ericson, *Real-Time Collision Detection* §5.1.5, with degenerate triangles handled as
//! segments) and nearest ray hits. Balanced median split on centroids along the widest axis,
//! built in parallel; the tree depends only on the mesh, never on the thread count.

use super::implicit::{Layout, node_boxes, partition};
use crate::{Aabb, Mesh};
use glam::DVec3;

/// Triangles per leaf.
const LEAF: usize = 4;

/// Which part of a triangle a closest point lies on. Edge `k` joins vertices `k` and `(k+1)%3`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Feature {
    /// Interior of the triangle.
    Face,
    /// Interior of edge `k` (0: v0–v1, 1: v1–v2, 2: v2–v0).
    Edge(u8),
    /// Vertex `k` (0, 1 or 2).
    Vertex(u8),
}

/// Closest point on the mesh to a query point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosestPoint {
    /// The closest point, in the mesh's local frame.
    pub point: DVec3,
    /// Squared distance from the query.
    pub distance_squared: f64,
    /// Index of the triangle in fan order ([`crate::Faces::triangles`]); smallest on ties.
    pub triangle: usize,
    /// Index of the face the triangle came from.
    pub face: usize,
    /// Feature of the triangle holding the point.
    pub feature: Feature,
}

/// Nearest intersection of a ray with the mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayHit {
    /// Ray parameter: `point = origin + t·dir`.
    pub t: f64,
    /// Hit point.
    pub point: DVec3,
    /// Triangle index in fan order; smallest on ties.
    pub triangle: usize,
    /// Face index.
    pub face: usize,
    /// Unit geometric normal of the triangle (from its winding), zero if degenerate.
    pub normal: DVec3,
}

/// Closest point on triangle `abc` to `p`, with the feature it lies on. Exact up to rounding;
/// degenerate (zero-area) triangles are treated as their three edges.
pub fn closest_point_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> (DVec3, Feature) {
    let ab = b - a;
    let ac = c - a;
    let n2 = ab.cross(ac).length_squared();
    let scale = ab.length_squared() * ac.length_squared();
    if n2.is_nan() || n2 <= 1e-24 * scale || scale == 0.0 {
        return closest_on_edges(p, [a, b, c]);
    }
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Feature::Vertex(0));
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Feature::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + ab * v, Feature::Edge(0));
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Feature::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + ac * w, Feature::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, Feature::Edge(1));
    }
    let sum = va + vb + vc;
    if sum.is_nan() || sum <= 0.0 {
        return closest_on_edges(p, [a, b, c]);
    }
    let denom = 1.0 / sum;
    let v = vb * denom;
    let w = vc * denom;
    (a + ab * v + ac * w, Feature::Face)
}

/// Closest point over the three edges of a (degenerate) triangle.
fn closest_on_edges(p: DVec3, v: [DVec3; 3]) -> (DVec3, Feature) {
    let mut best = (v[0], Feature::Vertex(0));
    let mut best_d = f64::INFINITY;
    for k in 0..3 {
        let (s, e) = (v[k], v[(k + 1) % 3]);
        let d = e - s;
        let l2 = d.length_squared();
        let t = if l2 > 0.0 {
            ((p - s).dot(d) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (q, f) = if t <= 0.0 {
            (s, Feature::Vertex(k as u8))
        } else if t >= 1.0 {
            (e, Feature::Vertex(((k + 1) % 3) as u8))
        } else {
            (s + d * t, Feature::Edge(k as u8))
        };
        let dq = q.distance_squared(p);
        if dq < best_d {
            best_d = dq;
            best = (q, f);
        }
    }
    best
}

/// BVH over the fan triangles of a mesh, in the mesh's local frame.
#[derive(Debug, Clone)]
pub struct TriangleBvh {
    layout: Layout,
    /// Triangles in tree order.
    tris: Vec<[DVec3; 3]>,
    /// Fan-order triangle index of each tree slot.
    tri_id: Vec<u32>,
    /// Tree slot of each fan-order triangle.
    slot: Vec<u32>,
    /// Face of each fan-order triangle.
    face_of: Vec<u32>,
    boxes: Vec<Aabb>,
}

impl TriangleBvh {
    /// Builds the hierarchy. Triangles with a vertex index out of range or a non-finite vertex are
    /// left out (call [`Mesh::validate`] first to reject such meshes).
    pub fn new(mesh: &Mesh) -> Self {
        let n_pos = mesh.positions.len();
        let mut face_of = Vec::new();
        let mut items: Vec<([DVec3; 3], u32)> = Vec::new();
        for (ti, (t, f)) in mesh.faces.triangles().enumerate() {
            face_of.push(f as u32);
            if t.iter().any(|&v| v as usize >= n_pos) {
                continue;
            }
            let v = t.map(|i| mesh.positions[i as usize]);
            if v.iter().all(|p| p.is_finite()) {
                items.push((v, ti as u32));
            }
        }
        let layout = Layout::new(items.len(), LEAF);
        partition(
            &mut items,
            layout,
            &|it: &([DVec3; 3], u32)| (it.0[0] + it.0[1] + it.0[2]) / 3.0,
            &|it| it.1 as usize,
        );
        let tris: Vec<[DVec3; 3]> = items.iter().map(|it| it.0).collect();
        let tri_id: Vec<u32> = items.iter().map(|it| it.1).collect();
        let mut slot = vec![u32::MAX; face_of.len()];
        for (s, &t) in tri_id.iter().enumerate() {
            slot[t as usize] = s as u32;
        }
        let boxes = node_boxes(layout, &|lo, hi| {
            let mut b = Aabb::empty();
            for t in &tris[lo..hi] {
                for p in t {
                    b.grow(*p);
                }
            }
            b
        });
        Self {
            layout,
            tris,
            tri_id,
            slot,
            face_of,
            boxes,
        }
    }

    /// Number of triangles indexed.
    pub fn len(&self) -> usize {
        self.tris.len()
    }

    /// True when no triangle is indexed.
    pub fn is_empty(&self) -> bool {
        self.tris.is_empty()
    }

    /// Bounding box of all triangles.
    pub fn bbox(&self) -> Aabb {
        self.boxes.first().copied().unwrap_or_else(Aabb::empty)
    }

    /// Vertices of fan-order triangle `tri`, if it is indexed.
    pub fn triangle(&self, tri: usize) -> Option<[DVec3; 3]> {
        let s = *self.slot.get(tri)?;
        self.tris.get(s as usize).copied()
    }

    /// Face index of fan-order triangle `tri`.
    pub fn face_of(&self, tri: usize) -> Option<usize> {
        self.face_of.get(tri).map(|&f| f as usize)
    }

    /// Unit normal of fan-order triangle `tri` from its winding (`(v1−v0)×(v2−v0)`); zero when
    /// degenerate or out of range.
    pub fn triangle_normal(&self, tri: usize) -> DVec3 {
        match self.triangle(tri) {
            Some([a, b, c]) => (b - a).cross(c - a).normalize_or_zero(),
            None => DVec3::ZERO,
        }
    }

    /// Exact closest point on the mesh to `p`; `None` for an empty mesh or non-finite `p`.
    pub fn closest(&self, p: DVec3) -> Option<ClosestPoint> {
        self.closest_within(p, f64::INFINITY)
    }

    /// Like [`TriangleBvh::closest`], but only looks at triangles within distance `max` of `p`.
    pub fn closest_within(&self, p: DVec3, max: f64) -> Option<ClosestPoint> {
        self.closest_hinted(p, max, None)
    }

    /// Like [`TriangleBvh::closest_within`], starting from fan-order triangle `hint` (e.g. the
    /// previous query's answer for a nearby point) as an upper bound. The result is the same
    /// with any hint; a good one only makes the search faster.
    pub fn closest_hinted(&self, p: DVec3, max: f64, hint: Option<usize>) -> Option<ClosestPoint> {
        if self.tris.is_empty() || !p.is_finite() || max.is_nan() {
            return None;
        }
        let max2 = if max.is_finite() {
            max * max
        } else {
            f64::INFINITY
        };
        let mut best: Option<(f64, u32, usize, DVec3, Feature)> = None;
        let mut best_d = max2;
        if let Some(s) = hint.and_then(|h| self.slot.get(h)).map(|&s| s as usize)
            && let Some(&[a, b, c]) = self.tris.get(s)
        {
            let (q, f) = closest_point_on_triangle(p, a, b, c);
            let d = q.distance_squared(p);
            if d <= best_d {
                best = Some((d, self.tri_id[s], s, q, f));
                best_d = d;
            }
        }
        let mut stack: Vec<(usize, f64)> = Vec::with_capacity(64);
        stack.push((0, self.boxes[0].distance_squared(p)));
        while let Some((node, lb)) = stack.pop() {
            if lb > best_d {
                continue;
            }
            if self.layout.is_leaf(node) {
                let (lo, hi) = self.layout.range(node);
                for s in lo..hi {
                    let [a, b, c] = self.tris[s];
                    let (q, f) = closest_point_on_triangle(p, a, b, c);
                    let d = q.distance_squared(p);
                    let id = self.tri_id[s];
                    let better = match best {
                        None => d <= best_d,
                        Some((bd, bid, ..)) => d < bd || (d == bd && id < bid),
                    };
                    if better {
                        best = Some((d, id, s, q, f));
                        best_d = d;
                    }
                }
            } else {
                let (l, r) = (2 * node + 1, 2 * node + 2);
                let (dl, dr) = (
                    self.boxes[l].distance_squared(p),
                    self.boxes[r].distance_squared(p),
                );
                if dl <= dr {
                    stack.push((r, dr));
                    stack.push((l, dl));
                } else {
                    stack.push((l, dl));
                    stack.push((r, dr));
                }
            }
        }
        best.map(|(d, id, _, q, f)| ClosestPoint {
            point: q,
            distance_squared: d,
            triangle: id as usize,
            face: self.face_of[id as usize] as usize,
            feature: f,
        })
    }

    /// Fan-order indices of all triangles whose distance to `p` is at most `r`, ascending.
    pub fn triangles_within(&self, p: DVec3, r: f64) -> Vec<usize> {
        let mut out = Vec::new();
        if self.tris.is_empty() || !p.is_finite() || r.is_nan() || r < 0.0 {
            return out;
        }
        let r2 = r * r;
        let mut stack = vec![0usize];
        while let Some(node) = stack.pop() {
            if self.boxes[node].distance_squared(p) > r2 {
                continue;
            }
            if self.layout.is_leaf(node) {
                let (lo, hi) = self.layout.range(node);
                for s in lo..hi {
                    let [a, b, c] = self.tris[s];
                    let (q, _) = closest_point_on_triangle(p, a, b, c);
                    if q.distance_squared(p) <= r2 {
                        out.push(self.tri_id[s] as usize);
                    }
                }
            } else {
                stack.push(2 * node + 2);
                stack.push(2 * node + 1);
            }
        }
        out.sort_unstable();
        out
    }

    /// Nearest hit of the ray `origin + t·dir`, `0 ≤ t ≤ t_max` (Möller–Trumbore, both sides).
    pub fn ray_cast(&self, origin: DVec3, dir: DVec3, t_max: f64) -> Option<RayHit> {
        if self.tris.is_empty() || !origin.is_finite() || !dir.is_finite() || dir == DVec3::ZERO {
            return None;
        }
        let inv = dir.recip();
        let mut best: Option<(f64, u32)> = None;
        let mut best_t = if t_max.is_nan() { return None } else { t_max };
        let mut stack: Vec<(usize, f64)> = Vec::with_capacity(64);
        if let Some(t0) = slab(&self.boxes[0], origin, inv, best_t) {
            stack.push((0, t0));
        }
        while let Some((node, tn)) = stack.pop() {
            if tn > best_t {
                continue;
            }
            if self.layout.is_leaf(node) {
                let (lo, hi) = self.layout.range(node);
                for s in lo..hi {
                    if let Some(t) = ray_triangle(origin, dir, &self.tris[s])
                        && t <= best_t
                    {
                        let id = self.tri_id[s];
                        let better = match best {
                            None => true,
                            Some((bt, bid)) => t < bt || (t == bt && id < bid),
                        };
                        if better {
                            best = Some((t, id));
                            best_t = t;
                        }
                    }
                }
            } else {
                let (l, r) = (2 * node + 1, 2 * node + 2);
                let tl = slab(&self.boxes[l], origin, inv, best_t);
                let tr = slab(&self.boxes[r], origin, inv, best_t);
                match (tl, tr) {
                    (Some(a), Some(b)) => {
                        if a <= b {
                            stack.push((r, b));
                            stack.push((l, a));
                        } else {
                            stack.push((l, a));
                            stack.push((r, b));
                        }
                    }
                    (Some(a), None) => stack.push((l, a)),
                    (None, Some(b)) => stack.push((r, b)),
                    (None, None) => {}
                }
            }
        }
        best.map(|(t, id)| RayHit {
            t,
            point: origin + dir * t,
            triangle: id as usize,
            face: self.face_of[id as usize] as usize,
            normal: self.triangle_normal(id as usize),
        })
    }
}

/// Entry parameter of the ray into `b` if it enters before `t_max`.
fn slab(b: &Aabb, o: DVec3, inv: DVec3, t_max: f64) -> Option<f64> {
    let t1 = (b.min - o) * inv;
    let t2 = (b.max - o) * inv;
    // NaN (0·∞ on a slab face) is treated as "inside" along that axis.
    let lo = t1.min(t2);
    let hi = t1.max(t2);
    let mut tn: f64 = 0.0;
    let mut tf = t_max;
    for k in 0..3 {
        if !lo[k].is_nan() {
            tn = tn.max(lo[k]);
        }
        if !hi[k].is_nan() {
            tf = tf.min(hi[k]);
        }
    }
    (tn <= tf).then_some(tn)
}

/// Möller–Trumbore ray/triangle intersection parameter (t ≥ 0), either winding.
fn ray_triangle(o: DVec3, d: DVec3, t: &[DVec3; 3]) -> Option<f64> {
    let e1 = t[1] - t[0];
    let e2 = t[2] - t[0];
    let pv = d.cross(e2);
    let det = e1.dot(pv);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let inv = 1.0 / det;
    let tv = o - t[0];
    let u = tv.dot(pv) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let qv = tv.cross(e1);
    let v = d.dot(qv) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let tt = e2.dot(qv) * inv;
    (tt >= 0.0).then_some(tt)
}
