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

/// Broken bonds (index, ΔT at the break, K) and the surviving-bond mask of one cooling.
pub(super) struct Damage {
    pub(super) broken: Vec<(usize, f64)>,
    pub(super) active: Vec<bool>,
    pub(super) solves_or_steps: usize,
}

impl From<dem_solve::CoolingResult> for Damage {
    fn from(r: dem_solve::CoolingResult) -> Self {
        Self {
            broken: r.broken.iter().map(|b| (b.bond, b.delta_t)).collect(),
            active: r.active,
            solves_or_steps: r.solves,
        }
    }
}

impl CoolingConfig {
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
    ) -> Result<Damage, ExpError> {
        if self.solver == CoolingSolver::Explicit {
            let density = vec![self.density_kg_m3; model.len()];
            let sim = dem_solve::ExplicitSim::new(model, &density, explicit_params(criterion))?;
            return self.cool_explicitly(sim, watch);
        }
        let params = self.sequential_params(criterion);
        Ok(match watch {
            None => cool_sequentially(model, &params)?,
            Some(w) => dem_solve::sequential::cool_sequentially_observed(model, &params, w)
                .map_err(|e| w.explain(e))?,
        }
        .into())
    }

    /// Cools a free periodic cell (zero macro stress): sequentially linearly, or with the
    /// explicit solver and its cell servo.
    pub(super) fn cool_periodic(
        &self,
        model: &PeriodicModel,
        test: &dem_solve::PeriodicTest,
        criterion: FailureCriterion,
        watch: Option<&mut Watch<'_>>,
    ) -> Result<Damage, ExpError> {
        if self.solver == CoolingSolver::Explicit {
            let density = vec![self.density_kg_m3; model.len()];
            let sim =
                dem_solve::ExplicitSim::periodic(model, &density, explicit_params(criterion))?;
            return self.cool_explicitly(sim, watch);
        }
        let params = self.sequential_params(criterion);
        Ok(match watch {
            None => test.cool_sequentially(model, &params)?,
            Some(w) => test
                .cool_sequentially_observed(model, &params, w)
                .map_err(|e| w.explain(e))?,
        }
        .damage
        .into())
    }

    /// The explicit cooling of a box or a periodic cell: the ramp over `ramp_steps`, then
    /// to equilibrium.
    pub(super) fn cool_explicitly(
        &self,
        mut sim: dem_solve::ExplicitSim,
        watch: Option<&mut Watch<'_>>,
    ) -> Result<Damage, ExpError> {
        use dem_solve::{Damping, Equilibrium};
        // Local damping for the quasi-static ramp, and a weak viscous part that also stops
        // fragments that break free (no force acts on them).
        let omega = sim.critical_step().map_or(0.0, |c| c.omega_max);
        sim.set_damping(Damping::Combined {
            alpha: 0.7,
            coefficient: 2e-3 * omega,
        })?;
        let dt = sim.time_step();
        let delta_t = self.end_temperature_c - self.start_temperature_c;
        sim.set_temperature(dem_solve::CoolingSchedule {
            start: self.start_temperature_c,
            end: self.end_temperature_c,
            rate: delta_t.abs() / (self.ramp_steps as f64 * dt),
            reference: self.start_temperature_c,
        })?;
        let stop = Equilibrium {
            kinetic_ratio: 1e-8,
            force_ratio: 1e-4,
            max_steps: 50 * self.ramp_steps,
        };
        let report = match watch {
            None => sim.run_schedule(&stop)?,
            Some(w) => {
                let report = sim
                    .run_schedule_observed(&stop, w)
                    .map_err(|e| w.explain(e))?;
                w.finish_explicit(&mut sim)?;
                report
            }
        };
        let broken = sim
            .broken_bonds()
            .iter()
            .map(|b| (b.bond as usize, b.delta_t))
            .collect();
        Ok(Damage {
            broken,
            active: sim.alive().to_vec(),
            solves_or_steps: report.steps as usize,
        })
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
