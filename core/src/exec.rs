//! Data-parallel execution without std: the core splits its buffers into disjoint tasks (safe
//! `split_at_mut`, no `unsafe`) and an [`Executor`] runs a closure over them. `()` runs them in
//! order on the calling thread; the std runner implements it with a spinning thread pool. Results never
//! depend on the executor or the number of tasks: every per-element computation is the same, and
//! per-task statistics are reduced in task order with order-independent operations (max, integer
//! sums, the first error by index).
//!
//! A toy executor that runs tasks in reverse, showing that any order is allowed:
//! ```
//! use chufa_core::Executor;
//! struct Backwards;
//! impl Executor for Backwards {
//!     fn threads(&self) -> usize { 2 }
//!     fn for_each<T: Send, F: Fn(&mut T) + Sync>(&self, tasks: &mut [T], f: F) {
//!         tasks.iter_mut().rev().for_each(f);
//!     }
//! }
//! let mut data = [1, 2, 3];
//! Backwards.for_each(&mut data, |x| *x *= 10);
//! assert_eq!(data, [10, 20, 30]);
//! ```

/// Runs independent tasks, possibly in parallel.
pub trait Executor: Sync {
    /// Workers available; 1 makes the step take its fused serial path.
    fn threads(&self) -> usize;
    /// Call `f` on every task, in any order, possibly concurrently.
    fn for_each<T: Send, F: Fn(&mut T) + Sync>(&self, tasks: &mut [T], f: F);
}

impl Executor for () {
    fn threads(&self) -> usize {
        1
    }
    fn for_each<T: Send, F: Fn(&mut T) + Sync>(&self, tasks: &mut [T], f: F) {
        tasks.iter_mut().for_each(f);
    }
}

/// Most tasks a parallel phase is split into.
pub const MAX_TASKS: usize = 32;
