//! Independent runs spread over worker threads, results in index order.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// `f(0), ..., f(n - 1)` on `threads` workers (0: one per core), in index
/// order. Workers take the next index as they finish one, so slow and fast
/// runs balance; `on_done` is called after each (from the workers), e.g.
/// to advance a progress bar. The result of `f(i)` must depend on `i` only,
/// so the output does not depend on how runs were spread.
pub fn map_indices<R, F>(n: usize, threads: usize, f: F, on_done: &(dyn Fn() + Sync)) -> Vec<R>
where
    R: Send,
    F: Fn(usize) -> R + Sync,
{
    let threads = match threads {
        0 => std::thread::available_parallelism().map_or(1, |t| t.get()),
        t => t,
    }
    .clamp(1, n.max(1));
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<R>>> = Mutex::new((0..n).map(|_| None).collect());
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= n {
                    break;
                }
                let r = f(i);
                if let Ok(mut v) = results.lock() {
                    v[i] = Some(r);
                }
                on_done();
            });
        }
    });
    results
        .into_inner()
        .unwrap_or_default()
        .into_iter()
        .flatten()
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_come_back_in_index_order_whatever_the_thread_count() {
        let done = AtomicUsize::new(0);
        for threads in [0, 1, 3, 50] {
            let v = map_indices(17, threads, |i| i * i, &|| {
                done.fetch_add(1, Ordering::Relaxed);
            });
            assert_eq!(v, (0..17).map(|i| i * i).collect::<Vec<_>>());
        }
        assert_eq!(done.load(Ordering::Relaxed), 4 * 17);
        assert!(map_indices(0, 2, |i| i, &|| ()).is_empty());
    }
}
