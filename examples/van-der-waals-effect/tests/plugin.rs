//! The plugin's force law against its closed form, and the plugin in the command.

use chufa_vdw::{CUTOFF_M, VanDerWaals};
use std::process::Command;

#[test]
fn hamaker_force_at_contact_with_the_gap_and_at_the_cut() {
    let v = VanDerWaals { hamaker_j: 5e-20 };
    let r = 2.2e-3;
    // At contact F = A R* / (6 D0²) = 5e-20 · 2.2e-3 / (6 · 1.6e-19) = 0.115 mN; overlapping
    // surfaces hold the contact value.
    let f0 = 5e-20 * r / (6.0 * CUTOFF_M * CUTOFF_M);
    assert!((v.force_n(r, 0.0) - f0).abs() < 1e-12 * f0);
    assert_eq!(v.force_n(r, -1e-6), v.force_n(r, 0.0));
    // 1/D²: at 2 D0 a quarter, at 10 D0 (the cut) nothing.
    assert!((v.force_n(r, 2.0 * CUTOFF_M) - 0.25 * f0).abs() < 1e-12 * f0);
    assert!(v.force_n(r, 0.999 * VanDerWaals::RANGE_M) > 0.0099 * f0);
    assert_eq!(v.force_n(r, VanDerWaals::RANGE_M), 0.0);
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_chufa-vdw"))
}

#[test]
fn the_command_takes_the_plugin_parameter_and_diagnose_offers_it() {
    let out = bin().args(["rigs", "direct-shear"]).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("seed_seed.hamaker_zj"), "{text}");
    // A bad value names the plugin's range like any built-in parameter.
    let out = bin()
        .args(["run", "direct-shear", "--set", "seed_seed.hamaker_zj=-1"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("hamaker_zj"));
    // Diagnose considers it: a direct shear far above the model's strength.
    let d = std::env::temp_dir().join(format!("chufa-vdw-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(
        d.join("m.csv"),
        "rig,variety,spheres,normal_stress_kpa,shear_displacement_mm,quantity,mean,sd,n\n\
         direct-shear,jinong1,1,50,3,max_shear_stress_kpa,60,2,3\n",
    )
    .unwrap();
    std::fs::write(d.join("m.toml"), "spheres = 1\nreplicates = 2\n").unwrap();
    let out = bin()
        .current_dir(&d)
        .args([
            "diagnose",
            "m.csv",
            "--model",
            "m.toml",
            "--effects",
            "van_der_waals",
            "--refine",
            "1",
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
    let names: Vec<&str> = j["candidates"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|c| c["name"].as_str())
        .collect();
    assert!(names.contains(&"van_der_waals"), "{j:#}");
}
