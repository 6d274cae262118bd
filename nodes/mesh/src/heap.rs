//! The collapse queue of Decimate and of QuadRemesh's working remesh: a monotone radix heap. The queue of a million-triangle mesh sees millions
//! of pushes and pops of 16-byte entries; a 4-ary heap (itself faster than
//! `std::collections::BinaryHeap`) spent 25 % of a 1.5 M-triangle decimation in its sift-downs,
//! one cache miss per level. Collapse costs only grow as quadrics accumulate, except for the
//! edges a collapse has just made cheaper, which an exact heap would pop next anyway, so a
//! monotone queue pops the same minima (see [`RadixHeap`]): the decimation of the 1.5 M-triangle
//! statue to 10 % took 2.6 s instead of 4.0 s, with the same distances to the input.

/// An item with a 64-bit priority for [`RadixHeap`].
pub(crate) trait RadixKey: Copy {
    /// The priority; smaller pops first.
    fn key(&self) -> u64;
}

/// Monotone radix heap (Ahuja, Mehlhorn, Orlin and Tarjan 1990): items live in 65 buckets by
/// the highest bit in which their key differs from the last popped key, so a push is a `Vec`
/// push and each item moves down at most once per bit before it pops — sequential memory
/// traffic instead of the dozen cache misses per pop of a 4-ary heap over millions of entries.
///
/// It is monotone: an item pushed with a key at or below the last popped key (a collapse can
/// lower a neighbouring edge's cost) goes to the front bucket and pops before anything with a
/// larger key, as it would from an exact heap, where it would be the minimum; among such items
/// the order is last in, first out. Everything is deterministic.
pub(crate) struct RadixHeap<T> {
    buckets: Vec<Vec<T>>,
    last: u64,
    len: usize,
}

impl<T: RadixKey> RadixHeap<T> {
    pub(crate) fn from_vec(items: Vec<T>) -> Self {
        Self::from_parts(vec![items])
    }

    /// The heap of the items of `parts`, taken in order (as [`RadixHeap::from_vec`] of their
    /// concatenation, without building it).
    pub(crate) fn from_parts(parts: Vec<Vec<T>>) -> Self {
        let mut h = Self {
            buckets: (0..65).map(|_| Vec::new()).collect(),
            last: 0,
            len: parts.iter().map(Vec::len).sum(),
        };
        h.distribute(&parts);
        h
    }

    /// Puts `items` in their buckets. A bucket that receives many is grown once to its exact
    /// size: a queue of ten million entries must not double its buffers (that took the
    /// 10 M-triangle decimation from 2.0 to 3.4 GB); small ones grow as usual.
    fn distribute(&mut self, parts: &[Vec<T>]) {
        let mut counts = [0usize; 65];
        for x in parts.iter().flatten() {
            counts[self.bucket(x.key())] += 1;
        }
        for (b, &c) in self.buckets.iter_mut().zip(counts.iter()) {
            if c >= 1 << 12 {
                b.reserve_exact(c);
            }
        }
        for &x in parts.iter().flatten() {
            let b = self.bucket(x.key());
            self.buckets[b].push(x);
        }
    }

    pub(crate) fn len(&self) -> usize {
        self.len
    }

    /// Every queued item, in no particular order.
    pub(crate) fn iter(&self) -> impl Iterator<Item = &T> {
        self.buckets.iter().flatten()
    }

    fn bucket(&self, key: u64) -> usize {
        if key <= self.last {
            0
        } else {
            64 - (key ^ self.last).leading_zeros() as usize
        }
    }

    pub(crate) fn push(&mut self, item: T) {
        let b = self.bucket(item.key());
        self.buckets[b].push(item);
        self.len += 1;
    }

    /// Removes and returns an item with the smallest key (see the type's docs for the order
    /// among items pushed below the last popped key).
    pub(crate) fn pop(&mut self) -> Option<T> {
        if self.buckets[0].is_empty() {
            let i = (1..65).find(|&i| !self.buckets[i].is_empty())?;
            let mut items = std::mem::take(&mut self.buckets[i]);
            self.last = items.iter().map(RadixKey::key).min().unwrap_or(self.last);
            self.distribute(std::slice::from_ref(&items));
            // A small buffer is reused; a large one is freed, so memory follows the live entries
            // rather than the largest bucket ever held.
            if items.capacity() <= 1 << 16 {
                items.clear();
                self.buckets[i] = items;
            }
        }
        let x = self.buckets[0].pop()?;
        self.len -= 1;
        Some(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;

    impl RadixKey for u64 {
        fn key(&self) -> u64 {
            *self
        }
    }

    proptest! {
        /// Pushes at or above the last popped key (what a monotone queue is for): the pops are
        /// an exact heap's.
        #[test]
        fn pops_like_an_exact_heap(init in proptest::collection::vec(0u64..1000, 0..200),
                                   ops in proptest::collection::vec((0u64..1000, any::<bool>()), 0..300)) {
            let mut ours = RadixHeap::from_vec(init.clone());
            let mut reference: BinaryHeap<Reverse<u64>> = init.into_iter().map(Reverse).collect();
            let mut last = 0;
            for (x, pop) in ops {
                if pop {
                    let got = ours.pop();
                    prop_assert_eq!(got, reference.pop().map(|r| r.0));
                    last = got.unwrap_or(last);
                } else {
                    ours.push(last + x);
                    reference.push(Reverse(last + x));
                }
                prop_assert_eq!(ours.len(), reference.len());
            }
            while let Some(r) = reference.pop() {
                prop_assert_eq!(ours.pop(), Some(r.0));
            }
            prop_assert_eq!(ours.pop(), None);
        }
    }

    #[test]
    fn a_key_below_the_last_pops_next() {
        let mut h = RadixHeap::from_vec(vec![5u64, 9, 7]);
        assert_eq!(h.pop(), Some(5));
        h.push(2);
        h.push(6);
        assert_eq!(h.pop(), Some(2));
        assert_eq!(h.pop(), Some(6));
        assert_eq!(h.pop(), Some(7));
        assert_eq!(h.pop(), Some(9));
        assert_eq!(h.pop(), None);
    }
}
