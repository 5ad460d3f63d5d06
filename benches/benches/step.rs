//! One time step of the settled reference box (the LAMMPS peer problem): 10,000 spheres, and the
//! same lattice of 9-sphere clumps, on 1 and 2 threads. Settling (60,000 steps, on 2 threads)
//! takes one to two minutes per particle kind before measuring starts. Throughput is reported per
//! particle (criterion "elements" = particles per step).

use chufa::bench::{BenchOptions, with_settled};
use chufa::parallel::Threads;
use chufa_contact::PaperModel;
use chufa_rigs::Particle;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;

fn settled_box(c: &mut Criterion) {
    let mut g = c.benchmark_group("settled_box_step");
    g.sample_size(20);
    for particle in [Particle::Sphere, Particle::Clump9] {
        let opts = BenchOptions {
            particle,
            threads: 2,
            ..BenchOptions::default()
        };
        let name = match particle {
            Particle::Sphere => "spheres_10k",
            Particle::Clump9 => "clumps9_10k",
        };
        with_settled(
            &opts,
            |_, _| {},
            |world, _, _| {
                g.throughput(Throughput::Elements(world.bodies().len() as u64));
                let model = PaperModel::default();
                for threads in [1, 2] {
                    let exec = Threads::new(threads).expect("thread pool");
                    g.bench_function(format!("{name}_{threads}t"), |b| {
                        b.iter(|| {
                            black_box(world.step_with(&model, &mut (), &exec)).expect("stable")
                        })
                    });
                }
            },
        )
        .expect("settling the reference box");
    }
    g.finish();
}

criterion_group!(benches, settled_box);
criterion_main!(benches);
