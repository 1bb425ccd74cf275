//! Pending datagrams of the relay: a min-heap on the due time, bounded in count and
//! bytes. When a bound would be exceeded the new datagram is dropped (and the caller
//! counts it), so the relay's memory stays bounded whatever the traffic.
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Bounded priority queue of `(due_ns, datagram)`; FIFO among equal due times.
#[derive(Debug)]
pub struct PendingQueue {
    heap: BinaryHeap<Reverse<(i64, u64, Vec<u8>)>>,
    seq: u64,
    bytes: usize,
    max_len: usize,
    max_bytes: usize,
}

impl PendingQueue {
    pub fn new(max_len: usize, max_bytes: usize) -> Self {
        PendingQueue {
            heap: BinaryHeap::new(),
            seq: 0,
            bytes: 0,
            max_len,
            max_bytes,
        }
    }

    /// Queue `d` for `due_ns`; `false` (not queued) when a bound would be exceeded.
    pub fn push(&mut self, due_ns: i64, d: Vec<u8>) -> bool {
        if self.heap.len() >= self.max_len || self.bytes + d.len() > self.max_bytes {
            return false;
        }
        self.bytes += d.len();
        self.seq += 1;
        self.heap.push(Reverse((due_ns, self.seq, d)));
        true
    }

    /// Due time of the earliest datagram.
    pub fn next_due(&self) -> Option<i64> {
        self.heap.peek().map(|Reverse((t, _, _))| *t)
    }

    /// Remove the earliest datagram if it is due at `now_ns`.
    pub fn pop_due(&mut self, now_ns: i64) -> Option<Vec<u8>> {
        if self.next_due()? > now_ns {
            return None;
        }
        let Reverse((_, _, d)) = self.heap.pop()?;
        self.bytes -= d.len();
        Some(d)
    }

    pub fn len(&self) -> usize {
        self.heap.len()
    }

    pub fn is_empty(&self) -> bool {
        self.heap.is_empty()
    }

    pub fn bytes(&self) -> usize {
        self.bytes
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orders_by_due_then_fifo_and_bounds() {
        let mut q = PendingQueue::new(3, 100);
        assert!(q.push(30, vec![3]));
        assert!(q.push(10, vec![1]));
        assert!(q.push(10, vec![2]));
        assert!(!q.push(5, vec![0]), "count bound");
        assert_eq!(q.pop_due(9), None);
        assert_eq!(q.pop_due(10), Some(vec![1]));
        assert_eq!(q.pop_due(10), Some(vec![2]));
        assert_eq!(q.pop_due(29), None);
        assert_eq!(q.pop_due(100), Some(vec![3]));
        assert!(q.is_empty());
        let mut q = PendingQueue::new(10, 8);
        assert!(q.push(0, vec![0; 5]));
        assert!(!q.push(0, vec![0; 4]), "byte bound");
        assert_eq!(q.bytes(), 5);
    }
}
