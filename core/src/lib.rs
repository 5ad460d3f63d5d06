//! # chufa-core
//!
//! A `no_std`, heap-free discrete element core for multi-sphere particles. It owns the state
//! (bodies made of spheres, walls, the pair list with contact history) and the integrator; the
//! physics of a contact comes from a [`ContactModel`] plugin, extra body forces from [`Hooks`],
//! particle shapes from a [`ShapeBuilder`] and experiments from a [`Rig`].
//!
//! Storage is supplied by the caller ([`Buffers`]): [`StaticStorage`] for a `static` on a
//! controller, `Vec`s on a workstation. Running out of it is an [`Error::Capacity`] or
//! [`StepError::Capacity`] value, never a panic. Every result is deterministic: the same inputs
//! give bit-identical states, whatever the order in which pairs were found.
//!
//! A complete toy: one sphere dropped on a plane with a linear spring that has no damping.
//! ```
//! use chufa_core::*;
//! use glam::DVec3;
//!
//! struct Spring;
//! impl ContactModel for Spring {
//!     fn capabilities(&self) -> Capabilities { Capabilities::default() }
//!     fn force(&self, g: &ContactGeometry, _: &PairParams, _: &mut History, out: &mut ContactForce) {
//!         if g.overlap > 0.0 { out.normal += 1e4 * g.overlap; }
//!     }
//! }
//!
//! let mut storage = StaticStorage::<1, 1, 4, 4, 64>::new();
//! let mut mats = MaterialTable::new();
//! let m = mats.add(Material::new(1e7, 0.3, 1000.0).unwrap()).unwrap();
//! mats.set_pair(m, m, Interaction::new(0.5, 0.5, 0.0).unwrap()).unwrap();
//! let cfg = WorldConfig::new(1e-5, DVec3::splat(-0.1), DVec3::splat(0.1));
//! let mut world = World::new(storage.buffers(), cfg, mats).unwrap();
//! let ball: Clump = Clump::sphere(0.005, 1000.0, m);
//! world.add_body(BodyDesc::at_rest(ball.view(), DVec3::new(0.0, 0.0, 0.006)), &ball.spheres).unwrap();
//! world.add_wall(Wall::plane(DVec3::ZERO, DVec3::Z, m)).unwrap();
//! for _ in 0..20_000 { world.step(&Spring, &mut ()).unwrap(); }
//! // Elastic bouncing: the ball stays above the plane and keeps its energy.
//! assert!(world.bodies()[0].position.z > 0.004);
//! ```
#![no_std]

pub mod body;
pub mod contact;
pub mod error;
pub mod exec;
pub mod material;
pub mod rig;
pub mod shape;
pub mod timestep;
pub mod wall;
pub mod world;

pub use body::{Body, BodyDesc, BodyKind, Clump, ClumpRef, MAX_CLUMP_SPHERES, SphereDef};
pub use contact::{
    Capabilities, ContactForce, ContactGeometry, ContactModel, History, HookContext, Hooks,
};
pub use error::{Error, ParamError, Partner, StepError};
pub use exec::{Executor, MAX_TASKS};
pub use glam;
pub use material::{Interaction, MAX_MATERIALS, Material, MaterialTable, PairParams};
pub use rig::{Control, MAX_RIG_STATE, OutputSpec, Rig, run_rig};
pub use shape::{CubicClump, ShapeBuilder, SolidSphere};
pub use wall::{Wall, WallShape};
pub use world::{
    BYTES_PER_BODY, BYTES_PER_PAIR, BYTES_PER_PAIR_PARALLEL, BYTES_PER_SPHERE, BYTES_PER_WALL_PAIR,
    Buffers, MAX_WALLS, PARALLEL_MIN_SPHERES, Pair, PairResult, Sphere, SphereAux, StaticStorage,
    StepStats, WallPair, World, WorldConfig,
};
