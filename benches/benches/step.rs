//! One time step of the settled reference box (the LAMMPS peer problem): 10,000 spheres, and the
//! same packing made of 9-sphere clumps. Settling takes a minute or two before measuring starts.
//! Throughput is reported per particle (criterion "elements" = particles per step).

use chufa::bench::{BenchOptions, with_settled};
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
            ..BenchOptions::default()
        };
        let name = match particle {
            Particle::Sphere => "spheres_10k",
            Particle::Clump9 => "clumps9_10k",
        };
        with_settled(
            &opts,
            |_, _| {},
            |world, _| {
                g.throughput(Throughput::Elements(world.bodies().len() as u64));
                let model = PaperModel::default();
                g.bench_function(name, |b| {
                    b.iter(|| black_box(world.step(&model, &mut ())).expect("stable"))
                });
            },
        )
        .expect("settling the reference box");
    }
    g.finish();
}

criterion_group!(benches, settled_box);
criterion_main!(benches);
