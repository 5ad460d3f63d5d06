//! Reference benchmark.
