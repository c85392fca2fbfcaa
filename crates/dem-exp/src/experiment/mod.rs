//! Running an experiment file: parse it by its `kind`, validate, run, write the summary.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::ExpError;
use crate::calibration::{CalibrationExperiment, CalibrationOutcome};
use crate::config::Source;
use crate::footprint::Footprint;
use crate::fraction::{
    FractionExperiment, FractionOutcome, SavedCoolingExperiment, SavedCoolingOutcome,
};
use crate::provenance::{
    Difference, FINGERPRINT_FILE, Fingerprint, GivenIn, InputFile, first_difference,
};
use crate::run::{MemoryLimit, RunOptions};
use crate::runtime::RunTime;
use crate::samples::SampleInfo;
use crate::store::{Shard, write_atomic, write_json};
use crate::tensile::{SampleExperiment, TensileExperiment, TensileOutcome};
use crate::validation::{ValidationExperiment, ValidationOutcome};

mod prepared;
pub use prepared::{Prepared, run_file, run_prepared};

/// What an experiment file asks for: its `kind` key.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    /// The calibration sweep and its laws.
    Calibration,
    /// Validation of a law (Tables 3–4).
    Validation,
    /// The volume-fraction study (Fig. 7).
    VolumeFraction,
    /// A volume-fraction study of one fraction, usually with the explicit solver.
    Cooling,
    /// One tensile test.
    Tensile,
    /// Making (or converting) one sample.
    Sample,
}

impl Kind {
    /// Reads only the `kind` key, so that the kind's schema can then parse the file with
    /// the lines of its errors.
    pub fn of(source: &Source) -> Result<Self, ExpError> {
        #[derive(Deserialize)]
        struct KindOnly {
            kind: Option<Kind>,
        }
        let k: KindOnly = source.parse()?;
        k.kind.ok_or_else(|| ExpError::Parse {
            path: source.path.clone(),
            line: None,
            column: None,
            key: None,
            message: format!(
                "missing key `kind`, expected one of {}",
                Kind::ALL
                    .map(|k| format!("`{}`", crate::config::spelling(&k)))
                    .join(", ")
            ),
        })
    }

    const ALL: [Kind; 6] = [
        Kind::Calibration,
        Kind::Validation,
        Kind::VolumeFraction,
        Kind::Cooling,
        Kind::Tensile,
        Kind::Sample,
    ];
}

/// The key of a saved sample state.
const STATE_KEY: &str = "sample.state";

/// Whether an experiment file sets `[sample] state` (a `cooling` of a saved sample).
fn names_a_state(source: &Source) -> bool {
    toml::from_str::<toml::Table>(&source.text).is_ok_and(|t| {
        t.get("sample")
            .and_then(|s| s.as_table())
            .is_some_and(|s| s.contains_key("state"))
    })
}

/// Elements per sample in quick mode: the pipeline runs end to end in seconds.
pub const QUICK_ELEMENTS: usize = 700;

/// An experiment file, parsed by the schema its `kind` names. Serialised with its `kind`
/// (the `config` of `summary.json`).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Experiment {
    /// The calibration sweep and its laws.
    Calibration(CalibrationExperiment),
    /// Validation of a law (Tables 3–4).
    Validation(ValidationExperiment),
    /// The volume-fraction study (Fig. 7).
    VolumeFraction(FractionExperiment),
    /// A volume-fraction study of one fraction, usually with the explicit solver to compare
    /// with the sequentially linear one: the same pipeline.
    Cooling(FractionExperiment),
    /// A cooling (or heating) of a saved sample (`kind = "cooling"` with `[sample] state`):
    /// serialised as a `cooling`, and parsed by [`Experiment::parse`] only.
    #[serde(rename = "cooling", skip_deserializing)]
    CoolingFromState(SavedCoolingExperiment),
    /// One tensile test.
    Tensile(TensileExperiment),
    /// Making (or converting) one sample.
    Sample(SampleExperiment),
}

impl Experiment {
    /// Parses an experiment file by the schema of its kind.
    pub fn parse(source: &Source) -> Result<Self, ExpError> {
        Ok(match Kind::of(source)? {
            Kind::Calibration => Self::Calibration(source.parse_body()?),
            Kind::Validation => Self::Validation(source.parse_body()?),
            Kind::VolumeFraction => Self::VolumeFraction(source.parse_body()?),
            Kind::Cooling if names_a_state(source) => Self::CoolingFromState(source.parse_body()?),
            Kind::Cooling => {
                let mut e: FractionExperiment = source.parse_body()?;
                // A cooling shows its final state unless told otherwise.
                e.snapshots.get_or_insert_with(Default::default);
                Self::Cooling(e)
            }
            Kind::Tensile => Self::Tensile(source.parse_body()?),
            Kind::Sample => Self::Sample(source.parse_body()?),
        })
    }

    /// Its kind.
    pub fn kind(&self) -> Kind {
        match self {
            Self::Calibration(_) => Kind::Calibration,
            Self::Validation(_) => Kind::Validation,
            Self::VolumeFraction(_) => Kind::VolumeFraction,
            Self::Cooling(_) | Self::CoolingFromState(_) => Kind::Cooling,
            Self::Tensile(_) => Kind::Tensile,
            Self::Sample(_) => Kind::Sample,
        }
    }

    /// The input files the experiment names, by key, as written (relative to the file):
    /// those its kind reads, and only those.
    fn inputs_mut(&mut self) -> Vec<(&'static str, &mut PathBuf)> {
        let mut inputs: Vec<(&'static str, Option<&mut PathBuf>)> = match self {
            Self::Validation(e) => vec![(LAW_KEY, Some(&mut e.law))],
            Self::VolumeFraction(e) | Self::Cooling(e) => vec![
                (LAW_KEY, Some(&mut e.law)),
                ("experimental_csv", e.experimental_csv.as_mut()),
                (STATE_KEY, e.sample.state.as_mut()),
            ],
            Self::CoolingFromState(e) => vec![(STATE_KEY, Some(&mut e.sample.state))],
            Self::Tensile(e) => vec![
                ("target.law", e.target.as_mut().and_then(|t| t.law.as_mut())),
                ("sample.elements_csv", e.sample.elements_csv.as_mut()),
                ("sample.bonds_csv", e.sample.bonds_csv.as_mut()),
                (STATE_KEY, e.sample.state.as_mut()),
            ],
            Self::Sample(e) => vec![
                ("sample.elements_csv", e.sample.elements_csv.as_mut()),
                ("sample.bonds_csv", e.sample.bonds_csv.as_mut()),
                (STATE_KEY, e.sample.state.as_mut()),
            ],
            Self::Calibration(_) => vec![],
        };
        inputs
            .drain(..)
            .filter_map(|(k, p)| p.map(|p| (k, p)))
            .collect()
    }

    /// The protocol a law must have been made with to be applied here (as a law records
    /// it), the key that allows another, and whether it does; `None` for kinds without a
    /// law.
    fn law_protocol(&self) -> Option<(String, &'static str, bool)> {
        match self {
            Self::Validation(e) => Some((
                e.test.describe(e.sample.shape),
                "allow_protocol_mismatch",
                e.allow_protocol_mismatch,
            )),
            Self::VolumeFraction(e) | Self::Cooling(e) => Some((
                e.test.describe(e.sample.shape),
                "allow_protocol_mismatch",
                e.allow_protocol_mismatch,
            )),
            Self::Tensile(e) => e.target.as_ref().map(|t| {
                (
                    e.test.describe(e.sample.shape),
                    "target.allow_protocol_mismatch",
                    t.allow_protocol_mismatch,
                )
            }),
            Self::Calibration(_) | Self::Sample(_) | Self::CoolingFromState(_) => None,
        }
    }

    /// Checks the file's values.
    fn validate(&self, source: &Source) -> Result<(), ExpError> {
        match self {
            Self::Calibration(e) => Study::validate(e, source),
            Self::Validation(e) => Study::validate(e, source),
            Self::VolumeFraction(e) | Self::Cooling(e) => Study::validate(e, source),
            Self::CoolingFromState(e) => Study::validate(e, source),
            Self::Tensile(e) => Study::validate(e, source),
            Self::Sample(e) => Study::validate(e, source),
        }
    }

    /// What the run will hold in memory at its largest ([`crate::footprint`]); imported
    /// sample files are named relative to `base`.
    fn footprint(&self, base: &Path) -> Footprint {
        use crate::footprint::Solver;
        match self {
            Self::Calibration(e) => Footprint::of(&e.sample, base, None, 0, Solver::StaticTest),
            Self::Validation(e) => Footprint::of(&e.sample, base, None, 0, Solver::StaticTest),
            Self::VolumeFraction(e) | Self::Cooling(e) => {
                let fraction = e.fractions.iter().copied().fold(0.0, f64::max);
                Footprint::of(
                    &e.sample,
                    base,
                    Some((fraction, e.inclusion.diameter_um)),
                    e.strength.elements,
                    Solver::StaticTest,
                )
            }
            Self::Tensile(e) => Footprint::of(&e.sample, base, None, 0, Solver::StaticTest),
            Self::CoolingFromState(_) => Footprint::of(
                &crate::config::SampleConfig::default(),
                base,
                None,
                0,
                Solver::StaticTest,
            ),
            Self::Sample(e) => e.footprint(base, None),
        }
    }

    /// How long the run will take ([`crate::runtime`]), its main sample being of `elements`
    /// elements.
    fn run_time(&self, elements: f64) -> RunTime {
        use crate::config::Shape;
        use crate::fraction::CoolingSolver;
        let none = RunTime::default();
        let count = |n: usize| n as f64;
        let periodic = |shape: Shape| shape == Shape::Periodic;
        match self {
            Self::Calibration(e) => {
                let s = &e.sweep;
                let samples = count(s.coordination.len() * s.samples);
                let tests = samples * count(s.young_modulus_gpa.len() * s.radius_ratio.len());
                let t = none.packings(samples, elements);
                if e.test.protocol == crate::protocol::Protocol::Periodic {
                    t.periodic_stiffnesses(tests, elements)
                } else {
                    t.static_tests(tests, elements)
                }
            }
            Self::Validation(e) => {
                let samples = count(e.coordination.len() * e.samples);
                let rows = samples * count(e.material.len());
                let t = none.packings(samples, elements);
                if e.test.protocol == crate::protocol::Protocol::Periodic {
                    t.periodic_stiffnesses(rows, elements)
                } else {
                    t.static_tests(rows, elements)
                }
            }
            Self::VolumeFraction(e) | Self::Cooling(e) => {
                let cases = count(e.fractions.len() * e.samples);
                let halved = count(match e.cooling.halving_check {
                    false => 0,
                    true => {
                        e.samples
                            .min(e.cooling.halving_samples.unwrap_or(e.samples))
                            * e.fractions.len()
                    }
                });
                let strength = count(e.material.len());
                let window = e.cooling.window;
                let mut t = none
                    .packings(strength, count(e.strength.elements))
                    .sequential_runs(strength, count(e.strength.elements), e.strength.window)
                    .packings(cases, elements);
                t = match e.cooling.solver {
                    CoolingSolver::Sequential => t
                        .sequential_runs(cases, elements, window)
                        .sequential_runs(halved, elements, window / 2.0),
                    // The ramp, then as long again to settle and test the frozen sample;
                    // the halving check ramps twice as long.
                    CoolingSolver::Explicit => t.explicit_runs(
                        cases + 2.0 * halved,
                        2.0 * e.cooling.ramp_steps as f64,
                        elements,
                        e.coordination,
                    ),
                };
                // E before and after the cooling.
                if periodic(e.sample.shape) {
                    t.periodic_stiffnesses(2.0 * cases, elements)
                } else {
                    t.static_tests(2.0 * cases, elements)
                }
            }
            Self::Tensile(e) => {
                // A direct calibration takes a handful of tests.
                let tests = match &e.target {
                    Some(t) if t.method == crate::tensile::TargetMethod::Direct => 5.0,
                    _ => 1.0,
                };
                none.packings(1.0, elements).static_tests(tests, elements)
            }
            // One cooling and the tests before and after.
            Self::CoolingFromState(e) => none
                .sequential_runs(1.0, elements, e.cooling.window)
                .static_tests(2.0, elements),
            Self::Sample(_) => none.packings(1.0, elements),
        }
    }

    /// Smaller samples and sweeps, the same pipeline.
    /// The element and bond CSV files of a sample made elsewhere, if the kind reads one.
    fn imported_sample(&self) -> Option<(&Path, &Path)> {
        let sample = match self {
            Self::Tensile(e) => &e.sample,
            Self::Sample(e) => &e.sample,
            _ => return None,
        };
        Some((
            sample.elements_csv.as_deref()?,
            sample.bonds_csv.as_deref()?,
        ))
    }

    /// Why `--quick` would leave this experiment as it is, if it would.
    fn quick_ignored(&self) -> Option<&'static str> {
        match self {
            Self::Sample(_) => {
                Some("writes the sample it is asked for; set a smaller `[sample] elements` instead")
            }
            Self::CoolingFromState(_) => Some(
                "cools the saved sample it reads, which has nothing to shrink; quick mode makes smaller samples",
            ),
            Self::Tensile(e) if e.sample.elements_csv.is_some() => Some(
                "on a sample read from `[sample] elements_csv` has nothing to shrink; quick mode makes smaller samples",
            ),
            _ => None,
        }
    }

    fn shrink(&mut self) {
        match self {
            Self::Calibration(e) => e.shrink(),
            Self::Validation(e) => e.shrink(),
            Self::VolumeFraction(e) | Self::Cooling(e) => e.shrink(),
            Self::CoolingFromState(e) => e.shrink(),
            Self::Tensile(e) => e.shrink(),
            Self::Sample(e) => e.shrink(),
        }
    }

    /// Runs; gives the outcome (as `summary.json` holds it) and the one-paragraph summary.
    fn execute(
        &self,
        source: &Source,
        options: &RunOptions,
    ) -> Result<(serde_json::Value, String), ExpError> {
        match self {
            Self::Calibration(e) => execute(e, source, options),
            Self::Validation(e) => execute(e, source, options),
            Self::VolumeFraction(e) | Self::Cooling(e) => execute(e, source, options),
            Self::CoolingFromState(e) => execute(e, source, options),
            Self::Tensile(e) => execute(e, source, options),
            Self::Sample(e) => execute(e, source, options),
        }
    }
}

/// The key of the law that `--law` replaces.
const LAW_KEY: &str = "law";

/// What each kind of experiment does, so that [`Experiment`] dispatches once.
trait Study {
    /// What a run produces: the `result` of `summary.json`.
    type Outcome: Serialize;
    /// Checks the file's values.
    fn validate(&self, source: &Source) -> Result<(), ExpError>;
    /// Smaller samples and sweeps, the same pipeline.
    fn shrink(&mut self);
    /// Runs into `options.out`.
    fn run(&self, source: &Source, options: &RunOptions) -> Result<Self::Outcome, ExpError>;
    /// The one-paragraph summary of an outcome.
    fn line(&self, outcome: &Self::Outcome, options: &RunOptions) -> String;
}

fn execute<S: Study>(
    study: &S,
    source: &Source,
    options: &RunOptions,
) -> Result<(serde_json::Value, String), ExpError> {
    let outcome = study.run(source, options)?;
    let line = study.line(&outcome, options);
    let file = options.out.join("summary.json");
    let value = serde_json::to_value(&outcome).map_err(|e| ExpError::json(&file, e))?;
    Ok((value, line))
}

impl Study for CalibrationExperiment {
    type Outcome = CalibrationOutcome;
    fn validate(&self, source: &Source) -> Result<(), ExpError> {
        CalibrationExperiment::validate(self, source)
    }
    fn shrink(&mut self) {
        self.sample.elements = self.sample.elements.min(QUICK_ELEMENTS);
        self.sweep.samples = 1;
        self.sweep.young_modulus_gpa.truncate(2);
    }
    fn run(&self, source: &Source, options: &RunOptions) -> Result<CalibrationOutcome, ExpError> {
        CalibrationExperiment::run(self, source, options)
    }
    fn line(&self, out: &CalibrationOutcome, options: &RunOptions) -> String {
        match &out.fits {
            Some(fits) => {
                let c = &fits.criteria;
                format!(
                    "calibration: {} tensile tests; law written to {}; f1 min R² {:.5}, max residual {:.3} %; f2 min R² {:.5}, max residual {:.3} %; E_M ∝ E_m to {:.2e}",
                    out.tests,
                    options.out.join("calibration_law.toml").display(),
                    c.f1.min_r_squared,
                    100.0 * c.f1.max_rel_residual,
                    c.f2.min_r_squared,
                    100.0 * c.f2.max_rel_residual,
                    out.linearity_deviation
                )
            }
            None => format!(
                "calibration shard {}: {} tensile tests stored; merge the shards to fit the law",
                options.shard, out.tests
            ),
        }
    }
}

impl Study for ValidationExperiment {
    type Outcome = ValidationOutcome;
    fn validate(&self, source: &Source) -> Result<(), ExpError> {
        ValidationExperiment::validate(self, source)
    }
    fn shrink(&mut self) {
        self.sample.elements = self.sample.elements.min(QUICK_ELEMENTS);
        self.samples = 1;
    }
    fn run(&self, source: &Source, options: &RunOptions) -> Result<ValidationOutcome, ExpError> {
        ValidationExperiment::run(self, source, options, None)
    }
    fn line(&self, out: &ValidationOutcome, _options: &RunOptions) -> String {
        format!(
            "validation: {} rows ({} unreachable by the law), largest residual {:.3} %",
            out.rows.len(),
            out.unreachable_rows,
            out.max_residual_pct
        )
    }
}

impl Study for FractionExperiment {
    type Outcome = FractionOutcome;
    fn validate(&self, source: &Source) -> Result<(), ExpError> {
        FractionExperiment::validate(self, source)
    }
    fn shrink(&mut self) {
        // Same box, at most ~800 elements: the pipeline, not the resolution.
        let fewer = self.sample.elements.min(800);
        self.sample.element_radius_mm *= (self.sample.elements as f64 / fewer as f64).cbrt();
        self.sample.elements = fewer;
        self.samples = 1;
        self.strength.elements = self.strength.elements.min(600);
        // Whole inclusions of a few elements cannot hit a fraction to 1.5 %.
        self.inclusion.fraction_tolerance = self.inclusion.fraction_tolerance.max(0.05);
    }
    fn run(&self, source: &Source, options: &RunOptions) -> Result<FractionOutcome, ExpError> {
        FractionExperiment::run(self, source, options, None)
    }
    fn line(&self, out: &FractionOutcome, _options: &RunOptions) -> String {
        let rows: Vec<String> = out
            .rows
            .iter()
            .map(|r| {
                format!(
                    "f = {:.3}: E {:.1} → {:.1} GPa (HS⁻ {:.1})",
                    r.fraction_actual, r.e_no_cracks_gpa, r.e_cracks_gpa, r.e_hs_lower_gpa
                )
            })
            .collect();
        format!("volume fraction study: {}", rows.join("; "))
    }
}

impl Study for SavedCoolingExperiment {
    type Outcome = SavedCoolingOutcome;
    fn validate(&self, source: &Source) -> Result<(), ExpError> {
        SavedCoolingExperiment::validate(self, source)
    }
    fn shrink(&mut self) {}
    fn run(&self, source: &Source, options: &RunOptions) -> Result<SavedCoolingOutcome, ExpError> {
        SavedCoolingExperiment::run(self, source, options)
    }
    fn line(&self, out: &SavedCoolingOutcome, _options: &RunOptions) -> String {
        format!(
            "cooling of a saved sample: {} → {} °C, {} more bonds broken ({} of {} in all), E {:.1} → {:.1} GPa",
            out.start_temperature_c,
            out.end_temperature_c,
            out.newly_broken,
            out.after.broken_bonds,
            out.after.bonds,
            out.e_before_gpa,
            out.e_after_gpa
        )
    }
}

impl Study for TensileExperiment {
    type Outcome = TensileOutcome;
    fn validate(&self, source: &Source) -> Result<(), ExpError> {
        TensileExperiment::validate(self, source)
    }
    fn shrink(&mut self) {
        self.sample.elements = self.sample.elements.min(QUICK_ELEMENTS);
    }
    fn run(&self, source: &Source, options: &RunOptions) -> Result<TensileOutcome, ExpError> {
        TensileExperiment::run(self, source, options)
    }
    fn line(&self, out: &TensileOutcome, _options: &RunOptions) -> String {
        format!(
            "tensile test: E_M = {:.3} GPa, ν_M = {:.4} with E_m = {:.2} GPa, r_m = {:.4} ({} elements, cn {:.3}; residual {:.1e}, {} iterations)",
            out.young_modulus_gpa,
            out.poisson_ratio,
            out.e_m_gpa,
            out.r_m,
            out.sample.elements,
            out.sample.cn,
            out.residual,
            out.iterations
        )
    }
}

impl Study for SampleExperiment {
    type Outcome = SampleInfo;
    fn validate(&self, source: &Source) -> Result<(), ExpError> {
        self.sample.validate(source, "sample")
    }
    // A sample file is not shrunk: `dem sample` writes the sample asked for.
    fn shrink(&mut self) {}
    fn run(&self, source: &Source, options: &RunOptions) -> Result<SampleInfo, ExpError> {
        SampleExperiment::run(self, source, &options.out)
    }
    fn line(&self, info: &SampleInfo, options: &RunOptions) -> String {
        crate::tensile::sample_line(info, &options.out)
    }
}

/// What `summary.json` holds: what ran (the resolved experiment), from which files, with
/// which code, and what came out. Reports read it back as this type, so that a field they
/// use cannot be renamed on one side only.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Summary<R> {
    /// The experiment's kind.
    pub kind: Kind,
    /// The code version.
    pub version: String,
    /// The experiment file as given.
    pub experiment_file: String,
    /// Quick mode.
    pub quick: bool,
    /// The shard, "I/N".
    pub shard: String,
    /// SHA-256 of the resolved configuration (see `fingerprint.json`): shards that share it
    /// ran the same experiment.
    #[serde(default)]
    pub config_fingerprint: String,
    /// Every file the run read: the experiment file, then the law and the CSV files as
    /// used (after `--law`), each with its absolute path and content hash.
    #[serde(default)]
    pub inputs: Vec<InputFile>,
    /// What was allowed although it makes the results doubtful (a law applied under another
    /// protocol than its own, with `allow_protocol_mismatch`).
    #[serde(default)]
    pub warnings: Vec<String>,
    /// The experiment as run (defaults filled in, shrunk in quick mode, input paths made
    /// absolute and replaced by `--law`).
    pub config: Experiment,
    /// What came out.
    pub result: R,
}

impl<R: serde::de::DeserializeOwned> Summary<R> {
    /// Reads a `summary.json`.
    pub fn read(path: &Path) -> Result<Self, ExpError> {
        let text = std::fs::read_to_string(path).map_err(|e| ExpError::io(path, e))?;
        serde_json::from_str(&text).map_err(|e| ExpError::json(path, e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn source(text: &str) -> Source {
        Source {
            path: "t.toml".into(),
            text: text.into(),
        }
    }

    /// The kinds a file without one is told of are those serde's parser accepts.
    #[test]
    fn a_missing_kind_lists_every_kind_the_parser_accepts() {
        let accepted = |text: &str| match Kind::of(&source(text)) {
            Err(ExpError::Parse { message, .. }) => message
                .split_once("expected one of ")
                .map(|(_, list)| list.to_string())
                .unwrap_or_else(|| panic!("no list in {message}")),
            other => panic!("a parse error expected, got {other:?}"),
        };
        assert_eq!(accepted("kind = \"nonsense\""), accepted("[sample]\n"));
        assert_eq!(
            Kind::of(&source("kind = \"volume_fraction\"")).unwrap(),
            Kind::VolumeFraction
        );
    }
}
