//! Effect plugins against closed forms.

use chufa_contact::{ConstantAdhesion, ConstantTorque, HertzMindlin, LinearCohesion};
use chufa_core::glam::DVec3;
use chufa_core::{BodyDesc, Clump, Wall};
use chufa_tests::{one_material, storage, world};

#[test]
fn linear_cohesion_sphere_rests_at_the_closed_form_overlap() {
    // At rest on a plane the Hertz force carries the weight and the cohesion:
    // 4/3 E* √R δ^{3/2} = m g + k π R δ. Solved by bisection; the simulation must settle there.
    // 0.1 %: the settled state has no discretisation error beyond the residual motion, which the
    // dashpot (e = 0.5) damps to below 1e-6 of the overlap over 0.2 s.
    let (r, rho, k, g) = (0.004, 1340.0, 1e7, 9.81);
    let t = one_material(0.5, 0.5, 0.0);
    let e_star = t.pair(0, 0).e_star;
    let ball: Clump = Clump::sphere(r, rho, 0);
    let mg = ball.mass * g;
    let f = |d: f64| {
        4.0 / 3.0 * e_star * r.sqrt() * d.powf(1.5) - mg - k * std::f64::consts::PI * r * d
    };
    let (mut lo, mut hi) = (1e-9, 0.5 * r);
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
    for (cohesion, expect) in [
        (k, want),
        (0.0, (3.0 * mg / (4.0 * e_star * r.sqrt())).powf(2.0 / 3.0)),
    ] {
        let mut s = storage(1, 1);
        let mut w = world(&mut s, t.clone(), 2e-6, 0.05);
        let mut cfg = *w.config();
        cfg.gravity = DVec3::new(0.0, 0.0, -g);
        w.set_config(cfg).unwrap();
        w.add_body(
            BodyDesc::at_rest(ball.view(), DVec3::new(0.0, 0.0, r)),
            &ball.spheres,
        )
        .unwrap();
        w.add_wall(Wall::plane(DVec3::ZERO, DVec3::Z, 0)).unwrap();
        let model = (
            HertzMindlin,
            ConstantTorque,
            LinearCohesion {
                particle_j_m3: 0.0,
                wall_j_m3: cohesion,
            },
        );
        for _ in 0..100_000 {
            w.step(&model, &mut ()).unwrap();
        }
        let overlap = r - w.bodies()[0].position.z;
        assert!(
            (overlap - expect).abs() < 1e-3 * expect,
            "k = {cohesion}: overlap {overlap}, closed form {expect}"
        );
    }
    // The cohesion changed the overlap by a large factor (so the check above has teeth).
    let plain = (3.0 * mg / (4.0 * e_star * r.sqrt())).powf(2.0 / 3.0);
    assert!(want > 3.0 * plain, "{want} vs {plain}");
}

#[test]
fn constant_adhesion_sphere_rests_at_the_closed_form_overlap() {
    // 4/3 E* √R δ^{3/2} = m g + 3/2 π Γ R, so δ = (3 (m g + F_a) / (4 E* √R))^{2/3}. 0.1 %: as
    // for linear cohesion (damped to rest).
    let (r, rho, gamma, g) = (0.004, 1340.0, 50.0, 9.81);
    let t = one_material(0.5, 0.5, 0.0);
    let e_star = t.pair(0, 0).e_star;
    let ball: Clump = Clump::sphere(r, rho, 0);
    let load = ball.mass * g + ConstantAdhesion::force_n(gamma, r);
    let want = (3.0 * load / (4.0 * e_star * r.sqrt())).powf(2.0 / 3.0);
    let mut s = storage(1, 1);
    let mut w = world(&mut s, t, 2e-6, 0.05);
    let mut cfg = *w.config();
    cfg.gravity = DVec3::new(0.0, 0.0, -g);
    w.set_config(cfg).unwrap();
    w.add_body(
        BodyDesc::at_rest(ball.view(), DVec3::new(0.0, 0.0, r)),
        &ball.spheres,
    )
    .unwrap();
    w.add_wall(Wall::plane(DVec3::ZERO, DVec3::Z, 0)).unwrap();
    let model = (
        HertzMindlin,
        ConstantAdhesion {
            particle_j_m2: 0.0,
            wall_j_m2: gamma,
        },
    );
    for _ in 0..100_000 {
        w.step(&model, &mut ()).unwrap();
    }
    let overlap = r - w.bodies()[0].position.z;
    assert!(
        (overlap - want).abs() < 1e-3 * want,
        "overlap {overlap}, closed form {want}"
    );
    // The adhesion dominates the weight here, so the check has teeth.
    assert!(ConstantAdhesion::force_n(gamma, r) > 100.0 * ball.mass * g);
}
