//! A `no_std`, `no_main` binary naming every core and plugin crate. `cargo check` fails with a
//! duplicate `panic_impl` lang item if any of them pulls in std, and with "no global memory
//! allocator found" if any needs `alloc`. It also instantiates a world in static storage and
//! steps it, so the embedding path itself is type-checked without std.
#![no_std]
#![no_main]

use chufa_contact as _;
use chufa_core as _;
use chufa_rigs as _;
use chufa_seeds as _;
use chufa_seed_meter_controller as _;

use chufa_contact::PaperModel;
use chufa_core::glam::DVec3;
use chufa_core::{BodyDesc, Clump, Interaction, Material, MaterialTable, StaticStorage, World, WorldConfig};

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    loop {
        core::hint::spin_loop();
    }
}

/// What a controller would call: a small world in caller-supplied static-capable storage.
#[unsafe(no_mangle)]
pub extern "C" fn chufa_embedded_step() -> f64 {
    let mut storage = StaticStorage::<4, 4, 16, 16, 64>::new();
    let mut mats = MaterialTable::new();
    let Ok(m) = mats.add(Material { youngs_modulus: 4.62e8, poisson_ratio: 0.4, density: 1340.0 }) else {
        return -1.0;
    };
    if mats.set_pair(m, m, Interaction { restitution: 0.45, static_friction: 0.55, rolling_friction: 0.05 }).is_err() {
        return -1.0;
    }
    let cfg = WorldConfig::new(5e-6, DVec3::splat(-0.1), DVec3::splat(0.1));
    let Ok(mut world) = World::new(storage.buffers(), cfg, mats) else { return -1.0 };
    let ball: Clump = Clump::sphere(0.004, 1340.0, m);
    if world.add_body(BodyDesc::at_rest(ball.view(), DVec3::ZERO), &ball.spheres).is_err() {
        return -1.0;
    }
    let model = PaperModel::default();
    for _ in 0..10 {
        if world.step(&model, &mut ()).is_err() {
            return -1.0;
        }
    }
    // A seed model built without std or heap: Jinong 1, the paper's 9-sphere filling.
    let size = chufa_seeds::SeedSize { length_mm: 9.63, width_mm: 9.11, thickness_mm: 7.94 };
    let Ok(shape) = chufa_seeds::SeedShape::new(&chufa_seeds::Jinong1, &size) else { return -1.0 };
    let Ok(spheres) = chufa_seeds::Filling::JINONG1.spheres(&shape, 9, 0) else { return -1.0 };
    world.bodies()[0].position.z + spheres.len() as f64
}

/// The seed-meter controller simulator (issue 8): the whole meter in fixed-size storage, one
/// control period stepped, the commanded disc speed returned.
#[unsafe(no_mangle)]
pub extern "C" fn chufa_seed_meter_period() -> f64 {
    use chufa_seed_meter_controller::{ControllerSim, MeterStorage};
    let mut storage = MeterStorage::new();
    let params = chufa_rigs::seed_meter::SeedMeterParams::default();
    let Ok(mut sim) = ControllerSim::new(&mut storage, params, 1) else { return -1.0 };
    match sim.step_period() {
        Ok(r) => r.disc_rpm,
        Err(_) => -1.0,
    }
}
