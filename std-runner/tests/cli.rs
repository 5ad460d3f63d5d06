//! The `chufa` command run as a user runs it.

use std::process::Command;

fn chufa() -> Command {
    Command::new(env!("CARGO_BIN_EXE_chufa"))
}

#[test]
fn default_run_is_a_real_rig_with_a_readable_result() {
    let out = chufa().args(["run", "--json"]).output().unwrap();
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
    let human = chufa().output().unwrap();
    assert!(human.status.success());
    assert!(String::from_utf8_lossy(&human.stdout).contains("restitution"));
}

#[test]
fn bad_input_exits_2_and_names_the_field() {
    for (args, needle) in [
        (vec!["run", "no-such-rig"], "unknown rig"),
        (vec!["run", "--set", "drop_height_mm=-5"], "drop_height_mm"),
        (vec!["run", "--set", "plate=wood"], "plate"),
        (vec!["run", "--set", "height=5"], "valid: drop_height_mm"),
        (vec!["bench", "--threads", "3"], "--threads"),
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
    for k in ["particle_steps_per_s", "contacts_per_particle", "threads"] {
        assert!(j[k].is_number(), "missing key {k}");
    }
    assert_eq!(j["threads"], 1);
}
