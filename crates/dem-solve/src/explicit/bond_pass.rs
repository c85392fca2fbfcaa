//! The bond pass: every bond's loads from its two poses by dem-beam's block kernel, with the
//! failure ratios, thermal sums, energies and virial a step wants. The serial pass adds them
//! straight into the elements' sums in bond order (and, inside a run, sweeps the elements it
//! completes, [`super::sweep`]); on more threads the same pass runs split into parts
//! ([`super::split`]), with its bits. After bonds break, the sums of their elements are made
//! again ([`ExplicitSim::rescatter_after_breaks`]). The slot pass writes each bond's loads to
//! a slot for the gather: after bonds break on a measured or softening step, for the element
//! stresses, and for the error report of a non-finite load.

use dem_beam::{BLOCK, BlockLoads, BondArrays, ElementPose, FailureCriterion};
use glam::{DMat3, DVec3};
use rayon::prelude::*;

use super::cell::outer;
use super::state::{BondSlot, Partial, SIDE_SIGN};

use super::params::Par;
use super::split::PassPlan;
use super::sweep::{SETTLE_BATCH, Settle};
use super::update::ElementUpdate;
use super::{BOND_CHUNK, ExplicitSim};

impl ExplicitSim {
    /// The bonds' loads, failure ratios and thermal sums: by the serial pass on one thread
    /// (or with [`Par::Seq`]), split over the rayon pool's threads otherwise
    /// ([`super::split`]), its plan made again when the thread count changes. The same
    /// additions in the same order, so the same bits either way.
    ///
    /// With `wants.sweep` (a step that carries the next one's kick,
    /// [`super::step::Stages::carry`]), the pass may also update the elements as it goes; it
    /// returns whether it did.
    pub(super) fn bond_pass(&mut self, wants: PassWants) -> bool {
        let threads = match self.params.par {
            Par::Seq => 1,
            Par::Rayon | Par::Auto => rayon::current_num_threads(),
        };
        if threads != self.pass_plan.threads {
            self.pass_plan =
                PassPlan::for_threads(threads, self.props.radii.len(), &self.bonds.ends);
        }
        match self.pass_plan.split {
            None => self.scatter_bonds(wants),
            Some(_) => self.split_bonds(wants),
        }
    }

    /// The slots of the current state, if a serial pass left them stale.
    pub(super) fn refresh_slots(&mut self) {
        if !self.sums.slots_current {
            self.fill_slots(PassWants::LOADS);
        }
    }

    pub(super) fn fill_slots(&mut self, wants: PassWants) {
        self.sums.slots_current = true;
        self.sums.scattered = false;
        let poses = &self.state.poses;
        let (arrays, kappa) = (&self.bonds.arrays, &self.bonds.kappa);
        let dt = self.thermal.delta_t;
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
        self.sums
            .slots
            .par_chunks_mut(BOND_CHUNK)
            .zip(self.sums.bond_chunks.par_iter_mut())
            .zip(self.sums.bond_virial.par_iter_mut())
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
    pub(super) fn scatter_bonds(&mut self, wants: PassWants) -> bool {
        // Compiled apart for a pass with and without the failure test, so that the loop
        // over the bonds of a frozen pass carries no test of it.
        if wants.criterion.is_some() {
            self.scatter_bonds_as::<true>(wants)
        } else {
            self.scatter_bonds_as::<false>(wants)
        }
    }

    /// [`ExplicitSim::scatter_bonds`], with `FAILURE_TEST` whether `wants.criterion` is set.
    #[inline(always)]
    fn scatter_bonds_as<const FAILURE_TEST: bool>(&mut self, wants: PassWants) -> bool {
        self.sums.slots_current = false;
        self.sums.scattered = true;
        let PassWants {
            criterion,
            thermal,
            measure,
            sweep,
        } = wants;
        if sweep {
            self.update_sums.chunks.fill(Partial::default());
        }
        let integration = self.integration();
        let mut settle = sweep.then(|| Settle {
            update: ElementUpdate::new(integration, &self.props, &self.bounds)
                .driving_the_next_step(),
            vel: &self.state.velocity,
            spin: &self.state.spin,
            poses_next: &mut self.next.poses,
            vel_next: &mut self.next.velocity,
            spin_next: &mut self.next.spin,
            partials: &mut self.update_sums.chunks,
            base: 0,
            done: 0,
            ok: true,
        });
        let (arrays, kappa, complete_after) = (
            &self.bonds.arrays,
            &self.bonds.kappa,
            &self.bonds.complete_after,
        );
        let (force, torque) = (
            &mut self.loads.internal_force,
            &mut self.loads.internal_torque,
        );
        let (internal, radii) = (&mut self.sums.bond_internal, &self.props.radii);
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
            .sums
            .bond_chunks
            .iter_mut()
            .zip(self.sums.bond_virial.iter_mut())
            .enumerate()
        {
            let mut sums = ChunkSums::default();
            // The largest ratio by lane, then over the lanes: the same maximum, without a
            // chain of dependent comparisons through the bonds.
            let mut lane_worst = [0.0f64; BLOCK];
            let first = c * (BOND_CHUNK / BLOCK);
            let last = (first + BOND_CHUNK / BLOCK).min(arrays.blocks());
            for block in first..last {
                load_block(
                    arrays,
                    block,
                    &self.state.poses,
                    self.thermal.delta_t,
                    measure,
                    &mut out,
                );
                let base = block * BLOCK;
                let n = out.len;
                if FAILURE_TEST && let Some(crit) = criterion {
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
                        s.advance_to(complete, &self.state.poses, force, torque);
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
        s.advance_to(self.state.poses.len(), &self.state.poses, force, torque);
        if !s.ok {
            return false;
        }
        std::mem::swap(&mut self.state, &mut self.next);
        true
    }
}

/// What a bond pass computes besides the loads.
#[derive(Clone, Copy)]
pub(super) struct PassWants {
    /// The failure test, if any.
    pub(super) criterion: Option<FailureCriterion>,
    /// The thermal sum Σ N κ.
    pub(super) thermal: bool,
    /// The energies and Σ |f|² + |t|²/R² of a measured step.
    pub(super) measure: bool,
    /// Whether a serial pass may also update the elements and run the next step's kick
    /// and drift ([`Stages::carry`]).
    pub(super) sweep: bool,
}

impl PassWants {
    /// The loads alone.
    pub(super) const LOADS: Self = Self {
        criterion: None,
        thermal: false,
        measure: false,
        sweep: false,
    };
}

/// The order the explicit bond pass runs the bonds `ends` in, as their indices: by their
/// larger end, then their smaller. The pass then streams the larger ends' poses and sums in
/// order, and finds the smaller ends', behind them, still in cache. By first end, the second
/// ends run ahead of the pass into memory not yet read, in no order the processor
/// prefetches: once the sample outgrows the cache, the kernel alone is about a third faster
/// in this order (`docs/performance.md`).
pub(super) fn bond_pass_order(ends: &[[u32; 2]]) -> Vec<u32> {
    let mut order: Vec<u32> = (0..ends.len() as u32).collect();
    order.sort_by_key(|&b| {
        let [i, j] = ends[b as usize];
        (i.max(j), i.min(j), b)
    });
    order
}

/// Which of [`ChunkSums`] a bond pass keeps.
#[derive(Clone, Copy)]
pub(super) struct SumsWanted {
    pub(super) thermal: bool,
    pub(super) measure: bool,
    pub(super) periodic: bool,
}

/// What a bond pass sums over a chunk's bonds besides their loads: the thermal term Σ N κ,
/// the elastic energy (on a measured step) and the virial Σ F₁ ⊗ d (in a periodic cell).
pub(super) struct ChunkSums {
    pub(super) thermal: f64,
    pub(super) energy: f64,
    pub(super) virial: DMat3,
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
    pub(super) fn add(
        &mut self,
        out: &BlockLoads,
        l: usize,
        kappa: &[f64],
        b: usize,
        wanted: SumsWanted,
    ) {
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
pub(super) fn load_block(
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

impl ExplicitSim {
    /// After a step broke the bonds `broken` (pass positions, their arrays already cut), the
    /// elements' sums that the pass scattered, and in a cell the virial of each bond chunk,
    /// made again from the live bonds, for the elements and chunks the breaks touch only:
    /// the values [`ExplicitSim::fill_slots`] and the gather from its slots would give (each
    /// element's sum over its bonds in incidence order, from the same block kernel; each
    /// chunk's virial over its bonds in order), where that pass evaluates every bond again.
    /// Not for a measured step, whose per-element internal sums the gather takes from the
    /// slots.
    pub(super) fn rescatter_after_breaks(&mut self, broken: &[u32]) {
        let (bonds, poses, delta_t) = (&self.bonds, &self.state.poses, self.thermal.delta_t);
        let mut elements: Vec<u32> = broken
            .iter()
            .flat_map(|&b| bonds.ends[b as usize])
            .collect();
        elements.sort_unstable();
        elements.dedup();
        let row = |e: u32| {
            &bonds.incidence
                [bonds.inc_start[e as usize] as usize..bonds.inc_start[e as usize + 1] as usize]
        };
        let mut blocks: Vec<u32> = elements
            .iter()
            .flat_map(|&e| row(e).iter().map(|&code| (code >> 1) / BLOCK as u32))
            .collect();
        blocks.sort_unstable();
        blocks.dedup();
        let loads: Vec<BlockLoads> = blocks
            .iter()
            .map(|&block| {
                let mut out = BlockLoads::default();
                bonds
                    .arrays
                    .load_block(block as usize, poses, delta_t, &mut out);
                out
            })
            .collect();
        for &e in &elements {
            let (mut f, mut t) = (DVec3::ZERO, DVec3::ZERO);
            for &code in row(e) {
                let b = (code >> 1) as usize;
                let side = (code & 1) as usize;
                let k = blocks
                    .binary_search(&((b / BLOCK) as u32))
                    .expect("every incident bond's block is evaluated");
                let (out, l) = (&loads[k], b % BLOCK);
                let t_side = if side == 0 {
                    out.torque1(l)
                } else {
                    out.torque2(l)
                };
                f += out.force2(l) * SIDE_SIGN[side];
                t += t_side;
            }
            self.loads.internal_force[e as usize] = f;
            self.loads.internal_torque[e as usize] = t;
        }
        if self.cell.is_some() {
            let mut chunks: Vec<usize> = broken.iter().map(|&b| b as usize / BOND_CHUNK).collect();
            chunks.sort_unstable();
            chunks.dedup();
            let wanted = SumsWanted {
                thermal: false,
                measure: false,
                periodic: true,
            };
            let mut out = BlockLoads::default();
            for c in chunks {
                let mut sums = ChunkSums::default();
                let first = c * (BOND_CHUNK / BLOCK);
                let last = (first + BOND_CHUNK / BLOCK).min(bonds.arrays.blocks());
                for block in first..last {
                    bonds.arrays.load_block(block, poses, delta_t, &mut out);
                    for l in 0..out.len {
                        sums.add(&out, l, &bonds.kappa, block * BLOCK + l, wanted);
                    }
                }
                self.sums.bond_virial[c] = sums.virial;
            }
        }
    }
}
