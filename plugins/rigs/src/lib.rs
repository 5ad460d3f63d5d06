//! # chufa-rigs
//!
//! Experiments as [`Rig`](chufa_core::Rig)s, `no_std`, so that machine simulators can embed them:
//! - [`SettledBox`]: the reference benchmark problem shared with LAMMPS
//!   (`shared/peer/lammps/README.md`), 10,000 spheres (or 9-sphere clumps) settling in a box.
//! - [`FreeFall`]: a seed dropped on a plate; restitution from the rebound height, e = √(h/H)
//!   (paper eq. 6), as the paper's experiment measures it.
#![no_std]

pub mod free_fall;
pub mod settled_box;
pub mod splitmix;

pub use free_fall::{FreeFall, Overrides};
pub use settled_box::{Particle, SettledBox};
pub use splitmix::SplitMix64;
