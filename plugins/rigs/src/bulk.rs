//! The verification rigs of Section 6: the piling test ([`Pile`], 6.1) and the bulk density test
//! ([`BulkDensity`], 6.2). Both pour seeds into an open PMMA box, level them with a scraper
//! moving across the box top, and let them come to rest; the pile then raises its right baffle
//! and lets the seeds run out.
//!
//! Seeds leaving the box fall towards a catch floor [`SINK_DEPTH_M`] below the box bottom and
//! leave the simulation when they have fallen [`GONE_DEPTH_M`] below it, as EDEM deletes
//! particles that leave its domain. Kept on the floor, they cost the 60 mm pile 40 % of its run
//! (18.1 s against 11.0 s, the same bits), and in the full-size pile their heap rose to the
//! outlet and dammed the run-out (seed 1 of equivalent spheres kept 431.0 g at 27.7°; with the
//! seeds gone, 390.1 g at 29.0°): what stays in the box must not depend on where the floor is.
//!
//! Phases end by the kinetic-energy criterion of [`crate::pour::at_rest`] (fast profile and
//! paper profile alike), after at least [`MIN_PHASE_S`] and at most [`MAX_PHASE_S`] each; the
//! paper's fixed durations (0.5 s of stabilisation, 4 s in all) are not imposed. A phase cut off
//! at [`MAX_PHASE_S`] with the seeds still moving is counted in the output `phases_timed_out`,
//! so that a result taken from a bed not at rest says so.
//!
//! Both tests need a box that overflows: the paper pours "until a heap forms" (6.2) and
//! scrapes the pile's box level (6.1). A pour whose bed does not reach the rim everywhere would
//! leave the scraper nothing to strike, and the bulk density would only echo the poured mass
//! (Jinong 2's flat seeds, poured at 0.65 of the box volume, read 825 ± 0 kg/m³ = 0.65 × the
//! seed density). So when the pour has settled, the rig checks the bed's top against the rim in
//! every cell of a coarse grid over the box. A bed short of it is topped up as a person filling
//! the box would: a further batch of seeds, enough for the shortfall and two seed diameters more,
//! is poured from above the bed and left to settle, up to [`OpenBox::max_top_ups`] times
//! ([`TOP_UPS`] by default, with at most [`TOP_UP_RESERVE`] of the first pour's seeds in all,
//! more when more top-ups are allowed).
//! Jinong 2's flat 9-sphere seeds, poured at the default 0.8 of the box volume into the 120 mm
//! pile box, settled short of the rim (seed 1, exit 3 after 2951 s) before top-ups existed. A
//! bed still short after them ends the run without outputs (phase [`SHORT_PHASE`]) instead of
//! reporting the fill as a measurement. The mass the scraper struck off is an output
//! (`struck_mass_g`), and so are the top-ups (`top_ups`).

use crate::pour::{LineFit, Pour, Region, at_rest, seed_density};
use chufa_core::glam::{DVec2, DVec3};
use chufa_core::{
    Body, Control, Error, MaterialTable, OutputSpec, ParamError, Rig, Wall, WallShape, World,
    WorldConfig,
};

/// Most seeds an open box is filled with.
pub const MAX_SEEDS: usize = 200_000;

/// The field an open box's size error names (its smallest side): a runner maps it to the keys
/// that set the size, which differ by rig.
pub const BOX_SIZE_FIELD: &str = "box size (smallest side, mm)";

/// Depth of the catch floor below the box bottom, m.
pub const SINK_DEPTH_M: f64 = 0.05;
/// Depth below the box bottom at which a seed's centre of mass leaves the simulation, m: half
/// the catch floor's depth, so that a seed is gone before it lands (it cannot come back up), and
/// more than two seed diameters, so that what touches a seed falling there has left the box too.
pub const GONE_DEPTH_M: f64 = 0.5 * SINK_DEPTH_M;
/// Rest criterion: the one of the direct shear.
pub use crate::direct_shear::REST_SPEED_M_S;
/// Shortest time a settling phase lasts, s (so that a momentarily slow sample is not taken for
/// one at rest).
pub const MIN_PHASE_S: f64 = 0.1;
/// Longest a settling phase may last before the rig moves on anyway, s.
pub const MAX_PHASE_S: f64 = 3.0;
/// The scraper rides up over a caught seed when the seeds push on it with more than this, N
/// (as a hand-held scraper does): a seed whose centre lies just below the rim, pushed against
/// the far wall's top edge, cannot go anywhere, and a kinematic plate would crush it. Pushing
/// the heap ahead takes about 1 N (0.1 kg at μ ≈ 0.5 plus its acceleration).
pub const SCRAPER_LIFT_N: f64 = 20.0;

const POUR: u8 = 0;
const SCRAPE: u8 = 1;
const SETTLE: u8 = 2;
const BAFFLE: u8 = 3;
const FLOW: u8 = 4;
const DONE: u8 = 5;
const SHORT: u8 = 6;

/// The phase a run ends in when the settled pour does not reach the rim everywhere, after its
/// top-ups.
pub const SHORT_PHASE: &str = "pour short of the rim after its top-ups: nothing to scrape level (raise fill_solid_fraction or max_top_ups)";
/// Top-up pours a bed short of the rim gets by default ([`OpenBox::max_top_ups`]).
pub const TOP_UPS: u32 = 3;
/// The top-ups pour at most this fraction of the first pour's seeds in all at the default
/// [`TOP_UPS`] (a sixth of it per top-up allowed, any of which may use it all): the storage the
/// run reserves for them, so that raising [`OpenBox::max_top_ups`] also raises what they may pour.
pub const TOP_UP_RESERVE: f64 = 0.5;

/// Where a run of an open-box rig stands: what both rigs save in a checkpoint first.
#[derive(Clone, Copy, Debug, Default)]
struct Progress {
    /// The phase (`POUR` ...).
    phase: u8,
    /// When it began, s.
    since: f64,
    /// Mass over the box footprint when the pour settled, kg.
    poured: f64,
    /// Settling phases cut off at [`MAX_PHASE_S`] before the seeds came to rest.
    timed_out: f64,
    /// Top-up pours so far.
    top_ups: f64,
    /// Seeds they added.
    added: f64,
}

impl Progress {
    const SAVED: usize = 6;

    fn save(&self, out: &mut [f64]) {
        out[..Self::SAVED].copy_from_slice(&[
            self.phase as f64,
            self.since,
            self.poured,
            self.timed_out,
            self.top_ups,
            self.added,
        ]);
    }

    fn load(s: &[f64]) -> Self {
        Progress {
            phase: s[0] as u8,
            since: s[1],
            poured: s[2],
            timed_out: s[3],
            top_ups: s[4],
            added: s[5],
        }
    }
}

/// An open box of rectangles on a finite floor, with a scraper: what both rigs share.
#[derive(Clone, Debug)]
pub struct OpenBox {
    /// Material table (seed = 0).
    pub materials: MaterialTable,
    /// Box material index.
    pub box_material: u8,
    /// The seeds.
    pub pour: Pour,
    /// Inner length (x), width (y) and height (z), m.
    pub size: DVec3,
    /// Mass poured, kg.
    pub pour_mass_kg: f64,
    /// Scraper speed, m/s.
    pub scraper_speed_m_s: f64,
    /// Time step, s.
    pub dt: f64,
    /// Depth below the box bottom at which a falling seed leaves the simulation, m: at least
    /// the seeds' reach, so that a removed seed touches nothing in the box ([`GONE_DEPTH_M`];
    /// `f64::INFINITY` keeps every seed, on the catch floor).
    pub gone_depth_m: f64,
    /// Top-up pours a bed that settles short of the rim gets before the run stops short
    /// ([`TOP_UPS`]; 0 stops at the first pour).
    pub max_top_ups: u32,
    n_seeds: usize,
}

// Walls of an [`OpenBox`], in this order: floor, left (x = 0), right (x = L, the pile's
// baffle), front (y = 0), back (y = W), the catch floor, the scraper.
const RIGHT: usize = 2;
const SCRAPER: usize = 6;

/// A rectangular wall (shared by the open boxes and the seed meter).
pub(crate) fn rect(center: DVec3, normal: DVec3, u: DVec3, half: [f64; 2], m: u8) -> Wall {
    Wall::new(
        WallShape::Rectangle {
            center,
            normal,
            u,
            half_extents: half,
        },
        m,
    )
}

impl OpenBox {
    /// A box of `size` (m) filled with `pour_mass_kg` of seeds.
    pub fn new(
        materials: MaterialTable,
        box_material: u8,
        pour: Pour,
        size: DVec3,
        pour_mass_kg: f64,
        scraper_speed_m_s: f64,
        dt: f64,
    ) -> Result<Self, ParamError> {
        let reach = pour.reach();
        let bad = |field, value, range| {
            Err(ParamError {
                field,
                value,
                range,
            })
        };
        if !(size.min_element() >= 4.0 * reach && size.max_element() <= 0.5) {
            return bad(
                BOX_SIZE_FIELD,
                size.min_element() * 1e3,
                "at least four seed reaches (about 24 mm for the tiger nuts), at most 500 mm",
            );
        }
        if !(scraper_speed_m_s > 0.0 && scraper_speed_m_s <= 20.0) {
            return bad("scraper_speed_m_s", scraper_speed_m_s, "(0, 20] m/s");
        }
        let rho = seed_density(&materials);
        let vol = size.x * size.y * size.z;
        if !(pour_mass_kg >= 10.0 * pour.template.mass && pour_mass_kg <= 2.0 * rho * vol) {
            return bad(
                "fill_solid_fraction",
                pour_mass_kg / (rho * vol),
                "at least 10 seeds, at most 2 box volumes of solid seed",
            );
        }
        let n_seeds = pour.count_for_mass(pour_mass_kg, MAX_SEEDS);
        if n_seeds == MAX_SEEDS {
            return bad(
                "fill_solid_fraction",
                pour_mass_kg / (rho * vol),
                "at most 200,000 seeds: a smaller box or fill",
            );
        }
        Ok(OpenBox {
            materials,
            box_material,
            pour,
            size,
            pour_mass_kg,
            scraper_speed_m_s,
            dt,
            gone_depth_m: GONE_DEPTH_M,
            max_top_ups: TOP_UPS,
            n_seeds,
        })
    }

    /// Equivalent diameter of the mean seed, m.
    pub fn seed_diameter(&self) -> f64 {
        self.pour.equivalent_diameter(seed_density(&self.materials))
    }

    /// Seeds poured first (top-ups come on top).
    pub fn seeds(&self) -> usize {
        self.n_seeds
    }

    /// Seeds the top-ups may add in all (none without top-ups).
    fn reserve(&self) -> usize {
        let per_top_up = TOP_UP_RESERVE / TOP_UPS as f64;
        libm::ceil(self.n_seeds as f64 * per_top_up * self.max_top_ups as f64) as usize
    }

    /// Pour a top-up batch over a settled bed short of the rim, as [`Self::setup`]'s column
    /// over the box: enough seeds for the lowest cell's shortfall plus two seed diameters, in
    /// proportion to the seeds in the box over their mean height, whose top seeds reach the top
    /// of the first pour's column (and none lies below the highest seed already there).
    /// Returns the seeds added, or `None` when no more may be added (the top-ups or their
    /// reserve used up, no room under the column's top).
    fn top_up(&self, world: &mut World<'_>, run: &Progress) -> Option<usize> {
        if run.top_ups >= self.max_top_ups as f64 {
            return None;
        }
        let (top, nx, ny) = self.surface(world, 2.0 * self.seed_diameter());
        let cells = top[..nx].iter().flat_map(|row| row[..ny].iter());
        let lowest = cells
            .clone()
            .copied()
            .fold(f64::INFINITY, f64::min)
            .max(0.0);
        let mean = cells.map(|&z| z.max(0.0)).sum::<f64>() / (nx * ny) as f64;
        let inside = self.over_floor(world, f64::INFINITY).count();
        let region = self.region();
        let per = self.pour.per_layer(&region).max(1);
        let shortfall = self.size.z - lowest + 2.0 * self.seed_diameter();
        let wanted = if mean > 0.0 {
            libm::ceil(inside as f64 * shortfall / mean) as usize
        } else {
            self.n_seeds
        };
        let z0 = crate::pour::top_of(world) + self.pour.reach() + 2e-4;
        let room = libm::floor((self.column_top() - self.pour.reach() - z0) / self.pour.pitch());
        let fits = if room >= 0.0 {
            (room as usize + 1) * per
        } else {
            0
        };
        let left = self.reserve().saturating_sub(run.added as usize);
        let k = wanted.max(per).min(left).min(fits);
        if k == 0 {
            return None;
        }
        // Dropped from the top of the first pour's column rather than from just above the bed:
        // seeds that land slower pack looser (topped from just above the bed, the test box of
        // `tests/tests/bulk.rs` held a solid fraction of 0.438 against 0.465 poured at once).
        let layers = k.div_ceil(per);
        let z0 =
            z0.max(self.column_top() - self.pour.reach() - (layers - 1) as f64 * self.pour.pitch());
        let first = self.n_seeds + run.added as usize;
        self.pour
            .fill_from(world, &region, z0, first..first + k)
            .ok()?;
        Some(k)
    }

    fn region(&self) -> Region {
        Region::Rect {
            min: DVec2::splat(1e-4),
            max: DVec2::new(self.size.x, self.size.y) - 1e-4,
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

    fn scraper_start(&self) -> f64 {
        -2.0 * self.pour.reach()
    }

    fn config(&self) -> WorldConfig {
        let r = self.pour.reach();
        let mut c = WorldConfig::new(
            self.dt,
            DVec3::new(-0.05 - 2.0 * r, -0.02, -SINK_DEPTH_M - 0.01),
            DVec3::new(
                self.size.x + 0.1,
                self.size.y + 0.02,
                self.column_top().max(self.size.z) + 0.01,
            ),
        );
        c.max_overlap_fraction = crate::direct_shear::OVERLAP_GUARD;
        c
    }

    fn setup(&self, world: &mut World<'_>) -> Result<(), Error> {
        // Checked here rather than in `new`: the field is public, set after construction. A
        // seed removed less than its reach below the floor could still touch the box (one
        // leaving over the edge), a negative depth would delete seeds resting in it, and NaN
        // would keep every seed.
        if self.gone_depth_m.is_nan() || self.gone_depth_m < self.pour.reach() {
            return Err(ParamError {
                field: "gone_depth_m",
                value: self.gone_depth_m,
                range: "at least the seeds' reach below the box floor (about 6 mm for the tiger nuts; inf keeps every seed), m",
            }
            .into());
        }
        let (l, w, h, m) = (self.size.x, self.size.y, self.size.z, self.box_material);
        let (x, y, z) = (DVec3::X, DVec3::Y, DVec3::Z);
        world.add_wall(rect(
            DVec3::new(0.5 * l, 0.5 * w, 0.0),
            z,
            x,
            [0.5 * l, 0.5 * w],
            m,
        ))?;
        world.add_wall(rect(
            DVec3::new(0.0, 0.5 * w, 0.5 * h),
            x,
            y,
            [0.5 * w, 0.5 * h],
            m,
        ))?;
        world.add_wall(rect(
            DVec3::new(l, 0.5 * w, 0.5 * h),
            -x,
            y,
            [0.5 * w, 0.5 * h],
            m,
        ))?;
        world.add_wall(rect(
            DVec3::new(0.5 * l, 0.0, 0.5 * h),
            y,
            x,
            [0.5 * l, 0.5 * h],
            m,
        ))?;
        world.add_wall(rect(
            DVec3::new(0.5 * l, w, 0.5 * h),
            -y,
            x,
            [0.5 * l, 0.5 * h],
            m,
        ))?;
        world.add_wall(Wall::plane(DVec3::new(0.0, 0.0, -SINK_DEPTH_M), z, m))?;
        // The scraper: a vertical plate whose lower edge runs along the box top.
        let above = self.column_top().max(h) - h;
        let mut s = rect(
            DVec3::new(self.scraper_start(), 0.5 * w, h + 0.5 * above),
            x,
            y,
            [0.5 * w + 0.01, 0.5 * above],
            m,
        );
        s.enabled = false;
        world.add_wall(s)?;
        self.pour
            .fill(world, &self.region(), self.z0(), self.n_seeds)?;
        Ok(())
    }

    /// Mass of the seeds whose centre of mass lies inside the box, kg.
    pub fn mass_inside(&self, world: &World<'_>) -> f64 {
        self.mass_over_floor(world, self.size.z)
    }

    /// Mass of the seeds whose centre of mass lies over the box floor, no higher than `top`, kg.
    fn mass_over_floor(&self, world: &World<'_>, top: f64) -> f64 {
        self.over_floor(world, top).map(|b| b.mass).sum()
    }

    /// The seeds whose centre of mass lies over the box floor, no higher than `top`.
    fn over_floor<'w>(&self, world: &'w World<'_>, top: f64) -> impl Iterator<Item = &'w Body> {
        let s = self.size;
        world.bodies().iter().filter(move |b| {
            let p = b.position;
            p.x >= 0.0 && p.x <= s.x && p.y >= 0.0 && p.y <= s.y && p.z >= 0.0 && p.z <= top
        })
    }

    fn scraper_x(world: &World<'_>) -> f64 {
        match world.walls()[SCRAPER].shape {
            WallShape::Rectangle { center, .. } => center.x,
            _ => f64::NAN,
        }
    }

    /// Mass of the seeds whose centre of mass lies over the box footprint, at any height
    /// above its floor (the box and the heap on it), kg.
    pub fn column_mass(&self, world: &World<'_>) -> f64 {
        self.mass_over_floor(world, f64::INFINITY)
    }

    /// The bed's surface: the box floor divided into square cells about `cell` wide (at most
    /// [`MAX_CELLS`] a side), each holding the height of its highest sphere top over the floor
    /// (−∞ for an empty cell); with the cell counts along x and y.
    fn surface(
        &self,
        world: &World<'_>,
        cell: f64,
    ) -> ([[f64; MAX_CELLS]; MAX_CELLS], usize, usize) {
        let s = self.size;
        let nx = ((s.x / cell) as usize).clamp(1, MAX_CELLS);
        let ny = ((s.y / cell) as usize).clamp(1, MAX_CELLS);
        let mut top = [[f64::NEG_INFINITY; MAX_CELLS]; MAX_CELLS];
        for sp in world.spheres() {
            let p = sp.position;
            if p.x < 0.0 || p.x > s.x || p.y < 0.0 || p.y > s.y || p.z < 0.0 {
                continue;
            }
            let i = ((p.x / s.x * nx as f64) as usize).min(nx - 1);
            let j = ((p.y / s.y * ny as f64) as usize).min(ny - 1);
            top[i][j] = top[i][j].max(p.z + sp.radius);
        }
        (top, nx, ny)
    }

    /// The free surface's slope as the pile measures it: (angle °, R², mass left kg). The
    /// line's slope is read as an angle whichever way it falls, so a surface rising towards the
    /// outlet would read as a positive angle too. The signed fall was tried: the base spheres of
    /// the hidden rolling-resistance test (`std-runner/tests/diagnose.rs`), which roll flat, then
    /// read −0.8 ± 0.6°, and that diagnosis ranked adhesion first.
    pub fn surface_angle(&self, world: &World<'_>) -> (f64, f64, f64) {
        let s = self.size;
        let (top, nx, ny) = self.surface(world, self.seed_diameter());
        let hi = top[..nx]
            .iter()
            .flat_map(|row| row[..ny].iter())
            .copied()
            .fold(0.0, f64::max);
        let mut fit = LineFit::default();
        for (i, row) in top[..nx].iter().enumerate() {
            for &z in &row[..ny] {
                if z > 0.1 * hi && z < 0.9 * hi {
                    fit.add((i as f64 + 0.5) / nx as f64 * s.x, z);
                }
            }
        }
        let mass = self.mass_inside(world);
        match fit.finish().filter(|_| fit.count() >= 3) {
            Some((_, slope, r2)) => (libm::atan(slope.abs()).to_degrees(), r2, mass),
            None => (f64::NAN, f64::NAN, mass),
        }
    }

    /// Whether the bed reaches the rim everywhere: in every cell of its [`Self::surface`]
    /// (cells two mean seed diameters wide, so that each holds several seeds' centres) some
    /// sphere's top lies at or above the rim.
    pub fn reaches_rim(&self, world: &World<'_>) -> bool {
        let (top, nx, ny) = self.surface(world, 2.0 * self.seed_diameter());
        top[..nx]
            .iter()
            .all(|row| row[..ny].iter().all(|&z| z >= self.size.z))
    }

    /// Whether the seeds above the box footprint have come to rest (those run out onto the
    /// catch floor roll on and do not count).
    pub fn at_rest(&self, world: &World<'_>) -> bool {
        let (s, r) = (self.size, self.pour.reach());
        at_rest(world, REST_SPEED_M_S, |p| {
            p.x > -r && p.x < s.x + r && p.y > -r && p.y < s.y + r && p.z > -r
        })
    }

    /// How a settling phase that began at `since` ended: `Some(true)` at rest after
    /// [`MIN_PHASE_S`], `Some(false)` cut off at [`MAX_PHASE_S`] with the seeds still moving,
    /// `None` while it lasts.
    pub fn phase_end(&self, world: &World<'_>, since: f64) -> Option<bool> {
        let dwell = world.time() - since;
        if dwell >= MIN_PHASE_S && self.at_rest(world) {
            Some(true)
        } else {
            (dwell > MAX_PHASE_S).then_some(false)
        }
    }

    /// [`Self::phase_end`], counting a phase cut off in `timed_out` (the output
    /// `phases_timed_out`: a result taken from seeds not at rest must say so).
    fn settled(&self, world: &World<'_>, since: f64, timed_out: &mut f64) -> bool {
        match self.phase_end(world, since) {
            Some(at_rest) => {
                if !at_rest {
                    *timed_out += 1.0;
                }
                true
            }
            None => false,
        }
    }

    /// Advance the shared phases (pour, scrape, settle) of a run's [`Progress`], recording the
    /// mass over the footprint when the pour has settled; a pour short of the rim is topped up,
    /// and one still short when no top-up is left ends in `SHORT`.
    fn control(&self, world: &mut World<'_>, run: &mut Progress) {
        let gone = -self.gone_depth_m;
        if world.bodies().iter().any(|b| b.position.z < gone) {
            world.remove_bodies(|_, b, _| b.position.z < gone);
        }
        let t = world.time();
        let so_far = *run;
        let Progress {
            phase,
            since,
            poured,
            timed_out,
            top_ups,
            added,
        } = run;
        match *phase {
            POUR if self.settled(world, *since, timed_out) => {
                if !self.reaches_rim(world) {
                    match self.top_up(world, &so_far) {
                        Some(k) => {
                            *added += k as f64;
                            *top_ups += 1.0;
                            *since = t;
                        }
                        None => *phase = SHORT,
                    }
                    return;
                }
                *poured = self.column_mass(world);
                world.walls_mut()[SCRAPER].enabled = true;
                world.set_wall_motion(
                    SCRAPER,
                    DVec3::new(self.scraper_speed_m_s, 0.0, 0.0),
                    DVec3::ZERO,
                );
                *phase = SCRAPE;
                *since = t;
            }
            SCRAPE => {
                let w = world.walls()[SCRAPER];
                let edge = match w.shape {
                    WallShape::Rectangle {
                        center,
                        half_extents,
                        ..
                    } => center.z - half_extents[1],
                    _ => f64::NAN,
                };
                let vz = if w.force.length() > SCRAPER_LIFT_N {
                    self.scraper_speed_m_s
                } else if edge > self.size.z {
                    -self
                        .scraper_speed_m_s
                        .min((edge - self.size.z) / world.config().dt)
                } else {
                    0.0
                };
                world.set_wall_motion(
                    SCRAPER,
                    DVec3::new(self.scraper_speed_m_s, 0.0, vz),
                    DVec3::ZERO,
                );
                if Self::scraper_x(world) > self.size.x + 2.0 * self.pour.reach() {
                    world.set_wall_motion(SCRAPER, DVec3::ZERO, DVec3::ZERO);
                    world.walls_mut()[SCRAPER].enabled = false;
                    *phase = SETTLE;
                    *since = t;
                }
            }
            _ => {}
        }
    }
}

const BULK_OUTPUTS: &[OutputSpec] = &[
    OutputSpec {
        key: "bulk_density_kg_m3",
        unit: "kg/m3",
        doc: "mass left in the box after scraping over the box volume",
    },
    OutputSpec {
        key: "solid_fraction",
        unit: "1",
        doc: "bulk density over the seed density",
    },
    OutputSpec {
        key: "mass_in_box_g",
        unit: "g",
        doc: "mass of the seeds whose centre lies in the box",
    },
    STRUCK_MASS,
    TIMED_OUT,
    TOPPED_UP,
];

/// Settling phases cut off, an output of both rigs.
const TIMED_OUT: OutputSpec = OutputSpec {
    key: "phases_timed_out",
    unit: "1",
    doc: "settling phases (the pour, the settling after the scrape, the pile's run-out) that ended at their 3 s limit with the seeds still moving instead of at rest (0: the result comes from seeds at rest)",
};

/// The top-ups, an output of both rigs.
const TOPPED_UP: OutputSpec = OutputSpec {
    key: "top_ups",
    unit: "1",
    doc: "further batches poured because the settled bed fell short of the rim (0: the first pour overflowed the box)",
};

/// The mass the scraper removed, an output of both rigs.
const STRUCK_MASS: OutputSpec = OutputSpec {
    key: "struck_mass_g",
    unit: "g",
    doc: "mass over the box when the pour settled less the mass left in it after scraping (the heap struck off, top-ups included; a run whose bed stays short of the rim after its top-ups stops without outputs)",
};

const BULK_SERIES: &[OutputSpec] = &[
    OutputSpec {
        key: "mass_in_box_g",
        unit: "g",
        doc: "seeds in the box",
    },
    OutputSpec {
        key: "kinetic_energy_j",
        unit: "J",
        doc: "kinetic energy of all seeds",
    },
];

/// The bulk density test (Section 6.2): seeds poured over a 75 × 75 × 65 mm PMMA box until a
/// heap forms, scraped level at 0.5 m/s, mass left over box volume.
#[derive(Clone, Debug)]
pub struct BulkDensity {
    /// Box, seeds and scraper.
    pub open_box: OpenBox,
    run: Progress,
    result: Option<f64>,
}

impl BulkDensity {
    /// The test with `open_box`.
    pub fn new(open_box: OpenBox) -> Self {
        BulkDensity {
            open_box,
            run: Progress::default(),
            result: None,
        }
    }
}

/// The step's verdict: a run is over once done or short of the rim.
fn control_for(phase: u8) -> Control {
    if phase == DONE || phase == SHORT {
        Control::Done
    } else {
        Control::Continue
    }
}

fn phase_name(run: &Progress) -> &'static str {
    match run.phase {
        POUR if run.top_ups > 0.0 => "top-up",
        POUR => "pour",
        SCRAPE => "scrape",
        SETTLE => "settle",
        BAFFLE => "baffle",
        FLOW => "flow",
        SHORT => SHORT_PHASE,
        _ => "done",
    }
}

/// The `Rig` methods both open-box rigs share: materials, world settings and capacity come
/// from the box and its seeds.
macro_rules! open_box_rig {
    () => {
        fn materials(&self) -> Result<MaterialTable, Error> {
            Ok(self.open_box.materials.clone())
        }
        fn config(&self) -> WorldConfig {
            self.open_box.config()
        }
        fn capacity(&self) -> (usize, usize) {
            let n = self.open_box.n_seeds + self.open_box.reserve();
            (n, n * self.open_box.pour.template.spheres.len())
        }
    };
}

impl Rig for BulkDensity {
    fn name(&self) -> &'static str {
        "bulk-density"
    }
    fn outputs(&self) -> &'static [OutputSpec] {
        BULK_OUTPUTS
    }
    open_box_rig!();
    fn setup(&mut self, world: &mut World<'_>) -> Result<(), Error> {
        self.run = Progress::default();
        self.result = None;
        self.open_box.setup(world)
    }
    fn control(&mut self, world: &mut World<'_>) -> Control {
        let run = &mut self.run;
        self.open_box.control(world, run);
        if run.phase == SETTLE && self.open_box.settled(world, run.since, &mut run.timed_out) {
            let s = self.open_box.size;
            self.result = Some(self.open_box.mass_inside(world) / (s.x * s.y * s.z));
            run.phase = DONE;
        }
        control_for(run.phase)
    }
    fn output(&self, key: &str) -> Option<f64> {
        let rho_b = self.result?;
        let s = self.open_box.size;
        let inside = rho_b * s.x * s.y * s.z;
        match key {
            "bulk_density_kg_m3" => Some(rho_b),
            "solid_fraction" => Some(rho_b / seed_density(&self.open_box.materials)),
            "mass_in_box_g" => Some(inside * 1e3),
            "struck_mass_g" => Some((self.run.poured - inside) * 1e3),
            "phases_timed_out" => Some(self.run.timed_out),
            "top_ups" => Some(self.run.top_ups),
            _ => None,
        }
    }
    fn phase(&self) -> &'static str {
        phase_name(&self.run)
    }
    fn max_steps(&self, _world: &World<'_>) -> u64 {
        let b = &self.open_box;
        let scrape = (b.size.x + 4.0 * b.pour.reach()) / b.scraper_speed_m_s;
        let top_ups = b.max_top_ups as f64 * MAX_PHASE_S;
        ((2.0 * MAX_PHASE_S + top_ups + scrape) / b.dt) as u64 + 1000
    }
    fn series(&self) -> &'static [OutputSpec] {
        BULK_SERIES
    }
    fn sample(&self, world: &World<'_>, values: &mut [f64]) {
        let v = [
            self.open_box.mass_inside(world) * 1e3,
            world.kinetic_energy(),
        ];
        for (o, x) in values.iter_mut().zip(v) {
            *o = x;
        }
    }
    fn save_state(&self, out: &mut [f64]) -> usize {
        self.run.save(out);
        out[Progress::SAVED] = self.result.unwrap_or(f64::NAN);
        Progress::SAVED + 1
    }
    fn load_state(&mut self, s: &[f64]) -> Result<(), Error> {
        let [.., r] = <[f64; Progress::SAVED + 1]>::try_from(s).map_err(|_| ParamError {
            field: "bulk-density state",
            value: s.len() as f64,
            range: "7 values",
        })?;
        self.run = Progress::load(s);
        self.result = (!r.is_nan()).then_some(r);
        Ok(())
    }
}

const PILE_OUTPUTS: &[OutputSpec] = &[
    OutputSpec {
        key: "angle_of_repose_deg",
        unit: "deg",
        doc: "slope of a line fitted to the remaining free surface (every surface cell between 10 % and 90 % of the highest)",
    },
    OutputSpec {
        key: "fit_r_squared",
        unit: "1",
        doc: "R² of the surface line",
    },
    OutputSpec {
        key: "mass_in_box_g",
        unit: "g",
        doc: "mass of the seeds left in the box",
    },
    STRUCK_MASS,
    TIMED_OUT,
    TOPPED_UP,
];

const PILE_SERIES: &[OutputSpec] = &[
    OutputSpec {
        key: "baffle_lift_mm",
        unit: "mm",
        doc: "how far the right baffle has risen",
    },
    OutputSpec {
        key: "mass_in_box_g",
        unit: "g",
        doc: "seeds in the box",
    },
    OutputSpec {
        key: "kinetic_energy_j",
        unit: "J",
        doc: "kinetic energy of all seeds",
    },
];

/// Most surface cells along a side of the angle-of-repose fit.
pub const MAX_CELLS: usize = 64;

/// The piling test (Section 6.1): a 120 mm PMMA cube filled and levelled, then its right
/// baffle is pulled up at `baffle_speed_m_s` and the seeds run out; the angle of repose is the
/// slope of the free surface left in the box.
///
/// The surface: the box floor is divided into square cells one mean seed diameter wide, each
/// holding the height of its highest sphere top, and the line z = a + b x is fitted to the cells
/// whose height lies between 10 % and 90 % of the highest (the plateau at the left wall and the
/// bare floor at the outlet are not the slope). The paper fits the silhouette in a photograph
/// (one profile along x); in a seven-seed-wide box that profile has a handful of points and
/// spread 11°-31° over four pours of one friction, all the surface cells 19°-31°. When
/// rolling resistance keeps the heap from running out, the slope has too few cells for a line:
/// then a low `fit_r_squared` (no cut-off is applied) says so and `mass_in_box_g` is the measure.
#[derive(Clone, Debug)]
pub struct Pile {
    /// Box, seeds and scraper.
    pub open_box: OpenBox,
    /// Speed of the baffle, m/s.
    pub baffle_speed_m_s: f64,
    run: Progress,
    struck: f64,
    angle: Option<(f64, f64, f64)>,
}

impl Pile {
    /// The test with `open_box` and a baffle rising at `baffle_speed_m_s`.
    pub fn new(open_box: OpenBox, baffle_speed_m_s: f64) -> Result<Self, ParamError> {
        if !(baffle_speed_m_s > 0.0 && baffle_speed_m_s <= 20.0) {
            return Err(ParamError {
                field: "baffle_speed_m_s",
                value: baffle_speed_m_s,
                range: "(0, 20] m/s",
            });
        }
        Ok(Pile {
            open_box,
            baffle_speed_m_s,
            run: Progress::default(),
            struck: f64::NAN,
            angle: None,
        })
    }

    fn baffle_lift(world: &World<'_>, h: f64) -> f64 {
        match world.walls()[RIGHT].shape {
            WallShape::Rectangle { center, .. } => center.z - 0.5 * h,
            _ => f64::NAN,
        }
    }
}

impl Rig for Pile {
    fn name(&self) -> &'static str {
        "pile"
    }
    fn outputs(&self) -> &'static [OutputSpec] {
        PILE_OUTPUTS
    }
    open_box_rig!();
    fn setup(&mut self, world: &mut World<'_>) -> Result<(), Error> {
        self.run = Progress::default();
        self.struck = f64::NAN;
        self.angle = None;
        self.open_box.setup(world)
    }
    fn control(&mut self, world: &mut World<'_>) -> Control {
        let (b, run) = (&self.open_box, &mut self.run);
        b.control(world, run);
        let t = world.time();
        let h = b.size.z;
        match run.phase {
            // The rest criterion sums every seed's kinetic energy: only in the phases it ends.
            SETTLE if b.settled(world, run.since, &mut run.timed_out) => {
                self.struck = run.poured - b.mass_inside(world);
                world.set_wall_motion(
                    RIGHT,
                    DVec3::new(0.0, 0.0, self.baffle_speed_m_s),
                    DVec3::ZERO,
                );
                run.phase = BAFFLE;
                run.since = t;
            }
            BAFFLE if Self::baffle_lift(world, h) > h + 2.0 * b.pour.reach() => {
                world.set_wall_motion(RIGHT, DVec3::ZERO, DVec3::ZERO);
                world.walls_mut()[RIGHT].enabled = false;
                run.phase = FLOW;
                run.since = t;
            }
            FLOW if t - run.since >= 3.0 * MIN_PHASE_S
                && b.settled(world, run.since, &mut run.timed_out) =>
            {
                self.angle = Some(b.surface_angle(world));
                run.phase = DONE;
            }
            _ => {}
        }
        control_for(self.run.phase)
    }
    fn output(&self, key: &str) -> Option<f64> {
        let (a, r2, m) = self.angle?;
        match key {
            "angle_of_repose_deg" => Some(a),
            "fit_r_squared" => Some(r2),
            "mass_in_box_g" => Some(m * 1e3),
            "struck_mass_g" => Some(self.struck * 1e3),
            "phases_timed_out" => Some(self.run.timed_out),
            "top_ups" => Some(self.run.top_ups),
            _ => None,
        }
    }
    fn phase(&self) -> &'static str {
        phase_name(&self.run)
    }
    fn max_steps(&self, _world: &World<'_>) -> u64 {
        let b = &self.open_box;
        let scrape = (b.size.x + 4.0 * b.pour.reach()) / b.scraper_speed_m_s;
        let lift = (b.size.z + 2.0 * b.pour.reach()) / self.baffle_speed_m_s;
        let top_ups = b.max_top_ups as f64 * MAX_PHASE_S;
        ((3.0 * MAX_PHASE_S + top_ups + scrape + lift) / b.dt) as u64 + 1000
    }
    fn series(&self) -> &'static [OutputSpec] {
        PILE_SERIES
    }
    fn sample(&self, world: &World<'_>, values: &mut [f64]) {
        let lift = if matches!(self.run.phase, BAFFLE | FLOW | DONE) {
            Self::baffle_lift(world, self.open_box.size.z) * 1e3
        } else {
            0.0
        };
        let v = [
            lift,
            self.open_box.mass_inside(world) * 1e3,
            world.kinetic_energy(),
        ];
        for (o, x) in values.iter_mut().zip(v) {
            *o = x;
        }
    }
    fn save_state(&self, out: &mut [f64]) -> usize {
        let (a, r, m) = self.angle.unwrap_or((f64::NAN, f64::NAN, f64::NAN));
        self.run.save(out);
        out[Progress::SAVED..Progress::SAVED + 4].copy_from_slice(&[self.struck, a, r, m]);
        Progress::SAVED + 4
    }
    fn load_state(&mut self, s: &[f64]) -> Result<(), Error> {
        let [.., struck, a, r, m] =
            <[f64; Progress::SAVED + 4]>::try_from(s).map_err(|_| ParamError {
                field: "pile state",
                value: s.len() as f64,
                range: "10 values",
            })?;
        self.run = Progress::load(s);
        self.struck = struck;
        self.angle = (!a.is_nan() || !m.is_nan()).then_some((a, r, m));
        Ok(())
    }
}
