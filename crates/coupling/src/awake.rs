//! One worker of the rayon pool kept awake through a run of steps.
//!
//! A step of a small cell alternates serial parts (tens of µs) with parallel ones. Between
//! them the other workers fall asleep, and waking one costs tens of µs on a virtual machine:
//! measured on the reference cell, 63 µs a step spent waiting for the second half of the
//! pair sums to start, as long as that half took. [`with_pool_awake`] parks one worker in a
//! loop that runs whatever work the pool has and spins otherwise, so parallel parts start
//! at once. It burns that core while the run is serial; it changes no result (the sums
//! never depend on which thread runs what).

use std::sync::atomic::{AtomicBool, Ordering};

/// Runs `f` with one other worker of the current rayon pool kept awake (see the module
/// documentation). Runs `f` alone outside a pool or in a pool of one thread.
pub fn with_pool_awake<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    if rayon::current_num_threads() < 2 || rayon::current_thread_index().is_none() {
        return f();
    }
    let (started, done) = (AtomicBool::new(false), AtomicBool::new(false));
    /// Lets the spinning worker go however `f` ends (a panic included).
    struct Release<'a>(&'a AtomicBool);
    impl Drop for Release<'_> {
        fn drop(&mut self) {
            self.0.store(true, Ordering::Release);
        }
    }
    rayon::scope(|s| {
        let release = Release(&done);
        s.spawn(|_| {
            started.store(true, Ordering::Release);
            while !done.load(Ordering::Acquire) {
                if rayon::yield_now() != Some(rayon::Yield::Executed) {
                    std::hint::spin_loop();
                }
            }
        });
        // Until another worker has taken the spinner, this thread could pick it up itself
        // while it waits inside `f`, and spin there for ever.
        while !started.load(Ordering::Acquire) {
            std::hint::spin_loop();
        }
        let r = f();
        drop(release);
        r
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rayon::prelude::*;

    #[test]
    fn the_closure_runs_with_its_parallel_work_on_any_pool_and_a_panic_comes_back() {
        assert_eq!(with_pool_awake(|| 7), 7, "outside a pool");
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let sum: u64 = pool.install(|| with_pool_awake(|| (0..10_000u64).into_par_iter().sum()));
            assert_eq!(sum, 49_995_000, "{threads} threads");
        }
        // The spinning worker is let go when the closure panics, so the panic reaches the
        // caller rather than the scope waiting for ever.
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            pool.install(|| with_pool_awake(|| -> u32 { panic!("inside the run") }))
        }));
        assert!(r.is_err());
    }
}
