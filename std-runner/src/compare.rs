//! `chufa compare`: hold a model against measurements. Every distinct measured condition is
//! simulated (replicates with different seeds, cached in a campaign store), and each row gets
//! the measured and predicted mean ± sd, a z-score combining both uncertainties and whether it
//! fails (|z| > 2); totals are the RMSE in units of each row's sd and χ² per degree of freedom.
//! Each row also carries z's Welch–Satterthwaite degrees of freedom and its two-sided p under
//! Student's t ([`welch_dof`]): the sds are estimates from a few seeds, so z's tails are
//! heavier than a normal's, and |z| > 2 alone overstates how rare a miss is.
//!
//! Measurements are a CSV a person keeps in a spreadsheet: columns `rig`, `variety`, `spheres`
//! (optional), any rig parameter as a condition column, `quantity` (an output key of the rig),
//! `mean`, `sd`, `n`. A model is a TOML file (see [`Model`]); without one, the paper's calibrated
//! model of each row's variety (Table 11).

use crate::doe_cli::{CaseSpec, closest_and_valid, rig_info, run_cases};
use crate::validate::{Series, xy_svg};
use serde_json::{Value, json};
use statrs::distribution::{ContinuousCDF, Normal, StudentsT};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// `chufa compare`.
#[derive(clap::Args)]
pub struct CompareArgs {
    /// The measurements (CSV).
    pub measurements: PathBuf,
    /// The model (TOML); default: the paper's calibrated model.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Write parity.svg and one residual plot per condition into this folder.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// Campaign store for the simulations (reused across calls).
    #[arg(long, default_value = "target/compare-store")]
    pub store: PathBuf,
    /// Simulations at a time.
    #[arg(long, default_value_t = 2,
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=256))]
    pub jobs: usize,
}

/// Seeds per condition a model may ask for: each is a full rig run, and a thousand is days of
/// this machine's time.
pub const MAX_REPLICATES: u64 = 1000;

/// Refuses `reps` seeds from `first` on that would pass `u64::MAX`; `names` are how the first
/// seed and the count are spelt where they were given (`first_seed = ` in a model file,
/// `--first-seed ` on the command line). `reps` is at least 1.
pub fn seed_range(first: u64, reps: u64, names: [&str; 2]) -> Result<(), String> {
    let last = reps.saturating_sub(1);
    match first.checked_add(last) {
        Some(_) => Ok(()),
        None => Err(format!(
            "{}{first}: with {}{reps} the seeds would pass {} (valid: at most {})",
            names[0],
            names[1],
            u64::MAX,
            u64::MAX - last
        )),
    }
}

/// A model file:
/// ```toml
/// spheres = 9          # default: the row's `spheres`, else 9
/// spheres_by_variety = { jinong2 = 11 }   # per variety (wins)
/// profile = "fast"     # or "paper"
/// replicates = 3       # seeds per condition
/// first_seed = 1       # the run seeds are first_seed, first_seed + 1, ...
/// [parameters]         # any rig parameter, as --set takes it
/// "seed_seed.static_friction" = 0.55
/// "jinong2/seed_seed.static_friction" = 0.45   # VARIETY/KEY: for that variety only
/// [effects.cohesion]   # effects the paper's model lacks, with their parameters
/// seed_seed_j_m3 = 2e6
/// seed_box_j_m3 = 0
/// [effects.adhesion]   # also: jkr, epsd_rolling, liquid_bridge, moisture_bridges
/// seed_seed_j_m2 = 400
/// ```
/// Each `[effects.NAME]` field is a rig parameter ([`Effects::pairs`]); a field left out is 0
/// (the effect off for that pair). A plugin's effect is set through its `[parameters]` key.
/// Setting one key both in an effect and in `[parameters]` is refused ([`Model::check`]);
/// a `VARIETY/KEY` parameter still overrides the effect for that variety.
#[derive(Clone, Debug, Default, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Model {
    /// Spheres per seed.
    pub spheres: Option<usize>,
    /// Spheres per seed of one variety (wins over `spheres`).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub spheres_by_variety: BTreeMap<String, usize>,
    /// `fast` or `paper`.
    pub profile: Option<String>,
    /// Seeds per condition.
    pub replicates: Option<u64>,
    /// The first run seed (default 1); replicates take the seeds that follow.
    pub first_seed: Option<u64>,
    /// Rig parameters (`KEY`, or `VARIETY/KEY` for one variety only).
    #[serde(default)]
    pub parameters: BTreeMap<String, f64>,
    /// Enabled effects and their parameters.
    #[serde(default, skip_serializing_if = "Effects::is_none")]
    pub effects: Effects,
}

/// The effects a model can switch on.
#[derive(Clone, Debug, Default, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Effects {
    /// Linear cohesion (EDEM style), energy densities in J/m³.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cohesion: Option<Cohesion>,
    /// Constant pull-off adhesion (3/2 π Γ R* while in contact), surface energies in J/m².
    #[serde(skip_serializing_if = "Option::is_none")]
    pub adhesion: Option<Adhesion>,
    /// JKR adhesion (EDEM's Hertz–Mindlin with JKR), surface energies γ in J/m².
    #[serde(skip_serializing_if = "Option::is_none")]
    pub jkr: Option<Jkr>,
    /// Elastic-plastic spring-dashpot rolling resistance (Ai et al. 2011, type C) beside the
    /// constant torque: its rolling friction coefficients.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub epsd_rolling: Option<EpsdRolling>,
    /// Liquid bridges of one volume at every contact (Willett et al. 2000), nL.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub liquid_bridge: Option<LiquidBridge>,
    /// Liquid bridges from the seeds' moisture.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub moisture_bridges: Option<MoistureBridges>,
}

impl Effects {
    /// No effect section at all.
    pub fn is_none(&self) -> bool {
        self.pairs().is_empty()
    }

    /// Set rig parameter `key` in the section that holds it, if the model has that section
    /// (`false`: no section holds it, set it in `[parameters]`), so that a fitted model keeps
    /// each key in one place.
    pub fn set(&mut self, key: &str, x: f64) -> bool {
        self.fields()
            .into_iter()
            .find(|f| f.1 == key)
            .map(|f| *f.2 = x)
            .is_some()
    }

    /// The rig parameters the sections set, with their section's name.
    pub fn pairs(&self) -> Vec<(&'static str, &'static str, f64)> {
        let mut copy = self.clone();
        copy.fields()
            .into_iter()
            .map(|(n, k, x)| (n, k, *x))
            .collect()
    }

    /// Every field of the sections present: section, rig parameter, value (the one table of
    /// which key each field is).
    fn fields(&mut self) -> Vec<(&'static str, &'static str, &mut f64)> {
        let mut v: Vec<(&'static str, &'static str, &mut f64)> = Vec::new();
        if let Some(c) = &mut self.cohesion {
            v.push(("cohesion", "seed_seed.cohesion_j_m3", &mut c.seed_seed_j_m3));
            v.push(("cohesion", "seed_box.cohesion_j_m3", &mut c.seed_box_j_m3));
        }
        if let Some(c) = &mut self.adhesion {
            v.push(("adhesion", "seed_seed.adhesion_j_m2", &mut c.seed_seed_j_m2));
            v.push(("adhesion", "seed_box.adhesion_j_m2", &mut c.seed_box_j_m2));
        }
        if let Some(c) = &mut self.jkr {
            let (s, b) = (
                &mut c.seed_seed_surface_energy_j_m2,
                &mut c.seed_box_surface_energy_j_m2,
            );
            v.push(("jkr", "seed_seed.jkr_surface_energy_j_m2", s));
            v.push(("jkr", "seed_box.jkr_surface_energy_j_m2", b));
        }
        if let Some(c) = &mut self.epsd_rolling {
            let (s, b) = (&mut c.seed_seed_friction, &mut c.seed_box_friction);
            v.push(("epsd_rolling", "seed_seed.epsd_rolling_friction", s));
            v.push(("epsd_rolling", "seed_box.epsd_rolling_friction", b));
        }
        if let Some(c) = &mut self.liquid_bridge {
            let (s, b) = (&mut c.seed_seed_volume_nl, &mut c.seed_box_volume_nl);
            v.push(("liquid_bridge", "seed_seed.bridge_volume_nl", s));
            v.push(("liquid_bridge", "seed_box.bridge_volume_nl", b));
        }
        if let Some(c) = &mut self.moisture_bridges {
            let f = &mut c.surface_water_fraction;
            v.push(("moisture_bridges", "surface_water_fraction", f));
        }
        v
    }
}

/// Constant pull-off adhesion parameters.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Adhesion {
    /// Seed–seed surface energy Γ, J/m².
    #[serde(default)]
    pub seed_seed_j_m2: f64,
    /// Seed–box surface energy Γ, J/m².
    #[serde(default)]
    pub seed_box_j_m2: f64,
}

/// JKR parameters.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Jkr {
    /// Seed–seed surface energy γ, J/m².
    #[serde(default)]
    pub seed_seed_surface_energy_j_m2: f64,
    /// Seed–box surface energy γ, J/m².
    #[serde(default)]
    pub seed_box_surface_energy_j_m2: f64,
}

/// EPSD rolling resistance parameters.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct EpsdRolling {
    /// Seed–seed rolling friction coefficient of the spring-dashpot.
    #[serde(default)]
    pub seed_seed_friction: f64,
    /// Seed–box rolling friction coefficient of the spring-dashpot.
    #[serde(default)]
    pub seed_box_friction: f64,
}

/// Liquid bridges of one volume.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct LiquidBridge {
    /// Seed–seed bridge volume, nL.
    #[serde(default)]
    pub seed_seed_volume_nl: f64,
    /// Seed–box bridge volume, nL.
    #[serde(default)]
    pub seed_box_volume_nl: f64,
}

/// Liquid bridges from the moisture.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct MoistureBridges {
    /// Fraction of the seeds' water on their skins (shared among the bridges).
    #[serde(default)]
    pub surface_water_fraction: f64,
}

/// Linear cohesion parameters.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Cohesion {
    /// Seed–seed energy density, J/m³.
    #[serde(default)]
    pub seed_seed_j_m3: f64,
    /// Seed–box energy density, J/m³.
    #[serde(default)]
    pub seed_box_j_m3: f64,
}

impl Model {
    /// The `--set` list the model stands for on `variety`: plain keys, then the
    /// `VARIETY/KEY` entries of that variety, which win.
    pub fn sets_for(&self, variety: &str) -> Vec<String> {
        let mut m: BTreeMap<&str, f64> = BTreeMap::new();
        for (_, k, x) in self.effects.pairs() {
            m.insert(k, x);
        }
        for (k, x) in &self.parameters {
            if !k.contains('/') {
                m.insert(k, *x);
            }
        }
        for (k, x) in &self.parameters {
            if let Some((v, key)) = k.split_once('/')
                && v == variety
            {
                m.insert(key, *x);
            }
        }
        m.iter()
            .map(|(k, x)| format!("{k}={}", number_text(*x)))
            .collect()
    }

    /// Check the `VARIETY/KEY` prefixes name known varieties.
    ///
    /// # Errors
    ///
    /// The key and the valid varieties.
    pub fn check(&self) -> Result<(), String> {
        for k in self.parameters.keys() {
            if let Some((v, _)) = k.split_once('/')
                && chufa_seeds::by_key(v).is_none()
            {
                return Err(format!(
                    "parameters: {k:?}: {v:?} is not a variety (valid: jinong1, jinong2, jinong3)"
                ));
            }
        }
        for (name, k, _) in self.effects.pairs() {
            if self.parameters.contains_key(k) {
                return Err(format!(
                    "parameters: {k:?} is also set by [effects.{name}]: set it in one place"
                ));
            }
        }
        for v in self.spheres_by_variety.keys() {
            if chufa_seeds::by_key(v).is_none() {
                return Err(format!(
                    "spheres_by_variety: {v:?} is not a variety (valid: jinong1, jinong2, jinong3)"
                ));
            }
        }
        if let Some(p) = self
            .profile
            .as_deref()
            .filter(|p| !["fast", "paper"].contains(p))
        {
            return Err(format!(
                "profile = {p:?} is not a profile (valid: fast, paper)"
            ));
        }
        let reps = self.replicates.unwrap_or(3);
        if !(1..=MAX_REPLICATES).contains(&reps) {
            return Err(format!(
                "replicates = {reps}: valid 1 to {MAX_REPLICATES} seeds per condition (each is a \
                 full rig run)"
            ));
        }
        seed_range(
            self.first_seed.unwrap_or(1),
            reps,
            ["first_seed = ", "replicates = "],
        )
    }

    /// The sphere count a row runs with: the variety's entry, else the model's, else the
    /// row's, else 9.
    pub fn spheres_for(&self, m: &Measurement) -> usize {
        self.spheres_by_variety
            .get(&m.variety)
            .copied()
            .or(self.spheres)
            .or(m.spheres)
            .unwrap_or(9)
    }

    /// The run seeds of one condition.
    pub fn seeds(&self) -> std::ops::RangeInclusive<u64> {
        let first = self.first_seed.unwrap_or(1);
        first..=first + self.replicates.unwrap_or(3).max(1) - 1
    }
}

/// The model's prediction of one measurement row: mean and sd over the replicates that ran.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prediction {
    /// Mean over the replicates.
    pub mean: f64,
    /// Sample standard deviation over the replicates (0 for one).
    pub sd: f64,
    /// Replicates that produced the quantity.
    pub k: usize,
}

/// Simulate `model` at every measurement's condition (cached in `store`, `jobs` at a time).
/// Runs are shared between rows at the same condition.
///
/// # Errors
///
/// A case the runner refused as bad input, or an interrupted campaign.
pub fn predict(
    meas: &[Measurement],
    model: &Model,
    store: &Path,
    jobs: usize,
) -> Result<Vec<Prediction>, String> {
    model.check()?;
    let seeds: Vec<u64> = model.seeds().collect();
    let profile = model.profile.clone().unwrap_or_else(|| "fast".into());
    let mut specs = Vec::new();
    for m in meas {
        for &seed in &seeds {
            specs.push(case_spec(m, model, &profile, seed));
        }
    }
    // Rows that differ only in spelling a default (200 against an empty cell) run the same case:
    // the same quantity twice is a repeated row, which the CSV check cannot see.
    let r = seeds.len();
    let mut seen: BTreeMap<(String, &str), usize> = BTreeMap::new();
    for (i, m) in meas.iter().enumerate() {
        let key = (specs[i * r].hash(), m.quantity.as_str());
        if let Some(first) = seen.insert(key, m.line) {
            return Err(format!(
                "line {} measures what line {first} measures: the same {} case (a condition left \
                 empty runs at its default) and quantity {}",
                m.line, m.rig, m.quantity
            ));
        }
    }
    let results = run_cases(store, &specs, jobs)?;
    Ok(meas
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let vals: Vec<f64> = results[i * r..(i + 1) * r]
                .iter()
                .filter_map(|x| x.as_ref()?["outputs"][m.quantity.as_str()].as_f64())
                .collect();
            let k = vals.len() as f64;
            let mean = vals.iter().sum::<f64>() / k;
            let sd = if vals.len() > 1 {
                (vals.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (k - 1.0)).sqrt()
            } else {
                0.0
            };
            Prediction {
                mean,
                sd,
                k: vals.len(),
            }
        })
        .collect())
}

/// `x` as a `--set` value: the shorter of its plain (`50`, `0.25`) and exponent (`5e-7`,
/// `1e300`) forms, the plain one on a tie, so that a tiny or huge number does not run to
/// hundreds of digits in a case and its messages.
pub(crate) fn number_text(x: f64) -> String {
    let plain = x.to_string();
    let short = format!("{x:?}");
    if short.len() < plain.len() {
        short
    } else {
        plain
    }
}

/// The case `model` runs for measurement `m` with run seed `seed`: the model's settings for the
/// row's variety, the row's conditions winning.
fn case_spec(m: &Measurement, model: &Model, profile: &str, seed: u64) -> CaseSpec {
    let mut set = model.sets_for(&m.variety);
    for (k, v) in &m.conditions {
        set.retain(|s| !s.starts_with(&format!("{k}=")));
        set.push(format!("{k}={}", number_text(*v)));
    }
    CaseSpec {
        rig: m.rig.clone(),
        variety: m.variety.clone(),
        spheres: model.spheres_for(m),
        profile: profile.to_string(),
        seed,
        set,
    }
}

/// One resolved parameter of the model's first replicate at `m`'s condition (the value the
/// rig ran with, its default filled in), from the store; `None` if that run failed.
///
/// # Errors
///
/// As [`predict`].
pub fn resolved(
    m: &Measurement,
    model: &Model,
    store: &Path,
    key: &str,
) -> Result<Option<Value>, String> {
    let profile = model.profile.clone().unwrap_or_else(|| "fast".into());
    let spec = case_spec(m, model, &profile, *model.seeds().start());
    let r = run_cases(store, &[spec], 1)?;
    Ok(r[0].as_ref().map(|v| v["parameters"][key]["value"].clone()))
}

/// One measured quantity at one condition.
#[derive(Clone, Debug, PartialEq)]
pub struct Measurement {
    /// 1-based line of the CSV.
    pub line: usize,
    /// Rig.
    pub rig: String,
    /// Variety key.
    pub variety: String,
    /// Spheres, if the row fixes them.
    pub spheres: Option<usize>,
    /// Condition: rig parameter → value.
    pub conditions: BTreeMap<String, f64>,
    /// Output key.
    pub quantity: String,
    /// Measured mean.
    pub mean: f64,
    /// Measured standard deviation.
    pub sd: f64,
    /// Number of measurements.
    pub n: f64,
}

/// A rig's parameter keys and output keys.
pub type RigNames = (Vec<String>, Vec<String>);

/// Parse a measurements CSV ([`crate::table`]: RFC 4180 quoting, empty rows skipped), checking
/// rigs, quantities and condition parameters against `chufa rigs RIG --json` (`info` looks a
/// rig up).
pub fn read_measurements(
    text: &str,
    file: &str,
    info: &mut dyn FnMut(&str) -> Result<RigNames, String>,
) -> Result<Vec<Measurement>, String> {
    let table = crate::table::read(text, b',')
        .map_err(|e| format!("{file}: {e}"))?
        .ok_or_else(|| {
            format!("{file}: empty file (a header rig,variety,...,quantity,mean,sd,n is needed)")
        })?;
    let (head, cols) = (table.header_line, table.header);
    // A spreadsheet in a comma-decimal locale saves "CSV" with semicolons (and 118,23).
    if let [only] = cols.as_slice()
        && let Some(sep) = [';', '\t'].into_iter().find(|&c| only.contains(c))
    {
        return Err(format!(
            "{file}: line {}: the columns are separated by {}, not commas; save the sheet as comma-separated values with a point as the decimal mark (118.23)",
            head,
            if sep == ';' { "semicolons" } else { "tabs" }
        ));
    }
    for (k, c) in cols.iter().enumerate() {
        if let Some(first) = cols[..k].iter().position(|d| d == c) {
            return Err(format!(
                "{file}: line {head}, column {}: {c:?} repeats column {} (one column per name)",
                k + 1,
                first + 1
            ));
        }
    }
    for need in ["rig", "variety", "quantity", "mean", "sd", "n"] {
        if !cols.iter().any(|c| c == need) {
            return Err(format!(
                "{file}: line {head}: no `{need}` column (have: {})",
                cols.join(", ")
            ));
        }
    }
    let idx = |name: &str| cols.iter().position(|c| c == name);
    let fixed = ["rig", "variety", "spheres", "quantity", "mean", "sd", "n"];
    let mut rigs: BTreeMap<String, RigNames> = BTreeMap::new();
    let mut out: Vec<Measurement> = Vec::new();
    for row in &table.rows {
        let line = row.line;
        let cells: Vec<&str> = row.cells.iter().map(String::as_str).collect();
        if cells.len() != cols.len() {
            return Err(format!(
                "{file}: line {line}: {} cells, the header has {}",
                cells.len(),
                cols.len()
            ));
        }
        let at = |name: &str| idx(name).map(|k| (k, cells[k]));
        let num = |name: &str| -> Result<Option<f64>, String> {
            match at(name) {
                None => Ok(None),
                Some((_, "")) => Ok(None),
                Some((k, t)) => t
                    .replace('−', "-")
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .map(Some)
                    .ok_or_else(|| {
                        format!(
                            "{file}: line {line}, column {} ({name}): {t:?} is not a number",
                            k + 1
                        )
                    }),
            }
        };
        let rig = at("rig").map(|c| c.1.to_string()).unwrap_or_default();
        if !rigs.contains_key(&rig) {
            let got = info(&rig).map_err(|e| {
                format!(
                    "{file}: line {line}, column {} (rig): {e}",
                    idx("rig").unwrap_or(0) + 1
                )
            })?;
            rigs.insert(rig.clone(), got);
        }
        let (params, outputs) = &rigs[&rig];
        let quantity = at("quantity").map(|c| c.1.to_string()).unwrap_or_default();
        if !outputs.contains(&quantity) {
            return Err(format!(
                "{file}: line {line}, column {} (quantity): {quantity:?} is not an output of {rig} ({})",
                idx("quantity").unwrap_or(0) + 1,
                closest_and_valid(&quantity, outputs)
            ));
        }
        let mut conditions = BTreeMap::new();
        for (k, c) in cols.iter().enumerate() {
            if fixed.contains(&c.as_str()) || cells[k].is_empty() {
                continue;
            }
            if !params.contains(c) {
                return Err(format!(
                    "{file}: line {head}, column {} ({c}): not a parameter of {rig} ({})",
                    k + 1,
                    closest_and_valid(c, params)
                ));
            }
            conditions.insert(c.clone(), num(c)?.unwrap_or(f64::NAN));
        }
        let mean = num("mean")?.ok_or_else(|| format!("{file}: line {line}: `mean` is empty"))?;
        let sd = num("sd")?.ok_or_else(|| format!("{file}: line {line}: `sd` is empty"))?;
        let n = num("n")?.ok_or_else(|| format!("{file}: line {line}: `n` is empty"))?;
        if sd <= 0.0 {
            return Err(format!(
                "{file}: line {line}, column {} (sd): {sd} must be above 0",
                idx("sd").unwrap_or(0) + 1
            ));
        }
        if n < 1.0 || n.fract() != 0.0 {
            return Err(format!(
                "{file}: line {line}, column {} (n): {n} is not a count of measurements (valid: \
                 a whole number, at least 1)",
                idx("n").unwrap_or(0) + 1
            ));
        }
        let m = Measurement {
            line,
            rig,
            variety: at("variety").map(|c| c.1.to_string()).unwrap_or_default(),
            spheres: match num("spheres")? {
                None => None,
                Some(x) if (1.0..=16.0).contains(&x) && x.fract() == 0.0 => Some(x as usize),
                Some(x) => {
                    return Err(format!(
                        "{file}: line {line}, column {} (spheres): {x} is not a sphere count (1 to 16)",
                        idx("spheres").unwrap_or(0) + 1
                    ));
                }
            },
            conditions,
            quantity,
            mean,
            sd,
            n,
        };
        if chufa_seeds::by_key(&m.variety).is_none() {
            return Err(format!(
                "{file}: line {line}, column {} (variety): {:?} is not known (valid: jinong1, jinong2, jinong3)",
                idx("variety").unwrap_or(0) + 1,
                m.variety
            ));
        }
        if let Some(d) = out.iter().find(|o| {
            o.rig == m.rig
                && o.variety == m.variety
                && o.spheres == m.spheres
                && o.conditions == m.conditions
                && o.quantity == m.quantity
        }) {
            return Err(format!(
                "{file}: line {line} repeats line {} (same rig, variety, conditions and quantity)",
                d.line
            ));
        }
        out.push(m);
    }
    if out.is_empty() {
        return Err(format!("{file}: no measurement rows"));
    }
    // A column left empty on every row is checked nowhere above, and a misspelt condition
    // would then be ignored.
    for (k, c) in cols.iter().enumerate() {
        if !fixed.contains(&c.as_str()) && !rigs.values().any(|(params, _)| params.contains(c)) {
            let all: Vec<String> = rigs.values().flat_map(|(p, _)| p.clone()).collect();
            return Err(format!(
                "{file}: line {head}, column {} ({c}): not a parameter of {} ({})",
                k + 1,
                rigs.keys().cloned().collect::<Vec<_>>().join(" or "),
                closest_and_valid(c, &all)
            ));
        }
    }
    Ok(out)
}

/// A compared row.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Row {
    /// Rig.
    pub rig: String,
    /// Variety.
    pub variety: String,
    /// Quantity.
    pub quantity: String,
    /// Conditions.
    pub conditions: BTreeMap<String, f64>,
    /// Measured mean, sd, n.
    pub measured: Value,
    /// Predicted mean, sd, replicates.
    pub predicted: Value,
    /// z-score.
    pub z: f64,
    /// |z| > 2.
    pub fails: bool,
    /// Welch–Satterthwaite degrees of freedom of z (`null`: both sds exact, z normal).
    pub dof: Option<f64>,
    /// Two-sided p of z under Student's t with `dof` (normal when `dof` is null).
    pub p_value: f64,
}

/// The whole comparison.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Comparison {
    /// Rows.
    pub rows: Vec<Row>,
    /// RMSE of (predicted − measured) / sd over all rows.
    pub rmse: f64,
    /// The same RMSE for each quantity's rows.
    pub rmse_per_quantity: BTreeMap<String, f64>,
    /// Σ z² / rows.
    pub chi2_per_dof: f64,
    /// Rows with |z| > 2 (or without a prediction).
    pub failures: usize,
    /// Rows whose simulations all failed (left out of the totals).
    pub missing: usize,
}

/// Simulate `model` at every measurement's condition and compare.
pub fn compare(
    meas: &[Measurement],
    model: &Model,
    store: &Path,
    jobs: usize,
) -> Result<Comparison, String> {
    let reps = model.replicates.unwrap_or(3);
    if reps < 2 {
        return Err(format!(
            "replicates = {reps}: at least 2 seeds per condition are needed for the predicted sd"
        ));
    }
    let preds = predict(meas, model, store, jobs)?;
    Ok(comparison(meas, &preds))
}

/// The z-score of a prediction against a measurement: the difference of the two means over
/// their combined standard error (NaN when nothing was predicted).
pub fn z_score(m: &Measurement, p: &Prediction) -> f64 {
    if p.k == 0 {
        return f64::NAN;
    }
    let (a, b) = variance_terms(m, p);
    (p.mean - m.mean) / (a + b).sqrt()
}

/// The squared standard errors of the measured and the predicted mean, sd²/n and sd²/k (0 for
/// a prediction of no replicates): the two terms of z's denominator.
fn variance_terms(m: &Measurement, p: &Prediction) -> (f64, f64) {
    let b = if p.k > 0 {
        p.sd * p.sd / p.k as f64
    } else {
        0.0
    };
    (m.sd * m.sd / m.n, b)
}

/// Welch–Satterthwaite degrees of freedom of [`z_score`]'s denominator, `None` when neither
/// side's sd was estimated from more than one value (`n` = 1, or one replicate): then z is
/// taken as normal. With four replicates a side z has about 5 to 6 degrees of freedom, so
/// |z| > 2 happens about one time in ten when the model is right, not one in twenty; `fails`
/// keeps the |z| > 2 the measurements' users script against, and `p_value` says how rare.
pub fn welch_dof(m: &Measurement, p: &Prediction) -> Option<f64> {
    let (a, b) = variance_terms(m, p);
    let term = |v: f64, count: f64| {
        if count > 1.0 {
            v * v / (count - 1.0)
        } else {
            0.0
        }
    };
    let den = term(a, m.n) + term(b, p.k as f64);
    let dof = (a + b).powi(2) / den;
    (den > 0.0 && dof.is_finite()).then_some(dof)
}

/// Two-sided p of `z` under Student's t with `dof` degrees of freedom (normal for `None`).
pub fn two_sided_p(z: f64, dof: Option<f64>) -> f64 {
    if !z.is_finite() {
        return f64::NAN;
    }
    let tail = match dof.and_then(|v| StudentsT::new(0.0, 1.0, v).ok()) {
        Some(t) => t.cdf(-z.abs()),
        None => Normal::standard().cdf(-z.abs()),
    };
    2.0 * tail
}

/// Rows and totals from predictions already made.
pub fn comparison(meas: &[Measurement], preds: &[Prediction]) -> Comparison {
    let mut rows = Vec::new();
    for (m, p) in meas.iter().zip(preds) {
        let (mean, sd) = (p.mean, p.sd);
        let z = z_score(m, p);
        let dof = welch_dof(m, p);
        rows.push(Row {
            rig: m.rig.clone(),
            variety: m.variety.clone(),
            quantity: m.quantity.clone(),
            conditions: m.conditions.clone(),
            measured: json!({"mean": m.mean, "sd": m.sd, "n": m.n}),
            predicted: json!({"mean": mean, "sd": sd, "replicates": p.k}),
            z,
            fails: z.is_nan() || z.abs() > 2.0,
            dof,
            p_value: two_sided_p(z, dof),
        });
    }
    // Totals over the rows that have predictions; rows whose every replicate failed are
    // counted apart, never folded in as NaN.
    let have: Vec<usize> = (0..rows.len()).filter(|&i| rows[i].z.is_finite()).collect();
    let n = have.len() as f64;
    let rmse = (have
        .iter()
        .map(|&i| {
            let p = rows[i].predicted["mean"].as_f64().unwrap_or(f64::NAN);
            ((p - meas[i].mean) / meas[i].sd).powi(2)
        })
        .sum::<f64>()
        / n)
        .sqrt();
    let chi2 = have.iter().map(|&i| rows[i].z * rows[i].z).sum::<f64>() / n;
    let failures = rows.iter().filter(|r| r.fails).count();
    let missing = rows.len() - have.len();
    let mut per: BTreeMap<String, (f64, f64)> = BTreeMap::new();
    for &i in &have {
        let e = per.entry(meas[i].quantity.clone()).or_default();
        e.0 += ((preds[i].mean - meas[i].mean) / meas[i].sd).powi(2);
        e.1 += 1.0;
    }
    Comparison {
        rows,
        rmse,
        rmse_per_quantity: per
            .into_iter()
            .map(|(k, (s, n))| (k, (s / n).sqrt()))
            .collect(),
        chi2_per_dof: chi2,
        failures,
        missing,
    }
}

/// Read and check a measurements CSV, rigs and keys looked up from the runner's tables.
///
/// # Errors
///
/// The file, line and column at fault.
pub fn load_measurements(path: &Path) -> Result<Vec<Measurement>, String> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| format!("{file}: {e}"))?;
    let mut lookup = |rig: &str| -> Result<RigNames, String> {
        let i = rig_info(rig)?;
        Ok((i.keys(), i.outputs.clone()))
    };
    read_measurements(&text, &file, &mut lookup)
}

/// Read a model file.
pub fn read_model(path: &Path) -> Result<Model, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let m: Model = toml::from_str(&text)
        .map_err(|e| format!("{}: {}", path.display(), e.to_string().trim()))?;
    m.check().map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(m)
}

pub(crate) fn plots(c: &Comparison, dir: &Path) -> Result<(), String> {
    crate::files::make_dir(dir)?;
    let pts: Vec<(f64, f64, f64)> = c
        .rows
        .iter()
        .map(|r| {
            (
                r.measured["mean"].as_f64().unwrap_or(f64::NAN),
                r.predicted["mean"].as_f64().unwrap_or(f64::NAN),
                r.predicted["sd"].as_f64().unwrap_or(0.0),
            )
        })
        .collect();
    let lo = pts
        .iter()
        .map(|p| p.0.min(p.1))
        .fold(f64::INFINITY, f64::min);
    let hi = pts
        .iter()
        .map(|p| p.0.max(p.1))
        .fold(f64::NEG_INFINITY, f64::max);
    let series: Vec<Series<'_>> = vec![
        ("predicted vs measured", "#1f77b4", pts),
        ("parity", "#7f7f7f", vec![(lo, lo, 0.0), (hi, hi, 0.0)]),
    ];
    let svg = xy_svg("Parity", "measured", "predicted", &series);
    crate::files::write_atomic(&dir.join("parity.svg"), svg.as_bytes())
        .map_err(|e| e.to_string())?;
    let conds: Vec<String> = c
        .rows
        .iter()
        .flat_map(|r| r.conditions.keys().cloned())
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    for k in conds {
        let mut pts: Vec<(f64, f64, f64)> = c
            .rows
            .iter()
            .filter_map(|r| Some((*r.conditions.get(&k)?, r.z, 0.0)))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (x0, x1) = (
            pts.first().map_or(0.0, |p| p.0),
            pts.last().map_or(1.0, |p| p.0),
        );
        // A condition every row shares (a protocol setting such as the shear displacement)
        // cannot show where the model fails: no plot of one column of points.
        if x0 == x1 {
            continue;
        }
        let series: Vec<Series<'_>> = vec![
            ("z", "#d62728", pts),
            ("z = +2", "#7f7f7f", vec![(x0, 2.0, 0.0), (x1, 2.0, 0.0)]),
            ("z = -2", "#7f7f7f", vec![(x0, -2.0, 0.0), (x1, -2.0, 0.0)]),
        ];
        let svg = xy_svg(&format!("Residuals against {k}"), &k, "z", &series);
        crate::files::write_atomic(&dir.join(format!("residuals_{k}.svg")), svg.as_bytes())
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// Run `chufa compare`.
pub fn compare_cmd(a: CompareArgs) -> Result<ExitCode, String> {
    let meas = load_measurements(&a.measurements)?;
    let model = match &a.model {
        Some(p) => read_model(p)?,
        None => Model::default(),
    };
    if let Some(dir) = &a.plot {
        crate::files::make_dir(dir).map_err(|e| format!("--plot {e}"))?;
    }
    let c = compare(&meas, &model, &a.store, a.jobs)?;
    if let Some(dir) = &a.plot {
        plots(&c, dir)?;
    }
    let code = if c.missing > 0 {
        eprintln!(
            "error: {} of {} rows have no prediction (every simulation of them failed; see above)",
            c.missing,
            c.rows.len()
        );
        ExitCode::from(3)
    } else {
        ExitCode::SUCCESS
    };
    if a.json {
        crate::outln!(
            "{}",
            serde_json::to_string_pretty(&c).expect("serialisable")
        );
        return Ok(code);
    }
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<14} {:<9} {:<28} {:<28} {:>16} {:>16} {:>7}  fails",
        "rig", "variety", "quantity", "conditions", "measured", "predicted", "z"
    );
    for r in &c.rows {
        let cond: Vec<String> = r
            .conditions
            .iter()
            .map(|(k, v)| format!("{k}={}", number_text(*v)))
            .collect();
        let _ = writeln!(
            s,
            "{:<14} {:<9} {:<28} {:<28} {:>8.2} ± {:<6.2} {:>8.2} ± {:<6.2} {:>7.2}  {}",
            r.rig,
            r.variety,
            r.quantity,
            cond.join(" "),
            r.measured["mean"].as_f64().unwrap_or(f64::NAN),
            r.measured["sd"].as_f64().unwrap_or(f64::NAN),
            r.predicted["mean"].as_f64().unwrap_or(f64::NAN),
            r.predicted["sd"].as_f64().unwrap_or(f64::NAN),
            r.z,
            if r.fails { "FAILS" } else { "" }
        );
    }
    for (q, e) in &c.rmse_per_quantity {
        let _ = writeln!(s, "rmse of {q}: {e:.3}");
    }
    let _ = writeln!(
        s,
        "rmse {:.3} (in units of each row's sd), chi2 per dof {:.3}, {} of {} rows fail (|z| > 2)",
        c.rmse,
        c.chi2_per_dof,
        c.failures,
        c.rows.len()
    );
    let weak = c
        .rows
        .iter()
        .filter(|r| r.fails && r.p_value >= 0.05)
        .count();
    if weak > 0 {
        let _ = writeln!(
            s,
            "{weak} of the {} failing rows {} p >= 0.05 under Student's t with z's Welch degrees of freedom (`p_value` in --json): with few seeds a side |z| > 2 is commoner than one time in twenty",
            c.failures,
            if weak == 1 { "has" } else { "have" }
        );
    }
    crate::out!("{s}");
    Ok(code)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A measured row of a pile's angle (the rig and quantity do not matter here).
    pub(crate) fn row(mean: f64, sd: f64, n: f64) -> Measurement {
        Measurement {
            line: 2,
            rig: "pile".into(),
            variety: "jinong1".into(),
            spheres: None,
            conditions: BTreeMap::new(),
            quantity: "angle_of_repose_deg".into(),
            mean,
            sd,
            n,
        }
    }

    #[test]
    fn set_values_are_short_and_read_back_to_the_same_number() {
        for (x, text) in [
            (50.0, "50"),
            (0.25, "0.25"),
            (2.6e8, "260000000"),
            (5e-7, "5e-7"),
            (1e300, "1e300"),
            (-1e-300, "-1e-300"),
        ] {
            assert_eq!(number_text(x), text);
            assert_eq!(text.parse::<f64>().unwrap().to_bits(), x.to_bits());
        }
    }

    /// Welch–Satterthwaite by hand: sds 1 and 1, n = 8 and k = 4, give a = 1/8, b = 1/4 and
    /// ν = (3/8)² / ((1/8)²/7 + (1/4)²/3) = 6.0968; the two-sided p at the tabulated t₀.₉₇₅
    /// quantiles is 0.05 (5 dof: 2.5706; normal: 1.95996), to the tables' 4–5 digits.
    #[test]
    fn z_has_welch_degrees_of_freedom_and_a_t_p_value() {
        let m = |sd: f64, n: f64| row(30.0, sd, n);
        let p = |sd: f64, k: usize| Prediction { mean: 31.0, sd, k };
        let dof = welch_dof(&m(1.0, 8.0), &p(1.0, 4)).unwrap();
        assert!((dof - 6.0968).abs() < 1e-4, "{dof}");
        // One measurement with its stated sd and an exact prediction: nothing estimated.
        assert_eq!(welch_dof(&m(1.0, 1.0), &p(0.0, 4)), None);
        assert_eq!(welch_dof(&m(1.0, 1.0), &p(1.0, 1)), None);
        // Only the prediction's sd estimated: its k − 1 degrees of freedom.
        let only = welch_dof(&m(0.0, 1.0), &p(1.0, 4)).unwrap();
        assert!((only - 3.0).abs() < 1e-12, "{only}");
        assert!((two_sided_p(2.5706, Some(5.0)) - 0.05).abs() < 2e-5);
        assert!((two_sided_p(-1.95996, None) - 0.05).abs() < 2e-6);
        assert!(two_sided_p(f64::NAN, None).is_nan());
        // z = 2.5 is a one-in-80 event for a normal (p 0.0124), but with four seeds a side
        // (6.1 dof) one in 22 (t tables: 0.0465 at 6 dof, 0.0449 at 6.2 by interpolation).
        assert!((two_sided_p(2.5, None) - 0.012419).abs() < 1e-5);
        let pt = two_sided_p(2.5, Some(dof));
        assert!(pt > 0.044 && pt < 0.047, "{pt}");
    }

    fn model(text: &str) -> Result<Model, String> {
        let m: Model = toml::from_str(text).map_err(|e| e.to_string())?;
        m.check()?;
        Ok(m)
    }

    #[test]
    fn effect_sections_become_the_runs_parameters_and_a_variety_entry_wins() {
        let m = model(
            "[parameters]\n\"jinong2/seed_seed.adhesion_j_m2\" = 50\n\
             [effects.adhesion]\nseed_seed_j_m2 = 400\n\
             [effects.liquid_bridge]\nseed_seed_volume_nl = 20\nseed_box_volume_nl = 5\n",
        )
        .unwrap();
        let j1 = m.sets_for("jinong1");
        for kv in [
            "seed_seed.adhesion_j_m2=400",
            "seed_box.adhesion_j_m2=0",
            "seed_seed.bridge_volume_nl=20",
            "seed_box.bridge_volume_nl=5",
        ] {
            assert!(j1.iter().any(|s| s == kv), "{kv} in {j1:?}");
        }
        assert!(
            m.sets_for("jinong2")
                .contains(&"seed_seed.adhesion_j_m2=50".to_string())
        );
        // A fit writes a key into its section, where the model has one.
        let mut fitted = m.clone();
        assert!(fitted.effects.set("seed_seed.bridge_volume_nl", 35.0));
        assert!(!fitted.effects.set("seed_seed.jkr_surface_energy_j_m2", 1.0));
        fitted.check().unwrap();
        assert!(
            fitted
                .sets_for("jinong1")
                .contains(&"seed_seed.bridge_volume_nl=35".to_string())
        );
        // Every key a section holds is set there.
        let mut all = Effects {
            cohesion: Some(Cohesion::default()),
            adhesion: Some(Adhesion::default()),
            jkr: Some(Jkr::default()),
            epsd_rolling: Some(EpsdRolling::default()),
            liquid_bridge: Some(LiquidBridge::default()),
            moisture_bridges: Some(MoistureBridges::default()),
        };
        for (_, k, _) in all.pairs() {
            assert!(all.set(k, 7.0), "{k}");
        }
        assert!(all.pairs().iter().all(|p| p.2 == 7.0));
        // Written and read back, the model is the same.
        let back: Model = toml::from_str(&toml::to_string_pretty(&m).unwrap()).unwrap();
        assert_eq!(back, m);
        assert!(Model::default().effects.is_none());
    }

    #[test]
    fn a_key_set_twice_or_an_unknown_effect_field_is_refused_by_name() {
        let e = model(
            "[parameters]\n\"seed_seed.jkr_surface_energy_j_m2\" = 1\n\
             [effects.jkr]\nseed_seed_surface_energy_j_m2 = 2\n",
        )
        .unwrap_err();
        assert!(
            e.contains("seed_seed.jkr_surface_energy_j_m2") && e.contains("[effects.jkr]"),
            "{e}"
        );
        let e = model("[effects.jkr]\nseed_seed_j_m2 = 2\n").unwrap_err();
        assert!(e.contains("seed_seed_j_m2"), "{e}");
        let e = model("[effects.magic]\nx = 1\n").unwrap_err();
        assert!(e.contains("magic"), "{e}");
    }
}
