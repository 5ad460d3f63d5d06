//! `chufa doe`, `chufa anova`, `chufa rsm` and campaigns, run as a user runs them.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn chufa() -> Command {
    Command::new(env!("CARGO_BIN_EXE_chufa"))
}

/// A fresh, empty folder for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("chufa-doe-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn assert_success(out: &Output, what: &str) {
    assert!(
        out.status.success(),
        "{what}: exit {:?}\nstdout:\n{}\nstderr:\n{}",
        out.status.code(),
        stdout(out),
        stderr(out)
    );
}

/// Header and rows of a CSV.
fn csv(text: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header = lines
        .next()
        .expect("a header")
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    (header, rows)
}

fn factors_toml(factors: &[(&str, f64, f64)]) -> String {
    factors
        .iter()
        .map(|(name, low, high)| {
            format!("[[factor]]\nname = \"{name}\"\nlow = {low}\nhigh = {high}\n\n")
        })
        .collect()
}

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

/// The screening study's factors A..H (Table 7) with their levels.
const PAPER_FACTORS: [(&str, f64, f64); 8] = [
    ("A", 0.3, 0.5),
    ("B", 30.0, 300.0),
    ("C", 0.15, 0.55),
    ("D", 0.2, 0.6),
    ("E", 0.0, 0.1),
    ("F", 0.0, 0.1),
    ("G", 0.15, 0.75),
    ("H", 0.2, 0.8),
];

#[test]
fn pb_design_has_twelve_balanced_runs_with_three_dummies() {
    let dir = scratch("pb");
    let factors: Vec<(String, f64, f64)> = (0..8)
        .map(|i| (format!("f{i}.x"), f64::from(i), f64::from(i) + 10.0))
        .collect();
    let named: Vec<(&str, f64, f64)> = factors
        .iter()
        .map(|(n, l, h)| (n.as_str(), *l, *h))
        .collect();
    let file = dir.join("factors.toml");
    std::fs::write(&file, factors_toml(&named)).unwrap();
    let out = chufa()
        .args(["doe", "pb", "--factors"])
        .arg(&file)
        .output()
        .unwrap();
    assert_success(&out, "doe pb");
    let (header, rows) = csv(&stdout(&out));
    assert_eq!(header.len(), 12, "{header:?}");
    assert_eq!(header[0], "run");
    assert_eq!(&header[9..], ["I1", "I2", "I3"]);
    assert_eq!(rows.len(), 12);
    for row in &rows {
        assert_eq!(row.len(), 12);
    }
    for (j, (name, low, high)) in factors.iter().enumerate() {
        assert_eq!(&header[j + 1], name);
        let values: Vec<f64> = rows.iter().map(|r| r[j + 1].parse().unwrap()).collect();
        assert_eq!(values.iter().filter(|&&v| v == *low).count(), 6, "{name}");
        assert_eq!(values.iter().filter(|&&v| v == *high).count(), 6, "{name}");
    }
    for (j, dummy) in header.iter().enumerate().skip(9) {
        let plus = rows.iter().filter(|r| r[j] == "1").count();
        let minus = rows.iter().filter(|r| r[j] == "-1").count();
        assert_eq!((plus, minus), (6, 6), "{dummy}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn anova_of_table8_finds_only_c_and_draws_a_pareto_chart() {
    let dir = scratch("anova");
    let svg = dir.join("pareto.svg");
    let out = chufa()
        .arg("anova")
        .arg(fixture("pb_table8.csv"))
        .args(["--response", "Y", "--json", "--plot"])
        .arg(&svg)
        .output()
        .unwrap();
    assert_success(&out, "anova --json");
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["error_df"], 3);
    assert!(j["error_sum_of_squares"].as_f64().unwrap() > 0.0);
    let factors = j["factors"].as_array().unwrap();
    assert_eq!(factors.len(), 8);
    for f in factors {
        let p = f["p_value"].as_f64().unwrap();
        for key in ["effect", "sum_of_squares", "f_value", "coefficient"] {
            assert!(f[key].is_number(), "missing {key}");
        }
        if f["name"] == "C" {
            assert!(p < 0.05, "C: p = {p}");
        } else {
            assert!(p > 0.05, "{}: p = {p}", f["name"]);
        }
    }
    let chart = std::fs::read_to_string(&svg).unwrap();
    assert!(chart.contains("<svg") && chart.contains("</svg>"));

    // The text table, like the paper's Table 9.
    let out = chufa()
        .arg("anova")
        .arg(fixture("pb_table8.csv"))
        .args(["--response", "Y"])
        .output()
        .unwrap();
    assert_success(&out, "anova");
    let text = stdout(&out);
    for needle in ["Factor", "Sum of squares", "Rank", "Error (dummies)", "R²"] {
        assert!(text.contains(needle), "missing {needle:?} in:\n{text}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn steepest_ascent_from_the_anova_and_the_bracket_of_table10() {
    let dir = scratch("steepest");
    let factors = dir.join("factors.toml");
    std::fs::write(&factors, factors_toml(&PAPER_FACTORS)).unwrap();
    let anova = dir.join("anova.json");
    let out = chufa()
        .arg("anova")
        .arg(fixture("pb_table8.csv"))
        .args(["--response", "Y", "--json"])
        .output()
        .unwrap();
    assert_success(&out, "anova --json");
    std::fs::write(&anova, &out.stdout).unwrap();

    let out = chufa()
        .args(["doe", "steepest", "--from"])
        .arg(&anova)
        .arg("--factors")
        .arg(&factors)
        .args(["--alpha", "0.2", "--points", "5"])
        .output()
        .unwrap();
    assert_success(&out, "doe steepest");
    let path = stdout(&out);
    let (header, rows) = csv(&path);
    assert_eq!(header, ["run", "A", "B", "C", "D", "E", "F", "G", "H"]);
    assert_eq!(rows.len(), 5);
    let c: Vec<&str> = rows.iter().map(|r| r[3].as_str()).collect();
    assert_eq!(c, ["0.15", "0.25", "0.35", "0.45", "0.55"]);
    assert!(rows.iter().all(|r| r[5] == "0.05"), "E stays at its centre");

    // Table 10: the simulated strengths along the path against the measured 118.23 kPa.
    let strengths = ["50.73", "62.54", "95.80", "108.67", "122.88"];
    let mut results = format!("{},Y\n", header.join(","));
    for (row, y) in rows.iter().zip(strengths) {
        results.push_str(&format!("{},{y}\n", row.join(",")));
    }
    let results_file = dir.join("path.csv");
    std::fs::write(&results_file, results).unwrap();
    let out = chufa()
        .args(["doe", "steepest", "--factors"])
        .arg(&factors)
        .arg("--results")
        .arg(&results_file)
        .args(["--response", "Y", "--target", "118.23"])
        .output()
        .unwrap();
    assert_success(&out, "doe steepest --results");
    let text = stdout(&out);
    // μs* = 0.45 + 0.1 · (118.23 − 108.67) / (122.88 − 108.67) = 0.517277.
    assert!(text.contains("C = 0.517277"), "{text}");
    assert!(text.contains("57.09 %"), "{text}");
    assert!(text.contains("bound of the screened range: yes"), "{text}");
    assert!(
        stderr(&out).contains("extend the range"),
        "{}",
        stderr(&out)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn response_surface_designs_and_the_quadratic_fit() {
    let dir = scratch("rsm");
    let factors = [("x", 0.0, 10.0), ("y", 100.0, 200.0), ("z", 0.1, 0.3)];
    let file = dir.join("factors.toml");
    std::fs::write(&file, factors_toml(&factors)).unwrap();

    let out = chufa()
        .args(["doe", "bbd", "--factors"])
        .arg(&file)
        .args(["--centre", "3"])
        .output()
        .unwrap();
    assert_success(&out, "doe bbd");
    let design = stdout(&out);
    let (header, rows) = csv(&design);
    assert_eq!(header, ["run", "x", "y", "z"]);
    assert_eq!(rows.len(), 15);
    assert_eq!(rows[14][1..], ["5", "150", "0.2"]);

    let out = chufa()
        .args(["doe", "ccd", "--factors"])
        .arg(&file)
        .args(["--centre", "2", "--alpha", "face"])
        .output()
        .unwrap();
    assert_success(&out, "doe ccd");
    assert_eq!(csv(&stdout(&out)).1.len(), 8 + 6 + 2);

    // An exact quadratic in coded units: the fit recovers it and the target is reachable.
    let model = |c: &[f64]| {
        50.0 + 4.0 * c[0] - 3.0 * c[1] + c[2] + 2.0 * c[0] * c[0] - c[1] * c[1]
            + 0.5 * c[2] * c[2]
            + 0.75 * c[0] * c[1]
    };
    let mut results = "run,x,y,z,R\n".to_string();
    for row in &rows {
        let values: Vec<f64> = row[1..].iter().map(|v| v.parse().unwrap()).collect();
        let coded: Vec<f64> = values
            .iter()
            .zip(&factors)
            .map(|(v, (_, low, high))| (v - 0.5 * (low + high)) / (0.5 * (high - low)))
            .collect();
        results.push_str(&format!("{},{}\n", row.join(","), model(coded.as_slice())));
    }
    let results_file = dir.join("results.csv");
    std::fs::write(&results_file, results).unwrap();
    let target = model(&[0.2, -0.3, 0.1][..]);
    let out = chufa()
        .arg("rsm")
        .arg(&results_file)
        .args(["--response", "R", "--factors"])
        .arg(&file)
        .arg("--target")
        .arg(format!("R={target}"))
        .arg("--json")
        .output()
        .unwrap();
    assert_success(&out, "rsm --json");
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let fit = &j["models"][0]["model"];
    assert!(fit["r_squared"].as_f64().unwrap() > 1.0 - 1e-9, "{fit}");
    let error = j["optimum"]["predicted"]["R"]["relative_error"]
        .as_f64()
        .unwrap();
    assert!(error < 1e-6, "relative error {error}");
    for name in ["x", "y", "z"] {
        let v = j["optimum"]["parameters"][name]["value"].as_f64().unwrap();
        let (_, low, high) = factors.iter().find(|f| f.0 == name).unwrap();
        assert!((*low..=*high).contains(&v), "{name} = {v}");
    }

    let out = chufa()
        .arg("rsm")
        .arg(&results_file)
        .args(["--response", "R", "--factors"])
        .arg(&file)
        .output()
        .unwrap();
    assert_success(&out, "rsm");
    let text = stdout(&out);
    assert!(text.contains("x*y") && text.contains("R² = "), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_factors_files_exit_2_naming_the_field() {
    let dir = scratch("bad");
    let store = dir.join("store");
    for (i, (body, needles, campaign)) in [
        (
            "[[factor]]\nname = \"A\"\nlow = 0.6\nhigh = 0.4\n",
            vec!["line 3", "low"],
            false,
        ),
        (
            "[[factor]]\nname = \"A\"\nlow = 0.1\nhigh = 0.4\nlwo = 3\n",
            vec!["lwo", "line"],
            false,
        ),
        (
            "[[factor]]\nname = \"A\"\nlow = 0.1\n",
            vec!["high", "line 1"],
            false,
        ),
        (
            "[[factor]]\nname = \"A\"\nlow = 0\nhigh = 1\n\n[[factor]]\nname = \"A\"\nlow = 0\nhigh = 1\n",
            vec!["twice", "line 7"],
            false,
        ),
        (
            "[[factor]]\nname = \"drop_height_mm\"\nlow = 50\nhigh = 100\n\n[[factor]]\nname = \"seed_plate.restitutoin\"\nlow = 0.4\nhigh = 0.6\n",
            vec!["seed_plate.restitutoin", "closest", "seed_plate.restitution", "line 6"],
            true,
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let file = dir.join(format!("bad{i}.toml"));
        std::fs::write(&file, body).unwrap();
        let mut cmd = chufa();
        cmd.args(["doe", "pb", "--factors"]).arg(&file);
        if campaign {
            cmd.args(["--run", "--rig", "free-fall", "--dry-run", "--store"])
                .arg(&store);
        }
        let out = cmd.output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{body}\n{}", stderr(&out));
        let err = stderr(&out);
        for needle in needles {
            assert!(err.contains(needle), "{body}: missing {needle:?} in {err}");
        }
        assert!(err.contains(&*file.display().to_string()), "{err}");
    }
    // More factors than a 12-run design has columns.
    let many: Vec<(String, f64, f64)> = (0..12).map(|i| (format!("f{i}"), 0.0, 1.0)).collect();
    let named: Vec<(&str, f64, f64)> = many.iter().map(|(n, l, h)| (n.as_str(), *l, *h)).collect();
    let file = dir.join("many.toml");
    std::fs::write(&file, factors_toml(&named)).unwrap();
    let out = chufa()
        .args(["doe", "pb", "--factors"])
        .arg(&file)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("--runs 20"), "{}", stderr(&out));
    assert!(!store.join("cases").exists(), "a failed check runs nothing");
    let _ = std::fs::remove_dir_all(&dir);
}

fn mtimes(dir: &Path) -> Vec<(PathBuf, std::time::SystemTime)> {
    let mut all: Vec<(PathBuf, std::time::SystemTime)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (e.path(), e.metadata().unwrap().modified().unwrap())
        })
        .collect();
    all.sort();
    all
}

/// `doe pb` of two free-fall factors and nine dummies, one replicate, run on two jobs.
fn free_fall_campaign(factors: &Path, store: &Path, extra: &[&str]) -> Output {
    chufa()
        .args(["doe", "pb", "--factors"])
        .arg(factors)
        .args([
            "--runs",
            "12",
            "--dummies",
            "9",
            "--run",
            "--rig",
            "free-fall",
            "--replicates",
            "1",
            "--jobs",
            "2",
            "--store",
        ])
        .arg(store)
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn a_free_fall_campaign_screens_restitution_and_never_runs_a_case_twice() {
    let dir = scratch("campaign");
    let factors = dir.join("factors.toml");
    std::fs::write(
        &factors,
        "[[factor]]\nname = \"drop_height_mm\"\nlow = 50\nhigh = 100\nunit = \"mm\"\n\n\
         [[factor]]\nname = \"seed_plate.restitution\"\nlow = 0.4\nhigh = 0.6\n",
    )
    .unwrap();
    let store = dir.join("store");

    let dry = free_fall_campaign(&factors, &store, &["--dry-run"]);
    assert_success(&dry, "dry run");
    // Two factors in twelve runs make four distinct settings: identical cases run once.
    assert!(stdout(&dry).contains("0 of 4 done"), "{}", stdout(&dry));
    assert!(stdout(&dry).contains("unknown"), "{}", stdout(&dry));
    assert!(!store.join("results").exists(), "a dry run runs nothing");

    let first = free_fall_campaign(&factors, &store, &[]);
    assert_success(&first, "campaign");
    assert!(
        stdout(&first).contains("ran 4 new cases"),
        "{}",
        stdout(&first)
    );
    assert_eq!(std::fs::read_dir(store.join("cases")).unwrap().count(), 4);
    let results_before = mtimes(&store.join("results"));
    assert_eq!(results_before.len(), 4);

    let (header, rows) = csv(&std::fs::read_to_string(store.join("results.csv")).unwrap());
    assert_eq!(rows.len(), 12);
    for column in [
        "run",
        "drop_height_mm",
        "seed_plate.restitution",
        "I1",
        "I9",
        "restitution",
    ] {
        assert!(
            header.iter().any(|h| h == column),
            "no {column} in {header:?}"
        );
    }
    let (rep_header, rep_rows) =
        csv(&std::fs::read_to_string(store.join("replicates.csv")).unwrap());
    assert!(rep_header.iter().any(|h| h == "replicate"));
    assert_eq!(rep_rows.len(), 12);
    assert!(store.join("design.csv").is_file());

    let out = chufa()
        .arg("anova")
        .arg(store.join("results.csv"))
        .args(["--response", "restitution", "--json"])
        .output()
        .unwrap();
    assert_success(&out, "anova of the campaign");
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["error_df"], 9);
    let factors_json = j["factors"].as_array().unwrap();
    assert_eq!(factors_json.len(), 2, "{factors_json:?}");
    let e = factors_json
        .iter()
        .find(|f| f["name"] == "seed_plate.restitution")
        .expect("the restitution factor");
    assert!(e["p_value"].as_f64().unwrap() < 0.01, "{e}");
    let effect = e["effect"].as_f64().unwrap();
    assert!((effect - 0.2).abs() < 0.02, "effect {effect}");

    // The same command again: every case has its result, so nothing runs.
    let again = free_fall_campaign(&factors, &store, &[]);
    assert_success(&again, "campaign again");
    assert!(
        stdout(&again).contains("ran 0 new cases"),
        "{}",
        stdout(&again)
    );
    assert_eq!(mtimes(&store.join("results")), results_before);
    let dry = free_fall_campaign(&factors, &store, &["--dry-run"]);
    assert!(stdout(&dry).contains("4 of 4 done"), "{}", stdout(&dry));
    assert!(stdout(&dry).contains("nothing to run"), "{}", stdout(&dry));

    // `chufa case run` is what a scheduler runs: it rewrites the result of its case only.
    let case = store.join("cases").join(
        results_before[0]
            .0
            .file_name()
            .unwrap()
            .to_string_lossy()
            .into_owned(),
    );
    let out = chufa().args(["case", "run"]).arg(&case).output().unwrap();
    assert_success(&out, "case run");
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&results_before[0].0).unwrap()).unwrap();
    assert_eq!(j["rig"], "free-fall");
    assert!(j["outputs"]["restitution"].is_number());
    let _ = std::fs::remove_dir_all(&dir);
}
