//! Small error enums, in the manner of smoltcp: every variant carries the numbers a user needs.

use core::fmt;

/// A parameter outside its valid range: names the field, the value and the range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamError {
    /// Name of the offending field, as a user would spell it.
    pub field: &'static str,
    /// The value that was given.
    pub value: f64,
    /// Human-readable valid range, e.g. `"(0, 1]"`.
    pub range: &'static str,
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} = {} is outside the valid range {}",
            self.field, self.value, self.range
        )
    }
}

/// Check `lo < value <= hi` style ranges without repeating the error construction everywhere.
pub(crate) fn check(
    field: &'static str,
    value: f64,
    ok: bool,
    range: &'static str,
) -> Result<f64, ParamError> {
    if ok && value.is_finite() {
        Ok(value)
    } else {
        Err(ParamError {
            field,
            value,
            range,
        })
    }
}

/// Errors while building a world (before any step runs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Error {
    /// A caller-supplied buffer is full.
    Capacity {
        /// Which buffer (`"bodies"`, `"spheres"`, `"walls"`, ...).
        what: &'static str,
        /// Its capacity.
        capacity: usize,
    },
    /// A parameter is out of range.
    Param(ParamError),
    /// Two materials of the table have no interaction (restitution, friction) set.
    MissingInteraction {
        /// First material.
        a: u8,
        /// Second material.
        b: u8,
    },
    /// A sphere or wall names a material index that the table does not hold.
    UnknownMaterial {
        /// The index given.
        index: usize,
        /// Number of materials in the table.
        count: usize,
    },
}

impl From<ParamError> for Error {
    fn from(e: ParamError) -> Self {
        Error::Param(e)
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Capacity { what, capacity } => {
                write!(f, "capacity exceeded: {what} holds at most {capacity}")
            }
            Error::Param(p) => p.fmt(f),
            Error::MissingInteraction { a, b } => {
                write!(
                    f,
                    "materials {a} and {b} have no interaction set (set_pair)"
                )
            }
            Error::UnknownMaterial { index, count } => {
                write!(
                    f,
                    "material index {index} is not in the table (valid: 0..{count})"
                )
            }
        }
    }
}

/// The other party of a contact named in a diagnosis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Partner {
    /// Another sphere, by index.
    Sphere(u32),
    /// A wall, by index.
    Wall(u16),
}

impl fmt::Display for Partner {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Partner::Sphere(j) => write!(f, "sphere {j}"),
            Partner::Wall(w) => write!(f, "wall {w}"),
        }
    }
}

/// Why a time step failed. The world is left in the state of the failed step, for inspection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StepError {
    /// A body's position or velocity became NaN or infinite.
    NonFinite {
        /// Body index.
        body: u32,
        /// Step counter at which it was detected.
        step: u64,
    },
    /// An overlap grew beyond the configured fraction of the smaller radius: the time step is too
    /// large for the stiffness, or bodies were placed inside each other.
    Overlap {
        /// Sphere index.
        sphere: u32,
        /// The sphere or wall it overlaps.
        partner: Partner,
        /// Overlap divided by the smaller radius.
        fraction: f64,
        /// Step counter.
        step: u64,
    },
    /// The pair list is full; the world needs a larger contact buffer.
    Capacity {
        /// Which buffer.
        what: &'static str,
        /// Its capacity.
        capacity: usize,
    },
}

impl fmt::Display for StepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StepError::NonFinite { body, step } => {
                write!(
                    f,
                    "body {body} has a non-finite position or velocity at step {step}"
                )
            }
            StepError::Overlap {
                sphere,
                partner,
                fraction,
                step,
            } => write!(
                f,
                "sphere {sphere} overlaps {partner} by {:.1} % of its radius at step {step}",
                fraction * 100.0
            ),
            StepError::Capacity { what, capacity } => {
                write!(
                    f,
                    "capacity exceeded during the step: {what} holds at most {capacity}"
                )
            }
        }
    }
}
