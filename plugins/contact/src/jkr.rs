//! JKR adhesion (Johnson, Kendall & Roberts 1971) in EDEM's form ("Hertz–Mindlin with JKR
//! cohesion"): the normal elastic force of two adhesive elastic spheres of surface energy γ,
//!
//! F = 4 E* a³ / (3 R*) − 4 √(π γ E*) a^{3/2},   δ = a² / R* − 2 √(π γ a / E*),
//!
//! with a the contact radius, solved from the overlap δ on the stable branch. γ is EDEM's
//! "surface energy" parameter, so an EDEM user's value carries over; the work of adhesion of two
//! like surfaces is Γ = 2γ. The closed forms the tests check:
//! - at touching (δ = 0) the force is already −8/9 F_c, F_c = 3 π γ R* (= 3/2 π Γ R*, the
//!   pull-off force of [`crate::ConstantAdhesion`] with Γ = 2γ);
//! - the largest tension is F_c, reached at a gap;
//! - the contact breaks at the gap δ_c = 3/4 (π² Γ² R* / E*²)^{1/3} where dδ/da = 0 (the end of the
//!   stable branch under displacement control, which is what a DEM step imposes), pulling 5/9 F_c.
//!
//! Two departures from EDEM's (version 1) documentation, stated:
//! - EDEM gives the pull-out force as 3/2 π γ R*; its own force law above peaks at 3 π γ R*
//!   (the 3/2 holds with Γ, not γ), and its break gap uses a contact radius of
//!   (9πγR*²/2E* · (3/4 − 1/√2))^{1/3}, 0.92 of the stable branch's end (πγR*²/4E*)^{1/3}. chufa
//!   breaks the contact where the theory does.
//! - EDEM v1 applies the same curve on approach, so spheres attract across a gap before they
//!   touch; here a contact forms only at touching and then holds down to δ_c (the hysteresis of
//!   EDEM's JKR version 2 and of the theory), kept in `History::extra[0]`.
//!
//! Placed *before* [`crate::HertzMindlin`] in a tuple, it turns Hertz's elastic force into JKR's
//! (it adds F_JKR − F_Hertz) and the contact pressure that friction and rolling friction refer to
//! into the repulsive part 4 E* a³ / (3 R*), as EDEM does; damping and the tangential spring stay
//! Hertz–Mindlin's. A simplification, stated: at a gap (δ < 0) Hertz–Mindlin adds nothing, so an
//! attached contact there carries its JKR pull alone, without damping, sliding or rolling
//! friction, and its tangential spring restarts when it next overlaps. The friction cap therefore
//! jumps at δ = 0, from μ · 16/9 F_c just inside (the repulsive part at touching) to 0 outside.
//!
//! The plugin owns `History::extra[0]` (its "touched" flag); a plugin composed with it must use
//! other slots.

use chufa_core::{Capabilities, ContactForce, ContactGeometry, ContactModel, History, PairParams};

/// JKR adhesion with separate surface energies for seed–seed and seed–wall contacts. Built by
/// [`Jkr::new`], which sets how far beyond touching the core must keep contacts: a range below
/// some pair's break gap would open its contacts early.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jkr {
    particle_j_m2: f64,
    wall_j_m2: f64,
    range_m: f64,
}

/// The contact radius and force of a JKR contact, from [`Jkr::contact`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JkrContact {
    /// Contact radius a, m.
    pub radius_m: f64,
    /// Normal force F, N (negative: tensile).
    pub force_n: f64,
    /// The repulsive part 4 E* a³ / (3 R*), N.
    pub repulsive_n: f64,
}

impl Jkr {
    /// JKR with the given surface energies γ (J/m², 0: off), its range set from the largest
    /// equivalent radius (a sphere on a wall: the largest sphere's radius; an upper bound is
    /// safe, the range grows as its cube root) and the smallest E* of the pair table.
    pub fn new(
        particle_j_m2: f64,
        wall_j_m2: f64,
        largest_eff_radius_m: f64,
        smallest_e_star_pa: f64,
    ) -> Self {
        let gamma = particle_j_m2.max(wall_j_m2);
        let range_m = if gamma > 0.0 {
            Self::break_gap_m(gamma, largest_eff_radius_m, smallest_e_star_pa)
        } else {
            0.0
        };
        Jkr {
            particle_j_m2,
            wall_j_m2,
            range_m,
        }
    }

    /// Surface energy of particle–particle contacts, J/m².
    pub fn particle_j_m2(&self) -> f64 {
        self.particle_j_m2
    }

    /// Surface energy of particle–wall contacts, J/m².
    pub fn wall_j_m2(&self) -> f64 {
        self.wall_j_m2
    }

    /// How far beyond touching contacts are kept, m: the largest break gap.
    pub fn range_m(&self) -> f64 {
        self.range_m
    }

    /// The largest tension a contact carries, F_c = 3 π γ R*, N.
    pub fn pull_off_force_n(gamma: f64, r_eff: f64) -> f64 {
        3.0 * core::f64::consts::PI * gamma * r_eff
    }

    /// The gap at which a contact breaks, |δ_c| = 3/4 (π² (2γ)² R* / E*²)^{1/3}, m.
    pub fn break_gap_m(gamma: f64, r_eff: f64, e_star: f64) -> f64 {
        let (c, xc) = Self::branch(gamma, r_eff, e_star);
        0.75 * c * xc
    }

    /// c = 2 √(πγ/E*) of δ(x) = x⁴/R* − c x, and the stable branch's end x_c = (cR*/4)^{1/3},
    /// where dδ/dx = 0 and δ = −3/4 c x_c (the closed form above). [`Jkr::contact`] tests the
    /// break with these same numbers, so a contact at exactly [`Jkr::break_gap_m`] exists.
    fn branch(gamma: f64, r_eff: f64, e_star: f64) -> (f64, f64) {
        let c = 2.0 * libm::sqrt(core::f64::consts::PI * gamma / e_star);
        (c, libm::cbrt(0.25 * c * r_eff))
    }

    /// The contact at overlap `delta` on the stable branch, or `None` below the break gap.
    ///
    /// Solved in x = √a, where δ(x) = x⁴/R* − c x (c = 2 √(πγ/E*)) is convex: Newton's method
    /// started above the stable root falls onto it monotonically. The start ((R*δ)^{1/4} +
    /// (cR*)^{1/3}, or (cR*)^{1/3} for δ < 0) lies above the stable branch's end
    /// x_c = (cR*/4)^{1/3} and above the root: with u = (R*δ)^{1/4}, v = (cR*)^{1/3},
    /// (u+v)⁴/R* − c(u+v) − δ ≥ u (4v³/R* − c) = 3cu ≥ 0.
    pub fn contact(gamma: f64, r_eff: f64, e_star: f64, delta: f64) -> Option<JkrContact> {
        let pi = core::f64::consts::PI;
        let (c, xc) = Self::branch(gamma, r_eff, e_star);
        if delta < -0.75 * c * xc {
            return None;
        }
        let inv_r = 1.0 / r_eff;
        let v = libm::cbrt(c * r_eff);
        let mut x = if delta > 0.0 {
            libm::sqrt(libm::sqrt(r_eff * delta)) + v
        } else {
            v
        };
        // Quadratic convergence but near δ_c, where the root is double and Newton halves the
        // error per step: 200 steps reach rounding from any start.
        for _ in 0..200 {
            let x3 = x * x * x;
            let h = x3 * x * inv_r - c * x - delta;
            let dh = 4.0 * x3 * inv_r - c;
            if h <= 0.0 || dh <= 0.0 {
                break;
            }
            let step = h / dh;
            x -= step;
            if step <= 1e-15 * x {
                break;
            }
        }
        let x = x.max(xc);
        let x3 = x * x * x;
        let repulsive = 4.0 / 3.0 * e_star * x3 * x3 * inv_r;
        Some(JkrContact {
            radius_m: x * x,
            force_n: repulsive - 4.0 * libm::sqrt(pi * gamma * e_star) * x3,
            repulsive_n: repulsive,
        })
    }
}

impl ContactModel for Jkr {
    fn capabilities(&self) -> Capabilities {
        Capabilities {
            range: self.range_m,
        }
    }

    #[inline(always)]
    fn force(&self, g: &ContactGeometry, p: &PairParams, h: &mut History, out: &mut ContactForce) {
        let gamma = g.per_kind(self.particle_j_m2, self.wall_j_m2);
        if gamma != 0.0 {
            adhere(gamma, g, p, h, out);
        }
    }
}

/// The JKR contact, kept out of line so that the force loop of a run with JKR off carries only
/// the check above: inlined, the Newton loop made the README's first command (cut to 3 mm)
/// 14 % and 23 % slower in two alternated runs; out of line, four runs beside the release
/// before were within the machine's ±10 % noise (−14 % to +8 %).
#[inline(never)]
fn adhere(
    gamma: f64,
    g: &ContactGeometry,
    p: &PairParams,
    h: &mut History,
    out: &mut ContactForce,
) {
    let delta = g.overlap;
    if delta > 0.0 {
        h.extra[0] = 1.0; // touched: the contact exists until it breaks
    } else if h.extra[0] == 0.0 {
        return; // approaching: no force before touching
    }
    let Some(jkr) = Jkr::contact(gamma, g.eff_radius, p.e_star, delta) else {
        h.extra[0] = 0.0; // broken
        return;
    };
    if delta > 0.0 {
        // Hertz–Mindlin, evaluated next, adds its elastic force to both.
        let hertz = 4.0 / 3.0 * p.e_star * libm::sqrt(g.eff_radius * delta) * delta;
        out.normal += jkr.force_n - hertz;
        out.pressure += jkr.repulsive_n - hertz;
    } else {
        out.normal += jkr.force_n;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // A seed-sized contact: R* = 2 mm, E* = 50 MPa, γ = 100 J/m².
    const R: f64 = 2e-3;
    const E: f64 = 5e7;
    const GAMMA: f64 = 100.0;

    fn force(delta: f64) -> f64 {
        Jkr::contact(GAMMA, R, E, delta).unwrap().force_n
    }

    #[test]
    fn solver_inverts_the_overlap_relation() {
        // The returned a must give back δ = a²/R − 2√(πγa/E*) to rounding (1e-12 of the scale
        // a²/R), across the stable branch and up to an overlap 10x the break gap.
        let gap = Jkr::break_gap_m(GAMMA, R, E);
        for k in 0..=1000 {
            let delta = -gap + 11.0 * gap * k as f64 / 1000.0;
            let c = Jkr::contact(GAMMA, R, E, delta).unwrap();
            let a = c.radius_m;
            let back = a * a / R - 2.0 * libm::sqrt(core::f64::consts::PI * GAMMA * a / E);
            assert!(
                (back - delta).abs() < 1e-12 * (a * a / R),
                "δ {delta}: {back}"
            );
        }
    }

    #[test]
    fn closed_forms_of_the_force_curve() {
        let fc = Jkr::pull_off_force_n(GAMMA, R);
        let gap = Jkr::break_gap_m(GAMMA, R, E);
        // The break gap's closed form, 3/4 (π² Γ² R* / E*²)^{1/3} with Γ = 2γ (rounding: 1e-14).
        let pi = core::f64::consts::PI;
        let w = 2.0 * GAMMA;
        let closed = 0.75 * libm::cbrt(pi * pi * w * w * R / (E * E));
        assert!((gap - closed).abs() < 1e-14 * closed, "{gap} vs {closed}");
        // At touching: −8/9 F_c (rounding only: 1e-12).
        assert!(
            (force(0.0) + 8.0 / 9.0 * fc).abs() < 1e-12 * fc,
            "{}",
            force(0.0)
        );
        // At the break gap: −5/9 F_c. The root is double there (dδ/dx = 0), so rounding ε in δ
        // moves x by √ε ≈ 1e-8 relative, and the force by about as much; 1e-6 bounds it.
        let at_break = force(-gap);
        assert!((at_break + 5.0 / 9.0 * fc).abs() < 1e-6 * fc, "{at_break}");
        // Beyond it the contact is broken.
        assert!(Jkr::contact(GAMMA, R, E, -gap * (1.0 + 1e-9)).is_none());
        // The largest tension over the branch is F_c (sampled every 1e-5 of the gap: the
        // minimum is quadratic, so the sampled one is within 1e-8 of it).
        let mut min = f64::INFINITY;
        for k in 0..=100_000 {
            min = min.min(force(-gap + gap * k as f64 / 100_000.0));
        }
        assert!((min + fc).abs() < 1e-6 * fc, "{min} vs {}", -fc);
        // At large overlap the adhesion fades against Hertz: F → 4/3 E* √R δ^{3/2}.
        let d = 1000.0 * gap;
        let hertz = 4.0 / 3.0 * E * libm::sqrt(R * d) * d;
        assert!((force(d) - hertz).abs() < 0.02 * hertz);
        assert!(force(d) < hertz);
    }

    #[test]
    fn contact_forms_at_touching_and_holds_to_the_break_gap() {
        let jkr = Jkr::new(GAMMA, 0.0, R, E);
        let p = PairParams {
            e_star: E,
            ..PairParams::default()
        };
        assert_eq!(Jkr::new(0.0, 0.0, R, E).range_m(), 0.0);
        let gap = Jkr::break_gap_m(GAMMA, R, E);
        assert_eq!(jkr.range_m(), gap);
        let mut h = History::default();
        let at = |delta: f64, h: &mut History| {
            let g = ContactGeometry {
                overlap: delta,
                eff_radius: R,
                ..ContactGeometry::default()
            };
            let mut out = ContactForce::default();
            jkr.force(&g, &p, h, &mut out);
            out.normal
        };
        // Approaching across a gap: nothing.
        assert_eq!(at(-0.5 * gap, &mut h), 0.0);
        // Touched, then pulled back to the same gap: JKR's tension.
        at(1e-9, &mut h);
        assert_eq!(at(-0.5 * gap, &mut h), force(-0.5 * gap));
        assert!(force(-0.5 * gap) < 0.0);
        // Broken beyond the gap, and not re-formed on the way back in.
        assert_eq!(at(-1.01 * gap, &mut h), 0.0);
        assert_eq!(at(-0.5 * gap, &mut h), 0.0);
    }

    #[test]
    fn friction_is_capped_on_the_repulsive_part_before_hertz_mindlin() {
        // Composed (Jkr, HertzMindlin) on a sliding contact: the normal force is JKR's and the
        // Coulomb cap μ times the repulsive part 4E*a³/(3R*) (EDEM's rule), not μ times the
        // Hertz force of the overlap. Rounding only: 1e-12.
        use chufa_core::{Interaction, Material};
        let m = Material::new(2.0 * E * (1.0 - 0.16), 0.4, 1300.0).unwrap();
        let p = PairParams::new(&m, &m, &Interaction::new(0.5, 0.01, 0.0).unwrap());
        assert!((p.e_star - E).abs() < 1e-6 * E);
        let delta = 0.2 * Jkr::break_gap_m(GAMMA, R, p.e_star);
        let g = ContactGeometry {
            overlap: delta,
            eff_radius: R,
            rel_velocity: chufa_core::glam::DVec3::X,
            ..ContactGeometry::default()
        };
        let model = (Jkr::new(GAMMA, 0.0, R, p.e_star), crate::HertzMindlin);
        let mut out = ContactForce::default();
        model.force(&g, &p, &mut History::default(), &mut out);
        let jkr = Jkr::contact(GAMMA, R, p.e_star, delta).unwrap();
        assert!((out.normal - jkr.force_n).abs() < 1e-12 * jkr.repulsive_n);
        assert!((out.pressure - jkr.repulsive_n).abs() < 1e-12 * jkr.repulsive_n);
        let slide = out.tangential.length();
        assert!(
            (slide - 0.01 * jkr.repulsive_n).abs() < 1e-12 * slide,
            "{slide}"
        );
        // The repulsive part is several times the Hertz force here, so the check has teeth.
        let hertz = 4.0 / 3.0 * p.e_star * libm::sqrt(R * delta) * delta;
        assert!(
            jkr.repulsive_n > 3.0 * hertz,
            "{} vs {hertz}",
            jkr.repulsive_n
        );
    }
}
