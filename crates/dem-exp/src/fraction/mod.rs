//! The volume-fraction study (the paper's Fig. 7): two-phase samples cooled with brittle
//! bond failure, frozen, tensile-tested, against the Hashin–Shtrikman bounds.
//!
//! Per phase, (E_m, r_m) come from the calibration law at the sample's cn, α_m = α_M (eq. 1),
//! and the bond strength σ_μf from the phase's tensile strength σ_Mf through a tensile test
//! to failure (σ_Mf is proportional to σ_μf, so one test with unit strength gives the factor).
//! Each (fraction, sample) case: pack, place inclusions, bond, test undamaged (E "without
//! cracks"), cool sequentially linearly from the start to the end temperature, test the
//! frozen damaged sample (E "with cracks").

use std::path::{Path, PathBuf};
use std::time::Instant;

use dem_beam::{BeamMaterial, FailureCriterion};
use dem_domain::InclusionParams;
use dem_solve::sequential::{free_thermal_response, linear_bond_load};
use dem_solve::{
    BondedModel, CoolingParams, InterfaceRule, PeriodicModel, tensile_strength_sequentially,
};
use serde::{Deserialize, Serialize};

use crate::bounds::{Isotropic, hashin_shtrikman};
use crate::config::{
    MaterialConfig, SampleConfig, Shape, Source, TestConfig, check_cn, check_materials,
};
use crate::plot::{Chart, Mark, Series};
use crate::run::{RunOptions, StageTime, Stopwatch, mean_and_std, run_cases};
use crate::samples;
use crate::snapshots::{LogConfig, SnapshotConfig, Watch};
use crate::specimen::Specimen;
use crate::store::{CaseStore, write_atomic};
use crate::{Allowed, CsvProblem, ExpError, Problem};

mod again;
mod cooling;
mod output;
mod stress;

pub use again::{SavedCoolingExperiment, SavedCoolingOutcome, SavedSample};
use cooling::*;
pub use cooling::{CoolingConfig, CoolingSolver, Preconditioner};
pub use output::FIG7_HEADER;
use output::*;
use stress::*;

/// A volume-fraction experiment file.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FractionExperiment {
    /// Free text.
    #[serde(default)]
    pub description: Option<String>,
    /// The calibration law, relative to this file (`--law` overrides it).
    pub law: PathBuf,
    /// Apply a law made under another test protocol or cn definition (the differences are
    /// then printed and written into the summary and report).
    #[serde(default)]
    pub allow_protocol_mismatch: bool,
    /// Inclusion volume fractions (0 gives the matrix alone).
    pub fractions: Vec<f64>,
    /// Random samples per fraction.
    #[serde(default = "three")]
    pub samples: usize,
    /// Coordination number of every sample.
    pub coordination: f64,
    /// How the beam of a bond between two phases is made.
    #[serde(default)]
    pub interface: Interface,
    /// Measured E against fraction, CSV `fraction,young_modulus_gpa[,std_gpa]`, relative to
    /// this file. None: the figure says no experimental data was given.
    #[serde(default)]
    pub experimental_csv: Option<PathBuf>,
    /// The samples.
    #[serde(default)]
    pub sample: SampleConfig,
    /// The inclusions.
    pub inclusion: InclusionConfig,
    /// The temperature history.
    pub cooling: CoolingConfig,
    /// The strength calibration.
    #[serde(default)]
    pub strength: StrengthConfig,
    /// The tensile test (the law's protocol).
    #[serde(default)]
    pub test: TestConfig,
    /// Exactly two: the matrix (phase 0) then the inclusion (phase 1).
    pub material: Vec<MaterialConfig>,
    /// Snapshots of each case's cooling (`cooling` kind: the final state when absent;
    /// `volume_fraction`: none when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub snapshots: Option<SnapshotConfig>,
    /// The log CSV of each case's explicit cooling.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub log: Option<LogConfig>,
}

fn three() -> usize {
    3
}

/// How the beam of an interface bond (matrix to inclusion) is made (`interface`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Interface {
    /// The two phases' half-beams in series.
    #[default]
    Series,
    /// The weaker phase's beam.
    WeakerPhase,
    /// The mean of the two phases' beams.
    Mean,
}

impl Interface {
    /// The solver's rule.
    pub fn rule(self) -> InterfaceRule {
        match self {
            Self::Series => InterfaceRule::Series,
            Self::WeakerPhase => InterfaceRule::WeakerPhase,
            Self::Mean => InterfaceRule::Mean,
        }
    }
}

/// Inclusion settings.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InclusionConfig {
    /// Inclusion diameter, µm.
    pub diameter_um: f64,
    /// Accepted |achieved − target| of the inclusion fraction by element volumes.
    #[serde(default = "fraction_tolerance")]
    pub fraction_tolerance: f64,
}

fn fraction_tolerance() -> f64 {
    0.015
}

/// The tensile-strength calibration.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StrengthConfig {
    /// Elements of the one-phase strength sample.
    #[serde(default = "strength_elements")]
    pub elements: usize,
    /// Relative event window.
    #[serde(default = "strength_window")]
    pub window: f64,
}

fn strength_elements() -> usize {
    3000
}
fn strength_window() -> f64 {
    0.01
}

impl Default for StrengthConfig {
    fn default() -> Self {
        Self {
            elements: strength_elements(),
            window: strength_window(),
        }
    }
}

/// Strength calibration of one phase.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PhaseCalibration {
    /// Phase name.
    pub name: String,
    /// Beam E_m, GPa.
    pub e_m_gpa: f64,
    /// r_m.
    pub r_m: f64,
    /// Macroscopic strength of the phase's sample with unit bond strength (ratio σ_M/σ_μf).
    pub strength_ratio: f64,
    /// Calibrated bond strength σ_μf, MPa.
    pub bond_strength_mpa: f64,
    /// CTE, 1/K.
    pub cte_per_k: f64,
}

/// One (fraction, sample) case.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FractionCase {
    /// Target inclusion fraction.
    pub fraction_target: f64,
    /// Achieved fraction (element volumes).
    pub fraction_actual: f64,
    /// Sample index.
    pub sample: u32,
    /// Elements.
    pub elements: usize,
    /// Inclusions placed.
    pub inclusions: usize,
    /// Bonds by class (matrix, inclusion, interface).
    pub bonds_by_class: [usize; 3],
    /// Broken bonds by class.
    pub broken_by_class: [usize; 3],
    /// Temperature of the first break, °C (None: no damage).
    pub onset_temperature_c: Option<f64>,
    /// (temperature °C, cumulative broken matrix, inclusion, interface) at each event.
    pub damage_history: Vec<(f64, [usize; 3])>,
    /// Mean radial and hoop virial stress of the matrix elements bonded to an inclusion (the
    /// first layer, in that inclusion's radial frame) at the end temperature without
    /// failure, MPa.
    pub shell_stress_mpa: Option<[f64; 2]>,
    /// Mean axial stress N/A of the interface bonds at the end temperature without failure
    /// (the radial traction across the interface, compressive negative), MPa.
    #[serde(default)]
    pub interface_stress_mpa: Option<f64>,
    /// The same over the interface bonds away from any other inclusion (no second inclusion
    /// within one element diameter of the glass end), MPa, and their share of the interface
    /// bonds.
    #[serde(default)]
    pub open_interface_stress_mpa: Option<(f64, f64)>,
    /// E undamaged, GPa.
    pub e_no_cracks_gpa: f64,
    /// ν undamaged.
    pub nu_no_cracks: f64,
    /// E after cooling, GPa.
    pub e_cracks_gpa: f64,
    /// ν after cooling.
    pub nu_cracks: f64,
    /// Solves (sequential) or time steps (explicit) of the cooling.
    pub cooling_solves: usize,
    /// Wall time of the cooling, s.
    #[serde(default)]
    pub cooling_wall_s: f64,
    /// Broken bonds of the same cooling at half the window or rate (`halving_check`).
    #[serde(default)]
    pub broken_at_half_rate: Option<usize>,
    /// Wall time of that second cooling, s.
    #[serde(default)]
    pub halving_wall_s: f64,
    /// Wall time, s.
    pub wall_s: f64,
    /// The time step (explicit) or event (sequential) of the checkpoint the cooling went on
    /// from (`--resume` after an interruption); absent for a cooling run in one go.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resumed_from_step: Option<u64>,
}

/// One row of fig7.csv.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Fig7Row {
    /// Target fraction.
    pub fraction_target: f64,
    /// Mean achieved fraction.
    pub fraction_actual: f64,
    /// HS lower bound E, GPa.
    pub e_hs_lower_gpa: f64,
    /// HS upper bound E, GPa.
    pub e_hs_upper_gpa: f64,
    /// Mean E undamaged, GPa.
    pub e_no_cracks_gpa: f64,
    /// Its standard deviation.
    pub e_no_cracks_std_gpa: f64,
    /// Mean E damaged, GPa.
    pub e_cracks_gpa: f64,
    /// Its standard deviation.
    pub e_cracks_std_gpa: f64,
    /// Broken bonds over all bonds.
    pub broken_bond_fraction: f64,
    /// Relative change of the broken-bond count at half the window or rate, mean ± std
    /// over the samples (the quasi-static check; None when it was not run).
    pub half_rate_change: Option<(f64, f64)>,
    /// Wall time of the fraction's cases, s.
    pub wall_s: f64,
}

/// What the study produced.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FractionOutcome {
    /// Per-phase calibration.
    pub phases: Vec<PhaseCalibration>,
    /// The figure's rows.
    pub rows: Vec<Fig7Row>,
    /// Every case.
    pub cases: Vec<FractionCase>,
    /// Whether experimental data was given.
    pub experimental_points: usize,
    /// Stage times.
    pub stages: Vec<StageTime>,
}

impl FractionExperiment {
    /// Writes the cooled sample of case (`fraction`, `k`) as a sample state into
    /// `states/<case>/` of `out`.
    /// Each phase's fracture energy, J/m² (`None`: brittle).
    fn fracture_energies(&self) -> Vec<Option<f64>> {
        self.material
            .iter()
            .map(|m| m.fracture_energy_j_m2)
            .collect()
    }

    /// `model` with its bonds softening by the phases' fracture energies, if any has one;
    /// a bond too long for its phase's is the config's mistake, named by its key.
    fn softened(
        &self,
        source: &Source,
        sample: &dem_domain::Sample,
        mut model: BondedModel,
    ) -> Result<BondedModel, ExpError> {
        let energies = self.fracture_energies();
        if energies.iter().all(Option::is_none) {
            return Ok(model);
        }
        match model.set_fracture_energies(sample, &energies) {
            Ok(()) => Ok(model),
            Err(dem_solve::SolveError::SnapBack {
                phase,
                fracture_energy,
                length,
                element_size,
                smallest,
            }) => Err(source.invalid(
                &format!("material.{phase}.fracture_energy_j_m2"),
                Problem::SnapBack {
                    fracture_energy,
                    length_um: length * 1e6,
                    element_size_um: element_size * 1e6,
                    smallest,
                },
            )),
            Err(e) => Err(e.into()),
        }
    }

    fn save_state(
        &self,
        out: &Path,
        fraction: f64,
        k: u32,
        sample: &dem_domain::Sample,
        cell: &Cell<'_>,
        cooling: &Damage,
        materials: &[BeamMaterial],
    ) -> Result<(), ExpError> {
        let phases: Vec<(&str, BeamMaterial)> = self
            .material
            .iter()
            .zip(materials)
            .map(|(m, b)| (m.name.as_str(), *b))
            .collect();
        let mut state =
            dem_solve::save_state(sample, cell.beams(), &phases, self.interface.rule())?;
        dem_solve::state::record_fracture_energies(&mut state, &self.fracture_energies());
        let c = &self.cooling;
        cooling.record(&mut state, c.end_temperature_c - c.start_temperature_c);
        state.reference_temperature_c = Some(c.start_temperature_c);
        let dir = out
            .join("states")
            .join(format!("fraction{fraction:.3}_sample{k}"));
        samples::write_state(&dir, &state)?;
        Ok(())
    }

    /// Checks the file's values.
    pub fn validate(&self, source: &Source) -> Result<(), ExpError> {
        self.sample.validate(source, "sample")?;
        self.test.resolve_specimen(source, "test", &self.sample)?;
        check_cn(source, "coordination", self.coordination)?;
        if self.material.len() != 2 {
            return Err(source.invalid(
                "material",
                Problem::WrongCount {
                    what: "materials",
                    given: self.material.len(),
                    expected: 2,
                    reason: "the matrix then the inclusion",
                },
            ));
        }
        check_materials(source, &self.material)?;
        for (k, m) in self.material.iter().enumerate() {
            let missing = |key, needed_by| {
                source.invalid(
                    &format!("material.{k}"),
                    Problem::Missing {
                        key,
                        needed_by,
                        of: Some(m.name.clone()),
                    },
                )
            };
            if m.thermal_expansion_per_k.is_none() {
                return Err(missing("thermal_expansion_per_k", "a temperature schedule"));
            }
            if m.tensile_strength_mpa.is_none() {
                return Err(missing("tensile_strength_mpa", "brittle failure"));
            }
            // Softening bonds run in the explicit solver on a box; the sequentially linear
            // one would need its saw-tooth form, a periodic cell its own fracture works.
            if m.fracture_energy_j_m2.is_some()
                && (self.cooling.solver == CoolingSolver::Sequential
                    || self.sample.shape == Shape::Periodic)
            {
                return Err(source.invalid(
                    &format!("material.{k}.fracture_energy_j_m2"),
                    Problem::NotUsedHere {
                        kind: if self.sample.shape == Shape::Periodic {
                            "periodic-cell cooling"
                        } else {
                            "sequentially linear cooling"
                        },
                        what: "fracture energies",
                        advice: "softening bonds need [cooling] solver = \"explicit\" on a box sample; leave fracture_energy_j_m2 out for brittle bonds",
                    },
                ));
            }
        }
        self.sample
            .refuse_imported(source, "volume_fraction and cooling")?;
        source.at_least(
            "fractions",
            "inclusion fractions",
            self.fractions.len(),
            1,
            None,
        )?;
        source.distinct("fractions", "inclusion fraction", &self.fractions, 3)?;
        for &f in &self.fractions {
            source.check(
                "fractions",
                "inclusion fraction",
                f,
                "",
                Allowed::Closed(0.0, 0.6),
                Some("larger ones cannot be placed"),
            )?;
        }
        source.check(
            "inclusion.diameter_um",
            "inclusion diameter",
            self.inclusion.diameter_um,
            " µm",
            Allowed::Positive,
            None,
        )?;
        let c = &self.cooling;
        c.validate_temperatures(source)?;
        source.at_least(
            "cooling.ramp_steps",
            "ramp steps",
            usize::try_from(c.ramp_steps).unwrap_or(usize::MAX),
            100,
            Some("the explicit ramp must be slow"),
        )?;
        source.check(
            "cooling.density_kg_m3",
            "density",
            c.density_kg_m3,
            " kg/m³",
            Allowed::Positive,
            None,
        )?;
        c.validate_sequential(source)?;
        if let Some(s) = &self.snapshots {
            s.validate_for_cooling(source, "snapshots")?;
        }
        if let Some(l) = &self.log {
            l.validate(source, "log")?;
        }
        // A cadence the solver has no use for is a mistake, not a default.
        let sequential = self.cooling.solver == CoolingSolver::Sequential;
        let not_here = |key: &str, what, advice| {
            Err(source.invalid(
                key,
                Problem::NotUsedHere {
                    kind: if sequential {
                        "sequentially linear cooling"
                    } else {
                        "explicit cooling"
                    },
                    what,
                    advice,
                },
            ))
        };
        if let Some(s) = &self.snapshots {
            if sequential && s.every_steps.is_some() {
                return not_here(
                    "snapshots.every_steps",
                    "time steps",
                    "give every_events or every_kelvin",
                );
            }
            if !sequential && s.every_events.is_some() {
                return not_here(
                    "snapshots.every_events",
                    "events",
                    "give every_steps or every_kelvin",
                );
            }
        }
        if sequential && self.log.is_some() {
            return not_here(
                "log",
                "a step log",
                "use solver = \"explicit\", or the events of damage_history.csv",
            );
        }
        c.validate_checkpoints(source)?;
        source.at_least("samples", "samples per fraction", self.samples, 1, None)?;
        source.at_least(
            "strength.elements",
            "elements",
            self.strength.elements,
            8,
            None,
        )?;
        source.check(
            "strength.window",
            "window",
            self.strength.window,
            "",
            Allowed::ClosedOpen(0.0, 0.1),
            None,
        )?;
        Ok(())
    }

    /// Runs the study.
    pub fn run(
        &self,
        source: &Source,
        options: &RunOptions,
        law_path: Option<&Path>,
    ) -> Result<FractionOutcome, ExpError> {
        let clock = Stopwatch::start();
        let base = source.path.parent().unwrap_or(Path::new("."));
        let law = crate::law_file::read(
            &law_path
                .map(Path::to_path_buf)
                .unwrap_or_else(|| base.join(&self.law)),
        )?;
        let specimen = self.test.resolve_specimen(source, "test", &self.sample)?;
        // The strength calibration pulls a box to failure: a periodic cell has no faces.
        let (test, strength_shape) = match &specimen {
            Specimen::Box(t) => (t.clone(), self.sample.shape),
            Specimen::Periodic(p) => (
                dem_solve::TensileTest {
                    strain: self.test.strain,
                    cg: p.cg,
                    ..Default::default()
                },
                Shape::Cube,
            ),
        };
        let rule = self.interface.rule();
        let criterion = FailureCriterion::MaxNormalStress;
        let cn = self.coordination;
        let experimental = match &self.experimental_csv {
            Some(p) => read_experimental(&base.join(p))?,
            None => vec![],
        };

        // Phase calibration: (E_m, r_m) from the law, σ_μf from a test to failure.
        let store = CaseStore::new(&options.out);
        let mut phases = vec![];
        for (k, m) in self.material.iter().enumerate() {
            let id = format!("strength_{}", m.name);
            if let Some(p) = options
                .resume
                .then(|| store.load::<PhaseCalibration>(&id))
                .flatten()
            {
                phases.push(p);
                continue;
            }
            options.may_compute(std::slice::from_ref(&id))?;
            let micro = law
                .inverse(m.young_modulus_gpa * 1e9, m.poisson_ratio, cn, false)
                .map_err(|e| {
                    source.invalid(
                        &format!("material.{k}"),
                        Problem::Unreachable {
                            material: m.name.clone(),
                            source: e,
                        },
                    )
                })?;
            let cfg = SampleConfig {
                elements: self.strength.elements,
                shape: strength_shape,
                ..self.sample.clone()
            };
            let mut sample = samples::pack(&cfg, 500 + k as u64)?;
            samples::bond(&mut sample, cn, cfg.seed + 500)?;
            let unit = BeamMaterial {
                strength: 1.0,
                ..BeamMaterial::elastic(micro.micro_young_modulus, micro.radius_ratio)
            };
            let model = BondedModel::from_sample(&sample, &[unit], rule)?;
            let s = tensile_strength_sequentially(
                &model,
                &test.faces(&sample),
                &test,
                criterion,
                self.strength.window,
                0.7,
                5000,
            )?;
            let strength_ratio = s.peak_stress;
            let p = PhaseCalibration {
                name: m.name.clone(),
                e_m_gpa: micro.micro_young_modulus / 1e9,
                r_m: micro.radius_ratio,
                strength_ratio,
                bond_strength_mpa: m.tensile_strength_mpa.expect("validated") / strength_ratio,
                cte_per_k: m.thermal_expansion_per_k.expect("validated"),
            };
            store.save(&id, &p)?;
            phases.push(p);
        }
        let materials: Vec<BeamMaterial> = phases
            .iter()
            .map(|p| BeamMaterial {
                thermal_expansion: p.cte_per_k,
                strength: p.bond_strength_mpa * 1e6,
                ..BeamMaterial::elastic(p.e_m_gpa * 1e9, p.r_m)
            })
            .collect();
        let mut stages = vec![clock.stage("strength calibration")];

        let delta_t = self.cooling.end_temperature_c - self.cooling.start_temperature_c;
        // Largest fraction first: its coolings are the longest, so the two cores finish
        // together instead of one waiting on a 45 % sample started last.
        let mut cases: Vec<(f64, u32)> = self
            .fractions
            .iter()
            .flat_map(|&f| (0..self.samples as u32).map(move |k| (f, k)))
            .collect();
        cases.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        let (results, _) = run_cases(
            options,
            &cases,
            |&(f, k)| format!("fraction{:.3}_sample{k}", f),
            |&(f, k)| -> Result<FractionCase, ExpError> {
                let start = Instant::now();
                let mut sample = samples::pack(&self.sample, k as u64)?;
                let mut inclusions = 0;
                if f > 0.0 {
                    let report = dem_domain::place_inclusions(
                        &mut sample,
                        &InclusionParams {
                            diameter_m: self.inclusion.diameter_um * 1e-6,
                            volume_fraction: f,
                            tolerance: self.inclusion.fraction_tolerance,
                            seed: self.sample.seed + 7919 * k as u64,
                            ..Default::default()
                        },
                    )?;
                    inclusions = report.n_inclusions;
                }
                samples::bond(&mut sample, cn, self.sample.seed + k as u64)?;
                let class: Vec<usize> = (0..sample.bonds.len())
                    .map(|b| sample.bond_class(b).code() as usize)
                    .collect();
                let mut bonds_by_class = [0; 3];
                class.iter().for_each(|&c| bonds_by_class[c] += 1);
                let checked = self
                    .cooling
                    .halving_samples
                    .is_none_or(|n| (k as usize) < n);
                let halving = self.cooling.halving_check && checked && f > 0.0;
                let cell = match &specimen {
                    Specimen::Box(_) => Cell::Box {
                        model: self.softened(
                            source,
                            &sample,
                            BondedModel::from_sample(&sample, &materials, rule)?,
                        )?,
                        faces: test.faces(&sample),
                        test: &test,
                    },
                    Specimen::Periodic(cell_test) => Cell::Periodic {
                        model: PeriodicModel::from_sample(&sample, &materials, rule)?,
                        test: cell_test,
                    },
                };
                let undamaged = cell.moduli(None, None)?;
                let stress = match &cell {
                    Cell::Box { model, .. } if !sample.inclusions.is_empty() => {
                        Some(shell_stress(model, &sample, delta_t, &self.test)?)
                    }
                    _ => None,
                };
                let case = format!("fraction{:.3}_sample{k}", f);
                let mut watch = (self.snapshots.is_some() || self.log.is_some()).then(|| {
                    let w = Watch::new(
                        &sample,
                        self.snapshots.as_ref(),
                        self.log
                            .as_ref()
                            .map(|l| (l, options.out.join("logs").join(format!("{case}.csv")))),
                        crate::snapshots::case_dir(&options.out, &case),
                        self.cooling.start_temperature_c,
                        criterion,
                    )
                    .with_beams(cell.beams());
                    match &cell {
                        Cell::Box { model, .. }
                            if self.cooling.solver == CoolingSolver::Sequential =>
                        {
                            w.with_box_model(model)
                        }
                        _ => w,
                    }
                });
                let t = Instant::now();
                let checkpoint = |name: String| CheckpointFile {
                    path: options.out.join("checkpoints").join(format!("{name}.ckpt")),
                    resume: options.resume,
                };
                let cooling = cell.cool(
                    &self.cooling,
                    criterion,
                    watch.as_mut(),
                    Some(&checkpoint(case.clone())),
                )?;
                let cooling_wall_s = t.elapsed().as_secs_f64();
                let (broken_at_half_rate, halving_wall_s) = if halving {
                    let t = Instant::now();
                    let half = checkpoint(format!("{case}_half"));
                    let n = cell
                        .cool(&self.cooling.halved(), criterion, None, Some(&half))?
                        .broken
                        .len();
                    (Some(n), t.elapsed().as_secs_f64())
                } else {
                    (None, 0.0)
                };
                let damaged =
                    cell.moduli(Some(&cooling.active), cooling.stiffness_factors.as_deref())?;
                if self.cooling.save_state {
                    self.save_state(&options.out, f, k, &sample, &cell, &cooling, &materials)?;
                }
                let mut broken_by_class = [0; 3];
                let mut damage_history = vec![];
                for &(bond, dt) in &cooling.broken {
                    broken_by_class[class[bond]] += 1;
                    let t = self.cooling.start_temperature_c + dt;
                    match damage_history.last_mut() {
                        Some((tl, counts)) if *tl == t => *counts = broken_by_class,
                        _ => damage_history.push((t, broken_by_class)),
                    }
                }
                Ok(FractionCase {
                    fraction_target: f,
                    fraction_actual: sample.phase_volume_fraction(1),
                    sample: k,
                    elements: sample.len(),
                    inclusions,
                    bonds_by_class,
                    broken_by_class,
                    onset_temperature_c: cooling
                        .broken
                        .first()
                        .map(|b| self.cooling.start_temperature_c + b.1),
                    damage_history,
                    shell_stress_mpa: stress.as_ref().map(|s| s.first_layer),
                    interface_stress_mpa: stress.as_ref().map(|s| s.interface),
                    open_interface_stress_mpa: stress.as_ref().map(|s| s.open_interface),
                    e_no_cracks_gpa: undamaged.0 / 1e9,
                    nu_no_cracks: undamaged.1,
                    e_cracks_gpa: damaged.0 / 1e9,
                    nu_cracks: damaged.1,
                    cooling_solves: cooling.solves_or_steps,
                    cooling_wall_s,
                    broken_at_half_rate,
                    halving_wall_s,
                    wall_s: start.elapsed().as_secs_f64(),
                    resumed_from_step: cooling.resumed_from_step,
                })
            },
            "fig. 7 cases",
        )?;
        stages.push(clock.stage("cooling and tests"));
        let mut cases: Vec<FractionCase> = results.into_iter().flatten().collect();
        cases.sort_by(|a, b| {
            (a.fraction_target.total_cmp(&b.fraction_target)).then(a.sample.cmp(&b.sample))
        });
        let [m, i] = [&self.material[0], &self.material[1]];
        let (mi, ii) = (
            Isotropic {
                young_modulus: m.young_modulus_gpa * 1e9,
                poisson_ratio: m.poisson_ratio,
            },
            Isotropic {
                young_modulus: i.young_modulus_gpa * 1e9,
                poisson_ratio: i.poisson_ratio,
            },
        );
        let mut rows = vec![];
        for &f in &self.fractions {
            let at: Vec<&FractionCase> = cases.iter().filter(|c| c.fraction_target == f).collect();
            if at.is_empty() {
                continue;
            }
            let stats = |v: Vec<f64>| mean_and_std(&v);
            let (actual, _) = stats(at.iter().map(|c| c.fraction_actual).collect());
            let hs = hashin_shtrikman(mi, ii, actual);
            let (e0, s0) = stats(at.iter().map(|c| c.e_no_cracks_gpa).collect());
            let (e1, s1) = stats(at.iter().map(|c| c.e_cracks_gpa).collect());
            let broken: usize = at
                .iter()
                .map(|c| c.broken_by_class.iter().sum::<usize>())
                .sum();
            let bonds: usize = at
                .iter()
                .map(|c| c.bonds_by_class.iter().sum::<usize>())
                .sum();
            let changes: Vec<f64> = at
                .iter()
                .filter_map(|c| {
                    let broken: usize = c.broken_by_class.iter().sum();
                    c.broken_at_half_rate
                        .filter(|_| broken > 0)
                        .map(|h| h as f64 / broken as f64 - 1.0)
                })
                .collect();
            let half_rate_change = (!changes.is_empty()).then(|| stats(changes));
            rows.push(Fig7Row {
                half_rate_change,
                fraction_target: f,
                fraction_actual: actual,
                e_hs_lower_gpa: hs.lower.young_modulus / 1e9,
                e_hs_upper_gpa: hs.upper.young_modulus / 1e9,
                e_no_cracks_gpa: e0,
                e_no_cracks_std_gpa: s0,
                e_cracks_gpa: e1,
                e_cracks_std_gpa: s1,
                broken_bond_fraction: broken as f64 / bonds as f64,
                wall_s: at.iter().map(|c| c.wall_s).sum(),
            });
        }
        write_outputs(&options.out, &rows, &cases, &experimental, mi, ii)?;
        stages.push(clock.stage("figure"));
        Ok(FractionOutcome {
            phases,
            rows,
            cases,
            experimental_points: experimental.len(),
            stages,
        })
    }
}
