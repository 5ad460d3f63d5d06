//! # chufa-contact
//!
//! Contact models as plugins of `chufa-core`, `no_std`:
//! - [`HertzMindlin`]: Hertz–Mindlin (no slip) exactly as EDEM defines it (paper eq. 9–10).
//! - [`ConstantTorque`]: EDEM's "standard" rolling friction, a constant directional torque
//!   (paper eq. 12).
//! - [`Epsd`]: elastic–plastic spring–dashpot rolling resistance (Ai et al. 2011, model type C).
//! - [`PerPairRolling`]: picks one of the two per material pair.
//! - [`EpsdRolling`]: EPSD with its own μr, beside or instead of the constant torque.
//! - [`LinearCohesion`] (EDEM's linear cohesion), [`Jkr`] (JKR adhesion in EDEM's form),
//!   [`ConstantAdhesion`] (JKR's pull-off force held constant while in contact) and
//!   [`LiquidBridge`] (capillary bridges, Willett et al. 2000): effects the paper's model lacks.
//! - [`materials`]: the paper's materials and pair values.
//!
//! Models compose as tuples: `(HertzMindlin, ConstantTorque)` is the paper's model.
#![no_std]

pub mod bridge;
pub mod cohesion;
pub mod jkr;
pub mod materials;

pub use bridge::LiquidBridge;
pub use cohesion::{ConstantAdhesion, LinearCohesion};
pub use jkr::{Jkr, JkrContact};

use chufa_core::glam::DVec3;
use chufa_core::{Capabilities, ContactForce, ContactGeometry, ContactModel, History, PairParams};

/// Hertz–Mindlin (no slip), as in EDEM and the paper (eq. 9–10):
/// - normal: Fn = 4/3 E* √R* δ^{3/2} − 2 √(5/6) β √(Sn m*) vn, Sn = 2 E* √(R* δ);
/// - tangential: Ft = −St ξ − 2 √(5/6) β √(St m*) vt, St = 8 G* √(R* δ), capped at μs |Fn|, with the
///   spring ξ truncated so that the spring alone holds the capped force (LIGGGHTS' choice; see
///   the comment in the code for why not LAMMPS');
/// - β = ln e / √(ln² e + π²).
///
/// The total normal force is *not* clamped at zero: with the tensile tail of the dashpot the
/// rebound restitution equals the input e (checked to 1e-5 numerically); clamping raises it
/// (0.28 → 0.38, 0.45 → 0.51).
///
/// The Coulomb limit is μs times the *elastic* normal force (reported as
/// [`ContactForce::pressure`]). Over one impact its impulse equals the total normal impulse
/// m*(1+e)vn exactly (the dashpot's impulse ∮c(δ)dδ vanishes), and it is never tensile, so the
/// sliding impulse is μs m*(1+e)vn as rigid-body impact theory has it. Using the total |Fn| would
/// keep friction working through the dashpot's tensile tail: +16 %, +8.4 % and +1.5 % too much
/// sliding impulse at e = 0.28, 0.45 and 0.75.
#[derive(Clone, Copy, Debug, Default)]
pub struct HertzMindlin;

impl ContactModel for HertzMindlin {
    fn capabilities(&self) -> Capabilities {
        Capabilities::default()
    }

    #[inline(always)]
    fn force(&self, g: &ContactGeometry, p: &PairParams, h: &mut History, out: &mut ContactForce) {
        let delta = g.overlap;
        if delta <= 0.0 {
            h.tangential = DVec3::ZERO;
            return;
        }
        let a = libm::sqrt(g.eff_radius * delta); // contact radius
        let sn = 2.0 * p.e_star * a;
        let st = 8.0 * p.g_star * a;
        let n = g.normal;
        let vn = g.rel_velocity.dot(n);
        let vt = g.rel_velocity - n * vn;
        // √(S m*) for both springs from one root: √(2E* a m*) and √(8G* a m*).
        let root = libm::sqrt(a * g.eff_mass);
        let c = p.damping_factor * root;
        let cn = c * p.sqrt_2e_star;
        let ct = c * p.sqrt_8g_star;
        let fn_elastic = 2.0 / 3.0 * sn * delta;
        out.normal += fn_elastic - cn * vn;
        out.pressure += fn_elastic;

        h.tangential += vt * g.dt;
        let mut ft = -st * h.tangential - ct * vt;
        let limit = p.static_friction * out.pressure;
        let ft2 = ft.length_squared();
        if ft2 > limit * limit {
            ft *= limit / libm::sqrt(ft2);
            // The spring alone holds the capped force. LAMMPS' `-(Ft + ct vt)/St` stores a
            // reversed spring whenever the dashpot alone exceeds μ|Fn| (early in an impact);
            // the stiffness growing with δ then turns it into a force that pushes the slip on
            // (measured: 16 % of the sliding impulse lost at 60° incidence).
            h.tangential = -ft / st;
        }
        out.tangential += ft;
    }
}

/// EDEM's "standard" rolling friction (paper eq. 12): on each body a couple
/// τ = −μr |Fn| |x_contact − x_body| ω̂_body, using the body's own angular velocity, with |Fn| the
/// contact pressure ([`ContactForce::pressure`]) as for sliding friction.
///
/// One departure, stated: a constant couple cannot stop a rotation, it reverses it in the next
/// step and the body chatters. The couple is therefore capped at the one that stops the body's
/// rotation within one step, I_min |ω| / dt; a rolling body then comes to rest without
/// oscillating, and while rolling (the cap is far above μr |Fn| r) nothing changes. The cap is per
/// contact: a body with n contacts can still receive up to n times it, so a resting body in a
/// packing may reverse its spin by a tiny amount (bounded by (n − 1) |ω| per step) before stopping.
///
/// Known fault, shared with EDEM's uncapped couple: the couple answers the angular velocity of
/// the step, not the torque that drives it, so under a torque T that rolling resistance should
/// hold (T < Σ μr |Fn| R) the body turns steadily at ω = T dt / (n I), where the per-contact cap
/// equals T / n (tests/tests/effects.rs checks the fixed point). This creep is proportional to
/// the time step and accumulates over a slow test: a direct shear of equivalent spheres read a
/// 44 kPa peak at 0.3 of the Rayleigh step and 75 kPa at 0.1. The direct shear rig measures it
/// as its rolling creep number and the fast profile bounds it (`chufa_rigs::MAX_ROLLING_CREEP`).
/// [`Epsd`] has no such creep.
#[derive(Clone, Copy, Debug, Default)]
pub struct ConstantTorque;

impl ConstantTorque {
    #[inline(always)]
    fn couple(
        mu_fn: f64,
        lever: f64,
        omega: DVec3,
        speed: f64,
        inertia: f64,
        inv_dt: f64,
    ) -> DVec3 {
        if speed == 0.0 {
            return DVec3::ZERO;
        }
        let tau = (mu_fn * lever).min(inertia * speed * inv_dt);
        -omega * (tau / speed)
    }
}

impl ContactModel for ConstantTorque {
    fn capabilities(&self) -> Capabilities {
        Capabilities::default()
    }

    #[inline(always)]
    fn force(&self, g: &ContactGeometry, p: &PairParams, _h: &mut History, out: &mut ContactForce) {
        if g.overlap <= 0.0 || p.rolling_friction == 0.0 {
            return;
        }
        let mu_fn = p.rolling_friction * out.pressure;
        out.torque_i += Self::couple(
            mu_fn,
            g.lever_length_i,
            g.omega_i,
            g.angular_speed_i,
            g.inertia_i,
            g.inv_dt,
        );
        if !g.wall {
            out.torque_j += Self::couple(
                mu_fn,
                g.lever_length_j,
                g.omega_j,
                g.angular_speed_j,
                g.inertia_j,
                g.inv_dt,
            );
        }
    }
}

/// Elastic–plastic spring–dashpot rolling resistance, Ai, Chen, Rotter & Ooi (2011), model type C:
/// a rolling spring k_r = 2.25 Sn μr² R*² driven by the relative rolling rotation, capped at
/// M_max = μr R* |Fn| (full mobilisation), and a dashpot C_r = 2 η_r √(I_r k_r) that acts only
/// below the cap. I_r = [1/(I_i + m_i r_i²) + 1/(I_j + m_j r_j²)]⁻¹ about the contact point.
#[derive(Clone, Copy, Debug)]
pub struct Epsd {
    /// Viscous damping ratio η_r of the rolling dashpot (Ai et al. use 0.3).
    pub damping_ratio: f64,
}

impl Default for Epsd {
    fn default() -> Self {
        Epsd { damping_ratio: 0.3 }
    }
}

impl ContactModel for Epsd {
    fn capabilities(&self) -> Capabilities {
        Capabilities::default()
    }

    #[inline(always)]
    fn force(&self, g: &ContactGeometry, p: &PairParams, h: &mut History, out: &mut ContactForce) {
        if g.overlap <= 0.0 || p.rolling_friction == 0.0 {
            h.rolling = DVec3::ZERO;
            return;
        }
        let n = g.normal;
        let wrel = g.omega_i - g.omega_j;
        let wr = wrel - n * wrel.dot(n); // rolling part, twist excluded
        let r = g.eff_radius;
        let sn = 2.0 * p.e_star * libm::sqrt(r * g.overlap);
        let kr = 2.25 * sn * p.rolling_friction * p.rolling_friction * r * r;
        h.rolling -= wr * (kr * g.dt);
        let m_max = p.rolling_friction * r * out.pressure;
        let m2 = h.rolling.length_squared();
        let full = m2 > m_max * m_max;
        if full {
            h.rolling *= m_max / libm::sqrt(m2);
        }
        let moment = if full {
            h.rolling
        } else {
            let arm_i = g.lever_i.length_squared();
            let arm_j = g.lever_j.length_squared();
            let ii = g.inertia_i + g.mass_i * arm_i;
            let ij = if g.wall {
                f64::INFINITY
            } else {
                g.inertia_j + g.mass_j * arm_j
            };
            let ir = 1.0 / (1.0 / ii + 1.0 / ij);
            let cr = 2.0 * self.damping_ratio * libm::sqrt(ir * kr);
            h.rolling - wr * cr
        };
        out.torque_i += moment;
        if !g.wall {
            out.torque_j -= moment;
        }
    }
}

/// EPSD rolling resistance ([`Epsd`]) with its own rolling friction, beside whatever rolling model
/// the pair table's μr drives: the way a run switches EPSD on as an effect (`seed_seed.
/// epsd_rolling_friction`) without changing the paper's constant torque. With the table's μr
/// at 0 it is EPSD *instead of* the constant torque; with both set the two moments add (so do
/// their limits while rolling: μr r_i |Fn| for the constant torque, whose lever is the body's,
/// plus μr,EPSD R* |Fn| for the spring). The spring lives in [`History::rolling`], so it must not
/// be combined with a table whose rolling model is [`Epsd`] too ([`PerPairRolling`]).
#[derive(Clone, Copy, Debug, Default)]
pub struct EpsdRolling {
    /// μr of the EPSD spring on particle–particle contacts (0: off).
    pub particle_friction: f64,
    /// μr of the EPSD spring on particle–wall contacts (0: off).
    pub wall_friction: f64,
    /// The spring–dashpot model.
    pub model: Epsd,
}

impl ContactModel for EpsdRolling {
    fn capabilities(&self) -> Capabilities {
        Capabilities::default()
    }

    #[inline(always)]
    fn force(&self, g: &ContactGeometry, p: &PairParams, h: &mut History, out: &mut ContactForce) {
        let mu = g.per_kind(self.particle_friction, self.wall_friction);
        // Off: the history's rolling slot stays the table's rolling model's.
        if mu == 0.0 {
            return;
        }
        let p = PairParams {
            rolling_friction: mu,
            ..*p
        };
        self.model.force(g, &p, h, out);
    }
}

/// Which rolling model a pair uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum RollingKind {
    /// No rolling resistance.
    None,
    /// [`ConstantTorque`].
    #[default]
    ConstantTorque,
    /// [`Epsd`].
    Epsd,
}

/// Rolling resistance chosen per material pair (symmetric table).
#[derive(Clone, Copy, Debug)]
pub struct PerPairRolling {
    /// Kind of each pair, indexed by material.
    pub kinds: [[RollingKind; chufa_core::MAX_MATERIALS]; chufa_core::MAX_MATERIALS],
    /// Parameters of the EPSD model where used.
    pub epsd: Epsd,
}

impl PerPairRolling {
    /// Every pair of one kind.
    pub fn uniform(kind: RollingKind) -> Self {
        PerPairRolling {
            kinds: [[kind; chufa_core::MAX_MATERIALS]; chufa_core::MAX_MATERIALS],
            epsd: Epsd::default(),
        }
    }

    /// Set the kind of a pair (both orders).
    pub fn set(&mut self, a: u8, b: u8, kind: RollingKind) {
        self.kinds[a as usize][b as usize] = kind;
        self.kinds[b as usize][a as usize] = kind;
    }
}

impl ContactModel for PerPairRolling {
    fn capabilities(&self) -> Capabilities {
        Capabilities::default()
    }

    #[inline(always)]
    fn force(&self, g: &ContactGeometry, p: &PairParams, h: &mut History, out: &mut ContactForce) {
        match self.kinds[g.material_i as usize][g.material_j as usize] {
            RollingKind::None => {}
            RollingKind::ConstantTorque => ConstantTorque.force(g, p, h, out),
            RollingKind::Epsd => self.epsd.force(g, p, h, out),
        }
    }
}

/// The paper's contact model: Hertz–Mindlin (no slip) with constant-torque rolling friction.
pub type PaperModel = (HertzMindlin, ConstantTorque);

/// The paper's model with the effects chufa can switch on at run time (all off by default, when
/// it computes exactly what [`PaperModel`] does).
pub type EffectsModel = (
    Jkr,
    HertzMindlin,
    ConstantTorque,
    EpsdRolling,
    LinearCohesion,
    ConstantAdhesion,
    LiquidBridge,
);
