//! Work distribution over the thread pool. Results never depend on the number of threads:
//! every work item writes only its own output, and reductions are combined in a fixed order.

use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Grids smaller than this (allocated nodes) are processed on the calling thread: for them
/// waking the thread pool costs more than the work.
pub const PARALLEL_MIN_NODES: usize = 4096;

/// Applies `f` to every item, on the thread pool when `parallel` is true.
pub fn for_each<T: Send>(items: Vec<T>, parallel: bool, f: impl Fn(T) + Sync + Send) {
    if parallel {
        items.into_par_iter().for_each(f);
    } else {
        items.into_iter().for_each(f);
    }
}

/// `f(k)` for `k in 0..n`, collected in order, on the thread pool when `parallel` is true.
pub fn map_collect<R: Send>(
    n: usize,
    parallel: bool,
    f: impl Fn(usize) -> R + Sync + Send,
) -> Vec<R> {
    if parallel {
        (0..n).into_par_iter().map(f).collect()
    } else {
        (0..n).map(f).collect()
    }
}

/// How long a worker kept polling by [`with_workers_awake`] waits for a new work item before
/// it stops polling (back to the pool's own short spin, then to sleep): longer than the serial
/// stretches between a coupled step's parallel loops (tens of µs), and short, since it bounds
/// how long a poller taken up by a worker that waits inside other work holds that worker (the
/// particle sort, ~5 ms of serial work every 64 steps when this was chosen, has run on the pool
/// since cf5a8a6).
pub const AWAKE_IDLE_LIMIT: Duration = Duration::from_millis(1);

/// Runs `f` on the thread pool while its other workers poll for work instead of going to
/// sleep between `f`'s parallel loops (issue #16). Left to itself a rayon worker sleeps after
/// 32 rounds of yielding without work (tens of µs), and each parallel loop of a coupled step
/// then waits for it to be woken: measured with workers that never sleep (a scratch build of
/// rayon-core), the base step took 4% less time at 2 threads (8.51–8.58 → 8.15–8.17 ms).
/// Each poller executes whatever work it finds (the same items as the pool would give it), so
/// results do not change; it stops when `f` has returned or after [`AWAKE_IDLE_LIMIT`] without
/// work, whichever is first.
///
/// Call it where `f` is the pool's only work, e.g. a run's step loop: a poller taken up by a
/// worker that waits inside another parallel item holds that item until `f` returns or the
/// idle limit passes. Called from a thread outside any pool it only runs `f` (several such
/// threads sharing the global pool, each waiting on the others outside rayon, could otherwise
/// hold each other's pollers for ever).
pub fn with_workers_awake<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    let others = rayon::current_num_threads().saturating_sub(1);
    // only on a worker of the pool (inside `install`, as the commands run): threads outside
    // it, such as the in-process ranks of the tests, share the global pool and block on each
    // other's messages, where a poller held under another rank's step could wait forever
    if others == 0 || rayon::current_thread_index().is_none() {
        return f();
    }
    let done = AtomicBool::new(false);
    let done = &done;
    rayon::scope(|s| {
        let caller = rayon::current_thread_index();
        for _ in 0..others {
            s.spawn(move |_| poll_until(done, caller));
        }
        let out = f();
        done.store(true, Ordering::Release);
        out
    })
}

/// A poller of [`with_workers_awake`]: executes the pool's work as it appears until `done`,
/// or until [`AWAKE_IDLE_LIMIT`] passes without any. On the thread that runs `f` itself (taken
/// up while `f` waits inside one of its own loops) it returns at once.
fn poll_until(done: &AtomicBool, caller: Option<usize>) {
    if rayon::current_thread_index() == caller {
        return;
    }
    let mut idle_since: Option<Instant> = None;
    while !done.load(Ordering::Acquire) {
        if rayon::yield_now() == Some(rayon::Yield::Executed) {
            idle_since = None;
            continue;
        }
        if idle_since.get_or_insert_with(Instant::now).elapsed() > AWAKE_IDLE_LIMIT {
            return;
        }
        std::thread::yield_now();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pool(threads: usize) -> rayon::ThreadPool {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a thread pool")
    }

    /// `f`'s result, whatever the pool's size, with its parallel loops run by the pollers too.
    #[test]
    fn awake_workers_give_the_result_of_f() {
        let want: u64 = (0..100_000u64).map(|x| x * x % 7).sum();
        for threads in [1, 2, 3] {
            let got = pool(threads).install(|| {
                with_workers_awake(|| {
                    (0..100_000u64)
                        .into_par_iter()
                        .map(|x| x * x % 7)
                        .sum::<u64>()
                })
            });
            assert_eq!(got, want, "{threads} threads");
        }
        // outside any pool: `f` alone
        assert_eq!(with_workers_awake(|| 7), 7);
    }

    /// Called inside the items of a parallel loop (not what it is for), it still returns:
    /// a poller taken up by a waiting worker stops at the idle limit or when its `f` returns.
    #[test]
    fn awake_workers_inside_a_parallel_loop_still_finish() {
        let sums: Vec<u64> = pool(2).install(|| {
            (0..8u64)
                .into_par_iter()
                .map(|k| with_workers_awake(|| (0..10_000u64).into_par_iter().map(|x| x + k).sum()))
                .collect()
        });
        let want: Vec<u64> = (0..8u64)
            .map(|k| (0..10_000u64).map(|x| x + k).sum())
            .collect();
        assert_eq!(sums, want);
    }
}
