//! Determinism across thread counts: the same run on 1, 2 and 3 threads gives bit-identical
//! states (the core reduces in a fixed order whatever the executor).

use chufa::bench::{BenchOptions, with_settled};
use chufa_contact::PaperModel;
use chufa_rigs::Particle;

fn run(particle: Particle, threads: usize) -> Vec<chufa_core::Body> {
    // 3,000 particles (above the core's parallel threshold) falling and colliding for 6,000 steps: many contacts open and close, the
    // pair list is rebuilt many times, walls are hit. Settling runs on `threads` too.
    let opts = BenchOptions {
        particle,
        count: 3000,
        settle_steps: 12_000,
        timed_steps: 0,
        rolling_friction: 0.05,
        threads,
        baseline: false,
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

/// An executor that claims 7 threads and runs the tasks backwards on the caller: the force phase
/// then splits the spheres into 7 ranges whose cross pairs reach over several ranges, and any
/// dependence on task order or on the split would show.
struct SevenBackwards;

impl chufa_core::Executor for SevenBackwards {
    fn threads(&self) -> usize {
        7
    }
    fn for_each<T: Send, F: Fn(&mut T) + Sync>(&self, tasks: &mut [T], f: F) {
        tasks.iter_mut().rev().for_each(f);
    }
}

#[test]
fn seven_ranges_in_reverse_order_are_bit_identical() {
    let opts = BenchOptions {
        particle: Particle::Sphere,
        count: 3000,
        settle_steps: 12_000,
        timed_steps: 0,
        rolling_friction: 0.05,
        threads: 1,
        baseline: false,
    };
    let after = |exec_seven: bool| {
        with_settled(
            &opts,
            |_, _| {},
            |world, _, one| {
                let model = PaperModel::default();
                // 600 steps: several pair-list rebuilds and re-splits (every 64 steps).
                for _ in 0..600 {
                    if exec_seven {
                        world.step_with(&model, &mut (), &SevenBackwards).unwrap();
                    } else {
                        world.step_with(&model, &mut (), one).unwrap();
                    }
                }
                assert!(world.stats().contacts > 500);
                world.bodies().to_vec()
            },
        )
        .unwrap()
    };
    assert_eq!(after(false), after(true));
}
