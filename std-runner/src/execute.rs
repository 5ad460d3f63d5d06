//! The generic driver on the heap: any [`Rig`], any [`ContactModel`].

use crate::storage::{Capacity, HeapStorage};
use chufa_core::{ContactModel, Rig, StepError, World, run_rig};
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
    /// Steps taken.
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
    /// The simulation failed; the diagnosis names the step and the stable time step.
    Step {
        /// What happened.
        error: StepError,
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
            RunError::Step {
                error,
                dt,
                rayleigh_time_step_s,
            } => write!(
                f,
                "simulation failed: {error} (time step {dt:.3e} s = {:.0} % of the Rayleigh step {rayleigh_time_step_s:.3e} s)",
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
    mut on_step: impl FnMut(&World<'_>, &R) -> bool + Send,
) -> Result<Outcome, RunError> {
    let (bodies, spheres) = rig.capacity();
    let mut storage = HeapStorage::new(Capacity::for_particles(bodies, spheres));
    let mats = rig.materials().map_err(RunError::Setup)?;
    let mut world = World::new(storage.buffers(), rig.config(), mats).map_err(RunError::Setup)?;
    rig.setup(&mut world).map_err(RunError::Setup)?;
    let max = rig.max_steps(&world);
    let start = Instant::now();
    let _ = on_step(&world, rig);
    let result =
        threads.install(|| run_rig(rig, &mut world, model, &mut (), threads, max, &mut on_step));
    let steps = result.map_err(|error| RunError::Step {
        error,
        dt: world.config().dt,
        rayleigh_time_step_s: world.rayleigh_time_step(),
    })?;
    let wall = start.elapsed().as_secs_f64();
    let outputs = rig
        .outputs()
        .iter()
        .filter_map(|o| rig.output(o.key).map(|v| (o.key, v)))
        .collect();
    Ok(Outcome {
        rig: rig.name(),
        outputs,
        particles: world.bodies().len(),
        spheres: world.spheres().len(),
        steps,
        simulated_time_s: world.time(),
        wall_time_s: wall,
        rayleigh_time_step_s: world.rayleigh_time_step(),
    })
}
