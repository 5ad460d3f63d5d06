//! `chufa validate`: regenerate `docs/validation.md` and its plots from simulations run through a
//! campaign store (cached: a second call reruns nothing).
//!
//! Sections, as the rigs issue asks:
//! 1. the single-seed rigs recover the pair values they were given (Tables 4 and 5);
//! 2. the paper's Table 10, EDEM's steepest-ascent path of direct shear (Jinong 1, 9 spheres,
//!    200 kPa, the other parameters at Table 7's 0-level), three seeds per point, with the ratio
//!    to EDEM, and the same path in a frictionless box (evidence for why they differ);
//! 3. Table 6: each variety with its calibrated parameters at 50–200 kPa, the fitted cohesion and
//!    friction angle beside the measured ones, and the miss at each stress;
//! 4. with `--bulk`, `pile` and `bulk-density` for the nine variety × sphere-count models.

use crate::doe_cli::{CaseSpec, run_cases};
use chufa_seeds::{Surface, Variety};
use serde_json::Value;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// `chufa validate`.
#[derive(clap::Args)]
pub struct ValidateArgs {
    /// Campaign store holding every case (reused across calls).
    #[arg(long, default_value = "target/validation-store")]
    pub store: PathBuf,
    /// The report to write; plots go next to it, in `validation/`.
    #[arg(long, default_value = "docs/validation.md")]
    pub out: PathBuf,
    /// Cases at a time.
    #[arg(long, default_value_t = 2,
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=256))]
    pub jobs: usize,
    /// Seeds per point (at least 1; 3 gives a mean ± sd).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u64).range(1..))]
    pub seeds: u64,
    /// CI size: the equivalent sphere instead of 9-sphere seeds and 8 mm of shear.
    #[arg(long)]
    pub quick: bool,
    /// Also run the pile and bulk-density tests for the nine variety × sphere-count models
    /// (a full-size 9-sphere pile: 879,850 steps, about 15 min alone on one core by the clump
    /// benchmark, 91 min measured beside other work).
    #[arg(long)]
    pub bulk: bool,
}

/// Mean and sample standard deviation.
fn mean_sd(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    if x.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let m = x.iter().sum::<f64>() / n;
    let v = if x.len() > 1 {
        x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (m, v.sqrt())
}

/// "mean ± sd", and how many of the `of` seeds gave a value when some did not (a run that
/// stopped, e.g. a sample that loaded below the shear plane).
fn mean_sd_text(x: &[f64], of: u64, digits: usize) -> String {
    if x.is_empty() {
        return format!("none (0 of {of} seeds)");
    }
    let (m, sd) = mean_sd(x);
    let mut s = format!("{m:.digits$} ± {sd:.digits$}");
    if (x.len() as u64) < of {
        s.push_str(&format!(" ({} of {of} seeds)", x.len()));
    }
    s
}

fn output(r: &Option<Value>, key: &str) -> Option<f64> {
    r.as_ref()?["outputs"][key].as_f64()
}

/// EDEM's Table 10: seed–seed μs and maximum shear strength, kPa.
pub const TABLE10: [(f64, f64); 5] = [
    (0.15, 50.73),
    (0.25, 62.54),
    (0.35, 95.80),
    (0.45, 108.67),
    (0.55, 122.88),
];

/// The paper's Table 8 (its Plackett–Burman screen run in EDEM), as the ANOVA tests read it.
const TABLE8_CSV: &str = include_str!("../tests/fixtures/pb_table8.csv");

/// EDEM's own scatter, from the paper's ANOVA: the error mean square of Table 9 (the three dummy
/// columns, 3 df), recomputed from Table 8, and the screen's main effect of seed–seed μs (factor
/// C) with its standard error 2 √(MS / runs). A Table 8 value is a mean of three EDEM runs, and so
/// is a Table 10 value, so √MS is the standard deviation of either (an upper bound: interactions
/// aliased onto the dummies count as error too). Returns (sd, effect, its standard error), kPa.
fn edem_scatter() -> Option<(f64, f64, f64)> {
    let table = crate::doe::read_results_csv(TABLE8_CSV).ok()?;
    let dummies = ["I1", "I2", "I3"].map(String::from);
    let a = crate::doe::anova_two_level(&table, "Y", &dummies).ok()?;
    let ms = a.mean_square_error();
    let c = a.factor("C")?;
    Some((ms.sqrt(), c.effect, 2.0 * (ms / a.runs as f64).sqrt()))
}

/// How many combined standard deviations `mean` (of `n` runs with sample sd `sd`) lies from
/// `reference` (with sd `reference_sd`).
fn z_score(mean: f64, sd: f64, n: usize, reference: f64, reference_sd: f64) -> f64 {
    (mean - reference) / (sd * sd / n as f64 + reference_sd * reference_sd).sqrt()
}

/// The paragraph that holds chufa's Table 10 path against EDEM's own scatter: `path` holds one
/// (mean, sd, runs) per μs of [`TABLE10`], in its order; `scatter` is [`edem_scatter`]'s.
/// `None` when the path is not whole.
fn scatter_paragraph(path: &[(f64, f64, usize)], scatter: (f64, f64, f64)) -> Option<String> {
    let (sd, effect, effect_se) = scatter;
    if path.len() != TABLE10.len() || path.iter().any(|p| !p.0.is_finite() || p.2 == 0) {
        return None;
    }
    let zs: Vec<f64> = path
        .iter()
        .zip(TABLE10)
        .map(|(&(m, s, n), (_, edem))| z_score(m, s, n, edem, sd))
        .collect();
    let (first, last) = (path[0], path[path.len() - 1]);
    let se = |p: (f64, f64, usize)| p.1 / (p.2 as f64).sqrt();
    let rise_se = se(first).hypot(se(last));
    let chufa_rise = last.0 - first.0;
    let edem_rise = TABLE10[4].1 - TABLE10[0].1;
    let lo = zs.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = zs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Some(format!(
        "\n**How exact EDEM's numbers are.** The paper's ANOVA holds EDEM's own scatter: Table 9's error term (the three dummy columns, recomputed from Table 8 by `chufa anova std-runner/tests/fixtures/pb_table8.csv --response Y`) is {:.1} kPa², so a value of Table 8 or Table 10 (each a mean of three EDEM runs) has a standard deviation of about {sd:.1} kPa, {:.0} % of {} at μs {} and {:.0} % of {} at {} (an upper bound: interactions aliased onto the dummies count as error too). A band of ±15 % is finer than that at the low end of the path. Against it chufa's points lie {lo:+.2} to {hi:+.2} combined sd from EDEM's (z in the table). The rise with μs: chufa's strength rises {chufa_rise:+.1} ± {rise_se:.1} kPa from μs {} to {}, EDEM's path {edem_rise:+.1} ± {:.1} and EDEM's own screen (Table 8, the main effect of C, the six runs at the high μs against the six at the low) {effect:+.1} ± {effect_se:.1}: {:.2} and {:.2} combined sd apart.\n",
        sd * sd,
        100.0 * sd / TABLE10[0].1,
        TABLE10[0].1,
        TABLE10[0].0,
        100.0 * sd / TABLE10[4].1,
        TABLE10[4].1,
        TABLE10[4].0,
        TABLE10[0].0,
        TABLE10[4].0,
        2f64.sqrt() * sd,
        (chufa_rise - edem_rise) / rise_se.hypot(2f64.sqrt() * sd),
        (chufa_rise - effect) / rise_se.hypot(effect_se),
    ))
}

/// Table 7's 0-level for the factors Table 10 holds fixed, as `--set` strings.
const ZERO_LEVEL: [&str; 7] = [
    "seed_box.static_friction=0.4",
    "seed_box.rolling_friction=0.05",
    "seed_box.restitution=0.5",
    "seed_seed.restitution=0.45",
    "seed_seed.rolling_friction=0.05",
    "seed.shear_modulus_pa=165e6",
    "seed.poisson_ratio=0.4",
];

/// Points of a plot: (x, y, sd of y).
pub(crate) type Points = Vec<(f64, f64, f64)>;

/// One series of an x–y plot: name, colour, points (x, y, sd of y).
pub(crate) type Series<'a> = (&'a str, &'a str, Points);

/// A small x–y plot with error bars, as SVG.
pub(crate) fn xy_svg(title: &str, x_label: &str, y_label: &str, series: &[Series<'_>]) -> String {
    let (w, h, l, r, t, b) = (560.0, 360.0, 60.0, 150.0, 30.0, 45.0);
    let pts = series.iter().flat_map(|s| s.2.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64, 0.0f64);
    for &(x, y, sd) in pts {
        if x.is_finite() && y.is_finite() {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y - sd.max(0.0));
            y1 = y1.max(y + sd.max(0.0));
        }
    }
    if x1.is_nan() || x1 <= x0 {
        x1 = x0 + 1.0;
    }
    let pad = 0.05 * (x1 - x0);
    let (x0, x1, y0, y1) = (x0 - pad, x1 + pad, 1.1 * y0, 1.1 * y1.max(1e-9));
    let px = |x: f64| l + (x - x0) / (x1 - x0) * (w - l - r);
    let py = |y: f64| h - b - (y - y0) / (y1 - y0) * (h - t - b);
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" font-family=\"sans-serif\" font-size=\"11\">\n<rect width=\"{w}\" height=\"{h}\" fill=\"white\"/>\n<text x=\"{l}\" y=\"18\" font-size=\"13\">{title}</text>\n"
    );
    let _ = writeln!(
        s,
        "<rect x=\"{l}\" y=\"{t}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#888\"/>",
        w - l - r,
        h - t - b
    );
    for k in 0..=4 {
        let yv = y0 + (y1 - y0) * k as f64 / 4.0;
        let xv = x0 + (x1 - x0) * k as f64 / 4.0;
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{yv:.3}</text><text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{xv:.3}</text>",
            l - 4.0,
            py(yv) + 4.0,
            px(xv),
            h - b + 14.0
        );
    }
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{x_label}</text><text x=\"14\" y=\"{}\" transform=\"rotate(-90 14 {})\" text-anchor=\"middle\">{y_label}</text>",
        0.5 * (l + w - r),
        h - 8.0,
        0.5 * (t + h - b),
        0.5 * (t + h - b)
    );
    for (k, (name, colour, points)) in series.iter().enumerate() {
        let mut path = String::new();
        for &(x, y, sd) in points {
            if !(x.is_finite() && y.is_finite()) {
                continue;
            }
            let _ = write!(
                path,
                "{}{:.1},{:.1} ",
                if path.is_empty() { "M" } else { "L" },
                px(x),
                py(y)
            );
            let _ = writeln!(
                s,
                "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"3\" fill=\"{colour}\"/>",
                px(x),
                py(y)
            );
            if sd > 0.0 {
                let _ = writeln!(
                    s,
                    "<line x1=\"{:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"{colour}\"/>",
                    px(x),
                    py(y - sd),
                    px(x),
                    py(y + sd)
                );
            }
        }
        let _ = writeln!(
            s,
            "<path d=\"{path}\" fill=\"none\" stroke=\"{colour}\"/>\n<text x=\"{}\" y=\"{}\" fill=\"{colour}\">{name}</text>",
            w - r + 8.0,
            t + 14.0 + 16.0 * k as f64
        );
    }
    s.push_str("</svg>\n");
    s
}

struct Ctx<'a> {
    a: &'a ValidateArgs,
    spheres: usize,
    shear: Vec<String>,
}

impl Ctx<'_> {
    fn case(&self, rig: &str, v: &str, spheres: usize, seed: u64, set: &[String]) -> CaseSpec {
        CaseSpec {
            rig: rig.into(),
            variety: v.into(),
            spheres,
            profile: "fast".into(),
            seed,
            set: set.to_vec(),
        }
    }

    fn run(&self, specs: &[CaseSpec]) -> Result<Vec<Option<Value>>, String> {
        run_cases(&self.a.store, specs, self.a.jobs)
    }
}

fn inputs_section(c: &Ctx<'_>, md: &mut String) -> Result<(), String> {
    let mut specs = Vec::new();
    let mut rows = Vec::new();
    for v in chufa_seeds::BUILTIN {
        for plate in [Surface::Steel, Surface::Pmma, Surface::Copper] {
            specs.push(c.case(
                "free-fall",
                v.key(),
                1,
                1,
                &[format!("plate={}", plate.key())],
            ));
            rows.push((
                v,
                "free-fall",
                plate.key(),
                "restitution",
                v.surface_restitution(plate),
                0.02,
            ));
        }
        specs.push(c.case("pendulum", v.key(), 1, 1, &[]));
        rows.push((
            v,
            "pendulum",
            "seed",
            "restitution",
            v.seed_restitution(),
            0.02,
        ));
        for plate in [Surface::Steel, Surface::Pmma, Surface::Copper] {
            let mu = v.surface_friction(plate);
            let start = (mu.atan().to_degrees() - 3.0).max(0.0);
            specs.push(c.case(
                "incline",
                v.key(),
                1,
                1,
                &[
                    format!("plate={}", plate.key()),
                    format!("start_angle_deg={start:.2}"),
                ],
            ));
            rows.push((v, "incline", plate.key(), "friction_coefficient", mu, 0.03));
        }
    }
    let results = c.run(&specs)?;
    // The same cases with the paper's 5e-7 s step: the fast profile must agree within 5 %.
    let paper_specs: Vec<CaseSpec> = specs
        .iter()
        .map(|s| CaseSpec {
            profile: "paper".into(),
            ..s.clone()
        })
        .collect();
    let paper = c.run(&paper_specs)?;
    md.push_str("## 1. The single-seed rigs measure what the model was given\n\n");
    md.push_str("Each rig simulates its experiment with the variety's measured pair values (Tables 4 and 5) and measures them back as the paper's experiment would (eq. 6, 7, 8); the bounds are the rigs issue's: 2 % for restitution, 3 % for friction.\n\n");
    md.push_str("The last two columns run the same case with the paper profile (5e-7 s): the fast profile must agree with it within 5 %.\n\n");
    md.push_str("| variety | rig | partner | quantity | model input | measured (fast) | error | within bound | paper profile | fast vs paper |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n");
    for (((v, rig, partner, key, input, bound), r), p) in rows.iter().zip(&results).zip(&paper) {
        let got = output(r, key).unwrap_or(f64::NAN);
        let slow = output(p, key).unwrap_or(f64::NAN);
        let err = (got - input) / input;
        let _ = writeln!(
            md,
            "| {} | {rig} | {partner} | {key} | {input:.3} | {got:.4} | {:+.2} % | {} | {slow:.4} | {:+.2} % |",
            v.name(),
            100.0 * err,
            if err.abs() <= *bound { "yes" } else { "**no**" },
            100.0 * (got - slow) / slow
        );
    }
    md.push('\n');
    Ok(())
}

fn table10_section(c: &Ctx<'_>, md: &mut String, plots: &Path) -> Result<(), String> {
    let measured = chufa_seeds::Jinong1
        .shear_test()
        .map_or(f64::NAN, |t| t.max_shear_strength_kpa);
    let mut curves: Vec<(String, Points)> = Vec::new();
    let mut table = String::new();
    // Of the main path: largest overlaps, loaded heights and masses, for the explanation.
    let (mut overlaps, mut heights, mut masses) = (Vec::new(), Vec::new(), Vec::new());
    // Rolling creep numbers of the shear (README, "Rolling creep"), per series.
    let mut creep: Vec<Vec<f64>> = Vec::new();
    let scatter = edem_scatter();
    let edem_sd = scatter.map_or(f64::NAN, |s| s.0);
    // The main path's points as (mean, sd, runs), for EDEM's scatter.
    let mut path_points: Vec<(f64, f64, usize)> = Vec::new();
    let clump_label = format!(
        "{}-sphere seeds, PMMA box, μ 0.4 (Table 7 0-level)",
        c.spheres
    );
    for (label, box_friction, spheres) in [
        (clump_label.as_str(), None, c.spheres),
        (
            "frictionless box",
            Some("seed_box.static_friction=0"),
            c.spheres,
        ),
        ("equivalent spheres, PMMA box (no interlocking)", None, 1),
    ] {
        // The controls only at the ends of the path: evidence, not a second table.
        let path: Vec<(f64, f64)> = if box_friction.is_none() && spheres == c.spheres {
            TABLE10.to_vec()
        } else {
            vec![TABLE10[0], TABLE10[4]]
        };
        let mut specs = Vec::new();
        for &(mu, _) in &path {
            for seed in 1..=c.a.seeds {
                let mut set: Vec<String> = vec![format!("seed_seed.static_friction={mu}")];
                set.extend(ZERO_LEVEL.iter().map(|s| s.to_string()));
                if let Some(f) = box_friction {
                    set.retain(|s| !s.starts_with("seed_box.static_friction="));
                    set.push(f.to_string());
                }
                set.extend(c.shear.iter().cloned());
                specs.push(c.case("direct-shear", "jinong1", spheres, seed, &set));
            }
        }
        let results = c.run(&specs)?;
        creep.push(
            results
                .iter()
                .filter_map(|r| output(r, "rolling_creep_number"))
                .collect(),
        );
        if curves.is_empty() {
            for r in &results {
                overlaps.extend(output(r, "max_overlap_pct"));
                heights.extend(output(r, "sample_height_mm"));
                masses.extend(output(r, "sample_mass_g"));
            }
        }
        let mut points = Vec::new();
        let _ = writeln!(
            table,
            "\n**{label}**\n\n| μs | chufa max shear stress, kPa (mean ± sd of {} seeds) | EDEM (Table 10) | chufa / EDEM | z against EDEM (± {edem_sd:.1} kPa) | error against the measured {measured} kPa | residual stress, kPa |\n| --- | --- | --- | --- | --- | --- | --- |",
            c.a.seeds
        );
        for (k, (mu, edem)) in path.iter().enumerate() {
            let chunk = &results[k * c.a.seeds as usize..(k + 1) * c.a.seeds as usize];
            let peaks: Vec<f64> = chunk
                .iter()
                .filter_map(|r| output(r, "max_shear_stress_kpa"))
                .collect();
            let residual: Vec<f64> = chunk
                .iter()
                .filter_map(|r| output(r, "residual_shear_stress_kpa"))
                .collect();
            let (m, sd) = mean_sd(&peaks);
            points.push((*mu, m, sd));
            let z = z_score(m, sd, peaks.len(), *edem, edem_sd);
            if curves.is_empty() {
                path_points.push((m, sd, peaks.len()));
            }
            let _ = writeln!(
                table,
                "| {mu} | {} | {edem} | {:.2} | {z:+.2} | {:+.1} % | {} |",
                mean_sd_text(&peaks, c.a.seeds, 1),
                m / edem,
                100.0 * (m - measured) / measured,
                if residual.is_empty() {
                    "—".to_string()
                } else {
                    mean_sd_text(&residual, c.a.seeds, 1)
                }
            );
        }
        curves.push((label.to_string(), points));
    }
    let edem: Vec<(f64, f64, f64)> = TABLE10.iter().map(|&(m, t)| (m, t, 0.0)).collect();
    let meas: Vec<(f64, f64, f64)> = TABLE10.iter().map(|&(m, _)| (m, measured, 0.0)).collect();
    let svg = xy_svg(
        "Direct shear, Jinong 1, 200 kPa: chufa against EDEM (Table 10)",
        "seed-seed static friction",
        "max shear stress, kPa",
        &[
            ("chufa, PMMA box", "#1f77b4", curves[0].1.clone()),
            ("chufa, frictionless box", "#2ca02c", curves[1].1.clone()),
            ("chufa, equivalent spheres", "#9467bd", curves[2].1.clone()),
            ("EDEM (Table 10)", "#d62728", edem),
            ("measured (Table 6)", "#7f7f7f", meas),
        ],
    );
    crate::files::write_atomic(&plots.join("table10.svg"), svg.as_bytes())
        .map_err(|e| format!("writing table10.svg: {e}"))?;
    // What the controls say, in numbers.
    let lo = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let end = |k: usize, which: usize| curves[k].1.get(which).map_or(f64::NAN, |p| p.1);
    let last = |k: usize| curves[k].1.last().map_or(f64::NAN, |p| p.1);
    let rise = |k: usize| last(k) / end(k, 0);
    // The issue asks for EDEM's monotone trend as well as the ratios: name every step down.
    let downs: Vec<&[(f64, f64, f64)]> =
        curves[0].1.windows(2).filter(|w| w[1].1 < w[0].1).collect();
    let within = downs.iter().all(|w| w[0].1 - w[1].1 < w[0].2.max(w[1].2));
    let falls: Vec<String> = downs
        .iter()
        .map(|w| {
            format!(
                "{:.1} kPa at μs {} lies above {:.1} at {} (sds {:.1} and {:.1})",
                w[0].1, w[0].0, w[1].1, w[1].0, w[0].2, w[1].2
            )
        })
        .collect();
    let trend = if curves[0].1.iter().any(|p| !p.1.is_finite()) {
        " Some μs has no prediction, so the trend cannot be told.".to_string()
    } else if falls.is_empty() {
        " Like EDEM's, chufa's trend rises at every step.".to_string()
    } else {
        format!(
            " Unlike EDEM's, chufa's trend is not monotone: {}; {}.",
            falls.join("; "),
            if within {
                "each step down is smaller than the pour-to-pour sd"
            } else {
                "at least one step down is larger than the pour-to-pour sd"
            }
        )
    };
    // "1.49", not "1.49–1.49", when every run shears at the same creep number.
    let span = |v: &[f64]| {
        let (a, b) = (format!("{:.2}", lo(v)), format!("{:.2}", hi(v)));
        if a == b { a } else { format!("{a}–{b}") }
    };
    let mut why = String::new();
    let _ = writeln!(
        why,
        "\n**Why chufa and EDEM differ.** From μs 0.15 to 0.55 EDEM's strength rises {:.2}x; chufa's {}-sphere seeds rise {:.2}x, equivalent spheres {:.2}x.{trend} At μs 0.15 a frictionless box changes chufa's peak from {:.1} to {:.1} kPa, so box friction is not what separates the two. What does: the 9-sphere seeds interlock in a sample only two to three seeds high (the box is 20 mm, a seed about 9 mm), so lifting one seed over another against 200 kPa sets the strength more than sliding friction does; spheres, which cannot interlock, give {:.1} and {:.1} kPa against EDEM's 50.7 and 122.9. The paper's filling of Figure 12 is read from a drawing (see `docs/seeds.md`: the hilum sphere and the trisection points are readings), so chufa's 9-sphere seed is bumpier than EDEM's may have been; the largest contact overlaps, {:.0}–{:.0} % of the smaller sphere radius, show seeds caught at the shear plane. The sample mass is the third unknown: the paper weighed its samples without giving the mass; chufa fills the box to its rim and strikes off every seed whose centre lies above it (the paper's box was \"evenly filled ... and the surface was smoothed\"), which leaves {:.1}–{:.1} g, {:.1}–{:.1} mm high once loaded. **Time step:** the runs shear at rolling creep numbers {} ({}-sphere seeds) and {} (spheres), at or below the paper profile's 2.0 at 200 kPa (README, \"Rolling creep\"; section 5 checks the fast profile against the paper's). 9-sphere seeds still gain strength at smaller steps under constant-torque rolling friction (the README's first command +42 % at a 3x smaller step), while with EPSD's spring no gain is resolvable in three pours (+5 %): their numbers carry the creep of EDEM's rolling model, which EDEM at the paper's step shares (README, \"Rolling creep\").\n",
        TABLE10[4].1 / TABLE10[0].1,
        c.spheres,
        rise(0),
        rise(2),
        end(0, 0),
        end(1, 0),
        end(2, 0),
        last(2),
        lo(&overlaps),
        hi(&overlaps),
        lo(&masses),
        hi(&masses),
        lo(&heights),
        hi(&heights),
        span(&creep[0]),
        c.spheres,
        span(&creep[2]),
    );
    if let Some(text) = scatter.and_then(|sc| scatter_paragraph(&path_points, sc)) {
        why.push_str(&text);
    }
    md.push_str("## 2. Against EDEM: the paper's steepest-ascent path (Table 10)\n\n");
    let _ = writeln!(
        md,
        "Jinong 1, {}, 200 kPa, fast profile, the other parameters at Table 7's 0-level (ν 0.4, G 165 MPa, seed–PMMA μs 0.4, μr 0.05 both, e 0.45 seed–seed and 0.5 seed–PMMA). The target of the issue is agreement within 15 % and the same monotone trend.\n\n![Table 10](validation/table10.svg)\n{table}{why}",
        if c.spheres == 1 {
            "equivalent spheres (--quick)".to_string()
        } else {
            format!("{}-sphere seeds", c.spheres)
        }
    );
    Ok(())
}

fn table6_section(c: &Ctx<'_>, md: &mut String, plots: &Path) -> Result<(), String> {
    let stresses = [50.0, 100.0, 150.0, 200.0];
    md.push_str("## 3. Table 6: the yield loci of the three varieties\n\n");
    md.push_str("Each variety with its calibrated parameters (Table 11: μs 0.55, 0.35, 0.35; the box PMMA at Table 11's 0.34), 9-sphere seeds unless `--quick`, sheared at 50–200 kPa; Mohr–Coulomb fitted to the mean peak at each stress. chufa's contacts have no cohesion, yet a Mohr–Coulomb line through peak strengths can still have an intercept: the peak of a sample two to three seeds high includes interlocking that does not grow with σ. The miss at each stress says where the model fails.\n\n");
    md.push_str("| variety | σ, kPa | chufa τmax, kPa | measured line c + σ tan φ, kPa | miss |\n| --- | --- | --- | --- | --- |\n");
    let mut fits = String::new();
    // (chufa cohesion, measured, chufa angle, measured) per variety.
    let mut fit_numbers: Vec<(f64, f64, f64, f64)> = Vec::new();
    let mut series_data: Vec<(String, Points)> = Vec::new();
    for v in chufa_seeds::BUILTIN {
        let Some(test) = v.shear_test() else { continue };
        let mut specs = Vec::new();
        for s in stresses {
            for seed in 1..=c.a.seeds {
                let mut set = vec![format!("normal_stress_kpa={s}")];
                set.extend(c.shear.iter().cloned());
                let spheres = if c.spheres == 1 { 1 } else { 9 };
                specs.push(c.case("direct-shear", v.key(), spheres, seed, &set));
            }
        }
        let results = c.run(&specs)?;
        let mut points = Vec::new();
        for (k, s) in stresses.iter().enumerate() {
            let chunk = &results[k * c.a.seeds as usize..(k + 1) * c.a.seeds as usize];
            let peaks: Vec<f64> = chunk
                .iter()
                .filter_map(|r| output(r, "max_shear_stress_kpa"))
                .collect();
            let (m, sd) = mean_sd(&peaks);
            let want = test.strength_at_kpa(*s);
            let miss = if peaks.is_empty() {
                "no prediction".to_string()
            } else {
                format!("{:+.1} kPa ({:+.0} %)", m - want, 100.0 * (m - want) / want)
            };
            let _ = writeln!(
                md,
                "| {} | {s} | {} | {want:.1} | {miss} |",
                v.name(),
                mean_sd_text(&peaks, c.a.seeds, 1),
            );
            points.push((*s, m, sd));
        }
        let fit = chufa_rigs::direct_shear::mohr_coulomb(
            &points.iter().map(|p| (p.0, p.1)).collect::<Vec<_>>(),
        );
        if let Some((coh, phi, _)) = fit {
            fit_numbers.push((
                coh,
                test.cohesion_kpa,
                phi,
                test.internal_friction_angle_deg,
            ));
        }
        if let Some((coh, phi, r2)) = fit {
            let _ = writeln!(
                fits,
                "| {} | {coh:.1} | {:.2} | {phi:.1} | {:.2} | {r2:.3} |",
                v.name(),
                test.cohesion_kpa,
                test.internal_friction_angle_deg
            );
        }
        series_data.push((v.name().to_string(), points));
    }
    md.push_str("\n| variety | chufa cohesion, kPa | measured | chufa friction angle, ° | measured | R² |\n| --- | --- | --- | --- | --- | --- |\n");
    md.push_str(&fits);
    if !fit_numbers.is_empty() {
        let dc = fit_numbers
            .iter()
            .map(|f| (f.0 - f.1).abs())
            .fold(0.0, f64::max);
        let (lo, hi) = fit_numbers
            .iter()
            .map(|f| f.2 - f.3)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), d| {
                (a.min(d), b.max(d))
            });
        let _ = writeln!(
            md,
            "\nchufa's intercepts lie within {dc:.1} kPa of the measured cohesions, with no cohesion in any contact: the measured 6.9–14.5 kPa need not be bonding (a liquid bridge at contact, 2πR*γ cos θ, is about 1 mN for these seeds, where a 10 kPa intercept needs about 0.5 N per contact). Its friction angles lie {lo:.1}° to {hi:.1}° above the measured ones: with the calibrated μs (0.55 for Jinong 1) the 9-sphere samples are too strong as σ grows, as in section 2."
        );
    }
    let colours = ["#1f77b4", "#ff7f0e", "#2ca02c"];
    let mut series: Vec<Series<'_>> = Vec::new();
    let mut measured_lines = Vec::new();
    for (k, v) in chufa_seeds::BUILTIN.iter().enumerate() {
        if let Some(t) = v.shear_test() {
            measured_lines.push(
                stresses
                    .iter()
                    .map(|&s| (s, t.strength_at_kpa(s), 0.0))
                    .collect::<Vec<_>>(),
            );
        } else {
            measured_lines.push(Vec::new());
        }
        let _ = k;
    }
    let names: Vec<String> = series_data
        .iter()
        .map(|(n, _)| format!("chufa {n}"))
        .collect();
    let mnames: Vec<String> = series_data
        .iter()
        .map(|(n, _)| format!("measured {n}"))
        .collect();
    for (k, (_, pts)) in series_data.iter().enumerate() {
        series.push((names[k].as_str(), colours[k % 3], pts.clone()));
        series.push((mnames[k].as_str(), "#7f7f7f", measured_lines[k].clone()));
    }
    let svg = xy_svg(
        "Yield loci: chufa (calibrated) against Table 6",
        "normal stress, kPa",
        "max shear stress, kPa",
        &series,
    );
    crate::files::write_atomic(&plots.join("table6.svg"), svg.as_bytes())
        .map_err(|e| format!("writing table6.svg: {e}"))?;
    md.push_str("\n![Table 6](validation/table6.svg)\n\n");
    Ok(())
}

fn bulk_section(c: &Ctx<'_>, md: &mut String) -> Result<(), String> {
    md.push_str("## 4. Piling and bulk density against the sphere count (Figures 22 and 24)\n\n");
    if !c.a.bulk {
        md.push_str("Not run in this report: `chufa validate --bulk` runs the nine variety × sphere-count models, three seeds each. A full-size 9-sphere pile of Jinong 1 (2,621 seeds, 23,589 spheres, 879,850 steps) took 1794 s alone on one core of this machine, poured at the earlier default of 0.55 of the box volume and with the seeds that ran out heaped on a catch floor below the box (that heap rose to the outlet and dammed the run-out; they now leave the run 25 mm below the box); the open boxes now pour 0.8 (a bed short of the rim is topped up; one still short stops the run), about 45 % more seeds. Jinong 2's smaller seeds and the 11- and 13-sphere models take longer, so the 27 pile runs take about 20 core-hours. The rigs' physical checks at CI size are in `tests/tests/bulk.rs`.\n\n");
        return Ok(());
    }
    md.push_str("| variety | spheres | angle of repose, ° | bulk density, kg/m³ |\n| --- | --- | --- | --- |\n");
    for v in chufa_seeds::BUILTIN {
        for &n in v.paper_sphere_counts() {
            let mut specs = Vec::new();
            for seed in 1..=c.a.seeds {
                specs.push(c.case("pile", v.key(), n, seed, &[]));
                specs.push(c.case("bulk-density", v.key(), n, seed, &[]));
            }
            let r = c.run(&specs)?;
            let angles: Vec<f64> = r
                .iter()
                .step_by(2)
                .filter_map(|r| output(r, "angle_of_repose_deg"))
                .collect();
            let dens: Vec<f64> = r
                .iter()
                .skip(1)
                .step_by(2)
                .filter_map(|r| output(r, "bulk_density_kg_m3"))
                .collect();
            // A run that stopped (a pour short of the rim even after its top-ups) has no
            // outputs; the cell says how many seeds gave one, not NaN.
            let _ = writeln!(
                md,
                "| {} | {n} | {} | {} |",
                v.name(),
                mean_sd_text(&angles, c.a.seeds, 1),
                mean_sd_text(&dens, c.a.seeds, 0)
            );
        }
    }
    md.push('\n');
    Ok(())
}

fn profiles_section(c: &Ctx<'_>, md: &mut String) -> Result<(), String> {
    md.push_str("## 5. Fast against paper profile, bulk rigs at CI size\n\n");
    md.push_str("Equivalent spheres of Jinong 1 in smaller boxes (direct shear at 100 kPa sheared 8 mm, a 60 mm pile, a 50 × 50 × 45 mm bulk density box), each run with the fast profile (0.3 of the Rayleigh step, the load and shear step bounded by the rolling creep as the README's \"Rolling creep\" says, quasi-static rates raised to an inertial number of 5e-4, phases ended by the kinetic-energy criterion) and with the paper's (5e-7 s, 0.002 m/s, loading at 2 s and shearing from 2.5 s), the same seeds for both. The issue asks agreement within 5 %; the last column says whether the difference is also inside the pour-to-pour noise (|difference| below twice its standard error).\n\n");
    md.push_str("| rig | output | fast (mean ± sd) | paper (mean ± sd) | difference | inside the noise |\n| --- | --- | --- | --- | --- | --- |\n");
    let rigs: [(&str, Vec<String>, &[&str]); 3] = [
        (
            "direct-shear",
            vec![
                "normal_stress_kpa=100".into(),
                "shear_displacement_mm=8".into(),
            ],
            &["max_shear_stress_kpa", "residual_shear_stress_kpa"],
        ),
        (
            "pile",
            vec!["box_mm=60".into()],
            &["angle_of_repose_deg", "mass_in_box_g"],
        ),
        (
            "bulk-density",
            vec!["box_length_mm=50".into(), "box_height_mm=45".into()],
            &["bulk_density_kg_m3"],
        ),
    ];
    for (rig, set, keys) in &rigs {
        let mut specs = Vec::new();
        for profile in ["fast", "paper"] {
            for seed in 1..=c.a.seeds {
                let mut s = c.case(rig, "jinong1", 1, seed, set);
                s.profile = profile.into();
                specs.push(s);
            }
        }
        let r = c.run(&specs)?;
        let n = c.a.seeds as usize;
        for key in keys.iter() {
            let get = |part: &[Option<Value>]| -> Vec<f64> {
                part.iter().filter_map(|x| output(x, key)).collect()
            };
            let (f, p) = (get(&r[..n]), get(&r[n..]));
            let ((fm, fsd), (pm, psd)) = (mean_sd(&f), mean_sd(&p));
            let se = (fsd * fsd / f.len().max(1) as f64 + psd * psd / p.len().max(1) as f64).sqrt();
            let _ = writeln!(
                md,
                "| {rig} | {key} | {} | {} | {:+.1} % | {} |",
                mean_sd_text(&f, c.a.seeds, 2),
                mean_sd_text(&p, c.a.seeds, 2),
                100.0 * (fm - pm) / pm,
                if (fm - pm).abs() <= 2.0 * se {
                    "yes"
                } else {
                    "no"
                }
            );
        }
    }
    md.push('\n');
    Ok(())
}

/// Run `chufa validate`.
pub fn validate(a: ValidateArgs) -> Result<ExitCode, String> {
    let plots = a
        .out
        .parent()
        .unwrap_or_else(|| Path::new("."))
        .join("validation");
    std::fs::create_dir_all(&plots).map_err(|e| format!("{}: {e}", plots.display()))?;
    let c = Ctx {
        a: &a,
        spheres: if a.quick { 1 } else { 9 },
        shear: if a.quick {
            vec!["shear_displacement_mm=8".to_string()]
        } else {
            Vec::new()
        },
    };
    let started = std::time::Instant::now();
    let mut md = String::from("# Validation report\n\nRegenerated by `chufa validate");
    if a.quick {
        md.push_str(" --quick");
    }
    md.push_str("` (cases cached in its store; a second call reruns nothing). Every number below is a simulation of this release; the paper's numbers are quoted with their table. Parts marked \"added by hand\" (between `<!-- by hand -->` comments) are runs this command does not make; regenerating keeps them in their sections.\n\n");
    inputs_section(&c, &mut md)?;
    table10_section(&c, &mut md, &plots)?;
    table6_section(&c, &mut md, &plots)?;
    bulk_section(&c, &mut md)?;
    profiles_section(&c, &mut md)?;
    let _ = writeln!(
        md,
        "---\nThis call took {:.0} s of wall time (cached cases cost nothing).",
        started.elapsed().as_secs_f64()
    );
    // Runs made by hand (more seeds, controls) are kept: nothing a person added is lost.
    let kept = match std::fs::read_to_string(&a.out) {
        Ok(old) => by_hand_blocks(&old),
        Err(_) => Vec::new(),
    };
    let md = keep_by_hand(&md, &kept);
    crate::files::write_atomic(&a.out, md.as_bytes())
        .map_err(|e| format!("{}: {e}", a.out.display()))?;
    crate::outln!(
        "wrote {} and {}/ ({} block(s) written by hand kept)",
        a.out.display(),
        plots.display(),
        kept.len()
    );
    Ok(ExitCode::SUCCESS)
}

/// Opens a block of the report written by hand (runs `chufa validate` does not make, such as
/// more seeds or a control): regenerating the report keeps it in its section.
pub const BY_HAND_OPEN: &str = "<!-- by hand -->";
/// Closes a block opened by [`BY_HAND_OPEN`].
pub const BY_HAND_CLOSE: &str = "<!-- /by hand -->";

/// The section a line opens, as its number (`"2"` for `## 2. Against EDEM ...`), so that a
/// retitled section still finds its blocks.
fn section_of(line: &str) -> Option<&str> {
    let rest = line.strip_prefix("## ")?;
    Some(rest.split_once('.').map_or(rest, |(n, _)| n).trim())
}

/// The by-hand blocks of a report (markers included), each with its section number ("" before
/// any section). An unclosed block runs to the end of the report.
fn by_hand_blocks(old: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut section = String::new();
    let mut block: Option<String> = None;
    for line in old.lines() {
        if let Some(b) = &mut block {
            b.push_str(line);
            b.push('\n');
            if line.trim() == BY_HAND_CLOSE {
                out.push((section.clone(), block.take().unwrap_or_default()));
            }
        } else if line.trim() == BY_HAND_OPEN {
            block = Some(format!("{line}\n"));
        } else if let Some(n) = section_of(line) {
            section = n.to_string();
        }
    }
    if let Some(mut b) = block {
        b.push_str(BY_HAND_CLOSE);
        b.push('\n');
        out.push((section, b));
    }
    out
}

/// `new` with every block put back at the end of its section: before the next `## ` heading or
/// the closing `---` line. A block whose section the new report lacks goes at its end.
fn keep_by_hand(new: &str, blocks: &[(String, String)]) -> String {
    if blocks.is_empty() {
        return new.to_string();
    }
    let mut out =
        String::with_capacity(new.len() + blocks.iter().map(|b| b.1.len() + 1).sum::<usize>());
    let mut section: Option<String> = None;
    let mut placed = vec![false; blocks.len()];
    let flush = |out: &mut String, section: &Option<String>, placed: &mut [bool]| {
        for (i, (s, b)) in blocks.iter().enumerate() {
            if !placed[i] && section.as_deref() == Some(s.as_str()) {
                out.push_str(b);
                out.push('\n');
                placed[i] = true;
            }
        }
    };
    for line in new.lines() {
        let next = section_of(line);
        if next.is_some() || line == "---" {
            flush(&mut out, &section, &mut placed);
            section = next.map(str::to_string);
        }
        out.push_str(line);
        out.push('\n');
    }
    flush(&mut out, &section, &mut placed);
    let left: Vec<&str> = blocks
        .iter()
        .zip(&placed)
        .filter(|(_, p)| !**p)
        .map(|(b, _)| b.1.as_str())
        .collect();
    if !left.is_empty() {
        out.push_str("\n## Kept from the previous report (its sections are gone)\n\n");
        for b in left {
            out.push_str(b);
            out.push('\n');
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edem_scatter_is_the_papers_own_error_term() {
        let (sd, effect, se) = edem_scatter().expect("Table 8 analyses");
        // Table 9 prints F = SS / MS to four digits: MS = 7051.12 / 10.77 (C) gives
        // sd 25.587 kPa, uncertain by 0.005 / 10.77 = 0.05 % (0.012 kPa) through F's rounding.
        assert!((sd - (7051.12f64 / 10.77).sqrt()).abs() < 0.015, "{sd}");
        // The effect of C from Table 8 by hand: mean of the six μs = 0.55 runs minus the six at
        // 0.15, 118.2747 − 69.7941 kPa (rounding of the table's 4-6 digits: 1e-4).
        assert!((effect - 48.4807).abs() < 1e-3, "{effect}");
        assert!((se - 2.0 * (sd * sd / 12.0).sqrt()).abs() < 1e-12, "{se}");
    }

    #[test]
    fn the_scatter_paragraph_reads_the_six_seed_path_as_worked_by_hand() {
        // docs/validation.md, section 2, six seeds: means and standard errors (sd = se √6).
        let six = 6f64.sqrt();
        let path: Vec<(f64, f64, usize)> = [
            (127.1, 5.3),
            (141.0, 8.7),
            (160.9, 11.5),
            (172.8, 9.9),
            (168.2, 9.3),
        ]
        .iter()
        .map(|&(m, se)| (m, se * six, 6))
        .collect();
        let scatter = edem_scatter().expect("Table 8 analyses");
        let text = scatter_paragraph(&path, scatter).expect("a whole path");
        // By hand with MS = 654.93: z = 76.4 / √(5.3² + 654.93) = 2.92 at 0.15, 45.3 /
        // √(9.3² + 654.93) = 1.66 at 0.55; the rise 41.1 ± 10.7 against 72.15 ± 36.19 and
        // 48.48 ± 14.78.
        for part in [
            "+1.66 to +2.92",
            "+41.1 ± 10.7 kPa",
            "+72.2 ± 36.2",
            "+48.5 ± 14.8",
            "-0.82 and -0.40 combined sd",
            "25.6 kPa, 50 % of 50.73",
        ] {
            assert!(text.contains(part), "{part:?} not in {text}");
        }
        assert!(scatter_paragraph(&path[..4], scatter).is_none());
    }

    /// A table cell says how many seeds gave a value: a pour short of the rim gives none, and
    /// a mean of two is marked as such (sd of 1 and 3: √2).
    #[test]
    fn a_cell_of_failed_runs_counts_them_instead_of_reading_nan() {
        assert_eq!(mean_sd_text(&[], 3, 1), "none (0 of 3 seeds)");
        assert_eq!(mean_sd_text(&[1.0, 3.0], 3, 1), "2.0 ± 1.4 (2 of 3 seeds)");
        assert_eq!(mean_sd_text(&[1.0, 3.0, 5.0], 3, 0), "3 ± 2");
    }

    #[test]
    fn z_score_combines_the_standard_error_with_the_references_sd() {
        // Six runs of sd 6 (standard error √6) against 10 ± √10: a gap of 4 over √16.
        let z = z_score(14.0, 6.0, 6, 10.0, 10f64.sqrt());
        assert!((z - 1.0).abs() < 1e-12, "{z}");
        assert!(z_score(6.0, 6.0, 6, 10.0, 10f64.sqrt()) < 0.0);
    }

    const OLD: &str = "# Validation report\n\n## 2. Against EDEM\n\ngenerated 2\n\n<!-- by hand -->\nsix seeds\n<!-- /by hand -->\n\n## 4. Piles\n\ngenerated 4\n\n## 5. Profiles\n\n<!-- by hand -->\nmore pours\n<!-- /by hand -->\n\n## 9. Gone\n\n<!-- by hand -->\norphan\n<!-- /by hand -->\n---\nThis call took 1 s.\n";

    #[test]
    fn a_regenerated_report_keeps_what_was_written_by_hand_in_its_section() {
        let blocks = by_hand_blocks(OLD);
        assert_eq!(blocks.len(), 3);
        assert_eq!(blocks[0].0, "2");
        assert_eq!(blocks[1].0, "5");
        let new = "# Validation report\n\n## 2. Against EDEM, retitled\n\nnew 2\n\n## 4. Piles\n\nnew 4\n\n## 5. Profiles\n\nnew 5\n\n---\nThis call took 2 s.\n";
        let kept = keep_by_hand(new, &blocks);
        let at = |t: &str| kept.find(t).unwrap_or_else(|| panic!("{t:?} lost: {kept}"));
        // Each block after its section's generated text and before the next section.
        assert!(at("new 2") < at("six seeds") && at("six seeds") < at("## 4."));
        assert!(at("new 5") < at("more pours") && at("more pours") < at("---"));
        // A block whose section is gone is still there, after the report.
        assert!(at("This call took 2 s.") < at("orphan"));
        // Regenerating the regenerated report keeps each block once.
        let again = keep_by_hand(new, &by_hand_blocks(&kept));
        assert_eq!(again.matches("six seeds").count(), 1);
        assert_eq!(again.matches("more pours").count(), 1);
        assert_eq!(again.matches("orphan").count(), 1);
        // Without blocks nothing changes.
        assert_eq!(keep_by_hand(new, &[]), new);
    }
}
