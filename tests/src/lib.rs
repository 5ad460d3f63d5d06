//! Shared helpers of the verification tests: one-material worlds on the heap.

use chufa::{Capacity, HeapStorage};
use chufa_core::glam::DVec3;
use chufa_core::{Clump, Interaction, Material, MaterialTable, SphereDef, World, WorldConfig};

/// The calibrated seed material of the paper (G = 165 MPa, ν = 0.4, Jinong 1 density).
pub fn seed_material() -> Material {
    Material::from_shear_modulus(165e6, 0.4, 1340.0).unwrap()
}

/// A bumpy three-sphere clump 8.5 mm long (seed material, Jinong 1 density): frictional
/// contacts with history without a variety's shape.
pub fn three_sphere_clump() -> Clump {
    let s = |x: f64, r: f64| SphereDef {
        offset: DVec3::new(x, 0.0, 0.0) * 1e-3,
        radius: r * 1e-3,
        material: 0,
    };
    Clump::from_sphere_sum(&[s(-2.0, 2.0), s(0.0, 2.5), s(2.5, 1.5)], 1340.0)
        .unwrap()
        .0
}

/// A table with the seed material (index 0) interacting with itself as given.
pub fn one_material(e: f64, mu_s: f64, mu_r: f64) -> MaterialTable {
    let mut t = MaterialTable::new();
    let m = t.add(seed_material()).unwrap();
    t.set_pair(m, m, Interaction::new(e, mu_s, mu_r).unwrap())
        .unwrap();
    t
}

/// Heap storage for a small world.
pub fn storage(bodies: usize, spheres: usize) -> HeapStorage {
    HeapStorage::new(Capacity::for_particles(bodies, spheres))
}

/// A world without gravity over a cube of half side `half` m.
pub fn world<'a>(s: &'a mut HeapStorage, t: MaterialTable, dt: f64, half: f64) -> World<'a> {
    let mut cfg = WorldConfig::new(dt, DVec3::splat(-half), DVec3::splat(half));
    cfg.gravity = DVec3::ZERO;
    World::new(s.buffers(), cfg, t).unwrap()
}

/// Mean deceleration between the first and last `(time, velocity)` samples strictly inside
/// `(from, to)` s.
pub fn deceleration(samples: &[(f64, f64)], from: f64, to: f64) -> f64 {
    let inside: Vec<_> = samples
        .iter()
        .filter(|(t, _)| *t > from && *t < to)
        .copied()
        .collect();
    let (ta, va) = inside[0];
    let (tb, vb) = inside[inside.len() - 1];
    (va - vb) / (tb - ta)
}
