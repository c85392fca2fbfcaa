//! A single tensile test, and making or converting one sample (`dem sample`).
//!
//! The beam parameters come from one of three places: given directly (`[beam]`), from a
//! calibration law's inverse (`[target]` with `method = "law"`), or calibrated directly on
//! this very sample (`method = "direct"`: a secant on r_m and a rescale of E_m).

use std::path::{Path, PathBuf};

use dem_beam::BeamMaterial;
use dem_domain::Sample;
use dem_solve::{BondedModel, InterfaceRule, TensileResult};
use serde::{Deserialize, Serialize};

use crate::config::{SampleConfig, Source, TestConfig};
use crate::plot::{Chart, Mark, Series};
use crate::run::{RunOptions, StageTime, Stopwatch};
use crate::samples::{self, SampleFormat, SampleInclusions, SampleInfo};
use crate::store::write_json;
use crate::{Allowed, ExpError, Problem};

/// A tensile-test experiment file.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TensileExperiment {
    /// Free text.
    #[serde(default)]
    pub description: Option<String>,
    /// The sample (its `coordination` is required unless it comes from CSV files).
    #[serde(default)]
    pub sample: SampleConfig,
    /// The test.
    #[serde(default)]
    pub test: TestConfig,
    /// Beam parameters given directly.
    #[serde(default)]
    pub beam: Option<BeamConfig>,
    /// Or a macroscopic target to calibrate for.
    #[serde(default)]
    pub target: Option<TargetConfig>,
    /// Write the sample as ParaView `.vtp` with the bond forces of the test.
    #[serde(default)]
    pub vtp: bool,
    /// After the elastic test, a sequentially linear test to failure (`[failure]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failure: Option<FailureTestConfig>,
    /// A saved sample (`[sample] state`) is tested along each of these axes (the damage of
    /// a cooled sample is anisotropic where the cracks are); default: the `[test]` axis.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub axes: Vec<crate::config::Axis>,
    /// Snapshots of the test to failure (`[snapshots]`, with `[failure]`): every n events
    /// and the final state, into `snapshots/failure/`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub snapshots: Option<crate::snapshots::SnapshotConfig>,
}

/// A sequentially linear tensile test to failure (`[failure]`): the stress–strain envelope
/// of the sample with every bond of strength `bond_strength_mpa`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FailureTestConfig {
    /// The bonds' tensile strength σ_μf, MPa.
    pub bond_strength_mpa: f64,
    /// Bonds within this relative failure load of the next one break in the same event.
    #[serde(default = "failure_window")]
    pub window: f64,
    /// The test stops once the stress falls below this share of the peak.
    #[serde(default = "failure_drop")]
    pub drop: f64,
    /// At most this many events.
    #[serde(default = "failure_events")]
    pub max_events: usize,
}

fn failure_window() -> f64 {
    0.01
}
fn failure_drop() -> f64 {
    0.7
}
fn failure_events() -> usize {
    5000
}

/// What a test to failure measured.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FailureOutcome {
    /// Peak stress, MPa.
    pub peak_stress_mpa: f64,
    /// Strain at the peak.
    pub peak_strain: f64,
    /// Bonds broken when the test stopped.
    pub broken: usize,
    /// Events (solves).
    pub events: usize,
}

/// Beam parameters.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BeamConfig {
    /// E_m, GPa.
    pub young_modulus_gpa: f64,
    /// r_m.
    pub radius_ratio: f64,
}

/// A macroscopic target.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetConfig {
    /// E_M, GPa.
    pub young_modulus_gpa: f64,
    /// ν_M.
    pub poisson_ratio: f64,
    /// Where the beam parameters come from.
    #[serde(default)]
    pub method: TargetMethod,
    /// The law file for `method = "law"` (relative to this file), or the start of `direct`.
    #[serde(default)]
    pub law: Option<PathBuf>,
    /// Relative tolerance on ν_M of the direct calibration.
    #[serde(default = "direct_tolerance")]
    pub tolerance: f64,
    /// Apply a law made under another test protocol or cn definition (the differences are
    /// then printed and written into the summary and report).
    #[serde(default)]
    pub allow_protocol_mismatch: bool,
}

fn direct_tolerance() -> f64 {
    1e-3
}

/// How the beam parameters of a `[target]` are found (`[target] method`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TargetMethod {
    /// Invert a calibration law.
    Law,
    /// Calibrate on this very sample.
    #[default]
    Direct,
}

/// What the test measured.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TensileOutcome {
    /// The sample.
    pub sample: SampleInfo,
    /// E_m used, GPa.
    pub e_m_gpa: f64,
    /// r_m used.
    pub r_m: f64,
    /// The direct calibration's probes, if any.
    pub direct: Option<dem_calib::DirectCalibration>,
    /// E_M, GPa.
    pub young_modulus_gpa: f64,
    /// ν_M.
    pub poisson_ratio: f64,
    /// Relative residual of the solve.
    pub residual: f64,
    /// Iterations.
    pub iterations: usize,
    /// Reaction balance |F_min + F_max| / |F_max|.
    pub reaction_balance: f64,
    /// Elements excluded as not load-bearing.
    pub excluded_elements: usize,
    /// The test to failure, with `[failure]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failure: Option<FailureOutcome>,
    /// A saved sample's E and ν along each axis tested (the first is `young_modulus_gpa`
    /// and `poisson_ratio`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub axes: Vec<crate::saved::AxisModulus>,
    /// What a saved sample had been through.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damage: Option<crate::saved::SavedDamage>,
    /// Stage times.
    pub stages: Vec<StageTime>,
}

/// Builds (or loads) the sample of a `[sample]` section, bonded to its cn.
pub fn make_sample(cfg: &SampleConfig, source: &Source) -> Result<(Sample, SampleInfo), ExpError> {
    make_sample_with(cfg, source, |_| Ok(()))
}

/// As [`make_sample`], with `decorate` (inclusions) applied to the elements before they are
/// bonded.
fn make_sample_with(
    cfg: &SampleConfig,
    source: &Source,
    decorate: impl FnOnce(&mut Sample) -> Result<(), ExpError>,
) -> Result<(Sample, SampleInfo), ExpError> {
    if let Some(header) = &cfg.state {
        let base = source.path.parent().unwrap_or(Path::new("."));
        let s = samples::read_state(&base.join(header))?.sample;
        let info = SampleInfo::of(&s, 0, s.coordination_number(), 0, f64::NAN);
        return Ok((s, info));
    }
    if let (Some(e), Some(b)) = (&cfg.elements_csv, &cfg.bonds_csv) {
        let mut s = samples::load_csv(source, e, b)?;
        decorate(&mut s)?;
        let info = match cfg.coordination {
            Some(cn) => samples::bond(&mut s, cn, 0)?,
            None => SampleInfo::of(&s, 0, s.coordination_number(), 0, f64::NAN),
        };
        return Ok((s, info));
    }
    let cn = cfg.coordination.ok_or_else(|| {
        source.invalid(
            "sample.coordination",
            Problem::Missing {
                key: "coordination (the cn to bond to)",
                needed_by: "a packed sample",
                of: None,
            },
        )
    })?;
    let mut s = samples::pack(cfg, 0)?;
    decorate(&mut s)?;
    let info = samples::bond(&mut s, cn, cfg.seed)?;
    Ok((s, info))
}

/// Writes a sample as CSV (`elements.csv`, `bonds.csv`) and for ParaView (`sample.vtp` with
/// the extra bond fields, `sample_spheres.vtp`, `sample_box.vtp`, `sample.pvd`).
pub fn write_sample(
    out: &Path,
    sample: &Sample,
    bond_fields: &[(&str, &[f64])],
) -> Result<(), ExpError> {
    samples::write_formats(out, sample, &samples::DEFAULT_FORMATS, bond_fields).map(|_| ())
}

impl TensileExperiment {
    /// Checks the file's values.
    pub fn validate(&self, source: &Source) -> Result<(), ExpError> {
        self.sample.validate(source, "sample")?;
        if let Some(s) = &self.snapshots {
            if self.sample.state.is_some() {
                return Err(source.invalid(
                    "snapshots",
                    Problem::NotUsedHere {
                        kind: "tensile test of a saved sample",
                        what: "snapshots",
                        advice: "its frozen test breaks no bond: leave out [snapshots]",
                    },
                ));
            }
            if self.failure.is_none() {
                return Err(source.invalid(
                    "snapshots",
                    Problem::Missing {
                        key: "[failure]",
                        needed_by: "[snapshots] (they show a test to failure; vtp = true writes the elastic test's deformed sample)",
                        of: None,
                    },
                ));
            }
            s.validate_for_tensile(source, "snapshots")?;
        }
        if self.sample.state.is_some() {
            if self.failure.is_some() {
                return Err(source.invalid(
                    "failure",
                    Problem::NotUsedHere {
                        kind: "tensile",
                        what: "a test to failure of a saved sample",
                        advice: "leave out [failure], or test a packed sample",
                    },
                ));
            }
            return crate::saved::validate(self, source);
        }
        if !self.axes.is_empty() {
            return Err(source.invalid(
                "axes",
                Problem::NotUsedHere {
                    kind: "tensile",
                    what: "`axes` without a saved sample",
                    advice: "pull a packed sample along [test] load_axis, or give [sample] state",
                },
            ));
        }
        self.test.resolve(source, "test", self.sample.shape)?;
        match (&self.beam, &self.target) {
            (Some(b), None) => {
                source.check(
                    "beam.young_modulus_gpa",
                    "the beam modulus",
                    b.young_modulus_gpa,
                    " GPa",
                    Allowed::Positive,
                    None,
                )?;
                source.check(
                    "beam.radius_ratio",
                    "the radius ratio",
                    b.radius_ratio,
                    "",
                    crate::config::BEAM_RADIUS_RATIO,
                    Some(crate::config::BEAM_RADIUS_RATIO_REASON),
                )?;
            }
            (None, Some(t)) => {
                source.check(
                    "target.young_modulus_gpa",
                    "the target modulus",
                    t.young_modulus_gpa,
                    " GPa",
                    Allowed::Positive,
                    None,
                )?;
                source.check(
                    "target.poisson_ratio",
                    "the target Poisson's ratio",
                    t.poisson_ratio,
                    "",
                    Allowed::Open(-1.0, 0.5),
                    None,
                )?;
                if t.method == TargetMethod::Law && t.law.is_none() {
                    return Err(source.invalid(
                        "target.law",
                        Problem::Missing {
                            key: "law",
                            needed_by: "method = \"law\"",
                            of: None,
                        },
                    ));
                }
            }
            _ => return Err(source.invalid("beam", Problem::BeamOrTarget)),
        }
        if let Some(f) = &self.failure {
            source.check(
                "failure.bond_strength_mpa",
                "the bond strength",
                f.bond_strength_mpa,
                " MPa",
                Allowed::Positive,
                None,
            )?;
            source.check(
                "failure.window",
                "window",
                f.window,
                "",
                Allowed::ClosedOpen(0.0, 0.1),
                None,
            )?;
            source.check(
                "failure.drop",
                "the stop share of the peak",
                f.drop,
                "",
                Allowed::Open(0.0, 1.0),
                None,
            )?;
            source.at_least("failure.max_events", "events", f.max_events, 1, None)?;
        }
        Ok(())
    }

    /// Runs the test.
    pub fn run(&self, source: &Source, options: &RunOptions) -> Result<TensileOutcome, ExpError> {
        if let Some(state) = &self.sample.state {
            return crate::saved::tensile(self, source, options, state);
        }
        let clock = Stopwatch::start();
        let test = self.test.resolve(source, "test", self.sample.shape)?;
        let (sample, info) = make_sample(&self.sample, source)?;
        let faces = test.faces(&sample);
        let mut stages = vec![clock.stage("sample")];
        let run = |em: f64, r: f64| -> Result<(BondedModel, TensileResult), ExpError> {
            let model = BondedModel::from_sample(
                &sample,
                &[BeamMaterial::elastic(em, r)],
                InterfaceRule::Series,
            )?;
            let result = test.run(&model, &faces)?;
            Ok((model, result))
        };
        let base = source.path.parent().unwrap_or(Path::new("."));
        let (em, r, direct) = match (&self.beam, &self.target) {
            (Some(b), _) => (b.young_modulus_gpa * 1e9, b.radius_ratio, None),
            (None, Some(t)) => {
                let law = t
                    .law
                    .as_ref()
                    .map(|p| crate::law_file::read(&base.join(p)))
                    .transpose()?;
                let from_law = law
                    .as_ref()
                    .map(|l| l.inverse(t.young_modulus_gpa * 1e9, t.poisson_ratio, info.cn, false))
                    .transpose()?;
                if t.method == TargetMethod::Law {
                    let p = from_law.expect("validated: law given");
                    (p.micro_young_modulus, p.radius_ratio, None)
                } else {
                    let start = from_law.map_or(0.5, |p| p.radius_ratio);
                    let unit = 1e12;
                    let c = dem_calib::calibrate_directly(
                        t.young_modulus_gpa * 1e9,
                        t.poisson_ratio,
                        start,
                        (0.02, 2.0),
                        t.tolerance,
                        12,
                        |r| -> Result<(f64, f64), ExpError> {
                            let (_, res) = run(unit, r)?;
                            Ok((res.young_modulus / unit, res.poisson_ratio))
                        },
                    )??;
                    (c.micro_young_modulus, c.radius_ratio, Some(c))
                }
            }
            (None, None) => unreachable!("validated"),
        };
        let (model, result) = run(em, r)?;
        stages.push(clock.stage("tensile test"));
        if self.vtp {
            let mut u = vec![0.0; 6 * model.len()];
            for e in 0..model.len() {
                u[6 * e..6 * e + 3].copy_from_slice(&result.displacement[e].to_array());
                u[6 * e + 3..6 * e + 6].copy_from_slice(&result.rotation[e].to_array());
            }
            let axial: Vec<f64> = (0..model.ends.len())
                .map(|b| {
                    dem_solve::sequential::linear_bond_load(
                        &model,
                        b,
                        &model.reference_stiffness(b),
                        &u,
                        0.0,
                    )
                    .axial_force
                })
                .collect();
            // The deformed positions and end rotations, where the model keeps the sample's
            // element order.
            let moved: Vec<glam::DVec3> = sample
                .positions
                .iter()
                .zip(&result.displacement)
                .map(|(p, u)| *p + *u)
                .collect();
            let rotation: Vec<f64> = result.rotation.iter().flat_map(|r| r.to_array()).collect();
            let mut snap =
                dem_domain::Snapshot::new(&sample).bond_field("axial_force_n", 1, &axial)?;
            if moved.len() == sample.len() {
                snap = snap
                    .with_positions(&moved)?
                    .point_field("rotation_rad", 3, &rotation)?;
            }
            samples::write_snapshot(&options.out, &snap, &samples::DEFAULT_FORMATS)?;
        }
        // The curves: the elastic test's line, or the envelope of the test to failure.
        let a = test.axis;
        let mean_u = |set: &[u32]| {
            set.iter()
                .map(|&e| result.displacement[e as usize][a])
                .sum::<f64>()
                / set.len().max(1) as f64
        };
        let elongation = mean_u(&faces[2 * a + 1]) - mean_u(&faces[2 * a]);
        let length = elongation / result.strain;
        let area = result.reactions[1].abs() / result.stress;
        let (curve, failure) = match &self.failure {
            None => (
                (0..=10)
                    .map(|k| k as f64 / 10.0)
                    .map(|t| (t * result.strain, t * result.stress))
                    .collect::<Vec<_>>(),
                None,
            ),
            Some(f) => {
                let strong = BondedModel::from_sample(
                    &sample,
                    &[BeamMaterial {
                        strength: f.bond_strength_mpa * 1e6,
                        ..BeamMaterial::elastic(em, r)
                    }],
                    InterfaceRule::Series,
                )?;
                let criterion = dem_beam::FailureCriterion::MaxNormalStress;
                let s = match &self.snapshots {
                    None => dem_solve::tensile_strength_sequentially(
                        &strong,
                        &faces,
                        &test,
                        criterion,
                        f.window,
                        f.drop,
                        f.max_events,
                    )?,
                    Some(cfg) => {
                        let mut watch = crate::snapshots::Watch::for_tensile(
                            &sample,
                            cfg,
                            crate::snapshots::case_dir(&options.out, "failure"),
                            &strong,
                            criterion,
                        );
                        dem_solve::tensile_strength_sequentially_observed(
                            &strong,
                            &faces,
                            &test,
                            criterion,
                            f.window,
                            f.drop,
                            f.max_events,
                            &mut watch,
                        )
                        .map_err(|e| watch.explain(e))?
                    }
                };
                stages.push(clock.stage("test to failure"));
                let mut curve = vec![(0.0, 0.0)];
                curve.extend(&s.curve);
                let mut csv = String::from("strain,stress_mpa\n");
                for (e, st) in &curve {
                    csv.push_str(&format!("{e:e},{:e}\n", st / 1e6));
                }
                crate::store::write_atomic(&options.out.join("stress_strain.csv"), csv.as_bytes())?;
                Chart {
                    title: "Tensile test to failure (sequentially linear)".into(),
                    x_label: "axial strain".into(),
                    y_label: "axial stress (MPa)".into(),
                    series: vec![Series::new(
                        "DEM envelope",
                        Mark::Line,
                        curve.iter().map(|&(e, st)| (e, st / 1e6)),
                    )],
                    note: None,
                }
                .save(&options.out.join("stress_strain"))?;
                (
                    curve,
                    Some(FailureOutcome {
                        peak_stress_mpa: s.peak_stress / 1e6,
                        peak_strain: s.peak_strain,
                        broken: s.broken,
                        events: s.solves,
                    }),
                )
            }
        };
        let mut csv = String::from("displacement_m,force_n\n");
        for (e, st) in &curve {
            csv.push_str(&format!("{:e},{:e}\n", e * length, st * area));
        }
        crate::store::write_atomic(&options.out.join("force_displacement.csv"), csv.as_bytes())?;
        Chart {
            title: "Tensile test: force against displacement".into(),
            x_label: "elongation between the end layers (µm)".into(),
            y_label: "reaction force (N)".into(),
            series: vec![Series::new(
                if failure.is_some() {
                    "DEM, to failure"
                } else {
                    "DEM, elastic test"
                },
                Mark::Line,
                curve.iter().map(|&(e, st)| (e * length * 1e6, st * area)),
            )],
            note: None,
        }
        .save(&options.out.join("force_displacement"))?;
        let outcome = TensileOutcome {
            failure,
            sample: info,
            e_m_gpa: em / 1e9,
            r_m: r,
            direct,
            young_modulus_gpa: result.young_modulus / 1e9,
            poisson_ratio: result.poisson_ratio,
            residual: result.solve.relative_residual,
            iterations: result.solve.iterations,
            reaction_balance: (result.reactions[0] + result.reactions[1]).abs()
                / result.reactions[1].abs(),
            excluded_elements: result.excluded_elements,
            axes: vec![],
            damage: None,
            stages,
        };
        write_json(&options.out.join("result.json"), &outcome)?;
        Ok(outcome)
    }
}

/// A `kind = "sample"` file, and what `dem sample` reads of any experiment file: its
/// `[sample]` and `[inclusion]` sections and the top-level `coordination` and `fractions` of
/// the kinds that have them (other keys are ignored, so any experiment file will do).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SampleExperiment {
    /// Free text.
    #[serde(default)]
    pub description: Option<String>,
    /// The sample.
    #[serde(default)]
    pub sample: SampleConfig,
    /// The inclusions, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inclusion: Option<SampleInclusions>,
    /// The cn of the kinds that give it at the top level (the first of a list); used when
    /// `[sample]` has none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coordination: Option<OneOrMany>,
    /// The fractions of the volume-fraction kinds: the largest is placed unless the command
    /// line asks for another.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fractions: Option<Vec<f64>>,
    /// The sweep of a calibration file, for its cn (the first of `coordination`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sweep: Option<SweepCn>,
}

/// What `dem sample` reads of a calibration file's `[sweep]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepCn {
    /// The swept cn values.
    #[serde(default)]
    pub coordination: Vec<f64>,
}

/// A number, or a list of numbers of which the first is taken.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum OneOrMany {
    /// One value.
    One(f64),
    /// A list (a sweep).
    Many(Vec<f64>),
}

impl OneOrMany {
    fn first(&self) -> Option<f64> {
        match self {
            Self::One(v) => Some(*v),
            Self::Many(v) => v.first().copied(),
        }
    }
}

impl SampleExperiment {
    /// The fraction to place: `fraction` (the command line), else `[inclusion]
    /// volume_fraction`, else the largest of `fractions`.
    fn fraction(&self, fraction: Option<f64>) -> Option<f64> {
        fraction
            .or(self.inclusion.as_ref().and_then(|i| i.volume_fraction))
            .or(self
                .fractions
                .as_ref()
                .and_then(|f| f.iter().copied().reduce(f64::max)))
    }

    /// Builds (or converts) the sample, inclusions placed, bonded: `fraction` and `cn`
    /// override the file's.
    pub fn build(
        &self,
        source: &Source,
        fraction: Option<f64>,
        cn: Option<f64>,
    ) -> Result<(Sample, SampleInfo), ExpError> {
        self.sample.validate(source, "sample")?;
        let fraction = self.fraction(fraction);
        let inclusions = self.inclusion.clone().unwrap_or_default();
        inclusions.validate(source, fraction)?;
        let mut cfg = self.sample.clone();
        let file_cn = || {
            self.coordination
                .as_ref()
                .and_then(OneOrMany::first)
                .or(self
                    .sweep
                    .as_ref()
                    .and_then(|s| s.coordination.first().copied()))
        };
        if let Some(cn) = cn.or(cfg.coordination).or_else(file_cn) {
            crate::config::check_cn(source, "coordination", cn)?;
            cfg.coordination = Some(cn);
        }
        let seed = cfg.seed;
        make_sample_with(&cfg, source, |s| inclusions.apply(s, fraction, seed))
    }

    /// Builds (or converts) the sample and writes it as CSV and for ParaView into `out`,
    /// with `sample.json`.
    pub fn run(&self, source: &Source, out: &Path) -> Result<SampleInfo, ExpError> {
        self.run_with(source, out, None, None, &samples::DEFAULT_FORMATS)
    }

    /// As [`SampleExperiment::run`], placing `fraction` and bonding to `cn` (if given), and
    /// writing `formats`.
    pub fn run_with(
        &self,
        source: &Source,
        out: &Path,
        fraction: Option<f64>,
        cn: Option<f64>,
        formats: &[SampleFormat],
    ) -> Result<SampleInfo, ExpError> {
        let (sample, mut info) = self.build(source, fraction, cn)?;
        std::fs::create_dir_all(out).map_err(|e| ExpError::io(out, e))?;
        info.files = samples::write_formats(out, &sample, formats, &[])?;
        write_json(&out.join("sample.json"), &info)?;
        Ok(info)
    }
}

/// The one-paragraph summary of a sample written to `out`.
pub fn sample_line(info: &SampleInfo, out: &Path) -> String {
    let inclusions = if info.inclusions > 0 {
        format!(
            ", {} inclusions ({:.3} of the element volume; bonds {} matrix, {} inclusion, {} interface)",
            info.inclusions,
            info.inclusion_fraction,
            info.bonds_by_class[0],
            info.bonds_by_class[1],
            info.bonds_by_class[2]
        )
    } else {
        String::new()
    };
    format!(
        "sample: {} elements, {} bonds, cn {:.3}, packing fraction {:.4}{inclusions}; wrote {} to {}",
        info.elements,
        info.bonds,
        info.cn,
        info.packing_fraction,
        info.files.join(", "),
        out.display()
    )
}

impl SampleExperiment {
    /// What making the sample will hold in memory ([`crate::footprint`]), with `fraction`
    /// (`--fraction`) in place of the file's, if given.
    pub fn footprint(&self, base: &Path, fraction: Option<f64>) -> crate::footprint::Footprint {
        let inclusion = self.inclusion.as_ref().and_then(|i| {
            let fraction = fraction
                .or(i.volume_fraction)
                .or_else(|| self.fractions.as_ref()?.iter().copied().reduce(f64::max))?;
            Some((fraction, i.diameter_um?))
        });
        crate::footprint::Footprint::of(
            &self.sample,
            base,
            inclusion,
            0,
            crate::footprint::Solver::PackingOnly,
        )
    }
}

/// `dem sample`: builds (or converts) the sample of any experiment file, inclusions placed
/// (`fraction` and `cn` override the file's), and writes it in `formats`.
pub fn sample_command(
    path: &Path,
    out: &Path,
    fraction: Option<f64>,
    cn: Option<f64>,
    formats: &[SampleFormat],
) -> Result<String, ExpError> {
    let source = Source::read(path)?;
    // The sample section itself is still checked key by key, with lines.
    let only: SampleExperiment = source.parse()?;
    let base = path.parent().unwrap_or(Path::new("."));
    only.footprint(base, fraction)
        .check(crate::run::MemoryLimit::Available, path)?;
    let info = only.run_with(&source, out, fraction, cn, formats)?;
    Ok(sample_line(&info, out))
}
