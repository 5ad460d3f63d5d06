//! The free-fall restitution test (paper Section 3, Figure 9a, eq. 6): a seed released from
//! `drop_height_mm` above a plate; the rebound height h of its lowest point gives e = √(h/H).

use chufa_core::glam::DVec3;
use chufa_core::{
    BodyDesc, Clump, Control, Error, Interaction, Material, MaterialTable, OutputSpec, ParamError,
    Rig, Wall, World, WorldConfig,
};
use chufa_seeds::{ParameterSet, Surface, Variety, material_table};

/// Phases of the drop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    Fall,
    Contact,
    Rebound,
    Done,
}

/// Values that replace the variety's measured data in a free-fall run (`None`: measured).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Overrides {
    /// Seed–plate restitution.
    pub restitution: Option<f64>,
    /// Seed–plate static friction.
    pub static_friction: Option<f64>,
    /// Seed Young's modulus, Pa.
    pub youngs_modulus: Option<f64>,
    /// Seed Poisson ratio.
    pub poisson_ratio: Option<f64>,
}

/// A single seed dropped on a plate.
#[derive(Clone)]
pub struct FreeFall {
    /// Variety (material and measured pair values).
    pub variety: &'static dyn Variety,
    /// Plate material.
    pub plate: Surface,
    /// Release height of the lowest point above the plate, mm.
    pub drop_height_mm: f64,
    /// The seed particle.
    pub seed: Clump,
    /// Time step, s.
    pub dt: f64,
    /// Values replacing the variety's measured ones.
    pub overrides: Overrides,
    /// Orientation of the seed at release (real seeds fall in any orientation).
    pub orientation: chufa_core::glam::DQuat,
    phase: Phase,
    lowest_offset: f64,
    apex: f64,
    impact_speed: f64,
}

const OUTPUTS: &[OutputSpec] = &[
    OutputSpec {
        key: "restitution",
        unit: "1",
        doc: "sqrt(h/H) from the rebound apex (eq. 6)",
    },
    OutputSpec {
        key: "rebound_height_mm",
        unit: "mm",
        doc: "rebound height h of the lowest point",
    },
    OutputSpec {
        key: "impact_speed_m_s",
        unit: "m/s",
        doc: "speed just before the impact",
    },
];

const SERIES: &[OutputSpec] = &[
    OutputSpec {
        key: "lowest_point_mm",
        unit: "mm",
        doc: "height of the seed's lowest point above the plate",
    },
    OutputSpec {
        key: "velocity_z_m_s",
        unit: "m/s",
        doc: "vertical velocity of the seed",
    },
    OutputSpec {
        key: "plate_force_n",
        unit: "N",
        doc: "normal force on the plate",
    },
];

impl FreeFall {
    /// A drop of `seed` of `variety` on `plate` from `drop_height_mm`, with time step `dt`.
    pub fn new(
        variety: &'static dyn Variety,
        plate: Surface,
        drop_height_mm: f64,
        seed: Clump,
        dt: f64,
    ) -> Result<Self, ParamError> {
        if !(drop_height_mm > 0.0 && drop_height_mm <= 5000.0) {
            return Err(ParamError {
                field: "drop_height_mm",
                value: drop_height_mm,
                range: "(0, 5000] mm",
            });
        }
        Ok(FreeFall {
            variety,
            plate,
            drop_height_mm,
            seed,
            dt,
            overrides: Overrides::default(),
            orientation: chufa_core::glam::DQuat::IDENTITY,
            phase: Phase::Fall,
            lowest_offset: 0.0,
            apex: 0.0,
            impact_speed: 0.0,
        })
    }

    fn lowest_point(&self, world: &World<'_>) -> f64 {
        world
            .spheres()
            .iter()
            .map(|s| s.position.z - s.radius)
            .fold(f64::INFINITY, f64::min)
    }
}

impl Rig for FreeFall {
    fn name(&self) -> &'static str {
        "free-fall"
    }
    fn outputs(&self) -> &'static [OutputSpec] {
        OUTPUTS
    }
    /// The measured material table of the variety (free fall reproduces its own experiment).
    fn materials(&self) -> Result<MaterialTable, Error> {
        let mut t = material_table(self.variety, ParameterSet::Measured)?;
        let o = self.overrides;
        let seed = chufa_contact::materials::SEED;
        if o.youngs_modulus.is_some() || o.poisson_ratio.is_some() {
            let m = *t.material(seed).expect("the seed is in the table");
            let m = Material::new(
                o.youngs_modulus.unwrap_or(m.youngs_modulus),
                o.poisson_ratio.unwrap_or(m.poisson_ratio),
                m.density,
            )?;
            t.set_material(seed, m)?;
        }
        if o.restitution.is_some() || o.static_friction.is_some() {
            let plate = self.plate.material();
            let i = t.interaction(seed, plate).expect("the pair is set");
            let i = Interaction::new(
                o.restitution.unwrap_or(i.restitution),
                o.static_friction.unwrap_or(i.static_friction),
                i.rolling_friction,
            )?;
            t.set_pair(seed, plate, i)?;
        }
        Ok(t)
    }
    fn config(&self) -> WorldConfig {
        let h = self.drop_height_mm * 1e-3;
        let lo = DVec3::new(-0.05, -0.05, -0.01);
        let mut c = WorldConfig::new(self.dt, lo, DVec3::new(0.05, 0.05, h + 0.05));
        c.skin = 2e-4;
        c
    }
    fn capacity(&self) -> (usize, usize) {
        (1, self.seed.spheres.len())
    }
    fn setup(&mut self, world: &mut World<'_>) -> Result<(), Error> {
        let q = self.orientation;
        self.lowest_offset = self
            .seed
            .spheres
            .iter()
            .map(|s| (q * s.offset).z - s.radius)
            .fold(f64::INFINITY, f64::min);
        let h = self.drop_height_mm * 1e-3;
        let pos = DVec3::new(0.0, 0.0, h - self.lowest_offset);
        let mut desc = BodyDesc::at_rest(self.seed.view(), pos);
        desc.orientation = q;
        world.add_body(desc, &self.seed.spheres)?;
        world.add_wall(Wall::plane(DVec3::ZERO, DVec3::Z, self.plate.material()))?;
        self.phase = Phase::Fall;
        Ok(())
    }
    fn control(&mut self, world: &mut World<'_>) -> Control {
        let b = world.bodies()[0];
        let touching = world.stats().wall_contacts > 0;
        match self.phase {
            Phase::Fall if touching => self.phase = Phase::Contact,
            Phase::Fall => self.impact_speed = -b.velocity.z,
            Phase::Contact if !touching => self.phase = Phase::Rebound,
            Phase::Rebound if b.velocity.z <= 0.0 => {
                self.apex = self.lowest_point(world);
                self.phase = Phase::Done;
            }
            _ => {}
        }
        if self.phase == Phase::Done {
            Control::Done
        } else {
            Control::Continue
        }
    }
    fn output(&self, key: &str) -> Option<f64> {
        if self.phase != Phase::Done {
            return None;
        }
        match key {
            "restitution" => Some(libm::sqrt(
                self.apex.max(0.0) / (self.drop_height_mm * 1e-3),
            )),
            "rebound_height_mm" => Some(self.apex * 1e3),
            "impact_speed_m_s" => Some(self.impact_speed),
            _ => None,
        }
    }
    fn phase(&self) -> &'static str {
        match self.phase {
            Phase::Fall => "fall",
            Phase::Contact => "impact",
            Phase::Rebound => "rebound",
            Phase::Done => "done",
        }
    }
    fn series(&self) -> &'static [OutputSpec] {
        SERIES
    }
    fn sample(&self, world: &World<'_>, values: &mut [f64]) {
        let b = world.bodies()[0];
        let lowest = self.lowest_point(world) * 1e3;
        for (v, x) in values
            .iter_mut()
            .zip([lowest, b.velocity.z, 0.0 - world.walls()[0].force.z])
        {
            *v = x;
        }
    }
    fn save_state(&self, out: &mut [f64]) -> usize {
        let phase = match self.phase {
            Phase::Fall => 0.0,
            Phase::Contact => 1.0,
            Phase::Rebound => 2.0,
            Phase::Done => 3.0,
        };
        let state = [phase, self.lowest_offset, self.apex, self.impact_speed];
        out[..4].copy_from_slice(&state);
        4
    }
    fn load_state(&mut self, state: &[f64]) -> Result<(), Error> {
        let bad = ParamError {
            field: "free-fall state",
            value: state.len() as f64,
            range: "4 values",
        };
        let [phase, lowest, apex, speed] = <[f64; 4]>::try_from(state).map_err(|_| bad)?;
        self.phase = match phase as u8 {
            0 => Phase::Fall,
            1 => Phase::Contact,
            2 => Phase::Rebound,
            3 => Phase::Done,
            _ => {
                return Err(ParamError {
                    field: "free-fall phase",
                    value: phase,
                    range: "0..=3",
                }
                .into());
            }
        };
        (self.lowest_offset, self.apex, self.impact_speed) = (lowest, apex, speed);
        Ok(())
    }
    fn max_steps(&self, _world: &World<'_>) -> u64 {
        // Fall and rebound take at most 2 √(2H/g) plus a margin.
        let t = 2.0 * libm::sqrt(2.0 * self.drop_height_mm * 1e-3 / 9.81) + 0.05;
        (t / self.dt) as u64 + 1000
    }
}
