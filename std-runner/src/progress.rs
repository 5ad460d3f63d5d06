//! Progress on a terminal: simulated time, steps per second and the time left. Nothing when
//! stderr is not a terminal or the output is JSON.

use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;

/// A progress bar, or nothing.
pub struct Progress(Option<ProgressBar>);

impl Progress {
    /// A bar when stderr is a terminal and `quiet` is false; its length comes with the updates.
    pub fn new(quiet: bool, what: &str) -> Self {
        if quiet || !std::io::stderr().is_terminal() {
            return Progress(None);
        }
        let bar = ProgressBar::new(0);
        bar.set_style(
            ProgressStyle::with_template(
                "{prefix} [{bar:30}] {pos}/{len} steps, {per_sec}, ETA {eta} {msg}",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        bar.set_prefix(what.to_string());
        Progress(Some(bar))
    }

    /// Report `step` of `total` at simulated time `t` (cheap: call it every step).
    pub fn update(&self, step: u64, total: u64, t: f64) {
        if let Some(b) = &self.0 {
            if step % 500 == 0 {
                b.set_length(total);
                b.set_position(step);
                b.set_message(format!("t = {t:.4} s"));
            }
        }
    }

    /// Remove the bar.
    pub fn finish(&self) {
        if let Some(b) = &self.0 {
            b.finish_and_clear();
        }
    }
}
