//! Verification 4–8: friction on an incline, rolling resistance, torque-free clumps, an elastic
//! gas and determinism.

use chufa_contact::{ConstantTorque, HertzMindlin, PaperModel};
use chufa_core::glam::{DQuat, DVec3};
use chufa_core::{Body, BodyDesc, Clump, SphereDef, Wall, World};
use chufa_rigs::SplitMix64;
use chufa_tests::{one_material, storage, world};

/// An asymmetric clump: principal moments all different.
fn asymmetric_clump() -> Clump {
    let mm = 1e-3;
    let s = |x: f64, y: f64, z: f64, r: f64| SphereDef {
        offset: DVec3::new(x, y, z) * mm,
        radius: r * mm,
        material: 0,
    };
    let spheres = [
        s(0.0, 0.0, 0.0, 2.0),
        s(3.0, 0.0, 0.0, 2.0),
        s(-3.0, 0.0, 0.0, 2.0),
        s(0.0, 2.0, 0.0, 1.5),
        s(0.0, -2.0, 0.0, 1.5),
    ];
    Clump::from_sphere_sum(&spheres, 1340.0).unwrap().0
}

/// A flat three-sphere clump resting on the plane z = 0 (it cannot roll on its base). The
/// spheres are given in the world frame; the body gets the principal-frame rotation back.
fn place_tripod(w: &mut World<'_>) -> usize {
    let spheres: Vec<SphereDef> = (0..3)
        .map(|k| {
            let a = k as f64 * 2.0 * std::f64::consts::PI / 3.0;
            SphereDef {
                offset: DVec3::new(a.cos(), a.sin(), 0.0) * 0.003,
                radius: 0.002,
                material: 0,
            }
        })
        .collect();
    let (c, rot): (Clump, _) = Clump::from_sphere_sum(&spheres, 1340.0).unwrap();
    let mut d = BodyDesc::at_rest(c.view(), DVec3::new(0.0, 0.0, 0.002 - 2e-7));
    d.orientation = rot;
    w.add_body(d, &c.spheres).unwrap() as usize
}

#[test]
fn clump_on_incline_sticks_or_slides_with_coulomb_acceleration() {
    // The plane stays horizontal and gravity tilts by θ: the same mechanics as a tilted plane.
    // Sticking: the Mindlin spring holds; the creep after the settling transient is below 1 µm.
    // Sliding: a = g (sin θ − μ cos θ) within 1 % (issue bound); the normal vibration of the
    // start is damped out (e = 0.3) before the acceleration is measured over 0.1 s.
    let mu = 0.5;
    for (tan_theta, slides) in [(0.4, false), (0.45, false), (0.7, true), (1.0, true)] {
        let th = f64::atan(tan_theta);
        let mut s = storage(1, 3);
        let mut w = world(&mut s, one_material(0.3, mu, 0.0), 2e-6, 0.5);
        let mut cfg = *w.config();
        cfg.gravity = DVec3::new(th.sin(), 0.0, -th.cos()) * 9.81;
        w.set_config(cfg).unwrap();
        w.add_wall(Wall::plane(DVec3::ZERO, DVec3::Z, 0)).unwrap();
        let b = place_tripod(&mut w);
        let run = |w: &mut World<'_>, n: usize| {
            for _ in 0..n {
                w.step(&HertzMindlin, &mut ()).unwrap();
            }
        };
        run(&mut w, 25_000); // 0.05 s transient
        let (x1, v1, t1) = (w.bodies()[b].position.x, w.bodies()[b].velocity.x, w.time());
        run(&mut w, 50_000);
        let (x2, v2, t2) = (w.bodies()[b].position.x, w.bodies()[b].velocity.x, w.time());
        if slides {
            let a = (v2 - v1) / (t2 - t1);
            let exact = 9.81 * (th.sin() - mu * th.cos());
            assert!(
                (a - exact).abs() < 0.01 * exact,
                "tan θ = {tan_theta}: a = {a}, exact {exact}"
            );
        } else {
            assert!(
                (x2 - x1).abs() < 1e-6,
                "tan θ = {tan_theta}: crept {} m",
                x2 - x1
            );
            assert!(w.bodies()[b].velocity.length() < 1e-4);
        }
    }
}

#[test]
fn rolling_friction_decelerates_and_stops_without_chatter() {
    // A sphere rolling without slip under the constant rolling torque τ = μr |Fn| R_c decelerates
    // at a = μr g R_c² m / (I + m R_c²) = 5/7 μr g (R_c = R − δ/2 ≈ R; δ/R ~ 1e-4 here).
    // 2 %: the bound; the measured error is far smaller.
    let (r, mu_r, v0) = (0.004, 0.05, 0.3);
    let mut s = storage(1, 1);
    let mut w = world(&mut s, one_material(0.3, 0.5, mu_r), 5e-6, 0.5);
    let mut cfg = *w.config();
    cfg.gravity = DVec3::new(0.0, 0.0, -9.81);
    w.set_config(cfg).unwrap();
    w.add_wall(Wall::plane(DVec3::ZERO, DVec3::Z, 0)).unwrap();
    let c: Clump = Clump::sphere(r, 1340.0, 0);
    let mut d = BodyDesc::at_rest(c.view(), DVec3::new(0.0, 0.0, r - 1e-7));
    d.velocity = DVec3::new(v0, 0.0, 0.0);
    d.angular_velocity = DVec3::new(0.0, v0 / r, 0.0);
    w.add_body(d, &c.spheres).unwrap();
    let model = PaperModel::default();
    let exact = 5.0 / 7.0 * mu_r * 9.81;
    let t_stop = v0 / exact;
    // Chatter of an uncapped constant couple would be |Δω| = τ dt / I ≈ 1.5e-3 rad/s every step,
    // forever. The Mindlin spring's elastic recoil at the stop is physical and decays within a
    // few milliseconds from |ω| ~ 1e-5 rad/s (4x per half cycle): reversals above 1e-6 rad/s are
    // counted from 10 ms after the stop, and the last 0.2 s must be quiet to 1e-5 rad/s.
    let mut samples = vec![];
    let mut late_max: f64 = 0.0;
    let mut sign_flips = 0;
    let mut last_sign = 0.0;
    let steps = ((t_stop + 0.3) / 5e-6) as usize;
    for k in 0..steps {
        w.step(&model, &mut ()).unwrap();
        let b = w.bodies()[0];
        if k % 20_000 == 0 {
            samples.push((w.time(), b.velocity.x));
        }
        if w.time() > t_stop + 0.1 {
            late_max = late_max.max(b.angular_velocity.length());
        }
        if w.time() > t_stop + 0.01 && b.angular_velocity.y.abs() > 1e-6 {
            let sg = b.angular_velocity.y.signum();
            if sg != last_sign {
                sign_flips += (last_sign != 0.0) as u32;
                last_sign = sg;
            }
        }
    }
    // Deceleration from samples well inside the rolling phase (after 0.05 s, before 0.8 t_stop).
    let a = chufa_tests::deceleration(&samples, 0.05, 0.8 * t_stop);
    assert!(
        (a - exact).abs() < 0.02 * exact,
        "deceleration {a} vs {exact}"
    );
    let b = w.bodies()[0];
    assert!(
        b.velocity.length() < 1e-5,
        "at rest: v = {}",
        b.velocity.length()
    );
    assert!(
        late_max < 1e-5,
        "at rest: ω up to {late_max} rad/s in the last 0.2 s"
    );
    assert_eq!(sign_flips, 0, "spin reversed {sign_flips} times: chatter");
}

#[test]
fn torque_free_clump_conserves_momentum_and_flips_near_intermediate_axis() {
    // DLM splitting: world-frame L is untouched by the free rotation (1e-6 relative is the issue's
    // bound; we get rounding only), energy error O((ω dt)²) = O(1e-6) without drift (bound 1e-4).
    let c = asymmetric_clump();
    let i = c.inertia;
    assert!(i.x < i.y && i.y < i.z, "moments sorted and distinct: {i}");
    let mut s = storage(1, c.spheres.len());
    let dt = 1e-4;
    let mut w = world(&mut s, one_material(0.5, 0.5, 0.0), dt, 1.0);
    let mut d = BodyDesc::at_rest(c.view(), DVec3::ZERO);
    d.angular_velocity = DVec3::new(1e-3, 10.0, 1e-3); // near the intermediate axis
    w.add_body(d, &c.spheres).unwrap();
    let b0: Body = w.bodies()[0];
    let (l0, e0) = (b0.angular_momentum, b0.kinetic_energy());
    let mut flipped = false;
    let mut worst_e: f64 = 0.0;
    for _ in 0..100_000 {
        w.step(&HertzMindlin, &mut ()).unwrap();
        let b = w.bodies()[0];
        let wb = b.orientation.inverse() * b.angular_velocity;
        flipped |= wb.y < 0.0;
        worst_e = worst_e.max((b.kinetic_energy() - e0).abs() / e0);
    }
    let b = w.bodies()[0];
    let dl = (b.angular_momentum - l0).length() / l0.length();
    assert!(dl < 1e-6, "angular momentum drift {dl}");
    assert!(worst_e < 1e-4, "energy error {worst_e}");
    assert!(
        flipped,
        "spin about the intermediate axis must flip (tennis-racket effect)"
    );
    assert!((b.orientation.length() - 1.0).abs() < 1e-12);
}

/// A box of asymmetric clumps with random velocities and spins.
fn gas(s: &mut chufa::HeapStorage, e: f64, mu: f64, seed: u64, skin: f64) -> World<'_> {
    let half = 0.02;
    let mut w = world(s, one_material(e, mu, 0.0), 2e-6, half);
    let mut cfg = *w.config();
    cfg.skin = skin;
    w.set_config(cfg).unwrap();
    for k in 0..3 {
        let mut n = DVec3::ZERO;
        n[k] = 1.0;
        w.add_wall(Wall::plane(-n * half, n, 0)).unwrap();
        w.add_wall(Wall::plane(n * half, -n, 0)).unwrap();
    }
    let c = asymmetric_clump();
    let mut rng = SplitMix64::new(seed);
    let mut u = || rng.uniform() - 0.5;
    for ix in 0..3 {
        for iy in 0..3 {
            for iz in 0..3 {
                let p = DVec3::new(ix as f64, iy as f64, iz as f64) * 0.012 - DVec3::splat(0.012);
                let mut d = BodyDesc::at_rest(c.view(), p);
                d.orientation = DQuat::from_euler(
                    chufa_core::glam::EulerRot::XYZ,
                    u() * 6.0,
                    u() * 6.0,
                    u() * 6.0,
                );
                d.velocity = DVec3::new(u(), u(), u()) * 2.0;
                d.angular_velocity = DVec3::new(u(), u(), u()) * 200.0;
                w.add_body(d, &c.spheres).unwrap();
            }
        }
    }
    w
}

#[test]
fn elastic_gas_of_clumps_conserves_energy() {
    // e = 1, μ = 0: Hertz is conservative and velocity Verlet symplectic, so energy shows no drift;
    // dt is about 1/60 of a contact. 0.1 % over 1e5 steps is the bound. Energy is compared
    // when no contact is open (no stored elastic energy).
    let mut s = storage(27, 27 * 5);
    let mut w = gas(&mut s, 1.0, 0.0, 7, 5e-4);
    let e0 = w.kinetic_energy();
    let model = HertzMindlin;
    let mut collisions = 0u64;
    for _ in 0..100_000 {
        w.step(&model, &mut ()).unwrap();
        collisions += (w.stats().contacts + w.stats().wall_contacts) as u64;
    }
    while w.stats().contacts + w.stats().wall_contacts > 0 {
        w.step(&model, &mut ()).unwrap();
    }
    let drift = (w.kinetic_energy() - e0).abs() / e0;
    assert!(
        collisions > 10_000,
        "the gas must collide: {collisions} contact-steps"
    );
    assert!(drift < 1e-3, "energy drift {drift}");
}

#[test]
fn identical_runs_are_bit_identical_and_independent_of_list_rebuilds() {
    // Same inputs → same bits. And a different Verlet skin (so the pair list is rebuilt at other
    // times and lists other near misses) must not change a bit either: forces are summed in a
    // canonical order over the *active* contacts only.
    let run = |skin: f64| {
        let mut s = storage(27, 27 * 5);
        let mut w = gas(&mut s, 0.5, 0.5, 11, skin);
        let model = (HertzMindlin, ConstantTorque);
        for _ in 0..30_000 {
            w.step(&model, &mut ()).unwrap();
        }
        (w.bodies().to_vec(), w.stats().rebuilds)
    };
    let (a, ra) = run(5e-4);
    let (b, _) = run(5e-4);
    let (c, rc) = run(2e-3);
    assert_eq!(a, b);
    assert_ne!(ra, rc, "the skins must give different rebuild schedules");
    for (x, y) in a.iter().zip(&c) {
        assert_eq!(
            x.position.to_array().map(f64::to_bits),
            y.position.to_array().map(f64::to_bits)
        );
        assert_eq!(
            x.angular_momentum.to_array().map(f64::to_bits),
            y.angular_momentum.to_array().map(f64::to_bits)
        );
    }
}
