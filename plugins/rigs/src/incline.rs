//! The inclined-plate friction test (paper Figure 10, eq. 8): nine seeds stuck to a light plate,
//! so that they cannot roll (one rigid body, as in Figure 10b), rest on a plate of material
//! `plate` that tilts slowly about a horizontal axis. The angle θ at which the seeds start to
//! slide gives μ = tan θ.
//!
//! Sliding is detected when the seeds' velocity relative to the plate surface exceeds 1 mm/s.
//! Just past θ = atan μ the sliding acceleration grows as g (cos θ + μ sin θ) dθ, so at a tilt
//! rate ω the detection lags by about √(2·0.001/(g ω)) s: 0.08 s, 0.08° at 1°/s, under 1 % of
//! tan θ for the paper's friction coefficients.

use chufa_core::glam::{DQuat, DVec3};
use chufa_core::{
    BodyDesc, Clump, Control, Error, MaterialTable, OutputSpec, ParamError, Rig, SphereDef, Wall,
    World, WorldConfig,
};
use chufa_seeds::{ParameterSet, Surface, Variety, material_table};

/// Relative velocity that counts as sliding, m/s.
pub const SLIDE_SPEED: f64 = 1e-3;
const SETTLE_S: f64 = 0.05;

/// Nine seeds on a tilting plate.
#[derive(Clone)]
pub struct Incline {
    /// Variety (seed–plate friction from Table 5).
    pub variety: &'static dyn Variety,
    /// Plate material.
    pub plate: Surface,
    /// Tilt rate, °/s.
    pub tilt_rate_deg_s: f64,
    /// Tilt at the start (the plate rests there while the seeds settle), °.
    pub start_angle_deg: f64,
    /// One seed (a sphere, or a clump whose lowest points touch the plate).
    pub seed: Clump,
    /// Time step, s.
    pub dt: f64,
    tilting: bool,
    angle_deg: f64,
    slid_at_deg: Option<f64>,
}

const OUTPUTS: &[OutputSpec] = &[
    OutputSpec {
        key: "sliding_angle_deg",
        unit: "deg",
        doc: "plate angle at which the seeds slide",
    },
    OutputSpec {
        key: "friction_coefficient",
        unit: "1",
        doc: "tan of the sliding angle (eq. 8)",
    },
];

const SERIES: &[OutputSpec] = &[
    OutputSpec {
        key: "plate_angle_deg",
        unit: "deg",
        doc: "tilt of the plate",
    },
    OutputSpec {
        key: "relative_speed_m_s",
        unit: "m/s",
        doc: "seeds' speed relative to the plate surface",
    },
];

impl Incline {
    /// A test of `variety` on `plate` tilting at `tilt_rate_deg_s` from `start_angle_deg`.
    pub fn new(
        variety: &'static dyn Variety,
        plate: Surface,
        tilt_rate_deg_s: f64,
        start_angle_deg: f64,
        seed: Clump,
        dt: f64,
    ) -> Result<Self, ParamError> {
        if !(tilt_rate_deg_s > 0.0 && tilt_rate_deg_s <= 30.0) {
            return Err(ParamError {
                field: "tilt_rate_deg_s",
                value: tilt_rate_deg_s,
                range: "(0, 30] deg/s",
            });
        }
        if !(0.0..80.0).contains(&start_angle_deg) {
            return Err(ParamError {
                field: "start_angle_deg",
                value: start_angle_deg,
                range: "[0, 80) deg",
            });
        }
        Ok(Incline {
            variety,
            plate,
            tilt_rate_deg_s,
            start_angle_deg,
            seed,
            dt,
            tilting: false,
            angle_deg: start_angle_deg,
            slid_at_deg: None,
        })
    }

    /// The nine seeds as one body: a 3 × 3 grid at 1.5 seed diameters, lowest points on z = 0.
    pub fn plate_of_seeds(&self) -> Result<Clump<144>, Error> {
        let reach = self
            .seed
            .spheres
            .iter()
            .map(|s| s.offset.length() + s.radius)
            .fold(0.0, f64::max);
        let low = self
            .seed
            .spheres
            .iter()
            .map(|s| s.offset.z - s.radius)
            .fold(f64::INFINITY, f64::min);
        let pitch = 3.0 * reach;
        let mut all: heapless::Vec<SphereDef, 144> = heapless::Vec::new();
        for i in -1..=1 {
            for j in -1..=1 {
                let c = DVec3::new(i as f64 * pitch, j as f64 * pitch, -low);
                for s in &self.seed.spheres {
                    all.push(SphereDef {
                        offset: s.offset + c,
                        ..*s
                    })
                    .map_err(|_| Error::Capacity {
                        what: "incline spheres",
                        capacity: 144,
                    })?;
                }
            }
        }
        // Mass and inertia: nine seeds, each with its own mass properties, by parallel axes.
        let m = 9.0 * self.seed.mass;
        let mut inertia = DVec3::ZERO;
        let mut com = DVec3::ZERO;
        for i in -1..=1 {
            for j in -1..=1 {
                com += DVec3::new(i as f64 * pitch, j as f64 * pitch, -low) / 9.0;
            }
        }
        for i in -1..=1 {
            for j in -1..=1 {
                let d = DVec3::new(i as f64 * pitch, j as f64 * pitch, -low) - com;
                inertia += self.seed.inertia
                    + self.seed.mass
                        * DVec3::new(
                            d.y * d.y + d.z * d.z,
                            d.x * d.x + d.z * d.z,
                            d.x * d.x + d.y * d.y,
                        );
            }
        }
        let mut spheres = heapless::Vec::new();
        for s in &all {
            let _ = spheres.push(SphereDef {
                offset: s.offset - com,
                ..*s
            });
        }
        Ok(Clump {
            spheres,
            mass: m,
            inertia,
        })
    }

    fn rotation(&self) -> DQuat {
        DQuat::from_rotation_y(self.start_angle_deg.to_radians())
    }
}

impl Rig for Incline {
    fn name(&self) -> &'static str {
        "incline"
    }
    fn outputs(&self) -> &'static [OutputSpec] {
        OUTPUTS
    }
    /// The measured set: seed–plate static friction of Table 5.
    fn materials(&self) -> Result<MaterialTable, Error> {
        material_table(self.variety, ParameterSet::Measured)
    }
    fn config(&self) -> WorldConfig {
        let mut c = WorldConfig::new(self.dt, DVec3::splat(-0.1), DVec3::splat(0.1));
        c.skin = 2e-4;
        c
    }
    fn capacity(&self) -> (usize, usize) {
        (1, 9 * self.seed.spheres.len())
    }
    fn setup(&mut self, world: &mut World<'_>) -> Result<(), Error> {
        let body = self.plate_of_seeds()?;
        let q = self.rotation();
        let lowest = body
            .spheres
            .iter()
            .map(|s| s.offset.z - s.radius)
            .fold(f64::INFINITY, f64::min);
        let mut d = BodyDesc::at_rest(body.view(), q * DVec3::new(0.0, 0.0, -lowest - 1e-7));
        d.orientation = q;
        world.add_body(d, &body.spheres)?;
        world.add_wall(Wall::plane(
            DVec3::ZERO,
            q * DVec3::Z,
            self.plate.material(),
        ))?;
        self.tilting = false;
        self.angle_deg = self.start_angle_deg;
        self.slid_at_deg = None;
        Ok(())
    }
    fn control(&mut self, world: &mut World<'_>) -> Control {
        if !self.tilting {
            if world.time() >= SETTLE_S {
                self.tilting = true;
                world.walls_mut()[0].angular_velocity =
                    DVec3::new(0.0, self.tilt_rate_deg_s.to_radians(), 0.0);
            }
            return Control::Continue;
        }
        self.angle_deg = self.start_angle_deg + self.tilt_rate_deg_s * (world.time() - SETTLE_S);
        let b = world.bodies()[0];
        let rel = b.velocity - world.walls()[0].velocity_at(b.position);
        if rel.length() > SLIDE_SPEED {
            self.slid_at_deg = Some(self.angle_deg);
            return Control::Done;
        }
        Control::Continue
    }
    fn output(&self, key: &str) -> Option<f64> {
        let a = self.slid_at_deg?;
        match key {
            "sliding_angle_deg" => Some(a),
            "friction_coefficient" => Some(libm::tan(a.to_radians())),
            _ => None,
        }
    }
    fn phase(&self) -> &'static str {
        match (self.tilting, self.slid_at_deg) {
            (_, Some(_)) => "done",
            (true, None) => "tilt",
            (false, None) => "settle",
        }
    }
    fn max_steps(&self, _world: &World<'_>) -> u64 {
        let t = SETTLE_S + (85.0 - self.start_angle_deg) / self.tilt_rate_deg_s;
        (t / self.dt) as u64 + 1000
    }
    fn series(&self) -> &'static [OutputSpec] {
        SERIES
    }
    fn sample(&self, world: &World<'_>, values: &mut [f64]) {
        let b = world.bodies()[0];
        let rel = b.velocity - world.walls()[0].velocity_at(b.position);
        for (v, x) in values.iter_mut().zip([self.angle_deg, rel.length()]) {
            *v = x;
        }
    }
    fn save_state(&self, out: &mut [f64]) -> usize {
        out[..3].copy_from_slice(&[
            self.tilting as u8 as f64,
            self.angle_deg,
            self.slid_at_deg.unwrap_or(f64::NAN),
        ]);
        3
    }
    fn load_state(&mut self, state: &[f64]) -> Result<(), Error> {
        let [t, a, s] = <[f64; 3]>::try_from(state).map_err(|_| ParamError {
            field: "incline state",
            value: state.len() as f64,
            range: "3 values",
        })?;
        (self.tilting, self.angle_deg, self.slid_at_deg) =
            (t != 0.0, a, if s.is_nan() { None } else { Some(s) });
        Ok(())
    }
}
