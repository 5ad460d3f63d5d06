//! Liquid bridges between moist seeds: the capillary force of a pendular bridge of volume V,
//! Willett, Adams, Johnson & Seville (2000), *Langmuir* 16, 9396, their closed-form
//! approximation for equal spheres (their eq. 10)
//!
//! F = 2π R γ cos θ / (1 + 2.1 Ŝ + 10 Ŝ²),  Ŝ = (S/2) √(R/V),
//!
//! with S the gap between the surfaces (0 while they overlap), R the Derjaguin radius
//! 2R₁R₂/(R₁+R₂) = 2R* (Willett's rule for unequal spheres; 2R for a sphere on a wall, where the
//! force at contact is the sphere–plane 4πRγ cos θ), γ the surface tension and θ the contact
//! angle. The bridge ruptures at S_c = (1 + θ/2) V^(1/3) (Lian, Thornton & Adams 1993).
//!
//! Simplifications, stated: a bridge exists whenever the gap is below S_c (no formation
//! hysteresis: real bridges form only at contact), every contact holds the same volume, and the
//! bridge carries no viscous force. The force is the same at every overlap (it acts around the
//! contact, not through it), so like [`crate::ConstantAdhesion`] it shifts the normal load of a
//! contact by a constant: in a shear test an intercept. At contact the force does not depend on
//! the volume (2πRγ cos θ for any V > 0); the volume sets how far the bridge reaches and how
//! fast the force decays with the gap, so a fit of V (`chufa diagnose`'s `liquid_bridge`) answers
//! "how far do the bridges reach", and any V > 0 switches the contact force fully on.
//!
//! The size of it, for the paper's seeds: water (γ = 0.0728 N/m, θ = 0) between two 8.9 mm
//! seeds pulls 2 mN at contact, against contact forces of some newtons at 50–200 kPa. The
//! paper's 28–36 % moisture is water inside the tubers, not on their skins; a diagnosis, not
//! this documentation, decides whether bridges matter for a data set.

use chufa_core::{Capabilities, ContactForce, ContactGeometry, ContactModel, History, PairParams};

/// Surface tension of water at 20 °C, N/m.
pub const WATER_SURFACE_TENSION_N_M: f64 = 0.0728;

/// Density of water at 20 °C, kg/m³.
pub const WATER_DENSITY_KG_M3: f64 = 998.2;

/// Bridges a seed shares its surface water among: the sphere contacts of a seed in a loose
/// packing (a coordination number of 4–6 for frictional particles; 6 is taken, so that the
/// volume per bridge is the smaller one).
pub const BRIDGES_PER_SEED: f64 = 6.0;

/// The volume of each bridge when seeds of `seed_mass_kg` at `moisture_pct` (wet basis: water
/// mass over seed mass, %) carry `surface_fraction` of their water on their skins and share it
/// equally among [`BRIDGES_PER_SEED`] bridges, each bridge held by two seeds:
/// V = 2 f (MC/100) m / (ρ_w Z), m³. Jinong 1 (0.427 g, 28.8 %) with f = 0.001: 41.07 nL.
///
/// The simplifications of [`LiquidBridge`] apply, and one more: the water a seed holds inside
/// (the paper's moisture content is measured by oven drying, which counts it) forms no bridges
/// unless a fraction of it is on the surface, so `surface_fraction` is the unknown a diagnosis fits.
pub fn volume_from_moisture_m3(seed_mass_kg: f64, moisture_pct: f64, surface_fraction: f64) -> f64 {
    2.0 * surface_fraction * 0.01 * moisture_pct * seed_mass_kg
        / (WATER_DENSITY_KG_M3 * BRIDGES_PER_SEED)
}

/// Liquid bridges of one volume per contact kind, with one liquid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LiquidBridge {
    /// Bridge volume of particle–particle contacts, m³ (0: no bridges).
    pub particle_volume_m3: f64,
    /// Bridge volume of particle–wall contacts, m³ (0: no bridges).
    pub wall_volume_m3: f64,
    /// Surface tension γ, N/m.
    pub surface_tension_n_m: f64,
    /// Contact angle θ, rad.
    pub contact_angle_rad: f64,
}

impl Default for LiquidBridge {
    /// No bridges; water wetting fully (θ = 0) when volumes are set.
    fn default() -> Self {
        Self::water(0.0, 0.0)
    }
}

impl LiquidBridge {
    /// Water bridges (γ = 0.0728 N/m, θ = 0) of the given volumes, m³.
    pub fn water(particle_volume_m3: f64, wall_volume_m3: f64) -> Self {
        LiquidBridge {
            particle_volume_m3,
            wall_volume_m3,
            surface_tension_n_m: WATER_SURFACE_TENSION_N_M,
            contact_angle_rad: 0.0,
        }
    }

    /// The rupture gap S_c of a bridge of `volume_m3`, m.
    pub fn rupture_gap_m(&self, volume_m3: f64) -> f64 {
        (1.0 + 0.5 * self.contact_angle_rad) * libm::cbrt(volume_m3)
    }

    /// The attraction of a bridge of `volume_m3` at gap `gap_m` (≤ 0: touching) between
    /// surfaces of Derjaguin radius `r_m`, N (0 beyond rupture).
    pub fn force_n(&self, volume_m3: f64, r_m: f64, gap_m: f64) -> f64 {
        if volume_m3 <= 0.0 || gap_m >= self.rupture_gap_m(volume_m3) {
            return 0.0;
        }
        let s = 0.5 * gap_m.max(0.0) * libm::sqrt(r_m / volume_m3);
        2.0 * core::f64::consts::PI
            * r_m
            * self.surface_tension_n_m
            * libm::cos(self.contact_angle_rad)
            / (1.0 + 2.1 * s + 10.0 * s * s)
    }
}

impl ContactModel for LiquidBridge {
    fn capabilities(&self) -> Capabilities {
        Capabilities {
            range: self.rupture_gap_m(self.particle_volume_m3.max(self.wall_volume_m3)),
        }
    }

    #[inline(always)]
    fn force(&self, g: &ContactGeometry, _: &PairParams, _: &mut History, out: &mut ContactForce) {
        let v = g.per_kind(self.particle_volume_m3, self.wall_volume_m3);
        if v == 0.0 {
            return;
        }
        out.normal -= self.force_n(v, 2.0 * g.eff_radius, -g.overlap);
    }
}
