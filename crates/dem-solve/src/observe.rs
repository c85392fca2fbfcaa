//! Watching a run: a solver loop shows its state to the caller's observer at the moments the
//! observer asks for (snapshots, logs), and does nothing more than test an `Option` per step
//! or event when there is none.
//!
//! The explicit loops ([`crate::ExplicitSim::run_schedule_observed`],
//! [`crate::ExplicitSim::run_steps_observed`],
//! [`crate::ExplicitSim::run_to_equilibrium_observed`]) ask a [`StepObserver`] before each
//! step whether it wants the state after it ([`StepObserver::due`], from the [`Moment`]s
//! before and after the step), and if so show it the simulation after that step
//! ([`StepObserver::observe`]). A step that will be observed does not run the next step's
//! first half kick and drift ahead (the fused stages of the module `explicit`), so the state
//! shown is the complete state after the step; the trajectory has the same bits whether it
//! is observed or not.
//!
//! The sequentially linear coolings ([`crate::sequential::cool_sequentially_observed`],
//! [`crate::PeriodicTest::cool_sequentially_observed`]) ask an [`EventObserver`] after each
//! event (a solve and the bonds it broke) and at the end of the schedule
//! ([`Moment::last`]), and show it an [`EventState`].
//!
//! [`Cadence`] is the usual answer to `due`: every n steps or events, and every ΔT kelvin.
//!
//! An observer stops a run by returning [`ControlFlow::Break`]; the run then fails with
//! [`crate::SolveError::Stopped`] (an observer that could not write its file keeps its own
//! error and the caller reports that one).

use std::ops::ControlFlow;

use glam::{DMat3, DVec3};

use crate::sequential::BrokenBond;

/// Where a run is.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Moment {
    /// Explicit: steps done since the simulation was made. Sequential: events (solves) done.
    pub step: u64,
    /// Simulated time, s (0 for the sequentially linear solvers, which have none).
    pub time: f64,
    /// Temperature change from the reference (stress-free) state, K.
    pub delta_t: f64,
    /// The end state of a sequentially linear cooling (never set by the explicit loops).
    pub last: bool,
}

/// When to observe: every `steps` steps (explicit) or events (sequential), and whenever the
/// temperature change passes a multiple of `kelvin` K. Both `None`: never (but see
/// [`Cadence::due`] on the end state).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Cadence {
    /// Every n steps or events.
    pub steps: Option<u64>,
    /// Every ΔT = `kelvin` K of temperature change.
    pub kelvin: Option<f64>,
    /// The end state of a sequentially linear cooling too.
    pub last: bool,
}

impl Cadence {
    /// Whether the state `after` is due, the one before it being `before`: the step count
    /// is a multiple of `steps`, or |ΔT| reached a multiple of `kelvin` that |ΔT| of
    /// `before` had not, or `after` is the end state and `last` is set.
    pub fn due(&self, before: &Moment, after: &Moment) -> bool {
        if after.last {
            return self.last;
        }
        let by_steps = self
            .steps
            .is_some_and(|n| n > 0 && after.step.is_multiple_of(n));
        let by_kelvin = self.kelvin.is_some_and(|k| {
            k > 0.0 && (after.delta_t.abs() / k).floor() > (before.delta_t.abs() / k).floor()
        });
        by_steps || by_kelvin
    }
}

/// A caller's view of an explicit run, step by step (see the [module documentation](self)).
pub trait StepObserver {
    /// Whether to observe the state after the step from `before` to `after`. Called once
    /// before every step of an observed run: keep it cheap.
    fn due(&mut self, before: &Moment, after: &Moment) -> bool;

    /// Observes the simulation after a step `due` asked for. Reading the state through
    /// `sim`'s getters, [`crate::ExplicitSim::energies`], `element_stress`, `macro_stress`
    /// and the bond fields does not change the trajectory.
    fn observe(&mut self, sim: &mut crate::ExplicitSim) -> ControlFlow<()>;
}

/// The state of a sequentially linear cooling, or tensile test to failure, after an event,
/// or at the end.
#[derive(Clone, Copy, Debug)]
pub struct EventState<'a> {
    /// Events done and the temperature change reached (λ with its sign).
    pub moment: Moment,
    /// Which bonds survive (after the event's breaks).
    pub active: &'a [bool],
    /// The broken bonds so far, in the order they broke.
    pub broken: &'a [BrokenBond],
    /// The displacement of each element at `moment.delta_t`, m, from the solve of the event
    /// (before its breaks: the state in which those bonds reached their strength), beyond
    /// the free expansion of the most common CTE (the solvers cool the mismatch alone).
    pub displacement: &'a [DVec3],
    /// The rotation vector of each element, rad, likewise.
    pub rotation: &'a [DVec3],
    /// A periodic cell's macro strain at `moment.delta_t` (beyond the same free expansion;
    /// included in `displacement`); `None` for a box.
    pub cell_strain: Option<DMat3>,
    /// The applied axial strain of a tensile test to failure at this event (then
    /// `moment.delta_t` is 0 and `displacement` the test's, without thermal part); `None` in
    /// a cooling.
    pub strain: Option<f64>,
}

/// A caller's view of a sequentially linear cooling, event by event (see the
/// [module documentation](self)).
pub trait EventObserver {
    /// Whether to observe the state `after` (the one before being `before`). Called once
    /// per event, and once at the end with [`Moment::last`] set.
    fn due(&mut self, before: &Moment, after: &Moment) -> bool;

    /// Observes a state `due` asked for.
    fn observe(&mut self, state: &EventState<'_>) -> ControlFlow<()>;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(step: u64, delta_t: f64) -> Moment {
        Moment {
            step,
            time: 0.0,
            delta_t,
            last: false,
        }
    }

    #[test]
    fn a_cadence_is_due_on_multiples_of_steps_and_kelvin() {
        let c = Cadence {
            steps: Some(100),
            kelvin: Some(10.0),
            last: false,
        };
        assert!(c.due(&at(99, 0.0), &at(100, 0.0)));
        assert!(!c.due(&at(100, 0.0), &at(101, 0.0)));
        // Cooling and heating alike, by |ΔT|.
        assert!(c.due(&at(1, -9.99), &at(2, -10.0)));
        assert!(c.due(&at(1, 19.0), &at(2, 20.5)));
        assert!(!c.due(&at(1, -10.0), &at(2, -19.9)));
        let off = Cadence::default();
        assert!(!off.due(&at(99, -9.0), &at(100, -10.0)));
        let end = Moment {
            last: true,
            ..at(5, -430.0)
        };
        assert!(!off.due(&at(4, -420.0), &end));
        assert!(Cadence { last: true, ..off }.due(&at(4, -420.0), &end));
    }
}
