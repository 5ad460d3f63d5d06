//! The generic driver on the heap: any [`Rig`], any [`ContactModel`].

use crate::storage::{Capacity, HeapStorage};
use chufa_core::{ContactModel, Hooks, Rig, StepError, World, run_rig};
use std::time::Instant;

/// What a finished run reports.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// Rig name.
    pub rig: &'static str,
    /// Outputs by key, in the rig's order (missing ones are left out).
    pub outputs: Vec<(&'static str, f64)>,
    /// Bodies.
    pub particles: usize,
    /// Spheres.
    pub spheres: usize,
    /// Steps taken in all (including those before a resume).
    pub steps: u64,
    /// Simulated time, s.
    pub simulated_time_s: f64,
    /// Wall-clock time, s.
    pub wall_time_s: f64,
    /// Stable (Rayleigh) time step of the smallest sphere, s.
    pub rayleigh_time_step_s: f64,
}

/// Why a run failed.
#[derive(Debug)]
pub enum RunError {
    /// The rig could not be set up (bad parameters).
    Setup(chufa_core::Error),
    /// A checkpoint's world could not be rebuilt.
    Resume(String),
    /// The simulation failed; the diagnosis names the step and the stable time step.
    Step {
        /// What happened.
        error: StepError,
        /// Simulated time when it failed, s.
        time_s: f64,
        /// Time step used, s.
        dt: f64,
        /// Rayleigh time step, s.
        rayleigh_time_step_s: f64,
    },
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunError::Setup(e) => write!(f, "bad input: {e}"),
            RunError::Resume(e) => write!(f, "cannot resume: {e}"),
            RunError::Step {
                error,
                time_s,
                dt,
                rayleigh_time_step_s,
            } => write!(
                f,
                "simulation failed: {error}, t = {time_s:.6} s (time step {dt:.3e} s = {:.0} % of the Rayleigh step {rayleigh_time_step_s:.3e} s)",
                100.0 * dt / rayleigh_time_step_s
            ),
        }
    }
}

impl std::error::Error for RunError {}

/// Build the rig's world on the heap, run it to the end on `threads` threads and collect its
/// outputs. `on_step` sees the world before the first step and after every step, and may stop
/// the run by returning `false`.
pub fn execute<R: Rig + Send, M: ContactModel>(
    rig: &mut R,
    model: &M,
    threads: &crate::parallel::Threads,
    on_step: impl FnMut(&World<'_>, &R) -> bool + Send,
) -> Result<Outcome, RunError> {
    execute_from(rig, model, threads, None, on_step)
}

/// As [`execute`], continuing from a checkpoint's world when `start` is given (the rig's phase
/// state must already be loaded); `on_step` is then not called before the first step (the
/// checkpoint's step was observed before it was written).
pub fn execute_from<R: Rig + Send, M: ContactModel>(
    rig: &mut R,
    model: &M,
    threads: &crate::parallel::Threads,
    start: Option<&crate::checkpoint::WorldState>,
    on_step: impl FnMut(&World<'_>, &R) -> bool + Send,
) -> Result<Outcome, RunError> {
    execute_hooked(rig, model, &mut (), threads, start, on_step)
}

/// As [`execute_from`], with `hooks` called after the forces of every step (body forces such
/// as a seed meter's suction).
pub fn execute_hooked<R: Rig + Send, M: ContactModel, H: Hooks + Send>(
    rig: &mut R,
    model: &M,
    hooks: &mut H,
    threads: &crate::parallel::Threads,
    start: Option<&crate::checkpoint::WorldState>,
    mut on_step: impl FnMut(&World<'_>, &R) -> bool + Send,
) -> Result<Outcome, RunError> {
    let mut storage;
    let mut world = match start {
        Some(state) => {
            // The rig's own capacity too: a run resumed before its pour's top-ups still needs
            // their reserve (and gets the grid an uninterrupted run has).
            let ((b, s), (rb, rs)) = (state.capacity(), rig.capacity());
            storage = HeapStorage::new(Capacity::for_particles(b.max(rb), s.max(rs)));
            state
                .restore(&mut storage, model.capabilities().range)
                .map_err(RunError::Resume)?
        }
        None => {
            let (bodies, spheres) = rig.capacity();
            storage = HeapStorage::new(Capacity::for_particles(bodies, spheres));
            let mats = rig.materials().map_err(RunError::Setup)?;
            let mut w =
                World::new(storage.buffers(), rig.config(), mats).map_err(RunError::Setup)?;
            rig.setup(&mut w).map_err(RunError::Setup)?;
            w
        }
    };
    let max = rig.max_steps(&world).saturating_sub(world.step_count());
    let start_time = Instant::now();
    if start.is_none() && !on_step(&world, rig) {
        return Ok(outcome(rig, &world, 0.0));
    }
    let result = run_rig(rig, &mut world, model, hooks, threads, max, &mut on_step);
    result.map_err(|error| RunError::Step {
        error,
        time_s: world.time(),
        dt: world.config().dt,
        rayleigh_time_step_s: world.rayleigh_time_step(),
    })?;
    Ok(outcome(rig, &world, start_time.elapsed().as_secs_f64()))
}

fn outcome<R: Rig>(rig: &R, world: &World<'_>, wall: f64) -> Outcome {
    let outputs = rig
        .outputs()
        .iter()
        .filter_map(|o| rig.output(o.key).map(|v| (o.key, v)))
        .collect();
    Outcome {
        rig: rig.name(),
        outputs,
        particles: world.bodies().len(),
        spheres: world.spheres().len(),
        steps: world.step_count(),
        simulated_time_s: world.time(),
        wall_time_s: wall,
        rayleigh_time_step_s: world.rayleigh_time_step(),
    }
}
