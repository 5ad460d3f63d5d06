//! `chufa compare` as a user runs it.

use std::process::Command;

fn chufa() -> Command {
    Command::new(env!("CARGO_BIN_EXE_chufa"))
}

fn scratch(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("chufa-compare-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn compare_finds_the_row_the_model_misses() {
    // Free fall of Jinong 1 on steel: the model's e is 0.65 (Table 4), the rig recovers it
    // within 2 % (0.6469 from 100 mm). A measurement of 0.65 ± 0.01 agrees (|z| < 2); one of
    // 0.80 ± 0.01 from 200 mm fails by far (z ≈ -35).
    let d = scratch("free-fall");
    let meas = d.join("m.csv");
    // Conditions are numbers: the drop height (the plate stays steel), and a Poisson ratio
    // both rows share (the paper's 0.4), which gets no residual plot.
    std::fs::write(
        &meas,
        "rig,variety,spheres,drop_height_mm,seed.poisson_ratio,quantity,mean,sd,n\n\
         free-fall,jinong1,1,100,0.4,restitution,0.65,0.01,5\n\
         free-fall,jinong1,1,200,0.4,restitution,0.80,0.01,5\n",
    )
    .unwrap();
    let model = d.join("model.toml");
    std::fs::write(&model, "replicates = 2\n").unwrap();
    let out = chufa()
        .args(["compare"])
        .arg(&meas)
        .arg("--model")
        .arg(&model)
        .args(["--json", "--plot"])
        .arg(d.join("plots"))
        .arg("--store")
        .arg(d.join("store"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = j["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[0]["fails"], false, "{}", rows[0]);
    assert_eq!(rows[1]["fails"], true, "{}", rows[1]);
    assert!(rows[1]["z"].as_f64().unwrap() < -10.0);
    // Two replicates a side: the far miss is still far under Welch's t, and p is a probability.
    let p = rows[1]["p_value"].as_f64().unwrap();
    assert!((0.0..0.05).contains(&p), "{}", rows[1]);
    assert!(rows[1]["dof"].as_f64().unwrap() >= 1.0, "{}", rows[1]);
    for k in ["rmse", "chi2_per_dof"] {
        assert!(j[k].as_f64().unwrap() > 1.0, "{k}");
    }
    for r in rows {
        for k in [
            "rig",
            "quantity",
            "conditions",
            "measured",
            "predicted",
            "z",
            "fails",
        ] {
            assert!(!r[k].is_null(), "row key {k}");
        }
    }
    assert!(d.join("plots/parity.svg").is_file());
    assert!(d.join("plots/residuals_drop_height_mm.svg").is_file());
    assert!(!d.join("plots/residuals_seed.poisson_ratio.svg").exists());

    // A store another build filled (here: its stamp changed and its results forged to e = 0.99)
    // is not believed: its results are moved aside and the cases rerun with this build.
    let store = d.join("store");
    std::fs::write(store.join("build"), "0123456789abcdef\n").unwrap();
    for f in std::fs::read_dir(store.join("results")).unwrap() {
        let f = f.unwrap().path();
        let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(&f).unwrap()).unwrap();
        v["outputs"]["restitution"] = serde_json::json!(0.99);
        std::fs::write(&f, serde_json::to_vec(&v).unwrap()).unwrap();
    }
    let again = chufa()
        .args(["compare"])
        .arg(&meas)
        .arg("--model")
        .arg(&model)
        .arg("--json")
        .arg("--store")
        .arg(&store)
        .output()
        .unwrap();
    assert!(again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("another chufa build"));
    let k: serde_json::Value = serde_json::from_slice(&again.stdout).unwrap();
    assert_eq!(
        k["rows"], j["rows"],
        "rerun, not read from the forged results"
    );
    assert!(
        store.join("results-0123456789abcdef").is_dir(),
        "kept aside"
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_measurement_files_name_line_and_column() {
    let d = scratch("bad");
    for (text, needle) in [
        // Each misspelt name is answered with the valid ones, so that no second command is needed.
        (
            "rig,variety,quantity,mean,sd,n\nno-rig,jinong1,restitution,1,1,1\n",
            "line 2, column 1 (rig): unknown rig \"no-rig\" (valid: direct-shear, pile, bulk-density, free-fall, pendulum, seed-meter, incline;",
        ),
        (
            "rig,variety,quantity,mean,sd,n\nfree-fall,jinong1,bounce,1,1,1\n",
            "line 2, column 3 (quantity): \"bounce\" is not an output of free-fall (closest: ",
        ),
        (
            "rig,variety,quantity,mean,sd,n\nfree-fall,jinong1,bounce,1,1,1\n",
            "valid: restitution, ",
        ),
        (
            "rig,variety,height,quantity,mean,sd,n\nfree-fall,jinong1,5,restitution,1,1,1\n",
            "column 3 (height): not a parameter of free-fall (closest: ",
        ),
        (
            "rig,variety,height,quantity,mean,sd,n\nfree-fall,jinong1,5,restitution,1,1,1\n",
            "; valid: drop_height_mm, plate, ",
        ),
        (
            "rig,variety,quantity,mean,sd,n\nfree-fall,jinong1,restitution,abc,1,1\n",
            "line 2, column 4 (mean)",
        ),
        (
            "rig,variety,quantity,mean,sd,n\nfree-fall,jinong1,restitution,0.6,0,1\n",
            "(sd): 0 must be above 0",
        ),
        (
            "rig,variety,quantity,mean,sd,n\nfree-fall,jinong1,restitution,0.6,0.1,0\n",
            "(n): 0 is not a count of measurements (valid: a whole number, at least 1)",
        ),
        (
            "rig,variety,quantity,mean,sd,n\nfree-fall,jinong1,restitution,0.6,0.1,2.5\n",
            "(n): 2.5 is not a count",
        ),
        (
            "rig,variety,quantity,mean,sd,mean,n\nfree-fall,jinong1,restitution,0.6,0.1,0.7,3\n",
            "line 1, column 6: \"mean\" repeats column 4",
        ),
        // A misspelt condition left empty on every row would otherwise be ignored.
        (
            "rig,variety,drop_hieght_mm,quantity,mean,sd,n\nfree-fall,jinong1,,restitution,0.6,0.1,3\n",
            "column 3 (drop_hieght_mm): not a parameter of free-fall (closest: drop_height_mm",
        ),
        // A spreadsheet's byte-order mark and quotes are read through: the error is the sd's.
        (
            "\u{feff}\"rig\",\"variety\",quantity,mean,sd,n\n\"free-fall\",jinong1,restitution,0.6,0,3\n",
            "line 2, column 5 (sd): 0 must be above 0",
        ),
        (
            "rig,variety,quantity,mean,sd,n\nfree-fall,jinong1,restitution,0.6,0.1,3\nfree-fall,jinong1,restitution,0.7,0.1,3\n",
            "line 3 repeats line 2",
        ),
        (
            "rig,variety,quantity,mean,sd,n\nfree-fall,wheat,restitution,0.6,0.1,3\n",
            "(variety)",
        ),
        // A quoted cell keeps its comma (six cells, not seven), and a cleared row of bare
        // commas and a blank line are skipped without shifting the line numbers.
        (
            "rig,variety,quantity,mean,sd,n\n,,,,,\n\nfree-fall,\"jinong1\",restitution,\"0,6\",0.1,3\n",
            "line 4, column 4 (mean): \"0,6\" is not a number",
        ),
        // A comma-decimal locale's "CSV" is named as such, not as a missing `rig` column.
        (
            "rig;variety;quantity;mean;sd;n\nfree-fall;jinong1;restitution;0,6;0,1;3\n",
            "line 1: the columns are separated by semicolons, not commas",
        ),
        (
            "rig\tvariety\tquantity\tmean\tsd\tn\nfree-fall\tjinong1\trestitution\t0.6\t0.1\t3\n",
            "separated by tabs",
        ),
    ] {
        let f = d.join("m.csv");
        std::fs::write(&f, text).unwrap();
        let out = chufa().arg("compare").arg(&f).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{text}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{needle:?} not in {err}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_models_counts_and_output_paths_are_refused_before_any_run() {
    // Each of these once panicked (capacity overflow), ran for nothing, or failed only after
    // every simulation had run; each is now refused up front with the field and its range.
    let d = scratch("refused");
    let meas = d.join("m.csv");
    std::fs::write(
        &meas,
        "rig,variety,spheres,quantity,mean,sd,n\nfree-fall,jinong1,1,restitution,0.65,0.01,5\n",
    )
    .unwrap();
    let model = |name: &str, text: &str| {
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        p.to_string_lossy().into_owned()
    };
    let huge = model("huge.toml", "replicates = 4000000000000000000\n");
    let wrap = model(
        "wrap.toml",
        "replicates = 3\nfirst_seed = 18446744073709551615\n",
    );
    let slow = model("slow.toml", "profile = \"slow\"\n");
    let nine = model("nine.toml", "[spheres_by_variety]\njinong9 = 9\n");
    let a_file = model("afile", "");
    let factors = model(
        "f.toml",
        "[[factor]]\nname = \"drop_height_mm\"\nlow = 100\nhigh = 200\n\
         [[factor]]\nname = \"seed_plate.restitution\"\nlow = 0.3\nhigh = 0.6\n",
    );
    let results = model(
        "r.csv",
        "run,a,b,y\n1,-1,-1,1\n2,1,-1,2\n3,-1,1,1e200\n4,1,1,3\n",
    );
    let tame = model(
        "t.csv",
        "run,a,b,y\n1,-1,-1,1\n2,1,-1,2\n3,-1,1,4\n4,1,1,3\n",
    );
    // 100 mm is free fall's default drop height: the second row repeats the first.
    let twice = model(
        "twice.csv",
        "rig,variety,spheres,drop_height_mm,quantity,mean,sd,n\n\
         free-fall,jinong1,1,,restitution,0.65,0.01,5\n\
         free-fall,jinong1,1,100,restitution,0.66,0.01,5\n",
    );
    let m = meas.to_string_lossy().into_owned();
    let store = d.join("store").to_string_lossy().into_owned();
    let no_dir = d.join("no/such/out.csv").to_string_lossy().into_owned();
    let here = d.to_string_lossy().into_owned();
    let dry_run = [
        "doe",
        "ccd",
        "--factors",
        &factors,
        "--alpha",
        "face",
        "--run",
        "--rig",
        "free-fall",
        "--dry-run",
    ];
    for (args, needle) in [
        (
            vec!["compare", &m, "--model", &huge],
            "replicates = 4000000000000000000: valid 1 to 1000",
        ),
        (
            vec!["compare", &m, "--model", &wrap],
            "first_seed = 18446744073709551615: with replicates = 3 the seeds would pass",
        ),
        (
            vec!["compare", &m, "--model", &slow],
            "profile = \"slow\" is not a profile (valid: fast, paper)",
        ),
        (
            vec!["diagnose", &m, "--model", &nine],
            "spheres_by_variety: \"jinong9\" is not a variety",
        ),
        (vec!["compare", &m, "--jobs", "0"], "'--jobs <JOBS>'"),
        (
            vec!["compare", &twice],
            "line 3 measures what line 2 measures: the same free-fall case",
        ),
        (
            vec!["synth", &m, "--replicates", "4000000000000000000"],
            "'--replicates <REPLICATES>'",
        ),
        (
            vec!["synth", &m, "--first-seed", "18446744073709551615"],
            "--first-seed 18446744073709551615: with --replicates 4",
        ),
        (
            vec!["diagnose", &m, "--retune", "bogus"],
            "--retune: \"bogus\" is not a parameter of free-fall",
        ),
        (
            vec!["compare", &m, "--plot", &a_file],
            "is a file, not a folder",
        ),
        (
            vec!["diagnose", &m, "--apply", &here],
            "is a folder, not a file",
        ),
        (vec!["synth", &m, "--out", &no_dir], "cannot write into"),
        (
            vec![
                "doe",
                "bbd",
                "--factors",
                &factors,
                "--centre",
                "100000000000",
            ],
            "'--centre <N>'",
        ),
        (
            [&dry_run[..], &["--store", &store, "--spheres", "6"]].concat(),
            "--spheres 6: Jinong 1 has no 6-sphere model",
        ),
        (
            [&dry_run[..], &["--store", &a_file]].concat(),
            "is a file, not a folder",
        ),
        (
            vec!["anova", &results, "--response", "y"],
            "'1e200' is not a finite number of at most 1e150 in size",
        ),
        (
            vec!["anova", &tame, "--response", "run"],
            "bookkeeping columns, not responses",
        ),
    ] {
        let out = chufa()
            .args(&args)
            .args(if ["compare", "diagnose", "synth"].contains(&args[0]) {
                vec!["--store", store.as_str()]
            } else {
                vec![]
            })
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {needle:?} not in {err}");
    }
    assert!(
        !std::path::Path::new(&store).join("results").exists(),
        "no simulation ran"
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_case_the_rig_refuses_is_named_by_what_it_runs_and_leaves_no_case_file() {
    // The condition passes the measurement file's checks (a number) but not the rig's range;
    // the case once printed it as 302 digits and left its case files in the store.
    let d = scratch("rig-refuses");
    let meas = d.join("m.csv");
    std::fs::write(
        &meas,
        "rig,variety,spheres,dt_s,quantity,mean,sd,n\nfree-fall,jinong1,1,1e-300,restitution,0.65,0.01,5\n",
    )
    .unwrap();
    let store = d.join("store");
    let out = chufa()
        .arg("compare")
        .arg(&meas)
        .arg("--store")
        .arg(&store)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    for needle in [
        "free-fall of jinong1 with 1 sphere(s), fast profile, seed",
        "--set dt_s=1e-300 was refused",
        "dt_s = 1e-300 is outside the valid range [1e-10, 0.001] s",
    ] {
        assert!(err.contains(needle), "{needle:?} not in {err}");
    }
    let left = |sub: &str| std::fs::read_dir(store.join(sub)).map_or(0, Iterator::count);
    assert_eq!(left("cases"), 0, "case files of cases that never ran");
    assert_eq!(left("results"), 0, "a refused case has no result");
    let _ = std::fs::remove_dir_all(&d);
}
