//! The rayon [`Executor`]: the core's tasks on a thread pool of a chosen size. Results are
//! bit-identical to the serial executor's for any size (the core guarantees it; tests check it).

use chufa_core::Executor;
use rayon::prelude::*;

/// A rayon thread pool of a fixed number of threads.
pub struct Threads {
    pool: rayon::ThreadPool,
}

impl Threads {
    /// A pool of `n` threads (n ≥ 1).
    pub fn new(n: usize) -> Result<Self, String> {
        if n == 0 {
            return Err("threads = 0 is outside 1..".into());
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| format!("cannot start {n} threads: {e}"))?;
        Ok(Threads { pool })
    }

    /// Run `f` (a stepping loop) on the pool, so that each step's parallel phases are forked from
    /// a worker instead of waking the pool from outside four times per step (measured: a fifth of
    /// the time went to the kernel's scheduler that way).
    pub fn install<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        if self.pool.current_num_threads() == 1 {
            f()
        } else {
            self.pool.install(f)
        }
    }
}

impl Executor for Threads {
    fn threads(&self) -> usize {
        self.pool.current_num_threads()
    }
    fn for_each<T: Send, F: Fn(&mut T) + Sync>(&self, tasks: &mut [T], f: F) {
        let f = &f; // a shared reference is Send when F is Sync
        if self.pool.current_thread_index().is_some() {
            tasks.par_iter_mut().for_each(f);
        } else {
            self.pool.install(|| tasks.par_iter_mut().for_each(f));
        }
    }
}
