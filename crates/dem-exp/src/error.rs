//! What can go wrong in an experiment, with what the message needs as typed fields.

use std::fmt;
use std::path::{Path, PathBuf};

use crate::config::{Shape, spelling};
use crate::experiment::Kind;

/// What can go wrong in an experiment.
#[derive(Debug, thiserror::Error)]
pub enum ExpError {
    /// A file or folder could not be read, written or made.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What the system said.
        #[source]
        source: std::io::Error,
    },
    /// An input file that an experiment names, or `--law` gives, and that cannot be read.
    #[error("{}{}: key `{key}`: {}: {source}{}", experiment.display(), line.map(|l| format!(":{l}")).unwrap_or_default(), file.display(), if key.ends_with("law") { " (no calibration law here: run a calibration experiment first, or point it at its calibration_law.toml)" } else { "" })]
    MissingInput {
        /// The experiment file (`<command line>` for `--law`).
        experiment: PathBuf,
        /// The line of the key, when in the file.
        line: Option<usize>,
        /// The key (`law`, `sample.elements_csv`, `--law`).
        key: String,
        /// The file as looked for.
        file: PathBuf,
        /// Why it could not be read.
        #[source]
        source: std::io::Error,
    },
    /// No calibration law at the path an experiment names.
    #[error("{}: {source} (no calibration law here: run a calibration experiment first, or point `law` at its calibration_law.toml)", path.display())]
    NoLaw {
        /// The law file.
        path: PathBuf,
        /// Why it could not be read.
        #[source]
        source: std::io::Error,
    },
    /// A run that would need more memory than it may use.
    #[error("{}: the run needs about {:.1} GB ({:.3e} elements, {:.3e} inclusions at its largest), more than the {:.1} GB it may use; make the sample smaller (or its inclusions larger), or raise the limit with --max-memory-gb", experiment.display(), footprint.bytes / 1e9, footprint.elements, footprint.inclusions, limit_bytes / 1e9)]
    TooLarge {
        /// The experiment file.
        experiment: PathBuf,
        /// The estimate.
        footprint: crate::footprint::Footprint,
        /// The limit, bytes.
        limit_bytes: f64,
    },
    /// A calibration law file that parses but cannot be used (a NaN, a range out of order,
    /// a stiffness that falls with the beam radius).
    #[error("{}: {defect}", path.display())]
    UnusableLaw {
        /// The law file.
        path: PathBuf,
        /// What is wrong with it.
        defect: dem_calib::LawDefect,
    },
    /// A JSON file that does not hold what this code writes (a `summary.json` of another
    /// code version), or a value that cannot be written as JSON.
    #[error("{}: {source}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// serde_json's error, which names the field and the line.
        #[source]
        source: serde_json::Error,
    },
    /// A value that cannot be written as TOML.
    #[error("{}: {source}", path.display())]
    TomlWrite {
        /// The file.
        path: PathBuf,
        /// toml's error.
        #[source]
        source: toml::ser::Error,
    },
    /// A figure that could not be drawn.
    #[error("{}: drawing failed: {source}", path.display())]
    Plot {
        /// The figure file.
        path: PathBuf,
        /// plotters' error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The experiment file is not what its kind reads: TOML syntax, an unknown key, a wrong
    /// type, or a choice that is not one of those listed in the message.
    #[error(
        "{}{}{}: {}{message}",
        path.display(),
        line.map(|l| format!(":{l}")).unwrap_or_default(),
        column.map(|c| format!(":{c}")).unwrap_or_default(),
        key.as_ref().map(|k| format!("key `{k}`: ")).unwrap_or_default()
    )]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line of the offending text, when toml located it.
        line: Option<usize>,
        /// 1-based column (in characters) of the offending text.
        column: Option<usize>,
        /// Dotted key path of the offending key or value, when there is one.
        key: Option<String>,
        /// What is wrong (toml's and serde's message).
        message: String,
    },
    /// A value is physically meaningless.
    #[error("{}{}: key `{key}`: {problem}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    Invalid {
        /// The file (`<command line>` for an option).
        path: PathBuf,
        /// Line of the key, when found.
        line: Option<usize>,
        /// Dotted key path (or the option).
        key: String,
        /// What is wrong and what is allowed (boxed: it is the largest payload, and errors
        /// travel by value through every `Result`).
        problem: Box<Problem>,
    },
    /// An output folder that holds the results of another experiment, mode, code version
    /// or input file.
    #[error("{}: this folder holds results of a different experiment: `{key}` is {now} now, {was} there; resume into a new --out folder, or delete this one", folder.display())]
    ForeignResults {
        /// The output folder.
        folder: PathBuf,
        /// The first key of the resolved configuration that differs (`config.sample.seed`,
        /// `quick`, `version`, `config.law` for a law of other content).
        key: String,
        /// Its value in this run.
        now: String,
        /// Its value in the folder.
        was: String,
    },
    /// `--law` given to a kind that has no `law` key.
    #[error("--law: a {} experiment reads no calibration law{}", spelling(kind), if *kind == Kind::Tensile { " of --law (its law is `[target] law` in the file)" } else { "" })]
    LawNotUsed {
        /// The experiment's kind.
        kind: Kind,
    },
    /// `--shard` given to a kind that runs one case.
    #[error(
        "--shard: a {} experiment runs one case, not a sweep to share out",
        spelling(kind)
    )]
    NothingToShard {
        /// The experiment's kind.
        kind: Kind,
    },
    /// A flag the experiment's kind would ignore: refused, so that a run is never taken for
    /// what it is not.
    #[error("{flag}: a {} experiment {ignores}", spelling(kind))]
    FlagNotUsed {
        /// The flag, as typed.
        flag: &'static str,
        /// The experiment's kind.
        kind: Kind,
        /// Why the kind has no use for it, and what to do instead.
        ignores: &'static str,
    },
    /// A folder given to `dem merge` that no `dem run` made.
    #[error("{}: not the output folder of a `dem run` (no {})", folder.display(), crate::provenance::FINGERPRINT_FILE)]
    NotAShard {
        /// The folder.
        folder: PathBuf,
    },
    /// A shard of another configuration than the one merged.
    #[error("{}: this shard ran a different experiment: `{key}` is {here} in the merged one, {there} in the shard", shard.display())]
    ForeignShard {
        /// The shard's folder.
        shard: PathBuf,
        /// The first key of the resolved configuration that differs.
        key: String,
        /// Its value in the merged experiment.
        here: String,
        /// Its value in the shard.
        there: String,
    },
    /// The same shard given twice.
    #[error("{} and {} are both shard {shard}: give each shard once", first.display(), second.display())]
    DuplicateShard {
        /// The first folder.
        first: PathBuf,
        /// The second.
        second: PathBuf,
        /// The shard, "I/N".
        shard: String,
    },
    /// Shards of different splits of the sweep, whose cases overlap.
    #[error("{} is shard {shard}, but {} is shard {other}: merge shards of one split (the same N)", folder.display(), other_folder.display())]
    MixedSplits {
        /// A folder.
        folder: PathBuf,
        /// Its shard.
        shard: String,
        /// Another folder.
        other_folder: PathBuf,
        /// Its shard.
        other: String,
    },
    /// Shards not given to a merge.
    #[error("shard{} {} of {count} not given: add their folders, or pass --compute-missing to compute their cases here", if missing.len() > 1 { "s" } else { "" }, missing.iter().map(|i| i.to_string()).collect::<Vec<_>>().join(", "))]
    MissingShards {
        /// The 1-based indexes of the shards not given.
        missing: Vec<usize>,
        /// The number of shards.
        count: usize,
    },
    /// Cases that a merge would have to compute.
    #[error("{}: {count} case{} of the sweep not in the shards (e.g. {}): a shard did not finish; resume it, or pass --compute-missing to compute them here", folder.display(), if *count > 1 { "s" } else { "" }, examples.join(", "))]
    MissingCases {
        /// The merged folder.
        folder: PathBuf,
        /// How many.
        count: usize,
        /// The first few case names.
        examples: Vec<String>,
    },
    /// A calibration summary without a law: its sweep is not complete.
    #[error("{}: no calibration law in it: the sweep is not complete (merge its shards)", path.display())]
    NoLawInSummary {
        /// The summary file.
        path: PathBuf,
    },
    /// A CSV of measurements that cannot be read.
    #[error("{}:{line}: {problem}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        problem: CsvProblem,
    },
    /// A CSV file of measurements whose table cannot be read (quoting, columns per row).
    #[error("{}: {source} (expected a header fraction,young_modulus_gpa[,std_gpa])", path.display())]
    MeasurementFile {
        /// The file.
        path: PathBuf,
        /// What the reader found.
        #[source]
        source: dem_domain::DomainError,
    },
    /// A checkpoint a resumed run cannot go on from.
    #[error("{}: {source} (delete it to start the case over)", path.display())]
    Checkpoint {
        /// The checkpoint file.
        path: PathBuf,
        /// Why.
        #[source]
        source: dem_solve::SolveError,
    },
    /// A sample file that cannot be read.
    #[error("{}: {source}", path.display())]
    SampleFile {
        /// The file.
        path: PathBuf,
        /// The domain error.
        #[source]
        source: dem_domain::DomainError,
    },
    /// Building a sample failed.
    #[error(transparent)]
    Domain(#[from] dem_domain::DomainError),
    /// A solve failed.
    #[error(transparent)]
    Solve(#[from] dem_solve::SolveError),
    /// A fit or inversion failed.
    #[error(transparent)]
    Calib(#[from] dem_calib::CalibError),
}

impl ExpError {
    /// [`ExpError::Io`] on `path`.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        ExpError::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    /// [`ExpError::Json`] on `path`.
    pub fn json(path: &Path, source: serde_json::Error) -> Self {
        ExpError::Json {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// Where a number must lie.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Allowed {
    /// Above zero.
    Positive,
    /// The open interval (low, high).
    Open(f64, f64),
    /// The closed interval [low, high].
    Closed(f64, f64),
    /// [low, high).
    ClosedOpen(f64, f64),
    /// (low, high].
    OpenClosed(f64, f64),
    /// Non-zero and below this in magnitude.
    NonZeroBelow(f64),
    /// At least this, and finite.
    AtLeast(f64),
}

impl fmt::Display for Allowed {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::Positive => write!(f, "be > 0"),
            Self::Open(a, b) => write!(f, "lie in ({a}, {b})"),
            Self::Closed(a, b) => write!(f, "lie in [{a}, {b}]"),
            Self::ClosedOpen(a, b) => write!(f, "lie in [{a}, {b})"),
            Self::OpenClosed(a, b) => write!(f, "lie in ({a}, {b}]"),
            Self::NonZeroBelow(m) => write!(f, "be non-zero and below {m} in magnitude"),
            Self::AtLeast(a) => write!(f, "be finite and at least {a}"),
        }
    }
}

impl Allowed {
    /// Whether `value` lies here (NaN never does).
    pub fn holds(self, value: f64) -> bool {
        match self {
            Self::Positive => value.is_finite() && value > 0.0,
            Self::Open(a, b) => value > a && value < b,
            Self::Closed(a, b) => value >= a && value <= b,
            Self::ClosedOpen(a, b) => value >= a && value < b,
            Self::OpenClosed(a, b) => value > a && value <= b,
            Self::NonZeroBelow(m) => value.is_finite() && value != 0.0 && value.abs() < m,
            Self::AtLeast(a) => value.is_finite() && value >= a,
        }
    }
}

fn why(reason: &Option<&'static str>) -> String {
    reason.map(|r| format!(": {r}")).unwrap_or_default()
}

/// What is wrong with a value of an experiment file (or a command-line option).
#[derive(Debug, thiserror::Error)]
pub enum Problem {
    /// A number outside the range where it means something.
    #[error("{quantity} {value}{unit} must {allowed}{}", why(reason))]
    OutOfRange {
        /// What the number is.
        quantity: &'static str,
        /// The value given.
        value: f64,
        /// Its unit, with its leading space (`" GPa"`), or empty.
        unit: &'static str,
        /// Where it must lie.
        allowed: Allowed,
        /// Why, when the range is not self-evident.
        reason: Option<&'static str>,
    },
    /// Fewer entries than what is made of them needs.
    #[error("{given} {what} given: need at least {min}{}", why(reason))]
    TooFew {
        /// What is counted.
        what: &'static str,
        /// How many were given.
        given: usize,
        /// How many are needed.
        min: usize,
        /// Why, when not self-evident.
        reason: Option<&'static str>,
    },
    /// Not the number of entries that is needed.
    #[error("{given} {what} given: need exactly {expected} ({reason})")]
    WrongCount {
        /// What is counted.
        what: &'static str,
        /// How many were given.
        given: usize,
        /// How many are needed.
        expected: usize,
        /// Why.
        reason: &'static str,
    },
    /// A key that another setting needs.
    #[error("{}{needed_by} needs {key}", of.as_ref().map(|m| format!("{m}: ")).unwrap_or_default())]
    Missing {
        /// The missing key.
        key: &'static str,
        /// What needs it.
        needed_by: &'static str,
        /// Whose key (a material's name), if it belongs to one.
        of: Option<String>,
    },
    /// One of two keys given without the other.
    #[error("give both {0} and {1}, or neither")]
    Unpaired(&'static str, &'static str),
    /// Two keys of which exactly one is needed, given both or neither.
    #[error("give exactly one of {0} and {1}")]
    OneOf(&'static str, &'static str),
    /// `[beam]` or `[target]` with a saved sample, whose state holds its materials.
    #[error(
        "a saved sample ([sample] state) holds its beams and materials: drop [beam] and [target]"
    )]
    StateHasMaterials,
    /// `[beam]` and `[target]` both given, or neither.
    #[error("give either [beam] (E_m, r_m) or [target] (E_M, ν_M), not both or neither")]
    BeamOrTarget,
    /// The periodic protocol in an experiment that pulls a box.
    #[error(
        "the periodic protocol serves calibration and validation experiments only; this kind tests box-shaped samples (\"axial_ends\" or \"clamped_ends\")"
    )]
    PeriodicProtocolHere,
    /// The periodic protocol on a sample that is not a periodic cell.
    #[error(
        "the periodic protocol needs [sample] shape = \"periodic\", not \"{}\"",
        spelling(shape)
    )]
    PeriodicProtocolNeedsCell {
        /// The sample's shape.
        shape: Shape,
    },
    /// A cylinder loaded across its axis.
    #[error("a cylinder is pulled along its axis, z: leave load_axis out or set it to \"z\"")]
    CylinderAcrossItsAxis,
    /// A periodic cell under a protocol that pulls faces.
    #[error("a periodic cell has no faces to pull: use [{table}] protocol = \"periodic\" with it")]
    CellHasNoFaces {
        /// The table of the protocol.
        table: String,
    },
    /// A temperature schedule that does not change the temperature.
    #[error("end temperature equals the start ({temperature_c} °C): nothing to cool")]
    NothingToCool {
        /// The start and end temperature, °C.
        temperature_c: f64,
    },
    /// A schedule that does not start where the saved sample is.
    #[error(
        "the saved sample is at {state_c} °C (its stress-free {reference_c} °C and ΔT {delta_t_k} K): start the schedule there"
    )]
    StartsElsewhere {
        /// Where the state is, °C.
        state_c: f64,
        /// Its stress-free temperature, °C.
        reference_c: f64,
        /// Its temperature change, K.
        delta_t_k: f64,
    },
    /// A saved sample without the stress-free temperature a schedule is placed against.
    #[error(
        "the saved sample records no stress-free temperature (reference_temperature_c): a schedule in °C cannot be placed on it"
    )]
    NoReferenceTemperature,
    /// A table the file needs.
    #[error("no [{0}] table")]
    MissingTable(&'static str),
    /// A material the calibration law cannot give beam parameters for.
    #[error("{material}: {source}")]
    Unreachable {
        /// The material's name.
        material: String,
        /// The inverse's error (it names the reachable range).
        #[source]
        source: dem_calib::CalibError,
    },
    /// A list with the same value twice (to the precision the case names keep).
    #[error(
        "{what} {value} is given twice, as entries {first} and {second} (to {decimals} decimals, as the case names write it): give each once"
    )]
    Repeated {
        /// What the list holds.
        what: &'static str,
        /// The value.
        value: f64,
        /// 1-based entry of its first occurrence.
        first: usize,
        /// 1-based entry of its second.
        second: usize,
        /// The decimals values are told apart to.
        decimals: usize,
    },
    /// A fracture energy too small for the sample's elements: its bonds would snap back.
    #[error(
        "a fracture energy of {fracture_energy} J/m² cannot soften bonds {length_um:.1} µm long (elements of mean diameter {element_size_um:.1} µm): give at least {smallest:.4} J/m², or use smaller elements"
    )]
    SnapBack {
        /// The fracture energy given, J/m².
        fracture_energy: f64,
        /// The bond that needs the most, µm.
        length_um: f64,
        /// The sample's mean element diameter, µm.
        element_size_um: f64,
        /// The smallest fracture energy that softens every bond, J/m².
        smallest: f64,
    },
    /// A key a kind reads nothing from.
    #[error("{kind} experiments do not read {what}: {advice}")]
    NotUsedHere {
        /// The kind.
        kind: &'static str,
        /// What is not read.
        what: &'static str,
        /// What to do instead.
        advice: &'static str,
    },
    /// A law made under another protocol than the one it is applied with.
    #[error("the law {} does not hold here: {}; set it to true to apply it anyway (the differences are then written into the summary and report)", law.display(), differences.join("; "))]
    ProtocolMismatch {
        /// The law file.
        law: std::path::PathBuf,
        /// What differs.
        differences: Vec<String>,
    },
    /// A number that is not finite where only finite ones mean something.
    #[error("{value} is not a finite number")]
    NotFinite {
        /// The value.
        value: f64,
    },
    /// A name that cannot be part of a file name.
    #[error(
        "name {name:?} may hold only letters, digits, `_`, `.` and `-`, and may not be empty or start with `.` (it names the output files)"
    )]
    UnsafeName {
        /// The name.
        name: String,
    },
    /// A name given twice.
    #[error(
        "name {name:?} is also that of {first}: names must be unique (they name the output files)"
    )]
    DuplicateName {
        /// The name.
        name: String,
        /// The key of its first use.
        first: String,
    },
    /// A phase given on the command line that is not `E,nu` with E > 0 GPa and ν in
    /// (-1, 0.5).
    #[error("give E in GPa (> 0) and ν in (-1, 0.5) as E,nu; got {given:?}")]
    NotAPhase {
        /// What was given.
        given: Vec<f64>,
    },
}

/// What is wrong with a CSV of measurements.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum CsvProblem {
    /// A column the file needs is not in its header.
    #[error("missing column: need fraction and young_modulus_gpa (found {found})")]
    MissingColumn {
        /// The header's columns.
        found: String,
    },
    /// A field that is not a finite number.
    #[error("column {column} ({name}): {value:?} is not a finite number")]
    NotANumber {
        /// 1-based column.
        column: usize,
        /// Its name in the header.
        name: String,
        /// The field.
        value: String,
    },
}
