//! When floc's work runs on the rayon pool: the size thresholds of its parallel loops, and
//! one worker of the pool kept awake through a run of steps. It lives here, the lowest crate
//! that runs work on the pool, for every crate above (`floc-sph`, `floc-coupling`).
//!
//! **Thresholds.** Below its threshold a loop runs on the calling thread, where handing
//! out the work would cost more than it saves. A threshold compares a size of the system
//! (particles, listed pairs), never the thread count, so the way a loop is split, and with it
//! every sum, is the same on any number of threads.
//!
//! | threshold | counts | runs on the pool from there |
//! |---|---|---|
//! | [`PARALLEL_MIN`] | particles | pair-list builds and rebuild tests, the SPH sums (chunks of rows), boundary extrapolations, the SPH module's per-particle loops |
//! | [`SPLIT_MIN`] | particles | below [`PARALLEL_MIN`]: the small system's two-way splits (pair-list scan, SPH sums, extrapolation), at the same time only with a worker awake |
//! | [`DEM_PARALLEL_MIN`] | listed pairs, sub-stepped primaries | the DEM contact loop (in row chunks), the sub-steps' kicks and drifts |
//!
//! **The worker kept awake.** A step of a small cell alternates short serial parts with
//! parallel ones. Between them the other workers fall asleep, and waking one costs about as
//! long as a small parallel part takes. [`with_pool_awake`] parks one worker in a loop that
//! runs whatever work the pool has and spins otherwise, so parallel parts start at once. It
//! burns that core while the run is serial.
//!
//! The small cell's two-way splits (from [`SPLIT_MIN`] particles) run their parts at the same
//! time only inside it ([`pool_awake`]), one after the other elsewhere: split the same way,
//! they give the same results either way, and without a worker awake the two parts at the
//! same time would wait for the sleeping one.

/// Particle count from which the pair-list builds and rebuild tests, the SPH sums, the
/// boundary extrapolations and the SPH module's per-particle loops run on the rayon pool.
pub const PARALLEL_MIN: usize = 4096;

/// Particle count from which a system below [`PARALLEL_MIN`] splits the pair-list scan, the
/// SPH sums (a cell of a single z chunk) and the boundary extrapolation in two halves that
/// run at the same time when [`pool_awake`], each adding into its own accumulator; the
/// halves are then combined in order, so one thread gives the same result. Below, each runs
/// as one.
pub const SPLIT_MIN: usize = 512;

/// Listed DEM pairs from which the contact loop runs its rows in chunks on the rayon pool,
/// and sub-stepped primaries from which their kicks and drifts run on it. A dispersed
/// suspension lists few pairs for many primaries, so its DEM stays serial.
pub const DEM_PARALLEL_MIN: usize = 1024;

use std::cell::Cell;

use std::sync::atomic::{AtomicBool, Ordering};

thread_local! {
    /// Whether this thread runs inside [`with_pool_awake`] with a worker awake.
    static AWAKE: Cell<bool> = const { Cell::new(false) };
}

/// Whether the current thread runs inside [`with_pool_awake`] with another worker awake.
pub fn pool_awake() -> bool {
    AWAKE.with(Cell::get)
}

/// Runs `a` and `b` at the same time when [`pool_awake`], else one after the other.
pub fn join_if_awake(a: impl FnOnce() + Send, b: impl FnOnce() + Send) {
    if pool_awake() {
        rayon::join(a, b);
    } else {
        a();
        b();
    }
}

/// `rayon::join(a, b)`, with `b` seeing [`pool_awake`] as the caller sees it, on whichever
/// thread runs it: a worker that takes `b` would otherwise see false, and run the two-way
/// splits inside `b` one after the other (the SPH fluid pass that runs beside the DEM
/// sub-steps is such a `b`).
pub fn join_as_caller<RA: Send, RB: Send>(
    a: impl FnOnce() -> RA + Send,
    b: impl FnOnce() -> RB + Send,
) -> (RA, RB) {
    let awake = pool_awake();
    rayon::join(a, move || {
        /// Gives the thread back its own flag however `b` ends.
        struct Restore(bool);
        impl Drop for Restore {
            fn drop(&mut self) {
                AWAKE.with(|a| a.set(self.0));
            }
        }
        let _restore = Restore(AWAKE.with(|a| a.replace(awake)));
        b()
    })
}

/// Runs `f` with one other worker of the current rayon pool kept awake (see the module
/// documentation). Runs `f` alone outside a pool, in a pool of one thread, and in a pool of
/// more threads than the machine has cores: there the spinning worker would take the core
/// the run's serial parts need.
pub fn with_pool_awake<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = rayon::current_num_threads();
    if threads < 2 || threads > cores || rayon::current_thread_index().is_none() {
        return f();
    }
    let (started, done) = (AtomicBool::new(false), AtomicBool::new(false));
    /// Lets the spinning worker go, and clears [`AWAKE`], however `f` ends (a panic
    /// included).
    struct Release<'a>(&'a AtomicBool);
    impl Drop for Release<'_> {
        fn drop(&mut self) {
            AWAKE.with(|a| a.set(false));
            self.0.store(true, Ordering::Release);
        }
    }
    rayon::scope(|s| {
        let release = Release(&done);
        s.spawn(|_| {
            started.store(true, Ordering::Release);
            let mut idle = 0u32;
            while !done.load(Ordering::Acquire) {
                if rayon::yield_now() == Some(rayon::Yield::Executed) {
                    idle = 0;
                    continue;
                }
                idle = idle.wrapping_add(1);
                // Now and then the core goes to whatever else the machine runs (other runs
                // at once, say), which gets it at once rather than after a time slice.
                if idle.is_multiple_of(256) {
                    std::thread::yield_now();
                } else {
                    std::hint::spin_loop();
                }
            }
        });
        // Until another worker has taken the spinner, this thread could pick it up itself
        // while it waits inside `f`, and spin there for ever.
        while !started.load(Ordering::Acquire) {
            std::hint::spin_loop();
        }
        AWAKE.with(|a| a.set(true));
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
            let awake = pool.install(|| (with_pool_awake(pool_awake), pool_awake()));
            let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
            assert_eq!(
                awake,
                (threads > 1 && threads <= cores, false),
                "{threads} threads"
            );
        }
        assert!(!with_pool_awake(pool_awake), "outside a pool");
        // The spinning worker is let go when the closure panics, so the panic reaches the
        // caller rather than the scope waiting for ever.
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            pool.install(|| with_pool_awake(|| -> u32 { panic!("inside the run") }))
        }));
        assert!(r.is_err());
    }

    /// The second closure of `join_as_caller` sees the pool awake as the caller does, also
    /// on the worker that takes it (the first closure waits until the second has run, so
    /// that a worker must take it), and the worker's own flag comes back afterwards.
    #[test]
    fn the_joined_closure_sees_the_pool_awake_as_the_caller() {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        if cores < 2 {
            eprintln!("one core: no worker is kept awake here, nothing to check");
            return;
        }
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let (caller, (ran, seen, worker_after)) = pool.install(|| {
            with_pool_awake(|| {
                let ran = std::sync::atomic::AtomicBool::new(false);
                let caller = rayon::current_thread_index();
                let (_, (seen, on)) = join_as_caller(
                    || {
                        let t0 = std::time::Instant::now();
                        while !ran.load(Ordering::Acquire) && t0.elapsed().as_secs() < 5 {
                            std::hint::spin_loop();
                        }
                    },
                    || {
                        ran.store(true, Ordering::Release);
                        (pool_awake(), rayon::current_thread_index())
                    },
                );
                // The worker's flag, asked on the worker.
                let (_, worker_after) = rayon::join(
                    || {
                        let t0 = std::time::Instant::now();
                        while t0.elapsed().as_millis() < 20 {
                            std::hint::spin_loop();
                        }
                    },
                    || (rayon::current_thread_index(), pool_awake()),
                );
                (
                    caller,
                    (ran.load(Ordering::Acquire) && on != caller, seen, worker_after),
                )
            })
        });
        assert!(ran, "the worker did not take the second closure");
        assert!(seen, "the worker did not see the pool awake");
        if worker_after.0 != caller {
            assert!(!worker_after.1, "the worker kept the caller's flag");
        }
    }
}
