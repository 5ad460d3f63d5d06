//! Plugins on the std side: a researcher's own contact effect in the `chufa` command, without
//! editing the core, the plugins or this crate.
//!
//! An effect is a [`chufa_core::ContactModel`] with one parameter. [`UserEffect`] names it,
//! states its parameter (key, unit, range, the probe a diagnosis starts from) and builds the
//! contact model for a value; [`App`] is the `chufa` command with the effects added, in the way
//! bevy's `App::add_plugins` builds an application. Every rig that takes the built-in effects
//! then takes `--set KEY=VALUE` for the new one (0, the default, switches it off and costs one
//! branch per contact), `chufa rigs` lists it, models and measurements may use it, and
//! `chufa diagnose` offers it as a candidate like the built-in ones. An effect that keeps state
//! per contact uses `History::extra[1]`: the built-in JKR (`chufa_contact::Jkr`) owns
//! `extra[0]` of the same history.
//!
//! A complete toy effect, a constant extra pull between touching seeds:
//! ```no_run
//! use chufa::{App, UserEffect, plugin::EffectParam};
//! use chufa_core::{Capabilities, ContactForce, ContactGeometry, ContactModel, History, PairParams};
//!
//! struct Pull(f64);
//! impl ContactModel for Pull {
//!     fn capabilities(&self) -> Capabilities { Capabilities::default() }
//!     fn force(&self, g: &ContactGeometry, _: &PairParams, _: &mut History, out: &mut ContactForce) {
//!         if !g.wall && g.overlap > 0.0 { out.normal -= self.0; }
//!     }
//! }
//!
//! struct PullEffect;
//! impl UserEffect for PullEffect {
//!     fn name(&self) -> &'static str { "pull" }
//!     fn parameter(&self) -> EffectParam {
//!         EffectParam { key: "seed_seed.pull_n", unit: "N", doc: "constant pull", max: 10.0, probe: 0.1 }
//!     }
//!     fn model(&self, value: f64) -> Box<dyn ContactModel + Send + Sync> { Box::new(Pull(value)) }
//! }
//!
//! fn main() -> std::process::ExitCode {
//!     App::new().add_effect(PullEffect).run()
//! }
//! ```

use crate::params::{Kind, Spec};
use chufa_core::{Capabilities, ContactForce, ContactGeometry, ContactModel, History, PairParams};
use std::process::ExitCode;
use std::sync::OnceLock;

/// The parameter of a plugin effect.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EffectParam {
    /// `--set` key, with its unit in the name (`seed_seed.bridge_volume_nl`).
    pub key: &'static str,
    /// Unit.
    pub unit: &'static str,
    /// One line for `chufa rigs`.
    pub doc: &'static str,
    /// Upper bound of the valid range (the lower is 0, which switches the effect off).
    pub max: f64,
    /// The value a diagnosis probes first from an absent effect.
    pub probe: f64,
}

/// A contact effect added by a plugin.
pub trait UserEffect: Send + Sync + 'static {
    /// Name (`chufa diagnose --effects NAME`, the verdict).
    fn name(&self) -> &'static str;
    /// The physics in one line.
    fn doc(&self) -> &'static str {
        self.parameter().doc
    }
    /// The effect's one parameter.
    fn parameter(&self) -> EffectParam;
    /// The contact model at `value` (> 0), evaluated after the built-in models of a contact.
    fn model(&self, value: f64) -> Box<dyn ContactModel + Send + Sync>;
}

impl dyn UserEffect {
    /// The rig parameter the effect adds.
    pub(crate) fn spec(&self) -> Spec {
        let p = self.parameter();
        Spec {
            key: p.key,
            unit: p.unit,
            default: "0",
            kind: Kind::Number {
                min: 0.0,
                open_min: false,
                max: p.max,
                open_max: false,
            },
            doc: p.doc,
        }
    }
}

static REGISTERED: OnceLock<Vec<Box<dyn UserEffect>>> = OnceLock::new();

/// The effects the running binary registered (none for `chufa` itself).
pub fn registered() -> &'static [Box<dyn UserEffect>] {
    REGISTERED.get().map_or(&[], |v| v.as_slice())
}

/// The `chufa` command with plugin effects.
#[derive(Default)]
pub struct App {
    effects: Vec<Box<dyn UserEffect>>,
}

impl App {
    /// The plain `chufa` command.
    pub fn new() -> Self {
        Self::default()
    }

    /// Add an effect.
    #[must_use]
    pub fn add_effect(mut self, e: impl UserEffect) -> Self {
        self.effects.push(Box::new(e));
        self
    }

    /// Parse the command line and run it. Campaign cases run this same binary, so the
    /// effects reach every simulation a diagnosis starts.
    pub fn run(self) -> ExitCode {
        let mut keys: Vec<&str> = self.effects.iter().map(|e| e.parameter().key).collect();
        keys.sort_unstable();
        if keys.windows(2).any(|w| w[0] == w[1]) {
            eprintln!("error: two plugin effects share a parameter key");
            return ExitCode::from(2);
        }
        let _ = REGISTERED.set(self.effects);
        crate::app::run_cli()
    }
}

/// The plugin effects of one run, at their values (those at 0 left out).
#[derive(Default)]
pub struct UserSlot(Vec<Box<dyn ContactModel + Send + Sync>>);

impl UserSlot {
    /// Build from the run's parameters (`get` returns a key's number).
    pub fn from_params(get: impl Fn(&str) -> Option<f64>) -> Self {
        Self(
            registered()
                .iter()
                .filter_map(|e| {
                    let v = get(e.parameter().key).unwrap_or(0.0);
                    (v > 0.0).then(|| e.model(v))
                })
                .collect(),
        )
    }
}

impl ContactModel for UserSlot {
    fn capabilities(&self) -> Capabilities {
        self.0
            .iter()
            .fold(Capabilities::default(), |c, m| c.merge(m.capabilities()))
    }

    #[inline(always)]
    fn force(&self, g: &ContactGeometry, p: &PairParams, h: &mut History, out: &mut ContactForce) {
        for m in &self.0 {
            m.force(g, p, h, out);
        }
    }
}
