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

    /// Enqueues; when full, evicts every queued item first, so the consumer goes on from the
    /// newest (the SLAM stage's policy: every frame while it keeps up, else the newest).
    /// Returns the evicted items, oldest first, or the item itself when closed.
    pub fn push_restarting(&self, item: T) -> Result<Vec<T>, T> {
        let mut g = self.lock();
        if g.closed {
            return Err(item);
        }
        let evicted = if g.items.len() >= self.cap {
            g.items.drain(..).collect()
        } else {
            Vec::new()
        };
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
    fn restarting_push_goes_on_from_the_newest_when_full() {
        let q = DropOldestQueue::new(3);
        for i in 1..=3 {
            assert_eq!(q.push_restarting(i), Ok(vec![]));
        }
        assert_eq!(q.push_restarting(4), Ok(vec![1, 2, 3]));
        assert_eq!(q.pop(), Some(4));
        q.close();
        assert_eq!(q.push_restarting(5), Err(5));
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
