//! Cohesion as an effect plugin: EDEM's "linear cohesion" (Hertz–Mindlin with JKR-free bonding),
//! F = k A with k the cohesion energy density (J/m³) and A = π R* δ the Hertz contact area.
//!
//! The force is attractive and acts only while the spheres overlap: it raises the elastic
//! overlap a given load needs and so the friction a contact can carry, which is how a
//! cohesionless model's shear strength gains an intercept. It pulls nothing apart at contact
//! (A → 0 as δ → 0), as in EDEM. Placed after [`crate::HertzMindlin`] in a tuple, it changes the
//! normal force; the Coulomb limit follows through the overlap on the next steps.
//!
//! Moisture-bound seeds (the paper's 28–36 % moisture) hold liquid bridges whose capillary force
//! needs a range beyond contact; linear cohesion is the engineering stand-in EDEM users take
//! for it, and the one calibrated against shear tests.

use chufa_core::{Capabilities, ContactForce, ContactGeometry, ContactModel, History, PairParams};

/// Linear cohesion with separate energy densities for seed–seed and seed–wall contacts.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LinearCohesion {
    /// Cohesion energy density of particle–particle contacts, J/m³ (0: off).
    pub particle_j_m3: f64,
    /// Cohesion energy density of particle–wall contacts, J/m³ (0: off).
    pub wall_j_m3: f64,
}

impl LinearCohesion {
    /// The attraction of a contact of overlap `delta` and effective radius `r_eff`, N.
    #[inline(always)]
    pub fn force_n(k: f64, r_eff: f64, delta: f64) -> f64 {
        k * core::f64::consts::PI * r_eff * delta
    }
}

impl ContactModel for LinearCohesion {
    fn capabilities(&self) -> Capabilities {
        Capabilities::default()
    }

    #[inline(always)]
    fn force(
        &self,
        g: &ContactGeometry,
        _p: &PairParams,
        _h: &mut History,
        out: &mut ContactForce,
    ) {
        let k = g.per_kind(self.particle_j_m3, self.wall_j_m3);
        if k == 0.0 || g.overlap <= 0.0 {
            return;
        }
        out.normal -= Self::force_n(k, g.eff_radius, g.overlap);
    }
}

/// Adhesion of constant strength while in contact: the JKR pull-off force F = 3/2 π Γ R*
/// (Γ the work of adhesion, J/m²) held at every overlap, a cheap stand-in for [`crate::Jkr`],
/// whose pull at touching is 8/9 of it (with Γ = 2γ). (Earlier docs called it "simplified
/// JKR"; LIGGGHTS' `sjkr` is a k·A law like [`LinearCohesion`]'s, though with the overlap area
/// 2πR*δ for A, so k values do not carry over.) Unlike [`LinearCohesion`] it does not grow
/// with the overlap, so in a shear test it lifts the yield locus by an intercept
/// instead of steepening it: the signature of true cohesion.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ConstantAdhesion {
    /// Work of adhesion of particle–particle contacts, J/m² (0: off).
    pub particle_j_m2: f64,
    /// Work of adhesion of particle–wall contacts, J/m² (0: off).
    pub wall_j_m2: f64,
}

impl ConstantAdhesion {
    /// The pull-off force of a contact of effective radius `r_eff`, N.
    #[inline(always)]
    pub fn force_n(gamma: f64, r_eff: f64) -> f64 {
        1.5 * core::f64::consts::PI * gamma * r_eff
    }
}

impl ContactModel for ConstantAdhesion {
    fn capabilities(&self) -> Capabilities {
        Capabilities::default()
    }

    #[inline(always)]
    fn force(
        &self,
        g: &ContactGeometry,
        _p: &PairParams,
        _h: &mut History,
        out: &mut ContactForce,
    ) {
        let gamma = g.per_kind(self.particle_j_m2, self.wall_j_m2);
        if gamma == 0.0 || g.overlap <= 0.0 {
            return;
        }
        out.normal -= Self::force_n(gamma, g.eff_radius);
    }
}
