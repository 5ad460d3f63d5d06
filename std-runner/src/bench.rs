//! The reference benchmark: the settled box shared with LAMMPS (`shared/peer/lammps/`).
//! Settle, then time a stage of steps; report particle-steps per second.

use crate::parallel::Threads;
use crate::storage::{Capacity, HeapStorage};
use chufa_contact::PaperModel;
use chufa_core::{Rig, StepError, World};
use chufa_rigs::settled_box::contacts_per_particle;
use chufa_rigs::{Particle, SettledBox};
use serde::Serialize;
use std::time::Instant;

/// What to run.
#[derive(Clone, Copy, Debug)]
pub struct BenchOptions {
    /// Spheres or 9-sphere clumps.
    pub particle: Particle,
    /// Particles (10,000 in the reference).
    pub count: usize,
    /// Settling steps (60,000 in the reference).
    pub settle_steps: u64,
    /// Timed steps (2,000 in the reference).
    pub timed_steps: u64,
    /// Rolling friction of every pair (0.05 in the reference).
    pub rolling_friction: f64,
    /// Threads (settling and the timed stage).
    pub threads: usize,
    /// Also time one thread, in blocks of [`BASELINE_BLOCK`] steps alternating with the timed
    /// stage's, so that both see the same (still evolving) packing.
    pub baseline: bool,
}

/// Steps per block when the timed stage alternates with its 1-thread baseline: long against the
/// pool's 20 ms of spinning after the last fork and the cache refill at each switch (a block of
/// the reference box takes about 0.7 s on one thread).
pub const BASELINE_BLOCK: u64 = 500;

impl Default for BenchOptions {
    fn default() -> Self {
        BenchOptions {
            particle: Particle::Sphere,
            count: 10_000,
            settle_steps: 60_000,
            timed_steps: 2_000,
            rolling_friction: 0.05,
            threads: 1,
            baseline: false,
        }
    }
}

/// The benchmark's result (the JSON of `chufa bench --json`).
#[derive(Clone, Debug, Serialize)]
pub struct BenchReport {
    /// `"sphere"` or `"clump9"`.
    pub particle: &'static str,
    /// Particles.
    pub particles: usize,
    /// Spheres.
    pub spheres: usize,
    /// Threads used.
    pub threads: usize,
    /// Settling steps.
    pub settle_steps: u64,
    /// Timed steps.
    pub timed_steps: u64,
    /// Wall time of settling, s.
    pub settle_wall_time_s: f64,
    /// Wall time of the timed stage, s.
    pub timed_wall_time_s: f64,
    /// Particle-steps per second in the timed stage.
    pub particle_steps_per_s: f64,
    /// Sphere-steps per second in the timed stage.
    pub sphere_steps_per_s: f64,
    /// With `--baseline`: particle-steps per second of one thread on the same world, timed in
    /// blocks alternating with the timed stage's (the baseline of the same run).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub baseline_1_thread_particle_steps_per_s: Option<f64>,
    /// `particle_steps_per_s` over the 1-thread baseline.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub speedup_vs_1_thread: Option<f64>,
    /// Particle–particle contacts per particle at the end (both partners counted).
    pub contacts_per_particle: f64,
    /// Sphere–wall contacts at the end.
    pub wall_contacts: usize,
    /// Kinetic energy at the end, J.
    pub kinetic_energy_j: f64,
    /// Pair-list builds during the timed stage (its N-thread blocks only, with a baseline).
    pub timed_rebuilds: u64,
    /// Bytes of world storage allocated.
    pub memory_bytes: usize,
    /// Bytes per sphere (sphere plus bookkeeping).
    pub bytes_per_sphere: usize,
    /// Bytes per listed pair (two buffers).
    pub bytes_per_pair: usize,
    /// Bytes per body.
    pub bytes_per_body: usize,
    /// Bytes per listed sphere–wall pair capacity (both lists).
    pub bytes_per_wall_pair: usize,
}

fn new_world<'a>(storage: &'a mut HeapStorage, rig: &SettledBox) -> Result<World<'a>, BenchError> {
    let mats = rig.materials().map_err(BenchError::Setup)?;
    World::new(storage.buffers(), rig.config(), mats).map_err(BenchError::Setup)
}

fn settle(
    rig: &mut SettledBox,
    world: &mut World<'_>,
    steps: u64,
    exec: &Threads,
    progress: &mut impl FnMut(u64, &World<'_>),
) -> Result<(), BenchError> {
    let model = PaperModel::default();
    let mut done = 0;
    while done < steps {
        // Progress reports come between blocks of 1000 steps.
        let block = 1000.min(steps - done);
        for _ in 0..block {
            world
                .step_with(&model, &mut (), exec)
                .map_err(BenchError::Step)?;
            let _ = rig.control(world);
        }
        done += block;
        if done % 1000 == 0 {
            progress(done, world);
        }
    }
    Ok(())
}

/// Settle the reference packing and hand the settled world to `f`, with the bytes of storage it
/// uses. Clumps start from the same lattice and settle for the same number of steps as spheres.
pub fn with_settled<T>(
    opts: &BenchOptions,
    mut progress: impl FnMut(u64, &World<'_>),
    f: impl FnOnce(&mut World<'_>, usize, &Threads) -> T,
) -> Result<T, BenchError> {
    let exec = Threads::new(opts.threads).map_err(BenchError::Threads)?;
    let mut rig = SettledBox::new(opts.count, opts.particle, opts.settle_steps);
    rig.rolling_friction = opts.rolling_friction;
    let (b, s) = rig.capacity();
    let cap = Capacity::for_particles(b, s);
    let mut storage = HeapStorage::new(cap);
    let mut world = new_world(&mut storage, &rig)?;
    rig.setup(&mut world).map_err(BenchError::Setup)?;
    settle(
        &mut rig,
        &mut world,
        opts.settle_steps,
        &exec,
        &mut progress,
    )?;
    Ok(f(&mut world, cap.bytes(), &exec))
}

/// Run the benchmark; `progress` sees the world every 1000 settling steps.
pub fn run(
    opts: &BenchOptions,
    progress: impl FnMut(u64, &World<'_>),
) -> Result<BenchReport, BenchError> {
    let t0 = Instant::now();
    let mut t_settle = 0.0;
    let result = with_settled(opts, progress, |world, bytes, exec| {
        t_settle = t0.elapsed().as_secs_f64();
        let model = PaperModel::default();
        // The timed stage, alternating with the 1-thread baseline when asked.
        let (mut timed, mut base, mut rebuilds) = (0.0, 0.0, 0);
        let mut done = 0;
        while done < opts.timed_steps {
            let block = if opts.baseline {
                BASELINE_BLOCK.min(opts.timed_steps - done)
            } else {
                opts.timed_steps
            };
            let r1 = world.stats().rebuilds;
            let t1 = Instant::now();
            for _ in 0..block {
                world.step_with(&model, &mut (), exec)?;
            }
            timed += t1.elapsed().as_secs_f64();
            rebuilds += world.stats().rebuilds - r1;
            if opts.baseline {
                let t2 = Instant::now();
                for _ in 0..block {
                    world.step_with(&model, &mut (), &())?;
                }
                base += t2.elapsed().as_secs_f64();
            }
            done += block;
        }
        // With a baseline the end state is after both stages' steps.
        let (contacts, wall_contacts) = (contacts_per_particle(world), world.stats().wall_contacts);
        let kinetic = world.kinetic_energy();
        let n = world.bodies().len();
        let baseline =
            (opts.baseline && base > 0.0).then(|| n as f64 * opts.timed_steps as f64 / base);
        let ns = world.spheres().len();
        Ok::<_, StepError>(BenchReport {
            particle: match opts.particle {
                Particle::Sphere => "sphere",
                Particle::Clump9 => "clump9",
            },
            particles: n,
            spheres: ns,
            threads: opts.threads,
            settle_steps: opts.settle_steps,
            timed_steps: opts.timed_steps,
            settle_wall_time_s: t_settle,
            timed_wall_time_s: timed,
            particle_steps_per_s: n as f64 * opts.timed_steps as f64 / timed,
            sphere_steps_per_s: ns as f64 * opts.timed_steps as f64 / timed,
            baseline_1_thread_particle_steps_per_s: baseline,
            speedup_vs_1_thread: baseline.map(|b| n as f64 * opts.timed_steps as f64 / timed / b),
            contacts_per_particle: contacts,
            wall_contacts,
            kinetic_energy_j: kinetic,
            timed_rebuilds: rebuilds,
            memory_bytes: bytes,
            bytes_per_sphere: chufa_core::BYTES_PER_SPHERE,
            bytes_per_pair: chufa_core::BYTES_PER_PAIR,
            bytes_per_body: chufa_core::BYTES_PER_BODY,
            bytes_per_wall_pair: chufa_core::BYTES_PER_WALL_PAIR,
        })
    })?;
    result.map_err(BenchError::Step)
}

/// Why the benchmark failed.
#[derive(Debug)]
pub enum BenchError {
    /// Set-up failed.
    Setup(chufa_core::Error),
    /// A step failed.
    Step(StepError),
    /// The thread pool could not start.
    Threads(String),
}

impl std::fmt::Display for BenchError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BenchError::Setup(e) => write!(f, "set-up failed: {e}"),
            BenchError::Step(e) => write!(f, "simulation failed: {e}"),
            BenchError::Threads(e) => write!(f, "{e}"),
        }
    }
}
