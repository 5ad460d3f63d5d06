//! Surface materials of the paper's rigs and the table builder seed varieties use.
//!
//! Material indices in the tables built here: [`SEED`], [`PMMA`], [`STEEL`], [`COPPER`]. Seed data
//! (per variety) live in `chufa-seeds`.
//!
//! PMMA is Table 11's (G = 1197 MPa, ν = 0.32, 1190 kg/m³). The paper gives no elastic constants for
//! steel and copper: the handbook values used here (steel E = 210 GPa, ν = 0.30, 7850 kg/m³; copper
//! E = 117 GPa, ν = 0.34, 8960 kg/m³) only matter through E*, which the soft seed dominates (E*
//! changes by < 0.1 % between them).

use chufa_core::{Error, Interaction, Material, MaterialTable};

/// Index of the seed material in the tables built here.
pub const SEED: u8 = 0;
/// Index of polymethyl methacrylate.
pub const PMMA: u8 = 1;
/// Index of steel.
pub const STEEL: u8 = 2;
/// Index of copper.
pub const COPPER: u8 = 3;

/// PMMA, Table 11.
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

/// A table of a seed material and the three surfaces: `seed_seed` for seed pairs and
/// `surfaces[k]` for seed against PMMA, steel and copper (in that order). Surface–surface pairs
/// never touch (walls do not collide) but are set for completeness.
pub fn table(
    seed: Material,
    seed_seed: Interaction,
    surfaces: [Interaction; 3],
) -> Result<MaterialTable, Error> {
    let mut t = MaterialTable::new();
    t.add(seed)?;
    t.add(pmma())?;
    t.add(steel())?;
    t.add(copper())?;
    t.set_pair(SEED, SEED, seed_seed)?;
    for (k, s) in [PMMA, STEEL, COPPER].into_iter().enumerate() {
        t.set_pair(SEED, s, surfaces[k])?;
    }
    let inert = Interaction::new(0.5, 0.3, 0.0)?;
    for a in [PMMA, STEEL, COPPER] {
        for b in [PMMA, STEEL, COPPER] {
            if a <= b {
                t.set_pair(a, b, inert)?;
            }
        }
    }
    Ok(t)
}
