//! The settled-box reference problem, rebuilt bit for bit from `gen_lattice.py`:
//! N spheres of d = 8 mm, ρ = 1340 kg/m³ on a jittered simple-cubic lattice (22 × 22 per layer,
//! spacing 1.1 d, jitter ±0.04 d in x and y from splitmix64 seed 20250722, two draws per sphere),
//! in a closed 0.2 × 0.2 × 0.4 m box of planar walls, gravity −z, Hertz–Mindlin with e = 0.45,
//! μs = 0.55, μr = 0.05, E = 462 MPa (G = 165 MPa, ν = 0.4) for spheres and walls, dt = 5e-6 s,
//! skin 0.1 d (LAMMPS' `neighbor 0.0008 bin`).

use crate::splitmix::SplitMix64;
use chufa_core::glam::DVec3;
use chufa_core::{
    BodyDesc, Clump, Control, CubicClump, Error, Interaction, Material, MaterialTable, OutputSpec,
    Rig, ShapeBuilder, SolidSphere, Wall, World, WorldConfig,
};

/// What sits at each lattice site.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Particle {
    /// A solid sphere of 8 mm (the LAMMPS problem).
    Sphere,
    /// A [`CubicClump`] of 9 spheres inside the 8 mm sphere, same mass and inertia.
    Clump9,
}

/// The reference problem as a rig: settles for `settle_steps`, then is done.
#[derive(Clone, Debug)]
pub struct SettledBox {
    /// Number of particles (10,000 in the reference).
    pub count: usize,
    /// Particle kind.
    pub particle: Particle,
    /// Settling steps (60,000 in the reference: 0.3 s).
    pub settle_steps: u64,
    /// Rolling friction μr of every pair (0.05 in the reference). EDEM's couple uses the lever
    /// |x_contact − x_body| = R, LAMMPS' `rolling sds` the equivalent radius R* = R/2 for equal
    /// spheres: 0.025 here gives LAMMPS' limiting rolling torque.
    pub rolling_friction: f64,
    done_steps: u64,
}

const D: f64 = 0.008;
const RHO: f64 = 1340.0;
const L: f64 = 0.2;
const H: f64 = 0.4;
const NXY: usize = 22;
/// Time step of the reference problem, s.
pub const DT: f64 = 5e-6;

impl SettledBox {
    /// The reference problem with `count` particles of `particle` kind.
    pub fn new(count: usize, particle: Particle, settle_steps: u64) -> Self {
        SettledBox {
            count,
            particle,
            settle_steps,
            rolling_friction: 0.05,
            done_steps: 0,
        }
    }

    /// Spheres per particle.
    pub fn spheres_per_particle(&self) -> usize {
        match self.particle {
            Particle::Sphere => 1,
            Particle::Clump9 => 9,
        }
    }

    /// Lattice site `n` with its jitter drawn from `rng` (two draws, x then y).
    pub fn site(n: usize, rng: &mut SplitMix64) -> DVec3 {
        let s = 1.1 * D;
        let x0 = (L - (NXY - 1) as f64 * s) / 2.0;
        let z0 = D / 2.0 + 0.1 * D;
        let jit = 0.08 * D;
        let (i, j, k) = (n % NXY, (n / NXY) % NXY, n / (NXY * NXY));
        let dx = (rng.uniform() - 0.5) * jit;
        let dy = (rng.uniform() - 0.5) * jit;
        DVec3::new(
            x0 + i as f64 * s + dx,
            x0 + j as f64 * s + dy,
            z0 + k as f64 * s,
        )
    }

    fn add_box(&mut self, world: &mut World<'_>) -> Result<(), Error> {
        for k in 0..3 {
            let mut n = DVec3::ZERO;
            n[k] = 1.0;
            let top = [L, L, H][k];
            world.add_wall(Wall::plane(DVec3::ZERO, n, 0))?;
            world.add_wall(Wall::plane(n * top, -n, 0))?;
        }
        self.done_steps = 0;
        Ok(())
    }

    fn clump(&self) -> Result<Clump, Error> {
        match self.particle {
            Particle::Sphere => SolidSphere.build(&D, 1, RHO, 0),
            Particle::Clump9 => CubicClump.build(&D, 9, RHO, 0),
        }
    }
}

const OUTPUTS: &[OutputSpec] = &[
    OutputSpec {
        key: "kinetic_energy_j",
        unit: "J",
        doc: "kinetic energy at the end of settling",
    },
    OutputSpec {
        key: "contacts_per_particle",
        unit: "1",
        doc: "particle-particle contacts per particle, each counted for both partners",
    },
    OutputSpec {
        key: "wall_contacts",
        unit: "1",
        doc: "sphere-wall contacts",
    },
];

impl Rig for SettledBox {
    fn name(&self) -> &'static str {
        "settled-box"
    }
    fn outputs(&self) -> &'static [OutputSpec] {
        OUTPUTS
    }
    /// The one material (spheres and walls share it, as in `model.in`).
    fn materials(&self) -> Result<MaterialTable, Error> {
        let mut t = MaterialTable::new();
        let m = t.add(Material::from_shear_modulus(165e6, 0.4, RHO)?)?;
        t.set_pair(m, m, Interaction::new(0.45, 0.55, self.rolling_friction)?)?;
        Ok(t)
    }
    /// The box as grid domain, skin 0.1 d.
    fn config(&self) -> WorldConfig {
        let mut c = WorldConfig::new(DT, DVec3::ZERO, DVec3::new(L, L, H));
        c.skin = 0.1 * D;
        c
    }
    fn capacity(&self) -> (usize, usize) {
        (self.count, self.count * self.spheres_per_particle())
    }
    fn setup(&mut self, world: &mut World<'_>) -> Result<(), Error> {
        let c = self.clump()?;
        let mut rng = SplitMix64::new(20250722);
        for n in 0..self.count {
            world.add_body(
                BodyDesc::at_rest(c.view(), Self::site(n, &mut rng)),
                &c.spheres,
            )?;
        }
        self.add_box(world)
    }
    fn control(&mut self, _world: &mut World<'_>) -> Control {
        self.done_steps += 1;
        if self.done_steps >= self.settle_steps {
            Control::Done
        } else {
            Control::Continue
        }
    }
    fn output(&self, _key: &str) -> Option<f64> {
        None
    }
    fn phase(&self) -> &'static str {
        "settle"
    }
    fn max_steps(&self, _world: &World<'_>) -> u64 {
        self.settle_steps
    }
}

/// Particle–particle contacts per particle, each counted for both partners (LAMMPS'
/// `contact/atom` averaged): for clumps, body pairs with at least one sphere contact.
pub fn contacts_per_particle(world: &World<'_>) -> f64 {
    let sp = world.spheres();
    let mut n = 0usize;
    let mut last = (u32::MAX, u32::MAX);
    for p in world.pairs().iter().filter(|p| p.active) {
        let key = (sp[p.i as usize].body, sp[p.j as usize].body);
        // Pairs of one body come in order of the owner sphere: count distinct neighbours per
        // owner sphere run (an upper bound when two spheres of a clump touch the same body).
        if key != last {
            n += 1;
            last = key;
        }
    }
    2.0 * n as f64 / world.bodies().len().max(1) as f64
}
