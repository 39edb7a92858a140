//! Where heavy calls run: rayon pools kept per size, and the GIL released around the
//! work, with panics caught and a progress callback polled from the caller's thread.

use std::sync::{mpsc, Arc, Mutex};
use std::time::Duration;

use physfield_core as core;
use pyo3::prelude::*;

use crate::errors::{panic_error, py_err, InputError};

/// A rayon pool of `threads` threads, built once per size and kept: a fresh pool per call
/// would pay for new threads, with cold caches and heaps, on every `evaluate`.
pub fn thread_pool(threads: usize) -> PyResult<Arc<rayon::ThreadPool>> {
    static POOLS: Mutex<Vec<(usize, Arc<rayon::ThreadPool>)>> = Mutex::new(Vec::new());
    let threads = threads.max(1);
    let mut pools = POOLS.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    if let Some((_, pool)) = pools.iter().find(|(n, _)| *n == threads) {
        return Ok(pool.clone());
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| InputError::new_err(format!("threads: {e}")))?;
    let pool = Arc::new(pool);
    pools.push((threads, pool.clone()));
    Ok(pool)
}

/// Runs `work` on `pool` (or rayon's global pool).
pub fn on_pool<T: Send>(pool: Option<&rayon::ThreadPool>, work: impl FnOnce() -> T + Send) -> T {
    match pool {
        None => work(),
        Some(pool) => pool.install(work),
    }
}

/// Runs heavy core work of the binding `call` with the GIL released. A panic, should one
/// ever happen, becomes a `PhysFieldError` naming the call.
pub fn detached<T: Send>(
    py: Python<'_>,
    call: &str,
    work: impl FnOnce() -> core::Result<T> + Send,
) -> PyResult<T> {
    match py.detach(|| std::panic::catch_unwind(std::panic::AssertUnwindSafe(work))) {
        Ok(result) => result.map_err(py_err),
        Err(panic) => Err(panic_error(call, panic)),
    }
}

/// [`detached`], calling `callback(episodes_done)` from this thread (with the GIL) about
/// every 0.1 s while the work runs on another. If the callback raises (a KeyboardInterrupt,
/// say), tiles not yet started are skipped and its exception is what the call raises.
pub fn watched<T: Send>(
    py: Python<'_>,
    call: &str,
    work: impl FnOnce() -> core::Result<T> + Send,
    watch: &core::Progress,
    callback: &Bound<'_, PyAny>,
) -> PyResult<T> {
    use std::sync::atomic::Ordering;

    std::thread::scope(|scope| {
        let (sender, mut receiver) = mpsc::channel();
        scope.spawn(move || {
            let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(work));
            // The receiver outlives this thread (the scope joins it first).
            let _ = sender.send(outcome);
        });
        let mut raised: Option<PyErr> = None;
        let outcome = loop {
            // The receiver travels into the GIL-free closure and back (it is Send, not Sync).
            let (waited, back) = py.detach(move || {
                let waited = receiver.recv_timeout(Duration::from_millis(100));
                (waited, receiver)
            });
            receiver = back;
            match waited {
                Ok(outcome) => break outcome,
                Err(mpsc::RecvTimeoutError::Timeout) if raised.is_none() => {
                    if let Err(err) = callback.call1((watch.done.load(Ordering::Relaxed),)) {
                        watch.cancel.store(true, Ordering::Relaxed);
                        raised = Some(err);
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    unreachable!("the worker sends before it ends")
                }
            }
        };
        if let Some(err) = raised {
            return Err(err);
        }
        callback.call1((watch.done.load(Ordering::Relaxed),))?;
        match outcome {
            Ok(result) => result.map_err(py_err),
            Err(panic) => Err(panic_error(call, panic)),
        }
    })
}
