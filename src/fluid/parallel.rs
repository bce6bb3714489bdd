//! Work distribution over the thread pool. Results never depend on the number of threads:
//! every work item writes only its own output, and reductions are combined in a fixed order.

use rayon::prelude::*;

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
