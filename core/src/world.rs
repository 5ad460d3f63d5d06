//! The world: caller-supplied storage, the Verlet pair list, the force pipeline and the
//! integrator.
//!
//! # One time step
//! 1. Half-kick of velocity and angular momentum with last step's forces, drift of positions,
//!    rotation (exact splitting for anisotropic clumps), walls advance.
//! 2. Sphere world positions; if any sphere moved more than half the skin (plus wall motion)
//!    since the last build, the pair list is rebuilt from a cell grid and histories carried over.
//! 3. Every listed pair within reach is evaluated by the [`ContactModel`]; pairs that opened
//!    drop their history.
//! 4. Forces are summed per sphere in a canonical order (pairs where it is `j` by `i`, then
//!    where it is `i` by `j`, then walls), then per body over its spheres, so the result never
//!    depends on when the list was rebuilt.
//! 5. Hooks add body forces; second half-kick.

use crate::body::{Body, BodyDesc, BodyKind, SphereDef, cayley, rotate_free_lanes};
use crate::contact::{ContactForce, ContactGeometry, ContactModel, History, HookContext, Hooks};
use crate::error::{Error, ParamError, Partner, StepError, check};
use crate::exec::{Executor, MAX_TASKS};
use crate::material::MaterialTable;
use crate::wall::Wall;
use glam::DVec3;

/// Most walls a world holds.
pub const MAX_WALLS: usize = 16;

/// Global settings of a world.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct WorldConfig {
    /// Gravity, m/s².
    pub gravity: DVec3,
    /// Time step, s.
    pub dt: f64,
    /// Lower corner of the region the cell grid covers (spheres outside still work, slower), m.
    pub domain_min: DVec3,
    /// Upper corner of the grid region, m.
    pub domain_max: DVec3,
    /// Verlet skin: pairs closer than touching + skin are listed, m.
    pub skin: f64,
    /// An overlap above this fraction of the smaller radius stops the step with a diagnosis.
    pub max_overlap_fraction: f64,
}

impl WorldConfig {
    /// Defaults for a domain: Earth gravity in −z, skin 0.5 mm, overlap guard 20 %.
    pub fn new(dt: f64, domain_min: DVec3, domain_max: DVec3) -> Self {
        WorldConfig {
            gravity: DVec3::new(0.0, 0.0, -9.81),
            dt,
            domain_min,
            domain_max,
            skin: 5e-4,
            max_overlap_fraction: 0.2,
        }
    }

    /// Range checks with named fields.
    pub fn validate(&self) -> Result<(), ParamError> {
        check("dt", self.dt, self.dt > 0.0, "(0, inf) s")?;
        check("skin", self.skin, self.skin > 0.0, "(0, inf) m")?;
        let f = self.max_overlap_fraction;
        check("max_overlap_fraction", f, f > 0.0 && f <= 1.0, "(0, 1]")?;
        for k in 0..3 {
            let ext = self.domain_max[k] - self.domain_min[k];
            check("domain extent", ext, ext > 0.0, "(0, inf) m")?;
        }
        for k in 0..3 {
            check("gravity", self.gravity[k], true, "finite")?;
        }
        Ok(())
    }
}

/// A sphere of the world: the hot data of the contact search.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Sphere {
    /// World position of the centre, m.
    pub position: DVec3,
    /// Radius, m.
    pub radius: f64,
    /// Owning body.
    pub body: u32,
    /// Material index.
    pub material: u8,
    /// Centre in the body frame, m.
    pub offset: DVec3,
}

impl Sphere {
    /// A zeroed sphere, for const storage initialisation.
    pub const ZERO: Sphere = Sphere {
        position: DVec3::ZERO,
        radius: 0.0,
        body: 0,
        material: 0,
        offset: DVec3::ZERO,
    };
}

/// A listed sphere–sphere pair (`i < j`) with its history. (Forces are scattered to the spheres
/// in the step and not stored per pair: the pair list is streamed every step, so its size is
/// memory traffic.)
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Pair {
    /// Lower sphere index.
    pub i: u32,
    /// Higher sphere index.
    pub j: u32,
    /// Whether the pair is in contact (within the model's range) this step.
    pub active: bool,
    /// Contact history.
    pub history: History,
}

impl Pair {
    /// A zeroed pair, for const storage initialisation.
    pub const ZERO: Pair = Pair {
        i: 0,
        j: 0,
        active: false,
        history: History {
            tangential: DVec3::ZERO,
            rolling: DVec3::ZERO,
            extra: [0.0; 2],
        },
    };
}

/// A listed sphere–wall pair.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct WallPair {
    /// Sphere index.
    pub sphere: u32,
    /// Wall index.
    pub wall: u16,
    /// Whether in contact this step.
    pub active: bool,
    /// Contact history.
    pub history: History,
    /// Force on the sphere (opposite on the wall), N.
    pub force: DVec3,
    /// Contact point, m.
    pub point: DVec3,
    /// Torque on the sphere's body about its centre of mass, N m.
    pub torque: DVec3,
    /// The model's pure couple on the sphere's body (rolling resistance), N m; the wall receives
    /// its opposite.
    pub couple: DVec3,
}

impl WallPair {
    /// A zeroed wall pair, for const storage initialisation.
    pub const ZERO: WallPair = WallPair {
        sphere: 0,
        wall: 0,
        active: false,
        history: Pair::ZERO.history,
        force: DVec3::ZERO,
        point: DVec3::ZERO,
        torque: DVec3::ZERO,
        couple: DVec3::ZERO,
    };
}

/// What a pair contributed in the step, kept only when stepping in parallel (the serial path
/// scatters it straight to the spheres).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairResult {
    /// Force on sphere `i` (opposite on `j`), N.
    pub force: DVec3,
    /// Torque on the body of `i`, N m.
    pub torque_i: DVec3,
    /// Torque on the body of `j`, N m.
    pub torque_j: DVec3,
    /// The pair's `j`, so that the range owning `j` finds where the result goes.
    pub j: u32,
}

impl PairResult {
    /// Zero, for const storage initialisation.
    pub const ZERO: PairResult = PairResult {
        force: DVec3::ZERO,
        torque_i: DVec3::ZERO,
        torque_j: DVec3::ZERO,
        j: 0,
    };
}

/// Per-sphere bookkeeping: ranges into the pair and wall lists, and the force and torque (about
/// the body's centre of mass) accumulated on the sphere in the current step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SphereAux {
    force: DVec3,
    torque: DVec3,
    pair_start: u32,
    pair_end: u32,
    wall_start: u32,
    wall_end: u32,
    cell: u32,
    sorted: u32,
    ref_position: DVec3,
}

impl SphereAux {
    /// A zeroed entry, for const storage initialisation.
    pub const ZERO: SphereAux = SphereAux {
        force: DVec3::ZERO,
        torque: DVec3::ZERO,
        pair_start: 0,
        pair_end: 0,
        wall_start: 0,
        wall_end: 0,
        cell: 0,
        sorted: 0,
        ref_position: DVec3::ZERO,
    };
}

/// The buffers a world works in, supplied by the caller (a static on a controller, `Vec`s on a
/// workstation). Capacities: bodies, spheres (and `aux`), pairs (two buffers, swapped at each
/// rebuild), wall pairs (likewise), grid cells (`cells.len() - 1` cells). `pair_results`,
/// `pair_active` and `cross` are needed only to step with a parallel
/// [`Executor`] and may be empty otherwise.
pub struct Buffers<'a> {
    /// Bodies.
    pub bodies: &'a mut [Body],
    /// Spheres.
    pub spheres: &'a mut [Sphere],
    /// One entry per sphere.
    pub aux: &'a mut [SphereAux],
    /// Pair list.
    pub pairs: &'a mut [Pair],
    /// Second pair list (the previous build).
    pub pairs_back: &'a mut [Pair],
    /// Wall pair list.
    pub wall_pairs: &'a mut [WallPair],
    /// Second wall pair list.
    pub wall_pairs_back: &'a mut [WallPair],
    /// Grid cell starts.
    pub cells: &'a mut [u32],
    /// Per-pair results (parallel stepping only; as long as `pairs`, or empty). Written and read
    /// only for cross pairs in contact.
    pub pair_results: &'a mut [PairResult],
    /// Per pair, whether a cross pair was in contact this step (parallel stepping only; as long
    /// as `pairs`, or empty): a byte apart from the results, so that a cross pair not in contact
    /// costs no result cache line.
    pub pair_active: &'a mut [bool],
    /// The pairs whose two spheres fall in different threads' ranges (parallel stepping only; as
    /// long as `pairs`, or empty).
    pub cross: &'a mut [u32],
}

/// Storage for a world of fixed capacity that can live in a `static` (no heap).
/// `B` bodies, `S` spheres, `P` sphere pairs, `W` wall pairs, `G` grid cells. It holds no parallel
/// buffers: a controller steps on one thread.
pub struct StaticStorage<
    const B: usize,
    const S: usize,
    const P: usize,
    const W: usize,
    const G: usize,
> {
    bodies: [Body; B],
    spheres: [Sphere; S],
    aux: [SphereAux; S],
    pairs: [Pair; P],
    pairs_back: [Pair; P],
    wall_pairs: [WallPair; W],
    wall_pairs_back: [WallPair; W],
    cells: [u32; G],
}

impl<const B: usize, const S: usize, const P: usize, const W: usize, const G: usize> Default
    for StaticStorage<B, S, P, W, G>
{
    fn default() -> Self {
        Self::new()
    }
}

impl<const B: usize, const S: usize, const P: usize, const W: usize, const G: usize>
    StaticStorage<B, S, P, W, G>
{
    /// Zeroed storage; `const`, so it can initialise a `static`.
    pub const fn new() -> Self {
        StaticStorage {
            bodies: [Body::ZERO; B],
            spheres: [Sphere::ZERO; S],
            aux: [SphereAux::ZERO; S],
            pairs: [Pair::ZERO; P],
            pairs_back: [Pair::ZERO; P],
            wall_pairs: [WallPair::ZERO; W],
            wall_pairs_back: [WallPair::ZERO; W],
            cells: [0; G],
        }
    }

    /// Lend the buffers to a [`World`].
    pub fn buffers(&mut self) -> Buffers<'_> {
        Buffers {
            bodies: &mut self.bodies,
            spheres: &mut self.spheres,
            aux: &mut self.aux,
            pairs: &mut self.pairs,
            pairs_back: &mut self.pairs_back,
            wall_pairs: &mut self.wall_pairs,
            wall_pairs_back: &mut self.wall_pairs_back,
            cells: &mut self.cells,
            pair_results: &mut [],
            pair_active: &mut [],
            cross: &mut [],
        }
    }
}

/// Fewer spheres than this step on the calling thread whatever the executor: forking costs more
/// than it saves (measured on the settled box with 2 threads against 1: 0.69x at 1,000 spheres,
/// 0.99x at 2,000, 1.33x at 4,000; the 700-sphere direct shear took 45 s instead of 36 s).
/// Results are the same bits either way.
pub const PARALLEL_MIN_SPHERES: usize = 2048;

/// Bytes of storage per body, sphere, pair and wall pair: what a world costs.
pub const BYTES_PER_BODY: usize = core::mem::size_of::<Body>();
/// Bytes per sphere (sphere plus its list bookkeeping).
pub const BYTES_PER_SPHERE: usize =
    core::mem::size_of::<Sphere>() + core::mem::size_of::<SphereAux>();
/// Bytes per listed pair (two buffers).
pub const BYTES_PER_PAIR: usize = 2 * core::mem::size_of::<Pair>();
/// Extra bytes per listed pair for parallel stepping (result, contact flag, cross-list entry).
pub const BYTES_PER_PAIR_PARALLEL: usize = core::mem::size_of::<PairResult>() + 1 + 4;
/// Bytes per listed wall pair (two buffers).
pub const BYTES_PER_WALL_PAIR: usize = 2 * core::mem::size_of::<WallPair>();

#[derive(Clone, Copy, Debug, Default)]
struct Grid {
    origin: DVec3,
    inv_cell: f64,
    dims: [u32; 3],
}

impl Grid {
    #[inline(always)]
    fn coords(&self, p: DVec3) -> [u32; 3] {
        let r = (p - self.origin) * self.inv_cell;
        let c = |x: f64, n: u32| -> u32 {
            if x <= 0.0 || x.is_nan() {
                0
            } else {
                (x as u32).min(n - 1)
            }
        };
        [
            c(r.x, self.dims[0]),
            c(r.y, self.dims[1]),
            c(r.z, self.dims[2]),
        ]
    }
    #[inline(always)]
    fn index(&self, c: [u32; 3]) -> u32 {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }
}

/// Counters of what the last steps did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepStats {
    /// Sphere–sphere pairs in contact in the last step.
    pub contacts: usize,
    /// Sphere–wall pairs in contact in the last step.
    pub wall_contacts: usize,
    /// Listed sphere pairs (contacts plus near misses).
    pub listed_pairs: usize,
    /// Pair-list builds since the world was made.
    pub rebuilds: u64,
    /// Largest overlap / smaller radius seen in the last step.
    pub max_overlap_fraction: f64,
}

/// A DEM world in caller-supplied storage.
pub struct World<'a> {
    buf: Buffers<'a>,
    n_bodies: usize,
    n_spheres: usize,
    n_pairs: usize,
    n_wall_pairs: usize,
    walls: heapless::Vec<Wall, MAX_WALLS>,
    materials: MaterialTable,
    config: WorldConfig,
    time: f64,
    steps: u64,
    max_radius: f64,
    built_range: f64,
    needs_build: bool,
    grid: Grid,
    stats: StepStats,
    balance: Balance,
}

/// Where the parallel force phase splits the spheres and which pairs cross the split. The
/// split moves towards equal work per thread whenever the cross lists are remade (after a pair
/// list rebuild, and every [`Balance::EVERY`] steps). Only speed depends on it: every split gives
/// the same bits.
#[derive(Clone, Copy, Debug)]
struct Balance {
    /// Ranges of the split (0: none yet).
    ranges: usize,
    /// Spheres when it was made.
    spheres: usize,
    /// Range bounds (sphere indices), `ranges + 1` of them.
    bounds: [u32; MAX_TASKS + 1],
    /// Bounds to use when the cross lists are next made.
    next: [u32; MAX_TASKS + 1],
    /// Whether `cross` and `cross_len` hold the cross pairs of `bounds` and the current list.
    cross_valid: bool,
    /// Steps since the cross lists were made.
    age: u32,
    /// Per range, its cross pairs (at the start of its run of pairs in `cross`).
    cross_len: [u32; MAX_TASKS],
}

impl Balance {
    const NONE: Balance = Balance {
        ranges: 0,
        spheres: 0,
        bounds: [0; MAX_TASKS + 1],
        next: [0; MAX_TASKS + 1],
        cross_valid: false,
        age: 0,
        cross_len: [0; MAX_TASKS],
    };

    /// Steps between re-splits when the pair list is not rebuilt.
    const EVERY: u32 = 64;

    /// The first split: equal shares of listed pairs, wall pairs and spheres.
    fn first_split(aux: &[SphereAux], ranges: usize, pairs: usize, walls: usize) -> Balance {
        let n = aux.len();
        let cost = |s: usize| -> usize {
            match aux.get(s) {
                Some(a) => a.pair_start as usize + a.wall_start as usize + s,
                None => pairs + walls + n,
            }
        };
        let total = cost(n);
        let mut bal = Balance {
            ranges,
            spheres: n,
            ..Balance::NONE
        };
        for t in 1..ranges {
            let want = total * t / ranges;
            let (mut lo, mut hi) = (bal.bounds[t - 1] as usize, n);
            while lo < hi {
                let mid = (lo + hi) / 2;
                if cost(mid) < want {
                    lo = mid + 1
                } else {
                    hi = mid
                }
            }
            bal.bounds[t] = lo as u32;
        }
        bal.bounds[ranges] = n as u32;
        bal.next = bal.bounds;
        bal
    }

    /// Work of one range in a step, in units of a listed pair that is not in contact: a contact
    /// costs about the model evaluation, a sphere its share of the sums (weights measured on the
    /// reference box, where splitting by listed pairs alone left one thread 40 % busier).
    fn work(pairs: usize, contacts: usize, spheres: usize) -> f64 {
        pairs as f64 + 2.0 * contacts as f64 + 2.0 * spheres as f64
    }

    /// Set `next` halfway from `bounds` towards equal shares of `work`, taking the work of each
    /// range as spread evenly over its spheres.
    fn rebalance(&mut self, work: &[f64]) {
        let r = self.ranges;
        let total: f64 = work.iter().sum();
        if r < 2 || total <= 0.0 {
            return;
        }
        let old = self.bounds;
        self.next = old;
        let mut t = 0usize;
        let mut below = 0.0; // work of the ranges before `t`
        for k in 1..r {
            let want = total * k as f64 / r as f64;
            while t + 1 < r && below + work[t] < want {
                below += work[t];
                t += 1;
            }
            let (lo, hi) = (old[t] as f64, old[t + 1] as f64);
            let frac = if work[t] > 0.0 {
                ((want - below) / work[t]).clamp(0.0, 1.0)
            } else {
                0.5
            };
            let target = lo + frac * (hi - lo);
            let moved = 0.5 * (old[k] as f64 + target);
            self.next[k] = (moved as u32).clamp(self.next[k - 1], old[r]);
        }
    }
}

impl<'a> World<'a> {
    /// A world over `buffers`. Buffer lengths are the capacities; every material pair used must
    /// have an interaction in `materials`.
    pub fn new(
        buffers: Buffers<'a>,
        config: WorldConfig,
        materials: MaterialTable,
    ) -> Result<Self, Error> {
        config.validate()?;
        if buffers.aux.len() < buffers.spheres.len() {
            return Err(Error::Capacity {
                what: "sphere aux",
                capacity: buffers.aux.len(),
            });
        }
        if buffers.pairs_back.len() < buffers.pairs.len() {
            return Err(Error::Capacity {
                what: "pair buffers",
                capacity: buffers.pairs_back.len(),
            });
        }
        if buffers.wall_pairs_back.len() < buffers.wall_pairs.len() {
            return Err(Error::Capacity {
                what: "wall pair buffers",
                capacity: buffers.wall_pairs_back.len(),
            });
        }
        if buffers.cells.len() < 2 {
            return Err(Error::Capacity {
                what: "grid cells",
                capacity: buffers.cells.len(),
            });
        }
        if let Some((a, b)) = materials.missing_pair() {
            return Err(Error::MissingInteraction { a, b });
        }
        Ok(World {
            buf: buffers,
            n_bodies: 0,
            n_spheres: 0,
            n_pairs: 0,
            n_wall_pairs: 0,
            walls: heapless::Vec::new(),
            materials,
            config,
            time: 0.0,
            steps: 0,
            max_radius: 0.0,
            built_range: 0.0,
            needs_build: true,
            balance: Balance::NONE,
            grid: Grid::default(),
            stats: StepStats::default(),
        })
    }

    /// Room for one more body of `spheres` spheres.
    fn check_room(&self, spheres: usize) -> Result<(), Error> {
        if self.n_bodies >= self.buf.bodies.len() {
            return Err(Error::Capacity {
                what: "bodies",
                capacity: self.buf.bodies.len(),
            });
        }
        if self.n_spheres + spheres > self.buf.spheres.len() {
            return Err(Error::Capacity {
                what: "spheres",
                capacity: self.buf.spheres.len(),
            });
        }
        Ok(())
    }

    /// Add a rigid body made of `spheres` (body frame, centred on the centre of mass).
    pub fn add_body(&mut self, desc: BodyDesc, spheres: &[SphereDef]) -> Result<u32, Error> {
        self.check_room(spheres.len())?;
        check("mass", desc.mass, desc.mass > 0.0, "(0, inf) kg")?;
        for k in 0..3 {
            check(
                "inertia",
                desc.inertia[k],
                desc.inertia[k] > 0.0,
                "(0, inf) kg m^2",
            )?;
        }
        for (field, v) in [
            ("position", desc.position),
            ("velocity", desc.velocity),
            ("angular_velocity", desc.angular_velocity),
        ] {
            for k in 0..3 {
                check(field, v[k], true, "finite")?;
            }
        }
        let qlen = desc.orientation.length();
        check(
            "orientation (quaternion length)",
            qlen,
            qlen > 1e-12,
            "finite and non-zero",
        )?;
        let n = spheres.len() as f64;
        check("spheres (count)", n, n >= 1.0, "at least 1")?;
        for s in spheres {
            check("radius", s.radius, s.radius > 0.0, "(0, inf) m")?;
            for k in 0..3 {
                check("sphere offset", s.offset[k], true, "finite")?;
            }
            if s.material as usize >= self.materials.len() {
                return Err(Error::UnknownMaterial {
                    index: s.material as usize,
                    count: self.materials.len(),
                });
            }
        }
        let id = self.n_bodies as u32;
        let q = desc.orientation.normalize();
        let mut body = Body {
            position: desc.position,
            velocity: desc.velocity,
            orientation: q,
            angular_momentum: DVec3::ZERO,
            angular_velocity: desc.angular_velocity,
            mass: desc.mass,
            inv_mass: if desc.kind == BodyKind::Dynamic {
                1.0 / desc.mass
            } else {
                0.0
            },
            inertia: desc.inertia,
            min_inertia: desc.inertia.min_element(),
            angular_speed: desc.angular_velocity.length(),
            centred_sphere: spheres.len() == 1 && spheres[0].offset == DVec3::ZERO,
            force: DVec3::ZERO,
            torque: DVec3::ZERO,
            first_sphere: self.n_spheres as u32,
            sphere_count: spheres.len() as u32,
            kind: desc.kind,
        };
        body.angular_momentum = body.momentum_from_omega(desc.angular_velocity);
        for s in spheres {
            self.buf.spheres[self.n_spheres] = Sphere {
                position: desc.position + q * s.offset,
                radius: s.radius,
                body: id,
                material: s.material,
                offset: s.offset,
            };
            self.buf.aux[self.n_spheres] = SphereAux::ZERO;
            self.n_spheres += 1;
            self.max_radius = self.max_radius.max(s.radius);
        }
        self.buf.bodies[self.n_bodies] = body;
        self.n_bodies += 1;
        self.needs_build = true;
        Ok(id)
    }

    /// Re-insert a body exactly as saved (a checkpoint): every field of `body` is kept bit for bit
    /// except its sphere range, which is reassigned. `spheres` are the body's spheres as saved.
    pub fn restore_body(&mut self, body: Body, spheres: &[Sphere]) -> Result<u32, Error> {
        self.check_room(spheres.len())?;
        let id = self.n_bodies as u32;
        for s in spheres {
            if s.material as usize >= self.materials.len() {
                return Err(Error::UnknownMaterial {
                    index: s.material as usize,
                    count: self.materials.len(),
                });
            }
            self.buf.spheres[self.n_spheres] = Sphere { body: id, ..*s };
            self.buf.aux[self.n_spheres] = SphereAux::ZERO;
            self.n_spheres += 1;
            self.max_radius = self.max_radius.max(s.radius);
        }
        self.buf.bodies[self.n_bodies] = Body {
            first_sphere: self.n_spheres as u32 - spheres.len() as u32,
            sphere_count: spheres.len() as u32,
            ..body
        };
        self.n_bodies += 1;
        self.needs_build = true;
        Ok(id)
    }

    /// Remove the bodies for which `remove(index, body, its spheres)` is true (a seed leaving a
    /// machine, the excess struck off a filled box); returns how many went. The others keep their order,
    /// state and forces, and the contact histories among them (bit for bit); body and sphere
    /// indices above a removed body shift down. The pair lists are rebuilt at the next step.
    pub fn remove_bodies(
        &mut self,
        mut remove: impl FnMut(usize, &Body, &[Sphere]) -> bool,
    ) -> usize {
        const GONE: u32 = u32::MAX;
        // New sphere indices go to `aux.sorted` (scratch outside a rebuild); a removed body is
        // marked by its `first_sphere`.
        let (mut removed, mut next) = (0, 0u32);
        for b in 0..self.n_bodies {
            let body = self.buf.bodies[b];
            let first = body.first_sphere as usize;
            let range = first..first + body.sphere_count as usize;
            let gone = remove(b, &body, &self.buf.spheres[range.clone()]);
            for a in &mut self.buf.aux[range] {
                a.sorted = if gone { GONE } else { next };
                next += u32::from(!gone);
            }
            if gone {
                self.buf.bodies[b].first_sphere = GONE;
                removed += 1;
            }
        }
        if removed == 0 {
            return 0;
        }
        // Each sphere's runs of pairs lie in sphere order, so compacting them in place only ever
        // moves entries down, and the index map is monotone: a run stays sorted by partner.
        let (mut np, mut nw) = (0, 0);
        for s in 0..self.n_spheres {
            let a = self.buf.aux[s];
            let (p0, w0) = (np, nw);
            if a.sorted != GONE {
                for k in a.pair_start as usize..a.pair_end as usize {
                    let p = self.buf.pairs[k];
                    let j = self.buf.aux[p.j as usize].sorted;
                    if j != GONE {
                        self.buf.pairs[np] = Pair {
                            i: a.sorted,
                            j,
                            ..p
                        };
                        np += 1;
                    }
                }
                for k in a.wall_start as usize..a.wall_end as usize {
                    self.buf.wall_pairs[nw] = WallPair {
                        sphere: a.sorted,
                        ..self.buf.wall_pairs[k]
                    };
                    nw += 1;
                }
            }
            let a = &mut self.buf.aux[s];
            (a.pair_start, a.pair_end) = (p0 as u32, np as u32);
            (a.wall_start, a.wall_end) = (w0 as u32, nw as u32);
        }
        let (mut nb, mut ns) = (0, 0);
        for b in 0..self.n_bodies {
            let body = self.buf.bodies[b];
            if body.first_sphere == GONE {
                continue;
            }
            let first = body.first_sphere as usize;
            for k in first..first + body.sphere_count as usize {
                self.buf.spheres[ns] = Sphere {
                    body: nb as u32,
                    ..self.buf.spheres[k]
                };
                self.buf.aux[ns] = self.buf.aux[k];
                ns += 1;
            }
            self.buf.bodies[nb] = Body {
                first_sphere: (ns - body.sphere_count as usize) as u32,
                ..body
            };
            nb += 1;
        }
        (self.n_bodies, self.n_spheres) = (nb, ns);
        (self.n_pairs, self.n_wall_pairs) = (np, nw);
        self.balance.cross_valid = false;
        self.needs_build = true;
        removed
    }

    /// The spheres of body `b`.
    pub fn body_spheres(&self, b: usize) -> &[Sphere] {
        let body = &self.buf.bodies[b];
        &self.buf.spheres
            [body.first_sphere as usize..(body.first_sphere + body.sphere_count) as usize]
    }

    /// Add a wall; returns its index. Its geometry is checked ([`crate::WallShape::check`]).
    pub fn add_wall(&mut self, wall: Wall) -> Result<u16, Error> {
        wall.shape.check()?;
        if wall.material as usize >= self.materials.len() {
            return Err(Error::UnknownMaterial {
                index: wall.material as usize,
                count: self.materials.len(),
            });
        }
        let id = self.walls.len() as u16;
        self.walls.push(wall).map_err(|_| Error::Capacity {
            what: "walls",
            capacity: MAX_WALLS,
        })?;
        self.needs_build = true;
        Ok(id)
    }

    /// The bodies.
    pub fn bodies(&self) -> &[Body] {
        &self.buf.bodies[..self.n_bodies]
    }

    /// The bodies, to set velocities or positions (the pair list notices moves by itself).
    pub fn bodies_mut(&mut self) -> &mut [Body] {
        &mut self.buf.bodies[..self.n_bodies]
    }

    /// The spheres.
    pub fn spheres(&self) -> &[Sphere] {
        &self.buf.spheres[..self.n_spheres]
    }

    /// The walls.
    pub fn walls(&self) -> &[Wall] {
        &self.walls
    }

    /// The walls, to change anything about them (shape, material, enabled). Forces a pair-list
    /// rebuild before the next step; to only drive a wall use [`World::set_wall_motion`].
    pub fn walls_mut(&mut self) -> &mut [Wall] {
        self.needs_build = true;
        &mut self.walls
    }

    /// Set wall `k`'s prescribed velocity and angular velocity (about its pivot). Unlike
    /// [`World::walls_mut`] this keeps the pair list: the wall's displacement is tracked as it
    /// moves and triggers a rebuild only when it uses up the skin, so a servo that sets a new
    /// velocity every step costs nothing extra. Out-of-range `k` is ignored.
    pub fn set_wall_motion(&mut self, k: usize, velocity: DVec3, angular_velocity: DVec3) {
        if let Some(w) = self.walls.get_mut(k) {
            w.velocity = velocity;
            w.angular_velocity = angular_velocity;
        }
    }

    /// The listed sphere pairs (filter on `active` for contacts).
    pub fn pairs(&self) -> &[Pair] {
        &self.buf.pairs[..self.n_pairs]
    }

    /// The listed sphere–wall pairs.
    pub fn wall_pairs(&self) -> &[WallPair] {
        &self.buf.wall_pairs[..self.n_wall_pairs]
    }

    /// Material table.
    pub fn materials(&self) -> &MaterialTable {
        &self.materials
    }

    /// Replace the material table (calibration); every used pair must be set.
    pub fn set_materials(&mut self, materials: MaterialTable) -> Result<(), Error> {
        if let Some((a, b)) = materials.missing_pair() {
            return Err(Error::MissingInteraction { a, b });
        }
        let used = self
            .spheres()
            .iter()
            .map(|s| s.material)
            .chain(self.walls.iter().map(|w| w.material));
        for m in used {
            if m as usize >= materials.len() {
                return Err(Error::UnknownMaterial {
                    index: m as usize,
                    count: materials.len(),
                });
            }
        }
        self.materials = materials;
        Ok(())
    }

    /// Settings.
    pub fn config(&self) -> &WorldConfig {
        &self.config
    }

    /// Change settings (a rig switching profile); validated.
    pub fn set_config(&mut self, config: WorldConfig) -> Result<(), ParamError> {
        config.validate()?;
        self.config = config;
        self.needs_build = true;
        Ok(())
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Steps taken.
    pub fn step_count(&self) -> u64 {
        self.steps
    }

    /// Restore time and step counter (resuming from a checkpoint).
    pub fn set_clock(&mut self, time: f64, steps: u64) {
        self.time = time;
        self.steps = steps;
    }

    /// What the last step did.
    pub fn stats(&self) -> StepStats {
        self.stats
    }

    /// Total kinetic energy of dynamic bodies, J.
    pub fn kinetic_energy(&self) -> f64 {
        self.bodies()
            .iter()
            .filter(|b| b.kind == BodyKind::Dynamic)
            .map(Body::kinetic_energy)
            .sum()
    }

    /// The Rayleigh time step of the smallest sphere in the world, s (the stable-step reference
    /// printed in diagnoses; EDEM suggests 10–40 % of it).
    pub fn rayleigh_time_step(&self) -> f64 {
        let mut t = f64::INFINITY;
        for s in self.spheres() {
            if let Some(m) = self.materials.material(s.material) {
                t = t.min(crate::timestep::rayleigh_time_step(s.radius, m));
            }
        }
        t
    }

    /// Histories of all active contacts, for checkpoints: `(i, j, history)` of sphere pairs.
    pub fn contact_histories(&self) -> impl Iterator<Item = (u32, u32, History)> + '_ {
        self.pairs()
            .iter()
            .filter(|p| p.active)
            .map(|p| (p.i, p.j, p.history))
    }

    /// Histories of all active wall contacts: `(sphere, wall, history)`.
    pub fn wall_contact_histories(&self) -> impl Iterator<Item = (u32, u16, History)> + '_ {
        self.wall_pairs()
            .iter()
            .filter(|p| p.active)
            .map(|p| (p.sphere, p.wall, p.history))
    }

    /// Restore contact histories (after re-adding bodies and walls from a checkpoint). Pairs are
    /// listed first; histories of pairs not within reach are ignored; indices beyond the world are
    /// an error.
    pub fn restore_histories(
        &mut self,
        pairs: impl Iterator<Item = (u32, u32, History)>,
        wall_pairs: impl Iterator<Item = (u32, u16, History)>,
        range: f64,
    ) -> Result<(), StepError> {
        self.rebuild(range, &(), false)?;
        let n = self.n_spheres as u32;
        let bad = StepError::Capacity {
            what: "checkpoint history (sphere index beyond the world)",
            capacity: self.n_spheres,
        };
        for (i, j, h) in pairs {
            if i >= n || j >= n {
                return Err(bad);
            }
            let a = self.buf.aux[i as usize];
            for p in &mut self.buf.pairs[a.pair_start as usize..a.pair_end as usize] {
                if p.j == j {
                    p.history = h;
                    p.active = true;
                }
            }
        }
        for (s, w, h) in wall_pairs {
            if s >= n || w as usize >= self.walls.len() {
                return Err(bad);
            }
            let a = self.buf.aux[s as usize];
            for p in &mut self.buf.wall_pairs[a.wall_start as usize..a.wall_end as usize] {
                if p.wall == w {
                    p.history = h;
                    p.active = true;
                }
            }
        }
        Ok(())
    }

    /// Restore the forces of the last step (checkpoints), so the first half-kick after a resume
    /// is the one the uninterrupted run would have made.
    pub fn set_body_forces(&mut self, body: usize, force: DVec3, torque: DVec3) {
        if let Some(b) = self.buf.bodies[..self.n_bodies].get_mut(body) {
            b.force = force;
            b.torque = torque;
        }
    }

    /// Advance one time step with contact model `model` and hooks `hooks`, on this thread.
    pub fn step<M: ContactModel, H: Hooks>(
        &mut self,
        model: &M,
        hooks: &mut H,
    ) -> Result<(), StepError> {
        self.step_with(model, hooks, &())
    }

    /// Advance one time step, running the per-body, per-pair and per-sphere loops on `exec`. The
    /// result is bit-identical for every executor and thread count.
    pub fn step_with<M: ContactModel, H: Hooks, E: Executor>(
        &mut self,
        model: &M,
        hooks: &mut H,
        exec: &E,
    ) -> Result<(), StepError> {
        let parallel = exec.threads() > 1 && self.n_spheres >= PARALLEL_MIN_SPHERES;
        if parallel && {
            // Either pair buffer may be the list after the next rebuild.
            let pairs = self.buf.pairs.len().max(self.buf.pairs_back.len());
            self.buf.pair_results.len() < pairs
                || self.buf.pair_active.len() < pairs
                || self.buf.cross.len() < pairs
        } {
            return Err(StepError::Capacity {
                what: "parallel buffers (pair_results, pair_active, cross)",
                capacity: self
                    .buf
                    .pair_results
                    .len()
                    .min(self.buf.pair_active.len())
                    .min(self.buf.cross.len()),
            });
        }
        let dt = self.config.dt;
        let g = self.config.gravity;
        let range = model.capabilities().range;
        let tasks = exec.threads().min(MAX_TASKS);

        // 1. Half-kick, drift and the bodies' sphere positions (one pass over bodies).
        let max_disp2 = if parallel {
            self.drift_parallel(exec, tasks, g, dt)
        } else {
            let (bodies, spheres, aux) = (
                &mut self.buf.bodies[..self.n_bodies],
                &mut self.buf.spheres[..self.n_spheres],
                &mut self.buf.aux[..self.n_spheres],
            );
            drift(bodies, spheres, aux, 0, g, dt)
        };
        let mut wall_moved: f64 = 0.0;
        for w in &mut self.walls {
            w.advance(dt);
            wall_moved = wall_moved.max(w.moved);
        }

        // 2. Rebuild the pair list when anything may have come within reach unlisted.
        let half_skin = 0.5 * self.config.skin;
        if self.needs_build
            || range != self.built_range
            || libm::sqrt(max_disp2) + wall_moved >= half_skin
        {
            self.rebuild(range, exec, parallel)?;
        }
        self.time += dt;
        self.steps += 1;

        // 3. Pair forces, summed per sphere in list order; 4. wall reactions.
        let overlap_error = if parallel {
            self.forces_parallel(model, range, exec)
        } else {
            self.forces_serial(model, range)
        };
        self.wall_reactions();

        // 5. Sum per body, hooks, second half-kick. Without hooks the sum and the kick share one
        // pass over the bodies.
        let bad = if H::AFTER_FORCES {
            let aux = &self.buf.aux[..self.n_spheres];
            for b in &mut self.buf.bodies[..self.n_bodies] {
                sum_spheres(b, aux);
            }
            let mut ctx = HookContext {
                time: self.time,
                step: self.steps,
                bodies: &mut self.buf.bodies[..self.n_bodies],
                spheres: &self.buf.spheres[..self.n_spheres],
                walls: &self.walls,
            };
            hooks.after_forces(&mut ctx);
            self.kick_all(exec, parallel, tasks, g, dt, false)
        } else {
            self.kick_all(exec, parallel, tasks, g, dt, true)
        };
        // An overlap beyond the guard usually causes the non-finite state: report it first.
        if let Some(e) = overlap_error {
            return Err(e);
        }
        match bad {
            Some(body) => Err(StepError::NonFinite {
                body,
                step: self.steps,
            }),
            None => Ok(()),
        }
    }

    /// Body chunk sizes for the per-body phases: equal chunks. (Chunks aligned with the force
    /// phase's balanced sphere ranges measured 7 % slower on the reference box: the per-body work
    /// is uniform, so equal chunks balance it better than cache reuse pays.)
    fn body_chunks(&self, tasks: usize) -> heapless::Vec<usize, MAX_TASKS> {
        let nb = self.n_bodies;
        let chunk = nb.div_ceil(tasks).max(1);
        let mut out: heapless::Vec<usize, MAX_TASKS> = heapless::Vec::new();
        let mut left = nb;
        while left > 0 {
            let take = chunk.min(left);
            let _ = out.push(take);
            left -= take;
        }
        out
    }

    fn drift_parallel<E: Executor>(&mut self, exec: &E, tasks: usize, g: DVec3, dt: f64) -> f64 {
        struct Task<'t> {
            bodies: &'t mut [Body],
            spheres: &'t mut [Sphere],
            aux: &'t mut [SphereAux],
            first: usize,
            max_disp2: f64,
        }
        let chunks = self.body_chunks(tasks);
        let mut list: heapless::Vec<Task<'_>, MAX_TASKS> = heapless::Vec::new();
        let mut bodies = &mut self.buf.bodies[..self.n_bodies];
        let mut spheres = &mut self.buf.spheres[..self.n_spheres];
        let mut aux = &mut self.buf.aux[..self.n_spheres];
        let mut first = 0usize;
        for &take in &chunks {
            let b = take_front(&mut bodies, take);
            let last = &b[take - 1];
            let n_sph = (last.first_sphere + last.sphere_count) as usize - first;
            let s = take_front(&mut spheres, n_sph);
            let a = take_front(&mut aux, n_sph);
            let _ = list.push(Task {
                bodies: b,
                spheres: s,
                aux: a,
                first,
                max_disp2: 0.0,
            });
            first += n_sph;
        }
        exec.for_each(&mut list, |t| {
            t.max_disp2 = drift(t.bodies, t.spheres, t.aux, t.first, g, dt);
        });
        list.iter().map(|t| t.max_disp2).fold(0.0, f64::max)
    }

    fn kick_all<E: Executor>(
        &mut self,
        exec: &E,
        parallel: bool,
        tasks: usize,
        g: DVec3,
        dt: f64,
        sum: bool,
    ) -> Option<u32> {
        struct Task<'t> {
            bodies: &'t mut [Body],
            first: u32,
            bad: Option<u32>,
        }
        let aux = &self.buf.aux[..self.n_spheres];
        if !parallel {
            // On the calling thread: an executor (a one-thread pool) would move the bodies to
            // another core's cache every step.
            let mut bad = None;
            for (k, b) in self.buf.bodies[..self.n_bodies].iter_mut().enumerate() {
                if sum {
                    sum_spheres(b, aux);
                }
                if !kick(b, g, dt) && bad.is_none() {
                    bad = Some(k as u32);
                }
            }
            return bad;
        }
        let chunks = self.body_chunks(tasks);
        let mut list: heapless::Vec<Task<'_>, MAX_TASKS> = heapless::Vec::new();
        let mut bodies = &mut self.buf.bodies[..self.n_bodies];
        let mut first = 0u32;
        for &take in &chunks {
            let b = take_front(&mut bodies, take);
            let _ = list.push(Task {
                bodies: b,
                first,
                bad: None,
            });
            first += take as u32;
        }
        exec.for_each(&mut list, |t| {
            for (k, b) in t.bodies.iter_mut().enumerate() {
                if sum {
                    sum_spheres(b, aux);
                }
                if !kick(b, g, dt) && t.bad.is_none() {
                    t.bad = Some(t.first + k as u32);
                }
            }
        });
        list.iter().find_map(|t| t.bad)
    }

    fn forces_serial<M: ContactModel>(&mut self, model: &M, range: f64) -> Option<StepError> {
        let mut stats = TaskStats::new(self.config.max_overlap_fraction);
        let ctx = PairContext::new(
            &self.buf.bodies[..self.n_bodies],
            &self.buf.spheres[..self.n_spheres],
            &self.walls,
            &self.materials,
            self.config.dt,
            model,
            range,
        );
        // The whole world as one range: nothing crosses, nothing is stored.
        sum_range(
            &ctx,
            (0, self.n_spheres as u32),
            (0, 0, self.n_pairs),
            &mut self.buf.aux[..self.n_spheres],
            &mut self.buf.pairs[..self.n_pairs],
            &mut self.buf.wall_pairs[..self.n_wall_pairs],
            (&[], &[]),
            &mut stats,
        );
        self.finish_stats(&[stats])
    }

    /// Pair and wall forces on `exec`, bit-identical to [`Self::forces_serial`].
    ///
    /// The spheres are split into one contiguous range per thread, balanced by measured work;
    /// pairs are listed by their lower sphere `i`, so each range owns a contiguous run of pairs.
    /// A pair whose `j` lies in a later range is a cross pair; each range keeps a list of its
    /// cross pairs (remade after a pair-list rebuild or a re-split). Phase 1 evaluates the cross
    /// pairs into `pair_results`. Phase 2, per range: the cross pairs of earlier ranges, in list
    /// order, add their share to this range's spheres `j`; then the range's own pairs in list
    /// order, a local pair scattering straight to both spheres and a cross pair adding its stored
    /// result to `i`; then the walls. Every sphere so receives its contributions in the serial
    /// scatter's order (pairs where it is `j`, by `i`; pairs where it is `i`, by `j`; walls), and
    /// only the few cross pairs cost a store and a second read. (Storing and gathering every
    /// pair, as before, made the parallel step 35 % more work than the serial one.)
    fn forces_parallel<M: ContactModel, E: Executor>(
        &mut self,
        model: &M,
        range: f64,
        exec: &E,
    ) -> Option<StepError> {
        struct CrossTask<'t> {
            hi: u32,
            first: usize,
            pairs: &'t mut [Pair],
            results: &'t mut [PairResult],
            active: &'t mut [bool],
            cross: &'t mut [u32],
            cross_len: u32,
            stats: TaskStats,
        }
        struct OwnTask<'t> {
            index: usize,
            lo: u32,
            hi: u32,
            first: usize,
            first_wall: usize,
            aux: &'t mut [SphereAux],
            pairs: &'t mut [Pair],
            wall_pairs: &'t mut [WallPair],
            stats: TaskStats,
        }
        let (n_pairs, n_wall_pairs, n) = (self.n_pairs, self.n_wall_pairs, self.n_spheres);
        let guard = self.config.max_overlap_fraction;
        let ranges = exec.threads().clamp(1, MAX_TASKS).min(n.max(1));
        if self.balance.ranges != ranges || self.balance.spheres != n {
            self.balance = Balance::first_split(&self.buf.aux[..n], ranges, n_pairs, n_wall_pairs);
        }
        let remake = !self.balance.cross_valid || self.balance.age >= Balance::EVERY;
        if remake {
            self.balance.bounds = self.balance.next;
            self.balance.age = 0;
        }
        self.balance.age += 1;
        let bounds = self.balance.bounds;
        let bounds = &bounds[..=ranges];
        // Each range's first pair and wall pair (the lists' ends for the bound `n`).
        let mut firsts = [0usize; MAX_TASKS + 1];
        let mut wall_firsts = [0usize; MAX_TASKS + 1];
        for (k, &b) in bounds.iter().enumerate() {
            let a = self.buf.aux[..n].get(b as usize);
            firsts[k] = a.map_or(n_pairs, |a| a.pair_start as usize);
            wall_firsts[k] = a.map_or(n_wall_pairs, |a| a.wall_start as usize);
        }
        let mut stats: heapless::Vec<TaskStats, { 2 * MAX_TASKS }> = heapless::Vec::new();
        let ctx = PairContext::new(
            &self.buf.bodies[..self.n_bodies],
            &self.buf.spheres[..n],
            &self.walls,
            &self.materials,
            self.config.dt,
            model,
            range,
        );

        // 1. Cross pairs into the results. When the lists are remade each range finds its own
        // anew and evaluates them; otherwise the cross pairs of all ranges are dealt out in equal
        // shares (the last range has none of its own, so per-range tasks left a thread idle).
        if remake {
            let mut list: heapless::Vec<CrossTask<'_>, MAX_TASKS> = heapless::Vec::new();
            let mut pairs = &mut self.buf.pairs[..n_pairs];
            let mut results = &mut self.buf.pair_results[..n_pairs];
            let mut active = &mut self.buf.pair_active[..n_pairs];
            let mut cross = &mut self.buf.cross[..n_pairs];
            for t in 0..ranges {
                let take = firsts[t + 1] - firsts[t];
                let p = take_front(&mut pairs, take);
                let r = take_front(&mut results, take);
                let a = take_front(&mut active, take);
                let c = take_front(&mut cross, take);
                let _ = list.push(CrossTask {
                    hi: bounds[t + 1],
                    first: firsts[t],
                    pairs: p,
                    results: r,
                    active: a,
                    cross: c,
                    cross_len: 0,
                    stats: TaskStats::new(guard),
                });
            }
            exec.for_each(&mut list, |t| {
                let mut len = 0;
                for (k, p) in t.pairs.iter().enumerate() {
                    if p.j >= t.hi {
                        t.cross[len] = (t.first + k) as u32;
                        len += 1;
                    }
                }
                t.cross_len = len as u32;
                for &c in &t.cross[..len] {
                    let k = c as usize - t.first;
                    t.active[k] =
                        eval_cross(&ctx, &mut t.pairs[k], &mut t.results[k], c, &mut t.stats);
                }
            });
            for (k, t) in list.iter().enumerate() {
                let _ = stats.push(t.stats);
                self.balance.cross_len[k] = t.cross_len;
            }
        } else {
            struct ShareTask<'t> {
                base: usize,
                pairs: &'t mut [Pair],
                results: &'t mut [PairResult],
                active: &'t mut [bool],
                /// (start, end) of each run of the share in `cross`.
                runs: heapless::Vec<(usize, usize), MAX_TASKS>,
                stats: TaskStats,
            }
            let cross = &self.buf.cross[..n_pairs];
            let lens = &self.balance.cross_len;
            // The ranges' cross lists, one after another, cut into at most `ranges` shares of
            // `per` entries (the last may be shorter); a share's pairs lie between its first
            // entry's pair and the next share's.
            let mut pre = [0usize; MAX_TASKS + 1];
            for t in 0..ranges {
                pre[t + 1] = pre[t] + lens[t] as usize;
            }
            let total = pre[ranges];
            let per = total.div_ceil(ranges).max(1);
            let entry = |g: usize| {
                let t = (0..ranges).find(|&t| g < pre[t + 1]).unwrap_or(0);
                cross[firsts[t] + g - pre[t]] as usize
            };
            let mut list: heapless::Vec<ShareTask<'_>, MAX_TASKS> = heapless::Vec::new();
            let mut pairs = &mut self.buf.pairs[..n_pairs];
            let mut results = &mut self.buf.pair_results[..n_pairs];
            let mut active = &mut self.buf.pair_active[..n_pairs];
            let mut base = 0usize;
            let mut g0 = 0usize;
            while g0 < total {
                let g1 = (g0 + per).min(total);
                let end = if g1 < total { entry(g1) } else { n_pairs };
                let take = end - base;
                let p = take_front(&mut pairs, take);
                let r = take_front(&mut results, take);
                let a = take_front(&mut active, take);
                let mut runs = heapless::Vec::new();
                for t in 0..ranges {
                    let (a0, a1) = (g0.max(pre[t]), g1.min(pre[t + 1]));
                    if a0 < a1 {
                        let start = firsts[t] + a0 - pre[t];
                        let _ = runs.push((start, start + a1 - a0));
                    }
                }
                let _ = list.push(ShareTask {
                    base,
                    pairs: p,
                    results: r,
                    active: a,
                    runs,
                    stats: TaskStats::new(guard),
                });
                base = end;
                g0 = g1;
            }
            exec.for_each(&mut list, |s| {
                for &(a, b) in &s.runs {
                    for &c in &cross[a..b] {
                        let k = c as usize - s.base;
                        s.active[k] =
                            eval_cross(&ctx, &mut s.pairs[k], &mut s.results[k], c, &mut s.stats);
                    }
                }
            });
            for s in &list {
                let _ = stats.push(s.stats);
            }
        }
        self.balance.cross_valid = true;

        // 2. Per range: earlier ranges' cross pairs, own pairs in list order, walls.
        let results = &self.buf.pair_results[..n_pairs];
        let active = &self.buf.pair_active[..n_pairs];
        let cross = &self.buf.cross[..n_pairs];
        let cross_len = self.balance.cross_len;
        let mut list: heapless::Vec<OwnTask<'_>, MAX_TASKS> = heapless::Vec::new();
        {
            let mut aux = &mut self.buf.aux[..n];
            let mut pairs = &mut self.buf.pairs[..n_pairs];
            let mut wall_pairs = &mut self.buf.wall_pairs[..n_wall_pairs];
            for t in 0..ranges {
                let (lo, hi) = (bounds[t] as usize, bounds[t + 1] as usize);
                let a = take_front(&mut aux, hi - lo);
                let (first_wall, walls_end) = (wall_firsts[t], wall_firsts[t + 1]);
                let p = take_front(&mut pairs, firsts[t + 1] - firsts[t]);
                let wp = take_front(&mut wall_pairs, walls_end - first_wall);
                let _ = list.push(OwnTask {
                    index: t,
                    lo: lo as u32,
                    hi: hi as u32,
                    first: firsts[t],
                    first_wall,
                    aux: a,
                    pairs: p,
                    wall_pairs: wp,
                    stats: TaskStats::new(guard),
                });
            }
        }
        exec.for_each(&mut list, |t| {
            let (lo, hi) = (t.lo, t.hi);
            // The accumulators were zeroed with the position update.
            for u in 0..t.index {
                for &k in &cross[firsts[u]..firsts[u] + cross_len[u] as usize] {
                    let k = k as usize;
                    if !active[k] {
                        continue;
                    }
                    let r = &results[k];
                    if (lo..hi).contains(&r.j) {
                        let aj = &mut t.aux[(r.j - lo) as usize];
                        aj.force -= r.force;
                        aj.torque += r.torque_j;
                    }
                }
            }
            sum_range(
                &ctx,
                (lo, hi),
                (t.first, t.first_wall, n_pairs),
                t.aux,
                t.pairs,
                t.wall_pairs,
                (results, active),
                &mut t.stats,
            );
        });
        // Phase 2's work per range; the cross contacts are not charged to their range, since
        // between remakes phase 1 deals them out evenly.
        let mut work = [0.0; MAX_TASKS];
        for (k, t) in list.iter().enumerate() {
            let _ = stats.push(t.stats);
            work[k] = Balance::work(
                t.pairs.len() + t.wall_pairs.len(),
                t.stats.contacts + t.stats.wall_contacts,
                t.aux.len(),
            );
        }
        drop(list);
        self.balance.rebalance(&work[..ranges]);
        self.finish_stats(&stats)
    }

    /// Reduce per-task statistics into the step's stats; the overlap error is the one first in
    /// list position, whatever the tasks.
    fn finish_stats(&mut self, stats: &[TaskStats]) -> Option<StepError> {
        let mut contacts = 0;
        let mut wall_contacts = 0;
        let mut worst: f64 = 0.0;
        let mut first: Option<(usize, u32, Partner, f64)> = None;
        for s in stats {
            contacts += s.contacts;
            wall_contacts += s.wall_contacts;
            worst = worst.max(s.worst);
            if let Some(f) = s.first {
                if first.is_none_or(|g| f.0 < g.0) {
                    first = Some(f);
                }
            }
        }
        let err = first.map(|(_, sphere, partner, fraction)| StepError::Overlap {
            sphere,
            partner,
            fraction,
            step: self.steps,
        });
        self.stats.contacts = contacts;
        self.stats.wall_contacts = wall_contacts;
        self.stats.listed_pairs = self.n_pairs;
        self.stats.max_overlap_fraction = worst;
        err
    }

    fn wall_reactions(&mut self) {
        let wps = &self.buf.wall_pairs[..self.n_wall_pairs];
        for w in &mut self.walls {
            w.force = DVec3::ZERO;
            w.torque = DVec3::ZERO;
        }
        for p in wps.iter().filter(|p| p.active) {
            let w = &mut self.walls[p.wall as usize];
            w.force -= p.force;
            w.torque -= (p.point - w.pivot).cross(p.force) + p.couple;
        }
    }

    /// Rebuild the pair lists, searching partners on `exec` when `parallel`; on a capacity error
    /// leave empty, consistent lists (histories are lost) so that the world can be inspected or
    /// stepped again after a larger buffer is lent.
    fn rebuild<E: Executor>(
        &mut self,
        range: f64,
        exec: &E,
        parallel: bool,
    ) -> Result<(), StepError> {
        self.balance.cross_valid = false;
        let r = self.rebuild_lists(range, exec, parallel);
        if r.is_err() {
            self.n_pairs = 0;
            self.n_wall_pairs = 0;
            for a in &mut self.buf.aux[..self.n_spheres] {
                (a.pair_start, a.pair_end) = (0, 0);
                (a.wall_start, a.wall_end) = (0, 0);
            }
            self.needs_build = true;
        }
        r
    }

    /// Rebuild the pair lists from a cell grid, carrying histories over.
    fn rebuild_lists<E: Executor>(
        &mut self,
        range: f64,
        exec: &E,
        parallel: bool,
    ) -> Result<(), StepError> {
        let n = self.n_spheres;
        let skin = self.config.skin;
        let lo = self.config.domain_min;
        let ext = self.config.domain_max - lo;
        let mut cell = (2.0 * self.max_radius + range + skin).max(1e-9);
        let cap = self.buf.cells.len() - 1;
        let dims = loop {
            let d = |e: f64| -> u32 { ((e / cell) as u32).clamp(1, 1 << 20) };
            let dims = [d(ext.x), d(ext.y), d(ext.z)];
            if (dims[0] as usize) * (dims[1] as usize) * (dims[2] as usize) <= cap {
                break dims;
            }
            cell *= 1.25;
        };
        // Points beyond the last cell (or outside the domain) clamp into the edge cells; two points
        // within `cell` of each other still land in the same or adjacent cells.
        self.grid = Grid {
            origin: lo,
            inv_cell: 1.0 / cell,
            dims,
        };
        let grid = self.grid;
        let nc = (grid.dims[0] * grid.dims[1] * grid.dims[2]) as usize;

        // Counting sort of spheres into cells.
        let cells = &mut self.buf.cells[..nc + 1];
        cells.fill(0);
        let spheres = &self.buf.spheres[..n];
        let aux = &mut self.buf.aux[..n];
        for (s, a) in spheres.iter().zip(aux.iter_mut()) {
            let c = grid.index(grid.coords(s.position));
            a.cell = c;
            cells[c as usize + 1] += 1;
        }
        for c in 0..nc {
            cells[c + 1] += cells[c];
        }
        for s in 0..n {
            let c = aux[s].cell as usize;
            let slot = cells[c] as usize;
            aux[slot].sorted = s as u32;
            cells[c] += 1;
        }
        for c in (1..=nc).rev() {
            cells[c] = cells[c - 1];
        }
        cells[0] = 0;

        // Sphere pairs, per owner in index order, partners sorted.
        core::mem::swap(&mut self.buf.pairs, &mut self.buf.pairs_back);
        let old = &self.buf.pairs_back[..self.n_pairs];
        let bodies = &self.buf.bodies[..self.n_bodies];
        let cells = &self.buf.cells[..nc + 1];
        // A sphere's new pairs, sorted by partner, take the histories of its old ones.
        let place_pairs = |mine: &mut [Pair], a: &mut SphereAux, first: usize| {
            carry_histories(mine, &old[a.pair_start as usize..a.pair_end as usize]);
            a.pair_start = first as u32;
            a.pair_end = (first + mine.len()) as u32;
        };
        let found = if parallel {
            per_sphere_lists(
                exec,
                &mut self.buf.cross[..],
                &mut self.buf.pairs[..],
                aux,
                |s, aux, push| {
                    search_partners(s, spheres, bodies, aux, cells, &grid, (range, skin), push)
                },
                |s, js, mine: &mut [Pair], a, first| {
                    for (p, &j) in mine.iter_mut().zip(js) {
                        *p = Pair {
                            i: s,
                            j,
                            ..Pair::ZERO
                        };
                    }
                    place_pairs(mine, a, first);
                },
            )
        } else {
            None
        };
        let pairs_full = StepError::Capacity {
            what: "pairs",
            capacity: self.buf.pairs.len(),
        };
        let np = match found {
            Some(r) => r.ok_or(pairs_full)?,
            None => {
                let new = &mut *self.buf.pairs;
                let mut np = 0usize;
                for s in 0..n {
                    let start = np;
                    let fits = search_partners(
                        s,
                        spheres,
                        bodies,
                        aux,
                        cells,
                        &grid,
                        (range, skin),
                        |t| {
                            if np >= new.len() {
                                return false;
                            }
                            new[np] = Pair {
                                i: s as u32,
                                j: t,
                                ..Pair::ZERO
                            };
                            np += 1;
                            true
                        },
                    );
                    if !fits {
                        return Err(StepError::Capacity {
                            what: "pairs",
                            capacity: new.len(),
                        });
                    }
                    let mine = &mut new[start..np];
                    mine.sort_unstable_by_key(|p| p.j);
                    place_pairs(mine, &mut aux[s], start);
                }
                np
            }
        };
        self.n_pairs = np;

        // Sphere–wall pairs.
        core::mem::swap(&mut self.buf.wall_pairs, &mut self.buf.wall_pairs_back);
        let old = &self.buf.wall_pairs_back[..self.n_wall_pairs];
        let walls = &self.walls[..];
        // Walls have infinite mass: a kinematic body against a wall has no dynamics (and an
        // infinite equivalent mass).
        let wall_search = |s: usize, push: &mut dyn FnMut(u32) -> bool| -> bool {
            let si = &spheres[s];
            if bodies[si.body as usize].inv_mass == 0.0 {
                return true;
            }
            let reach = si.radius + range + skin;
            for (w, wall) in walls.iter().enumerate() {
                if !wall.enabled {
                    continue;
                }
                if let Some(p) = wall.shape.proximity(si.position, reach) {
                    if p.distance < reach && !push(w as u32) {
                        return false;
                    }
                }
            }
            true
        };
        let wall_write =
            |s: u32, ws: &[u32], mine: &mut [WallPair], a: &mut SphereAux, first: usize| {
                let prev = &old[a.wall_start as usize..a.wall_end as usize];
                for (p, &w) in mine.iter_mut().zip(ws) {
                    *p = prev
                        .iter()
                        .find(|q| q.wall as u32 == w)
                        .copied()
                        .unwrap_or(WallPair {
                            sphere: s,
                            wall: w as u16,
                            ..WallPair::ZERO
                        });
                }
                a.wall_start = first as u32;
                a.wall_end = (first + mine.len()) as u32;
            };
        let walls_full = StepError::Capacity {
            what: "wall pairs",
            capacity: self.buf.wall_pairs.len(),
        };
        let found = if parallel {
            per_sphere_lists(
                exec,
                &mut self.buf.cross[..],
                &mut self.buf.wall_pairs[..],
                aux,
                |s, _, push| wall_search(s, push),
                wall_write,
            )
        } else {
            None
        };
        let nw = match found {
            Some(r) => r.ok_or(walls_full)?,
            None => {
                let new = &mut *self.buf.wall_pairs;
                let mut nw = 0usize;
                let mut ws = [0u32; MAX_WALLS];
                for (s, a) in aux.iter_mut().enumerate() {
                    let mut k = 0;
                    wall_search(s, &mut |w| {
                        ws[k] = w;
                        k += 1;
                        true
                    });
                    if nw + k > new.len() {
                        return Err(walls_full);
                    }
                    wall_write(s as u32, &ws[..k], &mut new[nw..nw + k], a, nw);
                    nw += k;
                }
                nw
            }
        };
        self.n_wall_pairs = nw;

        for (a, s) in aux.iter_mut().zip(spheres) {
            a.ref_position = s.position;
        }
        for w in &mut self.walls {
            w.moved = 0.0;
        }
        self.built_range = range;
        self.needs_build = false;
        self.stats.rebuilds += 1;
        Ok(())
    }
}

/// Half-kick, drift and sphere placement of `bodies`, whose spheres are `spheres` (starting at
/// sphere index `first`); returns the largest squared sphere displacement since the last build.
/// Anisotropic bodies are rotated [`ROTATION_LANES`] at a time (bit for bit the same as one at a
/// time) and placed once their batch is full.
#[inline(always)]
fn drift(
    bodies: &mut [Body],
    spheres: &mut [Sphere],
    aux: &mut [SphereAux],
    first: usize,
    g: DVec3,
    dt: f64,
) -> f64 {
    let mut max_disp2: f64 = 0.0;
    let mut batch = [0usize; ROTATION_LANES];
    let mut queued = 0;
    for k in 0..bodies.len() {
        let b = &mut bodies[k];
        match b.kind {
            BodyKind::Dynamic => {
                b.velocity += (b.force * b.inv_mass + g) * (0.5 * dt);
                b.angular_momentum += b.torque * (0.5 * dt);
                b.position += b.velocity * dt;
                if b.is_isotropic() {
                    b.angular_velocity = b.angular_momentum / b.inertia.x;
                    if !b.centred_sphere {
                        b.orientation =
                            (cayley(b.angular_velocity * dt) * b.orientation).normalize();
                    }
                } else {
                    batch[queued] = k;
                    queued += 1;
                    if queued == ROTATION_LANES {
                        rotate_queued(bodies, &batch, queued, dt);
                        for &k in &batch {
                            max_disp2 =
                                place_spheres(&mut bodies[k], spheres, aux, first, max_disp2);
                        }
                        queued = 0;
                    }
                    continue;
                }
            }
            BodyKind::Kinematic => {
                b.position += b.velocity * dt;
                if b.angular_velocity != DVec3::ZERO {
                    b.orientation = (cayley(b.angular_velocity * dt) * b.orientation).normalize();
                }
            }
        }
        max_disp2 = place_spheres(b, spheres, aux, first, max_disp2);
    }
    if queued > 0 {
        rotate_queued(bodies, &batch, queued, dt);
        for &k in &batch[..queued] {
            max_disp2 = place_spheres(&mut bodies[k], spheres, aux, first, max_disp2);
        }
    }
    max_disp2
}

/// Free rotation of the first `n` (≥ 1) bodies listed in `batch`, and their angular velocity.
/// A partial batch's other lanes hold indices of bodies already rotated this step: they are
/// computed and discarded, so that one path rotates every body.
#[inline(always)]
fn rotate_queued(bodies: &mut [Body], batch: &[usize; ROTATION_LANES], n: usize, dt: f64) {
    let rotated = rotate_free_lanes(
        batch.map(|k| bodies[k].orientation),
        batch.map(|k| bodies[k].angular_momentum),
        batch.map(|k| bodies[k].inertia),
        dt,
    );
    for (&k, q) in batch[..n].iter().zip(rotated) {
        let b = &mut bodies[k];
        b.orientation = q;
        b.angular_velocity = b.omega_from_momentum();
    }
}

/// Anisotropic bodies rotated together in [`drift`]: four chains fill the latency of one (eight
/// measured no faster on the README's first command: 43.3 s, four 42.9 s).
const ROTATION_LANES: usize = 4;

/// The spheres of a drifted body placed, their accumulators zeroed; returns `max_disp2` raised
/// to their largest squared displacement since the last build. (`if d > m`: the same result as
/// `f64::max` for these non-negative values, NaN included, without its NaN test in the chain.)
#[inline(always)]
fn place_spheres(
    b: &mut Body,
    spheres: &mut [Sphere],
    aux: &mut [SphereAux],
    first: usize,
    mut max_disp2: f64,
) -> f64 {
    b.angular_speed = b.angular_velocity.length();
    let range = b.first_sphere as usize - first..(b.first_sphere + b.sphere_count) as usize - first;
    for (s, a) in spheres[range.clone()].iter_mut().zip(&mut aux[range]) {
        a.force = DVec3::ZERO;
        a.torque = DVec3::ZERO;
        s.position = if b.centred_sphere {
            b.position
        } else {
            b.position + b.orientation * s.offset
        };
        let d = (s.position - a.ref_position).length_squared();
        if d > max_disp2 {
            max_disp2 = d;
        }
    }
    max_disp2
}

/// Sums of one range of spheres, `lo..hi` (the whole world when serial), in the serial scatter's
/// order: its pairs in list order, a pair inside the range scattering straight to both spheres
/// and a cross pair (partner at or beyond `hi`) adding its stored result to `i`; then its walls.
/// `first` and `first_wall` are the positions of the range's first pair and wall pair, so that
/// overlap errors carry list positions; the accumulators were zeroed with the position update
/// (and, in parallel, already hold the earlier ranges' cross pairs).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn sum_range<M: ContactModel>(
    ctx: &PairContext<'_, M>,
    (lo, hi): (u32, u32),
    (first, first_wall, n_pairs): (usize, usize, usize),
    aux: &mut [SphereAux],
    pairs: &mut [Pair],
    wall_pairs: &mut [WallPair],
    (results, active): (&[PairResult], &[bool]),
    stats: &mut TaskStats,
) {
    for (k, p) in pairs.iter_mut().enumerate() {
        let at = first + k;
        if p.j >= hi {
            if active[at] {
                let ai = &mut aux[(p.i - lo) as usize];
                ai.force += results[at].force;
                ai.torque += results[at].torque_i;
            }
        } else if let Some(c) = eval_pair(ctx, p) {
            stats.record(at, c.overlap, c.rmin, p.i, Partner::Sphere(p.j));
            let ai = &mut aux[(p.i - lo) as usize];
            ai.force += c.result.force;
            ai.torque += c.result.torque_i;
            let aj = &mut aux[(p.j - lo) as usize];
            aj.force -= c.result.force;
            aj.torque += c.result.torque_j;
        }
    }
    for (k, p) in wall_pairs.iter_mut().enumerate() {
        if let Some(c) = eval_wall_pair(ctx, p) {
            let at = n_pairs + first_wall + k;
            stats.record(at, c.overlap, c.rmin, p.sphere, Partner::Wall(p.wall));
            let a = &mut aux[(p.sphere - lo) as usize];
            a.force += p.force;
            a.torque += p.torque;
        }
    }
}

/// Call `push(t)` for every sphere `t > s` of another body within `range + skin` of touching `s`
/// (not two kinematic bodies), in cell order; false as soon as `push` refuses.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn search_partners(
    s: usize,
    spheres: &[Sphere],
    bodies: &[Body],
    aux: &[SphereAux],
    cells: &[u32],
    grid: &Grid,
    (range, skin): (f64, f64),
    mut push: impl FnMut(u32) -> bool,
) -> bool {
    let si = spheres[s];
    let kin_i = bodies[si.body as usize].inv_mass == 0.0;
    let c = grid.coords(si.position);
    for dz in -1i32..=1 {
        let z = c[2] as i32 + dz;
        if z < 0 || z >= grid.dims[2] as i32 {
            continue;
        }
        for dy in -1i32..=1 {
            let y = c[1] as i32 + dy;
            if y < 0 || y >= grid.dims[1] as i32 {
                continue;
            }
            let x0 = (c[0] as i32 - 1).max(0) as u32;
            let x1 = (c[0] + 1).min(grid.dims[0] - 1);
            // Cells adjacent in x are contiguous in the sorted order: one range.
            let first = grid.index([x0, y as u32, z as u32]) as usize;
            let last = grid.index([x1, y as u32, z as u32]) as usize;
            for k in cells[first]..cells[last + 1] {
                let t = aux[k as usize].sorted as usize;
                if t <= s {
                    continue;
                }
                let st = &spheres[t];
                if st.body == si.body {
                    continue;
                }
                if kin_i && bodies[st.body as usize].inv_mass == 0.0 {
                    continue;
                }
                let cut = si.radius + st.radius + range + skin;
                if (si.position - st.position).length_squared() < cut * cut && !push(t as u32) {
                    return false;
                }
            }
        }
    }
    true
}

/// Carry histories from the previous list of the same owner (both sorted by partner).
#[inline(always)]
fn carry_histories(mine: &mut [Pair], prev: &[Pair]) {
    let mut k = 0;
    for p in mine.iter_mut() {
        while k < prev.len() && prev[k].j < p.j {
            k += 1;
        }
        if k < prev.len() && prev[k].j == p.j {
            *p = prev[k];
        }
    }
}

/// Per-sphere lists (pairs, wall pairs) built on `exec`, identical to the serial loop's: each
/// thread runs `search(s, aux, push)` for an equal share of the spheres into its share of
/// `scratch` (per sphere: the count, then the items, sorted), then writes its spheres' entries at
/// its offset with `write(s, items, entries, aux_of_s, first_index)`. `None` when a share of
/// `scratch` is too small (the caller builds serially); `Some(None)` when the entries exceed
/// `out`; else the number of entries.
fn per_sphere_lists<E: Executor, T: Send>(
    exec: &E,
    scratch: &mut [u32],
    out: &mut [T],
    aux: &mut [SphereAux],
    search: impl Fn(usize, &[SphereAux], &mut dyn FnMut(u32) -> bool) -> bool + Sync,
    write: impl Fn(u32, &[u32], &mut [T], &mut SphereAux, usize) + Sync,
) -> Option<Option<usize>> {
    struct Search<'t> {
        lo: usize,
        hi: usize,
        scratch: &'t mut [u32],
        used: usize,
        fits: bool,
    }
    struct Write<'t, T> {
        lo: usize,
        start: usize,
        scratch: &'t [u32],
        aux: &'t mut [SphereAux],
        out: &'t mut [T],
    }
    let n = aux.len();
    let ranges = exec.threads().clamp(1, MAX_TASKS).min(n.max(1));
    let share = scratch.len() / ranges;
    let mut list: heapless::Vec<Search<'_>, MAX_TASKS> = heapless::Vec::new();
    let mut rest = &mut scratch[..share * ranges];
    for t in 0..ranges {
        let seg = take_front(&mut rest, share);
        let _ = list.push(Search {
            lo: n * t / ranges,
            hi: n * (t + 1) / ranges,
            scratch: seg,
            used: 0,
            fits: true,
        });
    }
    {
        let aux = &*aux;
        exec.for_each(&mut list, |t| {
            for s in t.lo..t.hi {
                let at = t.used;
                if at >= t.scratch.len() {
                    t.fits = false;
                    return;
                }
                let mut used = at + 1;
                let seg = &mut *t.scratch;
                let fits = search(s, aux, &mut |item| {
                    if used >= seg.len() {
                        return false;
                    }
                    seg[used] = item;
                    used += 1;
                    true
                });
                if !fits {
                    t.fits = false;
                    return;
                }
                seg[at] = (used - at - 1) as u32;
                seg[at + 1..used].sort_unstable();
                t.used = used;
            }
        });
    }
    if list.iter().any(|t| !t.fits) {
        return None;
    }
    let total: usize = list.iter().map(|t| t.used - (t.hi - t.lo)).sum();
    if total > out.len() {
        return Some(None);
    }
    let mut writes: heapless::Vec<Write<'_, T>, MAX_TASKS> = heapless::Vec::new();
    let mut aux_rest = &mut *aux;
    let mut out_rest = &mut out[..total];
    let mut start = 0;
    for t in &list {
        let count = t.used - (t.hi - t.lo);
        let a = take_front(&mut aux_rest, t.hi - t.lo);
        let o = take_front(&mut out_rest, count);
        let _ = writes.push(Write {
            lo: t.lo,
            start,
            scratch: &t.scratch[..t.used],
            aux: a,
            out: o,
        });
        start += count;
    }
    exec.for_each(&mut writes, |w| {
        let (mut pos, mut k) = (0, 0);
        for (d, a) in w.aux.iter_mut().enumerate() {
            let count = w.scratch[pos] as usize;
            let items = &w.scratch[pos + 1..pos + 1 + count];
            pos += 1 + count;
            write(
                (w.lo + d) as u32,
                items,
                &mut w.out[k..k + count],
                a,
                w.start + k,
            );
            k += count;
        }
    });
    Some(Some(total))
}

/// Second half-kick; false when the body's state is no longer finite.
#[inline(always)]
fn kick(b: &mut Body, g: DVec3, dt: f64) -> bool {
    if b.kind != BodyKind::Dynamic {
        return true;
    }
    b.velocity += (b.force * b.inv_mass + g) * (0.5 * dt);
    b.angular_momentum += b.torque * (0.5 * dt);
    b.angular_velocity = b.omega_from_momentum();
    b.position.is_finite() && b.velocity.is_finite() && b.angular_momentum.is_finite()
}

/// What a pair evaluation reads.
struct PairContext<'c, M> {
    bodies: &'c [Body],
    spheres: &'c [Sphere],
    walls: &'c [Wall],
    materials: &'c MaterialTable,
    model: &'c M,
    range: f64,
    dt: f64,
    inv_dt: f64,
}

impl<'c, M> PairContext<'c, M> {
    fn new(
        bodies: &'c [Body],
        spheres: &'c [Sphere],
        walls: &'c [Wall],
        materials: &'c MaterialTable,
        dt: f64,
        model: &'c M,
        range: f64,
    ) -> Self {
        PairContext {
            bodies,
            spheres,
            walls,
            materials,
            model,
            range,
            dt,
            inv_dt: 1.0 / dt,
        }
    }
}

/// An active contact's contribution and its overlap (for the guard).
struct Contribution {
    result: PairResult,
    overlap: f64,
    rmin: f64,
}

/// Contact statistics of one task, reduced in task order.
#[derive(Clone, Copy, Debug)]
struct TaskStats {
    contacts: usize,
    wall_contacts: usize,
    worst: f64,
    guard: f64,
    /// The first contact beyond the guard: list position (walls after all pairs), sphere,
    /// partner, overlap fraction.
    first: Option<(usize, u32, Partner, f64)>,
}

impl TaskStats {
    fn new(guard: f64) -> Self {
        TaskStats {
            contacts: 0,
            wall_contacts: 0,
            worst: 0.0,
            guard,
            first: None,
        }
    }

    /// Count a contact; track the worst overlap and the first one beyond the guard (always near
    /// a new worst, so the division happens only then).
    #[inline(always)]
    fn record(&mut self, at: usize, overlap: f64, rmin: f64, sphere: u32, partner: Partner) {
        match partner {
            Partner::Sphere(_) => self.contacts += 1,
            Partner::Wall(_) => self.wall_contacts += 1,
        }
        // The product only screens out contacts that cannot be a new worst; its margin (far above
        // rounding) keeps the screen from dropping a tie, so `worst` is the exact maximum of the
        // quotients whatever the split into tasks.
        if overlap >= self.worst * rmin * (1.0 - 1e-12) {
            let frac = overlap / rmin;
            if frac > self.worst {
                self.worst = frac;
            }
            if frac > self.guard && self.first.is_none() {
                self.first = Some((at, sphere, partner, frac));
            }
        }
    }
}

/// The first `n` elements of `*s`, leaving the rest in `*s`: splits a buffer into disjoint
/// tasks front to back.
#[inline(always)]
fn take_front<'t, T>(s: &mut &'t mut [T], n: usize) -> &'t mut [T] {
    let (head, rest) = core::mem::take(s).split_at_mut(n);
    *s = rest;
    head
}

/// Evaluate cross pair `c` (its list position) into its result slot; whether it is in contact.
#[inline(always)]
fn eval_cross<M: ContactModel>(
    ctx: &PairContext<'_, M>,
    p: &mut Pair,
    slot: &mut PairResult,
    c: u32,
    stats: &mut TaskStats,
) -> bool {
    match eval_pair(ctx, p) {
        Some(res) => {
            stats.record(c as usize, res.overlap, res.rmin, p.i, Partner::Sphere(p.j));
            *slot = res.result;
            true
        }
        None => false,
    }
}

/// The model's force on `i` for a measured contact, with the history kept in the tangent plane.
#[inline(always)]
fn apply_model<M: ContactModel>(
    ctx: &PairContext<'_, M>,
    geom: &ContactGeometry,
    history: &mut History,
) -> (DVec3, ContactForce) {
    project_history(history, geom.normal);
    let mut out = ContactForce::default();
    let pair = ctx.materials.pair(geom.material_i, geom.material_j);
    ctx.model.force(geom, pair, history, &mut out);
    (geom.normal * out.normal + out.tangential, out)
}

/// Evaluate one listed sphere pair: `None` (and the history dropped) when out of reach.
#[inline(always)]
fn eval_pair<M: ContactModel>(ctx: &PairContext<'_, M>, p: &mut Pair) -> Option<Contribution> {
    let si = &ctx.spheres[p.i as usize];
    let sj = &ctx.spheres[p.j as usize];
    let d = si.position - sj.position;
    let rsum = si.radius + sj.radius;
    let reach = rsum + ctx.range;
    let d2 = d.length_squared();
    if d2 >= reach * reach {
        if p.active {
            *p = Pair {
                i: p.i,
                j: p.j,
                ..Pair::ZERO
            };
        }
        return None;
    }
    let dist = libm::sqrt(d2);
    // Coincident centres have no direction: any unit normal serves (the guard reports them).
    let n = if dist > 0.0 {
        d * (1.0 / dist)
    } else {
        DVec3::Z
    };
    let overlap = rsum - dist;
    let bi = &ctx.bodies[si.body as usize];
    let bj = &ctx.bodies[sj.body as usize];
    let point = si.position - n * (si.radius - 0.5 * overlap);
    let lever_i = point - bi.position;
    let lever_j = point - bj.position;
    let rel = (bi.velocity + bi.angular_velocity.cross(lever_i))
        - (bj.velocity + bj.angular_velocity.cross(lever_j));
    let lever_length = |b: &Body, r: f64, lever: DVec3| {
        if b.centred_sphere {
            r - 0.5 * overlap
        } else {
            lever.length()
        }
    };
    let finite = |b: &Body, x: f64| if b.inv_mass > 0.0 { x } else { f64::INFINITY };
    let geom = ContactGeometry {
        normal: n,
        overlap,
        radius_i: si.radius,
        radius_j: sj.radius,
        eff_radius: si.radius * sj.radius / rsum,
        eff_mass: 1.0 / (bi.inv_mass + bj.inv_mass),
        point,
        lever_i,
        lever_j,
        lever_length_i: lever_length(bi, si.radius, lever_i),
        lever_length_j: lever_length(bj, sj.radius, lever_j),
        angular_speed_i: bi.angular_speed,
        angular_speed_j: bj.angular_speed,
        inv_dt: ctx.inv_dt,
        rel_velocity: rel,
        omega_i: bi.angular_velocity,
        omega_j: bj.angular_velocity,
        mass_i: finite(bi, bi.mass),
        mass_j: finite(bj, bj.mass),
        inertia_i: finite(bi, bi.min_inertia),
        inertia_j: finite(bj, bj.min_inertia),
        dt: ctx.dt,
        material_i: si.material,
        material_j: sj.material,
        wall: false,
    };
    let (f, out) = apply_model(ctx, &geom, &mut p.history);
    p.active = true;
    Some(Contribution {
        result: PairResult {
            force: f,
            torque_i: lever_i.cross(f) + out.torque_i,
            torque_j: out.torque_j - lever_j.cross(f),
            j: p.j,
        },
        overlap,
        rmin: si.radius.min(sj.radius),
    })
}

/// Evaluate one listed sphere–wall pair, storing its force, point and torque in the pair.
#[inline(always)]
fn eval_wall_pair<M: ContactModel>(
    ctx: &PairContext<'_, M>,
    p: &mut WallPair,
) -> Option<Contribution> {
    let s = &ctx.spheres[p.sphere as usize];
    let w = &ctx.walls[p.wall as usize];
    let reach = s.radius + ctx.range;
    let prox = match w.shape.proximity(s.position, reach) {
        Some(x) if w.enabled && x.distance < reach && w.shape.in_extent(s.position) => x,
        _ => {
            if p.active {
                *p = WallPair {
                    sphere: p.sphere,
                    wall: p.wall,
                    ..WallPair::ZERO
                };
            }
            return None;
        }
    };
    let n = prox.normal;
    let overlap = s.radius - prox.distance;
    let b = &ctx.bodies[s.body as usize];
    let point = s.position - n * (s.radius - 0.5 * overlap);
    let lever_i = point - b.position;
    let rel = b.velocity + b.angular_velocity.cross(lever_i) - w.velocity_at(point);
    let dynamic = b.inv_mass > 0.0;
    let geom = ContactGeometry {
        normal: n,
        overlap,
        radius_i: s.radius,
        radius_j: f64::INFINITY,
        eff_radius: s.radius,
        eff_mass: if dynamic { b.mass } else { f64::INFINITY },
        point,
        lever_i,
        lever_j: DVec3::ZERO,
        lever_length_i: if b.centred_sphere {
            s.radius - 0.5 * overlap
        } else {
            lever_i.length()
        },
        lever_length_j: 0.0,
        angular_speed_i: b.angular_speed,
        angular_speed_j: w.angular_velocity.length(),
        inv_dt: ctx.inv_dt,
        rel_velocity: rel,
        omega_i: b.angular_velocity,
        omega_j: w.angular_velocity,
        mass_i: if dynamic { b.mass } else { f64::INFINITY },
        mass_j: f64::INFINITY,
        inertia_i: if dynamic {
            b.min_inertia
        } else {
            f64::INFINITY
        },
        inertia_j: f64::INFINITY,
        dt: ctx.dt,
        material_i: s.material,
        material_j: w.material,
        wall: true,
    };
    let (f, out) = apply_model(ctx, &geom, &mut p.history);
    p.force = f;
    p.point = point;
    p.torque = lever_i.cross(f) + out.torque_i;
    p.couple = out.torque_i;
    p.active = true;
    Some(Contribution {
        result: PairResult::ZERO,
        overlap,
        rmin: s.radius,
    })
}

/// A body's force and torque: its spheres' accumulators summed in sphere order.
#[inline(always)]
fn sum_spheres(b: &mut Body, aux: &[SphereAux]) {
    let mut f = DVec3::ZERO;
    let mut t = DVec3::ZERO;
    for a in &aux[b.first_sphere as usize..(b.first_sphere + b.sphere_count) as usize] {
        f += a.force;
        t += a.torque;
    }
    b.force = f;
    b.torque = t;
}

/// Keep history vectors in the current tangent plane, preserving their magnitude (the contact
/// frame rotates; a spring must not grow a normal component nor lose stored energy).
#[inline(always)]
fn project_history(h: &mut History, n: DVec3) {
    for v in [&mut h.tangential, &mut h.rolling] {
        let before = v.length_squared();
        if before == 0.0 {
            continue;
        }
        let p = *v - n * v.dot(n);
        let after = p.length_squared();
        *v = if after > 0.0 {
            p * libm::sqrt(before / after)
        } else {
            DVec3::ZERO
        };
    }
}
