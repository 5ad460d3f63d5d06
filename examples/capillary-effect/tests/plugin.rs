//! The plugin's force law against its closed form, and the plugin in the command.

use chufa_capillary::Capillary;
use std::process::Command;

#[test]
fn willett_force_at_contact_and_rupture() {
    let c = Capillary::water(5e-12);
    let r = 4.4e-3;
    // At contact the bridge pulls 2π R γ cos θ (Willett et al. 2000, S = 0): 1.99 mN here.
    let f0 = 2.0 * std::f64::consts::PI * r * 0.072;
    assert!((c.force_n(r, 0.0) - f0).abs() < 1e-15);
    assert_eq!(
        c.force_n(r, -1e-5),
        c.force_n(r, 0.0),
        "overlap: the contact value"
    );
    // At Ŝ = 0.1 the denominator is 1 + 0.21 + 0.1 = 1.31.
    let gap = 0.2 * (5e-12f64 / r).sqrt();
    assert!((c.force_n(r, gap) - f0 / 1.31).abs() < 1e-12 * f0);
    // Rupture at V^(1/3) = 17.1 µm for θ = 0.
    let sc = c.rupture_gap_m();
    assert!((sc - 5e-12f64.cbrt()).abs() < 1e-18);
    assert!(c.force_n(r, 0.999 * sc) > 0.0);
    assert_eq!(c.force_n(r, sc), 0.0);
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_chufa-capillary"))
}

#[test]
fn the_command_takes_the_plugin_parameter_and_diagnose_offers_it() {
    let out = bin().args(["rigs", "direct-shear"]).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("seed_seed.bridge_volume_nl"), "{text}");
    // A bad value names the plugin's range like any built-in parameter.
    let out = bin()
        .args([
            "run",
            "direct-shear",
            "--set",
            "seed_seed.bridge_volume_nl=-1",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("bridge_volume_nl"));
    // Diagnose considers it: a direct shear far above the model's strength.
    let d = std::env::temp_dir().join(format!("chufa-capillary-{}", std::process::id()));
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
            "capillary",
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
    assert!(names.contains(&"capillary"), "{j:#}");
}
