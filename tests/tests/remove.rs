//! Removing bodies mid-run (`World::remove_bodies`): the bodies left keep their state and their
//! contact histories bit for bit, so a group that never touched the removed ones moves exactly as
//! if they had never been there.

use chufa_contact::PaperModel;
use chufa_core::glam::DVec3;
use chufa_core::{BodyDesc, Wall, World};
use chufa_rigs::SplitMix64;
use chufa_tests::{one_material, storage, three_sphere_clump, world};

/// Eight clumps around `centre` thrown at each other (with a sideways part, so that they rub).
fn cluster(w: &mut World<'_>, centre: DVec3, rng: &mut SplitMix64) {
    let c = three_sphere_clump();
    for k in 0..8 {
        let d = DVec3::new(
            (k & 1) as f64 - 0.5,
            ((k >> 1) & 1) as f64 - 0.5,
            (k >> 2) as f64 - 0.5,
        );
        let mut b = BodyDesc::at_rest(c.view(), centre + d * DVec3::new(10e-3, 6e-3, 6e-3));
        let side = DVec3::new(
            rng.uniform() - 0.5,
            rng.uniform() - 0.5,
            rng.uniform() - 0.5,
        );
        b.velocity = -d * 0.2 + side * 0.1;
        w.add_body(b, &c.spheres).unwrap();
    }
}

/// Two heaps far apart on one floor, under gravity: their contacts, with the floor and among
/// themselves, stay open.
fn populate(w: &mut World<'_>) {
    let mut c = *w.config();
    c.gravity = DVec3::new(0.0, 0.0, -9.81);
    w.set_config(c).unwrap();
    w.add_wall(Wall::plane(DVec3::new(0.0, 0.0, -0.01), DVec3::Z, 0))
        .unwrap();
    let mut rng = SplitMix64::new(7);
    cluster(w, DVec3::new(-0.03, 0.0, -0.004), &mut rng);
    cluster(w, DVec3::new(0.03, 0.0, -0.004), &mut rng);
}

const DT: f64 = 2e-6;
/// Steps (40 ms) until the heaps have settled into open frictional contacts.
const BEFORE: usize = 20_000;

#[test]
fn removing_a_group_leaves_the_other_bit_identical() {
    let model = PaperModel::default();
    let mut s1 = storage(16, 48);
    let mut whole = world(&mut s1, one_material(0.3, 0.5, 0.05), DT, 0.06);
    populate(&mut whole);
    let mut s2 = storage(16, 48);
    let mut cut = world(&mut s2, one_material(0.3, 0.5, 0.05), DT, 0.06);
    populate(&mut cut);
    for _ in 0..BEFORE {
        whole.step(&model, &mut ()).unwrap();
        cut.step(&model, &mut ()).unwrap();
    }
    // The right-hand group (bodies 8..16, spheres 24..48) must have frictional contacts open,
    // or the histories would not be tested.
    let open = cut
        .contact_histories()
        .filter(|(i, _, h)| *i >= 24 && h.tangential != DVec3::ZERO)
        .count();
    assert!(
        open >= 4,
        "open frictional contacts in the kept group: {open}"
    );
    // The left group goes: the kept bodies and spheres shift down by 8 and 24.
    assert_eq!(cut.remove_bodies(|b, _, _| b < 8), 8);
    assert_eq!((cut.bodies().len(), cut.spheres().len()), (8, 24));
    for _ in 0..BEFORE {
        whole.step(&model, &mut ()).unwrap();
        cut.step(&model, &mut ()).unwrap();
    }
    for (k, b) in cut.bodies().iter().enumerate() {
        let w = &whole.bodies()[k + 8];
        assert_eq!(
            (b.position, b.velocity, b.angular_momentum),
            (w.position, w.velocity, w.angular_momentum),
            "body {k}"
        );
    }
    let shifted: Vec<_> = whole
        .contact_histories()
        .filter(|(i, _, _)| *i >= 24)
        .map(|(i, j, h)| (i - 24, j - 24, h))
        .collect();
    assert_eq!(cut.contact_histories().collect::<Vec<_>>(), shifted);
    let floor: Vec<_> = whole
        .wall_contact_histories()
        .filter(|(i, _, _)| *i >= 24)
        .map(|(i, k, h)| (i - 24, k, h))
        .collect();
    assert!(!floor.is_empty());
    assert_eq!(cut.wall_contact_histories().collect::<Vec<_>>(), floor);
}

#[test]
fn removing_a_body_in_contact_keeps_the_other_histories_and_drops_its_own() {
    let model = PaperModel::default();
    let mut s = storage(16, 48);
    let mut w = world(&mut s, one_material(0.3, 0.5, 0.05), DT, 0.06);
    populate(&mut w);
    for _ in 0..BEFORE {
        w.step(&model, &mut ()).unwrap();
    }
    // Body 9 (spheres 27..30) sits in the right group's press.
    let gone = 27..30;
    let before: Vec<_> = w.contact_histories().collect();
    assert!(
        before
            .iter()
            .any(|(i, j, _)| gone.contains(i) || gone.contains(j)),
        "body 9 must touch another body"
    );
    let map = |s: u32| if s >= 30 { s - 3 } else { s };
    let kept: Vec<_> = before
        .iter()
        .filter(|(i, j, _)| !gone.contains(i) && !gone.contains(j))
        .map(|&(i, j, h)| (map(i), map(j), h))
        .collect();
    let position_of_10 = w.bodies()[10].position;
    assert_eq!(w.remove_bodies(|b, _, s| b == 9 && s.len() == 3), 1);
    assert_eq!(w.contact_histories().collect::<Vec<_>>(), kept);
    assert_eq!(w.bodies()[9].position, position_of_10);
    assert!(w.spheres()[27..30].iter().all(|s| s.body == 9));
    // The rebuild at the next step carries them over.
    w.step(&model, &mut ()).unwrap();
    let carried = w
        .contact_histories()
        .filter(|(i, j, _)| kept.iter().any(|(a, b, _)| a == i && b == j))
        .count();
    assert!(
        carried * 10 >= kept.len() * 9,
        "{carried} of {}",
        kept.len()
    );
    assert_eq!(w.remove_bodies(|_, _, _| false), 0);
}
