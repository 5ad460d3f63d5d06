//! Time-step helpers: the Rayleigh time step and the analytic Hertz impact.

use crate::material::Material;

/// Rayleigh time step of a sphere of radius `r`: π r sqrt(ρ/G) / (0.1631 ν + 0.8766), s. The time a
/// Rayleigh wave needs to cross the sphere; EDEM recommends 10–40 % of it.
pub fn rayleigh_time_step(radius: f64, m: &Material) -> f64 {
    core::f64::consts::PI * radius * libm::sqrt(m.density / m.shear_modulus())
        / (0.1631 * m.poisson_ratio + 0.8766)
}

/// The analytic elastic Hertz impact at normal speed `v` (Johnson, Contact Mechanics, §11.4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HertzImpact {
    /// Largest overlap δmax = (15 m* v² / (16 E* √R*))^(2/5), m.
    pub max_overlap: f64,
    /// Peak force 4/3 E* √R* δmax^(3/2), N.
    pub peak_force: f64,
    /// Contact duration 2.9432 δmax / v, s.
    pub duration: f64,
}

/// The undamped Hertz impact of equivalent mass `m*`, radius `R*` and modulus `E*` at speed `v`.
pub fn hertz_impact(eff_mass: f64, eff_radius: f64, e_star: f64, v: f64) -> HertzImpact {
    let max_overlap = libm::pow(
        15.0 * eff_mass * v * v / (16.0 * e_star * libm::sqrt(eff_radius)),
        0.4,
    );
    // duration = 2 δmax/v ∫₀¹ dx / sqrt(1 − x^(5/2)) = 2.9432 δmax / v
    HertzImpact {
        max_overlap,
        peak_force: 4.0 / 3.0 * e_star * libm::sqrt(eff_radius) * libm::pow(max_overlap, 1.5),
        duration: 2.943_2 * max_overlap / v,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rayleigh_step_of_the_benchmark_seed() {
        // d = 8 mm, G = 165 MPa, ν = 0.4, ρ = 1340: π·0.004 = 0.01256637,
        // sqrt(1340/1.65e8) = 2.849794e-3, 0.1631·0.4 + 0.8766 = 0.94184 → 3.80227e-5 s.
        let m = Material::from_shear_modulus(165e6, 0.4, 1340.0).unwrap();
        let t = rayleigh_time_step(0.004, &m);
        assert!((t - 3.80227e-5).abs() < 1e-10, "{t}");
    }
}
