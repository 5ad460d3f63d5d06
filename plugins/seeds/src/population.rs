//! Size populations: width is the primary dimension, drawn from its measured normal distribution;
//! length and thickness follow from one of three generators. Samplers are immutable and built by
//! checked constructors, in the manner of `rand_distr`.
//!
//! - [`Generator::Relations`]: the paper's Table 3, X = (W − w0)/(k W³). These relations peak at
//!   W = 1.5 w0 and turn negative below w0, so draws with any dimension below 10 % of its measured
//!   mean are rejected and redrawn (and counted: about 0.6 % of draws for Jinong 1, 2 % for
//!   Jinong 3). They also miss Table 2: with 10,000 draws Jinong 1's length is 9.79 ± 0.97 mm against
//!   the measured 9.63 ± 0.54 (1.8x the sd) and its thickness 7.83 ± 0.78 against 7.94 ± 1.43;
//!   Jinong 2's thickness is 5.12 mm against 5.80 (−12 %), Jinong 3's length 10.83 against 11.86
//!   (−9 %). `chufa population --generator relations` prints these.
//! - [`Generator::Measured`] (default): a normal distribution with Table 2's means and sds. Table 2
//!   holds no covariances and Table 3's R² belong to non-monotonic fits, not to linear correlations;
//!   linearised at the mean width those fits imply correlations of −0.22 / −0.06 (Jinong 1),
//!   0.30 / 0.27 (Jinong 2) and 0.33 / 0.47 (Jinong 3) for length / thickness with width. The
//!   default is therefore independent dimensions; [`Population::with_correlations`] sets others
//!   (and [`Population::relation_correlations`] computes the implied ones).
//! - [`Generator::Volume`]: EDEM's "normal distribution in terms of volume": the mean seed scaled
//!   per particle by s = (V/V̄)^(1/3) with V/V̄ ~ N(1, cv), cv = √(cv_L² + cv_W² + cv_T²) (first-order
//!   propagation of independent dimensions).

use crate::variety::{Dimensions, Variety};
use chufa_core::ParamError;
use rand_core::Rng;
use rand_distr::{Distribution, StandardNormal};

/// One seed's size, mm.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SeedSize {
    /// Length L, mm.
    pub length_mm: f64,
    /// Width W, mm.
    pub width_mm: f64,
    /// Thickness T, mm.
    pub thickness_mm: f64,
}

impl SeedSize {
    /// Volume of the ellipsoid with these full axes, π/6 L W T, mm³.
    pub fn ellipsoid_volume_mm3(&self) -> f64 {
        core::f64::consts::PI / 6.0 * self.length_mm * self.width_mm * self.thickness_mm
    }
}

/// How length and thickness follow from the width.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Generator {
    /// Table 3 relations (rejecting implausible draws).
    Relations,
    /// Measured means and sds, correlated normal (default).
    Measured,
    /// One template scaled per particle, normal in volume.
    Volume,
}

impl Generator {
    /// Name as the command line spells it.
    pub fn key(self) -> &'static str {
        match self {
            Generator::Relations => "relations",
            Generator::Measured => "measured",
            Generator::Volume => "volume",
        }
    }
}

/// Coefficient of variation of the seed volume of `dims`: the three sds propagated as
/// independent (what the volume generator and the poured bulk samples draw with).
pub fn volume_cv(dims: &Dimensions) -> f64 {
    let cv = |s: crate::variety::SizeStat| s.sd_mm / s.mean_mm;
    libm::sqrt(
        cv(dims.length) * cv(dims.length)
            + cv(dims.width) * cv(dims.width)
            + cv(dims.thickness) * cv(dims.thickness),
    )
}

/// Draws below this fraction of the measured mean in any dimension are rejected.
pub const REJECT_BELOW_FRACTION: f64 = 0.1;

/// A size population of one variety.
#[derive(Clone, Copy, Debug)]
pub struct Population {
    dims: Dimensions,
    generator: Generator,
    relations: Option<(crate::variety::Relation, crate::variety::Relation)>,
    rho_lw: f64,
    rho_tw: f64,
    cv_volume: f64,
}

impl Population {
    /// A population of `v` with `generator`. The relations generator needs a variety that has them.
    pub fn new(v: &dyn Variety, generator: Generator) -> Result<Self, ParamError> {
        let dims = v.dimensions();
        for (field, s) in [
            ("length", dims.length),
            ("width", dims.width),
            ("thickness", dims.thickness),
        ] {
            if !(s.mean_mm > 0.0 && s.sd_mm >= 0.0 && s.mean_mm.is_finite() && s.sd_mm.is_finite())
            {
                return Err(ParamError {
                    field,
                    value: s.mean_mm,
                    range: "mean > 0 mm, sd >= 0 mm",
                });
            }
        }
        let relations = v.relations();
        if generator == Generator::Relations && relations.is_none() {
            return Err(ParamError {
                field: "generator",
                value: f64::NAN,
                range: "relations needs a variety with width relations (Table 3)",
            });
        }
        let cv_volume = volume_cv(&dims);
        Ok(Population {
            dims,
            generator,
            relations,
            rho_lw: 0.0,
            rho_tw: 0.0,
            cv_volume,
        })
    }

    /// Set the correlations of length and of thickness with width (measured generator).
    pub fn with_correlations(
        mut self,
        length_width: f64,
        thickness_width: f64,
    ) -> Result<Self, ParamError> {
        for (field, r) in [
            ("length_width_correlation", length_width),
            ("thickness_width_correlation", thickness_width),
        ] {
            if !(r > -1.0 && r < 1.0) {
                return Err(ParamError {
                    field,
                    value: r,
                    range: "(-1, 1)",
                });
            }
        }
        self.rho_lw = length_width;
        self.rho_tw = thickness_width;
        Ok(self)
    }

    /// The correlations Table 3's relations imply at the mean width: slope × σ_W / σ_X, clamped to
    /// (−0.99, 0.99). `None` without relations.
    pub fn relation_correlations(v: &dyn Variety) -> Option<(f64, f64)> {
        let (rl, rt) = v.relations()?;
        let d = v.dimensions();
        let w = d.width.mean_mm;
        let slope = |r: crate::variety::Relation| (3.0 * r.w0_mm - 2.0 * w) / (r.k * w * w * w * w);
        let c = |r, sd: f64| (slope(r) * d.width.sd_mm / sd).clamp(-0.99, 0.99);
        Some((c(rl, d.length.sd_mm), c(rt, d.thickness.sd_mm)))
    }

    /// The generator.
    pub fn generator(&self) -> Generator {
        self.generator
    }

    fn plausible(&self, s: &SeedSize) -> bool {
        let f = REJECT_BELOW_FRACTION;
        s.length_mm > f * self.dims.length.mean_mm
            && s.width_mm > f * self.dims.width.mean_mm
            && s.thickness_mm > f * self.dims.thickness.mean_mm
            && s.length_mm.is_finite()
            && s.thickness_mm.is_finite()
    }

    fn draw<R: Rng + ?Sized>(&self, rng: &mut R) -> SeedSize {
        let z = |rng: &mut R| -> f64 { StandardNormal.sample(rng) };
        let d = &self.dims;
        match self.generator {
            Generator::Relations => {
                let w = d.width.mean_mm + d.width.sd_mm * z(rng);
                let (rl, rt) = self.relations.expect("checked in new");
                SeedSize {
                    length_mm: rl.eval(w),
                    width_mm: w,
                    thickness_mm: rt.eval(w),
                }
            }
            Generator::Measured => {
                let z0 = z(rng);
                let z1 = z(rng);
                let z2 = z(rng);
                let corr = |rho: f64, zi: f64| rho * z0 + libm::sqrt(1.0 - rho * rho) * zi;
                SeedSize {
                    length_mm: d.length.mean_mm + d.length.sd_mm * corr(self.rho_lw, z1),
                    width_mm: d.width.mean_mm + d.width.sd_mm * z0,
                    thickness_mm: d.thickness.mean_mm + d.thickness.sd_mm * corr(self.rho_tw, z2),
                }
            }
            Generator::Volume => {
                let v = 1.0 + self.cv_volume * z(rng);
                let s = libm::cbrt(v.max(0.0));
                SeedSize {
                    length_mm: d.length.mean_mm * s,
                    width_mm: d.width.mean_mm * s,
                    thickness_mm: d.thickness.mean_mm * s,
                }
            }
        }
    }

    /// One seed, and how many implausible draws were rejected to get it. Gives up after 10,000
    /// rejections in a row and returns the mean seed (a population where that happens is broken,
    /// and the rejection count says so).
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> (SeedSize, u32) {
        let mut rejected = 0;
        while rejected < 10_000 {
            let s = self.draw(rng);
            if self.plausible(&s) {
                return (s, rejected);
            }
            rejected += 1;
        }
        let d = &self.dims;
        (
            SeedSize {
                length_mm: d.length.mean_mm,
                width_mm: d.width.mean_mm,
                thickness_mm: d.thickness.mean_mm,
            },
            rejected,
        )
    }
}

/// How a seed's mass follows from its size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MassModel {
    /// ρ × the ellipsoid of the three dimensions (the paper's intent).
    Ellipsoid,
    /// ρ × the ellipsoid × a shape factor f = TSW / (1000 ρ π/6 L̄ W̄ T̄) that reproduces the measured
    /// thousand-seed weight with the mean dimensions (Jinong 1: 0.874, Jinong 2: 0.958,
    /// Jinong 3: 1.008). Real seeds are not full ellipsoids; Jinong 1's data disagree with
    /// themselves by 14 % otherwise.
    MatchMeasured,
}

impl MassModel {
    /// Volume factor of `v` under this model.
    pub fn shape_factor(self, v: &dyn Variety) -> f64 {
        match self {
            MassModel::Ellipsoid => 1.0,
            MassModel::MatchMeasured => {
                let d = v.dimensions();
                let mean = SeedSize {
                    length_mm: d.length.mean_mm,
                    width_mm: d.width.mean_mm,
                    thickness_mm: d.thickness.mean_mm,
                };
                v.thousand_seed_weight_g()
                    / (1000.0 * v.density_kg_m3() * 1e-6 * mean.ellipsoid_volume_mm3())
            }
        }
    }

    /// Mass of one seed, g.
    pub fn mass_g(self, v: &dyn Variety, s: &SeedSize) -> f64 {
        v.density_kg_m3() * 1e-6 * s.ellipsoid_volume_mm3() * self.shape_factor(v)
    }
}

/// Running statistics of a drawn population.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Summary {
    /// Seeds drawn.
    pub count: u64,
    /// Implausible draws rejected.
    pub rejected: u64,
    /// Means, mm.
    pub mean: SeedSize,
    /// Standard deviations (n − 1), mm.
    pub sd: SeedSize,
    /// 1000 × mean seed mass, g.
    pub thousand_seed_weight_g: f64,
}

/// Draw `count` seeds and summarise them (no storage: Welford's running moments).
pub fn summarize<R: Rng + ?Sized>(
    v: &dyn Variety,
    pop: &Population,
    mass: MassModel,
    count: u64,
    rng: &mut R,
) -> Summary {
    let mut m = [0.0f64; 3];
    let mut s2 = [0.0f64; 3];
    let mut mass_sum = 0.0;
    let mut rejected = 0u64;
    for n in 1..=count {
        let (s, r) = pop.sample(rng);
        rejected += r as u64;
        mass_sum += mass.mass_g(v, &s);
        for (k, x) in [s.length_mm, s.width_mm, s.thickness_mm]
            .into_iter()
            .enumerate()
        {
            let d = x - m[k];
            m[k] += d / n as f64;
            s2[k] += d * (x - m[k]);
        }
    }
    let sd = |k: usize| {
        if count > 1 {
            libm::sqrt(s2[k] / (count - 1) as f64)
        } else {
            0.0
        }
    };
    Summary {
        count,
        rejected,
        mean: SeedSize {
            length_mm: m[0],
            width_mm: m[1],
            thickness_mm: m[2],
        },
        sd: SeedSize {
            length_mm: sd(0),
            width_mm: sd(1),
            thickness_mm: sd(2),
        },
        thousand_seed_weight_g: if count > 0 {
            1000.0 * mass_sum / count as f64
        } else {
            0.0
        },
    }
}
