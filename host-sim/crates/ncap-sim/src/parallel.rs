//! Deterministic parallel map over indexed work items.
//!
//! Workers pull indices from a shared counter (so a slow episode does not
//! idle the other cores) and each result is stored at its index; callers
//! reduce the returned `Vec` in one thread, in index order. The outcome is
//! therefore bit-identical for any number of threads.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Number of cores available to this process (at least 1).
pub fn available_threads() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

/// Compute `work(&mut state, i)` for every `i < items` on `threads` threads,
/// each with its own `state` from `init` (e.g. one MuJoCo data per thread).
/// Returns the results in index order; the first error (by index) wins.
pub fn map_indexed<S, T, E>(
    items: usize,
    threads: usize,
    init: impl Fn() -> Result<S, E> + Sync,
    work: impl Fn(&mut S, usize) -> Result<T, E> + Sync,
) -> Result<Vec<T>, E>
where
    T: Send,
    E: Send,
{
    let threads = threads.clamp(1, items.max(1));
    if threads == 1 {
        let mut state = init()?;
        return (0..items).map(|i| work(&mut state, i)).collect();
    }
    let next = AtomicUsize::new(0);
    let slots: Mutex<Vec<Option<Result<T, E>>>> = Mutex::new((0..items).map(|_| None).collect());
    let init_error: Mutex<Option<E>> = Mutex::new(None);
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| {
                let mut state = match init() {
                    Ok(s) => s,
                    Err(e) => {
                        // The other workers carry on; if all fail, this is the error.
                        if let Ok(mut slot) = init_error.lock() {
                            slot.get_or_insert(e);
                        }
                        return;
                    }
                };
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= items {
                        break;
                    }
                    let r = work(&mut state, i);
                    if let Ok(mut s) = slots.lock() {
                        s[i] = Some(r);
                    }
                }
            });
        }
    });
    let slots = slots.into_inner().unwrap_or_else(|p| p.into_inner());
    let mut init_error = init_error.into_inner().unwrap_or_else(|p| p.into_inner());
    let mut out = Vec::with_capacity(items);
    for (i, s) in slots.into_iter().enumerate() {
        match s {
            Some(r) => out.push(r?),
            // Empty only if no worker could initialise: report why, or (if a
            // later init succeeds here) finish the work in this thread.
            None => {
                if let Some(e) = init_error.take() {
                    return Err(e);
                }
                let mut state = init()?;
                out.push(work(&mut state, i)?);
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_order_for_any_thread_count() {
        for threads in 1..6 {
            let r: Result<Vec<usize>, ()> = map_indexed(37, threads, || Ok(()), |_, i| Ok(i * i));
            assert_eq!(r.unwrap(), (0..37).map(|i| i * i).collect::<Vec<_>>());
        }
    }

    #[test]
    fn first_error_by_index() {
        let r: Result<Vec<usize>, usize> = map_indexed(
            20,
            3,
            || Ok(()),
            |_, i| if i % 7 == 3 { Err(i) } else { Ok(i) },
        );
        assert_eq!(r.unwrap_err(), 3);
    }
}
