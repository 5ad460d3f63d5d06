//! # chufa-seed-meter-controller
//!
//! A seed-meter controller simulator that embeds the whole chufa seed-meter simulation
//! ([`chufa_rigs::seed_meter`]) with **no std and no allocator** (issue 8, "The embedding"; the
//! controller author's guide is `docs/embedding.md`).
//!
//! - [`MeterStorage`] is the world's storage, a [`StaticStorage`] whose capacities are chosen at
//!   compile time ([`SEEDS`] seeds of one sphere each, [`PAIRS`] listed pairs, [`WALL_PAIRS`]
//!   listed seed–wall pairs, [`CELLS`] grid cells). `MeterStorage::new()` is `const`, so it can
//!   initialise a `static`.
//! - [`ControllerSim`] borrows that storage and holds the rest: the [`World`], the
//!   [`SeedMeter`] rig (with seed recycling, so the hopper never empties), its [`Suction`] hook,
//!   the contact model and a [`SpacingController`].
//! - [`ControllerSim::step_period`] advances one control period ([`CONTROL_PERIOD_S`], 1 ms of
//!   simulated time), reads the release events of that period and runs the controller, which
//!   sets the disc speed for the next period: feed-forward (the speed that gives the nominal
//!   spacing at the current travel speed) times (1 + a PI correction on the measured spacing of
//!   released seeds).
//!
//! Where the storage lives is the caller's choice, and none of it needs `unsafe` in this
//! workspace: on the stack (`let mut s = MeterStorage::new();`), in a
//! `static S: std::sync::Mutex<MeterStorage>` on a host (the ramp test does this), or on a
//! microcontroller in a `static_cell::ConstStaticCell` (`take()` gives a `&'static mut` once,
//! without building the value on the stack first) or a `cortex_m::singleton!`; those crates
//! contain the one `unsafe` block such a placement needs, this crate contains none.
#![no_std]

use chufa_contact::PaperModel;
use chufa_core::{Error, ParamError, Rig, StaticStorage, StepError, World};
use chufa_rigs::seed_meter::{Release, SeedMeter, SeedMeterParams, Suction};

/// Seeds (bodies, each one sphere: the mean seed's equivalent sphere) the storage holds.
pub const SEEDS: usize = 60;
/// Listed sphere pairs: 12 per sphere plus 64, the workstation runner's allowance.
pub const PAIRS: usize = 12 * SEEDS + 64;
/// Listed sphere–wall pairs: 4 per sphere plus 64.
pub const WALL_PAIRS: usize = 4 * SEEDS + 64;
/// Grid cells (plus the one end marker), the workstation runner's minimum.
pub const CELLS: usize = 4096 + 1;
/// The world's storage, capacities fixed at compile time.
pub type MeterStorage = StaticStorage<SEEDS, SEEDS, PAIRS, WALL_PAIRS, CELLS>;
/// One control period, s of simulated time.
pub const CONTROL_PERIOD_S: f64 = 1e-3;

/// A PI spacing controller on the disc speed.
///
/// Feed-forward: rpm_ff = 60 v / (holes × X_ref), the speed at which one hole passes the cut-off
/// per X_ref of travel. Correction: at each release whose spacing to the previous one (the ground
/// distance travelled between them, [`Release::travel_m`]) is a single in the ISO 7256-1 sense
/// (0.5 X_ref < s ≤ 1.5 X_ref; misses and multiples say nothing about the disc speed), the
/// relative error e = (s − X_ref) / X_ref updates c = kp e + Σ ki e, and the command is
/// rpm_ff (1 + c).
///
/// Gains ([`SpacingController::new`]): kp = 0.3, ki = 0.1 per release. The plant is static in
/// relative terms (s / X_ref ≈ 1 − c at a given speed) and measured once per release, one
/// interval late, so the loop e ← e − (kp Δe + ki e) removes a constant bias with a time
/// constant of 1 / ki = 10 releases (1.2 s at 50 rpm, 2 s at 30 rpm) and, with kp + ki = 0.4 < 1,
/// never over-corrects a single seed's jitter (a gain of 1 would be dead-beat on a noiseless
/// plant and pass every jitter on in full). Anti-windup: the integral is held within ±0.1 and
/// the correction within ±[`SpacingController::limit`] (0.2): the feed-forward does the work.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpacingController {
    /// Nominal spacing X_ref, m.
    pub nominal_spacing_m: f64,
    /// Holes on the disc.
    pub holes: usize,
    /// Proportional gain (per unit relative spacing error).
    pub kp: f64,
    /// Integral gain per release (per unit relative spacing error).
    pub ki: f64,
    /// Largest |correction|, relative.
    pub limit: f64,
    integral: f64,
    correction: f64,
    last_travel: Option<f64>,
    singles: usize,
    last_spacing: f64,
}

impl SpacingController {
    /// A controller holding `nominal_spacing_m` with a disc of `holes` holes, kp = 0.3,
    /// ki = 0.1, limit 0.2 (see the type's documentation for why).
    pub fn new(nominal_spacing_m: f64, holes: usize) -> Self {
        SpacingController {
            nominal_spacing_m,
            holes,
            kp: 0.3,
            ki: 0.1,
            limit: 0.2,
            integral: 0.0,
            correction: 0.0,
            last_travel: None,
            singles: 0,
            last_spacing: f64::NAN,
        }
    }

    /// The feed-forward disc speed for travel speed `kmh`, rpm.
    pub fn feed_forward_rpm(&self, kmh: f64) -> f64 {
        60.0 * (kmh / 3.6) / (self.holes as f64 * self.nominal_spacing_m)
    }

    /// Take one release event into account.
    pub fn on_release(&mut self, r: &Release) {
        if let Some(d0) = self.last_travel {
            let s = r.travel_m - d0;
            let x = self.nominal_spacing_m;
            self.last_spacing = s;
            if s > 0.5 * x && s <= 1.5 * x {
                let e = (s - x) / x;
                self.integral = (self.integral + self.ki * e).clamp(-0.1, 0.1);
                self.correction = (self.kp * e + self.integral).clamp(-self.limit, self.limit);
                self.singles += 1;
            }
        }
        self.last_travel = Some(r.travel_m);
    }

    /// The disc speed command for travel speed `kmh`, rpm.
    pub fn command_rpm(&self, kmh: f64) -> f64 {
        self.feed_forward_rpm(kmh) * (1.0 + self.correction)
    }

    /// The current relative correction c.
    pub fn correction(&self) -> f64 {
        self.correction
    }

    /// Spacings classified as singles so far (those the controller used).
    pub fn singles(&self) -> usize {
        self.singles
    }

    /// The last measured spacing, m (NaN before the second release).
    pub fn last_spacing_m(&self) -> f64 {
        self.last_spacing
    }
}

/// What one control period did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PeriodReport {
    /// Simulated time at the end of the period, s.
    pub time_s: f64,
    /// Release events that happened in the period.
    pub new_releases: usize,
    /// Disc speed commanded for the next period, rpm.
    pub disc_rpm: f64,
    /// Sphere–sphere plus sphere–wall contacts at the end of the period.
    pub contacts: usize,
}

/// The memory the simulation state takes, bytes (`core::mem::size_of`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MemoryReport {
    /// The world's buffers ([`MeterStorage`]).
    pub storage: usize,
    /// The [`World`] (counters, walls, materials, configuration).
    pub world: usize,
    /// The [`SeedMeter`] rig (settings, seeds' state, event records).
    pub rig: usize,
    /// The [`Suction`] hook.
    pub hook: usize,
    /// All of [`ControllerSim`] plus the storage.
    pub total: usize,
}

/// The whole meter simulation and its controller, in caller-supplied storage.
pub struct ControllerSim<'a> {
    world: World<'a>,
    rig: SeedMeter,
    hooks: Suction,
    model: PaperModel,
    controller: SpacingController,
    travel_kmh: f64,
    steps_per_period: u32,
    seen: usize,
    peak_contacts: usize,
}

impl<'a> ControllerSim<'a> {
    /// The meter of `params` (Jinong 1 seeds, poured with random `seed`) in `storage`, with seed
    /// recycling switched on, a time step that divides the control period (the largest at most
    /// the rig's 0.3 Rayleigh steps) and the controller holding the nominal spacing of `params`
    /// (its travel speed over holes × disc revolutions per second). The disc starts at
    /// `params.disc_rpm`. Errors: bad parameters ([`Error::Param`]) and too many seeds for the
    /// storage ([`Error::Capacity`]).
    pub fn new(
        storage: &'a mut MeterStorage,
        params: SeedMeterParams,
        seed: u64,
    ) -> Result<Self, Error> {
        let params = SeedMeterParams {
            recycle_seeds: true,
            ..params
        };
        let mut rig = SeedMeter::with_variety(&chufa_seeds::Jinong1, params, seed)?;
        let n = libm_ceil(CONTROL_PERIOD_S / rig.dt);
        rig.dt = CONTROL_PERIOD_S / n as f64;
        let mut world = World::new(storage.buffers(), rig.config(), rig.materials()?)?;
        rig.setup(&mut world)?;
        let hooks = rig.suction();
        let controller = SpacingController::new(rig.nominal_spacing_m(), params.holes);
        Ok(ControllerSim {
            world,
            rig,
            hooks,
            model: PaperModel::default(),
            controller,
            travel_kmh: params.travel_speed_kmh,
            steps_per_period: n,
            seen: 0,
            peak_contacts: 0,
        })
    }

    /// Set the travel speed from the next step on, km/h ((0, 30]).
    pub fn set_travel_speed_kmh(&mut self, kmh: f64) -> Result<(), ParamError> {
        self.rig.set_travel_speed_kmh(kmh)?;
        self.travel_kmh = kmh;
        Ok(())
    }

    /// Advance one control period: step the world (the rig's control and the suction run at
    /// every step), read the period's release events into the controller and set the disc speed
    /// it commands. A [`StepError`] (e.g. [`StepError::Capacity`] when the pair list is full)
    /// leaves the world in the state of the failed step.
    pub fn step_period(&mut self) -> Result<PeriodReport, StepError> {
        for _ in 0..self.steps_per_period {
            self.world.step(&self.model, &mut self.hooks)?;
            self.rig.control(&mut self.world);
            let s = self.world.stats();
            self.peak_contacts = self.peak_contacts.max(s.contacts + s.wall_contacts);
        }
        let new = self.rig.releases_since(self.seen);
        let new_releases = new.len();
        for r in new {
            self.controller.on_release(r);
        }
        self.seen += new_releases;
        let rpm = self
            .controller
            .command_rpm(self.travel_kmh)
            .clamp(1.0, 120.0);
        // The clamp keeps rpm in the valid range, so this cannot fail.
        let _ = self.rig.set_disc_rpm(&mut self.world, rpm);
        let s = self.world.stats();
        Ok(PeriodReport {
            time_s: self.world.time(),
            new_releases,
            disc_rpm: rpm,
            contacts: s.contacts + s.wall_contacts,
        })
    }

    /// The world (read only).
    pub fn world(&self) -> &World<'a> {
        &self.world
    }

    /// The rig: events ([`SeedMeter::releases`], [`SeedMeter::landings`]), speeds.
    pub fn rig(&self) -> &SeedMeter {
        &self.rig
    }

    /// The controller.
    pub fn controller(&self) -> &SpacingController {
        &self.controller
    }

    /// Release events read by the controller so far.
    pub fn releases_read(&self) -> usize {
        self.seen
    }

    /// Time steps per control period.
    pub fn steps_per_period(&self) -> u32 {
        self.steps_per_period
    }

    /// Most contacts (sphere–sphere plus sphere–wall) seen after any step.
    pub fn peak_contacts(&self) -> usize {
        self.peak_contacts
    }

    /// The memory the simulation state takes.
    pub fn memory() -> MemoryReport {
        let storage = core::mem::size_of::<MeterStorage>();
        MemoryReport {
            storage,
            world: core::mem::size_of::<World<'static>>(),
            rig: core::mem::size_of::<SeedMeter>(),
            hook: core::mem::size_of::<Suction>(),
            total: storage + core::mem::size_of::<ControllerSim<'static>>(),
        }
    }
}

/// The travel speed of a linear ramp from `from` to `to` km/h that starts at `start_s` and lasts
/// `duration_s`, at time `t` (constant before and after), km/h.
pub fn ramp_kmh(t: f64, start_s: f64, duration_s: f64, from: f64, to: f64) -> f64 {
    let f = ((t - start_s) / duration_s).clamp(0.0, 1.0);
    from + f * (to - from)
}

/// ⌈x⌉ for a positive `x` of modest size, without `libm`.
fn libm_ceil(x: f64) -> u32 {
    let n = x as u32;
    if (n as f64) < x { n + 1 } else { n.max(1) }
}
