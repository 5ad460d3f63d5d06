//! # chufa (std runner)
//!
//! The workstation side of chufa: heap storage, the generic rig driver, the reference benchmark
//! and the `chufa` command. The physics lives in `chufa-core` and the plugins; this crate drives it.

/// `println!` that ignores a closed stdout (`chufa ... | head`), so a reader that stops early
/// never turns into a panic.
#[macro_export]
macro_rules! outln {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}

/// `print!` that ignores a closed stdout, as [`outln!`].
#[macro_export]
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stdout(), $($t)*);
    }};
}

pub(crate) mod app;
pub mod bench;
pub mod checkpoint;
pub mod compare;
pub mod diagnose;
pub mod doe;
pub mod doe_cli;
pub mod execute;
pub mod files;
pub mod output;
pub mod parallel;
pub mod params;
pub mod plugin;
pub(crate) mod pours;
pub mod progress;
pub mod seeds_cli;
pub mod storage;
pub mod table;
pub mod validate;

pub use execute::{Outcome, RunError, execute, execute_from, execute_hooked};
pub use plugin::{App, UserEffect};
pub use storage::{Capacity, HeapStorage};
