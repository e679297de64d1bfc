//! A monotone priority queue for searches whose key increments come from a small fixed set.
//!
//! In Dijkstra and in A* with a consistent heuristic, a key is pushed right after its parent
//! was popped, as `parent key + δ`, and popped keys never decrease. On an 8-connected grid with
//! two step costs, δ takes only a handful of values (the two costs for Dijkstra; a few octile
//! differences for A*). Keeping one FIFO per δ makes every FIFO sorted, so the smallest key is
//! the smallest FIFO head: push and pop are O(number of distinct δ), i.e. O(1), with no heap at
//! all. This is exact (not an approximation of Dijkstra) and deterministic: among equal keys the
//! FIFO with the smaller δ, then the earlier push, comes first.

use std::collections::VecDeque;

#[derive(Debug, Clone, Default)]
pub(crate) struct MonotoneQueue {
    /// (δ, FIFO of (key, value)), in order of first use.
    queues: Vec<(u32, VecDeque<(u32, u32)>)>,
    last: u32,
    len: usize,
}

impl MonotoneQueue {
    pub(crate) fn clear(&mut self) {
        // The FIFOs go too: a reused queue would otherwise keep one per δ ever seen (every
        // search's first push has its own δ), and pops scan them all. Which FIFO an item joins
        // and the order of the FIFOs depend on δ alone, so this changes no pop.
        self.queues.clear();
        self.last = 0;
        self.len = 0;
    }

    /// Pushes `value` with priority `key`; `key` must be at least the last popped key, and all
    /// pushes between two pops must be relative to the same (last popped) key.
    #[inline]
    pub(crate) fn push(&mut self, key: u32, value: u32) {
        debug_assert!(key >= self.last, "keys must be monotone");
        let delta = key - self.last;
        self.len += 1;
        for (d, q) in &mut self.queues {
            if *d == delta {
                q.push_back((key, value));
                return;
            }
        }
        let mut q = VecDeque::new();
        q.push_back((key, value));
        self.queues.push((delta, q));
        // Keep queues ordered by δ so ties resolve the same way however they were created.
        self.queues.sort_by_key(|(d, _)| *d);
    }

    /// The smallest key, without popping it.
    #[inline]
    pub(crate) fn peek_key(&self) -> Option<u32> {
        self.queues
            .iter()
            .filter_map(|(_, q)| q.front().map(|&(k, _)| k))
            .min()
    }

    /// Pops an item of the smallest key if that key is at most `until` (one scan).
    #[inline]
    pub(crate) fn pop_at_most(&mut self, until: u32) -> Option<(u32, u32)> {
        if self.len == 0 {
            return None;
        }
        let mut best: Option<(usize, u32)> = None;
        for (i, (_, q)) in self.queues.iter().enumerate() {
            if let Some(&(k, _)) = q.front()
                && best.is_none_or(|(_, bk)| k < bk)
            {
                best = Some((i, k));
            }
        }
        let (i, k) = best?;
        if k > until {
            return None;
        }
        self.last = k;
        self.len -= 1;
        self.queues[i].1.pop_front()
    }

    /// Pops an item of the smallest key.
    #[inline]
    pub(crate) fn pop(&mut self) -> Option<(u32, u32)> {
        if self.len == 0 {
            return None;
        }
        let mut best: Option<(usize, u32)> = None;
        for (i, (_, q)) in self.queues.iter().enumerate() {
            if let Some(&(k, _)) = q.front()
                && best.is_none_or(|(_, bk)| k < bk)
            {
                best = Some((i, k));
            }
        }
        let (i, k) = best?;
        self.last = k;
        self.len -= 1;
        self.queues[i].1.pop_front()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dijkstra_like_use_pops_in_key_order() {
        // Simulate a search: pop, then push children at key + one of a few deltas.
        let mut q = MonotoneQueue::default();
        q.push(0, 0);
        let deltas = [10_000u32, 14_142, 0, 20_000];
        let mut popped = Vec::new();
        let mut n = 1u32;
        while let Some((k, v)) = q.pop() {
            popped.push(k);
            if n < 2000 {
                for (j, d) in deltas.iter().enumerate() {
                    if !(v as usize + j).is_multiple_of(3) {
                        q.push(k + d, n);
                        n += 1;
                    }
                }
            }
        }
        assert!(popped.windows(2).all(|w| w[0] <= w[1]));
        assert_eq!(popped.len() as u32, n);
    }
}
