//! # chufa (std runner)
//!
//! The workstation side of chufa: heap storage, the reference benchmark, and the `chufa` command.
//! The physics lives in `chufa-core` and the plugins; this crate drives it.

pub mod bench;
pub mod rng;
pub mod storage;

pub use storage::{Capacity, HeapStorage};
