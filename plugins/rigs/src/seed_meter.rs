//! The `seed-meter` rig (issue 8): a vertical air-suction (vacuum) disc seed meter for tiger nut
//! seeds, with the ISO 7256-1 spacing indices of what it sows.
//!
//! # Geometry (the rig's frame)
//! - The **disc** is a flat ring (an [`WallShape::Annulus`] without a hole, so its shape does not
//!   change as it turns) in the plane y = 0, centred on the origin, seeds on its +y side. It
//!   turns at `disc_rpm` about +y through the wall's `angular_velocity` and `pivot`, so every
//!   contact with it sees the surface velocity ω × r.
//! - `holes` suction holes sit on the pitch circle of radius R = `pitch_radius_mm`. Hole k's
//!   angular position, measured **from the top (+z) in the direction of rotation**, is
//!   θₖ(t) = φ(t) + 2π k / holes (mod 2π), where the disc's phase φ(t) = ∫ ω dt is integrated
//!   step by step (so the speed may change during a run, [`SeedMeter::set_disc_rpm`]); its
//!   centre is (R sin θ, 0, R cos θ). Holes go down on the +x side, pass the bottom and rise on
//!   the −x side.
//! - The **hopper** is the lower part of a drum concentric with the disc: a bowl of
//!   [`BOWL_SEGMENTS`] flat rectangles tangent to a circle of radius R + reach + 2 mm (reach:
//!   the radius about its centre that holds the largest seed), so the seed bed follows the
//!   holes' path and a carried seed never touches it; it runs from the right wall x = R/2 around
//!   the bottom to the left (x = −R_b, z = 0), with vertical side walls and a front wall
//!   `2.5` mean seed diameters from the disc. The seeds are poured into it from a column above.
//! - Released seeds fall, right of the hopper's right wall (which doubles as the chute's inner
//!   wall), to the **ground**: the plane `drop_height_mm` below the hole centre at the cut-off.
//!   A seed lands when its lowest point reaches that plane (an ideal sticky belt, which the
//!   ISO 7256-1 grease belt approximates: no bounce or roll enters the spacing); its landing
//!   point along the row, in the ground's frame, is x + D(t) with D(t) = ∫ v dt the distance
//!   travelled at v = `travel_speed_kmh` (the meter travels towards +x; the speed may change
//!   during a run, [`SeedMeter::set_travel_speed_kmh`]). Below, a catch floor holds the sown
//!   seeds out of the way.
//! - **Recycling** (`recycle_seeds`, off by default): a seed that has landed is put back at once,
//!   at rest, at the top of the hopper (the first of [`RECYCLE_SLOTS`] drop points near the
//!   front wall, left of the disc centre, that no other seed is within two seed reaches of; if
//!   none is free it waits in the chute and is tried again after the next step). The hopper then
//!   never empties, so a controller can run for as long as it likes with a fixed seed count. It
//!   is a pure function of the state, so runs stay deterministic.
//!
//! # Changing speeds during a run
//! The disc wall's angular velocity (wall 0, [`DISC_WALL`]) is the one source of truth for ω:
//! [`SeedMeter::set_disc_rpm`] sets it with [`World::set_wall_motion`] (which keeps the pair
//! list). The rig and the [`Suction`] hook each integrate the phase φ += ω (t − t_prev) from the
//! disc wall's ω at every step (the hook in [`Hooks::after_forces`] with the step's time, the rig
//! in [`Rig::control`] with the world's time, which is the same value), so both see the same
//! holes bit for bit without sharing state, and the caller's copy of the hook needs no update
//! when the speed changes. [`SeedMeter::set_travel_speed_kmh`] changes v; the ground distance
//! D = ∫ v dt is integrated in [`Rig::control`]. The measured window ([`SeedMeter::window`]) and
//! the ISO summary assume the speeds set at the start; a run that changes them reads the events
//! ([`SeedMeter::releases_since`], [`SeedMeter::landings`]) instead.
//!
//! # Suction ([`Suction`], a [`Hooks`] implementation)
//! A hole whose angle lies outside the cut-off arc [θc, θc + [`SUCTION_OFF_DEG`]) holds the
//! nearest seed sphere whose centre lies, in the disc plane, within the hole radius plus
//! `capture_margin_mm` of the hole centre and whose surface is within
//! [`TOUCH_TOLERANCE_M`] of the disc (touching). It pulls it with F = Δp π (d_hole/2)² (the
//! pressure difference times the covered hole area) along the line from the sphere's centre to
//! the hole centre: for a seed centred on the hole that is the disc normal, and off-centre the
//! pressure on the covered cap of a sphere, normal to its surface, has its resultant through the
//! centre and towards the hole (the in-plane part is what keeps a seed in a real hole's mouth;
//! with a purely normal pull a held sphere rolls on the disc and lags behind its hole: at 6 kPa
//! the default meter then carries 8 seeds in 24 hole passes instead of 20). Each hole
//! holds at most one seed and no seed is held by two holes. Past the cut-off the suction stops
//! and the seed falls; it returns [`SUCTION_OFF_DEG`] later, before the hole re-enters the bed.
//!
//! # Events and outputs
//! A seed is **released** at the step its hole passes the cut-off (the suction lets go; it
//! leaves the disc); a held seed that loses its hole before the cut-off is counted as a drop.
//! Every landing is recorded with the seed's last release time. The measurement starts after a
//! lead-in ([`SETTLE_S`] for the bed to settle plus the travel of a hole from the bottom of the
//! bed to the cut-off, so that every measured hole has passed the settled bed) and lasts
//! `revolutions` turns of the disc: releases in that window count, and landings in the same
//! window shifted by the nominal fall time. The spacings of consecutive landings along the row
//! give the ISO 7256-1 indices ([`iso_indices`], Kachman & Smith 1995), with the nominal spacing
//! X_ref = v / (holes × revolutions per second).
//!
//! With one seed per hole, multiples come only from seeds that reach the ground without a hole
//! (dragged along by a held one or by the disc).
//!
//! # Running
//! The suction is a hook, so the driver must pass it: `let mut hooks = rig.suction();
//! run_rig(&mut rig, &mut world, &model, &mut hooks, &exec, max, on_step)` (a driver that steps
//! with `()` as hooks runs the meter without vacuum).
//!
//! Capacity: at most [`MAX_SEEDS`] seeds, [`MAX_HOLES`] holes, [`MAX_RELEASES`] release events
//! and [`MAX_LANDINGS`] landings; events beyond that are counted
//! ([`SeedMeter::releases_lost`], [`SeedMeter::landings_lost`]), not silently dropped. The rig does not write its (large) event state into
//! checkpoints.

use crate::bulk::rect;
use crate::pour::{Pour, Region, seed_density};
use chufa_core::glam::{DVec2, DVec3};
use chufa_core::{
    Clump, Control, Error, HookContext, Hooks, MaterialTable, OutputSpec, ParamError, Rig, Sphere,
    Wall, WallShape, World, WorldConfig,
};
use core::f64::consts::{PI, TAU};

/// Most holes a disc has.
pub const MAX_HOLES: usize = 64;
/// Most seeds the hopper holds.
pub const MAX_SEEDS: usize = 200;
/// Most release events recorded (a seed may be caught again after a release).
pub const MAX_RELEASES: usize = 512;
/// Most landings recorded (with recycling a seed lands many times).
pub const MAX_LANDINGS: usize = 512;
/// Drop points tried, in order, for a recycled seed.
pub const RECYCLE_SLOTS: usize = 4;
/// Index of the disc among the rig's walls (it is added first).
pub const DISC_WALL: usize = 0;
/// Arc after the cut-off over which a hole has no suction, deg.
pub const SUCTION_OFF_DEG: f64 = 45.0;
/// A seed sphere whose surface is within this of the disc touches it (for suction), m.
pub const TOUCH_TOLERANCE_M: f64 = 0.5e-3;
/// Time the poured bed is given to settle before the measured lead-in, s.
pub const SETTLE_S: f64 = 0.4;
/// Flat segments the hopper's bowl is made of.
pub const BOWL_SEGMENTS: usize = 6;
/// Clearance between a carried seed and the hopper (bowl radius − pitch radius − reach), m.
const CLEARANCE_M: f64 = 2e-3;
/// Gravity the nominal fall time assumes (the world's default), m/s².
const G: f64 = 9.81;

// Walls: the disc, the bowl, right, left and front walls, the catch floor.
const WALLS: usize = 1 + BOWL_SEGMENTS + 4;

/// The settings of a seed meter run, units in the names.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SeedMeterParams {
    /// Disc speed, rpm.
    pub disc_rpm: f64,
    /// Number of suction holes.
    pub holes: usize,
    /// Hole diameter, mm.
    pub hole_diameter_mm: f64,
    /// Radius of the circle the hole centres sit on, mm.
    pub pitch_radius_mm: f64,
    /// Vacuum (pressure difference across a covered hole), kPa.
    pub vacuum_kpa: f64,
    /// Angle from the top, in the direction of rotation, where suction ends, deg.
    pub cutoff_angle_deg: f64,
    /// Travel speed of the planter over the ground, km/h.
    pub travel_speed_kmh: f64,
    /// Height of the ground below the hole centre at the cut-off, mm.
    pub drop_height_mm: f64,
    /// Seeds in the hopper.
    pub seeds: usize,
    /// Disc revolutions measured after the lead-in.
    pub revolutions: f64,
    /// How far beyond the hole's rim a seed centre may lie and still be drawn in, mm.
    pub capture_margin_mm: f64,
    /// Put landed seeds back into the hopper (see the [module](self) documentation).
    pub recycle_seeds: bool,
}

impl Default for SeedMeterParams {
    /// 30 rpm, 12 holes of 5 mm on a 60 mm pitch radius, 4 kPa, cut-off at 90°, 6 km/h, a
    /// 150 mm drop, 60 seeds, 2 revolutions, 2 mm capture margin, no recycling.
    fn default() -> Self {
        SeedMeterParams {
            disc_rpm: 30.0,
            holes: 12,
            hole_diameter_mm: 5.0,
            pitch_radius_mm: 60.0,
            vacuum_kpa: 4.0,
            cutoff_angle_deg: 90.0,
            travel_speed_kmh: 6.0,
            drop_height_mm: 150.0,
            seeds: 60,
            revolutions: 2.0,
            capture_margin_mm: 2.0,
            recycle_seeds: false,
        }
    }
}

/// The suction of the disc's holes, a [`Hooks`] implementation. It holds a copy of the geometry
/// and the disc's phase φ, which it advances at every step by ω (t − t_prev) with ω read from the
/// disc wall ([`DISC_WALL`]) of the world it is called in (θₖ = φ + 2π k / holes from the top),
/// so the rig and the hook agree on every hole without sharing state, also when the disc speed
/// changes during a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Suction {
    /// Number of holes.
    pub holes: usize,
    /// Pitch circle radius, m.
    pub pitch_radius: f64,
    /// Hole radius, m.
    pub hole_radius: f64,
    /// Suction force on a held seed, N.
    pub force: f64,
    /// Disc angular speed, rad/s (about +y): the last one read from the disc wall.
    pub omega: f64,
    /// Disc phase φ at [`Suction::time`], rad in [0, 2π).
    pub phase: f64,
    /// Time the phase belongs to, s.
    pub time: f64,
    /// Cut-off angle from the top in the direction of rotation, rad.
    pub cutoff: f64,
    /// Arc after the cut-off without suction, rad.
    pub off_arc: f64,
    /// Capture distance beyond the hole's rim, in the disc plane, m.
    pub capture_margin: f64,
    /// Largest gap between a sphere's surface and the disc for it to be held, m.
    pub touch_tolerance: f64,
}

/// The sphere a hole holds, by index (`None`: the hole holds nothing).
pub type Holds = [Option<u32>; MAX_HOLES];

fn wrap(a: f64) -> f64 {
    let r = a % TAU;
    if r < 0.0 { r + TAU } else { r }
}

impl Suction {
    /// Advance the phase to time `t` at angular speed `omega` (rad/s, about +y):
    /// φ ← wrap(φ + ω (t − [`Suction::time`])).
    pub fn advance(&mut self, t: f64, omega: f64) {
        self.omega = omega;
        self.phase = wrap(self.phase + omega * (t - self.time));
        self.time = t;
    }

    /// Advance the phase to time `t` with the angular speed of the disc wall in `walls` (the
    /// last known speed if there is no such wall).
    pub fn advance_with(&mut self, t: f64, walls: &[Wall]) {
        let omega = walls
            .get(DISC_WALL)
            .map_or(self.omega, |w| w.angular_velocity.y);
        self.advance(t, omega);
    }

    /// Angle of hole `k` at the current phase from the top in the direction of rotation, in
    /// [0, 2π).
    pub fn hole_angle(&self, k: usize) -> f64 {
        wrap(self.phase + TAU * k as f64 / self.holes as f64)
    }

    /// Centre of hole `k` at the current phase (on the disc surface), m.
    pub fn hole_position(&self, k: usize) -> DVec3 {
        let a = self.hole_angle(k);
        DVec3::new(
            self.pitch_radius * libm::sin(a),
            0.0,
            self.pitch_radius * libm::cos(a),
        )
    }

    /// Whether hole `k` has suction at the current phase (it is outside the cut-off arc).
    pub fn active(&self, k: usize) -> bool {
        wrap(self.hole_angle(k) - self.cutoff) >= self.off_arc
    }

    /// Which sphere each hole holds at the current phase: for each active hole the nearest
    /// touching sphere within the capture distance (ties: the lower index), then a body already
    /// held by an earlier hole is not held by a later one.
    pub fn assign(&self, spheres: &[Sphere]) -> Holds {
        let mut out: Holds = [None; MAX_HOLES];
        let mut best = [f64::INFINITY; MAX_HOLES];
        let n = self.holes.min(MAX_HOLES);
        if n == 0 || self.force <= 0.0 {
            return out;
        }
        let pitch = TAU / n as f64;
        let reach = self.hole_radius + self.capture_margin;
        for (i, s) in spheres.iter().enumerate() {
            let p = s.position;
            if !(p.y > 0.0 && p.y - s.radius <= self.touch_tolerance) {
                continue;
            }
            // The hole nearest in angle is the only candidate: holes are validated to lie more
            // than two seed reaches apart, far beyond the capture distance.
            let rel = (libm::atan2(p.x, p.z) - self.phase) / pitch;
            let k = (libm::round(rel) as i64).rem_euclid(n as i64) as usize;
            if !self.active(k) {
                continue;
            }
            let h = self.hole_position(k);
            let d = libm::hypot(p.x - h.x, p.z - h.z);
            if d <= reach && d < best[k] {
                best[k] = d;
                out[k] = Some(i as u32);
            }
        }
        for k in 1..n {
            if let Some(i) = out[k] {
                let b = spheres[i as usize].body;
                if out[..k]
                    .iter()
                    .flatten()
                    .any(|&j| spheres[j as usize].body == b)
                {
                    out[k] = None;
                }
            }
        }
        out
    }

    /// The suction force of hole `k` at the current phase on a sphere centred at `p`:
    /// [`Suction::force`] along the line from `p` to the hole centre, N.
    pub fn force_on(&self, k: usize, p: DVec3) -> DVec3 {
        let d = self.hole_position(k) - p;
        let l = d.length();
        if l > 0.0 {
            d * (self.force / l)
        } else {
            DVec3::new(0.0, -self.force, 0.0)
        }
    }
}

impl Hooks for Suction {
    fn after_forces(&mut self, ctx: &mut HookContext<'_>) {
        self.advance_with(ctx.time, ctx.walls);
        let holds = self.assign(ctx.spheres);
        for (k, h) in holds.iter().enumerate().take(self.holes) {
            if let Some(i) = *h {
                let s = ctx.spheres[i as usize];
                let f = self.force_on(k, s.position);
                let b = &mut ctx.bodies[s.body as usize];
                b.force += f;
                b.torque += (s.position - b.position).cross(f);
            }
        }
    }
}

/// The ISO 7256-1 spacing indices (Kachman & Smith 1995) of a set of spacings.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IsoIndices {
    /// Spacings classified.
    pub spacings: usize,
    /// Spacings in (0.5, 1.5] X_ref.
    pub singles: usize,
    /// Spacings ≤ 0.5 X_ref.
    pub multiples: usize,
    /// Spacings > 1.5 X_ref.
    pub misses: usize,
    /// Quality of feed index A = singles / spacings, %.
    pub quality_of_feed_index: f64,
    /// Multiples index D = multiples / spacings, %.
    pub multiples_index: f64,
    /// Miss index M = misses / spacings, %.
    pub miss_index: f64,
    /// Coefficient of variation of the singles (sample standard deviation over their mean), %
    /// (NaN with fewer than two singles).
    pub precision: f64,
    /// Kachman & Smith's precision C = s₂ / X_ref (the singles' sample standard deviation over
    /// the nominal spacing), % (NaN with fewer than two singles).
    pub precision_of_nominal: f64,
    /// Mean of all spacings (units of the input; NaN without spacings).
    pub mean: f64,
    /// Mean of the singles (units of the input; NaN without singles).
    pub mean_single: f64,
}

/// The ISO 7256-1 indices of `spacings` (any unit) against the nominal spacing `nominal` (same
/// unit), with Kachman & Smith's (1995) classes: multiples ≤ 0.5 X_ref < singles ≤ 1.5 X_ref <
/// misses. Without spacings the indices are NaN.
pub fn iso_indices(spacings: &[f64], nominal: f64) -> IsoIndices {
    let n = spacings.len();
    let (mut n1, mut n2, mut n3) = (0usize, 0usize, 0usize);
    let (mut sum, mut sum1) = (0.0, 0.0);
    for &x in spacings {
        sum += x;
        if x <= 0.5 * nominal {
            n2 += 1;
        } else if x > 1.5 * nominal {
            n3 += 1;
        } else {
            n1 += 1;
            sum1 += x;
        }
    }
    let pct = |k: usize| {
        if n == 0 {
            f64::NAN
        } else {
            100.0 * k as f64 / n as f64
        }
    };
    let mean1 = if n1 == 0 { f64::NAN } else { sum1 / n1 as f64 };
    let sd1 = if n1 < 2 {
        f64::NAN
    } else {
        let ss: f64 = spacings
            .iter()
            .filter(|&&x| x > 0.5 * nominal && x <= 1.5 * nominal)
            .map(|&x| (x - mean1) * (x - mean1))
            .sum();
        libm::sqrt(ss / (n1 - 1) as f64)
    };
    IsoIndices {
        spacings: n,
        singles: n1,
        multiples: n2,
        misses: n3,
        quality_of_feed_index: pct(n1),
        multiples_index: pct(n2),
        miss_index: pct(n3),
        precision: 100.0 * sd1 / mean1,
        precision_of_nominal: 100.0 * sd1 / nominal,
        mean: if n == 0 { f64::NAN } else { sum / n as f64 },
        mean_single: mean1,
    }
}

/// One release: a hole let go of its seed at the cut-off.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Release {
    /// Time of the release (the step the hole passed the cut-off), s.
    pub time_s: f64,
    /// Body index of the seed.
    pub seed: u32,
    /// The hole that held it.
    pub hole: u32,
    /// Distance the meter had travelled over the ground at the release, D = ∫ v dt, m. The
    /// difference between two releases is the spacing their seeds would have with equal falls.
    pub travel_m: f64,
}

/// One seed on the ground.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Landing {
    /// Body index of the seed.
    pub seed: u32,
    /// Time of its last release from the disc (NaN: never held, e.g. dragged out), s.
    pub release_time_s: f64,
    /// Time its lowest point reached the ground, s.
    pub landing_time_s: f64,
    /// Its x in the meter's frame at landing, m.
    pub x_m: f64,
    /// Its position along the row in the ground's frame, x + ∫ v dt, m.
    pub ground_position_m: f64,
}

/// What a finished run measured.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Summary {
    iso: IsoIndices,
    release_iso: IsoIndices,
    released: usize,
    landed: usize,
}

/// The vertical air-suction disc seed meter (see the [module](self) documentation).
#[derive(Clone, Debug)]
pub struct SeedMeter {
    /// Material table (seed = 0).
    pub materials: MaterialTable,
    /// Disc material index.
    pub disc_material: u8,
    /// Hopper (and catch floor) material index.
    pub housing_material: u8,
    /// The seeds.
    pub pour: Pour,
    /// Settings.
    pub params: SeedMeterParams,
    /// Time step, s.
    pub dt: f64,
    suction: Suction,
    reach: f64,
    held: [u8; MAX_SEEDS],
    last_release: [f64; MAX_SEEDS],
    landed: [bool; MAX_SEEDS],
    releases: [Release; MAX_RELEASES],
    n_releases: usize,
    releases_lost: usize,
    landings: [Landing; MAX_LANDINGS],
    n_landings: usize,
    landings_lost: usize,
    recycled: usize,
    travel: f64,
    dropped: usize,
    summary: Option<Summary>,
}

const OUTPUTS: &[OutputSpec] = &[
    OutputSpec {
        key: "quality_of_feed_index",
        unit: "%",
        doc: "spacings in (0.5, 1.5] times the nominal spacing (ISO 7256-1, Kachman & Smith 1995)",
    },
    OutputSpec {
        key: "multiples_index",
        unit: "%",
        doc: "spacings at most 0.5 times the nominal spacing",
    },
    OutputSpec {
        key: "miss_index",
        unit: "%",
        doc: "spacings above 1.5 times the nominal spacing (100 with fewer than two seeds sown)",
    },
    OutputSpec {
        key: "precision",
        unit: "%",
        doc: "coefficient of variation of the singles' spacings",
    },
    OutputSpec {
        key: "precision_of_nominal",
        unit: "%",
        doc: "Kachman & Smith's precision: singles' standard deviation over the nominal spacing",
    },
    OutputSpec {
        key: "seeds_released",
        unit: "1",
        doc: "seeds the suction let go at the cut-off during the measured revolutions",
    },
    OutputSpec {
        key: "seeds_landed",
        unit: "1",
        doc: "seeds that reached the ground in the measured window",
    },
    OutputSpec {
        key: "seeds_dropped",
        unit: "1",
        doc: "times a held seed lost its hole before the cut-off (whole run)",
    },
    OutputSpec {
        key: "releases_lost",
        unit: "1",
        doc: "release events beyond the recording capacity (512)",
    },
    OutputSpec {
        key: "mean_spacing_mm",
        unit: "mm",
        doc: "mean spacing of consecutive seeds along the row",
    },
    OutputSpec {
        key: "nominal_spacing_mm",
        unit: "mm",
        doc: "travel speed over (holes x disc revolutions per second)",
    },
    OutputSpec {
        key: "mean_single_release_interval_s",
        unit: "s",
        doc: "mean interval between consecutive releases classified as singles",
    },
    OutputSpec {
        key: "nominal_release_interval_s",
        unit: "s",
        doc: "60 / (disc_rpm x holes)",
    },
    OutputSpec {
        key: "suction_force_n",
        unit: "N",
        doc: "vacuum times the hole area",
    },
    OutputSpec {
        key: "seed_weight_n",
        unit: "N",
        doc: "weight of the mean seed",
    },
];

fn bad<T>(field: &'static str, value: f64, range: &'static str) -> Result<T, ParamError> {
    Err(ParamError {
        field,
        value,
        range,
    })
}

impl SeedMeter {
    /// A meter of `params` with the seeds of `pour` (seed material 0 of `materials`), the disc of
    /// `disc_material` and the hopper of `housing_material`, time step `dt`. Every parameter is
    /// range-checked; the error names the field and its valid range.
    pub fn new(
        materials: MaterialTable,
        disc_material: u8,
        housing_material: u8,
        pour: Pour,
        params: SeedMeterParams,
        dt: f64,
    ) -> Result<Self, ParamError> {
        let p = params;
        let reach = pour.reach();
        let rho = seed_density(&materials);
        let smallest_d = pour.equivalent_diameter(rho)
            * libm::cbrt((1.0 - crate::pour::TRUNCATE_SD * pour.cv_volume).max(0.05));
        if !(p.disc_rpm > 0.0 && p.disc_rpm <= 120.0) {
            return bad("disc_rpm", p.disc_rpm, "(0, 120] rpm");
        }
        if !(1..=MAX_HOLES).contains(&p.holes) {
            return bad("holes", p.holes as f64, "[1, 64]");
        }
        if !(p.pitch_radius_mm >= 8.0 * reach * 1e3 && p.pitch_radius_mm <= 200.0) {
            return bad(
                "pitch_radius_mm",
                p.pitch_radius_mm,
                "[8 seed reaches (41 mm for Jinong 1's population), 200] mm",
            );
        }
        let r = p.pitch_radius_mm * 1e-3;
        if p.holes > 1 && 2.0 * r * libm::sin(PI / p.holes as f64) < 2.0 * reach + 2e-3 {
            return bad(
                "holes",
                p.holes as f64,
                "as many as fit two seed reaches (+2 mm) apart on the pitch circle",
            );
        }
        if !(p.hole_diameter_mm > 0.0 && p.hole_diameter_mm * 1e-3 < smallest_d) {
            return bad(
                "hole_diameter_mm",
                p.hole_diameter_mm,
                "(0, the smallest seed's equivalent diameter) mm",
            );
        }
        if !(p.vacuum_kpa >= 0.0 && p.vacuum_kpa <= 20.0) {
            return bad("vacuum_kpa", p.vacuum_kpa, "[0, 20] kPa");
        }
        if !(p.cutoff_angle_deg >= 45.0 && p.cutoff_angle_deg <= 120.0) {
            return bad(
                "cutoff_angle_deg",
                p.cutoff_angle_deg,
                "[45, 120] deg from the top (seeds must fall clear of the hopper)",
            );
        }
        if !(p.travel_speed_kmh > 0.0 && p.travel_speed_kmh <= 30.0) {
            return bad("travel_speed_kmh", p.travel_speed_kmh, "(0, 30] km/h");
        }
        if !(p.drop_height_mm >= 2.0 * p.pitch_radius_mm && p.drop_height_mm <= 2000.0) {
            return bad(
                "drop_height_mm",
                p.drop_height_mm,
                "[2 pitch_radius_mm, 2000] mm (the ground below the hopper)",
            );
        }
        if !(10..=MAX_SEEDS).contains(&p.seeds) {
            return bad("seeds", p.seeds as f64, "[10, 200]");
        }
        if !(p.revolutions > 0.0 && p.revolutions <= 20.0) {
            return bad("revolutions", p.revolutions, "(0, 20]");
        }
        if !(p.capture_margin_mm >= 0.0 && p.capture_margin_mm <= 5.0) {
            return bad("capture_margin_mm", p.capture_margin_mm, "[0, 5] mm");
        }
        if !(dt > 0.0 && dt < 1e-3) {
            return bad("dt", dt, "(0, 1e-3) s");
        }
        let hole_radius = 0.5 * p.hole_diameter_mm * 1e-3;
        let suction = Suction {
            holes: p.holes,
            pitch_radius: r,
            hole_radius,
            force: p.vacuum_kpa * 1e3 * PI * hole_radius * hole_radius,
            omega: p.disc_rpm * TAU / 60.0,
            phase: 0.0,
            time: 0.0,
            cutoff: p.cutoff_angle_deg.to_radians(),
            off_arc: SUCTION_OFF_DEG.to_radians(),
            capture_margin: p.capture_margin_mm * 1e-3,
            touch_tolerance: TOUCH_TOLERANCE_M,
        };
        Ok(SeedMeter {
            materials,
            disc_material,
            housing_material,
            pour,
            params,
            dt,
            suction,
            reach,
            held: [0; MAX_SEEDS],
            last_release: [f64::NAN; MAX_SEEDS],
            landed: [false; MAX_SEEDS],
            releases: [Release::default(); MAX_RELEASES],
            n_releases: 0,
            releases_lost: 0,
            landings: [Landing::default(); MAX_LANDINGS],
            n_landings: 0,
            landings_lost: 0,
            recycled: 0,
            travel: 0.0,
            dropped: 0,
            summary: None,
        })
    }

    /// The meter with Jinong 1 (or another `variety`)'s calibrated table (paper Table 11), its
    /// mean seed's equivalent sphere with the measured volume spread (Table 2), a steel disc, a
    /// PMMA hopper and 0.3 of the smallest seed's Rayleigh step (the bulk rigs' fast profile).
    pub fn with_variety(
        variety: &dyn chufa_seeds::Variety,
        params: SeedMeterParams,
        seed: u64,
    ) -> Result<Self, Error> {
        use chufa_contact::materials::{PMMA, SEED, STEEL};
        let mats = chufa_seeds::material_table(variety, chufa_seeds::ParameterSet::Calibrated)?;
        let pour = Pour::new(
            Self::equivalent_sphere(variety),
            chufa_seeds::population::volume_cv(&variety.dimensions()),
            seed,
        )?;
        let m = *mats.material(SEED).expect("the seed is in the table");
        let dt = 0.3 * chufa_core::timestep::rayleigh_time_step(pour.smallest_radius(), &m);
        Ok(SeedMeter::new(mats, STEEL, PMMA, pour, params, dt)?)
    }

    /// The sphere of the mean seed's volume (geometric mean of length, width and thickness:
    /// 8.86 mm for Jinong 1), of the seed material.
    pub fn equivalent_sphere(variety: &dyn chufa_seeds::Variety) -> Clump {
        let d = variety.dimensions();
        let d_eq = libm::cbrt(d.length.mean_mm * d.width.mean_mm * d.thickness.mean_mm) * 1e-3;
        Clump::sphere(
            0.5 * d_eq,
            variety.density_kg_m3(),
            chufa_contact::materials::SEED,
        )
    }

    /// The suction hook of this meter (pass it to [`chufa_core::run_rig`]). Take it after
    /// [`Rig::setup`]; it follows later speed changes by itself (it reads the disc wall).
    pub fn suction(&self) -> Suction {
        self.suction
    }

    /// Change the disc speed to `rpm` from the next step on: the disc wall's angular velocity
    /// ([`World::set_wall_motion`], the pair list is kept) and the rig's settings. The hole
    /// phase stays continuous (it is ∫ ω dt). The range is that of `disc_rpm`, (0, 120].
    pub fn set_disc_rpm(&mut self, world: &mut World<'_>, rpm: f64) -> Result<(), ParamError> {
        if !(rpm > 0.0 && rpm <= 120.0) {
            return bad("disc_rpm", rpm, "(0, 120] rpm");
        }
        self.params.disc_rpm = rpm;
        let omega = rpm * TAU / 60.0;
        world.set_wall_motion(DISC_WALL, DVec3::ZERO, DVec3::new(0.0, omega, 0.0));
        self.suction.omega = omega;
        Ok(())
    }

    /// Change the travel speed to `kmh` from the next step on (the ground distance is
    /// ∫ v dt, so landing positions stay continuous). The range is that of
    /// `travel_speed_kmh`, (0, 30].
    pub fn set_travel_speed_kmh(&mut self, kmh: f64) -> Result<(), ParamError> {
        if !(kmh > 0.0 && kmh <= 30.0) {
            return bad("travel_speed_kmh", kmh, "(0, 30] km/h");
        }
        self.params.travel_speed_kmh = kmh;
        Ok(())
    }

    /// Current disc speed, rpm.
    pub fn disc_rpm(&self) -> f64 {
        self.params.disc_rpm
    }

    /// Current disc phase φ = ∫ ω dt (wrapped to [0, 2π)), rad.
    pub fn disc_phase(&self) -> f64 {
        self.suction.phase
    }

    /// Distance travelled over the ground since the start, ∫ v dt, m.
    pub fn travel_m(&self) -> f64 {
        self.travel
    }

    /// Release events recorded from index `from` on (a controller remembers how many it has
    /// read: `let new = rig.releases_since(seen); seen += new.len();`). Empty if `from` is past
    /// the end.
    pub fn releases_since(&self, from: usize) -> &[Release] {
        &self.releases()[from.min(self.n_releases)..]
    }

    /// Release events beyond [`MAX_RELEASES`] (not recorded).
    pub fn releases_lost(&self) -> usize {
        self.releases_lost
    }

    /// Landings beyond [`MAX_LANDINGS`] (not recorded).
    pub fn landings_lost(&self) -> usize {
        self.landings_lost
    }

    /// Times a held seed lost its hole before the cut-off, so far.
    pub fn dropped(&self) -> usize {
        self.dropped
    }

    /// Seeds put back into the hopper so far (with `recycle_seeds`).
    pub fn recycled(&self) -> usize {
        self.recycled
    }

    /// Nominal spacing X_ref = v / (holes × rev/s), m.
    pub fn nominal_spacing_m(&self) -> f64 {
        self.travel_speed() * 60.0 / (self.params.holes as f64 * self.params.disc_rpm)
    }

    /// Nominal interval between releases, 60 / (rpm × holes), s.
    pub fn nominal_interval_s(&self) -> f64 {
        60.0 / (self.params.disc_rpm * self.params.holes as f64)
    }

    fn travel_speed(&self) -> f64 {
        self.params.travel_speed_kmh / 3.6
    }

    fn cutoff_height(&self) -> f64 {
        self.suction.pitch_radius * libm::cos(self.suction.cutoff)
    }

    /// Height of the ground, m.
    pub fn ground_z(&self) -> f64 {
        self.cutoff_height() - self.params.drop_height_mm * 1e-3
    }

    /// Nominal fall time from the cut-off to the ground, starting with the disc's downward
    /// surface speed ω R sin θc, s.
    pub fn nominal_fall_time_s(&self) -> f64 {
        let s = &self.suction;
        let v = s.omega * s.pitch_radius * libm::sin(s.cutoff);
        let h = self.params.drop_height_mm * 1e-3;
        (libm::sqrt(v * v + 2.0 * G * h) - v) / G
    }

    /// The measured release window [start, end), s.
    pub fn window(&self) -> (f64, f64) {
        let s = &self.suction;
        let start = SETTLE_S + (PI + s.cutoff) / s.omega;
        (start, start + self.params.revolutions * TAU / s.omega)
    }

    /// Every release recorded, in order.
    pub fn releases(&self) -> &[Release] {
        &self.releases[..self.n_releases]
    }

    /// Every landing, in the order they happened.
    pub fn landings(&self) -> &[Landing] {
        &self.landings[..self.n_landings]
    }

    /// Intervals between consecutive releases in the measured window into `out`; returns how
    /// many, s.
    pub fn release_intervals_s(&self, out: &mut [f64]) -> usize {
        let (a, b) = self.window();
        let mut n = 0;
        let mut prev = f64::NAN;
        for t in self
            .releases()
            .iter()
            .map(|r| r.time_s)
            .filter(|&t| t >= a && t < b)
        {
            if !prev.is_nan() && n < out.len() {
                out[n] = t - prev;
                n += 1;
            }
            prev = t;
        }
        n
    }

    /// Spacings of consecutive seeds along the row (landings in the measured window, sorted by
    /// ground position) into `out`; returns how many, m.
    pub fn spacings_m(&self, out: &mut [f64]) -> usize {
        let (a, b) = self.window();
        let tf = self.nominal_fall_time_s();
        let mut xs = [0.0; MAX_LANDINGS];
        let mut n = 0;
        for l in self.landings() {
            if l.landing_time_s >= a + tf && l.landing_time_s < b + tf {
                xs[n] = l.ground_position_m;
                n += 1;
            }
        }
        let xs = &mut xs[..n];
        xs.sort_unstable_by(f64::total_cmp);
        let mut k = 0;
        for w in xs.windows(2) {
            if k < out.len() {
                out[k] = w[1] - w[0];
                k += 1;
            }
        }
        k
    }

    fn summarize(&self) -> Summary {
        let mut sp = [0.0; MAX_LANDINGS];
        let n = self.spacings_m(&mut sp);
        for x in &mut sp[..n] {
            *x *= 1e3;
        }
        let iso = iso_indices(&sp[..n], self.nominal_spacing_m() * 1e3);
        let mut iv = [0.0; MAX_RELEASES];
        let m = self.release_intervals_s(&mut iv);
        let release_iso = iso_indices(&iv[..m], self.nominal_interval_s());
        let (a, b) = self.window();
        let released = self
            .releases()
            .iter()
            .filter(|r| r.time_s >= a && r.time_s < b)
            .count();
        Summary {
            iso,
            release_iso,
            released,
            landed: self.n_landings_in_window(),
        }
    }

    fn n_landings_in_window(&self) -> usize {
        let (a, b) = self.window();
        let tf = self.nominal_fall_time_s();
        self.landings()
            .iter()
            .filter(|l| l.landing_time_s >= a + tf && l.landing_time_s < b + tf)
            .count()
    }

    /// Radius of the bowl the hopper's floor is tangent to, m.
    fn bowl_radius(&self) -> f64 {
        self.suction.pitch_radius + self.reach + CLEARANCE_M
    }

    /// x of the hopper's right wall (the chute's inner wall), m.
    fn right_x(&self) -> f64 {
        0.5 * self.suction.pitch_radius
    }

    /// Depth of the hopper (disc to front wall), m.
    fn depth(&self) -> f64 {
        2.5 * self.pour.equivalent_diameter(seed_density(&self.materials))
    }

    fn region(&self) -> Region {
        Region::Rect {
            min: DVec2::new(-self.bowl_radius() + 1e-4, 1e-4),
            max: DVec2::new(self.right_x() - 1e-4, self.depth() - 1e-4),
        }
    }

    fn z0(&self) -> f64 {
        self.reach + 1e-3
    }

    fn column_top(&self) -> f64 {
        let per = self.pour.per_layer(&self.region()).max(1);
        let layers = self.params.seeds.div_ceil(per);
        self.z0() + layers as f64 * self.pour.pitch() + self.reach
    }

    /// Top of the right wall: a carried seed passes over it with 1 mm to spare, m.
    fn right_top(&self) -> f64 {
        let r = self.suction.pitch_radius - self.reach - 1e-3;
        let x = self.right_x();
        libm::sqrt((r * r - x * x).max(0.0))
    }

    fn disc_radius(&self) -> f64 {
        let rb = self.bowl_radius();
        let top = self.column_top().max(self.right_top());
        libm::hypot(rb, top) + 2.0 * self.reach
    }

    fn sink_z(&self) -> f64 {
        self.ground_z() - 0.1
    }

    /// Drop point `k` of a recycled seed: near the front wall, left of the disc centre, a seed
    /// reach below the top of the poured column, m.
    fn recycle_slot(&self, k: usize) -> DVec3 {
        let pitch = 2.0 * self.reach + 1e-3;
        DVec3::new(
            -(k as f64) * pitch - 0.1 * self.suction.pitch_radius,
            self.depth() - self.reach - 5e-4,
            self.column_top() - self.reach,
        )
    }

    /// Put landed seed `b` back into the hopper at the first free drop point (none free: it
    /// stays where it is and is tried again after the next step).
    fn recycle(&mut self, world: &mut World<'_>, b: usize, used: &mut [bool; RECYCLE_SLOTS]) {
        let clear = 2.0 * self.reach + 1e-3;
        let free = |k: usize, world: &World<'_>| {
            let p = self.recycle_slot(k);
            world
                .spheres()
                .iter()
                .all(|s| s.body as usize == b || (s.position - p).length() > clear)
        };
        let Some(k) = (0..RECYCLE_SLOTS).find(|&k| !used[k] && free(k, world)) else {
            return;
        };
        used[k] = true;
        let p = self.recycle_slot(k);
        let body = &mut world.bodies_mut()[b];
        body.position = p;
        body.velocity = DVec3::ZERO;
        body.angular_momentum = DVec3::ZERO;
        body.angular_velocity = DVec3::ZERO;
        body.angular_speed = 0.0;
        world.set_body_forces(b, DVec3::ZERO, DVec3::ZERO);
        self.landed[b] = false;
        self.held[b] = 0;
        self.last_release[b] = f64::NAN;
        self.recycled += 1;
    }

    fn lowest_point(world: &World<'_>, b: usize) -> f64 {
        world
            .body_spheres(b)
            .iter()
            .map(|s| s.position.z - s.radius)
            .fold(f64::INFINITY, f64::min)
    }
}

impl Rig for SeedMeter {
    fn name(&self) -> &'static str {
        "seed-meter"
    }
    fn outputs(&self) -> &'static [OutputSpec] {
        OUTPUTS
    }
    fn materials(&self) -> Result<MaterialTable, Error> {
        Ok(self.materials.clone())
    }
    fn config(&self) -> WorldConfig {
        let rd = self.disc_radius();
        WorldConfig::new(
            self.dt,
            DVec3::new(-rd - 0.01, -0.03, self.sink_z() - 0.01),
            DVec3::new(rd + 0.03, self.depth() + 0.02, rd + 0.01),
        )
    }
    fn capacity(&self) -> (usize, usize) {
        let n = self.params.seeds;
        (n, n * self.pour.template.spheres.len())
    }
    fn setup(&mut self, world: &mut World<'_>) -> Result<(), Error> {
        self.held = [0; MAX_SEEDS];
        self.last_release = [f64::NAN; MAX_SEEDS];
        self.landed = [false; MAX_SEEDS];
        (self.n_releases, self.releases_lost, self.n_landings) = (0, 0, 0);
        (self.landings_lost, self.recycled, self.travel) = (0, 0, 0.0);
        self.dropped = 0;
        self.suction.omega = self.params.disc_rpm * TAU / 60.0;
        (self.suction.phase, self.suction.time) = (0.0, world.time());
        self.summary = None;
        let (x, y, z) = (DVec3::X, DVec3::Y, DVec3::Z);
        let (hm, depth) = (self.housing_material, self.depth());
        let mut disc = Wall::new(
            WallShape::Annulus {
                center: DVec3::ZERO,
                normal: y,
                inner_radius: 0.0,
                outer_radius: self.disc_radius(),
            },
            self.disc_material,
        );
        disc.angular_velocity = DVec3::new(0.0, self.suction.omega, 0.0);
        disc.pivot = DVec3::ZERO;
        world.add_wall(disc)?;
        // The bowl: segments tangent to the circle of radius rb from the right wall (angle
        // π − asin(x_R / rb) from the top) to the left (3π/2), overlapping by 0.5 mm.
        let rb = self.bowl_radius();
        let xr = self.right_x();
        let a0 = PI - libm::asin(xr / rb);
        let a1 = 1.5 * PI;
        let step = (a1 - a0) / BOWL_SEGMENTS as f64;
        for k in 0..BOWL_SEGMENTS {
            let a = a0 + (k as f64 + 0.5) * step;
            let radial = DVec3::new(libm::sin(a), 0.0, libm::cos(a));
            let tangent = DVec3::new(libm::cos(a), 0.0, -libm::sin(a));
            let half = rb * libm::tan(0.5 * step) + 5e-4;
            world.add_wall(rect(
                rb * radial + 0.5 * depth * y,
                -radial,
                tangent,
                [half, 0.5 * depth],
                hm,
            ))?;
        }
        let bottom = -rb / libm::cos(0.5 * step) - 1e-3;
        let top = self.column_top().max(self.right_top()) + 0.01;
        // Right wall: from the bowl's end up to where carried seeds pass over it.
        let zr0 = -libm::sqrt(rb * rb - xr * xr) / libm::cos(0.5 * step) - 1e-3;
        let zr1 = self.right_top();
        world.add_wall(rect(
            DVec3::new(xr, 0.5 * depth, 0.5 * (zr0 + zr1)),
            -x,
            y,
            [0.5 * depth, 0.5 * (zr1 - zr0)],
            hm,
        ))?;
        // Left wall, from the bowl's left end up over the column.
        world.add_wall(rect(
            DVec3::new(-rb, 0.5 * depth, 0.5 * top - 0.005),
            x,
            y,
            [0.5 * depth, 0.5 * top + 0.005],
            hm,
        ))?;
        // Front wall.
        world.add_wall(rect(
            DVec3::new(0.5 * (xr - rb), depth, 0.5 * (top + bottom)),
            -y,
            x,
            [0.5 * (xr + rb) + 1e-3, 0.5 * (top - bottom)],
            hm,
        ))?;
        // Catch floor below the ground.
        world.add_wall(Wall::plane(DVec3::new(0.0, 0.0, self.sink_z()), z, hm))?;
        debug_assert_eq!(world.walls().len(), WALLS);
        self.pour
            .fill(world, &self.region(), self.z0(), self.params.seeds)?;
        Ok(())
    }
    fn control(&mut self, world: &mut World<'_>) -> Control {
        let t = world.time();
        self.travel += self.travel_speed() * (t - self.suction.time);
        self.suction.advance_with(t, world.walls());
        let holds = self.suction.assign(world.spheres());
        let mut now = [0u8; MAX_SEEDS];
        for (k, h) in holds.iter().enumerate().take(self.suction.holes) {
            if let Some(i) = *h {
                let b = world.spheres()[i as usize].body as usize;
                if b < MAX_SEEDS {
                    now[b] = k as u8 + 1;
                }
            }
        }
        let n = world.bodies().len().min(MAX_SEEDS);
        let ground = self.ground_z();
        let mut slots_used = [false; RECYCLE_SLOTS];
        for (b, &held) in now.iter().enumerate().take(n) {
            let was = self.held[b];
            if was != 0 && held == 0 {
                if self.suction.active(was as usize - 1) {
                    self.dropped += 1;
                } else {
                    self.last_release[b] = t;
                    if self.n_releases < MAX_RELEASES {
                        self.releases[self.n_releases] = Release {
                            time_s: t,
                            seed: b as u32,
                            hole: was as u32 - 1,
                            travel_m: self.travel,
                        };
                        self.n_releases += 1;
                    } else {
                        self.releases_lost += 1;
                    }
                }
            }
            self.held[b] = held;
            if !self.landed[b] && Self::lowest_point(world, b) <= ground {
                self.landed[b] = true;
                let x = world.bodies()[b].position.x;
                if self.n_landings < MAX_LANDINGS {
                    self.landings[self.n_landings] = Landing {
                        seed: b as u32,
                        release_time_s: self.last_release[b],
                        landing_time_s: t,
                        x_m: x,
                        ground_position_m: x + self.travel,
                    };
                    self.n_landings += 1;
                } else {
                    self.landings_lost += 1;
                }
            }
            if self.landed[b] && self.params.recycle_seeds {
                self.recycle(world, b, &mut slots_used);
            }
        }
        if t >= self.window().1 + self.nominal_fall_time_s() {
            self.summary = Some(self.summarize());
            Control::Done
        } else {
            Control::Continue
        }
    }
    fn output(&self, key: &str) -> Option<f64> {
        let s = self.summary?;
        let few = s.iso.spacings == 0;
        let idx = |v: f64, none: f64| if few { none } else { v };
        Some(match key {
            "quality_of_feed_index" => idx(s.iso.quality_of_feed_index, 0.0),
            "multiples_index" => idx(s.iso.multiples_index, 0.0),
            "miss_index" => idx(s.iso.miss_index, 100.0),
            "precision" => s.iso.precision,
            "precision_of_nominal" => s.iso.precision_of_nominal,
            "seeds_released" => s.released as f64,
            "seeds_landed" => s.landed as f64,
            "seeds_dropped" => self.dropped as f64,
            "releases_lost" => self.releases_lost as f64,
            "mean_spacing_mm" => s.iso.mean,
            "nominal_spacing_mm" => self.nominal_spacing_m() * 1e3,
            "mean_single_release_interval_s" => s.release_iso.mean_single,
            "nominal_release_interval_s" => self.nominal_interval_s(),
            "suction_force_n" => self.suction.force,
            "seed_weight_n" => self.pour.template.mass * G,
            _ => return None,
        })
    }
    fn phase(&self) -> &'static str {
        if self.summary.is_some() {
            "done"
        } else {
            "meter"
        }
    }
    fn max_steps(&self, _world: &World<'_>) -> u64 {
        ((self.window().1 + self.nominal_fall_time_s() + 0.1) / self.dt) as u64 + 1000
    }
}
