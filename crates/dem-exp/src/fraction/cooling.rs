//! The cooling step of the study: its configuration, and the sequentially linear or
//! explicit cooling of a box or a periodic cell it runs.

use super::*;
use crate::snapshots::Watch;

/// The solver of a cooling (`[cooling] solver`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CoolingSolver {
    /// Event-driven sequentially linear.
    #[default]
    Sequential,
    /// Damped explicit dynamics.
    Explicit,
}

/// The CG preconditioner of a sequentially linear cooling (`[cooling] preconditioner`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Preconditioner {
    /// A light V-cycle, rebuilt as bonds break.
    Multigrid,
    /// 6×6 blocks of the diagonal.
    BlockJacobi,
}

/// The temperature history: uniform, from the stress-free start to the end.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoolingConfig {
    /// Stress-free temperature (the glass transition), °C.
    pub start_temperature_c: f64,
    /// Final temperature, °C (above the start: heating).
    pub end_temperature_c: f64,
    /// Relative failure-load window of one event of the sequentially linear solver.
    #[serde(default = "default_window")]
    pub window: f64,
    /// The cooling solver.
    #[serde(default)]
    pub solver: CoolingSolver,
    /// Explicit solver: time steps of the temperature ramp (doubling it halves the rate).
    #[serde(default = "default_ramp_steps")]
    pub ramp_steps: u64,
    /// Explicit solver: element density, kg/m³ (only sets the time scale of a quasi-static run).
    #[serde(default = "default_density")]
    pub density_kg_m3: f64,
    /// The quasi-static check: cool every case a second time at half the window
    /// (sequential) or half the rate (explicit) and report how much the broken-bond count
    /// moves. Doubles the cooling cost.
    #[serde(default)]
    pub halving_check: bool,
    /// How many samples of each fraction get the halving check (the first ones); all of
    /// them when absent.
    #[serde(default)]
    pub halving_samples: Option<usize>,
    /// Sequential solver: relative CG residual of each event's solve.
    #[serde(default = "default_cooling_tolerance")]
    pub cg_tolerance: f64,
    /// Sequential solver: the CG preconditioner of each event's solve.
    #[serde(default = "default_cooling_preconditioner")]
    pub preconditioner: Preconditioner,
    /// Save each cooled sample as a sample state (`states/<case>/state.json` with its
    /// `elements.csv` and `bonds.csv`), which `[sample] state` of a later run reads.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub save_state: bool,
    /// Write a checkpoint of each cooling (explicit or sequential) after this much
    /// wall time, minutes (0: none); `--resume` goes on from the last one.
    #[serde(
        default = "default_checkpoint_minutes",
        skip_serializing_if = "is_default_checkpoint_minutes"
    )]
    pub checkpoint_minutes: f64,
    /// And after this many time steps (explicit) or events (sequential); none by default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub checkpoint_steps: Option<u64>,
}

/// Checkpoints every 5 minutes: a run shorter than that writes none.
pub(super) fn default_checkpoint_minutes() -> f64 {
    5.0
}

/// The default is left out of summaries and fingerprints, which it changes nothing in.
fn is_default_checkpoint_minutes(m: &f64) -> bool {
    *m == default_checkpoint_minutes()
}

/// Where a cooling keeps its checkpoint, and whether it goes on from one it finds there.
#[derive(Clone, Debug)]
pub(super) struct CheckpointFile {
    pub(super) path: PathBuf,
    pub(super) resume: bool,
}

pub(super) fn default_cooling_tolerance() -> f64 {
    CoolingParams::default().cg.tolerance
}
pub(super) fn default_cooling_preconditioner() -> Preconditioner {
    match CoolingParams::default().cg.preconditioner {
        dem_solve::Preconditioning::BlockJacobi => Preconditioner::BlockJacobi,
        _ => Preconditioner::Multigrid,
    }
}

pub(super) fn default_window() -> f64 {
    0.005
}
pub(super) fn default_ramp_steps() -> u64 {
    4000
}
pub(super) fn default_density() -> f64 {
    2500.0
}

/// The explicit solver's settings for a quasi-static cooling with brittle failure: the
/// quasi-static time step safety 0.5 (the solver's module doc).
pub(super) fn explicit_params(criterion: FailureCriterion) -> dem_solve::ExplicitParams {
    dem_solve::ExplicitParams {
        time_step: dem_solve::TimeStep::Auto { safety: 0.5 },
        failure: dem_solve::Failure::Brittle {
            criterion,
            max_per_step: None,
        },
        ..Default::default()
    }
}

/// Broken bonds (index, ΔT at the break, K) and the surviving-bond mask of one cooling,
/// with what a sample state records of it.
pub(super) struct Damage {
    pub(super) broken: Vec<(usize, f64)>,
    pub(super) active: Vec<bool>,
    pub(super) solves_or_steps: usize,
    /// The step (explicit) or event (sequential) of each break.
    pub(super) break_steps: Vec<u64>,
    /// The explicit run's end, for a sample state (the sequential solver's poses stay the
    /// reference ones).
    pub(super) end: Option<ExplicitEnd>,
    /// The step of the checkpoint the cooling went on from, if it did.
    pub(super) resumed_from_step: Option<u64>,
    /// Each bond's secant stiffness factor, when bonds softened (explicit, with fracture
    /// energies).
    pub(super) stiffness_factors: Option<Vec<f64>>,
}

impl From<dem_solve::CoolingResult> for Damage {
    fn from(r: dem_solve::CoolingResult) -> Self {
        Self {
            broken: r.broken.iter().map(|b| (b.bond, b.delta_t)).collect(),
            break_steps: r.broken.iter().map(|b| b.event as u64).collect(),
            active: r.active,
            solves_or_steps: r.solves,
            end: None,
            resumed_from_step: None,
            stiffness_factors: None,
        }
    }
}

impl Damage {
    /// Records the cooling in `state` (the undamaged state of the cooled model): alive
    /// flags, breaks, and the explicit run's poses, cell and ΔT; `delta_t` is the
    /// cooling's, K.
    pub(super) fn record(&self, state: &mut dem_domain::SampleState, delta_t: f64) {
        if let Some(end) = &self.end {
            state.poses.clone_from(&end.poses);
            state.velocities = Some(end.velocities.clone());
            state.cell_map = end.cell_map;
        }
        state.alive.clone_from(&self.active);
        state.stiffness_factors.clone_from(&self.stiffness_factors);
        state.broken.iter_mut().for_each(|b| *b = None);
        for (order, (&(bond, dt), &step)) in self.broken.iter().zip(&self.break_steps).enumerate() {
            state.broken[bond] = Some(dem_domain::BondBreak {
                order: order as u32,
                delta_t: dt,
                step,
            });
        }
        state.delta_t = delta_t;
        state.steps = self.solves_or_steps as u64;
    }
}

impl CoolingConfig {
    /// Checks the schedule's temperatures: not below absolute zero, and not one and the
    /// same.
    pub(super) fn validate_temperatures(&self, source: &Source) -> Result<(), ExpError> {
        let c = self;
        for (key, t) in [
            ("cooling.start_temperature_c", c.start_temperature_c),
            ("cooling.end_temperature_c", c.end_temperature_c),
        ] {
            source.check(
                key,
                "temperature",
                t,
                " °C",
                Allowed::AtLeast(-273.15),
                Some("absolute zero is -273.15 °C"),
            )?;
        }
        if c.start_temperature_c == c.end_temperature_c {
            return Err(source.invalid(
                "cooling.end_temperature_c",
                Problem::NothingToCool {
                    temperature_c: c.end_temperature_c,
                },
            ));
        }
        Ok(())
    }

    /// Checks the sequentially linear solver's event window and CG tolerance.
    pub(super) fn validate_sequential(&self, source: &Source) -> Result<(), ExpError> {
        let c = self;
        source.check(
            "cooling.window",
            "window",
            c.window,
            "",
            Allowed::ClosedOpen(0.0, 0.1),
            None,
        )?;
        source.check(
            "cooling.cg_tolerance",
            "the cooling's CG tolerance",
            c.cg_tolerance,
            "",
            Allowed::OpenClosed(0.0, 1e-3),
            Some("looser solves misplace the failures"),
        )?;
        Ok(())
    }

    /// Checks the checkpoint interval, in minutes and in steps (explicit) or events
    /// (sequential).
    pub(super) fn validate_checkpoints(&self, source: &Source) -> Result<(), ExpError> {
        let c = self;
        source.check(
            "cooling.checkpoint_minutes",
            "checkpoint interval",
            c.checkpoint_minutes,
            " min",
            Allowed::AtLeast(0.0),
            Some("0 writes none"),
        )?;
        if let Some(n) = c.checkpoint_steps {
            source.at_least(
                "cooling.checkpoint_steps",
                if c.solver == CoolingSolver::Sequential {
                    "events between checkpoints"
                } else {
                    "steps between checkpoints"
                },
                usize::try_from(n).unwrap_or(usize::MAX),
                1,
                None,
            )?;
        }
        Ok(())
    }

    /// The same cooling, twice as slow: half the event window, or twice the ramp steps.
    pub(super) fn halved(&self) -> Self {
        Self {
            window: 0.5 * self.window,
            ramp_steps: 2 * self.ramp_steps,
            halving_check: false,
            ..self.clone()
        }
    }

    /// Cools `model` from the stress-free start to the end temperature with failure on.
    /// With `watch`, its snapshots and log are written as the cooling runs.
    pub(super) fn cool(
        &self,
        model: &BondedModel,
        criterion: FailureCriterion,
        watch: Option<&mut Watch<'_>>,
        checkpoint: Option<&CheckpointFile>,
    ) -> Result<Damage, ExpError> {
        if self.solver == CoolingSolver::Explicit {
            let density = vec![self.density_kg_m3; model.len()];
            let sim = dem_solve::ExplicitSim::new(model, &density, explicit_params(criterion))?;
            return self.cool_explicitly(sim, watch, checkpoint);
        }
        let params = self.sequential_params(criterion);
        self.sequentially(watch, checkpoint, |observer, checkpoints| {
            let r = dem_solve::sequential::cool_sequentially_observed_with(
                model,
                &params,
                observer,
                checkpoints,
            )?;
            Ok((r.resumed_from_event, r))
        })
    }

    /// Runs a sequentially linear cooling (`run`, given the observer and the checkpoints
    /// it shows its state to and writes) with the checkpoints of `checkpoint`: it goes on
    /// from the one there when resuming, writes them on the configured schedule, and
    /// removes the last once the cooling is done.
    pub(super) fn sequentially(
        &self,
        watch: Option<&mut Watch<'_>>,
        checkpoint: Option<&CheckpointFile>,
        run: impl FnOnce(
            Option<&mut dyn dem_solve::observe::EventObserver>,
            Option<dem_solve::SequentialCheckpointing>,
        )
            -> Result<(Option<usize>, dem_solve::CoolingResult), dem_solve::SolveError>,
    ) -> Result<Damage, ExpError> {
        let mut watch = watch;
        let observer = watch
            .as_deref_mut()
            .map(|w| w as &mut dyn dem_solve::observe::EventObserver);
        let Some(file) = checkpoint else {
            let result = run(observer, None);
            return match (result, watch) {
                (Ok((_, r)), _) => Ok(r.into()),
                (Err(e), Some(w)) => Err(w.explain(e)),
                (Err(e), None) => Err(e.into()),
            };
        };
        let resume = if file.resume {
            match std::fs::read(&file.path) {
                Ok(bytes) => Some(bytes),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
                Err(e) => return Err(ExpError::io(&file.path, e)),
            }
        } else {
            None
        };
        let (sink, failed) = self.checkpoint_sink(&file.path);
        let minutes = (self.checkpoint_minutes > 0.0).then_some(60.0 * self.checkpoint_minutes);
        let result = run(
            observer,
            Some(dem_solve::SequentialCheckpointing {
                every_events: self.checkpoint_steps.map(|n| n as usize),
                every_seconds: minutes,
                sink,
                resume,
            }),
        );
        if let Some(e) = failed.lock().ok().and_then(|mut e| e.take()) {
            return Err(e);
        }
        let (resumed, result) = result.map_err(|source| match source {
            dem_solve::SolveError::Checkpoint(_) => ExpError::Checkpoint {
                path: file.path.clone(),
                source,
            },
            other => match watch {
                Some(w) => w.explain(other),
                None => other.into(),
            },
        })?;
        let _ = std::fs::remove_file(&file.path);
        let mut damage: Damage = result.into();
        damage.resumed_from_step = resumed.map(|e| e as u64);
        Ok(damage)
    }

    /// A sink that writes each checkpoint to `path` atomically (the previous one stays
    /// until the next is whole), and where a failed write keeps its error.
    fn checkpoint_sink(
        &self,
        path: &std::path::Path,
    ) -> (
        dem_solve::CheckpointSink,
        std::sync::Arc<std::sync::Mutex<Option<ExpError>>>,
    ) {
        let failed = std::sync::Arc::new(std::sync::Mutex::new(None));
        let (path, keep) = (path.to_path_buf(), failed.clone());
        let sink: dem_solve::CheckpointSink = Box::new(move |bytes| {
            crate::store::write_durable(&path, bytes).map_err(|e| {
                if let Ok(mut k) = keep.lock() {
                    *k = Some(e);
                }
                dem_solve::SolveError::Checkpoint(dem_solve::CheckpointProblem::NotWritten)
            })
        });
        (sink, failed)
    }

    /// Cools a free periodic cell (zero macro stress): sequentially linearly, or with the
    /// explicit solver and its cell servo.
    pub(super) fn cool_periodic(
        &self,
        model: &PeriodicModel,
        test: &dem_solve::PeriodicTest,
        criterion: FailureCriterion,
        watch: Option<&mut Watch<'_>>,
        checkpoint: Option<&CheckpointFile>,
    ) -> Result<Damage, ExpError> {
        if self.solver == CoolingSolver::Explicit {
            let density = vec![self.density_kg_m3; model.len()];
            let sim =
                dem_solve::ExplicitSim::periodic(model, &density, explicit_params(criterion))?;
            return self.cool_explicitly(sim, watch, checkpoint);
        }
        let params = self.sequential_params(criterion);
        self.sequentially(watch, checkpoint, |observer, checkpoints| {
            let r = test.cool_sequentially_observed_with(model, &params, observer, checkpoints)?;
            Ok((r.damage.resumed_from_event, r.damage))
        })
    }

    /// The explicit cooling of a box or a periodic cell: the ramp over `ramp_steps`, then
    /// to equilibrium.
    pub(super) fn cool_explicitly(
        &self,
        mut sim: dem_solve::ExplicitSim,
        watch: Option<&mut Watch<'_>>,
        checkpoint: Option<&CheckpointFile>,
    ) -> Result<Damage, ExpError> {
        use dem_solve::Equilibrium;
        sim.set_quasi_static_cooling(
            self.start_temperature_c,
            self.end_temperature_c,
            self.ramp_steps,
        )?;
        let sink_error = checkpoint
            .map(|c| self.checkpoint_into(&mut sim, c))
            .transpose()?;
        let resumed_from_step = (sim.steps() > 0).then(|| sim.steps());
        let stop = Equilibrium {
            kinetic_ratio: 1e-8,
            force_ratio: 1e-4,
            max_steps: 50 * self.ramp_steps,
        };
        let mut watch = watch;
        let report = match watch.as_deref_mut() {
            None => sim.run_schedule(&stop),
            Some(w) => sim.run_schedule_observed(&stop, w),
        };
        if let Some(e) = sink_error.and_then(|e| e.lock().ok().and_then(|mut e| e.take())) {
            return Err(e);
        }
        let report = match (report, watch.as_deref_mut()) {
            (Ok(r), _) => r,
            (Err(e), Some(w)) => return Err(w.explain(e)),
            (Err(e), None) => return Err(e.into()),
        };
        if let Some(w) = watch {
            w.finish_explicit(&mut sim)?;
        }
        if let Some(c) = checkpoint {
            // The case is done: its checkpoint has served (a kill before the case file is
            // written only makes the case run again, to the same bits).
            let _ = std::fs::remove_file(&c.path);
        }
        let broken = sim
            .broken_bonds()
            .iter()
            .map(|b| (b.bond as usize, b.delta_t))
            .collect();
        let end = self.save_state.then(|| explicit_end(&sim));
        Ok(Damage {
            broken,
            break_steps: sim.broken_bonds().iter().map(|b| b.step).collect(),
            active: sim.alive().to_vec(),
            solves_or_steps: report.steps as usize,
            end,
            resumed_from_step,
            stiffness_factors: sim.fracture_softens().then(|| sim.stiffness_factors()),
        })
    }

    /// Goes on from the checkpoint in `file` when resuming and there is one, and writes
    /// checkpoints there (atomically: the previous one stays until the next is whole) on
    /// the configured schedule; gives where a failed write keeps its error.
    fn checkpoint_into(
        &self,
        sim: &mut dem_solve::ExplicitSim,
        file: &CheckpointFile,
    ) -> Result<std::sync::Arc<std::sync::Mutex<Option<ExpError>>>, ExpError> {
        if file.resume {
            match std::fs::read(&file.path) {
                Ok(bytes) => sim.restore(&bytes).map_err(|source| ExpError::Checkpoint {
                    path: file.path.clone(),
                    source,
                })?,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => return Err(ExpError::io(&file.path, e)),
            }
        }
        let (sink, failed) = self.checkpoint_sink(&file.path);
        let minutes = (self.checkpoint_minutes > 0.0).then_some(60.0 * self.checkpoint_minutes);
        if minutes.is_some() || self.checkpoint_steps.is_some() {
            sim.set_checkpointing(dem_solve::Checkpointing {
                every_steps: self.checkpoint_steps,
                every_seconds: minutes,
                sink,
            });
        }
        Ok(failed)
    }

    pub(super) fn sequential_params(&self, criterion: FailureCriterion) -> CoolingParams {
        let defaults = CoolingParams::default();
        let preconditioner = match self.preconditioner {
            Preconditioner::BlockJacobi => dem_solve::Preconditioning::BlockJacobi,
            Preconditioner::Multigrid => {
                dem_solve::Preconditioning::Multigrid(CoolingParams::multigrid())
            }
        };
        CoolingParams {
            delta_t: self.end_temperature_c - self.start_temperature_c,
            criterion,
            window: self.window,
            cg: dem_solve::CgParams {
                tolerance: self.cg_tolerance,
                preconditioner,
                ..defaults.cg
            },
            ..defaults
        }
    }
}

/// The poses, velocities and cell deformation of an explicit run's end.
pub(super) struct ExplicitEnd {
    poses: Vec<dem_domain::Pose>,
    velocities: Vec<[glam::DVec3; 2]>,
    cell_map: Option<glam::DMat3>,
}

fn explicit_end(sim: &dem_solve::ExplicitSim) -> ExplicitEnd {
    ExplicitEnd {
        poses: sim
            .poses()
            .iter()
            .map(|p| dem_domain::Pose {
                position: p.position,
                orientation: p.orientation,
            })
            .collect(),
        velocities: sim
            .velocities()
            .iter()
            .zip(sim.spins())
            .map(|(&v, &w)| [v, w])
            .collect(),
        cell_map: sim.cell_strain().map(|e| e + glam::DMat3::IDENTITY),
    }
}
