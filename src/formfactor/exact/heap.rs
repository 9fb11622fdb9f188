//! The indexed priority queue of the kinetic sweep: the next swap of each
//! pair of neighbours.

/// Children per node of [`IndexedHeap`].
const ARITY: usize = 4;

/// A 4-ary min-heap of at most one key per slot, with key updates; keys are
/// stored inline with their slot for locality.
pub(super) struct IndexedHeap {
    heap: Vec<(f64, u32)>,
    /// Position of each slot in `heap`, or `u32::MAX` if absent.
    pos: Vec<u32>,
}

impl IndexedHeap {
    pub(super) fn new(slots: usize) -> Self {
        Self {
            heap: Vec::with_capacity(slots),
            pos: vec![u32::MAX; slots],
        }
    }

    pub(super) fn peek(&self) -> Option<(usize, f64)> {
        self.heap.first().map(|&(k, s)| (s as usize, k))
    }

    #[inline]
    fn less(a: (f64, u32), b: (f64, u32)) -> bool {
        a.0 < b.0 || (a.0 == b.0 && a.1 < b.1)
    }

    fn up(&mut self, mut i: usize) {
        let item = self.heap[i];
        while i > 0 {
            let p = (i - 1) / ARITY;
            let parent = self.heap[p];
            if Self::less(item, parent) {
                self.heap[i] = parent;
                self.pos[parent.1 as usize] = i as u32;
                i = p;
            } else {
                break;
            }
        }
        self.heap[i] = item;
        self.pos[item.1 as usize] = i as u32;
    }

    fn down(&mut self, mut i: usize) {
        let item = self.heap[i];
        let n = self.heap.len();
        loop {
            let first = ARITY * i + 1;
            if first >= n {
                break;
            }
            let mut c = first;
            for k in first + 1..(first + ARITY).min(n) {
                if Self::less(self.heap[k], self.heap[c]) {
                    c = k;
                }
            }
            let child = self.heap[c];
            if Self::less(child, item) {
                self.heap[i] = child;
                self.pos[child.1 as usize] = i as u32;
                i = c;
            } else {
                break;
            }
        }
        self.heap[i] = item;
        self.pos[item.1 as usize] = i as u32;
    }

    pub(super) fn set(&mut self, slot: usize, key: f64) {
        let p = self.pos[slot];
        if p == u32::MAX {
            self.heap.push((key, slot as u32));
            let i = self.heap.len() - 1;
            self.up(i);
        } else {
            let p = p as usize;
            let old = self.heap[p].0;
            self.heap[p].0 = key;
            if key < old {
                self.up(p);
            } else {
                self.down(p);
            }
        }
    }

    pub(super) fn remove(&mut self, slot: usize) {
        let p = self.pos[slot];
        if p == u32::MAX {
            return;
        }
        let p = p as usize;
        self.pos[slot] = u32::MAX;
        let last = self
            .heap
            .pop()
            .expect("a present slot implies a non-empty heap");
        if p < self.heap.len() {
            self.heap[p] = last;
            self.pos[last.1 as usize] = p as u32;
            self.up(p);
            let q = self.pos[last.1 as usize] as usize;
            self.down(q);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heap_orders_and_updates() {
        let mut h = IndexedHeap::new(5);
        for (s, k) in [(0, 3.0), (1, 1.0), (2, 4.0), (3, 0.5), (4, 2.0)] {
            h.set(s, k);
        }
        h.set(2, 0.1);
        h.remove(3);
        let mut got = Vec::new();
        while let Some((s, k)) = h.peek() {
            got.push((s, k));
            h.remove(s);
        }
        assert_eq!(got, vec![(2, 0.1), (1, 1.0), (4, 2.0), (0, 3.0)]);
    }
}
