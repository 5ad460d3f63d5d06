//! Rig parameters as users address them: a table of keys with units, defaults and valid ranges,
//! filled from a TOML config file and then from `--set KEY=VALUE` flags (flags win), and checked
//! before any simulation. Unknown keys get the closest valid names; bad values get the field, the
//! value and the valid range.

use serde_json::{Value, json};
use std::collections::BTreeMap;

/// The kind and valid values of a parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    /// A number in `[min, max]` (`open_min`: min excluded).
    Number {
        /// Lower bound.
        min: f64,
        /// Whether the lower bound is excluded.
        open_min: bool,
        /// Upper bound.
        max: f64,
        /// Whether the upper bound is excluded.
        open_max: bool,
    },
    /// One of these words.
    Choice(&'static [&'static str]),
    /// A whole number in `[min, max]` (a count: holes, seeds, top-ups).
    Count {
        /// Least value.
        min: u32,
        /// Greatest value.
        max: u32,
    },
}

/// One parameter of a rig.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spec {
    /// Key as `--set` and the config file spell it.
    pub key: &'static str,
    /// Unit ("" for words, "1" for dimensionless).
    pub unit: &'static str,
    /// Default as text (`"measured"` where the variety's data decide).
    pub default: &'static str,
    /// Valid values.
    pub kind: Kind,
    /// One line on what it is.
    pub doc: &'static str,
}

/// A resolved parameter value.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Param {
    /// A number.
    Number(f64),
    /// A word.
    Word(String),
    /// Left to the rig: the variety's measured data, or the profile's time step.
    Default,
}

/// A number as an error message shows it: as parsed (-5e6 reads -5000000), unless that is
/// long (1e300's 301 digits) or overflowed (1e400 parses to inf), when it is shown as typed.
fn shown(x: f64, text: &str) -> String {
    let parsed = x.to_string();
    let typed = text.trim();
    if parsed.len() > 24 || (x.is_infinite() && !typed.to_ascii_lowercase().contains("inf")) {
        typed.to_string()
    } else {
        parsed
    }
}

impl Spec {
    /// The range as a user reads it.
    pub fn range(&self) -> String {
        match self.kind {
            Kind::Number {
                min,
                open_min,
                max,
                open_max,
            } => {
                // 1e12 reads better than thirteen digits.
                let short = |x: f64| {
                    let d = x.to_string();
                    if d.len() > 8 { format!("{x:e}") } else { d }
                };
                let hi = if max.is_infinite() {
                    "inf)".to_string()
                } else if open_max {
                    format!("{})", short(max))
                } else {
                    format!("{}]", short(max))
                };
                format!("{}{}, {hi}", if open_min { "(" } else { "[" }, short(min))
            }
            Kind::Choice(c) => c.join(" | "),
            Kind::Count { min, max } => format!("whole number in [{min}, {max}]"),
        }
    }

    fn keyword_hint(&self) -> String {
        if KEYWORDS.contains(&self.default) {
            format!(", or {}", self.default)
        } else {
            String::new()
        }
    }

    /// The value the key has when nothing sets it.
    fn default_param(&self) -> Result<Param, String> {
        if KEYWORDS.contains(&self.default) {
            Ok(Param::Default)
        } else {
            self.parse(self.default)
        }
    }

    fn parse(&self, text: &str) -> Result<Param, String> {
        if text == self.default && KEYWORDS.contains(&text) {
            return Ok(Param::Default);
        }
        match self.kind {
            Kind::Number {
                min,
                open_min,
                max,
                open_max,
            } => {
                let x: f64 = text.trim().parse().map_err(|_| {
                    format!(
                        "{} = {text:?} is not a number (valid: {} {}{})",
                        self.key,
                        self.range(),
                        self.unit,
                        self.keyword_hint()
                    )
                })?;
                let low_ok = if open_min { x > min } else { x >= min };
                let high_ok = if open_max { x < max } else { x <= max };
                if !(x.is_finite() && low_ok && high_ok) {
                    return Err(format!(
                        "{} = {} is outside the valid range {} {}",
                        self.key,
                        shown(x, text),
                        self.range(),
                        self.unit
                    ));
                }
                Ok(Param::Number(x))
            }
            Kind::Count { min, max } => {
                let x: f64 = text.trim().parse().unwrap_or(f64::NAN);
                if !(x.fract() == 0.0 && x >= min as f64 && x <= max as f64) {
                    return Err(format!(
                        "{} = {text:?} is not valid (valid: {})",
                        self.key,
                        self.range()
                    ));
                }
                Ok(Param::Number(x))
            }
            Kind::Choice(c) => {
                let text = text.trim();
                if c.contains(&text) {
                    Ok(Param::Word(text.to_string()))
                } else {
                    Err(format!(
                        "{} = {text:?} is not valid (valid: {})",
                        self.key,
                        self.range()
                    ))
                }
            }
        }
    }
}

/// Defaults that leave the value to the rig (the variety's measured data, its calibrated
/// simulation values, the profile's time step).
pub const KEYWORDS: [&str; 3] = ["measured", "auto", "calibrated"];

/// Edit distance (Levenshtein), for "did you mean".
pub fn distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for j in 0..b.len() {
            let cur = row[j + 1];
            row[j + 1] = (row[j + 1] + 1)
                .min(row[j] + 1)
                .min(prev + (ca != b[j]) as usize);
            prev = cur;
        }
    }
    row[b.len()]
}

fn unknown(specs: &[Spec], key: &str, rig: &str) -> String {
    let mut names: Vec<(usize, &str)> = specs
        .iter()
        .map(|s| (distance(key, s.key), s.key))
        .collect();
    names.sort();
    let close: Vec<&str> = names.iter().take(3).map(|(_, k)| *k).collect();
    format!(
        "unknown parameter {key:?} for {rig} (closest: {}; all: `chufa rigs {rig}`)",
        close.join(", ")
    )
}

/// Flatten a TOML table into dotted keys with text values.
fn flatten(prefix: &str, t: &toml::Table, out: &mut Vec<(String, String)>) -> Result<(), String> {
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(inner) => flatten(&key, inner, out)?,
            toml::Value::String(s) => out.push((key, s.clone())),
            toml::Value::Integer(i) => out.push((key, i.to_string())),
            toml::Value::Float(f) => out.push((key, f.to_string())),
            other => {
                return Err(format!(
                    "{key} = {other} has the wrong type (a number or a word)"
                ));
            }
        }
    }
    Ok(())
}

/// Resolve parameters: defaults, then the config file's table, then `--set` flags.
pub fn resolve(
    specs: &[Spec],
    rig: &str,
    config: Option<&str>,
    sets: &[String],
) -> Result<BTreeMap<String, Param>, String> {
    let mut values: BTreeMap<String, Param> = BTreeMap::new();
    for s in specs {
        values.insert(s.key.to_string(), s.default_param()?);
    }
    let mut given: Vec<(String, String)> = Vec::new();
    if let Some(text) = config {
        let t: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| format!("config file: {}", e.to_string().trim()))?;
        flatten("", &t, &mut given)?;
    }
    for kv in sets {
        let (k, v) = kv
            .split_once('=')
            .ok_or_else(|| format!("--set {kv:?}: expected KEY=VALUE"))?;
        given.push((k.trim().to_string(), v.trim().to_string()));
    }
    for (k, v) in given {
        let spec = specs
            .iter()
            .find(|s| s.key == k)
            .ok_or_else(|| unknown(specs, &k, rig))?;
        values.insert(k, spec.parse(&v)?);
    }
    Ok(values)
}

/// `--set` strings as a run resolves them, so that one run spelled two ways is one case (a
/// campaign store keys its results by a hash of them): numbers in their shortest round-trip
/// text (`0.50` and `5e-1` read `0.5`), keys at their default left out, sorted. A number is at
/// a keyword default (`calibrated`) when it has the very bits `keyword(KEY)` says the keyword
/// resolves to for this run. When any entry is one the run would refuse (no `=`, an unknown
/// key, a bad value, a list, a key given twice), all are kept as written and only sorted, for
/// the run to refuse with its own message.
pub fn canonical_sets(
    specs: &[Spec],
    sets: &[String],
    keyword: &dyn Fn(&str) -> Option<f64>,
) -> Vec<String> {
    let mut kept: BTreeMap<&str, Option<String>> = BTreeMap::new();
    for kv in sets {
        let parsed = kv.split_once('=').and_then(|(k, v)| {
            let spec = specs.iter().find(|s| s.key == k.trim())?;
            let value = spec.parse(v.trim()).ok()?;
            let text = match value {
                // A keyword reads as Default only when it is the key's default.
                Param::Default => None,
                _ if value == spec.default_param().ok()? => None,
                Param::Number(x)
                    if KEYWORDS.contains(&spec.default)
                        && keyword(spec.key).is_some_and(|d| d.to_bits() == x.to_bits()) =>
                {
                    None
                }
                Param::Number(x) => Some(format!("{}={x}", spec.key)),
                Param::Word(w) => Some(format!("{}={w}", spec.key)),
            };
            Some((spec.key, text))
        });
        match parsed {
            Some((key, text)) if !kept.contains_key(key) => {
                kept.insert(key, text);
            }
            _ => {
                let mut raw = sets.to_vec();
                raw.sort();
                return raw;
            }
        }
    }
    kept.into_values().flatten().collect()
}

/// Number of a resolved parameter (`None` for "measured").
pub fn number(values: &BTreeMap<String, Param>, key: &str) -> Option<f64> {
    match values.get(key) {
        Some(Param::Number(x)) => Some(*x),
        _ => None,
    }
}

/// Word of a resolved parameter.
pub fn word<'a>(values: &'a BTreeMap<String, Param>, key: &str) -> Option<&'a str> {
    match values.get(key) {
        Some(Param::Word(w)) => Some(w),
        _ => None,
    }
}

/// The table of a rig as JSON (for `chufa rigs --json`) and text.
pub fn describe(specs: &[Spec]) -> Value {
    Value::Array(
        specs
            .iter()
            .map(|s| json!({"key": s.key, "unit": s.unit, "default": s.default, "valid": s.range(), "doc": s.doc}))
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const SPECS: &[Spec] = &[
        Spec {
            key: "drop_height_mm",
            unit: "mm",
            default: "100",
            kind: Kind::Number {
                min: 0.0,
                open_min: true,
                max: 5000.0,
                open_max: false,
            },
            doc: "",
        },
        Spec {
            key: "plate",
            unit: "",
            default: "steel",
            kind: Kind::Choice(&["steel", "pmma"]),
            doc: "",
        },
        Spec {
            key: "seed_plate.restitution",
            unit: "1",
            default: "measured",
            kind: Kind::Number {
                min: 0.0,
                open_min: true,
                max: 1.0,
                open_max: false,
            },
            doc: "",
        },
    ];

    #[test]
    fn one_run_spelled_two_ways_has_one_canonical_set() {
        let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
        let none = |_: &str| None;
        let a = canonical_sets(
            SPECS,
            &s(&[
                "seed_plate.restitution=0.50",
                "drop_height_mm=100",
                "plate=steel",
            ]),
            &none,
        );
        let b = canonical_sets(SPECS, &s(&["seed_plate.restitution=5e-1"]), &none);
        assert_eq!(a, s(&["seed_plate.restitution=0.5"]));
        assert_eq!(a, b);
        // The keyword default given by name is the default too.
        assert_eq!(
            canonical_sets(
                SPECS,
                &s(&["seed_plate.restitution=measured", "plate=pmma"]),
                &none
            ),
            s(&["plate=pmma"])
        );
        // The keyword's value given as a number is the default too, to the bit; a number
        // one ulp away, or a keyword the rig cannot tell, is not.
        let measured = |k: &str| (k == "seed_plate.restitution").then_some(0.45);
        let given = |x: f64| s(&["plate=pmma", &format!("seed_plate.restitution={x}")]);
        assert_eq!(
            canonical_sets(SPECS, &given(0.45), &measured),
            s(&["plate=pmma"])
        );
        let next = f64::from_bits(0.45f64.to_bits() + 1);
        assert_eq!(canonical_sets(SPECS, &given(next), &measured), given(next));
        assert_eq!(canonical_sets(SPECS, &given(0.45), &none), given(0.45));
        // What the run refuses is left as written (sorted), for the run's own message.
        for bad in [
            s(&["drop_height_mm=70", "drop_height_mm=80"]),
            s(&["drop_height_mm=-1", "plate=steel"]),
            s(&["plate=steel", "drop_hieght_mm=5"]),
            s(&["plate=steel", "drop_height_mm=50,100"]),
        ] {
            let mut sorted = bad.clone();
            sorted.sort();
            assert_eq!(canonical_sets(SPECS, &bad, &none), sorted, "{bad:?}");
        }
    }

    #[test]
    fn flags_override_the_config_and_errors_name_field_value_range() {
        let v = resolve(
            SPECS,
            "free-fall",
            Some("drop_height_mm = 50\n[seed_plate]\nrestitution = 0.5\n"),
            &["drop_height_mm=70".into()],
        )
        .unwrap();
        assert_eq!(number(&v, "drop_height_mm"), Some(70.0));
        assert_eq!(number(&v, "seed_plate.restitution"), Some(0.5));
        let e = resolve(SPECS, "free-fall", None, &["drop_hieght_mm=5".into()]).unwrap_err();
        assert!(e.contains("closest: drop_height_mm"), "{e}");
        let e = resolve(
            SPECS,
            "free-fall",
            None,
            &["seed_plate.restitution=1.5".into()],
        )
        .unwrap_err();
        assert!(
            e.contains("seed_plate.restitution = 1.5") && e.contains("(0, 1]"),
            "{e}"
        );
        let e = resolve(SPECS, "free-fall", Some("plate = 3\n"), &[]).unwrap_err();
        assert!(e.contains("plate = \"3\" is not valid"), "{e}");
        let e = resolve(SPECS, "free-fall", Some("plate = [1]\n"), &[]).unwrap_err();
        assert!(e.contains("wrong type"), "{e}");
    }
}
