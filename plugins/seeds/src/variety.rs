//! Seed varieties as plugins: the [`Variety`] trait and the paper's three tiger nut varieties.
//!
//! A researcher adds soybean or maize by implementing [`Variety`] for a type of their own; nothing
//! in chufa needs editing (see the example in `tests/tests/seeds.rs`).

use chufa_contact::materials::{self, COPPER, PMMA, STEEL};
use chufa_core::{Error, Interaction, Material, MaterialTable};

/// A measured size: mean and standard deviation, mm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SizeStat {
    /// Mean, mm.
    pub mean_mm: f64,
    /// Standard deviation, mm.
    pub sd_mm: f64,
}

/// The three measured dimensions of a variety (paper Table 2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dimensions {
    /// Length L.
    pub length: SizeStat,
    /// Width W (the primary dimension).
    pub width: SizeStat,
    /// Thickness T.
    pub thickness: SizeStat,
}

/// A secondary dimension as a function of the width, X = (W − w0) / (k W³) (paper Table 3), mm.
///
/// These relations are not monotonic: X peaks at W = 1.5 w0 and is negative below w0, so a width
/// drawn from the measured normal distribution can give a non-positive or implausibly small size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Relation {
    /// w0, mm.
    pub w0_mm: f64,
    /// k, 1/mm².
    pub k: f64,
    /// R² the paper reports for the fit.
    pub r_squared: f64,
}

impl Relation {
    /// X(W), mm.
    pub fn eval(&self, width_mm: f64) -> f64 {
        (width_mm - self.w0_mm) / (self.k * width_mm * width_mm * width_mm)
    }
    /// The width at which X peaks, 1.5 w0, mm.
    pub fn peak_width_mm(&self) -> f64 {
        1.5 * self.w0_mm
    }
}

/// A seed dimension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dim {
    /// Length L.
    Length,
    /// Width W.
    Width,
    /// Thickness T.
    Thickness,
}

/// Which dimension lies on which ellipsoid axis in the filling method (paper Section 4.1): the
/// major axis is x, the middle axis z, the minor axis y.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Axes {
    /// Dimension on the major axis (x).
    pub major: Dim,
    /// Dimension on the middle axis (z).
    pub middle: Dim,
    /// Dimension on the minor axis (y).
    pub minor: Dim,
}

/// A contact surface of the paper's experiments.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Surface {
    /// Polymethyl methacrylate.
    Pmma,
    /// Steel.
    Steel,
    /// Copper.
    Copper,
}

impl Surface {
    /// Every surface.
    pub const ALL: [Surface; 3] = [Surface::Pmma, Surface::Steel, Surface::Copper];
    /// Its index in the material tables built by [`material_table`].
    pub fn material(self) -> u8 {
        match self {
            Surface::Pmma => PMMA,
            Surface::Steel => STEEL,
            Surface::Copper => COPPER,
        }
    }
    /// Name as the command line spells it.
    pub fn key(self) -> &'static str {
        match self {
            Surface::Pmma => "pmma",
            Surface::Steel => "steel",
            Surface::Copper => "copper",
        }
    }
}

/// The calibrated simulation parameters of a variety (paper Table 11, Section 5.2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Calibrated {
    /// Shear modulus, Pa.
    pub shear_modulus_pa: f64,
    /// Poisson ratio.
    pub poisson_ratio: f64,
    /// Seed–seed restitution.
    pub restitution: f64,
    /// Seed–seed static friction.
    pub static_friction: f64,
    /// Seed–seed rolling friction.
    pub rolling_friction: f64,
    /// Seed–PMMA restitution, static and rolling friction.
    pub pmma: Interaction,
}

/// A measured direct shear test (paper Table 6): three repeats at 50, 100, 150 and 200 kPa.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShearTest {
    /// Maximum shear strength (at 200 kPa, the highest stress), kPa.
    pub max_shear_strength_kpa: f64,
    /// Fitted internal friction angle, °.
    pub internal_friction_angle_deg: f64,
    /// Fitted cohesion, kPa.
    pub cohesion_kpa: f64,
}

impl ShearTest {
    /// The Mohr–Coulomb line of the measurement at `normal_stress_kpa`, kPa.
    pub fn strength_at_kpa(&self, normal_stress_kpa: f64) -> f64 {
        self.cohesion_kpa
            + normal_stress_kpa * libm::tan(self.internal_friction_angle_deg.to_radians())
    }
}

/// Everything chufa needs to know about a seed variety. Implement it to add a crop.
pub trait Variety: Sync {
    /// Key as the command line spells it (`jinong1`).
    fn key(&self) -> &'static str;
    /// Display name (`Jinong 1`).
    fn name(&self) -> &'static str;
    /// Where the numbers come from.
    fn source(&self) -> &'static str;
    /// Seed density, kg/m³.
    fn density_kg_m3(&self) -> f64;
    /// Moisture content, % (wet basis).
    fn moisture_pct(&self) -> f64;
    /// Measured thousand-seed weight, g.
    fn thousand_seed_weight_g(&self) -> f64;
    /// Measured dimensions.
    fn dimensions(&self) -> Dimensions;
    /// Length and thickness as functions of the width, if the variety has them (Table 3).
    fn relations(&self) -> Option<(Relation, Relation)> {
        None
    }
    /// Young's modulus, Pa.
    fn youngs_modulus_pa(&self) -> f64;
    /// Poisson ratio.
    fn poisson_ratio(&self) -> f64 {
        0.4
    }
    /// Shear modulus G = E / (2 (1 + ν)) (paper eq. 5), Pa.
    fn shear_modulus_pa(&self) -> f64 {
        self.youngs_modulus_pa() / (2.0 * (1.0 + self.poisson_ratio()))
    }
    /// Measured seed–seed restitution.
    fn seed_restitution(&self) -> f64;
    /// Measured seed–surface restitution.
    fn surface_restitution(&self, s: Surface) -> f64;
    /// Measured seed–surface static friction.
    fn surface_friction(&self, s: Surface) -> f64;
    /// Calibrated simulation parameters.
    fn calibrated(&self) -> Calibrated;
    /// Sphere counts of the paper's models for this variety.
    fn paper_sphere_counts(&self) -> &'static [usize];
    /// Axis assignment of the filling method.
    fn axes(&self) -> Axes;
    /// The measured direct shear test, if there is one.
    fn shear_test(&self) -> Option<ShearTest> {
        None
    }
}

/// Which parameter set a material table holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParameterSet {
    /// Measured single-seed values (what free fall, pendulum and incline reproduce).
    Measured,
    /// Calibrated simulation values (the bulk rigs).
    Calibrated,
}

/// The material table of a variety: seed ([`chufa_contact::materials::SEED`]), PMMA, steel and
/// copper with every pair set.
///
/// Measured: the compression-test modulus, seed–seed restitution from Table 4 and the calibrated
/// seed–seed friction (the paper never measured it); seed–surface values from Tables 4 and 5.
/// Rolling friction was not measurable (Section 3): 0.05 (Table 11) throughout. Calibrated:
/// Table 11 (G = 165 MPa, e = 0.45, μs per Section 5.2, μr = 0.05; seed–PMMA e = 0.55, μs = 0.34),
/// seed–steel and seed–copper keep their measured values.
pub fn material_table(v: &dyn Variety, set: ParameterSet) -> Result<MaterialTable, Error> {
    let cal = v.calibrated();
    let seed = match set {
        ParameterSet::Measured => {
            Material::new(v.youngs_modulus_pa(), v.poisson_ratio(), v.density_kg_m3())?
        }
        ParameterSet::Calibrated => Material::from_shear_modulus(
            cal.shear_modulus_pa,
            cal.poisson_ratio,
            v.density_kg_m3(),
        )?,
    };
    let seed_seed = match set {
        ParameterSet::Measured => Interaction::new(
            v.seed_restitution(),
            cal.static_friction,
            cal.rolling_friction,
        )?,
        ParameterSet::Calibrated => {
            Interaction::new(cal.restitution, cal.static_friction, cal.rolling_friction)?
        }
    };
    let mut surfaces = [seed_seed; 3];
    for (k, s) in Surface::ALL.iter().enumerate() {
        surfaces[k] = match (set, s) {
            (ParameterSet::Calibrated, Surface::Pmma) => cal.pmma,
            _ => Interaction::new(
                v.surface_restitution(*s),
                v.surface_friction(*s),
                cal.rolling_friction,
            )?,
        };
    }
    materials::table(seed, seed_seed, surfaces)
}

macro_rules! jinong {
    ($ty:ident, $key:literal, $name:literal, rho: $rho:expr, moisture: $mc:expr, tsw: $tsw:expr,
     dims: [$lm:expr, $ls:expr, $wm:expr, $ws:expr, $tm:expr, $ts:expr],
     rel: [$lw0:expr, $lk:expr, $lr:expr, $tw0:expr, $tk:expr, $tr:expr],
     e: $e:expr, e_seed: $es:expr, e_surf: [$ep:expr, $est:expr, $ec:expr],
     mu_surf: [$mp:expr, $mst:expr, $mc2:expr], mu_seed: $mss:expr,
     counts: $counts:expr, axes: ($ma:ident, $mi:ident, $mn:ident),
     shear: [$tmax:expr, $phi:expr, $coh:expr]) => {
        #[doc = concat!("The tiger nut variety ", $name, " (Xu et al.: Tables 1–5, 11; Section 5.2).")]
        #[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
        pub struct $ty;

        impl Variety for $ty {
            fn key(&self) -> &'static str {
                $key
            }
            fn name(&self) -> &'static str {
                $name
            }
            fn source(&self) -> &'static str {
                "Xu et al., DEM modelling of Cyperus esculentus seeds: density, moisture, thousand-seed weight (Table 1); dimensions (Table 2); width relations (Table 3); Young's modulus (Section 3, compression test); restitution (Table 4); static friction (Table 5); calibrated parameters (Table 11, Section 5.2)"
            }
            fn density_kg_m3(&self) -> f64 {
                $rho
            }
            fn moisture_pct(&self) -> f64 {
                $mc
            }
            fn thousand_seed_weight_g(&self) -> f64 {
                $tsw
            }
            fn dimensions(&self) -> Dimensions {
                Dimensions {
                    length: SizeStat { mean_mm: $lm, sd_mm: $ls },
                    width: SizeStat { mean_mm: $wm, sd_mm: $ws },
                    thickness: SizeStat { mean_mm: $tm, sd_mm: $ts },
                }
            }
            fn relations(&self) -> Option<(Relation, Relation)> {
                Some((
                    Relation { w0_mm: $lw0, k: $lk, r_squared: $lr },
                    Relation { w0_mm: $tw0, k: $tk, r_squared: $tr },
                ))
            }
            fn youngs_modulus_pa(&self) -> f64 {
                $e
            }
            fn seed_restitution(&self) -> f64 {
                $es
            }
            fn surface_restitution(&self, s: Surface) -> f64 {
                match s {
                    Surface::Pmma => $ep,
                    Surface::Steel => $est,
                    Surface::Copper => $ec,
                }
            }
            fn surface_friction(&self, s: Surface) -> f64 {
                match s {
                    Surface::Pmma => $mp,
                    Surface::Steel => $mst,
                    Surface::Copper => $mc2,
                }
            }
            fn calibrated(&self) -> Calibrated {
                Calibrated {
                    shear_modulus_pa: 165e6,
                    poisson_ratio: 0.4,
                    restitution: 0.45,
                    static_friction: $mss,
                    rolling_friction: 0.05,
                    pmma: Interaction { restitution: 0.55, static_friction: 0.34, rolling_friction: 0.05 },
                }
            }
            fn paper_sphere_counts(&self) -> &'static [usize] {
                &$counts
            }
            fn axes(&self) -> Axes {
                Axes { major: Dim::$ma, middle: Dim::$mi, minor: Dim::$mn }
            }
            fn shear_test(&self) -> Option<ShearTest> {
                Some(ShearTest {
                    max_shear_strength_kpa: $tmax,
                    internal_friction_angle_deg: $phi,
                    cohesion_kpa: $coh,
                })
            }
        }
    };
}

jinong!(Jinong1, "jinong1", "Jinong 1", rho: 1340.0, moisture: 28.8, tsw: 427.0,
    dims: [9.63, 0.54, 9.11, 1.19, 7.94, 1.43],
    rel: [5.9814, 0.0004, 0.9516, 5.984, 0.0005, 0.892],
    e: 3.53e7, e_seed: 0.28, e_surf: [0.41, 0.65, 0.58],
    mu_surf: [0.42, 0.40, 0.41], mu_seed: 0.55,
    counts: [7, 9, 11], axes: (Length, Width, Thickness),
    shear: [118.23, 27.03, 14.11]);

jinong!(Jinong2, "jinong2", "Jinong 2", rho: 1270.0, moisture: 28.4, tsw: 406.0,
    dims: [8.02, 0.62, 13.70, 1.71, 5.80, 0.65],
    rel: [9.3913, 0.0002, 0.9334, 9.4943, 0.0003, 0.8844],
    e: 5.55e7, e_seed: 0.34, e_surf: [0.42, 0.75, 0.64],
    mu_surf: [0.40, 0.39, 0.39], mu_seed: 0.35,
    counts: [9, 11, 13], axes: (Width, Length, Thickness),
    shear: [136.67, 31.43, 6.88]);

jinong!(Jinong3, "jinong3", "Jinong 3", rho: 1190.0, moisture: 35.8, tsw: 809.0,
    dims: [11.86, 1.37, 11.45, 1.56, 9.49, 1.56],
    rel: [7.9676, 0.0002, 0.893, 8.1707, 0.0002, 0.8217],
    e: 1.46e8, e_seed: 0.50, e_surf: [0.55, 0.79, 0.68],
    mu_surf: [0.34, 0.35, 0.38], mu_seed: 0.35,
    counts: [7, 9, 11], axes: (Width, Length, Thickness),
    shear: [105.76, 25.83, 14.49]);

/// The built-in varieties.
pub static BUILTIN: [&dyn Variety; 3] = [&Jinong1, &Jinong2, &Jinong3];

/// A built-in variety by key.
pub fn by_key(key: &str) -> Option<&'static dyn Variety> {
    BUILTIN.iter().copied().find(|v| v.key() == key)
}
