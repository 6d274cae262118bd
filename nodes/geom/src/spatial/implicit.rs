//! Balanced implicit binary trees shared by the k-d tree and the BVH: node `i` has children
//! `2i+1`, `2i+2`; the leaves at depth `D` split the item range evenly, so the layout depends only
//! on the item count and the partition only on the items (never on the thread count).

use crate::Aabb;
use glam::DVec3;
use std::cmp::Ordering;

/// Shape of a complete implicit tree over `n` items.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Layout {
    /// Number of items.
    pub n: usize,
    /// Depth of the leaves (root is depth 0).
    pub depth: u32,
}

impl Layout {
    /// Smallest depth whose leaves hold at most `leaf` items.
    pub fn new(n: usize, leaf: usize) -> Self {
        let leaf = leaf.max(1);
        let mut depth = 0u32;
        while depth < 40 && n.div_ceil(1usize << depth) > leaf {
            depth += 1;
        }
        Self { n, depth }
    }
    /// Total number of nodes.
    pub fn node_count(&self) -> usize {
        (1usize << (self.depth + 1)) - 1
    }
    /// Index of the first leaf.
    pub fn first_leaf(&self) -> usize {
        (1usize << self.depth) - 1
    }
    /// Item range of the node at `level`, position `j` within that level.
    fn range_at(&self, level: u32, j: usize) -> (usize, usize) {
        let n = self.n as u128;
        let lo = ((j as u128 * n) >> level) as usize;
        let hi = (((j as u128 + 1) * n) >> level) as usize;
        (lo, hi)
    }
    /// Item range of node `node`.
    pub fn range(&self, node: usize) -> (usize, usize) {
        let level = usize::BITS - 1 - (node + 1).leading_zeros();
        let j = node + 1 - (1usize << level);
        self.range_at(level, j)
    }
    /// True when `node` is a leaf.
    pub fn is_leaf(&self, node: usize) -> bool {
        node >= self.first_leaf()
    }
}

/// Reorders `items` so that every node's range holds the items on its side of a median split
/// along the widest axis of the node's key box. Keys tie-break on `tie` so the result is a pure
/// function of the item set.
pub(crate) fn partition<T: Send>(
    items: &mut [T],
    layout: Layout,
    key: &(impl Fn(&T) -> DVec3 + Sync),
    tie: &(impl Fn(&T) -> usize + Sync),
) {
    fn rec<T: Send>(
        items: &mut [T],
        layout: Layout,
        level: u32,
        j: usize,
        key: &(impl Fn(&T) -> DVec3 + Sync),
        tie: &(impl Fn(&T) -> usize + Sync),
    ) {
        if level >= layout.depth || items.len() < 2 {
            return;
        }
        let (lo, _) = layout.range_at(level, j);
        let (_, mid) = layout.range_at(level + 1, 2 * j);
        let k = mid.saturating_sub(lo).min(items.len() - 1);
        let mut b = Aabb::empty();
        for it in items.iter() {
            b.grow(key(it));
        }
        let s = b.size();
        let axis = if s.x >= s.y && s.x >= s.z {
            0
        } else if s.y >= s.z {
            1
        } else {
            2
        };
        items.select_nth_unstable_by(k, |a, c| {
            key(a)[axis]
                .total_cmp(&key(c)[axis])
                .then_with(|| tie(a).cmp(&tie(c)))
        });
        let (left, right) = items.split_at_mut(k);
        if left.len() + right.len() > 8192 {
            rayon::join(
                || rec(left, layout, level + 1, 2 * j, key, tie),
                || rec(right, layout, level + 1, 2 * j + 1, key, tie),
            );
        } else {
            rec(left, layout, level + 1, 2 * j, key, tie);
            rec(right, layout, level + 1, 2 * j + 1, key, tie);
        }
    }
    rec(items, layout, 0, 0, key, tie);
}

/// Node boxes, leaves from `leaf_box(lo, hi)`, inner nodes as unions of their children.
pub(crate) fn node_boxes(
    layout: Layout,
    leaf_box: &(impl Fn(usize, usize) -> Aabb + Sync),
) -> Vec<Aabb> {
    use rayon::prelude::*;
    let count = layout.node_count();
    let first = layout.first_leaf();
    let mut boxes = vec![Aabb::empty(); count];
    boxes[first..]
        .par_iter_mut()
        .enumerate()
        .with_min_len(1024)
        .for_each(|(i, b)| {
            let (lo, hi) = layout.range(first + i);
            *b = leaf_box(lo, hi);
        });
    for node in (0..first).rev() {
        boxes[node] = boxes[2 * node + 1].union(&boxes[2 * node + 2]);
    }
    boxes
}

/// Total order on `(squared distance, index)` pairs used for deterministic tie-breaking.
pub(crate) fn cmp_dist(a: &(usize, f64), b: &(usize, f64)) -> Ordering {
    a.1.total_cmp(&b.1).then(a.0.cmp(&b.0))
}
