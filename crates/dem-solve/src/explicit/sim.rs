//! The simulation: its components, how it is built from a model, what it reports and how a
//! scene is set up. The stepping is in [`super::step`].

use dem_beam::{BeamBond, ElementPose};
use glam::{DMat3, DVec3};

use super::bond_pass::bond_pass_order;
use super::cell::{CellControl, CellState};
use super::contacts::Contacts;
use super::contacts::contact_chord;
use super::counters::Counters;
use super::energy::EnergyAccount;
use super::failure::Damage;
use super::params::{Boundary, CoolingSchedule, Damping, ExplicitParams, Failure};
use super::report::{BrokenBond, Energies};
use super::softening::SofteningState;
use super::state::pair_poses;
use super::state::{
    Bonds, Boundaries, Clock, ElementLoads, ElementProps, ElementState, PassSums, Scratch,
    SetState, Thermal, UpdateSums,
};
use super::timestep::{self, CriticalStep};
use crate::SolveError;
use crate::model::BondedModel;
use crate::periodic::PeriodicModel;

/// What [`ExplicitSim::assemble`] builds a simulation from: a box model's arrays, or a
/// periodic one's with its cell and image shifts.
struct Parts<'a> {
    positions: &'a [DVec3],
    radii: &'a [f64],
    ends: &'a [[u32; 2]],
    beams: &'a [BeamBond],
    /// Each bond's work to failure when it softens (empty: every bond brittle).
    fracture_work: &'a [f64],
    cell: Option<(dem_domain::PeriodicCell, &'a [dem_domain::ImageShift])>,
}

impl<'a> Parts<'a> {
    fn from_box(model: &'a BondedModel) -> Self {
        Self {
            positions: &model.positions,
            radii: &model.radii,
            ends: &model.ends,
            beams: &model.beams,
            fracture_work: &model.fracture_work,
            cell: None,
        }
    }

    fn from_cell(model: &'a PeriodicModel) -> Self {
        Self {
            positions: &model.positions,
            radii: &model.radii,
            ends: &model.ends,
            beams: &model.beams,
            fracture_work: &[],
            cell: Some((model.cell, &model.shifts)),
        }
    }
}

/// An explicit simulation of a bonded sample.
///
/// Its state is a set of components that each own their arrays, struct-of-arrays
/// (the `state` module): the elements' properties, state and loads; the bonds, in the order
/// the bond pass runs them, with the maps to the model's indices; the sums the bond pass and
/// the elements' update leave for the rest of the step; the contacts; the prescribed motions
/// and the temperature; the clock; the energy account; the damage record; the periodic cell,
/// if any.
#[derive(Debug)]
pub struct ExplicitSim {
    pub(super) params: ExplicitParams,
    pub(super) props: ElementProps,
    pub(super) state: ElementState,
    /// The next state a sweeping bond pass writes ([`super::sweep`]), swapped in when it
    /// completes (so that a step it cannot finish starts over from the old one).
    pub(super) next: ElementState,
    pub(super) loads: ElementLoads,
    pub(super) bonds: Bonds,
    pub(super) sums: PassSums,
    pub(super) update_sums: UpdateSums,
    pub(super) contacts: Contacts,
    pub(super) bounds: Boundaries,
    pub(super) thermal: Thermal,
    pub(super) clock: Clock,
    pub(super) account: EnergyAccount,
    pub(super) damage: Damage,
    /// The periodic cell, if the sample is one.
    pub(super) cell: Option<Box<CellState>>,
    /// The softening bonds' state, if any bond softens ([`super::softening`]).
    pub(super) softening: Option<Box<SofteningState>>,
    pub(super) scratch: Scratch,
    /// How the bond pass runs for the current thread count ([`super::split`]).
    pub(super) pass_plan: super::split::PassPlan,
    pub(super) counters: Counters,
    /// The checkpoint schedule and the run loop's position ([`super::checkpoint`]).
    pub(super) checkpoints: super::checkpoint::CheckpointState,
}

impl ExplicitSim {
    /// A simulation of `model` at rest in its reference state at ΔT = 0, with per-element
    /// densities `density` (kg/m³).
    pub fn new(
        model: &BondedModel,
        density: &[f64],
        params: ExplicitParams,
    ) -> Result<Self, SolveError> {
        Self::assemble(Parts::from_box(model), density, params)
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
        Self::assemble(Parts::from_cell(model), density, params)
    }

    fn assemble(
        model: Parts<'_>,
        density: &[f64],
        params: ExplicitParams,
    ) -> Result<Self, SolveError> {
        params.validate()?;
        let n = model.positions.len();
        if density.len() != n {
            return Err(SolveError::LengthMismatch {
                what: "densities",
                expected: n,
                got: density.len(),
            });
        }
        if let Some((e, rho)) = density
            .iter()
            .enumerate()
            .find(|(_, r)| !(r.is_finite() && **r > 0.0))
        {
            return Err(SolveError::ElementValueOutOfRange {
                element: e,
                name: "density",
                value: *rho,
                expected: "finite and > 0 kg/m³",
            });
        }
        let props = ElementProps::new(model.positions, model.radii, density, params.mass_scaling);
        let state = ElementState::at_rest(model.positions);
        // The bonds in the order the bond pass runs them; the API speaks the model's indices.
        let bond_of = bond_pass_order(model.ends);
        let ends: Vec<[u32; 2]> = bond_of.iter().map(|&b| model.ends[b as usize]).collect();
        let beams: Vec<BeamBond> = bond_of.iter().map(|&b| model.beams[b as usize]).collect();
        // Bonds that cross a face, with their reference offset s_b∘L₀ (the world offset of
        // their second end while the cell is undeformed).
        let crossing: Option<Vec<(u32, DVec3)>> = model.cell.map(|(cell, shifts)| {
            bond_of
                .iter()
                .enumerate()
                .filter(|&(_, &b)| shifts[b as usize] != [0; 3])
                .map(|(k, &b)| (k as u32, cell.offset(shifts[b as usize])))
                .collect()
        });
        if !model.fracture_work.is_empty() && model.fracture_work.len() != model.ends.len() {
            return Err(SolveError::LengthMismatch {
                what: "fracture works",
                expected: model.ends.len(),
                got: model.fracture_work.len(),
            });
        }
        let softening = model.fracture_work.iter().any(|&w| w > 0.0).then(|| {
            Box::new(SofteningState::new(
                bond_of
                    .iter()
                    .map(|&b| model.fracture_work[b as usize])
                    .collect(),
            ))
        });
        let bonds = Bonds::new(n, model.ends, bond_of, ends, beams, crossing.as_deref());
        let bond_rows = timestep::gershgorin_rows(
            n,
            |b| bonds.pair_poses(&state.poses, b),
            &props.mass,
            &props.inertia,
            &bonds.ends,
            &bonds.beams,
            None,
            0.0,
        );
        let clock = Clock::new(params.time_step, bond_rows, !bonds.ends.is_empty())?;
        let cell = model.cell.zip(crossing).map(|((cell, _), crossing)| {
            Box::new(CellState::new(cell, crossing, &bonds, model.positions))
        });
        let mut sim = Self {
            contacts: Contacts::new(&bonds, &props.radii, params.contact.margin),
            account: EnergyAccount::new(&bonds.beams),
            sums: PassSums::new(n, bonds.len()),
            update_sums: UpdateSums::new(n),
            next: ElementState::at_rest(&vec![DVec3::ZERO; n]),
            loads: ElementLoads::new(n),
            bounds: Boundaries::new(n),
            thermal: Thermal::default(),
            damage: Damage::default(),
            scratch: Scratch::default(),
            pass_plan: super::split::PassPlan::serial(),
            counters: Counters::default(),
            checkpoints: Default::default(),
            params,
            props,
            state,
            bonds,
            clock,
            cell,
            softening,
        };
        sim.rebase_energy();
        Ok(sim)
    }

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
    /// [`SolveError::NotPeriodic`] for a box, [`SolveError::OutOfRange`] for a gain outside
    /// (0, 1].
    pub fn set_cell_control(&mut self, control: CellControl) -> Result<(), SolveError> {
        let Some(cell) = self.cell.as_mut() else {
            return Err(SolveError::NotPeriodic {
                operation: "a cell control",
            });
        };
        if let CellControl::FreeStress { gain } = control
            && !(gain > 0.0 && gain <= 1.0)
        {
            return Err(SolveError::OutOfRange {
                name: "CellControl::FreeStress::gain",
                value: gain,
                expected: "in (0, 1]",
            });
        }
        cell.control = control;
        Ok(())
    }

    /// The time step, s.
    pub fn time_step(&self) -> f64 {
        self.clock.dt
    }

    /// The Gershgorin bound the automatic step came from (`None` without bonds).
    pub fn critical_step(&self) -> Option<CriticalStep> {
        self.clock.critical
    }

    /// Steps done.
    pub fn steps(&self) -> u64 {
        self.clock.step
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.clock.time
    }

    /// Current temperature change from the reference, K.
    pub fn delta_t(&self) -> f64 {
        self.thermal.delta_t
    }

    /// Element poses.
    pub fn poses(&self) -> &[ElementPose] {
        &self.state.poses
    }

    /// Element velocities, m/s.
    pub fn velocities(&self) -> &[DVec3] {
        &self.state.velocity
    }

    /// Element spins, rad/s.
    pub fn spins(&self) -> &[DVec3] {
        &self.state.spin
    }

    /// Displacement of each element from the reference, m.
    pub fn displacements(&self) -> Vec<DVec3> {
        self.state
            .poses
            .iter()
            .zip(&self.props.reference)
            .map(|(p, r)| p.position - *r)
            .collect()
    }

    /// Element masses, kg (mass scaling included).
    pub fn masses(&self) -> &[f64] {
        &self.props.mass
    }

    /// Whether each bond is still live, by the model's bond index.
    pub fn alive(&self) -> &[bool] {
        &self.bonds.index.alive
    }

    /// Number of live bonds.
    pub fn live_bonds(&self) -> usize {
        self.bonds.live
    }

    /// The kinetic-energy and unbalanced-force ratios of the last equilibrium check (every
    /// `check_interval` steps; [`crate::RunReport`] documents both).
    pub fn equilibrium_ratios(&self) -> (f64, f64) {
        self.account.last_ratios
    }

    /// Each bond's axial force, N (tension positive), and failure ratio under `criterion`
    /// (its failure stress over its strength, 1 at failure) in the current state, by the
    /// model's bond index; both 0 for a broken bond.
    pub fn bond_loads(&self, criterion: dem_beam::FailureCriterion) -> (Vec<f64>, Vec<f64>) {
        use rayon::prelude::*;
        let dt = self.thermal.delta_t;
        // The components read, not the whole simulation (its checkpoint sink is not Sync).
        let (bonds, poses) = (&self.bonds, &self.state.poses);
        let softening = self.softening.as_deref();
        (0..bonds.index.ends.len())
            .into_par_iter()
            .map(|b| {
                if !bonds.index.alive[b] {
                    return (0.0, 0.0);
                }
                let k = bonds.index.position_of[b] as usize;
                let beam = &bonds.beams[k];
                let load = beam.load(bonds.pair_poses(poses, k), dt);
                let phi = softening.map_or(1.0, |s| s.factor[k]);
                (
                    phi * load.axial_force,
                    phi * beam.failure_ratio(&load, criterion),
                )
            })
            .unzip()
    }

    /// Each bond's secant stiffness factor φ by the model's bond index: 1 for a bond that
    /// has not softened (and in a simulation without softening), 0 for one broken by
    /// softening (the solver's `softening` module). What a frozen test of the damaged
    /// sample scales its beams by ([`BondedModel::with_secant_stiffness`]).
    pub fn stiffness_factors(&self) -> Vec<f64> {
        let index = &self.bonds.index;
        match &self.softening {
            None => vec![1.0; index.ends.len()],
            Some(s) => (0..index.ends.len())
                .map(|b| s.factor[index.position_of[b] as usize])
                .collect(),
        }
    }

    /// The energy released by softening bonds, and at the final break of softened ones, J
    /// (part of [`Energies::released`]; 0 without softening).
    pub fn fracture_dissipation(&self) -> f64 {
        self.softening.as_ref().map_or(0.0, |s| s.dissipated)
    }

    /// Whether any bond of this simulation softens (the model has fracture works).
    pub fn fracture_softens(&self) -> bool {
        self.softening.is_some()
    }

    /// How many bonds are softening now (past their strength, not yet broken).
    pub fn softening_bonds(&self) -> usize {
        self.softening.as_ref().map_or(0, |s| s.active.len())
    }

    /// Broken bonds in the order they broke.
    pub fn broken_bonds(&self) -> &[BrokenBond] {
        &self.damage.broken
    }

    /// Broken-bond counts by class, from a per-bond class array (0 matrix, 1 inclusion,
    /// 2 interface; other values are not counted).
    pub fn broken_by_class(&self, class: &[u8]) -> Result<[usize; 3], SolveError> {
        if class.len() != self.bonds.ends.len() {
            return Err(SolveError::LengthMismatch {
                what: "bond classes",
                expected: self.bonds.ends.len(),
                got: class.len(),
            });
        }
        let mut counts = [0; 3];
        for b in &self.damage.broken {
            if let Some(c) = counts.get_mut(class[b.bond as usize] as usize) {
                *c += 1;
            }
        }
        Ok(counts)
    }

    /// The two elements of each bond, by the model's bond index.
    pub fn ends(&self) -> &[[u32; 2]] {
        &self.bonds.index.ends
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
        self.state.poses.iter().zip(&self.props.radii).fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), (p, r)| (lo.min(p.position - *r), hi.max(p.position + *r)),
        )
    }

    /// Connected components of the live-bond graph: an id per element (numbered by smallest
    /// element) and the number of components.
    pub fn live_components(&self) -> (Vec<u32>, usize) {
        crate::model::bond_components(
            self.state.poses.len(),
            &self.bonds.ends,
            Some(&self.bonds.alive),
        )
    }

    /// Number of contact pairs currently listed.
    pub fn contact_pairs(&self) -> usize {
        self.contacts.pairs.len()
    }

    /// The reaction (force the constraint supplies: three force components, N, three torque
    /// components, N·m) on the prescribed DOFs of boundary set `set`; zero on free DOFs.
    pub fn reaction(&self, set: usize) -> [f64; 6] {
        self.bounds.sets[set].reaction
    }

    /// The sum of the internal (bond + contact) forces and torques on `elements`, N and N·m.
    pub fn internal_load(&mut self, elements: &[u32]) -> (DVec3, DVec3) {
        self.ensure_forces();
        elements
            .iter()
            .fold((DVec3::ZERO, DVec3::ZERO), |(f, t), &e| {
                (
                    f + self.loads.internal_force[e as usize],
                    t + self.loads.internal_torque[e as usize],
                )
            })
    }

    /// The current energy account (elastic energies recomputed now).
    pub fn energies(&mut self) -> Energies {
        self.ensure_forces();
        if self.account.rebase_pending {
            self.rebase_energy();
        }
        self.measure_energy();
        self.account.energy
    }

    /// Mean position of `set` along `axis`, m.
    pub fn mean_position(&self, set: &[u32], axis: usize) -> f64 {
        set.iter()
            .map(|&e| self.state.poses[e as usize].position[axis])
            .sum::<f64>()
            / set.len() as f64
    }

    /// How many times contacts made the automatic time step smaller.
    pub fn time_step_reductions(&self) -> usize {
        self.clock.reductions
    }

    /// The Love–Weber (virial) stress of each element, Pa:
    /// σ_i = (1/V_i) Σ_j ½(l_ij ⊗ f_ij + f_ij ⊗ l_ij), with l_ij from the centre of i to the
    /// bond's segment joint (or the contact point, split in the ratio of the radii), f_ij the
    /// force on i, and V_i = 4/3 π R_i³ / φ ([`ExplicitParams::packing_fraction`]).
    /// Tension positive.
    pub fn element_stress(&mut self) -> Vec<DMat3> {
        self.ensure_forces();
        self.refresh_slots();
        let n = self.state.poses.len();
        let mut sigma = vec![DMat3::ZERO; n];
        let sym = |l: DVec3, f: DVec3| {
            let a = DMat3::from_cols(l * f.x, l * f.y, l * f.z);
            (a + a.transpose()) * 0.5
        };
        let mut add = |i: usize, j: usize, d: DVec3, f_on_j: DVec3| {
            let (ri, rj) = (self.props.radii[i], self.props.radii[j]);
            let li = d * (ri / (ri + rj));
            let lj = -d * (rj / (ri + rj));
            sigma[i] += sym(li, -f_on_j);
            sigma[j] += sym(lj, f_on_j);
        };
        for (b, &[i, j]) in self.bonds.ends.iter().enumerate() {
            if self.bonds.alive[b] {
                let [p1, p2] =
                    pair_poses(&self.state.poses, &self.bonds.arrays, &self.bonds.ends, b);
                add(
                    i as usize,
                    j as usize,
                    p2.position - p1.position,
                    self.sums.slots[b].f2,
                );
            }
        }
        if self.contacts.on {
            let map = self.cell.as_ref().map(|c| c.map);
            for (c, p) in self.contacts.pairs.iter().enumerate() {
                add(
                    p.ends[0] as usize,
                    p.ends[1] as usize,
                    contact_chord(&self.state.poses, map, p),
                    self.contacts.force[c],
                );
            }
        }
        for (i, s) in sigma.iter_mut().enumerate() {
            let v = 4.0 / 3.0 * std::f64::consts::PI * self.props.radii[i].powi(3)
                / self.params.packing_fraction;
            *s *= 1.0 / v;
        }
        sigma
    }

    /// The stage timers ([`Counters`]): zero unless [`ExplicitSim::enable_counters`] was
    /// called.
    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// Starts timing the stages of every step from now on (the sums go on from where they
    /// are; [`ExplicitSim::reset_counters`] zeroes them).
    pub fn enable_counters(&mut self) {
        self.counters.enable();
    }

    /// Stops timing the stages (the sums are kept).
    pub fn disable_counters(&mut self) {
        self.counters.disable();
    }

    /// Zeroes the stage timers.
    pub fn reset_counters(&mut self) {
        self.counters.reset();
    }

    /// Sets the velocity and spin of element `e` (the energy account is rebased before the next step).
    pub fn set_velocity(&mut self, e: usize, velocity: DVec3, spin: DVec3) {
        self.state.velocity[e] = velocity;
        self.state.spin[e] = spin;
        self.account.rebase_pending = true;
    }

    /// Moves element `e` to `pose` (the energy account is rebased before the next step).
    pub fn set_pose(&mut self, e: usize, pose: ElementPose) {
        self.state.poses[e] = pose;
        self.loads.stale = true;
        self.account.rebase_pending = true;
    }

    /// Attaches a prescribed motion to a boundary set; returns its index for
    /// [`ExplicitSim::reaction`]. An element may belong to one set only.
    pub fn prescribe(&mut self, boundary: Boundary) -> Result<usize, SolveError> {
        let id = self.bounds.sets.len();
        let mut mask = 0u8;
        for (d, &on) in boundary.dofs.iter().enumerate() {
            if on {
                mask |= 1 << d;
            }
        }
        for &e in &boundary.elements {
            let e = e as usize;
            if e >= self.state.poses.len() {
                return Err(SolveError::NoSuchElement {
                    element: e,
                    elements: self.state.poses.len(),
                });
            }
            if self.bounds.set_of[e] != u32::MAX && self.bounds.mask[e] != 0 {
                return Err(SolveError::ElementInTwoSets {
                    element: e,
                    set: self.bounds.set_of[e] as usize,
                });
            }
        }
        for &e in &boundary.elements {
            let e = e as usize;
            self.bounds.set_of[e] = id as u32;
            self.bounds.mask[e] = mask;
            self.bounds.anchor[e] = self.state.poses[e].position;
            for d in 0..3 {
                if mask & (1 << d) != 0 {
                    self.state.velocity[e][d] = 0.0;
                }
                if mask & (8 << d) != 0 {
                    self.state.spin[e][d] = 0.0;
                }
            }
        }
        let now = boundary.motion.eval(0.0);
        for &e in &boundary.elements {
            for d in 0..3 {
                if mask & (1 << d) != 0 {
                    self.state.velocity[e as usize][d] = now[1][d];
                }
                if mask & (8 << d) != 0 {
                    self.state.spin[e as usize][d] = now[1][3 + d];
                }
            }
        }
        self.bounds.sets.push(SetState {
            boundary,
            mask,
            t0: self.clock.time,
            now,
            half_rate: now[1],
            ahead: [now[0], now[1]],
            reaction: [0.0; 6],
            prev_u: now[0],
            prev_reaction: [0.0; 6],
        });
        self.account.rebase_pending = true;
        self.loads.stale = true;
        Ok(id)
    }

    /// Releases all boundary sets (their elements become free).
    pub fn clear_boundaries(&mut self) {
        self.bounds.sets.clear();
        self.bounds.mask.fill(0);
        self.bounds.set_of.fill(u32::MAX);
    }

    /// Attaches a temperature schedule starting now; the jump of ΔT to the schedule's start
    /// (if any) is counted as thermal work.
    pub fn set_temperature(&mut self, schedule: CoolingSchedule) -> Result<(), SolveError> {
        schedule.validate()?;
        let before = self.bond_energy() + self.contact_energy();
        self.thermal.delta_t = schedule.delta_t(0.0);
        let after = self.bond_energy() + self.contact_energy();
        self.account.energy.thermal_work += after - before;
        self.thermal.schedule = Some((schedule, self.clock.time));
        self.loads.stale = true;
        Ok(())
    }

    /// Holds the temperature change at its current value (drops the schedule).
    pub fn hold_temperature(&mut self) {
        self.thermal.schedule = None;
    }

    /// Whether the temperature schedule has reached its end (true without schedule).
    pub fn temperature_done(&self) -> bool {
        self.thermal
            .schedule
            .is_none_or(|(s, t0)| self.clock.time - t0 >= s.duration())
    }

    /// Sets the failure mode (e.g. [`Failure::Frozen`] for a tensile test of a damaged
    /// sample).
    ///
    /// # Errors
    /// [`SolveError::OutOfRange`] as [`Failure::validate`]; the mode is then unchanged.
    pub fn set_failure(&mut self, failure: Failure) -> Result<(), SolveError> {
        failure.validate()?;
        self.params.failure = failure;
        Ok(())
    }

    /// Sets the damping.
    ///
    /// # Errors
    /// [`SolveError::OutOfRange`] as [`Damping::validate`]; the damping is then unchanged.
    pub fn set_damping(&mut self, damping: Damping) -> Result<(), SolveError> {
        damping.validate()?;
        self.params.damping = damping;
        Ok(())
    }

    /// Sets up a quasi-static cooling (or heating) from `start_c` to `end_c` °C over
    /// `ramp_steps` time steps, stress-free at `start_c`: local damping α = 0.7 for the
    /// quasi-static ramp with a weak viscous part, 2·10⁻³ ω_max, that also stops fragments
    /// that break free (no force acts on them), and the schedule at the constant rate
    /// |ΔT| / (`ramp_steps` Δt). This is the cooling of the `cooling` and `volume_fraction`
    /// experiments.
    ///
    /// # Errors
    /// [`SolveError::OutOfRange`] as [`ExplicitSim::set_temperature`] (e.g. `ramp_steps`
    /// 0 with `start_c` ≠ `end_c`).
    pub fn set_quasi_static_cooling(
        &mut self,
        start_c: f64,
        end_c: f64,
        ramp_steps: u64,
    ) -> Result<(), SolveError> {
        let omega = self.critical_step().map_or(0.0, |c| c.omega_max);
        self.set_damping(Damping::Combined {
            alpha: 0.7,
            coefficient: 2e-3 * omega,
        })?;
        let dt = self.time_step();
        self.set_temperature(CoolingSchedule {
            start: start_c,
            end: end_c,
            rate: (end_c - start_c).abs() / (ramp_steps as f64 * dt),
            reference: start_c,
        })
    }

    /// A strain gauge for the damage records: ε = (⟨x⟩_hi − ⟨x⟩_lo)/L₀ − 1 along `axis`,
    /// with L₀ the current distance of the mean positions.
    pub fn set_strain_gauge(&mut self, axis: usize, lo: Vec<u32>, hi: Vec<u32>) {
        let l0 = self.mean_position(&hi, axis) - self.mean_position(&lo, axis);
        self.damage.gauge = Some((axis, lo, hi, l0));
    }

    /// The gauge strain, if a gauge is set.
    pub fn gauge_strain(&self) -> Option<f64> {
        self.damage.gauge.as_ref().map(|(a, lo, hi, l0)| {
            (self.mean_position(hi, *a) - self.mean_position(lo, *a)) / l0 - 1.0
        })
    }

    /// Removes bonds by hand (e.g. to start from a damaged sample), recorded with ratio 1.
    pub fn break_bonds(&mut self, bonds: &[u32]) {
        self.ensure_forces();
        for &b in bonds {
            let b = self.bonds.index.position_of[b as usize];
            if self.bonds.alive[b as usize] {
                self.remove_bond(b, 1.0);
            }
        }
        self.loads.stale = true;
    }
}
