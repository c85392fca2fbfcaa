//! Observed runs: an observer sees the states it asks for, and watching changes nothing —
//! the explicit trajectory and the sequentially linear damage have the same bits with and
//! without an observer, box and periodic cell.

use std::ops::ControlFlow;

use dem_fixtures::{Inclusions, Recipe};
use dem_solve::{
    BondedModel, Cadence, CoolingParams, Equilibrium, EventObserver, EventState, ExplicitParams,
    ExplicitSim, Failure, InterfaceRule, Moment, PeriodicModel, PeriodicTest, StepObserver,
    TimeStep,
};
use glam::DVec3;

fn composite(periodic: bool) -> dem_domain::Sample {
    dem_fixtures::sample(&Recipe {
        periodic,
        inclusions: Some(Inclusions {
            diameter_over_edge: 0.45,
            volume_fraction: 0.15,
            seed: 1,
        }),
        ..Recipe::new(600, 4, 6.5)
    })
}

/// Looks at the state on its cadence and reads everything a snapshot and a log read.
struct Looker {
    cadence: Cadence,
    seen: Vec<Moment>,
    broken_seen: Vec<usize>,
}

impl Looker {
    fn new(cadence: Cadence) -> Self {
        Self {
            cadence,
            seen: vec![],
            broken_seen: vec![],
        }
    }
}

impl StepObserver for Looker {
    fn due(&mut self, before: &Moment, after: &Moment) -> bool {
        self.cadence.due(before, after)
    }
    fn observe(&mut self, sim: &mut ExplicitSim) -> ControlFlow<()> {
        self.seen.push(sim.moment());
        let _ = sim.energies();
        let _ = sim.element_stress();
        let _ = sim.macro_stress();
        let (axial, ratio) = sim.bond_loads(dem_beam::FailureCriterion::MaxNormalStress);
        assert!(axial.iter().chain(&ratio).all(|v| v.is_finite()));
        // A live bond is below its strength after the step broke the ones above.
        assert!(
            ratio
                .iter()
                .zip(sim.alive())
                .all(|(r, a)| !a || *r <= 1.0 + 1e-9)
        );
        self.broken_seen.push(sim.broken_bonds().len());
        ControlFlow::Continue(())
    }
}

impl EventObserver for Looker {
    fn due(&mut self, before: &Moment, after: &Moment) -> bool {
        self.cadence.due(before, after)
    }
    fn observe(&mut self, state: &EventState<'_>) -> ControlFlow<()> {
        self.seen.push(state.moment);
        assert_eq!(
            state.active.iter().filter(|a| !**a).count(),
            state.broken.len()
        );
        assert!(state.displacement.iter().all(|d| d.is_finite()));
        self.broken_seen.push(state.broken.len());
        ControlFlow::Continue(())
    }
}

fn explicit(sim: &mut ExplicitSim) {
    sim.set_quasi_static_cooling(450.0, 20.0, 600).unwrap();
}

fn params() -> ExplicitParams {
    ExplicitParams {
        time_step: TimeStep::Auto { safety: 0.5 },
        failure: Failure::Brittle {
            criterion: dem_beam::FailureCriterion::MaxNormalStress,
            max_per_step: None,
        },
        ..Default::default()
    }
}

fn fingerprint(sim: &ExplicitSim) -> (Vec<DVec3>, Vec<DVec3>, usize) {
    (
        sim.poses().iter().map(|p| p.position).collect(),
        sim.velocities().to_vec(),
        sim.broken_bonds().len(),
    )
}

const STOP: Equilibrium = Equilibrium {
    kinetic_ratio: 1e-6,
    force_ratio: 1e-3,
    max_steps: 40_000,
};

#[test]
fn an_observed_explicit_cooling_has_the_bits_of_an_unobserved_one() {
    let s = composite(false);
    let model = BondedModel::from_sample(
        &s,
        &[dem_fixtures::glass(), dem_fixtures::alumina()],
        InterfaceRule::Series,
    )
    .unwrap();
    let density = vec![2500.0; model.len()];
    let mut plain = ExplicitSim::new(&model, &density, params()).unwrap();
    explicit(&mut plain);
    let a = plain.run_schedule(&STOP).unwrap();
    let mut watched = ExplicitSim::new(&model, &density, params()).unwrap();
    explicit(&mut watched);
    // An odd step interval, so that observed steps fall on both sides of the checks.
    let mut looker = Looker::new(Cadence {
        steps: Some(37),
        kelvin: Some(50.0),
        last: false,
    });
    let b = watched.run_schedule_observed(&STOP, &mut looker).unwrap();
    assert_eq!(a.steps, b.steps);
    assert!(
        fingerprint(&plain) == fingerprint(&watched),
        "observing moved the run"
    );
    assert!(!plain.broken_bonds().is_empty(), "the scene breaks bonds");
    // Every 37th step, and each 50 K of the ramp (8 of them: 50 … 400 K), once each.
    let by_steps = a.steps / 37;
    let by_kelvin: Vec<&Moment> = looker
        .seen
        .iter()
        .filter(|m| !m.step.is_multiple_of(37))
        .collect();
    assert!(looker.seen.iter().all(|m| m.step.is_multiple_of(37) || {
        let k = (m.delta_t.abs() / 50.0).floor();
        (1.0..=8.0).contains(&k)
    }));
    assert!(by_kelvin.len() <= 8);
    assert!(looker.seen.len() as u64 >= by_steps);
    assert!(looker.seen.windows(2).all(|w| w[0].step < w[1].step));
    // The broken count only grows.
    assert!(looker.broken_seen.windows(2).all(|w| w[0] <= w[1]));
}

#[test]
fn an_observed_periodic_explicit_cooling_has_the_bits_of_an_unobserved_one() {
    let s = composite(true);
    let model = PeriodicModel::from_sample(
        &s,
        &[dem_fixtures::glass(), dem_fixtures::alumina()],
        InterfaceRule::Series,
    )
    .unwrap();
    let density = vec![2500.0; model.len()];
    let run = |observer: Option<&mut Looker>| {
        let mut sim = ExplicitSim::periodic(&model, &density, params()).unwrap();
        explicit(&mut sim);
        sim.run_steps(10).unwrap();
        match observer {
            Some(o) => sim.run_steps_observed(700, o).unwrap(),
            None => sim.run_steps(700).unwrap(),
        };
        fingerprint(&sim)
    };
    let mut looker = Looker::new(Cadence {
        steps: Some(100),
        ..Default::default()
    });
    assert!(run(None) == run(Some(&mut looker)));
    let steps: Vec<u64> = looker.seen.iter().map(|m| m.step).collect();
    assert_eq!(steps, (1..=7).map(|k| 100 * k).collect::<Vec<_>>());
}

#[test]
fn an_observed_sequential_cooling_breaks_the_same_bonds() {
    let params = CoolingParams {
        delta_t: -430.0,
        ..Default::default()
    };
    let phases = [dem_fixtures::glass(), dem_fixtures::alumina()];
    let cadence = Cadence {
        steps: Some(5),
        kelvin: None,
        last: true,
    };
    // A box.
    let s = composite(false);
    let model = BondedModel::from_sample(&s, &phases, InterfaceRule::Series).unwrap();
    let plain = dem_solve::cool_sequentially(&model, &params).unwrap();
    let mut looker = Looker::new(cadence);
    let watched =
        dem_solve::sequential::cool_sequentially_observed(&model, &params, &mut looker).unwrap();
    assert_eq!(plain.broken, watched.broken);
    assert!(!plain.broken.is_empty());
    let last = looker.seen.last().unwrap();
    assert!(last.last && last.delta_t == -430.0 && last.step == plain.solves as u64);
    assert_eq!(*looker.broken_seen.last().unwrap(), plain.broken.len());
    assert!(
        looker.seen[..looker.seen.len() - 1]
            .iter()
            .all(|m| m.step.is_multiple_of(5) && !m.last)
    );
    // A periodic cell.
    let s = composite(true);
    let model = PeriodicModel::from_sample(&s, &phases, InterfaceRule::Series).unwrap();
    let test = PeriodicTest::default();
    let plain = test.cool_sequentially(&model, &params).unwrap();
    let mut looker = Looker::new(cadence);
    let watched = test
        .cool_sequentially_observed(&model, &params, &mut looker)
        .unwrap();
    assert_eq!(plain.damage.broken, watched.damage.broken);
    assert_eq!(
        *looker.broken_seen.last().unwrap(),
        plain.damage.broken.len()
    );
}

/// An observer that stops the run at its first look.
struct Stopper;

impl StepObserver for Stopper {
    fn due(&mut self, _: &Moment, after: &Moment) -> bool {
        after.step == 3
    }
    fn observe(&mut self, _: &mut ExplicitSim) -> ControlFlow<()> {
        ControlFlow::Break(())
    }
}

#[test]
fn an_observer_stops_a_run() {
    let s = composite(false);
    let model = BondedModel::from_sample(
        &s,
        &[dem_fixtures::glass(), dem_fixtures::alumina()],
        InterfaceRule::Series,
    )
    .unwrap();
    let mut sim = ExplicitSim::new(&model, &vec![2500.0; model.len()], params()).unwrap();
    assert_eq!(
        sim.run_steps_observed(10, &mut Stopper),
        Err(dem_solve::SolveError::Stopped { step: 3 })
    );
    assert_eq!(sim.steps(), 3);
}
