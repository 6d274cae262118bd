//! Exact k-nearest-neighbour and radius queries over f64 points: a balanced median-split k-d
//! tree (implicit layout, leaf boxes) that is exact with any number of duplicate coordinates and
//! breaks distance ties by point index, so results never depend on build order or thread count.

use super::implicit::{Layout, cmp_dist, node_boxes, partition};
use crate::Aabb;
use glam::DVec3;
use std::collections::BinaryHeap;

/// Points per leaf.
const LEAF: usize = 12;

/// Exact nearest-neighbour index over a point set.
///
/// Non-finite points are left out of the index (they are never returned).
#[derive(Debug, Clone)]
pub struct PointIndex {
    layout: Layout,
    points: Vec<DVec3>,
    ids: Vec<usize>,
    boxes: Vec<Aabb>,
}

/// Heap entry ordered by (squared distance, index).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Cand(usize, f64);
impl Eq for Cand {}
impl PartialOrd for Cand {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Cand {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        cmp_dist(&(self.0, self.1), &(o.0, o.1))
    }
}

impl PointIndex {
    /// Builds the index (in parallel for large inputs; the tree is the same for any thread count).
    pub fn new(points: &[DVec3]) -> Self {
        let mut items: Vec<(DVec3, usize)> = points
            .iter()
            .enumerate()
            .filter(|(_, p)| p.is_finite())
            .map(|(i, p)| (*p, i))
            .collect();
        let layout = Layout::new(items.len(), LEAF);
        partition(&mut items, layout, &|it: &(DVec3, usize)| it.0, &|it| it.1);
        let points: Vec<DVec3> = items.iter().map(|it| it.0).collect();
        let ids: Vec<usize> = items.iter().map(|it| it.1).collect();
        let boxes = node_boxes(layout, &|lo, hi| Aabb::from_points(&points[lo..hi]));
        Self {
            layout,
            points,
            ids,
            boxes,
        }
    }

    /// Number of indexed (finite) points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True when no point is indexed.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The nearest point to `q`: `(index, squared distance)`; the smallest index on ties.
    pub fn nearest(&self, q: DVec3) -> Option<(usize, f64)> {
        self.knn(q, 1).into_iter().next()
    }

    /// The `k` nearest points to `q` as `(index, squared distance)`, sorted by distance and then
    /// by index. Fewer than `k` when the index holds fewer points.
    pub fn knn(&self, q: DVec3, k: usize) -> Vec<(usize, f64)> {
        let mut out = Vec::new();
        self.knn_into(q, k, &mut out);
        out
    }

    /// Like [`PointIndex::knn`], writing into `out` (cleared first) to reuse its allocation.
    pub fn knn_into(&self, q: DVec3, k: usize, out: &mut Vec<(usize, f64)>) {
        out.clear();
        if k == 0 || self.points.is_empty() || !q.is_finite() {
            return;
        }
        let mut heap: BinaryHeap<Cand> = BinaryHeap::with_capacity(k + 1);
        let mut stack: Vec<(usize, f64)> = Vec::with_capacity(64);
        stack.push((0, self.boxes[0].distance_squared(q)));
        while let Some((node, lb)) = stack.pop() {
            if heap.len() == k && heap.peek().is_some_and(|w| lb > w.1) {
                continue;
            }
            if self.layout.is_leaf(node) {
                let (lo, hi) = self.layout.range(node);
                for (p, &id) in self.points[lo..hi].iter().zip(&self.ids[lo..hi]) {
                    let c = Cand(id, p.distance_squared(q));
                    if heap.len() < k {
                        heap.push(c);
                    } else if heap.peek().is_some_and(|w| c < *w) {
                        heap.pop();
                        heap.push(c);
                    }
                }
            } else {
                let (a, b) = (2 * node + 1, 2 * node + 2);
                let (da, db) = (
                    self.boxes[a].distance_squared(q),
                    self.boxes[b].distance_squared(q),
                );
                if da <= db {
                    stack.push((b, db));
                    stack.push((a, da));
                } else {
                    stack.push((a, da));
                    stack.push((b, db));
                }
            }
        }
        out.extend(heap.into_sorted_vec().into_iter().map(|c| (c.0, c.1)));
    }

    /// All points within distance `r` of `q` (inclusive), sorted by distance and then by index.
    pub fn within_radius(&self, q: DVec3, r: f64) -> Vec<(usize, f64)> {
        let mut out = Vec::new();
        if self.points.is_empty() || !q.is_finite() || r.is_nan() || r < 0.0 {
            return out;
        }
        let r2 = r * r;
        let mut stack = vec![0usize];
        while let Some(node) = stack.pop() {
            if self.boxes[node].distance_squared(q) > r2 {
                continue;
            }
            if self.layout.is_leaf(node) {
                let (lo, hi) = self.layout.range(node);
                for (p, &id) in self.points[lo..hi].iter().zip(&self.ids[lo..hi]) {
                    let d = p.distance_squared(q);
                    if d <= r2 {
                        out.push((id, d));
                    }
                }
            } else {
                stack.push(2 * node + 2);
                stack.push(2 * node + 1);
            }
        }
        out.sort_by(cmp_dist);
        out
    }
}
