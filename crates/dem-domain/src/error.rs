//! The crate's single error type.

use thiserror::Error;

/// Everything that can go wrong when building, bonding, decorating or reading a sample.
///
/// Every user input mistake maps to one variant with a message that says what was wrong
/// and, where it makes sense, what would have been accepted. No public function of this
/// crate panics on bad input.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum DomainError {
    /// A sample that cannot be a bonded packing of its spheres ([`crate::Sample::check_plausible`]).
    #[error("implausible sample: {0}")]
    Implausible(Box<crate::SampleDefect>),
    /// A count (elements, inclusions, ...) was zero or too small for the operation.
    #[error("invalid count for `{name}`: {value} ({reason})")]
    InvalidCount {
        /// Name of the offending parameter.
        name: &'static str,
        /// The value given.
        value: usize,
        /// Why it is rejected.
        reason: &'static str,
    },
    /// A real-valued parameter was out of its valid range (negative radius, NaN, ...).
    #[error("invalid parameter `{name}` = {value}: {reason}")]
    InvalidParameter {
        /// Name of the offending parameter.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What is accepted instead.
        reason: String,
    },
    /// The requested coordination number lies outside what the bonding procedure supports.
    #[error(
        "target coordination number {target} is outside the reachable range [{min}, {max}] \
         (every element needs at least 3 bonds; beyond {max} bonds become non-local)"
    )]
    CoordinationOutOfRange {
        /// The requested mean coordination number.
        target: f64,
        /// Smallest accepted target.
        min: f64,
        /// Largest accepted target.
        max: f64,
    },
    /// The coordination number could not be reached even with the largest candidate cutoff.
    #[error(
        "coordination number {target} cannot be reached: with the largest candidate cutoff \
         {cutoff_factor} x (R_i + R_j) only {candidates} candidate pairs exist (cn {max_cn:.3} at most)"
    )]
    CoordinationUnreachable {
        /// The requested mean coordination number.
        target: f64,
        /// The largest normalised cutoff tried.
        cutoff_factor: f64,
        /// Number of candidate pairs found within it.
        candidates: usize,
        /// The coordination number all those candidates would give.
        max_cn: f64,
    },
    /// An inclusion does not fit inside the container.
    #[error(
        "inclusion diameter {diameter_m} m exceeds the largest diameter that fits in the container, {max_m} m"
    )]
    InclusionTooLarge {
        /// Requested inclusion diameter.
        diameter_m: f64,
        /// Smallest container dimension.
        max_m: f64,
    },
    /// The inclusion volume fraction cannot be placed.
    #[error(
        "inclusion volume fraction {target} cannot be placed: {reason}; \
         the achievable limit here is about {limit:.3}"
    )]
    FractionUnreachable {
        /// The requested volume fraction.
        target: f64,
        /// Estimated achievable fraction (element-volume measure).
        limit: f64,
        /// What failed.
        reason: String,
    },
    /// A CSV file is malformed.
    #[error("{file} CSV, line {line}: {message}")]
    Csv {
        /// Which file: `elements` or `bonds` for a sample, else the name the reader was given
        /// ([`crate::io::csv::read_table`]); the caller, which knows the path, adds it.
        file: String,
        /// 1-based line number in the offending file.
        line: usize,
        /// What is wrong, naming the column.
        message: String,
    },
    /// A named element set does not exist.
    #[error("unknown element set `{name}`; valid names are: {valid}")]
    UnknownSet {
        /// The name asked for.
        name: String,
        /// Comma-separated list of valid names.
        valid: String,
    },
    /// A periodic cell is too small for an interaction reach: a pair could then be
    /// within reach through two images, and minimum-image geometry would miss one.
    #[error(
        "periodic cell too small: an interaction reach of {reach_m} m needs every cell edge \
         longer than twice it, the shortest edge is {min_length_m} m (use more elements)"
    )]
    PeriodicCellTooSmall {
        /// The interaction reach asked for, m.
        reach_m: f64,
        /// The shortest cell edge, m.
        min_length_m: f64,
    },
    /// A field passed to a writer does not have one value (or one tuple of its components)
    /// per element or per bond.
    #[error(
        "field `{field}` has {got} values, expected {expected} ({count} {per} × {components} components)"
    )]
    FieldLength {
        /// The field's name.
        field: String,
        /// What it is given per: `element` or `bond`.
        per: &'static str,
        /// Elements or bonds of the sample.
        count: usize,
        /// Components per value.
        components: usize,
        /// Values expected, `count × components`.
        expected: usize,
        /// Values given.
        got: usize,
    },
    /// A field passed to a writer has a shape or a name the format cannot hold.
    #[error("field `{field}`: {reason}")]
    FieldShape {
        /// The field's name.
        field: String,
        /// What is wrong and what is accepted.
        reason: String,
    },
    /// A sample state header of another format or version than this code reads
    /// ([`crate::io::state`]).
    #[error(
        "sample state of format {} version {}: this code reads format `dem-sample-state` version {supported}",
        format.as_deref().map_or("(none)".to_string(), |f| format!("`{f}`")),
        version.map_or("(none)".to_string(), |v| v.to_string())
    )]
    StateVersion {
        /// The header's `format`, if it has one.
        format: Option<String>,
        /// The header's `version`, if it has one.
        version: Option<u32>,
        /// The version this code reads and writes.
        supported: u32,
    },
    /// A sample state's CSV file parses but is not the one its header was written with (its
    /// checksum differs): corrupted, or from another state.
    #[error(
        "sample state {file} CSV does not match the checksum in its header: the file is corrupted or belongs to another state"
    )]
    StateChecksum {
        /// Which file: `elements` or `bonds`.
        file: &'static str,
    },
    /// An I/O error from the reader or writer passed in.
    #[error("I/O error: {0}")]
    Io(#[from] std::io::Error),
}

/// Shorthand used throughout the crate.
pub(crate) fn invalid(name: &'static str, value: f64, reason: impl Into<String>) -> DomainError {
    DomainError::InvalidParameter {
        name,
        value,
        reason: reason.into(),
    }
}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn check_positive(name: &'static str, value: f64) -> Result<(), DomainError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(invalid(name, value, "must be finite and > 0"))
    }
}
