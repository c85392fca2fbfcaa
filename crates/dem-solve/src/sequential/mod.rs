//! Sequentially linear damage: brittle bond failure without time integration.
//!
//! For a fixed set of unbroken bonds the frozen model is linear, so its response to a load
//! that grows with one parameter λ (a uniform temperature change ΔT = s·λ, s = ±1 K) is λ
//! times the response u₁ to the unit load. Every failure stress used here (dem-beam's
//! `N/S + r|M|/I`, or its principal-stress variant) is positively homogeneous of degree one
//! in the section resultants, so bond b reaches its strength at exactly λ_b = 1/ρ_b, with ρ_b
//! its failure ratio under the unit load. The next failure is the smallest λ_b: break that
//! bond (and any within a relative `window` of it: one solve per group), re-solve the unit
//! problem warm-started on the damaged model, and go on until λ reaches the end of the
//! schedule. A bond already over strength at the current λ breaks at once (a cascade at fixed
//! load, as in a quasi-static explicit run).
//!
//! What this leaves out, by construction: inertia (it is the quasi-static limit), and
//! contact between crack faces. Under cooling of glass around alumina the cracks open in
//! the hoop direction, so contact matters little; the explicit solver has contacts and
//! serves as the comparison.

use std::time::Instant;

use dem_beam::{BondLoad, FailureCriterion};
use glam::DVec3;
use rayon::prelude::*;

use crate::SolveError;
use crate::amg::Amg;
use crate::cg::{self, CgParams, CgReport};
use crate::model::BondedModel;
use crate::observe::{EventObserver, EventState, Moment};
use crate::sparse::{BlockMatrix, BlockPattern};

mod checkpoint;
mod strength;
pub use strength::{
    StrengthResult, tensile_strength_sequentially, tensile_strength_sequentially_observed,
    virial_stress,
};

/// The section resultants of bond `b` in the linear response `u` (6 DOFs per element:
/// displacement then rotation) about the reference state, after a uniform ΔT.
///
/// From the bond's tangent stiffness at the reference: g = g₀(ΔT) − K_b u_b, then N = −F₂·x,
/// twist = T₁·x and the bending end moments m_k = −(T_k)⊥ (dem-beam's force law at small
/// rotations). Exactly linear in (u, ΔT).
pub fn linear_bond_load(
    model: &BondedModel,
    b: usize,
    stiffness: &[[f64; 12]; 12],
    u: &[f64],
    delta_t: f64,
) -> BondLoad {
    let [i, j] = model.ends[b];
    let base = model.beams[b].load([model.reference_pose(i), model.reference_pose(j)], delta_t);
    linear_bond_load_from(model, b, &base, stiffness, u)
}

/// [`linear_bond_load`] from the bond's load at the reference positions (`base`, which
/// depends only on ΔT and is worth computing once when many `u` are tried).
fn linear_bond_load_from(
    model: &BondedModel,
    b: usize,
    base: &BondLoad,
    stiffness: &[[f64; 12]; 12],
    u: &[f64],
) -> BondLoad {
    let [i, j] = model.ends[b];
    let mut ub = [0.0; 12];
    ub[..6].copy_from_slice(&u[6 * i as usize..6 * i as usize + 6]);
    ub[6..].copy_from_slice(&u[6 * j as usize..6 * j as usize + 6]);
    let axis = (model.positions[j as usize] - model.positions[i as usize]).normalize();
    bond_load_from(
        base,
        stiffness,
        &ub,
        axis,
        model.beams[b].reference_length(),
    )
}

/// The section resultants of a bond whose ends moved by `ub` (P₁, ω₁, P₂, ω₂) from the
/// reference state where its load is `base`: g = g₀ − K_b u_b, then N = −F₂·x, twist = T₁·x
/// and the bending end moments m_k = −(T_k)⊥, x the reference `axis` (unit).
pub(crate) fn bond_load_from(
    base: &BondLoad,
    stiffness: &[[f64; 12]; 12],
    ub: &[f64; 12],
    axis: DVec3,
    length: f64,
) -> BondLoad {
    let mut g = [0.0; 12];
    for r in 0..12 {
        g[r] = -(0..12).map(|c| stiffness[r][c] * ub[c]).sum::<f64>();
    }
    let v = |k: usize| DVec3::new(g[k], g[k + 1], g[k + 2]);
    let force = [base.force[0] + v(0), base.force[1] + v(6)];
    let torque = [base.torque[0] + v(3), base.torque[1] + v(9)];
    let x = axis;
    let perp = |t: DVec3| t - x * x.dot(t);
    BondLoad {
        force,
        torque,
        axial_force: -force[1].dot(x),
        end_moments: [-perp(torque[0]), -perp(torque[1])],
        twist_moment: torque[0].dot(x),
        length,
    }
}

/// The generalised forces (6 per element) of the active bonds at the reference positions
/// after a uniform temperature change `delta_t`: the thermal load vector.
pub fn thermal_load(model: &BondedModel, active: Option<&[bool]>, delta_t: f64) -> Vec<f64> {
    assemble_loads(model, &reference_loads(model, delta_t), active)
}

/// Σ over the active bonds of their end forces and torques `loads`, in bond order.
fn assemble_loads(model: &BondedModel, loads: &[BondLoad], active: Option<&[bool]>) -> Vec<f64> {
    let mut f = vec![0.0; 6 * model.len()];
    for (b, l) in loads.iter().enumerate() {
        if active.is_some_and(|a| !a[b]) {
            continue;
        }
        for (k, e) in model.ends[b].iter().enumerate() {
            let d = 6 * *e as usize;
            for c in 0..3 {
                f[d + c] += l.force[k][c];
                f[d + 3 + c] += l.torque[k][c];
            }
        }
    }
    f
}

/// The free (zero macro-stress) response to a uniform ΔT: each bond-graph component is held
/// by clamping its first element, which removes its rigid modes and loads nothing, since the
/// thermal load of a component is self-equilibrated.
pub fn free_thermal_response(
    model: &BondedModel,
    matrix: &BlockMatrix,
    active: Option<&[bool]>,
    delta_t: f64,
    u: &mut Vec<f64>,
    cg: &CgParams,
) -> Result<CgReport, SolveError> {
    let fixed = free_supports(model, active);
    let precond = cg.preconditioner.build(matrix, &fixed, &model.positions)?;
    let f = thermal_load(model, active, delta_t);
    free_thermal_response_with(model, matrix, &fixed, &f, u, cg, precond.as_ref())
}

/// For each surviving bond, the load factor λ at which it fails when the response `u` (to
/// the unit load, whose bond loads at the reference positions are `base`) is scaled by λ: 1/ρ_b, ρ_b its failure ratio;
/// infinite for broken bonds and bonds that are not loaded towards failure.
fn failure_loads(
    model: &BondedModel,
    stiffness: &[[[f64; 12]; 12]],
    base: &[BondLoad],
    active: &[bool],
    u: &[f64],
    criterion: FailureCriterion,
) -> Vec<f64> {
    (0..model.ends.len())
        .into_par_iter()
        .map(|b| {
            if !active[b] {
                return f64::INFINITY;
            }
            let ratio = model.beams[b].failure_ratio(
                &linear_bond_load_from(model, b, &base[b], &stiffness[b], u),
                criterion,
            );
            if ratio > 0.0 {
                1.0 / ratio
            } else {
                f64::INFINITY
            }
        })
        .collect()
}

/// Every bond's load at the reference positions after a uniform change `delta_t`.
pub(crate) fn reference_loads(model: &BondedModel, delta_t: f64) -> Vec<BondLoad> {
    (0..model.ends.len())
        .into_par_iter()
        .map(|b| {
            let [i, j] = model.ends[b];
            model.beams[b].load([model.reference_pose(i), model.reference_pose(j)], delta_t)
        })
        .collect()
}

/// The supports of a free body: the first element of each bond-graph component clamped.
pub fn free_supports(model: &BondedModel, active: Option<&[bool]>) -> Vec<bool> {
    let (component, count) = model.active_components(active);
    crate::model::hold_first_of_each(&component, count, |_| 6)
}

/// Solves K u = `f` (a thermal load) for the free body held at `fixed`, warm-started from `u`.
fn free_thermal_response_with(
    model: &BondedModel,
    matrix: &BlockMatrix,
    fixed: &[bool],
    f: &[f64],
    u: &mut Vec<f64>,
    cg: &CgParams,
    precond: &(impl cg::Preconditioner + ?Sized),
) -> Result<CgReport, SolveError> {
    u.resize(6 * model.len(), 0.0);
    for (x, &fx) in u.iter_mut().zip(fixed) {
        if fx {
            *x = 0.0;
        }
    }
    cg::solve_with(matrix, fixed, f, u, cg, precond)
}

/// The same model with every segment CTE shifted by the most common one, α_ref.
///
/// A uniform dilation α_ref·ΔT is stress-free, so the stresses of the shifted model under
/// ΔT are exactly those of the original; but its thermal load comes only from the mismatch
/// (bonds touching another phase), not from every bond. Solved iteratively, the original
/// problem recovers small stresses as the difference of large bond forces and unrelaxed
/// thermal loads, and a relative residual of 1e-6 already breaks bonds of a stress-free
/// one-phase sample; the shifted one has no such cancellation.
pub fn mismatch_model(model: &BondedModel) -> BondedModel {
    let mut shifted = model.clone();
    shift_thermal_expansion(&mut shifted.beams);
    shifted
}

/// Shifts every segment CTE of `beams` by the most common one, α_ref, and returns α_ref
/// (see [`mismatch_model`]).
pub(crate) fn shift_thermal_expansion(beams: &mut [dem_beam::BeamBond]) -> f64 {
    let mut counts: Vec<(u64, usize)> = vec![];
    for beam in beams.iter() {
        for a in beam.thermal_expansion {
            match counts.iter_mut().find(|(bits, _)| *bits == a.to_bits()) {
                Some((_, n)) => *n += 1,
                None => counts.push((a.to_bits(), 1)),
            }
        }
    }
    let reference = counts
        .iter()
        .max_by_key(|(bits, n)| (*n, std::cmp::Reverse(*bits)))
        .map_or(0.0, |(bits, _)| f64::from_bits(*bits));
    for beam in beams.iter_mut() {
        beam.thermal_expansion = beam.thermal_expansion.map(|a| a - reference);
    }
    reference
}

/// Settings of a sequentially linear cooling (or heating).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoolingParams {
    /// Total uniform temperature change from the stress-free state, K (negative for
    /// cooling: 20 − 450 = −430 K in the study).
    pub delta_t: f64,
    /// Failure stress used against the bond strengths.
    pub criterion: FailureCriterion,
    /// Bonds whose failure load lies within this relative distance of the next one break
    /// in the same event (one solve). 0 breaks strictly one bond per solve; the default
    /// 0.005 (0.5 % of ΔT) groups near-simultaneous failures; its effect on the damage is
    /// measured by the volume-fraction study (window halved).
    pub window: f64,
    /// Cap on events (solves); reaching it is an error.
    pub max_events: usize,
    /// Relative CG tolerance of the first solve after a break. Most events are steps of a
    /// cascade at fixed ΔT (80 % at 13k elements), where all that is needed is which bonds
    /// are now over strength: when the loose solve shows some beyond `cascade_margin`, they
    /// break with no tight solve; otherwise the solve goes on to `cg.tolerance`. Equal to
    /// `cg.tolerance`: every event is solved tightly.
    pub cascade_tolerance: f64,
    /// How far over strength (relative) a bond must be on the loose solve to break on it.
    /// Bonds nearer their strength wait for the next solve, loose or tight: within a
    /// cascade the most overloaded bonds go first, and the load rises only after a tight
    /// solve has shown that nothing is over strength.
    pub cascade_margin: f64,
    /// Linear solver settings.
    pub cg: CgParams,
    /// With multigrid: a solve that takes more CG iterations than this rebuilds the
    /// hierarchy for the next event (the damaged matrix has drifted from the one it was
    /// built for). 60 by default: a fresh hierarchy warm-starts in ~5–20 iterations, and a
    /// rebuild costs about as much as 20–30 iterations.
    pub rebuild_iterations: usize,
}

impl Default for CoolingParams {
    fn default() -> Self {
        // CG to 1e-5. The damage path is chaotic: on one 3000-element 30 % sample, tolerances
        // 1e-4 / 1e-5 / 1e-6 / 1e-7 break 1215 / 1196 / 1132 / 1178 bonds, and windows
        // 0.0025 / 0.005 / 0.01 break 1210 / 1132 / 1225: tightening past 1e-5 moves the count
        // no more than any other perturbation, and costs 2.2x the iterations per decade.
        Self {
            delta_t: -430.0,
            criterion: FailureCriterion::MaxNormalStress,
            window: 0.005,
            max_events: 100_000,
            rebuild_iterations: 60,
            // Loose cascade steps: 28 % fewer iterations on the same sample (20,881 against
            // 29,019), 1196 bonds broken against 1196.
            cascade_tolerance: 1e-3,
            cascade_margin: 0.005,
            // Block-Jacobi, not multigrid: warm-started from the previous event, a solve
            // needs ~110-190 block-Jacobi iterations against ~20 multigrid ones, but one
            // multigrid iteration costs ~12 matrix products (even with degree-1 smoothing),
            // and a stale hierarchy needs rebuilding. Measured (`cooling_study` example,
            // 13,000 elements, 15 %, tolerance 1e-5, both under the same load): block-Jacobi
            // 56,589 iterations in 228 s, multigrid 12,357 in 397 s.
            cg: CgParams {
                tolerance: 1e-5,
                preconditioner: cg::Preconditioning::BlockJacobi,
                ..Default::default()
            },
        }
    }
}

impl CoolingParams {
    /// The sign (−1 cooling, +1 heating) and size |ΔT| of the temperature change, checked.
    pub(crate) fn direction_and_size(&self) -> Result<(f64, f64), SolveError> {
        if !(self.delta_t.is_finite() && self.delta_t != 0.0) {
            return Err(SolveError::OutOfRange {
                name: "CoolingParams::delta_t",
                value: self.delta_t,
                expected: "finite and non-zero, K",
            });
        }
        Ok((self.delta_t.signum(), self.delta_t.abs()))
    }

    /// The multigrid a cooling uses when asked for one: degree-1 smoothing. Warm-started
    /// after a few broken bonds a solve needs ~20 cycles either way, and a degree-1 cycle
    /// costs about half a degree-2 one (3000 elements, 30 %: 12.1 s against 19.6 s).
    pub fn multigrid() -> crate::AmgParams {
        crate::AmgParams {
            smoother_degree: 1,
            ..Default::default()
        }
    }
}

/// One broken bond.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BrokenBond {
    /// Bond index.
    pub bond: usize,
    /// Temperature change at which it broke, K.
    pub delta_t: f64,
    /// The event (solve) that broke it.
    pub event: usize,
}

/// What a sequentially linear cooling did.
#[derive(Clone, Debug)]
pub struct CoolingResult {
    /// Which bonds survive.
    pub active: Vec<bool>,
    /// Broken bonds in the order they broke.
    pub broken: Vec<BrokenBond>,
    /// Solves done.
    pub solves: usize,
    /// Of those, the solves after which the next failure needed no more load: steps of a
    /// cascade at fixed ΔT.
    pub cascade_solves: usize,
    /// Of those, the ones decided on the loose solve alone (`cascade_tolerance`).
    pub loose_cascade_solves: usize,
    /// CG iterations over all solves.
    pub iterations: usize,
    /// Multigrid hierarchies built (0 with block-Jacobi).
    pub multigrid_builds: usize,
    /// Largest failure ratio of the survivors at the final ΔT (≤ 1 up to round-off).
    pub final_max_ratio: f64,
    /// Wall time, s.
    pub wall_seconds: f64,
    /// The event the cooling went on from, when it was restored from a checkpoint
    /// ([`cool_sequentially_with`]).
    pub resumed_from_event: Option<usize>,
}

/// Cools (or heats) `model` from its stress-free state by `params.delta_t`, breaking bonds.
pub fn cool_sequentially(
    model: &BondedModel,
    params: &CoolingParams,
) -> Result<CoolingResult, SolveError> {
    cool_watched(model, params, None, None)
}

/// [`cool_sequentially`], showing `observer` the states it asks for after each event and
/// at the end ([`crate::observe`]).
pub fn cool_sequentially_observed(
    model: &BondedModel,
    params: &CoolingParams,
    observer: &mut dyn EventObserver,
) -> Result<CoolingResult, SolveError> {
    cool_watched(model, params, Some(observer), None)
}

/// When a sequentially linear cooling writes checkpoints, where they go, and the one it
/// goes on from.
pub struct SequentialCheckpointing {
    /// A checkpoint after this many events since the last.
    pub every_events: Option<usize>,
    /// A checkpoint after this much wall time since the last, s.
    pub every_seconds: Option<f64>,
    /// Takes each checkpoint's bytes.
    pub sink: crate::explicit::CheckpointSink,
    /// A checkpoint of this cooling (same model and parameters) to go on from.
    pub resume: Option<Vec<u8>>,
}

/// Where a sequentially linear cooling (or heating) starts when that is not the intact,
/// stress-free sample: a damaged sample at a temperature change from its stress-free state,
/// as a saved sample state holds it ([`crate::state::sequential_start`]).
///
/// The frozen model is linear from the stress-free state whatever its bonds, so the start
/// needs no displacements: the run goes from `delta_t` to [`CoolingParams::delta_t`].
/// Towards a larger |ΔT| of the same sign it is the cooling going on, from λ = |`delta_t`|;
/// back towards the stress-free state nothing more can break (every survivor is loaded in
/// proportion to ΔT), but a bond already over strength at `delta_t` breaks there; past the
/// stress-free state, to the other sign, the load starts again from λ = 0.
#[derive(Clone, Debug, PartialEq)]
pub struct SequentialStart {
    /// The temperature change from the stress-free state the sample is at, K.
    pub delta_t: f64,
    /// Which bonds survive.
    pub active: Vec<bool>,
    /// The bonds broken before, in the order they broke: the head of the result's
    /// [`CoolingResult::broken`].
    pub broken: Vec<BrokenBond>,
    /// Events done before: the events of this run are numbered after them.
    pub events: usize,
}

/// [`cool_sequentially`] from `start` (a damaged sample at a temperature change) to
/// `params.delta_t`, with an observer and checkpoints, either or both. `params.delta_t` may
/// be 0 here: back to the stress-free state.
///
/// # Errors
/// As [`cool_sequentially_with`], and [`SolveError::LengthMismatch`] when `start` is not of
/// the model's bonds.
pub fn cool_sequentially_from(
    model: &BondedModel,
    params: &CoolingParams,
    start: &SequentialStart,
    observer: Option<&mut dyn EventObserver>,
    checkpoints: Option<SequentialCheckpointing>,
) -> Result<CoolingResult, SolveError> {
    cool_watched_from(model, params, observer, checkpoints, Some(start))
}

/// [`cool_sequentially`], writing checkpoints on `checkpoints`' schedule and going on from
/// its `resume` checkpoint, to the bits of the run in one go. With multigrid, a checkpoint
/// waits for the next rebuild of the hierarchy (which it cannot hold).
///
/// # Errors
/// As [`cool_sequentially`], and [`SolveError::Checkpoint`] for a checkpoint that is not
/// whole or not of this cooling.
pub fn cool_sequentially_with(
    model: &BondedModel,
    params: &CoolingParams,
    checkpoints: Option<SequentialCheckpointing>,
) -> Result<CoolingResult, SolveError> {
    cool_watched(model, params, None, checkpoints)
}

/// [`cool_sequentially`] with an observer ([`cool_sequentially_observed`]) and checkpoints
/// ([`cool_sequentially_with`]), either or both.
///
/// # Errors
/// As [`cool_sequentially_with`].
pub fn cool_sequentially_observed_with(
    model: &BondedModel,
    params: &CoolingParams,
    observer: Option<&mut dyn EventObserver>,
    checkpoints: Option<SequentialCheckpointing>,
) -> Result<CoolingResult, SolveError> {
    cool_watched(model, params, observer, checkpoints)
}

/// The displacement and rotation of each element in `u` (6 DOFs per element) scaled by
/// `lambda`.
fn scaled_response(u: &[f64], lambda: f64) -> (Vec<DVec3>, Vec<DVec3>) {
    u.chunks_exact(6)
        .map(|d| {
            (
                DVec3::new(d[0], d[1], d[2]) * lambda,
                DVec3::new(d[3], d[4], d[5]) * lambda,
            )
        })
        .unzip()
}

fn cool_watched(
    model: &BondedModel,
    params: &CoolingParams,
    observer: Option<&mut dyn EventObserver>,
    checkpoints: Option<SequentialCheckpointing>,
) -> Result<CoolingResult, SolveError> {
    cool_watched_from(model, params, observer, checkpoints, None)
}

fn cool_watched_from(
    model: &BondedModel,
    params: &CoolingParams,
    mut observer: Option<&mut dyn EventObserver>,
    mut checkpoints: Option<SequentialCheckpointing>,
    start: Option<&SequentialStart>,
) -> Result<CoolingResult, SolveError> {
    let mut state = Breaking::starting(model.ends.len(), params, start)?;
    let sign = state.sign();
    let shifted = mismatch_model(model);
    let model = &shifted;
    let pattern = BlockPattern::new(model.len(), &model.ends);
    let stiffness = model.reference_stiffnesses();
    let base = reference_loads(model, sign);
    let mut matrix = BlockMatrix::zeros(pattern);
    for (b, k) in stiffness.iter().enumerate() {
        matrix.add_pair(b, k);
    }
    let mut u = vec![];
    // Failure load of each surviving bond, in |ΔT|.
    let failure_loads_at = |active: &[bool], u: &[f64]| {
        failure_loads(model, &stiffness, &base, active, u, params.criterion)
    };
    let multigrid = params.cg.preconditioner.uses_multigrid(model.len());
    let mut hierarchy: Option<Amg> = None;
    let mut rebuilds = 0;
    // After a break, the first solve is loose: if it shows bonds overloaded beyond any
    // doubt (a cascade step), they break without a tight solve; otherwise the same solve is
    // continued to the tight tolerance and the next failure load is taken from it.
    let mut after_break = false;
    let mut stale = false;
    for b in state.start_broken(start) {
        let mut minus = stiffness[b];
        minus.iter_mut().flatten().for_each(|v| *v = -*v);
        matrix.add_pair(b, &minus);
    }
    let mut last_checkpoint = (0, Instant::now());
    let hash = start_hash(params, start);
    let hash = || hash;
    if let Some(bytes) = checkpoints.as_mut().and_then(|c| c.resume.take()) {
        (after_break, rebuilds) = state.restore(&bytes, hash(), &mut u, |_| Ok(()))?;
        for b in &state.broken {
            let mut minus = stiffness[b.bond];
            minus.iter_mut().flatten().for_each(|v| *v = -*v);
            matrix.add_pair(b.bond, &minus);
        }
        last_checkpoint.0 = state.solves;
    }
    loop {
        state.observe(&mut observer, None, |lambda| {
            let (d, r) = scaled_response(&u, lambda);
            (d, r, None)
        })?;
        // The one checkpoint spot: between two events, where a hierarchy is (re)built.
        if let Some(c) = checkpoints.as_mut()
            && (multigrid.is_none() || stale || hierarchy.is_none())
            && state.checkpoint_due(c, &last_checkpoint)
        {
            (c.sink)(&state.checkpoint(hash(), &u, after_break, rebuilds, |_| {}))?;
            last_checkpoint = (state.solves, Instant::now());
        }
        // CG warm-started from the previous event. With multigrid, the hierarchy of an
        // earlier state keeps serving as the preconditioner (still symmetric positive
        // definite on the current free DOFs, only less accurate as bonds break) until a
        // solve needs more than `rebuild_iterations`; then it is rebuilt. (A Cholesky factor
        // of an earlier state was measured 3.7x slower than block-Jacobi here: its
        // refactoring is far dearer than a multigrid setup.)
        if stale {
            hierarchy = None;
            stale = false;
        }
        let fixed = free_supports(model, Some(&state.active));
        let jacobi;
        let precond: &dyn cg::Preconditioner = match multigrid {
            Some(amg_params) => {
                if hierarchy.is_none() {
                    hierarchy = Some(Amg::new(&matrix, &fixed, &model.positions, &amg_params)?);
                    rebuilds += 1;
                }
                hierarchy.as_ref().expect("built above")
            }
            None => {
                jacobi = cg::BlockJacobi::new(&matrix, &fixed)?;
                &jacobi
            }
        };
        // The thermal load of the surviving bonds, from their loads at the reference.
        let f = assemble_loads(model, &base, Some(&state.active));
        // The CG iterations of a solve to `tolerance`.
        let mut solve = |tolerance: f64, u: &mut Vec<f64>| -> Result<usize, SolveError> {
            let report = free_thermal_response_with(
                model,
                &matrix,
                &fixed,
                &f,
                u,
                &CgParams {
                    tolerance,
                    ..params.cg
                },
                precond,
            )?;
            stale |= report.iterations > params.rebuild_iterations;
            Ok(report.iterations)
        };
        state.solves += 1;
        let cascade_check = after_break && params.cascade_tolerance > params.cg.tolerance;
        if cascade_check {
            state.iterations += solve(params.cascade_tolerance, &mut u)?;
            let failure_at = failure_loads_at(&state.active, &u);
            let certain = state.lambda * (1.0 - params.cascade_margin);
            if failure_at.iter().any(|&at| at <= certain) {
                state.break_cascade(&failure_at, certain, &stiffness, &mut matrix);
                continue;
            }
        }
        state.iterations += solve(params.cg.tolerance, &mut u)?;
        let failure_at = failure_loads_at(&state.active, &u);
        if let Some(result) =
            state.next_event(&failure_at, params, &stiffness, &mut matrix, rebuilds)?
        {
            state.observe(&mut observer, Some(&result), |lambda| {
                let (d, r) = scaled_response(&u, lambda);
                (d, r, None)
            })?;
            return Ok(result);
        }
        after_break = true;
    }
}

/// What a checkpoint keeps of the parameters and the start it must be restored under.
pub(crate) fn start_hash(params: &CoolingParams, start: Option<&SequentialStart>) -> u64 {
    use crate::explicit::checkpoint::debug_hash;
    match start {
        None => debug_hash(params),
        Some(s) => debug_hash(&(params, s)),
    }
}

/// The state of a sequentially linear cooling between events, and the one rule that moves
/// it on, shared by the box ([`cool_sequentially`]) and the periodic
/// ([`crate::PeriodicTest::cool_sequentially`]) solvers: which bonds survive, which broke at
/// which ΔT, the load factor λ = |ΔT| reached, and the counts the result reports.
pub(crate) struct Breaking {
    pub(crate) active: Vec<bool>,
    broken: Vec<BrokenBond>,
    /// The largest |ΔT| reached so far, K.
    pub(crate) lambda: f64,
    /// Solves begun (each event is one, however many CG runs it takes).
    pub(crate) solves: usize,
    /// CG iterations over all solves.
    pub(crate) iterations: usize,
    cascade_solves: usize,
    loose_cascade_solves: usize,
    /// The sign of ΔT and its size |ΔT| at the end.
    sign: f64,
    target: f64,
    start: Instant,
    /// The last state offered to an observer.
    seen: Moment,
    resumed_from_event: Option<usize>,
    /// Events done before the start: the events of this run are numbered after them.
    event_offset: usize,
}

impl Breaking {
    /// Nothing broken yet, for `bonds` bonds and the schedule of `params`.
    pub(crate) fn new(bonds: usize, params: &CoolingParams) -> Result<Self, SolveError> {
        let (sign, target) = params.direction_and_size()?;
        Ok(Self {
            active: vec![true; bonds],
            broken: vec![],
            lambda: 0.0,
            solves: 0,
            iterations: 0,
            cascade_solves: 0,
            loose_cascade_solves: 0,
            sign,
            target,
            start: Instant::now(),
            seen: Moment {
                step: 0,
                time: 0.0,
                delta_t: 0.0,
                last: false,
            },
            resumed_from_event: None,
            event_offset: 0,
        })
    }

    /// [`Breaking::new`], or from `start` when given: its alive flags and breaks, the load
    /// factor it is at towards `params.delta_t` ([`SequentialStart`]), and its events; with
    /// a start, `params.delta_t` may be 0.
    pub(crate) fn starting(
        bonds: usize,
        params: &CoolingParams,
        start: Option<&SequentialStart>,
    ) -> Result<Self, SolveError> {
        let Some(start) = start else {
            return Self::new(bonds, params);
        };
        if start.active.len() != bonds {
            return Err(SolveError::LengthMismatch {
                what: "alive flags of the start",
                expected: bonds,
                got: start.active.len(),
            });
        }
        if let Some(b) = start.broken.iter().find(|b| b.bond >= bonds) {
            return Err(SolveError::LengthMismatch {
                what: "a broken bond of the start",
                expected: bonds,
                got: b.bond,
            });
        }
        let from = start.delta_t;
        if !from.is_finite() {
            return Err(SolveError::OutOfRange {
                name: "SequentialStart::delta_t",
                value: from,
                expected: "finite, K",
            });
        }
        let mut state = if params.delta_t == 0.0 {
            // Back to the stress-free state: no load left to scale; λ runs down to 0.
            let mut s = Self::new(
                bonds,
                &CoolingParams {
                    delta_t: if from == 0.0 { -1.0 } else { from },
                    ..*params
                },
            )?;
            s.target = 0.0;
            s
        } else {
            Self::new(bonds, params)?
        };
        state.lambda = if from * state.sign > 0.0 {
            from.abs()
        } else {
            0.0
        };
        state.seen.delta_t = state.sign * state.lambda;
        state.active.clone_from(&start.active);
        state.broken.clone_from(&start.broken);
        state.event_offset = start.events;
        Ok(state)
    }

    /// The bonds of `start` that are not alive, in the order they broke (then any not
    /// recorded as broken, in bond order): what the intact matrix loses before the first
    /// event.
    pub(crate) fn start_broken(&self, start: Option<&SequentialStart>) -> Vec<usize> {
        let Some(start) = start else {
            return vec![];
        };
        let mut seen = vec![false; start.active.len()];
        let mut out = vec![];
        for b in &start.broken {
            if !start.active[b.bond] && !seen[b.bond] {
                seen[b.bond] = true;
                out.push(b.bond);
            }
        }
        for (b, &a) in start.active.iter().enumerate() {
            if !a && !seen[b] {
                out.push(b);
            }
        }
        out
    }

    /// The one place a sequentially linear loop shows its state: called at the top of each
    /// iteration (after the event before it, none at the first) and with the `end` result
    /// before returning it. Offers the state to `observer` and, if it is due, builds what it
    /// shows with `response(λ)` (displacements, rotations, cell strain at |ΔT| = λ).
    /// Without an observer it does nothing.
    pub(crate) fn observe(
        &mut self,
        observer: &mut Option<&mut dyn EventObserver>,
        end: Option<&CoolingResult>,
        response: impl FnOnce(f64) -> (Vec<DVec3>, Vec<DVec3>, Option<glam::DMat3>),
    ) -> Result<(), SolveError> {
        let Some(o) = observer.as_deref_mut() else {
            return Ok(());
        };
        if self.solves == 0 && end.is_none() {
            return Ok(());
        }
        let lambda = if end.is_some() {
            self.target
        } else {
            self.lambda
        };
        let after = Moment {
            step: self.solves as u64,
            time: 0.0,
            delta_t: self.sign * lambda,
            last: end.is_some(),
        };
        let before = std::mem::replace(&mut self.seen, after);
        if !o.due(&before, &after) {
            return Ok(());
        }
        let (displacement, rotation, cell_strain) = response(lambda);
        let (active, broken) = match end {
            Some(r) => (&r.active[..], &r.broken[..]),
            None => (&self.active[..], &self.broken[..]),
        };
        let shown = EventState {
            moment: after,
            active,
            broken,
            displacement: &displacement,
            rotation: &rotation,
            cell_strain,
            strain: None,
        };
        match o.observe(&shown) {
            std::ops::ControlFlow::Continue(()) => Ok(()),
            std::ops::ControlFlow::Break(()) => Err(SolveError::Stopped { step: after.step }),
        }
    }

    /// The bonds broken so far, in the order they broke.
    pub(crate) fn broken_bonds(&self) -> impl Iterator<Item = usize> + '_ {
        self.broken.iter().map(|b| b.bond)
    }

    /// The sign of ΔT (−1 for a cooling).
    pub(crate) fn sign(&self) -> f64 {
        self.sign
    }

    /// |ΔT| at the end of the schedule, K.
    pub(crate) fn target(&self) -> f64 {
        self.target
    }

    /// After the tight solve of the current event, with the failure load (in |ΔT|) of every
    /// bond: the result if no survivor fails before the end of the schedule; otherwise it
    /// breaks the bonds within `params.window` of the first failure, at its load (or at the
    /// current one, in a cascade), and takes them out of `matrix`.
    ///
    /// # Errors
    ///
    /// [`SolveError::EventBudgetUsed`] once `params.max_events` solves are used.
    pub(crate) fn next_event(
        &mut self,
        failure_at: &[f64],
        params: &CoolingParams,
        stiffness: &[[[f64; 12]; 12]],
        matrix: &mut BlockMatrix,
        multigrid_builds: usize,
    ) -> Result<Option<CoolingResult>, SolveError> {
        let next = failure_at.iter().copied().fold(f64::INFINITY, f64::min);
        // λ exceeds the target only from a start beyond it (unloading), whose survivors
        // over strength break at the start's load first.
        if next > self.target.max(self.lambda) {
            return Ok(Some(CoolingResult {
                active: std::mem::take(&mut self.active),
                broken: std::mem::take(&mut self.broken),
                solves: self.solves,
                cascade_solves: self.cascade_solves,
                loose_cascade_solves: self.loose_cascade_solves,
                iterations: self.iterations,
                multigrid_builds,
                // At the end of the schedule (a start beyond it, unloading, included).
                final_max_ratio: self.target / next,
                wall_seconds: self.start.elapsed().as_secs_f64(),
                resumed_from_event: self.resumed_from_event,
            }));
        }
        if self.solves >= params.max_events {
            return Err(SolveError::EventBudgetUsed {
                events: self.solves,
                delta_t: self.sign * self.lambda,
            });
        }
        if next <= self.lambda {
            self.cascade_solves += 1;
        }
        self.lambda = self.lambda.max(next);
        self.break_up_to(
            failure_at,
            self.lambda * (1.0 + params.window),
            stiffness,
            matrix,
        );
        Ok(None)
    }

    /// After the loose solve of a cascade step that showed bonds failing below `certain`
    /// (beyond any doubt the loose solve leaves) at the current λ: breaks them.
    pub(crate) fn break_cascade(
        &mut self,
        failure_at: &[f64],
        certain: f64,
        stiffness: &[[[f64; 12]; 12]],
        matrix: &mut BlockMatrix,
    ) {
        self.cascade_solves += 1;
        self.loose_cascade_solves += 1;
        self.break_up_to(failure_at, certain, stiffness, matrix);
    }

    /// Breaks every surviving bond whose failure load is at most `limit`, recording it at
    /// the current ΔT (or at its own failure load, if that lies beyond: inside the window),
    /// and takes its stiffness out of `matrix`.
    fn break_up_to(
        &mut self,
        failure_at: &[f64],
        limit: f64,
        stiffness: &[[[f64; 12]; 12]],
        matrix: &mut BlockMatrix,
    ) {
        let delta_t = self.sign * self.lambda;
        for (b, &at) in failure_at.iter().enumerate() {
            if at <= limit {
                self.active[b] = false;
                self.broken.push(BrokenBond {
                    bond: b,
                    delta_t: delta_t.signum() * delta_t.abs().max(at),
                    event: self.event_offset + self.solves - 1,
                });
                let mut minus = stiffness[b];
                minus.iter_mut().flatten().for_each(|v| *v = -*v);
                matrix.add_pair(b, &minus);
            }
        }
    }
}
