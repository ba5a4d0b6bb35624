//! The bounded per-session frame queue with the explicit drop policy: when full, the oldest
//! queued frame is evicted (queued frames have not been through SLAM yet, so none of them is
//! a keyframe) and handed back so its sender gets `ACK_DROPPED`.

use std::collections::VecDeque;
use std::sync::{Condvar, Mutex, MutexGuard};

/// A multi-producer, single-consumer queue; the consumer is a plain thread.
pub struct DropOldestQueue<T> {
    inner: Mutex<Inner<T>>,
    ready: Condvar,
    /// Signalled when an item leaves or the queue closes (for `push_wait`).
    room: Condvar,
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
            room: Condvar::new(),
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

    /// Enqueues; when full, evicts every second waiting item first, counting back from the
    /// new one (which is kept), so the consumer stays in order with gaps of two instead of one
    /// long jump (the SLAM stage's policy: tracking survives small gaps, a jump to the newest
    /// loses it).
    /// Returns the evicted items, oldest first, or the item itself when closed.
    pub fn push_thinning(&self, item: T) -> Result<Vec<T>, T> {
        let mut g = self.lock();
        if g.closed {
            return Err(item);
        }
        let mut evicted = Vec::new();
        let n = g.items.len();
        if n >= self.cap {
            let kept: VecDeque<T> = g
                .items
                .drain(..)
                .enumerate()
                .filter_map(|(i, it)| {
                    // Odd distances from the new item go.
                    if (n - i) % 2 == 1 {
                        evicted.push(it);
                        None
                    } else {
                        Some(it)
                    }
                })
                .collect();
            g.items = kept;
        }
        g.items.push_back(item);
        drop(g);
        self.ready.notify_one();
        Ok(evicted)
    }

    /// Enqueues, waiting while the queue is full (a replay's lossless hand-over); the item
    /// comes back when the queue is or gets closed.
    pub fn push_wait(&self, item: T) -> Result<(), T> {
        let mut g = self.lock();
        while !g.closed && g.items.len() >= self.cap {
            g = self.room.wait(g).unwrap_or_else(|p| p.into_inner());
        }
        if g.closed {
            return Err(item);
        }
        g.items.push_back(item);
        drop(g);
        self.ready.notify_one();
        Ok(())
    }

    /// Blocks until an item is there; `None` once closed and drained.
    pub fn pop(&self) -> Option<T> {
        let mut g = self.lock();
        loop {
            if let Some(it) = g.items.pop_front() {
                drop(g);
                self.room.notify_one();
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
        self.room.notify_all();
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
    fn thinning_push_halves_a_full_queue_and_keeps_order() {
        let q = DropOldestQueue::new(4);
        for i in 1..=4 {
            assert_eq!(q.push_thinning(i), Ok(vec![]));
        }
        assert_eq!(q.push_thinning(5), Ok(vec![2, 4]));
        assert_eq!(q.len(), 3);
        assert_eq!(q.pop(), Some(1));
        for i in 6..=7 {
            assert_eq!(q.push_thinning(i), Ok(vec![]));
        }
        // [3, 5, 6, 7] is full: 8 keeps 6 and 3 (even distances back from it).
        assert_eq!(q.push_thinning(8), Ok(vec![5, 7]));
        let order: Vec<_> =
            std::iter::from_fn(|| (!q.is_empty()).then(|| q.pop()).flatten()).collect();
        assert_eq!(order, vec![3, 6, 8], "in order, the newest kept");
        q.close();
        assert_eq!(q.push_thinning(9), Err(9));
    }

    #[test]
    fn waiting_push_waits_for_room_and_gives_up_on_close() {
        let q = Arc::new(DropOldestQueue::new(1));
        assert_eq!(q.push_wait(1), Ok(()));
        let c = Arc::clone(&q);
        let producer = std::thread::spawn(move || c.push_wait(2));
        std::thread::sleep(std::time::Duration::from_millis(20));
        assert_eq!(q.len(), 1, "the second push waits while the queue is full");
        assert_eq!(q.pop(), Some(1));
        assert_eq!(producer.join().expect("thread"), Ok(()));
        assert_eq!(q.pop(), Some(2));
        let c = Arc::clone(&q);
        q.push_wait(3).expect("room");
        let producer = std::thread::spawn(move || c.push_wait(4));
        std::thread::sleep(std::time::Duration::from_millis(20));
        q.close();
        assert_eq!(producer.join().expect("thread"), Err(4));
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
