//! Walls and the elastic–plastic rolling model against closed forms: a ball resting on a finite
//! rectangle carries m g, a ball off its edge falls past, a cylinder wall returns a radial impact
//! with the input restitution, a moving plane launches a ball at (1 + e) v, and EPSD rolling
//! resistance decelerates a rolling ball at 5/7 μr g once fully mobilised.

use chufa_contact::{Epsd, HertzMindlin};
use chufa_core::glam::DVec3;
use chufa_core::{BodyDesc, Clump, Wall, WallShape, World};
use chufa_tests::{one_material, storage, world};

const R: f64 = 0.004;

fn ball() -> Clump {
    Clump::sphere(R, 1340.0, 0)
}

fn with_gravity(w: &mut World<'_>) {
    let mut c = *w.config();
    c.gravity = DVec3::new(0.0, 0.0, -9.81);
    w.set_config(c).unwrap();
}

#[test]
fn ball_resting_on_a_rectangle_carries_its_weight() {
    // After the bounces die out (e = 0.3, 0.2 s) the wall force equals m g; 1e-6 relative: the
    // residual vibration is damped to far below that.
    let mut s = storage(1, 1);
    let mut w = world(&mut s, one_material(0.3, 0.5, 0.0), 5e-6, 0.1);
    with_gravity(&mut w);
    let rect = WallShape::Rectangle {
        center: DVec3::ZERO,
        normal: DVec3::Z,
        u: DVec3::X,
        half_extents: [0.01, 0.02],
    };
    w.add_wall(Wall::new(rect, 0)).unwrap();
    let b = ball();
    w.add_body(
        BodyDesc::at_rest(b.view(), DVec3::new(0.003, -0.01, R + 1e-4)),
        &b.spheres,
    )
    .unwrap();
    for _ in 0..40_000 {
        w.step(&HertzMindlin, &mut ()).unwrap();
    }
    let weight = b.mass * 9.81;
    let fz = -w.walls()[0].force.z;
    assert!(
        (fz - weight).abs() < 1e-6 * weight,
        "wall force {fz} vs weight {weight}"
    );
    assert!(w.walls()[0].force.x.abs() < 1e-9 && w.walls()[0].force.y.abs() < 1e-9);
}

#[test]
fn ball_beside_a_rectangle_falls_past_and_a_ball_on_its_edge_is_pushed_outwards() {
    let mut s = storage(2, 2);
    let mut w = world(&mut s, one_material(0.5, 0.0, 0.0), 5e-6, 0.1);
    with_gravity(&mut w);
    let rect = WallShape::Rectangle {
        center: DVec3::ZERO,
        normal: DVec3::Z,
        u: DVec3::X,
        half_extents: [0.01, 0.01],
    };
    w.add_wall(Wall::new(rect, 0)).unwrap();
    let b = ball();
    // Entirely beside the rectangle: never touches.
    w.add_body(
        BodyDesc::at_rest(b.view(), DVec3::new(-0.02, 0.0, 0.005)),
        &b.spheres,
    )
    .unwrap();
    // Centre beyond the edge x = 0.01 by R/2, below the edge's height by nothing: the contact is
    // with the edge, whose normal points from the edge to the centre (outwards and up).
    w.add_body(
        BodyDesc::at_rest(
            b.view(),
            DVec3::new(0.01 + 0.5 * R, 0.0, 0.5 * R * 3f64.sqrt() + 1e-5),
        ),
        &b.spheres,
    )
    .unwrap();
    for _ in 0..4_000 {
        w.step(&HertzMindlin, &mut ()).unwrap();
    }
    let free = w.bodies()[0];
    let t = w.time();
    assert!(
        (free.position.z - (0.005 - 0.5 * 9.81 * t * t)).abs() < 1e-9,
        "free fall past the wall"
    );
    let edge = w.bodies()[1];
    assert!(
        edge.velocity.x > 0.0,
        "pushed outwards by the edge: vx = {}",
        edge.velocity.x
    );
}

#[test]
fn cylinder_wall_returns_a_radial_impact_with_the_input_restitution() {
    // A ball inside a vertical cylinder of radius 30 mm moves radially outwards at 1 m/s; it
    // returns at e (1 % as for planes; the wall is treated as flat, R* = r, and the curvature
    // 30 mm vs 4 mm changes the Hertz stiffness, not the restitution).
    for e in [0.28, 0.75] {
        let mut s = storage(1, 1);
        let mut w = world(&mut s, one_material(e, 0.5, 0.0), 1e-6, 0.05);
        let cyl = WallShape::Cylinder {
            center: DVec3::ZERO,
            axis: DVec3::Z,
            radius: 0.03,
            half_length: 0.02,
        };
        w.add_wall(Wall::new(cyl, 0)).unwrap();
        let b = ball();
        let mut d = BodyDesc::at_rest(b.view(), DVec3::new(0.03 - R - 1e-5, 0.0, 0.0));
        d.velocity = DVec3::new(1.0, 0.0, 0.0);
        w.add_body(d, &b.spheres).unwrap();
        let mut touched = false;
        for _ in 0..200_000 {
            w.step(&HertzMindlin, &mut ()).unwrap();
            let c = w.stats().wall_contacts > 0;
            if c {
                touched = true;
            } else if touched {
                break;
            }
        }
        let v = w.bodies()[0].velocity;
        assert!((v.x + e).abs() < 0.01 * e, "e = {e}: returned at {}", v.x);
        assert!(v.y.abs() < 1e-9 && v.z.abs() < 1e-9);
    }
}

#[test]
fn moving_plane_launches_a_ball_at_one_plus_e_times_its_speed() {
    // Infinite wall mass: in the wall's frame the ball arrives at −v and leaves at e v, so in
    // the lab it leaves at (1 + e) v. 1 % as for the other impacts.
    let (e, v) = (0.45, 0.5);
    let mut s = storage(1, 1);
    let mut w = world(&mut s, one_material(e, 0.5, 0.0), 1e-6, 0.05);
    let mut plane = Wall::plane(DVec3::new(0.0, 0.0, -R - 1e-5), DVec3::Z, 0);
    plane.velocity = DVec3::new(0.0, 0.0, v);
    w.add_wall(plane).unwrap();
    let b = ball();
    w.add_body(BodyDesc::at_rest(b.view(), DVec3::ZERO), &b.spheres)
        .unwrap();
    let mut touched = false;
    for _ in 0..200_000 {
        w.step(&HertzMindlin, &mut ()).unwrap();
        if w.stats().wall_contacts > 0 {
            touched = true;
        } else if touched {
            break;
        }
    }
    let got = w.bodies()[0].velocity.z;
    assert!(
        (got - (1.0 + e) * v).abs() < 0.01 * (1.0 + e) * v,
        "launched at {got}"
    );
}

#[test]
fn epsd_rolling_resistance_decelerates_at_the_mobilised_limit_and_holds_at_rest() {
    // Ai et al. (2011) type C on a plane (R* = R for a wall): rolling, the spring is fully
    // mobilised and the moment is μr R |Fn|, the same limit as the constant torque, so the ball
    // decelerates at 5/7 μr g (2 %, as for the constant torque). At rest the spring holds: the
    // ball ends without rolling (|ω| < 1e-3 rad/s and v < 1e-5 m/s).
    let (mu_r, v0) = (0.05, 0.2);
    let mut s = storage(1, 1);
    let mut w = world(&mut s, one_material(0.3, 0.5, mu_r), 5e-6, 0.5);
    with_gravity(&mut w);
    w.add_wall(Wall::plane(DVec3::ZERO, DVec3::Z, 0)).unwrap();
    let b = ball();
    let mut d = BodyDesc::at_rest(b.view(), DVec3::new(0.0, 0.0, R - 1e-7));
    d.velocity = DVec3::new(v0, 0.0, 0.0);
    d.angular_velocity = DVec3::new(0.0, v0 / R, 0.0);
    w.add_body(d, &b.spheres).unwrap();
    let model = (HertzMindlin, Epsd::default());
    let exact = 5.0 / 7.0 * mu_r * 9.81;
    let t_stop = v0 / exact;
    let mut samples = vec![];
    let steps = ((t_stop + 0.3) / 5e-6) as usize;
    for k in 0..steps {
        w.step(&model, &mut ()).unwrap();
        if k % 10_000 == 0 {
            samples.push((w.time(), w.bodies()[0].velocity.x));
        }
    }
    let a = chufa_tests::deceleration(&samples, 0.05, 0.8 * t_stop);
    assert!(
        (a - exact).abs() < 0.02 * exact,
        "deceleration {a} vs {exact}"
    );
    let end = w.bodies()[0];
    assert!(
        end.velocity.length() < 1e-5,
        "v = {}",
        end.velocity.length()
    );
    assert!(
        end.angular_velocity.length() < 1e-3,
        "ω = {}",
        end.angular_velocity.length()
    );
}

#[test]
fn a_ball_entering_a_cylinder_through_its_open_end_is_seen_whatever_the_skin() {
    // A ball falls into a vertical cylinder close to its wall, already touching it as it enters.
    // The contact must not wait for a pair-list rebuild: two skins give the same bits. A second
    // ball outside the cylinder, beyond its radius from the wall, is never touched.
    let run = |skin: f64| {
        let mut s = storage(2, 2);
        let mut w = world(&mut s, one_material(0.45, 0.5, 0.0), 5e-6, 0.05);
        let mut c = *w.config();
        c.skin = skin;
        c.gravity = DVec3::new(0.0, 0.0, -9.81);
        w.set_config(c).unwrap();
        let cyl = WallShape::Cylinder {
            center: DVec3::ZERO,
            axis: DVec3::Z,
            radius: 0.02,
            half_length: 0.01,
        };
        w.add_wall(Wall::new(cyl, 0)).unwrap();
        let b = ball();
        let mut d = BodyDesc::at_rest(b.view(), DVec3::new(0.02 - R + 2e-5, 0.0, 0.0105));
        d.velocity = DVec3::new(0.0, 0.0, -0.5);
        w.add_body(d, &b.spheres).unwrap();
        w.add_body(
            BodyDesc::at_rest(b.view(), DVec3::new(0.02 + R + 1e-4, 0.0, 0.0)),
            &b.spheres,
        )
        .unwrap();
        let mut touched = 0;
        for _ in 0..4000 {
            w.step(&HertzMindlin, &mut ()).unwrap();
            touched += w.stats().wall_contacts;
        }
        assert!(touched > 0, "the entering ball touches the wall");
        let outside = w.bodies()[1];
        assert_eq!(outside.velocity.x, 0.0, "the outside ball is not pushed");
        w.bodies().to_vec()
    };
    assert_eq!(run(5e-4), run(5e-5));
}

#[test]
fn kinematic_bodies_ignore_walls_and_single_off_centre_spheres_rotate() {
    let mut s = storage(2, 2);
    let mut w = world(&mut s, one_material(0.45, 0.5, 0.05), 1e-5, 0.05);
    w.add_wall(Wall::plane(DVec3::ZERO, DVec3::Z, 0)).unwrap();
    let b = ball();
    // A kinematic ball driven along and into the plane: no force, nothing non-finite.
    let mut d = BodyDesc::at_rest(b.view(), DVec3::new(0.0, 0.0, R - 1e-4));
    d.kind = chufa_core::BodyKind::Kinematic;
    d.velocity = DVec3::new(0.1, 0.0, 0.0);
    w.add_body(d, &b.spheres).unwrap();
    // A body whose one sphere sits 1 mm off its centre of mass, spinning about z.
    let mut off = b.spheres.clone();
    off[0].offset = DVec3::new(0.001, 0.0, 0.0);
    let mut d2 = BodyDesc::at_rest(b.view(), DVec3::new(0.0, 0.02, 0.02));
    d2.angular_velocity = DVec3::new(0.0, 0.0, 10.0);
    w.add_body(d2, &off).unwrap();
    for _ in 0..1000 {
        w.step(&chufa_contact::PaperModel::default(), &mut ())
            .unwrap();
    }
    assert_eq!(w.walls()[0].force, DVec3::ZERO);
    assert!(w.bodies()[0].force.is_finite());
    // After 0.01 s at 10 rad/s the sphere has turned by 0.1 rad about the body's centre.
    let sp = w.spheres()[1].position - w.bodies()[1].position;
    let angle = sp.y.atan2(sp.x);
    assert!((angle - 0.1).abs() < 1e-6, "turned by {angle} rad");
}

#[test]
fn a_ball_on_a_turntable_circles_at_two_sevenths_of_its_rate() {
    // Rolling without slip on a table turning at Ω, a solid ball's centre moves on a circle at
    // angular rate 2Ω/7 (e.g. Weltner 1979), whatever its start once slipping has stopped. This
    // checks that contacts see the wall's rotation (velocity ω × r at the contact point) and the
    // friction–spin coupling. 1 %: the Mindlin spring's compliance adds a small phase wobble.
    let omega = 2.0;
    let mut s = storage(1, 1);
    let mut w = world(&mut s, one_material(0.3, 0.8, 0.0), 1e-5, 0.5);
    with_gravity(&mut w);
    let table = WallShape::Rectangle {
        center: DVec3::ZERO,
        normal: DVec3::Z,
        u: DVec3::X,
        half_extents: [0.4, 0.4],
    };
    let mut wall = Wall::new(table, 0);
    wall.angular_velocity = DVec3::new(0.0, 0.0, omega);
    w.add_wall(wall).unwrap();
    let b = ball();
    w.add_body(
        BodyDesc::at_rest(b.view(), DVec3::new(0.05, 0.0, R - 1e-6)),
        &b.spheres,
    )
    .unwrap();
    let model = HertzMindlin;
    for _ in 0..100_000 {
        w.step(&model, &mut ()).unwrap(); // 1 s: the initial slip dies out
    }
    let heading = |w: &World<'_>| {
        let v = w.bodies()[0].velocity;
        v.y.atan2(v.x)
    };
    let (t0, mut last) = (w.time(), heading(&w));
    let mut turned = 0.0;
    for _ in 0..300_000 {
        w.step(&model, &mut ()).unwrap();
        let h = heading(&w);
        let mut d = h - last;
        if d > std::f64::consts::PI {
            d -= std::f64::consts::TAU;
        } else if d < -std::f64::consts::PI {
            d += std::f64::consts::TAU;
        }
        turned += d;
        last = h;
    }
    let rate = turned / (w.time() - t0);
    let exact = 2.0 * omega / 7.0;
    assert!(
        (rate - exact).abs() < 0.01 * exact,
        "velocity turns at {rate} rad/s, theory {exact}"
    );
}
