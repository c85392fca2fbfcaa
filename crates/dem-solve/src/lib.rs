//! Thermo-mechanical solvers for bonded discrete element samples.
//!
//! # What this crate owns
//!
//! - [`BondedModel`]: elements and the [`dem_beam::BeamBond`]s between them — the
//!   mechanical view of a sample.
//! - The static solver for frozen samples: block-sparse assembly with a symbolic/numeric
//!   split ([`sparse`]), preconditioned conjugate gradients ([`cg`]) and the tensile test
//!   that turns one solve into E_M and ν_M ([`TensileTest`]).
//! - Periodic cells ([`periodic`]): [`PeriodicModel`], the bonded network of a periodic
//!   sample, and [`PeriodicTest`], its homogenised 6×6 stiffness (the bulk response, free
//!   of the boundary layer of a cube) and the free thermal strain of the cell.
//!
//! - Watching runs ([`observe`]): the explicit and sequentially linear loops show their
//!   state to a caller's observer (snapshots, logs) at the moments it asks for.
//!
//! # Architecture invariant
//!
//! dem-solve knows nothing of files, configs, TOML or the command line: every result comes
//! back as a value. It knows packings only through element indices and positions (boundary
//! sets are passed in), and beams only through dem-beam's kernel: the force law lives in one
//! place. Parallel reductions go through fixed chunks ([`par`]), so the same input gives the
//! same numbers on any number of threads.
//!
//! # Example
//!
//! A 4×4×4 simple cubic lattice pulled along x: E_M = E_μ·π r_m²/4 exactly, ν_M = 0.
//!
//! ```
//! use dem_beam::BeamMaterial;
//! use dem_solve::{BondedModel, TensileTest};
//! use glam::DVec3;
//!
//! let (n, r) = (4usize, 1e-3);
//! let id = |i: usize, j: usize, k: usize| ((i * n + j) * n + k) as u32;
//! let mut positions = vec![];
//! let mut ends = vec![];
//! for i in 0..n { for j in 0..n { for k in 0..n {
//!     positions.push(DVec3::new(i as f64, j as f64, k as f64) * 2.0 * r);
//!     if i + 1 < n { ends.push([id(i, j, k), id(i + 1, j, k)]); }
//!     if j + 1 < n { ends.push([id(i, j, k), id(i, j + 1, k)]); }
//!     if k + 1 < n { ends.push([id(i, j, k), id(i, j, k + 1)]); }
//! }}}
//! let m = BeamMaterial::elastic(100e9, 0.5);
//! let model = BondedModel::build(positions, vec![r; n * n * n], ends, |_| [m, m]).unwrap();
//! let layer = |axis: usize, value: usize| -> Vec<u32> {
//!     (0..n * n * n).filter(|&e| [e / (n * n), (e / n) % n, e % n][axis] == value).map(|e| e as u32).collect()
//! };
//! let faces = [layer(0, 0), layer(0, n - 1), layer(1, 0), layer(1, n - 1), layer(2, 0), layer(2, n - 1)];
//! let result = TensileTest::default().run(&model, &faces).unwrap();
//! let analytic = 100e9 * std::f64::consts::PI * 0.25 / 4.0;
//! assert!((result.young_modulus / analytic - 1.0).abs() < 1e-9);
//! assert!(result.poisson_ratio.abs() < 1e-9);
//! ```

pub mod amg;
pub mod cg;
pub mod direct;
pub mod explicit;
mod model;
pub mod observe;
pub mod par;
pub mod periodic;
pub mod sequential;
pub mod sparse;
pub mod state;
mod tensile;

pub use amg::{Amg, AmgParams};
pub use cg::{CgParams, CgReport, Preconditioning};
pub use explicit::{
    Boundary, BrokenBond, CellControl, CheckpointProblem, CheckpointSink, Checkpointing,
    ContactParams, CoolingSchedule, Counters, Damping, Energies, Equilibrium, ExplicitParams,
    ExplicitSim, ExplicitTensileResult, ExplicitTensileTest, Failure, Motion, Par, RunReport,
    TimeStep,
};
pub use model::{BondedModel, InterfaceRule, face_layers, face_sets};
pub use observe::{Cadence, EventObserver, EventState, Moment, StepObserver};
pub use periodic::{
    FreeThermalResponse, IsotropicElasticity, PeriodicCooling, PeriodicModel, PeriodicResponse,
    PeriodicStiffness, PeriodicTest,
};
pub use sequential::{
    CoolingParams, CoolingResult, SequentialCheckpointing, SequentialStart, StrengthResult,
    cool_sequentially, cool_sequentially_from, cool_sequentially_with,
    tensile_strength_sequentially, tensile_strength_sequentially_observed, virial_stress,
};
pub use state::{StateProblem, record_cooling, record_explicit, save_state, sequential_start};
pub use tensile::{
    CrossSection, FaceSets, LinearSolver, TensileProtocol, TensileResult, TensileTest,
};

/// What makes a model's arrays not fit together ([`SolveError::InvalidModel`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelDefect {
    /// A periodic sample given where a box sample is built.
    #[error("the sample is periodic: build a PeriodicModel, which keeps the bonds' image shifts")]
    PeriodicSample,
    /// A box sample given where a periodic cell is built.
    #[error("the sample is not periodic (its container is not a periodic cell)")]
    NotPeriodic,
    /// An element of a phase that has no material.
    #[error("the sample has phase {phase} but only {materials} phase materials were given")]
    PhaseWithoutMaterial {
        /// The phase.
        phase: u32,
        /// Phase materials given.
        materials: usize,
    },
    /// Two per-item arrays of different lengths.
    #[error("{got} {what} for {expected} {per}")]
    Count {
        /// What was given (`radii`, `image shifts`, `bond flags`).
        what: &'static str,
        /// How many.
        got: usize,
        /// What they are one of each for (`positions`, `bonds`).
        per: &'static str,
        /// How many of those.
        expected: usize,
    },
    /// A bond whose ends are not two distinct elements of the model.
    #[error("bond {bond} joins elements {} and {} of a model with {elements} elements", ends[0], ends[1])]
    BondEnds {
        /// Bond index.
        bond: usize,
        /// Its ends.
        ends: [u32; 2],
        /// The model's element count.
        elements: usize,
    },
}

/// What was seen when an explicit run went unstable, and what the time step says of it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{seen}{}", match limit {
    Some(l) if time_step > l => format!("; the time step {time_step:e} s exceeds the stability limit {l:e} s of the stiffest bond"),
    Some(l) => format!("; likely cause: time step {time_step:e} s too large for the stiffest bond (bound {l:e} s; contacts or pre-stress stiffen the sample)"),
    None => String::new(),
})]
pub struct Instability {
    /// What was seen.
    pub seen: Symptom,
    /// The run's time step, s.
    pub time_step: f64,
    /// The stability limit of the stiffest bond, s, when the run knows it.
    pub limit: Option<f64>,
}

/// The sign of an explicit instability.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Symptom {
    /// A load that is NaN or infinite.
    #[error("non-finite load on element {element}")]
    NonFiniteLoad {
        /// The element.
        element: usize,
    },
    /// More mechanical energy than the run was given.
    #[error(
        "mechanical energy {mechanical:e} J exceeds {limit}× the energy supplied ({supplied:e} J)"
    )]
    EnergyGrowth {
        /// Kinetic plus elastic energy, J.
        mechanical: f64,
        /// Energy supplied by loads, heat and the initial state, J.
        supplied: f64,
        /// The growth factor allowed (`ExplicitParams::energy_growth_limit`).
        limit: f64,
    },
}

/// What can go wrong in a solve.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// Bonds too long to soften by their phase's fracture energy
    /// ([`BondedModel::set_fracture_energies`]).
    #[error(
        "phase {phase}: a fracture energy of {fracture_energy} J/m² cannot soften bonds {length} m long (elements of mean diameter {element_size} m): they would snap back; it needs at least {smallest} J/m², or smaller elements"
    )]
    SnapBack {
        /// The phase whose fracture energy is too small.
        phase: u8,
        /// Its fracture energy, J/m².
        fracture_energy: f64,
        /// The length of the bond that needs the most, m.
        length: f64,
        /// The sample's mean element diameter, m.
        element_size: f64,
        /// The smallest fracture energy that softens every bond of the phase, J/m².
        smallest: f64,
    },
    /// A checkpoint this simulation cannot go on from ([`ExplicitSim::restore`]).
    #[error("checkpoint: {0}")]
    Checkpoint(explicit::CheckpointProblem),
    /// A sample state that cannot be a model here ([`state`]).
    #[error("sample state: {0}")]
    State(StateProblem),
    /// The model's arrays do not fit together.
    #[error("invalid model: {0}")]
    InvalidModel(ModelDefect),
    /// A parameter outside its documented range.
    #[error("{name} = {value} is out of range: expected {expected}")]
    OutOfRange {
        /// The parameter, as its field is named (`ExplicitParams::mass_scaling`, …).
        name: &'static str,
        /// The value given.
        value: f64,
        /// The range it must be in.
        expected: &'static str,
    },
    /// Two inputs that must have one entry per item do not.
    #[error("{what}: {got} given for {expected}")]
    LengthMismatch {
        /// What was given (`densities`, `bond classes`, …).
        what: &'static str,
        /// How many there must be.
        expected: usize,
        /// How many were given.
        got: usize,
    },
    /// A per-element value outside its range.
    #[error("element {element}: {name} = {value} is out of range: expected {expected}")]
    ElementValueOutOfRange {
        /// Element index.
        element: usize,
        /// What the value is.
        name: &'static str,
        /// The value given.
        value: f64,
        /// The range it must be in.
        expected: &'static str,
    },
    /// An element index beyond the model.
    #[error("element {element} does not exist: the model has {elements} elements")]
    NoSuchElement {
        /// The index given.
        element: usize,
        /// The model's element count.
        elements: usize,
    },
    /// An element given to two boundary sets.
    #[error("element {element} is already in boundary set {set}")]
    ElementInTwoSets {
        /// Element index.
        element: usize,
        /// The set it is in.
        set: usize,
    },
    /// An operation that needs a periodic cell, asked of a box sample.
    #[error("{operation} needs a periodic sample")]
    NotPeriodic {
        /// What was asked.
        operation: &'static str,
    },
    /// An automatic time step asked of a sample without bonds.
    #[error("no bond to take an automatic time step from: give a fixed time step")]
    NoBondForTimeStep,
    /// A set of elements a test needs is empty.
    #[error("{what} is empty")]
    EmptySet {
        /// Which set.
        what: &'static str,
    },
    /// A bond could not be made.
    #[error("bond {bond}: {source}")]
    Bond {
        /// Bond index.
        bond: usize,
        /// The beam's error.
        source: dem_beam::BeamError,
    },
    /// No bond path joins the two loaded faces: the sample is broken through.
    #[error("no bonded path joins the two loaded faces: the sample carries no load")]
    NoLoadPath,
    /// An element's stiffness block is singular although the element was kept.
    #[error("element {element} has a singular stiffness block (no bonds and not held)")]
    SingularElement {
        /// Element index.
        element: usize,
    },
    /// The conjugate-gradient solve did not reach its tolerance.
    #[error(
        "conjugate gradients stopped after {iterations} iterations at relative residual {relative_residual:e}"
    )]
    NotConverged {
        /// Iterations done.
        iterations: usize,
        /// Relative residual reached.
        relative_residual: f64,
    },
    /// The system is not positive definite (an unconstrained mode remained).
    #[error(
        "the stiffness matrix is not positive definite on the free DOFs (iteration {iteration}): a rigid mode is not held"
    )]
    NotPositiveDefinite {
        /// Iteration at which it showed.
        iteration: usize,
    },
    /// The explicit integration became unstable (non-finite values or energy growth).
    #[error("explicit run unstable at step {step} (element {element:?}, bond {bond:?}): {cause}")]
    Unstable {
        /// Step at which it was detected.
        step: u64,
        /// The element where it showed, if known.
        element: Option<usize>,
        /// The bond involved (the offending one, or the stiffest at that element), if known.
        bond: Option<usize>,
        /// What was seen, and the likely cause.
        cause: Instability,
    },
    /// A sequentially linear cooling used its event budget with bonds still failing.
    #[error(
        "sequentially linear cooling stopped after {events} events at ΔT = {delta_t} K with bonds still failing: raise max_events or the window"
    )]
    EventBudgetUsed {
        /// Events solved.
        events: usize,
        /// Temperature change reached, K.
        delta_t: f64,
    },
    /// No element lies in one of the two slices of a mid-region strain measurement.
    #[error("no element in the strain slice at {at} of the length")]
    EmptyStrainSlice {
        /// Where the slice is, as a share of the length.
        at: f64,
    },
    /// The coarsest level of a multigrid hierarchy cannot be factorised.
    #[error("the coarsest multigrid level ({dofs} DOFs) is not positive definite (pivot {pivot})")]
    CoarsestLevelNotPositiveDefinite {
        /// DOFs of the level.
        dofs: usize,
        /// The pivot that was not positive.
        pivot: usize,
    },
    /// The sparse direct solver cannot hold the system (its indices or memory).
    #[error("the sparse Cholesky solver cannot {stage}: the system is too large for it")]
    DirectSolverTooLarge {
        /// What it could not do.
        stage: &'static str,
    },
    /// An explicit run did not reach equilibrium within its step budget.
    #[error(
        "no equilibrium after {steps} steps: kinetic energy ratio {kinetic_ratio:e}, unbalanced force ratio {force_ratio:e}"
    )]
    NoEquilibrium {
        /// Steps done.
        steps: u64,
        /// Kinetic energy ratio at the last check.
        kinetic_ratio: f64,
        /// Unbalanced force ratio at the last check.
        force_ratio: f64,
    },
    /// The caller's observer ([`observe`]) stopped the run; it holds the reason.
    #[error("the run was stopped by its observer after step or event {step}")]
    Stopped {
        /// Steps (explicit) or events (sequential) done.
        step: u64,
    },
}
