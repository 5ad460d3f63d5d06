//! The `chufa` command line: run rigs, list them, benchmark the engine, campaigns, compare and
//! diagnose. The `chufa` binary is [`crate::App`] with no plugins; a researcher's binary adds
//! its effects and calls the same entry point.
//!
//! Exit codes: 0 done, 2 bad input, 3 simulation failure, 130 interrupted (checkpoint written).

use crate::bench::{self, BenchOptions};
use crate::checkpoint;
use crate::output::{Every, FilesState, RunFiles};
use crate::parallel::Threads;
use crate::params::{self, Kind, Spec};
use crate::pours::{Pour, PourCache};
use crate::seeds_cli::{self, Builder};
use crate::{Outcome, execute_from, files};
use chufa_contact::EffectsModel;
use chufa_contact::materials;
use chufa_core::{Clump, Rig};
use chufa_rigs::{FreeFall, Particle};
use chufa_seeds::{Surface, Variety};
use clap::{Parser, Subcommand, ValueEnum};
use serde_json::{Value, json};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

#[derive(Parser)]
#[command(
    name = "chufa",
    version,
    about = "DEM toolkit for agricultural seeds (tiger nut, Cyperus esculentus)"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Run a rig (default: direct shear of Jinong 1, 9 spheres, 200 kPa).
    Run(RunArgs),
    /// List the rigs with their parameters, defaults, units and outputs.
    Rigs {
        /// One rig.
        rig: Option<String>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Continue an interrupted run from its checkpoint.
    Resume(ResumeArgs),
    /// The settled-box reference benchmark (the LAMMPS peer problem): settle, then time.
    Bench(BenchArgs),
    /// List the seed varieties and their data.
    Varieties {
        /// Print one JSON array.
        #[arg(long)]
        json: bool,
    },
    /// Build a multi-sphere model of a variety's mean seed.
    Shape(ShapeArgs),
    /// Draw a size population and summarise it.
    Population(PopulationArgs),
    /// Designs of experiments (Plackett-Burman, steepest ascent, Box-Behnken, central
    /// composite), printed as CSV or run as a campaign (`--run`).
    Doe(crate::doe_cli::DoeArgs),
    /// Two-level ANOVA of a results CSV (main effects, F, p; the paper's Table 9).
    Anova(crate::doe_cli::AnovaArgs),
    /// Quadratic response surfaces of a results CSV, and the parameter set that meets targets.
    Rsm(crate::doe_cli::RsmArgs),
    /// Run one campaign case file (what a cluster scheduler runs).
    Case(crate::doe_cli::CaseArgs),
    /// Regenerate docs/validation.md: rigs against their inputs, EDEM (Table 10) and Table 6.
    Validate(crate::validate::ValidateArgs),
    /// Hold a model against measurements (CSV): z per row, RMSE, chi2, parity and residual plots.
    Compare(crate::compare::CompareArgs),
    /// Which physical effect is the model missing? Fits each candidate to the residuals by
    /// simulation and tests it against re-tuning (`--apply NEW.toml` writes the winner).
    Diagnose(crate::diagnose::DiagnoseArgs),
    /// Diagnose and apply until no effect is missing, printing and plotting the error.
    Improve(crate::diagnose::ImproveArgs),
    /// Make measurements with a model (the truth), to test a diagnosis on a known effect.
    Synth(crate::diagnose::SynthArgs),
}

#[derive(Parser)]
struct ShapeArgs {
    /// Seed variety.
    #[arg(long, value_enum)]
    variety: VarietyArg,
    /// Number of spheres.
    #[arg(long)]
    spheres: usize,
    /// Sphere placement: the paper's filling method or the greedy filling (any count 1..=16).
    #[arg(long, value_enum, default_value_t = BuilderArg::Paper)]
    builder: BuilderArg,
    /// Mass properties: the analytic ellipsoid (the paper's intent) or the union of spheres.
    #[arg(long, value_enum, default_value_t = MassArg::Ellipsoid)]
    mass: MassArg,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    /// Write three orthographic views with the ellipsoid outline to this SVG file.
    #[arg(long, value_name = "FILE")]
    svg: Option<std::path::PathBuf>,
}

#[derive(Parser)]
struct PopulationArgs {
    /// Seed variety.
    #[arg(long, value_enum)]
    variety: VarietyArg,
    /// Number of seeds to draw.
    #[arg(long, default_value_t = 10_000)]
    count: u64,
    /// How length and thickness follow from the width.
    #[arg(long, value_enum, default_value_t = GeneratorArg::Measured)]
    generator: GeneratorArg,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Seed mass: ellipsoid of the dimensions, or matched to the measured thousand-seed weight.
    #[arg(long, value_enum, default_value_t = MassModelArg::Ellipsoid)]
    mass_model: MassModelArg,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, serde::Serialize, serde::Deserialize)]
enum ProfileArg {
    Paper,
    Fast,
}

#[derive(Clone, Copy, ValueEnum)]
enum BuilderArg {
    Paper,
    Greedy,
}

#[derive(Clone, Copy, ValueEnum)]
enum MassArg {
    Ellipsoid,
    Union,
}

#[derive(Clone, Copy, ValueEnum)]
enum GeneratorArg {
    Relations,
    Measured,
    Volume,
}

#[derive(Clone, Copy, ValueEnum)]
enum MassModelArg {
    Ellipsoid,
    Matched,
}

#[derive(Parser)]
struct RunArgs {
    /// Rig name (see `chufa rigs`; default direct-shear).
    rig: Option<String>,
    /// Seed variety.
    #[arg(long, value_enum, default_value_t = VarietyArg::Jinong1)]
    variety: VarietyArg,
    /// Spheres of the seed model: 1 is the sphere of the mean seed's volume; the paper's counts
    /// (7/9/11, Jinong 2: 9/11/13) use its filling method.
    /// Default: 9 for direct-shear (the paper's calibration model), 1 for the others.
    #[arg(long)]
    spheres: Option<usize>,
    /// Time step and rates: `paper` (5e-7 s and the paper's speeds and durations) or `fast`
    /// (a fraction of the smallest sphere's Rayleigh step: 0.05 free fall and pendulum, 0.1
    /// incline, 0.3 bulk rigs; quasi-static rates raised to an inertial number of 5e-4; direct
    /// shear's load and shear step bounded by the rolling creep, see `chufa rigs direct-shear`).
    #[arg(long, value_enum, default_value_t = ProfileArg::Fast)]
    profile: ProfileArg,
    /// Random seed (the seed's release orientation for multi-sphere models).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Set a rig parameter, KEY=VALUE (repeatable; overrides --config). See `chufa rigs RIG`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// A TOML file of rig parameters (the keys --set takes; dotted keys may be tables).
    #[arg(long, value_name = "FILE")]
    config: Option<std::path::PathBuf>,
    /// Print one JSON object instead of a summary.
    #[arg(long)]
    json: bool,
    /// Write result.json, series.csv, series.svg and ParaView files (run.pvd) into this folder.
    #[arg(long, value_name = "DIR")]
    out: Option<std::path::PathBuf>,
    /// ParaView frame every N steps (0: none).
    #[arg(long, default_value_t = 1000, value_name = "N")]
    vtk_every: u64,
    /// Series sample every N steps.
    #[arg(long, default_value_t = 10, value_name = "N")]
    series_every: u64,
    /// ParaView frame every S seconds of simulated time instead of every N steps (EDEM's save
    /// interval: the same frames for the fast and the paper profile, which takes 18-40x the steps).
    #[arg(long, value_name = "S", conflicts_with = "vtk_every")]
    vtk_interval_s: Option<f64>,
    /// Series sample every S seconds of simulated time instead of every N steps.
    #[arg(long, value_name = "S", conflicts_with = "series_every")]
    series_interval_s: Option<f64>,
    /// Threads (bit-identical results for any number).
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Write DIR/checkpoint.bin every N steps (0: only when interrupted); needs --out.
    #[arg(long, default_value_t = 0, value_name = "N")]
    checkpoint_every: u64,
    /// Stop after N steps with a checkpoint, as an interrupt would (exit 130); needs --out.
    #[arg(long, value_name = "N")]
    stop_after: Option<u64>,
    /// Print the time, phase and series values to stderr every N steps (for watching a rig).
    #[arg(long, value_name = "N")]
    trace_every: Option<u64>,
    /// Keep direct-shear pours in DIR and start from one saved there when only the normal stress
    /// differs: the same outputs to the bit, without pouring again (not with --out or
    /// --trace-every, which record the pour). A sweep over normal stresses shares its pour
    /// without this.
    #[arg(long, value_name = "DIR")]
    pour_cache: Option<std::path::PathBuf>,
}

#[derive(Parser)]
struct ResumeArgs {
    /// The checkpoint, DIR/checkpoint.bin.
    checkpoint: std::path::PathBuf,
    /// Print one JSON object instead of a summary.
    #[arg(long)]
    json: bool,
    /// Threads (bit-identical results for any number).
    #[arg(long, default_value_t = 1)]
    threads: usize,
}

#[derive(Parser)]
struct BenchArgs {
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    /// Threads (bit-identical results for any number).
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Use 9-sphere clumps instead of spheres.
    #[arg(long)]
    clumps: bool,
    /// Particles.
    #[arg(long, default_value_t = 10_000)]
    count: usize,
    /// Settling steps.
    #[arg(long, default_value_t = 60_000)]
    settle_steps: u64,
    /// Timed steps.
    #[arg(long, default_value_t = 2_000)]
    steps: u64,
    /// Rolling friction of every pair; 0.025 matches LAMMPS' `rolling sds` limit (lever R* = R/2
    /// instead of EDEM's R).
    #[arg(long, default_value_t = 0.05)]
    rolling_friction: f64,
    /// Print step, kinetic energy and contacts per particle to stderr every N settling steps
    /// (a multiple of 1000).
    #[arg(long, value_name = "N")]
    trace_every: Option<u64>,
    /// Also time one thread on the same world, in blocks of 500 steps alternating with the
    /// timed stage's, and report the speed-up (the world then runs twice as many steps).
    #[arg(long)]
    baseline: bool,
}

#[derive(Clone, Copy, ValueEnum)]
enum VarietyArg {
    Jinong1,
    Jinong2,
    Jinong3,
}

impl VarietyArg {
    fn variety(self) -> &'static dyn Variety {
        match self {
            VarietyArg::Jinong1 => &chufa_seeds::Jinong1,
            VarietyArg::Jinong2 => &chufa_seeds::Jinong2,
            VarietyArg::Jinong3 => &chufa_seeds::Jinong3,
        }
    }
}

/// A bad-input error: exit code 2.
struct BadInput(String);

/// Parse the command line and run it (after [`crate::App::run`] registered the plugins).
pub(crate) fn run_cli() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        None => run(RunArgs::parse_from(["run"])),
        Some(Command::Run(a)) => run(a),
        Some(Command::Rigs { rig, json }) => rigs(rig.as_deref(), json),
        Some(Command::Bench(a)) => bench_cmd(a),
        Some(Command::Resume(a)) => resume(a),
        Some(Command::Varieties { json }) => {
            if json {
                crate::outln!(
                    "{}",
                    serde_json::to_string_pretty(&seeds_cli::varieties_json())
                        .expect("serialisable")
                );
            } else {
                seeds_cli::print_varieties();
            }
            Ok(ExitCode::SUCCESS)
        }
        Some(Command::Shape(a)) => shape_cmd(a),
        Some(Command::Population(a)) => population_cmd(a),
        Some(Command::Doe(a)) => crate::doe_cli::doe(a).map_err(BadInput),
        Some(Command::Anova(a)) => crate::doe_cli::anova(a).map_err(BadInput),
        Some(Command::Rsm(a)) => crate::doe_cli::rsm(a).map_err(BadInput),
        Some(Command::Case(a)) => crate::doe_cli::case(a).map_err(BadInput),
        Some(Command::Validate(a)) => crate::validate::validate(a).map_err(BadInput),
        Some(Command::Compare(a)) => crate::compare::compare_cmd(a).map_err(BadInput),
        Some(Command::Diagnose(a)) => crate::diagnose::diagnose_cmd(a).map_err(BadInput),
        Some(Command::Improve(a)) => crate::diagnose::improve_cmd(a).map_err(BadInput),
        Some(Command::Synth(a)) => crate::diagnose::synth_cmd(a).map_err(BadInput),
    };
    match result {
        Ok(code) => code,
        Err(BadInput(msg)) => {
            eprintln!("error: {msg}");
            ExitCode::from(2)
        }
    }
}

fn plate_from(name: &str) -> Result<Surface, BadInput> {
    Surface::ALL
        .into_iter()
        .find(|s| s.key() == name)
        .ok_or_else(|| {
            BadInput(format!(
                "plate = {name:?} is not a plate material (valid: steel, pmma, copper)"
            ))
        })
}

/// What a run was asked to do: everything a checkpoint needs to rebuild the rig.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
struct RunRequest {
    rig: String,
    variety: String,
    spheres: usize,
    profile: ProfileArg,
    seed: u64,
    params: std::collections::BTreeMap<String, params::Param>,
    /// When ParaView frames are written.
    vtk: Every,
    /// When series rows are taken.
    series: Every,
    checkpoint_every: u64,
    out: Option<std::path::PathBuf>,
}

type RunCheckpoint = checkpoint::Checkpoint<RunRequest, FilesState>;

const fn number(min: f64, open_min: bool, max: f64, open_max: bool) -> Kind {
    Kind::Number {
        min,
        open_min,
        max,
        open_max,
    }
}

/// The smallest time step a rig takes, in s. 0.3 of the Rayleigh step of a 1 mm sphere of
/// 1200 kg/m³ at the stiffest modulus allowed (1e12 Pa) is about 3e-8 s, so no stable run
/// needs less; a step far below it (1e-300 was taken) only spent the run's step limit.
const DT_MIN_S: f64 = 1e-10;

/// The plate of the single-seed rigs.
const PLATE: Spec = Spec {
    key: "plate",
    unit: "",
    default: "steel",
    kind: Kind::Choice(&["steel", "pmma", "copper"]),
    doc: "plate material",
};

/// The time step of the single-seed rigs.
const SEED_DT: Spec = Spec {
    key: "dt_s",
    unit: "s",
    default: "auto",
    kind: number(DT_MIN_S, false, 1e-3, false),
    doc: "time step (auto: the profile's; must be below the Rayleigh time step)",
};

/// The free-fall rig's parameters.
const FREE_FALL: &[Spec] = &[
    Spec {
        key: "drop_height_mm",
        unit: "mm",
        default: "100",
        kind: number(0.0, true, 5000.0, false),
        doc: "release height of the seed's lowest point above the plate",
    },
    PLATE,
    SEED_DT,
    Spec {
        key: "seed_plate.restitution",
        unit: "1",
        default: "measured",
        kind: number(0.0, true, 1.0, false),
        doc: "seed-plate restitution (measured: Table 4)",
    },
    Spec {
        key: "seed_plate.static_friction",
        unit: "1",
        default: "measured",
        kind: number(0.0, false, f64::INFINITY, false),
        doc: "seed-plate static friction (measured: Table 5)",
    },
    Spec {
        key: "seed.youngs_modulus_pa",
        unit: "Pa",
        default: "measured",
        kind: number(1e4, false, 1e12, false),
        doc: "seed Young's modulus (measured: compression test; the range runs from a soft foam to diamond, beyond it the contact time step is absurd)",
    },
    Spec {
        key: "seed.poisson_ratio",
        unit: "1",
        default: "measured",
        kind: number(-1.0, true, 0.5, false),
        doc: "seed Poisson ratio (measured: 0.4, assumed by the paper)",
    },
];

/// The pendulum rig's parameters.
const PENDULUM: &[Spec] = &[
    Spec {
        key: "release_height_mm",
        unit: "mm",
        default: "50",
        kind: number(0.0, true, 2000.0, false),
        doc: "release height of seed No. 1 (the paper does not give it)",
    },
    SEED_DT,
];

/// The incline rig's parameters.
/// The seed meter's parameters (defaults: `chufa_rigs::SeedMeterParams::default()`).
const SEED_METER: &[Spec] = &[
    Spec {
        key: "disc_rpm",
        unit: "rpm",
        default: "30",
        kind: number(0.0, true, 200.0, false),
        doc: "disc speed (a list such as 10,20,30,40 sweeps it)",
    },
    Spec {
        key: "holes",
        unit: "1",
        default: "12",
        kind: Kind::Count { min: 1, max: 64 },
        doc: "suction holes on the pitch circle",
    },
    Spec {
        key: "hole_diameter_mm",
        unit: "mm",
        default: "5",
        kind: number(0.0, true, 50.0, false),
        doc: "hole diameter (below the seed's)",
    },
    Spec {
        key: "pitch_radius_mm",
        unit: "mm",
        default: "60",
        kind: number(0.0, true, 500.0, false),
        doc: "radius of the circle of hole centres",
    },
    Spec {
        key: "vacuum_kpa",
        unit: "kPa",
        default: "4",
        kind: number(0.0, false, 100.0, false),
        doc: "pressure difference across a covered hole; suction = vacuum x hole area",
    },
    Spec {
        key: "cutoff_angle_deg",
        unit: "deg",
        default: "90",
        kind: number(0.0, true, 360.0, true),
        doc: "angle from the top, in the direction of rotation, where suction ends",
    },
    Spec {
        key: "travel_speed_kmh",
        unit: "km/h",
        default: "6",
        kind: number(0.0, true, 50.0, false),
        doc: "planter travel speed over the ground",
    },
    Spec {
        key: "drop_height_mm",
        unit: "mm",
        default: "150",
        kind: number(0.0, true, 2000.0, false),
        doc: "height of the ground below the hole centre at the cut-off",
    },
    Spec {
        key: "seeds",
        unit: "1",
        default: "60",
        kind: Kind::Count { min: 1, max: 200 },
        doc: "seeds in the hopper",
    },
    Spec {
        key: "revolutions",
        unit: "1",
        default: "2",
        kind: number(0.0, true, 100.0, false),
        doc: "disc revolutions measured after the lead-in",
    },
    Spec {
        key: "dt_s",
        unit: "s",
        default: "auto",
        kind: number(DT_MIN_S, false, 1e-3, false),
        doc: "time step (auto: paper 5e-7; fast 0.3 of the seed's Rayleigh step)",
    },
];

const INCLINE: &[Spec] = &[
    PLATE,
    Spec {
        key: "tilt_rate_deg_s",
        unit: "deg/s",
        default: "1",
        kind: number(0.0, true, 30.0, false),
        doc: "tilt rate of the plate",
    },
    Spec {
        key: "start_angle_deg",
        unit: "deg",
        default: "0",
        kind: number(0.0, false, 80.0, true),
        doc: "tilt at the start",
    },
    SEED_DT,
];

/// Material keys of the bulk rigs (Table 7's factors by their `--set` names).
const BULK_MATERIALS: &[Spec] = &[
    Spec {
        key: "seed.shear_modulus_pa",
        unit: "Pa",
        default: "calibrated",
        kind: number(1e4, false, 1e12, false),
        doc: "seed shear modulus (calibrated: 165 MPa, Table 11; Table 7 factor B; the range runs from a soft foam to diamond, beyond it the contact time step is absurd)",
    },
    Spec {
        key: "seed.poisson_ratio",
        unit: "1",
        default: "calibrated",
        kind: number(-1.0, true, 0.5, false),
        doc: "seed Poisson ratio (calibrated: 0.4; Table 7 factor A)",
    },
    Spec {
        key: "seed_seed.static_friction",
        unit: "1",
        default: "calibrated",
        kind: number(0.0, false, f64::INFINITY, false),
        doc: "seed-seed static friction (calibrated: Section 5.2; Table 7 factor C)",
    },
    Spec {
        key: "seed_seed.rolling_friction",
        unit: "1",
        default: "calibrated",
        kind: number(0.0, false, f64::INFINITY, false),
        doc: "seed-seed rolling friction (calibrated: 0.05; Table 7 factor E)",
    },
    Spec {
        key: "seed_seed.restitution",
        unit: "1",
        default: "calibrated",
        kind: number(0.0, true, 1.0, false),
        doc: "seed-seed restitution (calibrated: 0.45; Table 7 factor G)",
    },
    Spec {
        key: "seed_box.static_friction",
        unit: "1",
        default: "calibrated",
        kind: number(0.0, false, f64::INFINITY, false),
        doc: "seed-box static friction (calibrated PMMA: 0.34, Table 11; Table 7 factor D)",
    },
    Spec {
        key: "seed_box.rolling_friction",
        unit: "1",
        default: "calibrated",
        kind: number(0.0, false, f64::INFINITY, false),
        doc: "seed-box rolling friction (calibrated: 0.05; Table 7 factor F)",
    },
    Spec {
        key: "seed_box.restitution",
        unit: "1",
        default: "calibrated",
        kind: number(0.0, true, 1.0, false),
        doc: "seed-box restitution (calibrated PMMA: 0.55, Table 11; Table 7 factor H)",
    },
    Spec {
        key: "seed_seed.cohesion_j_m3",
        unit: "J/m3",
        default: "0",
        kind: number(0.0, false, 1e8, false),
        doc: "seed-seed cohesion energy density (linear cohesion, EDEM style; an effect the paper's model lacks)",
    },
    Spec {
        key: "seed_box.cohesion_j_m3",
        unit: "J/m3",
        default: "0",
        kind: number(0.0, false, 1e8, false),
        doc: "seed-box cohesion energy density (linear cohesion)",
    },
    Spec {
        key: "seed_seed.adhesion_j_m2",
        unit: "J/m2",
        default: "0",
        kind: number(0.0, false, 1e4, false),
        doc: "seed-seed work of adhesion (JKR's pull-off 3/2 pi G R* held constant while in contact; an effect the paper's model lacks)",
    },
    Spec {
        key: "seed_box.adhesion_j_m2",
        unit: "J/m2",
        default: "0",
        kind: number(0.0, false, 1e4, false),
        doc: "seed-box work of adhesion",
    },
    Spec {
        key: "seed_seed.jkr_surface_energy_j_m2",
        unit: "J/m2",
        default: "0",
        kind: number(0.0, false, 1e4, false),
        doc: "seed-seed surface energy of JKR adhesion (EDEM's Hertz-Mindlin with JKR: pull-off 3 pi gamma R*, contacts break at a gap; an effect the paper's model lacks)",
    },
    Spec {
        key: "seed_box.jkr_surface_energy_j_m2",
        unit: "J/m2",
        default: "0",
        kind: number(0.0, false, 1e4, false),
        doc: "seed-box surface energy of JKR adhesion",
    },
    Spec {
        key: "seed_seed.bridge_volume_nl",
        unit: "nL",
        default: "0",
        kind: number(0.0, false, 1e3, false),
        doc: "seed-seed water bridge volume per contact (capillary force, Willett et al. 2000; an effect the paper's model lacks)",
    },
    Spec {
        key: "seed_box.bridge_volume_nl",
        unit: "nL",
        default: "0",
        kind: number(0.0, false, 1e3, false),
        doc: "seed-box water bridge volume per contact",
    },
    Spec {
        key: "moisture_pct",
        unit: "%",
        default: "measured",
        kind: number(0.0, false, 100.0, true),
        doc: "seed moisture content, wet basis (measured: Table 1); with surface_water_fraction it sets the water bridges",
    },
    Spec {
        key: "surface_water_fraction",
        unit: "1",
        default: "0",
        kind: number(0.0, false, 1.0, false),
        doc: "fraction of the seeds' water on their skins, shared among 6 bridges a seed (sets both bridge_volume_nl from moisture_pct and the seed mass; 0: the paper's moisture is inside the tubers)",
    },
    Spec {
        key: "seed_seed.epsd_rolling_friction",
        unit: "1",
        default: "0",
        kind: number(0.0, false, 1.0, false),
        doc: "seed-seed EPSD rolling friction (Ai et al. 2011 type C spring-dashpot), beside the constant torque's (set rolling_friction = 0 for EPSD instead)",
    },
    Spec {
        key: "seed_box.epsd_rolling_friction",
        unit: "1",
        default: "0",
        kind: number(0.0, false, 1.0, false),
        doc: "seed-box EPSD rolling friction",
    },
    Spec {
        key: "box",
        unit: "",
        default: "pmma",
        kind: Kind::Choice(&["pmma", "steel", "copper"]),
        doc: "material of the box and plates",
    },
    Spec {
        key: "size_spread",
        unit: "1",
        default: "1",
        kind: number(0.0, false, 1.5, false),
        doc: "seed volume spread as a multiple of the variety's measured one (Table 2; 0: monodisperse seeds)",
    },
];

/// The direct-shear rig's own parameters (materials: [`BULK_MATERIALS`]).
const DIRECT_SHEAR_OWN: &[Spec] = &[
    Spec {
        key: "normal_stress_kpa",
        unit: "kPa",
        default: "200",
        kind: number(0.0, true, 5000.0, false),
        doc: "normal stress the top plate holds (a list such as 50,100,150,200 runs each and fits Mohr-Coulomb)",
    },
    Spec {
        key: "shear_speed_m_s",
        unit: "m/s",
        default: "auto",
        kind: number(1e-4, false, 1.0, false),
        doc: "speed of the lower box (auto: paper 0.002; fast: inertial number 5e-4, at least 0.002; below 1e-4 a 19 mm shear is beyond 1e8 steps)",
    },
    Spec {
        key: "shear_displacement_mm",
        unit: "mm",
        default: "auto",
        kind: number(1.0, false, 24.72, false),
        doc: "how far the lower box moves (auto: 19, the paper's 0.002 m/s from 2.5 s to 12 s)",
    },
    Spec {
        key: "sample_mass_g",
        unit: "g",
        default: "auto",
        kind: number(0.0, true, f64::INFINITY, false),
        doc: "mass of seeds poured in (auto: fill the box to its rim and strike off the seeds whose centre lies above it, as the paper's box was filled and smoothed; the mass left is the output sample_mass_g, and the resolved parameter is the mass requested for the pour, before the strike; the rig takes ten mean seeds to three box volumes of solid seed, 4.9 to 241 g for Jinong 1)",
    },
    Spec {
        key: "max_rolling_creep",
        unit: "1",
        default: "1",
        kind: number(0.0, true, f64::INFINITY, false),
        doc: "fast profile: the rolling creep number the load and shear step may reach where the paper profile's is lower (output rolling_creep_number)",
    },
    DIRECT_SHEAR_DT,
];

/// The scraper of the open-box rigs.
const SCRAPER_SPEED: Spec = Spec {
    key: "scraper_speed_m_s",
    unit: "m/s",
    default: "0.5",
    kind: number(0.0, true, 20.0, false),
    doc: "speed of the levelling scraper (Section 6.2: 0.5 m/s; the pile's is not given, the same)",
};

/// The time step of the bulk rigs.
const BULK_DT: Spec = Spec {
    key: "dt_s",
    unit: "s",
    default: "auto",
    kind: number(DT_MIN_S, false, 1e-3, false),
    doc: "time step (auto: paper 5e-7; fast 0.3 of the smallest sphere's Rayleigh step)",
};

/// Direct shear's time step: the fast profile also bounds the shear phase's.
const DIRECT_SHEAR_DT: Spec = Spec {
    doc: "time step (auto: paper 5e-7; fast 0.3 of the smallest sphere's Rayleigh step, shearing at most the step of rolling creep number 1 or of the paper profile's creep; a value given is used throughout)",
    ..BULK_DT
};

/// Seed volume the open-box rigs pour, as a fraction of the box volume: above the packing of
/// every model at its calibrated parameters (Jinong 2's 9-sphere seeds pack at 0.73 of their
/// seed volume in the 75 mm box, so the earlier 0.65 left its box short of the rim), so that a
/// heap forms and the scraper strikes it off. Lower friction packs denser, and Jinong 2's
/// 9-sphere seeds fell short of the rim of the 120 mm pile box at 0.8: a bed short of it is
/// topped up ([`MAX_TOP_UPS`]), and one still short stops the run, saying to raise it.
const OPEN_BOX_FILL: f64 = 0.8;
const OPEN_BOX_FILL_DOC: &str = "seed volume poured, as a fraction of the box volume (0.8: above every model's packing at its calibrated parameters bar Jinong 2's flat seeds, so a heap forms and the scraper strikes it off; a bed short of the rim is topped up, see max_top_ups)";

/// The top-ups of the open boxes.
const MAX_TOP_UPS: Spec = Spec {
    key: "max_top_ups",
    unit: "1",
    default: "3",
    kind: Kind::Count { min: 0, max: 10 },
    doc: "further batches poured onto a settled bed short of the rim (each sized for the shortfall plus two seed diameters; all of them together at most a sixth of the first pour per top-up allowed, half of it at 3); a bed still short stops the run",
};

/// The piling test's own parameters.
const PILE_OWN: &[Spec] = &[
    Spec {
        key: "box_mm",
        unit: "mm",
        default: "120",
        kind: number(10.0, false, 500.0, false),
        doc: "inner side of the cubic PMMA box (Section 6.1: 120)",
    },
    Spec {
        key: "fill_solid_fraction",
        unit: "1",
        default: "0.8",
        kind: number(0.0, true, 2.0, false),
        doc: OPEN_BOX_FILL_DOC,
    },
    MAX_TOP_UPS,
    SCRAPER_SPEED,
    Spec {
        key: "baffle_speed_m_s",
        unit: "m/s",
        default: "1",
        kind: number(0.0, true, 20.0, false),
        doc: "speed at which the right baffle is pulled up (Section 6.1: 1 m/s)",
    },
    BULK_DT,
];

/// The bulk density test's own parameters.
const BULK_OWN: &[Spec] = &[
    Spec {
        key: "box_length_mm",
        unit: "mm",
        default: "75",
        kind: number(10.0, false, 500.0, false),
        doc: "inner length and width of the PMMA box (Section 6.2: 75)",
    },
    Spec {
        key: "box_height_mm",
        unit: "mm",
        default: "65",
        kind: number(10.0, false, 500.0, false),
        doc: "inner height of the box (Section 6.2: 65)",
    },
    Spec {
        key: "fill_solid_fraction",
        unit: "1",
        default: "0.8",
        kind: number(0.0, true, 2.0, false),
        doc: OPEN_BOX_FILL_DOC,
    },
    MAX_TOP_UPS,
    SCRAPER_SPEED,
    BULK_DT,
];

/// Rigs `chufa run` knows, with their parameter tables (concatenated).
const RIGS: &[(&str, &[&[Spec]], &str)] = &[
    (
        "direct-shear",
        &[DIRECT_SHEAR_OWN, BULK_MATERIALS],
        "split cylindrical shear box (61.8 mm x 20 mm), poured, struck level, servo-loaded and sheared; peak shear stress (Section 5.1)",
    ),
    (
        "pile",
        &[PILE_OWN, BULK_MATERIALS],
        "120 mm PMMA cube filled and levelled, right baffle pulled up; angle of repose of the remaining surface (Section 6.1)",
    ),
    (
        "bulk-density",
        &[BULK_OWN, BULK_MATERIALS],
        "seeds poured over a 75 x 75 x 65 mm PMMA box, scraped level; bulk density (Section 6.2)",
    ),
    (
        "free-fall",
        &[FREE_FALL],
        "a seed dropped on a plate; restitution = sqrt(h/H) (paper eq. 6)",
    ),
    (
        "pendulum",
        &[PENDULUM],
        "seed-seed impact at the bottom of a pendulum swing; restitution by eq. 7",
    ),
    (
        "seed-meter",
        &[SEED_METER],
        "vertical air-suction disc meter: seeds held on rotating holes, released at the cut-off, sown on moving ground; ISO 7256-1 indices",
    ),
    (
        "incline",
        &[INCLINE],
        "nine seeds fixed to a plate on a tilting plate; friction = tan of the sliding angle (eq. 8)",
    ),
];

/// The parameters `chufa run RIG` takes (`None` for an unknown rig), for the campaign store's
/// canonical cases.
pub(crate) fn rig_parameters(name: &str) -> Option<Vec<Spec>> {
    rig_specs(name).ok()
}

fn rig_specs(name: &str) -> Result<Vec<Spec>, BadInput> {
    RIGS.iter()
        .find(|(n, _, _)| *n == name)
        .map(|(_, s, _)| {
            let mut v = s.concat();
            // Rigs that take the effects take the plugins' effects too.
            if v.iter().any(|s| s.key == "seed_seed.cohesion_j_m3") {
                v.extend(crate::plugin::registered().iter().map(|e| e.spec()));
            }
            v
        })
        .ok_or_else(|| {
            BadInput(format!(
                "unknown rig {name:?} (valid: {}; `chufa bench` runs the settled box)",
                rig_names().join(", ")
            ))
        })
}

/// The names `chufa run` takes, in the order `chufa rigs` lists them.
fn rig_names() -> Vec<&'static str> {
    RIGS.iter().map(|(n, _, _)| *n).collect()
}

/// Any rig `chufa run` drives.
#[derive(Clone)]
enum AnyRig {
    FreeFall(FreeFall),
    Pendulum(chufa_rigs::Pendulum),
    Incline(chufa_rigs::Incline),
    DirectShear(Box<chufa_rigs::DirectShear>),
    Pile(Box<chufa_rigs::Pile>),
    BulkDensity(Box<chufa_rigs::BulkDensity>),
    SeedMeter(Box<chufa_rigs::SeedMeter>),
}

macro_rules! each_rig {
    ($self:expr, $r:ident => $e:expr) => {
        match $self {
            AnyRig::FreeFall($r) => $e,
            AnyRig::Pendulum($r) => $e,
            AnyRig::Incline($r) => $e,
            AnyRig::DirectShear($r) => $e,
            AnyRig::Pile($r) => $e,
            AnyRig::BulkDensity($r) => $e,
            AnyRig::SeedMeter($r) => $e,
        }
    };
}

impl Rig for AnyRig {
    fn name(&self) -> &'static str {
        each_rig!(self, r => r.name())
    }
    fn outputs(&self) -> &'static [chufa_core::OutputSpec] {
        each_rig!(self, r => r.outputs())
    }
    fn materials(&self) -> Result<chufa_core::MaterialTable, chufa_core::Error> {
        each_rig!(self, r => r.materials())
    }
    fn config(&self) -> chufa_core::WorldConfig {
        each_rig!(self, r => r.config())
    }
    fn capacity(&self) -> (usize, usize) {
        each_rig!(self, r => r.capacity())
    }
    fn setup(&mut self, w: &mut chufa_core::World<'_>) -> Result<(), chufa_core::Error> {
        each_rig!(self, r => r.setup(w))
    }
    fn control(&mut self, w: &mut chufa_core::World<'_>) -> chufa_core::Control {
        each_rig!(self, r => r.control(w))
    }
    fn output(&self, key: &str) -> Option<f64> {
        each_rig!(self, r => r.output(key))
    }
    fn phase(&self) -> &'static str {
        each_rig!(self, r => r.phase())
    }
    fn max_steps(&self, w: &chufa_core::World<'_>) -> u64 {
        each_rig!(self, r => r.max_steps(w))
    }
    fn series(&self) -> &'static [chufa_core::OutputSpec] {
        each_rig!(self, r => r.series())
    }
    fn sample(&self, w: &chufa_core::World<'_>, v: &mut [f64]) {
        each_rig!(self, r => r.sample(w, v))
    }
    fn save_state(&self, out: &mut [f64]) -> usize {
        each_rig!(self, r => r.save_state(out))
    }
    fn load_state(&mut self, s: &[f64]) -> Result<(), chufa_core::Error> {
        each_rig!(self, r => r.load_state(s))
    }
}

impl AnyRig {
    fn dt(&self) -> f64 {
        match self {
            AnyRig::FreeFall(r) => r.dt,
            AnyRig::Pendulum(r) => r.dt,
            AnyRig::Incline(r) => r.dt,
            AnyRig::DirectShear(r) => r.dt,
            AnyRig::Pile(r) => r.open_box.dt,
            AnyRig::BulkDensity(r) => r.open_box.dt,
            AnyRig::SeedMeter(r) => r.dt,
        }
    }
    fn set_dt(&mut self, dt: f64) {
        match self {
            AnyRig::FreeFall(r) => r.dt = dt,
            AnyRig::Pendulum(r) => r.dt = dt,
            AnyRig::Incline(r) => r.dt = dt,
            AnyRig::DirectShear(r) => r.set_dt(dt),
            AnyRig::Pile(r) => r.open_box.dt = dt,
            AnyRig::BulkDensity(r) => r.open_box.dt = dt,
            AnyRig::SeedMeter(r) => r.dt = dt,
        }
    }

    /// The value a bulk rig resolved for a parameter left to it (calibrated materials, auto
    /// speeds), for the run's JSON.
    fn resolved(&self, key: &str) -> Option<Value> {
        let (t, box_material) = match self {
            AnyRig::DirectShear(r) => (&r.materials, r.box_material),
            AnyRig::Pile(r) => (&r.open_box.materials, r.open_box.box_material),
            AnyRig::BulkDensity(r) => (&r.open_box.materials, r.open_box.box_material),
            _ => return None,
        };
        let seed = t.material(materials::SEED)?;
        let pair = |b: u8| t.interaction(materials::SEED, b);
        Some(match key {
            "seed.shear_modulus_pa" => json!(seed.shear_modulus()),
            "seed.poisson_ratio" => json!(seed.poisson_ratio),
            "seed_seed.static_friction" => json!(pair(materials::SEED)?.static_friction),
            "seed_seed.rolling_friction" => json!(pair(materials::SEED)?.rolling_friction),
            "seed_seed.restitution" => json!(pair(materials::SEED)?.restitution),
            "seed_box.static_friction" => json!(pair(box_material)?.static_friction),
            "seed_box.rolling_friction" => json!(pair(box_material)?.rolling_friction),
            "seed_box.restitution" => json!(pair(box_material)?.restitution),
            _ => match self {
                AnyRig::DirectShear(r) => match key {
                    "normal_stress_kpa" => json!(r.normal_stress_pa * 1e-3),
                    "shear_speed_m_s" => json!(r.shear_speed_m_s),
                    "shear_displacement_mm" => json!(r.shear_displacement_m * 1e3),
                    "sample_mass_g" => json!(r.sample_mass_kg * 1e3),
                    _ => return None,
                },
                _ => return None,
            },
        })
    }

    /// The model input the rig's measurement should recover: (output key, value, source).
    fn input(&self) -> (&'static str, f64, &'static str) {
        let table = self.materials().ok();
        let pair = |b: u8| {
            table
                .as_ref()
                .and_then(|t| t.interaction(materials::SEED, b))
        };
        match self {
            AnyRig::FreeFall(r) => (
                "restitution",
                pair(r.plate.material())
                    .map(|i| i.restitution)
                    .unwrap_or(f64::NAN),
                "Table 4",
            ),
            AnyRig::Pendulum(_) => (
                "restitution",
                pair(materials::SEED)
                    .map(|i| i.restitution)
                    .unwrap_or(f64::NAN),
                "Table 4, seed-seed",
            ),
            AnyRig::Incline(r) => (
                "friction_coefficient",
                pair(r.plate.material())
                    .map(|i| i.static_friction)
                    .unwrap_or(f64::NAN),
                "Table 5",
            ),
            AnyRig::DirectShear(r) => match r.variety.shear_test() {
                Some(t) if (r.normal_stress_pa - 200e3).abs() < 1.0 => (
                    "max_shear_stress_kpa",
                    t.max_shear_strength_kpa,
                    "Table 6, measured at 200 kPa",
                ),
                Some(t) => (
                    "max_shear_stress_kpa",
                    t.strength_at_kpa(r.normal_stress_pa * 1e-3),
                    "Table 6's Mohr-Coulomb line",
                ),
                None => ("max_shear_stress_kpa", f64::NAN, "no measurement"),
            },
            AnyRig::Pile(_) => (
                "angle_of_repose_deg",
                f64::NAN,
                "the paper plots its measured angles (Figure 22) without the numbers",
            ),
            AnyRig::BulkDensity(_) => (
                "bulk_density_kg_m3",
                f64::NAN,
                "the paper plots its measured densities (Figure 24) without the numbers",
            ),
            AnyRig::SeedMeter(_) => (
                "quality_of_feed_index",
                f64::NAN,
                "the paper has no seed-meter measurement (its stated next step)",
            ),
        }
    }
}

fn run(a: RunArgs) -> Result<ExitCode, BadInput> {
    let rig = a.rig.as_deref().unwrap_or("direct-shear");
    let specs = rig_specs(rig)?;
    let config = match &a.config {
        Some(path) => Some(
            std::fs::read_to_string(path)
                .map_err(|e| BadInput(format!("--config {}: {e}", path.display())))?,
        ),
        None => None,
    };
    if a.series_every == 0 {
        return Err(BadInput(
            "--series-every 0: the series needs a sampling interval of at least 1 step".into(),
        ));
    }
    for (flag, v) in [
        ("--vtk-interval-s", a.vtk_interval_s),
        ("--series-interval-s", a.series_interval_s),
    ] {
        if let Some(v) = v.filter(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(BadInput(format!(
                "{flag} {v}: the interval must be a positive, finite number of simulated seconds"
            )));
        }
    }
    if (a.checkpoint_every > 0 || a.stop_after.is_some()) && a.out.is_none() {
        return Err(BadInput("--checkpoint-every and --stop-after need --out DIR (checkpoints go to DIR/checkpoint.bin)".into()));
    }
    // A `--set KEY=V1,V2,...` is a sweep: one run per value (e.g. the normal stresses of a shear
    // test, which then also get a Mohr-Coulomb fit).
    let lists: Vec<usize> = (0..a.set.len())
        .filter(|&i| {
            a.set[i]
                .split_once('=')
                .is_some_and(|(_, v)| v.contains(','))
        })
        .collect();
    let mut keys: Vec<&str> = a
        .set
        .iter()
        .filter_map(|kv| kv.split_once('='))
        .map(|(k, _)| k.trim())
        .collect();
    keys.sort_unstable();
    if let Some(w) = keys.windows(2).find(|w| w[0] == w[1]) {
        return Err(BadInput(format!(
            "--set {}: given more than once (give one value, or one list V1,V2,...)",
            w[0]
        )));
    }
    if lists.len() > 1 {
        return Err(BadInput(format!(
            "--set: only one parameter can take a list of values (given: {})",
            lists
                .iter()
                .map(|&i| a.set[i].as_str())
                .collect::<Vec<_>>()
                .join("; ")
        )));
    }
    // (swept key and value, the --set list of the case)
    type Case = (Option<(String, String)>, Vec<String>);
    let mut cases: Vec<Case> = Vec::new();
    match lists.first() {
        None => cases.push((None, a.set.clone())),
        Some(&i) => {
            let (key, list) = a.set[i].split_once('=').expect("filtered above");
            let values: Vec<&str> = list.split(',').map(str::trim).collect();
            if let Some(v) = values
                .iter()
                .enumerate()
                .find(|(k, v)| values[..*k].contains(v))
            {
                return Err(BadInput(format!(
                    "--set {key}: the value {} is listed twice",
                    v.1
                )));
            }
            for v in values {
                let mut sets = a.set.clone();
                sets[i] = format!("{key}={v}");
                cases.push((Some((key.trim().to_string(), v.to_string())), sets));
            }
            if a.stop_after.is_some() {
                return Err(BadInput(
                    "--stop-after stops one run; a sweep runs several (resume each case from DIR/KEY=VALUE/checkpoint.bin)".into(),
                ));
            }
        }
    }
    // Every case is checked before any runs.
    let mut reqs: Vec<RunRequest> = Vec::new();
    for (label, sets) in &cases {
        let values = params::resolve(&specs, rig, config.as_deref(), sets).map_err(BadInput)?;
        // 50 and 50.0 are one case: compare the values as parsed, not as typed.
        if let Some((k, v)) = label
            && let Some(twin) = reqs.iter().position(|r| r.params.get(k) == values.get(k))
            && let Some((_, first)) = &cases[twin].0
        {
            return Err(BadInput(format!(
                "--set {k}: the value {v} is listed twice (as {first})"
            )));
        }
        let out = match (&a.out, label) {
            (Some(dir), Some((k, v))) => Some(dir.join(format!("{k}={v}"))),
            (out, _) => out.clone(),
        };
        let req = RunRequest {
            rig: rig.to_string(),
            variety: a.variety.variety().key().to_string(),
            spheres: a
                .spheres
                .unwrap_or(if rig == "direct-shear" { 9 } else { 1 }),
            profile: a.profile,
            seed: a.seed,
            params: values,
            vtk: a
                .vtk_interval_s
                .map_or(Every::Steps(a.vtk_every), Every::Seconds),
            series: a
                .series_interval_s
                .map_or(Every::Steps(a.series_every), Every::Seconds),
            checkpoint_every: a.checkpoint_every,
            out,
        };
        build_rig(&req)?;
        reqs.push(req);
    }
    let pours = PourCache::new(a.pour_cache.as_deref());
    if a.pour_cache.is_some() && (a.out.is_some() || a.trace_every.is_some()) {
        eprintln!(
            "note: --pour-cache is not used with --out or --trace-every, which record the pour: this run pours afresh"
        );
    }
    if cases.len() == 1 {
        let (code, j) = drive(
            &reqs[0],
            a.threads,
            a.json,
            a.stop_after,
            None,
            a.trace_every,
            a.pour_cache.as_ref().map(|_| &pours),
        )?;
        print_json(a.json, j.as_ref());
        return Ok(code);
    }
    let (key, _) = cases[0].0.clone().expect("a sweep");
    let mut results = Vec::new();
    for req in &reqs {
        let (code, j) = drive(
            req,
            a.threads,
            a.json,
            None,
            None,
            a.trace_every,
            Some(&pours),
        )?;
        match j {
            Some(j) if code == ExitCode::SUCCESS => results.push(j),
            _ => return Ok(code),
        }
    }
    let j = sweep_json(rig, &key, &results, reqs[0].variety.as_str());
    if let Some(dir) = &a.out {
        let text = serde_json::to_string_pretty(&j).expect("serialisable") + "\n";
        let (csv, svg) = sweep_table(rig, &key, &results);
        let written = files::write_atomic(&dir.join("result.json"), text.as_bytes())
            .and_then(|()| files::write_atomic(&dir.join("sweep.csv"), csv.as_bytes()))
            .and_then(|()| files::write_atomic(&dir.join("sweep.svg"), svg.as_bytes()));
        if let Err(e) = written {
            eprintln!("error: writing into --out {}: {e}", dir.display());
            return Ok(ExitCode::from(3));
        }
    }
    if a.json {
        print_json(true, Some(&j));
    } else if let Some(mc) = j["outputs"].as_object().filter(|o| !o.is_empty()) {
        crate::outln!("Mohr-Coulomb fit over {} normal stresses:", results.len());
        for (k, v) in mc {
            crate::outln!("  {k} = {v:.4}");
        }
        if let Some(m) = j.get("measured") {
            crate::outln!("  measured (Table 6): {m}");
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Print a run's JSON object on stdout (with `--json`).
fn print_json(json_out: bool, j: Option<&Value>) {
    if let (true, Some(j)) = (json_out, j) {
        crate::outln!("{}", serde_json::to_string_pretty(j).expect("serialisable"));
    }
}

/// The seed meter's event lists for the run's JSON: every release (time, hole, seed), every
/// landing (release and landing time, position along the row in the ground's frame) and the
/// spacings of the measured window.
fn meter_events(m: &chufa_rigs::SeedMeter) -> Value {
    let mut sp = vec![0.0; chufa_rigs::seed_meter::MAX_LANDINGS];
    let n = m.spacings_m(&mut sp);
    json!({
        "releases": m.releases().iter().map(|r| json!({
            "time_s": r.time_s, "hole": r.hole, "seed": r.seed, "travel_mm": r.travel_m * 1e3,
        })).collect::<Vec<_>>(),
        "landings": m.landings().iter().map(|l| json!({
            "seed": l.seed, "release_time_s": l.release_time_s, "landing_time_s": l.landing_time_s,
            "position_mm": l.ground_position_m * 1e3,
        })).collect::<Vec<_>>(),
        "spacings_mm": sp[..n].iter().map(|x| x * 1e3).collect::<Vec<_>>(),
    })
}

/// A sweep as a table (`sweep.csv`: the swept key, then every output of each case) and a plot
/// (`sweep.svg`: the seed meter's ISO 7256-1 indices, or each rig's first output, against the
/// swept key).
fn sweep_table(rig: &str, key: &str, cases: &[Value]) -> (String, String) {
    let outs: Vec<String> = cases
        .first()
        .and_then(|c| c["outputs"].as_object())
        .map(|o| o.keys().cloned().collect())
        .unwrap_or_default();
    let mut csv = format!("{key},{}\n", outs.join(","));
    let value = |c: &Value| match &c["parameters"][key]["value"] {
        Value::String(w) => w.clone(),
        v => v.as_f64().map_or_else(|| v.to_string(), |x| x.to_string()),
    };
    // A word sweep (plate=steel,pmma) is plotted against the case's place in the list.
    let words = cases
        .iter()
        .any(|c| c["parameters"][key]["value"].as_f64().is_none());
    let xs: Vec<f64> = cases
        .iter()
        .enumerate()
        .map(|(i, c)| {
            c["parameters"][key]["value"]
                .as_f64()
                .filter(|_| !words)
                .unwrap_or((i + 1) as f64)
        })
        .collect();
    for c in cases {
        let row: Vec<String> = outs
            .iter()
            .map(|k| {
                c["outputs"][k]
                    .as_f64()
                    .map_or(String::new(), |v| v.to_string())
            })
            .collect();
        csv.push_str(&format!("{},{}\n", value(c), row.join(",")));
    }
    let plotted: Vec<&str> = if rig == "seed-meter" {
        vec![
            "quality_of_feed_index",
            "multiples_index",
            "miss_index",
            "precision",
        ]
    } else {
        outs.first().map(|s| vec![s.as_str()]).unwrap_or_default()
    };
    let colours = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd"];
    let pts: Vec<Vec<(f64, f64, f64)>> = plotted
        .iter()
        .map(|k| {
            cases
                .iter()
                .zip(&xs)
                .filter_map(|(c, x)| Some((*x, c["outputs"][*k].as_f64()?, 0.0)))
                .collect()
        })
        .collect();
    let series: Vec<crate::validate::Series<'_>> = plotted
        .iter()
        .zip(&pts)
        .zip(colours.iter().cycle())
        .map(|((k, p), c)| (*k, *c, p.clone()))
        .collect();
    let y = if rig == "seed-meter" {
        "%"
    } else {
        plotted.first().copied().unwrap_or("")
    };
    let x_label = if words {
        let names: Vec<String> = cases.iter().map(value).collect();
        format!("{key} (case 1, 2, ...: {})", names.join(", "))
    } else {
        key.to_string()
    };
    let svg = crate::validate::xy_svg(&format!("{rig}: against {key}"), &x_label, y, &series);
    (csv, svg)
}

/// The JSON of a sweep: every case, and for direct shear over normal stresses the Mohr-Coulomb
/// fit beside the variety's measured one.
fn sweep_json(rig: &str, key: &str, cases: &[Value], variety: &str) -> Value {
    let values: Vec<Value> = cases
        .iter()
        .map(|c| c["parameters"][key]["value"].clone())
        .collect();
    let mut outputs = serde_json::Map::new();
    let mut measured = Value::Null;
    if rig == "direct-shear" && key == "normal_stress_kpa" {
        let points: Vec<(f64, f64)> = cases
            .iter()
            .filter_map(|c| {
                Some((
                    c["parameters"][key]["value"].as_f64()?,
                    c["outputs"]["max_shear_stress_kpa"].as_f64()?,
                ))
            })
            .collect();
        if let Some((c, phi, r2)) = chufa_rigs::direct_shear::mohr_coulomb(&points) {
            outputs.insert("cohesion_kpa".into(), json!(c));
            outputs.insert("internal_friction_angle_deg".into(), json!(phi));
            outputs.insert("r_squared".into(), json!(r2));
        }
        if let Some(t) = chufa_seeds::by_key(variety).and_then(|v| v.shear_test()) {
            measured = json!({
                "cohesion_kpa": t.cohesion_kpa,
                "internal_friction_angle_deg": t.internal_friction_angle_deg,
                "max_shear_strength_kpa": t.max_shear_strength_kpa,
                "source": "Table 6",
            });
        }
    }
    let wall: f64 = cases.iter().filter_map(|c| c["wall_time_s"].as_f64()).sum();
    json!({
        "rig": rig,
        "sweep": {"key": key, "values": values},
        "cases": cases,
        "outputs": outputs,
        "measured": measured,
        "wall_time_s": wall,
    })
}

fn resume(a: ResumeArgs) -> Result<ExitCode, BadInput> {
    let ck: RunCheckpoint = checkpoint::read(&a.checkpoint)
        .map_err(|e| BadInput(format!("{}: {e}", a.checkpoint.display())))?;
    let req = ck.run.clone();
    let (code, j) = drive(&req, a.threads, a.json, None, Some(ck), None, None)?;
    print_json(a.json, j.as_ref());
    Ok(code)
}

/// The seed model of a request: the sphere of the mean seed's volume (one sphere), or the paper's
/// filling of the mean seed in a random orientation drawn from the request's seed.
fn seed_model(
    variety: &'static dyn Variety,
    req: &RunRequest,
) -> Result<(Clump, chufa_core::glam::DQuat, f64), BadInput> {
    let dims = variety.dimensions();
    let d_eq = (dims.length.mean_mm * dims.width.mean_mm * dims.thickness.mean_mm).cbrt() * 1e-3;
    if req.spheres == 1 {
        return Ok((
            Clump::sphere(0.5 * d_eq, variety.density_kg_m3(), materials::SEED),
            chufa_core::glam::DQuat::IDENTITY,
            d_eq,
        ));
    }
    let r = seeds_cli::build_shape(
        variety,
        req.spheres,
        seeds_cli::Builder::Paper,
        chufa_seeds::MassMode::Ellipsoid,
    )
    .map_err(|e| BadInput(format!("--spheres: {e}; 1 gives the equivalent sphere")))?;
    let mut rng = chufa_rigs::SplitMix64::new(req.seed);
    // Shoemake's uniform random rotation.
    let (u1, u2, u3) = (rng.uniform(), rng.uniform(), rng.uniform());
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    let tau = std::f64::consts::TAU;
    let q = chufa_core::glam::DQuat::from_xyzw(
        a * (tau * u2).sin(),
        a * (tau * u2).cos(),
        b * (tau * u3).sin(),
        b * (tau * u3).cos(),
    );
    Ok((r.clump, q.normalize(), d_eq))
}

/// Build the request's rig, with every check before any simulation (parameters, materials, the
/// time step against the smallest sphere's Rayleigh step).
fn build_rig(req: &RunRequest) -> Result<(AnyRig, f64), BadInput> {
    let variety = chufa_seeds::by_key(&req.variety).ok_or_else(|| {
        BadInput(format!(
            "variety {:?} is not known (valid: jinong1, jinong2, jinong3)",
            req.variety
        ))
    })?;
    let (seed, orientation, d_eq) = seed_model(variety, req)?;
    bridge_volumes_nl(variety, &req.params)?;
    let mut smallest = seed
        .spheres
        .iter()
        .map(|s| s.radius)
        .fold(f64::INFINITY, f64::min);
    let n = |k: &str| params::number(&req.params, k);
    let plate = || plate_from(params::word(&req.params, "plate").unwrap_or("steel"));
    // The open boxes' size check names the box, not the key that set it.
    let bad = |e: chufa_core::ParamError| {
        let keys = match (
            e.field == chufa_rigs::bulk::BOX_SIZE_FIELD,
            req.rig.as_str(),
        ) {
            (true, "pile") => " (set by box_mm)",
            (true, _) => " (set by box_length_mm and box_height_mm)",
            (false, _) => "",
        };
        BadInput(format!("{e}{keys}"))
    };
    // The volume spread a pour draws from: the measured one (Table 2) times `size_spread`.
    let spread = || {
        let cv = chufa_seeds::population::volume_cv(&variety.dimensions());
        let k = n("size_spread").unwrap_or(1.0);
        if k * cv > 0.35 {
            return Err(BadInput(format!(
                "size_spread = {k}: {} has a measured volume spread of {cv:.3}, and pours take at most 0.35 (size_spread up to {:.2})",
                variety.key(),
                0.35 / cv
            )));
        }
        Ok(k * cv)
    };
    // Fast profiles, by the measured accuracy of what each rig recovers (docs/validation.md,
    // section 1): free fall and pendulum 0.05 of the Rayleigh step (at 0.1 Jinong 1 on PMMA,
    // e = 0.41, measured 0.3984, -2.8 %, against 0.4090 with the paper's 5e-7 s; the seed-seed
    // impact gave -4 % for e = 0.28), the incline 0.1.
    let (mut rig, fast) = match req.rig.as_str() {
        "free-fall" => {
            let mut ff = FreeFall::new(
                variety,
                plate()?,
                n("drop_height_mm").unwrap_or(100.0),
                seed,
                1e-5,
            )
            .map_err(bad)?;
            ff.orientation = orientation;
            ff.overrides = chufa_rigs::Overrides {
                restitution: n("seed_plate.restitution"),
                static_friction: n("seed_plate.static_friction"),
                youngs_modulus: n("seed.youngs_modulus_pa"),
                poisson_ratio: n("seed.poisson_ratio"),
            };
            (AnyRig::FreeFall(ff), 0.05)
        }
        "pendulum" => {
            let p = chufa_rigs::Pendulum::new(
                variety,
                n("release_height_mm").unwrap_or(50.0),
                seed,
                1e-5,
            )
            .map_err(bad)?;
            (AnyRig::Pendulum(p), 0.05)
        }
        "seed-meter" => {
            let d = chufa_rigs::SeedMeterParams::default();
            // `Kind::Count` parameters: whole numbers, checked.
            let count = |k: &str, dflt: usize| n(k).map_or(dflt, |x| x as usize);
            let p = chufa_rigs::SeedMeterParams {
                disc_rpm: n("disc_rpm").unwrap_or(d.disc_rpm),
                holes: count("holes", d.holes),
                hole_diameter_mm: n("hole_diameter_mm").unwrap_or(d.hole_diameter_mm),
                pitch_radius_mm: n("pitch_radius_mm").unwrap_or(d.pitch_radius_mm),
                vacuum_kpa: n("vacuum_kpa").unwrap_or(d.vacuum_kpa),
                cutoff_angle_deg: n("cutoff_angle_deg").unwrap_or(d.cutoff_angle_deg),
                travel_speed_kmh: n("travel_speed_kmh").unwrap_or(d.travel_speed_kmh),
                drop_height_mm: n("drop_height_mm").unwrap_or(d.drop_height_mm),
                seeds: count("seeds", d.seeds),
                revolutions: n("revolutions").unwrap_or(d.revolutions),
                ..d
            };
            let m = chufa_rigs::SeedMeter::with_variety(variety, p, req.seed)
                .map_err(|e| BadInput(format!("seed-meter: {e}")))?;
            (AnyRig::SeedMeter(Box::new(m)), 0.3)
        }
        "incline" => {
            let i = chufa_rigs::Incline::new(
                variety,
                plate()?,
                n("tilt_rate_deg_s").unwrap_or(1.0),
                n("start_angle_deg").unwrap_or(0.0),
                seed,
                1e-5,
            )
            .map_err(bad)?;
            (AnyRig::Incline(i), 0.1)
        }
        // Bulk rigs: 0.3 of the Rayleigh step (EDEM's recommended 20-40 %), direct shear's shear
        // phase bounded by the rolling creep below; the fast profile's agreement with the
        // paper's 5e-7 s is measured by `chufa validate` (section 5).
        "direct-shear" => {
            let (mats, box_mat) = bulk_materials(variety, &req.params)?;
            let pour = chufa_rigs::Pour::new(seed, spread()?, req.seed).map_err(bad)?;
            let paper = req.profile == ProfileArg::Paper;
            let disp_mm = n("shear_displacement_mm").unwrap_or(19.0);
            let fill = n("sample_mass_g").map_or(chufa_rigs::Fill::Level, |g| {
                chufa_rigs::Fill::Mass(g * 1e-3)
            });
            let timing = if paper {
                chufa_rigs::Timing::Fixed {
                    load_at_s: 2.0,
                    shear_at_s: 2.5,
                }
            } else {
                chufa_rigs::Timing::Settled
            };
            let mut ds = chufa_rigs::DirectShear::new(
                variety,
                mats,
                box_mat,
                pour,
                n("normal_stress_kpa").unwrap_or(200.0) * 1e3,
                0.002,
                disp_mm * 1e-3,
                fill,
                timing,
                1e-5,
            )
            .map_err(bad)?;
            ds.shear_speed_m_s = match n("shear_speed_m_s") {
                Some(v) => v,
                None if paper => 0.002,
                None => ds.speed_for_inertial_number(5e-4).max(0.002),
            };
            smallest = ds.pour.smallest_radius();
            (AnyRig::DirectShear(Box::new(ds)), 0.3)
        }
        "pile" | "bulk-density" => {
            let (mats, box_mat) = bulk_materials(variety, &req.params)?;
            let pour = chufa_rigs::Pour::new(seed, spread()?, req.seed).map_err(bad)?;
            smallest = pour.smallest_radius();
            let pile = req.rig == "pile";
            let size = if pile {
                chufa_core::glam::DVec3::splat(n("box_mm").unwrap_or(120.0) * 1e-3)
            } else {
                let l = n("box_length_mm").unwrap_or(75.0) * 1e-3;
                chufa_core::glam::DVec3::new(l, l, n("box_height_mm").unwrap_or(65.0) * 1e-3)
            };
            let fill = n("fill_solid_fraction").unwrap_or(OPEN_BOX_FILL);
            let mass = fill * variety.density_kg_m3() * size.x * size.y * size.z;
            let mut b = chufa_rigs::OpenBox::new(
                mats,
                box_mat,
                pour,
                size,
                mass,
                n("scraper_speed_m_s").unwrap_or(0.5),
                1e-5,
            )
            .map_err(bad)?;
            b.max_top_ups = n("max_top_ups").map_or(chufa_rigs::bulk::TOP_UPS, |x| x as u32);
            if pile {
                let p =
                    chufa_rigs::Pile::new(b, n("baffle_speed_m_s").unwrap_or(1.0)).map_err(bad)?;
                (AnyRig::Pile(Box::new(p)), 0.3)
            } else {
                (
                    AnyRig::BulkDensity(Box::new(chufa_rigs::BulkDensity::new(b))),
                    0.3,
                )
            }
        }
        other => {
            return Err(rig_specs(other)
                .err()
                .unwrap_or(BadInput(format!("unknown rig {other:?}"))));
        }
    };
    let mats = rig.materials().map_err(|e| BadInput(e.to_string()))?;
    let seed_m = mats.material(materials::SEED).expect("seed material");
    let limit = chufa_core::timestep::rayleigh_time_step(smallest, seed_m);
    let dt = n("dt_s").unwrap_or(match req.profile {
        ProfileArg::Paper => 5e-7,
        ProfileArg::Fast => fast * limit,
    });
    if dt > limit {
        return Err(BadInput(format!(
            "dt_s = {dt:e} is above the stable limit: the Rayleigh time step of this seed is {limit:.3e} s (EDEM recommends 20-40 % of it)"
        )));
    }
    rig.set_dt(dt);
    if let (AnyRig::DirectShear(ds), ProfileArg::Fast, None) = (&mut rig, req.profile, n("dt_s")) {
        ds.limit_shear_dt_by_rolling_creep(
            n("max_rolling_creep").unwrap_or(chufa_rigs::MAX_ROLLING_CREEP),
        );
    }
    Ok((rig, d_eq))
}

/// The water bridge volumes (seed–seed, seed–box) a run's parameters ask for, nL: the two
/// `bridge_volume_nl` keys, or, with `surface_water_fraction` above 0, the volume the seeds'
/// surface water makes at `moisture_pct` ([`chufa_contact::bridge::volume_from_moisture_m3`],
/// from the variety's mean seed mass, Table 1) for both. Setting both ways is refused: each
/// alone says what every bridge holds.
fn bridge_volumes_nl(
    variety: &dyn Variety,
    p: &std::collections::BTreeMap<String, params::Param>,
) -> Result<(f64, f64), BadInput> {
    let n = |k: &str| params::number(p, k).unwrap_or(0.0);
    let given = (
        n("seed_seed.bridge_volume_nl"),
        n("seed_box.bridge_volume_nl"),
    );
    let f = n("surface_water_fraction");
    if f == 0.0 {
        return Ok(given);
    }
    if given != (0.0, 0.0) {
        return Err(BadInput(format!(
            "surface_water_fraction = {f} derives the bridge volumes from moisture_pct, and seed_seed.bridge_volume_nl = {} / seed_box.bridge_volume_nl = {} set them by hand: set one way only",
            given.0, given.1
        )));
    }
    let mc = params::number(p, "moisture_pct").unwrap_or(variety.moisture_pct());
    let mass_kg = variety.thousand_seed_weight_g() * 1e-6;
    let v = chufa_contact::bridge::volume_from_moisture_m3(mass_kg, mc, f) * 1e12;
    Ok((v, v))
}

/// The contact model of a run: the paper's, with the effects its parameters switch on, and the
/// plugins' effects after them.
/// `table` and `largest_radius_m` bound how far JKR contacts reach; `bridges_nl` are the water
/// bridge volumes ([`bridge_volumes_nl`]).
fn effects_model(
    p: &std::collections::BTreeMap<String, params::Param>,
    table: &chufa_core::MaterialTable,
    largest_radius_m: f64,
    bridges_nl: (f64, f64),
) -> (EffectsModel, crate::plugin::UserSlot) {
    (
        builtin_effects(p, table, largest_radius_m, bridges_nl),
        crate::plugin::UserSlot::from_params(|k| params::number(p, k)),
    )
}

fn builtin_effects(
    p: &std::collections::BTreeMap<String, params::Param>,
    table: &chufa_core::MaterialTable,
    largest_radius_m: f64,
    bridges_nl: (f64, f64),
) -> EffectsModel {
    let n = |k: &str| params::number(p, k).unwrap_or(0.0);
    // The softest pair breaks JKR contacts at the widest gap.
    let k = table.len() as u8;
    let softest = (0..k)
        .flat_map(|a| (0..k).map(move |b| (a, b)))
        .filter(|&(a, b)| table.interaction(a, b).is_some())
        .map(|(a, b)| table.pair(a, b).e_star)
        .fold(f64::INFINITY, f64::min);
    (
        chufa_contact::Jkr::new(
            n("seed_seed.jkr_surface_energy_j_m2"),
            n("seed_box.jkr_surface_energy_j_m2"),
            largest_radius_m,
            softest,
        ),
        chufa_contact::HertzMindlin,
        chufa_contact::ConstantTorque,
        chufa_contact::EpsdRolling {
            particle_friction: n("seed_seed.epsd_rolling_friction"),
            wall_friction: n("seed_box.epsd_rolling_friction"),
            model: chufa_contact::Epsd::default(),
        },
        chufa_contact::LinearCohesion {
            particle_j_m3: n("seed_seed.cohesion_j_m3"),
            wall_j_m3: n("seed_box.cohesion_j_m3"),
        },
        chufa_contact::ConstantAdhesion {
            particle_j_m2: n("seed_seed.adhesion_j_m2"),
            wall_j_m2: n("seed_box.adhesion_j_m2"),
        },
        chufa_contact::LiquidBridge::water(bridges_nl.0 * 1e-12, bridges_nl.1 * 1e-12),
    )
}

/// The calibrated material table of a variety (Table 11) with the bulk rigs' `--set` overrides,
/// and the box material's index.
fn bulk_materials(
    v: &'static dyn Variety,
    p: &std::collections::BTreeMap<String, params::Param>,
) -> Result<(chufa_core::MaterialTable, u8), BadInput> {
    use chufa_core::{Interaction, Material};
    let bad = |e: chufa_core::Error| BadInput(e.to_string());
    let (cal, box_mat) = calibrated_defaults(v, p)?;
    // A key left at its default takes exactly the value `keyword_default` reports for it.
    let n = |k: &str| {
        params::number(p, k)
            .or_else(|| calibrated_value(v, &cal, box_mat, k))
            .ok_or_else(|| BadInput(format!("{k}: no calibrated value in the table")))
    };
    let mut t = cal.clone();
    let seed = Material::from_shear_modulus(
        n("seed.shear_modulus_pa")?,
        n("seed.poisson_ratio")?,
        v.density_kg_m3(),
    )
    .map_err(|e| BadInput(format!("seed material: {e}")))?;
    t.set_material(materials::SEED, seed).map_err(bad)?;
    for (prefix, other) in [("seed_seed", materials::SEED), ("seed_box", box_mat)] {
        let k = |f: &str| n(&format!("{prefix}.{f}"));
        let new = Interaction::new(
            k("restitution")?,
            k("static_friction")?,
            k("rolling_friction")?,
        )
        .map_err(|e| BadInput(format!("{prefix}: {e}")))?;
        t.set_pair(materials::SEED, other, new).map_err(bad)?;
    }
    Ok((t, box_mat))
}

/// The variety's calibrated material table (Table 11) before any override, and the index of the
/// box material `p` names (PMMA by default).
fn calibrated_defaults(
    v: &dyn Variety,
    p: &std::collections::BTreeMap<String, params::Param>,
) -> Result<(chufa_core::MaterialTable, u8), BadInput> {
    let cal = chufa_seeds::material_table(v, chufa_seeds::ParameterSet::Calibrated)
        .map_err(|e| BadInput(e.to_string()))?;
    let box_mat = plate_from(params::word(p, "box").unwrap_or("pmma"))?.material();
    Ok((cal, box_mat))
}

/// The number a bulk rig uses for material `key` left at its default `calibrated`: Table 11's
/// value for the variety, the seed–box pairs against `box_mat` (`None` for other keys).
fn calibrated_value(
    v: &dyn Variety,
    cal: &chufa_core::MaterialTable,
    box_mat: u8,
    key: &str,
) -> Option<f64> {
    let c = v.calibrated();
    let (prefix, field) = key.split_once('.')?;
    let other = match prefix {
        "seed" => {
            return match field {
                "shear_modulus_pa" => Some(c.shear_modulus_pa),
                "poisson_ratio" => Some(c.poisson_ratio),
                _ => None,
            };
        }
        "seed_seed" => materials::SEED,
        "seed_box" => box_mat,
        _ => return None,
    };
    let pair = cal.interaction(materials::SEED, other)?;
    match field {
        "restitution" => Some(pair.restitution),
        "static_friction" => Some(pair.static_friction),
        "rolling_friction" => Some(pair.rolling_friction),
        _ => None,
    }
}

/// What `rig`'s keyword defaults resolve to for `variety` under `sets` (the box material among
/// them): a function of the key giving the number a `--set KEY=NUMBER` must have, to the bit, to
/// run the same simulation as leaving the key out, so that a campaign store keys both as one
/// case. `None` for rigs whose keywords are resolved otherwise (speeds and steps set by the
/// profile, the single-seed rigs' measured pairs) or names that are not valid; the function
/// gives `None` for keys other than the calibrated materials.
pub(crate) fn keyword_default(
    rig: &str,
    variety: &str,
    sets: &[String],
) -> Option<impl Fn(&str) -> Option<f64>> {
    let specs = rig_specs(rig).ok()?;
    let p = params::resolve(&specs, rig, None, sets).ok()?;
    calibrated_resolver(rig, variety, &p)
}

/// [`keyword_default`]'s function for parameters already resolved (`p`).
fn calibrated_resolver(
    rig: &str,
    variety: &str,
    p: &std::collections::BTreeMap<String, params::Param>,
) -> Option<impl Fn(&str) -> Option<f64> + use<>> {
    if !matches!(rig, "direct-shear" | "pile" | "bulk-density") {
        return None;
    }
    let v = VarietyArg::from_str(variety, true).ok()?.variety();
    let (cal, box_mat) = calibrated_defaults(v, p).ok()?;
    Some(move |key: &str| calibrated_value(v, &cal, box_mat, key))
}

/// Parameters that act only after a rig's pour: runs that differ in these alone pour the same
/// sample to the bit and can share it ([`crate::pours`]). Direct shear's normal stress first acts
/// on the plate lowered after the pour (its fast-profile shear speed and step follow from it, also
/// only when shearing starts); its shear displacement sizes the flanges, which exist during the
/// pour, so it stays in the key. `None`: the rig's runs share nothing.
fn after_pour_keys(rig: &str) -> Option<&'static [&'static str]> {
    match rig {
        "direct-shear" => Some(&["normal_stress_kpa"]),
        _ => None,
    }
}

/// The key of `req`'s pour: the build and everything asked except [`after_pour_keys`] and what
/// only records the run (files, checkpoints). `None` for rigs that share no pour, and when the
/// build cannot be told (an unreadable binary): the run then pours afresh, as it always may.
fn pour_key(req: &RunRequest) -> Option<String> {
    let after = after_pour_keys(&req.rig)?;
    let mut params = req.params.clone();
    params.retain(|k, _| !after.contains(&k.as_str()));
    // A calibrated material given as its very number pours the sample the default does (the
    // same table to the bit), so it keys as the default, as the campaign store keys it.
    if let (Some(calibrated), Ok(specs)) = (
        calibrated_resolver(&req.rig, &req.variety, &req.params),
        rig_specs(&req.rig),
    ) {
        for s in specs.iter().filter(|s| s.default == "calibrated") {
            if let Some(v) = params.get_mut(s.key)
                && let params::Param::Number(x) = v
                && calibrated(s.key).is_some_and(|d| d.to_bits() == x.to_bits())
            {
                *v = params::Param::Default;
            }
        }
    }
    let key = json!({
        "build": crate::doe_cli::build_id().ok()?,
        "rig": req.rig,
        "variety": req.variety,
        "spheres": req.spheres,
        "profile": req.profile,
        "seed": req.seed,
        "params": params,
    });
    Some(key.to_string())
}

/// Run `req` to the end (or to an interruption, exit 130 with a checkpoint), from the start or
/// from `resume`. With `pours`, a run that shares its pour ([`after_pour_keys`]) continues from
/// the one saved for its key, or saves its own the step it leaves the pour phase.
fn drive(
    req: &RunRequest,
    n_threads: usize,
    json_out: bool,
    stop_after: Option<u64>,
    resume: Option<RunCheckpoint>,
    trace_every: Option<u64>,
    pours: Option<&PourCache>,
) -> Result<(ExitCode, Option<Value>), BadInput> {
    if n_threads == 0 || n_threads > 256 {
        return Err(BadInput(format!(
            "--threads {n_threads} is outside 1..=256"
        )));
    }
    let (mut ff, d_eq) = build_rig(req)?;
    if let AnyRig::DirectShear(ds) = &ff {
        let i = ds.inertial_number();
        if i >= chufa_rigs::direct_shear::QUASI_STATIC_INERTIAL_NUMBER {
            eprintln!(
                "note: the shear's inertial number is {i:.2e}, at or above the quasi-static {} (the paper's 0.002 m/s and the fast profile stay below it): the strength may carry a rate effect",
                chufa_rigs::direct_shear::QUASI_STATIC_INERTIAL_NUMBER
            );
        }
    }
    // The seed meter's release and landing records do not fit a checkpoint's rig state: refuse
    // what would resume into a wrong run rather than write it.
    let resumable = !matches!(ff, AnyRig::SeedMeter(_));
    if !resumable && (req.checkpoint_every > 0 || stop_after.is_some() || resume.is_some()) {
        return Err(BadInput(
            "seed-meter: runs cannot be checkpointed or resumed yet (its event records do not fit a checkpoint); run it without --checkpoint-every and --stop-after".into(),
        ));
    }
    let variety = chufa_seeds::by_key(&req.variety).expect("checked by build_rig");
    let (input_key, input_value, input_source) = ff.input();
    let threads = Threads::new(n_threads).map_err(BadInput)?;
    let mut files = match &req.out {
        Some(dir) => {
            let f = RunFiles::new(dir, &ff, req.vtk, req.series)
                .map_err(|e| BadInput(format!("--out {}: {e}", dir.display())))?;
            Some(match &resume {
                Some(ck) => f.resume(ck.files.clone()),
                None => f,
            })
        }
        None => None,
    };
    if let Some(ck) = &resume {
        ff.load_state(&ck.rig_state)
            .map_err(|e| BadInput(format!("checkpoint: {e}")))?;
    }
    // A pour is shared only by runs that record nothing of it (files, a trace) and start at the
    // beginning.
    let key = match pours {
        Some(_) if resume.is_none() && req.out.is_none() && trace_every.is_none() => pour_key(req),
        _ => None,
    };
    let reused = key.as_deref().and_then(|k| pours.and_then(|c| c.get(k)));
    if let Some(p) = &reused {
        ff.load_state(&p.rig_state)
            .map_err(|e| BadInput(format!("saved pour: {e}")))?;
    }
    let mut save_pour = key.filter(|_| reused.is_none());
    let interrupt = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        let _ = signal_hook::flag::register(sig, Arc::clone(&interrupt));
    }
    let mut io_error = None;
    let mut interrupted_at = None;
    let bar = crate::progress::Progress::new(json_out, ff.name());
    // A rig's own hooks (the seed meter's suction); the others step with `()`, which lets the
    // core fuse the force sum with the second half-kick.
    let suction = match &ff {
        AnyRig::SeedMeter(m) => Some(m.suction()),
        _ => None,
    };
    let table = ff
        .materials()
        .map_err(|e| BadInput(format!("materials: {e}")))?;
    // The seed's mean equivalent *diameter* as the largest radius, on purpose: no sphere of a
    // clump comes near it (the axes are within some tens of per cent of d_eq), and the JKR
    // reach grows only as R*^(1/3), so the bound lists pairs 26 % further out than needed.
    let bridges = bridge_volumes_nl(variety, &req.params)?;
    let model = effects_model(&req.params, &table, d_eq, bridges);
    let on_step = |w: &chufa_core::World<'_>, rig: &AnyRig| {
        bar.update(w.step_count(), rig.max_steps(w), w.time());
        if save_pour.is_some() && rig.phase() != "pour" {
            if let (Some(cache), Some(key)) = (pours, save_pour.take()) {
                // The cache only saves time: a pour it cannot keep is poured again next time.
                if let Err(e) = cache.put(&Pour::capture(key, w, rig, ())) {
                    eprintln!("note: the pour could not be saved for reuse: {e}");
                }
            }
        }
        if let Some(every) = trace_every.filter(|&e| e > 0 && w.step_count() % e == 0) {
            let mut v = vec![0.0; rig.series().len()];
            rig.sample(w, &mut v);
            let cols: Vec<String> = rig
                .series()
                .iter()
                .zip(&v)
                .map(|(s, x)| format!("{}={x:.5}", s.key))
                .collect();
            eprintln!(
                "step {} t={:.5} s phase={} ke={:.3e} J {}",
                w.step_count(),
                w.time(),
                rig.phase(),
                w.kinetic_energy(),
                cols.join(" ")
            );
            let _ = every;
        }
        if let Some(f) = files.as_mut() {
            if let Err(e) = f.observe(w, rig) {
                io_error = Some(e);
                return false;
            }
            let step = w.step_count();
            let stop = interrupt.load(Ordering::Relaxed) || stop_after.is_some_and(|n| step >= n);
            if resumable
                && (stop
                    || (req.checkpoint_every > 0 && step % req.checkpoint_every == 0 && step > 0))
            {
                let ck = RunCheckpoint::capture(req.clone(), w, rig, f.state());
                if let Err(e) = checkpoint::write(&f.dir().join("checkpoint.bin"), &ck) {
                    io_error = Some(e);
                    return false;
                }
            }
            if stop {
                interrupted_at = Some(step);
                return false;
            }
        } else if interrupt.load(Ordering::Relaxed) {
            interrupted_at = Some(w.step_count());
            return false;
        }
        true
    };
    let start = resume
        .as_ref()
        .map(|c| &c.world)
        .or(reused.as_ref().map(|p| &p.world));
    let result = match suction {
        Some(mut hooks) => {
            crate::execute_hooked(&mut ff, &model, &mut hooks, &threads, start, on_step)
        }
        None => execute_from(&mut ff, &model, &threads, start, on_step),
    };
    bar.finish();
    if let Some(e) = io_error {
        eprintln!("error: writing into --out: {e}");
        return Ok((ExitCode::from(3), None));
    }
    let out = match result {
        Ok(o) => o,
        Err(crate::RunError::Setup(e)) => return Err(BadInput(e.to_string())),
        Err(e) => {
            eprintln!("error: {e}");
            return Ok((ExitCode::from(3), None));
        }
    };
    if let Some(step) = interrupted_at {
        match &req.out {
            Some(_) if !resumable => eprintln!(
                "interrupted at step {step} (seed-meter runs cannot be resumed, so no checkpoint)"
            ),
            Some(dir) => eprintln!(
                "interrupted at step {step}; resume with: chufa resume {}",
                dir.join("checkpoint.bin").display()
            ),
            None => eprintln!("interrupted at step {step} (no --out DIR, so no checkpoint)"),
        }
        return Ok((ExitCode::from(130), None));
    }
    // A rig that stopped before its end (the runaway guard `max_steps`, or a phase that could
    // not finish) has outputs missing: that is a failed run, never a result.
    if ff.phase() != "done" {
        let missing: Vec<&str> = ff
            .outputs()
            .iter()
            .filter(|o| ff.output(o.key).is_none())
            .map(|o| o.key)
            .collect();
        eprintln!(
            "error: {} did not finish: it stopped in phase {:?} at step {} (t = {} s; the phase ran out of its step limit or cannot go on); missing outputs: {}",
            ff.name(),
            ff.phase(),
            out.steps,
            time_text(out.simulated_time_s),
            if missing.is_empty() {
                "none".to_string()
            } else {
                missing.join(", ")
            }
        );
        return Ok((ExitCode::from(3), None));
    }
    let get = |k: &str| {
        out.outputs
            .iter()
            .find(|(kk, _)| *kk == k)
            .map(|x| x.1)
            .unwrap_or(f64::NAN)
    };
    let mats = ff.materials().map_err(|e| BadInput(e.to_string()))?;
    let seed_m = *mats.material(materials::SEED).expect("seed material");
    let plate_pair = match &ff {
        AnyRig::FreeFall(r) => mats.interaction(materials::SEED, r.plate.material()),
        _ => None,
    };
    let mut resolved: Vec<(&str, Value, &str)> = vec![("variety", json!(variety.key()), "")];
    for spec in rig_specs(&req.rig)? {
        let value = match (spec.key, req.params.get(spec.key)) {
            ("dt_s", _) => json!(ff.dt()),
            (_, Some(params::Param::Number(x))) => json!(x),
            (_, Some(params::Param::Word(w))) => json!(w),
            ("seed_plate.restitution", _) => json!(plate_pair.map(|p| p.restitution)),
            ("seed_plate.static_friction", _) => json!(plate_pair.map(|p| p.static_friction)),
            ("seed.youngs_modulus_pa", _) => json!(seed_m.youngs_modulus),
            ("seed.poisson_ratio", _) => json!(seed_m.poisson_ratio),
            _ => ff.resolved(spec.key).unwrap_or(Value::Null),
        };
        resolved.push((spec.key, value, spec.unit));
    }
    resolved.push(("seed_diameter_mm", json!(d_eq * 1e3), "mm"));
    resolved.push(("spheres", json!(req.spheres), ""));
    resolved.push((
        "profile",
        json!(format!("{:?}", req.profile).to_lowercase()),
        "",
    ));
    resolved.push(("seed", json!(req.seed), ""));
    let mut j = run_json(&out, &resolved);
    if after_pour_keys(&req.rig).is_some() {
        j["pour_reused"] = json!(reused.is_some());
    }
    if let AnyRig::SeedMeter(m) = &ff {
        j["events"] = meter_events(m);
    }
    if let (Some(f), Some(dir)) = (&files, &req.out) {
        if let Err(e) = f.finish(&j, ff.name()) {
            eprintln!("error: writing into --out {}: {e}", dir.display());
            return Ok((ExitCode::from(3), None));
        }
    }
    if !json_out {
        let model = if req.spheres == 1 {
            format!(
                "the sphere of the mean seed's volume, d = {:.2} mm",
                d_eq * 1e3
            )
        } else {
            format!("the paper's {}-sphere model", req.spheres)
        };
        crate::outln!("{}: {} seed ({model})", ff.name(), variety.name());
        let mut undefined = Vec::new();
        for o in ff.outputs() {
            let unit = if o.unit == "1" {
                String::new()
            } else {
                format!(" {}", o.unit)
            };
            let v = get(o.key);
            // Counts (struck seeds) and exact zeros read as integers, not "30.0000".
            let v = if v.is_nan() {
                undefined.push(o.key);
                "n/a".to_string()
            } else if v == 0.0 {
                "0".to_string()
            } else if v.fract() == 0.0 && v.abs() < 1e15 {
                format!("{v:.0}")
            } else if v.abs() < 1e-3 {
                format!("{v:.3e}")
            } else {
                format!("{v:.4}")
            };
            let unit = if v == "n/a" { "" } else { unit.as_str() };
            crate::outln!("  {} = {v}{unit}", o.key);
        }
        if !undefined.is_empty() {
            crate::outln!(
                "  note: {} undefined for this run, too few events to measure (e.g. a seed meter that released fewer than two single seeds); null in the JSON",
                undefined.join(", ")
            );
        }
        if input_value.is_nan() {
            crate::outln!("  {input_key}: {input_source}");
        } else if matches!(ff, AnyRig::DirectShear(_)) {
            crate::outln!(
                "  {input_key}: simulated {:.2} kPa against the paper's measured {:.2} kPa ({input_source})",
                get(input_key),
                input_value
            );
        } else {
            crate::outln!(
                "  {input_key}: measured {:.4} against the model input {:.2} ({input_source})",
                get(input_key),
                input_value
            );
        }
        if let AnyRig::DirectShear(ds) = &ff {
            // A level fill that strikes nothing may not have reached the rim: the sample may be
            // lower than the box, which the user asked to be full.
            if ds.fill == chufa_rigs::Fill::Level && get("struck_seeds") == 0.0 {
                crate::outln!(
                    "  note: the level fill struck no seed: no seed was centred above the rim, so the bed may not reach it (sample_height_mm is its loaded height; a given sample_mass_g pours that mass without a strike)"
                );
            }
        }
        // NaN (not > 0) for the rigs without the output.
        let timed_out = get("phases_timed_out");
        if timed_out > 0.0 {
            crate::outln!(
                "  note: {timed_out:.0} settling phase(s) ended at the {:.0} s limit with the seeds still moving: the result was taken from a bed not at rest",
                chufa_rigs::bulk::MAX_PHASE_S
            );
        }
        let top_ups = get("top_ups");
        if top_ups > 0.0 {
            crate::outln!(
                "  note: the first pour settled short of the rim and was topped up {top_ups:.0} time(s) before the scrape (a larger fill_solid_fraction pours it at once)"
            );
        }
        let shear_dt = match &ff {
            AnyRig::DirectShear(ds) if ds.shear_dt() != ds.dt => {
                format!(", shearing at {:.2e} s", ds.shear_dt())
            }
            _ => String::new(),
        };
        crate::outln!(
            "  {} steps of {:.2e} s{shear_dt} in {:.3} s wall time{}",
            out.steps,
            ff.dt(),
            out.wall_time_s,
            if reused.is_some() {
                " (continued from a saved pour)"
            } else {
                ""
            }
        );
        if let Some(dir) = &req.out {
            crate::outln!(
                "  files: {}/result.json, series.csv, series.svg, run.pvd (ParaView)",
                dir.display()
            );
        }
    }
    Ok((ExitCode::SUCCESS, Some(j)))
}

fn run_json(out: &Outcome, params: &[(&str, Value, &str)]) -> Value {
    let parameters: serde_json::Map<String, Value> = params
        .iter()
        .map(|(k, v, u)| (k.to_string(), json!({"value": v, "unit": u})))
        .collect();
    let outputs: serde_json::Map<String, Value> = out
        .outputs
        .iter()
        .map(|(k, v)| (k.to_string(), json!(v)))
        .collect();
    json!({
        "rig": out.rig,
        "parameters": parameters,
        "outputs": outputs,
        "particles": out.particles,
        "spheres": out.spheres,
        "steps": out.steps,
        "simulated_time_s": out.simulated_time_s,
        "wall_time_s": out.wall_time_s,
    })
}

fn rigs(which: Option<&str>, json_out: bool) -> Result<ExitCode, BadInput> {
    let outputs = |o: &[chufa_core::OutputSpec]| -> Value {
        Value::Array(
            o.iter()
                .map(|o| json!({"key": o.key, "unit": o.unit, "doc": o.doc}))
                .collect(),
        )
    };
    let mut all = Vec::new();
    for (name, _, doc) in RIGS {
        let specs = rig_specs(name)?;
        let req = RunRequest {
            rig: name.to_string(),
            variety: "jinong1".into(),
            spheres: 1,
            profile: ProfileArg::Fast,
            seed: 1,
            params: params::resolve(&specs, name, None, &[]).map_err(BadInput)?,
            vtk: Every::Steps(0),
            series: Every::Steps(1),
            checkpoint_every: 0,
            out: None,
        };
        let (probe, _) = build_rig(&req)?;
        all.push(
            json!({"rig": name, "doc": doc, "parameters": params::describe(&specs),
            "outputs": outputs(probe.outputs()), "series": outputs(probe.series())}),
        );
    }
    all.push(json!({"rig": "settled-box", "doc": "the LAMMPS reference problem; run it with `chufa bench`",
        "parameters": [], "outputs": outputs(chufa_rigs::SettledBox::new(1, chufa_rigs::Particle::Sphere, 1).outputs()), "series": []}));
    let chosen: Vec<&Value> = match which {
        None => all.iter().collect(),
        Some(name) => {
            let r: Vec<&Value> = all.iter().filter(|r| r["rig"] == name).collect();
            if r.is_empty() {
                return Err(BadInput(format!(
                    "unknown rig {name:?} (valid: {}; settled-box, the reference problem `chufa bench` runs)",
                    rig_names().join(", ")
                )));
            }
            r
        }
    };
    if json_out {
        crate::outln!(
            "{}",
            serde_json::to_string_pretty(&chosen).expect("serialisable")
        );
        return Ok(ExitCode::SUCCESS);
    }
    for r in chosen {
        crate::outln!(
            "{}: {}",
            r["rig"].as_str().unwrap_or(""),
            r["doc"].as_str().unwrap_or("")
        );
        for p in r["parameters"].as_array().into_iter().flatten() {
            crate::outln!(
                "  --set {}=…  [{}] default {}, valid {}  — {}",
                p["key"].as_str().unwrap_or(""),
                p["unit"].as_str().unwrap_or(""),
                p["default"].as_str().unwrap_or(""),
                p["valid"].as_str().unwrap_or(""),
                p["doc"].as_str().unwrap_or("")
            );
        }
        for o in r["outputs"].as_array().into_iter().flatten() {
            crate::outln!(
                "  output {} [{}] — {}",
                o["key"].as_str().unwrap_or(""),
                o["unit"].as_str().unwrap_or(""),
                o["doc"].as_str().unwrap_or("")
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn bench_cmd(a: BenchArgs) -> Result<ExitCode, BadInput> {
    if a.threads == 0 || a.threads > 256 {
        return Err(BadInput(format!(
            "--threads {} is outside 1..=256",
            a.threads
        )));
    }
    if a.count == 0 || a.count > 10_000 * 10 {
        return Err(BadInput(format!(
            "--count {} is outside 1..=100000",
            a.count
        )));
    }
    if a.steps == 0 {
        return Err(BadInput(
            "--steps 0: the timed stage needs at least one step".into(),
        ));
    }
    let opts = BenchOptions {
        particle: if a.clumps {
            Particle::Clump9
        } else {
            Particle::Sphere
        },
        count: a.count,
        settle_steps: a.settle_steps,
        timed_steps: a.steps,
        rolling_friction: a.rolling_friction,
        threads: a.threads,
        baseline: a.baseline,
    };
    if !(a.rolling_friction >= 0.0 && a.rolling_friction.is_finite()) {
        return Err(BadInput(format!(
            "--rolling-friction {} is outside [0, inf)",
            a.rolling_friction
        )));
    }
    if let Some(n) = a.trace_every.filter(|n| n % 1000 != 0) {
        return Err(BadInput(format!(
            "--trace-every {n}: valid a multiple of 1000 (the settling reports every 1000 steps)"
        )));
    }
    let bar = crate::progress::Progress::new(a.json || a.trace_every.is_some(), "settling");
    let trace = a.trace_every.filter(|&n| n > 0);
    let report = match bench::run(&opts, |done, w| {
        if let Some(n) = trace {
            if done % n == 0 {
                eprintln!(
                    "step {done} kinetic_energy_j {:.6e} contacts_per_particle {:.4} wall_contacts {}",
                    w.kinetic_energy(),
                    chufa_rigs::settled_box::contacts_per_particle(w),
                    w.stats().wall_contacts
                );
            }
        } else {
            bar.update(done, opts.settle_steps, w.time());
        }
    }) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return Ok(ExitCode::from(3));
        }
    };
    bar.finish();
    if a.json {
        crate::outln!("{}", serde_json::to_string(&report).expect("serialisable"));
    } else {
        crate::outln!(
            "settled box: {} {}s ({} spheres), settled {} steps in {:.1} s",
            report.particles,
            report.particle,
            report.spheres,
            report.settle_steps,
            report.settle_wall_time_s
        );
        crate::outln!(
            "timed {} steps in {:.3} s: {:.3} M particle-steps/s, {:.3} M sphere-steps/s ({} thread(s))",
            report.timed_steps,
            report.timed_wall_time_s,
            report.particle_steps_per_s / 1e6,
            report.sphere_steps_per_s / 1e6,
            report.threads
        );
        if let (Some(b), Some(x)) = (
            report.baseline_1_thread_particle_steps_per_s,
            report.speedup_vs_1_thread,
        ) {
            crate::outln!(
                "baseline: 1 thread on the same world, alternating blocks of {} steps: {:.3} M particle-steps/s; speed-up {x:.2}x",
                bench::BASELINE_BLOCK,
                b / 1e6
            );
        }
        crate::outln!(
            "contacts per particle {:.3}, wall contacts {}, pair-list builds in the timed stage {}",
            report.contacts_per_particle,
            report.wall_contacts,
            report.timed_rebuilds
        );
        crate::outln!(
            "memory: {:.1} MB allocated; {} B per sphere, {} B per listed pair, {} B per body",
            report.memory_bytes as f64 / 1e6,
            report.bytes_per_sphere,
            report.bytes_per_pair,
            report.bytes_per_body
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn shape_cmd(a: ShapeArgs) -> Result<ExitCode, BadInput> {
    let v = a.variety.variety();
    let builder = match a.builder {
        BuilderArg::Paper => Builder::Paper,
        BuilderArg::Greedy => Builder::Greedy,
    };
    let mass = match a.mass {
        MassArg::Ellipsoid => chufa_seeds::MassMode::Ellipsoid,
        MassArg::Union => chufa_seeds::MassMode::Union,
    };
    let r = seeds_cli::build_shape(v, a.spheres, builder, mass).map_err(|e| {
        BadInput(if e.contains("is not a count of the paper's models") {
            format!("{e}; --builder greedy builds any of 1..=16")
        } else {
            e
        })
    })?;
    if let Some(path) = &a.svg {
        files::write_atomic(path, seeds_cli::shape_svg(v, &r).as_bytes())
            .map_err(|e| BadInput(format!("--svg {}: {e}", path.display())))?;
    }
    if a.json {
        let j = seeds_cli::shape_json(v, &r, builder, mass);
        crate::outln!(
            "{}",
            serde_json::to_string_pretty(&j).expect("serialisable")
        );
    } else {
        seeds_cli::print_shape(v, &r);
        if let Some(path) = &a.svg {
            crate::outln!("  views written to {}", path.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn population_cmd(a: PopulationArgs) -> Result<ExitCode, BadInput> {
    if a.count == 0 || a.count > 100_000_000 {
        return Err(BadInput(format!(
            "--count {} is outside 1..=100000000",
            a.count
        )));
    }
    let v = a.variety.variety();
    let generator = match a.generator {
        GeneratorArg::Relations => chufa_seeds::Generator::Relations,
        GeneratorArg::Measured => chufa_seeds::Generator::Measured,
        GeneratorArg::Volume => chufa_seeds::Generator::Volume,
    };
    let mass = match a.mass_model {
        MassModelArg::Ellipsoid => chufa_seeds::MassModel::Ellipsoid,
        MassModelArg::Matched => chufa_seeds::MassModel::MatchMeasured,
    };
    let j = seeds_cli::population_json(v, generator, mass, a.count, a.seed).map_err(BadInput)?;
    if a.json {
        crate::outln!(
            "{}",
            serde_json::to_string_pretty(&j).expect("serialisable")
        );
    } else {
        seeds_cli::print_population(v, &j);
    }
    Ok(ExitCode::SUCCESS)
}

/// A simulated time for a message, s: four decimals, or four significant digits below 1 ms
/// (four decimals would print a stop in the first millisecond as 0.0000 s).
fn time_text(t: f64) -> String {
    if t >= 1e-3 || t == 0.0 {
        format!("{t:.4}")
    } else {
        format!("{t:.3e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stop_in_the_first_millisecond_keeps_its_digits() {
        assert_eq!(time_text(1.23456), "1.2346");
        assert_eq!(time_text(1e-3), "0.0010");
        assert_eq!(time_text(2.556e-6), "2.556e-6");
        assert_eq!(time_text(0.0), "0.0000");
    }

    /// Every calibrated material key given as the number `keyword_default` reports builds the
    /// very table the default does (so the store may key both as one case), for each variety,
    /// bulk rig and box; one ulp more builds another.
    #[test]
    fn a_calibrated_value_given_as_its_number_builds_the_default_table() {
        for rig in ["direct-shear", "pile", "bulk-density"] {
            let specs = rig_specs(rig).unwrap_or_else(|_| panic!("{rig}"));
            for variety in ["jinong1", "jinong2", "jinong3"] {
                let v = VarietyArg::from_str(variety, true).unwrap().variety();
                for box_sets in [vec![], vec!["box=steel".to_string()]] {
                    if !box_sets.is_empty() && !specs.iter().any(|s| s.key == "box") {
                        continue;
                    }
                    let table = |sets: &[String]| {
                        let p = params::resolve(&specs, rig, None, sets).unwrap();
                        bulk_materials(v, &p).ok().unwrap()
                    };
                    let base = table(&box_sets);
                    let mut keys = 0;
                    for s in specs.iter().filter(|s| s.default == "calibrated") {
                        let x = keyword_default(rig, variety, &box_sets)
                            .and_then(|f| f(s.key))
                            .unwrap_or_else(|| panic!("{rig} {variety}: {}", s.key));
                        let with = |x: f64| {
                            let mut sets = box_sets.clone();
                            sets.push(format!("{}={x}", s.key));
                            table(&sets)
                        };
                        assert_eq!(with(x), base, "{rig} {variety} {box_sets:?}: {}", s.key);
                        assert_ne!(with(f64::from_bits(x.to_bits() + 1)), base, "{}", s.key);
                        keys += 1;
                    }
                    assert_eq!(keys, 8, "{rig}: the eight Table 7 material factors");
                }
            }
        }
        assert!(keyword_default("free-fall", "jinong1", &[]).is_none());
        assert!(keyword_default("pile", "nonesuch", &[]).is_none());
        let pile = keyword_default("pile", "jinong1", &[]).expect("pile resolves");
        assert_eq!(pile("box_mm"), None, "not a calibrated material");
    }

    /// A direct shear given a calibrated material as its number shares the default's pour (the
    /// pour key is the default's), as does another normal stress (it acts after the pour); one
    /// ulp off, or a sample mass (it acts in the pour), does not.
    #[test]
    fn a_calibrated_value_given_as_its_number_shares_the_default_pour() {
        let specs = rig_specs("direct-shear").unwrap_or_else(|_| panic!("direct-shear"));
        let key = |sets: &[String]| {
            pour_key(&RunRequest {
                rig: "direct-shear".into(),
                variety: "jinong2".into(),
                spheres: 9,
                profile: ProfileArg::Fast,
                seed: 3,
                params: params::resolve(&specs, "direct-shear", None, sets).unwrap(),
                vtk: Every::Steps(0),
                series: Every::Steps(1),
                checkpoint_every: 0,
                out: None,
            })
            .expect("direct shear shares its pour")
        };
        let base = key(&[]);
        let mu = keyword_default("direct-shear", "jinong2", &[])
            .and_then(|f| f("seed_seed.static_friction"))
            .unwrap();
        assert_eq!(key(&[format!("seed_seed.static_friction={mu}")]), base);
        assert_eq!(
            key(&["normal_stress_kpa=50".into()]),
            base,
            "acts after the pour"
        );
        let ulp = f64::from_bits(mu.to_bits() + 1);
        assert_ne!(key(&[format!("seed_seed.static_friction={ulp}")]), base);
        assert_ne!(key(&["sample_mass_g=40".into()]), base);
    }

    /// Every typed effect field names a parameter the direct shear takes (a misspelt key would
    /// be refused by every run, so the section could never be used).
    #[test]
    fn every_effect_section_sets_a_rig_parameter() {
        use crate::compare;
        let all = compare::Effects {
            cohesion: Some(compare::Cohesion::default()),
            adhesion: Some(compare::Adhesion::default()),
            jkr: Some(compare::Jkr::default()),
            epsd_rolling: Some(compare::EpsdRolling::default()),
            liquid_bridge: Some(compare::LiquidBridge::default()),
            moisture_bridges: Some(compare::MoistureBridges::default()),
        };
        let specs = rig_specs("direct-shear").unwrap_or_else(|_| panic!("direct-shear"));
        let keys: Vec<&str> = specs.iter().map(|s| s.key).collect();
        let pairs = all.pairs();
        assert_eq!(pairs.len(), 11);
        for (name, k, _) in pairs {
            assert!(keys.contains(&k), "[effects.{name}]: {k}");
        }
    }
}
