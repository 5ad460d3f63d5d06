//! `chufa diagnose` on data with a hidden effect, as a user runs it: measurements made by
//! `chufa synth` with an effect switched on that the base model lacks (other seeds than the
//! diagnosis runs, so the data carry their own packing noise, plus 2 % instrument noise), then
//! diagnose, `--apply` and compare; data that re-tuning explains; and a decoy made by the base
//! model itself.
//!
//! CI size: equivalent-sphere seeds of Jinong 1 in the full-size rigs, fast profile, the
//! direct shear cut to 6 mm of displacement (the peak comes at 3–5 mm) and a 60 mm pile box.
//! The shear runs at 0.3 of the Rayleigh step throughout (`max_rolling_creep` = 10, above the
//! 2–6 these runs reach): the rolling creep bound would double their cost, and since data and
//! model share the step, its creep is part of the model diagnosed, the same on both sides.
//! Likewise the samples are poured to a given mass (`sample_mass_g` = 36.1755, 45 % of the box
//! volume in solid seed, the rig's default before the level fill) rather than struck level:
//! these tests are about the diagnosis, and their tuned noise levels were measured on it.
//! The tests share one campaign store and run one at a time (each diagnosis runs two
//! simulations at a time, the machine has two cores).

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// Line-search simulations after the first full step (`--refine`): one instead of the
/// command's default three, in every set. A one-parameter fit ends at the minimum of a surrogate
/// drawn through every simulated point and simulates that minimum, so the extra line points
/// bought little. Measured on the same data:
/// - rolling resistance: 0.0347 ± 0.0087 against 0.0365 ± 0.012 with three, RMSE 5.64 -> 0.36
///   against -> 0.92, 308 s against 601 s;
/// - re-tuning (two parameters): still recovers μr within its interval, 0.031 ± 0.028 for
///   0.02, RMSE 3.45 -> 0.92, 127 s against 246 s;
/// - adhesion at 10–100 kPa: 396.8 ± 166.7 against 434.2 ± 174.9, RMSE 1.942 -> 0.388 against
///   -> 0.367, 19 points against 22 (with cohesion offered, and before the probe stood in for a
///   step that lands on it: now 420.0 ± 202.5, RMSE -> 0.589, 9 points). (At 25–200 kPa one
///   line point left a ratio of 0.53, but that set sat at its noise floor, above.)
///
/// Since every candidate's χ² is weighed by the base point's standard errors (2026-12-24; a
/// candidate that only scatters its replicates no longer scores): adhesion 405.0 ± 154.5,
/// RMSE 1.847 -> 0.473 (10 points); rolling resistance 0.0345 ± 0.0060, RMSE 5.637 -> 0.985.
const REFINE: &str = "1";

fn chufa() -> Command {
    Command::new(env!("CARGO_BIN_EXE_chufa"))
}

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("chufa-diagnose-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str], d: &Path) -> Vec<u8> {
    let out = chufa()
        .args(args)
        .arg("--store")
        .arg(d.join("store"))
        .current_dir(d)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "chufa {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

fn json(args: &[&str], d: &Path) -> Value {
    serde_json::from_slice(&run(args, d)).unwrap()
}

/// Direct shear at four normal stresses (kPa): peak, residual and loaded sample height.
fn shear_template(d: &Path, stresses: [u32; 4]) -> String {
    let mut s = String::from(
        "rig,variety,spheres,normal_stress_kpa,shear_displacement_mm,max_rolling_creep,sample_mass_g,quantity,mean,sd,n\n",
    );
    for sigma in stresses {
        for q in [
            "max_shear_stress_kpa",
            "residual_shear_stress_kpa",
            "sample_height_mm",
        ] {
            s.push_str(&format!(
                "direct-shear,jinong1,1,{sigma},6,10,36.1755,{q},1,1,1\n"
            ));
        }
    }
    let name = format!("shear_{}.csv", stresses[0]);
    std::fs::write(d.join(&name), s).unwrap();
    name
}

/// A small pile (60 mm box) and bulk density (50 mm box): angle of repose and bulk density.
fn heap_template(d: &Path) -> &'static str {
    std::fs::write(
        d.join("heap.csv"),
        "rig,variety,spheres,box_mm,box_length_mm,box_height_mm,fill_solid_fraction,quantity,mean,sd,n\n\
         pile,jinong1,1,60,,,0.55,angle_of_repose_deg,1,1,1\n\
         bulk-density,jinong1,1,,50,50,0.65,bulk_density_kg_m3,1,1,1\n",
    )
    .unwrap();
    "heap.csv"
}

/// `chufa synth TEMPLATE --model MODEL` with 2 % instrument noise and `replicates` measured
/// seeds per row, into `out`.
fn synth(d: &Path, template: &str, model: &str, replicates: &str, out: &str) {
    run(
        &[
            "synth",
            template,
            "--model",
            model,
            "--noise-pct",
            "2",
            "--replicates",
            replicates,
            "--out",
            out,
        ],
        d,
    );
}

/// The candidate called `name` in a diagnosis.
fn candidate<'a>(g: &'a Value, name: &str) -> &'a Value {
    g["candidates"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == name)
        .unwrap_or_else(|| panic!("no candidate {name}: {g:#}"))
}

/// `chufa compare` RMSE of `meas` under the model `before` and under `after`; asserts that it
/// fell by at least half (the criterion) and returns both.
fn rmse_halves(d: &Path, meas: &str, before: &str, after: &str) -> (f64, f64) {
    let rmse = |model: &str| {
        json(&["compare", meas, "--model", model, "--json"], d)["rmse"]
            .as_f64()
            .unwrap()
    };
    let (b, a) = (rmse(before), rmse(after));
    assert!(a <= 0.5 * b, "rmse {b} -> {a}: fell by less than half");
    (b, a)
}

/// A hidden-effect case.
struct Hidden<'a> {
    /// Measurement template (conditions and quantities).
    template: &'a str,
    /// The model that makes the data.
    truth: &'a str,
    /// The model diagnosed.
    base: &'a str,
    /// `--effects`.
    effects: &'a str,
    /// Measured replicates per row (`synth --replicates`).
    data_replicates: &'a str,
    /// `--refine`.
    refine: &'a str,
    /// The effect hidden, its parameter and value.
    effect: &'a str,
    key: &'a str,
    value: f64,
}

/// Checks every hidden-effect diagnosis must pass; returns the diagnosis.
fn hidden(d: &Path, h: &Hidden<'_>) -> Value {
    let Hidden {
        template,
        truth,
        base,
        effects,
        data_replicates,
        refine,
        effect,
        key,
        value,
    } = *h;
    std::fs::write(d.join("truth.toml"), truth).unwrap();
    std::fs::write(d.join("base.toml"), base).unwrap();
    let meas = format!("{effect}.csv");
    synth(d, template, "truth.toml", data_replicates, &meas);
    let new = format!("{effect}.toml");
    let g = json(
        &[
            "diagnose",
            &meas,
            "--model",
            "base.toml",
            "--effects",
            effects,
            "--refine",
            refine,
            "--json",
            "--apply",
            &new,
        ],
        d,
    );
    let c = &g["candidates"];
    assert_eq!(g["verdict"], effect, "{g:#}");
    assert_eq!(c[0]["name"], effect, "ranked first: {g:#}");
    let fitted = c[0]["fitted"][key].as_f64().unwrap();
    let unc = c[0]["uncertainty"][key].as_f64().unwrap();
    assert!(
        (fitted - value).abs() <= unc,
        "{key}: fitted {fitted} ± {unc}, hidden {value}"
    );
    // The interval must say something: narrower than the value itself.
    assert!(unc < value, "{key}: ± {unc} against {value}");
    let (b, a) = rmse_halves(d, &meas, "base.toml", &new);
    eprintln!("{effect}: {key} {fitted} ± {unc}, rmse {b} -> {a}");
    g
}

#[test]
fn hidden_adhesion_in_direct_shear_is_found_and_recovered() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let d = dir();
    // Low stresses, 10–100 kPa, because that is where adhesion acts. Adhesion here is a
    // constant pull-off of 400 J/m², 5.6 N between two mean seeds.
    // - The poured sample stays loose: loaded, 26.5 against 22.1 mm at 10 kPa (4.9 measured
    //   sd), 25.1 against 21.5 at 25 kPa; under 200 kPa only 0.7 mm (0.8 sd) remained, so that
    //   stress added noise and no signal.
    // - Raising the friction steepens the whole locus and cannot loosen the bed; linear
    //   cohesion (∝ overlap) acts mostly at high stress.
    // Eight measured replicates. After a perfect fit a row still misses by the noise of both
    // means, √(1/n + (sd_p/sd_m)²/k) measured sds: 0.588 over these rows (n = 8, k = 4). The
    // base misses by 1.942, so the true adhesion is expected at a ratio of 0.30, against the
    // issue's 0.5. (At 25–200 kPa it was 0.600 against 1.232, 0.49: a coin flip.)
    // Measured (docs/diagnose.md): 405.0 ± 154.5 J/m², RMSE 1.847 -> 0.473 (10 points, base
    // weights; 420.0 ± 202.5, 1.942 -> 0.589, 9 points, with each point's own); other
    // data seeds (2001–2008, noise seed 2): 500.8 ± 119.4, 2.852 -> 1.030.
    // Adhesion is offered against re-tuning only. Linear cohesion, offered too on these data
    // by hand, removes 45.2 % of χ² (82.5, against adhesion's 5.35 before the probe stood in
    // for the step, 10.06 now) after 7 points, about 200 s of CI; the candidates are fitted
    // independently, so the fit and the RMSEs do not depend on it. The decoy still offers both.
    let t = shear_template(&d, [10, 25, 50, 100]);
    let g = hidden(
        &d,
        &Hidden {
            template: &t,
            truth: "spheres = 1\n[parameters]\n\"seed_seed.adhesion_j_m2\" = 400\n",
            base: "spheres = 1\nreplicates = 4\n",
            effects: "adhesion",
            data_replicates: "8",
            refine: REFINE,
            effect: "adhesion",
            key: "seed_seed.adhesion_j_m2",
            value: 400.0,
        },
    );
    assert!(
        candidate(&g, "retune")["explained_fraction"]
            .as_f64()
            .unwrap()
            < g["candidates"][0]["explained_fraction"].as_f64().unwrap()
    );
}

#[test]
fn hidden_rolling_resistance_in_pile_and_bulk_density_is_found_and_recovered() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let d = dir();
    let t = heap_template(&d);
    // Spheres without rolling resistance roll flat (angles of 0–1°); with μr = 0.04 on every
    // contact they stand at about 25°. Re-tuning friction cannot stop a sphere rolling. The
    // fills are the rigs' defaults before 0.8 (the noise levels and docs/diagnose.md were
    // measured with them); both overflow these boxes, by 13–23 g, with μr 0 and 0.04 alike.
    hidden(
        &d,
        &Hidden {
            template: t,
            truth: "spheres = 1\n[parameters]\n\"seed_seed.rolling_friction\" = 0.04\n\"seed_box.rolling_friction\" = 0.04\n",
            base: "spheres = 1\nreplicates = 3\n[parameters]\n\"seed_seed.rolling_friction\" = 0\n\"seed_box.rolling_friction\" = 0\n",
            effects: "rolling_resistance,adhesion",
            data_replicates: "4",
            refine: REFINE,
            effect: "rolling_resistance",
            key: "seed_seed.rolling_friction",
            value: 0.04,
        },
    );
    // `improve` runs the same loop: it adds rolling resistance, then the model agrees (the
    // first steps are the runs above, cached).
    let text = String::from_utf8(run(
        &[
            "improve",
            "rolling_resistance.csv",
            "--model",
            "base.toml",
            "--effects",
            "rolling_resistance,adhesion",
            "--refine",
            REFINE,
            "--out",
            "improve",
            "--apply",
            "improved.toml",
        ],
        &d,
    ))
    .unwrap();
    assert!(
        text.contains("step 0:") && text.contains("verdict rolling_resistance"),
        "{text}"
    );
    assert!(
        text.contains("step 1:") && text.contains("verdict none"),
        "{text}"
    );
    let j: Value =
        serde_json::from_slice(&std::fs::read(d.join("improve/improve.json")).unwrap()).unwrap();
    let steps = j["steps"].as_array().unwrap();
    let rmse = |k: usize| steps[k]["rmse"].as_f64().unwrap();
    assert!(rmse(steps.len() - 1) <= 0.5 * rmse(0), "{j:#}");
    assert!(d.join("improve/error.svg").exists() && d.join("improve/final.toml").exists());
    // `--apply` writes the same final model (below its own header line).
    let body = |f: &str| {
        let t = std::fs::read_to_string(d.join(f)).unwrap();
        t.lines().skip(1).collect::<Vec<_>>().join("\n")
    };
    assert_eq!(body("improved.toml"), body("improve/final.toml"));
    assert!(body("improved.toml").contains("rolling_friction"));
}

#[test]
fn when_re_tuning_explains_the_data_no_effect_is_reported_missing() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let d = dir();
    let t = heap_template(&d);
    // The data differ from the calibrated model only in a parameter it has: seed–seed rolling
    // friction 0.02 instead of 0.05 (a pile of 20° instead of 29°), with 2 % instrument noise.
    // Adhesion can only steepen the pile and loosen the box, so re-tuning must win and
    // `--apply` writes the re-tuned model. (Seed–seed sliding friction 0.25 instead of 0.55
    // was tried first: the pile and the box barely move, the data agree with the model.)
    std::fs::write(
        d.join("rolling.toml"),
        "spheres = 1\n[parameters]\n\"seed_seed.rolling_friction\" = 0.02\n",
    )
    .unwrap();
    std::fs::write(d.join("calibrated.toml"), "spheres = 1\nreplicates = 3\n").unwrap();
    synth(&d, t, "rolling.toml", "4", "rolling.csv");
    let g = json(
        &[
            "diagnose",
            "rolling.csv",
            "--model",
            "calibrated.toml",
            "--effects",
            "adhesion",
            "--refine",
            REFINE,
            "--json",
            "--apply",
            "retuned.toml",
        ],
        &d,
    );
    assert_eq!(
        g["agrees"], false,
        "the data must disagree with the model: {g:#}"
    );
    assert_eq!(g["verdict"], "none", "{g:#}");
    let c = &g["candidates"];
    assert_eq!(c[0]["name"], "retune", "re-tuning ranked first: {g:#}");
    assert_eq!(candidate(&g, "adhesion")["significant"], false, "{g:#}");
    // The model's rolling resistance is one of the effects re-tuning moved; a measured size
    // spread the model has is kept, not re-tuned.
    let names = |k: &str| -> Vec<String> {
        g[k].as_array()
            .unwrap_or_else(|| panic!("{k} is a list: {g:#}"))
            .iter()
            .map(|v| v.as_str().unwrap().to_string())
            .collect()
    };
    let (present, retuned) = (names("present"), names("retuned"));
    assert!(
        retuned.contains(&"rolling_resistance".to_string()),
        "{retuned:?}"
    );
    assert!(retuned.iter().all(|n| present.contains(n)), "{g:#}");
    assert!(!retuned.contains(&"size_spread".to_string()), "{g:#}");
    // Re-tuning recovers the rolling friction within its stated uncertainty, and below the
    // model's 0.05 (the interval alone is as wide as the value: two rows, two parameters).
    let key = "seed_seed.rolling_friction";
    let (mu, unc) = (
        c[0]["fitted"][key].as_f64().unwrap(),
        c[0]["uncertainty"][key].as_f64().unwrap(),
    );
    assert!(
        (mu - 0.02).abs() <= unc && mu < 0.05,
        "{key}: fitted {mu} ± {unc}, truth 0.02, model 0.05"
    );
    let (b, a) = rmse_halves(&d, "rolling.csv", "calibrated.toml", "retuned.toml");
    eprintln!("retune: {key} {mu} ± {unc}, rmse {b} -> {a}");
}

#[test]
fn a_decoy_made_by_the_base_model_gives_the_verdict_none() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let d = dir();
    // 25–200 kPa: at 10 kPa the peaks of the diagnosis seeds 1–4 happen to read 6.37 ± 0.65 kPa
    // against 4.33 ± 1.12 of the data's and 5.83 ± 1.60 of eight others, a four-seed sd 40 % of
    // the population's. There the base disagrees with its own data (χ² 28.3 > 21.0), and the
    // verdict is still `none`, but only after a search of 20 points (434 s; docs/diagnose.md).
    // At 25–200 kPa the data agree, and the decoy tests what it should: no search at all.
    let t = shear_template(&d, [25, 50, 100, 200]);
    std::fs::write(d.join("plain.toml"), "spheres = 1\nreplicates = 4\n").unwrap();
    // The base model's own data, from other seeds and with 2 % instrument noise on top.
    synth(&d, &t, "plain.toml", "4", "decoy.csv");
    let diagnose = [
        "diagnose",
        "decoy.csv",
        "--model",
        "plain.toml",
        "--effects",
        "adhesion,cohesion",
        "--json",
    ];
    let g = json(&diagnose, &d);
    assert_eq!(g["verdict"], "none", "{g:#}");
    // A second call reruns nothing (every case is in the store) and says the same.
    let again = json(&diagnose, &d);
    assert_eq!(again["verdict"], "none");
    assert_eq!(again["chi2"], g["chi2"], "cached runs give the same χ²");
}

#[test]
fn bad_diagnose_input_is_refused_with_the_valid_names() {
    let d = dir();
    std::fs::write(
        d.join("one.csv"),
        "rig,variety,quantity,mean,sd,n\nfree-fall,jinong1,restitution,0.6,0.01,3\n",
    )
    .unwrap();
    let out = chufa()
        .current_dir(&d)
        .args(["diagnose", "one.csv", "--effects", "magic"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(
        e.contains("magic") && e.contains("adhesion, cohesion"),
        "{e}"
    );
    let out = chufa()
        .current_dir(&d)
        .args(["synth", "one.csv", "--replicates", "1"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--replicates 1"));
    // The size-spread candidate's parameter is checked like any other.
    let out = chufa()
        .args(["run", "pile", "--set", "size_spread=1.6"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("size_spread"));
}
