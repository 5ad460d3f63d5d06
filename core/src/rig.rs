//! The [`Rig`] trait: an experiment as a simulation (sets up a world, drives walls through
//! phases, measures named outputs), and [`run_rig`], the generic driver every front end uses.

use crate::contact::{ContactModel, Hooks};
use crate::error::{Error, StepError};
use crate::exec::Executor;
use crate::material::MaterialTable;
use crate::world::{World, WorldConfig};

/// One measured output of a rig.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OutputSpec {
    /// JSON key, with its unit in the name where it has one (`max_shear_stress_kpa`).
    pub key: &'static str,
    /// Unit, e.g. `"kPa"` or `"1"`.
    pub unit: &'static str,
    /// One line on what it is.
    pub doc: &'static str,
}

/// What a rig tells the driver after a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    /// Keep stepping.
    Continue,
    /// The experiment is over; outputs are ready.
    Done,
}

/// An experiment. A rig owns its phase state (so that a checkpoint of the rig plus the world
/// resumes it), never the world itself.
pub trait Rig {
    /// Name as the command line spells it (`free-fall`, `direct-shear`).
    fn name(&self) -> &'static str;
    /// The outputs it measures.
    fn outputs(&self) -> &'static [OutputSpec];
    /// The materials and pair table the rig's world uses.
    fn materials(&self) -> Result<MaterialTable, Error>;
    /// World settings (time step, domain, skin).
    fn config(&self) -> WorldConfig;
    /// Bodies and spheres the world must hold.
    fn capacity(&self) -> (usize, usize);
    /// Populate an empty world made from [`Rig::materials`] and [`Rig::config`]: add bodies and
    /// walls.
    fn setup(&mut self, world: &mut World<'_>) -> Result<(), Error>;
    /// Called after every step: drive walls, advance phases, record measurements.
    fn control(&mut self, world: &mut World<'_>) -> Control;
    /// The value of output `key` once done (or the current estimate), `None` if unknown.
    fn output(&self, key: &str) -> Option<f64>;
    /// Name of the current phase, for progress displays.
    fn phase(&self) -> &'static str {
        "run"
    }
    /// Upper bound on the steps the rig needs, for progress bars and a runaway guard.
    fn max_steps(&self, world: &World<'_>) -> u64;
    /// Quantities sampled over time (the columns of `series.csv` after the time).
    fn series(&self) -> &'static [OutputSpec] {
        &[]
    }
    /// Current values of [`Rig::series`], in order, into `values` (as long as the series).
    fn sample(&self, _world: &World<'_>, _values: &mut [f64]) {}
    /// Write the rig's phase state (what changes during a run) into `out`; returns how many values
    /// it wrote. With the world's state this is all a checkpoint needs to resume the rig.
    fn save_state(&self, _out: &mut [f64]) -> usize {
        0
    }
    /// Restore the phase state written by [`Rig::save_state`].
    fn load_state(&mut self, _state: &[f64]) -> Result<(), Error> {
        Ok(())
    }
}

/// Room for a rig's phase state in a checkpoint.
pub const MAX_RIG_STATE: usize = 64;

/// Drive `rig` in `world` until it is done or `max_steps` pass, stepping on `exec`; returns the
/// steps taken. The `on_step` callback sees the world after each step (progress, series,
/// checkpoints) and may stop the run early by returning `false`.
pub fn run_rig<R: Rig + ?Sized, M: ContactModel, H: Hooks, E: Executor>(
    rig: &mut R,
    world: &mut World<'_>,
    model: &M,
    hooks: &mut H,
    exec: &E,
    max_steps: u64,
    mut on_step: impl FnMut(&World<'_>, &R) -> bool,
) -> Result<u64, StepError> {
    let mut n = 0;
    while n < max_steps {
        world.step_with(model, hooks, exec)?;
        n += 1;
        if rig.control(world) == Control::Done || !on_step(world, rig) {
            break;
        }
    }
    Ok(n)
}
