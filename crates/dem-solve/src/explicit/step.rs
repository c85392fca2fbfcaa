//! Stepping: the run loops, one velocity-Verlet step, and the force evaluation it calls
//! (bond pass, failure, contacts, cell stress, gather), each stage only when the scene needs
//! it (module documentation, "Stages a step runs").

use std::ops::ControlFlow;
use std::time::Instant;

use glam::DMat3;
use rayon::prelude::*;

use super::bond_pass::PassWants;
use super::counters::Stage;
use super::params::{Equilibrium, Failure};
use super::report::RunReport;
use super::update::ElementUpdate;
use super::{ELEMENT_CHUNK, ExplicitSim};
use crate::SolveError;
use crate::observe::{Moment, StepObserver};

/// Which stages the next force evaluation needs.
#[derive(Clone, Copy)]
pub(super) struct Stages {
    pub(super) measure: bool,
    pub(super) kick: bool,
    /// Whether the step may end with the next step's first half kick and drift, run as
    /// each element is complete ([`ExplicitSim::scatter_bonds`]): for a step that a run loop
    /// knows another step follows (not measured, in a box). The same operations in the same
    /// order as [`ExplicitSim::kick_drift`] at the next step, which then skips them: the
    /// same bits.
    pub(super) carry: bool,
}

impl ExplicitSim {
    /// Runs `steps` steps.
    pub fn run_steps(&mut self, steps: u64) -> Result<RunReport, SolveError> {
        self.steps_watched(steps, None)
    }

    /// Runs `steps` steps, showing `observer` the states it asks for
    /// ([`crate::observe`]).
    pub fn run_steps_observed(
        &mut self,
        steps: u64,
        observer: &mut dyn StepObserver,
    ) -> Result<RunReport, SolveError> {
        self.steps_watched(steps, Some(observer))
    }

    fn steps_watched(
        &mut self,
        steps: u64,
        mut observer: Option<&mut dyn StepObserver>,
    ) -> Result<RunReport, SolveError> {
        let start = Instant::now();
        let (s0, b0) = (self.clock.step, self.damage.broken.len());
        let mut updates = 0u64;
        for k in 0..steps {
            updates += self.bonds.live as u64;
            self.step_observed(k + 1 < steps, &mut observer)?;
        }
        Ok(self.report(start, s0, b0, updates))
    }

    /// Runs until the temperature schedule ends, then to equilibrium.
    ///
    /// After [`ExplicitSim::restore`], it goes on from where the saved run was (its step
    /// budget and report count from that run's start).
    pub fn run_schedule(&mut self, stop: &Equilibrium) -> Result<RunReport, SolveError> {
        self.schedule_watched(stop, None)
    }

    /// [`ExplicitSim::run_schedule`], showing `observer` the states it asks for
    /// ([`crate::observe`]).
    pub fn run_schedule_observed(
        &mut self,
        stop: &Equilibrium,
        observer: &mut dyn StepObserver,
    ) -> Result<RunReport, SolveError> {
        self.schedule_watched(stop, Some(observer))
    }

    fn schedule_watched(
        &mut self,
        stop: &Equilibrium,
        mut observer: Option<&mut dyn StepObserver>,
    ) -> Result<RunReport, SolveError> {
        let start = Instant::now();
        let (s0, b0, owner) = self.run_origin();
        let mut updates = 0u64;
        while !self.temperature_done() {
            if self.clock.step - s0 >= stop.max_steps {
                self.end_run(owner);
                return Err(self.no_equilibrium(s0));
            }
            updates += self.bonds.live as u64;
            // Another step follows unless the steps run out: here, or in the first
            // iteration of `run_to_equilibrium`, which checks no equilibrium.
            let more = self.clock.step + 1 - s0 < stop.max_steps;
            self.step_watched(more, &mut observer)?;
        }
        // The equilibrium loop's budget counts from where it began (in the saved run, for a
        // run restored inside it).
        let eq_start = self.checkpoints.resumed_eq.unwrap_or(self.clock.step);
        let rest = self.equilibrium_watched(
            &Equilibrium {
                max_steps: stop.max_steps - (eq_start - s0),
                ..*stop
            },
            observer,
        );
        self.end_run(owner);
        let rest = rest?;
        updates += (rest.bond_updates_per_second * rest.wall_seconds) as u64;
        Ok(self.report(start, s0, b0, updates))
    }

    /// Runs until the kinetic-energy and unbalanced-force ratios are both below `stop`'s
    /// (checked every `check_interval` steps), or fails with [`SolveError::NoEquilibrium`]
    /// after `max_steps`.
    pub fn run_to_equilibrium(&mut self, stop: &Equilibrium) -> Result<RunReport, SolveError> {
        self.equilibrium_watched(stop, None)
    }

    /// [`ExplicitSim::run_to_equilibrium`], showing `observer` the states it asks for
    /// ([`crate::observe`]).
    pub fn run_to_equilibrium_observed(
        &mut self,
        stop: &Equilibrium,
        observer: &mut dyn StepObserver,
    ) -> Result<RunReport, SolveError> {
        self.equilibrium_watched(stop, Some(observer))
    }

    fn equilibrium_watched(
        &mut self,
        stop: &Equilibrium,
        mut observer: Option<&mut dyn StepObserver>,
    ) -> Result<RunReport, SolveError> {
        let start = Instant::now();
        // Called by `run_schedule`, the budget counts from here; alone, from the run's
        // start (the restored one after a checkpoint).
        let resumed_eq = self.checkpoints.resumed_eq.take();
        let (s0, b0, owner) = match self.checkpoints.origin {
            Some(_) => (
                resumed_eq.unwrap_or(self.clock.step),
                self.damage.broken.len(),
                false,
            ),
            None => self.run_origin(),
        };
        self.checkpoints.eq_origin = Some(s0);
        let mut updates = 0u64;
        let result = loop {
            if self.clock.step > s0 && self.clock.step.is_multiple_of(self.params.check_interval) {
                let (k, f) = self.account.last_ratios;
                if k <= stop.kinetic_ratio && f <= stop.force_ratio {
                    break Ok(());
                }
            }
            if self.clock.step - s0 >= stop.max_steps {
                break Err(self.no_equilibrium(s0));
            }
            updates += self.bonds.live as u64;
            let next = self.clock.step + 1;
            if let Err(e) = self.step_watched(
                !next.is_multiple_of(self.params.check_interval) && next - s0 < stop.max_steps,
                &mut observer,
            ) {
                break Err(e);
            }
        };
        self.checkpoints.eq_origin = None;
        self.end_run(owner);
        result?;
        Ok(self.report(start, s0, b0, updates))
    }

    /// One step of the schedule and equilibrium loops, the checkpoint after it when one is
    /// due, and the observer's look at the state after it: the one place where the loops
    /// write checkpoints and show their state (neither step is fused with the next).
    fn step_watched(
        &mut self,
        more: bool,
        observer: &mut Option<&mut dyn StepObserver>,
    ) -> Result<(), SolveError> {
        let checkpoint = self.checkpoint_due();
        self.step_observed(more && !checkpoint, observer)?;
        if checkpoint {
            self.write_scheduled_checkpoint()?;
        }
        Ok(())
    }

    /// One step, and the observer's look at the state after it when it asks for one.
    /// Without an observer, [`ExplicitSim::step_once`].
    fn step_observed(
        &mut self,
        more: bool,
        observer: &mut Option<&mut dyn StepObserver>,
    ) -> Result<(), SolveError> {
        let Some(o) = observer.as_deref_mut() else {
            return self.step_once(more);
        };
        let before = self.moment();
        let after = Moment {
            step: before.step + 1,
            time: before.time + self.clock.dt,
            delta_t: match self.thermal.schedule {
                Some((s, t0)) => s.delta_t(before.time + self.clock.dt - t0),
                None => before.delta_t,
            },
            last: false,
        };
        if !o.due(&before, &after) {
            return self.step_once(more);
        }
        // The state after the step, complete: no kick and drift of the next step ahead.
        self.step_once(false)?;
        match o.observe(self) {
            ControlFlow::Continue(()) => Ok(()),
            ControlFlow::Break(()) => Err(SolveError::Stopped {
                step: self.clock.step,
            }),
        }
    }

    /// Where the run is now.
    pub fn moment(&self) -> Moment {
        Moment {
            step: self.clock.step,
            time: self.clock.time,
            delta_t: self.thermal.delta_t,
            last: false,
        }
    }

    pub(super) fn no_equilibrium(&self, s0: u64) -> SolveError {
        SolveError::NoEquilibrium {
            steps: self.clock.step - s0,
            kinetic_ratio: self.account.last_ratios.0,
            force_ratio: self.account.last_ratios.1,
        }
    }

    pub(super) fn report(&self, start: Instant, s0: u64, b0: usize, updates: u64) -> RunReport {
        let wall = start.elapsed().as_secs_f64();
        RunReport {
            steps: self.clock.step - s0,
            time: self.clock.time,
            kinetic_ratio: self.account.last_ratios.0,
            force_ratio: self.account.last_ratios.1,
            broken: self.damage.broken.len() - b0,
            wall_seconds: wall,
            bond_updates_per_second: if wall > 0.0 {
                updates as f64 / wall
            } else {
                0.0
            },
        }
    }

    /// One velocity-Verlet step.
    pub fn advance(&mut self) -> Result<(), SolveError> {
        self.step_once(false)
    }

    /// One step; `more` says that the caller runs another one right after, with nothing
    /// in between: this step may then run the next one's kick and drift
    /// ([`Stages::carry`]).
    pub(super) fn step_once(&mut self, more: bool) -> Result<(), SolveError> {
        self.ensure_forces();
        if self.account.rebase_pending {
            self.rebase_energy();
        }
        let dt = self.clock.dt;
        let t_new = self.clock.time + dt;
        // Prescribed motions: u(t_new), and the rate over the step; u(t_old) for the work.
        for s in &mut self.bounds.sets {
            s.prev_u = s.now[0];
            s.prev_reaction = s.reaction;
            s.now = s.boundary.motion.eval(t_new - s.t0);
            // The mid-step rate as the increment over the step: prescribed rotations then
            // accumulate exactly (about a fixed axis), like the prescribed positions.
            s.half_rate = std::array::from_fn(|d| (s.now[0][d] - s.prev_u[d]) / dt);
        }
        let old_delta_t = self.thermal.delta_t;
        let new_delta_t = match self.thermal.schedule {
            Some((s, t0)) => s.delta_t(t_new - t0),
            None => old_delta_t,
        };
        let step_map = self.deform_cell(new_delta_t - old_delta_t);
        if self.clock.carried {
            // The last step ran this kick and drift (in a box, so no map).
            self.clock.carried = false;
        } else {
            let t = self.counters.start();
            self.kick_drift(step_map);
            self.counters.stop(Stage::KickDrift, t);
        }
        self.counters.count_step(self.bonds.live);
        self.clock.time = t_new;
        self.clock.step += 1;
        let measure = self.clock.step.is_multiple_of(self.params.check_interval);
        self.thermal.delta_t = new_delta_t;
        self.compute_forces(
            Stages {
                measure,
                kick: true,
                carry: more && !measure && self.cell.is_none(),
            },
            old_delta_t,
        )?;
        // External work: trapezoid on each set's DOF displacement.
        for s in &self.bounds.sets {
            for d in 0..6 {
                if s.mask & (1 << d) != 0 {
                    self.account.energy.external_work +=
                        0.5 * (s.prev_reaction[d] + s.reaction[d]) * (s.now[0][d] - s.prev_u[d]);
                }
            }
        }
        if measure {
            let t = self.counters.start();
            self.check_energy()?;
            self.counters.stop(Stage::EnergyCheck, t);
        }
        Ok(())
    }

    pub(super) fn ensure_forces(&mut self) {
        if self.loads.stale {
            let dt0 = self.thermal.delta_t;
            // Errors surface at the next step's checks; a fresh state has finite forces.
            let _ = self.compute_forces(
                Stages {
                    measure: false,
                    kick: false,
                    carry: false,
                },
                dt0,
            );
            self.loads.stale = false;
        }
    }

    pub(super) fn kick_drift(&mut self, step_map: Option<DMat3>) {
        let drift =
            ElementUpdate::new(self.integration(), &self.props, &self.bounds).mapped_by(step_map);
        let (force, torque) = (&self.loads.force, &self.loads.torque);
        self.state
            .poses
            .par_chunks_mut(ELEMENT_CHUNK)
            .zip(self.state.velocity.par_chunks_mut(ELEMENT_CHUNK))
            .zip(self.state.spin.par_chunks_mut(ELEMENT_CHUNK))
            .enumerate()
            .for_each(|(c, ((poses, vel), spin))| {
                let base = c * ELEMENT_CHUNK;
                for k in 0..poses.len() {
                    let e = base + k;
                    (vel[k], spin[k]) =
                        drift.kick_drift(e, &mut poses[k], vel[k], spin[k], force[e], torque[e]);
                }
                drift.rotate(poses, spin);
            });
    }

    /// Bond pass, breakage, contacts, gather (+ kick).
    pub(super) fn compute_forces(
        &mut self,
        stages: Stages,
        old_delta_t: f64,
    ) -> Result<(), SolveError> {
        let criterion = match self.params.failure {
            Failure::Brittle { criterion, .. } if stages.kick => Some(criterion),
            _ => None,
        };
        let thermal = self.thermal.schedule.is_some();
        let measure = stages.measure && stages.kick;
        // (`carry` comes with a kick and no measure; contacts add loads after the bond
        // pass: no sweep with them.)
        let sweep = stages.carry && !self.contacts.on;
        if sweep {
            self.look_ahead();
        }
        let t = self.counters.start();
        let swept = self.bond_pass(PassWants {
            criterion,
            thermal,
            measure,
            sweep,
        });
        self.counters.stop(Stage::BondPass, t);
        let bond_thermal: f64 = if thermal {
            self.sums.bond_chunks.iter().map(|p| p[0]).sum()
        } else {
            0.0
        };
        self.sums.bond_energy = measure.then(|| self.sums.bond_chunks.iter().map(|p| p[2]).sum());
        let t = self.counters.start();
        // The damage log's length before this step's breaks.
        let logged = self.damage.broken.len();
        if let Some(crit) = criterion.filter(|_| self.softening.is_some()) {
            let (changed, broke) = self.soften_step(crit);
            if changed || broke {
                self.sums.bond_energy = None;
            }
            if broke {
                // Both passes start over from the bonds and factors now: the gather, and
                // the cell stress the servo reads, see the same loads in every variant.
                self.fill_slots(PassWants::LOADS);
            }
        } else if criterion.is_some() && self.break_over_one() {
            // The energy includes the bonds that just broke (released now).
            self.sums.bond_energy = None;
            // So do the pass's sums and, in a periodic cell, its virial: both start over
            // from the live bonds, so that the gather, and the cell stress the servo reads,
            // see the same bonds in every variant; for the elements and chunks the breaks
            // touch, unless the gather wants every element's internal sum.
            if self.sums.scattered && !measure {
                // The bonds this step broke, by pass position.
                let broken: Vec<u32> = self.damage.broken[logged..]
                    .iter()
                    .map(|b| self.bonds.index.position_of[b.bond as usize])
                    .collect();
                self.rescatter_after_breaks(&broken);
            } else if self.sums.scattered || self.cell.is_some() {
                self.fill_slots(PassWants::LOADS);
            }
        }
        self.counters.stop(Stage::Failure, t);
        if self.contacts.on {
            let t = self.counters.start();
            if self.contacts.refresh_due {
                self.refresh_contacts();
            } else if !self.contacts.broken_since.is_empty() {
                self.list_broken_pairs();
            }
            self.contact_pass();
            self.counters.stop(Stage::Contacts, t);
        }
        if thermal {
            let mut sum = bond_thermal;
            if self.contacts.on {
                sum += self.contacts.thermal.iter().sum::<f64>();
            }
            self.account.energy.thermal_work -=
                0.5 * (self.thermal.sum + sum) * (self.thermal.delta_t - old_delta_t);
            self.thermal.sum = sum;
        }
        if let Some(cell) = self.cell.as_mut() {
            let mut sum = DMat3::ZERO;
            for v in &self.sums.bond_virial {
                sum += *v;
            }
            if self.contacts.on {
                for v in &self.contacts.virial {
                    sum += *v;
                }
            }
            cell.stress = sum * (1.0 / cell.volume());
        }
        let t = self.counters.start();
        let settled = if swept {
            // The bond pass updated the elements and ran the next kick and drift.
            self.clock.carried = true;
            self.settle(stages)
        } else {
            self.gather(stages)
        };
        self.counters.stop(Stage::Gather, t);
        settled
    }
}
