//! The calibration commands: `chufa doe pb|steepest|bbd|ccd` build a design (printed as CSV, or
//! run as a campaign of rig cases with `--run`), `chufa anova` analyses a screening design,
//! `chufa rsm` fits second-order response surfaces and finds the parameters that match measured
//! responses, and `chufa case run` runs one case of a campaign (what a cluster scheduler calls).
//!
//! # Factors files
//!
//! ```toml
//! [[factor]]
//! name = "seed_seed.static_friction"   # a parameter key as `--set` takes it
//! low = 0.15
//! high = 0.55
//! unit = "1"                           # optional, for display
//! ```
//!
//! # Campaign store
//!
//! ```text
//! STORE/cases/<hash>.json     one case: rig, variety, spheres, profile, seed and its --set list
//! STORE/results/<hash>.json   what `chufa run RIG --json` printed for it (written on success)
//! STORE/design.csv            the design
//! STORE/replicates.csv        one row per design run and replicate
//! STORE/results.csv           one row per design run, responses averaged over the replicates
//! ```
//!
//! The hash is FNV-1a (64 bits, 16 hex digits) of the case's canonical JSON text, which is also
//! the exact content of its case file. A case whose result file exists is never run again, so an
//! interrupted campaign resumes where it stopped when the same command is run again.

use crate::checkpoint::fnv1a64;
use crate::doe::{self, Anova, ErrorSource, FactorEffect, PathPoint, Quadratic, ResultsTable};
use crate::files::write_atomic;
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};
use statrs::distribution::FisherSnedecor;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::io::{IsTerminal, Write as _};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Mutex, MutexGuard, PoisonError};

// ------------------------------------------------------------------------------------------------
// Command-line interface
// ------------------------------------------------------------------------------------------------

/// `chufa doe`: build a design of experiments.
#[derive(clap::Args)]
pub struct DoeArgs {
    /// The design to build.
    #[command(subcommand)]
    pub design: DoeCommand,
}

/// The designs `chufa doe` builds.
#[derive(clap::Subcommand)]
pub enum DoeCommand {
    /// Plackett–Burman screening design: CSV on stdout (levels in their units, dummies ±1), or
    /// a campaign with --run.
    Pb(PbArgs),
    /// Path of steepest ascent from a screening ANOVA (`chufa anova --json`), or, with
    /// --results, where a finished path meets a measured target.
    Steepest(SteepestArgs),
    /// Box–Behnken design (3 to 7 factors) in the factors' units.
    Bbd(BbdArgs),
    /// Central composite design (2 to 8 factors) in the factors' units.
    Ccd(CcdArgs),
}

/// `chufa doe pb`.
#[derive(clap::Args)]
pub struct PbArgs {
    /// The factors: a TOML file of `[[factor]]` tables with name, low, high and an optional unit.
    #[arg(long, value_name = "FACTORS.toml")]
    pub factors: PathBuf,
    /// Runs of the design: 12, 20 or 24.
    #[arg(long, default_value_t = 12, value_name = "N")]
    pub runs: usize,
    /// Dummy columns I1..Ik (default: every column the factors leave free, runs − 1 − factors).
    #[arg(long, value_name = "K")]
    pub dummies: Option<usize>,
    /// Running the design as a campaign.
    #[command(flatten)]
    pub campaign: CampaignArgs,
}

/// `chufa doe steepest`.
#[derive(clap::Args)]
pub struct SteepestArgs {
    /// The screening analysis, as `chufa anova --json` wrote it.
    #[arg(long, value_name = "ANOVA.json")]
    pub from: Option<PathBuf>,
    /// The factors with their screened ranges (the file of the screening design).
    #[arg(long, value_name = "FACTORS.toml")]
    pub factors: PathBuf,
    /// Significance level: the factors with p < alpha move along the path.
    #[arg(long, default_value_t = 0.05)]
    pub alpha: f64,
    /// Points on the path (the key factor crosses its whole range in equal steps).
    #[arg(long, default_value_t = 5, value_name = "N",
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(2..=1000))]
    pub points: usize,
    /// Evaluate a finished path instead: its results CSV (factor columns and the response).
    /// Needs --response Y and --target T.
    #[arg(long, value_name = "PATH.csv")]
    pub results: Option<PathBuf>,
    /// The measured value the response should reach (with --results).
    #[arg(long, value_name = "T")]
    pub target: Option<f64>,
    /// Running the path as a campaign.
    #[command(flatten)]
    pub campaign: CampaignArgs,
}

/// `chufa doe bbd`.
#[derive(clap::Args)]
pub struct BbdArgs {
    /// The factors: a TOML file of `[[factor]]` tables with name, low, high and an optional unit.
    #[arg(long, value_name = "FACTORS.toml")]
    pub factors: PathBuf,
    /// Centre runs.
    #[arg(long, default_value_t = 3, value_name = "N",
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(..=1000))]
    pub centre: usize,
    /// Running the design as a campaign.
    #[command(flatten)]
    pub campaign: CampaignArgs,
}

/// `chufa doe ccd`.
#[derive(clap::Args)]
pub struct CcdArgs {
    /// The factors: a TOML file of `[[factor]]` tables with name, low, high and an optional unit.
    #[arg(long, value_name = "FACTORS.toml")]
    pub factors: PathBuf,
    /// Centre runs.
    #[arg(long, default_value_t = 3, value_name = "N",
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(..=1000))]
    pub centre: usize,
    /// Axial distance: rotatable ((2^k)^(1/4), beyond low and high) or face (on the faces).
    #[arg(long, value_enum, default_value_t = CcdAlphaArg::Rotatable)]
    pub alpha: CcdAlphaArg,
    /// Running the design as a campaign.
    #[command(flatten)]
    pub campaign: CampaignArgs,
}

/// Axial distance of a central composite design.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum CcdAlphaArg {
    /// (2^k)^(1/4): the axial points lie beyond the low and high levels.
    Rotatable,
    /// 1: the axial points lie on the faces of the box (three levels per factor).
    Face,
}

/// Options that run a design's cases with a rig (`--run`) instead of printing its CSV.
#[derive(clap::Args)]
#[command(next_help_heading = "Campaign")]
pub struct CampaignArgs {
    /// Run the design's cases with a rig instead of printing the CSV (needs --rig and --store).
    #[arg(long)]
    pub run: bool,
    /// The rig that runs every case (see `chufa rigs`).
    #[arg(long, value_name = "RIG")]
    pub rig: Option<String>,
    /// The campaign folder: cases/, results/, design.csv, replicates.csv and results.csv.
    #[arg(long, value_name = "DIR")]
    pub store: Option<PathBuf>,
    /// Seed variety.
    #[arg(long, value_name = "V", default_value = "jinong1",
          value_parser = ["jinong1", "jinong2", "jinong3"])]
    pub variety: String,
    /// Spheres of the seed model (default as `chufa run`: 9 for direct-shear, 1 for the others).
    #[arg(long, value_name = "N")]
    pub spheres: Option<usize>,
    /// Time step and rates, as `chufa run --profile`.
    #[arg(long, value_name = "P", default_value = "fast", value_parser = ["fast", "paper"])]
    pub profile: String,
    /// Replicates of every design run; replicate r runs with --seed r.
    #[arg(long, value_name = "R", default_value_t = 3,
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=1000))]
    pub replicates: usize,
    /// Cases run at the same time.
    #[arg(long, value_name = "J", default_value_t = 2)]
    pub jobs: usize,
    /// A rig parameter fixed for every case, KEY=VALUE (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// A rig output to collect (repeatable or comma-separated; default: all outputs). With
    /// `doe steepest --results`: the one response along the path.
    #[arg(long = "response", value_name = "KEY", value_delimiter = ',')]
    pub response: Vec<String>,
    /// List the cases, how many are done and the estimated time; run nothing.
    #[arg(long)]
    pub dry_run: bool,
}

/// `chufa anova`: main-effects analysis of variance of a two-level screening design.
#[derive(clap::Args)]
pub struct AnovaArgs {
    /// The results: a CSV with a header; every column other than the response, the dummies and
    /// run/seed/replicate is a factor.
    #[arg(value_name = "RESULTS.csv")]
    pub results: PathBuf,
    /// The response column.
    #[arg(long, value_name = "Y")]
    pub response: String,
    /// Dummy columns whose pooled sums of squares are the error term, comma-separated
    /// ("none" for none; default: the columns named I1, I2, ...).
    #[arg(long, value_name = "I1,I2,...")]
    pub dummies: Option<String>,
    /// Print the analysis as one JSON object (what `doe steepest --from` reads).
    #[arg(long)]
    pub json: bool,
    /// Write a Pareto chart of the standardised effects to this SVG file.
    #[arg(long, value_name = "FILE.svg")]
    pub plot: Option<PathBuf>,
}

/// `chufa rsm`: second-order response surfaces and the parameters that match targets.
#[derive(clap::Args)]
pub struct RsmArgs {
    /// The results: a CSV with the factor columns and the response columns.
    #[arg(value_name = "RESULTS.csv")]
    pub results: PathBuf,
    /// The response column(s), comma-separated.
    #[arg(long, value_name = "Y", value_delimiter = ',', required = true)]
    pub response: Vec<String>,
    /// The factors with their ranges (the file of the design); models are fitted in coded units.
    #[arg(long, value_name = "FACTORS.toml")]
    pub factors: PathBuf,
    /// A measured value to match, RESPONSE=VALUE (repeatable: several responses at once).
    #[arg(long, value_name = "Y=VALUE")]
    pub target: Vec<String>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// `chufa case`: one case of a campaign.
#[derive(clap::Args)]
pub struct CaseArgs {
    /// What to do with the case.
    #[command(subcommand)]
    pub action: CaseCommand,
}

/// What `chufa case` does.
#[derive(clap::Subcommand)]
pub enum CaseCommand {
    /// Run one case and write its result to `STORE/results/<hash>.json`.
    Run {
        /// The case file, `STORE/cases/<hash>.json`.
        case: PathBuf,
    },
}

/// `chufa doe`: print a design as CSV, or run it as a campaign.
///
/// # Errors
///
/// A sentence naming the file, line, column or flag at fault, for exit code 2.
pub fn doe(a: DoeArgs) -> Result<ExitCode, String> {
    match a.design {
        DoeCommand::Pb(p) => pb(&p),
        DoeCommand::Steepest(s) => steepest(&s),
        DoeCommand::Bbd(b) => bbd(&b),
        DoeCommand::Ccd(c) => ccd(&c),
    }
}

// ------------------------------------------------------------------------------------------------
// Factors files
// ------------------------------------------------------------------------------------------------

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FactorsFile {
    #[serde(default)]
    factor: Vec<toml::Spanned<RawFactor>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFactor {
    name: Option<toml::Spanned<String>>,
    low: Option<toml::Spanned<f64>>,
    high: Option<toml::Spanned<f64>>,
    unit: Option<String>,
}

/// A factor of a factors file.
#[derive(Debug, Clone, PartialEq)]
struct FactorSpec {
    name: String,
    low: f64,
    high: f64,
    unit: String,
    /// 1-based line of its table in the factors file.
    line: usize,
}

fn read_text(path: &Path) -> Result<String, String> {
    std::fs::read_to_string(path)
        .map_err(|e| format!("{}: cannot read the file: {e}", path.display()))
}

/// 1-based line and column of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = text.get(..offset.min(text.len())).unwrap_or(text);
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().unwrap_or("").chars().count() + 1;
    (line, column)
}

fn load_factors(path: &Path) -> Result<Vec<FactorSpec>, String> {
    let text = read_text(path)?;
    parse_factors(&text, &path.display().to_string())
}

/// Reads and checks a factors file; errors name the file, line, column and field.
fn parse_factors(text: &str, file: &str) -> Result<Vec<FactorSpec>, String> {
    let parsed: FactorsFile = toml::from_str(text).map_err(|e| {
        let message = e.message().trim().to_string();
        match e.span() {
            Some(span) => {
                let (line, column) = line_col(text, span.start);
                format!("{file}: line {line}, column {column}: {message}")
            }
            None => format!("{file}: {message}"),
        }
    })?;
    if parsed.factor.is_empty() {
        return Err(format!(
            "{file}: there are no factors: add a [[factor]] table with name, low and high for each"
        ));
    }
    let at = |span: std::ops::Range<usize>| {
        let (line, column) = line_col(text, span.start);
        format!("{file}: line {line}, column {column}")
    };
    let mut factors: Vec<FactorSpec> = Vec::with_capacity(parsed.factor.len());
    for (i, table) in parsed.factor.iter().enumerate() {
        let number = i + 1;
        let (line, _) = line_col(text, table.span().start);
        let raw = table.get_ref();
        let missing = |field: &str| {
            format!(
                "{file}: line {line}: factor {number} has no `{field}` (every [[factor]] needs \
                 name, low and high)"
            )
        };
        let name = raw.name.as_ref().ok_or_else(|| missing("name"))?;
        let low = raw.low.as_ref().ok_or_else(|| missing("low"))?;
        let high = raw.high.as_ref().ok_or_else(|| missing("high"))?;
        let n = name.get_ref();
        if let Some(reason) = name_problem(n) {
            return Err(format!(
                "{}: name = {n:?} cannot be used: {reason}",
                at(name.span())
            ));
        }
        if let Some(first) = factors.iter().find(|f| f.name == *n) {
            return Err(format!(
                "{}: name = {n:?} appears twice (first in the [[factor]] on line {}): factor names must be distinct",
                at(name.span()),
                first.line
            ));
        }
        for (field, value) in [("low", low), ("high", high)] {
            let v = *value.get_ref();
            if !v.is_finite() {
                return Err(format!(
                    "{}: factor '{n}': {field} = {v} is not a finite number",
                    at(value.span())
                ));
            }
        }
        let (lo, hi) = (*low.get_ref(), *high.get_ref());
        if lo >= hi {
            return Err(format!(
                "{}: factor '{n}': low = {lo} must be below high = {hi}",
                at(low.span())
            ));
        }
        // Designs code the range as (x - centre) / half-width; an infinite width has no code.
        if !(hi - lo).is_finite() {
            return Err(format!(
                "{}: factor '{n}': high - low = {hi:e} - {lo:e} overflows a 64-bit float (valid: \
                 a finite width, below 1.8e308)",
                at(low.span())
            ));
        }
        factors.push(FactorSpec {
            name: n.clone(),
            low: lo,
            high: hi,
            unit: raw.unit.clone().unwrap_or_default(),
            line,
        });
    }
    Ok(factors)
}

/// Why a factor name cannot be a column of the design files, if it cannot.
fn name_problem(name: &str) -> Option<&'static str> {
    if name.is_empty() {
        Some("it is empty")
    } else if name.chars().any(char::is_whitespace) {
        Some("it contains white space")
    } else if name.contains([',', '"', '\'', '=']) {
        Some("it contains a comma, quote or equals sign")
    } else if is_bookkeeping(name) {
        Some("run, seed and replicate name bookkeeping columns")
    } else if is_dummy_name(name) {
        Some("I1, I2, ... name the dummy columns of screening designs")
    } else {
        None
    }
}

fn is_bookkeeping(name: &str) -> bool {
    ["run", "seed", "replicate"]
        .iter()
        .any(|word| name.eq_ignore_ascii_case(word))
}

/// `^I\d+$`.
fn is_dummy_name(name: &str) -> bool {
    name.strip_prefix('I')
        .is_some_and(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))
}

fn doe_factors(factors: &[FactorSpec]) -> Vec<doe::Factor> {
    factors
        .iter()
        .map(|f| doe::Factor::new(f.name.clone(), f.low, f.high))
        .collect()
}

// ------------------------------------------------------------------------------------------------
// Designs
// ------------------------------------------------------------------------------------------------

/// A design ready to print or run: factor levels in units, then dummy columns (±1).
struct Design {
    /// The factors file, for messages.
    file: String,
    factors: Vec<FactorSpec>,
    dummies: Vec<String>,
    /// One row per run: the factors' values, then the dummies'.
    rows: Vec<Vec<f64>>,
}

impl Design {
    /// A design from coded points (one value per factor), decoded to units.
    fn decoded(file: String, factors: Vec<FactorSpec>, coded: &[Vec<f64>]) -> Self {
        let rows = coded
            .iter()
            .map(|point| {
                point
                    .iter()
                    .zip(&factors)
                    .map(|(&c, f)| tidy(doe::decode(c, f.low, f.high)))
                    .collect()
            })
            .collect();
        Design {
            file,
            factors,
            dummies: Vec::new(),
            rows,
        }
    }

    fn columns(&self) -> Vec<String> {
        self.factors
            .iter()
            .map(|f| f.name.clone())
            .chain(self.dummies.iter().cloned())
            .collect()
    }

    /// `run,<factors>,<dummies>` and one line per run.
    fn csv(&self) -> String {
        let mut header = vec!["run".to_string()];
        header.extend(self.columns());
        let mut out = header.join(",");
        out.push('\n');
        for (i, row) in self.rows.iter().enumerate() {
            let mut cells = vec![(i + 1).to_string()];
            cells.extend(row.iter().map(f64::to_string));
            out.push_str(&cells.join(","));
            out.push('\n');
        }
        out
    }
}

/// `x` rounded to 12 significant digits, so that decoded levels print as 0.35, not
/// 0.35000000000000003.
fn tidy(x: f64) -> f64 {
    if x == 0.0 {
        return 0.0;
    }
    if !x.is_finite() {
        return x;
    }
    format!("{x:.11e}").parse().unwrap_or(x)
}

/// Writes to stdout, ignoring a closed pipe (`chufa doe pb ... | head`).
fn print_stdout(text: &str) {
    let mut out = std::io::stdout().lock();
    let _ = out.write_all(text.as_bytes());
    let _ = out.flush();
}

fn pb(a: &PbArgs) -> Result<ExitCode, String> {
    let file = a.factors.display().to_string();
    let factors = load_factors(&a.factors)?;
    if ![12, 20, 24].contains(&a.runs) {
        return Err(format!(
            "--runs {}: a Plackett–Burman design with that many runs is not available: choose \
             12, 20 or 24",
            a.runs
        ));
    }
    let columns = a.runs - 1;
    let k = factors.len();
    if k > columns {
        return Err(format!(
            "{file}: {k} factors are more than a {}-run Plackett–Burman design can screen (it \
             has runs − 1 = {columns} columns): use --runs 20 or 24, or fewer factors",
            a.runs
        ));
    }
    let dummies = a.dummies.unwrap_or(columns - k);
    if k + dummies > columns {
        return Err(format!(
            "--dummies {dummies}: {k} factors and {dummies} dummy columns need {} columns, but a \
             {}-run Plackett–Burman design has {columns}",
            k + dummies,
            a.runs
        ));
    }
    let table = doe::design_table(&doe_factors(&factors), a.runs, dummies)
        .map_err(|e| format!("{file}: {e}"))?;
    let design = Design {
        file,
        factors,
        dummies: table.columns[k..].to_vec(),
        rows: table.rows,
    };
    emit(&design, &a.campaign)
}

fn bbd(a: &BbdArgs) -> Result<ExitCode, String> {
    let file = a.factors.display().to_string();
    let factors = load_factors(&a.factors)?;
    let coded = doe::box_behnken(factors.len(), a.centre).map_err(|e| format!("{file}: {e}"))?;
    emit(&Design::decoded(file, factors, &coded), &a.campaign)
}

fn ccd(a: &CcdArgs) -> Result<ExitCode, String> {
    let file = a.factors.display().to_string();
    let factors = load_factors(&a.factors)?;
    let alpha = match a.alpha {
        CcdAlphaArg::Rotatable => doe::CcdAlpha::Rotatable,
        CcdAlphaArg::Face => doe::CcdAlpha::FaceCentred,
    };
    let coded = doe::central_composite(factors.len(), a.centre, alpha)
        .map_err(|e| format!("{file}: {e}"))?;
    if a.alpha == CcdAlphaArg::Rotatable {
        let distance = alpha.value(factors.len());
        let levels: Vec<String> = factors
            .iter()
            .map(|f| {
                format!(
                    "{} {} .. {}",
                    f.name,
                    tidy(doe::decode(-distance, f.low, f.high)),
                    tidy(doe::decode(distance, f.low, f.high))
                )
            })
            .collect();
        eprintln!(
            "note: the axial points of the rotatable design lie at ±{} coded units, beyond low \
             and high: {} (--alpha face keeps them inside)",
            sig(distance, 4),
            levels.join(", ")
        );
    }
    emit(&Design::decoded(file, factors, &coded), &a.campaign)
}

/// Prints the design's CSV, or runs it with `--run`.
fn emit(design: &Design, c: &CampaignArgs) -> Result<ExitCode, String> {
    if c.run {
        return run_campaign(design, c);
    }
    refuse_campaign_options(c, false)?;
    print_stdout(&design.csv());
    Ok(ExitCode::SUCCESS)
}

/// Campaign options without `--run` are a mistake, not something to ignore.
fn refuse_campaign_options(c: &CampaignArgs, response_allowed: bool) -> Result<(), String> {
    let mut given = Vec::new();
    if c.rig.is_some() {
        given.push("--rig");
    }
    if c.store.is_some() {
        given.push("--store");
    }
    if c.dry_run {
        given.push("--dry-run");
    }
    if !c.set.is_empty() {
        given.push("--set");
    }
    if !response_allowed && !c.response.is_empty() {
        given.push("--response");
    }
    if given.is_empty() {
        Ok(())
    } else {
        Err(format!(
            "{} only apply to a campaign: add --run (with --rig RIG --store DIR) to run the design",
            given.join(", ")
        ))
    }
}

// ------------------------------------------------------------------------------------------------
// Steepest ascent
// ------------------------------------------------------------------------------------------------

fn steepest(a: &SteepestArgs) -> Result<ExitCode, String> {
    let file = a.factors.display().to_string();
    let factors = load_factors(&a.factors)?;
    if let Some(results) = &a.results {
        if a.campaign.run {
            return Err(
                "--results evaluates a finished path; it cannot be combined with --run".to_string(),
            );
        }
        refuse_campaign_options(&a.campaign, true)?;
        return evaluate_path(a, &factors, results);
    }
    if a.target.is_some() {
        return Err(
            "--target needs --results PATH.csv (and --response Y): it evaluates a finished path"
                .to_string(),
        );
    }
    let from = a.from.as_ref().ok_or(
        "doe steepest needs --from ANOVA.json (what `chufa anova --json` wrote) to build a path, \
         or --results PATH.csv --response Y --target T to evaluate a finished one",
    )?;
    let anova = read_anova_json(from)?;
    let path =
        doe::steepest_ascent(&anova, &doe_factors(&factors), a.alpha, a.points).map_err(|e| {
            format!(
                "steepest ascent from {} with the factors of {file}: {e}",
                from.display()
            )
        })?;
    let moving: Vec<&str> = anova
        .significant(a.alpha)
        .iter()
        .map(|f| f.name.as_str())
        .collect();
    if let Some((key, others)) = moving.split_first() {
        let others = if others.is_empty() {
            String::new()
        } else {
            format!(", with {} following the gradient", others.join(", "))
        };
        eprintln!(
            "note: the path moves {key} (the key factor) across its range{others}; the other \
             factors stay at their centre"
        );
    }
    let rows = path
        .iter()
        .map(|point| point.iter().map(|(_, v)| tidy(*v)).collect())
        .collect();
    let design = Design {
        file,
        factors,
        dummies: Vec::new(),
        rows,
    };
    emit(&design, &a.campaign)
}

/// Rebuilds the analysis that `chufa anova --json` printed.
fn read_anova_json(path: &Path) -> Result<Anova, String> {
    let file = path.display().to_string();
    let text = read_text(path)?;
    let v: Value = serde_json::from_str(&text).map_err(|e| format!("{file}: not JSON: {e}"))?;
    let hint = "is it what `chufa anova --json` printed?";
    let factors_json = v["factors"]
        .as_array()
        .ok_or_else(|| format!("{file}: there is no `factors` list ({hint})"))?;
    let mut factors = Vec::with_capacity(factors_json.len());
    for (i, f) in factors_json.iter().enumerate() {
        let number = |key: &str| {
            f[key]
                .as_f64()
                .ok_or_else(|| format!("{file}: factors[{i}] has no number `{key}` ({hint})"))
        };
        let name = f["name"]
            .as_str()
            .ok_or_else(|| format!("{file}: factors[{i}] has no `name` ({hint})"))?;
        let coefficient = number("coefficient")?;
        let p_value = number("p_value")?;
        factors.push(FactorEffect {
            name: name.to_string(),
            effect: f["effect"].as_f64().unwrap_or(2.0 * coefficient),
            coefficient,
            sum_of_squares: f["sum_of_squares"].as_f64().unwrap_or(f64::NAN),
            f_value: f["f_value"].as_f64().unwrap_or(f64::NAN),
            p_value,
            low: f64::NAN,
            high: f64::NAN,
        });
    }
    let error_source = match v["error_source"].as_str() {
        Some("pure error") => ErrorSource::PureError,
        Some("residual") => ErrorSource::Residual,
        _ => ErrorSource::Dummies,
    };
    Ok(Anova {
        response: v["response"].as_str().unwrap_or("y").to_string(),
        runs: v["runs"].as_u64().map_or(0, |n| n as usize),
        factors,
        error_df: v["error_df"].as_u64().map_or(0, |n| n as usize),
        error_sum_of_squares: v["error_sum_of_squares"].as_f64().unwrap_or(f64::NAN),
        error_source,
        total_sum_of_squares: v["total_sum_of_squares"].as_f64().unwrap_or(f64::NAN),
        r_squared: v["r_squared"].as_f64().unwrap_or(f64::NAN),
        adj_r_squared: v["adj_r_squared"].as_f64(),
        pred_r_squared: v["pred_r_squared"].as_f64(),
        warnings: v["warnings"]
            .as_array()
            .map(|w| {
                w.iter()
                    .filter_map(|s| s.as_str().map(str::to_string))
                    .collect()
            })
            .unwrap_or_default(),
        pure_error: None,
    })
}

/// One point of a finished path: factor values and the mean response there.
struct EvaluatedPoint {
    setting: Vec<f64>,
    sum: f64,
    count: usize,
}

/// `doe steepest --results PATH.csv --response Y --target T`.
fn evaluate_path(
    a: &SteepestArgs,
    factors: &[FactorSpec],
    results: &Path,
) -> Result<ExitCode, String> {
    let response = match a.campaign.response.as_slice() {
        [one] => one.as_str(),
        [] => {
            return Err(
                "--results needs --response Y: the simulated response along the path".to_string(),
            );
        }
        more => {
            return Err(format!(
                "--results takes one --response, the response along the path (given: {})",
                more.join(", ")
            ));
        }
    };
    let target = a
        .target
        .ok_or("--results needs --target T: the measured value the response should reach")?;
    let file = results.display().to_string();
    let table = read_results(results)?;
    let find = |name: &str, what: &str| {
        table.column_index(name).ok_or_else(|| {
            format!(
                "{file}: there is no column '{name}' ({what}); the columns are: {}",
                table.columns.join(", ")
            )
        })
    };
    let columns = factors
        .iter()
        .map(|f| find(f.name.as_str(), "a factor of the factors file"))
        .collect::<Result<Vec<usize>, String>>()?;
    let y = find(response, "--response")?;

    // Replicated rows (the same setting) are averaged, in file order.
    let mut points: Vec<EvaluatedPoint> = Vec::new();
    for row in &table.rows {
        let setting: Vec<f64> = columns.iter().map(|&j| row[j]).collect();
        match points.iter_mut().find(|p| p.setting == setting) {
            Some(p) => {
                p.sum += row[y];
                p.count += 1;
            }
            None => points.push(EvaluatedPoint {
                setting,
                sum: row[y],
                count: 1,
            }),
        }
    }
    let responses: Vec<f64> = points.iter().map(|p| p.sum / p.count as f64).collect();

    let key = match &a.from {
        Some(from) => {
            let anova = read_anova_json(from)?;
            let significant = anova.significant(a.alpha);
            let first = significant.first().ok_or_else(|| {
                format!(
                    "{}: no factor is significant at alpha = {}, so there is no key factor",
                    from.display(),
                    a.alpha
                )
            })?;
            factors
                .iter()
                .position(|f| f.name == first.name)
                .ok_or_else(|| {
                    format!(
                        "{}: the key factor '{}' is not in {}",
                        from.display(),
                        first.name,
                        a.factors.display()
                    )
                })?
        }
        // The key factor crosses its whole range: the largest span in coded units.
        None => {
            let span = |j: usize| {
                let values = points.iter().map(|p| p.setting[j]);
                let lo = values.clone().fold(f64::INFINITY, f64::min);
                let hi = values.fold(f64::NEG_INFINITY, f64::max);
                (hi - lo) / (factors[j].high - factors[j].low)
            };
            (0..factors.len())
                .max_by(|&i, &j| span(i).total_cmp(&span(j)))
                .unwrap_or(0)
        }
    };
    let key_name = &factors[key].name;
    let key_values: Vec<f64> = points.iter().map(|p| p.setting[key]).collect();
    let b = doe::bracket(&key_values, &responses, target).map_err(|e| format!("{file}: {e}"))?;

    crate::outln!(
        "path of steepest ascent: {} points along {key_name} (the key factor); target {response} = {target}",
        points.len()
    );
    let mut rows = vec![vec![
        "point".to_string(),
        key_name.clone(),
        response.to_string(),
        "relative error".to_string(),
        String::new(),
    ]];
    for (i, ((value, y), error)) in key_values
        .iter()
        .zip(&responses)
        .zip(&b.relative_errors)
        .enumerate()
    {
        rows.push(vec![
            (i + 1).to_string(),
            sig(*value, 6),
            sig(*y, 6),
            format!("{:.2} %", 100.0 * error),
            if i == b.best {
                "best".to_string()
            } else {
                String::new()
            },
        ]);
    }
    crate::out!("{}", render_table(&rows, 0));
    crate::outln!(
        "best point: {} (relative error {:.2} %)",
        b.best + 1,
        100.0 * b.relative_errors[b.best]
    );
    match (b.interval, b.fraction, b.value) {
        (Some((i, j)), Some(fraction), Some(value)) => {
            crate::outln!("the target is bracketed by points {} and {}", i + 1, j + 1);
            crate::outln!(
                "interpolated optimum: {key_name} = {} ({} of the way along the path)",
                sig(value, 6),
                sig(fraction, 4)
            );
            let path: Vec<PathPoint> = points
                .iter()
                .map(|p| {
                    factors
                        .iter()
                        .zip(&p.setting)
                        .map(|(f, &v)| (f.name.clone(), v))
                        .collect()
                })
                .collect();
            let optimum =
                doe::interpolate_path(&path, fraction).map_err(|e| format!("{file}: {e}"))?;
            for ((name, value), f) in optimum.iter().zip(factors) {
                crate::outln!("  {name} = {}{}", sig(*value, 6), unit_suffix(&f.unit));
            }
        }
        _ => crate::outln!("the target is not bracketed by the path"),
    }
    crate::outln!(
        "at a bound of the screened range: {}",
        if b.at_bound { "yes" } else { "no" }
    );
    for w in &b.warnings {
        eprintln!("warning: {w}");
    }
    Ok(ExitCode::SUCCESS)
}

fn unit_suffix(unit: &str) -> String {
    if unit.is_empty() || unit == "1" {
        String::new()
    } else {
        format!(" {unit}")
    }
}

// ------------------------------------------------------------------------------------------------
// ANOVA
// ------------------------------------------------------------------------------------------------

fn read_results(path: &Path) -> Result<ResultsTable, String> {
    let text = read_text(path)?;
    doe::read_results_csv(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// `chufa anova`: the main-effects analysis of a two-level design.
///
/// # Errors
///
/// A sentence naming the file, line, column or column name at fault, for exit code 2.
pub fn anova(a: AnovaArgs) -> Result<ExitCode, String> {
    let file = a.results.display().to_string();
    let table = read_results(&a.results)?;
    if is_bookkeeping(&a.response) {
        return Err(format!(
            "{file}: --response {}: run, seed and replicate are bookkeeping columns, not responses",
            a.response
        ));
    }
    if table.column_index(&a.response).is_none() {
        return Err(format!(
            "{file}: --response {}: there is no such column; the columns are: {}",
            a.response,
            table.columns.join(", ")
        ));
    }
    let dummies: Vec<String> = match &a.dummies {
        Some(list) if list.trim().eq_ignore_ascii_case("none") => Vec::new(),
        Some(list) => list
            .split(',')
            .map(str::trim)
            .filter(|d| !d.is_empty())
            .map(str::to_string)
            .collect(),
        None => table
            .columns
            .iter()
            .filter(|c| is_dummy_name(c))
            .cloned()
            .collect(),
    };
    let (others, why) = other_responses(&table, &a.results, &a.response, &dummies);
    let table = if others.is_empty() {
        table
    } else {
        eprintln!(
            "note: left out {} as other responses, not factors ({why})",
            others.join(", ")
        );
        without_columns(table, &others)
    };
    let result =
        doe::anova_two_level(&table, &a.response, &dummies).map_err(|e| format!("{file}: {e}"))?;
    for w in &result.warnings {
        eprintln!("warning: {w}");
    }
    if let Some(path) = &a.plot {
        let svg = pareto_svg(&result)?;
        write_atomic(path, svg.as_bytes())
            .map_err(|e| format!("--plot {}: cannot write the chart: {e}", path.display()))?;
    }
    if a.json {
        let text = serde_json::to_string_pretty(&result).map_err(|e| e.to_string())?;
        print_stdout(&(text + "\n"));
    } else {
        print_stdout(&anova_text(&result));
    }
    Ok(ExitCode::SUCCESS)
}

/// Columns that are neither factors nor the response, dummies or bookkeeping: the other
/// outputs a campaign collected. A `design.csv` beside the results (a campaign store) names the
/// design's columns; otherwise a column that does not have exactly two levels cannot be a
/// factor of a two-level design.
fn other_responses(
    table: &ResultsTable,
    path: &Path,
    response: &str,
    dummies: &[String],
) -> (Vec<String>, String) {
    let candidate = |c: &String| c != response && !dummies.contains(c) && !is_bookkeeping(c);
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let design = dir.join("design.csv");
    let names = if design.as_path() == path {
        None
    } else {
        design_header(&design)
    };
    if let Some(names) =
        names.filter(|n| !n.is_empty() && n.iter().all(|c| table.columns.contains(c)))
    {
        let others = table
            .columns
            .iter()
            .filter(|c| candidate(c) && !names.contains(c))
            .cloned()
            .collect();
        return (
            others,
            format!("{} lists the design's columns", design.display()),
        );
    }
    let others = table
        .columns
        .iter()
        .enumerate()
        .filter(|(_, c)| candidate(c))
        .filter(|&(j, _)| {
            let mut values: Vec<f64> = table.rows.iter().map(|row| row[j]).collect();
            values.sort_by(f64::total_cmp);
            values.dedup();
            values.len() != 2
        })
        .map(|(_, c)| c.clone())
        .collect();
    (others, "they do not have exactly two levels".to_string())
}

/// The column names of a design CSV, without `run`.
fn design_header(path: &Path) -> Option<Vec<String>> {
    let text = std::fs::read_to_string(path).ok()?;
    let table = crate::table::read(&text, crate::table::delimiter_of(&text)).ok()??;
    Some(
        table
            .header
            .into_iter()
            .filter(|c| !c.eq_ignore_ascii_case("run"))
            .collect(),
    )
}

fn without_columns(table: ResultsTable, drop: &[String]) -> ResultsTable {
    let keep: Vec<usize> = (0..table.columns.len())
        .filter(|&j| !drop.contains(&table.columns[j]))
        .collect();
    ResultsTable {
        columns: keep.iter().map(|&j| table.columns[j].clone()).collect(),
        rows: table
            .rows
            .iter()
            .map(|row| keep.iter().map(|&j| row[j]).collect())
            .collect(),
    }
}

/// Rank of each factor by significance (1 = smallest p; ties by larger |effect|).
fn significance_ranks(a: &Anova) -> Vec<usize> {
    let mut order: Vec<usize> = (0..a.factors.len()).collect();
    order.sort_by(|&i, &j| {
        let (x, y) = (&a.factors[i], &a.factors[j]);
        x.p_value
            .total_cmp(&y.p_value)
            .then(y.effect.abs().total_cmp(&x.effect.abs()))
    });
    let mut ranks = vec![0; a.factors.len()];
    for (rank, &i) in order.iter().enumerate() {
        ranks[i] = rank + 1;
    }
    ranks
}

fn optional(value: Option<f64>) -> String {
    value.map_or_else(|| "n/a".to_string(), |v| sig(v, 4))
}

/// The analysis as a table like the screening study's Table 9.
fn anova_text(a: &Anova) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "Analysis of variance of {}: {} runs, main effects; error term: {} ({} df)",
        a.response, a.runs, a.error_source, a.error_df
    );
    out.push('\n');
    let ranks = significance_ranks(a);
    let mut rows = vec![vec![
        "Factor".to_string(),
        "Effect".to_string(),
        "Sum of squares".to_string(),
        "F".to_string(),
        "p".to_string(),
        String::new(),
        "Rank".to_string(),
    ]];
    for (f, rank) in a.factors.iter().zip(&ranks) {
        rows.push(vec![
            f.name.clone(),
            sig(f.effect, 4),
            sig(f.sum_of_squares, 5),
            sig(f.f_value, 4),
            p_text(f.p_value),
            stars(f.p_value).to_string(),
            rank.to_string(),
        ]);
    }
    out.push_str(&render_table(&rows, 1));
    out.push('\n');
    let total_df = a.runs.saturating_sub(1);
    let mse = a.mean_square_error();
    let source = [
        vec![
            "Source".to_string(),
            "df".to_string(),
            "Sum of squares".to_string(),
            "Mean square".to_string(),
        ],
        vec![
            format!("Error ({})", a.error_source),
            a.error_df.to_string(),
            sig(a.error_sum_of_squares, 5),
            sig(mse, 5),
        ],
        vec![
            "Total".to_string(),
            total_df.to_string(),
            sig(a.total_sum_of_squares, 5),
            String::new(),
        ],
    ];
    out.push_str(&render_table(&source, 1));
    out.push('\n');
    let _ = writeln!(
        out,
        "R² = {}, adjusted R² = {}, predicted R² = {}",
        sig(a.r_squared, 4),
        optional(a.adj_r_squared),
        optional(a.pred_r_squared)
    );
    let significant: Vec<&str> = a
        .significant(0.05)
        .iter()
        .map(|f| f.name.as_str())
        .collect();
    if significant.is_empty() {
        out.push_str("no factor is significant at alpha = 0.05\n");
    } else {
        let _ = writeln!(
            out,
            "significant at alpha = 0.05 (largest effect first): {}",
            significant.join(", ")
        );
    }
    out.push_str("(* p < 0.05, ** p < 0.01)\n");
    out
}

fn p_text(p: f64) -> String {
    if p < 1e-4 {
        "<0.0001".to_string()
    } else {
        format!("{p:.4}")
    }
}

fn stars(p: f64) -> &'static str {
    if p < 0.01 {
        "**"
    } else if p < 0.05 {
        "*"
    } else {
        ""
    }
}

/// Text columns: the first `left` left-aligned, the others right-aligned.
fn render_table(rows: &[Vec<String>], left: usize) -> String {
    let n = rows.iter().map(Vec::len).max().unwrap_or(0);
    let widths: Vec<usize> = (0..n)
        .map(|j| {
            rows.iter()
                .filter_map(|r| r.get(j))
                .map(|c| c.chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut out = String::new();
    for row in rows {
        let mut line = String::new();
        for (j, (cell, &w)) in row.iter().zip(&widths).enumerate() {
            if j > 0 {
                line.push_str("  ");
            }
            if j < left {
                let _ = write!(line, "{cell:<w$}");
            } else {
                let _ = write!(line, "{cell:>w$}");
            }
        }
        out.push_str(line.trim_end());
        out.push('\n');
    }
    out
}

/// `value` with `digits` significant digits (scientific notation for very small or large).
fn sig(value: f64, digits: usize) -> String {
    if value == 0.0 {
        return "0".to_string();
    }
    if !value.is_finite() {
        return value.to_string();
    }
    let magnitude = value.abs().log10().floor() as i64;
    if !(-4..9).contains(&magnitude) {
        let precision = digits.saturating_sub(1);
        return format!("{value:.precision$e}");
    }
    let decimals = (digits as i64 - 1 - magnitude).max(0) as usize;
    format!("{value:.decimals$}")
}

/// `sqrt(F_crit(1 − alpha; 1, df))`, the critical |t| of a two-sided test.
fn critical_t(df: usize, alpha: f64) -> Result<f64, String> {
    let dist = FisherSnedecor::new(1.0, df as f64).map_err(|_| {
        format!("the F distribution with (1, {df}) degrees of freedom is undefined")
    })?;
    Ok(crate::doe::f_critical(&dist, 1.0 - alpha).sqrt())
}

fn xml_escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A step of 1, 2 or 5 × 10^n giving about `target` ticks up to `max`.
fn tick_step(max: f64, target: f64) -> f64 {
    let raw = (max / target).max(f64::MIN_POSITIVE);
    let base = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * base)
        .find(|&s| s >= raw)
        .unwrap_or(10.0 * base)
}

/// The Pareto chart of standardised effects: horizontal bars of |t| = sqrt(F), largest first,
/// coloured by the sign of the effect, with the critical |t| at alpha = 0.05.
fn pareto_svg(a: &Anova) -> Result<String, String> {
    let alpha = 0.05;
    let t_crit = critical_t(a.error_df, alpha)?;
    let mut bars: Vec<(&str, f64, f64)> = a
        .factors
        .iter()
        .map(|f| (f.name.as_str(), f.f_value.max(0.0).sqrt(), f.effect))
        .collect();
    bars.sort_by(|x, y| y.1.total_cmp(&x.1));
    let longest = bars.iter().map(|b| b.0.chars().count()).max().unwrap_or(1);
    let w = 720.0;
    let row_h = 24.0;
    let x0 = (16.0 + 6.6 * longest as f64).max(60.0);
    let x1 = w - 70.0;
    let top = 58.0;
    let axis_y = top + row_h * bars.len() as f64;
    let h = axis_y + 70.0;
    let t_max = bars.iter().map(|b| b.1).fold(t_crit, f64::max).max(1e-12) * 1.08;
    let sx = |t: f64| x0 + t / t_max * (x1 - x0);

    let title = xml_escape(&format!(
        "Pareto chart of the standardised effects on {}",
        a.response
    ));
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" font-family=\"sans-serif\" font-size=\"11\">\n<rect width=\"{w}\" height=\"{h}\" fill=\"white\"/>\n<text x=\"10\" y=\"18\" font-size=\"13\">{title}</text>\n"
    );
    let _ = writeln!(
        s,
        "<text x=\"10\" y=\"34\" fill=\"#555\">{} runs; error term: {} ({} df); bars: |t| = sqrt(F)</text>",
        a.runs,
        xml_escape(a.error_source.as_str()),
        a.error_df
    );
    // Legend.
    let _ = writeln!(
        s,
        "<rect x=\"{:.1}\" y=\"26\" width=\"10\" height=\"10\" fill=\"steelblue\"/><text x=\"{:.1}\" y=\"35\">positive effect</text>",
        w - 230.0,
        w - 216.0
    );
    let _ = writeln!(
        s,
        "<rect x=\"{:.1}\" y=\"26\" width=\"10\" height=\"10\" fill=\"indianred\"/><text x=\"{:.1}\" y=\"35\">negative effect</text>",
        w - 120.0,
        w - 106.0
    );
    // Grid and axis.
    let step = tick_step(t_max, 6.0);
    let mut tick = 0.0;
    while tick <= t_max + 1e-12 {
        let x = sx(tick);
        let _ = writeln!(
            s,
            "<line x1=\"{x:.1}\" y1=\"{top:.1}\" x2=\"{x:.1}\" y2=\"{axis_y:.1}\" stroke=\"#eee\"/>\n<line x1=\"{x:.1}\" y1=\"{axis_y:.1}\" x2=\"{x:.1}\" y2=\"{:.1}\" stroke=\"#999\"/>\n<text x=\"{x:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{}</text>",
            axis_y + 4.0,
            axis_y + 16.0,
            sig(tick, 3)
        );
        tick += step;
    }
    let _ = writeln!(
        s,
        "<line x1=\"{x0:.1}\" y1=\"{axis_y:.1}\" x2=\"{x1:.1}\" y2=\"{axis_y:.1}\" stroke=\"#999\"/>\n<line x1=\"{x0:.1}\" y1=\"{top:.1}\" x2=\"{x0:.1}\" y2=\"{axis_y:.1}\" stroke=\"#999\"/>"
    );
    let _ = writeln!(
        s,
        "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">standardised effect |t|</text>",
        0.5 * (x0 + x1),
        axis_y + 34.0
    );
    // Bars.
    for (i, (name, t, effect)) in bars.iter().enumerate() {
        let y = top + row_h * i as f64;
        let colour = if *effect >= 0.0 {
            "steelblue"
        } else {
            "indianred"
        };
        let _ = writeln!(
            s,
            "<rect x=\"{x0:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"{colour}\"/>\n<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">{}</text>\n<text x=\"{:.1}\" y=\"{:.1}\">{}</text>",
            y + 4.0,
            (sx(*t) - x0).max(0.0),
            row_h - 8.0,
            x0 - 6.0,
            y + row_h / 2.0 + 4.0,
            xml_escape(name),
            sx(*t) + 4.0,
            y + row_h / 2.0 + 4.0,
            sig(*t, 3)
        );
    }
    // Critical value.
    let xc = sx(t_crit);
    let _ = writeln!(
        s,
        "<line x1=\"{xc:.1}\" y1=\"{:.1}\" x2=\"{xc:.1}\" y2=\"{axis_y:.1}\" stroke=\"crimson\" stroke-width=\"1.5\" stroke-dasharray=\"5,3\"/>\n<text x=\"{xc:.1}\" y=\"{:.1}\" text-anchor=\"middle\" fill=\"crimson\">{}</text>",
        top - 8.0,
        top - 11.0,
        xml_escape(&format!(
            "t crit = {} (alpha = {alpha}, {} df)",
            sig(t_crit, 4),
            a.error_df
        ))
    );
    s.push_str("</svg>\n");
    Ok(s)
}

// ------------------------------------------------------------------------------------------------
// Response surfaces
// ------------------------------------------------------------------------------------------------

fn parse_targets(list: &[String]) -> Result<Vec<(String, f64)>, String> {
    let mut out: Vec<(String, f64)> = Vec::new();
    for t in list {
        let (name, value) = t.split_once('=').ok_or_else(|| {
            format!("--target {t:?}: expected RESPONSE=VALUE, e.g. max_shear_stress_kpa=118.23")
        })?;
        let (name, value) = (name.trim(), value.trim());
        let x: f64 = value
            .parse()
            .map_err(|_| format!("--target {t}: {value:?} is not a number"))?;
        if !x.is_finite() || x == 0.0 {
            return Err(format!(
                "--target {t}: the target must be a finite, non-zero number (errors are relative \
                 to it)"
            ));
        }
        if name.is_empty() {
            return Err(format!("--target {t:?}: the response name is empty"));
        }
        if out.iter().any(|(n, _)| n == name) {
            return Err(format!("--target: '{name}' is given twice"));
        }
        out.push((name.to_string(), x));
    }
    Ok(out)
}

/// `chufa rsm`: quadratic models per response and, with targets, the best parameter set.
///
/// # Errors
///
/// A sentence naming the file, column or flag at fault, for exit code 2.
pub fn rsm(a: RsmArgs) -> Result<ExitCode, String> {
    let factors = load_factors(&a.factors)?;
    let file = a.results.display().to_string();
    let table = read_results(&a.results)?;
    let find = |name: &str, what: String| {
        table.column_index(name).ok_or_else(|| {
            format!(
                "{file}: there is no column '{name}' ({what}); the columns are: {}",
                table.columns.join(", ")
            )
        })
    };
    let mut factor_columns = Vec::with_capacity(factors.len());
    for f in &factors {
        factor_columns.push(find(
            f.name.as_str(),
            format!("factor of {} line {}", a.factors.display(), f.line),
        )?);
    }
    let targets = parse_targets(&a.target)?;
    let mut responses: Vec<String> = Vec::new();
    for r in a
        .response
        .iter()
        .map(|r| r.trim())
        .filter(|r| !r.is_empty())
    {
        if responses.iter().any(|known| known == r) {
            return Err(format!("--response: '{r}' is given twice"));
        }
        responses.push(r.to_string());
    }
    for (name, _) in &targets {
        if !responses.contains(name) {
            responses.push(name.clone());
        }
    }
    if responses.is_empty() {
        return Err("--response: name at least one response column".to_string());
    }

    let names: Vec<String> = factors.iter().map(|f| f.name.clone()).collect();
    let x: Vec<Vec<f64>> = table
        .rows
        .iter()
        .map(|row| {
            factors
                .iter()
                .zip(&factor_columns)
                .map(|(f, &j)| doe::encode(row[j], f.low, f.high))
                .collect()
        })
        .collect();
    let mut models: Vec<(String, Quadratic)> = Vec::with_capacity(responses.len());
    for r in &responses {
        let j = find(r.as_str(), "a response".to_string())?;
        let y: Vec<f64> = table.rows.iter().map(|row| row[j]).collect();
        let model = doe::fit_quadratic_named(&x, &y, &names)
            .map_err(|e| format!("{file}: response '{r}': {e}"))?;
        models.push((r.clone(), model));
    }

    let optimum = if targets.is_empty() {
        None
    } else {
        let surfaces: Vec<(&Quadratic, f64, f64)> = targets
            .iter()
            .filter_map(|(name, target)| {
                models
                    .iter()
                    .find(|(r, _)| r == name)
                    .map(|(_, m)| (m, *target, 1.0))
            })
            .collect();
        let bounds = vec![(-1.0, 1.0); factors.len()];
        let coded = doe::optimise(&surfaces, &bounds).map_err(|e| format!("--target: {e}"))?;
        Some(coded)
    };

    if a.json {
        let models_json: Vec<Value> = models
            .iter()
            .map(|(r, m)| json!({"response": r, "model": m}))
            .collect();
        let optimum_json = match &optimum {
            None => Value::Null,
            Some(coded) => {
                let mut parameters = serde_json::Map::new();
                let mut coded_json = serde_json::Map::new();
                for (f, &c) in factors.iter().zip(coded) {
                    parameters.insert(
                        f.name.clone(),
                        json!({"value": doe::decode(c, f.low, f.high), "unit": f.unit}),
                    );
                    coded_json.insert(f.name.clone(), json!(c));
                }
                let mut predicted = serde_json::Map::new();
                for (name, target) in &targets {
                    if let Some((_, m)) = models.iter().find(|(r, _)| r == name) {
                        let p = m.predict(coded);
                        predicted.insert(
                            name.clone(),
                            json!({"value": p, "target": target, "relative_error": (p - target).abs() / target.abs()}),
                        );
                    }
                }
                json!({"parameters": parameters, "coded": coded_json, "predicted": predicted})
            }
        };
        let j = json!({"results": file, "factors": names, "models": models_json, "optimum": optimum_json});
        let text = serde_json::to_string_pretty(&j).map_err(|e| e.to_string())?;
        print_stdout(&(text + "\n"));
        return Ok(ExitCode::SUCCESS);
    }

    let mut out = String::new();
    for (r, m) in &models {
        let _ = writeln!(
            out,
            "response {r}: {} runs, full quadratic model in coded units ({} terms)",
            m.runs,
            m.terms.len()
        );
        let mut rows = vec![vec!["term".to_string(), "coefficient".to_string()]];
        for term in &m.terms {
            rows.push(vec![term.name.clone(), sig(term.coefficient, 5)]);
        }
        out.push_str(&render_table(&rows, 1));
        let _ = writeln!(
            out,
            "R² = {}, adjusted R² = {}; residual SS = {} ({} df)",
            sig(m.r_squared, 4),
            optional(m.adj_r_squared),
            sig(m.residual_sum_of_squares, 5),
            m.residual_df
        );
        match &m.lack_of_fit {
            Some(lof) => {
                let test = match (lof.f_value, lof.p_value) {
                    (Some(f), Some(p)) => format!("F = {}, p = {}", sig(f, 4), p_text(p)),
                    _ => "no F test (no lack-of-fit degrees of freedom, or identical replicates)"
                        .to_string(),
                };
                let _ = writeln!(
                    out,
                    "lack of fit: SS = {} ({} df) against pure error SS = {} ({} df); {test}",
                    sig(lof.lack_of_fit_sum_of_squares, 5),
                    lof.lack_of_fit_df,
                    sig(lof.pure_error_sum_of_squares, 5),
                    lof.pure_error_df
                );
            }
            None => out.push_str("lack of fit: not tested (no replicated design points)\n"),
        }
        out.push('\n');
    }
    if let Some(coded) = &optimum {
        out.push_str("best parameter set within the factor ranges:\n");
        let mut rows = Vec::new();
        for (f, &c) in factors.iter().zip(coded) {
            let bound = if c <= -1.0 + 1e-6 {
                "at its low level"
            } else if c >= 1.0 - 1e-6 {
                "at its high level"
            } else {
                ""
            };
            rows.push(vec![
                format!("  {}", f.name),
                format!(
                    "{}{}",
                    sig(doe::decode(c, f.low, f.high), 6),
                    unit_suffix(&f.unit)
                ),
                format!("(coded {})", sig(c, 4)),
                bound.to_string(),
            ]);
        }
        out.push_str(&render_table(&rows, 1));
        out.push_str("predicted responses:\n");
        let mut rows = Vec::new();
        for (name, target) in &targets {
            if let Some((_, m)) = models.iter().find(|(r, _)| r == name) {
                let p = m.predict(coded);
                rows.push(vec![
                    format!("  {name}"),
                    sig(p, 6),
                    format!("target {target}"),
                    format!("error {:.2} %", 100.0 * (p - target).abs() / target.abs()),
                ]);
            }
        }
        out.push_str(&render_table(&rows, 1));
    }
    print_stdout(&out);
    Ok(ExitCode::SUCCESS)
}

// ------------------------------------------------------------------------------------------------
// Cases
// ------------------------------------------------------------------------------------------------

/// One simulation of a campaign. Its canonical JSON text (compact, fields in this order, `set`
/// sorted) is the content of its case file and what its hash is taken of.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Case {
    rig: String,
    variety: String,
    spheres: usize,
    profile: String,
    seed: u64,
    set: Vec<String>,
}

impl Case {
    /// The case of one run, its `set` as the run resolves it ([`crate::params::canonical_sets`]):
    /// the same run spelled two ways (`0.50` or `0.5`, a default given or not, the calibrated
    /// value given as its number) is one case.
    fn new(
        rig: &str,
        variety: &str,
        spheres: usize,
        profile: &str,
        seed: u64,
        set: &[String],
    ) -> Self {
        let set = match crate::app::rig_parameters(rig) {
            Some(specs) => match crate::app::keyword_default(rig, variety, set) {
                Some(keyword) => crate::params::canonical_sets(&specs, set, &keyword),
                None => crate::params::canonical_sets(&specs, set, &|_| None),
            },
            // An unknown rig: the run refuses it with its own message.
            None => {
                let mut v = set.to_vec();
                v.sort();
                v
            }
        };
        Case {
            rig: rig.to_string(),
            variety: variety.to_string(),
            spheres,
            profile: profile.to_string(),
            seed,
            set,
        }
    }

    fn canonical(&self) -> String {
        serde_json::to_string(self).expect("a case serialises")
    }

    fn hash(&self) -> String {
        format!("{:016x}", fnv1a64(self.canonical().as_bytes()))
    }
}

/// The build of the running binary: a hash of its own bytes, so that any change to the code
/// (a rebuild) tells cached results apart from the new ones.
pub(crate) fn build_id() -> Result<&'static str, String> {
    static ID: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    if let Some(id) = ID.get() {
        return Ok(id);
    }
    let exe = chufa_exe()?;
    let bytes = std::fs::read(&exe).map_err(|e| format!("{}: {e}", exe.display()))?;
    Ok(ID.get_or_init(|| format!("{:016x}", fnv1a64(&bytes))))
}

/// Make `store` this build's: results are keyed by the case's settings, so results another build
/// of chufa wrote (other physics, other outputs) are moved to `results-BUILD` (kept, not deleted),
/// with the CSVs gathered from them, and the cases rerun. The store's build is in `store/build`.
/// With `dry_run` nothing moves; the answer says whether the results there count (false: another
/// build's).
fn claim_store(store: &Path, dry_run: bool) -> Result<bool, String> {
    let id = build_id()?;
    let stamp = store.join("build");
    let results = store.join("results");
    let old = std::fs::read_to_string(&stamp).ok();
    let old = old.as_deref().map(str::trim);
    if old == Some(id) {
        return Ok(true);
    }
    let has_results = std::fs::read_dir(&results).is_ok_and(|mut d| d.next().is_some());
    if dry_run {
        if has_results {
            eprintln!(
                "note: {} holds results of another chufa build: a run would move them aside and rerun every case",
                store.display()
            );
        }
        return Ok(!has_results);
    }
    if has_results {
        // The old stamp names the folder only if it is a build id (16 hex digits).
        let tag = old
            .filter(|t| t.len() == 16 && t.bytes().all(|b| b.is_ascii_hexdigit()))
            .unwrap_or("unknown");
        let name = format!("results-{tag}");
        let mut aside = store.join(&name);
        let mut k = 1;
        while aside.exists() {
            aside = store.join(format!("{name}.{k}"));
            k += 1;
        }
        match std::fs::rename(&results, &aside) {
            Ok(()) => {}
            // Another process of this build claimed the store first.
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(format!("{}: {e}", results.display())),
        }
        for csv in ["results.csv", "replicates.csv"] {
            let from = store.join(csv);
            if from.is_file() {
                std::fs::rename(&from, aside.join(csv))
                    .map_err(|e| format!("{}: {e}", from.display()))?;
            }
        }
        eprintln!(
            "note: {} holds results of another chufa build; moved to {} and rerun with this one",
            store.display(),
            aside.display()
        );
    }
    // Pours are keyed by the build: another build's are only taking room.
    let _ = std::fs::remove_dir_all(store.join("pours"));
    std::fs::create_dir_all(store).map_err(|e| format!("{}: {e}", store.display()))?;
    crate::files::write_atomic(&stamp, format!("{id}\n").as_bytes())
        .map_err(|e| format!("{}: {e}", stamp.display()))?;
    Ok(true)
}

fn chufa_exe() -> Result<PathBuf, String> {
    std::env::current_exe()
        .map_err(|e| format!("cannot find the chufa binary to run the cases with: {e}"))
}

/// `chufa case run CASEFILE`.
///
/// # Errors
///
/// A sentence naming the case file and what is wrong with it, for exit code 2.
pub fn case(a: CaseArgs) -> Result<ExitCode, String> {
    match a.action {
        CaseCommand::Run { case } => case_run(&case),
    }
}

fn case_run(path: &Path) -> Result<ExitCode, String> {
    let file = path.display().to_string();
    let text = read_text(path)?;
    let case: Case = serde_json::from_str(&text).map_err(|e| format!("{file}: {e}"))?;
    let hash = case.hash();
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned());
    if stem.as_deref() != Some(hash.as_str()) {
        return Err(format!(
            "{file}: the case hashes to {hash}, not to its file name: case files are named \
             after their content (was it edited?)"
        ));
    }
    let cases_dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let store = match cases_dir.parent() {
        Some(s) if !s.as_os_str().is_empty() => s.to_path_buf(),
        _ => cases_dir.join(".."),
    };
    let results_dir = store.join("results");
    // A list would make `chufa run` sweep and write a sweep's JSON as this one case's result.
    if let Some(s) = case
        .set
        .iter()
        .find(|s| s.split_once('=').is_none_or(|(_, v)| v.contains(',')))
    {
        return Err(format!(
            "{file}: set {s:?}: a case takes one KEY=VALUE per parameter (value lists are sweeps \
             of `chufa run`)"
        ));
    }

    let exe = chufa_exe()?;
    let mut cmd = Command::new(exe);
    cmd.arg("run")
        .arg(case.rig.as_str())
        .arg("--json")
        .arg("--variety")
        .arg(case.variety.as_str())
        .arg("--spheres")
        .arg(case.spheres.to_string())
        .arg("--profile")
        .arg(case.profile.as_str())
        .arg("--seed")
        .arg(case.seed.to_string())
        // The four normal stresses of one seed's direct shear pour one sample.
        .arg("--pour-cache")
        .arg(store.join("pours"));
    for s in &case.set {
        cmd.arg("--set").arg(s);
    }
    let output = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .output()
        .map_err(|e| format!("{file}: cannot start `chufa run`: {e}"))?;
    match output.status.code() {
        Some(0) => {}
        Some(code) => return Ok(ExitCode::from(u8::try_from(code).unwrap_or(3))),
        None => {
            eprintln!("error: {file}: `chufa run` was killed by a signal");
            return Ok(ExitCode::from(3));
        }
    }
    let result: Value = match serde_json::from_slice(&output.stdout) {
        Ok(v) => v,
        Err(e) => {
            eprintln!("error: {file}: `chufa run --json` printed no JSON object: {e}");
            return Ok(ExitCode::from(3));
        }
    };
    if !result["outputs"].is_object() {
        eprintln!("error: {file}: `chufa run --json` printed a JSON object without outputs");
        return Ok(ExitCode::from(3));
    }
    let target = results_dir.join(format!("{hash}.json"));
    let written = std::fs::create_dir_all(results_dir.as_path())
        .and_then(|()| write_atomic(&target, &output.stdout));
    if let Err(e) = written {
        eprintln!("error: writing {}: {e}", target.display());
        return Ok(ExitCode::from(3));
    }
    Ok(ExitCode::SUCCESS)
}

// ------------------------------------------------------------------------------------------------
// Rigs, as `chufa rigs RIG --json` describes them
// ------------------------------------------------------------------------------------------------

pub(crate) struct RigParam {
    pub(crate) key: String,
    unit: String,
    default: String,
    valid: String,
}

pub(crate) struct RigInfo {
    pub(crate) parameters: Vec<RigParam>,
    pub(crate) outputs: Vec<String>,
}

impl RigInfo {
    fn param(&self, key: &str) -> Option<&RigParam> {
        self.parameters.iter().find(|p| p.key == key)
    }

    pub(crate) fn keys(&self) -> Vec<String> {
        self.parameters.iter().map(|p| p.key.clone()).collect()
    }
}

pub(crate) fn rig_info(rig: &str) -> Result<RigInfo, String> {
    let exe = chufa_exe()?;
    let out = Command::new(exe)
        .args(["rigs", rig, "--json"])
        .stdin(Stdio::null())
        .output()
        .map_err(|e| format!("cannot run `chufa rigs {rig} --json`: {e}"))?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        let err = err.trim();
        let err = err.strip_prefix("error: ").unwrap_or(err);
        return Err(err.to_string());
    }
    let v: Value = serde_json::from_slice(&out.stdout)
        .map_err(|e| format!("`chufa rigs {rig} --json` printed no JSON: {e}"))?;
    let entry = v
        .as_array()
        .and_then(|all| all.iter().find(|r| r["rig"] == rig).or_else(|| all.first()))
        .ok_or_else(|| format!("`chufa rigs {rig} --json` printed no rig"))?;
    let text = |v: &Value| v.as_str().unwrap_or("").to_string();
    let parameters = entry["parameters"]
        .as_array()
        .map(|list| {
            list.iter()
                .map(|p| RigParam {
                    key: text(&p["key"]),
                    unit: text(&p["unit"]),
                    default: text(&p["default"]),
                    valid: text(&p["valid"]),
                })
                .collect()
        })
        .unwrap_or_default();
    let outputs = entry["outputs"]
        .as_array()
        .map(|list| list.iter().map(|o| text(&o["key"])).collect())
        .unwrap_or_default();
    Ok(RigInfo {
        parameters,
        outputs,
    })
}

/// A numeric range as `chufa rigs` prints it: `(0, 5000]`, `[0, inf)`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ValidRange {
    min: f64,
    open_min: bool,
    max: f64,
    open_max: bool,
}

impl ValidRange {
    fn contains(&self, x: f64) -> bool {
        let low_ok = if self.open_min {
            x > self.min
        } else {
            x >= self.min
        };
        let high_ok = if self.open_max {
            x < self.max
        } else {
            x <= self.max
        };
        x.is_finite() && low_ok && high_ok
    }
}

fn parse_range(text: &str) -> Option<ValidRange> {
    let text = text.trim();
    let open_min = match text.chars().next()? {
        '(' => true,
        '[' => false,
        _ => return None,
    };
    let open_max = match text.chars().next_back()? {
        ')' => true,
        ']' => false,
        _ => return None,
    };
    let inner = text.get(1..text.len() - 1)?;
    let (lo, hi) = inner.split_once(',')?;
    Some(ValidRange {
        min: lo.trim().parse().ok()?,
        open_min,
        max: hi.trim().parse().ok()?,
        open_max,
    })
}

/// Checks a `--set` value as `chufa run` will.
fn check_value(p: &RigParam, text: &str) -> Result<(), String> {
    if text == p.default && crate::params::KEYWORDS.contains(&text) {
        return Ok(());
    }
    match parse_range(&p.valid) {
        Some(range) => {
            let x: f64 = text.parse().map_err(|_| {
                format!(
                    "{} = {text:?} is not a number (valid: {} {})",
                    p.key, p.valid, p.unit
                )
            })?;
            if range.contains(x) {
                Ok(())
            } else {
                Err(format!(
                    "{} = {x} is outside the valid range {} {}",
                    p.key, p.valid, p.unit
                ))
            }
        }
        None => {
            if p.valid.split('|').map(str::trim).any(|c| c == text) {
                Ok(())
            } else {
                Err(format!(
                    "{} = {text:?} is not valid (valid: {})",
                    p.key, p.valid
                ))
            }
        }
    }
}

/// The three valid names closest to `name`.
/// The three valid names nearest `name` (by edit distance), then every valid name: what an
/// error about a misspelt name shows, so that the user needs no second command to see them.
pub(crate) fn closest_and_valid(name: &str, valid: &[String]) -> String {
    format!(
        "closest: {}; valid: {}",
        closest(name, valid),
        valid.join(", ")
    )
}

pub(crate) fn closest(name: &str, valid: &[String]) -> String {
    let mut ranked: Vec<(usize, &str)> = valid
        .iter()
        .map(|v| (crate::params::distance(name, v), v.as_str()))
        .collect();
    ranked.sort();
    ranked
        .iter()
        .take(3)
        .map(|(_, v)| *v)
        .collect::<Vec<_>>()
        .join(", ")
}

// ------------------------------------------------------------------------------------------------
// Campaigns
// ------------------------------------------------------------------------------------------------

/// One design row × one replicate, and the case that computes it.
struct Entry {
    /// 1-based design run.
    run: usize,
    /// 1-based replicate (also the seed).
    replicate: usize,
    hash: String,
}

/// A case that did not succeed.
struct CaseFailure {
    hash: String,
    code: Option<i32>,
    stderr: String,
}

/// What running the pending cases did.
struct RunReport {
    ran: usize,
    failed: Vec<CaseFailure>,
    refused: Option<CaseFailure>,
    interrupted: bool,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Checks everything a campaign needs before any case runs; returns the fixed `--set` list.
fn validate_campaign(
    design: &Design,
    c: &CampaignArgs,
    rig: &str,
    info: &RigInfo,
) -> Result<Vec<String>, String> {
    let file = &design.file;
    let keys = info.keys();
    for f in &design.factors {
        if info.param(&f.name).is_none() {
            return Err(format!(
                "{file}: line {}: factor '{}' is not a parameter of {rig} (closest: {}; all: \
                 `chufa rigs {rig}`)",
                f.line,
                f.name,
                closest(&f.name, &keys)
            ));
        }
    }
    let mut fixed: Vec<String> = Vec::new();
    let mut seen: Vec<&str> = Vec::new();
    for kv in &c.set {
        let (k, v) = kv
            .split_once('=')
            .ok_or_else(|| format!("--set {kv:?}: expected KEY=VALUE"))?;
        let (k, v) = (k.trim(), v.trim());
        let Some(param) = info.param(k) else {
            return Err(format!(
                "--set {kv}: unknown parameter {k:?} for {rig} (closest: {}; all: `chufa rigs \
                 {rig}`)",
                closest(k, &keys)
            ));
        };
        if design.factors.iter().any(|f| f.name == k) {
            return Err(format!(
                "--set {kv}: '{k}' is a factor of the design ({file}); a factor cannot also be \
                 fixed"
            ));
        }
        if seen.contains(&k) {
            return Err(format!("--set: '{k}' is given twice"));
        }
        if v.contains(',') {
            return Err(format!(
                "--set {kv}: a case takes one value per parameter (value lists are sweeps of \
                 `chufa run`)"
            ));
        }
        check_value(param, v).map_err(|e| format!("--set {kv}: {e}"))?;
        seen.push(k);
        fixed.push(format!("{k}={v}"));
    }
    for (i, key) in c.response.iter().enumerate() {
        if !info.outputs.contains(key) {
            return Err(format!(
                "--response {key}: {rig} has no such output (outputs: {})",
                info.outputs.join(", ")
            ));
        }
        if c.response[..i].contains(key) {
            return Err(format!("--response: '{key}' is given twice"));
        }
    }
    for (j, f) in design.factors.iter().enumerate() {
        let Some(param) = info.param(&f.name) else {
            continue;
        };
        let Some(range) = parse_range(&param.valid) else {
            return Err(format!(
                "{file}: line {}: factor '{}' of {rig} takes a word ({}), not a number a design \
                 can vary",
                f.line, f.name, param.valid
            ));
        };
        for (i, row) in design.rows.iter().enumerate() {
            let x = row[j];
            if !range.contains(x) {
                let hint = if x < f.low || x > f.high {
                    " (the axial points of a rotatable central composite design lie beyond low \
                     and high: use --alpha face or narrow the range)"
                } else {
                    ""
                };
                return Err(format!(
                    "{file}: line {}: factor '{}': design run {} sets it to {x}, outside the \
                     valid range {} {} of {rig}{hint}",
                    f.line,
                    f.name,
                    i + 1,
                    param.valid,
                    param.unit
                ));
            }
        }
    }
    if c.replicates == 0 {
        return Err("--replicates 0: every design run needs at least one replicate".to_string());
    }
    if c.jobs == 0 {
        return Err("--jobs 0: at least one case must run at a time".to_string());
    }
    // As `chufa run` would refuse every case, but before a dry run lists them.
    if let Some(n) = c.spheres
        && let Some(v) = chufa_seeds::by_key(&c.variety)
        && n != 1
        && !v.paper_sphere_counts().contains(&n)
    {
        let counts: Vec<String> = v
            .paper_sphere_counts()
            .iter()
            .map(ToString::to_string)
            .collect();
        return Err(format!(
            "--spheres {n}: {} has no {n}-sphere model (valid: 1, the equivalent sphere, or {})",
            v.name(),
            counts.join(", ")
        ));
    }
    if let Some(store) = c.store.as_deref().filter(|s| s.exists() && !s.is_dir()) {
        return Err(format!(
            "--store {}: is a file, not a folder",
            store.display()
        ));
    }
    Ok(fixed)
}

fn duration_text(seconds: f64) -> String {
    if seconds < 60.0 {
        format!("{seconds:.1} s")
    } else if seconds < 3600.0 {
        format!(
            "{:.0} min {:02.0} s",
            (seconds / 60.0).floor(),
            seconds % 60.0
        )
    } else {
        format!(
            "{:.0} h {:02.0} min",
            (seconds / 3600.0).floor(),
            ((seconds % 3600.0) / 60.0).floor()
        )
    }
}

fn result_path(results_dir: &Path, hash: &str) -> PathBuf {
    results_dir.join(format!("{hash}.json"))
}

/// Where a case that failed as a simulation (exit 3) keeps its message; delete it to retry.
fn failed_path(results_dir: &Path, hash: &str) -> PathBuf {
    results_dir.join(format!("{hash}.failed"))
}

fn read_result(results_dir: &Path, hash: &str) -> Result<Value, String> {
    let path = result_path(results_dir, hash);
    let text = read_text(&path)?;
    serde_json::from_str(&text).map_err(|e| format!("{}: not JSON: {e}", path.display()))
}

/// `--run`: runs every case of the design that has no result yet, then gathers the CSVs.
fn run_campaign(design: &Design, c: &CampaignArgs) -> Result<ExitCode, String> {
    let rig = c
        .rig
        .as_deref()
        .ok_or("--run needs --rig RIG: the rig that runs every case (see `chufa rigs`)")?;
    let store = c.store.as_deref().ok_or(
        "--run needs --store DIR: the campaign folder (cases, results and the gathered CSVs)",
    )?;
    let info = rig_info(rig).map_err(|e| format!("--rig {rig}: {e}"))?;
    let fixed = validate_campaign(design, c, rig, &info)?;
    let spheres = c
        .spheres
        .unwrap_or(if rig == "direct-shear" { 9 } else { 1 });

    let mut unique: Vec<(String, Case)> = Vec::new();
    let mut seen: BTreeSet<String> = BTreeSet::new();
    let mut entries: Vec<Entry> = Vec::new();
    for (i, row) in design.rows.iter().enumerate() {
        let mut set = fixed.clone();
        for (f, value) in design.factors.iter().zip(row) {
            set.push(format!("{}={value}", f.name));
        }
        for r in 0..c.replicates {
            let case = Case::new(rig, &c.variety, spheres, &c.profile, (r + 1) as u64, &set);
            let hash = case.hash();
            if seen.insert(hash.clone()) {
                unique.push((hash.clone(), case));
            }
            entries.push(Entry {
                run: i + 1,
                replicate: r + 1,
                hash,
            });
        }
    }
    let current = claim_store(store, c.dry_run)?;
    let cases_dir = store.join("cases");
    let results_dir = store.join("results");
    let done: BTreeSet<&str> = unique
        .iter()
        .map(|(h, _)| h.as_str())
        .filter(|h| current && result_path(&results_dir, h).is_file())
        .collect();
    let pending: Vec<&str> = unique
        .iter()
        .map(|(h, _)| h.as_str())
        .filter(|h| !done.contains(h))
        .collect();
    let summary = format!(
        "{} design runs × {} replicate(s) = {} cases ({} distinct): {} of {} done, {} to run",
        design.rows.len(),
        c.replicates,
        entries.len(),
        unique.len(),
        done.len(),
        unique.len(),
        pending.len()
    );

    if c.dry_run {
        print_dry_run(
            &entries,
            &unique,
            &done,
            &results_dir,
            &summary,
            store,
            c.jobs,
            pending.len(),
        );
        return Ok(ExitCode::SUCCESS);
    }

    for dir in [&cases_dir, &results_dir] {
        std::fs::create_dir_all(dir).map_err(|e| {
            format!(
                "--store {}: cannot create {}: {e}",
                store.display(),
                dir.display()
            )
        })?;
    }
    let design_path = store.join("design.csv");
    write_atomic(&design_path, design.csv().as_bytes())
        .map_err(|e| format!("--store: cannot write {}: {e}", design_path.display()))?;
    for (hash, case) in &unique {
        let path = cases_dir.join(format!("{hash}.json"));
        let text = case.canonical();
        if std::fs::read_to_string(&path).ok().as_deref() != Some(text.as_str()) {
            write_atomic(&path, text.as_bytes())
                .map_err(|e| format!("--store: cannot write {}: {e}", path.display()))?;
        }
    }
    eprintln!(
        "campaign in {}: {summary}, {} at a time",
        store.display(),
        c.jobs.min(pending.len().max(1))
    );

    let mut labels: BTreeMap<&str, (usize, usize)> = BTreeMap::new();
    for e in &entries {
        labels
            .entry(e.hash.as_str())
            .or_insert((e.run, e.replicate));
    }
    let label = |hash: &str| {
        labels.get(hash).map_or_else(
            || hash.to_string(),
            |(run, rep)| format!("{hash} (design run {run}, replicate {rep})"),
        )
    };
    let report = execute_cases(
        &pending,
        &cases_dir,
        c.jobs,
        &labels,
        done.len(),
        unique.len(),
    )?;

    if let Some(f) = &report.refused {
        return Err(format!(
            "case {} was refused as bad input, so the campaign is misconfigured; no further cases \
             were started. `chufa case run {}` said: {}",
            label(f.hash.as_str()),
            cases_dir.join(format!("{}.json", f.hash)).display(),
            if f.stderr.is_empty() {
                "(nothing)"
            } else {
                f.stderr.as_str()
            }
        ));
    }
    if report.interrupted {
        eprintln!(
            "interrupted after {} new case(s); run the same command again to continue (finished \
             cases are kept)",
            report.ran
        );
        return Ok(ExitCode::from(130));
    }
    if !report.failed.is_empty() {
        eprintln!(
            "error: {} of {} case(s) failed:",
            report.failed.len(),
            pending.len()
        );
        for f in &report.failed {
            let code = f.code.map_or_else(
                || "killed by a signal".to_string(),
                |c| format!("exit code {c}"),
            );
            let last = f.stderr.lines().next_back().unwrap_or("");
            eprintln!("  case {}: {code}: {last}", label(f.hash.as_str()));
        }
        eprintln!(
            "the finished cases are kept: run the same command again to retry only the failed \
             ones (results.csv is written once every case has a result)"
        );
        crate::outln!(
            "ran {} new case(s), {} failed ({} of {} were already done)",
            report.ran,
            report.failed.len(),
            done.len(),
            unique.len()
        );
        return Ok(ExitCode::from(3));
    }

    let (replicates_path, results_path, responses) = gather(design, &entries, store, &c.response)?;
    crate::outln!(
        "ran {} new cases ({} of {} were already done); responses {}",
        report.ran,
        done.len(),
        unique.len(),
        responses.join(", ")
    );
    crate::outln!(
        "wrote {}, {} and {}",
        design_path.display(),
        replicates_path.display(),
        results_path.display()
    );
    Ok(ExitCode::SUCCESS)
}

#[allow(clippy::too_many_arguments)]
fn print_dry_run(
    entries: &[Entry],
    unique: &[(String, Case)],
    done: &BTreeSet<&str>,
    results_dir: &Path,
    summary: &str,
    store: &Path,
    jobs: usize,
    pending: usize,
) {
    let mut out = format!("campaign in {} (dry run): {summary}\n", store.display());
    let mut rows = vec![vec![
        "hash".to_string(),
        "run".to_string(),
        "replicate".to_string(),
        "done".to_string(),
        "set".to_string(),
    ]];
    for e in entries {
        let set = unique
            .iter()
            .find(|(h, _)| *h == e.hash)
            .map(|(_, case)| case.set.join(" "))
            .unwrap_or_default();
        rows.push(vec![
            e.hash.clone(),
            e.run.to_string(),
            e.replicate.to_string(),
            if done.contains(e.hash.as_str()) {
                "yes"
            } else {
                "no"
            }
            .to_string(),
            set,
        ]);
    }
    out.push_str(&render_table(&rows, 1));
    let walls: Vec<f64> = done
        .iter()
        .filter_map(|h| read_result(results_dir, h).ok())
        .filter_map(|v| v["wall_time_s"].as_f64())
        .filter(|w| w.is_finite())
        .collect();
    if pending == 0 {
        out.push_str("estimated time: nothing to run\n");
    } else if walls.is_empty() {
        out.push_str("estimated time: unknown (no finished case to time yet)\n");
    } else {
        let mean = walls.iter().sum::<f64>() / walls.len() as f64;
        let parallel = jobs.clamp(1, pending);
        let estimate = mean * pending as f64 / parallel as f64;
        let _ = writeln!(
            out,
            "estimated time: {} for {pending} case(s) on {parallel} job(s) (mean wall time {} \
             of {} finished case(s); process start-up not included)",
            duration_text(estimate),
            duration_text(mean),
            walls.len()
        );
    }
    print_stdout(&out);
}

fn campaign_bar(total: usize, done: usize) -> Option<ProgressBar> {
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = ProgressBar::new(total as u64);
    if let Ok(style) = ProgressStyle::with_template(
        "campaign [{bar:30}] {pos}/{len} cases, {elapsed} elapsed, ETA {eta} {msg}",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_position(done as u64);
    bar.reset_eta();
    bar.enable_steady_tick(std::time::Duration::from_millis(500));
    Some(bar)
}

/// Runs the pending cases over `jobs` threads, each spawning `chufa case run`.
fn execute_cases(
    pending: &[&str],
    cases_dir: &Path,
    jobs: usize,
    labels: &BTreeMap<&str, (usize, usize)>,
    done: usize,
    total: usize,
) -> Result<RunReport, String> {
    if pending.is_empty() {
        return Ok(RunReport {
            ran: 0,
            failed: Vec::new(),
            refused: None,
            interrupted: false,
        });
    }
    let exe = chufa_exe()?;
    let bar = campaign_bar(total, done);
    let next = AtomicUsize::new(0);
    let ran = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let interrupted = AtomicBool::new(false);
    let failed: Mutex<Vec<CaseFailure>> = Mutex::new(Vec::new());
    let refused: Mutex<Option<CaseFailure>> = Mutex::new(None);
    std::thread::scope(|scope| {
        for _ in 0..jobs.min(pending.len()) {
            scope.spawn(|| {
                while !stop.load(Ordering::SeqCst) {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    let Some(&hash) = pending.get(i) else {
                        break;
                    };
                    let path = cases_dir.join(format!("{hash}.json"));
                    let output = Command::new(exe.as_path())
                        .arg("case")
                        .arg("run")
                        .arg(path)
                        .stdin(Stdio::null())
                        .stdout(Stdio::null())
                        .stderr(Stdio::piped())
                        .output();
                    let failure = match output {
                        Ok(out) if out.status.success() => {
                            ran.fetch_add(1, Ordering::SeqCst);
                            None
                        }
                        Ok(out) => Some(CaseFailure {
                            hash: hash.to_string(),
                            code: out.status.code(),
                            stderr: String::from_utf8_lossy(&out.stderr).trim().to_string(),
                        }),
                        Err(e) => Some(CaseFailure {
                            hash: hash.to_string(),
                            code: None,
                            stderr: format!("cannot start `chufa case run`: {e}"),
                        }),
                    };
                    if let Some(f) = failure {
                        match f.code {
                            Some(2) => {
                                stop.store(true, Ordering::SeqCst);
                                let mut slot = lock(&refused);
                                if slot.is_none() {
                                    *slot = Some(f);
                                }
                            }
                            Some(130) => {
                                stop.store(true, Ordering::SeqCst);
                                interrupted.store(true, Ordering::SeqCst);
                            }
                            _ => {
                                // A simulation failure (exit 3) is as deterministic as a
                                // result: record it, so that a second call does not rerun it.
                                if f.code == Some(3) {
                                    let _ = crate::files::write_atomic(
                                        &failed_path(&cases_dir.with_file_name("results"), hash),
                                        f.stderr.as_bytes(),
                                    );
                                }
                                let (run, rep) = labels.get(hash).copied().unwrap_or((0, 0));
                                let message = format!(
                                    "case {hash} (design run {run}, replicate {rep}) failed: {}",
                                    f.stderr.lines().next_back().unwrap_or("no message")
                                );
                                match &bar {
                                    Some(b) => b.println(message),
                                    None => eprintln!("{message}"),
                                }
                                lock(&failed).push(f);
                            }
                        }
                    }
                    if let Some(b) = &bar {
                        b.inc(1);
                    }
                }
            });
        }
    });
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    Ok(RunReport {
        ran: ran.into_inner(),
        failed: failed.into_inner().unwrap_or_else(PoisonError::into_inner),
        refused: refused.into_inner().unwrap_or_else(PoisonError::into_inner),
        interrupted: interrupted.into_inner(),
    })
}

/// Writes `replicates.csv` (one row per case) and `results.csv` (one row per design run, the
/// mean over replicates); returns their paths and the response columns.
fn gather(
    design: &Design,
    entries: &[Entry],
    store: &Path,
    requested: &[String],
) -> Result<(PathBuf, PathBuf, Vec<String>), String> {
    let results_dir = store.join("results");
    let mut outputs: BTreeMap<&str, serde_json::Map<String, Value>> = BTreeMap::new();
    for e in entries {
        if let std::collections::btree_map::Entry::Vacant(slot) = outputs.entry(e.hash.as_str()) {
            let v = read_result(&results_dir, &e.hash)?;
            let Some(map) = v["outputs"].as_object() else {
                return Err(format!(
                    "{}: there is no `outputs` object",
                    result_path(&results_dir, &e.hash).display()
                ));
            };
            slot.insert(map.clone());
        }
    }
    let responses: Vec<String> = if requested.is_empty() {
        entries
            .first()
            .and_then(|e| outputs.get(e.hash.as_str()))
            .map(|m| m.keys().cloned().collect())
            .unwrap_or_default()
    } else {
        requested.to_vec()
    };
    let mut warned: BTreeSet<String> = BTreeSet::new();
    let value_of = |hash: &str, key: &str, warned: &mut BTreeSet<String>| -> f64 {
        match outputs
            .get(hash)
            .and_then(|m| m.get(key))
            .and_then(Value::as_f64)
        {
            Some(x) => x,
            None => {
                if warned.insert(format!("{hash}/{key}")) {
                    eprintln!(
                        "warning: {}: output {key} is missing or not a number; written as NaN",
                        result_path(&results_dir, hash).display()
                    );
                }
                f64::NAN
            }
        }
    };

    let columns = design.columns();
    let mut header = vec!["run".to_string()];
    header.extend(columns.iter().cloned());
    let mut replicates = header.clone();
    replicates.push("replicate".to_string());
    replicates.extend(responses.iter().cloned());
    let mut replicates_csv = replicates.join(",") + "\n";
    let mut sums: Vec<Vec<f64>> = vec![vec![0.0; responses.len()]; design.rows.len()];
    let mut counts: Vec<usize> = vec![0; design.rows.len()];
    for e in entries {
        let row = &design.rows[e.run - 1];
        let mut cells = vec![e.run.to_string()];
        cells.extend(row.iter().map(f64::to_string));
        cells.push(e.replicate.to_string());
        for (k, key) in responses.iter().enumerate() {
            let x = value_of(e.hash.as_str(), key.as_str(), &mut warned);
            sums[e.run - 1][k] += x;
            cells.push(x.to_string());
        }
        counts[e.run - 1] += 1;
        replicates_csv.push_str(&cells.join(","));
        replicates_csv.push('\n');
    }
    let mut means = header;
    means.extend(responses.iter().cloned());
    let mut results_csv = means.join(",") + "\n";
    for (i, row) in design.rows.iter().enumerate() {
        let mut cells = vec![(i + 1).to_string()];
        cells.extend(row.iter().map(f64::to_string));
        let n = counts[i].max(1) as f64;
        cells.extend(sums[i].iter().map(|s| (s / n).to_string()));
        results_csv.push_str(&cells.join(","));
        results_csv.push('\n');
    }
    let replicates_path = store.join("replicates.csv");
    let results_path = store.join("results.csv");
    write_atomic(&replicates_path, replicates_csv.as_bytes())
        .map_err(|e| format!("--store: cannot write {}: {e}", replicates_path.display()))?;
    write_atomic(&results_path, results_csv.as_bytes())
        .map_err(|e| format!("--store: cannot write {}: {e}", results_path.display()))?;
    Ok((replicates_path, results_path, responses))
}

// ------------------------------------------------------------------------------------------------
// Tests
// ------------------------------------------------------------------------------------------------

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a64_matches_the_reference_vectors() {
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x85944171f73967e8);
    }

    /// A free fall of Jinong 1's equivalent sphere, seed 1, with `set`.
    fn free_fall_case(set: &str) -> Case {
        Case {
            rig: "free-fall".to_string(),
            variety: "jinong1".to_string(),
            spheres: 1,
            profile: "fast".to_string(),
            seed: 1,
            set: vec![set.to_string()],
        }
    }

    #[test]
    fn case_canonical_text_and_hash_are_stable() {
        let case = free_fall_case("drop_height_mm=50");
        let text = case.canonical();
        assert_eq!(
            text,
            "{\"rig\":\"free-fall\",\"variety\":\"jinong1\",\"spheres\":1,\"profile\":\"fast\",\
             \"seed\":1,\"set\":[\"drop_height_mm=50\"]}"
        );
        assert_eq!(case.hash(), format!("{:016x}", fnv1a64(text.as_bytes())));
        assert_eq!(case.hash().len(), 16);
        let back: Case = serde_json::from_str(&text).unwrap();
        assert_eq!(back, case);
    }

    #[test]
    fn a_case_file_with_a_value_list_is_refused_before_it_runs() {
        // A list would make `chufa run` sweep and store a sweep's JSON as one case's result.
        let dir = std::env::temp_dir().join(format!("chufa-case-list-{}", std::process::id()));
        let cases = dir.join("cases");
        std::fs::create_dir_all(&cases).unwrap();
        let case = free_fall_case("drop_height_mm=100,200");
        let path = cases.join(format!("{}.json", case.hash()));
        std::fs::write(&path, case.canonical()).unwrap();
        let e = case_run(&path).unwrap_err();
        assert!(
            e.contains("a case takes one KEY=VALUE per parameter"),
            "{e}"
        );
        assert!(!dir.join("results").exists(), "nothing ran");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_factor_range_wider_than_a_float_is_refused() {
        let e = parse_factors(
            "[[factor]]\nname = \"a\"\nlow = -1e308\nhigh = 1e308\n",
            "f.toml",
        )
        .unwrap_err();
        assert!(
            e.contains("line 3") && e.contains("overflows a 64-bit float"),
            "{e}"
        );
    }

    #[test]
    fn factors_file_reads_and_errors_name_line_and_field() {
        let good = "[[factor]]\nname = \"A\"\nlow = 1\nhigh = 2.5\nunit = \"mm\"\n\n[[factor]]\nname = \"B\"\nlow = 0.1\nhigh = 0.2\n";
        let factors = parse_factors(good, "f.toml").unwrap();
        assert_eq!(factors.len(), 2);
        assert_eq!(factors[0].name, "A");
        assert_eq!((factors[0].low, factors[0].high), (1.0, 2.5));
        assert_eq!(factors[0].unit, "mm");
        assert_eq!(factors[1].line, 7);

        let e = parse_factors(
            "[[factor]]\nname = \"A\"\nlow = 0.6\nhigh = 0.4\n",
            "f.toml",
        )
        .unwrap_err();
        assert!(e.contains("line 3") && e.contains("low = 0.6"), "{e}");
        let e = parse_factors(
            "[[factor]]\nname = \"A\"\nlow = 0.1\nhigh = 0.4\nlwo = 3\n",
            "f.toml",
        )
        .unwrap_err();
        assert!(e.contains("lwo") && e.contains("line"), "{e}");
        let e = parse_factors("[[factor]]\nname = \"A\"\nlow = 0.1\n", "f.toml").unwrap_err();
        assert!(e.contains("`high`"), "{e}");
        let e = parse_factors(
            "[[factor]]\nname = \"A\"\nlow = 0\nhigh = 1\n[[factor]]\nname = \"A\"\nlow = 0\nhigh = 1\n",
            "f.toml",
        )
        .unwrap_err();
        assert!(e.contains("twice") && e.contains("line 6"), "{e}");
        let e =
            parse_factors("[[factor]]\nname = \"I2\"\nlow = 0\nhigh = 1\n", "f.toml").unwrap_err();
        assert!(e.contains("dummy"), "{e}");
        let e = parse_factors(
            "[[factor]]\nname = \"A\"\nlow = \"x\"\nhigh = 1\n",
            "f.toml",
        )
        .unwrap_err();
        assert!(e.contains("line 3"), "{e}");
        assert!(
            parse_factors("", "f.toml")
                .unwrap_err()
                .contains("no factors")
        );
    }

    #[test]
    fn ranges_parse_as_chufa_rigs_prints_them() {
        let r = parse_range("(0, 5000]").unwrap();
        assert!(!r.contains(0.0) && r.contains(5000.0) && r.contains(1.0));
        let r = parse_range("[0, inf)").unwrap();
        assert!(r.contains(0.0) && r.contains(1e9) && !r.contains(-1.0));
        let r = parse_range("(-1, 0.5)").unwrap();
        assert!(!r.contains(0.5) && r.contains(0.4));
        assert_eq!(parse_range("steel | pmma | copper"), None);
    }

    #[test]
    fn closest_names_by_edit_distance() {
        let keys: Vec<String> = [
            "drop_height_mm",
            "plate",
            "seed_plate.restitution",
            "seed_plate.static_friction",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        assert!(closest("seed_plate.restitutoin", &keys).starts_with("seed_plate.restitution"));
        assert_eq!(crate::params::distance("kitten", "sitting"), 3);
    }

    #[test]
    fn numbers_print_tidily() {
        assert_eq!(tidy(0.5 * (0.15 + 0.55)).to_string(), "0.35");
        assert_eq!(tidy(-0.0).to_string(), "0");
        assert_eq!(sig(0.046383798820329586, 4), "0.04638");
        assert_eq!(sig(118.23, 4), "118.2");
        assert_eq!(p_text(1e-7), "<0.0001");
        assert!(is_dummy_name("I12") && !is_dummy_name("I") && !is_dummy_name("Ix"));
    }

    #[test]
    fn critical_t_matches_the_t_table() {
        // t(0.975; 3) = 3.182, t(0.975; 9) = 2.262.
        assert!((critical_t(3, 0.05).unwrap() - 3.182446).abs() < 1e-4);
        assert!((critical_t(9, 0.05).unwrap() - 2.262157).abs() < 1e-4);
    }
}

// ------------------------------------------------------------------------------------------------
// Cached cases for other commands (validate)
// ------------------------------------------------------------------------------------------------

/// One simulation run through a campaign store: the same case files, hashes and results as a
/// campaign's, so a finished case is never run twice by any command.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseSpec {
    /// Rig name.
    pub rig: String,
    /// Variety key.
    pub variety: String,
    /// Spheres per seed.
    pub spheres: usize,
    /// `fast` or `paper`.
    pub profile: String,
    /// Run seed.
    pub seed: u64,
    /// `KEY=VALUE` settings.
    pub set: Vec<String>,
}

impl CaseSpec {
    /// The case's hash in a store: one run spelled two ways (a default given or left out)
    /// hashes alike.
    pub fn hash(&self) -> String {
        Case::new(
            &self.rig,
            &self.variety,
            self.spheres,
            &self.profile,
            self.seed,
            &self.set,
        )
        .hash()
    }
}

/// Run `specs` through the store at `store` (cached; `jobs` at a time) and return each one's
/// result (the JSON `chufa run --json` prints), `None` for a case that failed (its message went
/// to stderr). A case refused as bad input stops everything with its message.
pub fn run_cases(
    store: &Path,
    specs: &[CaseSpec],
    jobs: usize,
) -> Result<Vec<Option<Value>>, String> {
    claim_store(store, false)?;
    let cases_dir = store.join("cases");
    let results_dir = store.join("results");
    for d in [&cases_dir, &results_dir] {
        std::fs::create_dir_all(d).map_err(|e| format!("{}: {e}", d.display()))?;
    }
    let mut hashes = Vec::with_capacity(specs.len());
    let mut written = Vec::new();
    let mut labels: BTreeMap<&str, (usize, usize)> = BTreeMap::new();
    for s in specs {
        let case = Case::new(&s.rig, &s.variety, s.spheres, &s.profile, s.seed, &s.set);
        let hash = case.hash();
        let path = cases_dir.join(format!("{hash}.json"));
        if !path.exists() {
            crate::files::write_atomic(&path, case.canonical().as_bytes())
                .map_err(|e| format!("{}: {e}", path.display()))?;
            written.push(hash.clone());
        }
        hashes.push(hash);
    }
    let mut pending: Vec<&str> = Vec::new();
    for (i, h) in hashes.iter().enumerate() {
        if !result_path(&results_dir, h).exists()
            && !failed_path(&results_dir, h).exists()
            && !pending.contains(&h.as_str())
        {
            pending.push(h);
            labels.insert(h, (i + 1, specs[i].seed as usize));
        }
    }
    let known_failed = hashes
        .iter()
        .filter(|h| failed_path(&results_dir, h).exists())
        .count();
    if known_failed > 0 {
        eprintln!(
            "note: {known_failed} case(s) failed as simulations in an earlier call and are not rerun (their messages: {}/*.failed; delete them to retry)",
            results_dir.display()
        );
    }
    let done = hashes.len() - pending.len();
    let report = execute_cases(
        &pending,
        &cases_dir,
        jobs.max(1),
        &labels,
        done,
        hashes.len(),
    )?;
    if let Some(f) = report.refused {
        // The call stops here: case files it wrote for cases that never ran (the refused one,
        // and its siblings, which are as bad) would describe nothing in the store. Earlier
        // calls' files stay: they may describe other builds' results.
        for hash in &written {
            if !result_path(&results_dir, hash).exists()
                && !failed_path(&results_dir, hash).exists()
            {
                let _ = std::fs::remove_file(cases_dir.join(format!("{hash}.json")));
            }
        }
        // Name the case by what it runs: the caller's rows and model made it, not its hash.
        let what = hashes.iter().position(|h| *h == f.hash).map_or_else(
            || f.hash.clone(),
            |i| {
                let s = &specs[i];
                format!(
                    "{} of {} with {} sphere(s), {} profile, seed {}, {}",
                    s.rig,
                    s.variety,
                    s.spheres,
                    s.profile,
                    s.seed,
                    if s.set.is_empty() {
                        "no --set".to_string()
                    } else {
                        format!("--set {}", s.set.join(" "))
                    }
                )
            },
        );
        return Err(format!("the case {what} was refused: {}", f.stderr));
    }
    if report.interrupted {
        return Err("interrupted".into());
    }
    Ok(hashes
        .iter()
        .map(|h| read_result(&results_dir, h).ok())
        .collect())
}
