//! The direct shear test of Section 5.1: a cylindrical box (inner diameter 61.8 mm, height 20 mm)
//! split at mid-height, filled by pouring seeds (to its rim, struck level, or to a given sample
//! mass: [`Fill`]), loaded by a servo-controlled top plate to `normal_stress_kpa`, then sheared by
//! moving the lower half at a constant speed.
//! The shear stress is the horizontal force the seeds exert on the upper half (ring, its flange
//! and the top plate) over the box's cross-section.
//!
//! The geometry, walls in this order:
//! 0. the bottom (a plane, moving with the lower ring);
//! 1. the lower ring (a cylinder, z in [0, H/2]);
//! 2. the lower ring's top face (an annulus at z = H/2, moving): seeds of the upper half that the
//!    offset leaves above it rest on it, as on the real box's wall top;
//! 3. the upper ring's bottom face (an annulus at z = H/2, fixed), likewise for the lower half;
//! 4. the upper ring (a cylinder from H/2 up to the top of the pouring column, fixed): the seeds
//!    are poured into it, so it is taller than the real ring, and nothing escapes;
//! 5. the top plate (a plane facing down), placed on the bed (struck level, for a level fill)
//!    and servo-controlled.
//!
//! The servo sets the plate's vertical speed from the relative stress error
//! e = (σ − σ₀)/σ₀ of a 1 ms low-pass filtered plate stress: v = K_p (e + ∫e dt / T_i),
//! K_p = 0.02 m/s, T_i = 20 ms, capped at 0.05 m/s; the plate approaches at the cap while
//! e < −0.5, and the integral runs only while shearing (to follow dilation), bounded. With a bed stiffness of about 7·10⁸ Pa/m (Hertz contacts of 9-sphere
//! seeds at 200 kPa, 2.5 seed layers) the loop's time constant is 5–10 ms, an order above the
//! bed's contact period (≈ 0.4 ms), so the plate follows dilation without ringing.
//!
//! The peak is taken from the shear stress averaged over windows of 0.25 mm of displacement
//! ([`WINDOW_M`]): single steps carry the rattle of individual contacts (a few hundred seeds
//! against the box), which is not shear strength.

use crate::pour::{LineFit, Pour, Region, at_rest, seed_density, top_of};
use chufa_core::glam::DVec3;
use chufa_core::{
    Control, Error, MaterialTable, OutputSpec, ParamError, Rig, Wall, WallShape, World, WorldConfig,
};
use chufa_seeds::Variety;

/// Shear displacement over which the stress is averaged before taking the peak, m.
pub const WINDOW_M: f64 = 2.5e-4;
/// Servo gain: plate speed per unit relative stress error, m/s.
pub const SERVO_GAIN_M_S: f64 = 0.02;
/// Servo integral time, s.
pub const SERVO_INTEGRAL_S: f64 = 0.02;
/// The inertial number below which a shear is quasi-static (GDR MiDi 2004): the friction law
/// μ(I) = μs + (μ2 − μs)/(I0/I + 1) with I0 ≈ 0.28 and μ2 − μs ≈ 0.26 then exceeds μs by under
/// 0.001. The fast profile shears at half of it; a faster shear is run but noted.
pub const QUASI_STATIC_INERTIAL_NUMBER: f64 = 1e-3;

/// Servo speed cap, m/s.
pub const SERVO_MAX_M_S: f64 = 0.05;
/// Time constant of the plate stress filter, s.
pub const STRESS_FILTER_S: f64 = 1e-3;
/// Seeds count as poured once their kinetic energy is below that of the whole sample moving at
/// this speed, m/s (fast profile).
pub const REST_SPEED_M_S: f64 = 0.01;
/// The fast profile starts shearing once the plate stress averaged over [`LOAD_AVERAGE_S`] is
/// within this fraction of the target (the 1 ms-filtered stress rattles by ±7 % at 200 kPa).
pub const LOAD_TOLERANCE: f64 = 0.03;
/// Time constant of the averaged stress of [`LOAD_TOLERANCE`], s.
pub const LOAD_AVERAGE_S: f64 = 0.01;
/// The paper profile's rolling-creep dose of the loaded bed, its step times its load time
/// (5e-7 s × (2.5 s − 2.0 s)), s². Rolling friction lets a seed under a held couple turn at up
/// to M dt / I ([`DirectShear::rolling_creep_number`]), so the creep a loaded bed compacts by
/// goes with dt × (time under load), the sum of dt² over the load's steps. The fast profile's
/// load ends once it has had this dose with the stress within 10 % of the target, even if the
/// stress has not settled within [`LOAD_TOLERANCE`]: the P servo trails a creeping bed by a
/// steady error (the creep rate over its gain), and the paper profile shears at 2.5 s with its
/// bed at 94–97.5 % of the target. Without the cap, equivalent spheres at 100 kPa (CI size)
/// loaded up to 2 s and sank 3 mm.
pub const PAPER_LOAD_CREEP_DOSE_S2: f64 = 5e-7 * 0.5;

/// Solid fraction of [`DirectShear::default_sample_mass`], the default of sessions before the
/// level fill: Jinong 1 9-sphere seeds poured into this box settle at a solid fraction of about
/// 0.41 (the 61.8 mm box is only seven seeds wide) and compact to about 0.5 under load, so 0.45 of
/// the box volume fills it to about 17 mm once loaded. It does not carry over to other shapes:
/// Jinong 2's flat seeds (13.7 × 8.0 × 5.8 mm) stack denser and loaded 7 of 12 samples below
/// the shear plane, which is why [`Fill::Level`] is the default now.
pub const DEFAULT_SOLID_FRACTION: f64 = 0.45;
/// Seeds poured for [`Fill::Level`], as a solid fraction of the box volume: more than the shapes
/// tried fill the box with once struck and loaded (Jinong 1 9-sphere seeds 45.7 g, a solid
/// fraction of about 0.57; Jinong 3 38.3 g, about 0.54; Jinong 2's flat seeds 53.5 g, about
/// 0.70, the closest, with 9 seeds struck), so the poured bed rises above the rim. A bed that does not
/// reach it strikes nothing: `struck_seeds` = 0 says so, and `sample_height_mm` how high it
/// loaded.
pub const LEVEL_FILL_SOLID_FRACTION: f64 = 0.75;
/// Rolling creep number ([`DirectShear::rolling_creep_number`]) the fast profile's shear may
/// always reach. Equivalent spheres of Jinong 1 at 100 kPa (8 mm, six pours each, the earlier
/// 45 % mass fill, peak/residual kPa): C = 4.0 (0.3 of the Rayleigh step) 44.2/27.4,
/// C = 2.7 56.0/44.2, C = 2.0 61.8/51.7, C = 1.3 74.6/58.5, C = 0.44 67.7/57.5, and the paper profile (C = 1.0) 72.6/64.7: the
/// strength falls steadily above C ≈ 1.3 and does not move beyond the noise below it.
pub const MAX_ROLLING_CREEP: f64 = 1.0;
/// The paper profile's time step over its shear speed, 5e-7 s / 0.002 m/s, s²/m. The rolling
/// creep per metre sheared is proportional to dt / v, so a fast shear at this ratio or below
/// creeps no more than the paper's (and EDEM's, whose uncapped couple creeps likewise) does.
pub const PAPER_DT_PER_SPEED: f64 = 5e-7 / 0.002;
/// Overlap guard of the bulk rigs (fraction of the smaller radius). Hertz contacts of the
/// paper's seeds (G = 165 MPa) under 200 kPa overlap by about 9 % on average at the smallest
/// spheres and force chains carry several times the mean (27 % at five times, 39 % measured);
/// the Plackett–Burman screen's low level G = 30 MPa multiplies overlaps by 3.1. EDEM runs such
/// cases without complaint, so the bulk rigs allow up to a full radius, report the largest
/// overlap (`max_overlap_pct`) so that nobody mistakes it for a small-strain result, and still
/// stop a blow-up, which overshoots any bound within steps.
pub const OVERLAP_GUARD: f64 = 1.0;

const BOTTOM: usize = 0;
const LOWER_RING: usize = 1;
const LOWER_FLANGE: usize = 2;
const UPPER_FLANGE: usize = 3;
const UPPER_RING: usize = 4;
const PLATE: usize = 5;

/// How the box is filled.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fill {
    /// As the paper's laboratory did ("evenly filled ... and the surface was smoothed"): pour
    /// [`LEVEL_FILL_SOLID_FRACTION`] of the box volume, and once the seeds rest (at the fixed
    /// load time in the paper profile) strike off those whose centre lies above the rim. The
    /// mass left is an output, as the paper's was weighed
    /// (Jinong 1 9-sphere seeds: 45.7 g, 21 mm high under 100 kPa; Jinong 2 53.5 g, 20.0 mm;
    /// Jinong 3 38.3 g, 20.1 mm).
    Level,
    /// Pour this mass, kg (EDEM's way: the paper generated its recorded test mass).
    Mass(f64),
}

/// How the rig moves from phase to phase.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Timing {
    /// The paper's: load at `load_at_s`, shear from `shear_at_s` (2 s and 2.5 s in EDEM).
    Fixed {
        /// When the plate is placed and the servo starts, s.
        load_at_s: f64,
        /// When the lower box starts moving, s.
        shear_at_s: f64,
    },
    /// By criteria: load once the poured seeds are at rest ([`REST_SPEED_M_S`]), shear once the
    /// stress holds ([`LOAD_TOLERANCE`]).
    Settled,
}

const OUTPUTS: &[OutputSpec] = &[
    OutputSpec {
        key: "max_shear_stress_kpa",
        unit: "kPa",
        doc: "peak of the shear stress (0.25 mm window means) on the shear plane",
    },
    OutputSpec {
        key: "residual_shear_stress_kpa",
        unit: "kPa",
        doc: "mean shear stress over the second half of the displacement (far less noisy than the peak)",
    },
    OutputSpec {
        key: "shear_displacement_at_max_mm",
        unit: "mm",
        doc: "displacement of the lower box at the peak",
    },
    OutputSpec {
        key: "normal_stress_kpa",
        unit: "kPa",
        doc: "mean measured plate stress while shearing (the servo's achievement)",
    },
    OutputSpec {
        key: "sample_mass_g",
        unit: "g",
        doc: "mass of the seeds in the box (after the strike of a level fill)",
    },
    OutputSpec {
        key: "struck_seeds",
        unit: "1",
        doc: "seeds a level fill struck off above the rim (0 for a given mass, or a bed short of the rim)",
    },
    OutputSpec {
        key: "sample_height_mm",
        unit: "mm",
        doc: "height of the loaded sample when shearing starts",
    },
    OutputSpec {
        key: "max_overlap_pct",
        unit: "%",
        doc: "largest contact overlap while shearing, % of the smaller sphere radius",
    },
    OutputSpec {
        key: "inertial_number",
        unit: "1",
        doc: "(v/H) d sqrt(rho/sigma): below 1e-3 the shear is quasi-static",
    },
    OutputSpec {
        key: "rolling_creep_number",
        unit: "1",
        doc: "(30/pi) mu_r sigma dt / (rho d v): the rolling friction's time-step creep against the shear's rotation; the fast profile holds it at most at 1 or at the paper profile's, whichever is larger",
    },
    OutputSpec {
        key: "shear_dt_s",
        unit: "s",
        doc: "time step while loading and shearing",
    },
    OutputSpec {
        key: "load_time_s",
        unit: "s",
        doc: "from the plate's placement to the start of the shear (the fast profile stops at the paper profile's creep dose)",
    },
];

const SERIES: &[OutputSpec] = &[
    OutputSpec {
        key: "shear_displacement_mm",
        unit: "mm",
        doc: "displacement of the lower box",
    },
    OutputSpec {
        key: "shear_stress_kpa",
        unit: "kPa",
        doc: "horizontal force on the upper half over the box section",
    },
    OutputSpec {
        key: "normal_stress_kpa",
        unit: "kPa",
        doc: "filtered plate stress",
    },
    OutputSpec {
        key: "plate_height_mm",
        unit: "mm",
        doc: "top plate above the box bottom (0 before loading)",
    },
    OutputSpec {
        key: "upper_ring_shear_kpa",
        unit: "kPa",
        doc: "part of the shear stress carried by the upper ring's wall",
    },
    OutputSpec {
        key: "upper_flange_shear_kpa",
        unit: "kPa",
        doc: "part carried by the upper ring's bottom face and rim edge",
    },
    OutputSpec {
        key: "plate_shear_kpa",
        unit: "kPa",
        doc: "part carried by the top plate",
    },
    OutputSpec {
        key: "lower_box_shear_kpa",
        unit: "kPa",
        doc: "horizontal force the seeds exert on the lower box (bottom, ring, face), against the motion",
    },
];

/// A direct shear test.
#[derive(Clone)]
pub struct DirectShear {
    /// The variety (its measured test, Table 6, is what the result is compared with).
    pub variety: &'static dyn Variety,
    /// Material table (seed = 0); the box is of material `box_material`.
    pub materials: MaterialTable,
    /// Material index of the box and plate.
    pub box_material: u8,
    /// The seeds.
    pub pour: Pour,
    /// Target normal stress, Pa.
    pub normal_stress_pa: f64,
    /// Speed of the lower box, m/s.
    pub shear_speed_m_s: f64,
    /// How far the lower box moves, m.
    pub shear_displacement_m: f64,
    /// How the box is filled.
    pub fill: Fill,
    /// Mass of seeds poured, kg (before the strike of a level fill).
    pub sample_mass_kg: f64,
    /// Inner diameter, m.
    pub diameter_m: f64,
    /// Height of the two rings together, m.
    pub height_m: f64,
    /// Phase changes.
    pub timing: Timing,
    /// Time step of pouring, s (and of loading and shearing unless changed after: assign
    /// both with [`DirectShear::set_dt`]).
    pub dt: f64,
    /// Time step while loading and shearing, s: [`DirectShear::dt`] or, in the fast profile,
    /// less ([`DirectShear::limit_shear_dt_by_rolling_creep`]).
    shear_dt: f64,
    n_seeds: usize,
    st: State,
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct State {
    phase: u8,
    phase_start_s: f64,
    integral: f64,
    stress_f: f64,
    held_s: f64,
    max_tau: f64,
    disp_at_max: f64,
    win_sum: f64,
    win_n: f64,
    win_start: f64,
    sample_height: f64,
    sigma_sum: f64,
    sigma_n: f64,
    tau_now: f64,
    disp: f64,
    max_overlap: f64,
    late_sum: f64,
    late_n: f64,
    struck: f64,
    /// Mass in the box once loading starts (0 before), kg.
    mass_in_box: f64,
    /// Sum of dt² over the steps taken under at least half the target stress, s².
    load_dose: f64,
    /// From the plate's placement to the shear's start, s.
    load_time: f64,
}
const STATE_LEN: usize = 22;

const FILL: u8 = 0;
const LOAD: u8 = 1;
const SHEAR: u8 = 2;
const DONE: u8 = 3;
const TOO_LOW: u8 = 4;

impl DirectShear {
    /// A test; checks every parameter against the box and the seeds.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        variety: &'static dyn Variety,
        materials: MaterialTable,
        box_material: u8,
        pour: Pour,
        normal_stress_pa: f64,
        shear_speed_m_s: f64,
        shear_displacement_m: f64,
        fill: Fill,
        timing: Timing,
        dt: f64,
    ) -> Result<Self, ParamError> {
        let (diameter_m, height_m) = (61.8e-3, 20e-3);
        let reach = pour.reach();
        let bad = |field, value, range| {
            Err(ParamError {
                field,
                value,
                range,
            })
        };
        if !(normal_stress_pa > 0.0 && normal_stress_pa <= 5e6) {
            return bad(
                "normal_stress_kpa",
                normal_stress_pa * 1e-3,
                "(0, 5000] kPa",
            );
        }
        if !(shear_speed_m_s > 0.0 && shear_speed_m_s <= 1.0) {
            return bad("shear_speed_m_s", shear_speed_m_s, "(0, 1] m/s");
        }
        if !(shear_displacement_m >= 4.0 * WINDOW_M && shear_displacement_m <= 0.4 * diameter_m) {
            return bad(
                "shear_displacement_mm",
                shear_displacement_m * 1e3,
                "[1, 24.7] mm (four 0.25 mm windows to 40 % of the diameter)",
            );
        }
        if 4.0 * reach > diameter_m {
            return bad(
                "seed size (reach, mm)",
                reach * 1e3,
                "below a quarter of the box diameter (15.4 mm)",
            );
        }
        let rho = seed_density(&materials);
        let box_volume = core::f64::consts::PI * 0.25 * diameter_m * diameter_m * height_m;
        let max_mass = 3.0 * rho * box_volume;
        let sample_mass_kg = match fill {
            Fill::Level => LEVEL_FILL_SOLID_FRACTION * rho * box_volume,
            Fill::Mass(kg) => kg,
        };
        if !(sample_mass_kg >= 10.0 * pour.template.mass && sample_mass_kg <= max_mass) {
            return bad(
                "sample_mass_g",
                sample_mass_kg * 1e3,
                "[10 seeds, 3 box volumes of solid seed] g",
            );
        }
        if let Timing::Fixed {
            load_at_s,
            shear_at_s,
        } = timing
        {
            if !(load_at_s > 0.0 && shear_at_s > load_at_s) {
                return bad("shear_at_s", shear_at_s, "after load_at_s > 0");
            }
        }
        let n_seeds = pour.count_for_mass(sample_mass_kg, 100_000);
        Ok(DirectShear {
            variety,
            materials,
            box_material,
            pour,
            normal_stress_pa,
            shear_speed_m_s,
            shear_displacement_m,
            fill,
            sample_mass_kg,
            diameter_m,
            height_m,
            timing,
            dt,
            shear_dt: dt,
            n_seeds,
            st: State::default(),
        })
    }

    /// The former default sample mass: [`DEFAULT_SOLID_FRACTION`] of the box volume in solid
    /// seed, kg.
    pub fn default_sample_mass(seed_density: f64) -> f64 {
        DEFAULT_SOLID_FRACTION
            * seed_density
            * core::f64::consts::PI
            * 0.25
            * 61.8e-3
            * 61.8e-3
            * 20e-3
    }

    /// Seeds poured (a level fill strikes some of them off).
    pub fn seeds(&self) -> usize {
        self.n_seeds
    }

    /// Box cross-section, m².
    pub fn area(&self) -> f64 {
        core::f64::consts::PI * 0.25 * self.diameter_m * self.diameter_m
    }

    fn radius(&self) -> f64 {
        0.5 * self.diameter_m
    }

    fn region(&self) -> Region {
        Region::Disc {
            center: chufa_core::glam::DVec2::ZERO,
            radius: self.radius() - 1e-4,
        }
    }

    fn z0(&self) -> f64 {
        self.pour.reach() + 2e-4
    }

    fn column_top(&self) -> f64 {
        let per = self.pour.per_layer(&self.region()).max(1);
        let layers = self.n_seeds.div_ceil(per);
        self.z0() + layers as f64 * self.pour.pitch() + self.pour.reach()
    }

    /// Equivalent diameter of the mean seed, m.
    pub fn seed_diameter(&self) -> f64 {
        self.pour.equivalent_diameter(seed_density(&self.materials))
    }

    /// Inertial number of the shear, (v/H) d √(ρ/σ).
    pub fn inertial_number(&self) -> f64 {
        let rho = seed_density(&self.materials);
        self.shear_speed_m_s / self.height_m
            * self.seed_diameter()
            * libm::sqrt(rho / self.normal_stress_pa)
    }

    /// The time step of the load and shear phases, s.
    pub fn shear_dt(&self) -> f64 {
        self.shear_dt
    }

    /// The plate's normal stress as the servo reads it (low-pass filtered), Pa.
    pub fn filtered_normal_stress_pa(&self) -> f64 {
        self.st.stress_f
    }

    /// The load's rolling-creep dose so far, the sum of dt² over its steps under at least half
    /// the target stress, s² (see [`PAPER_LOAD_CREEP_DOSE_S2`]).
    pub fn load_creep_dose_s2(&self) -> f64 {
        self.st.load_dose
    }

    /// Sets the time step of every phase, s (unchecked, as the `dt` field).
    pub fn set_dt(&mut self, dt: f64) {
        self.dt = dt;
        self.shear_dt = dt;
    }

    /// The fast profile's shear step: [`DirectShear::dt`], or less where the rolling creep at the
    /// current speed would exceed both `max_creep` ([`MAX_ROLLING_CREEP`] by default) and the
    /// paper profile's creep at this stress ([`PAPER_DT_PER_SPEED`]): the fast shear creeps no
    /// more than the paper's, or, where the paper creeps less, no more than where the strength
    /// has converged. Call after setting the speed and `dt`.
    /// Without rolling friction there is no creep, and a `max_creep` that is not positive sets
    /// no bound: the step stays at `dt`.
    ///
    /// The load runs at this step too: its creep compacts the sample, which the shear then
    /// reads as strength. Equivalent spheres of Jinong 1 at 100 kPa (`docs/validation.md`,
    /// section 5) loaded at the pouring step (0.3 of Rayleigh, 3.9x this one) stood 19.44 ±
    /// 1.29 mm once loaded against the paper profile's 21.18 ± 0.82 and sheared 9.9 % stronger;
    /// loaded at this step, 20.68 ± 1.19 mm and −2.7 % (82 pours against 45), and with the load
    /// ended at [`PAPER_LOAD_CREEP_DOSE_S2`] as well, 21.17 ± 0.98 mm and −5.5 %.
    pub fn limit_shear_dt_by_rolling_creep(&mut self, max_creep: f64) {
        if max_creep.is_nan() || max_creep <= 0.0 {
            self.shear_dt = self.dt;
            return;
        }
        // Infinite without rolling friction, which leaves `dt`.
        let converged = self.time_step_for_rolling_creep(max_creep);
        let paper = PAPER_DT_PER_SPEED * self.shear_speed_m_s;
        self.shear_dt = self.dt.min(converged.max(paper));
    }

    /// The rolling creep number of shearing at time step `dt`: how fast a seed that rolling
    /// friction should hold turns, against how fast the shear turns it.
    ///
    /// EDEM's rolling friction ([`chufa_contact::ConstantTorque`], and EDEM's own uncapped
    /// couple alike) acts on the angular velocity of the step before: under a held torque a seed
    /// turns by up to ω_c = M dt / I per step, M = μr (d/2) F the couple of one contact. With
    /// F = σ d² (a seed's share of the load) and I = m d²/10, against the shear's rate v/d:
    /// C = ω_c d / v = (30/π) μr σ dt / (ρ d v), with μr the larger of the seed–seed and
    /// seed–box values. The creep is a time-step artefact: it adds rotation the physics does
    /// not have, so a large C weakens the sample ([`MAX_ROLLING_CREEP`] gives the measured
    /// trend). The paper's own profile runs at C ≈ 1 at 100 kPa and 2 at 200 kPa.
    pub fn rolling_creep_number(&self, dt: f64) -> f64 {
        let seed = chufa_contact::materials::SEED;
        let mu_r = self.materials.pair(seed, seed).rolling_friction.max(
            self.materials
                .pair(seed, self.box_material)
                .rolling_friction,
        );
        30.0 / core::f64::consts::PI * mu_r * self.normal_stress_pa * dt
            / (seed_density(&self.materials) * self.seed_diameter() * self.shear_speed_m_s)
    }

    /// The time step at which [`DirectShear::rolling_creep_number`] is `c` (infinite without
    /// rolling friction), s.
    pub fn time_step_for_rolling_creep(&self, c: f64) -> f64 {
        c / self.rolling_creep_number(1.0)
    }

    /// The shear speed at which the inertial number is `i` for this sample and stress, m/s.
    pub fn speed_for_inertial_number(&self, i: f64) -> f64 {
        self.shear_speed_m_s * i / self.inertial_number()
    }

    fn servo(&mut self, world: &mut World<'_>) {
        let dt = world.config().dt;
        let sigma = world.walls()[PLATE].force.z / self.area();
        let a = (dt / STRESS_FILTER_S).min(1.0);
        self.st.stress_f += a * (sigma - self.st.stress_f);
        let e = (self.st.stress_f - self.normal_stress_pa) / self.normal_stress_pa;
        // The integral only serves to follow dilation while shearing; integrating through the
        // loose bed's compaction winds it up and pins the plate above the target. Bounded to a
        // bias of half the speed cap, far above dilation rates (about 1 mm/s).
        if self.st.phase == SHEAR && e.abs() < 0.5 {
            let bound = 0.5 * SERVO_MAX_M_S / SERVO_GAIN_M_S * SERVO_INTEGRAL_S;
            self.st.integral = (self.st.integral + e * dt).clamp(-bound, bound);
        }
        // Far from the target (approach, loose bed) the plate moves at the cap; near it, PI.
        let v = if e < -0.5 {
            -SERVO_MAX_M_S
        } else {
            (SERVO_GAIN_M_S * (e + self.st.integral / SERVO_INTEGRAL_S))
                .clamp(-SERVO_MAX_M_S, SERVO_MAX_M_S)
        };
        world.set_wall_motion(PLATE, DVec3::new(0.0, 0.0, v), DVec3::ZERO);
        // `held_s` holds the slowly averaged stress.
        self.st.held_s += (dt / LOAD_AVERAGE_S).min(1.0) * (sigma - self.st.held_s);
    }

    fn plate_height(world: &World<'_>) -> f64 {
        match world.walls()[PLATE].shape {
            WallShape::Plane { point, .. } => point.z,
            _ => f64::NAN,
        }
    }

    fn start_load(&mut self, world: &mut World<'_>) {
        if self.fill == Fill::Level {
            // A seed stays if its centre lies in the box (what a mass-in-region sensor counts).
            // Striking every seed that rises above the rim instead takes a whole layer off a
            // sample only two seeds high: equivalent spheres then sheared at 13 kPa under
            // 100 kPa, Jinong 1 9-sphere seeds loaded to 15.5 mm at 200 kPa.
            let rim = self.height_m;
            self.st.struck = world.remove_bodies(|_, b, _| b.position.z > rim) as f64;
        }
        self.st.mass_in_box = world.bodies().iter().map(|b| b.mass).sum();
        let top = top_of(world) + 2e-4;
        let w = &mut world.walls_mut()[PLATE];
        w.shape = WallShape::Plane {
            point: DVec3::new(0.0, 0.0, top),
            normal: -DVec3::Z,
        };
        w.pivot = DVec3::new(0.0, 0.0, top);
        w.enabled = true;
        self.st.phase = LOAD;
        self.st.phase_start_s = world.time();
    }

    fn use_shear_dt(&self, world: &mut World<'_>) {
        if world.config().dt != self.shear_dt {
            let mut c = *world.config();
            c.dt = self.shear_dt;
            // Cannot fail: the world's settings were valid, and the shear step is the pouring
            // step or a positive one below it.
            let switched = world.set_config(c);
            debug_assert!(switched.is_ok());
        }
    }

    fn start_shear(&mut self, world: &mut World<'_>) {
        self.st.sample_height = Self::plate_height(world);
        // A sample that does not reach half a seed above the shear plane has nothing to shear
        // (a level fill loads to about 20 mm, 10 mm above it).
        if self.st.sample_height < 0.5 * (self.height_m + self.seed_diameter()) {
            self.st.phase = TOO_LOW;
            return;
        }
        self.use_shear_dt(world);
        self.st.load_time = world.time() - self.st.phase_start_s;
        let v = DVec3::new(self.shear_speed_m_s, 0.0, 0.0);
        for k in [BOTTOM, LOWER_RING, LOWER_FLANGE] {
            world.set_wall_motion(k, v, DVec3::ZERO);
        }
        self.st.phase = SHEAR;
        self.st.phase_start_s = world.time();
        self.st.max_tau = f64::NEG_INFINITY;
    }

    fn measure(&mut self, world: &World<'_>) {
        let w = world.walls();
        let fx = w[UPPER_FLANGE].force.x + w[UPPER_RING].force.x + w[PLATE].force.x;
        let tau = fx / self.area();
        self.st.tau_now = tau;
        self.st.max_overlap = self.st.max_overlap.max(world.stats().max_overlap_fraction);
        self.st.disp = self.shear_speed_m_s * (world.time() - self.st.phase_start_s);
        self.st.sigma_sum += self.st.stress_f;
        self.st.sigma_n += 1.0;
        self.st.win_sum += tau;
        self.st.win_n += 1.0;
        if self.st.disp >= 0.5 * self.shear_displacement_m {
            self.st.late_sum += tau;
            self.st.late_n += 1.0;
        }
        if self.st.disp - self.st.win_start >= WINDOW_M {
            let mean = self.st.win_sum / self.st.win_n;
            if mean > self.st.max_tau {
                self.st.max_tau = mean;
                self.st.disp_at_max = 0.5 * (self.st.win_start + self.st.disp);
            }
            self.st.win_start = self.st.disp;
            self.st.win_sum = 0.0;
            self.st.win_n = 0.0;
        }
    }
}

impl Rig for DirectShear {
    fn name(&self) -> &'static str {
        "direct-shear"
    }
    fn outputs(&self) -> &'static [OutputSpec] {
        OUTPUTS
    }
    fn materials(&self) -> Result<MaterialTable, Error> {
        Ok(self.materials.clone())
    }
    fn config(&self) -> WorldConfig {
        let r = self.radius();
        let side = r + self.shear_displacement_m + 2.0 * self.pour.reach();
        let mut c = WorldConfig::new(
            self.dt,
            DVec3::new(-side, -side, -0.002),
            DVec3::new(
                side + self.shear_displacement_m,
                side,
                self.column_top() + 0.002,
            ),
        );
        c.max_overlap_fraction = OVERLAP_GUARD;
        c
    }
    fn capacity(&self) -> (usize, usize) {
        (
            self.n_seeds,
            self.n_seeds * self.pour.template.spheres.len(),
        )
    }
    fn setup(&mut self, world: &mut World<'_>) -> Result<(), Error> {
        let (r, h, m) = (self.radius(), self.height_m, self.box_material);
        let flange = r + self.shear_displacement_m + 2.0 * self.pour.reach();
        let top = self.column_top();
        let annulus = |z: f64| {
            Wall::new(
                WallShape::Annulus {
                    center: DVec3::new(0.0, 0.0, z),
                    normal: DVec3::Z,
                    inner_radius: r,
                    outer_radius: flange,
                },
                m,
            )
        };
        let cylinder = |z0: f64, z1: f64| {
            Wall::new(
                WallShape::Cylinder {
                    center: DVec3::new(0.0, 0.0, 0.5 * (z0 + z1)),
                    axis: DVec3::Z,
                    radius: r,
                    half_length: 0.5 * (z1 - z0),
                },
                m,
            )
        };
        world.add_wall(Wall::plane(DVec3::ZERO, DVec3::Z, m))?;
        world.add_wall(cylinder(0.0, 0.5 * h))?;
        world.add_wall(annulus(0.5 * h))?;
        world.add_wall(annulus(0.5 * h))?;
        world.add_wall(cylinder(0.5 * h, top))?;
        let mut plate = Wall::plane(DVec3::new(0.0, 0.0, top), -DVec3::Z, m);
        plate.enabled = false;
        world.add_wall(plate)?;
        self.pour
            .fill(world, &self.region(), self.z0(), self.n_seeds)?;
        self.st = State::default();
        Ok(())
    }
    fn control(&mut self, world: &mut World<'_>) -> Control {
        let t = world.time();
        match self.st.phase {
            FILL => {
                let ready = match self.timing {
                    Timing::Fixed { load_at_s, .. } => t >= load_at_s,
                    Timing::Settled => t >= 0.05 && at_rest(world, REST_SPEED_M_S, |_| true),
                };
                if ready {
                    self.start_load(world);
                }
            }
            LOAD => {
                self.use_shear_dt(world);
                self.servo(world);
                if self.st.stress_f >= 0.5 * self.normal_stress_pa {
                    self.st.load_dose += world.config().dt * world.config().dt;
                }
                let ready = match self.timing {
                    Timing::Fixed { shear_at_s, .. } => t >= shear_at_s,
                    Timing::Settled => {
                        let rel =
                            |x: f64| ((x - self.normal_stress_pa) / self.normal_stress_pa).abs();
                        t - self.st.phase_start_s >= 0.05
                            && rel(self.st.stress_f) < 0.1
                            && (rel(self.st.held_s) < LOAD_TOLERANCE
                                || self.st.load_dose >= PAPER_LOAD_CREEP_DOSE_S2)
                    }
                };
                if ready {
                    self.start_shear(world);
                }
            }
            SHEAR => {
                self.servo(world);
                self.measure(world);
                if self.st.disp >= self.shear_displacement_m {
                    self.st.phase = DONE;
                    for k in [BOTTOM, LOWER_RING, LOWER_FLANGE, PLATE] {
                        world.set_wall_motion(k, DVec3::ZERO, DVec3::ZERO);
                    }
                    return Control::Done;
                }
            }
            _ => return Control::Done,
        }
        Control::Continue
    }
    fn output(&self, key: &str) -> Option<f64> {
        let shearing = self.st.phase == SHEAR || self.st.phase == DONE;
        match key {
            "max_shear_stress_kpa" if shearing && self.st.max_tau.is_finite() => {
                Some(self.st.max_tau * 1e-3)
            }
            "shear_displacement_at_max_mm" if shearing && self.st.max_tau.is_finite() => {
                Some(self.st.disp_at_max * 1e3)
            }
            "normal_stress_kpa" if self.st.sigma_n > 0.0 => {
                Some(self.st.sigma_sum / self.st.sigma_n * 1e-3)
            }
            "sample_mass_g" if self.st.mass_in_box > 0.0 => Some(self.st.mass_in_box * 1e3),
            "sample_mass_g" if self.fill != Fill::Level => {
                Some(self.pour.mass_of(self.n_seeds) * 1e3)
            }
            "struck_seeds" => Some(self.st.struck),
            "sample_height_mm" if shearing || self.st.phase == TOO_LOW => {
                Some(self.st.sample_height * 1e3)
            }
            "inertial_number" => Some(self.inertial_number()),
            "rolling_creep_number" => Some(self.rolling_creep_number(self.shear_dt)),
            "shear_dt_s" => Some(self.shear_dt),
            "load_time_s" if shearing => Some(self.st.load_time),
            "max_overlap_pct" if shearing => Some(self.st.max_overlap * 100.0),
            "residual_shear_stress_kpa" if self.st.late_n > 0.0 => {
                Some(self.st.late_sum / self.st.late_n * 1e-3)
            }
            _ => None,
        }
    }
    fn phase(&self) -> &'static str {
        match self.st.phase {
            FILL => "pour",
            LOAD => "load",
            SHEAR => "shear",
            TOO_LOW => "sample below the shear plane (add seeds: sample_mass_g)",
            _ => "done",
        }
    }
    fn max_steps(&self, _world: &World<'_>) -> u64 {
        let t = match self.timing {
            Timing::Fixed { shear_at_s, .. } => shear_at_s,
            // Pouring from the column top, settling and loading: bounded generously (adhesive
            // seeds settle slowly: 1.5 s stopped a quarter of the runs at 400 J/m²).
            Timing::Settled => 4.0 + libm::sqrt(2.0 * self.column_top() / 9.81),
        };
        // The load runs at the shear step, which may be the smaller.
        (t / self.dt.min(self.shear_dt)) as u64
            + (self.shear_displacement_m / (self.shear_speed_m_s * self.shear_dt)) as u64
            + 1000
    }
    fn series(&self) -> &'static [OutputSpec] {
        SERIES
    }
    fn sample(&self, world: &World<'_>, values: &mut [f64]) {
        let plate = if self.st.phase >= LOAD {
            Self::plate_height(world) * 1e3
        } else {
            0.0
        };
        let w = world.walls();
        let kpa = |f: f64| f / self.area() * 1e-3;
        let v = [
            self.st.disp * 1e3,
            self.st.tau_now * 1e-3,
            self.st.stress_f * 1e-3,
            plate,
            kpa(w[UPPER_RING].force.x),
            kpa(w[UPPER_FLANGE].force.x),
            kpa(w[PLATE].force.x),
            -kpa(w[BOTTOM].force.x + w[LOWER_RING].force.x + w[LOWER_FLANGE].force.x),
        ];
        for (o, x) in values.iter_mut().zip(v) {
            *o = x;
        }
    }
    fn save_state(&self, out: &mut [f64]) -> usize {
        let s = &self.st;
        out[..STATE_LEN].copy_from_slice(&[
            s.phase as f64,
            s.phase_start_s,
            s.integral,
            s.stress_f,
            s.held_s,
            s.max_tau,
            s.disp_at_max,
            s.win_sum,
            s.win_n,
            s.win_start,
            s.sample_height,
            s.sigma_sum,
            s.sigma_n,
            s.tau_now,
            s.disp,
            s.max_overlap,
            s.late_sum,
            s.late_n,
            s.struck,
            s.mass_in_box,
            s.load_dose,
            s.load_time,
        ]);
        STATE_LEN
    }
    fn load_state(&mut self, state: &[f64]) -> Result<(), Error> {
        let v = <[f64; STATE_LEN]>::try_from(state).map_err(|_| ParamError {
            field: "direct-shear state",
            value: state.len() as f64,
            range: "22 values",
        })?;
        self.st = State {
            phase: v[0] as u8,
            phase_start_s: v[1],
            integral: v[2],
            stress_f: v[3],
            held_s: v[4],
            max_tau: v[5],
            disp_at_max: v[6],
            win_sum: v[7],
            win_n: v[8],
            win_start: v[9],
            sample_height: v[10],
            sigma_sum: v[11],
            sigma_n: v[12],
            tau_now: v[13],
            disp: v[14],
            max_overlap: v[15],
            late_sum: v[16],
            late_n: v[17],
            struck: v[18],
            mass_in_box: v[19],
            load_dose: v[20],
            load_time: v[21],
        };
        Ok(())
    }
}

/// Fit τ = c + σ tan φ by least squares over `(normal_kpa, shear_kpa)` points; returns
/// (cohesion kPa, friction angle °, R²), or `None` with fewer than two distinct stresses.
pub fn mohr_coulomb(points: &[(f64, f64)]) -> Option<(f64, f64, f64)> {
    let mut fit = LineFit::default();
    for &(x, y) in points {
        fit.add(x, y);
    }
    let (c, slope, r2) = fit.finish()?;
    Some((c, libm::atan(slope).to_degrees(), r2))
}
