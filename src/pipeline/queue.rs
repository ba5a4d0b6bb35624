//! The bounded per-session frame queue with the explicit drop policy: when full, the oldest
//! queued frame is evicted (queued frames have not been through SLAM yet, so none of them is
//! a keyframe) and handed back so its sender gets `ACK_DROPPED`.

use std::collections::VecDeque;
use std::sync::{Condvar, Mutex, MutexGuard};

/// A multi-producer, single-consumer queue; the consumer is a plain thread.
pub struct DropOldestQueue<T> {
    inner: Mutex<Inner<T>>,
    ready: Condvar,
    cap: usize,
}

struct Inner<T> {
    items: VecDeque<T>,
    closed: bool,
}

/// Why a push did not simply enqueue.
#[derive(Debug, PartialEq)]
pub enum Push<T> {
    /// Queued, nothing evicted.
    Queued,
    /// Queued; this older item was evicted to make room.
    Evicted(T),
    /// The queue is closed; the item comes back.
    Closed(T),
}

impl<T> DropOldestQueue<T> {
    /// A queue holding at most `cap` items (at least 1).
    pub fn new(cap: usize) -> Self {
        Self {
            inner: Mutex::new(Inner {
                items: VecDeque::with_capacity(cap.max(1)),
                closed: false,
            }),
            ready: Condvar::new(),
            cap: cap.max(1),
        }
    }

    fn lock(&self) -> MutexGuard<'_, Inner<T>> {
        // A panic while holding the lock cannot leave the VecDeque inconsistent.
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Enqueues, evicting the oldest item when full. Never blocks the producer.
    pub fn push(&self, item: T) -> Push<T> {
        let mut g = self.lock();
        if g.closed {
            return Push::Closed(item);
        }
        let evicted = if g.items.len() >= self.cap {
            g.items.pop_front()
        } else {
            None
        };
        g.items.push_back(item);
        drop(g);
        self.ready.notify_one();
        evicted.map_or(Push::Queued, Push::Evicted)
    }

    /// Blocks until an item is there; `None` once closed and drained.
    pub fn pop(&self) -> Option<T> {
        let mut g = self.lock();
        loop {
            if let Some(it) = g.items.pop_front() {
                return Some(it);
            }
            if g.closed {
                return None;
            }
            g = self.ready.wait(g).unwrap_or_else(|p| p.into_inner());
        }
    }

    /// Refuses further pushes; queued items are still popped.
    pub fn close(&self) {
        self.lock().closed = true;
        self.ready.notify_all();
    }

    /// The most items it holds.
    pub fn capacity(&self) -> usize {
        self.cap
    }

    /// Items waiting now.
    pub fn len(&self) -> usize {
        self.lock().items.len()
    }

    /// True when nothing waits.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    #[test]
    fn full_queue_evicts_the_oldest_and_keeps_order() {
        let q = DropOldestQueue::new(2);
        assert_eq!(q.push(1), Push::Queued);
        assert_eq!(q.push(2), Push::Queued);
        assert_eq!(q.push(3), Push::Evicted(1));
        assert_eq!(q.len(), 2);
        assert_eq!(q.pop(), Some(2));
        assert_eq!(q.pop(), Some(3));
    }

    #[test]
    fn close_drains_then_ends_and_refuses_new_items() {
        let q = Arc::new(DropOldestQueue::new(4));
        q.push(7);
        let c = Arc::clone(&q);
        let consumer = std::thread::spawn(move || {
            let mut got = vec![];
            while let Some(v) = c.pop() {
                got.push(v);
            }
            got
        });
        q.push(8);
        q.close();
        assert_eq!(q.push(9), Push::Closed(9));
        assert_eq!(consumer.join().expect("thread"), vec![7, 8]);
    }
}
