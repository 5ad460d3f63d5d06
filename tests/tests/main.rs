//! chufa's verification: every model against a closed form or a published result, and the
//! rigs, checkpoints and threads at CI size. One test binary for all of them: one link instead
//! of twelve, and the long rig tests share the cores with the short ones instead of running
//! binary after binary.

mod bulk;
mod checkpoint;
mod dynamics;
mod effects;
mod impacts;
mod reference_problem;
mod remove;
mod rigs;
mod seed_meter;
mod seeds;
mod threads;
mod walls;
