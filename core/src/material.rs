//! Materials and the pair table every contact reads.
//!
//! E* and G* of a pair come from both materials (Hertz, Mindlin); restitution, sliding and rolling
//! friction are properties of the *pair* and come from an explicit table, as in EDEM.

use crate::error::{ParamError, check};

/// Maximum number of materials a world holds (seed, PMMA, steel, copper and room to spare).
pub const MAX_MATERIALS: usize = 8;

/// A bulk material: elastic constants and density, SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Material {
    /// Young's modulus E, Pa.
    pub youngs_modulus: f64,
    /// Poisson ratio ν, in (−1, 0.5).
    pub poisson_ratio: f64,
    /// Density, kg/m³.
    pub density: f64,
}

impl Material {
    /// A checked material from E, ν and density.
    pub fn new(youngs_modulus: f64, poisson_ratio: f64, density: f64) -> Result<Self, ParamError> {
        check(
            "youngs_modulus",
            youngs_modulus,
            youngs_modulus > 0.0,
            "(0, inf) Pa",
        )?;
        check(
            "poisson_ratio",
            poisson_ratio,
            // 0.5 (incompressible) is the high level of the paper's screen (Table 7); the
            // Hertz and Mindlin moduli stay finite there.
            poisson_ratio > -1.0 && poisson_ratio <= 0.5,
            "(-1, 0.5]",
        )?;
        check("density", density, density > 0.0, "(0, inf) kg/m^3")?;
        Ok(Material {
            youngs_modulus,
            poisson_ratio,
            density,
        })
    }

    /// A checked material from the shear modulus G (as the paper and EDEM state it): E = 2G(1+ν).
    pub fn from_shear_modulus(
        shear_modulus: f64,
        poisson_ratio: f64,
        density: f64,
    ) -> Result<Self, ParamError> {
        check(
            "shear_modulus",
            shear_modulus,
            shear_modulus > 0.0,
            "(0, inf) Pa",
        )?;
        Self::new(
            2.0 * shear_modulus * (1.0 + poisson_ratio),
            poisson_ratio,
            density,
        )
    }

    /// Shear modulus G = E / (2(1+ν)) (paper eq. 5).
    pub fn shear_modulus(&self) -> f64 {
        self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))
    }
}

/// What a pair of materials does on contact: restitution and friction coefficients.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Interaction {
    /// Coefficient of restitution e, in (0, 1].
    pub restitution: f64,
    /// Coefficient of static (sliding) friction μs, ≥ 0.
    pub static_friction: f64,
    /// Coefficient of rolling friction μr, ≥ 0 (dimensionless, EDEM convention: torque = μr |Fn| r).
    pub rolling_friction: f64,
}

impl Interaction {
    /// A checked interaction.
    pub fn new(
        restitution: f64,
        static_friction: f64,
        rolling_friction: f64,
    ) -> Result<Self, ParamError> {
        check(
            "restitution",
            restitution,
            restitution > 0.0 && restitution <= 1.0,
            "(0, 1]",
        )?;
        check(
            "static_friction",
            static_friction,
            static_friction >= 0.0,
            "[0, inf)",
        )?;
        check(
            "rolling_friction",
            rolling_friction,
            rolling_friction >= 0.0,
            "[0, inf)",
        )?;
        Ok(Interaction {
            restitution,
            static_friction,
            rolling_friction,
        })
    }
}

/// Everything a contact model needs about a pair, precomputed once per table so that the hot
/// loop does no logarithms or divisions of material constants.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PairParams {
    /// Equivalent Young's modulus E* = [(1−ν₁²)/E₁ + (1−ν₂²)/E₂]⁻¹, Pa.
    pub e_star: f64,
    /// Equivalent shear modulus G* = [(2−ν₁)/G₁ + (2−ν₂)/G₂]⁻¹, Pa.
    pub g_star: f64,
    /// Restitution e.
    pub restitution: f64,
    /// β = ln e / sqrt(ln² e + π²) (≤ 0).
    pub beta: f64,
    /// Dashpot factor −2 sqrt(5/6) β (≥ 0), so that a dashpot is `factor * sqrt(S m*)`.
    pub damping_factor: f64,
    /// √(2 E*), so that √(Sn m*) = √(2E*) √(a m*) with a = √(R* δ) needs one root per contact.
    pub sqrt_2e_star: f64,
    /// √(8 G*), likewise for St.
    pub sqrt_8g_star: f64,
    /// Static friction μs.
    pub static_friction: f64,
    /// Rolling friction μr.
    pub rolling_friction: f64,
}

impl PairParams {
    /// Combine two materials and their interaction.
    pub fn new(a: &Material, b: &Material, inter: &Interaction) -> Self {
        let e_star = 1.0
            / ((1.0 - a.poisson_ratio * a.poisson_ratio) / a.youngs_modulus
                + (1.0 - b.poisson_ratio * b.poisson_ratio) / b.youngs_modulus);
        let g_star = 1.0
            / ((2.0 - a.poisson_ratio) / a.shear_modulus()
                + (2.0 - b.poisson_ratio) / b.shear_modulus());
        let ln_e = libm::log(inter.restitution);
        let beta = ln_e / libm::sqrt(ln_e * ln_e + core::f64::consts::PI * core::f64::consts::PI);
        PairParams {
            e_star,
            g_star,
            restitution: inter.restitution,
            beta,
            damping_factor: -2.0 * libm::sqrt(5.0 / 6.0) * beta,
            sqrt_2e_star: libm::sqrt(2.0 * e_star),
            sqrt_8g_star: libm::sqrt(8.0 * g_star),
            static_friction: inter.static_friction,
            rolling_friction: inter.rolling_friction,
        }
    }
}

/// The materials of a world and the interaction of every pair, with the pair table compiled.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct MaterialTable {
    materials: heapless::Vec<Material, MAX_MATERIALS>,
    interactions: [[Option<Interaction>; MAX_MATERIALS]; MAX_MATERIALS],
    pairs: [[PairParams; MAX_MATERIALS]; MAX_MATERIALS],
}

impl Default for MaterialTable {
    fn default() -> Self {
        Self::new()
    }
}

impl MaterialTable {
    /// An empty table.
    pub const fn new() -> Self {
        MaterialTable {
            materials: heapless::Vec::new(),
            interactions: [[None; MAX_MATERIALS]; MAX_MATERIALS],
            pairs: [[PairParams {
                e_star: 0.0,
                g_star: 0.0,
                restitution: 1.0,
                beta: 0.0,
                damping_factor: 0.0,
                sqrt_2e_star: 0.0,
                sqrt_8g_star: 0.0,
                static_friction: 0.0,
                rolling_friction: 0.0,
            }; MAX_MATERIALS]; MAX_MATERIALS],
        }
    }

    /// Add a material; returns its index. Its self-interaction must be set with [`Self::set_pair`].
    pub fn add(&mut self, m: Material) -> Result<u8, crate::Error> {
        let i = self.materials.len();
        self.materials.push(m).map_err(|_| crate::Error::Capacity {
            what: "materials",
            capacity: MAX_MATERIALS,
        })?;
        Ok(i as u8)
    }

    /// Set the interaction of materials `a` and `b` (symmetric).
    pub fn set_pair(&mut self, a: u8, b: u8, inter: Interaction) -> Result<(), crate::Error> {
        let n = self.materials.len();
        for idx in [a, b] {
            if idx as usize >= n {
                return Err(crate::Error::UnknownMaterial {
                    index: idx as usize,
                    count: n,
                });
            }
        }
        let (a, b) = (a as usize, b as usize);
        self.interactions[a][b] = Some(inter);
        self.interactions[b][a] = Some(inter);
        let p = PairParams::new(&self.materials[a], &self.materials[b], &inter);
        self.pairs[a][b] = p;
        self.pairs[b][a] = p;
        Ok(())
    }

    /// Replace material `i` (e.g. a calibration changing the shear modulus); recompiles its pairs.
    pub fn set_material(&mut self, i: u8, m: Material) -> Result<(), crate::Error> {
        let n = self.materials.len();
        let slot = self
            .materials
            .get_mut(i as usize)
            .ok_or(crate::Error::UnknownMaterial {
                index: i as usize,
                count: n,
            })?;
        *slot = m;
        for j in 0..n {
            if let Some(inter) = self.interactions[i as usize][j] {
                self.set_pair(i, j as u8, inter)?;
            }
        }
        Ok(())
    }

    /// Number of materials.
    pub fn len(&self) -> usize {
        self.materials.len()
    }

    /// True when the table holds no material.
    pub fn is_empty(&self) -> bool {
        self.materials.is_empty()
    }

    /// Material `i`.
    pub fn material(&self, i: u8) -> Option<&Material> {
        self.materials.get(i as usize)
    }

    /// The interaction of a pair, if set.
    pub fn interaction(&self, a: u8, b: u8) -> Option<Interaction> {
        *self.interactions.get(a as usize)?.get(b as usize)?
    }

    /// The compiled parameters of a pair (hot path: no checks beyond the array bounds).
    #[inline(always)]
    pub fn pair(&self, a: u8, b: u8) -> &PairParams {
        &self.pairs[a as usize][b as usize]
    }

    /// Every pair between materials `used` must have an interaction; returns the first missing one.
    pub fn missing_pair(&self) -> Option<(u8, u8)> {
        let n = self.materials.len();
        for a in 0..n {
            for b in a..n {
                if self.interactions[a][b].is_none() {
                    return Some((a as u8, b as u8));
                }
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pair_constants_hand_calculation() {
        // Seed against itself: E = 2 G (1+ν) = 462 MPa, ν = 0.4 → E* = E / (2 (1−ν²)).
        let m = Material::from_shear_modulus(165e6, 0.4, 1340.0).unwrap();
        let p = PairParams::new(&m, &m, &Interaction::new(0.45, 0.55, 0.05).unwrap());
        assert!((p.e_star - 462e6 / (2.0 * 0.84)).abs() < 1e-3);
        assert!((p.g_star - 165e6 / (2.0 * 1.6)).abs() < 1e-3);
        // β for e = 0.45: ln 0.45 = −0.798508, sqrt(0.637614 + 9.869604) = 3.241484 → −0.246340
        assert!((p.beta + 0.246_340).abs() < 1e-6, "{}", p.beta);
        assert!(Interaction::new(0.0, 0.5, 0.0).is_err());
        assert!(
            Material::new(1e6, 0.5, 1000.0).is_ok(),
            "0.5 is Table 7's high level"
        );
        assert!(Material::new(1e6, 0.51, 1000.0).is_err());
        assert!(Material::new(1e6, -1.0, 1000.0).is_err());
    }
}
