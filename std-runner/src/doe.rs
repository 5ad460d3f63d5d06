//! Design of experiments: screening designs, their analysis, the path of steepest ascent and
//! second-order response surfaces, as used to calibrate DEM parameters against a measured
//! response (for example the maximum shear strength of a direct shear test).
//!
//! The workflow this module supports:
//!
//! 1. a Plackett–Burman screening design ([`plackett_burman`], [`design_table`]);
//! 2. the analysis of its results ([`read_results_csv`], [`anova_two_level`]);
//! 3. a path of steepest ascent along the significant factors ([`steepest_ascent`]) and the
//!    search for the point whose response matches the measurement ([`bracket`]);
//! 4. a Box–Behnken or central composite design around that point ([`box_behnken`],
//!    [`central_composite`]), a full quadratic model ([`fit_quadratic`]) and the factor
//!    setting that matches one or more measured responses ([`optimise`]).
//!
//! # Conventions
//!
//! * Coded levels: −1 is the low and +1 the high level of a factor. Physical units map linearly,
//!   centre ↔ 0 (see [`decode`] and [`encode`]).
//! * The *effect* of a factor is `mean(y at +1) − mean(y at −1)`: the change of the response,
//!   in response units, when the factor goes from its low to its high level. The regression
//!   *coefficient* in coded units is half of it.
//! * For a balanced two-level design the sum of squares of a factor is the contrast form
//!   `SS = (Σ xᵢ yᵢ)² / N = N · effect² / 4` with one degree of freedom.
//! * The unassigned ("dummy") columns of a Plackett–Burman design carry no factor, so their
//!   sums of squares, pooled, estimate the error (one degree of freedom each). This is the
//!   convention of the screening study this module reproduces; without dummies the error is the
//!   pure error of replicated runs or, failing that, the residual of the main-effects model.
//! * p-values are upper-tail probabilities of the F distribution,
//!   `p = 1 − F_cdf(F; 1, df_error)`.
//!
//! # References
//!
//! * R. L. Plackett and J. P. Burman, "The design of optimum multifactorial experiments",
//!   *Biometrika* 33 (1946) 305–325 — the cyclic generators used by [`plackett_burman`].
//! * D. C. Montgomery, *Design and Analysis of Experiments*, Wiley — two-level factorial
//!   designs, Plackett–Burman designs and response surface methodology (method of steepest
//!   ascent, §11.2 of the 8th edition; central composite and Box–Behnken designs).
//! * G. E. P. Box and D. W. Behnken, "Some new three level designs for the study of quantitative
//!   variables", *Technometrics* 2 (1960) 455–475.

use std::collections::BTreeMap;
use std::fmt;

use serde::Serialize;
use statrs::distribution::{ContinuousCDF, FisherSnedecor};

// ------------------------------------------------------------------------------------------------
// Errors
// ------------------------------------------------------------------------------------------------

/// Everything that can go wrong while building or analysing a design. The `Display` text is a
/// sentence meant for users: it names the line, column, factor or value at fault.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum DoeError {
    /// No Plackett–Burman generator is built in for this number of runs.
    UnsupportedRuns {
        /// The number of runs asked for.
        runs: usize,
    },
    /// More factors and dummy columns were asked for than the design has columns.
    TooManyColumns {
        /// Number of factors.
        factors: usize,
        /// Number of dummy columns.
        dummies: usize,
        /// Runs of the design (it has `runs − 1` columns).
        runs: usize,
    },
    /// There is no factor to design or analyse.
    NoFactors,
    /// A factor or column name cannot be used.
    InvalidName {
        /// The name.
        name: String,
        /// Why it cannot be used.
        reason: &'static str,
    },
    /// A name appears twice where names must be distinct.
    Duplicate {
        /// The repeated name.
        name: String,
        /// Where it was repeated, e.g. "the header".
        context: &'static str,
    },
    /// A factor level is NaN or infinite.
    NonFiniteLevel {
        /// Factor name.
        name: String,
        /// The offending level.
        value: f64,
    },
    /// The low level of a factor is not below its high level.
    BadRange {
        /// Factor name.
        name: String,
        /// Low level.
        low: f64,
        /// High level.
        high: f64,
    },
    /// The results text has no header row.
    EmptyFile,
    /// The CSV reader stopped (it names the line).
    Malformed {
        /// The reader's sentence.
        message: String,
    },
    /// The results text has a header but no data rows.
    NoDataRows,
    /// A header cell is empty.
    EmptyHeaderCell {
        /// 1-based line number.
        line: usize,
        /// 1-based column number.
        column: usize,
    },
    /// A data row has a different number of cells than the header.
    RaggedRow {
        /// 1-based line number.
        line: usize,
        /// Cells found on the line.
        found: usize,
        /// Columns in the header.
        expected: usize,
    },
    /// A data cell is empty.
    MissingCell {
        /// 1-based line number.
        line: usize,
        /// 1-based column number.
        column: usize,
        /// Column name.
        name: String,
    },
    /// A data cell is not a number.
    NotANumber {
        /// 1-based line number.
        line: usize,
        /// 1-based column number.
        column: usize,
        /// Column name.
        name: String,
        /// The cell as written.
        text: String,
    },
    /// A data cell is NaN or infinite.
    NonFiniteCell {
        /// 1-based line number.
        line: usize,
        /// 1-based column number.
        column: usize,
        /// Column name.
        name: String,
        /// The cell as written.
        text: String,
    },
    /// A value of a table built in code is NaN or infinite.
    NonFiniteValue {
        /// Column name.
        name: String,
        /// 1-based row number.
        row: usize,
    },
    /// A column that was asked for does not exist.
    UnknownColumn {
        /// The name asked for.
        name: String,
        /// The names that exist.
        available: Vec<String>,
    },
    /// A factor column does not have exactly two distinct values.
    NotTwoLevel {
        /// Column name.
        name: String,
        /// How many distinct values it has.
        distinct: usize,
    },
    /// A factor column has different numbers of runs at its two levels.
    Unbalanced {
        /// Column name.
        name: String,
        /// Runs at the low level.
        low_runs: usize,
        /// Runs at the high level.
        high_runs: usize,
    },
    /// The response has the same value in every run.
    ConstantResponse {
        /// Response name.
        name: String,
    },
    /// No dummy columns, no replicated runs and no residual degrees of freedom.
    NoErrorTerm {
        /// Runs.
        runs: usize,
        /// Factors in the model.
        factors: usize,
    },
    /// The error term has a zero sum of squares, so F ratios are undefined.
    ZeroErrorTerm {
        /// Where the error term came from.
        error_source: ErrorSource,
    },
    /// No factor is significant at the chosen level.
    NothingSignificant {
        /// The significance level.
        alpha: f64,
        /// The smallest p-value of all factors.
        smallest_p: f64,
        /// The factor with that p-value.
        factor: String,
    },
    /// A factor on the path of steepest ascent has no level range.
    MissingLevels {
        /// Factor name.
        name: String,
    },
    /// An argument is outside its valid range.
    OutOfRange {
        /// What the argument is.
        what: &'static str,
        /// Its value, as text.
        value: String,
        /// The valid range, in words.
        valid: String,
    },
    /// Two inputs that must agree in length do not.
    LengthMismatch {
        /// What was counted.
        what: &'static str,
        /// The length required.
        expected: usize,
        /// The length found.
        found: usize,
    },
    /// Fewer runs than model terms.
    TooFewRuns {
        /// Runs.
        runs: usize,
        /// Terms of the model.
        terms: usize,
    },
    /// The normal equations are singular: the design cannot estimate every term.
    Singular {
        /// Terms of the model.
        terms: usize,
    },
    /// The F distribution could not be built for these degrees of freedom.
    Distribution {
        /// Numerator degrees of freedom.
        df1: f64,
        /// Denominator degrees of freedom.
        df2: f64,
    },
}

impl fmt::Display for DoeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::UnsupportedRuns { runs } => write!(
                f,
                "a Plackett–Burman design with {runs} runs is not available: choose 12, 20 or 24 runs"
            ),
            Self::TooManyColumns {
                factors,
                dummies,
                runs,
            } => write!(
                f,
                "{factors} factors and {dummies} dummy columns need {} columns, but a {runs}-run \
                 Plackett–Burman design has only {}",
                factors + dummies,
                runs.saturating_sub(1)
            ),
            Self::NoFactors => write!(
                f,
                "there are no factors: every column is the response, a dummy or a bookkeeping \
                 column (run, seed, replicate)"
            ),
            Self::InvalidName { name, reason } => {
                write!(f, "the name '{name}' cannot be used: {reason}")
            }
            Self::Duplicate { name, context } => {
                write!(f, "'{name}' appears more than once in {context}")
            }
            Self::NonFiniteLevel { name, value } => write!(
                f,
                "factor '{name}': the level {value} is not a finite number"
            ),
            Self::BadRange { name, low, high } => write!(
                f,
                "factor '{name}': the low level {low} must be below the high level {high}"
            ),
            Self::Malformed { message } => write!(f, "{message}"),
            Self::EmptyFile => write!(
                f,
                "the results file is empty: it needs a header row of column names and at least one \
                 data row"
            ),
            Self::NoDataRows => write!(f, "the results file has a header but no data rows"),
            Self::EmptyHeaderCell { line, column } => write!(
                f,
                "line {line}, column {column}: the header cell is empty; every column needs a name"
            ),
            Self::RaggedRow {
                line,
                found,
                expected,
            } => write!(
                f,
                "line {line} has {found} cells but the header has {expected} columns"
            ),
            Self::MissingCell { line, column, name } => {
                write!(
                    f,
                    "line {line}, column {column} ({name}): the cell is empty"
                )
            }
            Self::NotANumber {
                line,
                column,
                name,
                text,
            } => write!(
                f,
                "line {line}, column {column} ({name}): '{text}' is not a number"
            ),
            Self::NonFiniteCell {
                line,
                column,
                name,
                text,
            } => write!(
                f,
                "line {line}, column {column} ({name}): '{text}' is not a finite number of at \
                 most {MAX_CELL:e} in size (the analysis squares it)"
            ),
            Self::NonFiniteValue { name, row } => write!(
                f,
                "column '{name}', row {row}: the value is not a finite number"
            ),
            Self::UnknownColumn { name, available } => write!(
                f,
                "there is no column '{name}'; the columns are: {}",
                available.join(", ")
            ),
            Self::NotTwoLevel { name, distinct } => write!(
                f,
                "column '{name}' has {distinct} distinct values, but a two-level factor needs \
                 exactly 2 (name it as the response or a dummy, or call it 'seed' or 'replicate', \
                 if it is not a factor)"
            ),
            Self::Unbalanced {
                name,
                low_runs,
                high_runs,
            } => write!(
                f,
                "column '{name}' is unbalanced: {low_runs} runs at its low level and {high_runs} \
                 at its high level; the analysis needs equal numbers"
            ),
            Self::ConstantResponse { name } => write!(
                f,
                "the response '{name}' has the same value in every run, so there is nothing to \
                 analyse"
            ),
            Self::NoErrorTerm { runs, factors } => write!(
                f,
                "there is no error term: {runs} runs and {factors} factors leave no residual \
                 degrees of freedom, no run is replicated and no dummy columns were given"
            ),
            Self::ZeroErrorTerm { error_source } => write!(
                f,
                "the error term ({error_source}) has a zero sum of squares, so the F ratios are \
                 undefined; replicated simulations need different seeds"
            ),
            Self::NothingSignificant {
                alpha,
                smallest_p,
                factor,
            } => write!(
                f,
                "no factor is significant at alpha = {alpha}: the smallest p-value is {} for \
                 '{factor}'",
                significant_digits(*smallest_p, 4)
            ),
            Self::MissingLevels { name } => write!(
                f,
                "the significant factor '{name}' has no level range: give its low and high levels"
            ),
            Self::OutOfRange { what, value, valid } => {
                write!(f, "{what} = {value} is out of range: {valid}")
            }
            Self::LengthMismatch {
                what,
                expected,
                found,
            } => write!(f, "{what}: expected {expected}, found {found}"),
            Self::TooFewRuns { runs, terms } => write!(
                f,
                "{runs} runs cannot fit a model with {terms} terms: at least {terms} runs are needed"
            ),
            Self::Singular { terms } => write!(
                f,
                "the design cannot estimate all {terms} terms of the model (the normal equations \
                 are singular): add centre points or runs"
            ),
            Self::Distribution { df1, df2 } => write!(
                f,
                "the F distribution with ({df1}, {df2}) degrees of freedom is undefined"
            ),
        }
    }
}

impl std::error::Error for DoeError {}

// ------------------------------------------------------------------------------------------------
// Plackett–Burman designs
// ------------------------------------------------------------------------------------------------

/// First rows of the Plackett & Burman (1946) cyclic designs (+1 = high, −1 = low).
const PB12: [i8; 11] = [1, 1, -1, 1, 1, 1, -1, -1, -1, 1, -1];
const PB20: [i8; 19] = [
    1, 1, -1, -1, 1, 1, 1, 1, -1, 1, -1, 1, -1, -1, -1, -1, 1, 1, -1,
];
const PB24: [i8; 23] = [
    1, 1, 1, 1, 1, -1, 1, -1, 1, 1, -1, -1, 1, 1, -1, -1, 1, -1, 1, -1, -1, -1, -1,
];

/// The Plackett–Burman design with `runs` runs (12, 20 or 24) in coded levels (±1): `runs`
/// rows of `runs − 1` columns.
///
/// Row 1 is the published generator; each following row is the previous one shifted one place
/// to the right (cyclically), and the last row is all −1. Every column is balanced (as many +1
/// as −1) and every pair of columns is orthogonal.
///
/// The run order is the standard cyclic one. Published tables often list the runs in another
/// (randomised) order — the 12-run table of the screening study this module reproduces holds
/// exactly these rows, shuffled — which does not change the analysis.
///
/// # Errors
///
/// [`DoeError::UnsupportedRuns`] for any other number of runs.
pub fn plackett_burman(runs: usize) -> Result<Vec<Vec<i8>>, DoeError> {
    let generator: &[i8] = match runs {
        12 => &PB12,
        20 => &PB20,
        24 => &PB24,
        _ => return Err(DoeError::UnsupportedRuns { runs }),
    };
    let m = generator.len();
    // Row i, column j holds generator[j − i (mod m)]: row i is row 0 shifted right i times.
    let mut design: Vec<Vec<i8>> = (0..m)
        .map(|i| (0..m).map(|j| generator[(j + m - i) % m]).collect())
        .collect();
    design.push(vec![-1; m]);
    Ok(design)
}

/// A factor of an experiment with its low and high levels in physical units.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Factor {
    /// Name, used as the column name.
    pub name: String,
    /// Low level (coded −1).
    pub low: f64,
    /// High level (coded +1).
    pub high: f64,
}

impl Factor {
    /// A factor named `name` varied between `low` and `high`.
    pub fn new(name: impl Into<String>, low: f64, high: f64) -> Self {
        Self {
            name: name.into(),
            low,
            high,
        }
    }
}

/// A screening design ready to run: one row per run, factor levels in physical units and dummy
/// columns as −1/+1.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignTable {
    /// Column names: the factors, then the dummies `I1`..`Ik`.
    pub columns: Vec<String>,
    /// Coded levels (±1), one row per run.
    pub coded: Vec<Vec<i8>>,
    /// Levels in physical units (dummies as −1/+1), one row per run.
    pub rows: Vec<Vec<f64>>,
}

impl DesignTable {
    /// The table as CSV: a header `run,<names...>` and one line per run, numbers written with
    /// Rust's shortest round-trip formatting (0.3 prints as `0.3`, 300.0 as `300`).
    pub fn to_csv(&self) -> String {
        let mut out = String::from("run");
        for name in &self.columns {
            out.push(',');
            out.push_str(name);
        }
        out.push('\n');
        for (i, row) in self.rows.iter().enumerate() {
            out.push_str(&(i + 1).to_string());
            for value in row {
                out.push(',');
                out.push_str(&value.to_string());
            }
            out.push('\n');
        }
        out
    }
}

/// Assigns `factors` to the first columns of the `runs`-run Plackett–Burman design and
/// `dummies` dummy columns, named `I1`..`Ik`, to the next ones; the remaining columns are
/// dropped.
///
/// # Errors
///
/// [`DoeError::UnsupportedRuns`], [`DoeError::NoFactors`], [`DoeError::TooManyColumns`] when
/// `factors + dummies > runs − 1`, [`DoeError::NonFiniteLevel`], [`DoeError::BadRange`] when a
/// low level is not below its high level, and [`DoeError::InvalidName`] /
/// [`DoeError::Duplicate`] for names that would not survive a round trip through CSV.
pub fn design_table(
    factors: &[Factor],
    runs: usize,
    dummies: usize,
) -> Result<DesignTable, DoeError> {
    let design = plackett_burman(runs)?;
    if factors.is_empty() {
        return Err(DoeError::NoFactors);
    }
    if factors.len() + dummies > runs - 1 {
        return Err(DoeError::TooManyColumns {
            factors: factors.len(),
            dummies,
            runs,
        });
    }
    let mut columns = Vec::with_capacity(factors.len() + dummies);
    for factor in factors {
        check_levels(factor)?;
        columns.push(factor.name.clone());
    }
    columns.extend((1..=dummies).map(|d| format!("I{d}")));
    check_names(&columns)?;

    let coded: Vec<Vec<i8>> = design
        .iter()
        .map(|row| row[..columns.len()].to_vec())
        .collect();
    let rows = coded
        .iter()
        .map(|row| {
            row.iter()
                .enumerate()
                .map(|(j, &c)| match factors.get(j) {
                    Some(factor) if c > 0 => factor.high,
                    Some(factor) => factor.low,
                    None => f64::from(c),
                })
                .collect()
        })
        .collect();
    Ok(DesignTable {
        columns,
        coded,
        rows,
    })
}

/// Levels must be finite and ordered.
fn check_levels(factor: &Factor) -> Result<(), DoeError> {
    for value in [factor.low, factor.high] {
        if !value.is_finite() {
            return Err(DoeError::NonFiniteLevel {
                name: factor.name.clone(),
                value,
            });
        }
    }
    if factor.low >= factor.high {
        return Err(DoeError::BadRange {
            name: factor.name.clone(),
            low: factor.low,
            high: factor.high,
        });
    }
    Ok(())
}

/// Column names must read back unchanged from the CSV that [`DesignTable::to_csv`] writes.
fn check_names(names: &[String]) -> Result<(), DoeError> {
    for (i, name) in names.iter().enumerate() {
        let reason = if name.is_empty() {
            Some("it is empty")
        } else if name.trim() != name.as_str() {
            Some("it starts or ends with white space")
        } else if name.contains([',', '\t', '"', '\n', '\r']) {
            Some("it contains a comma, tab, quote or line break")
        } else if is_bookkeeping(name) {
            Some("run, seed and replicate are reserved for bookkeeping columns")
        } else {
            None
        };
        if let Some(reason) = reason {
            return Err(DoeError::InvalidName {
                name: name.clone(),
                reason,
            });
        }
        if names[..i].contains(name) {
            return Err(DoeError::Duplicate {
                name: name.clone(),
                context: "the factor and dummy names",
            });
        }
    }
    Ok(())
}

/// Columns that index runs rather than describe them.
fn is_bookkeeping(name: &str) -> bool {
    ["run", "seed", "replicate"]
        .iter()
        .any(|word| name.eq_ignore_ascii_case(word))
}

// ------------------------------------------------------------------------------------------------
// Results files
// ------------------------------------------------------------------------------------------------

/// A table of numeric results: named columns, one row per run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ResultsTable {
    /// Column names, in file order (without the `run` index column).
    pub columns: Vec<String>,
    /// Values, one row per run, in column order.
    pub rows: Vec<Vec<f64>>,
}

impl ResultsTable {
    /// Position of the column named exactly `name`.
    pub fn column_index(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }

    /// The values of the column named exactly `name`.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let j = self.column_index(name)?;
        Some(self.rows.iter().map(|row| row[j]).collect())
    }
}

/// Reads a results table: a header row of names, then one row of numbers per run.
///
/// Cells are separated by commas (or by tabs when the header has no comma) and quoted as
/// RFC 4180 says ([`crate::table`]: a quoted cell may hold the separator); surrounding white
/// space is removed. The Unicode minus sign `−` (U+2212), as printed in papers, reads as `-`.
/// Empty rows are skipped, a leading byte-order mark is ignored, and a column named `run` (any
/// case) is dropped as an index.
///
/// # Errors
///
/// Errors carry the 1-based line and column and the column name, e.g.
/// `line 5, column 13 (Y): 'abc' is not a number`: [`DoeError::EmptyFile`],
/// [`DoeError::EmptyHeaderCell`], [`DoeError::Duplicate`], [`DoeError::NoDataRows`],
/// [`DoeError::RaggedRow`], [`DoeError::MissingCell`], [`DoeError::NotANumber`] and
/// [`DoeError::NonFiniteCell`] (NaN, infinities, overflow), and [`DoeError::Malformed`] should
/// the CSV reader itself stop.
pub fn read_results_csv(text: &str) -> Result<ResultsTable, DoeError> {
    let table = crate::table::read(text, crate::table::delimiter_of(text))
        .map_err(|message| DoeError::Malformed { message })?
        .ok_or(DoeError::EmptyFile)?;
    let (header_line, names) = (table.header_line, table.header);
    for (j, name) in names.iter().enumerate() {
        if name.is_empty() {
            return Err(DoeError::EmptyHeaderCell {
                line: header_line,
                column: j + 1,
            });
        }
        if names[..j].contains(name) {
            return Err(DoeError::Duplicate {
                name: name.clone(),
                context: "the header",
            });
        }
    }
    let kept: Vec<usize> = (0..names.len())
        .filter(|&j| !names[j].eq_ignore_ascii_case("run"))
        .collect();

    let mut rows = Vec::new();
    for crate::table::Row { line, cells } in table.rows {
        if cells.len() != names.len() {
            return Err(DoeError::RaggedRow {
                line,
                found: cells.len(),
                expected: names.len(),
            });
        }
        let mut row = Vec::with_capacity(kept.len());
        for &j in &kept {
            row.push(parse_cell(&cells[j], line, j + 1, &names[j])?);
        }
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(DoeError::NoDataRows);
    }
    Ok(ResultsTable {
        columns: kept.iter().map(|&j| names[j].clone()).collect(),
        rows,
    })
}

/// The largest cell a results table takes: sums of squares of larger ones overflow a 64-bit float
/// (whose largest is 1.8e308) and would read as a constant response.
pub const MAX_CELL: f64 = 1e150;

/// Parses one numeric cell, accepting the Unicode minus sign.
fn parse_cell(cell: &str, line: usize, column: usize, name: &str) -> Result<f64, DoeError> {
    if cell.is_empty() {
        return Err(DoeError::MissingCell {
            line,
            column,
            name: name.to_string(),
        });
    }
    let value = cell
        .replace('\u{2212}', "-")
        .parse::<f64>()
        .map_err(|_| DoeError::NotANumber {
            line,
            column,
            name: name.to_string(),
            text: cell.to_string(),
        })?;
    if !value.is_finite() || value.abs() > MAX_CELL {
        return Err(DoeError::NonFiniteCell {
            line,
            column,
            name: name.to_string(),
            text: cell.to_string(),
        });
    }
    Ok(value)
}

// ------------------------------------------------------------------------------------------------
// Analysis of two-level designs
// ------------------------------------------------------------------------------------------------

/// Where the error term of an [`Anova`] comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum ErrorSource {
    /// The pooled sums of squares of the dummy columns (one degree of freedom each).
    #[serde(rename = "dummies")]
    Dummies,
    /// The variation within groups of replicated runs.
    #[serde(rename = "pure error")]
    PureError,
    /// What the main-effects model leaves unexplained.
    #[serde(rename = "residual")]
    Residual,
}

impl ErrorSource {
    /// The name used in JSON and messages: "dummies", "pure error" or "residual".
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Dummies => "dummies",
            Self::PureError => "pure error",
            Self::Residual => "residual",
        }
    }
}

impl fmt::Display for ErrorSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The main effect of one factor and its F test.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FactorEffect {
    /// Factor (column) name.
    pub name: String,
    /// `mean(y at high) − mean(y at low)`, in response units.
    pub effect: f64,
    /// Regression coefficient in coded units: `effect / 2`.
    pub coefficient: f64,
    /// Sum of squares (one degree of freedom).
    pub sum_of_squares: f64,
    /// `SS / MS_error`.
    pub f_value: f64,
    /// `P(F(1, df_error) > f_value)`.
    pub p_value: f64,
    /// The low level as found in the data (not serialised).
    #[serde(skip)]
    pub low: f64,
    /// The high level as found in the data (not serialised).
    #[serde(skip)]
    pub high: f64,
}

/// Pure error from replicated runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PureError {
    /// Sum of squares within groups of identical factor settings.
    pub sum_of_squares: f64,
    /// `Σ (nᵢ − 1)` over the groups.
    pub df: usize,
}

/// Analysis of variance of a two-level screening design (main effects only).
#[derive(Debug, Clone, Serialize)]
pub struct Anova {
    /// Response column.
    pub response: String,
    /// Number of runs.
    pub runs: usize,
    /// One entry per factor, in column order.
    pub factors: Vec<FactorEffect>,
    /// Degrees of freedom of the error term.
    pub error_df: usize,
    /// Sum of squares of the error term.
    pub error_sum_of_squares: f64,
    /// Where the error term comes from.
    pub error_source: ErrorSource,
    /// `Σ (y − ȳ)²`.
    pub total_sum_of_squares: f64,
    /// `SS_model / SS_total`, the model being the real factors (not the dummies).
    pub r_squared: f64,
    /// `1 − (SS_resid / df_resid) / (SS_total / (N − 1))`; `None` without residual degrees of
    /// freedom.
    pub adj_r_squared: Option<f64>,
    /// `1 − PRESS / SS_total` from the leverages of the main-effects model; `None` when a run
    /// has leverage 1 or the model cannot be fitted.
    pub pred_r_squared: Option<f64>,
    /// Caveats for the reader (few error degrees of freedom, correlated columns, ...).
    pub warnings: Vec<String>,
    /// Pure error, when some runs are replicated, even if another error term was used (not
    /// serialised).
    #[serde(skip)]
    pub pure_error: Option<PureError>,
}

impl Anova {
    /// The factors by decreasing |effect| (Pareto order).
    pub fn ranked(&self) -> Vec<&FactorEffect> {
        let mut ranked: Vec<&FactorEffect> = self.factors.iter().collect();
        ranked.sort_by(|a, b| b.effect.abs().total_cmp(&a.effect.abs()));
        ranked
    }

    /// The factors with `p < alpha`, by decreasing |effect|.
    pub fn significant(&self, alpha: f64) -> Vec<&FactorEffect> {
        self.ranked()
            .into_iter()
            .filter(|factor| factor.p_value < alpha)
            .collect()
    }

    /// The factor named `name`.
    pub fn factor(&self, name: &str) -> Option<&FactorEffect> {
        self.factors.iter().find(|factor| factor.name == name)
    }

    /// Mean square of the error term.
    pub fn mean_square_error(&self) -> f64 {
        self.error_sum_of_squares / self.error_df as f64
    }
}

/// A two-level column coded to ±1.
struct CodedColumn {
    name: String,
    low: f64,
    high: f64,
    x: Vec<f64>,
}

/// Main-effects analysis of variance of a two-level design.
///
/// Every column other than `response`, the `dummies` and bookkeeping columns (`run`, `seed`,
/// `replicate`, any case) is a factor. A factor's two levels are read from its values; the
/// lower is coded −1, the higher +1. Effects and sums of squares use the contrast form, which
/// requires balanced columns (checked) and is exact for orthogonal designs (a warning names
/// any pair of columns that is not orthogonal).
///
/// The error term is, in order of preference: the pooled dummy columns when `dummies` is not
/// empty (the screening convention; pure error from replicates, if any, is then still reported
/// in [`Anova::pure_error`] and the warnings); the pure error of replicated factor settings;
/// the residual of the main-effects model. `F = SS / MS_error` and
/// `p = 1 − F_cdf(F; 1, df_error)`.
///
/// When the error term has fewer than 5 degrees of freedom a warning states the smallest
/// |effect| detectable at 5 % significance, `sqrt(4 · F_crit(0.95; 1, df) · MS_error / N)`.
///
/// # Errors
///
/// [`DoeError::UnknownColumn`], [`DoeError::Duplicate`] (response or dummy named twice),
/// [`DoeError::NoFactors`], [`DoeError::LengthMismatch`] / [`DoeError::NonFiniteValue`] for
/// malformed tables, [`DoeError::NotTwoLevel`], [`DoeError::Unbalanced`],
/// [`DoeError::ConstantResponse`], [`DoeError::NoErrorTerm`] and [`DoeError::ZeroErrorTerm`].
pub fn anova_two_level(
    table: &ResultsTable,
    response: &str,
    dummies: &[String],
) -> Result<Anova, DoeError> {
    let find = |name: &str| {
        table
            .column_index(name)
            .ok_or_else(|| DoeError::UnknownColumn {
                name: name.to_string(),
                available: table.columns.clone(),
            })
    };
    let y_index = find(response)?;
    let mut dummy_indices = Vec::with_capacity(dummies.len());
    for dummy in dummies {
        let j = find(dummy.as_str())?;
        if j == y_index || dummy_indices.contains(&j) {
            return Err(DoeError::Duplicate {
                name: dummy.clone(),
                context: "the response and dummy columns",
            });
        }
        dummy_indices.push(j);
    }
    validate_table(table)?;

    let factor_indices: Vec<usize> = (0..table.columns.len())
        .filter(|&j| {
            j != y_index && !dummy_indices.contains(&j) && !is_bookkeeping(&table.columns[j])
        })
        .collect();
    if factor_indices.is_empty() {
        return Err(DoeError::NoFactors);
    }
    let factors = factor_indices
        .iter()
        .map(|&j| code_column(table, j))
        .collect::<Result<Vec<_>, _>>()?;
    let dummy_columns = dummy_indices
        .iter()
        .map(|&j| code_column(table, j))
        .collect::<Result<Vec<_>, _>>()?;

    let y: Vec<f64> = table.rows.iter().map(|row| row[y_index]).collect();
    let runs = y.len();
    let n = runs as f64;
    let mean = y.iter().sum::<f64>() / n;
    let total_ss: f64 = y.iter().map(|v| (v - mean).powi(2)).sum();
    let sum_sq: f64 = y.iter().map(|v| v * v).sum();
    if total_ss <= f64::EPSILON * f64::EPSILON * sum_sq {
        return Err(DoeError::ConstantResponse {
            name: response.to_string(),
        });
    }

    // Contrast form: with Σx² = N, effect = 2·Σxy/N and SS = (Σxy)²/N.
    let effect_and_ss = |x: &[f64]| {
        let contrast: f64 = x.iter().zip(&y).map(|(a, b)| a * b).sum();
        (2.0 * contrast / n, contrast * contrast / n)
    };
    let k = factors.len();
    let model_ss: f64 = factors
        .iter()
        .map(|c| effect_and_ss(c.x.as_slice()).1)
        .sum();
    let residual_ss = (total_ss - model_ss).max(0.0);
    let residual_df = runs.checked_sub(1 + k).filter(|&df| df > 0);

    let mut warnings = Vec::new();
    orthogonality_warning(&factors, &dummy_columns, &mut warnings);

    let pure_error = pure_error_of(&factors, &y);
    let (error_source, error_ss, error_df) = if !dummy_columns.is_empty() {
        let ss: f64 = dummy_columns
            .iter()
            .map(|c| effect_and_ss(c.x.as_slice()).1)
            .sum();
        if let Some(pe) = pure_error {
            warnings.push(format!(
                "replicated runs give a pure-error estimate too (SS = {}, {} df); the dummy \
                 columns were used as the error term",
                significant_digits(pe.sum_of_squares, 4),
                pe.df
            ));
        }
        (ErrorSource::Dummies, ss, dummy_columns.len())
    } else if let Some(pe) = pure_error {
        (ErrorSource::PureError, pe.sum_of_squares, pe.df)
    } else if let Some(df) = residual_df {
        (ErrorSource::Residual, residual_ss, df)
    } else {
        return Err(DoeError::NoErrorTerm { runs, factors: k });
    };
    if error_ss <= f64::EPSILON * total_ss {
        return Err(DoeError::ZeroErrorTerm { error_source });
    }
    let mse = error_ss / error_df as f64;
    let dist = f_distribution(1.0, error_df as f64)?;

    let effects = factors
        .iter()
        .map(|c| {
            let (effect, ss) = effect_and_ss(c.x.as_slice());
            let f_value = ss / mse;
            FactorEffect {
                name: c.name.clone(),
                effect,
                coefficient: effect / 2.0,
                sum_of_squares: ss,
                f_value,
                p_value: upper_tail(&dist, f_value),
                low: c.low,
                high: c.high,
            }
        })
        .collect();

    if error_df < 5 {
        let f_crit = f_critical(&dist, 0.95);
        let min_effect = (4.0 * f_crit * mse / n).sqrt();
        let unit = if error_df == 1 { "degree" } else { "degrees" };
        warnings.push(format!(
            "the error term has only {error_df} {unit} of freedom: at 5 % significance only \
             effects with |effect| > {} can be detected (F crit {} × MS error {}); add runs, \
             replicates or dummy columns for a sharper test",
            significant_digits(min_effect, 4),
            significant_digits(f_crit, 4),
            significant_digits(mse, 4)
        ));
    }

    let adj_r_squared =
        residual_df.map(|df| 1.0 - (residual_ss / df as f64) / (total_ss / (n - 1.0)));
    Ok(Anova {
        response: response.to_string(),
        runs,
        factors: effects,
        error_df,
        error_sum_of_squares: error_ss,
        error_source,
        total_sum_of_squares: total_ss,
        r_squared: model_ss / total_ss,
        adj_r_squared,
        pred_r_squared: predicted_r_squared(&factors, &y, total_ss),
        warnings,
        pure_error,
    })
}

/// Tables built in code may be ragged or hold NaN; files read by [`read_results_csv`] cannot.
fn validate_table(table: &ResultsTable) -> Result<(), DoeError> {
    for (i, row) in table.rows.iter().enumerate() {
        if row.len() != table.columns.len() {
            return Err(DoeError::LengthMismatch {
                what: "values in a row of the results table",
                expected: table.columns.len(),
                found: row.len(),
            });
        }
        if let Some(j) = row.iter().position(|v| !v.is_finite()) {
            return Err(DoeError::NonFiniteValue {
                name: table.columns[j].clone(),
                row: i + 1,
            });
        }
    }
    Ok(())
}

/// `-0.0` and `0.0` are the same level.
fn canonical(value: f64) -> f64 {
    if value == 0.0 { 0.0 } else { value }
}

/// Codes a two-level, balanced column to ±1.
fn code_column(table: &ResultsTable, j: usize) -> Result<CodedColumn, DoeError> {
    let name = &table.columns[j];
    let values: Vec<f64> = table.rows.iter().map(|row| canonical(row[j])).collect();
    let mut distinct = values.clone();
    distinct.sort_by(f64::total_cmp);
    distinct.dedup();
    if distinct.len() != 2 {
        return Err(DoeError::NotTwoLevel {
            name: name.clone(),
            distinct: distinct.len(),
        });
    }
    let (low, high) = (distinct[0], distinct[1]);
    let x: Vec<f64> = values
        .iter()
        .map(|&v| if v == high { 1.0 } else { -1.0 })
        .collect();
    let high_runs = x.iter().filter(|&&v| v > 0.0).count();
    let low_runs = x.len() - high_runs;
    if high_runs != low_runs {
        return Err(DoeError::Unbalanced {
            name: name.clone(),
            low_runs,
            high_runs,
        });
    }
    Ok(CodedColumn {
        name: name.clone(),
        low,
        high,
        x,
    })
}

/// Warns when coded columns are correlated: the contrast sums of squares then overlap.
fn orthogonality_warning(
    factors: &[CodedColumn],
    dummies: &[CodedColumn],
    warnings: &mut Vec<String>,
) {
    let columns: Vec<&CodedColumn> = factors.iter().chain(dummies).collect();
    let mut pairs = Vec::new();
    for (a, first) in columns.iter().enumerate() {
        for second in &columns[a + 1..] {
            let dot: f64 = first.x.iter().zip(&second.x).map(|(p, q)| p * q).sum();
            if dot != 0.0 {
                pairs.push(format!("{} and {} ({dot})", first.name, second.name));
            }
        }
    }
    if !pairs.is_empty() {
        let shown = pairs.len().min(3);
        let more = if pairs.len() > shown { ", ..." } else { "" };
        warnings.push(format!(
            "columns are not orthogonal in {} pair(s) (coded dot products: {}{more}): their \
             effects are correlated and the sums of squares overlap",
            pairs.len(),
            pairs[..shown].join(", ")
        ));
    }
}

/// Groups runs by identical factor settings; `None` when no setting is repeated.
fn pure_error_of(factors: &[CodedColumn], y: &[f64]) -> Option<PureError> {
    let mut groups: BTreeMap<Vec<bool>, Vec<f64>> = BTreeMap::new();
    for (i, &value) in y.iter().enumerate() {
        let key: Vec<bool> = factors.iter().map(|c| c.x[i] > 0.0).collect();
        groups.entry(key).or_default().push(value);
    }
    let mut sum_of_squares = 0.0;
    let mut df = 0;
    for group in groups.values().filter(|g| g.len() > 1) {
        let mean = group.iter().sum::<f64>() / group.len() as f64;
        sum_of_squares += group.iter().map(|v| (v - mean).powi(2)).sum::<f64>();
        df += group.len() - 1;
    }
    (df > 0).then_some(PureError { sum_of_squares, df })
}

/// `1 − PRESS / SS_total` for the least-squares main-effects model `y = b0 + Σ bj xj`, with the
/// leverages `h_ii = xᵢᵀ (XᵀX)⁻¹ xᵢ` ((1 + k)/N for balanced orthogonal ±1 designs).
fn predicted_r_squared(factors: &[CodedColumn], y: &[f64], total_ss: f64) -> Option<f64> {
    let rows: Vec<Vec<f64>> = (0..y.len())
        .map(|i| {
            std::iter::once(1.0)
                .chain(factors.iter().map(|c| c.x[i]))
                .collect()
        })
        .collect();
    let (xtx, xty) = normal_equations(&rows, y);
    let beta = solve(&xtx, &xty)?;
    let mut press = 0.0;
    for (row, &value) in rows.iter().zip(y) {
        let leverage = dot(row, &solve(&xtx, row)?);
        if leverage >= 1.0 - 1e-9 {
            return None;
        }
        let residual = value - dot(row, &beta);
        press += (residual / (1.0 - leverage)).powi(2);
    }
    Some(1.0 - press / total_ss)
}

fn f_distribution(df1: f64, df2: f64) -> Result<FisherSnedecor, DoeError> {
    FisherSnedecor::new(df1, df2).map_err(|_| DoeError::Distribution { df1, df2 })
}

/// `P(F > f)`, clamped against round-off.
fn upper_tail(dist: &FisherSnedecor, f: f64) -> f64 {
    (1.0 - dist.cdf(f)).clamp(0.0, 1.0)
}

/// The `level` quantile of an F distribution by bisection on its CDF (robust and plenty fast
/// for a handful of calls).
pub fn f_critical(dist: &FisherSnedecor, level: f64) -> f64 {
    let mut high = 1.0;
    while dist.cdf(high) < level && high < 1e12 {
        high *= 2.0;
    }
    let mut low = 0.0;
    for _ in 0..200 {
        let mid = 0.5 * (low + high);
        if dist.cdf(mid) < level {
            low = mid;
        } else {
            high = mid;
        }
    }
    0.5 * (low + high)
}

/// `value` with `digits` significant digits (at least as many as the integer part needs).
fn significant_digits(value: f64, digits: usize) -> String {
    if value == 0.0 || !value.is_finite() {
        return value.to_string();
    }
    let magnitude = value.abs().log10().floor() as i64;
    let decimals = (digits as i64 - 1 - magnitude).max(0) as usize;
    format!("{value:.decimals$}")
}

// ------------------------------------------------------------------------------------------------
// Steepest ascent
// ------------------------------------------------------------------------------------------------

/// One point of a path: factor name and level in physical units.
pub type PathPoint = Vec<(String, f64)>;

/// The path of steepest ascent through the screened box (Montgomery, §11.2), as the screening
/// study ran it.
///
/// The significant factors (`p < alpha`) move together; the one with the largest |coefficient|
/// (the key factor) goes across its whole range in `points` equal steps, from the level with
/// the lower predicted response to the one with the higher (low → high for a positive
/// coefficient). Every other significant factor `j` moves `coefficient_j / |coefficient_key|`
/// coded units per coded unit of the path, with its sign, so the path follows the gradient of
/// the main-effects model. Factors in `levels` that are not significant stay at their centre.
/// Because no other coefficient is larger than the key one, every point lies inside the box.
///
/// Each point lists every factor of `levels`, in that order. The screening study used
/// `points = 5` for μs from 0.15 to 0.55.
///
/// # Errors
///
/// [`DoeError::OutOfRange`] for `alpha` outside (0, 1) or `points < 2`;
/// [`DoeError::UnknownColumn`] for a level name that is not a factor of `anova`;
/// [`DoeError::Duplicate`], [`DoeError::NonFiniteLevel`], [`DoeError::BadRange`] for bad
/// `levels`; [`DoeError::NothingSignificant`] (naming the smallest p-value) and
/// [`DoeError::MissingLevels`] for a significant factor without a range.
pub fn steepest_ascent(
    anova: &Anova,
    levels: &[Factor],
    alpha: f64,
    points: usize,
) -> Result<Vec<PathPoint>, DoeError> {
    if alpha.is_nan() || alpha <= 0.0 || alpha >= 1.0 {
        return Err(DoeError::OutOfRange {
            what: "alpha",
            value: alpha.to_string(),
            valid: "a significance level between 0 and 1".to_string(),
        });
    }
    if points < 2 {
        return Err(DoeError::OutOfRange {
            what: "points",
            value: points.to_string(),
            valid: "a path needs at least 2 points".to_string(),
        });
    }
    for (i, level) in levels.iter().enumerate() {
        if anova.factor(&level.name).is_none() {
            return Err(DoeError::UnknownColumn {
                name: level.name.clone(),
                available: anova.factors.iter().map(|f| f.name.clone()).collect(),
            });
        }
        if levels[..i].iter().any(|other| other.name == level.name) {
            return Err(DoeError::Duplicate {
                name: level.name.clone(),
                context: "the factor levels",
            });
        }
        check_levels(level)?;
    }
    let significant = anova.significant(alpha);
    let Some(key) = significant.first() else {
        return Err(
            match anova
                .factors
                .iter()
                .min_by(|a, b| a.p_value.total_cmp(&b.p_value))
            {
                Some(best) => DoeError::NothingSignificant {
                    alpha,
                    smallest_p: best.p_value,
                    factor: best.name.clone(),
                },
                None => DoeError::NoFactors,
            },
        );
    };
    if let Some(missing) = significant
        .iter()
        .find(|s| !levels.iter().any(|level| level.name == s.name))
    {
        return Err(DoeError::MissingLevels {
            name: missing.name.clone(),
        });
    }

    let scale = key.coefficient.abs();
    let path = (0..points)
        .map(|i| {
            // s runs from −1 to +1 along the path; the key factor sits at sign(b_key)·s.
            let s = -1.0 + 2.0 * i as f64 / (points - 1) as f64;
            levels
                .iter()
                .map(|level| {
                    let coded = significant
                        .iter()
                        .find(|f| f.name == level.name)
                        .map_or(0.0, |f| s * f.coefficient / scale);
                    (level.name.clone(), decode(coded, level.low, level.high))
                })
                .collect()
        })
        .collect();
    Ok(path)
}

/// The point a fraction `fraction` (0 = first point, 1 = last) along a path made of straight
/// segments, e.g. [`Bracket::fraction`] along a path from [`steepest_ascent`].
///
/// # Errors
///
/// [`DoeError::OutOfRange`] for an empty path or `fraction` outside `[0, 1]`;
/// [`DoeError::LengthMismatch`] when the points do not list the same number of factors.
pub fn interpolate_path(path: &[PathPoint], fraction: f64) -> Result<PathPoint, DoeError> {
    if path.is_empty() {
        return Err(DoeError::OutOfRange {
            what: "path length",
            value: "0".to_string(),
            valid: "a path needs at least 1 point".to_string(),
        });
    }
    if !(0.0..=1.0).contains(&fraction) {
        return Err(DoeError::OutOfRange {
            what: "fraction",
            value: fraction.to_string(),
            valid: "a fraction of the path between 0 and 1".to_string(),
        });
    }
    let position = fraction * (path.len() - 1) as f64;
    let i = (position.floor() as usize).min(path.len().saturating_sub(2));
    let Some(next) = path.get(i + 1) else {
        return Ok(path[0].clone());
    };
    let local = position - i as f64;
    if next.len() != path[i].len() {
        return Err(DoeError::LengthMismatch {
            what: "factors in consecutive path points",
            expected: path[i].len(),
            found: next.len(),
        });
    }
    Ok(path[i]
        .iter()
        .zip(next)
        .map(|((name, a), (_, b))| (name.clone(), a + local * (b - a)))
        .collect())
}

/// Where a measured target falls along a path of simulated responses.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Bracket {
    /// `|y − target| / |target|` for each point.
    pub relative_errors: Vec<f64>,
    /// Index of the point with the smallest relative error.
    pub best: usize,
    /// Indices of the two consecutive points whose responses bracket the target, if any.
    pub interval: Option<(usize, usize)>,
    /// Position of the interpolated optimum as a fraction of the whole path (0 = first point,
    /// 1 = last), for [`interpolate_path`].
    pub fraction: Option<f64>,
    /// The path value linearly interpolated at the target.
    pub value: Option<f64>,
    /// The best point is the first or last of the path, or the target is not bracketed.
    pub at_bound: bool,
    /// What the reader should know about the result.
    pub warnings: Vec<String>,
}

/// Finds the two consecutive path points whose responses bracket `target` and interpolates
/// linearly between them.
///
/// `path_values` are the key factor's levels along the path, `responses` the simulated
/// responses there. When the responses cross the target more than once, the crossing next to
/// the point with the smallest relative error is used (and a warning says so).
///
/// # Errors
///
/// [`DoeError::LengthMismatch`] when the slices differ in length, [`DoeError::OutOfRange`] for
/// fewer than 2 points, non-finite values or a zero target.
pub fn bracket(path_values: &[f64], responses: &[f64], target: f64) -> Result<Bracket, DoeError> {
    if responses.len() != path_values.len() {
        return Err(DoeError::LengthMismatch {
            what: "responses along the path",
            expected: path_values.len(),
            found: responses.len(),
        });
    }
    let n = path_values.len();
    if n < 2 {
        return Err(DoeError::OutOfRange {
            what: "path points",
            value: n.to_string(),
            valid: "at least 2 points are needed".to_string(),
        });
    }
    if let Some(bad) = path_values.iter().chain(responses).find(|v| !v.is_finite()) {
        return Err(DoeError::OutOfRange {
            what: "path value or response",
            value: bad.to_string(),
            valid: "finite numbers".to_string(),
        });
    }
    if !target.is_finite() || target == 0.0 {
        return Err(DoeError::OutOfRange {
            what: "target",
            value: target.to_string(),
            valid: "a finite, non-zero measured value (errors are relative to it)".to_string(),
        });
    }

    let relative_errors: Vec<f64> = responses
        .iter()
        .map(|y| (y - target).abs() / target.abs())
        .collect();
    let best = (0..n)
        .min_by(|&a, &b| relative_errors[a].total_cmp(&relative_errors[b]))
        .unwrap_or(0);
    let crossings: Vec<usize> = (0..n - 1)
        .filter(|&i| (responses[i] - target) * (responses[i + 1] - target) <= 0.0)
        .collect();
    let closeness = |i: usize| relative_errors[i].min(relative_errors[i + 1]);
    let chosen = crossings
        .iter()
        .copied()
        .min_by(|&a, &b| closeness(a).total_cmp(&closeness(b)));

    let mut warnings = Vec::new();
    let (interval, fraction, value) = match chosen {
        Some(i) => {
            let rise = responses[i + 1] - responses[i];
            let local = if rise == 0.0 {
                0.0
            } else {
                (target - responses[i]) / rise
            };
            let value = path_values[i] + local * (path_values[i + 1] - path_values[i]);
            (
                Some((i, i + 1)),
                Some((i as f64 + local) / (n - 1) as f64),
                Some(value),
            )
        }
        None => {
            let low = responses.iter().copied().fold(f64::INFINITY, f64::min);
            let high = responses.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            warnings.push(format!(
                "the target {target} is not bracketed: the responses along the path run from \
                 {low} to {high}"
            ));
            (None, None, None)
        }
    };
    if crossings.len() > 1 {
        warnings.push(format!(
            "the responses cross the target {} times along the path; the crossing next to the \
             best point was used",
            crossings.len()
        ));
    }
    let at_bound = best == 0 || best == n - 1 || chosen.is_none();
    if at_bound {
        warnings.push(
            "the optimum sits at a bound of the screened range: extend the range".to_string(),
        );
    }
    Ok(Bracket {
        relative_errors,
        best,
        interval,
        fraction,
        value,
        at_bound,
        warnings,
    })
}

// ------------------------------------------------------------------------------------------------
// Response surface designs
// ------------------------------------------------------------------------------------------------

/// Maps a coded level (−1..1) to physical units (`low..high`, centre at 0).
pub fn decode(coded: f64, low: f64, high: f64) -> f64 {
    0.5 * (low + high) + coded * 0.5 * (high - low)
}

/// Maps a level in physical units to coded units (the inverse of [`decode`]).
pub fn encode(value: f64, low: f64, high: f64) -> f64 {
    (value - 0.5 * (low + high)) / (0.5 * (high - low))
}

/// A Box–Behnken design for `k` factors (3 to 7) in coded units: for every pair of factors the
/// four combinations of ±1 with the other factors at 0, then `centre_points` centre runs.
///
/// For 3, 4 and 5 factors this is Box & Behnken's (1960) design (12, 24 and 40 runs plus the
/// centre). For 6 and 7 factors their published designs use blocks of three factors (48 and 56
/// runs); this all-pairs construction (60 and 84 runs) also fits the full quadratic model, at a
/// higher cost.
///
/// # Errors
///
/// [`DoeError::OutOfRange`] for `k` outside 3..=7.
pub fn box_behnken(k: usize, centre_points: usize) -> Result<Vec<Vec<f64>>, DoeError> {
    if !(3..=7).contains(&k) {
        return Err(DoeError::OutOfRange {
            what: "factors of a Box–Behnken design",
            value: k.to_string(),
            valid: "3 to 7 factors".to_string(),
        });
    }
    let mut design = Vec::with_capacity(2 * k * (k - 1) + centre_points);
    for i in 0..k {
        for j in i + 1..k {
            for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
                let mut row = vec![0.0; k];
                row[i] = a;
                row[j] = b;
                design.push(row);
            }
        }
    }
    design.extend(std::iter::repeat_n(vec![0.0; k], centre_points));
    Ok(design)
}

/// Distance of the axial points of a central composite design from the centre.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum CcdAlpha {
    /// `alpha = (2^k)^(1/4)`: the prediction variance depends only on the distance from the
    /// centre.
    Rotatable,
    /// `alpha = 1`: axial points on the faces of the cube, only three levels per factor.
    FaceCentred,
}

impl CcdAlpha {
    /// The axial distance for `k` factors.
    pub fn value(&self, k: usize) -> f64 {
        match self {
            Self::Rotatable => 2.0_f64.powi(k as i32).powf(0.25),
            Self::FaceCentred => 1.0,
        }
    }
}

/// A central composite design for `k` factors (2 to 8) in coded units: the full 2^k
/// factorial (standard order, first factor alternating fastest), the 2k axial points
/// `(−α, 0, ...)`, `(+α, 0, ...)`, `(0, −α, ...)`, ... and `centre_points` centre runs.
///
/// # Errors
///
/// [`DoeError::OutOfRange`] for `k` outside 2..=8.
pub fn central_composite(
    k: usize,
    centre_points: usize,
    alpha: CcdAlpha,
) -> Result<Vec<Vec<f64>>, DoeError> {
    if !(2..=8).contains(&k) {
        return Err(DoeError::OutOfRange {
            what: "factors of a central composite design",
            value: k.to_string(),
            valid: "2 to 8 factors".to_string(),
        });
    }
    let a = alpha.value(k);
    let mut design: Vec<Vec<f64>> = (0..1usize << k)
        .map(|r| {
            (0..k)
                .map(|j| if (r >> j) & 1 == 1 { 1.0 } else { -1.0 })
                .collect()
        })
        .collect();
    for j in 0..k {
        for sign in [-1.0, 1.0] {
            let mut row = vec![0.0; k];
            row[j] = sign * a;
            design.push(row);
        }
    }
    design.extend(std::iter::repeat_n(vec![0.0; k], centre_points));
    Ok(design)
}

// ------------------------------------------------------------------------------------------------
// Quadratic models
// ------------------------------------------------------------------------------------------------

/// One term of a fitted model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Term {
    /// "1", "A", "A^2" or "A*B".
    pub name: String,
    /// Coefficient in coded units.
    pub coefficient: f64,
}

/// Lack-of-fit test of a model against the pure error of replicated points.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LackOfFit {
    /// `SS_resid − SS_pure_error`.
    pub lack_of_fit_sum_of_squares: f64,
    /// `df_resid − df_pure_error`.
    pub lack_of_fit_df: usize,
    /// Sum of squares within groups of replicated points.
    pub pure_error_sum_of_squares: f64,
    /// `Σ (nᵢ − 1)` over the groups.
    pub pure_error_df: usize,
    /// `(SS_lof / df_lof) / (SS_pe / df_pe)`; `None` when either has no degrees of freedom or
    /// the pure error is zero.
    pub f_value: Option<f64>,
    /// `P(F(df_lof, df_pe) > f_value)`.
    pub p_value: Option<f64>,
}

/// A full second-order model `y = b0 + Σ bᵢxᵢ + Σ bᵢᵢxᵢ² + Σ_{i<j} bᵢⱼxᵢxⱼ` in coded units.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Quadratic {
    /// Factor names.
    pub factors: Vec<String>,
    /// Terms in the order intercept, linear (x1..xk), squares (x1²..xk²), interactions
    /// (x1x2, x1x3, .., x(k−1)xk); [`Quadratic::predict`] relies on it.
    pub terms: Vec<Term>,
    /// Runs fitted.
    pub runs: usize,
    /// Residual sum of squares.
    pub residual_sum_of_squares: f64,
    /// `runs − terms`.
    pub residual_df: usize,
    /// `Σ (y − ȳ)²`.
    pub total_sum_of_squares: f64,
    /// `1 − SS_resid / SS_total`.
    pub r_squared: f64,
    /// `1 − (SS_resid / df_resid) / (SS_total / (N − 1))`; `None` without residual degrees of
    /// freedom.
    pub adj_r_squared: Option<f64>,
    /// Lack of fit, when some points are replicated.
    pub lack_of_fit: Option<LackOfFit>,
}

impl Quadratic {
    /// The model's prediction at the coded point `x`.
    ///
    /// # Panics
    ///
    /// If `x` does not have one value per factor.
    pub fn predict(&self, x: &[f64]) -> f64 {
        assert_eq!(
            x.len(),
            self.factors.len(),
            "a point needs one coded value per factor"
        );
        dot(&quadratic_row(x), &coefficients(&self.terms))
    }

    /// The coefficient of the term named `name` ("1", "A", "A^2", "A*B").
    pub fn coefficient(&self, name: &str) -> Option<f64> {
        self.terms
            .iter()
            .find(|term| term.name == name)
            .map(|term| term.coefficient)
    }
}

fn coefficients(terms: &[Term]) -> Vec<f64> {
    terms.iter().map(|term| term.coefficient).collect()
}

/// The regressors of the quadratic model at `x`, in [`Quadratic::terms`] order.
fn quadratic_row(x: &[f64]) -> Vec<f64> {
    let k = x.len();
    let mut row = Vec::with_capacity(1 + 2 * k + k * k.saturating_sub(1) / 2);
    row.push(1.0);
    row.extend_from_slice(x);
    row.extend(x.iter().map(|v| v * v));
    for (i, a) in x.iter().enumerate() {
        for b in &x[i + 1..] {
            row.push(a * b);
        }
    }
    row
}

/// Fits the full quadratic model to coded points `x` (one row per run), naming the factors
/// `x1`..`xk`. See [`fit_quadratic_named`].
///
/// # Errors
///
/// As [`fit_quadratic_named`].
pub fn fit_quadratic(x: &[Vec<f64>], y: &[f64]) -> Result<Quadratic, DoeError> {
    let k = x.first().map_or(0, Vec::len);
    let names: Vec<String> = (1..=k).map(|i| format!("x{i}")).collect();
    fit_quadratic_named(x, y, &names)
}

/// Fits the full quadratic model to coded points `x` (one row per run) and responses `y` by
/// least squares (normal equations, Gaussian elimination with partial pivoting).
///
/// Terms are named after `names`: "1", "A", "A^2", "A*B". When some points are replicated the
/// residual is split into lack of fit and pure error, with an F test.
///
/// # Errors
///
/// [`DoeError::LengthMismatch`] for inconsistent lengths, [`DoeError::OutOfRange`] for
/// non-finite values or no factors, [`DoeError::TooFewRuns`] when there are fewer runs than
/// terms, [`DoeError::Singular`] when the design cannot estimate every term, and
/// [`DoeError::ConstantResponse`].
pub fn fit_quadratic_named(
    x: &[Vec<f64>],
    y: &[f64],
    names: &[String],
) -> Result<Quadratic, DoeError> {
    if x.len() != y.len() {
        return Err(DoeError::LengthMismatch {
            what: "responses for the design points",
            expected: x.len(),
            found: y.len(),
        });
    }
    let k = names.len();
    if k == 0 {
        return Err(DoeError::OutOfRange {
            what: "factors",
            value: "0".to_string(),
            valid: "a model needs at least one factor".to_string(),
        });
    }
    if let Some(row) = x.iter().find(|row| row.len() != k) {
        return Err(DoeError::LengthMismatch {
            what: "coded values in a design point",
            expected: k,
            found: row.len(),
        });
    }
    if let Some(bad) = x.iter().flatten().chain(y).find(|v| !v.is_finite()) {
        return Err(DoeError::OutOfRange {
            what: "design value or response",
            value: bad.to_string(),
            valid: "finite numbers".to_string(),
        });
    }
    let runs = x.len();
    let terms = 1 + 2 * k + k * (k - 1) / 2;
    if runs < terms {
        return Err(DoeError::TooFewRuns { runs, terms });
    }

    let rows: Vec<Vec<f64>> = x.iter().map(Vec::as_slice).map(quadratic_row).collect();
    let (xtx, xty) = normal_equations(&rows, y);
    let beta = solve(&xtx, &xty).ok_or(DoeError::Singular { terms })?;

    let n = runs as f64;
    let mean = y.iter().sum::<f64>() / n;
    let total_ss: f64 = y.iter().map(|v| (v - mean).powi(2)).sum();
    let sum_sq: f64 = y.iter().map(|v| v * v).sum();
    if total_ss <= f64::EPSILON * f64::EPSILON * sum_sq {
        return Err(DoeError::ConstantResponse {
            name: "y".to_string(),
        });
    }
    let residual_ss: f64 = rows
        .iter()
        .zip(y)
        .map(|(row, value)| (value - dot(row, &beta)).powi(2))
        .sum();
    let residual_df = runs - terms;
    let adj_r_squared = if residual_df > 0 {
        Some(1.0 - (residual_ss / residual_df as f64) / (total_ss / (n - 1.0)))
    } else {
        None
    };

    let mut term_names = vec!["1".to_string()];
    term_names.extend(names.iter().cloned());
    term_names.extend(names.iter().map(|name| format!("{name}^2")));
    for (i, a) in names.iter().enumerate() {
        for b in &names[i + 1..] {
            term_names.push(format!("{a}*{b}"));
        }
    }

    Ok(Quadratic {
        factors: names.to_vec(),
        terms: term_names
            .into_iter()
            .zip(beta)
            .map(|(name, coefficient)| Term { name, coefficient })
            .collect(),
        runs,
        residual_sum_of_squares: residual_ss,
        residual_df,
        total_sum_of_squares: total_ss,
        r_squared: 1.0 - residual_ss / total_ss,
        adj_r_squared,
        lack_of_fit: lack_of_fit(x, y, residual_ss, residual_df, total_ss)?,
    })
}

/// Splits the residual into pure error (replicated points) and lack of fit.
fn lack_of_fit(
    x: &[Vec<f64>],
    y: &[f64],
    residual_ss: f64,
    residual_df: usize,
    total_ss: f64,
) -> Result<Option<LackOfFit>, DoeError> {
    let mut groups: BTreeMap<Vec<u64>, Vec<f64>> = BTreeMap::new();
    for (point, &value) in x.iter().zip(y) {
        let key = point.iter().map(|&v| canonical(v).to_bits()).collect();
        groups.entry(key).or_default().push(value);
    }
    let mut pe_ss = 0.0;
    let mut pe_df = 0;
    for group in groups.values().filter(|g| g.len() > 1) {
        let mean = group.iter().sum::<f64>() / group.len() as f64;
        pe_ss += group.iter().map(|v| (v - mean).powi(2)).sum::<f64>();
        pe_df += group.len() - 1;
    }
    if pe_df == 0 {
        return Ok(None);
    }
    let lof_df = residual_df.saturating_sub(pe_df);
    let lof_ss = (residual_ss - pe_ss).max(0.0);
    let (f_value, p_value) = if lof_df > 0 && pe_ss > f64::EPSILON * total_ss {
        let f = (lof_ss / lof_df as f64) / (pe_ss / pe_df as f64);
        let dist = f_distribution(lof_df as f64, pe_df as f64)?;
        (Some(f), Some(upper_tail(&dist, f)))
    } else {
        (None, None)
    };
    Ok(Some(LackOfFit {
        lack_of_fit_sum_of_squares: lof_ss,
        lack_of_fit_df: lof_df,
        pure_error_sum_of_squares: pe_ss,
        pure_error_df: pe_df,
        f_value,
        p_value,
    }))
}

// ------------------------------------------------------------------------------------------------
// Optimisation
// ------------------------------------------------------------------------------------------------

/// The coded point inside `bounds` that brings the fitted responses closest to their targets:
/// it minimises `Σ w · ((prediction − target) / target)²` over `surfaces` of
/// `(model, target, weight)`.
///
/// The search is deterministic: a grid of 11 levels per factor for up to 4 factors, otherwise
/// sweeps of 11-level scans along each factor in turn from the centre; then a Hooke–Jeeves
/// pattern search that halves its steps until they are below 1e-6 (coded units).
///
/// # Errors
///
/// [`DoeError::OutOfRange`] for no surfaces, a zero or non-finite target, a negative or
/// non-finite weight, or non-finite or reversed bounds; [`DoeError::LengthMismatch`] when a
/// model does not have one factor per bound.
pub fn optimise(
    surfaces: &[(&Quadratic, f64, f64)],
    bounds: &[(f64, f64)],
) -> Result<Vec<f64>, DoeError> {
    if surfaces.is_empty() {
        return Err(DoeError::OutOfRange {
            what: "response surfaces",
            value: "0".to_string(),
            valid: "at least one model to match".to_string(),
        });
    }
    let k = bounds.len();
    for &(model, target, weight) in surfaces {
        if model.factors.len() != k {
            return Err(DoeError::LengthMismatch {
                what: "bounds for the factors of a model",
                expected: model.factors.len(),
                found: k,
            });
        }
        if !target.is_finite() || target == 0.0 {
            return Err(DoeError::OutOfRange {
                what: "target",
                value: target.to_string(),
                valid: "a finite, non-zero value (errors are relative to it)".to_string(),
            });
        }
        if !weight.is_finite() || weight < 0.0 {
            return Err(DoeError::OutOfRange {
                what: "weight",
                value: weight.to_string(),
                valid: "a finite, non-negative number".to_string(),
            });
        }
    }
    if let Some(&(low, high)) = bounds
        .iter()
        .find(|(low, high)| !low.is_finite() || !high.is_finite() || low > high)
    {
        return Err(DoeError::OutOfRange {
            what: "bounds",
            value: format!("({low}, {high})"),
            valid: "finite coded bounds with low <= high".to_string(),
        });
    }

    let objective = |point: &[f64]| -> f64 {
        surfaces
            .iter()
            .map(|&(model, target, weight)| {
                let relative = (model.predict(point) - target) / target;
                weight * relative * relative
            })
            .sum()
    };
    let steps: Vec<f64> = bounds
        .iter()
        .map(|(low, high)| (high - low) / 10.0)
        .collect();
    let start = if k <= 4 {
        grid_search(&objective, bounds)
    } else {
        axis_scans(&objective, bounds)
    };
    Ok(pattern_search(&objective, start, bounds, steps))
}

/// The best point of the grid with 11 levels per factor.
fn grid_search(objective: &dyn Fn(&[f64]) -> f64, bounds: &[(f64, f64)]) -> Vec<f64> {
    let k = bounds.len();
    let mut point = vec![0.0; k];
    let mut best = point.clone();
    let mut best_value = f64::INFINITY;
    for index in 0..11usize.pow(k as u32) {
        let mut rest = index;
        for (value, &(low, high)) in point.iter_mut().zip(bounds) {
            *value = low + (high - low) * (rest % 11) as f64 / 10.0;
            rest /= 11;
        }
        let value = objective(&point);
        if value < best_value {
            best_value = value;
            best.clone_from(&point);
        }
    }
    best
}

/// From the centre, scans each factor in turn over 11 levels keeping the others fixed, until a
/// sweep over all factors improves nothing (at most 20 sweeps).
fn axis_scans(objective: &dyn Fn(&[f64]) -> f64, bounds: &[(f64, f64)]) -> Vec<f64> {
    let mut point: Vec<f64> = bounds
        .iter()
        .map(|(low, high)| 0.5 * (low + high))
        .collect();
    let mut value = objective(&point);
    for _ in 0..20 {
        let mut improved = false;
        for (d, &(low, high)) in bounds.iter().enumerate() {
            let mut best_level = point[d];
            for i in 0..=10 {
                point[d] = low + (high - low) * f64::from(i) / 10.0;
                let trial = objective(&point);
                if trial < value {
                    value = trial;
                    best_level = point[d];
                    improved = true;
                }
            }
            point[d] = best_level;
        }
        if !improved {
            break;
        }
    }
    point
}

/// Hooke–Jeeves pattern search inside `bounds`, halving the steps until all are below 1e-6.
fn pattern_search(
    objective: &dyn Fn(&[f64]) -> f64,
    start: Vec<f64>,
    bounds: &[(f64, f64)],
    mut steps: Vec<f64>,
) -> Vec<f64> {
    const MIN_STEP: f64 = 1e-6;
    const MAX_ITERATIONS: usize = 100_000;
    let mut base = start;
    let mut base_value = objective(&base);
    let mut iterations = 0;
    while steps.iter().any(|&s| s >= MIN_STEP) && iterations < MAX_ITERATIONS {
        iterations += 1;
        let (mut trial, mut trial_value) = explore(objective, &base, base_value, &steps, bounds);
        if trial_value < base_value {
            // Pattern moves: keep jumping in the direction that worked while it keeps working.
            loop {
                let previous = std::mem::replace(&mut base, trial);
                base_value = trial_value;
                let jump: Vec<f64> = base
                    .iter()
                    .zip(&previous)
                    .zip(bounds)
                    .map(|((&b, &p), &(low, high))| (2.0 * b - p).clamp(low, high))
                    .collect();
                let jump_value = objective(&jump);
                (trial, trial_value) = explore(objective, &jump, jump_value, &steps, bounds);
                iterations += 1;
                if trial_value >= base_value || iterations >= MAX_ITERATIONS {
                    break;
                }
            }
        } else {
            for step in &mut steps {
                *step *= 0.5;
            }
        }
    }
    base
}

/// One exploratory sweep: tries `±step` along each factor, keeping each improvement.
fn explore(
    objective: &dyn Fn(&[f64]) -> f64,
    start: &[f64],
    start_value: f64,
    steps: &[f64],
    bounds: &[(f64, f64)],
) -> (Vec<f64>, f64) {
    let mut point = start.to_vec();
    let mut value = start_value;
    for (d, (&step, &(low, high))) in steps.iter().zip(bounds).enumerate() {
        let original = point[d];
        for candidate in [original + step, original - step] {
            let candidate = candidate.clamp(low, high);
            if candidate == original {
                continue;
            }
            point[d] = candidate;
            let trial = objective(&point);
            if trial < value {
                value = trial;
                break;
            }
            point[d] = original;
        }
    }
    (point, value)
}

// ------------------------------------------------------------------------------------------------
// Small dense linear algebra
// ------------------------------------------------------------------------------------------------

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(p, q)| p * q).sum()
}

/// `XᵀX` and `Xᵀy` for the regressor rows of `X`.
fn normal_equations(rows: &[Vec<f64>], y: &[f64]) -> (Vec<Vec<f64>>, Vec<f64>) {
    let p = rows.first().map_or(0, Vec::len);
    let mut xtx = vec![vec![0.0; p]; p];
    let mut xty = vec![0.0; p];
    for (row, &value) in rows.iter().zip(y) {
        for (a, &ra) in row.iter().enumerate() {
            xty[a] += ra * value;
            for (entry, &rb) in xtx[a].iter_mut().zip(row) {
                *entry += ra * rb;
            }
        }
    }
    (xtx, xty)
}

/// Solves `a · x = b` by Gaussian elimination with partial pivoting; `None` when `a` is
/// singular (a pivot below 1e-12 of its largest entry).
fn solve(a: &[Vec<f64>], b: &[f64]) -> Option<Vec<f64>> {
    let n = b.len();
    let scale = a.iter().flatten().fold(0.0_f64, |m, v| m.max(v.abs()));
    if n == 0 || scale == 0.0 || !scale.is_finite() {
        return None;
    }
    let tolerance = 1e-12 * scale;
    // Augmented matrix [a | b].
    let mut m: Vec<Vec<f64>> = a
        .iter()
        .zip(b)
        .map(|(row, &rhs)| {
            let mut r = row.clone();
            r.push(rhs);
            r
        })
        .collect();
    for c in 0..n {
        let pivot = (c..n).max_by(|&i, &j| m[i][c].abs().total_cmp(&m[j][c].abs()))?;
        if m[pivot][c].abs() <= tolerance {
            return None;
        }
        m.swap(c, pivot);
        let (done, rest) = m.split_at_mut(c + 1);
        let pivot_row = &done[c];
        for row in rest {
            let factor = row[c] / pivot_row[c];
            if factor != 0.0 {
                for (entry, &p) in row[c..].iter_mut().zip(&pivot_row[c..]) {
                    *entry -= factor * p;
                }
            }
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        let known: f64 = m[r][r + 1..n]
            .iter()
            .zip(&x[r + 1..])
            .map(|(p, q)| p * q)
            .sum();
        x[r] = (m[r][n] - known) / m[r][r];
    }
    Some(x)
}

// ------------------------------------------------------------------------------------------------
// Tests
// ------------------------------------------------------------------------------------------------

#[cfg(test)]
mod tests {
    use super::*;

    /// Table 8 of the screening study, as a results file.
    const TABLE8: &str = include_str!("../tests/fixtures/pb_table8.csv");

    fn close(actual: f64, expected: f64, tolerance: f64) -> bool {
        (actual - expected).abs() <= tolerance
    }

    fn assert_close(actual: f64, expected: f64, tolerance: f64, what: &str) {
        assert!(
            close(actual, expected, tolerance),
            "{what}: {actual} is not within {tolerance} of {expected}"
        );
    }

    fn dummies() -> Vec<String> {
        vec!["I1".to_string(), "I2".to_string(), "I3".to_string()]
    }

    fn table9() -> Anova {
        let table = read_results_csv(TABLE8).expect("fixture reads");
        anova_two_level(&table, "Y", &dummies()).expect("Table 8 analyses")
    }

    fn paper_factors() -> Vec<Factor> {
        vec![
            Factor::new("A", 0.3, 0.5),
            Factor::new("B", 30.0, 300.0),
            Factor::new("C", 0.15, 0.55),
            Factor::new("D", 0.2, 0.6),
            Factor::new("E", 0.0, 0.1),
            Factor::new("F", 0.0, 0.1),
            Factor::new("G", 0.15, 0.75),
            Factor::new("H", 0.2, 0.8),
        ]
    }

    // ---------------------------------------------------------------- Plackett–Burman

    #[test]
    fn plackett_burman_columns_are_balanced_and_orthogonal() {
        for runs in [12, 20, 24] {
            let design = plackett_burman(runs).unwrap();
            assert_eq!(design.len(), runs);
            assert!(design.iter().all(|row| row.len() == runs - 1));
            assert!(design.iter().flatten().all(|&v| v == 1 || v == -1));
            for a in 0..runs - 1 {
                let sum: i32 = design.iter().map(|row| i32::from(row[a])).sum();
                assert_eq!(sum, 0, "{runs} runs: column {a} is unbalanced");
                for b in a + 1..runs - 1 {
                    let dot: i32 = design
                        .iter()
                        .map(|row| i32::from(row[a]) * i32::from(row[b]))
                        .sum();
                    assert_eq!(
                        dot, 0,
                        "{runs} runs: columns {a} and {b} are not orthogonal"
                    );
                }
            }
            assert!(design[runs - 1].iter().all(|&v| v == -1));
        }
    }

    #[test]
    fn plackett_burman_rejects_other_sizes() {
        for runs in [0, 8, 11, 13, 16, 28] {
            assert_eq!(
                plackett_burman(runs),
                Err(DoeError::UnsupportedRuns { runs })
            );
        }
        assert_eq!(
            DoeError::UnsupportedRuns { runs: 16 }.to_string(),
            "a Plackett–Burman design with 16 runs is not available: choose 12, 20 or 24 runs"
        );
    }

    #[test]
    fn table8_is_the_cyclic_design_in_another_run_order() {
        let table = read_results_csv(TABLE8).unwrap();
        let mut from_paper: Vec<Vec<i8>> = table
            .rows
            .iter()
            .map(|row| {
                (0..11)
                    .map(|j| {
                        let column = table.column(&table.columns[j]).unwrap();
                        let high = column.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                        if row[j] == high { 1 } else { -1 }
                    })
                    .collect()
            })
            .collect();
        let mut generated = plackett_burman(12).unwrap();
        from_paper.sort();
        generated.sort();
        assert_eq!(from_paper, generated);
    }

    #[test]
    fn design_table_assigns_factors_then_dummies() {
        let design = design_table(&paper_factors(), 12, 3).unwrap();
        assert_eq!(
            design.columns,
            ["A", "B", "C", "D", "E", "F", "G", "H", "I1", "I2", "I3"]
        );
        assert_eq!(design.rows.len(), 12);
        // The first cyclic row is also the first run of Table 8.
        assert_eq!(
            design.rows[0],
            [0.5, 300.0, 0.15, 0.6, 0.1, 0.1, 0.15, 0.2, -1.0, 1.0, -1.0]
        );
        for (j, factor) in paper_factors().iter().enumerate() {
            let lows = design.rows.iter().filter(|r| r[j] == factor.low).count();
            let highs = design.rows.iter().filter(|r| r[j] == factor.high).count();
            assert_eq!((lows, highs), (6, 6), "factor {}", factor.name);
        }
        let csv = design.to_csv();
        let mut lines = csv.lines();
        assert_eq!(lines.next(), Some("run,A,B,C,D,E,F,G,H,I1,I2,I3"));
        assert_eq!(
            lines.next(),
            Some("1,0.5,300,0.15,0.6,0.1,0.1,0.15,0.2,-1,1,-1")
        );
        assert_eq!(csv.lines().count(), 13);
        // The CSV reads back to the same table.
        let back = read_results_csv(&csv).unwrap();
        assert_eq!(back.columns, design.columns);
        assert_eq!(back.rows, design.rows);
    }

    #[test]
    fn design_table_rejects_bad_requests() {
        let mut nine = paper_factors();
        nine.push(Factor::new("J", 0.0, 1.0));
        let error = design_table(&nine, 12, 3).unwrap_err();
        assert_eq!(
            error,
            DoeError::TooManyColumns {
                factors: 9,
                dummies: 3,
                runs: 12
            }
        );
        assert_eq!(
            error.to_string(),
            "9 factors and 3 dummy columns need 12 columns, but a 12-run Plackett–Burman design \
             has only 11"
        );
        let reversed = [Factor::new("mu_s", 0.55, 0.15)];
        assert_eq!(
            design_table(&reversed, 12, 0).unwrap_err().to_string(),
            "factor 'mu_s': the low level 0.55 must be below the high level 0.15"
        );
        let equal = [Factor::new("mu_s", 0.3, 0.3)];
        assert!(matches!(
            design_table(&equal, 12, 0),
            Err(DoeError::BadRange { .. })
        ));
        let nan = [Factor::new("mu_s", f64::NAN, 0.3)];
        assert!(matches!(
            design_table(&nan, 12, 0),
            Err(DoeError::NonFiniteLevel { .. })
        ));
        let clash = [Factor::new("I1", 0.0, 1.0)];
        assert!(matches!(
            design_table(&clash, 12, 1),
            Err(DoeError::Duplicate { .. })
        ));
        let comma = [Factor::new("a,b", 0.0, 1.0)];
        assert!(matches!(
            design_table(&comma, 12, 0),
            Err(DoeError::InvalidName { .. })
        ));
        assert_eq!(design_table(&[], 12, 3), Err(DoeError::NoFactors));
        assert!(matches!(
            design_table(&paper_factors(), 16, 0),
            Err(DoeError::UnsupportedRuns { runs: 16 })
        ));
    }

    // ---------------------------------------------------------------- CSV

    #[test]
    fn csv_reads_the_fixture_and_drops_the_run_column() {
        let table = read_results_csv(TABLE8).unwrap();
        assert_eq!(
            table.columns,
            [
                "A", "B", "C", "D", "E", "F", "G", "H", "I1", "I2", "I3", "Y"
            ]
        );
        assert_eq!(table.rows.len(), 12);
        assert_eq!(table.rows[9][11], 194.423);
        assert_eq!(table.column("I3").unwrap()[0], -1.0);
    }

    #[test]
    fn csv_accepts_unicode_minus_tabs_crlf_and_quotes() {
        let text = "\u{feff}Run\tx\t\"Y\"\r\n1\t\u{2212}1\t2.5\r\n\r\n2\t1\t\u{2212}0.5e1\r\n";
        let table = read_results_csv(text).unwrap();
        assert_eq!(table.columns, ["x", "Y"]);
        assert_eq!(table.rows, [[-1.0, 2.5], [1.0, -5.0]]);
    }

    #[test]
    fn csv_errors_name_line_column_and_text() {
        let bad = TABLE8.replace("88.6227", "abc");
        let error = read_results_csv(&bad).unwrap_err();
        assert_eq!(
            error.to_string(),
            "line 5, column 13 (Y): 'abc' is not a number"
        );

        let nan = "run,A,Y\n1,1,NaN\n";
        assert_eq!(
            read_results_csv(nan).unwrap_err().to_string(),
            "line 2, column 3 (Y): 'NaN' is not a finite number of at most 1e150 in size (the \
             analysis squares it)"
        );
        // 1e200 is finite, but its square is not: a sum of squares would read as a constant.
        assert!(
            read_results_csv("run,A,Y\n1,1,1e200\n")
                .unwrap_err()
                .to_string()
                .contains("'1e200' is not a finite number of at most 1e150")
        );
        let inf = "A,Y\n1,2\n-1,inf\n";
        assert!(matches!(
            read_results_csv(inf),
            Err(DoeError::NonFiniteCell {
                line: 3,
                column: 2,
                ..
            })
        ));
        let overflow = "A,Y\n1,1e400\n";
        assert!(matches!(
            read_results_csv(overflow),
            Err(DoeError::NonFiniteCell { .. })
        ));

        let ragged = "A,B,Y\n1,2,3\n1,2\n";
        assert_eq!(
            read_results_csv(ragged).unwrap_err().to_string(),
            "line 3 has 2 cells but the header has 3 columns"
        );
        let missing = "A,B,Y\n1,,3\n";
        assert_eq!(
            read_results_csv(missing).unwrap_err().to_string(),
            "line 2, column 2 (B): the cell is empty"
        );
        assert_eq!(read_results_csv(""), Err(DoeError::EmptyFile));
        assert_eq!(read_results_csv(" \n\n"), Err(DoeError::EmptyFile));
        assert_eq!(read_results_csv("A,Y\n"), Err(DoeError::NoDataRows));
        assert_eq!(
            read_results_csv("A,,Y\n1,2,3\n"),
            Err(DoeError::EmptyHeaderCell { line: 1, column: 2 })
        );
        assert!(matches!(
            read_results_csv("A,A\n1,2\n"),
            Err(DoeError::Duplicate { .. })
        ));
    }

    // ---------------------------------------------------------------- Table 8 → Table 9

    /// Table 9 of the paper: (factor, SS, F as printed, decimals of F, p).
    const TABLE9: [(&str, f64, f64, i32, f64); 8] = [
        ("A", 1969.42, 3.01, 2, 0.1813),
        ("B", 65.26, 0.100, 3, 0.7729),
        ("C", 7051.12, 10.77, 2, 0.0464),
        ("D", 3134.91, 4.79, 2, 0.1165),
        ("E", 0.73, 1.121e-3, 6, 0.9754),
        ("F", 511.55, 0.78, 2, 0.4419),
        ("G", 1403.62, 2.14, 2, 0.2394),
        ("H", 1768.04, 2.70, 2, 0.1989),
    ];

    #[test]
    fn table8_reproduces_table9() {
        let anova = table9();
        assert_eq!(anova.runs, 12);
        assert_eq!(anova.error_source, ErrorSource::Dummies);
        assert_eq!(anova.error_df, 3);
        assert_eq!(anova.factors.len(), 8);
        for (name, ss, f, decimals, p) in TABLE9 {
            let factor = anova.factor(name).unwrap();
            if name == "D" {
                // The paper prints SS(D) = 3134.91; Table 8 gives 3134.9205, 0.0105 more, just
                // outside 0.01. Table 8's responses are rounded to 6 significant digits, which
                // alone can move SS(D) by up to about 0.06, so the paper presumably used the
                // unrounded responses. F and p of D agree with the paper. (C, F and H also
                // differ from the paper in the second decimal — 7051.13, 511.56 and 1768.03
                // against 7051.12, 511.55 and 1768.04 — but stay within 0.01.)
                assert_close(factor.sum_of_squares, 3134.9205258075, 1e-6, "SS of D");
                assert_close(factor.sum_of_squares, ss, 0.011, "SS of D vs paper");
            } else {
                assert_close(factor.sum_of_squares, ss, 0.01, &format!("SS of {name}"));
            }
            // F within the rounding of the printed digits.
            let half_unit = 0.5 * 10f64.powi(-decimals) + 1e-12;
            assert_close(factor.f_value, f, half_unit, &format!("F of {name}"));
            assert_close(factor.p_value, p, 1e-4, &format!("p of {name}"));
            // p within the rounding of the 4 printed decimals, too.
            assert_close(
                factor.p_value,
                p,
                0.5e-4,
                &format!("p of {name} (rounding)"),
            );
        }
    }

    #[test]
    fn table9_full_precision_values() {
        // Expected values from /tmp/doe_ref.py (independent Python implementation).
        let anova = table9();
        let expected = [
            (
                "A",
                25.621716666666675,
                1969.4170948408348,
                3.0070828911340097,
                0.18131501900357908,
            ),
            (
                "B",
                4.664083333333335,
                65.26102002083339,
                0.09964638637325446,
                0.7729402134259352,
            ),
            (
                "C",
                48.48068333333333,
                7051.129969400833,
                10.766298489889538,
                0.046383798820329586,
            ),
            (
                "D",
                32.32605,
                3134.9205258075,
                4.786678201847557,
                0.11648893347552357,
            ),
            (
                "E",
                0.4947166666666642,
                0.7342337408333259,
                0.0011210940160604507,
                0.9753927923120699,
            ),
            (
                "F",
                -13.058316666666663,
                511.558902500833,
                0.7810940747632076,
                0.4418932339346674,
            ),
            (
                "G",
                -21.63041666666668,
                1403.624775520835,
                2.1431803649402354,
                0.23941498562097618,
            ),
            (
                "H",
                -24.276416666666666,
                1768.0332185208335,
                2.6995919027504316,
                0.19891747771552284,
            ),
        ];
        for (name, effect, ss, f, p) in expected {
            let factor = anova.factor(name).unwrap();
            assert_close(factor.effect, effect, 1e-9, &format!("effect of {name}"));
            assert_close(
                factor.coefficient,
                effect / 2.0,
                1e-9,
                &format!("coef of {name}"),
            );
            assert_close(factor.sum_of_squares, ss, 1e-7, &format!("SS of {name}"));
            assert_close(factor.f_value, f, 1e-9, &format!("F of {name}"));
            assert_close(factor.p_value, p, 1e-9, &format!("p of {name}"));
        }
        assert_close(anova.error_sum_of_squares, 1964.778324515832, 1e-7, "SSE");
        assert_close(anova.mean_square_error(), 654.9261081719441, 1e-8, "MSE");
        assert_close(anova.total_sum_of_squares, 17869.45806486917, 1e-7, "SST");
        assert_close(anova.r_squared, 0.8900482422363704, 1e-12, "R2");
        assert_close(
            anova.adj_r_squared.unwrap(),
            0.5968435548666913,
            1e-12,
            "adj R2",
        );
        // h_ii = (1 + 8)/12 = 0.75 for every run, so PRESS = 16 · SS_resid.
        assert_close(
            anova.pred_r_squared.unwrap(),
            -0.7592281242180761,
            1e-10,
            "pred R2",
        );
        assert!(anova.pure_error.is_none());
        // 3 error df: F crit(0.95; 1, 3) = 10.128, so |effect| must exceed
        // sqrt(4 · 10.128 · 654.93 / 12) = 47.02.
        assert_eq!(anova.warnings.len(), 1, "{:?}", anova.warnings);
        assert!(
            anova.warnings[0].starts_with("the error term has only 3 degrees of freedom"),
            "{}",
            anova.warnings[0]
        );
        assert!(
            anova.warnings[0].contains("|effect| > 47.02"),
            "{}",
            anova.warnings[0]
        );
        assert!(
            anova.warnings[0].contains("F crit 10.13"),
            "{}",
            anova.warnings[0]
        );
    }

    #[test]
    fn f_critical_matches_tables() {
        let dist = f_distribution(1.0, 3.0).unwrap();
        assert_close(
            f_critical(&dist, 0.95),
            10.127964486013905,
            1e-7,
            "F(0.95; 1, 3)",
        );
        let dist = f_distribution(1.0, 4.0).unwrap();
        assert_close(
            f_critical(&dist, 0.95),
            7.708647422176778,
            1e-7,
            "F(0.95; 1, 4)",
        );
    }

    #[test]
    fn pareto_order_and_significance() {
        let anova = table9();
        let ranked: Vec<&str> = anova.ranked().iter().map(|f| f.name.as_str()).collect();
        assert_eq!(ranked, ["C", "D", "A", "H", "G", "F", "B", "E"]);
        let at_5: Vec<&str> = anova
            .significant(0.05)
            .iter()
            .map(|f| f.name.as_str())
            .collect();
        assert_eq!(at_5, ["C"]);
        let at_20: Vec<&str> = anova
            .significant(0.2)
            .iter()
            .map(|f| f.name.as_str())
            .collect();
        assert_eq!(at_20, ["C", "D", "A", "H"]);
    }

    #[test]
    fn anova_json_has_the_documented_keys() {
        let value = serde_json::to_value(table9()).unwrap();
        let object = value.as_object().unwrap();
        let mut keys: Vec<&str> = object.keys().map(String::as_str).collect();
        keys.sort_unstable();
        assert_eq!(
            keys,
            [
                "adj_r_squared",
                "error_df",
                "error_source",
                "error_sum_of_squares",
                "factors",
                "pred_r_squared",
                "r_squared",
                "response",
                "runs",
                "total_sum_of_squares",
                "warnings",
            ]
        );
        assert_eq!(object["error_source"], "dummies");
        assert_eq!(object["response"], "Y");
        let factor = object["factors"][0].as_object().unwrap();
        let mut keys: Vec<&str> = factor.keys().map(String::as_str).collect();
        keys.sort_unstable();
        assert_eq!(
            keys,
            [
                "coefficient",
                "effect",
                "f_value",
                "name",
                "p_value",
                "sum_of_squares"
            ]
        );
        assert_eq!(factor["name"], "A");
    }

    #[test]
    fn residual_error_equals_pooled_dummies_for_a_saturated_pb_design() {
        // Without the dummy columns the residual of the 8-factor model is exactly what the
        // three dummies pooled (the design is orthogonal).
        let table = read_results_csv(TABLE8).unwrap();
        let keep: Vec<usize> = (0..table.columns.len())
            .filter(|&j| !table.columns[j].starts_with('I'))
            .collect();
        let reduced = ResultsTable {
            columns: keep.iter().map(|&j| table.columns[j].clone()).collect(),
            rows: table
                .rows
                .iter()
                .map(|row| keep.iter().map(|&j| row[j]).collect())
                .collect(),
        };
        let anova = anova_two_level(&reduced, "Y", &[]).unwrap();
        assert_eq!(anova.error_source, ErrorSource::Residual);
        assert_eq!(anova.error_df, 3);
        assert_close(anova.error_sum_of_squares, 1964.778324515832, 1e-7, "SSE");
        assert_close(
            anova.factor("C").unwrap().p_value,
            0.046383798820329586,
            1e-9,
            "p C",
        );

        // With the dummies treated as factors there is nothing left for the error.
        let error = anova_two_level(&table, "Y", &[]).unwrap_err();
        assert_eq!(
            error,
            DoeError::NoErrorTerm {
                runs: 12,
                factors: 11
            }
        );
    }

    /// A 2² factorial run twice, with the seed as a bookkeeping column.
    const REPLICATED: &str = "A,B,seed,Y\n\
        -1,-1,1,10\n1,-1,1,20\n-1,1,1,14\n1,1,1,25\n\
        -1,-1,2,12\n1,-1,2,18\n-1,1,2,15\n1,1,2,27\n";

    #[test]
    fn replicated_runs_give_pure_error() {
        let table = read_results_csv(REPLICATED).unwrap();
        let anova = anova_two_level(&table, "Y", &[]).unwrap();
        assert_eq!(anova.error_source, ErrorSource::PureError);
        assert_eq!(anova.error_df, 4);
        assert_close(anova.error_sum_of_squares, 6.5, 1e-12, "SS pure error");
        assert_eq!(
            anova.pure_error,
            Some(PureError {
                sum_of_squares: 6.5,
                df: 4
            })
        );
        let a = anova.factor("A").unwrap();
        assert_close(a.effect, 9.75, 1e-12, "effect A");
        assert_close(a.sum_of_squares, 190.125, 1e-10, "SS A");
        assert_close(a.f_value, 117.0, 1e-9, "F A");
        assert_close(a.p_value, 0.00041440973237261516, 1e-10, "p A");
        let b = anova.factor("B").unwrap();
        assert_close(b.effect, 5.25, 1e-12, "effect B");
        assert_close(b.f_value, 33.92307692307692, 1e-9, "F B");
        assert_close(b.p_value, 0.0043280470666776346, 1e-10, "p B");
        assert_close(anova.total_sum_of_squares, 257.875, 1e-10, "SST");
        assert_close(anova.r_squared, 0.9510421715947649, 1e-12, "R2");
        assert_close(
            anova.adj_r_squared.unwrap(),
            0.9314590402326709,
            1e-12,
            "adj R2",
        );
        assert_close(
            anova.pred_r_squared.unwrap(),
            0.8746679592825981,
            1e-12,
            "pred R2",
        );
        // 4 error df: F crit(0.95; 1, 4) = 7.709 → |effect| > 2.503.
        assert!(
            anova.warnings[0].contains("only 4 degrees"),
            "{:?}",
            anova.warnings
        );
        assert!(anova.warnings[0].contains("2.503"), "{:?}", anova.warnings);
    }

    #[test]
    fn dummies_win_over_pure_error_but_pure_error_is_reported() {
        // Add a balanced dummy column to the replicated factorial.
        let mut table = read_results_csv(REPLICATED).unwrap();
        table.columns.insert(3, "I1".to_string());
        for (row, dummy) in table
            .rows
            .iter_mut()
            .zip([1.0, -1.0, -1.0, 1.0, -1.0, 1.0, 1.0, -1.0])
        {
            row.insert(3, dummy);
        }
        let anova = anova_two_level(&table, "Y", &["I1".to_string()]).unwrap();
        assert_eq!(anova.error_source, ErrorSource::Dummies);
        assert_eq!(anova.error_df, 1);
        assert_eq!(anova.pure_error.map(|pe| pe.df), Some(4));
        assert!(
            anova
                .warnings
                .iter()
                .any(|w| w.contains("pure-error estimate")),
            "{:?}",
            anova.warnings
        );
        assert!(
            anova
                .warnings
                .iter()
                .any(|w| w.contains("only 1 degree of freedom")),
            "{:?}",
            anova.warnings
        );
    }

    #[test]
    fn anova_rejects_unsuitable_columns() {
        let table = read_results_csv("A,B,Y\n-1,1,3\n0,-1,4\n1,1,5\n1,-1,7\n").unwrap();
        let error = anova_two_level(&table, "Y", &[]).unwrap_err();
        assert_eq!(
            error,
            DoeError::NotTwoLevel {
                name: "A".to_string(),
                distinct: 3
            }
        );
        assert!(
            error
                .to_string()
                .starts_with("column 'A' has 3 distinct values")
        );

        let table = read_results_csv("A,Y\n-1,3\n1,4\n1,5\n1,7\n").unwrap();
        assert_eq!(
            anova_two_level(&table, "Y", &[]).unwrap_err(),
            DoeError::Unbalanced {
                name: "A".to_string(),
                low_runs: 1,
                high_runs: 3
            }
        );

        let table = read_results_csv(TABLE8).unwrap();
        let error = anova_two_level(&table, "shear", &[]).unwrap_err();
        assert!(matches!(error, DoeError::UnknownColumn { .. }));
        assert!(
            error
                .to_string()
                .starts_with("there is no column 'shear'; the columns are: A, B")
        );
        assert!(matches!(
            anova_two_level(&table, "Y", &["I1".to_string(), "I1".to_string()]),
            Err(DoeError::Duplicate { .. })
        ));
        assert!(matches!(
            anova_two_level(&table, "Y", &["Y".to_string()]),
            Err(DoeError::Duplicate { .. })
        ));

        let table = read_results_csv("A,Y\n-1,3\n1,3\n-1,3\n1,3\n").unwrap();
        assert!(matches!(
            anova_two_level(&table, "Y", &[]),
            Err(DoeError::ConstantResponse { .. })
        ));

        // Identical replicates (same seed twice) leave a zero pure error.
        let table = read_results_csv("A,Y\n-1,3\n1,4\n-1,3\n1,4\n").unwrap();
        assert_eq!(
            anova_two_level(&table, "Y", &[]).unwrap_err(),
            DoeError::ZeroErrorTerm {
                error_source: ErrorSource::PureError
            }
        );
    }

    // ---------------------------------------------------------------- steepest ascent

    #[test]
    fn steepest_ascent_follows_the_paper() {
        let anova = table9();
        let path = steepest_ascent(&anova, &paper_factors(), 0.05, 5).unwrap();
        assert_eq!(path.len(), 5);
        let expected_c = [0.15, 0.25, 0.35, 0.45, 0.55];
        for (point, c) in path.iter().zip(expected_c) {
            assert_eq!(point.len(), 8);
            assert_eq!(point[2].0, "C");
            assert_close(point[2].1, c, 1e-12, "C along the path");
            // Non-significant factors stay at their centre.
            assert_close(point[0].1, 0.4, 1e-12, "A at the centre");
            assert_close(point[1].1, 165.0, 1e-9, "B at the centre");
        }
    }

    #[test]
    fn steepest_ascent_moves_other_significant_factors_proportionally() {
        let anova = table9();
        // At alpha = 0.2, A, C, D and H are significant; C leads.
        let path = steepest_ascent(&anova, &paper_factors(), 0.2, 5).unwrap();
        let a = [0.3471506693, 0.3735753346, 0.4, 0.4264246654, 0.4528493307];
        let d = [0.2666435876, 0.3333217938, 0.4, 0.4666782062, 0.5333564124];
        let h = [0.6502232332, 0.5751116166, 0.5, 0.4248883834, 0.3497767668];
        for (i, point) in path.iter().enumerate() {
            assert_close(point[0].1, a[i], 1e-9, "A");
            assert_close(point[3].1, d[i], 1e-9, "D");
            assert_close(point[7].1, h[i], 1e-9, "H");
            assert_close(point[4].1, 0.05, 1e-12, "E at the centre");
        }
    }

    #[test]
    fn steepest_ascent_errors() {
        let anova = table9();
        let error = steepest_ascent(&anova, &paper_factors(), 0.01, 5).unwrap_err();
        match &error {
            DoeError::NothingSignificant {
                smallest_p, factor, ..
            } => {
                assert_eq!(factor, "C");
                assert_close(*smallest_p, 0.046383798820329586, 1e-9, "smallest p");
            }
            other => panic!("unexpected error {other:?}"),
        }
        assert_eq!(
            error.to_string(),
            "no factor is significant at alpha = 0.01: the smallest p-value is 0.04638 for 'C'"
        );
        let without_c: Vec<Factor> = paper_factors()
            .into_iter()
            .filter(|f| f.name != "C")
            .collect();
        assert_eq!(
            steepest_ascent(&anova, &without_c, 0.05, 5).unwrap_err(),
            DoeError::MissingLevels {
                name: "C".to_string()
            }
        );
        let unknown = [Factor::new("Z", 0.0, 1.0)];
        assert!(matches!(
            steepest_ascent(&anova, &unknown, 0.05, 5),
            Err(DoeError::UnknownColumn { .. })
        ));
        assert!(matches!(
            steepest_ascent(&anova, &paper_factors(), 0.05, 1),
            Err(DoeError::OutOfRange { .. })
        ));
        assert!(matches!(
            steepest_ascent(&anova, &paper_factors(), 1.5, 5),
            Err(DoeError::OutOfRange { .. })
        ));
    }

    #[test]
    fn bracket_table10() {
        // Table 10: μs along the path and the simulated maximum shear strength (kPa); the
        // measured strength of Jinong 1 is 118.23 kPa.
        let mu_s = [0.15, 0.25, 0.35, 0.45, 0.55];
        let strength = [50.73, 62.54, 95.80, 108.67, 122.88];
        let result = bracket(&mu_s, &strength, 118.23).unwrap();
        let expected = [
            57.09210860187769,
            47.10310411908991,
            18.971496236149882,
            8.085934196058533,
            3.9330119259071226,
        ];
        for (error, percent) in result.relative_errors.iter().zip(expected) {
            assert_close(100.0 * error, percent, 1e-9, "relative error, %");
        }
        // Printed in the paper as 57.09, 47.10, 18.98 (18.9715 rounds to 18.97), 8.09, 3.93 %.
        assert_close(
            100.0 * result.relative_errors[2],
            18.98,
            0.01,
            "paper's 18.98 %",
        );
        assert_eq!(result.best, 4);
        assert_eq!(result.interval, Some((3, 4)));
        // μs* = 0.45 + 0.1 · (118.23 − 108.67) / (122.88 − 108.67) = 0.51728.
        assert_close(
            result.value.unwrap(),
            0.5172765657987334,
            1e-12,
            "interpolated μs",
        );
        assert_close(
            result.fraction.unwrap(),
            0.9181914144968333,
            1e-12,
            "fraction",
        );
        // Bracketed, but the best simulated point is the last one: the optimum sits at the
        // edge of the screened range.
        assert!(result.at_bound);
        assert_eq!(
            result.warnings,
            ["the optimum sits at a bound of the screened range: extend the range"]
        );

        // The fraction maps back onto the full path.
        let anova = table9();
        let path = steepest_ascent(&anova, &paper_factors(), 0.05, 5).unwrap();
        let optimum = interpolate_path(&path, result.fraction.unwrap()).unwrap();
        assert_close(optimum[2].1, 0.5172765657987334, 1e-12, "μs on the path");
    }

    #[test]
    fn bracket_interior_and_unbracketed() {
        let x = [0.0, 1.0, 2.0, 3.0];
        let result = bracket(&x, &[1.0, 2.0, 4.0, 8.0], 3.0).unwrap();
        assert_eq!(result.interval, Some((1, 2)));
        assert_close(result.value.unwrap(), 1.5, 1e-12, "interpolated");
        assert!(!result.at_bound);
        assert!(result.warnings.is_empty());

        let result = bracket(&x, &[1.0, 2.0, 4.0, 8.0], 10.0).unwrap();
        assert_eq!(result.interval, None);
        assert_eq!(result.best, 3);
        assert!(result.at_bound);
        assert_eq!(result.warnings.len(), 2);

        assert!(matches!(
            bracket(&x, &[1.0, 2.0], 3.0),
            Err(DoeError::LengthMismatch { .. })
        ));
        assert!(matches!(
            bracket(&x, &[1.0, 2.0, 4.0, 8.0], 0.0),
            Err(DoeError::OutOfRange { .. })
        ));
    }

    // ---------------------------------------------------------------- response surfaces

    #[test]
    fn decode_and_encode_are_inverse() {
        assert_close(decode(-1.0, 0.15, 0.55), 0.15, 1e-15, "low");
        assert_close(decode(1.0, 0.15, 0.55), 0.55, 1e-15, "high");
        assert_close(decode(0.0, 0.15, 0.55), 0.35, 1e-15, "centre");
        assert_close(
            encode(decode(0.3, 30.0, 300.0), 30.0, 300.0),
            0.3,
            1e-12,
            "round trip",
        );
    }

    #[test]
    fn box_behnken_sizes() {
        assert_eq!(box_behnken(3, 3).unwrap().len(), 15);
        assert_eq!(box_behnken(4, 3).unwrap().len(), 27);
        assert_eq!(box_behnken(5, 6).unwrap().len(), 46);
        assert_eq!(box_behnken(7, 0).unwrap().len(), 84);
        let design = box_behnken(3, 1).unwrap();
        // Every non-centre run has exactly two factors at ±1.
        for row in &design[..12] {
            assert_eq!(row.iter().filter(|v| v.abs() == 1.0).count(), 2);
        }
        assert!(design[12].iter().all(|&v| v == 0.0));
        assert!(matches!(
            box_behnken(2, 3),
            Err(DoeError::OutOfRange { .. })
        ));
        assert!(matches!(
            box_behnken(8, 3),
            Err(DoeError::OutOfRange { .. })
        ));
    }

    #[test]
    fn central_composite_sizes_and_alpha() {
        let design = central_composite(2, 5, CcdAlpha::Rotatable).unwrap();
        assert_eq!(design.len(), 4 + 4 + 5);
        assert_close(
            CcdAlpha::Rotatable.value(2),
            std::f64::consts::SQRT_2,
            1e-12,
            "alpha",
        );
        assert_eq!(design[0], [-1.0, -1.0]);
        assert_eq!(design[1], [1.0, -1.0]);
        assert_close(design[4][0], -std::f64::consts::SQRT_2, 1e-12, "axial");
        assert_close(design[7][1], std::f64::consts::SQRT_2, 1e-12, "axial");
        assert_eq!(design[12], [0.0, 0.0]);
        assert_eq!(
            central_composite(3, 6, CcdAlpha::Rotatable).unwrap().len(),
            20
        );
        assert_close(
            CcdAlpha::Rotatable.value(3),
            1.681792830507429,
            1e-12,
            "alpha k=3",
        );
        assert_close(CcdAlpha::Rotatable.value(4), 2.0, 1e-12, "alpha k=4");
        let face = central_composite(3, 1, CcdAlpha::FaceCentred).unwrap();
        assert_eq!(face.len(), 15);
        assert!(face.iter().flatten().all(|v| v.abs() <= 1.0));
        assert!(matches!(
            central_composite(1, 3, CcdAlpha::FaceCentred),
            Err(DoeError::OutOfRange { .. })
        ));
    }

    /// y = 3 + 1.5 x1 − 2 x2 + 0.5 x3 − x1² + 0.25 x2² + 2 x3² + 0.75 x1x2 − 0.5 x1x3 +
    /// 1.25 x2x3.
    const EXACT: [f64; 10] = [3.0, 1.5, -2.0, 0.5, -1.0, 0.25, 2.0, 0.75, -0.5, 1.25];

    fn exact_quadratic(x: &[f64]) -> f64 {
        dot(&quadratic_row(x), &EXACT)
    }

    #[test]
    fn quadratic_fit_recovers_an_exact_model_on_a_box_behnken_design() {
        let design = box_behnken(3, 3).unwrap();
        let y: Vec<f64> = design
            .iter()
            .map(|x| exact_quadratic(x.as_slice()))
            .collect();
        let model = fit_quadratic(&design, &y).unwrap();
        let names: Vec<&str> = model.terms.iter().map(|t| t.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "1", "x1", "x2", "x3", "x1^2", "x2^2", "x3^2", "x1*x2", "x1*x3", "x2*x3"
            ]
        );
        for (term, expected) in model.terms.iter().zip(EXACT) {
            assert_close(term.coefficient, expected, 1e-9, &term.name);
        }
        assert_close(model.r_squared, 1.0, 1e-12, "R2");
        assert_eq!(model.residual_df, 5);
        let lof = model.lack_of_fit.as_ref().unwrap();
        assert_eq!(lof.pure_error_df, 2);
        assert_eq!(lof.lack_of_fit_df, 3);
        // Identical centre responses: no pure error, so no F test.
        assert_eq!(lof.f_value, None);
        assert_close(
            model.predict(&[0.3, -0.7, 0.2]),
            exact_quadratic(&[0.3, -0.7, 0.2]),
            1e-9,
            "predict",
        );
        assert_eq!(model.coefficient("x2*x3"), Some(model.terms[9].coefficient));
    }

    #[test]
    fn quadratic_fit_on_montgomery_ccd_example() {
        // Montgomery, Design and Analysis of Experiments, the chemical-process yield example
        // of the central composite design (k = 2, 5 centre points), in this module's run order.
        // Fitted model printed there:
        // ŷ = 79.94 + 0.99x1 + 0.52x2 − 1.38x1² − 1.00x2² + 0.25x1x2.
        let design = central_composite(2, 5, CcdAlpha::Rotatable).unwrap();
        let y = [
            76.5, 78.0, 77.0, 79.5, 75.6, 78.4, 77.0, 78.5, 79.9, 80.3, 80.0, 79.7, 79.8,
        ];
        let names = ["time".to_string(), "temp".to_string()];
        let model = fit_quadratic_named(&design, &y, &names).unwrap();
        let expected = [
            ("1", 79.94),
            ("time", 0.9949747468305841),
            ("temp", 0.5151650429449539),
            ("time^2", -1.3762499999999946),
            ("temp^2", -1.001250000000009),
            ("time*temp", 0.25),
        ];
        for (name, value) in expected {
            assert_close(model.coefficient(name).unwrap(), value, 1e-9, name);
        }
        assert_close(model.r_squared, 0.9827683078293585, 1e-10, "R2");
        assert_close(
            model.adj_r_squared.unwrap(),
            0.9704599562789004,
            1e-10,
            "adj R2",
        );
        assert_close(
            model.residual_sum_of_squares,
            0.4952918535755306,
            1e-10,
            "SS resid",
        );
        let lof = model.lack_of_fit.as_ref().unwrap();
        assert_close(lof.pure_error_sum_of_squares, 0.212, 1e-10, "SS pure error");
        assert_eq!((lof.pure_error_df, lof.lack_of_fit_df), (4, 3));
        assert_close(
            lof.f_value.unwrap(),
            1.7817097709153324,
            1e-8,
            "F lack of fit",
        );
        assert_close(
            lof.p_value.unwrap(),
            0.28969546257810774,
            1e-8,
            "p lack of fit",
        );
    }

    #[test]
    fn quadratic_fit_errors() {
        // Without centre points every run of a rotatable CCD lies on one circle, so the
        // intercept and the squares are confounded.
        let design = central_composite(2, 0, CcdAlpha::Rotatable).unwrap();
        let y: Vec<f64> = design.iter().map(|x| x[0] + 2.0 * x[1] * x[1]).collect();
        assert_eq!(
            fit_quadratic(&design, &y).unwrap_err(),
            DoeError::Singular { terms: 6 }
        );
        let few = &design[..5];
        assert_eq!(
            fit_quadratic(few, &y[..5]).unwrap_err(),
            DoeError::TooFewRuns { runs: 5, terms: 6 }
        );
        assert!(matches!(
            fit_quadratic(&design, &y[..3]),
            Err(DoeError::LengthMismatch { .. })
        ));
    }

    fn fitted(k: usize, f: impl Fn(&[f64]) -> f64) -> Quadratic {
        let design = if k == 2 {
            central_composite(2, 1, CcdAlpha::Rotatable).unwrap()
        } else {
            box_behnken(k, 3).unwrap()
        };
        let y: Vec<f64> = design.iter().map(|x| f(x.as_slice())).collect();
        fit_quadratic(&design, &y).unwrap()
    }

    #[test]
    fn optimise_matches_two_targets() {
        // Two planes that hit their targets together only at (0.2, −0.5).
        let first = fitted(2, |x| 10.0 + 2.0 * x[0] + x[1]);
        let second = fitted(2, |x| 10.0 - x[0] + 3.0 * x[1]);
        let best = optimise(
            &[(&first, 9.9, 1.0), (&second, 8.3, 1.0)],
            &[(-1.0, 1.0); 2],
        )
        .unwrap();
        assert_close(best[0], 0.2, 1e-4, "x1");
        assert_close(best[1], -0.5, 1e-4, "x2");
    }

    #[test]
    fn optimise_stays_inside_the_bounds() {
        // The bowl's minimum (5 at x1 = 2) lies outside the box: the best point is on its face.
        let bowl = fitted(2, |x| 5.0 + (x[0] - 2.0).powi(2) + (x[1] + 0.5).powi(2));
        let best = optimise(&[(&bowl, 5.0, 1.0)], &[(-1.0, 1.0); 2]).unwrap();
        assert_close(best[0], 1.0, 1e-9, "x1 on the bound");
        assert_close(best[1], -0.5, 1e-3, "x2");
    }

    #[test]
    fn optimise_five_factors_by_axis_scans() {
        let centre = [0.2, -0.3, 0.1, 0.4, -0.1];
        let bowl = fitted(5, |x| {
            1.0 + x
                .iter()
                .zip(centre)
                .map(|(v, c)| (v - c).powi(2))
                .sum::<f64>()
        });
        let best = optimise(&[(&bowl, 1.0, 1.0)], &[(-1.0, 1.0); 5]).unwrap();
        for (value, expected) in best.iter().zip(centre) {
            assert_close(*value, expected, 1e-3, "coordinate");
        }
    }

    #[test]
    fn optimise_rejects_bad_inputs() {
        let plane = fitted(2, |x| 10.0 + x[0]);
        assert!(matches!(
            optimise(&[(&plane, 0.0, 1.0)], &[(-1.0, 1.0); 2]),
            Err(DoeError::OutOfRange { .. })
        ));
        assert!(matches!(
            optimise(&[(&plane, 10.0, 1.0)], &[(-1.0, 1.0); 3]),
            Err(DoeError::LengthMismatch { .. })
        ));
        assert!(matches!(
            optimise(&[(&plane, 10.0, 1.0)], &[(1.0, -1.0); 2]),
            Err(DoeError::OutOfRange { .. })
        ));
        assert!(matches!(
            optimise(&[], &[(-1.0, 1.0); 2]),
            Err(DoeError::OutOfRange { .. })
        ));
    }

    #[test]
    fn solver_handles_pivoting_and_singularity() {
        // Needs a row swap: the first pivot is zero.
        let a = [vec![0.0, 2.0], vec![3.0, 1.0]];
        let x = solve(&a, &[4.0, 5.0]).unwrap();
        assert_close(x[0], 1.0, 1e-12, "x0");
        assert_close(x[1], 2.0, 1e-12, "x1");
        let singular = [vec![1.0, 2.0], vec![2.0, 4.0]];
        assert_eq!(solve(&singular, &[1.0, 2.0]), None);
    }
}
