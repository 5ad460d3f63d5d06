//! # chufa-rigs
//!
//! Experiments as [`Rig`](chufa_core::Rig)s, `no_std`, so that machine simulators can embed them:
//! - [`SettledBox`]: the reference benchmark problem shared with LAMMPS
//!   (`shared/peer/lammps/README.md`), 10,000 spheres (or 9-sphere clumps) settling in a box.
//! - [`FreeFall`]: a seed dropped on a plate; restitution from the rebound height, e = √(h/H)
//!   (paper eq. 6), as the paper's experiment measures it.
//! - [`Pendulum`]: seed–seed impact, e by eq. 7.
//! - [`Incline`]: nine seeds fixed to a plate on a slowly tilting plate; μ = tan θ at sliding
//!   (eq. 8).
//! - [`DirectShear`]: the split cylindrical shear box of Section 5.1, poured, servo-loaded and
//!   sheared; peak shear stress, and [`direct_shear::mohr_coulomb`] over several stresses.
//! - [`Pile`] and [`BulkDensity`]: the verification tests of Section 6 (angle of repose in a
//!   120 mm PMMA cube whose baffle rises; bulk density of a scraped 75 × 75 × 65 mm box).
//! - [`SeedMeter`]: a vertical air-suction disc seed meter (issue 8) with its [`Suction`] hook;
//!   release and landing events and the ISO 7256-1 spacing indices ([`iso_indices`]).
//! - [`pour`]: filling containers with a seed population (normal in volume).
#![no_std]

pub mod bulk;
pub mod direct_shear;
pub mod free_fall;
pub mod incline;
pub mod pendulum;
pub mod pour;
pub mod seed_meter;
pub mod settled_box;
pub mod splitmix;

pub use bulk::{BulkDensity, OpenBox, Pile};
pub use direct_shear::{
    DirectShear, Fill, MAX_ROLLING_CREEP, PAPER_DT_PER_SPEED, PAPER_LOAD_CREEP_DOSE_S2, Timing,
};
pub use free_fall::{FreeFall, Overrides};
pub use incline::Incline;
pub use pendulum::Pendulum;
pub use pour::{Pour, Region};
pub use seed_meter::{
    IsoIndices, Landing, Release, SeedMeter, SeedMeterParams, Suction, iso_indices,
};
pub use settled_box::{Particle, SettledBox};
pub use splitmix::SplitMix64;
