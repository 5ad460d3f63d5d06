//! Effect plugins against closed forms.

use chufa::HeapStorage;
use chufa_contact::{
    ConstantAdhesion, ConstantTorque, Epsd, EpsdRolling, HertzMindlin, Jkr, LinearCohesion,
    LiquidBridge,
};
use chufa_core::glam::DVec3;
use chufa_core::{BodyDesc, Clump, ContactModel, MaterialTable, Wall, World};
use chufa_tests::{one_material, storage, world};

const R: f64 = 0.004;
const RHO: f64 = 1340.0;
const G: f64 = 9.81;

/// A seed-material ball of radius R with its centre at height `z`, moving at `v` and spinning
/// at `omega`, above the plane z = 0, with gravity `g` down.
fn ball_on_plane<'s>(
    s: &'s mut HeapStorage,
    table: MaterialTable,
    dt: f64,
    g: f64,
    z: f64,
    v: DVec3,
    omega: DVec3,
) -> World<'s> {
    let ball: Clump = Clump::sphere(R, RHO, 0);
    let mut w = world(s, table, dt, 0.05);
    let mut cfg = *w.config();
    cfg.gravity = DVec3::new(0.0, 0.0, -g);
    w.set_config(cfg).unwrap();
    w.add_wall(Wall::plane(DVec3::ZERO, DVec3::Z, 0)).unwrap();
    let mut d = BodyDesc::at_rest(ball.view(), DVec3::new(0.0, 0.0, z));
    d.velocity = v;
    d.angular_velocity = omega;
    w.add_body(d, &ball.spheres).unwrap();
    w
}

/// Let a seed-material ball settle on a plane of the same material under gravity with `model`;
/// its overlap at rest, m. The dashpot (e = 0.5) damps the residual motion to below 1e-6 of the
/// overlap within the 0.2 s.
fn resting_overlap<M: ContactModel>(model: &M) -> f64 {
    let mut s = storage(1, 1);
    let table = one_material(0.5, 0.5, 0.0);
    let mut w = ball_on_plane(&mut s, table, 2e-6, G, R, DVec3::ZERO, DVec3::ZERO);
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

#[test]
fn liquid_bridge_sphere_rests_at_the_closed_form_overlap() {
    // A bridge to a wall pulls 2π (2R) γ cos θ at contact (Willett's force at the Derjaguin
    // radius 2R* = 2R), whatever the overlap: 4/3 E* √R δ^{3/2} = m g + 4π R γ. 0.1 % as for
    // the other effects.
    let v = 5e-12;
    let bridge = LiquidBridge::water(0.0, v);
    let f0 = 4.0 * std::f64::consts::PI * R * bridge.surface_tension_n_m;
    assert_eq!(bridge.force_n(v, 2.0 * R, 0.0), f0);
    // Willett's decay by hand: at Ŝ = 1 (a gap of 2 √(V/R)) the denominator is 1 + 2.1 + 10;
    // rupture at V^(1/3) = 171 µm (θ = 0).
    let gap = 2.0 * (v / (2.0 * R)).sqrt();
    assert!((bridge.force_n(v, 2.0 * R, gap) - f0 / 13.1).abs() < 1e-12 * f0);
    assert!((bridge.rupture_gap_m(v) - 1.7099759466766978e-4).abs() < 1e-15);
    let (e_star, mg) = e_star_and_weight();
    let want = (3.0 * (mg + f0) / (4.0 * e_star * R.sqrt())).powf(2.0 / 3.0);
    let overlap = resting_overlap(&(HertzMindlin, bridge));
    assert!(
        (overlap - want).abs() < 1e-3 * want,
        "overlap {overlap}, closed form {want}"
    );
    // The bridge is as strong as the weight here (3.7 against 3.5 mN), so the check has teeth.
    assert!(f0 > mg, "{f0} vs {mg}");
}

/// A ball leaving a wall it touches at `v0` (no gravity, so only the bridge acts: Hertz does not
/// at positive gaps); its speed once the gap has passed rupture, or None if it came back.
fn leave_wall(bridge: &LiquidBridge, v0: f64) -> Option<f64> {
    let mut s = storage(1, 1);
    let table = one_material(0.5, 0.5, 0.0);
    let up = DVec3::new(0.0, 0.0, v0);
    let mut w = ball_on_plane(&mut s, table, 1e-7, 0.0, R, up, DVec3::ZERO);
    let model = (HertzMindlin, *bridge);
    let sc = bridge.rupture_gap_m(bridge.wall_volume_m3);
    for _ in 0..2_000_000 {
        w.step(&model, &mut ()).unwrap();
        let b = w.bodies()[0];
        if b.position.z - R > 1.5 * sc {
            return Some(b.velocity.z);
        }
        if b.velocity.z < 0.0 {
            return None;
        }
    }
    panic!("neither left nor came back");
}

#[test]
fn bridges_from_moisture_hold_the_surface_water_and_no_more() {
    use chufa_contact::bridge::{BRIDGES_PER_SEED, WATER_DENSITY_KG_M3, volume_from_moisture_m3};
    // Jinong 1 (Table 1: 427 g per thousand seeds, 28.8 % moisture) with a thousandth of its
    // water on the skin: 2 × 0.001 × 0.288 × 4.27e-4 kg / (998.2 kg/m³ × 6) = 41.066 nL
    // (to the 6 digits written).
    let v = volume_from_moisture_m3(4.27e-4, 28.8, 1e-3);
    assert!((v - 4.10659e-11).abs() < 1e-16, "{v}");
    // Conservation: N seeds hold N Z / 2 bridges (each shared by two), and together they hold
    // exactly the seeds' surface water, at any moisture; rounding only (1e-12 relative).
    for (mass, mc, f) in [
        (4.27e-4, 28.8, 1e-3),
        (8.09e-4, 35.8, 0.02),
        (4.06e-4, 0.0, 0.5),
    ] {
        let n = 1000.0;
        let held = n * BRIDGES_PER_SEED / 2.0 * volume_from_moisture_m3(mass, mc, f);
        let surface = n * f * mc / 100.0 * mass / WATER_DENSITY_KG_M3;
        assert!(
            (held - surface).abs() <= 1e-12 * surface.max(1e-30),
            "{held} {surface}"
        );
    }
    // Twice the moisture, twice the bridge: the reach a diagnosis fits grows with it.
    let wet = volume_from_moisture_m3(4.27e-4, 57.6, 1e-3);
    assert!((wet / v - 2.0).abs() < 1e-12);
}

#[test]
fn liquid_bridge_takes_its_rupture_energy_from_a_ball_that_leaves_and_holds_a_slower_one() {
    // The work to break the bridge is W = ∫₀^Sc F(s) ds (Simpson, 20 000 intervals: exact far
    // below the bound). A ball leaving at v0 above √(2W/m) keeps √(v0² − 2W/m); below, it comes
    // back. Bound 0.1 % on the final speed (measured 7e-5): the time step (1e-7 s) resolves the
    // 171 µm range in some 180 000 steps; what is left is the jump at rupture (F(Sc) = F0/125).
    let v = 5e-12;
    let bridge = LiquidBridge::water(0.0, v);
    let sc = bridge.rupture_gap_m(v);
    let n = 20_000;
    let h = sc / n as f64;
    let f = |x: f64| bridge.force_n(v, 2.0 * R, x.min(sc * (1.0 - 1e-12)));
    let mut work = f(0.0) + f(sc);
    for k in 1..n {
        work += if k % 2 == 1 { 4.0 } else { 2.0 } * f(k as f64 * h);
    }
    work *= h / 3.0;
    let m = Clump::<1>::sphere(R, RHO, 0).mass;
    let vc = (2.0 * work / m).sqrt();
    let v0 = 1.2 * vc;
    let want = (v0 * v0 - vc * vc).sqrt();
    let got = leave_wall(&bridge, v0).expect("the ball must leave");
    assert!(
        (got - want).abs() < 1e-3 * want,
        "left at {got}, closed form {want}"
    );
    assert!(
        leave_wall(&bridge, 0.9 * vc).is_none(),
        "a slower ball is held"
    );
    // Without the bridge it leaves at v0 exactly (nothing acts at a positive gap).
    let off = leave_wall(&LiquidBridge::water(0.0, 0.0), v0).unwrap();
    assert_eq!(off, v0);
}

/// JKR's force and overlap as functions of x = √a for surface energy `gamma` on the plane
/// (R* = R), written out here apart from the plugin: (F(x), δ(x), dδ/dx).
fn jkr_curve(gamma: f64, e_star: f64) -> impl Fn(f64) -> (f64, f64, f64) {
    let pi = std::f64::consts::PI;
    let c = 2.0 * (pi * gamma / e_star).sqrt();
    move |x: f64| {
        let x3 = x.powi(3);
        (
            4.0 * e_star * x3 * x3 / (3.0 * R) - 4.0 * (pi * gamma * e_star).sqrt() * x3,
            x3 * x / R - c * x,
            4.0 * x3 / R - c,
        )
    }
}

#[test]
fn jkr_sphere_rests_at_the_closed_form_overlap() {
    // At rest the JKR force carries the weight: 4E*a³/(3R) − 4√(πγE*) a^{3/2} = m g, with
    // δ = a²/R − 2√(πγa/E*). Solved by bisection in x = √a above the force minimum; 0.1 % as
    // for the other effects.
    let gamma = 20.0;
    let (e_star, mg) = e_star_and_weight();
    let curve = jkr_curve(gamma, e_star);
    let x_min = (9.0 * std::f64::consts::PI * gamma * R * R / (4.0 * e_star)).powf(1.0 / 6.0);
    let (mut lo, mut hi) = (x_min, (0.5 * R).sqrt());
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if curve(mid).0 < mg {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let want = curve(0.5 * (lo + hi)).1;
    let model = (Jkr::new(0.0, gamma, R, e_star), HertzMindlin);
    let overlap = resting_overlap(&model);
    assert!(
        (overlap - want).abs() < 1e-3 * want,
        "overlap {overlap}, closed form {want}"
    );
    // The adhesion dominates the weight, and the overlap differs from Hertz's under the weight
    // alone by a large factor, so the check has teeth.
    assert!(Jkr::pull_off_force_n(gamma, R) > 100.0 * mg);
    let hertz = (3.0 * mg / (4.0 * e_star * R.sqrt())).powf(2.0 / 3.0);
    assert!(want > 3.0 * hertz, "{want} vs {hertz}");
}

/// A ball of the seed material without damping (e = 1) or gravity, its centre at `gap` above
/// touching the plane (negative: overlapping), moving up at `vz`, under JKR of surface energy
/// `gamma`: its upward speed once it is 1.5 break gaps clear, or None if it turned back while
/// in reach. Checks on the way that nothing acts before the first touch.
fn jkr_ball(gamma: f64, gap: f64, vz: f64) -> Option<f64> {
    let mut s = storage(1, 1);
    let table = one_material(1.0, 0.5, 0.0);
    let e_star = table.pair(0, 0).e_star;
    let model = (Jkr::new(0.0, gamma, R, e_star), HertzMindlin);
    let clear = 1.5 * Jkr::break_gap_m(gamma, R, e_star);
    let v = DVec3::new(0.0, 0.0, vz);
    let mut w = ball_on_plane(&mut s, table, 1e-8, 0.0, R + gap, v, DVec3::ZERO);
    let mut touched = gap <= 0.0;
    let mut went_up = vz > 0.0;
    for _ in 0..2_000_000 {
        w.step(&model, &mut ()).unwrap();
        let b = w.bodies()[0];
        let g = b.position.z - R;
        touched |= g <= 0.0;
        if !touched {
            assert_eq!(b.velocity.z, vz, "a force before touching, at gap {g}");
        }
        went_up |= b.velocity.z > 0.0;
        if g > clear && b.velocity.z > 0.0 {
            return Some(b.velocity.z);
        }
        if went_up && b.velocity.z < 0.0 {
            return None;
        }
    }
    panic!("neither left nor came back");
}

#[test]
fn jkr_takes_its_separation_energy_and_its_hysteresis_loop_from_a_ball() {
    // Without damping, JKR is conservative along its curve; what a ball loses is the work
    // against the tension beyond the point it started from. From the zero-load overlap
    // (F = 0, x0³ = 3R√(πγ/E*)) out to the break gap: W = ∫ −F dδ over x0 → x_c; on an impact
    // from a gap (no force on the way in), the loop between touching (x = (cR)^{1/3}) and the
    // break. Both by Simpson in x (20 000 intervals, exact far below the bound). Bound 0.1 %
    // on the final speed (measured 1e-5 and 4e-5): the ball's last step before the break is
    // v dt ≈ 1e-8 m, 5e-4 of the 21 µm break gap, where the force jumps from −5/9 F_c to 0.
    let gamma = 100.0;
    let (e_star, _) = e_star_and_weight();
    let curve = jkr_curve(gamma, e_star);
    let pi = std::f64::consts::PI;
    let c = 2.0 * (pi * gamma / e_star).sqrt();
    let xc = (0.25 * c * R).cbrt();
    let work = |from: f64| {
        let n = 20_000;
        let h = (from - xc) / n as f64;
        let f = |x: f64| {
            let (force, _, slope) = curve(x);
            -force * slope
        };
        let mut s = f(xc) + f(from);
        for k in 1..n {
            s += if k % 2 == 1 { 4.0 } else { 2.0 } * f(xc + k as f64 * h);
        }
        s * h / 3.0
    };
    let m = Clump::<1>::sphere(R, RHO, 0).mass;
    // Leaving from rest at zero load.
    let x0 = (3.0 * R * (pi * gamma / e_star).sqrt()).cbrt();
    assert!(curve(x0).0.abs() < 1e-9 * Jkr::pull_off_force_n(gamma, R));
    let vc = (2.0 * work(x0) / m).sqrt();
    let v0 = 1.2 * vc;
    let want = (v0 * v0 - vc * vc).sqrt();
    let got = jkr_ball(gamma, -curve(x0).1, v0).expect("the ball must leave");
    assert!(
        (got - want).abs() < 1e-3 * want,
        "left at {got}, closed form {want}"
    );
    assert!(
        jkr_ball(gamma, -curve(x0).1, 0.9 * vc).is_none(),
        "a slower ball is held"
    );
    // An impact from half the break gap away: the ball comes in at v_in and leaves with
    // √(v_in² − 2 W_loop / m).
    let loop_v = (2.0 * work((c * R).cbrt()) / m).sqrt();
    let v_in = 1.5 * loop_v;
    let gap = 0.5 * Jkr::break_gap_m(gamma, R, e_star);
    let want = (v_in * v_in - loop_v * loop_v).sqrt();
    let got = jkr_ball(gamma, gap, -v_in).expect("the ball must rebound");
    assert!(
        (got - want).abs() < 1e-3 * want,
        "rebound at {got}, closed form {want}"
    );
    // The loop is a real loss: the rebound is well below the e = 1 impact's v_in.
    assert!(got < 0.8 * v_in, "{got} vs {v_in}");
}

/// A ball rolling on a plane at 0.2 m/s for 0.1 s under `model` with the table's rolling
/// friction `mu_r`; its final velocity and spin.
fn roll<M: ContactModel>(mu_r: f64, model: &M) -> (DVec3, DVec3) {
    let mut s = storage(1, 1);
    let table = one_material(0.3, 0.5, mu_r);
    let (v, omega) = (DVec3::new(0.2, 0.0, 0.0), DVec3::new(0.0, 0.2 / R, 0.0));
    let mut w = ball_on_plane(&mut s, table, 5e-6, G, R - 1e-7, v, omega);
    for _ in 0..20_000 {
        w.step(model, &mut ()).unwrap();
    }
    (w.bodies()[0].velocity, w.bodies()[0].angular_velocity)
}

#[test]
fn epsd_rolling_effect_is_the_epsd_model_at_its_own_friction() {
    // Beside a table μr of 0, the effect at μr = 0.05 is EPSD at 0.05 step for step (the same
    // bits), so the EPSD verification (walls.rs: 5/7 μr g within 2 %) holds for it; at 0 it
    // does nothing.
    let effect = EpsdRolling {
        particle_friction: 0.0,
        wall_friction: 0.05,
        model: Epsd::default(),
    };
    let a = roll(0.0, &(HertzMindlin, effect));
    let b = roll(0.05, &(HertzMindlin, Epsd::default()));
    assert_eq!(a, b);
    // It did decelerate the ball (0.1 s at 5/7 μr g = 0.35 m/s²: 0.2 → 0.165 m/s).
    assert!(a.0.x < 0.18, "{:?}", a.0);
    let c = roll(0.0, &(HertzMindlin, EpsdRolling::default()));
    assert!(c.0.x > 0.199, "{:?}", c.0);
}

/// A constant couple on every body (added after the contact forces).
struct Couple(DVec3);

impl chufa_core::Hooks for Couple {
    fn after_forces(&mut self, ctx: &mut chufa_core::HookContext<'_>) {
        for b in ctx.bodies.iter_mut() {
            b.torque += self.0;
        }
    }
}

/// A ball resting on a frictionless plane (μs = 0: no tangential force, only the rolling couple
/// acts on its spin) under a couple T about y; its spin after `steps`, rad/s, and I.
fn spin_under_couple(t: f64, dt: f64, steps: usize) -> (f64, f64) {
    let (e_star, mg) = e_star_and_weight();
    let rest = (3.0 * mg / (4.0 * e_star * R.sqrt())).powf(2.0 / 3.0);
    let mut s = storage(1, 1);
    let mut w = ball_on_plane(
        &mut s,
        one_material(0.5, 0.0, 0.1),
        dt,
        G,
        R - rest,
        DVec3::ZERO,
        DVec3::ZERO,
    );
    let model = (HertzMindlin, ConstantTorque);
    let mut hook = Couple(DVec3::new(0.0, t, 0.0));
    for _ in 0..steps {
        w.step(&model, &mut hook).unwrap();
    }
    let b = &w.bodies()[0];
    (b.angular_velocity.y, 0.4 * b.mass * R * R)
}

#[test]
fn capped_constant_torque_creeps_at_t_dt_over_i_under_a_held_couple() {
    // The fault behind direct shear's rolling creep number: the stop cap (couple at most
    // I|ω|/dt) lets a couple T below the limit μr R m g turn the ball steadily at the fixed
    // point ω = T dt / I of the kick–drift–kick step (both half-kicks balance there), instead of
    // holding it. Exact at the fixed point; the bound 1e-6 leaves room for the settling
    // transient of the Hertz contact (the ball starts at its Hertz resting overlap).
    let (_, mg) = e_star_and_weight();
    let limit = 0.1 * R * mg;
    let t = 0.5 * limit;
    for dt in [1e-6, 4e-6] {
        let (omega, inertia) = spin_under_couple(t, dt, 20_000);
        let want = t * dt / inertia;
        assert!(
            (omega / want - 1.0).abs() < 1e-6,
            "dt {dt}: ω = {omega}, T dt / I = {want}"
        );
    }
    // Above the limit the couple wins: ω̇ = (T − μr R Fn)/I, Fn = m g at rest (the weight; the
    // normal force rattles by far less than 1e-3 of it once settled).
    let (dt, steps) = (1e-6, 20_000);
    let t = 2.0 * limit;
    let (omega, inertia) = spin_under_couple(t, dt, steps);
    let want = (t - limit) / inertia * dt * steps as f64;
    assert!(
        (omega / want - 1.0).abs() < 1e-3,
        "ω = {omega}, want {want}"
    );
}
