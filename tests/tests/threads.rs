//! Determinism across thread counts: the same run on 1, 2 and 3 threads gives bit-identical
//! states (the core reduces in a fixed order whatever the executor).

use chufa::bench::{BenchOptions, with_settled};
use chufa_contact::PaperModel;
use chufa_rigs::Particle;

fn run(particle: Particle, threads: usize) -> Vec<chufa_core::Body> {
    // 2,000 particles falling and colliding for 6,000 steps: many contacts open and close, the
    // pair list is rebuilt many times, walls are hit. Settling runs on `threads` too.
    let opts = BenchOptions {
        particle,
        count: 2000,
        settle_steps: 12_000,
        timed_steps: 0,
        rolling_friction: 0.05,
        threads,
    };
    with_settled(
        &opts,
        |_, _| {},
        |world, _, exec| {
            let model = PaperModel::default();
            for _ in 0..200 {
                world.step_with(&model, &mut (), exec).unwrap();
            }
            assert!(
                world.stats().contacts > 500,
                "the packing must be in contact: {}",
                world.stats().contacts
            );
            world.bodies().to_vec()
        },
    )
    .unwrap()
}

#[test]
fn spheres_bit_identical_on_1_2_3_threads() {
    let one = run(Particle::Sphere, 1);
    assert_eq!(one, run(Particle::Sphere, 2));
    assert_eq!(one, run(Particle::Sphere, 3));
}

#[test]
fn clumps_bit_identical_on_1_and_2_threads() {
    let one = run(Particle::Clump9, 1);
    assert_eq!(one, run(Particle::Clump9, 2));
}
