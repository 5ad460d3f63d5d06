//! The `chufa` command run as a user runs it.

use std::process::Command;

fn chufa() -> Command {
    Command::new(env!("CARGO_BIN_EXE_chufa"))
}

#[test]
fn default_run_is_a_real_rig_with_a_readable_result() {
    // `chufa run` alone is the README's first command: direct shear of Jinong 1, 9 spheres,
    // 200 kPa, fast profile, printed beside the paper's measured 118.23 kPa.
    let human = chufa().arg("run").output().unwrap();
    assert!(
        human.status.success(),
        "{}",
        String::from_utf8_lossy(&human.stderr)
    );
    let text = String::from_utf8_lossy(&human.stdout);
    for needle in ["direct-shear", "9-sphere", "max_shear_stress_kpa", "118.23"] {
        assert!(text.contains(needle), "missing {needle:?} in:\n{text}");
    }
}

#[test]
fn free_fall_json_holds_every_key() {
    let out = chufa()
        .args(["run", "free-fall", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["rig"], "free-fall");
    // Jinong 1 on steel, e = 0.65 (Table 4): the simulated experiment measures what the model was
    // given, within 2 % (gravity acting during the 1 ms contact costs about 0.4 %).
    let e = j["outputs"]["restitution"].as_f64().unwrap();
    assert!((e - 0.65).abs() < 0.02 * 0.65, "restitution {e}");
    for k in ["parameters", "particles", "spheres", "steps", "wall_time_s"] {
        assert!(!j[k].is_null(), "missing key {k}");
    }
}

#[test]
fn bad_input_exits_2_and_names_the_field() {
    for (args, needle) in [
        (vec!["run", "no-such-rig"], "unknown rig"),
        (
            vec!["run", "free-fall", "--set", "drop_height_mm=-5"],
            "drop_height_mm",
        ),
        (vec!["run", "free-fall", "--set", "plate=wood"], "plate"),
        (vec!["run", "free-fall", "--set", "height=5"], "closest: "),
        (vec!["bench", "--threads", "0"], "--threads"),
    ] {
        let out = chufa().args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

#[test]
fn bench_json_keys() {
    // A tiny instance of the reference problem, only to pin the JSON interface.
    let out = chufa()
        .args([
            "bench",
            "--json",
            "--count",
            "200",
            "--settle-steps",
            "200",
            "--steps",
            "20",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for k in [
        "particle_steps_per_s",
        "contacts_per_particle",
        "threads",
        "memory_bytes",
        "bytes_per_wall_pair",
    ] {
        assert!(j[k].is_number(), "missing key {k}");
    }
    assert_eq!(j["threads"], 1);
}

#[test]
fn shape_json_interface_and_svg() {
    let svg = std::env::temp_dir().join(format!("chufa-shape-{}.svg", std::process::id()));
    let out = chufa()
        .args([
            "shape",
            "--variety",
            "jinong1",
            "--spheres",
            "7",
            "--json",
            "--svg",
        ])
        .arg(&svg)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let spheres = j["spheres"].as_array().unwrap();
    assert_eq!(spheres.len(), 7);
    for k in ["x_mm", "y_mm", "z_mm", "radius_mm"] {
        assert!(spheres[0][k].is_number(), "sphere key {k}");
    }
    // Analytic ellipsoid of the mean Jinong 1 seed: 364.7 mm³, 0.4887 g (hand calculation in
    // tests/tests/seeds.rs).
    assert!((j["volume_mm3"].as_f64().unwrap() - 364.73).abs() < 0.05);
    assert!((j["mass_g"].as_f64().unwrap() - 0.48874).abs() < 1e-4);
    assert_eq!(j["principal_inertia_kg_m2"].as_array().unwrap().len(), 3);
    let iou = j["iou"].as_f64().unwrap();
    assert!(iou > 0.5 && iou < 1.0);
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(
        text.starts_with("<svg")
            && text.contains("<ellipse")
            && text.trim_end().ends_with("</svg>")
    );
    let _ = std::fs::remove_file(&svg);
}

#[test]
fn population_json_interface() {
    let out = chufa()
        .args([
            "population",
            "--variety",
            "jinong3",
            "--count",
            "2000",
            "--generator",
            "relations",
            "--seed",
            "7",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for k in ["length", "width", "thickness"] {
        assert!(j["mean_mm"][k].as_f64().unwrap() > 0.0);
        assert!(j["sd_mm"][k].as_f64().unwrap() > 0.0);
    }
    assert!(j["thousand_seed_weight_g"].as_f64().unwrap() > 0.0);
    assert!(j["rejected"].as_u64().is_some());
    // Same seed, same numbers.
    let again = chufa()
        .args([
            "population",
            "--variety",
            "jinong3",
            "--count",
            "2000",
            "--generator",
            "relations",
            "--seed",
            "7",
            "--json",
        ])
        .output()
        .unwrap();
    assert_eq!(out.stdout, again.stdout);
}

#[test]
fn seed_commands_reject_bad_input_with_the_valid_choices() {
    for (args, needle) in [
        (
            vec!["shape", "--variety", "maize", "--spheres", "7"],
            "jinong1",
        ),
        (
            vec!["shape", "--variety", "jinong2", "--spheres", "7"],
            "valid: 9, 11, 13",
        ),
        (
            vec![
                "shape",
                "--variety",
                "jinong1",
                "--spheres",
                "17",
                "--builder",
                "greedy",
            ],
            "1..=16",
        ),
        (
            vec!["population", "--variety", "jinong1", "--count", "0"],
            "--count",
        ),
        (
            vec!["population", "--variety", "jinong1", "--generator", "magic"],
            "measured",
        ),
    ] {
        let out = chufa().args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

#[test]
fn run_out_dir_holds_result_series_plot_and_paraview_files() {
    let dir = std::env::temp_dir().join(format!("chufa-out-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = chufa()
        .args([
            "run",
            "free-fall",
            "--json",
            "--vtk-every",
            "5000",
            "--threads",
            "2",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("result.json")).unwrap()).unwrap();
    assert_eq!(stdout, file, "result.json is what --json prints");
    let csv = std::fs::read_to_string(dir.join("series.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "time_s,lowest_point_mm,velocity_z_m_s,plate_force_n"
    );
    assert!(lines.count() > 100);
    let pvd = std::fs::read_to_string(dir.join("run.pvd")).unwrap();
    let frames: Vec<&str> = pvd
        .split("file=\"")
        .skip(1)
        .map(|s| &s[..s.find('"').unwrap()])
        .collect();
    assert!(frames.len() >= 8, "{frames:?}");
    for f in frames {
        let text = std::fs::read_to_string(dir.join(f)).unwrap();
        assert!(
            text.contains("<VTKFile type=\"PolyData\"") && text.trim_end().ends_with("</VTKFile>"),
            "{f}"
        );
    }
    assert!(
        std::fs::read_to_string(dir.join("series.svg"))
            .unwrap()
            .contains("<polyline")
    );
    // Same result on one thread, bit for bit.
    let one = chufa()
        .args(["run", "free-fall", "--json", "--threads", "1"])
        .output()
        .unwrap();
    let one: serde_json::Value = serde_json::from_slice(&one.stdout).unwrap();
    assert_eq!(one["outputs"], stdout["outputs"]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The JSON a successful run printed (the run's stderr in the message if it failed).
fn succeeded(out: &std::process::Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// The times written to `run.pvd` (one per frame; each frame lists spheres and walls).
fn frame_times(pvd: &str) -> Vec<f64> {
    let mut t: Vec<f64> = pvd
        .split("timestep=\"")
        .skip(1)
        .map(|s| s[..s.find('"').unwrap()].parse().unwrap())
        .collect();
    t.dedup();
    t
}

#[test]
fn intervals_in_simulated_seconds_give_one_record_per_interval_and_survive_a_resume() {
    let base = std::env::temp_dir().join(format!("chufa-interval-{}", std::process::id()));
    let (a, b) = (base.join("a"), base.join("b"));
    let _ = std::fs::remove_dir_all(&base);
    let (vtk_s, series_s) = (0.02, 0.001);
    let args = |dir: &std::path::Path| {
        let mut c = chufa();
        c.args(["run", "free-fall", "--json"])
            .args(["--vtk-interval-s", &vtk_s.to_string()])
            .args(["--series-interval-s", &series_s.to_string()])
            .arg("--out")
            .arg(dir);
        c
    };
    let result = succeeded(&args(&a).output().unwrap());
    let end = result["simulated_time_s"].as_f64().unwrap();
    // One record at the first step of every interval the run reaches, 0 included: the bucket
    // index floor(t/S) of each record is 0, 1, 2, ... with none skipped or repeated (a step is
    // far shorter than either interval).
    let buckets = |times: &[f64], s: f64| {
        times
            .iter()
            .map(|t| (t / s).floor() as u64)
            .collect::<Vec<_>>()
    };
    let frames = frame_times(&std::fs::read_to_string(a.join("run.pvd")).unwrap());
    let expect = |s: f64| (0..=(end / s).floor() as u64).collect::<Vec<_>>();
    assert_eq!(
        buckets(&frames, vtk_s),
        expect(vtk_s),
        "frames at {frames:?}, end {end} s"
    );
    let csv = std::fs::read_to_string(a.join("series.csv")).unwrap();
    let rows: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(buckets(&rows, series_s), expect(series_s));
    // Stopped in the middle and resumed, the files are the uninterrupted run's byte for byte.
    let stopped = args(&b).args(["--stop-after", "14300"]).output().unwrap();
    assert_eq!(stopped.status.code(), Some(130));
    succeeded(
        &chufa()
            .arg("resume")
            .arg(b.join("checkpoint.bin"))
            .arg("--json")
            .output()
            .unwrap(),
    );
    for f in ["series.csv", "run.pvd"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f}"
        );
    }
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn interrupted_run_resumes_to_the_uninterrupted_result() {
    let base = std::env::temp_dir().join(format!("chufa-resume-{}", std::process::id()));
    let (a, b) = (base.join("a"), base.join("b"));
    let _ = std::fs::remove_dir_all(&base);
    let full = chufa()
        .args(["run", "free-fall", "--json", "--out"])
        .arg(&a)
        .output()
        .unwrap();
    assert!(full.status.success());
    // Stop in the middle of the impact (it starts near step 14,280).
    let stopped = chufa()
        .args([
            "run",
            "free-fall",
            "--json",
            "--stop-after",
            "14300",
            "--out",
        ])
        .arg(&b)
        .output()
        .unwrap();
    assert_eq!(stopped.status.code(), Some(130));
    assert!(String::from_utf8_lossy(&stopped.stderr).contains("chufa resume"));
    let resumed = chufa()
        .arg("resume")
        .arg(b.join("checkpoint.bin"))
        .args(["--json", "--threads", "2"])
        .output()
        .unwrap();
    assert!(
        resumed.status.success(),
        "{}",
        String::from_utf8_lossy(&resumed.stderr)
    );
    let j = |o: &[u8]| serde_json::from_slice::<serde_json::Value>(o).unwrap();
    let (x, y) = (j(&full.stdout), j(&resumed.stdout));
    assert_eq!(x["outputs"], y["outputs"]);
    assert_eq!(x["steps"], y["steps"]);
    for f in ["series.csv", "run.pvd"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f}"
        );
    }
    let bad = chufa()
        .arg("resume")
        .arg(a.join("series.csv"))
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("not a chufa checkpoint"));
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn every_class_of_bad_input_exits_2_before_simulating() {
    let cfg = std::env::temp_dir().join(format!("chufa-cfg-{}.toml", std::process::id()));
    std::fs::write(&cfg, "plate = [1, 2]\n").unwrap();
    let cfg_arg = cfg.to_string_lossy().to_string();
    for (args, needle) in [
        (
            vec!["run", "free-fall", "--set", "drop_hieght_mm=5"],
            "closest: drop_height_mm",
        ),
        (
            vec!["run", "free-fall", "--set", "seed_plate.restitution=0"],
            "seed_plate.restitution = 0 is outside the valid range (0, 1]",
        ),
        (
            vec![
                "run",
                "free-fall",
                "--set",
                "seed_plate.static_friction=-0.1",
            ],
            "[0, inf)",
        ),
        (
            vec!["run", "free-fall", "--set", "seed.youngs_modulus_pa=-5e6"],
            "seed.youngs_modulus_pa = -5000000",
        ),
        (
            vec!["run", "free-fall", "--set", "seed.poisson_ratio=0.6"],
            "(-1, 0.5]",
        ),
        (
            vec![
                "run",
                "free-fall",
                "--set",
                "dt_s=1.4e-4",
                "--set",
                "seed.youngs_modulus_pa=1e9",
            ],
            "Rayleigh time step of this seed is",
        ),
        (
            vec!["run", "free-fall", "--set", "drop_height_mm=abc"],
            "is not a number",
        ),
        (vec!["run", "free-fall", "--config", &cfg_arg], "wrong type"),
        (
            vec!["run", "free-fall", "--config", "/no/such/file.toml"],
            "--config /no/such/file.toml",
        ),
        (
            vec!["run", "free-fall", "--stop-after", "10"],
            "need --out DIR",
        ),
        (
            vec!["run", "free-fall", "--vtk-interval-s", "0"],
            "--vtk-interval-s 0: the interval must be a positive",
        ),
        (
            vec!["run", "free-fall", "--series-interval-s=-1e-3"],
            "--series-interval-s -0.001: the interval must be a positive",
        ),
        (
            vec![
                "run",
                "free-fall",
                "--vtk-every",
                "5",
                "--vtk-interval-s",
                "0.1",
            ],
            "cannot be used with",
        ),
        (
            vec!["run", "free-fall", "--vtk-interval-s", "inf"],
            "--vtk-interval-s inf: the interval must be a positive, finite",
        ),
        (
            vec!["run", "direct-shear", "--set", "normal_stress_kpa=-5"],
            "normal_stress_kpa = -5 is outside",
        ),
        (
            vec!["run", "pile", "--set", "max_top_ups=2.5"],
            "max_top_ups = \"2.5\" is not valid (valid: whole number in [0, 10]",
        ),
        (
            vec!["run", "seed-meter", "--set", "holes=0"],
            "holes = \"0\" is not valid (valid: whole number in [1, 64]",
        ),
        (
            vec!["run", "direct-shear", "--set", "shear_speed_m_s=0"],
            "shear_speed_m_s = 0 is outside",
        ),
        (
            vec!["run", "direct-shear", "--set", "sample_mass_g=1"],
            "sample_mass_g = 1 is outside",
        ),
        (
            vec![
                "run",
                "direct-shear",
                "--set",
                "seed_seed.static_friction=-0.2",
            ],
            "seed_seed.static_friction",
        ),
        (
            vec![
                "run",
                "direct-shear",
                "--set",
                "normal_stress_kpa=50,100",
                "--set",
                "seed_seed.static_friction=0.2,0.4",
            ],
            "only one parameter can take a list",
        ),
        (
            vec!["run", "direct-shear", "--set", "normal_stress_kpa=50,-100"],
            "normal_stress_kpa = -100",
        ),
        (
            vec![
                "run",
                "direct-shear",
                "--set",
                "normal_stress_kpa=100,200",
                "--set",
                "normal_stress_kpa=150",
            ],
            "given more than once",
        ),
        (
            vec!["run", "direct-shear", "--set", "normal_stress_kpa=100,100"],
            "listed twice",
        ),
        (
            vec!["run", "direct-shear", "--set", "shear_displacement_mm=0.2"],
            "shear_displacement_mm",
        ),
        // A box smaller than a seed, and every rig's speeds of zero.
        (
            vec!["run", "pile", "--set", "box_mm=12"],
            "box size (smallest side, mm) = 12 is outside the valid range at least four seed reaches (about 24 mm for the tiger nuts), at most 500 mm (set by box_mm)",
        ),
        (
            vec!["run", "bulk-density", "--set", "box_height_mm=15"],
            "box size (smallest side, mm) = 15 is outside the valid range at least four seed reaches (about 24 mm for the tiger nuts), at most 500 mm (set by box_length_mm and box_height_mm)",
        ),
        // 50 and 50.0 are one case; a number is shown as typed when its digits would run on.
        (
            vec!["run", "free-fall", "--set", "drop_height_mm=50,50.0"],
            "the value 50.0 is listed twice (as 50)",
        ),
        (
            vec!["run", "free-fall", "--set", "drop_height_mm=1e400"],
            "drop_height_mm = 1e400 is outside the valid range (0, 5000] mm",
        ),
        // Moduli beyond foam and diamond give absurd time steps; a shear slower than 1e-4 m/s
        // would never end.
        (
            vec!["run", "free-fall", "--set", "seed.youngs_modulus_pa=1e300"],
            "seed.youngs_modulus_pa = 1e300 is outside the valid range [10000, 1e12] Pa",
        ),
        (
            vec!["run", "direct-shear", "--set", "shear_speed_m_s=1e-300"],
            "shear_speed_m_s = 1e-300 is outside the valid range [0.0001, 1] m/s",
        ),
        (
            vec!["run", "free-fall", "--set", "dt_s=1e-300"],
            "dt_s = 1e-300 is outside the valid range [1e-10, 0.001] s",
        ),
        (
            vec!["run", "--spheres", "6"],
            "(valid: 7, 9, 11); 1 gives the equivalent sphere",
        ),
        (
            vec!["bench", "--trace-every", "999"],
            "--trace-every 999: valid a multiple of 1000",
        ),
        (
            vec!["run", "pile", "--set", "baffle_speed_m_s=0"],
            "baffle_speed_m_s = 0 is outside the valid range (0, 20]",
        ),
        (
            vec!["run", "bulk-density", "--set", "scraper_speed_m_s=0"],
            "scraper_speed_m_s = 0 is outside the valid range (0, 20]",
        ),
        (
            vec!["run", "incline", "--set", "tilt_rate_deg_s=0"],
            "tilt_rate_deg_s = 0 is outside the valid range (0, 30]",
        ),
        (
            vec!["run", "pendulum", "--set", "release_height_mm=0"],
            "release_height_mm = 0 is outside the valid range (0, 2000]",
        ),
        (
            vec!["run", "pile", "--set", "moisture_pct=100"],
            "moisture_pct = 100 is outside the valid range [0, 100)",
        ),
        (
            vec![
                "run",
                "bulk-density",
                "--set",
                "surface_water_fraction=0.001",
                "--set",
                "seed_seed.bridge_volume_nl=5",
            ],
            "seed_seed.bridge_volume_nl = 5 / seed_box.bridge_volume_nl = 0 set them by hand: set one way only",
        ),
    ] {
        let out = chufa().args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(
            out.stdout.is_empty(),
            "{args:?}: nothing runs before validation"
        );
    }
    let _ = std::fs::remove_file(&cfg);
}

#[test]
fn a_shear_above_the_quasi_static_inertial_number_is_noted() {
    // At 1 m/s the 20 mm box shears at I = 0.036 (ρ 1340 kg/m³, d 9 mm, σ 200 kPa); the fast
    // profile's own speed keeps I at 5e-4. One step is enough: the note comes before the run.
    let d = std::env::temp_dir().join(format!("chufa-inertial-{}", std::process::id()));
    let run = |extra: &[&str]| {
        let mut c = chufa();
        c.args([
            "run",
            "direct-shear",
            "--spheres",
            "1",
            "--stop-after",
            "1",
            "--out",
        ])
        .arg(&d)
        .args(extra);
        let out = c.output().unwrap();
        assert_eq!(out.status.code(), Some(130), "{extra:?}");
        String::from_utf8_lossy(&out.stderr).to_string()
    };
    let fast = run(&["--set", "shear_speed_m_s=1"]);
    assert!(
        fast.contains("note: the shear's inertial number is 3.")
            && fast.contains("above the quasi-static 0.001"),
        "{fast}"
    );
    assert!(!run(&[]).contains("inertial number"));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_blow_up_exits_3_with_a_diagnosis() {
    // A seed of 0.1 MPa dropped 100 mm overlaps the plate by more than the 20 % guard.
    let out = chufa()
        .args([
            "run",
            "free-fall",
            "--set",
            "seed.youngs_modulus_pa=1e5",
            "--set",
            "dt_s=2e-5",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3));
    let err = String::from_utf8_lossy(&out.stderr);
    for needle in [
        "sphere 0 overlaps wall 0",
        "of its radius at step",
        "t = ",
        "Rayleigh step",
    ] {
        assert!(err.contains(needle), "{needle}: {err}");
    }
}

#[test]
fn pendulum_and_incline_run_from_the_command_line() {
    let out = chufa()
        .args(["run", "pendulum", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // Jinong 1 seed-seed e = 0.28 (Table 4), recovered within 2 % (see tests/tests/rigs.rs).
    let e = j["outputs"]["restitution"].as_f64().unwrap();
    assert!((e - 0.28).abs() < 0.02 * 0.28, "{e}");
    // Start the tilt 3 degrees short of atan(0.40) to keep the test short.
    let out = chufa()
        .args(["run", "incline", "--set", "start_angle_deg=19", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let mu = j["outputs"]["friction_coefficient"].as_f64().unwrap();
    assert!((mu - 0.40).abs() < 0.03 * 0.40, "{mu}");
    assert_eq!(j["parameters"]["plate"]["value"], "steel");
}

/// `chufa run direct-shear --json` of equivalent spheres sheared 1 mm (CI size), with `extra`.
fn short_shear(extra: &[&str]) -> Command {
    let mut c = chufa();
    c.args([
        "run",
        "direct-shear",
        "--spheres",
        "1",
        "--json",
        "--set",
        "shear_displacement_mm=1",
    ])
    .args(extra);
    c
}

#[test]
fn a_run_that_cannot_finish_exits_3_naming_its_phase() {
    // 8 g of seeds settle below the shear plane (10 mm): nothing to shear. Never a result.
    let out = short_shear(&["--set", "sample_mass_g=8"]).output().unwrap();
    assert_eq!(out.status.code(), Some(3));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("did not finish") && err.contains("below the shear plane"),
        "{err}"
    );
    assert!(
        out.stdout.is_empty(),
        "no JSON for a run that did not finish"
    );
}

#[test]
fn a_bulk_box_short_of_the_rim_is_topped_up_or_stops_naming_the_keys() {
    // A 50 mm box (CI size) poured at 0.4 of its volume: equivalent spheres pack at about 0.47,
    // so the first pour settles short of the rim.
    let bulk = |extra: &[&str]| {
        let mut c = chufa();
        c.args([
            "run",
            "bulk-density",
            "--set",
            "box_length_mm=50",
            "--set",
            "box_height_mm=45",
            "--set",
            "fill_solid_fraction=0.4",
        ])
        .args(extra);
        c.output().unwrap()
    };
    // Topped up (the default), it overflows, is struck and says so.
    let out = bulk(&[]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("was topped up"), "{text}");
    let json = succeeded(&bulk(&["--json"]));
    let topped = json["outputs"]["top_ups"].as_f64().unwrap();
    assert!(topped >= 1.0, "{json}");
    assert!(json["outputs"]["struck_mass_g"].as_f64().unwrap() > 0.0);
    assert_eq!(json["parameters"]["max_top_ups"]["value"], 3.0, "{json}");
    // Without top-ups the run stops in the short phase, exit 3, naming both keys to raise.
    let out = bulk(&["--set", "max_top_ups=0"]);
    assert_eq!(out.status.code(), Some(3));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("short of the rim")
            && err.contains("fill_solid_fraction")
            && err.contains("max_top_ups"),
        "{err}"
    );
}

#[test]
fn direct_shears_at_other_normal_stresses_share_one_pour_to_the_bit() {
    // Equivalent spheres, the default level fill (the strike removes seeds in the very step the
    // pour is saved), sheared 1 mm: CI size. The pour is the same at every stress, and a run
    // continued from it must give every output of a run that poured afresh, bit for bit (an
    // output that depended on the pour's stress, or a restore that lost a contact's history,
    // would differ in the last digits at least).
    let dir = std::env::temp_dir().join(format!("chufa-pours-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let shear = |sigma: &str, cache: bool| {
        let sigma = format!("normal_stress_kpa={sigma}");
        let mut c = short_shear(&["--set", &sigma]);
        if cache {
            c.arg("--pour-cache").arg(&dir);
        }
        succeeded(&c.output().unwrap())
    };
    let fresh = shear("100", false);
    assert_eq!(fresh["pour_reused"], false);
    assert!(fresh["outputs"]["struck_seeds"].as_f64().unwrap() > 0.0);
    // A sweep pours once, in memory.
    let sweep = shear("50,100", false);
    let cases = sweep["cases"].as_array().unwrap();
    assert_eq!(cases[0]["pour_reused"], false);
    assert_eq!(cases[1]["pour_reused"], true);
    assert_eq!(cases[1]["outputs"], fresh["outputs"]);
    assert_eq!(cases[1]["steps"], fresh["steps"]);
    // The sweep's Mohr–Coulomb line (Table 6's keys) through two stresses is the line through
    // the two peaks: tan φ = Δτ/Δσ, c = τ − σ tan φ (least squares is exact; rounding only).
    let tau = |k: usize| {
        cases[k]["outputs"]["max_shear_stress_kpa"]
            .as_f64()
            .unwrap()
    };
    let tan_phi = (tau(1) - tau(0)) / 50.0;
    let (c, phi) = (
        sweep["outputs"]["cohesion_kpa"].as_f64().unwrap(),
        sweep["outputs"]["internal_friction_angle_deg"]
            .as_f64()
            .unwrap(),
    );
    assert!((phi - tan_phi.atan().to_degrees()).abs() < 1e-9, "{phi}");
    assert!(
        (c - (tau(0) - 50.0 * tan_phi)).abs() < 1e-9 * tau(0).abs(),
        "{c}"
    );
    assert_ne!(cases[0]["outputs"], fresh["outputs"], "the stress acts");
    // Through a folder, as a campaign's cases do.
    assert_eq!(shear("50", true)["pour_reused"], false);
    let reused = shear("100", true);
    assert_eq!(reused["pour_reused"], true);
    assert_eq!(reused["outputs"], fresh["outputs"]);
    assert_eq!(reused["steps"], fresh["steps"]);
    // A damaged pour file is no pour: the run pours afresh, to the same result.
    for f in std::fs::read_dir(&dir).unwrap() {
        std::fs::write(f.unwrap().path(), b"CHUFACK\0 cut short").unwrap();
    }
    let repoured = shear("100", true);
    assert_eq!(repoured["pour_reused"], false);
    assert_eq!(repoured["outputs"], fresh["outputs"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_sweep_over_a_word_writes_the_words_and_plots_by_case() {
    // plate=steel,pmma sweeps a word: sweep.csv once had NaN in its first column, and the plot
    // NaN coordinates.
    let d = std::env::temp_dir().join(format!("chufa-word-sweep-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let out = chufa()
        .args(["run", "free-fall", "--set", "plate=steel,pmma", "--out"])
        .arg(&d)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(d.join("sweep.csv")).unwrap();
    let firsts: Vec<&str> = csv
        .lines()
        .map(|l| l.split(',').next().unwrap_or(""))
        .collect();
    assert_eq!(firsts, ["plate", "steel", "pmma"], "{csv}");
    // Both plates' restitutions are recovered, so both rows hold numbers.
    assert!(!csv.contains("NaN"), "{csv}");
    let svg = std::fs::read_to_string(d.join("sweep.svg")).unwrap();
    assert!(!svg.contains("NaN"), "no NaN coordinate");
    assert!(
        svg.contains("plate (case 1, 2, ...: steel, pmma)"),
        "the axis names the cases"
    );
    let _ = std::fs::remove_dir_all(&d);
}
