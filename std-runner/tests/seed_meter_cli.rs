//! `chufa run seed-meter` as a user runs it: the suction reaches the run (seeds are sown at
//! the hole period), sweeps write their table and plot, bad parameters are refused.

use std::process::Command;

fn chufa() -> Command {
    Command::new(env!("CARGO_BIN_EXE_chufa"))
}

#[test]
fn the_meter_sows_at_the_hole_period_and_a_sweep_writes_its_table() {
    let d = std::env::temp_dir().join(format!("chufa-meter-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let out = chufa()
        .args([
            "run",
            "seed-meter",
            "--set",
            "disc_rpm=20,40",
            "--set",
            "revolutions=1",
            "--json",
            "--out",
        ])
        .arg(&d)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for c in j["cases"].as_array().unwrap() {
        let o = &c["outputs"];
        // Without the suction hook no seed would leave the hopper (vacuum 0 releases none in
        // tests/tests/seed_meter.rs): releases prove the hook ran.
        assert!(o["seeds_released"].as_f64().unwrap() >= 2.0, "{o}");
        // Singles leave one hole period apart: 60 / (rpm × 12 holes), to 1 % (the release is
        // detected at the step the hole passes the cut-off, 1e-5 s of 0.125-0.25 s).
        let (m, n) = (
            o["mean_single_release_interval_s"].as_f64().unwrap(),
            o["nominal_release_interval_s"].as_f64().unwrap(),
        );
        assert!((m - n).abs() < 0.01 * n, "{m} vs {n}");
        // The event lists: one spacing fewer than the landings in the window, and every
        // landing after its release.
        let ev = &c["events"];
        let sp = ev["spacings_mm"].as_array().unwrap();
        assert!(!sp.is_empty() && ev["releases"].as_array().unwrap().len() >= sp.len());
        for l in ev["landings"].as_array().unwrap() {
            let (r, t) = (
                l["release_time_s"].as_f64().unwrap_or(f64::NAN),
                l["landing_time_s"].as_f64().unwrap(),
            );
            assert!(r.is_nan() || t > r, "{l}");
        }
        for k in ["quality_of_feed_index", "multiples_index", "miss_index"] {
            let v = o[k].as_f64().unwrap();
            assert!((0.0..=100.0).contains(&v), "{k} = {v}");
        }
    }
    let csv = std::fs::read_to_string(d.join("sweep.csv")).unwrap();
    assert!(
        csv.starts_with("disc_rpm,") && csv.lines().count() == 3,
        "{csv}"
    );
    assert!(
        std::fs::read_to_string(d.join("sweep.svg"))
            .unwrap()
            .contains("quality_of_feed_index")
    );
}

#[test]
fn bad_meter_parameters_name_the_field() {
    let out = chufa()
        .args(["run", "seed-meter", "--set", "holes=0"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("holes"));
    // Its events do not fit a checkpoint: asking for one is refused, never a wrong resume.
    let out = chufa()
        .args(["run", "seed-meter", "--checkpoint-every", "1000", "--out"])
        .arg(std::env::temp_dir().join(format!("chufa-meter-ck-{}", std::process::id())))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot be checkpointed"));
}
