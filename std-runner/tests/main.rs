//! The `chufa` command as a user runs it: every subcommand, its files, its errors and the
//! diagnosis on data with a hidden effect. One test binary for all of them, so the short tests
//! fill the core a long one leaves idle.

mod cli;
mod compare;
mod diagnose;
mod doe_cli;
mod seed_meter_cli;
