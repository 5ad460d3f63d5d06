//! Rigs that reproduce their own experiment: the simulated measurement recovers what the model
//! was given (pendulum: seed–seed restitution, Table 4; incline: seed–plate friction, Table 5).

use chufa::execute;
use chufa::parallel::Threads;
use chufa_contact::PaperModel;
use chufa_core::{Clump, timestep::rayleigh_time_step};
use chufa_rigs::{Incline, Pendulum};
use chufa_seeds::{Surface, Variety};

fn seed_sphere(v: &dyn Variety) -> Clump {
    let d = v.dimensions();
    let d_eq = (d.length.mean_mm * d.width.mean_mm * d.thickness.mean_mm).cbrt() * 1e-3;
    Clump::sphere(
        0.5 * d_eq,
        v.density_kg_m3(),
        chufa_contact::materials::SEED,
    )
}

/// 0.1 of the seed's Rayleigh step, the fast profile.
fn fast_dt(v: &dyn Variety, c: &Clump) -> f64 {
    let m = chufa_core::Material::new(v.youngs_modulus_pa(), v.poisson_ratio(), v.density_kg_m3())
        .unwrap();
    0.1 * rayleigh_time_step(c.spheres[0].radius, &m)
}

#[test]
fn pendulum_recovers_the_seed_seed_restitution() {
    // 2 %: the bound for rigs recovering their input. The impact is short: measured for
    // Jinong 1 (e = 0.28) at 0.1, 0.05, 0.025 and 0.01 of the Rayleigh step, e = 0.2687, 0.2767,
    // 0.2778, 0.2791, so the pendulum's fast profile uses 0.05 (about 60 steps per impact).
    let one = Threads::new(1).unwrap();
    for v in chufa_seeds::BUILTIN {
        let c = seed_sphere(v);
        let mut rig = Pendulum::new(v, 50.0, c.clone(), 0.5 * fast_dt(v, &c)).unwrap();
        let out = execute(&mut rig, &PaperModel::default(), &one, |_, _| true).unwrap();
        let e = out
            .outputs
            .iter()
            .find(|(k, _)| *k == "restitution")
            .unwrap()
            .1;
        let want = v.seed_restitution();
        assert!(
            (e - want).abs() < 0.02 * want,
            "{}: e = {e}, Table 4 {want}",
            v.key()
        );
    }
}

#[test]
fn incline_recovers_the_seed_plate_friction() {
    // 3 %: the bound; the slide is detected 0.08 deg late at 1 deg/s (see the rig's docs).
    let one = Threads::new(1).unwrap();
    let v: &'static dyn Variety = &chufa_seeds::Jinong1;
    for plate in [Surface::Steel, Surface::Pmma] {
        let c = seed_sphere(v);
        let want = v.surface_friction(plate);
        let start = want.atan().to_degrees() - 3.0;
        let mut rig = Incline::new(v, plate, 1.0, start, c.clone(), fast_dt(v, &c)).unwrap();
        let out = execute(&mut rig, &PaperModel::default(), &one, |_, _| true).unwrap();
        let mu = out
            .outputs
            .iter()
            .find(|(k, _)| *k == "friction_coefficient")
            .expect("slid")
            .1;
        assert!(
            (mu - want).abs() < 0.03 * want,
            "{plate:?}: μ = {mu}, Table 5 {want}"
        );
    }
}
