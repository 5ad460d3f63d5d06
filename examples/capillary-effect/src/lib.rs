//! # A researcher's effect, plugged into chufa
//!
//! Liquid bridges between moist seeds (the paper's tiger nuts hold 28–36 % moisture): the
//! capillary force of a pendular water bridge of volume V between two spheres, after Willett,
//! Adams, Johnson and Seville (2000), *Langmuir* 16, 9396, their closed-form approximation
//!
//! F = 2π R γ cos θ / (1 + 2.1 Ŝ + 10 Ŝ²),  Ŝ = (S/2) √(R/V),
//!
//! with S the gap between the surfaces (0 while they overlap), R = 2R* (the Derjaguin radius:
//! the sphere radius for equal spheres, twice it against a wall), γ the surface tension and θ the
//! contact angle. The bridge ruptures at S_c = (1 + θ/2) V^(1/3) (Lian, Thornton and Adams
//! 1993). Simplification, stated: a bridge exists whenever the gap is below S_c (no forming
//! hysteresis), with one volume for every contact.
//!
//! This crate edits nothing in chufa: [`Capillary`] is a [`chufa_core::ContactModel`] and
//! [`CapillaryEffect`] a [`chufa::UserEffect`]; `src/main.rs` is the `chufa` command with the
//! effect added, so `chufa-capillary run direct-shear --set seed_seed.bridge_volume_nl=5` runs
//! it and `chufa-capillary diagnose` offers `capillary` as a candidate.
//!
//! The size of it: water (γ = 0.072 N/m, θ = 0) between two 8.9 mm seeds pulls 2 mN at
//! contact, against contact forces of some newtons at 50–200 kPa — capillarity alone cannot
//! give the 6.9–14.5 kPa cohesion of the paper's Table 6, which is what a diagnosis finds.

use chufa::UserEffect;
use chufa::plugin::EffectParam;
use chufa_core::{Capabilities, ContactForce, ContactGeometry, ContactModel, History, PairParams};

/// The capillary force law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Capillary {
    /// Bridge volume, m³.
    pub volume_m3: f64,
    /// Surface tension of the liquid, N/m (water at 20 °C: 0.072).
    pub surface_tension_n_m: f64,
    /// Contact angle, rad.
    pub contact_angle_rad: f64,
}

impl Capillary {
    /// Water bridges of `volume_m3`.
    pub fn water(volume_m3: f64) -> Self {
        Self {
            volume_m3,
            surface_tension_n_m: 0.072,
            contact_angle_rad: 0.0,
        }
    }

    /// The rupture distance S_c, m.
    pub fn rupture_gap_m(&self) -> f64 {
        (1.0 + 0.5 * self.contact_angle_rad) * self.volume_m3.cbrt()
    }

    /// The attraction at gap `gap_m` (≤ 0: touching) between surfaces of Derjaguin radius
    /// `r_m`, N.
    pub fn force_n(&self, r_m: f64, gap_m: f64) -> f64 {
        if gap_m >= self.rupture_gap_m() || self.volume_m3 <= 0.0 {
            return 0.0;
        }
        let s = 0.5 * gap_m.max(0.0) * (r_m / self.volume_m3).sqrt();
        2.0 * core::f64::consts::PI * r_m * self.surface_tension_n_m * self.contact_angle_rad.cos()
            / (1.0 + 2.1 * s + 10.0 * s * s)
    }
}

impl ContactModel for Capillary {
    fn capabilities(&self) -> Capabilities {
        Capabilities {
            range: self.rupture_gap_m(),
        }
    }

    fn force(&self, g: &ContactGeometry, _: &PairParams, _: &mut History, out: &mut ContactForce) {
        out.normal -= self.force_n(2.0 * g.eff_radius, -g.overlap);
    }
}

/// The plugin: parameter `seed_seed.bridge_volume_nl` (nanolitres per contact).
#[derive(Clone, Copy, Debug, Default)]
pub struct CapillaryEffect;

impl UserEffect for CapillaryEffect {
    fn name(&self) -> &'static str {
        "capillary"
    }

    fn parameter(&self) -> EffectParam {
        EffectParam {
            key: "seed_seed.bridge_volume_nl",
            unit: "nL",
            doc: "water bridge volume per contact (Willett et al. 2000 capillary force; plugin)",
            max: 1000.0,
            probe: 5.0,
        }
    }

    fn model(&self, value: f64) -> Box<dyn ContactModel + Send + Sync> {
        Box::new(Capillary::water(value * 1e-12))
    }
}
