//! Verification 1–3: head-on and oblique impacts against closed forms.

use chufa_contact::{ConstantTorque, HertzMindlin, PaperModel};
use chufa_core::glam::DVec3;
use chufa_core::timestep::hertz_impact;
use chufa_core::{BodyDesc, Clump, ContactModel, Wall, World};
use chufa_tests::{one_material, storage, world};

const R: f64 = 0.004;
const RHO: f64 = 1340.0;

fn ball() -> Clump {
    Clump::sphere(R, RHO, 0)
}

/// Run until the contact has opened and report the body velocities.
fn run_until_separated<M: ContactModel>(w: &mut World<'_>, m: &M, max: usize) {
    let mut touched = false;
    for _ in 0..max {
        w.step(m, &mut ()).unwrap();
        let c = w.stats().contacts + w.stats().wall_contacts;
        if c > 0 {
            touched = true;
        } else if touched {
            return;
        }
    }
    panic!("contact did not end within {max} steps (touched: {touched})");
}

/// Contact duration of the seed sphere at 1 m/s against a plane of the same material, for dt.
fn plane_duration() -> f64 {
    let t = one_material(0.5, 0.0, 0.0);
    let e_star = t.pair(0, 0).e_star;
    let m = ball().mass;
    hertz_impact(m, R, e_star, 1.0).duration
}

#[test]
fn restitution_sphere_on_plane_matches_input() {
    // The paper's measured seed restitutions. 1 %: the bound; the EDEM dashpot gives the
    // input e exactly in the continuum limit, so what remains is the time discretisation
    // (dt = t_c/200, error ~1e-4).
    for e in [0.28, 0.45, 0.75] {
        let mut s = storage(1, 1);
        let dt = plane_duration() / 200.0;
        let mut w = world(&mut s, one_material(e, 0.5, 0.0), dt, 0.05);
        let b = ball();
        let mut d = BodyDesc::at_rest(b.view(), DVec3::new(0.0, 0.0, R + 1e-5));
        d.velocity = DVec3::new(0.0, 0.0, -1.0);
        w.add_body(d, &b.spheres).unwrap();
        w.add_wall(Wall::plane(DVec3::ZERO, DVec3::Z, 0)).unwrap();
        run_until_separated(&mut w, &HertzMindlin, 100_000);
        let got = w.bodies()[0].velocity.z / 1.0;
        assert!((got - e).abs() < 0.01 * e, "e = {e}: rebound {got}");
    }
}

#[test]
fn restitution_sphere_on_sphere_matches_input() {
    // Same bound and reason as above; equal spheres approach at 1 m/s relative speed.
    for e in [0.28, 0.45, 0.75] {
        let mut s = storage(2, 2);
        let dt = plane_duration() / 200.0;
        let mut w = world(&mut s, one_material(e, 0.5, 0.0), dt, 0.05);
        let b = ball();
        for (x, v) in [(-R - 1e-5, 0.5), (R + 1e-5, -0.5)] {
            let mut d = BodyDesc::at_rest(b.view(), DVec3::new(x, 0.0, 0.0));
            d.velocity = DVec3::new(v, 0.0, 0.0);
            w.add_body(d, &b.spheres).unwrap();
        }
        run_until_separated(&mut w, &PaperModel::default(), 100_000);
        let got = (w.bodies()[1].velocity.x - w.bodies()[0].velocity.x) / 1.0;
        assert!((got - e).abs() < 0.01 * e, "e = {e}: rebound {got}");
        // Momentum: exactly antisymmetric forces.
        let p = w.bodies()[0].velocity.x + w.bodies()[1].velocity.x;
        assert!(p.abs() < 1e-12, "momentum {p}");
    }
}

#[test]
fn hertz_peak_force_and_duration() {
    // Elastic (e = 1) impact against the analytic Hertz solution. 2 %: the bound; peak
    // force is sampled every step (dt = t_c/400: sampling error < 0.01 %), duration is counted in
    // whole steps (quantisation 0.25 %).
    for v in [0.5, 2.0] {
        let mut s = storage(1, 1);
        let tc0 = plane_duration();
        let dt = tc0 / 400.0;
        let t = one_material(1.0, 0.0, 0.0);
        let e_star = t.pair(0, 0).e_star;
        let mut w = world(&mut s, t, dt, 0.05);
        let b = ball();
        let mut d = BodyDesc::at_rest(b.view(), DVec3::new(0.0, 0.0, R));
        d.velocity = DVec3::new(0.0, 0.0, -v);
        w.add_body(d, &b.spheres).unwrap();
        w.add_wall(Wall::plane(DVec3::ZERO, DVec3::Z, 0)).unwrap();
        let exact = hertz_impact(b.mass, R, e_star, v);
        let (mut peak, mut steps, mut touched) = (0.0f64, 0usize, false);
        for _ in 0..100_000 {
            w.step(&HertzMindlin, &mut ()).unwrap();
            if w.stats().wall_contacts > 0 {
                touched = true;
                steps += 1;
                peak = peak.max(w.walls()[0].force.length());
            } else if touched {
                break;
            }
        }
        let dur = steps as f64 * dt;
        assert!(
            (peak - exact.peak_force).abs() < 0.02 * exact.peak_force,
            "v={v}: peak {peak} vs {}",
            exact.peak_force
        );
        assert!(
            (dur - exact.duration).abs() < 0.02 * exact.duration,
            "v={v}: duration {dur} vs {}",
            exact.duration
        );
        assert!(
            (w.bodies()[0].velocity.z - v).abs() < 1e-3 * v,
            "elastic rebound"
        );
    }
}

#[test]
fn oblique_impact_sliding_regime() {
    // Chung & Ooi (2011) test 4 style: a sphere hits a plane at angle θ from the normal with
    // speed 1 m/s. In gross sliding the tangential impulse is μ(1+e) m vn, so
    //   vt' = vt − μ(1+e) vn,  ω' = 5 μ (1+e) vn / (2R)   (solid sphere, I = 2/5 m R²).
    // Sliding holds throughout when tan θ > 7/2 μ(1+e) (Maw, Barber & Fawcett). 3 %: the issue's
    // bound; the Mindlin spring's initial stick phase is a few steps long, the rest is exact.
    let (e, mu) = (0.45, 0.3);
    for deg in [60.0f64, 70.0, 80.0] {
        let th = deg.to_radians();
        let (vn, vt) = (th.cos(), th.sin());
        assert!(
            vt / vn > 3.5 * mu * (1.0 + e),
            "case must be in the sliding regime"
        );
        let mut s = storage(1, 1);
        let dt = plane_duration() / 400.0;
        let mut w = world(&mut s, one_material(e, mu, 0.0), dt, 0.05);
        let b = ball();
        let mut d = BodyDesc::at_rest(b.view(), DVec3::new(0.0, 0.0, R + 1e-6));
        d.velocity = DVec3::new(vt, 0.0, -vn);
        w.add_body(d, &b.spheres).unwrap();
        w.add_wall(Wall::plane(DVec3::ZERO, DVec3::Z, 0)).unwrap();
        run_until_separated(&mut w, &(HertzMindlin, ConstantTorque), 100_000);
        let body = w.bodies()[0];
        let vt_exp = vt - mu * (1.0 + e) * vn;
        let w_exp = 2.5 * mu * (1.0 + e) * vn / R;
        assert!(
            (body.velocity.x - vt_exp).abs() < 0.03 * vt_exp,
            "{deg}°: vt' {} vs {vt_exp}",
            body.velocity.x
        );
        // Sliding in +x on a plane below spins the ball about +y.
        assert!(
            (body.angular_velocity.y - w_exp).abs() < 0.03 * w_exp,
            "{deg}°: ω' {} vs {w_exp}",
            body.angular_velocity.y
        );
        assert!(
            (body.velocity.z - e * vn).abs() < 0.01 * e * vn,
            "{deg}°: normal rebound"
        );
    }
}
