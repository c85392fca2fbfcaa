//! The state of an explicit simulation, as components that each own their arrays: the stages
//! of a step borrow the parts they read and write, disjoint, instead of the whole simulation.
//!
//! - [`ElementProps`]: what each element is (radius, reference position, masses); fixed.
//! - [`ElementState`]: poses, velocities and spins, what the integrator advances (a second
//!   one is the double buffer of the sweep, [`super::sweep`]).
//! - [`ElementLoads`]: the per-element sums of a force evaluation.
//! - [`Bonds`]: the bonds in the order the bond pass runs them, their force-law arrays and
//!   incidence, and the maps to the model's bond indices that the API speaks.
//! - [`PassSums`]: what the bond pass and the gather leave for the rest of the step.
//! - [`Boundaries`], [`Thermal`]: the loads (prescribed motions, the temperature history).
//! - [`Clock`]: time, step count and time step.
//! - [`Scratch`]: buffers reused between steps, no meaning across them.
//!
//! The contacts ([`super::contacts::Contacts`]), the energy account
//! ([`super::energy::EnergyAccount`]), the damage record ([`super::failure::Damage`]) and the
//! periodic cell ([`super::cell::CellState`]) live beside the stages that own them.

use dem_beam::{BLOCK, BeamBond, BondArrays, ElementPose};
use glam::{DMat3, DVec3};

use super::params::{Boundary, CoolingSchedule, TimeStep};
use super::timestep::{self, CriticalStep};
use super::{BOND_CHUNK, ELEMENT_CHUNK};
use crate::SolveError;

/// What each element is: fixed for the life of a simulation.
#[derive(Debug)]
pub(super) struct ElementProps {
    /// Radii, m.
    pub(super) radii: Vec<f64>,
    /// Reference positions, m (what displacements are measured from).
    pub(super) reference: Vec<DVec3>,
    /// Masses, kg (mass scaling included), and their inverses.
    pub(super) mass: Vec<f64>,
    pub(super) inv_mass: Vec<f64>,
    /// Moments of inertia 2/5 m R², kg·m², and their inverses.
    pub(super) inertia: Vec<f64>,
    pub(super) inv_inertia: Vec<f64>,
}

impl ElementProps {
    /// Spheres of `radii` at `positions`, of densities `density` (kg/m³, already checked)
    /// and masses scaled by `mass_scaling`.
    pub(super) fn new(
        positions: &[DVec3],
        radii: &[f64],
        density: &[f64],
        mass_scaling: f64,
    ) -> Self {
        let n = positions.len();
        let mass: Vec<f64> = (0..n)
            .map(|i| {
                mass_scaling * density[i] * 4.0 / 3.0 * std::f64::consts::PI * radii[i].powi(3)
            })
            .collect();
        let inertia: Vec<f64> = (0..n)
            .map(|i| 0.4 * mass[i] * radii[i] * radii[i])
            .collect();
        Self {
            radii: radii.to_vec(),
            reference: positions.to_vec(),
            inv_mass: mass.iter().map(|m| 1.0 / m).collect(),
            inv_inertia: inertia.iter().map(|m| 1.0 / m).collect(),
            mass,
            inertia,
        }
    }
}

/// What the integrator advances: each element's pose, velocity (m/s) and spin (rad/s).
#[derive(Debug)]
pub(super) struct ElementState {
    pub(super) poses: Vec<ElementPose>,
    pub(super) velocity: Vec<DVec3>,
    pub(super) spin: Vec<DVec3>,
}

impl ElementState {
    /// At rest at `positions`, in the identity orientation.
    pub(super) fn at_rest(positions: &[DVec3]) -> Self {
        let n = positions.len();
        Self {
            poses: positions.iter().map(|&p| ElementPose::at(p)).collect(),
            velocity: vec![DVec3::ZERO; n],
            spin: vec![DVec3::ZERO; n],
        }
    }
}

/// The per-element sums of a force evaluation.
#[derive(Debug)]
pub(super) struct ElementLoads {
    /// The damped loads the next kick uses, N and N·m.
    pub(super) force: Vec<DVec3>,
    pub(super) torque: Vec<DVec3>,
    /// The bond and contact loads before damping (what reactions and stresses are made of).
    pub(super) internal_force: Vec<DVec3>,
    pub(super) internal_torque: Vec<DVec3>,
    /// Whether the loads are out of date with the state (after an edit by hand).
    pub(super) stale: bool,
}

impl ElementLoads {
    /// Zero loads for `n` elements, to be computed before the first step.
    pub(super) fn new(n: usize) -> Self {
        Self {
            force: vec![DVec3::ZERO; n],
            torque: vec![DVec3::ZERO; n],
            internal_force: vec![DVec3::ZERO; n],
            internal_torque: vec![DVec3::ZERO; n],
            stale: true,
        }
    }
}

/// The bonds, in the order the bond pass runs them ([`super::bond_pass::bond_pass_order`]),
/// with what the API needs to speak of them by the model's indices.
#[derive(Debug)]
pub(super) struct Bonds {
    /// The two elements of each bond.
    pub(super) ends: Vec<[u32; 2]>,
    pub(super) beams: Vec<BeamBond>,
    /// The force-law data the block kernel streams.
    pub(super) arrays: BondArrays,
    /// Whether each bond is still live.
    pub(super) alive: Vec<bool>,
    /// Each bond's d(free length)/dΔT, m/K: its thermal work per unit axial force.
    pub(super) kappa: Vec<f64>,
    /// CSR incidence: element e's bonds are `incidence[inc_start[e]..inc_start[e + 1]]`,
    /// each coded `bond << 1 | side`, in bond order.
    pub(super) inc_start: Vec<u32>,
    pub(super) incidence: Vec<u32>,
    /// Per block of bonds, how many elements (from the first) have all their bonds in it
    /// or before it: complete once a bond pass has gone past it.
    pub(super) complete_after: Vec<u32>,
    /// The number of live bonds.
    pub(super) live: usize,
    /// The model's view of the bonds.
    pub(super) index: ModelIndex,
}

/// The bonds by the model's index, which the API speaks whatever order the pass keeps.
#[derive(Debug)]
pub(super) struct ModelIndex {
    /// The model's index of each bond in pass order, and the reverse.
    pub(super) bond_of: Vec<u32>,
    pub(super) position_of: Vec<u32>,
    /// The live flags and the ends by the model's bond index, for the API's slices.
    pub(super) alive: Vec<bool>,
    pub(super) ends: Vec<[u32; 2]>,
}

impl Bonds {
    /// The bonds `ends` with their beams, run in `bond_of` order, among `n` elements; in a
    /// periodic cell, `crossing` lists the bonds (by position here) that cross a face with
    /// their reference image offsets.
    pub(super) fn new(
        n: usize,
        model_ends: &[[u32; 2]],
        bond_of: Vec<u32>,
        ends: Vec<[u32; 2]>,
        beams: Vec<BeamBond>,
        crossing: Option<&[(u32, DVec3)]>,
    ) -> Self {
        let nb = ends.len();
        let mut position_of = vec![0u32; nb];
        for (k, &b) in bond_of.iter().enumerate() {
            position_of[b as usize] = k as u32;
        }
        let mut arrays = BondArrays::new(&beams, &ends);
        if let Some(crossing) = crossing {
            arrays.set_image_offsets(crossing.iter().map(|&(b, o)| (b as usize, o)));
        }
        let (inc_start, incidence) = incidence(n, &ends);
        Self {
            complete_after: complete_after(n, &ends),
            kappa: beams.iter().map(|b| b.free_length_per_kelvin()).collect(),
            alive: vec![true; nb],
            live: nb,
            index: ModelIndex {
                alive: vec![true; nb],
                ends: model_ends.to_vec(),
                bond_of,
                position_of,
            },
            arrays,
            inc_start,
            incidence,
            ends,
            beams,
        }
    }

    /// The number of bonds, live or broken.
    pub(super) fn len(&self) -> usize {
        self.ends.len()
    }

    /// Bond b's two poses, its second end at the image the bond joins (the offset the
    /// arrays hold for it; none in a box).
    #[inline]
    pub(super) fn pair_poses(&self, poses: &[ElementPose], b: usize) -> [ElementPose; 2] {
        pair_poses(poses, &self.arrays, &self.ends, b)
    }
}

/// Bond b's two poses, its second end at the image the bond joins (the offset `arrays`
/// hold for it; none in a box): for the passes that borrow the arrays apart.
#[inline]
pub(super) fn pair_poses(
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

/// The CSR incidence of `ends` over `n` elements, in bond order within each element.
fn incidence(n: usize, ends: &[[u32; 2]]) -> (Vec<u32>, Vec<u32>) {
    let mut start = vec![0u32; n + 1];
    for &[i, j] in ends {
        start[i as usize + 1] += 1;
        start[j as usize + 1] += 1;
    }
    for e in 0..n {
        start[e + 1] += start[e];
    }
    let mut fill = start.clone();
    let mut codes = vec![0u32; 2 * ends.len()];
    for (b, &[i, j]) in ends.iter().enumerate() {
        for (side, e) in [i, j].into_iter().enumerate() {
            codes[fill[e as usize] as usize] = ((b as u32) << 1) | side as u32;
            fill[e as usize] += 1;
        }
    }
    (start, codes)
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

/// A bond's loads: force on element 2 (element 1 gets −f2) and the torque on each end,
/// indexed by side so that the gather picks one without a branch.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct BondSlot {
    pub(super) f2: DVec3,
    pub(super) t: [DVec3; 2],
}

/// The sign of a bond's f2 on the element at `side` of it.
pub(super) const SIDE_SIGN: [f64; 2] = [-1.0, 1.0];

/// What the elements' update of one chunk sums for the rest of the step.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Partial {
    pub(super) dissipated: f64,
    pub(super) unbalanced: f64,
    pub(super) internal: f64,
    pub(super) moved: f64,
    pub(super) bad: Option<u32>,
}

/// What the bond pass leaves for the gather and the rest of the step.
#[derive(Debug)]
pub(super) struct PassSums {
    /// Each bond's loads, written by the parallel bond pass for the gather.
    pub(super) slots: Vec<BondSlot>,
    /// Whether `slots` hold the loads of the current state; not after a serial bond pass,
    /// which adds the loads straight into the elements' sums.
    pub(super) slots_current: bool,
    /// Whether the element loads' internal sums (and, on a measured step, `bond_internal`)
    /// hold the bond sums of the last bond pass, for the gather to start from.
    pub(super) scattered: bool,
    /// Per bond chunk: the thermal sum Σ N κ, the largest failure ratio and (on a measured
    /// step) the elastic energy of its live bonds.
    pub(super) bond_chunks: Vec<[f64; 3]>,
    /// Per bond chunk, Σ F₁ ⊗ d of its live bonds: filled in a periodic cell only.
    pub(super) bond_virial: Vec<DMat3>,
    /// The bonds' elastic energy the last bond pass of a measured step summed, for the
    /// energy check that follows it (taken by it; `None` when bonds broke since).
    pub(super) bond_energy: Option<f64>,
    /// Per element: Σ |f|² + |t|²/R² over its bonds, on a measured step of a serial pass.
    pub(super) bond_internal: Vec<f64>,
}

/// What the elements' update (the gather, or the sweep) sums for the rest of the step.
#[derive(Debug)]
pub(super) struct UpdateSums {
    /// Per element chunk, what its update summed.
    pub(super) chunks: Vec<Partial>,
}

impl UpdateSums {
    /// Empty sums for `n` elements.
    pub(super) fn new(n: usize) -> Self {
        Self {
            chunks: vec![Partial::default(); n.div_ceil(ELEMENT_CHUNK)],
        }
    }
}

impl PassSums {
    /// Empty sums for `n` elements and `nb` bonds.
    pub(super) fn new(n: usize, nb: usize) -> Self {
        Self {
            slots: vec![BondSlot::default(); nb],
            slots_current: false,
            scattered: false,
            bond_chunks: vec![[0.0; 3]; nb.div_ceil(BOND_CHUNK)],
            bond_virial: vec![DMat3::ZERO; nb.div_ceil(BOND_CHUNK)],
            bond_energy: None,
            bond_internal: vec![0.0; n],
        }
    }
}

/// A boundary set's prescribed motion as the steps evaluate it.
#[derive(Clone, Debug)]
pub(super) struct SetState {
    pub(super) boundary: Boundary,
    pub(super) mask: u8,
    pub(super) t0: f64,
    /// (u, u̇, ü) at the last evaluated time.
    pub(super) now: [[f64; 6]; 3],
    /// Mean rate over the current step, (u(t_new) − u(t_old))/dt.
    pub(super) half_rate: [f64; 6],
    /// The next step's u(t_new) and mean rate, for a bond pass that runs its kick and
    /// drift ([`super::step::Stages::carry`]).
    pub(super) ahead: [[f64; 6]; 2],
    pub(super) reaction: [f64; 6],
    pub(super) prev_u: [f64; 6],
    pub(super) prev_reaction: [f64; 6],
}

/// The prescribed motions: the boundary sets, and per element which of its DOFs one of
/// them prescribes.
#[derive(Debug)]
pub(super) struct Boundaries {
    pub(super) sets: Vec<SetState>,
    /// Per element, the prescribed DOFs as bits (translations 0..3, rotations 3..6).
    pub(super) mask: Vec<u8>,
    /// Per element, its set (`u32::MAX`: none).
    pub(super) set_of: Vec<u32>,
    /// Per element, its position when its set was attached.
    pub(super) anchor: Vec<DVec3>,
}

impl Boundaries {
    /// No prescribed motion on `n` elements.
    pub(super) fn new(n: usize) -> Self {
        Self {
            sets: Vec::new(),
            mask: vec![0; n],
            set_of: vec![u32::MAX; n],
            anchor: vec![DVec3::ZERO; n],
        }
    }
}

/// The temperature history and what the thermal work is integrated from.
#[derive(Debug, Default)]
pub(super) struct Thermal {
    /// The schedule and the time it was attached.
    pub(super) schedule: Option<(CoolingSchedule, f64)>,
    /// The current ΔT from the stress-free reference, K.
    pub(super) delta_t: f64,
    /// Σ N κ over bonds and contacts at the last step (the thermal work's integrand).
    pub(super) sum: f64,
}

/// Time, step count and the time step.
#[derive(Debug)]
pub(super) struct Clock {
    /// The time step, s.
    pub(super) dt: f64,
    /// The Gershgorin bound of the reference bonds (`None` without bonds).
    pub(super) critical: Option<CriticalStep>,
    /// The bonds' Gershgorin rows, kept for the contacts' update of the bound.
    pub(super) bond_rows: Vec<[f64; 6]>,
    /// How many times contacts made the automatic time step smaller.
    pub(super) reductions: usize,
    pub(super) step: u64,
    /// Simulated time, s.
    pub(super) time: f64,
    /// Whether the last step ran the next one's kick and drift
    /// ([`super::step::Stages::carry`]): only between two steps of one run loop.
    pub(super) carried: bool,
}

/// Buffers reused between steps.
#[derive(Debug, Default)]
pub(super) struct Scratch {
    pub(super) sums: Vec<f64>,
    pub(super) pairs: Vec<[f64; 2]>,
}

impl Clock {
    /// At time zero, with the time step `choice` over the bonds' Gershgorin `bond_rows`
    /// (`has_bonds`: whether there is a bond to take an automatic step from).
    pub(super) fn new(
        choice: TimeStep,
        bond_rows: Vec<[f64; 6]>,
        has_bonds: bool,
    ) -> Result<Self, SolveError> {
        let critical = has_bonds.then(|| timestep::bound_from_rows(&bond_rows));
        choice.validate()?;
        let dt = match choice {
            TimeStep::Fixed(dt) => dt,
            TimeStep::Auto { safety } => match critical {
                Some(c) => safety * c.limit,
                None => {
                    return Err(SolveError::NoBondForTimeStep);
                }
            },
        };
        Ok(Self {
            dt,
            critical,
            bond_rows,
            reductions: 0,
            step: 0,
            time: 0.0,
            carried: false,
        })
    }
}

// Checkpoints ([`super::checkpoint`]): each component writes and reads its dynamic part.

use super::checkpoint::{CheckpointProblem, Reader, Writer};

impl ElementState {
    pub(super) fn save(&self, w: &mut Writer) {
        w.len(self.poses.len());
        for p in &self.poses {
            w.vec3(p.position);
            w.quat(p.orientation);
        }
        w.vec3s(&self.velocity);
        w.vec3s(&self.spin);
    }

    pub(super) fn load(&mut self, r: &mut Reader<'_>) -> Result<(), SolveError> {
        r.len_of(56, self.poses.len(), "element count")?;
        for p in &mut self.poses {
            p.position = r.vec3()?;
            p.orientation = r.quat()?;
        }
        r.vec3s_into(&mut self.velocity, "element count")?;
        r.vec3s_into(&mut self.spin, "element count")
    }
}

impl ElementLoads {
    pub(super) fn save(&self, w: &mut Writer) {
        for v in [
            &self.force,
            &self.torque,
            &self.internal_force,
            &self.internal_torque,
        ] {
            w.vec3s(v);
        }
    }

    pub(super) fn load(&mut self, r: &mut Reader<'_>) -> Result<(), SolveError> {
        for v in [
            &mut self.force,
            &mut self.torque,
            &mut self.internal_force,
            &mut self.internal_torque,
        ] {
            r.vec3s_into(v, "element count")?;
        }
        self.stale = false;
        Ok(())
    }
}

impl Bonds {
    pub(super) fn save(&self, w: &mut Writer) {
        w.bools(&self.alive);
    }

    /// The alive flags, in pass order; the broken bonds are cut from the kernel's arrays.
    pub(super) fn load(&mut self, r: &mut Reader<'_>) -> Result<(), SolveError> {
        let mut alive = vec![true; self.alive.len()];
        r.bools_into(&mut alive, "bond count")?;
        for (b, &a) in alive.iter().enumerate() {
            if !a && self.alive[b] {
                self.alive[b] = false;
                self.index.alive[self.index.bond_of[b] as usize] = false;
                self.arrays.cut(b);
                self.live -= 1;
            } else if a && !self.alive[b] {
                return Err(SolveError::Checkpoint(CheckpointProblem::Mismatch {
                    what: "bonds (one broken here is alive in the checkpoint)",
                }));
            }
        }
        Ok(())
    }
}

impl Boundaries {
    pub(super) fn save(&self, w: &mut Writer) {
        w.len(self.sets.len());
        for s in &self.sets {
            w.f64(s.t0);
            let rows = s.now.iter().chain(&s.ahead).chain([
                &s.half_rate,
                &s.reaction,
                &s.prev_u,
                &s.prev_reaction,
            ]);
            for row in rows {
                row.iter().for_each(|&x| w.f64(x));
            }
        }
    }

    pub(super) fn load(&mut self, r: &mut Reader<'_>) -> Result<(), SolveError> {
        r.len_of(8 * 55, self.sets.len(), "prescribed sets")?;
        for s in &mut self.sets {
            s.t0 = r.f64()?;
            let (now, rest) = (&mut s.now, &mut s.ahead);
            for row in now.iter_mut().chain(rest.iter_mut()).chain([
                &mut s.half_rate,
                &mut s.reaction,
                &mut s.prev_u,
                &mut s.prev_reaction,
            ]) {
                for x in row.iter_mut() {
                    *x = r.f64()?;
                }
            }
        }
        Ok(())
    }
}

impl Thermal {
    pub(super) fn save(&self, w: &mut Writer) {
        w.bool(self.schedule.is_some());
        let (s, t0) = self.schedule.unwrap_or((
            CoolingSchedule {
                start: 0.0,
                end: 0.0,
                rate: 0.0,
                reference: 0.0,
            },
            0.0,
        ));
        for x in [
            s.start,
            s.end,
            s.rate,
            s.reference,
            t0,
            self.delta_t,
            self.sum,
        ] {
            w.f64(x);
        }
    }

    pub(super) fn load(&mut self, r: &mut Reader<'_>) -> Result<(), SolveError> {
        let some = r.bool()?;
        let mut v = [0.0; 7];
        for x in &mut v {
            *x = r.f64()?;
        }
        self.schedule = some.then_some((
            CoolingSchedule {
                start: v[0],
                end: v[1],
                rate: v[2],
                reference: v[3],
            },
            v[4],
        ));
        self.delta_t = v[5];
        self.sum = v[6];
        Ok(())
    }
}

impl Clock {
    pub(super) fn save(&self, w: &mut Writer) {
        w.f64(self.dt);
        w.bool(self.critical.is_some());
        let c = self.critical.unwrap_or(CriticalStep {
            omega_max: 0.0,
            limit: 0.0,
            element: 0,
            rotational: false,
        });
        w.f64(c.omega_max);
        w.f64(c.limit);
        w.u64(c.element as u64);
        w.bool(c.rotational);
        w.u64(self.reductions as u64);
        w.u64(self.step);
        w.f64(self.time);
    }

    pub(super) fn load(&mut self, r: &mut Reader<'_>) -> Result<(), SolveError> {
        self.dt = r.f64()?;
        let some = r.bool()?;
        let c = CriticalStep {
            omega_max: r.f64()?,
            limit: r.f64()?,
            element: r.u64()? as usize,
            rotational: r.bool()?,
        };
        self.critical = some.then_some(c);
        self.reductions = r.u64()? as usize;
        self.step = r.u64()?;
        self.time = r.f64()?;
        self.carried = false;
        Ok(())
    }
}
