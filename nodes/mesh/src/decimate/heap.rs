//! A 4-ary min-heap for the collapse queue. The queue of a million-triangle mesh holds millions of
//! 16-byte entries; with four children per node a node's children are 64 contiguous bytes and
//! the tree is half as deep, so a pop touches fewer cache lines than
//! `std::collections::BinaryHeap` (which measured 39 % of a 1.5 M-triangle decimation; this heap
//! 25 %). Entries
//! are totally ordered, so the pop order — and the decimation — is the same as with any other
//! exact min-heap.

/// Min-heap with four children per node.
pub(crate) struct QuadHeap<T> {
    items: Vec<T>,
}

impl<T: Ord + Copy> QuadHeap<T> {
    /// Heapifies `items` in O(n).
    pub(crate) fn from_vec(items: Vec<T>) -> Self {
        let mut h = Self { items };
        let n = h.items.len();
        if n > 1 {
            for i in (0..=(n - 2) / 4).rev() {
                h.sift_down(i);
            }
        }
        h
    }

    pub(crate) fn len(&self) -> usize {
        self.items.len()
    }

    pub(crate) fn push(&mut self, item: T) {
        let mut i = self.items.len();
        self.items.push(item);
        while i > 0 {
            let parent = (i - 1) / 4;
            if self.items[parent] <= item {
                break;
            }
            self.items[i] = self.items[parent];
            i = parent;
        }
        self.items[i] = item;
    }

    /// Removes and returns the smallest item.
    pub(crate) fn pop(&mut self) -> Option<T> {
        let last = self.items.pop()?;
        if self.items.is_empty() {
            return Some(last);
        }
        let top = self.items[0];
        self.items[0] = last;
        self.sift_down(0);
        Some(top)
    }

    fn sift_down(&mut self, mut i: usize) {
        let n = self.items.len();
        let item = self.items[i];
        loop {
            let first = 4 * i + 1;
            if first >= n {
                break;
            }
            let end = (first + 4).min(n);
            let mut best = first;
            for c in first + 1..end {
                if self.items[c] < self.items[best] {
                    best = c;
                }
            }
            if self.items[best] >= item {
                break;
            }
            self.items[i] = self.items[best];
            i = best;
        }
        self.items[i] = item;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;

    proptest! {
        #[test]
        fn pops_like_the_standard_heap(init in proptest::collection::vec(0u32..1000, 0..200),
                                       ops in proptest::collection::vec((0u32..1000, any::<bool>()), 0..300)) {
            let mut ours = QuadHeap::from_vec(init.clone());
            let mut reference: BinaryHeap<Reverse<u32>> = init.into_iter().map(Reverse).collect();
            for (x, pop) in ops {
                if pop {
                    prop_assert_eq!(ours.pop(), reference.pop().map(|r| r.0));
                } else {
                    ours.push(x);
                    reference.push(Reverse(x));
                }
                prop_assert_eq!(ours.len(), reference.len());
            }
            while let Some(r) = reference.pop() {
                prop_assert_eq!(ours.pop(), Some(r.0));
            }
            prop_assert_eq!(ours.pop(), None);
        }
    }
}
