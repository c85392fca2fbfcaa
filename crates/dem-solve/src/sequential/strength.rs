//! The sequentially linear tensile test to failure (the strength calibration) and the
//! virial stress of a sample.

use super::*;

/// The peak of a sequentially linear tensile test to failure.
#[derive(Clone, Debug)]
pub struct StrengthResult {
    /// Peak macroscopic stress, Pa.
    pub peak_stress: f64,
    /// Strain at the peak.
    pub peak_strain: f64,
    /// (strain, stress) at each event, Pa.
    pub curve: Vec<(f64, f64)>,
    /// Bonds broken when the test stopped.
    pub broken: usize,
    /// Solves done.
    pub solves: usize,
}

/// Pulls a sample to failure, sequentially linearly: at each event the unit-strain response
/// of the damaged sample scales to the strain at which the next bond fails; the stress there
/// is a point of the envelope. Stops once the stress has fallen below `drop` × the peak (or
/// the sample is broken through). Because every threshold scales with the bond strengths,
/// the macroscopic strength is exactly proportional to them: run it with unit strengths and
/// scale (the tensile-strength calibration the seed paper leaves for future work).
pub fn tensile_strength_sequentially(
    model: &BondedModel,
    faces: &crate::FaceSets,
    test: &crate::TensileTest,
    criterion: FailureCriterion,
    window: f64,
    drop: f64,
    max_events: usize,
) -> Result<StrengthResult, SolveError> {
    pull_to_failure(
        model, faces, test, criterion, window, drop, max_events, None,
    )
}

/// [`tensile_strength_sequentially`], showing `observer` each event (the state at the load
/// that breaks the event's bonds, those bonds shown broken; [`EventState::strain`] the
/// applied strain, [`Moment::delta_t`] 0) and, at the end, the last event's state with
/// [`Moment::last`] set. The result has the same bits as without an observer.
///
/// # Errors
/// As [`tensile_strength_sequentially`], and [`SolveError::Stopped`] when the observer
/// stops the test.
#[allow(clippy::too_many_arguments)]
pub fn tensile_strength_sequentially_observed(
    model: &BondedModel,
    faces: &crate::FaceSets,
    test: &crate::TensileTest,
    criterion: FailureCriterion,
    window: f64,
    drop: f64,
    max_events: usize,
    observer: &mut dyn EventObserver,
) -> Result<StrengthResult, SolveError> {
    pull_to_failure(
        model,
        faces,
        test,
        criterion,
        window,
        drop,
        max_events,
        Some(observer),
    )
}

#[allow(clippy::too_many_arguments)]
fn pull_to_failure(
    model: &BondedModel,
    faces: &crate::FaceSets,
    test: &crate::TensileTest,
    criterion: FailureCriterion,
    window: f64,
    drop: f64,
    max_events: usize,
    mut observer: Option<&mut dyn EventObserver>,
) -> Result<StrengthResult, SolveError> {
    let nb = model.ends.len();
    let stiffness = model.reference_stiffnesses();
    let base = reference_loads(model, 0.0);
    let mut active = vec![true; nb];
    let mut broken = vec![];
    let mut curve = vec![];
    let (mut peak_stress, mut peak_strain) = (0.0f64, 0.0);
    let mut lambda: f64 = 0.0;
    let mut solves = 0;
    let mut seen = Moment::default();
    // The last event's unit-strain response, its load factor and strain, kept for the end
    // state an observer is shown.
    let mut last_shown: Option<(crate::TensileResult, f64, f64)> = None;
    loop {
        let r = match test.run_with_bonds(model, faces, Some(&active)) {
            Ok(r) => r,
            Err(SolveError::NoLoadPath) => break,
            Err(e) => return Err(e),
        };
        solves += 1;
        let mut u = vec![0.0; 6 * model.len()];
        for e in 0..model.len() {
            u[6 * e..6 * e + 3].copy_from_slice(&r.displacement[e].to_array());
            u[6 * e + 3..6 * e + 6].copy_from_slice(&r.rotation[e].to_array());
        }
        let failure_at = failure_loads(model, &stiffness, &base, &active, &u, criterion);
        let next = failure_at.iter().copied().fold(f64::INFINITY, f64::min);
        if !next.is_finite() {
            break;
        }
        lambda = lambda.max(next);
        let strain = lambda * r.strain;
        let stress = lambda * r.stress;
        curve.push((strain, stress));
        if stress > peak_stress {
            (peak_stress, peak_strain) = (stress, strain);
        }
        if stress < drop * peak_stress || solves >= max_events {
            break;
        }
        for (b, &at) in failure_at.iter().enumerate() {
            if at <= lambda * (1.0 + window) {
                active[b] = false;
                broken.push(BrokenBond {
                    bond: b,
                    delta_t: 0.0,
                    event: solves,
                });
            }
        }
        if let Some(o) = observer.as_deref_mut() {
            let after = Moment {
                step: solves as u64,
                ..Moment::default()
            };
            let before = std::mem::replace(&mut seen, after);
            if o.due(&before, &after) {
                show(o, after, &active, &broken, &r, lambda, strain)?;
            }
            last_shown = Some((r, lambda, strain));
        }
    }
    if let (Some(o), Some((r, lambda, strain))) = (observer, &last_shown) {
        let after = Moment {
            step: solves as u64,
            last: true,
            ..Moment::default()
        };
        if o.due(&seen, &after) {
            show(o, after, &active, &broken, r, *lambda, *strain)?;
        }
    }
    Ok(StrengthResult {
        peak_stress,
        peak_strain,
        curve,
        broken: broken.len(),
        solves,
    })
}

/// Shows `observer` the state of an event: the unit-strain response `r` scaled by the load
/// factor `lambda` that reaches the applied `strain`.
fn show(
    observer: &mut dyn EventObserver,
    moment: Moment,
    active: &[bool],
    broken: &[BrokenBond],
    r: &crate::TensileResult,
    lambda: f64,
    strain: f64,
) -> Result<(), SolveError> {
    let scaled = |v: &[DVec3]| v.iter().map(|x| *x * lambda).collect::<Vec<_>>();
    let state = EventState {
        moment,
        active,
        broken,
        displacement: &scaled(&r.displacement),
        rotation: &scaled(&r.rotation),
        cell_strain: None,
        strain: Some(strain),
    };
    match observer.observe(&state) {
        std::ops::ControlFlow::Continue(()) => Ok(()),
        std::ops::ControlFlow::Break(()) => Err(SolveError::Stopped { step: moment.step }),
    }
}

/// The Love–Weber (virial) stress tensor of each element from bond loads, Pa:
/// σ_i = (1/V_i) Σ_bonds ½ (l ⊗ f + f ⊗ l), l from the centre of i to the bond's contact
/// point (R_i along the bond), f the bond's force on i, and V_i the sphere volume divided by
/// `packing_fraction` (the element's share of the sample volume).
pub fn virial_stress(
    model: &BondedModel,
    loads: &[Option<BondLoad>],
    packing_fraction: f64,
) -> Vec<[[f64; 3]; 3]> {
    let mut s = vec![[[0.0; 3]; 3]; model.len()];
    for (b, load) in loads.iter().enumerate() {
        let Some(l) = load else { continue };
        let [i, j] = model.ends[b];
        let x = (model.positions[j as usize] - model.positions[i as usize]).normalize();
        for (k, e) in [i, j].into_iter().enumerate() {
            let lever = if k == 0 { x } else { -x } * model.radii[e as usize];
            let f = l.force[k];
            for a in 0..3 {
                for c in 0..3 {
                    s[e as usize][a][c] += 0.5 * (lever[a] * f[c] + f[a] * lever[c]);
                }
            }
        }
    }
    for (e, t) in s.iter_mut().enumerate() {
        let v = 4.0 / 3.0 * std::f64::consts::PI * model.radii[e].powi(3) / packing_fraction;
        t.iter_mut().flatten().for_each(|x| *x /= v);
    }
    s
}
