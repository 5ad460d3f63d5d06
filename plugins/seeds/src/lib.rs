//! # chufa-seeds
//!
//! Seed varieties, size populations and multi-sphere shape builders, `no_std` and heap-free:
//! - [`variety`]: the [`Variety`] trait (a crop is a plugin) and the paper's Jinong 1, 2 and 3;
//! - [`population`]: width-primary size populations with three generators;
//! - [`shape`]: the paper's filling method, a greedy filling for any count, mass properties two
//!   ways and fidelity metrics.
#![no_std]

pub mod population;
pub mod shape;
pub mod variety;

pub use population::{Generator, MassModel, Population, SeedSize, Summary, summarize};
pub use shape::{
    Ellipsoid, Fidelity, Filling, GreedyFilling, MassMode, PaperFilling, SeedDescription, SeedShape,
};
pub use variety::{
    BUILTIN, Jinong1, Jinong2, Jinong3, ParameterSet, ShearTest, Surface, Variety, by_key,
    material_table,
};
