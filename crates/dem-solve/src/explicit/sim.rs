//! The explicit simulation: state, parameters, the step and its stages.

use std::time::Instant;

use dem_beam::{BLOCK, BeamBond, BlockLoads, BondArrays, ElementPose, FailureCriterion, KernelIsa};
use glam::{DMat3, DVec3};
use rayon::prelude::*;

use super::cell::{CellControl, CellState, double_dot, outer};
use super::contact::CellGrid;
use super::timestep::{self, CriticalStep};
use super::{DEFAULT_LOCAL_DAMPING, DEFAULT_PACKING_FRACTION, DEFAULT_TIME_STEP_SAFETY};
use crate::SolveError;
use crate::model::BondedModel;
use crate::periodic::PeriodicModel;

/// Elements per parallel work unit (fixed: the partial sums do not depend on threads).
const ELEMENT_CHUNK: usize = 512;
/// Bonds (or contacts) per parallel work unit; whole kernel blocks.
const BOND_CHUNK: usize = 1024;
const _: () = assert!(BOND_CHUNK.is_multiple_of(BLOCK));

/// How the time step is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TimeStep {
    /// `safety · 2/ω_max` with ω_max from [`super::critical_time_step`].
    Auto {
        /// Fraction of the stability limit, in (0, 1).
        safety: f64,
    },
    /// A user time step, s (not checked against the stability limit).
    Fixed(f64),
}

impl Default for TimeStep {
    fn default() -> Self {
        TimeStep::Auto {
            safety: DEFAULT_TIME_STEP_SAFETY,
        }
    }
}

/// Damping for quasi-static runs (applied to free DOFs only, translations and rotations).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Damping {
    /// No damping: the energy is conserved.
    None,
    /// Cundall's local non-viscous damping, F_d,k = −α |F_k| sign(v_k) per component.
    Local {
        /// α in [0, 1).
        alpha: f64,
    },
    /// Mass-proportional viscous damping, F_d = −c m v and T_d = −c I ω.
    Viscous {
        /// c, 1/s.
        coefficient: f64,
    },
    /// Both: local damping, plus a weak viscous part that also stops what local damping
    /// cannot (fragments flying or spinning free, on which no force acts).
    Combined {
        /// Local α.
        alpha: f64,
        /// Viscous c, 1/s.
        coefficient: f64,
    },
}

impl Default for Damping {
    fn default() -> Self {
        Damping::Local {
            alpha: DEFAULT_LOCAL_DAMPING,
        }
    }
}

/// Whether bonds can break.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Failure {
    /// No failure test ("numerically frozen" sample).
    Frozen,
    /// Brittle failure: a bond whose [`BeamBond::failure_ratio`] exceeds 1 is removed.
    Brittle {
        /// Which stress is compared with the strength.
        criterion: FailureCriterion,
        /// At most this many bonds per step (those with the largest ratios); `None`: all.
        max_per_step: Option<usize>,
    },
}

impl Default for Failure {
    fn default() -> Self {
        Failure::Brittle {
            criterion: FailureCriterion::MaxNormalStress,
            max_per_step: None,
        }
    }
}

/// Post-failure contact settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactParams {
    /// Multiplies the default contact stiffness (see the module documentation).
    pub stiffness_scale: f64,
    /// Search margin as a fraction of the smallest radius: pairs closer than
    /// R_i + R_j + margin are listed, and the list is rebuilt once an element has moved
    /// half the margin.
    pub margin: f64,
}

impl Default for ContactParams {
    fn default() -> Self {
        Self {
            stiffness_scale: 1.0,
            margin: 0.2,
        }
    }
}

/// Solver settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExplicitParams {
    /// Time step choice.
    pub time_step: TimeStep,
    /// Mass (and inertia) scaling factor s ≥ 1 for quasi-static runs; 1 for dynamics.
    pub mass_scaling: f64,
    /// Damping.
    pub damping: Damping,
    /// Failure.
    pub failure: Failure,
    /// Contacts after failure.
    pub contact: ContactParams,
    /// Packing fraction φ in the Love–Weber element volume V_i = 4/3 π R³ / φ.
    pub packing_fraction: f64,
    /// Steps between equilibrium and energy-growth checks.
    pub check_interval: u64,
    /// The run stops with [`SolveError::Unstable`] when the mechanical energy exceeds this
    /// many times the energy supplied (initial + |external work| + |thermal work|).
    pub energy_growth_limit: f64,
}

impl Default for ExplicitParams {
    fn default() -> Self {
        Self {
            time_step: TimeStep::default(),
            mass_scaling: 1.0,
            damping: Damping::default(),
            failure: Failure::default(),
            contact: ContactParams::default(),
            packing_fraction: DEFAULT_PACKING_FRACTION,
            check_interval: 50,
            energy_growth_limit: 2.0,
        }
    }
}

/// A uniform temperature history: linear from `start` to `end` at `rate` (K/s, magnitude),
/// then held. Temperatures in K or °C alike; the bonds see ΔT = T − `reference` (the
/// stress-free temperature).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoolingSchedule {
    /// Temperature at the time the schedule is attached.
    pub start: f64,
    /// Final temperature.
    pub end: f64,
    /// Rate of change, K/s (> 0; the sign comes from start → end).
    pub rate: f64,
    /// Stress-free reference temperature.
    pub reference: f64,
}

impl CoolingSchedule {
    /// Temperature `elapsed` seconds after the start.
    pub fn temperature(&self, elapsed: f64) -> f64 {
        let span = self.end - self.start;
        let reached = self.rate * elapsed.max(0.0);
        if reached >= span.abs() {
            self.end
        } else {
            self.start + span.signum() * reached
        }
    }

    /// Time from start to end, s.
    pub fn duration(&self) -> f64 {
        (self.end - self.start).abs() / self.rate
    }

    /// ΔT relative to the reference, `elapsed` seconds after the start.
    pub fn delta_t(&self, elapsed: f64) -> f64 {
        self.temperature(elapsed) - self.reference
    }
}

/// A prescribed motion of the selected DOFs of a boundary set, relative to the poses at the
/// time it is attached. DOFs 0..3: translations (m), 3..6: rotations about the element centre
/// (world-frame rotation vector components, rad).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Motion {
    /// Constant velocity (m/s, rad/s).
    Velocity([f64; 6]),
    /// Displacement reaching `target` along a smooth ramp u = target·(1 − cos πτ/T)/2 over
    /// `ramp_time` T (s), then held; T = 0 applies it at once.
    Displacement {
        /// Final displacement (m, rad).
        target: [f64; 6],
        /// Ramp duration, s.
        ramp_time: f64,
    },
}

impl Motion {
    /// (u, u̇, ü) at `tau` seconds after attachment.
    fn eval(&self, tau: f64) -> [[f64; 6]; 3] {
        match *self {
            Motion::Velocity(v) => [v.map(|x| x * tau), v, [0.0; 6]],
            Motion::Displacement { target, ramp_time } => {
                if tau >= ramp_time || ramp_time <= 0.0 {
                    [target, [0.0; 6], [0.0; 6]]
                } else {
                    let w = std::f64::consts::PI / ramp_time;
                    let (s, c) = (w * tau).sin_cos();
                    [
                        target.map(|x| x * 0.5 * (1.0 - c)),
                        target.map(|x| x * 0.5 * w * s),
                        target.map(|x| x * 0.5 * w * w * c),
                    ]
                }
            }
        }
    }
}

/// A boundary set whose selected DOFs follow a prescribed motion; the other DOFs are free.
#[derive(Clone, Debug, PartialEq)]
pub struct Boundary {
    /// Element indices.
    pub elements: Vec<u32>,
    /// Which DOFs are prescribed (translations x, y, z, rotations x, y, z).
    pub dofs: [bool; 6],
    /// Their motion.
    pub motion: Motion,
}

impl Boundary {
    /// All six DOFs held fixed.
    pub fn fixed(elements: Vec<u32>) -> Self {
        Self {
            elements,
            dofs: [true; 6],
            motion: Motion::Velocity([0.0; 6]),
        }
    }
}

/// When a run has reached equilibrium.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Equilibrium {
    /// Kinetic energy over the largest elastic energy seen in the run.
    pub kinetic_ratio: f64,
    /// Unbalanced force over internal force (see [`RunReport::force_ratio`]).
    pub force_ratio: f64,
    /// Steps after which the run gives up with [`SolveError::NoEquilibrium`].
    pub max_steps: u64,
}

impl Default for Equilibrium {
    fn default() -> Self {
        Self {
            kinetic_ratio: 1e-10,
            force_ratio: 1e-6,
            max_steps: 1_000_000,
        }
    }
}

/// What a run did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunReport {
    /// Steps done in this run.
    pub steps: u64,
    /// Simulated time at the end, s.
    pub time: f64,
    /// Kinetic energy over the largest elastic energy seen (last check).
    pub kinetic_ratio: f64,
    /// √Σ_free(|F_i|² + |T_i|²/R_i²) of the unbalanced loads over the same norm of the
    /// internal loads (incident bond and contact forces), the latter at its largest over the
    /// run, and never below the loads of every bond strained by 1e-8 (a stress-free state
    /// reaches equilibrium instead of comparing round-off with round-off) (last check).
    pub force_ratio: f64,
    /// Bonds broken during the run.
    pub broken: usize,
    /// Wall time, s.
    pub wall_seconds: f64,
    /// Live bond loads computed per wall second.
    pub bond_updates_per_second: f64,
}

/// Energy account, J.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Energies {
    /// Translational kinetic energy.
    pub kinetic_translational: f64,
    /// Rotational kinetic energy.
    pub kinetic_rotational: f64,
    /// Elastic energy of the live bonds.
    pub bonds: f64,
    /// Elastic energy of the contacts.
    pub contacts: f64,
    /// Dissipated by damping.
    pub dissipated: f64,
    /// Released by breakage (bond energies when removed).
    pub released: f64,
    /// Work of the prescribed DOFs.
    pub external_work: f64,
    /// Work of the temperature change on the bonds.
    pub thermal_work: f64,
    /// Mechanical energy at the start of the account.
    pub initial: f64,
}

impl Energies {
    /// Kinetic + elastic.
    pub fn mechanical(&self) -> f64 {
        self.kinetic_translational + self.kinetic_rotational + self.bonds + self.contacts
    }

    /// (E_k + U + D + B) − (E_0 + W_ext + W_th), J.
    pub fn balance_error(&self) -> f64 {
        self.mechanical() + self.dissipated + self.released
            - (self.initial + self.external_work + self.thermal_work)
    }

    /// The balance error over the largest term of the account.
    pub fn relative_balance_error(&self) -> f64 {
        let scale = [
            self.mechanical(),
            self.dissipated,
            self.released,
            self.initial,
            self.external_work.abs(),
            self.thermal_work.abs(),
        ]
        .into_iter()
        .fold(0.0, f64::max);
        if scale > 0.0 {
            self.balance_error().abs() / scale
        } else {
            0.0
        }
    }
}

/// One broken bond.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BrokenBond {
    /// Bond index.
    pub bond: u32,
    /// Step at which it broke.
    pub step: u64,
    /// Time, s.
    pub time: f64,
    /// Temperature change from the reference, K.
    pub delta_t: f64,
    /// Applied strain from the strain gauge, if one is set.
    pub strain: Option<f64>,
    /// Failure ratio when it broke (> 1; 1 for bonds removed by hand).
    pub ratio: f64,
    /// Its elastic energy, J (counted as released).
    pub energy: f64,
}

/// A bond's loads: force on element 2 (element 1 gets −f2) and the torque on each end,
/// indexed by side so that the gather picks one without a branch.
#[derive(Clone, Copy, Debug, Default)]
struct BondSlot {
    f2: DVec3,
    t: [DVec3; 2],
}

/// The sign of a bond's f2 on the element at `side` of it.
const SIDE_SIGN: [f64; 2] = [-1.0, 1.0];

#[derive(Clone, Copy, Debug, Default)]
struct Partial {
    dissipated: f64,
    unbalanced: f64,
    internal: f64,
    moved: f64,
    bad: Option<u32>,
}

#[derive(Clone, Debug)]
struct SetState {
    boundary: Boundary,
    mask: u8,
    t0: f64,
    /// (u, u̇, ü) at the last evaluated time.
    now: [[f64; 6]; 3],
    /// Mean rate over the current step, (u(t_new) − u(t_old))/dt.
    half_rate: [f64; 6],
    /// The next step's u(t_new) and mean rate, for a bond pass that runs its kick and
    /// drift ([`Stages::carry`]).
    ahead: [[f64; 6]; 2],
    reaction: [f64; 6],
    prev_u: [f64; 6],
    prev_reaction: [f64; 6],
}

#[derive(Clone, Copy, Debug, Default)]
struct ContactPair {
    ends: [u32; 2],
    stiffness: f64,
    /// Rest distance at ΔT = 0; at ΔT it is `rest + expansion·ΔT`.
    rest: f64,
    /// d(rest)/dΔT: the rest distance grows and shrinks with the two elements, as their
    /// bonds' free lengths do (m/K).
    expansion: f64,
    /// In a periodic cell, the reference offset k∘L₀ of the image of `ends[1]` in contact
    /// (world offset F·(k∘L₀)); zero in a box.
    image: DVec3,
}

/// Which stages the next force evaluation needs.
#[derive(Clone, Copy)]
struct Stages {
    measure: bool,
    kick: bool,
    /// Whether the step may end with the next step's first half kick and drift, run as
    /// each element is complete ([`ExplicitSim::scatter_bonds`]): for a step that a run loop
    /// knows another step follows (not measured, in a box). The same operations in the same
    /// order as [`ExplicitSim::kick_drift`] at the next step, which then skips them: the
    /// same bits.
    carry: bool,
}

/// What [`ExplicitSim::assemble`] builds a simulation from: a box model's arrays, or a
/// periodic one's with its cell and image shifts.
struct Parts<'a> {
    positions: &'a [DVec3],
    radii: &'a [f64],
    ends: &'a [[u32; 2]],
    beams: &'a [BeamBond],
    cell: Option<(dem_domain::PeriodicCell, &'a [dem_domain::ImageShift])>,
}

/// An explicit simulation of a bonded sample.
///
/// Element state is stored struct-of-arrays (poses, velocities, spins, loads, inverse masses
/// and inertias); bonds keep their [`BeamBond`], the force-law data the block kernel streams
/// ([`BondArrays`]), a live flag and a load slot; each element gathers its bonds' slots in a
/// fixed (CSR incidence) order.
#[derive(Debug)]
pub struct ExplicitSim {
    params: ExplicitParams,
    dt: f64,
    critical: Option<CriticalStep>,
    bond_rows: Vec<[f64; 6]>,
    time_step_reductions: usize,
    rebase_pending: bool,
    // Elements.
    radii: Vec<f64>,
    reference: Vec<DVec3>,
    mass: Vec<f64>,
    inertia: Vec<f64>,
    inv_mass: Vec<f64>,
    inv_inertia: Vec<f64>,
    poses: Vec<ElementPose>,
    velocity: Vec<DVec3>,
    spin: Vec<DVec3>,
    force: Vec<DVec3>,
    torque: Vec<DVec3>,
    internal_force: Vec<DVec3>,
    internal_torque: Vec<DVec3>,
    /// The next state a sweeping bond pass writes ([`ExplicitSim::scatter_bonds`]), swapped
    /// in when it completes (so that a step it cannot finish starts over from the old one).
    poses_next: Vec<ElementPose>,
    vel_next: Vec<DVec3>,
    spin_next: Vec<DVec3>,
    /// Per block of bonds, how many elements (from the first) have all their bonds in it
    /// or before it: complete once a bond pass has gone past it.
    complete_after: Vec<u32>,
    mask: Vec<u8>,
    set_of: Vec<u32>,
    anchor: Vec<DVec3>,
    partials: Vec<Partial>,
    /// The periodic cell, if the sample is one.
    cell: Option<Box<CellState>>,
    // Bonds, in the order the bond pass runs them (see `assemble`).
    bond_ends: Vec<[u32; 2]>,
    beams: Vec<BeamBond>,
    arrays: BondArrays,
    bond_alive: Vec<bool>,
    /// The same flags, and the ends, by the model's bond index.
    alive: Vec<bool>,
    ends: Vec<[u32; 2]>,
    /// The model's index of each bond here, and the reverse.
    bond_of: Vec<u32>,
    position_of: Vec<u32>,
    slots: Vec<BondSlot>,
    /// Whether `slots` hold the loads of the current state; not after a serial bond pass,
    /// which adds the loads straight into the elements' sums.
    slots_current: bool,
    /// Whether `internal_force`, `internal_torque` (and, on a measured step,
    /// `bond_internal`) hold the bond sums of the last bond pass, for the gather to start
    /// from.
    scattered: bool,
    /// Per element: Σ |f|² + |t|²/R² over its bonds, on a measured step of a serial pass.
    bond_internal: Vec<f64>,
    /// Per bond chunk: the thermal sum Σ N κ, the largest failure ratio and (on a measured
    /// step) the elastic energy of its live bonds.
    bond_partials: Vec<[f64; 3]>,
    /// The bonds' elastic energy the last bond pass of a measured step summed, for the
    /// energy check that follows it (taken by it; `None` when bonds broke since).
    pass_bond_energy: Option<f64>,
    /// Per bond chunk, Σ F₁ ⊗ d of its live bonds: filled in a periodic cell only.
    bond_virial: Vec<DMat3>,
    /// Per contact chunk, the same for the contacts.
    contact_virial: Vec<DMat3>,
    /// Per contact chunk, the contacts' thermal sum (see `contact_pass`).
    contact_thermal: Vec<f64>,
    kappa: Vec<f64>,
    inc_start: Vec<u32>,
    incidence: Vec<u32>,
    live_bonds: usize,
    mean_kn: Vec<f64>,
    /// Per element, the CTE of its bonds' segments on its side (1/K): what its contacts'
    /// rest distances expand with.
    element_expansion: Vec<f64>,
    // Contacts.
    contacts_on: bool,
    contact_refresh: bool,
    grid: CellGrid,
    contacts: Vec<ContactPair>,
    contact_spare: Vec<ContactPair>,
    contact_force: Vec<DVec3>,
    cinc_start: Vec<u32>,
    cinc: Vec<u32>,
    refresh_pos: Vec<DVec3>,
    // Loads.
    sets: Vec<SetState>,
    schedule: Option<(CoolingSchedule, f64)>,
    delta_t: f64,
    thermal_sum: f64,
    gauge: Option<(usize, Vec<u32>, Vec<u32>, f64)>,
    // Time and accounts.
    step: u64,
    time: f64,
    energy: Energies,
    peak_elastic: f64,
    peak_internal: f64,
    energy_floor: f64,
    /// The least Σ |f|² + |t|²/R² the unbalanced-force ratio divides by (N²).
    internal_floor: f64,
    stale: bool,
    broken: Vec<BrokenBond>,
    break_buf: Vec<(f64, u32)>,
    scratch: Vec<f64>,
    scratch_pairs: Vec<[f64; 2]>,
    last_ratios: (f64, f64),
    /// Whether the last step ran the next one's kick and drift ([`Stages::carry`]): only
    /// between two steps of one run loop.
    carried: bool,
}

impl ExplicitSim {
    /// A simulation of `model` at rest in its reference state at ΔT = 0, with per-element
    /// densities `density` (kg/m³).
    pub fn new(
        model: &BondedModel,
        density: &[f64],
        params: ExplicitParams,
    ) -> Result<Self, SolveError> {
        Self::assemble(
            Parts {
                positions: &model.positions,
                radii: &model.radii,
                ends: &model.ends,
                beams: &model.beams,
                cell: None,
            },
            density,
            params,
        )
    }

    /// A simulation of the periodic cell `model` at rest in its reference state at ΔT = 0
    /// (macro strain zero), with per-element densities `density` (kg/m³). The cell is free
    /// ([`CellControl::FreeStress`] with the default gain) until
    /// [`ExplicitSim::set_cell_control`] says otherwise; the kinematics and the servo are in
    /// the module documentation ("Periodic cells").
    ///
    /// # Errors
    /// As [`ExplicitSim::new`].
    pub fn periodic(
        model: &PeriodicModel,
        density: &[f64],
        params: ExplicitParams,
    ) -> Result<Self, SolveError> {
        Self::assemble(
            Parts {
                positions: &model.positions,
                radii: &model.radii,
                ends: &model.ends,
                beams: &model.beams,
                cell: Some((model.cell, &model.shifts)),
            },
            density,
            params,
        )
    }

    fn assemble(
        model: Parts<'_>,
        density: &[f64],
        params: ExplicitParams,
    ) -> Result<Self, SolveError> {
        let n = model.positions.len();
        if density.len() != n {
            return Err(SolveError::InvalidSetup(format!(
                "{} densities for {n} elements",
                density.len()
            )));
        }
        if let Some((e, rho)) = density
            .iter()
            .enumerate()
            .find(|(_, r)| !(r.is_finite() && **r > 0.0))
        {
            return Err(SolveError::InvalidSetup(format!(
                "element {e} has density {rho}: expected a finite value > 0 kg/m³"
            )));
        }
        if !(params.mass_scaling.is_finite() && params.mass_scaling > 0.0) {
            return Err(SolveError::InvalidSetup(format!(
                "mass scaling {} must be finite and > 0",
                params.mass_scaling
            )));
        }
        if !(params.packing_fraction > 0.0 && params.packing_fraction <= 1.0) {
            return Err(SolveError::InvalidSetup(format!(
                "packing fraction {} must be in (0, 1]",
                params.packing_fraction
            )));
        }
        let mass: Vec<f64> = (0..n)
            .map(|i| {
                params.mass_scaling * density[i] * 4.0 / 3.0
                    * std::f64::consts::PI
                    * model.radii[i].powi(3)
            })
            .collect();
        let inertia: Vec<f64> = (0..n)
            .map(|i| 0.4 * mass[i] * model.radii[i] * model.radii[i])
            .collect();
        let poses: Vec<ElementPose> = model
            .positions
            .iter()
            .map(|&p| ElementPose::at(p))
            .collect();
        let nb = model.ends.len();
        let model_ends = model.ends.to_vec();
        // The public API speaks the model's bond indices (`bond_of`, `position_of`).
        let bond_of = bond_pass_order(model.ends);
        let mut position_of = vec![0u32; nb];
        for (k, &b) in bond_of.iter().enumerate() {
            position_of[b as usize] = k as u32;
        }
        let ends: Vec<[u32; 2]> = bond_of.iter().map(|&b| model.ends[b as usize]).collect();
        let beams: Vec<BeamBond> = bond_of.iter().map(|&b| model.beams[b as usize]).collect();
        let shifts: Vec<dem_domain::ImageShift> = match model.cell {
            Some((_, shifts)) => bond_of.iter().map(|&b| shifts[b as usize]).collect(),
            None => Vec::new(),
        };
        let model = Parts {
            ends: &ends,
            beams: &beams,
            cell: model.cell.map(|(cell, _)| (cell, &shifts[..])),
            ..model
        };
        // Bonds that cross a face, with their reference offset s_b∘L₀ (the world offset of
        // their second end while the cell is undeformed).
        let crossing: Vec<(u32, DVec3)> = match model.cell {
            Some((cell, shifts)) => shifts
                .iter()
                .enumerate()
                .filter(|(_, s)| **s != [0; 3])
                .map(|(b, &s)| (b as u32, cell.offset(s)))
                .collect(),
            None => vec![],
        };
        let mut arrays = BondArrays::new(model.beams, model.ends);
        if model.cell.is_some() {
            arrays.set_image_offsets(crossing.iter().map(|&(b, o)| (b as usize, o)));
        }
        let pair = |b: usize| pair_poses(&poses, &arrays, model.ends, b);
        // CSR incidence, bond order within each element.
        let mut inc_start = vec![0u32; n + 1];
        for &[i, j] in model.ends {
            inc_start[i as usize + 1] += 1;
            inc_start[j as usize + 1] += 1;
        }
        for e in 0..n {
            inc_start[e + 1] += inc_start[e];
        }
        let mut fill = inc_start.clone();
        let mut incidence = vec![0u32; 2 * nb];
        for (b, &[i, j]) in model.ends.iter().enumerate() {
            for (side, e) in [i, j].into_iter().enumerate() {
                incidence[fill[e as usize] as usize] = ((b as u32) << 1) | side as u32;
                fill[e as usize] += 1;
            }
        }
        let global_kn = if nb > 0 {
            model.beams.iter().map(|b| b.axial_stiffness).sum::<f64>() / nb as f64
        } else {
            0.0
        };
        let mean_kn = (0..n)
            .map(|e| {
                let row = &incidence[inc_start[e] as usize..inc_start[e + 1] as usize];
                if row.is_empty() {
                    global_kn
                } else {
                    row.iter()
                        .map(|&c| model.beams[(c >> 1) as usize].axial_stiffness)
                        .sum::<f64>()
                        / row.len() as f64
                }
            })
            .collect();
        let element_expansion = {
            let mut sum = vec![0.0f64; n];
            let mut count = vec![0u32; n];
            for (beam, ends) in model.beams.iter().zip(model.ends) {
                for k in 0..2 {
                    sum[ends[k] as usize] += beam.thermal_expansion[k];
                    count[ends[k] as usize] += 1;
                }
            }
            sum.iter()
                .zip(&count)
                .map(|(s, &c)| if c > 0 { s / f64::from(c) } else { 0.0 })
                .collect()
        };
        let bond_rows =
            timestep::gershgorin_rows(n, pair, &mass, &inertia, model.ends, model.beams, None, 0.0);
        let critical = (!model.ends.is_empty()).then(|| timestep::bound_from_rows(&bond_rows));
        let dt = match params.time_step {
            TimeStep::Fixed(dt) => {
                if !(dt.is_finite() && dt > 0.0) {
                    return Err(SolveError::InvalidSetup(format!(
                        "time step {dt} must be finite and > 0"
                    )));
                }
                dt
            }
            TimeStep::Auto { safety } => {
                if !(safety > 0.0 && safety < 1.0) {
                    return Err(SolveError::InvalidSetup(format!(
                        "time step safety {safety} must be in (0, 1)"
                    )));
                }
                match critical {
                    Some(c) => safety * c.limit,
                    None => {
                        return Err(SolveError::InvalidSetup(
                            "no bond to take an automatic time step from; give TimeStep::Fixed"
                                .into(),
                        ));
                    }
                }
            }
        };
        let energy_floor = 1e-20
            * model
                .beams
                .iter()
                .map(|b| 0.5 * b.axial_stiffness * b.reference_length().powi(2))
                .sum::<f64>()
                .max(f64::MIN_POSITIVE);
        // Bond forces below a strain of 1e-8 (k L · 1e-8 at each end) are round-off (positions
        // carry ~1e-16 of the sample size, a chord ~1e-14 of its length): the
        // unbalanced-force ratio of a stress-free state compares with them, not with zero.
        let internal_floor = 2e-16
            * model
                .beams
                .iter()
                .map(|b| (b.axial_stiffness * b.reference_length()).powi(2))
                .sum::<f64>()
                .max(f64::MIN_POSITIVE);
        let cell = model.cell.map(|(cell, _)| {
            // The affine network's modulus and expansion (the `cell` module doc).
            let (mut modulus, mut weighted, mut weights) = (0.0, 0.0, 0.0);
            for (b, beam) in model.beams.iter().enumerate() {
                let [i, j] = model.ends[b];
                let d = model.positions[j as usize] + arrays.image_offset(b)
                    - model.positions[i as usize];
                let w = beam.axial_stiffness * d.length_squared();
                let [l1, l2] = beam.segment_lengths;
                let [a1, a2] = beam.thermal_expansion;
                modulus += w / 5.0;
                weighted += w * (l1 * a1 + l2 * a2) / (l1 + l2);
                weights += w;
            }
            Box::new(CellState {
                cell,
                map: DMat3::IDENTITY,
                crossing,
                control: CellControl::default(),
                stress: DMat3::ZERO,
                modulus: (modulus / cell.volume()).max(f64::MIN_POSITIVE),
                expansion: if weights > 0.0 {
                    weighted / weights
                } else {
                    0.0
                },
            })
        });
        let mut sim = Self {
            params,
            dt,
            critical,
            bond_rows,
            time_step_reductions: 0,
            rebase_pending: false,
            radii: model.radii.to_vec(),
            reference: model.positions.to_vec(),
            inv_mass: mass.iter().map(|m| 1.0 / m).collect(),
            inv_inertia: inertia.iter().map(|m| 1.0 / m).collect(),
            mass,
            inertia,
            poses,
            velocity: vec![DVec3::ZERO; n],
            spin: vec![DVec3::ZERO; n],
            force: vec![DVec3::ZERO; n],
            torque: vec![DVec3::ZERO; n],
            internal_force: vec![DVec3::ZERO; n],
            internal_torque: vec![DVec3::ZERO; n],
            poses_next: vec![ElementPose::at(DVec3::ZERO); n],
            vel_next: vec![DVec3::ZERO; n],
            spin_next: vec![DVec3::ZERO; n],
            complete_after: complete_after(n, model.ends),
            mask: vec![0; n],
            set_of: vec![u32::MAX; n],
            anchor: vec![DVec3::ZERO; n],
            partials: vec![Partial::default(); n.div_ceil(ELEMENT_CHUNK)],
            cell,
            bond_ends: model.ends.to_vec(),
            beams: model.beams.to_vec(),
            arrays,
            bond_alive: vec![true; nb],
            alive: vec![true; nb],
            ends: model_ends,
            bond_of,
            position_of,
            slots: vec![BondSlot::default(); nb],
            slots_current: false,
            scattered: false,
            bond_internal: vec![0.0; n],
            bond_partials: vec![[0.0; 3]; nb.div_ceil(BOND_CHUNK)],
            pass_bond_energy: None,
            bond_virial: vec![DMat3::ZERO; nb.div_ceil(BOND_CHUNK)],
            contact_virial: Vec::new(),
            contact_thermal: Vec::new(),
            kappa: model
                .beams
                .iter()
                .map(|b| b.free_length_per_kelvin())
                .collect(),
            inc_start,
            incidence,
            live_bonds: nb,
            mean_kn,
            element_expansion,
            contacts_on: false,
            contact_refresh: false,
            grid: CellGrid::default(),
            contacts: Vec::new(),
            contact_spare: Vec::new(),
            contact_force: Vec::new(),
            cinc_start: vec![0; n + 1],
            cinc: Vec::new(),
            refresh_pos: Vec::new(),
            sets: Vec::new(),
            schedule: None,
            delta_t: 0.0,
            thermal_sum: 0.0,
            gauge: None,
            step: 0,
            time: 0.0,
            energy: Energies {
                kinetic_translational: 0.0,
                kinetic_rotational: 0.0,
                bonds: 0.0,
                contacts: 0.0,
                dissipated: 0.0,
                released: 0.0,
                external_work: 0.0,
                thermal_work: 0.0,
                initial: 0.0,
            },
            peak_elastic: 0.0,
            peak_internal: 0.0,
            energy_floor,
            internal_floor,
            stale: true,
            broken: Vec::new(),
            break_buf: Vec::new(),
            scratch: Vec::new(),
            scratch_pairs: Vec::new(),
            last_ratios: (f64::INFINITY, f64::INFINITY),
            carried: false,
        };
        sim.rebase_energy();
        Ok(sim)
    }

    // ----------------------------------------------------------------------------------
    // Accessors.

    /// The macro strain E = F − I of a periodic cell (`None` for a box).
    pub fn cell_strain(&self) -> Option<DMat3> {
        self.cell.as_ref().map(|c| c.strain())
    }

    /// The macro (virial) stress of a periodic cell, symmetrised, Pa, tension positive, at
    /// the current state (`None` for a box).
    pub fn macro_stress(&mut self) -> Option<DMat3> {
        self.ensure_forces();
        self.cell.as_ref().map(|c| c.symmetric_stress())
    }

    /// The cell servo's feed-forward expansion coefficient ᾱ, 1/K, and its modulus M, Pa
    /// (module documentation, "Periodic cells"; `None` for a box).
    pub fn cell_servo(&self) -> Option<(f64, f64)> {
        self.cell.as_ref().map(|c| (c.expansion, c.modulus))
    }

    /// Sets how a periodic cell deforms from now on.
    ///
    /// # Errors
    /// [`SolveError::InvalidSetup`] for a box, or a gain outside (0, 1].
    pub fn set_cell_control(&mut self, control: CellControl) -> Result<(), SolveError> {
        let Some(cell) = self.cell.as_mut() else {
            return Err(SolveError::InvalidSetup(
                "a cell control needs a periodic sample (ExplicitSim::periodic)".into(),
            ));
        };
        if let CellControl::FreeStress { gain } = control
            && !(gain > 0.0 && gain <= 1.0)
        {
            return Err(SolveError::InvalidSetup(format!(
                "cell servo gain {gain} must be in (0, 1]"
            )));
        }
        cell.control = control;
        Ok(())
    }

    /// The time step, s.
    pub fn time_step(&self) -> f64 {
        self.dt
    }

    /// The Gershgorin bound the automatic step came from (`None` without bonds).
    pub fn critical_step(&self) -> Option<CriticalStep> {
        self.critical
    }

    /// Steps done.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Current temperature change from the reference, K.
    pub fn delta_t(&self) -> f64 {
        self.delta_t
    }

    /// Element poses.
    pub fn poses(&self) -> &[ElementPose] {
        &self.poses
    }

    /// Element velocities, m/s.
    pub fn velocities(&self) -> &[DVec3] {
        &self.velocity
    }

    /// Element spins, rad/s.
    pub fn spins(&self) -> &[DVec3] {
        &self.spin
    }

    /// Displacement of each element from the reference, m.
    pub fn displacements(&self) -> Vec<DVec3> {
        self.poses
            .iter()
            .zip(&self.reference)
            .map(|(p, r)| p.position - *r)
            .collect()
    }

    /// Element masses, kg (mass scaling included).
    pub fn masses(&self) -> &[f64] {
        &self.mass
    }

    /// Whether each bond is still live, by the model's bond index.
    pub fn alive(&self) -> &[bool] {
        &self.alive
    }

    /// Number of live bonds.
    pub fn live_bonds(&self) -> usize {
        self.live_bonds
    }

    /// Broken bonds in the order they broke.
    pub fn broken_bonds(&self) -> &[BrokenBond] {
        &self.broken
    }

    /// Broken-bond counts by class, from a per-bond class array (0 matrix, 1 inclusion,
    /// 2 interface; other values are not counted).
    pub fn broken_by_class(&self, class: &[u8]) -> Result<[usize; 3], SolveError> {
        if class.len() != self.bond_ends.len() {
            return Err(SolveError::InvalidSetup(format!(
                "{} bond classes for {} bonds",
                class.len(),
                self.bond_ends.len()
            )));
        }
        let mut counts = [0; 3];
        for b in &self.broken {
            if let Some(c) = counts.get_mut(class[b.bond as usize] as usize) {
                *c += 1;
            }
        }
        Ok(counts)
    }

    /// The two elements of each bond, by the model's bond index.
    pub fn ends(&self) -> &[[u32; 2]] {
        &self.ends
    }

    /// The current failure mode.
    pub fn failure(&self) -> Failure {
        self.params.failure
    }

    /// The parameters in use.
    pub fn params(&self) -> &ExplicitParams {
        &self.params
    }

    /// The bounding box of the spheres (centres ± radii) in the current state.
    pub fn sphere_bounding_box(&self) -> (DVec3, DVec3) {
        self.poses.iter().zip(&self.radii).fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), (p, r)| (lo.min(p.position - *r), hi.max(p.position + *r)),
        )
    }

    /// Connected components of the live-bond graph: an id per element (numbered by smallest
    /// element) and the number of components.
    pub fn live_components(&self) -> (Vec<u32>, usize) {
        crate::model::bond_components(self.poses.len(), &self.bond_ends, Some(&self.bond_alive))
    }

    /// Number of contact pairs currently listed.
    pub fn contact_pairs(&self) -> usize {
        self.contacts.len()
    }

    /// The reaction (force the constraint supplies: three force components, N, three torque
    /// components, N·m) on the prescribed DOFs of boundary set `set`; zero on free DOFs.
    pub fn reaction(&self, set: usize) -> [f64; 6] {
        self.sets[set].reaction
    }

    /// The sum of the internal (bond + contact) forces and torques on `elements`, N and N·m.
    pub fn internal_load(&mut self, elements: &[u32]) -> (DVec3, DVec3) {
        self.ensure_forces();
        elements
            .iter()
            .fold((DVec3::ZERO, DVec3::ZERO), |(f, t), &e| {
                (
                    f + self.internal_force[e as usize],
                    t + self.internal_torque[e as usize],
                )
            })
    }

    /// The current energy account (elastic energies recomputed now).
    pub fn energies(&mut self) -> Energies {
        self.ensure_forces();
        if self.rebase_pending {
            self.rebase_energy();
        }
        self.measure_energy();
        self.energy
    }

    /// Mean position of `set` along `axis`, m.
    pub fn mean_position(&self, set: &[u32], axis: usize) -> f64 {
        set.iter()
            .map(|&e| self.poses[e as usize].position[axis])
            .sum::<f64>()
            / set.len() as f64
    }

    // ----------------------------------------------------------------------------------
    // Set-up.

    /// Sets the velocity and spin of element `e` (the energy account is rebased before the next step).
    pub fn set_velocity(&mut self, e: usize, velocity: DVec3, spin: DVec3) {
        self.velocity[e] = velocity;
        self.spin[e] = spin;
        self.rebase_pending = true;
    }

    /// Moves element `e` to `pose` (the energy account is rebased before the next step).
    pub fn set_pose(&mut self, e: usize, pose: ElementPose) {
        self.poses[e] = pose;
        self.stale = true;
        self.rebase_pending = true;
    }

    /// Attaches a prescribed motion to a boundary set; returns its index for
    /// [`ExplicitSim::reaction`]. An element may belong to one set only.
    pub fn prescribe(&mut self, boundary: Boundary) -> Result<usize, SolveError> {
        let id = self.sets.len();
        let mut mask = 0u8;
        for (d, &on) in boundary.dofs.iter().enumerate() {
            if on {
                mask |= 1 << d;
            }
        }
        for &e in &boundary.elements {
            let e = e as usize;
            if e >= self.poses.len() {
                return Err(SolveError::InvalidSetup(format!(
                    "boundary element {e} of a model with {} elements",
                    self.poses.len()
                )));
            }
            if self.set_of[e] != u32::MAX && self.mask[e] != 0 {
                return Err(SolveError::InvalidSetup(format!(
                    "element {e} is already in boundary set {}",
                    self.set_of[e]
                )));
            }
        }
        for &e in &boundary.elements {
            let e = e as usize;
            self.set_of[e] = id as u32;
            self.mask[e] = mask;
            self.anchor[e] = self.poses[e].position;
            for d in 0..3 {
                if mask & (1 << d) != 0 {
                    self.velocity[e][d] = 0.0;
                }
                if mask & (8 << d) != 0 {
                    self.spin[e][d] = 0.0;
                }
            }
        }
        let now = boundary.motion.eval(0.0);
        for &e in &boundary.elements {
            for d in 0..3 {
                if mask & (1 << d) != 0 {
                    self.velocity[e as usize][d] = now[1][d];
                }
                if mask & (8 << d) != 0 {
                    self.spin[e as usize][d] = now[1][3 + d];
                }
            }
        }
        self.sets.push(SetState {
            boundary,
            mask,
            t0: self.time,
            now,
            half_rate: now[1],
            ahead: [now[0], now[1]],
            reaction: [0.0; 6],
            prev_u: now[0],
            prev_reaction: [0.0; 6],
        });
        self.rebase_pending = true;
        self.stale = true;
        Ok(id)
    }

    /// Releases all boundary sets (their elements become free).
    pub fn clear_boundaries(&mut self) {
        self.sets.clear();
        self.mask.fill(0);
        self.set_of.fill(u32::MAX);
    }

    /// Attaches a temperature schedule starting now; the jump of ΔT to the schedule's start
    /// (if any) is counted as thermal work.
    pub fn set_temperature(&mut self, schedule: CoolingSchedule) -> Result<(), SolveError> {
        let finite = [
            schedule.start,
            schedule.end,
            schedule.reference,
            schedule.rate,
        ]
        .iter()
        .all(|v| v.is_finite());
        if !(finite && schedule.rate > 0.0) {
            return Err(SolveError::InvalidSetup(format!(
                "temperature schedule {schedule:?}: finite temperatures and a rate > 0 K/s"
            )));
        }
        let before = self.bond_energy() + self.contact_energy();
        self.delta_t = schedule.delta_t(0.0);
        let after = self.bond_energy() + self.contact_energy();
        self.energy.thermal_work += after - before;
        self.schedule = Some((schedule, self.time));
        self.stale = true;
        Ok(())
    }

    /// Holds the temperature change at its current value (drops the schedule).
    pub fn hold_temperature(&mut self) {
        self.schedule = None;
    }

    /// Whether the temperature schedule has reached its end (true without schedule).
    pub fn temperature_done(&self) -> bool {
        self.schedule
            .is_none_or(|(s, t0)| self.time - t0 >= s.duration())
    }

    /// Sets the failure mode (e.g. [`Failure::Frozen`] for a tensile test of a damaged
    /// sample).
    pub fn set_failure(&mut self, failure: Failure) {
        self.params.failure = failure;
    }

    /// Sets the damping.
    pub fn set_damping(&mut self, damping: Damping) {
        self.params.damping = damping;
    }

    /// A strain gauge for the damage records: ε = (⟨x⟩_hi − ⟨x⟩_lo)/L₀ − 1 along `axis`,
    /// with L₀ the current distance of the mean positions.
    pub fn set_strain_gauge(&mut self, axis: usize, lo: Vec<u32>, hi: Vec<u32>) {
        let l0 = self.mean_position(&hi, axis) - self.mean_position(&lo, axis);
        self.gauge = Some((axis, lo, hi, l0));
    }

    /// The gauge strain, if a gauge is set.
    pub fn gauge_strain(&self) -> Option<f64> {
        self.gauge.as_ref().map(|(a, lo, hi, l0)| {
            (self.mean_position(hi, *a) - self.mean_position(lo, *a)) / l0 - 1.0
        })
    }

    /// Removes bonds by hand (e.g. to start from a damaged sample), recorded with ratio 1.
    pub fn break_bonds(&mut self, bonds: &[u32]) {
        self.ensure_forces();
        for &b in bonds {
            let b = self.position_of[b as usize];
            if self.bond_alive[b as usize] {
                self.remove_bond(b, 1.0);
            }
        }
        self.stale = true;
    }

    // ----------------------------------------------------------------------------------
    // Running.

    /// Runs `steps` steps.
    pub fn run_steps(&mut self, steps: u64) -> Result<RunReport, SolveError> {
        let start = Instant::now();
        let (s0, b0) = (self.step, self.broken.len());
        let mut updates = 0u64;
        for k in 0..steps {
            updates += self.live_bonds as u64;
            self.step_once(k + 1 < steps)?;
        }
        Ok(self.report(start, s0, b0, updates))
    }

    /// Runs until the temperature schedule ends, then to equilibrium.
    pub fn run_schedule(&mut self, stop: &Equilibrium) -> Result<RunReport, SolveError> {
        let start = Instant::now();
        let (s0, b0) = (self.step, self.broken.len());
        let mut updates = 0u64;
        while !self.temperature_done() {
            if self.step - s0 >= stop.max_steps {
                return Err(self.no_equilibrium(s0));
            }
            updates += self.live_bonds as u64;
            // Another step follows unless the steps run out: here, or in the first
            // iteration of `run_to_equilibrium`, which checks no equilibrium.
            self.step_once(self.step + 1 - s0 < stop.max_steps)?;
        }
        let rest = self.run_to_equilibrium(&Equilibrium {
            max_steps: stop.max_steps - (self.step - s0),
            ..*stop
        })?;
        updates += (rest.bond_updates_per_second * rest.wall_seconds) as u64;
        Ok(self.report(start, s0, b0, updates))
    }

    /// Runs until the kinetic-energy and unbalanced-force ratios are both below `stop`'s
    /// (checked every `check_interval` steps), or fails with [`SolveError::NoEquilibrium`]
    /// after `max_steps`.
    pub fn run_to_equilibrium(&mut self, stop: &Equilibrium) -> Result<RunReport, SolveError> {
        let start = Instant::now();
        let (s0, b0) = (self.step, self.broken.len());
        let mut updates = 0u64;
        loop {
            if self.step > s0 && self.step.is_multiple_of(self.params.check_interval) {
                let (k, f) = self.last_ratios;
                if k <= stop.kinetic_ratio && f <= stop.force_ratio {
                    break;
                }
            }
            if self.step - s0 >= stop.max_steps {
                return Err(self.no_equilibrium(s0));
            }
            updates += self.live_bonds as u64;
            let next = self.step + 1;
            self.step_once(
                !next.is_multiple_of(self.params.check_interval) && next - s0 < stop.max_steps,
            )?;
        }
        Ok(self.report(start, s0, b0, updates))
    }

    fn no_equilibrium(&self, s0: u64) -> SolveError {
        SolveError::NoEquilibrium {
            steps: self.step - s0,
            kinetic_ratio: self.last_ratios.0,
            force_ratio: self.last_ratios.1,
        }
    }

    fn report(&self, start: Instant, s0: u64, b0: usize, updates: u64) -> RunReport {
        let wall = start.elapsed().as_secs_f64();
        RunReport {
            steps: self.step - s0,
            time: self.time,
            kinetic_ratio: self.last_ratios.0,
            force_ratio: self.last_ratios.1,
            broken: self.broken.len() - b0,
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
    fn step_once(&mut self, more: bool) -> Result<(), SolveError> {
        self.ensure_forces();
        if self.rebase_pending {
            self.rebase_energy();
        }
        let dt = self.dt;
        let t_new = self.time + dt;
        // Prescribed motions: u(t_new), and the rate over the step; u(t_old) for the work.
        for s in &mut self.sets {
            s.prev_u = s.now[0];
            s.prev_reaction = s.reaction;
            s.now = s.boundary.motion.eval(t_new - s.t0);
            // The mid-step rate as the increment over the step: prescribed rotations then
            // accumulate exactly (about a fixed axis), like the prescribed positions.
            s.half_rate = std::array::from_fn(|d| (s.now[0][d] - s.prev_u[d]) / dt);
        }
        let old_delta_t = self.delta_t;
        let new_delta_t = match self.schedule {
            Some((s, t0)) => s.delta_t(t_new - t0),
            None => old_delta_t,
        };
        let step_map = self.deform_cell(new_delta_t - old_delta_t);
        if self.carried {
            // The last step ran this kick and drift (in a box, so no map).
            self.carried = false;
        } else {
            self.kick_drift(step_map);
        }
        self.time = t_new;
        self.step += 1;
        let measure = self.step.is_multiple_of(self.params.check_interval);
        self.delta_t = new_delta_t;
        self.compute_forces(
            Stages {
                measure,
                kick: true,
                carry: more && !measure && self.cell.is_none(),
            },
            old_delta_t,
        )?;
        // External work: trapezoid on each set's DOF displacement.
        for s in &self.sets {
            for d in 0..6 {
                if s.mask & (1 << d) != 0 {
                    self.energy.external_work +=
                        0.5 * (s.prev_reaction[d] + s.reaction[d]) * (s.now[0][d] - s.prev_u[d]);
                }
            }
        }
        if measure {
            self.check_energy()?;
        }
        Ok(())
    }

    fn ensure_forces(&mut self) {
        if self.stale {
            let dt0 = self.delta_t;
            // Errors surface at the next step's checks; a fresh state has finite forces.
            let _ = self.compute_forces(
                Stages {
                    measure: false,
                    kick: false,
                    carry: false,
                },
                dt0,
            );
            self.stale = false;
        }
    }

    /// Makes the account balance for the current state: state edits (velocities, poses,
    /// new prescribed motions) count as a new initial energy. Deferred to the next step or
    /// [`ExplicitSim::energies`] call, so that editing many elements costs one evaluation.
    fn rebase_energy(&mut self) {
        self.rebase_pending = false;
        self.ensure_forces();
        self.measure_energy();
        let e = self.energy;
        self.energy.initial =
            e.mechanical() + e.dissipated + e.released - e.external_work - e.thermal_work;
        self.peak_elastic = self.peak_elastic.max(e.bonds + e.contacts);
    }

    fn bond_energy(&mut self) -> f64 {
        let chunks = self.bond_ends.len().div_ceil(BOND_CHUNK);
        if self.scratch.len() < chunks {
            self.scratch.resize(chunks, 0.0);
        }
        let (poses, beams, ends, alive) =
            (&self.poses, &self.beams, &self.bond_ends, &self.bond_alive);
        let arrays = &self.arrays;
        let dt = self.delta_t;
        self.scratch[..chunks]
            .par_iter_mut()
            .enumerate()
            .for_each(|(c, out)| {
                let mut s = 0.0;
                for b in c * BOND_CHUNK..((c + 1) * BOND_CHUNK).min(beams.len()) {
                    if alive[b] {
                        s += beams[b].energy(pair_poses(poses, arrays, ends, b), dt);
                    }
                }
                *out = s;
            });
        self.scratch[..chunks].iter().sum()
    }

    fn contact_energy(&mut self) -> f64 {
        let delta_t = self.delta_t;
        let chunks = self.contacts.len().div_ceil(BOND_CHUNK);
        if self.scratch.len() < chunks {
            self.scratch.resize(chunks, 0.0);
        }
        let poses = &self.poses;
        let map = self.cell.as_ref().map(|c| c.map);
        self.contacts
            .par_chunks(BOND_CHUNK)
            .zip(self.scratch[..chunks].par_iter_mut())
            .for_each(|(cs, out)| {
                *out = cs
                    .iter()
                    .map(|c| {
                        let d = contact_chord(poses, map, c).length();
                        let o = (c.rest + c.expansion * delta_t - d).max(0.0);
                        0.5 * c.stiffness * o * o
                    })
                    .sum::<f64>();
            });
        self.scratch[..chunks].iter().sum()
    }

    fn measure_energy(&mut self) {
        let (mut kt, mut kr) = (0.0, 0.0);
        let chunks = self.poses.len().div_ceil(ELEMENT_CHUNK);
        if self.scratch_pairs.len() < chunks {
            self.scratch_pairs.resize(chunks, [0.0; 2]);
        }
        self.velocity
            .par_chunks(ELEMENT_CHUNK)
            .zip(self.spin.par_chunks(ELEMENT_CHUNK))
            .zip(self.mass.par_chunks(ELEMENT_CHUNK))
            .zip(self.inertia.par_chunks(ELEMENT_CHUNK))
            .zip(self.scratch_pairs[..chunks].par_iter_mut())
            .for_each(|((((v, w), m), i), out)| {
                let mut a = [0.0, 0.0];
                for k in 0..v.len() {
                    a[0] += 0.5 * m[k] * v[k].length_squared();
                    a[1] += 0.5 * i[k] * w[k].length_squared();
                }
                *out = a;
            });
        for [a, b] in &self.scratch_pairs[..chunks] {
            kt += a;
            kr += b;
        }
        self.energy.kinetic_translational = kt;
        self.energy.kinetic_rotational = kr;
        // The bond pass of a measured step summed it already; otherwise one more pass.
        self.energy.bonds = match self.pass_bond_energy.take() {
            Some(e) => e,
            None => self.bond_energy(),
        };
        self.energy.contacts = if self.contacts_on {
            self.contact_energy()
        } else {
            0.0
        };
    }

    fn check_energy(&mut self) -> Result<(), SolveError> {
        self.measure_energy();
        let e = self.energy;
        let elastic = e.bonds + e.contacts;
        self.peak_elastic = self.peak_elastic.max(elastic);
        let kinetic = e.kinetic_translational + e.kinetic_rotational;
        let kinetic_ratio = if self.peak_elastic > self.energy_floor {
            kinetic / self.peak_elastic
        } else if kinetic > self.energy_floor {
            f64::INFINITY
        } else {
            0.0
        };
        self.last_ratios.0 = kinetic_ratio;
        let supplied = e.initial + e.external_work.abs() + e.thermal_work.abs();
        let mech = e.mechanical();
        if !mech.is_finite()
            || mech > self.params.energy_growth_limit * supplied + self.energy_floor
        {
            // The element with the largest kinetic energy shows where it grew.
            let element = (0..self.poses.len())
                .max_by(|&a, &b| {
                    let ka = self.mass[a] * self.velocity[a].length_squared()
                        + self.inertia[a] * self.spin[a].length_squared();
                    let kb = self.mass[b] * self.velocity[b].length_squared()
                        + self.inertia[b] * self.spin[b].length_squared();
                    ka.total_cmp(&kb).then(b.cmp(&a))
                })
                .unwrap_or(0);
            return Err(self.unstable(
                Some(element),
                format!(
                    "mechanical energy {mech:e} J exceeds {}× the energy supplied ({supplied:e} J)",
                    self.params.energy_growth_limit
                ),
            ));
        }
        Ok(())
    }

    fn unstable(&self, element: Option<usize>, what: String) -> SolveError {
        let bond = element
            .and_then(|e| timestep::stiffest_bond(e, &self.incidence, &self.inc_start, &self.beams))
            .map(|b| self.bond_of[b] as usize);
        let cause = match self.critical {
            Some(c) if self.dt > c.limit => format!(
                "{what}; the time step {:e} s exceeds the stability limit {:e} s of the stiffest bond",
                self.dt, c.limit
            ),
            Some(c) => format!(
                "{what}; likely cause: time step {:e} s too large for the stiffest bond (bound {:e} s; contacts or pre-stress stiffen the sample)",
                self.dt, c.limit
            ),
            None => what,
        };
        SolveError::Unstable {
            step: self.step,
            element,
            bond,
            cause,
        }
    }

    /// The shortest wall seconds of kick/drift, the bond pass, the gather and the bond pass
    /// with the failure test over `steps` steps (the shortest: on a shared machine the others
    /// include time the thread was descheduled). For profiling by hand, not a stable API.
    #[doc(hidden)]
    pub fn profile_stages(&mut self, steps: usize) -> [f64; 4] {
        let mut t = [f64::INFINITY; 4];
        for _ in 0..steps {
            let s = Instant::now();
            self.kick_drift(None);
            t[0] = t[0].min(s.elapsed().as_secs_f64());
            let s = Instant::now();
            self.bond_pass(PassWants::LOADS);
            t[1] = t[1].min(s.elapsed().as_secs_f64());
            let s = Instant::now();
            self.gather(Stages {
                measure: false,
                kick: true,
                carry: false,
            })
            .unwrap();
            t[2] = t[2].min(s.elapsed().as_secs_f64());
            let s = Instant::now();
            self.bond_pass(PassWants {
                criterion: Some(FailureCriterion::MaxNormalStress),
                ..PassWants::LOADS
            });
            t[3] = t[3].min(s.elapsed().as_secs_f64());
        }
        t
    }

    // ----------------------------------------------------------------------------------
    // Stages.

    /// Moves a periodic cell by the servo's increment for a step that changes ΔT by
    /// `d_delta_t` (module documentation, "Periodic cells"): updates F and the bonds' image
    /// offsets, counts the work of the change of shape, and returns the map F′F⁻¹ that
    /// carries the positions along (`None` when nothing moves).
    fn deform_cell(&mut self, d_delta_t: f64) -> Option<DMat3> {
        let cell = self.cell.as_mut()?;
        let increment = cell.increment(d_delta_t);
        if increment == DMat3::ZERO {
            return None;
        }
        let map = cell.map + increment;
        let step_map = map * cell.map.inverse();
        self.energy.external_work +=
            cell.volume() * double_dot(&cell.stress, &(step_map - DMat3::IDENTITY));
        cell.map = map;
        self.arrays.set_image_offsets(
            cell.crossing
                .iter()
                .map(|&(b, reference)| (b as usize, map * reference)),
        );
        Some(step_map)
    }

    fn kick_drift(&mut self, step_map: Option<DMat3>) {
        let drift = element_update!(self, step_map, false);
        let (force, torque) = (&self.force, &self.torque);
        self.poses
            .par_chunks_mut(ELEMENT_CHUNK)
            .zip(self.velocity.par_chunks_mut(ELEMENT_CHUNK))
            .zip(self.spin.par_chunks_mut(ELEMENT_CHUNK))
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
    fn compute_forces(&mut self, stages: Stages, old_delta_t: f64) -> Result<(), SolveError> {
        let criterion = match self.params.failure {
            Failure::Brittle { criterion, .. } if stages.kick => Some(criterion),
            _ => None,
        };
        let thermal = self.schedule.is_some();
        let measure = stages.measure && stages.kick;
        // (`carry` comes with a kick and no measure; contacts add loads after the bond
        // pass: no sweep with them.)
        let sweep = stages.carry && !self.contacts_on;
        if sweep {
            self.look_ahead();
        }
        let swept = self.bond_pass(PassWants {
            criterion,
            thermal,
            measure,
            sweep,
        });
        let bond_thermal: f64 = if thermal {
            self.bond_partials.iter().map(|p| p[0]).sum()
        } else {
            0.0
        };
        self.pass_bond_energy = measure.then(|| self.bond_partials.iter().map(|p| p[2]).sum());
        if criterion.is_some() && self.break_over_one() {
            // The energy includes the bonds that just broke (released now).
            self.pass_bond_energy = None;
            if self.scattered {
                // So do the sums: the gather starts over from the slots of the live ones, as
                // a parallel step would.
                self.refresh_slots();
            }
        }
        if self.contacts_on {
            if self.contact_refresh {
                self.refresh_contacts();
            }
            self.contact_pass();
        }
        if thermal {
            let mut sum = bond_thermal;
            if self.contacts_on {
                sum += self.contact_thermal.iter().sum::<f64>();
            }
            self.energy.thermal_work -=
                0.5 * (self.thermal_sum + sum) * (self.delta_t - old_delta_t);
            self.thermal_sum = sum;
        }
        if let Some(cell) = self.cell.as_mut() {
            let mut sum = DMat3::ZERO;
            for v in &self.bond_virial {
                sum += *v;
            }
            if self.contacts_on {
                for v in &self.contact_virial {
                    sum += *v;
                }
            }
            cell.stress = sum * (1.0 / cell.volume());
        }
        if swept {
            // The bond pass updated the elements and ran the next kick and drift.
            self.carried = true;
            return self.settle(stages);
        }
        self.gather(stages)
    }

    /// The bonds' loads, failure ratios and thermal sums. On one thread, added straight
    /// into the elements' sums in bond order ([`ExplicitSim::scatter_bonds`]); otherwise into
    /// the slots, which the gather sums per element in the same order: the same additions,
    /// so the same bits either way.
    ///
    /// With `wants.sweep` (a step that carries the next one's kick, [`Stages::carry`]), a
    /// serial pass may also update the elements as it goes; it returns whether it did.
    fn bond_pass(&mut self, wants: PassWants) -> bool {
        if rayon::current_num_threads() == 1 {
            self.scatter_bonds(wants)
        } else {
            self.fill_slots(wants);
            false
        }
    }

    /// The slots of the current state, if a serial pass left them stale.
    fn refresh_slots(&mut self) {
        if !self.slots_current {
            self.fill_slots(PassWants::LOADS);
        }
    }

    fn fill_slots(&mut self, wants: PassWants) {
        self.slots_current = true;
        self.scattered = false;
        let poses = &self.poses;
        let (arrays, kappa) = (&self.arrays, &self.kappa);
        let dt = self.delta_t;
        let PassWants {
            criterion,
            thermal,
            measure,
            ..
        } = wants;
        let wanted = SumsWanted {
            thermal,
            measure,
            periodic: self.cell.is_some(),
        };
        self.slots
            .par_chunks_mut(BOND_CHUNK)
            .zip(self.bond_partials.par_iter_mut())
            .zip(self.bond_virial.par_iter_mut())
            .enumerate()
            .for_each(|(c, ((slots, partial), virial))| {
                let mut out = BlockLoads::default();
                let mut block_ratios = [0.0; BLOCK];
                let mut worst = 0.0f64;
                let mut sums = ChunkSums::default();
                for (k, slots) in slots.chunks_mut(BLOCK).enumerate() {
                    let block = c * (BOND_CHUNK / BLOCK) + k;
                    load_block(arrays, block, poses, dt, measure, &mut out);
                    if let Some(crit) = criterion {
                        arrays.failure_ratios(block, &out, crit, &mut block_ratios);
                    }
                    let base = block * BLOCK;
                    // A broken bond's slot gets its zero loads ([`BondArrays::cut`]).
                    for l in 0..slots.len() {
                        let b = base + l;
                        slots[l] = BondSlot {
                            f2: out.force2(l),
                            t: [out.torque1(l), out.torque2(l)],
                        };
                        if criterion.is_some() {
                            worst = worst.max(block_ratios[l]);
                        }
                        sums.add(&out, l, kappa, b, wanted);
                    }
                }
                *partial = [sums.thermal, worst, sums.energy];
                *virial = sums.virial;
            });
    }

    /// The serial bond pass: each bond's loads added to its two elements' sums as it is
    /// evaluated, in bond order, which is each element's incidence order. Spares writing
    /// the slots and the gather's scattered reads of them; a broken bond adds zeros, as its
    /// zeroed slot does in the gather.
    ///
    /// With a sweep, the pass is also the gather of the step and the next step's kick and
    /// drift: an element's sums are complete once the pass has gone past its last bond
    /// ([`complete_after`]), and the elements are updated then, in order, while their data
    /// are in cache, rather than in two more passes over all elements. The new state goes
    /// to the `_next` arrays and replaces the old one only if the pass completes without a
    /// bond over its strength (whose step breaks bonds and starts the gather over) or a
    /// non-finite load (which the gather reports): otherwise the step goes on from the old
    /// state as without a sweep. Same operations, same order: the same bits.
    fn scatter_bonds(&mut self, wants: PassWants) -> bool {
        self.slots_current = false;
        self.scattered = true;
        let PassWants {
            criterion,
            thermal,
            measure,
            sweep,
        } = wants;
        if sweep {
            self.partials.fill(Partial::default());
        }
        let mut settle = sweep.then(|| Settle {
            update: element_update!(self, None, true),
            vel: &self.velocity,
            spin: &self.spin,
            poses_next: &mut self.poses_next,
            vel_next: &mut self.vel_next,
            spin_next: &mut self.spin_next,
            partials: &mut self.partials,
            done: 0,
            ok: true,
        });
        let (arrays, kappa, complete_after) = (&self.arrays, &self.kappa, &self.complete_after);
        let (force, torque) = (&mut self.internal_force, &mut self.internal_torque);
        let (internal, radii) = (&mut self.bond_internal, &self.radii);
        force.fill(DVec3::ZERO);
        torque.fill(DVec3::ZERO);
        if measure {
            internal.fill(0.0);
        }
        let mut out = BlockLoads::default();
        let mut block_ratios = [0.0; BLOCK];
        let wanted = SumsWanted {
            thermal,
            measure,
            periodic: self.cell.is_some(),
        };
        for (c, (partial, virial)) in self
            .bond_partials
            .iter_mut()
            .zip(self.bond_virial.iter_mut())
            .enumerate()
        {
            let mut sums = ChunkSums::default();
            // The largest ratio by lane, then over the lanes: the same maximum, without a
            // chain of dependent comparisons through the bonds.
            let mut lane_worst = [0.0f64; BLOCK];
            let first = c * (BOND_CHUNK / BLOCK);
            let last = (first + BOND_CHUNK / BLOCK).min(arrays.blocks());
            for block in first..last {
                load_block(arrays, block, &self.poses, self.delta_t, measure, &mut out);
                let base = block * BLOCK;
                let n = out.len;
                if let Some(crit) = criterion {
                    arrays.failure_ratios(block, &out, crit, &mut block_ratios);
                    // (A broken bond's ratio is zero, and the padding lanes copy the last
                    // bond: the maximum over all lanes is the one over the bonds.)
                    for (worst, r) in lane_worst.iter_mut().zip(&block_ratios) {
                        *worst = worst.max(*r);
                    }
                }
                let ends = arrays.ends(block);
                for l in 0..n {
                    let b = base + l;
                    // A broken bond's loads, energy and thermal term are zeros that leave the
                    // sums as they were ([`BondArrays::cut`]).
                    sums.add(&out, l, kappa, b, wanted);
                    let (f2, t) = (out.force2(l), [out.torque1(l), out.torque2(l)]);
                    for side in 0..2 {
                        let e = ends[side][l] as usize;
                        let (fb, tb) = (f2 * SIDE_SIGN[side], t[side]);
                        force[e] += fb;
                        torque[e] += tb;
                        if measure {
                            let r2 = 1.0 / (radii[e] * radii[e]);
                            internal[e] += fb.length_squared() + tb.length_squared() * r2;
                        }
                    }
                }
                if let Some(s) = settle.as_mut() {
                    // The complete elements are updated in batches, for the rotations'
                    // lanes.
                    let complete = complete_after[block] as usize;
                    if complete >= s.done + SETTLE_BATCH {
                        s.advance_to(complete, &self.poses, force, torque);
                    }
                }
            }
            *partial = [
                sums.thermal,
                lane_worst.into_iter().fold(0.0, f64::max),
                sums.energy,
            ];
            *virial = sums.virial;
            if let Some(s) = settle.as_mut()
                && partial[1] > 1.0
            {
                // The test `break_over_one` makes: this step breaks bonds.
                s.ok = false;
            }
        }
        let Some(mut s) = settle else {
            return false;
        };
        s.advance_to(self.poses.len(), &self.poses, force, torque);
        if !s.ok {
            return false;
        }
        std::mem::swap(&mut self.poses, &mut self.poses_next);
        std::mem::swap(&mut self.velocity, &mut self.vel_next);
        std::mem::swap(&mut self.spin, &mut self.spin_next);
        true
    }

    /// Whether a bond broke.
    fn break_over_one(&mut self) -> bool {
        let Failure::Brittle {
            max_per_step,
            criterion,
        } = self.params.failure
        else {
            return false;
        };
        self.break_buf.clear();
        // Only the chunks with a live bond over 1 (usually none) are scanned, their ratios
        // evaluated again from the same poses (the same bits): the bond pass keeps only
        // each chunk's largest, sparing a ratio written and read per bond and step.
        let (mut out, mut ratios) = (BlockLoads::default(), [0.0; BLOCK]);
        for (c, p) in self.bond_partials.iter().enumerate() {
            if p[1] > 1.0 {
                let first = c * (BOND_CHUNK / BLOCK);
                let last = (first + BOND_CHUNK / BLOCK).min(self.arrays.blocks());
                for block in first..last {
                    self.arrays
                        .load_block(block, &self.poses, self.delta_t, &mut out);
                    self.arrays
                        .failure_ratios(block, &out, criterion, &mut ratios);
                    for (l, &r) in ratios[..out.len].iter().enumerate() {
                        let b = block * BLOCK + l;
                        if r > 1.0 && self.bond_alive[b] {
                            self.break_buf.push((r, b as u32));
                        }
                    }
                }
            }
        }
        if self.break_buf.is_empty() {
            return false;
        }
        self.break_buf
            .sort_unstable_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        let cap = max_per_step.unwrap_or(usize::MAX).min(self.break_buf.len());
        for k in 0..cap {
            let (r, b) = self.break_buf[k];
            self.remove_bond(b, r);
        }
        true
    }

    fn remove_bond(&mut self, b: u32, ratio: f64) {
        let bu = b as usize;
        let energy = self.beams[bu].energy(
            pair_poses(&self.poses, &self.arrays, &self.bond_ends, bu),
            self.delta_t,
        );
        self.bond_alive[bu] = false;
        self.alive[self.bond_of[bu] as usize] = false;
        // From now on the kernel gives it zero loads and ratio: the bond passes add them
        // without asking which bonds are alive.
        self.arrays.cut(bu);
        self.slots[bu] = BondSlot::default();
        self.live_bonds -= 1;
        self.energy.released += energy;
        self.broken.push(BrokenBond {
            bond: self.bond_of[bu],
            step: self.step,
            time: self.time,
            delta_t: self.delta_t,
            strain: self.gauge_strain(),
            ratio,
            energy,
        });
        self.contacts_on = true;
        self.contact_refresh = true;
    }

    fn refresh_contacts(&mut self) {
        let margin =
            self.params.contact.margin * self.radii.iter().copied().fold(f64::INFINITY, f64::min);
        let positions: Vec<DVec3> = self.poses.iter().map(|p| p.position).collect();
        let old = std::mem::take(&mut self.contacts);
        let mut pairs = std::mem::take(&mut self.contact_spare);
        pairs.clear();
        {
            let (alive, inc, start, ends, beams, radii, mean_kn) = (
                &self.bond_alive,
                &self.incidence,
                &self.inc_start,
                &self.bond_ends,
                &self.beams,
                &self.radii,
                &self.mean_kn,
            );
            let (expansion, delta_t) = (&self.element_expansion, self.delta_t);
            let scale = self.params.contact.stiffness_scale;
            let map = self.cell.as_ref().map(|c| c.map);
            let mut list = |i: u32, j: u32, image: DVec3| {
                let row = &inc[start[i as usize] as usize..start[i as usize + 1] as usize];
                let mut broken_k = None;
                for &code in row {
                    let b = (code >> 1) as usize;
                    let other = ends[b][1 - (code & 1) as usize];
                    if other == j {
                        if alive[b] {
                            return;
                        }
                        broken_k = Some(beams[b].axial_stiffness);
                    }
                }
                let k = broken_k.unwrap_or(0.5 * (mean_kn[i as usize] + mean_kn[j as usize]));
                // A contact is born unloaded: its rest distance is R_i + R_j, or the distance
                // at its first listing if that is smaller (pairs overlapping in the packing,
                // or brought closer by thermal shrinkage); it keeps it while listed. The two
                // elements expand with the temperature as their bonds do (R(1 + α ΔT)), and
                // so does the rest distance: a uniform thermal shrinkage loads no contact.
                let (ri, rj) = (radii[i as usize], radii[j as usize]);
                let alpha = (ri * expansion[i as usize] + rj * expansion[j as usize]) / (ri + rj);
                let chord = positions[j as usize] - positions[i as usize]
                    + map.map_or(DVec3::ZERO, |f| f * image);
                let (rest, grow) = match old.binary_search_by_key(&[i, j], |c| c.ends) {
                    Ok(k) => (old[k].rest, old[k].expansion),
                    Err(_) => {
                        let rest = (ri + rj).min(chord.length() / (1.0 + alpha * delta_t));
                        (rest, rest * alpha)
                    }
                };
                pairs.push(ContactPair {
                    ends: [i, j],
                    stiffness: k * scale,
                    rest,
                    expansion: grow,
                    image,
                });
            };
            match self.cell.as_ref() {
                Some(c) => self
                    .grid
                    .periodic_pairs_within(&positions, radii, margin, &c.cell, c.map, &mut list),
                None => self
                    .grid
                    .pairs_within(&positions, radii, margin, |i, j| list(i, j, DVec3::ZERO)),
            }
        }
        pairs.sort_unstable_by_key(|c| c.ends);
        self.contacts = pairs;
        self.contact_spare = old;
        self.contact_force.clear();
        self.contact_force.resize(self.contacts.len(), DVec3::ZERO);
        let n = self.poses.len();
        self.cinc_start.clear();
        self.cinc_start.resize(n + 1, 0);
        for c in &self.contacts {
            self.cinc_start[c.ends[0] as usize + 1] += 1;
            self.cinc_start[c.ends[1] as usize + 1] += 1;
        }
        for e in 0..n {
            self.cinc_start[e + 1] += self.cinc_start[e];
        }
        self.cinc.clear();
        self.cinc.resize(2 * self.contacts.len(), 0);
        let mut fill = self.cinc_start.clone();
        for (k, c) in self.contacts.iter().enumerate() {
            for side in 0..2 {
                let e = c.ends[side] as usize;
                self.cinc[fill[e] as usize] = ((k as u32) << 1) | side as u32;
                fill[e] += 1;
            }
        }
        self.refresh_pos = positions;
        self.contact_refresh = false;
        self.contact_time_step();
    }

    /// With an automatic step, adds the contacts' Gershgorin rows (k n nᵀ: at most
    /// k·√3·(1/m_i + 1/√(m_i m_j)) per translational row) to the bonds' (kept from the
    /// reference state, broken bonds included, so the bound stays conservative) and lowers
    /// the time step if the contacts made the sample stiffer than the step allows.
    fn contact_time_step(&mut self) {
        let TimeStep::Auto { safety } = self.params.time_step else {
            return;
        };
        let mut extra = vec![0.0f64; self.poses.len()];
        for c in &self.contacts {
            let [i, j] = [c.ends[0] as usize, c.ends[1] as usize];
            let cross = 1.0 / (self.mass[i] * self.mass[j]).sqrt();
            let k = c.stiffness * 3f64.sqrt();
            extra[i] += k * (1.0 / self.mass[i] + cross);
            extra[j] += k * (1.0 / self.mass[j] + cross);
        }
        let worst = self
            .bond_rows
            .iter()
            .zip(&extra)
            .map(|(r, x)| r[0].max(r[1]).max(r[2]) + x)
            .fold(0.0, f64::max);
        if worst > 0.0 {
            let dt = safety * 2.0 / worst.sqrt();
            if dt < self.dt {
                self.dt = dt;
                self.time_step_reductions += 1;
            }
        }
    }

    /// How many times contacts made the automatic time step smaller.
    pub fn time_step_reductions(&self) -> usize {
        self.time_step_reductions
    }

    /// The contact forces, and per chunk their virial (periodic cells) and their thermal
    /// sum Σ N·d(rest)/dΔT (N = −k·overlap, compression negative, as a bond's N κ).
    fn contact_pass(&mut self) {
        let poses = &self.poses;
        let contacts = &self.contacts;
        let map = self.cell.as_ref().map(|c| c.map);
        let delta_t = self.delta_t;
        let chunks = contacts.len().div_ceil(BOND_CHUNK);
        self.contact_virial.resize(chunks, DMat3::ZERO);
        self.contact_thermal.resize(chunks, 0.0);
        self.contact_force
            .par_chunks_mut(BOND_CHUNK)
            .zip(self.contact_virial.par_iter_mut())
            .zip(self.contact_thermal.par_iter_mut())
            .enumerate()
            .for_each(|(c, ((out, virial), thermal))| {
                let base = c * BOND_CHUNK;
                let mut sum = DMat3::ZERO;
                let mut th = 0.0;
                for k in 0..out.len() {
                    let p = &contacts[base + k];
                    let d = contact_chord(poses, map, p);
                    let dist = d.length();
                    let overlap = p.rest + p.expansion * delta_t - dist;
                    out[k] = if overlap > 0.0 && dist > 0.0 {
                        th -= p.stiffness * overlap * p.expansion;
                        d * (p.stiffness * overlap / dist)
                    } else {
                        DVec3::ZERO
                    };
                    if map.is_some() {
                        sum += outer(-out[k], d);
                    }
                }
                *virial = sum;
                *thermal = th;
            });
    }

    fn gather(&mut self, stages: Stages) -> Result<(), SolveError> {
        let inputs = GatherInputs {
            stages,
            update: element_update!(self, None, false),
            slots: &self.slots,
            inc: &self.incidence,
            inc_start: &self.inc_start,
            scattered: self.scattered,
            bond_internal: &self.bond_internal,
            contacts_on: self.contacts_on,
            cforce: &self.contact_force,
            cinc: &self.cinc,
            cinc_start: &self.cinc_start,
            radii: &self.radii,
            refresh_pos: &self.refresh_pos,
            poses: &self.poses,
        };
        // The common step of a run: the bond sums scattered by the serial pass, no contacts,
        // nothing measured. Compiled apart, without the other stages' tests.
        let common = inputs.scattered && !inputs.contacts_on && stages.kick && !stages.measure;
        self.force
            .par_chunks_mut(ELEMENT_CHUNK)
            .zip(self.torque.par_chunks_mut(ELEMENT_CHUNK))
            .zip(self.internal_force.par_chunks_mut(ELEMENT_CHUNK))
            .zip(self.internal_torque.par_chunks_mut(ELEMENT_CHUNK))
            .zip(self.velocity.par_chunks_mut(ELEMENT_CHUNK))
            .zip(self.spin.par_chunks_mut(ELEMENT_CHUNK))
            .zip(self.partials.par_iter_mut())
            .enumerate()
            .for_each(
                |(c, ((((((force, torque), fint), tint), vel), spin), partial))| {
                    let chunk = ElementChunk {
                        force,
                        torque,
                        fint,
                        tint,
                        vel,
                        spin,
                    };
                    *partial = if common {
                        gather_chunk::<true>(&inputs, c * ELEMENT_CHUNK, chunk)
                    } else {
                        gather_chunk::<false>(&inputs, c * ELEMENT_CHUNK, chunk)
                    };
                },
            );
        self.settle(stages)
    }

    /// The next step's prescribed motions, as its `step_once` will evaluate them, for a
    /// kick and drift carried into this step ([`Stages::carry`]).
    fn look_ahead(&mut self) {
        let (t_next, dt) = (self.time + self.dt, self.dt);
        for s in &mut self.sets {
            let u = s.boundary.motion.eval(t_next - s.t0)[0];
            s.ahead = [u, std::array::from_fn(|d| (u[d] - s.now[0][d]) / dt)];
        }
    }

    /// What follows the elements' update of a step, from their partial sums: the energy
    /// dissipated, the contact refresh test, the unbalanced-force ratio of a measured step,
    /// the reactions; or the error of a non-finite load.
    fn settle(&mut self, stages: Stages) -> Result<(), SolveError> {
        let mut total = Partial::default();
        for p in &self.partials {
            total.dissipated += p.dissipated;
            total.unbalanced += p.unbalanced;
            total.internal += p.internal;
            total.moved = total.moved.max(p.moved);
            if total.bad.is_none() {
                total.bad = p.bad;
            }
        }
        if let Some(e) = total.bad {
            self.refresh_slots();
            let e = e as usize;
            let bond = self.incidence[self.inc_start[e] as usize..self.inc_start[e + 1] as usize]
                .iter()
                .map(|&c| (c >> 1) as usize)
                .find(|&b| {
                    let s = &self.slots[b];
                    !(s.f2.is_finite() && s.t[0].is_finite() && s.t[1].is_finite())
                });
            let mut err = self.unstable(Some(e), format!("non-finite load on element {e}"));
            if let (Some(b), SolveError::Unstable { bond: slot, .. }) = (bond, &mut err) {
                *slot = Some(self.bond_of[b] as usize);
            }
            return Err(err);
        }
        if stages.kick {
            self.energy.dissipated += total.dissipated;
        }
        if self.contacts_on {
            let margin = self.params.contact.margin
                * self.radii.iter().copied().fold(f64::INFINITY, f64::min);
            if total.moved > 0.25 * margin * margin {
                self.contact_refresh = true;
            }
        }
        if stages.measure {
            self.peak_internal = self.peak_internal.max(total.internal);
            let force_ratio =
                (total.unbalanced / self.peak_internal.max(self.internal_floor)).sqrt();
            self.last_ratios.1 = force_ratio;
        }
        // Reactions R = m ü − F_int on the prescribed DOFs.
        for s in &mut self.sets {
            let mut r = [0.0; 6];
            for &e in &s.boundary.elements {
                let e = e as usize;
                for d in 0..3 {
                    if s.mask & (1 << d) != 0 {
                        r[d] += self.mass[e] * s.now[2][d] - self.internal_force[e][d];
                    }
                    if s.mask & (8 << d) != 0 {
                        r[3 + d] += self.inertia[e] * s.now[2][3 + d] - self.internal_torque[e][d];
                    }
                }
            }
            s.reaction = r;
        }
        Ok(())
    }

    // ----------------------------------------------------------------------------------
    // Measurements.

    /// The Love–Weber (virial) stress of each element, Pa:
    /// σ_i = (1/V_i) Σ_j ½(l_ij ⊗ f_ij + f_ij ⊗ l_ij), with l_ij from the centre of i to the
    /// bond's segment joint (or the contact point, split in the ratio of the radii), f_ij the
    /// force on i, and V_i = 4/3 π R_i³ / φ ([`ExplicitParams::packing_fraction`]).
    /// Tension positive.
    pub fn element_stress(&mut self) -> Vec<DMat3> {
        self.ensure_forces();
        self.refresh_slots();
        let n = self.poses.len();
        let mut sigma = vec![DMat3::ZERO; n];
        let sym = |l: DVec3, f: DVec3| {
            let a = DMat3::from_cols(l * f.x, l * f.y, l * f.z);
            (a + a.transpose()) * 0.5
        };
        let mut add = |i: usize, j: usize, d: DVec3, f_on_j: DVec3| {
            let (ri, rj) = (self.radii[i], self.radii[j]);
            let li = d * (ri / (ri + rj));
            let lj = -d * (rj / (ri + rj));
            sigma[i] += sym(li, -f_on_j);
            sigma[j] += sym(lj, f_on_j);
        };
        for (b, &[i, j]) in self.bond_ends.iter().enumerate() {
            if self.bond_alive[b] {
                let [p1, p2] = pair_poses(&self.poses, &self.arrays, &self.bond_ends, b);
                add(
                    i as usize,
                    j as usize,
                    p2.position - p1.position,
                    self.slots[b].f2,
                );
            }
        }
        if self.contacts_on {
            let map = self.cell.as_ref().map(|c| c.map);
            for (c, p) in self.contacts.iter().enumerate() {
                add(
                    p.ends[0] as usize,
                    p.ends[1] as usize,
                    contact_chord(&self.poses, map, p),
                    self.contact_force[c],
                );
            }
        }
        for (i, s) in sigma.iter_mut().enumerate() {
            let v = 4.0 / 3.0 * std::f64::consts::PI * self.radii[i].powi(3)
                / self.params.packing_fraction;
            *s *= 1.0 / v;
        }
        sigma
    }
}

/// What an element's update reads from `$sim` (an [`ExplicitSim`]): `$step_map` the
/// periodic cell's map of the step, `$ahead` whether a drift is the next step's
/// ([`Stages::carry`]). A macro, so that it borrows only these fields, beside the element
/// arrays the caller writes.
macro_rules! element_update {
    ($sim:ident, $step_map:expr, $ahead:expr) => {
        ElementUpdate {
            dt: $sim.dt,
            h: 0.5 * $sim.dt,
            damping: $sim.params.damping,
            step_map: $step_map,
            ahead: $ahead,
            sets: &$sim.sets,
            inv_m: &$sim.inv_mass,
            inv_i: &$sim.inv_inertia,
            mass: &$sim.mass,
            inertia: &$sim.inertia,
            mask: &$sim.mask,
            set_of: &$sim.set_of,
            anchor: &$sim.anchor,
            isa: $sim.arrays.isa(),
        }
    };
}
use element_update;

/// One element's damping and half kicks and drift, for [`ExplicitSim::kick_drift`], the
/// gather, and a bond pass that runs them as it completes the elements
/// ([`ExplicitSim::scatter_bonds`]): one code, so the same bits either way.
#[derive(Clone, Copy)]
struct ElementUpdate<'a> {
    dt: f64,
    h: f64,
    damping: Damping,
    step_map: Option<DMat3>,
    /// Whether the drift's prescribed motions are the sets' `ahead` (the next step's)
    /// rather than the current step's.
    ahead: bool,
    sets: &'a [SetState],
    inv_m: &'a [f64],
    inv_i: &'a [f64],
    mass: &'a [f64],
    inertia: &'a [f64],
    mask: &'a [u8],
    set_of: &'a [u32],
    anchor: &'a [DVec3],
    isa: KernelIsa,
}

/// What [`ElementUpdate::damp_and_kick`] gives.
struct Kicked {
    /// The damped loads.
    ft: DVec3,
    tt: DVec3,
    /// The step's end velocity and spin (with `kick`).
    v: DVec3,
    w: DVec3,
    /// The loads on the free components, for the unbalanced-force ratio.
    fu: DVec3,
    tu: DVec3,
    /// The work of the damping over the step, dt (f_d·v + t_d·w).
    work: f64,
}

impl ElementUpdate<'_> {
    /// Element `e`'s damped loads from its sums `(f, t)` and mid-step velocity and spin
    /// `(v, w)`, and with `kick` the second half kick.
    #[inline(always)]
    fn damp_and_kick(
        &self,
        e: usize,
        f: DVec3,
        t: DVec3,
        v: DVec3,
        w: DVec3,
        kick: bool,
    ) -> Kicked {
        let m = self.mask[e];
        // Damping on free components, with the mid-step velocity.
        let (mut fd, mut td) = match self.damping {
            Damping::None => (DVec3::ZERO, DVec3::ZERO),
            Damping::Local { alpha } => (-alpha * f.abs() * sign(v), -alpha * t.abs() * sign(w)),
            Damping::Viscous { coefficient } => (
                -coefficient * self.mass[e] * v,
                -coefficient * self.inertia[e] * w,
            ),
            Damping::Combined { alpha, coefficient } => (
                -alpha * f.abs() * sign(v) - coefficient * self.mass[e] * v,
                -alpha * t.abs() * sign(w) - coefficient * self.inertia[e] * w,
            ),
        };
        if m != 0 {
            for d in 0..3 {
                if m & (1 << d) != 0 {
                    fd[d] = 0.0;
                }
                if m & (8 << d) != 0 {
                    td[d] = 0.0;
                }
            }
        }
        let ft = f + fd;
        let tt = t + td;
        let mut out = Kicked {
            ft,
            tt,
            v,
            w,
            fu: f,
            tu: t,
            work: 0.0,
        };
        if kick {
            let h = self.h;
            out.v = v + ft * (h * self.inv_m[e]);
            out.w = w + tt * (h * self.inv_i[e]);
            if m != 0 {
                let s = &self.sets[self.set_of[e] as usize];
                for d in 0..3 {
                    if m & (1 << d) != 0 {
                        out.v[d] = s.now[1][d];
                        out.fu[d] = 0.0;
                    }
                    if m & (8 << d) != 0 {
                        out.w[d] = s.now[1][3 + d];
                        out.tu[d] = 0.0;
                    }
                }
            }
            out.work = self.dt * (fd.dot(out.v) + td.dot(out.w));
        }
        out
    }

    /// Element `e`'s mid-step velocity and spin from `(v, w)` and its loads `(f, t)`, and its
    /// new position in `pose` (the orientation follows in [`ElementUpdate::rotate`]).
    #[inline(always)]
    fn kick_drift(
        &self,
        e: usize,
        pose: &mut ElementPose,
        v: DVec3,
        w: DVec3,
        f: DVec3,
        t: DVec3,
    ) -> (DVec3, DVec3) {
        let (dt, h) = (self.dt, self.h);
        let m = self.mask[e];
        let mut v = v + f * (h * self.inv_m[e]);
        let mut w = w + t * (h * self.inv_i[e]);
        let mut x = pose.position + v * dt;
        if let Some(g) = self.step_map {
            x = g * x;
        }
        if m != 0 {
            let s = &self.sets[self.set_of[e] as usize];
            let (u, rate) = if self.ahead {
                (&s.ahead[0], &s.ahead[1])
            } else {
                (&s.now[0], &s.half_rate)
            };
            for d in 0..3 {
                if m & (1 << d) != 0 {
                    let target = self.anchor[e][d] + u[d];
                    v[d] = (target - pose.position[d]) / dt;
                    x[d] = target;
                }
                if m & (8 << d) != 0 {
                    w[d] = rate[3 + d];
                }
            }
        }
        pose.position = x;
        (v, w)
    }

    /// The orientations of a chunk by its new spins, in lanes (the chunk is in cache).
    #[inline(always)]
    fn rotate(&self, poses: &mut [ElementPose], spins: &[DVec3]) {
        self.isa.rotate_poses(poses, spins, self.dt);
    }
}

/// Elements a sweeping bond pass updates at a time ([`ExplicitSim::scatter_bonds`]): enough
/// for the rotations' lanes, few enough to stay in cache.
const SETTLE_BATCH: usize = 64;

/// What a bond pass computes besides the loads.
#[derive(Clone, Copy)]
struct PassWants {
    /// The failure test, if any.
    criterion: Option<FailureCriterion>,
    /// The thermal sum Σ N κ.
    thermal: bool,
    /// The energies and Σ |f|² + |t|²/R² of a measured step.
    measure: bool,
    /// Whether a serial pass may also update the elements and run the next step's kick
    /// and drift ([`Stages::carry`]).
    sweep: bool,
}

impl PassWants {
    /// The loads alone.
    const LOADS: Self = Self {
        criterion: None,
        thermal: false,
        measure: false,
        sweep: false,
    };
}

/// The order the explicit bond pass runs the bonds `ends` in, as their indices: by their
/// larger end, then their smaller. The pass then streams the larger ends' poses and sums in
/// order, and finds the smaller ends', behind them, still in cache. By first end, the second
/// ends ran ahead of the pass into memory not yet read, in no order the processor
/// prefetches: at 100k elements the kernel alone ran at ~30 M loads/s on one core, against
/// ~39 M in this order.
pub fn bond_pass_order(ends: &[[u32; 2]]) -> Vec<u32> {
    let mut order: Vec<u32> = (0..ends.len() as u32).collect();
    order.sort_by_key(|&b| {
        let [i, j] = ends[b as usize];
        (i.max(j), i.min(j), b)
    });
    order
}

/// Per block of [`BLOCK`] bonds of `ends`, how many elements, from element 0, have all
/// their bonds in that block or before it: what a bond pass has completed once it has
/// evaluated the block, whatever the order of the bonds.
fn complete_after(n: usize, ends: &[[u32; 2]]) -> Vec<u32> {
    let blocks = ends.len().div_ceil(BLOCK);
    // The last block of each element's bonds (0 for an element without any).
    let mut last = vec![0usize; n];
    for (b, pair) in ends.iter().enumerate() {
        for &e in pair {
            last[e as usize] = last[e as usize].max(b / BLOCK);
        }
    }
    let mut out = vec![0u32; blocks];
    let mut e = 0;
    for (k, slot) in out.iter_mut().enumerate() {
        // Up to the first element that needs a later block.
        while e < n && last[e] <= k {
            e += 1;
        }
        *slot = e as u32;
    }
    out
}

/// The update of the elements a sweeping bond pass has completed: the gather's damping and
/// second half kick, then the next step's kick and drift, into the `_next` arrays.
struct Settle<'a> {
    update: ElementUpdate<'a>,
    vel: &'a [DVec3],
    spin: &'a [DVec3],
    poses_next: &'a mut [ElementPose],
    vel_next: &'a mut [DVec3],
    spin_next: &'a mut [DVec3],
    partials: &'a mut [Partial],
    /// The elements below this are updated.
    done: usize,
    /// Whether the update is still wanted (no bond over its strength, no non-finite load).
    ok: bool,
}

impl Settle<'_> {
    /// Updates the elements from `done` to `upto` from their complete bond sums.
    fn advance_to(
        &mut self,
        upto: usize,
        poses: &[ElementPose],
        force: &[DVec3],
        torque: &[DVec3],
    ) {
        if !self.ok {
            return;
        }
        let (a, damped) = (self.done, self.update.damping != Damping::None);
        for e in a..upto {
            let (f, t) = (force[e], torque[e]);
            if !(f.is_finite() && t.is_finite()) {
                self.ok = false;
                return;
            }
            let out = self
                .update
                .damp_and_kick(e, f, t, self.vel[e], self.spin[e], true);
            let mut pose = poses[e];
            (self.vel_next[e], self.spin_next[e]) = self
                .update
                .kick_drift(e, &mut pose, out.v, out.w, out.ft, out.tt);
            self.poses_next[e] = pose;
            if damped {
                // In the gather's chunks, so that the sums are the same.
                self.partials[e / ELEMENT_CHUNK].dissipated -= out.work;
            }
        }
        self.update
            .rotate(&mut self.poses_next[a..upto], &self.spin_next[a..upto]);
        self.done = upto;
    }
}

/// What the gather reads (all but the element chunk it writes).
struct GatherInputs<'a> {
    stages: Stages,
    update: ElementUpdate<'a>,
    slots: &'a [BondSlot],
    inc: &'a [u32],
    inc_start: &'a [u32],
    scattered: bool,
    bond_internal: &'a [f64],
    contacts_on: bool,
    cforce: &'a [DVec3],
    cinc: &'a [u32],
    cinc_start: &'a [u32],
    radii: &'a [f64],
    refresh_pos: &'a [DVec3],
    poses: &'a [ElementPose],
}

/// The element arrays of one chunk the gather writes.
struct ElementChunk<'a> {
    force: &'a mut [DVec3],
    torque: &'a mut [DVec3],
    fint: &'a mut [DVec3],
    tint: &'a mut [DVec3],
    vel: &'a mut [DVec3],
    spin: &'a mut [DVec3],
}

/// The gather of the elements from `base` on: their loads summed, damped, and the second
/// half kick. `COMMON` is the common step ([`ExplicitSim::gather`]): which stages run is then
/// a constant (sums scattered, kick on, no contacts, nothing measured), and the compiler
/// leaves the others out.
#[inline(always)]
fn gather_chunk<const COMMON: bool>(g: &GatherInputs, base: usize, chunk: ElementChunk) -> Partial {
    let ElementChunk {
        force,
        torque,
        fint,
        tint,
        vel,
        spin,
    } = chunk;
    let GatherInputs {
        slots,
        inc,
        inc_start,
        bond_internal,
        cforce,
        cinc,
        cinc_start,
        radii,
        refresh_pos,
        poses,
        ..
    } = *g;
    let scattered = COMMON || g.scattered;
    let contacts_on = !COMMON && g.contacts_on;
    let damping = g.update.damping;
    let stages = Stages {
        measure: !COMMON && g.stages.measure,
        kick: COMMON || g.stages.kick,
        carry: false,
    };
    let mut p = Partial::default();
    for k in 0..force.len() {
        let e = base + k;
        let (mut f, mut t) = (DVec3::ZERO, DVec3::ZERO);
        let mut internal = 0.0;
        let r2 = if stages.measure {
            1.0 / (radii[e] * radii[e])
        } else {
            0.0
        };
        if scattered {
            (f, t) = (fint[k], tint[k]);
            if stages.measure {
                internal = bond_internal[e];
            }
        }
        let row = if scattered {
            &[][..]
        } else {
            &inc[inc_start[e] as usize..inc_start[e + 1] as usize]
        };
        for &code in row {
            let s = &slots[(code >> 1) as usize];
            // The side alternates unpredictably: no branch on it.
            let side = (code & 1) as usize;
            let (fb, tb) = (s.f2 * SIDE_SIGN[side], s.t[side]);
            f += fb;
            t += tb;
            if stages.measure {
                internal += fb.length_squared() + tb.length_squared() * r2;
            }
        }
        if contacts_on {
            for &code in &cinc[cinc_start[e] as usize..cinc_start[e + 1] as usize] {
                let fc = cforce[(code >> 1) as usize] * SIDE_SIGN[(code & 1) as usize];
                f += fc;
                if stages.measure {
                    internal += fc.length_squared();
                }
            }
            let moved = poses[e].position.distance_squared(refresh_pos[e]);
            p.moved = p.moved.max(moved);
        }
        if !(f.is_finite() && t.is_finite()) && p.bad.is_none() {
            p.bad = Some(e as u32);
        }
        if !scattered {
            fint[k] = f;
            tint[k] = t;
        } else if contacts_on {
            // The serial pass left the bond sums there; the contacts' are
            // added here.
            fint[k] = f;
        }
        let out = g
            .update
            .damp_and_kick(e, f, t, vel[k], spin[k], stages.kick);
        force[k] = out.ft;
        torque[k] = out.tt;
        if stages.kick {
            (vel[k], spin[k]) = (out.v, out.w);
            if damping != Damping::None {
                // (Undamped, the term is a zero that leaves the sum as it was.)
                p.dissipated -= out.work;
            }
            if stages.measure {
                p.unbalanced += out.fu.length_squared() + out.tu.length_squared() * r2;
                p.internal += internal;
            }
        }
    }
    p
}

/// Which of [`ChunkSums`] a bond pass keeps.
#[derive(Clone, Copy)]
struct SumsWanted {
    thermal: bool,
    measure: bool,
    periodic: bool,
}

/// What a bond pass sums over a chunk's bonds besides their loads: the thermal term Σ N κ,
/// the elastic energy (on a measured step) and the virial Σ F₁ ⊗ d (in a periodic cell).
struct ChunkSums {
    thermal: f64,
    energy: f64,
    virial: DMat3,
}

impl Default for ChunkSums {
    /// Zeros (not derived: glam's default matrix is the identity).
    fn default() -> Self {
        Self {
            thermal: 0.0,
            energy: 0.0,
            virial: DMat3::ZERO,
        }
    }
}

impl ChunkSums {
    /// Lane `l` of `out`, bond `b` (`kappa`: the bonds' thermal factors, read only when the
    /// thermal sum is wanted: an elastic step does not stream them).
    #[inline(always)]
    fn add(&mut self, out: &BlockLoads, l: usize, kappa: &[f64], b: usize, wanted: SumsWanted) {
        if wanted.thermal {
            self.thermal += out.axial_force[l] * kappa[b];
        }
        if wanted.measure {
            self.energy += out.energy[l];
        }
        if wanted.periodic {
            self.virial += outer(-out.force2(l), out.chord(l));
        }
    }
}

/// Block `block`'s loads, with the bonds' energies on a measured step (the kernel is faster
/// without them).
#[inline]
fn load_block(
    arrays: &BondArrays,
    block: usize,
    poses: &[ElementPose],
    delta_t: f64,
    measure: bool,
    out: &mut BlockLoads,
) {
    if measure {
        arrays.load_block_with_energy(block, poses, delta_t, out);
    } else {
        arrays.load_block(block, poses, delta_t, out);
    }
}

/// Bond b's two poses, its second end at the image the bond joins (the offset `arrays`
/// hold for it; none in a box).
#[inline]
fn pair_poses(
    poses: &[ElementPose],
    arrays: &BondArrays,
    ends: &[[u32; 2]],
    b: usize,
) -> [ElementPose; 2] {
    let [i, j] = ends[b];
    let mut far = poses[j as usize];
    far.position += arrays.image_offset(b);
    [poses[i as usize], far]
}

/// A contact's chord from its first element to (the image of) its second; `map` is the
/// periodic cell's F, `None` in a box.
#[inline]
fn contact_chord(poses: &[ElementPose], map: Option<DMat3>, c: &ContactPair) -> DVec3 {
    let d = poses[c.ends[1] as usize].position - poses[c.ends[0] as usize].position;
    match map {
        Some(f) => d + f * c.image,
        None => d,
    }
}

#[inline(always)]
fn sign(v: DVec3) -> DVec3 {
    let s = |x: f64| {
        if x > 0.0 {
            1.0
        } else if x < 0.0 {
            -1.0
        } else {
            0.0
        }
    };
    DVec3::new(s(v.x), s(v.y), s(v.z))
}
