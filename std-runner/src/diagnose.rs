//! `chufa diagnose`, `chufa improve` and `chufa synth`: which physical effect is the model
//! missing?
//!
//! A diagnosis holds the model against measurements ([`crate::compare`]) and, for each
//! candidate, fits the candidate's parameters to the residuals by simulation:
//!
//! 1. one probe simulation per parameter gives the response of every measured row (a finite
//!    difference; every point runs the same seeds, so packing noise cancels from the difference
//!    — common random numbers);
//! 2. a bounded weighted least-squares step on that linear response;
//! 3. a line search along the step, by simulation: the first point at the full step (not
//!    simulated again when a one-parameter probe lies within 5 % of it), then up
//!    to `refine` points where the piecewise-linear interpolation of the simulated rows puts the
//!    χ² minimum (responses that saturate, such as a pile's angle against rolling friction, are
//!    far from linear); a first point worse than the base is followed back towards the base
//!    only while the linearised gain exceeds the noise of a χ² difference (`Ctx::chi2_var`);
//! 4. the best simulated point is the fit (one parameter: the minimum of a quadratic surrogate
//!    through every simulated point, spanned by simulations at 0.6 and 1.4 times that minimum,
//!    then simulated): its χ² is a simulated one, never an extrapolation, and `--apply` writes
//!    exactly that point, so `chufa compare` of the new model reruns nothing.
//!
//! Re-tuning the parameters the model already has (seed–seed friction, and every effect the
//! model has switched on, such as its rolling friction or cohesion; not a measured property such
//! as the size spread) is always a candidate. An effect is reported missing only if it beats
//! re-tuning in a likelihood-ratio (Δχ²) test at 5 %: the measurement sds are known, so
//! χ²_retune − χ²_retune+effect follows χ²(p) with p the effect's parameters when the effect is
//! absent; χ²_effect (the effect alone, re-tuned parameters at base) bounds χ²_retune+effect
//! from above, so χ²_retune − χ²_effect > χ²₀.₉₅(p) is a sufficient, conservative test. A model
//! whose χ² already lies below χ²₀.₉₅(rows) agrees within the measurement uncertainty and
//! the verdict is `none` without fitting anything.
//!
//! When the rows span several varieties every parameter is fitted per variety (`VARIETY/KEY` in
//! the model file); one probe still serves all varieties, since a variety's parameter moves only
//! its own rows.

use crate::compare::{self, Measurement, Model, Prediction};
use crate::validate::{Series, xy_svg};
use serde_json::{Value, json};
use statrs::distribution::{ChiSquared, ContinuousCDF};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// An effect the diagnosis can offer: rig parameters tied to one value, its bounds and the
/// probe value used when the model has the effect switched off.
#[derive(Clone, Copy, Debug)]
pub struct EffectDef {
    /// Name (`--effects`, the JSON `name`, the verdict).
    pub name: &'static str,
    /// The physics, one line.
    pub doc: &'static str,
    /// Rig parameters that take the effect's value (tied).
    pub keys: &'static [&'static str],
    /// Lower bound of the fit.
    pub lo: f64,
    /// Upper bound of the fit.
    pub hi: f64,
    /// The probe value from an absent effect.
    pub probe: f64,
    /// How the model's value decides whether it is a candidate.
    pub presence: Presence,
}

/// When an effect is a candidate, and whether re-tuning moves it when it is present.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Presence {
    /// Absent at 0 (offered), present otherwise (re-tuned): cohesion, adhesion, rolling
    /// resistance.
    ZeroIsAbsent,
    /// Absent at 0 (offered, e.g. monodisperse seeds), present otherwise but a measured
    /// property, so never re-tuned: the size spread.
    Measured,
    /// Always offered, from the model's value, never re-tuned: the seed–wall friction fitted
    /// apart from the seed–seed friction.
    Separate,
}

/// The continuous effects `diagnose` offers. An effect is absent from a model when all its
/// parameters are 0 for every variety of the data (as EDEM reads a cohesion energy of 0).
pub const EFFECTS: &[EffectDef] = &[
    EffectDef {
        name: "adhesion",
        doc: "seed-seed adhesion of constant pull-off 3/2 pi Gamma R* while in contact, J/m2",
        keys: &["seed_seed.adhesion_j_m2"],
        lo: 0.0,
        hi: 5000.0,
        probe: 300.0,
        presence: Presence::ZeroIsAbsent,
    },
    EffectDef {
        name: "cohesion",
        doc: "seed-seed linear cohesion k pi R* delta (EDEM style), J/m3",
        keys: &["seed_seed.cohesion_j_m3"],
        lo: 0.0,
        hi: 1e8,
        probe: 1e6,
        presence: Presence::ZeroIsAbsent,
    },
    EffectDef {
        name: "jkr",
        doc: "seed-seed JKR adhesion (EDEM's Hertz-Mindlin with JKR, surface energy gamma; pull-off 3 pi gamma R*), J/m2",
        keys: &["seed_seed.jkr_surface_energy_j_m2"],
        lo: 0.0,
        // Γ = 2γ up to 2000 J/m²: the zero-load contact of 9 mm seeds (E* ≈ 275 MPa) is then
        // some 10 % of R* deep, the edge of small-strain contact mechanics.
        hi: 1000.0,
        probe: 150.0,
        presence: Presence::ZeroIsAbsent,
    },
    EffectDef {
        name: "rolling_resistance",
        doc: "constant directional torque rolling friction (EDEM type A), seed-seed and seed-wall tied",
        keys: &["seed_seed.rolling_friction", "seed_box.rolling_friction"],
        lo: 0.0,
        hi: 0.5,
        probe: 0.05,
        presence: Presence::ZeroIsAbsent,
    },
    EffectDef {
        name: "epsd_rolling",
        doc: "elastic-plastic spring-dashpot rolling resistance (Ai et al. 2011 type C) beside the constant torque, seed-seed and seed-wall tied",
        keys: &[
            "seed_seed.epsd_rolling_friction",
            "seed_box.epsd_rolling_friction",
        ],
        lo: 0.0,
        hi: 0.5,
        probe: 0.05,
        presence: Presence::ZeroIsAbsent,
    },
    EffectDef {
        name: "liquid_bridge",
        doc: "water bridges at every contact (capillary force, Willett et al. 2000; the volume sets the reach, the contact force 2 pi R gamma is fixed), seed-seed and seed-wall tied, nL",
        keys: &["seed_seed.bridge_volume_nl", "seed_box.bridge_volume_nl"],
        lo: 0.0,
        hi: 1000.0,
        probe: 20.0,
        presence: Presence::ZeroIsAbsent,
    },
    EffectDef {
        name: "moisture_bridges",
        doc: "water bridges from the seeds' moisture: the fraction of their water on their skins, shared among 6 bridges a seed, so that rows at a higher moisture_pct hold larger bridges (offered instead of liquid_bridge when the rows vary moisture_pct)",
        keys: &["surface_water_fraction"],
        lo: 0.0,
        // 0.025 of Jinong 1's water makes the liquid_bridge candidate's largest bridges
        // (1000 nL), the probe its probe (20 nL).
        hi: 0.025,
        probe: 5e-4,
        presence: Presence::ZeroIsAbsent,
    },
    EffectDef {
        name: "size_spread",
        doc: "seed volume spread as a multiple of the measured one (Table 2), offered for monodisperse models",
        keys: &["size_spread"],
        lo: 0.0,
        hi: 1.5,
        probe: 1.0,
        presence: Presence::Measured,
    },
    EffectDef {
        name: "wall_friction",
        doc: "seed-wall static friction fitted apart from the seed-seed friction",
        keys: &["seed_box.static_friction"],
        lo: 0.0,
        hi: 1.5,
        probe: 0.1,
        presence: Presence::Separate,
    },
];

/// The built-in effects and those the running binary's plugins add ([`crate::App`]).
pub fn all_effects() -> Vec<EffectDef> {
    static PLUGINS: std::sync::OnceLock<Vec<EffectDef>> = std::sync::OnceLock::new();
    let plugins = PLUGINS.get_or_init(|| {
        crate::plugin::registered()
            .iter()
            .map(|e| {
                let p = e.parameter();
                EffectDef {
                    name: e.name(),
                    doc: e.doc(),
                    keys: Box::leak(vec![p.key].into_boxed_slice()),
                    lo: 0.0,
                    hi: p.max,
                    probe: p.probe,
                    presence: Presence::ZeroIsAbsent,
                }
            })
            .collect()
    });
    EFFECTS.iter().chain(plugins).copied().collect()
}

/// The bridge candidate a diagnosis leaves out, the other being the one it considers: bridges
/// from the moisture (`moisture_bridges`) when the rows vary `moisture_pct` or the model has its
/// bridges so, unless the model sets bridge volumes by hand (a run refuses both ways at once);
/// bridges of one volume (`liquid_bridge`) otherwise, since at one moisture the two fits are the
/// same.
fn skipped_bridges(
    rows_vary_moisture: bool,
    fraction_set: bool,
    volumes_set: bool,
) -> &'static str {
    if (rows_vary_moisture || fraction_set) && !volumes_set {
        "liquid_bridge"
    } else {
        "moisture_bridges"
    }
}

/// The discrete candidate: more filling spheres (the next count of the paper's models).
pub const SHAPE_RESOLUTION: &str = "shape_resolution";

/// The re-tuning candidate's name.
pub const RETUNE: &str = "retune";

/// Parameters the model always has and re-tuning moves (key, lower, upper bound).
const ALWAYS_RETUNED: &[(&str, f64, f64)] = &[("seed_seed.static_friction", 0.0, 1.5)];

/// `chufa diagnose`.
#[derive(clap::Args, Clone)]
pub struct DiagnoseArgs {
    /// The measurements (CSV, as `chufa compare` reads them).
    pub measurements: PathBuf,
    /// The model (TOML); default: the paper's calibrated model.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Candidate effects, comma-separated (default: every absent effect and shape_resolution).
    #[arg(long, value_delimiter = ',')]
    pub effects: Vec<String>,
    /// Parameters re-tuning moves, comma-separated (default: seed_seed.static_friction and the
    /// parameters of the effects the model has).
    #[arg(long, value_delimiter = ',')]
    pub retune: Vec<String>,
    /// Line-search simulations after the first full step.
    #[arg(long, default_value_t = 3)]
    pub refine: usize,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Write the model with the verdict's effect enabled and fitted (or, with the verdict
    /// `none`, re-tuned if that helps significantly) to this TOML file.
    #[arg(long, value_name = "NEW.toml")]
    pub apply: Option<PathBuf>,
    /// Campaign store for the simulations (shared with `chufa compare`).
    #[arg(long, default_value = "target/compare-store")]
    pub store: PathBuf,
    /// Simulations at a time.
    #[arg(long, default_value_t = 2,
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=256))]
    pub jobs: usize,
}

/// One fitted parameter.
#[derive(Clone, Debug)]
struct Param {
    /// `KEY` or `VARIETY/KEY` of the first tied key (how results name it).
    label: String,
    /// The variety the parameter applies to ("" for all).
    variety: String,
    /// Tied rig keys.
    keys: Vec<String>,
    lo: f64,
    hi: f64,
    base: f64,
}

impl Param {
    fn step(&self, probe: f64) -> f64 {
        let s = if self.base == 0.0 {
            probe
        } else {
            0.3 * self.base.abs()
        };
        if self.base + s <= self.hi {
            s
        } else {
            -s.min(self.base - self.lo)
        }
    }
}

/// A fitted candidate.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Candidate {
    /// Effect name, `retune` or `shape_resolution`.
    pub name: String,
    /// `effect`, `retune` or `shape`.
    pub kind: String,
    /// Fitted parameter values.
    pub fitted: BTreeMap<String, f64>,
    /// Half-width of the 95 % interval of each fitted parameter: for one parameter the larger
    /// side of the χ² profile interval (Δχ² ≤ 3.84), for several 1.96 standard errors.
    pub uncertainty: BTreeMap<String, f64>,
    /// χ² at the fit (simulated), weighted by the base model's standard errors.
    pub chi2: f64,
    /// Fraction of the model's χ² the fit removes.
    pub explained_fraction: f64,
    /// Fitted parameters.
    pub dof: usize,
    /// χ²_retune − χ² (positive: better than re-tuning).
    pub gain_over_retune: f64,
    /// χ²₀.₉₅(dof), the margin an effect must beat re-tuning by.
    pub critical: f64,
    /// Beats re-tuning significantly (effects only).
    pub significant: bool,
    /// Parameter points simulated for this candidate.
    pub points: usize,
    /// Every point this candidate's fit simulated: its parameter values and χ².
    pub simulated: Vec<Value>,
    /// The model at the fit.
    #[serde(skip)]
    pub model: Model,
}

/// A whole diagnosis.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Diagnosis {
    /// Measured rows.
    pub rows: usize,
    /// χ² of the model as it is (weights: measured and predicted standard errors), as
    /// `chufa compare` computes it. Every candidate's χ² keeps these weights.
    pub chi2: f64,
    /// RMSE of (predicted − measured)/sd, as `chufa compare`.
    pub rmse: f64,
    /// χ²₀.₉₅(rows): below it the model agrees within the measurement uncertainty.
    pub agreement_limit: f64,
    /// The model agrees: nothing was fitted.
    pub agrees: bool,
    /// Candidates, best (largest explained fraction) first.
    pub candidates: Vec<Candidate>,
    /// The missing effect, or `none`.
    pub verdict: String,
    /// Other significant effects whose χ² lies within χ²₀.₉₅(1) of the verdict's: the data
    /// cannot tell them from it (constant-torque and EPSD rolling resistance in a pile, say).
    pub rivals: Vec<String>,
    /// Why the verdict.
    pub reason: String,
    /// The test the verdict rests on.
    pub test: String,
    /// Effects the model already has (not offered): those in `retuned` and measured ones kept
    /// as they are (the size spread).
    pub present: Vec<String>,
    /// The effects of `present` whose parameters re-tuning moves (with `--retune`, those it names
    /// a key of).
    pub retuned: Vec<String>,
    /// Sample outputs that no row measures or pins and that the applied model (`--apply`)
    /// moves beyond their noise: a fit that changes the sample may be fitting the sample
    /// rather than the physics.
    pub unmeasured_shifts: Vec<Shift>,
    /// Simulated parameter points (each: every condition × replicates; cached runs count).
    pub points: usize,
    /// Wall time of this call, s.
    pub wall_time_s: f64,
}

/// Rig outputs that describe the sample a rig made (its filling) rather than what the
/// experiment reads: cohesion that pours the shear box a third lighter lowers the shear
/// strength without adding any (README, "On the paper's Table 6").
const SAMPLE_OUTPUTS: &[(&str, &str)] = &[("direct-shear", "sample_mass_g")];

/// A shift beyond this many standard errors of the difference is reported: three, since
/// both sds come from a few seeds and a report should be rare by chance.
const SHIFT_Z: f64 = 3.0;

/// An unmeasured sample output that the applied model moves (see
/// [`Diagnosis::unmeasured_shifts`]).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Shift {
    /// Rig.
    pub rig: String,
    /// Variety key.
    pub variety: String,
    /// Output key.
    pub quantity: String,
    /// The row's conditions.
    pub conditions: BTreeMap<String, f64>,
    /// The base model's mean.
    pub base: f64,
    /// The base model's sd over its replicates.
    pub base_sd: f64,
    /// The applied model's mean.
    pub applied: f64,
    /// The applied model's sd over its replicates.
    pub applied_sd: f64,
    /// (applied − base) over the standard error of the difference.
    pub z: f64,
}

/// One row per condition of `meas` at which a [`SAMPLE_OUTPUTS`] quantity is neither
/// measured nor pinned (a condition column of that name): the rows to predict it at.
fn sample_rows(meas: &[Measurement]) -> Vec<Measurement> {
    let mut out: Vec<Measurement> = Vec::new();
    for m in meas {
        for &(rig, q) in SAMPLE_OUTPUTS {
            let same = |r: &Measurement| {
                r.rig == m.rig
                    && r.variety == m.variety
                    && r.spheres == m.spheres
                    && r.conditions == m.conditions
            };
            if m.rig != rig
                || m.conditions.contains_key(q)
                || meas.iter().any(|r| same(r) && r.quantity == q)
                || out.iter().any(|r| same(r) && r.quantity == q)
            {
                continue;
            }
            out.push(Measurement {
                quantity: q.into(),
                mean: 0.0,
                sd: 1.0,
                n: 1.0,
                ..m.clone()
            });
        }
    }
    out
}

/// The rows of `rows` whose prediction moves from `base` to `applied` by more than
/// [`SHIFT_Z`] standard errors (rows of fewer than two replicates a side are skipped).
fn shifts(rows: &[Measurement], base: &[Prediction], applied: &[Prediction]) -> Vec<Shift> {
    rows.iter()
        .zip(base.iter().zip(applied))
        .filter(|(_, (b, a))| b.k >= 2 && a.k >= 2)
        .filter_map(|(m, (b, a))| {
            let se = (b.sd * b.sd / b.k as f64 + a.sd * a.sd / a.k as f64).sqrt();
            let z = (a.mean - b.mean) / se;
            (z.abs() > SHIFT_Z).then(|| Shift {
                rig: m.rig.clone(),
                variety: m.variety.clone(),
                quantity: m.quantity.clone(),
                conditions: m.conditions.clone(),
                base: b.mean,
                base_sd: b.sd,
                applied: a.mean,
                applied_sd: a.sd,
                z,
            })
        })
        .collect()
}

struct Ctx<'a> {
    meas: &'a [Measurement],
    store: &'a Path,
    jobs: usize,
    w: Vec<f64>,
    points: usize,
}

impl Ctx<'_> {
    fn predict(&mut self, m: &Model) -> Result<Vec<Prediction>, String> {
        self.points += 1;
        compare::predict(self.meas, m, self.store, self.jobs)
    }

    /// Σ w (predicted − measured)², with each row's weight `w` taken from the base point's
    /// standard errors and kept for every candidate; at the base it is the χ² of
    /// `chufa compare`. A point where some row has no prediction is no fit (∞).
    ///
    /// The weights are not the point's own: a candidate that only makes the replicates
    /// scatter (a cohesion that leaves the 9-sphere shear samples poured half as heavy,
    /// predicted sds of 15–65 kPa) would otherwise lower χ² without moving a mean
    /// towards the measurements, and won the diagnosis of Table 6's Jinong 1 that way.
    fn chi2(&self, p: &[Prediction]) -> f64 {
        if p.iter().any(|p| p.k == 0 || !p.mean.is_finite()) {
            return f64::INFINITY;
        }
        self.meas
            .iter()
            .zip(p)
            .zip(&self.w)
            .map(|((m, p), w)| w * (p.mean - m.mean).powi(2))
            .sum()
    }

    /// Variance of a point's χ² from its predictions' own noise (the replicates' standard
    /// errors), to first and second order: each row's z = √w (mean − measured) moves by a
    /// normal error of variance f = w sd²/k, so z² has variance 4 z² f + 2 f².
    fn chi2_var(&self, p: &[Prediction]) -> f64 {
        self.meas
            .iter()
            .zip(p)
            .zip(&self.w)
            .map(|((m, p), w)| {
                let f = w * p.sd * p.sd / p.k.max(1) as f64;
                let z2 = w * (p.mean - m.mean).powi(2);
                4.0 * z2 * f + 2.0 * f * f
            })
            .sum()
    }

    /// χ² at `t` of the rows interpolated between simulated points `line` (t, index in
    /// `sims`): means piecewise linear in t, weights as [`Ctx::chi2`]'s.
    fn chi2_interp(&self, sims: &[Sim], line: &[(f64, usize)], t: f64) -> f64 {
        self.meas
            .iter()
            .zip(&self.w)
            .enumerate()
            .map(|(i, (m, w))| {
                let mean: Vec<(f64, f64)> =
                    line.iter().map(|&(t, s)| (t, sims[s].1[i].mean)).collect();
                w * (interp(&mean, t) - m.mean).powi(2)
            })
            .sum()
    }
}

/// A candidate's fit.
struct Fit {
    x: Vec<f64>,
    chi2: f64,
    unc: Vec<f64>,
    points: usize,
    trace: Vec<Value>,
}

/// A simulated parameter point: values, predictions, χ².
type Sim = (Vec<f64>, Vec<Prediction>, f64);

fn model_at(base: &Model, params: &[Param], x: &[f64]) -> Model {
    let mut m = base.clone();
    for (p, v) in params.iter().zip(x) {
        for k in &p.keys {
            let key = if p.variety.is_empty() {
                k.clone()
            } else {
                format!("{}/{k}", p.variety)
            };
            // A plain key the model's `[effects.*]` section holds stays there (a key set in
            // both places is refused when the model is read).
            if !p.variety.is_empty() || !m.effects.set(&key, *v) {
                m.parameters.insert(key, *v);
            }
        }
    }
    m
}

/// Minimise Σ w (r − J Δ)² over Δ with lo ≤ b + Δ ≤ hi: normal equations on the free
/// parameters, the ones that leave their bounds pinned there, repeated.
fn bounded_lsq(j: &[Vec<f64>], w: &[f64], r: &[f64], lo: &[f64], hi: &[f64]) -> Vec<f64> {
    let p = lo.len();
    let mut fixed: Vec<Option<f64>> = vec![None; p];
    let mut d = vec![0.0; p];
    for _ in 0..=p {
        let free: Vec<usize> = (0..p).filter(|&k| fixed[k].is_none()).collect();
        let resid: Vec<f64> = (0..r.len())
            .map(|i| {
                r[i] - (0..p)
                    .filter_map(|k| fixed[k].map(|v| j[i][k] * v))
                    .sum::<f64>()
            })
            .collect();
        let n = free.len();
        let mut a = vec![vec![0.0; n + 1]; n];
        for (x, &kx) in free.iter().enumerate() {
            for (y, &ky) in free.iter().enumerate() {
                a[x][y] = (0..r.len()).map(|i| w[i] * j[i][kx] * j[i][ky]).sum();
            }
            a[x][n] = (0..r.len()).map(|i| w[i] * j[i][kx] * resid[i]).sum();
        }
        let sol = solve(a).unwrap_or_else(|| vec![0.0; n]);
        for k in 0..p {
            d[k] = fixed[k].unwrap_or(0.0);
        }
        for (x, &k) in free.iter().enumerate() {
            d[k] = sol[x];
        }
        let mut moved = false;
        for k in 0..p {
            if fixed[k].is_none() && (d[k] < lo[k] || d[k] > hi[k]) {
                fixed[k] = Some(d[k].clamp(lo[k], hi[k]));
                moved = true;
            }
        }
        if !moved {
            break;
        }
    }
    (0..p).map(|k| d[k].clamp(lo[k], hi[k])).collect()
}

/// Gaussian elimination with partial pivoting on an augmented n × (n+1) matrix.
fn solve(mut a: Vec<Vec<f64>>) -> Option<Vec<f64>> {
    let n = a.len();
    for c in 0..n {
        let piv = (c..n).max_by(|&x, &y| a[x][c].abs().total_cmp(&a[y][c].abs()))?;
        if a[piv][c].abs() < 1e-300 {
            return None;
        }
        a.swap(c, piv);
        let pivot = a[c].clone();
        for (r, row) in a.iter_mut().enumerate() {
            if r != c {
                let f = row[c] / pivot[c];
                for (x, p) in row.iter_mut().zip(&pivot).skip(c) {
                    *x -= f * p;
                }
            }
        }
    }
    Some((0..n).map(|i| a[i][n] / a[i][i]).collect())
}

/// Piecewise-linear interpolation (linear extrapolation past the ends) of `pts` (t sorted).
fn interp(pts: &[(f64, f64)], t: f64) -> f64 {
    if pts.len() == 1 {
        return pts[0].1;
    }
    let k = pts
        .windows(2)
        .position(|s| t <= s[1].0)
        .unwrap_or(pts.len() - 2);
    let (a, b) = (pts[k], pts[k + 1]);
    a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0)
}

/// A one-parameter candidate's surrogate: each row's prediction as a least-squares quadratic
/// (a line with fewer than four distinct points) in x through the simulated points, and the
/// resulting χ²(x) with [`Ctx::chi2`]'s weights. Returns the
/// distinct x simulated (sorted) and χ²(x).
fn surrogate<'s>(ctx: &'s Ctx<'_>, sims: &'s [Sim]) -> (Vec<f64>, impl Fn(f64) -> f64 + 's) {
    let ok: Vec<&Sim> = sims.iter().filter(|s| s.2.is_finite()).collect();
    let mut xs: Vec<f64> = ok.iter().map(|s| s.0[0]).collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    let deg = if xs.len() >= 4 {
        2
    } else {
        xs.len().saturating_sub(1).min(1)
    };
    // Centre and scale x so the normal equations stay well conditioned.
    let (c, h) = (
        0.5 * (xs[0] + xs[xs.len() - 1]),
        (0.5 * (xs[xs.len() - 1] - xs[0])).max(f64::MIN_POSITIVE),
    );
    let coefs: Vec<Vec<f64>> = (0..ctx.meas.len())
        .map(|i| {
            let mut a = vec![vec![0.0; deg + 2]; deg + 1];
            for s in &ok {
                let u = (s.0[0] - c) / h;
                let y = s.1[i].mean;
                for (r, row) in a.iter_mut().enumerate() {
                    for (q, x) in row.iter_mut().take(deg + 1).enumerate() {
                        *x += u.powi((r + q) as i32);
                    }
                    row[deg + 1] += y * u.powi(r as i32);
                }
            }
            solve(a).unwrap_or_else(|| vec![ok[0].1[i].mean])
        })
        .collect();
    let curve = move |x: f64| {
        let u = (x - c) / h;
        coefs
            .iter()
            .zip(&ctx.w)
            .zip(ctx.meas)
            .map(|((k, w), m)| {
                let y: f64 = k
                    .iter()
                    .enumerate()
                    .map(|(r, a)| a * u.powi(r as i32))
                    .sum();
                w * (y - m.mean).powi(2)
            })
            .sum::<f64>()
    };
    (xs, curve)
}

/// Where a one-parameter surrogate puts its minimum.
#[derive(Clone, Copy, Debug)]
struct SurrogateMin {
    /// The minimum's parameter value.
    x: f64,
    /// Half-width of its Δχ² ≤ 3.84 interval.
    half: f64,
    /// Distance within which a simulated point counts as the minimum.
    tol: f64,
    /// The surrogate's χ² there.
    chi2: f64,
}

/// The surrogate's minimum over the simulated range, extended by half its width upwards
/// within the bounds.
fn surrogate_min(ctx: &Ctx<'_>, sims: &[Sim], p: &Param) -> SurrogateMin {
    let (xs, curve) = surrogate(ctx, sims);
    let (xlo, xhi) = (
        xs.first().copied().unwrap_or(p.lo),
        xs.last().copied().unwrap_or(p.hi),
    );
    let (g0, g1) = (p.lo.max(xlo), p.hi.min(xhi + 0.5 * (xhi - xlo)));
    let grid: Vec<(f64, f64)> = (0..=600)
        .map(|g| {
            let x = g0 + (g1 - g0) * g as f64 / 600.0;
            (x, curve(x))
        })
        .collect();
    let (x, chi2) = grid
        .iter()
        .copied()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap_or((p.base, f64::INFINITY));
    let inside: Vec<f64> = grid
        .iter()
        .filter(|g| g.1 <= chi2 + crit(1))
        .map(|g| g.0)
        .collect();
    let half = match (inside.first(), inside.last()) {
        (Some(a), Some(z)) => (x - a).abs().max((z - x).abs()),
        _ => f64::INFINITY,
    };
    SurrogateMin {
        x,
        half,
        tol: 0.01 * (g1 - g0).abs().max(f64::MIN_POSITIVE),
        chi2,
    }
}

/// Simulate the points at 0.6 and 1.4 times `centre` that no simulated point lies within 15 %
/// of `centre` of; whether any was missing.
fn span(
    ctx: &mut Ctx<'_>,
    sims: &mut Vec<Sim>,
    p: &Param,
    centre: f64,
    simulate: &mut impl FnMut(&mut Ctx<'_>, &[f64]) -> Result<Vec<Prediction>, String>,
) -> Result<bool, String> {
    let mut added = false;
    for f in [0.6, 1.4] {
        let x = (centre * f).clamp(p.lo, p.hi);
        if centre != 0.0
            && !sims
                .iter()
                .any(|s| (s.0[0] - x).abs() < 0.15 * centre.abs())
        {
            let pr = simulate(ctx, &[x])?;
            let c = ctx.chi2(&pr);
            sims.push((vec![x], pr, c));
            added = true;
        }
    }
    Ok(added)
}

/// A one-parameter fit's surrogate minimum after spanning it ([`span`]) around `centre`, then
/// around the surrogate's minimum likewise, up to [`RESPAN`] times or until no point is
/// missing, while the surrogate promises a χ² more than χ²₀.₉₅(1) below the base's `chi0` (a
/// smaller gain could not make the candidate significant, so simulations would not change the
/// verdict). `simulate` runs a parameter point.
fn respan(
    ctx: &mut Ctx<'_>,
    sims: &mut Vec<Sim>,
    p: &Param,
    chi0: f64,
    centre: f64,
    mut simulate: impl FnMut(&mut Ctx<'_>, &[f64]) -> Result<Vec<Prediction>, String>,
) -> Result<SurrogateMin, String> {
    span(ctx, sims, p, centre, &mut simulate)?;
    let mut found = surrogate_min(ctx, sims, p);
    for _ in 0..RESPAN {
        if chi0 - found.chi2 <= crit(1) || !span(ctx, sims, p, found.x, &mut simulate)? {
            break;
        }
        found = surrogate_min(ctx, sims, p);
    }
    Ok(found)
}

/// Re-spans of a one-parameter surrogate around its own minimum (each at most two points).
const RESPAN: usize = 2;

/// The next t of a line search, or `None` when it has converged. The minimum must be
/// bracketed by simulated points: a best point at the far end of the line doubles t (the
/// linear step undershoots a response that flattens), one at the start halves the first
/// step; a bracketed one takes the minimum of the interpolated χ² between its neighbours, or
/// the middle of the wider neighbouring gap when that minimum is a point already simulated.
///
/// Halving is given up when the whole line promises no gain the simulations could resolve:
/// the probes' linearisation puts the line's best at `lin_gain` below the base's χ², and when
/// that is no more than the standard deviation of the difference between the base's χ² and the
/// first point's (their replicates' noise, [`Ctx::chi2_var`]), a point nearer the base, whose
/// packings diverge from the base's as much as the first point's did, cannot show a gain
/// either (measured on the adhesion set: re-tuning's three halvings all came out worse than the
/// base, 76.6 to 114.2 against 71.3, while its linear gain was within the noise).
fn next_t(
    sims: &[Sim],
    line: &[(f64, usize)],
    ctx: &Ctx<'_>,
    t_max: f64,
    lin_gain: f64,
) -> Option<f64> {
    let usable: Vec<(f64, usize)> = line
        .iter()
        .copied()
        .filter(|&(_, s)| sims[s].2.is_finite())
        .collect();
    let k =
        (0..usable.len()).min_by(|&a, &b| sims[usable[a].1].2.total_cmp(&sims[usable[b].1].2))?;
    let tb = usable[k].0;
    let fresh = |t: f64| (!simulated_near(line, t)).then_some(t);
    if k + 1 == usable.len() {
        return if tb < t_max {
            fresh((2.0 * tb).min(t_max))
        } else {
            None
        };
    }
    if k == 0 {
        let (b, first) = (&sims[usable[0].1].1, &sims[usable[1].1].1);
        let noise = (ctx.chi2_var(b) + ctx.chi2_var(first)).sqrt();
        if lin_gain <= noise {
            return None;
        }
        return fresh(0.5 * usable[1].0);
    }
    let (l, r) = (usable[k - 1].0, usable[k + 1].0);
    let mut best = (f64::INFINITY, tb);
    for g in 0..=200 {
        let t = l + (r - l) * g as f64 / 200.0;
        let c = ctx.chi2_interp(sims, &usable, t);
        if c < best.0 {
            best = (c, t);
        }
    }
    fresh(best.1).or_else(|| {
        let t = if tb - l > r - tb {
            0.5 * (l + tb)
        } else {
            0.5 * (tb + r)
        };
        fresh(t)
    })
}

/// Whether a point of `line` lies within 5 % of `t` (of 0.05 near the base): simulating `t`
/// would repeat it.
fn simulated_near(line: &[(f64, usize)], t: f64) -> bool {
    let tol = 0.05 * t.abs().max(0.05);
    line.iter().any(|&(u, _)| (u - t).abs() < tol)
}

/// The line search of a fit along `b + t d` from the points of `line` (t, index in `sims`):
/// the full step first, then up to `refine` points from [`next_t`]. A step that a point of
/// `line` already stands within 5 % of is not simulated again: a one-parameter candidate's
/// probe lies on the line, and a least-squares step that lands on it (adhesion 300 → 301.5
/// J/m² on the adhesion set) would only repeat its packings. `simulate` runs the point at `t`
/// and returns its parameter values with the predictions.
fn line_search(
    ctx: &mut Ctx<'_>,
    sims: &mut Vec<Sim>,
    line: &mut Vec<(f64, usize)>,
    t_max: f64,
    lin_gain: f64,
    refine: usize,
    mut simulate: impl FnMut(&mut Ctx<'_>, f64) -> Result<(Vec<f64>, Vec<Prediction>), String>,
) -> Result<(), String> {
    line.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut next = Some(1.0f64.min(t_max));
    for _ in 0..=refine {
        let Some(t) = next else { break };
        if !simulated_near(line, t) {
            let (x, pr) = simulate(ctx, t)?;
            let c = ctx.chi2(&pr);
            sims.push((x, pr, c));
            line.push((t, sims.len() - 1));
            line.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
        next = next_t(sims, line, ctx, t_max, lin_gain);
    }
    Ok(())
}

fn crit(dof: usize) -> f64 {
    ChiSquared::new(dof.max(1) as f64)
        .map(|c| c.inverse_cdf(0.95))
        .unwrap_or(f64::INFINITY)
}

/// Fit one continuous candidate; see the module docs for the steps.
fn fit(
    ctx: &mut Ctx<'_>,
    base_model: &Model,
    p0: &[Prediction],
    chi0: f64,
    params: &[Param],
    probes: &[f64],
    refine: usize,
) -> Result<Fit, String> {
    let start = ctx.points;
    let b: Vec<f64> = params.iter().map(|p| p.base).collect();
    let n = ctx.meas.len();
    let mut sims: Vec<Sim> = vec![(b.clone(), p0.to_vec(), chi0)];
    let mut jac = vec![vec![0.0; params.len()]; n];
    // One probe per key: a variety's copy of a parameter moves only that variety's rows, so the
    // copies are stepped together and told apart by row.
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for (k, p) in params.iter().enumerate() {
        match groups.iter_mut().find(|g| params[g[0]].keys == p.keys) {
            Some(g) => g.push(k),
            None => groups.push(vec![k]),
        }
    }
    for g in &groups {
        let mut x = b.clone();
        for &k in g {
            let p = &params[k];
            x[k] = (p.base + p.step(probes[k])).clamp(p.lo, p.hi);
        }
        let pr = ctx.predict(&model_at(base_model, params, &x))?;
        for &k in g {
            let h = x[k] - b[k];
            for i in 0..n {
                let mine = params[k].variety.is_empty() || params[k].variety == ctx.meas[i].variety;
                jac[i][k] = if mine && h != 0.0 && pr[i].k > 0 && p0[i].k > 0 {
                    (pr[i].mean - p0[i].mean) / h
                } else {
                    0.0
                };
            }
        }
        let c = ctx.chi2(&pr);
        sims.push((x, pr, c));
    }
    let r: Vec<f64> = (0..n).map(|i| ctx.meas[i].mean - p0[i].mean).collect();
    let lo: Vec<f64> = params.iter().map(|p| p.lo - p.base).collect();
    let hi: Vec<f64> = params.iter().map(|p| p.hi - p.base).collect();
    let d = bounded_lsq(&jac, &ctx.w, &r, &lo, &hi);
    let len = d.iter().map(|x| x * x).sum::<f64>().sqrt();
    let mut line: Vec<(f64, usize)> = vec![(0.0, 0)];
    if len > 0.0 {
        // t along b + t d; the probes of a one-parameter candidate lie on the line too.
        let t_max = (0..d.len())
            .map(|k| {
                if d[k] > 0.0 {
                    hi[k] / d[k]
                } else if d[k] < 0.0 {
                    lo[k] / d[k]
                } else {
                    f64::INFINITY
                }
            })
            .fold(4.0f64, f64::min);
        if params.len() == 1 {
            line.push(((sims[1].0[0] - b[0]) / d[0], 1));
        }
        // The linearised χ² along the line, Σ w (r − t J d)², at its best t in [0, t_max].
        let jd: Vec<f64> = jac
            .iter()
            .map(|row| row.iter().zip(&d).map(|(j, x)| j * x).sum())
            .collect();
        let lin = |t: f64| -> f64 { (0..n).map(|i| ctx.w[i] * (r[i] - t * jd[i]).powi(2)).sum() };
        let (num, den) = (0..n).fold((0.0, 0.0), |(a, b), i| {
            (a + ctx.w[i] * r[i] * jd[i], b + ctx.w[i] * jd[i] * jd[i])
        });
        let t_lin = if den > 0.0 {
            (num / den).clamp(0.0, t_max)
        } else {
            0.0
        };
        let lin_gain = lin(0.0) - lin(t_lin);
        line_search(
            ctx,
            &mut sims,
            &mut line,
            t_max,
            lin_gain,
            refine,
            |c, t| {
                let x: Vec<f64> = (0..b.len())
                    .map(|k| (b[k] + t * d[k]).clamp(params[k].lo, params[k].hi))
                    .collect();
                let pr = c.predict(&model_at(base_model, params, &x))?;
                Ok((x, pr))
            },
        )?;
    }
    let mut bi = (0..sims.len())
        .min_by(|&a, &b| sims[a].2.total_cmp(&sims[b].2))
        .unwrap_or(0);
    // One parameter: the simulated rows scatter from point to point (the packings diverge
    // however common the seeds), so the fit is the minimum of a smooth surrogate — each row's
    // prediction a quadratic in x fitted through every simulated point — and the 95 % interval
    // is that surrogate's Δχ² ≤ 3.84 profile; the minimum is then simulated, and its χ² is the
    // one reported (unless it is worse than the base's: then the base, below). (The smallest
    // χ² among noisy points would be biased low and its interval far too narrow.) Several parameters: the best simulated point and the probe
    // Jacobian's Fisher information — biased towards re-tuning, which makes the test harder
    // for an effect to pass.
    let unc: Vec<f64> = if params.len() == 1 {
        // Span the surrogate over ±40 % of the best point, so its slope is measured over more
        // than the point-to-point scatter; then over ±40 % of the surrogate's own minimum, up to
        // `RESPAN` times while it promises a significant gain, so the minimum is not an
        // extrapolation from points clustered on one side of it (a hidden seed–wall μs of 0.8:
        // the points clustered at 0.27–0.62 around a noisy best point, 0.442, and the
        // quadratic's minimum stayed at 0.558 ± 0.057).
        let centre = sims[bi].0[0];
        let SurrogateMin {
            x: xstar,
            half,
            tol,
            ..
        } = respan(ctx, &mut sims, &params[0], chi0, centre, |c, x| {
            c.predict(&model_at(base_model, params, x))
        })?;
        match (0..sims.len()).find(|&s| (sims[s].0[0] - xstar).abs() <= tol) {
            Some(s) => bi = s,
            None => {
                let x = vec![xstar];
                let pr = ctx.predict(&model_at(base_model, params, &x))?;
                let c = ctx.chi2(&pr);
                sims.push((x, pr, c));
                bi = sims.len() - 1;
            }
        }
        // A surrogate drawn through a probe far out on a steep response can put its minimum
        // where the simulation is worse than the base itself (equivalent spheres, Table 6's
        // Jinong 1: cohesion 175,000 J/m3 simulated at chi2 133.9 against the base's 17.0). The
        // candidate is then fitted where it stands, at the base, rather than reported with a
        // negative explained fraction, and without an interval (the surrogate's was drawn
        // around the misleading minimum).
        if sims[bi].2 > chi0 {
            return Ok(Fit {
                x: sims[0].0.clone(),
                chi2: chi0,
                unc: vec![f64::INFINITY],
                points: ctx.points - start,
                trace: trace_of(params, &sims),
            });
        }
        vec![half]
    } else {
        let p = params.len();
        let mut a = vec![vec![0.0; p]; p];
        for x in 0..p {
            for y in 0..p {
                a[x][y] = (0..n).map(|i| ctx.w[i] * jac[i][x] * jac[i][y]).sum();
            }
        }
        (0..p)
            .map(|k| {
                let mut aug: Vec<Vec<f64>> = a.clone();
                for (x, row) in aug.iter_mut().enumerate() {
                    row.push(if x == k { 1.0 } else { 0.0 });
                }
                solve(aug).map_or(f64::INFINITY, |col| 1.96 * col[k].max(0.0).sqrt())
            })
            .collect()
    };
    let (xb, _, cb) = sims[bi].clone();
    Ok(Fit {
        x: xb,
        chi2: cb,
        unc,
        points: ctx.points - start,
        trace: trace_of(params, &sims),
    })
}

/// Every simulated point of a fit with its χ² (the JSON `trace`).
fn trace_of(params: &[Param], sims: &[Sim]) -> Vec<Value> {
    sims.iter()
        .map(|(x, _, c)| {
            let v: BTreeMap<&str, f64> = params
                .iter()
                .zip(x)
                .map(|(p, v)| (p.label.as_str(), *v))
                .collect();
            json!({"at": v, "chi2": c})
        })
        .collect()
}

fn varieties(meas: &[Measurement]) -> Vec<String> {
    let mut v: Vec<String> = meas.iter().map(|m| m.variety.clone()).collect();
    v.sort();
    v.dedup();
    v
}

/// The parameter keys every rig of the rows takes (as `chufa rigs RIG --json` lists them).
fn common_keys(meas: &[Measurement]) -> Result<Vec<String>, String> {
    let mut rigs: Vec<&str> = meas.iter().map(|m| m.rig.as_str()).collect();
    rigs.sort_unstable();
    rigs.dedup();
    let mut keys: Option<Vec<String>> = None;
    for r in rigs {
        let k = crate::doe_cli::rig_info(r)?.keys();
        keys = Some(match keys {
            None => k,
            Some(prev) => prev.into_iter().filter(|x| k.contains(x)).collect(),
        });
    }
    Ok(keys.unwrap_or_default())
}

/// The value `key` has for `variety` in `model` (the file's, else the rig's resolved default).
fn base_value(
    meas: &[Measurement],
    model: &Model,
    store: &Path,
    variety: &str,
    key: &str,
) -> Result<f64, String> {
    if let Some(x) = model.parameters.get(&format!("{variety}/{key}")) {
        return Ok(*x);
    }
    if let Some(x) = model.parameters.get(key) {
        return Ok(*x);
    }
    if let Some((_, _, x)) = model.effects.pairs().into_iter().find(|p| p.1 == key) {
        return Ok(x);
    }
    for m in meas.iter().filter(|m| m.variety == variety) {
        if let Some(v) = compare::resolved(m, model, store, key)? {
            return v
                .as_f64()
                .ok_or_else(|| format!("{key} is not a number: {v}"));
        }
    }
    Err(format!(
        "{key}: no run of {variety} finished, so its value is unknown"
    ))
}

fn params_for(
    meas: &[Measurement],
    model: &Model,
    store: &Path,
    keys: &[String],
    lo: f64,
    hi: f64,
) -> Result<Vec<Param>, String> {
    let vs = varieties(meas);
    let mut out = Vec::new();
    for v in &vs {
        let base = base_value(meas, model, store, v, &keys[0])?;
        let variety = if vs.len() > 1 {
            v.clone()
        } else {
            String::new()
        };
        let label = if variety.is_empty() {
            keys[0].clone()
        } else {
            format!("{variety}/{}", keys[0])
        };
        out.push(Param {
            label,
            variety,
            keys: keys.to_vec(),
            lo,
            hi,
            base: base.clamp(lo, hi),
        });
    }
    Ok(out)
}

/// Run a diagnosis.
///
/// # Errors
///
/// Bad measurements, model or candidate names (the valid ones listed), a refused case.
pub fn diagnose(
    meas: &[Measurement],
    model: &Model,
    a: &DiagnoseArgs,
) -> Result<Diagnosis, String> {
    let t0 = std::time::Instant::now();
    let reps = model.replicates.unwrap_or(3);
    if reps < 2 {
        return Err(format!(
            "replicates = {reps}: at least 2 seeds per condition are needed for the predicted sd"
        ));
    }
    let effects = all_effects();
    let valid: Vec<&str> = effects
        .iter()
        .map(|e| e.name)
        .chain([SHAPE_RESOLUTION])
        .collect();
    for e in &a.effects {
        if !valid.contains(&e.as_str()) {
            return Err(format!(
                "--effects: {e:?} is not an effect (valid: {})",
                valid.join(", ")
            ));
        }
    }
    // Checked before the first simulation: a misspelt key would otherwise surface only after
    // the base runs, or never when the model already agrees.
    let mut rigs: Vec<&str> = meas.iter().map(|m| m.rig.as_str()).collect();
    rigs.sort_unstable();
    rigs.dedup();
    for rig in rigs {
        let keys = crate::doe_cli::rig_info(rig)?.keys();
        if let Some(k) = a.retune.iter().find(|k| !keys.contains(k)) {
            return Err(format!(
                "--retune: {k:?} is not a parameter of {rig} ({})",
                crate::doe_cli::closest_and_valid(k, &keys)
            ));
        }
    }
    let mut ctx = Ctx {
        meas,
        store: &a.store,
        jobs: a.jobs,
        w: Vec::new(),
        points: 0,
    };
    let p0 = ctx.predict(model)?;
    if p0.iter().any(|p| p.k == 0) {
        return Err(
            "the model has no prediction for some rows (every simulation of them failed): \
             see `chufa compare` for which"
                .into(),
        );
    }
    // Weights from the base standard errors, kept for every candidate so that χ² values compare.
    ctx.w = meas
        .iter()
        .zip(&p0)
        .map(|(m, p)| 1.0 / (m.sd * m.sd / m.n + p.sd * p.sd / p.k as f64))
        .collect();
    let chi0 = ctx.chi2(&p0);
    let cmp = compare::comparison(meas, &p0);
    let limit = crit(meas.len());
    let test = format!(
        "likelihood ratio at 5 %: an effect of p parameters is missing if chi2(retune) - chi2(effect) > chi2_0.95(p); \
         the model agrees if chi2 <= chi2_0.95(rows) = {limit:.2}"
    );
    let mut d = Diagnosis {
        rows: meas.len(),
        chi2: chi0,
        rmse: cmp.rmse,
        agreement_limit: limit,
        agrees: chi0 <= limit,
        candidates: Vec::new(),
        verdict: "none".into(),
        rivals: Vec::new(),
        reason: String::new(),
        test,
        present: Vec::new(),
        retuned: Vec::new(),
        unmeasured_shifts: Vec::new(),
        points: 0,
        wall_time_s: 0.0,
    };
    if d.agrees {
        d.reason = format!(
            "the model agrees within the measurement uncertainty (chi2 {chi0:.2} <= {limit:.2})"
        );
        d.points = ctx.points;
        d.wall_time_s = t0.elapsed().as_secs_f64();
        return Ok(d);
    }
    let vs = varieties(meas);
    // Which effects does the model have already?
    let mut absent = Vec::new();
    let mut retuned_effects = Vec::new();
    let keys = common_keys(meas)?;
    // Bridges: from the moisture when the rows vary it or the model has them so, and the
    // model sets no volume by hand (a run refuses both ways at once); of one volume otherwise
    // (at one moisture the two fits are the same).
    let mut other_bridges = "moisture_bridges";
    if keys.iter().any(|k| k == "surface_water_fraction") {
        let vary = meas
            .iter()
            .any(|m| m.conditions.contains_key("moisture_pct"));
        let (mut fraction, mut volumes) = (false, false);
        for v in &vs {
            fraction |= base_value(meas, model, &a.store, v, "surface_water_fraction")? != 0.0;
            for k in ["seed_seed.bridge_volume_nl", "seed_box.bridge_volume_nl"] {
                volumes |= base_value(meas, model, &a.store, v, k)? != 0.0;
            }
        }
        other_bridges = skipped_bridges(vary, fraction, volumes);
    }
    for e in &effects {
        // Effects the rows' rigs do not have (the key is not a parameter) are not candidates.
        if !keys.iter().any(|k| k == e.keys[0]) || e.name == other_bridges {
            continue;
        }
        let mut on = false;
        for v in &vs {
            for k in e.keys {
                on |= base_value(meas, model, &a.store, v, k)? != 0.0;
            }
        }
        match (e.presence, on) {
            (Presence::Separate, _) | (_, false) => absent.push(e),
            (Presence::ZeroIsAbsent, true) => {
                d.present.push(e.name.to_string());
                if re_tunes(&a.retune, e.keys) {
                    d.retuned.push(e.name.to_string());
                }
                retuned_effects.push(e);
            }
            (Presence::Measured, true) => d.present.push(e.name.to_string()),
        }
    }
    // Re-tuning.
    let mut rt_params = Vec::new();
    let mut rt_probes = Vec::new();
    if a.retune.is_empty() {
        for (k, lo, hi) in ALWAYS_RETUNED {
            let ps = params_for(meas, model, &a.store, &[k.to_string()], *lo, *hi)?;
            rt_probes.extend(ps.iter().map(|_| 0.1));
            rt_params.extend(ps);
        }
        for e in &retuned_effects {
            let keys: Vec<String> = e.keys.iter().map(|k| k.to_string()).collect();
            let ps = params_for(meas, model, &a.store, &keys, e.lo, e.hi)?;
            rt_probes.extend(ps.iter().map(|_| e.probe));
            rt_params.extend(ps);
        }
    } else {
        for k in &a.retune {
            let ps = params_for(
                meas,
                model,
                &a.store,
                std::slice::from_ref(k),
                0.0,
                f64::INFINITY,
            )?;
            rt_probes.extend(ps.iter().map(|p| 0.3 * p.base.abs().max(1e-3)));
            rt_params.extend(ps);
        }
    }
    let mut cands = Vec::new();
    {
        let f = fit(&mut ctx, model, &p0, chi0, &rt_params, &rt_probes, a.refine)?;
        cands.push(candidate(RETUNE, "retune", model, &rt_params, f, chi0));
    }
    let wanted = |name: &str| a.effects.is_empty() || a.effects.iter().any(|e| e == name);
    for e in absent.iter().filter(|e| wanted(e.name)) {
        let keys: Vec<String> = e.keys.iter().map(|k| k.to_string()).collect();
        let ps = params_for(meas, model, &a.store, &keys, e.lo, e.hi)?;
        let probes: Vec<f64> = ps.iter().map(|_| e.probe).collect();
        let f = fit(&mut ctx, model, &p0, chi0, &ps, &probes, a.refine)?;
        cands.push(candidate(e.name, "effect", model, &ps, f, chi0));
    }
    for e in &a.effects {
        if d.present.contains(e) {
            eprintln!("note: {e} is already in the model: re-tuning fits it");
        }
    }
    if wanted(SHAPE_RESOLUTION) {
        // The next model up for each variety: its smallest paper count above the current one
        // (from equivalent spheres, its smallest); varieties at their finest stay.
        let mut m = model.clone();
        let mut at = BTreeMap::new();
        for v in &vs {
            let row = meas.iter().find(|r| &r.variety == v).unwrap_or(&meas[0]);
            let now = model.spheres_for(row);
            let counts = chufa_seeds::by_key(v).map_or(&[][..], |x| x.paper_sphere_counts());
            if let Some(n) = counts.iter().copied().find(|&c| c > now) {
                m.spheres_by_variety.insert(v.clone(), n);
                at.insert(v.clone(), n);
            }
        }
        if !at.is_empty() {
            let start = ctx.points;
            let pr = ctx.predict(&m)?;
            let c = ctx.chi2(&pr);
            let f = Fit {
                x: Vec::new(),
                chi2: c,
                unc: Vec::new(),
                points: ctx.points - start,
                trace: vec![json!({"at": at, "chi2": c})],
            };
            let mut cand = candidate(SHAPE_RESOLUTION, "shape", &m, &[], f, chi0);
            for (v, n) in &at {
                let key = if vs.len() > 1 {
                    format!("{v}/spheres")
                } else {
                    "spheres".into()
                };
                cand.fitted.insert(key, *n as f64);
            }
            cand.dof = 1;
            cand.critical = crit(1);
            cands.push(cand);
        }
    }
    (d.verdict, d.reason, d.rivals) = decide(&mut cands, chi0);
    d.candidates = cands;
    let (applied, _) = d.applied(model);
    let rows = sample_rows(meas);
    if applied != *model && !rows.is_empty() {
        // The fit's runs are in the store: reading these outputs simulates nothing new.
        let b = compare::predict(&rows, model, ctx.store, ctx.jobs)?;
        let a = compare::predict(&rows, &applied, ctx.store, ctx.jobs)?;
        d.unmeasured_shifts = shifts(&rows, &b, &a);
    }
    d.points = ctx.points;
    d.wall_time_s = t0.elapsed().as_secs_f64();
    Ok(d)
}

/// Rank the candidates (re-tuning first in `cands`) and decide: the verdict (the significant
/// effect of least χ², or `none`), its reason, and its rivals.
fn decide(cands: &mut [Candidate], chi0: f64) -> (String, String, Vec<String>) {
    let rt_chi = cands[0].chi2;
    for c in cands.iter_mut() {
        c.gain_over_retune = rt_chi - c.chi2;
        c.significant = c.kind != "retune" && c.gain_over_retune > c.critical;
    }
    cands.sort_by(|a, b| b.explained_fraction.total_cmp(&a.explained_fraction));
    let winner = cands
        .iter()
        .filter(|c| c.significant)
        .min_by(|a, b| a.chi2.total_cmp(&b.chi2));
    let mut rivals = Vec::new();
    let (verdict, reason) = match winner {
        Some(w) => {
            let mut reason = format!(
                "{} lowers chi2 from {chi0:.2} to {:.2}, {:.2} below re-tuning's {rt_chi:.2} (> {:.2})",
                w.name, w.chi2, w.gain_over_retune, w.critical
            );
            // A rival within χ²₀.₉₅(1) is not worse at 5 %: the verdict names the best fit, not
            // the only one the data allow.
            let near = crit(1);
            for r in cands
                .iter()
                .filter(|c| c.significant && c.name != w.name && c.chi2 - w.chi2 < near)
            {
                let _ = write!(
                    reason,
                    "; {} fits within {near:.2} of it (chi2 {:.2}): these data cannot tell them apart",
                    r.name, r.chi2
                );
                rivals.push(r.name.clone());
            }
            (w.name.clone(), reason)
        }
        None => (
            "none".to_string(),
            format!(
                "no effect beats re-tuning (chi2 {rt_chi:.2}) by its chi2_0.95 margin; \
                 re-tuning lowers chi2 from {chi0:.2} to {rt_chi:.2}"
            ),
        ),
    };
    (verdict, reason, rivals)
}

fn candidate(
    name: &str,
    kind: &str,
    model: &Model,
    params: &[Param],
    f: Fit,
    chi0: f64,
) -> Candidate {
    let (x, unc, chi2) = (&f.x, &f.unc, f.chi2);
    Candidate {
        name: name.into(),
        kind: kind.into(),
        fitted: params
            .iter()
            .zip(x)
            .map(|(p, v)| (p.label.clone(), *v))
            .collect(),
        uncertainty: params
            .iter()
            .zip(unc)
            .map(|(p, v)| (p.label.clone(), *v))
            .collect(),
        chi2,
        explained_fraction: if chi0 > 0.0 { 1.0 - chi2 / chi0 } else { 0.0 },
        dof: params.len(),
        gain_over_retune: 0.0,
        critical: crit(params.len()),
        significant: false,
        points: f.points,
        simulated: f.trace,
        model: model_at(model, params, x),
    }
}

impl Diagnosis {
    /// The model `--apply` writes: the verdict's effect at its fit; with the verdict `none`,
    /// the re-tuned model if re-tuning lowers χ² significantly (by χ²₀.₉₅ of its parameters),
    /// else the model unchanged.
    pub fn applied(&self, model: &Model) -> (Model, String) {
        if let Some(c) = self.candidates.iter().find(|c| c.name == self.verdict) {
            return (c.model.clone(), format!("{} enabled and fitted", c.name));
        }
        if let Some(c) = self.candidates.iter().find(|c| c.name == RETUNE)
            && self.chi2 - c.chi2 > c.critical
        {
            return (
                c.model.clone(),
                "no effect is missing; the parameters re-tuned".into(),
            );
        }
        (
            model.clone(),
            "no effect is missing; the model unchanged".into(),
        )
    }

    fn text(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "model: chi2 {:.2} over {} rows (agreement limit {:.2}), rmse {:.3}",
            self.chi2, self.rows, self.agreement_limit, self.rmse
        );
        if !self.present.is_empty() {
            // A measured property (the size spread) is kept as it is, not re-tuned.
            let tagged: Vec<String> = self
                .present
                .iter()
                .map(|n| {
                    let measured = EFFECTS
                        .iter()
                        .any(|e| e.name == n && e.presence == Presence::Measured);
                    let how = match (self.retuned.contains(n), measured) {
                        (true, _) => "re-tuned",
                        (false, true) => "measured, kept",
                        (false, false) => "kept: not in --retune",
                    };
                    format!("{n} ({how})")
                })
                .collect();
            let _ = writeln!(s, "effects the model has: {}", tagged.join(", "));
        }
        if !self.candidates.is_empty() {
            let _ = writeln!(
                s,
                "{:<20} {:>9} {:>9} {:>13} {:>8}  fitted (± 95 %)",
                "candidate", "chi2", "explained", "vs retune", "margin"
            );
        }
        for c in &self.candidates {
            let fitted: Vec<String> = c
                .fitted
                .iter()
                .map(|(k, v)| match c.uncertainty.get(k) {
                    Some(u) => format!("{k} = {v:.4} ± {u:.3}"),
                    None => format!("{k} = {v}"),
                })
                .collect();
            let _ = writeln!(
                s,
                "{:<20} {:>9.2} {:>8.1}% {:>13.2} {:>8.2}  {}{}",
                c.name,
                c.chi2,
                100.0 * c.explained_fraction,
                c.gain_over_retune,
                c.critical,
                fitted.join(", "),
                if c.significant { "  (significant)" } else { "" }
            );
        }
        let _ = writeln!(s, "verdict: {} — {}", self.verdict, self.reason);
        // Conditions that share one pour (the stresses of a shear box) read the same numbers:
        // one line for them all.
        let mut lines: Vec<(&Shift, Vec<String>)> = Vec::new();
        for h in &self.unmeasured_shifts {
            let cond: Vec<String> = h
                .conditions
                .iter()
                .map(|(k, v)| format!("{k}={v}"))
                .collect();
            let same = |(g, _): &&mut (&Shift, Vec<String>)| {
                (
                    &g.rig,
                    &g.variety,
                    &g.quantity,
                    g.base,
                    g.base_sd,
                    g.applied,
                    g.applied_sd,
                ) == (
                    &h.rig,
                    &h.variety,
                    &h.quantity,
                    h.base,
                    h.base_sd,
                    h.applied,
                    h.applied_sd,
                )
            };
            match lines.iter_mut().find(|l| same(l)) {
                Some(l) => l.1.push(cond.join(" ")),
                None => lines.push((h, vec![cond.join(" ")])),
            }
        }
        for (h, at) in lines {
            let _ = writeln!(
                s,
                "warning: the applied model moves {} of {} {} ({}), which no row measures or pins: \
                 {:.2} ± {:.2} -> {:.2} ± {:.2} (z {:.1}); measure it or pin it (a condition column) \
                 if the laboratory's is known",
                h.quantity,
                h.rig,
                h.variety,
                at.join("; "),
                h.base,
                h.base_sd,
                h.applied,
                h.applied_sd,
                h.z
            );
        }
        let _ = writeln!(
            s,
            "{} parameter points simulated, {:.1} s",
            self.points, self.wall_time_s
        );
        s
    }
}

fn load_model(p: &Option<PathBuf>) -> Result<Model, String> {
    match p {
        Some(p) => compare::read_model(p),
        None => Ok(Model::default()),
    }
}

fn write_model(path: &Path, m: &Model, header: &str) -> Result<(), String> {
    let body = toml::to_string_pretty(m).map_err(|e| e.to_string())?;
    let text = format!("{header}{body}");
    crate::files::write_atomic(path, text.as_bytes())
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// Run `chufa diagnose`.
///
/// # Errors
///
/// Bad input, for exit code 2.
pub fn diagnose_cmd(a: DiagnoseArgs) -> Result<ExitCode, String> {
    let meas = compare::load_measurements(&a.measurements)?;
    let model = load_model(&a.model)?;
    if let Some(path) = &a.apply {
        crate::files::check_writable(path).map_err(|e| format!("--apply {e}"))?;
    }
    let d = diagnose(&meas, &model, &a)?;
    if let Some(path) = &a.apply {
        let (m, what) = d.applied(&model);
        write_model(
            path,
            &m,
            &format!(
                "# chufa diagnose --apply: {what} (verdict {}; {})\n",
                d.verdict, d.reason
            ),
        )?;
        eprintln!("wrote {}: {what}", path.display());
    }
    if a.json {
        crate::outln!(
            "{}",
            serde_json::to_string_pretty(&d).expect("serialisable")
        );
    } else {
        crate::out!("{}", d.text());
    }
    Ok(ExitCode::SUCCESS)
}

/// `chufa improve`.
#[derive(clap::Args)]
pub struct ImproveArgs {
    /// Diagnosis options (the measurements, model, candidates, store).
    #[command(flatten)]
    pub diagnose: DiagnoseArgs,
    /// At most this many effects added.
    #[arg(long, default_value_t = 3)]
    pub steps: usize,
    /// Folder for the model of each step (step_N.toml), final.toml, improve.json and
    /// error.svg (`--apply NEW.toml` writes the final model there as well).
    #[arg(long, default_value = "target/improve")]
    pub out: PathBuf,
}

/// Run `chufa improve`: diagnose, apply, repeat until the verdict is `none`; then re-tune if
/// that helps significantly.
///
/// # Errors
///
/// Bad input, for exit code 2.
pub fn improve_cmd(a: ImproveArgs) -> Result<ExitCode, String> {
    let meas = compare::load_measurements(&a.diagnose.measurements)?;
    let mut model = load_model(&a.diagnose.model)?;
    crate::files::make_dir(&a.out).map_err(|e| format!("--out {e}"))?;
    let mut steps: Vec<Value> = Vec::new();
    let mut errs: Vec<(f64, f64, f64)> = Vec::new();
    for step in 0..=a.steps {
        let d = diagnose(&meas, &model, &a.diagnose)?;
        errs.push((step as f64, d.rmse, 0.0));
        let (next, what) = d.applied(&model);
        let changed = next != model;
        crate::outln!(
            "step {step}: rmse {:.3}, chi2/rows {:.2}; verdict {} — {}{}",
            d.rmse,
            d.chi2 / d.rows as f64,
            d.verdict,
            d.reason,
            if changed {
                format!("; next: {what}")
            } else {
                String::new()
            }
        );
        steps.push(json!({
            "step": step, "rmse": d.rmse, "chi2": d.chi2, "verdict": d.verdict,
            "applied": if changed { what.clone() } else { String::new() },
        }));
        if !changed || step == a.steps {
            break;
        }
        let path = a.out.join(format!("step_{}.toml", step + 1));
        write_model(
            &path,
            &next,
            &format!("# chufa improve step {}: {what}\n", step + 1),
        )?;
        model = next;
        if d.verdict == "none" {
            // Re-tuned: measure the error of the re-tuned model and stop.
            let p = compare::predict(&meas, &model, &a.diagnose.store, a.diagnose.jobs)?;
            let c = compare::comparison(&meas, &p);
            errs.push(((step + 1) as f64, c.rmse, 0.0));
            crate::outln!(
                "step {}: rmse {:.3}, chi2/rows {:.2} (re-tuned); done",
                step + 1,
                c.rmse,
                c.chi2_per_dof
            );
            steps.push(json!({"step": step + 1, "rmse": c.rmse, "chi2": c.chi2_per_dof * c.rows.len() as f64,
                "verdict": "none", "applied": ""}));
            break;
        }
    }
    let final_model = a.out.join("final.toml");
    write_model(&final_model, &model, "# chufa improve: the final model\n")?;
    // `--apply` means for the loop what it means for one diagnosis: the model it ends with.
    if let Some(path) = &a.diagnose.apply {
        write_model(path, &model, "# chufa improve --apply: the final model\n")?;
    }
    let series: Vec<Series<'_>> = vec![("rmse (units of the measured sd)", "#1f77b4", errs)];
    let svg = xy_svg(
        "chufa improve: the error after each step",
        "step",
        "rmse",
        &series,
    );
    crate::files::write_atomic(&a.out.join("error.svg"), svg.as_bytes())
        .map_err(|e| e.to_string())?;
    let j = json!({"steps": steps, "final_model": final_model.display().to_string()});
    crate::files::write_atomic(
        &a.out.join("improve.json"),
        serde_json::to_string_pretty(&j)
            .expect("serialisable")
            .as_bytes(),
    )
    .map_err(|e| e.to_string())?;
    if a.diagnose.json {
        crate::outln!(
            "{}",
            serde_json::to_string_pretty(&j).expect("serialisable")
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// `chufa synth`.
#[derive(clap::Args)]
pub struct SynthArgs {
    /// A measurements CSV whose rows name the conditions and quantities (its numbers are
    /// replaced).
    pub template: PathBuf,
    /// The model that makes the data (TOML): the "truth", e.g. with an effect switched on.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Replicates (seeds) per condition; the measured sd is theirs, `n` their count.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u64).range(1..=1000))]
    pub replicates: u64,
    /// The first run seed (keep it apart from the seeds a diagnosis runs, 1, 2, 3, ...).
    #[arg(long, default_value_t = 1001)]
    pub first_seed: u64,
    /// Instrument noise, % of each mean, on each measurement: the row's mean moves by it over
    /// √n, its sd gains it in quadrature.
    #[arg(long, default_value_t = 0.0)]
    pub noise_pct: f64,
    /// Seed of that noise.
    #[arg(long, default_value_t = 1)]
    pub noise_seed: u64,
    /// Write the CSV here (atomically) instead of stdout.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Campaign store.
    #[arg(long, default_value = "target/compare-store")]
    pub store: PathBuf,
    /// Simulations at a time.
    #[arg(long, default_value_t = 2,
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=256))]
    pub jobs: usize,
}

/// Standard normal deviates from a splitmix64 stream (Box–Muller), deterministic per seed.
fn normals(seed: u64, n: usize) -> Vec<f64> {
    let mut s = seed;
    let mut next = || {
        s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            let (u, v) = (next().max(1e-300), next());
            (-2.0 * u.ln()).sqrt() * (2.0 * core::f64::consts::PI * v).cos()
        })
        .collect()
}

/// Whether re-tuning moves an effect of parameter `keys`: every present effect without a
/// `--retune` list, and with one only the effects it names a key of.
fn re_tunes(retune: &[String], keys: &[&str]) -> bool {
    retune.is_empty() || keys.iter().any(|k| retune.iter().any(|r| r == k))
}

/// Run `chufa synth`: measurements made by a model, for testing a diagnosis on data whose
/// missing effect is known.
///
/// # Errors
///
/// Bad input, for exit code 2.
pub fn synth_cmd(a: SynthArgs) -> Result<ExitCode, String> {
    if a.replicates < 2 {
        return Err(format!(
            "--replicates {}: at least 2 are needed for a measured sd",
            a.replicates
        ));
    }
    if !(0.0..=100.0).contains(&a.noise_pct) {
        return Err(format!("--noise-pct {}: valid 0 to 100", a.noise_pct));
    }
    compare::seed_range(
        a.first_seed,
        a.replicates,
        ["--first-seed ", "--replicates "],
    )?;
    let meas = compare::load_measurements(&a.template)?;
    let mut model = load_model(&a.model)?;
    if let Some(path) = &a.out {
        crate::files::check_writable(path).map_err(|e| format!("--out {e}"))?;
    }
    model.replicates = Some(a.replicates);
    model.first_seed = Some(a.first_seed);
    let p = compare::predict(&meas, &model, &a.store, a.jobs)?;
    if let Some(i) = p.iter().position(|p| p.k < 2) {
        return Err(format!(
            "line {}: fewer than 2 simulations of this row finished",
            meas[i].line
        ));
    }
    let mut conds: Vec<String> = meas
        .iter()
        .flat_map(|m| m.conditions.keys().cloned())
        .collect();
    conds.sort();
    conds.dedup();
    let spheres = meas.iter().any(|m| m.spheres.is_some());
    let mut s = String::from("rig,variety");
    if spheres {
        s.push_str(",spheres");
    }
    for c in &conds {
        let _ = write!(s, ",{c}");
    }
    s.push_str(",quantity,mean,sd,n\n");
    let z = normals(a.noise_seed, meas.len());
    for ((m, p), z) in meas.iter().zip(&p).zip(z) {
        let (mean, sd) = with_instrument_noise(p.mean, p.sd, p.k, a.noise_pct, z);
        let _ = write!(s, "{},{}", m.rig, m.variety);
        if spheres {
            let _ = write!(s, ",{}", m.spheres.map_or(String::new(), |n| n.to_string()));
        }
        for c in &conds {
            let _ = write!(
                s,
                ",{}",
                m.conditions.get(c).map_or(String::new(), |v| v.to_string())
            );
        }
        let _ = writeln!(s, ",{},{mean},{sd},{}", m.quantity, p.k);
    }
    match &a.out {
        Some(path) => crate::files::write_atomic(path, s.as_bytes())
            .map_err(|e| format!("{}: {e}", path.display()))?,
        None => crate::out!("{s}"),
    }
    Ok(ExitCode::SUCCESS)
}

/// A row's mean and sd after instrument noise of `pct` % of the mean on each of its `k`
/// measurements; `z` is one standard normal draw for the row.
///
/// The noise is per measurement, so the mean moves by `z · noise / √k` and the sd gains `noise`
/// in quadrature: the row's standard error sd/√k then covers the shift, as it would for a
/// real instrument. (Until 2026-12 the mean moved by the whole `z · noise`, √k times more than
/// its sd admitted, which made the data's z-scores and fitted intervals too tight.)
fn with_instrument_noise(mean: f64, sd: f64, k: usize, pct: f64, z: f64) -> (f64, f64) {
    let noise = pct / 100.0 * mean.abs();
    let shifted = mean + z * noise / (k.max(1) as f64).sqrt();
    let sd = (sd * sd + noise * noise)
        .sqrt()
        .max(1e-6 * mean.abs().max(1e-9));
    (shifted, sd)
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::compare::tests::row;

    /// Each effect the model has is tagged by what re-tuning did with it.
    #[test]
    fn the_effects_the_model_has_say_whether_re_tuning_moved_them() {
        let names = |v: &[&str]| v.iter().map(|n| n.to_string()).collect::<Vec<_>>();
        let d = Diagnosis {
            rows: 4,
            chi2: 20.0,
            rmse: 2.0,
            agreement_limit: 9.49,
            agrees: false,
            candidates: Vec::new(),
            verdict: "none".into(),
            rivals: Vec::new(),
            reason: String::new(),
            test: String::new(),
            present: names(&["rolling_resistance", "size_spread", "adhesion"]),
            retuned: names(&["adhesion"]),
            unmeasured_shifts: Vec::new(),
            points: 1,
            wall_time_s: 0.0,
        };
        // Which present effects `--retune` re-tunes: all without a list, else those it names
        // a key of (either of rolling resistance's two).
        let rolling = ["seed_seed.rolling_friction", "seed_box.rolling_friction"];
        assert!(re_tunes(&[], &rolling));
        assert!(re_tunes(&names(&["seed_box.rolling_friction"]), &rolling));
        assert!(!re_tunes(&names(&["seed_seed.static_friction"]), &rolling));
        let text = d.text();
        assert!(
            text.contains(
                "effects the model has: rolling_resistance (kept: not in --retune), \
                 size_spread (measured, kept), adhesion (re-tuned)"
            ),
            "{text}"
        );
    }

    /// The verdict names the best significant effect and, as rivals, the significant effects
    /// within χ²₀.₉₅(1) = 3.84 of it (the hidden EPSD rolling resistance of docs/diagnose.md:
    /// constant torque χ² 0.36, EPSD 2.71, re-tuning 385.38); one 3.84 or more behind is no
    /// rival, and an effect that does not beat re-tuning is none either.
    #[test]
    fn a_rival_within_the_margin_is_named_beside_the_verdict() {
        let m = Model::default();
        let cand = |name: &str, kind: &str, chi2: f64| {
            let fit = Fit {
                x: vec![0.0],
                chi2,
                unc: vec![0.0],
                points: 1,
                trace: Vec::new(),
            };
            candidate(name, kind, &m, &[], fit, 941.75)
        };
        let decided = |chi2s: [f64; 4]| {
            let mut cands = vec![
                cand("retune", "retune", chi2s[0]),
                cand("rolling_resistance", "effect", chi2s[1]),
                cand("epsd_rolling", "effect", chi2s[2]),
                cand("adhesion", "effect", chi2s[3]),
            ];
            decide(&mut cands, 941.75)
        };
        let (verdict, reason, rivals) = decided([385.38, 0.36, 2.71, 383.0]);
        assert_eq!(verdict, "rolling_resistance");
        assert_eq!(rivals, ["epsd_rolling"]);
        assert!(reason.contains("cannot tell them apart"), "{reason}");
        // 4.2 behind: significant itself, but no rival; adhesion (2.38 below re-tuning, under
        // its margin) is never one.
        let (verdict, reason, rivals) = decided([385.38, 0.36, 4.56, 383.0]);
        assert_eq!(verdict, "rolling_resistance");
        assert!(rivals.is_empty(), "{rivals:?}");
        assert!(!reason.contains("apart"), "{reason}");
    }

    /// A one-row prediction without noise (four seeds).
    fn exact(mean: f64) -> Vec<Prediction> {
        vec![Prediction {
            mean,
            sd: 0.0,
            k: 4,
        }]
    }

    /// A parameter `k` for all varieties.
    fn param_k(lo: f64, hi: f64, base: f64) -> Param {
        Param {
            label: "k".into(),
            variety: String::new(),
            keys: vec!["k".into()],
            lo,
            hi,
            base,
        }
    }

    /// A context for `meas` that simulates nothing.
    fn offline(meas: &[Measurement], w: Vec<f64>) -> Ctx<'_> {
        Ctx {
            meas,
            store: Path::new("unused"),
            jobs: 1,
            w,
            points: 0,
        }
    }

    /// The χ² variance a point's own noise gives, against sampling: predictions drawn around
    /// a true mean with the point's standard error. Two rows: z₀ = 1.41 with f = 1/2 (the
    /// noncentral case, 4 z² f + 2 f² = 4.5) and z₀ = 0 with f = 4/5 (2 f² = 1.28); 200,000
    /// draws give the variance within 1 % (its own sampling error is about 0.5 %).
    #[test]
    fn a_points_chi2_variance_is_its_predictions_noise_propagated() {
        let meas = [row(0.0, 1.0, 1.0), row(5.0, 1.0, 4.0)];
        // Row 1: predicted sd 2 over k = 4 (own variance 1, f = 1/2); row 2: sd 2 over k = 4
        // against a measured standard error of 1/2 (f = 4/5). The weights are the truth's.
        let ctx = offline(&meas, vec![1.0 / 2.0, 1.0 / 1.25]);
        let truth = [(2.0, 2.0, 4), (5.0, 2.0, 4)];
        let at = |means: [f64; 2]| -> Vec<Prediction> {
            truth
                .iter()
                .zip(means)
                .map(|(&(_, sd, k), mean)| Prediction { mean, sd, k })
                .collect()
        };
        let formula = ctx.chi2_var(&at([truth[0].0, truth[1].0]));
        assert!((formula - (4.5 + 1.28)).abs() < 1e-12, "{formula}");
        let z = normals(7, 400_000);
        let draws: Vec<f64> = z
            .chunks(2)
            .map(|e| ctx.chi2(&at([truth[0].0 + e[0], truth[1].0 + e[1]])))
            .collect();
        let mean = draws.iter().sum::<f64>() / draws.len() as f64;
        let var = draws.iter().map(|c| (c - mean).powi(2)).sum::<f64>() / (draws.len() - 1) as f64;
        assert!(
            (var / formula - 1.0).abs() < 0.01,
            "sampled {var}, formula {formula}"
        );
    }

    /// A shear row asks for its sample mass unless the rows measure or pin it; the mass of the
    /// 9-sphere Jinong 1 diagnosis (base 45.82 ± 0.99 g, cohesion applied 29.36 ± 4.41 g, three
    /// pours each) is a shift of z = −16.46 / √(0.33 + 6.48) = −6.3, and 45.82 ± 0.99 against
    /// 44.5 ± 1.5 (z −1.3) is none.
    #[test]
    fn an_unmeasured_sample_mass_that_the_fit_moves_is_reported() {
        let shear = |stress: f64, q: &str| Measurement {
            rig: "direct-shear".into(),
            conditions: BTreeMap::from([("normal_stress_kpa".to_string(), stress)]),
            quantity: q.into(),
            ..row(50.0, 2.0, 3.0)
        };
        let meas = [
            shear(50.0, "max_shear_stress_kpa"),
            shear(50.0, "residual_shear_stress_kpa"),
            shear(100.0, "max_shear_stress_kpa"),
            shear(200.0, "max_shear_stress_kpa"),
            shear(200.0, "sample_mass_g"),
            row(30.0, 1.0, 3.0),
        ];
        let rows = sample_rows(&meas);
        let at: Vec<f64> = rows
            .iter()
            .map(|r| r.conditions["normal_stress_kpa"])
            .collect();
        // One row per condition; 200 kPa measures the mass; the pile has none.
        assert_eq!(at, [50.0, 100.0]);
        assert!(rows.iter().all(|r| r.quantity == "sample_mass_g"));
        let mut pinned = shear(50.0, "max_shear_stress_kpa");
        pinned.conditions.insert("sample_mass_g".into(), 36.0);
        assert!(sample_rows(&[pinned]).is_empty());
        let p = |mean, sd| Prediction { mean, sd, k: 3 };
        let base = [p(45.82, 0.99), p(45.82, 0.99)];
        let found = shifts(&rows, &base, &[p(29.36, 4.41), p(44.5, 1.5)]);
        assert_eq!(found.len(), 1, "{found:?}");
        assert_eq!(found[0].conditions["normal_stress_kpa"], 50.0);
        assert!((found[0].z + 6.31).abs() < 0.01, "{}", found[0].z);
    }

    /// A candidate that only scatters its replicates scores no better than the base. One row
    /// measured at 0 ± 1; the base predicts 3 ± 0 (χ² 9). A point at the same mean with sd 10
    /// over 4 seeds would score 9 / (1 + 25) = 0.35 if weighted by its own standard error; with
    /// the base's weight it scores 9, and a point whose mean moves to 1 scores 1 whatever its sd.
    #[test]
    fn scatter_alone_does_not_lower_chi2() {
        let meas = [row(0.0, 1.0, 1.0)];
        let ctx = offline(&meas, vec![1.0]);
        let at = |mean: f64, sd: f64| vec![Prediction { mean, sd, k: 4 }];
        assert!((ctx.chi2(&at(3.0, 0.0)) - 9.0).abs() < 1e-12);
        assert!((ctx.chi2(&at(3.0, 10.0)) - 9.0).abs() < 1e-12);
        assert!((ctx.chi2(&at(1.0, 10.0)) - 1.0).abs() < 1e-12);
    }

    /// A first step worse than the base: the search halves back only when the linearised
    /// gain exceeds the χ² difference's noise. One row measured at 0 ± 1 (n = 1); the base
    /// predicts 1 and the step 2, each with a standard error of 1 (sd 2 over 4 seeds): χ² 0.5
    /// and 2.0, a difference whose noise is √(1.5 + 4.5) = 2.45 (4 z² f + 2 f², f = 1/2).
    #[test]
    fn halving_back_towards_the_base_needs_a_gain_above_the_noise() {
        let meas = [row(0.0, 1.0, 1.0)];
        let ctx = offline(&meas, vec![0.5]);
        let point = |x: f64, mean: f64| -> Sim {
            let p = vec![Prediction {
                mean,
                sd: 2.0,
                k: 4,
            }];
            let c = ctx.chi2(&p);
            (vec![x], p, c)
        };
        let sims = vec![point(0.0, 1.0), point(1.0, 2.0)];
        assert!((sims[0].2 - 0.5).abs() < 1e-12 && (sims[1].2 - 2.0).abs() < 1e-12);
        let noise = (ctx.chi2_var(&sims[0].1) + ctx.chi2_var(&sims[1].1)).sqrt();
        assert!((noise - 6f64.sqrt()).abs() < 1e-12, "{noise}");
        let line = [(0.0, 0), (1.0, 1)];
        assert_eq!(next_t(&sims, &line, &ctx, 4.0, 0.9 * noise), None);
        assert_eq!(next_t(&sims, &line, &ctx, 4.0, 1.1 * noise), Some(0.5));
    }

    /// A least-squares step that lands on the probe: the probe stands in for it. One row
    /// measured at 0 ± 1 and predicted without noise by y = 3 − 3x, base 0 and probe 1; a
    /// step d = 1.005 puts the probe at t = 0.995, within 5 % of the full step. The probe is
    /// the line's best point and its far end, so the search doubles t: with `refine` 1 the one
    /// point simulated is x = 2 (t = 1.99). Simulating the step as well would spend both
    /// points near the probe: 1.005, then 0.5, the middle of the wider gap beside it.
    #[test]
    fn a_step_onto_the_probe_reuses_the_probe() {
        let meas = [row(0.0, 1.0, 1.0)];
        let mut ctx = offline(&meas, vec![1.0]);
        let at = |x: f64| exact(3.0 - 3.0 * x);
        let p = param_k(0.0, 10.0, 0.0);
        let point = |ctx: &Ctx<'_>, x: f64| -> Sim {
            let pr = at(x);
            let c = ctx.chi2(&pr);
            (vec![x], pr, c)
        };
        let d = 1.005;
        let search = |ctx: &mut Ctx<'_>, probe: f64| {
            let mut sims = vec![point(ctx, 0.0), point(ctx, probe)];
            let mut line = vec![(0.0, 0), (probe / d, 1)];
            let mut asked = Vec::new();
            line_search(ctx, &mut sims, &mut line, 4.0, 9.0, 1, |_, t| {
                let x = (p.base + t * d).clamp(p.lo, p.hi);
                asked.push(x);
                Ok((vec![x], at(x)))
            })
            .unwrap();
            (asked, line.len())
        };
        let (asked, points) = search(&mut ctx, 1.0);
        assert_eq!(asked.len(), 1, "{asked:?}");
        assert!((asked[0] - 2.0).abs() < 1e-12, "{asked:?}");
        assert_eq!(points, 3);
        // A probe 10 % short of the step does not stand in: the step is simulated first.
        let (asked, points) = search(&mut ctx, 0.9);
        assert!((asked[0] - d).abs() < 1e-12, "{asked:?}");
        assert_eq!((asked.len(), points), (2, 4), "{asked:?}");
    }

    /// Points clustered on one side of the minimum: the surrogate is spanned around its own
    /// minimum until its span points exist, so that minimum is bracketed by simulations. One
    /// row measured at 0 ± 1, predicted without noise (sd 0) by a response that flattens,
    /// y = 3 (e^{-(x - 0.34)/0.1} - e^{-4.6}), which crosses 0 at 0.8 (a quadratic is only an
    /// approximation of it): the spans around the best clustered point (0.46) alone give
    /// 0.601 ± 0.216; the re-spans at 1.4 × 0.601 and 1.4 × 0.824 move the minimum to 0.663
    /// ± 0.754, which holds 0.8 (computed apart in Python: the same least squares and grid).
    #[test]
    fn the_surrogate_is_spanned_around_its_own_minimum() {
        let meas = [row(0.0, 1.0, 1.0)];
        let mut ctx = offline(&meas, vec![1.0]);
        let y = |x: f64| 3.0 * ((-(x - 0.34) / 0.1).exp() - (-4.6f64).exp());
        let at = |x: f64| exact(y(x));
        let p = param_k(0.0, 1.5, 0.34);
        let cluster = [0.34, 0.442, 0.46, 0.391, 0.4165, 0.429];
        let clustered = |ctx: &Ctx<'_>| -> Vec<Sim> {
            cluster
                .iter()
                .map(|&x| {
                    let pr = at(x);
                    let c = ctx.chi2(&pr);
                    (vec![x], pr, c)
                })
                .collect()
        };
        // A base already within χ²₀.₉₅(1) of the surrogate's minimum: no gain worth a
        // simulation is promised, so only the best point's span is simulated.
        let mut asked = Vec::new();
        let mut sims = clustered(&ctx);
        respan(&mut ctx, &mut sims, &p, 3.0, 0.46, |_, x| {
            asked.push(x[0]);
            Ok(at(x[0]))
        })
        .unwrap();
        assert_eq!(asked.len(), 1, "{asked:?}");
        let mut asked = Vec::new();
        let mut sims = clustered(&ctx);
        let chi0 = sims[0].2;
        let SurrogateMin { x: xstar, half, .. } =
            respan(&mut ctx, &mut sims, &p, chi0, 0.46, |_, x| {
                asked.push(x[0]);
                Ok(at(x[0]))
            })
            .unwrap();
        // Round 0 spans the best point (0.6 × 0.46 lies within 15 % of 0.34, so only 1.4 ×);
        // rounds 1 and 2 each add the upper span of the surrogate's minimum.
        assert_eq!(asked.len(), 3, "{asked:?}");
        assert!((asked[0] - 0.644).abs() < 1e-12, "{asked:?}");
        assert!(asked[1] > 0.8 && asked[2] > asked[0], "{asked:?}");
        let hi = asked.iter().copied().fold(0.0, f64::max);
        assert!(
            xstar > 0.46 && xstar < hi,
            "minimum {xstar} bracketed by 0.46 and {hi}"
        );
        assert!((xstar - 0.8).abs() <= half, "{xstar} ± {half} holds 0.8");
        // Spanned already: a second call simulates nothing and finds the same minimum.
        let again = respan(&mut ctx, &mut sims, &p, chi0, xstar, |_, _| {
            Err("nothing left to simulate".into())
        });
        assert!(
            again.is_ok_and(|f| (f.x - xstar).abs() < 1e-9),
            "spanned twice"
        );
    }

    #[test]
    fn instrument_noise_moves_the_mean_by_its_standard_error() {
        // 2 % of 100 on each of 4 measurements: the mean of 4 moves by 2/√4 = 1 per unit z,
        // the sd of one measurement grows from 3 to √(9 + 4).
        let (m, sd) = with_instrument_noise(100.0, 3.0, 4, 2.0, 1.0);
        assert!((m - 101.0).abs() < 1e-12, "{m}");
        assert!((sd - 13f64.sqrt()).abs() < 1e-12, "{sd}");
        // No noise, no change.
        assert_eq!(with_instrument_noise(100.0, 3.0, 4, 0.0, 1.7), (100.0, 3.0));
    }

    #[test]
    fn bridges_come_from_the_moisture_only_where_it_varies_or_the_model_has_them_so() {
        // (rows vary moisture_pct, model's surface_water_fraction > 0, bridge volumes by hand)
        assert_eq!(skipped_bridges(false, false, false), "moisture_bridges");
        assert_eq!(skipped_bridges(true, false, false), "liquid_bridge");
        assert_eq!(skipped_bridges(false, true, false), "liquid_bridge");
        // Volumes set by hand: re-tuning moves them, and a fraction on top would be refused.
        assert_eq!(skipped_bridges(true, false, true), "moisture_bridges");
        // Both candidates are real effects with parameters of the bulk rigs.
        for name in ["moisture_bridges", "liquid_bridge"] {
            assert!(EFFECTS.iter().any(|e| e.name == name));
        }
    }

    #[test]
    fn bounded_least_squares_pins_a_parameter_at_its_bound() {
        // r = J d with J = [[1, 0], [0, 1], [1, 1]] and d = (2, -3): unbounded it is recovered
        // exactly; with d₁ ≥ -1 the first follows from the pinned second.
        let j = vec![vec![1.0, 0.0], vec![0.0, 1.0], vec![1.0, 1.0]];
        let w = vec![1.0; 3];
        let r = vec![2.0, -3.0, -1.0];
        let d = bounded_lsq(&j, &w, &r, &[-10.0, -10.0], &[10.0, 10.0]);
        assert!((d[0] - 2.0).abs() < 1e-12 && (d[1] + 3.0).abs() < 1e-12);
        let d = bounded_lsq(&j, &w, &r, &[-10.0, -1.0], &[10.0, 10.0]);
        assert_eq!(d[1], -1.0);
        // With d₁ = -1: minimise (2 - d₀)² + (-1 - d₀ + 1)² → d₀ = 1.
        assert!((d[0] - 1.0).abs() < 1e-12, "{d:?}");
    }

    #[test]
    fn interpolation_is_piecewise_linear_and_extrapolates() {
        let pts = [(0.0, 0.0), (1.0, 10.0), (2.0, 12.0)];
        assert_eq!(interp(&pts, 0.5), 5.0);
        assert_eq!(interp(&pts, 1.5), 11.0);
        assert_eq!(interp(&pts, 3.0), 14.0);
        assert_eq!(interp(&pts, -1.0), -10.0);
    }

    #[test]
    fn chi_square_quantiles_are_the_tabulated_ones() {
        // Tables: χ²₀.₉₅(1) = 3.841, (4) = 9.488, (8) = 15.507.
        assert!((crit(1) - 3.841).abs() < 1e-3);
        assert!((crit(4) - 9.488).abs() < 1e-3);
        assert!((crit(8) - 15.507).abs() < 1e-3);
    }

    #[test]
    fn synthetic_noise_is_standard_normal() {
        let z = normals(7, 20_000);
        let m = z.iter().sum::<f64>() / z.len() as f64;
        let v = z.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / z.len() as f64;
        // Standard errors at n = 20000: mean 0.007, variance 0.01; 4 of them.
        assert!(m.abs() < 0.03 && (v - 1.0).abs() < 0.04, "{m} {v}");
    }
}
