//! The paper's materials and pair values (Xu et al., tiger nut DEM), SI units.
//!
//! Material indices in the tables built here: [`SEED`], [`PMMA`], [`STEEL`], [`COPPER`].
//!
//! Sources: seed Young's moduli from the compression test (Section 3: 35.3, 55.5 and 146 MPa),
//! Poisson ratio 0.4 (assumed by the paper, ASAE S368.4), densities from Table 1, restitution from
//! Table 4, static friction from Table 5; the calibrated simulation set from Table 11 and
//! Section 5.2. The paper gives no elastic constants for steel and copper: the handbook values
//! used here (steel E = 210 GPa, ν = 0.30, 7850 kg/m³; copper E = 117 GPa, ν = 0.34, 8960 kg/m³)
//! only matter through E*, which the soft seed dominates (E* changes by < 0.1 %). The paper gives no
//! measured rolling friction (Section 3 says it could not be measured); the measured set uses
//! Table 11's 0.05 for every pair.

use chufa_core::{Error, Interaction, Material, MaterialTable};

/// Index of the seed material in the tables built here.
pub const SEED: u8 = 0;
/// Index of polymethyl methacrylate.
pub const PMMA: u8 = 1;
/// Index of steel.
pub const STEEL: u8 = 2;
/// Index of copper.
pub const COPPER: u8 = 3;

/// The three tiger nut varieties of the paper.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variety {
    /// Jinong 1.
    Jinong1,
    /// Jinong 2.
    Jinong2,
    /// Jinong 3.
    Jinong3,
}

/// Which parameter set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParameterSet {
    /// Measured single-seed values (Tables 1, 4, 5 and the compression test): what the free-fall,
    /// pendulum and incline experiments measured.
    Measured,
    /// The calibrated simulation parameters of Table 11 (bulk rigs).
    Calibrated,
}

/// Density, Table 1, kg/m³.
pub fn seed_density(v: Variety) -> f64 {
    match v {
        Variety::Jinong1 => 1340.0,
        Variety::Jinong2 => 1270.0,
        Variety::Jinong3 => 1190.0,
    }
}

/// Young's modulus from the compression test (Section 3), Pa.
pub fn seed_youngs_modulus(v: Variety) -> f64 {
    match v {
        Variety::Jinong1 => 3.53e7,
        Variety::Jinong2 => 5.55e7,
        Variety::Jinong3 => 1.46e8,
    }
}

/// The seed as a material. Measured: E from the compression test, ν = 0.4. Calibrated (Table 11):
/// G = 165 MPa, ν = 0.4 (E = 462 MPa).
pub fn seed(v: Variety, set: ParameterSet) -> Material {
    let rho = seed_density(v);
    let m = match set {
        ParameterSet::Measured => Material::new(seed_youngs_modulus(v), 0.4, rho),
        ParameterSet::Calibrated => Material::from_shear_modulus(165e6, 0.4, rho),
    };
    m.expect("paper values are in range")
}

/// PMMA, Table 11: G = 1197 MPa, ν = 0.32, 1190 kg/m³.
pub fn pmma() -> Material {
    Material::from_shear_modulus(1197e6, 0.32, 1190.0).expect("in range")
}

/// Structural steel (handbook).
pub fn steel() -> Material {
    Material::new(210e9, 0.30, 7850.0).expect("in range")
}

/// Copper (handbook).
pub fn copper() -> Material {
    Material::new(117e9, 0.34, 8960.0).expect("in range")
}

/// Seed–seed restitution, Table 4.
pub fn seed_seed_restitution(v: Variety) -> f64 {
    match v {
        Variety::Jinong1 => 0.28,
        Variety::Jinong2 => 0.34,
        Variety::Jinong3 => 0.50,
    }
}

/// Seed–surface restitution, Table 4 (`surface` one of [`PMMA`], [`STEEL`], [`COPPER`]).
pub fn seed_surface_restitution(v: Variety, surface: u8) -> Option<f64> {
    let row = match v {
        Variety::Jinong1 => [0.41, 0.65, 0.58],
        Variety::Jinong2 => [0.42, 0.75, 0.64],
        Variety::Jinong3 => [0.55, 0.79, 0.68],
    };
    surface_index(surface).map(|k| row[k])
}

/// Seed–surface static friction, Table 5.
pub fn seed_surface_friction(v: Variety, surface: u8) -> Option<f64> {
    let row = match v {
        Variety::Jinong1 => [0.42, 0.40, 0.41],
        Variety::Jinong2 => [0.40, 0.39, 0.39],
        Variety::Jinong3 => [0.34, 0.35, 0.38],
    };
    surface_index(surface).map(|k| row[k])
}

fn surface_index(surface: u8) -> Option<usize> {
    match surface {
        PMMA => Some(0),
        STEEL => Some(1),
        COPPER => Some(2),
        _ => None,
    }
}

/// Calibrated seed–seed static friction (Section 5.2): 0.55 for Jinong 1, 0.35 for Jinong 2 and 3.
pub fn calibrated_seed_friction(v: Variety) -> f64 {
    match v {
        Variety::Jinong1 => 0.55,
        Variety::Jinong2 | Variety::Jinong3 => 0.35,
    }
}

/// The material table of a variety: seed, PMMA, steel, copper, with every pair set.
///
/// Measured: seed–seed e from Table 4 and μs = the calibrated value (the seed–seed friction was
/// never measured); seed–surface e and μs from Tables 4 and 5. Calibrated: seed–seed e = 0.45,
/// μs per Section 5.2, μr = 0.05; seed–PMMA e = 0.55, μs = 0.34, μr = 0.05 (Table 11); seed–steel
/// and seed–copper keep their measured values. Surface–surface pairs never touch (walls do not
/// collide) but are set for completeness.
pub fn table(v: Variety, set: ParameterSet) -> Result<MaterialTable, Error> {
    let mut t = MaterialTable::new();
    t.add(seed(v, set))?;
    t.add(pmma())?;
    t.add(steel())?;
    t.add(copper())?;
    let mu_r = 0.05;
    let ss = match set {
        ParameterSet::Measured => {
            Interaction::new(seed_seed_restitution(v), calibrated_seed_friction(v), mu_r)?
        }
        ParameterSet::Calibrated => Interaction::new(0.45, calibrated_seed_friction(v), mu_r)?,
    };
    t.set_pair(SEED, SEED, ss)?;
    for s in [PMMA, STEEL, COPPER] {
        let measured = Interaction::new(
            seed_surface_restitution(v, s).unwrap_or(0.5),
            seed_surface_friction(v, s).unwrap_or(0.4),
            mu_r,
        )?;
        let inter = match (set, s) {
            (ParameterSet::Calibrated, PMMA) => Interaction::new(0.55, 0.34, mu_r)?,
            _ => measured,
        };
        t.set_pair(SEED, s, inter)?;
    }
    for a in [PMMA, STEEL, COPPER] {
        for b in [PMMA, STEEL, COPPER] {
            if a <= b {
                t.set_pair(a, b, Interaction::new(0.5, 0.3, 0.0)?)?;
            }
        }
    }
    Ok(t)
}
