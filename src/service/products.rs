//! Derived products of a session (the map's PLY, PCD, occupancy grid) built at most once per
//! state of what they are built from: concurrent requests for the same state share one build,
//! and a new state (a new map version, more keyframes) replaces the old one.

use std::collections::HashMap;
use std::future::Future;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use tokio::sync::OnceCell;

/// Sessions whose newest products are kept in memory; beyond it the oldest entry goes.
pub const PRODUCT_SESSIONS: usize = 16;

/// What a product is built from: (map version, keyframes stored).
pub type ProductKey = (u64, u64);

type Cell<T> = Arc<OnceCell<Arc<T>>>;

struct Entry<T> {
    key: ProductKey,
    cell: Cell<T>,
    /// Insertion order, for eviction.
    order: u64,
}

/// A single-flight cache of one product per session.
pub struct ProductCache<T> {
    entries: Mutex<HashMap<String, Entry<T>>>,
    next: AtomicU64,
    builds: AtomicU64,
}

impl<T> std::fmt::Debug for ProductCache<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ProductCache")
            .field("builds", &self.builds.load(Ordering::Relaxed))
            .finish_non_exhaustive()
    }
}

impl<T> Default for ProductCache<T> {
    fn default() -> Self {
        Self {
            entries: Mutex::new(HashMap::new()),
            next: AtomicU64::new(0),
            builds: AtomicU64::new(0),
        }
    }
}

impl<T: Send + Sync + 'static> ProductCache<T> {
    fn lock(&self) -> MutexGuard<'_, HashMap<String, Entry<T>>> {
        self.entries.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The cell of `session` at `key`: the existing one when the key matches, else a new one
    /// that replaces it.
    fn cell(&self, session: &str, key: ProductKey) -> Cell<T> {
        let mut g = self.lock();
        if let Some(e) = g.get(session).filter(|e| e.key == key) {
            return Arc::clone(&e.cell);
        }
        if !g.contains_key(session) && g.len() >= PRODUCT_SESSIONS {
            let oldest = g
                .iter()
                .min_by_key(|(_, e)| e.order)
                .map(|(k, _)| k.clone());
            if let Some(k) = oldest {
                g.remove(&k);
            }
        }
        let cell: Cell<T> = Arc::default();
        let order = self.next.fetch_add(1, Ordering::Relaxed);
        g.insert(
            session.to_owned(),
            Entry {
                key,
                cell: Arc::clone(&cell),
                order,
            },
        );
        cell
    }

    /// The product of `session` at `key`, built by `build` unless it is already there or
    /// being built (then this waits for that build). A failed build is not kept.
    pub async fn get_or_build<F, Fut>(
        &self,
        session: &str,
        key: ProductKey,
        build: F,
    ) -> crate::Result<Arc<T>>
    where
        F: FnOnce() -> Fut,
        Fut: Future<Output = crate::Result<T>>,
    {
        let cell = self.cell(session, key);
        let v = cell
            .get_or_try_init(|| async {
                self.builds.fetch_add(1, Ordering::Relaxed);
                build().await.map(Arc::new)
            })
            .await?;
        Ok(Arc::clone(v))
    }

    /// Builds started so far (for tests and metrics).
    pub fn builds(&self) -> u64 {
        self.builds.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn concurrent_requests_share_one_build_and_a_new_key_rebuilds() {
        let cache: Arc<ProductCache<u64>> = Arc::default();
        let calls = (0..8).map(|_| {
            let c = Arc::clone(&cache);
            tokio::spawn(async move {
                c.get_or_build("s", (1, 3), || async {
                    tokio::time::sleep(Duration::from_millis(50)).await;
                    Ok(42)
                })
                .await
            })
        });
        for r in futures::future::join_all(calls).await {
            assert_eq!(*r.expect("task").expect("built"), 42);
        }
        assert_eq!(cache.builds(), 1);
        let v = cache
            .get_or_build("s", (2, 4), || async { Ok(43) })
            .await
            .expect("built");
        assert_eq!((*v, cache.builds()), (43, 2));
    }

    #[tokio::test]
    async fn a_failed_build_is_retried() {
        let cache: ProductCache<u64> = ProductCache::default();
        let e = cache
            .get_or_build("s", (1, 1), || async {
                Err(crate::Error::NotFound("no keyframes".into()))
            })
            .await;
        assert!(e.is_err());
        let v = cache
            .get_or_build("s", (1, 1), || async { Ok(7) })
            .await
            .expect("built");
        assert_eq!(*v, 7);
    }

    #[tokio::test]
    async fn the_oldest_session_is_evicted() {
        let cache: ProductCache<u64> = ProductCache::default();
        for i in 0..=PRODUCT_SESSIONS as u64 {
            cache
                .get_or_build(&format!("s{i}"), (1, 1), || async move { Ok(i) })
                .await
                .expect("built");
        }
        assert_eq!(cache.lock().len(), PRODUCT_SESSIONS);
        assert!(!cache.lock().contains_key("s0"));
    }
}
