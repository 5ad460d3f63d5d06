//! The threaded [`Executor`]: a fork–join pool made for the time step's short phases. Results
//! are bit-identical to the serial executor's for any size (the core guarantees it; tests check
//! it).
//!
//! Why not rayon: one step of the 10,000-sphere reference box takes 0.8 ms and forks five times.
//! With rayon's pool, idle workers call `sched_yield` and then sleep on a futex between the
//! phases; `perf` put 14 % of the 2-thread run in the kernel's scheduler and 2 threads gave
//! 1.04x one thread, while two independent 1-thread runs at once lost nothing (18.6 s each
//! against 18.5 s alone), so the cores were not the limit. Here the workers spin between phases
//! and only park after [`SPIN`] of idleness, so a stepping loop never enters the kernel and an
//! idle pool costs nothing.

#![allow(unsafe_code)] // one type-erased job pointer per phase; each use has its SAFETY note

use chufa_core::Executor;
use std::cell::UnsafeCell;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How long an idle worker spins before it parks: longer than the serial gaps of a step (a pair
/// list rebuild of the reference box takes about 3 ms), short enough that a finished run's
/// workers stop burning a core at once.
pub const SPIN: Duration = Duration::from_millis(20);

/// Busy-wait iterations before an idle worker starts yielding (a few microseconds: the gap
/// between two phases of a step).
const SPIN_LOOPS: u32 = 1 << 12;

/// A pool of `n - 1` worker threads plus the calling thread.
pub struct Threads {
    n: usize,
    shared: Arc<Shared>,
    /// Set while a thread owns the current job; a second caller (another thread, or a task that
    /// forks again) runs its tasks serially instead of waiting. (A flag, not a mutex: a task's
    /// panic must not poison it and leave the pool serial for good.)
    busy: AtomicBool,
    workers: Vec<JoinHandle<()>>,
}

/// A type-erased job: `call(data, i)` runs task `i`.
#[derive(Clone, Copy)]
struct Job {
    data: *const (),
    call: unsafe fn(*const (), usize),
    len: usize,
}

struct Shared {
    /// Bumped to publish a job (and on shutdown).
    epoch: AtomicU64,
    job: UnsafeCell<Job>,
    /// Threads taking part, the caller included.
    participants: usize,
    /// Per participant, the next unclaimed task of its block.
    next: Vec<Padded>,
    /// Workers that have not yet finished the current job.
    pending: AtomicUsize,
    /// A task panicked on a worker.
    panicked: AtomicBool,
    shutdown: AtomicBool,
    sleeping: AtomicUsize,
    park: Mutex<()>,
    wake: Condvar,
}

// SAFETY: `job` is written only by the owner between jobs, when every worker has finished the
// previous one (`pending == 0`) and none reads it until the next epoch is published with a
// release store; the data behind it is Sync (`F: Sync`) or disjoint per task (`T: Send`).
unsafe impl Sync for Shared {}
unsafe impl Send for Shared {}

impl Threads {
    /// A pool of `n` threads (n ≥ 1) counting the caller.
    pub fn new(n: usize) -> Result<Self, String> {
        if n == 0 {
            return Err("threads = 0 is outside 1..".into());
        }
        let shared = Arc::new(Shared {
            epoch: AtomicU64::new(0),
            job: UnsafeCell::new(Job {
                data: core::ptr::null(),
                call: noop,
                len: 0,
            }),
            participants: n,
            next: (0..n).map(|_| Padded(AtomicUsize::new(0))).collect(),
            pending: AtomicUsize::new(0),
            panicked: AtomicBool::new(false),
            shutdown: AtomicBool::new(false),
            sleeping: AtomicUsize::new(0),
            park: Mutex::new(()),
            wake: Condvar::new(),
        });
        let mut pool = Threads {
            n,
            shared,
            busy: AtomicBool::new(false),
            workers: Vec::with_capacity(n - 1),
        };
        for k in 1..n {
            let s = Arc::clone(&pool.shared);
            // On failure, dropping `pool` stops the workers already started.
            let handle = std::thread::Builder::new()
                .name(format!("chufa-worker-{k}"))
                .spawn(move || worker(&s, k))
                .map_err(|e| format!("cannot start {n} threads: {e}"))?;
            pool.workers.push(handle);
        }
        Ok(pool)
    }
}

unsafe fn noop(_: *const (), _: usize) {}

/// What a job's data pointer points at.
struct Payload<'a, T, F> {
    tasks: *mut T,
    f: &'a F,
}

/// Runs task `i` of a [`Payload<T, F>`].
///
/// # Safety
/// `data` points at a live `Payload<T, F>`, `i` is below its task count, and no other call gets
/// the same `i` during the job (each participant runs its own block of indices).
unsafe fn call<T, F: Fn(&mut T)>(data: *const (), i: usize) {
    // SAFETY: guaranteed by the caller.
    unsafe {
        let p = &*(data as *const Payload<'_, T, F>);
        (p.f)(&mut *p.tasks.add(i));
    }
}

/// Run tasks as participant `p`: first its own contiguous block, then whatever is left of the
/// others' blocks (taken from their front, one at a time). Owning a fixed block keeps the same
/// bodies, spheres and pairs in the same core's cache from phase to phase (handing every task out
/// from one shared counter measured 1.34x on 2 threads, fixed blocks 1.52x; interleaved shares
/// 1.26x), and taking the rest evens out blocks of unequal cost.
fn drain(shared: &Shared, job: Job, p: usize) {
    let n = shared.participants;
    for k in 0..n {
        let q = (p + k) % n;
        let hi = job.len * (q + 1) / n;
        loop {
            let i = shared.next[q].0.fetch_add(1, Ordering::Relaxed);
            if i >= hi {
                break;
            }
            // SAFETY: every index is claimed once, from its block's counter; the payload lives
            // until `pending` is 0.
            unsafe { (job.call)(job.data, i) };
        }
    }
}

/// A counter on its own cache line, so that the participants' counters do not contend.
#[repr(align(128))]
struct Padded(AtomicUsize);

fn worker(shared: &Shared, me: usize) {
    let mut seen = 0u64;
    loop {
        let mut idle_since: Option<Instant> = None;
        let mut spins = 0u32;
        let epoch = loop {
            let e = shared.epoch.load(Ordering::Acquire);
            if e != seen {
                break e;
            }
            spins = spins.wrapping_add(1);
            if spins < SPIN_LOOPS {
                std::hint::spin_loop();
                continue;
            }
            // Then yield, so that a pool larger than the machine lets the thread with work run.
            std::thread::yield_now();
            if spins % 64 != 0 {
                continue;
            }
            let since = *idle_since.get_or_insert_with(Instant::now);
            if since.elapsed() < SPIN {
                continue;
            }
            shared.sleeping.fetch_add(1, Ordering::SeqCst);
            let mut guard = shared.park.lock().unwrap_or_else(|e| e.into_inner());
            while shared.epoch.load(Ordering::SeqCst) == seen {
                guard = shared.wake.wait(guard).unwrap_or_else(|e| e.into_inner());
            }
            drop(guard);
            shared.sleeping.fetch_sub(1, Ordering::SeqCst);
            idle_since = None;
            spins = 0;
        };
        seen = epoch;
        if shared.shutdown.load(Ordering::Acquire) {
            return;
        }
        // SAFETY: published before the epoch (release), unchanged until `pending` reaches 0.
        let job = unsafe { *shared.job.get() };
        if catch_unwind(AssertUnwindSafe(|| drain(shared, job, me))).is_err() {
            shared.panicked.store(true, Ordering::Relaxed);
        }
        shared.pending.fetch_sub(1, Ordering::AcqRel);
    }
}

impl Shared {
    /// Publish a new epoch and wake parked workers.
    fn publish(&self) {
        self.epoch.fetch_add(1, Ordering::SeqCst);
        if self.sleeping.load(Ordering::SeqCst) > 0 {
            let _guard = self.park.lock().unwrap_or_else(|e| e.into_inner());
            self.wake.notify_all();
        }
    }
}

impl Drop for Threads {
    fn drop(&mut self) {
        self.shared.shutdown.store(true, Ordering::Release);
        self.shared.publish();
        for w in self.workers.drain(..) {
            let _ = w.join();
        }
    }
}

impl Executor for Threads {
    fn threads(&self) -> usize {
        self.n
    }
    fn for_each<T: Send, F: Fn(&mut T) + Sync>(&self, tasks: &mut [T], f: F) {
        if self.n == 1 || tasks.len() < 2 {
            tasks.iter_mut().for_each(f);
            return;
        }
        if self
            .busy
            .compare_exchange(false, true, Ordering::Acquire, Ordering::Relaxed)
            .is_err()
        {
            // Nested or concurrent use: correct on this thread alone.
            tasks.iter_mut().for_each(f);
            return;
        }
        /// Clears `busy` when the job ends, unwinding included.
        struct Release<'a>(&'a AtomicBool);
        impl Drop for Release<'_> {
            fn drop(&mut self) {
                self.0.store(false, Ordering::Release);
            }
        }
        let _release = Release(&self.busy);
        let payload = Payload {
            tasks: tasks.as_mut_ptr(),
            f: &f,
        };
        let job = Job {
            data: &payload as *const Payload<'_, T, F> as *const (),
            call: call::<T, F>,
            len: tasks.len(),
        };
        let s = &*self.shared;
        // SAFETY: no worker reads `job` now: all finished the previous one (`pending == 0`).
        unsafe { *s.job.get() = job };
        for (q, c) in s.next.iter().enumerate() {
            c.0.store(job.len * q / self.n, Ordering::Relaxed);
        }
        s.pending.store(self.workers.len(), Ordering::Relaxed);
        s.publish();
        let mine = catch_unwind(AssertUnwindSafe(|| drain(s, job, 0)));
        // The payload borrows `tasks` and `f`: wait until no worker can touch them.
        let mut spins = 0u32;
        while s.pending.load(Ordering::Acquire) != 0 {
            spins = spins.wrapping_add(1);
            if spins < SPIN_LOOPS {
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
        }
        let worker_panicked = s.panicked.swap(false, Ordering::Relaxed);
        if let Err(p) = mine {
            std::panic::resume_unwind(p);
        }
        if worker_panicked {
            panic!("a task panicked on a worker thread");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_task_runs_once_on_any_pool() {
        for n in 1..=4 {
            let pool = Threads::new(n).unwrap();
            for len in [0, 1, 2, 7, 64] {
                let mut v: Vec<u64> = (0..len).collect();
                for _ in 0..50 {
                    pool.for_each(&mut v, |x| *x += 1);
                }
                let want: Vec<u64> = (0..len).map(|x| x + 50).collect();
                assert_eq!(v, want, "{n} threads, {len} tasks");
            }
        }
    }

    #[test]
    fn nested_use_runs_serially() {
        let pool = Threads::new(2).unwrap();
        let mut outer = vec![vec![1u32; 8]; 4];
        pool.for_each(&mut outer, |inner| pool.for_each(inner, |x| *x *= 3));
        assert!(outer.iter().flatten().all(|&x| x == 3));
    }

    #[test]
    fn a_parked_pool_wakes() {
        let pool = Threads::new(2).unwrap();
        std::thread::sleep(SPIN * 3);
        let mut v = vec![0u8; 16];
        pool.for_each(&mut v, |x| *x = 1);
        assert!(v.iter().all(|&x| x == 1));
    }

    #[test]
    fn a_worker_panic_reaches_the_caller() {
        let pool = Threads::new(2).unwrap();
        let mut v: Vec<u32> = (0..64).collect();
        let r = catch_unwind(AssertUnwindSafe(|| {
            pool.for_each(&mut v, |x| assert!(*x != 40, "task 40"));
        }));
        assert!(r.is_err());
        let mut w = vec![0u8; 8];
        pool.for_each(&mut w, |x| *x = 2);
        assert!(w.iter().all(|&x| x == 2), "the pool survives a panic");
        // ... and still runs tasks on both threads (a poisoned owner lock once left it serial).
        let mut ids = vec![None; 8];
        pool.for_each(&mut ids, |id| {
            std::thread::sleep(Duration::from_millis(2));
            *id = Some(std::thread::current().id());
        });
        let first = ids[0];
        assert!(
            ids.iter().any(|&id| id != first),
            "still parallel after a panic"
        );
        // Panics on both threads in one job leave no stale flag for the next job.
        let mut all: Vec<u32> = (0..8).collect();
        let r = catch_unwind(AssertUnwindSafe(|| {
            pool.for_each(&mut all, |_| panic!("every task"))
        }));
        assert!(r.is_err());
        pool.for_each(&mut all, |x| *x = 7);
        assert!(all.iter().all(|&x| x == 7));
    }

    #[test]
    fn zero_threads_is_an_error() {
        assert!(Threads::new(0).is_err());
    }
}
