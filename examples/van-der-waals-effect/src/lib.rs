//! # A researcher's effect, plugged into chufa
//!
//! Van der Waals attraction between seed surfaces, in the Derjaguin (Hamaker) form for two
//! spheres of effective radius R* = R₁R₂/(R₁+R₂) (R for a sphere on a wall):
//!
//! F = A R* / (6 D²),  D = max(gap, D₀),
//!
//! with A the Hamaker constant and D the surface separation, held at the cut-off D₀ = 0.4 nm
//! once the surfaces touch (the usual choice for rough particles in the powder literature, e.g.
//! Seville, Willett & Knight 2000; Israelachvili's "universal" separation for smooth contacts is
//! 0.165 nm). The force acts up to D = 10 D₀, where it has fallen to 1 % of its contact value,
//! and is cut there. Seed–seed contacts only, as the key says.
//!
//! This crate edits nothing in chufa: [`VanDerWaals`] is a [`chufa_core::ContactModel`] (its
//! [`chufa_core::Capabilities::range`] tells the core to list pairs 4 nm apart) and
//! [`VanDerWaalsEffect`] a [`chufa::UserEffect`]; `src/main.rs` is the `chufa` command with the
//! effect added, so `chufa-vdw run direct-shear --set seed_seed.hamaker_zj=50` runs it and
//! `chufa-vdw diagnose` offers `van_der_waals` as a candidate beside the built-in effects.
//!
//! The size of it: organic surfaces have A ≈ 50 zJ (5e-20 J); between two 8.9 mm seeds
//! (R* = 2.2 mm) that is 0.12 mN at contact, against contact forces of some newtons in a shear
//! test at 50–200 kPa — van der Waals forces matter for powders of microns, not for seeds, and a
//! diagnosis says so.

use chufa::UserEffect;
use chufa::plugin::EffectParam;
use chufa_core::{Capabilities, ContactForce, ContactGeometry, ContactModel, History, PairParams};

/// The contact separation D₀, m.
pub const CUTOFF_M: f64 = 0.4e-9;

/// The Hamaker force law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VanDerWaals {
    /// Hamaker constant A, J.
    pub hamaker_j: f64,
}

impl VanDerWaals {
    /// The separation beyond which the force is cut (10 D₀), m.
    pub const RANGE_M: f64 = 10.0 * CUTOFF_M;

    /// The attraction at gap `gap_m` (≤ D₀: touching) between surfaces of effective radius
    /// `r_eff_m`, N (0 from [`Self::RANGE_M`] on).
    pub fn force_n(&self, r_eff_m: f64, gap_m: f64) -> f64 {
        if gap_m >= Self::RANGE_M {
            return 0.0;
        }
        let d = gap_m.max(CUTOFF_M);
        self.hamaker_j * r_eff_m / (6.0 * d * d)
    }
}

impl ContactModel for VanDerWaals {
    fn capabilities(&self) -> Capabilities {
        Capabilities {
            range: Self::RANGE_M,
        }
    }

    fn force(&self, g: &ContactGeometry, _: &PairParams, _: &mut History, out: &mut ContactForce) {
        if !g.wall {
            out.normal -= self.force_n(g.eff_radius, -g.overlap);
        }
    }
}

/// The plugin: parameter `seed_seed.hamaker_zj` (zeptojoules, 1e-21 J), seed–seed contacts.
#[derive(Clone, Copy, Debug, Default)]
pub struct VanDerWaalsEffect;

impl UserEffect for VanDerWaalsEffect {
    fn name(&self) -> &'static str {
        "van_der_waals"
    }

    fn parameter(&self) -> EffectParam {
        EffectParam {
            key: "seed_seed.hamaker_zj",
            unit: "zJ",
            doc: "Hamaker constant of the seed surfaces (van der Waals A R*/6D^2; plugin)",
            max: 1e4,
            probe: 50.0,
        }
    }

    fn model(&self, value: f64) -> Box<dyn ContactModel + Send + Sync> {
        Box::new(VanDerWaals {
            hamaker_j: value * 1e-21,
        })
    }
}
