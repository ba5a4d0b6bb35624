//! The calling thread's scheduling priority: the pipeline runs its threads by importance
//! (tracking that needs every frame before a detector that may skip, mapping last).

/// Sets the calling thread's nice level, absolute (Linux: per thread; higher = less CPU under
/// contention). 0 leaves it; a failure (another OS, a sandbox, a process already nicer
/// without the privilege to go back) leaves it too and returns false.
pub fn thread_nice(nice: i32) -> bool {
    if nice == 0 {
        return true;
    }
    set(nice)
}

#[cfg(target_os = "linux")]
fn set(nice: i32) -> bool {
    // SAFETY: gettid and setpriority take plain integers and touch no memory of ours.
    unsafe {
        let tid = libc::gettid();
        libc::setpriority(libc::PRIO_PROCESS, tid as libc::id_t, nice) == 0
    }
}

#[cfg(not(target_os = "linux"))]
fn set(_nice: i32) -> bool {
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    /// This thread's nice level as the kernel reports it.
    fn current() -> i32 {
        // SAFETY: as above.
        unsafe { libc::getpriority(libc::PRIO_PROCESS, libc::gettid() as libc::id_t) }
    }

    #[test]
    fn a_thread_lowers_its_own_priority_only() {
        let main = current();
        let seen = std::thread::spawn(|| {
            assert!(thread_nice(7));
            current()
        })
        .join()
        .expect("thread");
        // An absolute level; a process already nicer than that may not go back without
        // privilege, so the test stands only from a level at or below it.
        if main <= 7 {
            assert_eq!(seen, 7);
        }
        assert_eq!(current(), main, "the spawning thread keeps its level");
    }
}
