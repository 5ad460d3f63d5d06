//! Effect plugins against closed forms.

use chufa_contact::{ConstantAdhesion, ConstantTorque, HertzMindlin, LinearCohesion};
use chufa_core::glam::DVec3;
use chufa_core::{BodyDesc, Clump, ContactModel, Wall};
use chufa_tests::{one_material, storage, world};

const R: f64 = 0.004;
const RHO: f64 = 1340.0;
const G: f64 = 9.81;

/// Let a seed-material ball settle on a plane of the same material under gravity with `model`;
/// its overlap at rest, m. The dashpot (e = 0.5) damps the residual motion to below 1e-6 of the
/// overlap within the 0.2 s.
fn resting_overlap<M: ContactModel>(model: &M) -> f64 {
    let ball: Clump = Clump::sphere(R, RHO, 0);
    let mut s = storage(1, 1);
    let mut w = world(&mut s, one_material(0.5, 0.5, 0.0), 2e-6, 0.05);
    let mut cfg = *w.config();
    cfg.gravity = DVec3::new(0.0, 0.0, -G);
    w.set_config(cfg).unwrap();
    w.add_body(
        BodyDesc::at_rest(ball.view(), DVec3::new(0.0, 0.0, R)),
        &ball.spheres,
    )
    .unwrap();
    w.add_wall(Wall::plane(DVec3::ZERO, DVec3::Z, 0)).unwrap();
    for _ in 0..100_000 {
        w.step(model, &mut ()).unwrap();
    }
    R - w.bodies()[0].position.z
}

/// E* of the seed material against itself, and the ball's weight.
fn e_star_and_weight() -> (f64, f64) {
    let t = one_material(0.5, 0.5, 0.0);
    let ball: Clump = Clump::sphere(R, RHO, 0);
    (t.pair(0, 0).e_star, ball.mass * G)
}

#[test]
fn linear_cohesion_sphere_rests_at_the_closed_form_overlap() {
    // At rest on a plane the Hertz force carries the weight and the cohesion:
    // 4/3 E* √R δ^{3/2} = m g + k π R δ. Solved by bisection; the simulation must settle there
    // within 0.1 % (no discretisation error at rest beyond the damped residual motion).
    let k = 1e7;
    let (e_star, mg) = e_star_and_weight();
    let f = |d: f64| {
        4.0 / 3.0 * e_star * R.sqrt() * d.powf(1.5) - mg - k * std::f64::consts::PI * R * d
    };
    let (mut lo, mut hi) = (1e-9, 0.5 * R);
    // f < 0 just above 0 (cohesion and weight win), > 0 at large overlap.
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let want = 0.5 * (lo + hi);
    let plain = (3.0 * mg / (4.0 * e_star * R.sqrt())).powf(2.0 / 3.0);
    for (cohesion, expect) in [(k, want), (0.0, plain)] {
        let model = (
            HertzMindlin,
            ConstantTorque,
            LinearCohesion {
                particle_j_m3: 0.0,
                wall_j_m3: cohesion,
            },
        );
        let overlap = resting_overlap(&model);
        assert!(
            (overlap - expect).abs() < 1e-3 * expect,
            "k = {cohesion}: overlap {overlap}, closed form {expect}"
        );
    }
    // The cohesion changed the overlap by a large factor (so the check above has teeth).
    assert!(want > 3.0 * plain, "{want} vs {plain}");
}

#[test]
fn constant_adhesion_sphere_rests_at_the_closed_form_overlap() {
    // 4/3 E* √R δ^{3/2} = m g + 3/2 π Γ R, so δ = (3 (m g + F_a) / (4 E* √R))^{2/3}; 0.1 % as
    // for linear cohesion.
    let gamma = 50.0;
    let (e_star, mg) = e_star_and_weight();
    let load = mg + ConstantAdhesion::force_n(gamma, R);
    let want = (3.0 * load / (4.0 * e_star * R.sqrt())).powf(2.0 / 3.0);
    let model = (
        HertzMindlin,
        ConstantAdhesion {
            particle_j_m2: 0.0,
            wall_j_m2: gamma,
        },
    );
    let overlap = resting_overlap(&model);
    assert!(
        (overlap - want).abs() < 1e-3 * want,
        "overlap {overlap}, closed form {want}"
    );
    // The adhesion dominates the weight here, so the check has teeth.
    assert!(ConstantAdhesion::force_n(gamma, R) > 100.0 * mg);
}
