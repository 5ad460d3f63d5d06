//! The [`ContactModel`] trait: the force and torque of one contact.
//!
//! A model sees a [`ContactGeometry`] (what the core measured), the [`PairParams`] of the two
//! materials and the [`History`] the core keeps for this pair, and *adds* its contribution to a
//! [`ContactForce`]. Models compose as tuples: `(HertzMindlin, ConstantTorque)` evaluates the
//! first, then the second, which can read what the first wrote (the rolling torque needs |Fn|).
//! `()` is the model that does nothing.
//!
//! A complete toy model, a linear spring without damping or friction:
//! ```
//! use chufa_core::{ContactModel, ContactGeometry, ContactForce, History, PairParams, Capabilities};
//! struct LinearSpring { k: f64 }
//! impl ContactModel for LinearSpring {
//!     fn capabilities(&self) -> Capabilities { Capabilities::default() }
//!     fn force(&self, g: &ContactGeometry, _p: &PairParams, _h: &mut History, out: &mut ContactForce) {
//!         if g.overlap > 0.0 { out.normal += self.k * g.overlap; }
//!     }
//! }
//! let g = ContactGeometry { overlap: 1e-4, ..ContactGeometry::default() };
//! let mut out = ContactForce::default();
//! LinearSpring { k: 1e5 }.force(&g, &PairParams::default(), &mut History::default(), &mut out);
//! assert!((out.normal - 10.0).abs() < 1e-12);
//! ```

use crate::material::PairParams;
use glam::DVec3;

/// What the core measured about one contact, for sphere `i` (of body `i`) against sphere or wall
/// `j`. All vectors are world frame, SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactGeometry {
    /// Unit normal from `j` towards `i`.
    pub normal: DVec3,
    /// Overlap δ = r_i + r_j − distance (negative: a gap, only seen by models with a range).
    pub overlap: f64,
    /// Radius of sphere `i`, m.
    pub radius_i: f64,
    /// Radius of sphere `j` (infinite for a wall), m.
    pub radius_j: f64,
    /// Equivalent radius R* = (1/r_i + 1/r_j)⁻¹, m.
    pub eff_radius: f64,
    /// Equivalent mass m* = (1/m_i + 1/m_j)⁻¹ of the two *bodies* (as EDEM and LIGGGHTS do for
    /// clumps), kg.
    pub eff_mass: f64,
    /// Contact point, the middle of the overlap, m.
    pub point: DVec3,
    /// Contact point minus the centre of mass of body `i`, m.
    pub lever_i: DVec3,
    /// Contact point minus the centre of mass of body `j` (zero for a wall), m.
    pub lever_j: DVec3,
    /// |lever_i|, m (exact r − δ/2 for a sphere at its body's centre, no root).
    pub lever_length_i: f64,
    /// |lever_j|, m (0 for a wall).
    pub lever_length_j: f64,
    /// |ω_i|, rad/s.
    pub angular_speed_i: f64,
    /// |ω_j|, rad/s.
    pub angular_speed_j: f64,
    /// 1 / dt, 1/s.
    pub inv_dt: f64,
    /// Velocity of `i` minus velocity of `j` at the contact point, m/s.
    pub rel_velocity: DVec3,
    /// Angular velocity of body `i`, rad/s.
    pub omega_i: DVec3,
    /// Angular velocity of body `j` (the wall's for a wall), rad/s.
    pub omega_j: DVec3,
    /// Mass of body `i`, kg.
    pub mass_i: f64,
    /// Mass of body `j` (infinite for walls and kinematic bodies), kg.
    pub mass_j: f64,
    /// Smallest principal moment of body `i`, kg m².
    pub inertia_i: f64,
    /// Smallest principal moment of body `j` (infinite for walls and kinematic bodies), kg m².
    pub inertia_j: f64,
    /// Time step, s.
    pub dt: f64,
    /// Material of `i`.
    pub material_i: u8,
    /// Material of `j`.
    pub material_j: u8,
    /// Whether `j` is a wall.
    pub wall: bool,
}

impl ContactGeometry {
    /// `wall` for a particle–wall contact, `particle` for a particle–particle one: how effects
    /// with one parameter per contact kind pick theirs.
    #[inline(always)]
    pub fn per_kind(&self, particle: f64, wall: f64) -> f64 {
        if self.wall { wall } else { particle }
    }
}

impl Default for ContactGeometry {
    fn default() -> Self {
        ContactGeometry {
            normal: DVec3::Z,
            overlap: 0.0,
            radius_i: 1.0,
            radius_j: 1.0,
            eff_radius: 0.5,
            eff_mass: 0.5,
            point: DVec3::ZERO,
            lever_i: DVec3::ZERO,
            lever_j: DVec3::ZERO,
            lever_length_i: 0.0,
            lever_length_j: 0.0,
            angular_speed_i: 0.0,
            angular_speed_j: 0.0,
            inv_dt: 1e6,
            rel_velocity: DVec3::ZERO,
            omega_i: DVec3::ZERO,
            omega_j: DVec3::ZERO,
            mass_i: 1.0,
            mass_j: 1.0,
            inertia_i: 1.0,
            inertia_j: 1.0,
            dt: 1e-6,
            material_i: 0,
            material_j: 0,
            wall: false,
        }
    }
}

/// The per-pair state the core keeps while a pair stays in contact, dropped (zeroed) when it opens.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct History {
    /// Tangential spring displacement ξ (Mindlin), m. The core keeps it in the tangent plane.
    pub tangential: DVec3,
    /// Rolling spring moment (elastic–plastic rolling models), N m. Kept in the tangent plane.
    pub rolling: DVec3,
    /// Free slots for plugins (e.g. a bond state or the maximum overlap of a plastic model).
    /// Plugins composed in one model share them: `chufa_contact::Jkr` owns `extra[0]` (so a
    /// plugin run beside it in the runner's `EffectsModel` should use `extra[1]`).
    pub extra: [f64; 2],
}

/// What a model adds for one contact. `normal` and `tangential` act on `i` (and the opposite on
/// `j`); the core adds the lever-arm torques. `torque_i` / `torque_j` are pure couples.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactForce {
    /// Normal force on `i` along the normal, positive = repulsive, N.
    pub normal: f64,
    /// The compressive contact force that friction and rolling limits refer to (for
    /// Hertz–Mindlin the elastic part, never negative), N. Normal models add to it; cohesive
    /// models may add their pull-off load (JKR-style friction), dashpots do not.
    pub pressure: f64,
    /// Tangential force on `i`, N.
    pub tangential: DVec3,
    /// Couple on body `i`, N m.
    pub torque_i: DVec3,
    /// Couple on body `j`, N m.
    pub torque_j: DVec3,
}

/// What a model needs from the core.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Capabilities {
    /// Distance beyond touching at which the model still acts (cohesion, liquid bridges), m.
    pub range: f64,
}

impl Capabilities {
    /// The union of two models' needs.
    pub fn merge(self, other: Capabilities) -> Capabilities {
        Capabilities {
            range: self.range.max(other.range),
        }
    }
}

/// A contact force law. Implementations are immutable during a step (parameters live in `self`
/// and in the pair table; state lives in [`History`]), so contacts can be evaluated in parallel.
pub trait ContactModel: Sync {
    /// What the model needs from the core.
    fn capabilities(&self) -> Capabilities;
    /// Add this model's force and couples for one contact to `out`.
    fn force(&self, g: &ContactGeometry, p: &PairParams, h: &mut History, out: &mut ContactForce);
}

impl ContactModel for () {
    fn capabilities(&self) -> Capabilities {
        Capabilities::default()
    }
    #[inline(always)]
    fn force(&self, _: &ContactGeometry, _: &PairParams, _: &mut History, _: &mut ContactForce) {}
}

impl<M: ContactModel + ?Sized> ContactModel for &M {
    fn capabilities(&self) -> Capabilities {
        (**self).capabilities()
    }
    #[inline(always)]
    fn force(&self, g: &ContactGeometry, p: &PairParams, h: &mut History, out: &mut ContactForce) {
        (**self).force(g, p, h, out)
    }
}

macro_rules! tuple_model {
    ($($t:ident $i:tt),+) => {
        impl<$($t: ContactModel),+> ContactModel for ($($t,)+) {
            fn capabilities(&self) -> Capabilities {
                Capabilities::default()$(.merge(self.$i.capabilities()))+
            }
            #[inline(always)]
            fn force(&self, g: &ContactGeometry, p: &PairParams, h: &mut History, out: &mut ContactForce) {
                $(self.$i.force(g, p, h, out);)+
            }
        }
    };
}
tuple_model!(A 0);
tuple_model!(A 0, B 1);
tuple_model!(A 0, B 1, C 2);
tuple_model!(A 0, B 1, C 2, D 3);
tuple_model!(A 0, B 1, C 2, D 3, E 4);
tuple_model!(A 0, B 1, C 2, D 3, E 4, F 5);
tuple_model!(A 0, B 1, C 2, D 3, E 4, F 5, G 6);

/// Opt-in hooks into the step, in the manner of rapier's `PhysicsHooks`: all methods have no-op
/// defaults and `()` implements the trait, so a world that needs none pays nothing.
pub trait Hooks {
    /// Whether [`Hooks::after_forces`] does anything; `()` says no, which lets the step fuse the
    /// force sum with the second half-kick. Leave it `true` when you implement the method.
    const AFTER_FORCES: bool = true;
    /// Called after contact forces are summed on the bodies and before the second half-kick:
    /// add body forces here (suction, drag, a servo's feedback reads wall forces here too).
    fn after_forces(&mut self, _ctx: &mut HookContext<'_>) {}
}

impl Hooks for () {
    const AFTER_FORCES: bool = false;
}

/// What a hook may see and change.
pub struct HookContext<'a> {
    /// Simulated time at the end of this step, s.
    pub time: f64,
    /// Step counter (this step).
    pub step: u64,
    /// Bodies; `force` and `torque` hold this step's contact sums and may be added to.
    pub bodies: &'a mut [crate::Body],
    /// Spheres (world positions of this step).
    pub spheres: &'a [crate::Sphere],
    /// Walls with this step's reaction forces.
    pub walls: &'a [crate::Wall],
}
