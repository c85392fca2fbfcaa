//! The `cooling` kind on a saved sample (`[sample] state`): a second cooling of a cooled,
//! damaged sample, or a heating of it, by the sequentially linear solver, in a box or a
//! periodic cell; the frozen test before and after.

use super::*;
use crate::saved::SavedDamage;

/// A cooling experiment file whose sample is a saved one.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SavedCoolingExperiment {
    /// Free text.
    #[serde(default)]
    pub description: Option<String>,
    /// The saved sample.
    pub sample: SavedSample,
    /// The temperature history: from where the state is, to `end_temperature_c`.
    pub cooling: CoolingConfig,
    /// The frozen test before and after (a box's protocol, or `periodic` for a cell).
    #[serde(default)]
    pub test: TestConfig,
    /// Snapshots of the cooling (`[snapshots]`, every n events or ΔT kelvin and the final
    /// state), into `snapshots/cooling/`; none without the section.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub snapshots: Option<SnapshotConfig>,
}

/// `[sample]` of a cooling of a saved sample: the state alone.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SavedSample {
    /// The state's `state.json`, relative to the experiment file.
    pub state: PathBuf,
}

/// What a cooling of a saved sample did (`result.json`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SavedCoolingOutcome {
    /// The schedule, °C.
    pub start_temperature_c: f64,
    /// Its end, °C.
    pub end_temperature_c: f64,
    /// The saved sample as read.
    pub before: SavedDamage,
    /// The sample at the end.
    pub after: SavedDamage,
    /// Bonds this run broke.
    pub newly_broken: usize,
    /// Events (solves) of this run.
    pub events: usize,
    /// E and ν of the frozen sample before and after, GPa (along the `[test]` axis, or the
    /// isotropic projection of a cell's stiffness).
    pub e_before_gpa: f64,
    /// ν before.
    pub nu_before: f64,
    /// E after, GPa.
    pub e_after_gpa: f64,
    /// ν after.
    pub nu_after: f64,
    /// The event of the checkpoint the cooling went on from (`--resume`), if it did.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resumed_from_step: Option<u64>,
    /// Stage times.
    pub stages: Vec<StageTime>,
}

impl SavedCoolingExperiment {
    /// The state's header, resolved against the experiment file.
    fn header(&self, source: &Source) -> PathBuf {
        source
            .path
            .parent()
            .unwrap_or(Path::new("."))
            .join(&self.sample.state)
    }

    /// Checks the file against the state it names: the sequentially linear solver, no
    /// halving check, and a schedule that starts where the state is.
    pub fn validate(&self, source: &Source) -> Result<(), ExpError> {
        let c = &self.cooling;
        let not_here = |key: &str, what, advice| {
            Err(source.invalid(
                key,
                Problem::NotUsedHere {
                    kind: "cooling of a saved sample",
                    what,
                    advice,
                },
            ))
        };
        if c.solver == CoolingSolver::Explicit {
            return not_here(
                "cooling.solver",
                "the explicit solver (it cools packed samples only)",
                "use solver = \"sequential\"",
            );
        }
        if c.halving_check || c.halving_samples.is_some() {
            return not_here(
                if c.halving_check {
                    "cooling.halving_check"
                } else {
                    "cooling.halving_samples"
                },
                "a halving check",
                "cool the saved sample twice, with window and window / 2",
            );
        }
        c.validate_temperatures(source)?;
        c.validate_sequential(source)?;
        c.validate_checkpoints(source)?;
        if let Some(s) = &self.snapshots {
            s.validate_for_cooling(source, "snapshots")?;
            if s.every_steps.is_some() {
                return Err(source.invalid(
                    "snapshots.every_steps",
                    Problem::NotUsedHere {
                        kind: "sequentially linear cooling",
                        what: "time steps",
                        advice: "give every_events or every_kelvin",
                    },
                ));
            }
        }
        let state = samples::read_state(&self.header(source))?;
        if state.stiffness_factors.is_some() {
            return Err(source.invalid(
                "sample.state",
                Problem::NotUsedHere {
                    kind: "sequentially linear cooling",
                    what: "a sample with softened bonds",
                    advice: "bonds soften in the explicit solver only, which does not start from a saved sample",
                },
            ));
        }
        self.test
            .resolve_specimen(source, "test", &self.shape_config(&state))?;
        self.start_delta_t(source, &state)?;
        Ok(())
    }

    /// The `[sample]` a packed sample of the state's shape would have, for the test's
    /// checks.
    fn shape_config(&self, state: &dem_domain::SampleState) -> SampleConfig {
        SampleConfig {
            shape: crate::saved::shape_of(state),
            ..Default::default()
        }
    }

    /// The schedule's ΔT from the state's stress-free temperature at its end, checked: the
    /// schedule must start where the state is (to 1e-9 K).
    fn start_delta_t(
        &self,
        source: &Source,
        state: &dem_domain::SampleState,
    ) -> Result<f64, ExpError> {
        let Some(reference) = state.reference_temperature_c else {
            return Err(source.invalid("sample.state", Problem::NoReferenceTemperature));
        };
        let at = reference + state.delta_t;
        if (self.cooling.start_temperature_c - at).abs() > 1e-9 {
            return Err(source.invalid(
                "cooling.start_temperature_c",
                Problem::StartsElsewhere {
                    state_c: at,
                    reference_c: reference,
                    delta_t_k: state.delta_t,
                },
            ));
        }
        Ok(self.cooling.end_temperature_c - reference)
    }

    /// Cools (or heats) the saved sample, tests it before and after, writes `result.json`,
    /// `damage_history.csv` and, with `save_state`, the sample at the end in `state/`.
    pub fn run(
        &self,
        source: &Source,
        options: &RunOptions,
    ) -> Result<SavedCoolingOutcome, ExpError> {
        let clock = Stopwatch::start();
        let mut state = samples::read_state(&self.header(source))?;
        let delta_t = self.start_delta_t(source, &state)?;
        let specimen = self
            .test
            .resolve_specimen(source, "test", &self.shape_config(&state))?;
        let cell = match &specimen {
            Specimen::Box(t) => Cell::Box {
                model: BondedModel::from_state(&state)?.0,
                faces: t.faces(&state.sample),
                test: t,
            },
            Specimen::Periodic(t) => Cell::Periodic {
                model: PeriodicModel::from_state(&state)?.0,
                test: t,
            },
        };
        let damage = |s: &dem_domain::SampleState| SavedDamage {
            broken_bonds: s.alive.iter().filter(|a| !**a).count(),
            bonds: s.alive.len(),
            delta_t_k: s.delta_t,
            reference_temperature_c: s.reference_temperature_c,
        };
        let before = damage(&state);
        let e_before = cell.moduli(Some(&state.alive), None)?;
        let mut stages = vec![clock.stage("sample and test before")];
        let start = dem_solve::sequential_start(&state);
        let params = CoolingParams {
            delta_t,
            ..self
                .cooling
                .sequential_params(FailureCriterion::MaxNormalStress)
        };
        let checkpoint = CheckpointFile {
            path: options.out.join("checkpoints").join("cooling.ckpt"),
            resume: options.resume,
        };
        let start_ref = &start;
        // The observer sees ΔT from the state's stress-free temperature.
        let mut watch = self.snapshots.as_ref().map(|cfg| {
            let w = Watch::new(
                &state.sample,
                Some(cfg),
                None,
                crate::snapshots::case_dir(&options.out, "cooling"),
                state.reference_temperature_c.unwrap_or(0.0),
                params.criterion,
            )
            .with_beams(cell.beams());
            match &cell {
                Cell::Box { model, .. } => w.with_box_model(model),
                Cell::Periodic { .. } => w,
            }
        });
        let result = self.cooling.sequentially(
            watch.as_mut(),
            Some(&checkpoint),
            |observer, checkpoints| {
                let r = match &cell {
                    Cell::Box { model, .. } => dem_solve::cool_sequentially_from(
                        model,
                        &params,
                        start_ref,
                        observer,
                        checkpoints,
                    )?,
                    Cell::Periodic { model, test } => {
                        test.cool_sequentially_from(
                            model,
                            &params,
                            start_ref,
                            observer,
                            checkpoints,
                        )?
                        .damage
                    }
                };
                Ok((r.resumed_from_event, r))
            },
        )?;
        drop(watch);
        stages.push(clock.stage("cooling"));
        let e_after = cell.moduli(Some(&result.active), None)?;
        stages.push(clock.stage("test after"));
        // The history of this run: the breaks after the saved ones, cumulative from them.
        let mut history = String::from("temperature_c,broken_bonds\n");
        let reference = state.reference_temperature_c.unwrap_or(0.0);
        let mut last: Option<f64> = None;
        let mut rows: Vec<(f64, usize)> = vec![];
        for (k, &(_, dt)) in result.broken.iter().enumerate().skip(start.broken.len()) {
            let t = reference + dt;
            match rows.last_mut() {
                Some(row) if last == Some(t) => row.1 = k + 1,
                _ => rows.push((t, k + 1)),
            }
            last = Some(t);
        }
        for (t, n) in rows {
            history.push_str(&format!("{t},{n}\n"));
        }
        write_atomic(&options.out.join("damage_history.csv"), history.as_bytes())?;
        let newly_broken = result.broken.len() - start.broken.len();
        let events = result.solves_or_steps;
        let resumed_from_step = result.resumed_from_step;
        result.record(&mut state, delta_t);
        state.steps = (start.events + events) as u64;
        if self.cooling.save_state {
            samples::write_state(&options.out.join("state"), &state)?;
        }
        let outcome = SavedCoolingOutcome {
            start_temperature_c: self.cooling.start_temperature_c,
            end_temperature_c: self.cooling.end_temperature_c,
            after: damage(&state),
            before,
            newly_broken,
            events,
            e_before_gpa: e_before.0 / 1e9,
            nu_before: e_before.1,
            e_after_gpa: e_after.0 / 1e9,
            nu_after: e_after.1,
            resumed_from_step,
            stages,
        };
        crate::store::write_json(&options.out.join("result.json"), &outcome)?;
        Ok(outcome)
    }
}
