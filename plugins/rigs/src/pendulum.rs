//! The single-pendulum seed–seed impact (paper Figure 9b, eq. 7): seed No. 1 swings down from
//! `release_height_mm` and hits seed No. 2 hanging at rest; their rebound heights give
//! e = (√(2g h1) − √(2g h2)) / √(2g H). The impact lasts a fraction of a millisecond, far shorter
//! than the swing, so it is simulated at the bottom of the swing: No. 1 arrives horizontally at
//! v0 = √(2gH), gravity (balanced by the strings there) is left out, and the heights follow from
//! the velocities after the impact, h = v²/(2g).

use chufa_core::glam::DVec3;
use chufa_core::{
    BodyDesc, Clump, Control, Error, MaterialTable, OutputSpec, ParamError, Rig, World, WorldConfig,
};
use chufa_seeds::{ParameterSet, Variety, material_table};

const G: f64 = 9.81;

/// Two seeds meeting at the bottom of their pendulum swings.
#[derive(Clone)]
pub struct Pendulum {
    /// Variety (seed–seed restitution from Table 4).
    pub variety: &'static dyn Variety,
    /// Release height of seed No. 1, mm.
    pub release_height_mm: f64,
    /// The seed particle.
    pub seed: Clump,
    /// Time step, s.
    pub dt: f64,
    touched: bool,
    done: bool,
    v: [f64; 2],
}

const OUTPUTS: &[OutputSpec] = &[
    OutputSpec {
        key: "restitution",
        unit: "1",
        doc: "(sqrt(2g h1) - sqrt(2g h2)) / sqrt(2g H) (eq. 7)",
    },
    OutputSpec {
        key: "rebound_height_struck_mm",
        unit: "mm",
        doc: "h1, rebound height of the struck seed No. 2",
    },
    OutputSpec {
        key: "rebound_height_striker_mm",
        unit: "mm",
        doc: "h2, height seed No. 1 keeps swinging on to",
    },
];

const SERIES: &[OutputSpec] = &[
    OutputSpec {
        key: "velocity_striker_m_s",
        unit: "m/s",
        doc: "velocity of seed No. 1 along the impact line",
    },
    OutputSpec {
        key: "velocity_struck_m_s",
        unit: "m/s",
        doc: "velocity of seed No. 2 along the impact line",
    },
];

impl Pendulum {
    /// Seeds of `variety` released from `release_height_mm`, time step `dt`.
    pub fn new(
        variety: &'static dyn Variety,
        release_height_mm: f64,
        seed: Clump,
        dt: f64,
    ) -> Result<Self, ParamError> {
        if !(release_height_mm > 0.0 && release_height_mm <= 2000.0) {
            return Err(ParamError {
                field: "release_height_mm",
                value: release_height_mm,
                range: "(0, 2000] mm",
            });
        }
        Ok(Pendulum {
            variety,
            release_height_mm,
            seed,
            dt,
            touched: false,
            done: false,
            v: [0.0; 2],
        })
    }

    fn reach(&self) -> f64 {
        self.seed
            .spheres
            .iter()
            .map(|s| s.offset.length() + s.radius)
            .fold(0.0, f64::max)
    }
}

impl Rig for Pendulum {
    fn name(&self) -> &'static str {
        "pendulum"
    }
    fn outputs(&self) -> &'static [OutputSpec] {
        OUTPUTS
    }
    /// The measured set: seed–seed restitution of Table 4.
    fn materials(&self) -> Result<MaterialTable, Error> {
        material_table(self.variety, ParameterSet::Measured)
    }
    fn config(&self) -> WorldConfig {
        let r = self.reach();
        let mut c = WorldConfig::new(self.dt, DVec3::splat(-6.0 * r), DVec3::splat(6.0 * r));
        c.gravity = DVec3::ZERO;
        c.skin = 0.05 * r;
        c
    }
    fn capacity(&self) -> (usize, usize) {
        (2, 2 * self.seed.spheres.len())
    }
    fn setup(&mut self, world: &mut World<'_>) -> Result<(), Error> {
        let r = self.reach();
        let v0 = libm::sqrt(2.0 * G * self.release_height_mm * 1e-3);
        let mut striker = BodyDesc::at_rest(self.seed.view(), DVec3::new(-r - 0.02 * r, 0.0, 0.0));
        striker.velocity = DVec3::new(v0, 0.0, 0.0);
        world.add_body(striker, &self.seed.spheres)?;
        world.add_body(
            BodyDesc::at_rest(self.seed.view(), DVec3::new(r, 0.0, 0.0)),
            &self.seed.spheres,
        )?;
        (self.touched, self.done, self.v) = (false, false, [0.0; 2]);
        Ok(())
    }
    fn control(&mut self, world: &mut World<'_>) -> Control {
        let b = world.bodies();
        self.v = [b[0].velocity.x, b[1].velocity.x];
        let touching = world.stats().contacts > 0;
        if touching {
            self.touched = true;
        } else if self.touched {
            self.done = true;
        }
        if self.done {
            Control::Done
        } else {
            Control::Continue
        }
    }
    fn output(&self, key: &str) -> Option<f64> {
        if !self.done {
            return None;
        }
        let v0 = libm::sqrt(2.0 * G * self.release_height_mm * 1e-3);
        let h = |v: f64| v * v / (2.0 * G) * 1e3;
        match key {
            // Heights, then eq. 7 as the experiment evaluates it (the striker keeps moving on).
            "restitution" => Some(
                (libm::sqrt(2.0 * G * h(self.v[1]) * 1e-3)
                    - libm::sqrt(2.0 * G * h(self.v[0]) * 1e-3))
                    / v0,
            ),
            "rebound_height_struck_mm" => Some(h(self.v[1])),
            "rebound_height_striker_mm" => Some(h(self.v[0])),
            _ => None,
        }
    }
    fn phase(&self) -> &'static str {
        if self.done {
            "done"
        } else if self.touched {
            "impact"
        } else {
            "approach"
        }
    }
    fn max_steps(&self, _world: &World<'_>) -> u64 {
        let v0 = libm::sqrt(2.0 * G * self.release_height_mm * 1e-3);
        // The gap of 2 % of the reach, then the impact (well under 10 ms): a generous bound.
        ((0.02 * self.reach() / v0 + 0.01) / self.dt) as u64 + 1000
    }
    fn series(&self) -> &'static [OutputSpec] {
        SERIES
    }
    fn sample(&self, world: &World<'_>, values: &mut [f64]) {
        let b = world.bodies();
        for (v, x) in values.iter_mut().zip([b[0].velocity.x, b[1].velocity.x]) {
            *v = x;
        }
    }
    fn save_state(&self, out: &mut [f64]) -> usize {
        out[..4].copy_from_slice(&[
            self.touched as u8 as f64,
            self.done as u8 as f64,
            self.v[0],
            self.v[1],
        ]);
        4
    }
    fn load_state(&mut self, state: &[f64]) -> Result<(), Error> {
        let [t, d, v0, v1] = <[f64; 4]>::try_from(state).map_err(|_| ParamError {
            field: "pendulum state",
            value: state.len() as f64,
            range: "4 values",
        })?;
        (self.touched, self.done, self.v) = (t != 0.0, d != 0.0, [v0, v1]);
        Ok(())
    }
}
