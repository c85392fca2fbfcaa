//! The parallel bond pass with the serial pass's bits: the bonds, in pass order, cut into
//! contiguous ranges (parts, [`PARTS_PER_THREAD`] per thread, which rayon's work stealing
//! hands out), and the elements into windows that follow the cuts, so that each part adds its
//! bonds' loads straight into its own window's sums and sweeps the window's elements as it
//! completes them, as the serial pass does on one thread ([`ExplicitSim::scatter_bonds`]).
//! The bits do not depend on the number of parts. Written by hand: the cut follows this
//! solver's bond order, and no scheduling crate keeps a floating-point sum's order across
//! threads.
//!
//! # Why the bits are the serial pass's
//!
//! The bonds run by their larger end. Window t starts past the larger end of part t − 1's
//! last bond (rounded up to a whole [`ELEMENT_CHUNK`]), so no bond before part t touches an
//! element of window t, and no bond of part t one past it: an element of window t receives
//! the loads of part t first, then those of later parts. Part t adds its loads into its
//! window's sums, in bond order, as the serial pass does; the load of a side whose element
//! lies in an earlier window (a smaller end behind the cut) goes to an overflow side instead.
//! Once the parts have joined, the overflow sides are added part by part, bond by bond: in
//! each element's incidence order. Each element's sum is then made of the same additions on
//! the same operands in the same order as on one thread.
//!
//! The sweep ([`super::sweep`]): an element of window t with all its bonds in part t (a
//! *pure* element) is complete once part t is past its last bond. The run of pure elements
//! from the window's start is updated inside the part, as the serial pass updates; the rest
//! of the window after the overflow is added, in element order again, so that each element
//! chunk's sums (the dissipation) are made in the serial order. The per-chunk sums of the
//! bonds (thermal term, largest failure ratio, energy, virial) are per [`BOND_CHUNK`], and a
//! part is whole chunks. How much of a window is pure depends on how local the element
//! numbering is: the packings number elements cell by cell, and a bond joins near indices.
//!
//! A step allocates nothing: the plan (cuts, overflow buffer, completion counts) is made
//! once per thread count from the bonds' ends, which never change (a broken bond stays in
//! the pass with zero loads).

use std::ops::Range;

use dem_beam::{BLOCK, BlockLoads};
use glam::{DMat3, DVec3};

use dem_beam::{BondArrays, ElementPose};

use super::bond_pass::{ChunkSums, PassWants, SumsWanted, load_block};
use super::state::{Partial, SIDE_SIGN};
use super::sweep::{SETTLE_BATCH, Settle};
use super::update::ElementUpdate;
use super::{BOND_CHUNK, ELEMENT_CHUNK, ExplicitSim};

/// Parts per thread: more parts than threads let rayon's work stealing even out a thread that
/// runs slower (a shared machine's other tenants), at the price of more cuts.
const PARTS_PER_THREAD: usize = 4;

/// How the bond pass runs for the current thread count: made again only when that count
/// changes.
#[derive(Debug)]
pub(super) struct PassPlan {
    /// The thread count the plan is for.
    pub(super) threads: usize,
    /// The parts of a split pass; `None` for the serial pass (one thread, or too few bond
    /// chunks to share).
    pub(super) split: Option<SplitPlan>,
}

impl PassPlan {
    /// The serial pass.
    pub(super) fn serial() -> Self {
        Self {
            threads: 1,
            split: None,
        }
    }

    /// The plan for `threads` threads over the bonds `ends` (in pass order) of `n` elements.
    pub(super) fn for_threads(threads: usize, n: usize, ends: &[[u32; 2]]) -> Self {
        Self {
            threads,
            split: SplitPlan::new(threads, n, ends),
        }
    }
}

/// The parts of a split bond pass and the buffer of its overflow sides.
#[derive(Debug)]
pub(super) struct SplitPlan {
    parts: Vec<Part>,
    /// The overflow sides a pass writes, part by part, each part's in bond order.
    overflow: Vec<OverflowSide>,
}

/// One thread's share of a split pass.
#[derive(Debug)]
struct Part {
    /// Its bond chunks, of [`BOND_CHUNK`] bonds.
    chunks: Range<usize>,
    /// Its blocks of [`BLOCK`] bonds.
    blocks: Range<usize>,
    /// Its window of elements.
    elements: Range<usize>,
    /// The end of the window's pure elements from its start (all their bonds in the part).
    pure_end: usize,
    /// Its overflow sides.
    overflow: Range<usize>,
    /// Per block of the part: the end of the window's pure elements complete once the pass
    /// is past that block.
    complete_after: Vec<u32>,
}

/// The load of a bond's side on an element of an earlier window, added after the join.
#[derive(Clone, Copy, Debug, Default)]
struct OverflowSide {
    element: u32,
    force: DVec3,
    torque: DVec3,
}

impl SplitPlan {
    /// The parts for `threads` threads, or `None` when fewer than two parts of whole
    /// bond chunks can be made.
    fn new(threads: usize, n: usize, ends: &[[u32; 2]]) -> Option<Self> {
        let chunks = ends.len().div_ceil(BOND_CHUNK);
        let count = (threads * PARTS_PER_THREAD).min(chunks);
        if count < 2 {
            return None;
        }
        let blocks = ends.len().div_ceil(BLOCK);
        let larger = |b: usize| ends[b][0].max(ends[b][1]) as usize;
        let chunk_cut: Vec<usize> = (0..=count).map(|t| t * chunks / count).collect();
        let element_cut: Vec<usize> = (0..=count)
            .map(|t| match t {
                0 => 0,
                t if t == count => n,
                // Past the larger end of the previous part's last bond (the larger ends
                // grow along the pass), in whole element chunks.
                t => (larger(chunk_cut[t] * BOND_CHUNK - 1) + 1)
                    .next_multiple_of(ELEMENT_CHUNK)
                    .min(n),
            })
            .collect();
        let bond_range =
            |t: usize| chunk_cut[t] * BOND_CHUNK..(chunk_cut[t + 1] * BOND_CHUNK).min(ends.len());
        // Each element's last block, and whether a later part than its window's has one of
        // its bonds.
        let mut last_block = vec![0usize; n];
        let mut impure = vec![false; n];
        let mut overflow_start = 0;
        let mut parts = Vec::with_capacity(count);
        for t in 0..count {
            let first = overflow_start;
            for b in bond_range(t) {
                for e in ends[b] {
                    let e = e as usize;
                    debug_assert!(e < element_cut[t + 1]);
                    last_block[e] = last_block[e].max(b / BLOCK);
                    if e < element_cut[t] {
                        impure[e] = true;
                        overflow_start += 1;
                    }
                }
            }
            parts.push(Part {
                chunks: chunk_cut[t]..chunk_cut[t + 1],
                blocks: chunk_cut[t] * (BOND_CHUNK / BLOCK)
                    ..(chunk_cut[t + 1] * (BOND_CHUNK / BLOCK)).min(blocks),
                elements: element_cut[t]..element_cut[t + 1],
                pure_end: 0,
                overflow: first..overflow_start,
                complete_after: Vec::new(),
            });
        }
        for part in &mut parts {
            let window = part.elements.clone();
            part.pure_end = window.clone().find(|&e| impure[e]).unwrap_or(window.end);
            let mut e = window.start;
            part.complete_after = part
                .blocks
                .clone()
                .map(|k| {
                    while e < part.pure_end && last_block[e] <= k {
                        e += 1;
                    }
                    e as u32
                })
                .collect();
        }
        Some(Self {
            parts,
            overflow: vec![OverflowSide::default(); overflow_start],
        })
    }

    /// How many of the elements the parts sweep inside themselves, and how many overflow
    /// sides a pass writes.
    #[cfg(test)]
    pub(super) fn shape(&self) -> (usize, usize) {
        let pure = self
            .parts
            .iter()
            .map(|p| p.pure_end - p.elements.start)
            .sum();
        (pure, self.overflow.len())
    }
}

/// What every part of a split pass reads.
struct Shared<'a> {
    arrays: &'a BondArrays,
    kappa: &'a [f64],
    poses: &'a [ElementPose],
    radii: &'a [f64],
    delta_t: f64,
    wants: PassWants,
    wanted: SumsWanted,
    /// The sweep's update and the velocities and spins it starts from, with a sweep.
    sweep: Option<(ElementUpdate<'a>, &'a [DVec3], &'a [DVec3])>,
}

/// The arrays a run of consecutive parts writes, from the first part's start.
struct PartSlices<'a> {
    force: &'a mut [DVec3],
    torque: &'a mut [DVec3],
    internal: &'a mut [f64],
    poses_next: &'a mut [ElementPose],
    vel_next: &'a mut [DVec3],
    spin_next: &'a mut [DVec3],
    partials: &'a mut [Partial],
    bond_chunks: &'a mut [[f64; 3]],
    bond_virial: &'a mut [DMat3],
    overflow: &'a mut [OverflowSide],
}

impl<'a> PartSlices<'a> {
    /// The whole arrays, for the run of all parts.
    fn whole(
        loads: &'a mut super::state::ElementLoads,
        sums: &'a mut super::state::PassSums,
        next: &'a mut super::state::ElementState,
        update_sums: &'a mut super::state::UpdateSums,
        overflow: &'a mut [OverflowSide],
    ) -> Self {
        Self {
            force: &mut loads.internal_force[..],
            torque: &mut loads.internal_torque[..],
            internal: &mut sums.bond_internal[..],
            poses_next: &mut next.poses[..],
            vel_next: &mut next.velocity[..],
            spin_next: &mut next.spin[..],
            partials: &mut update_sums.chunks[..],
            bond_chunks: &mut sums.bond_chunks[..],
            bond_virial: &mut sums.bond_virial[..],
            overflow,
        }
    }

    /// The slices of `first`'s run of parts, split where `mid` begins.
    fn split_at(self, first: &Part, mid: &Part) -> (Self, Self) {
        let e = mid.elements.start - first.elements.start;
        let p = mid.elements.start.div_ceil(ELEMENT_CHUNK)
            - first.elements.start.div_ceil(ELEMENT_CHUNK);
        let c = mid.chunks.start - first.chunks.start;
        let o = mid.overflow.start - first.overflow.start;
        let (force, f2) = self.force.split_at_mut(e);
        let (torque, t2) = self.torque.split_at_mut(e);
        let (internal, i2) = self.internal.split_at_mut(e);
        let (poses_next, p2) = self.poses_next.split_at_mut(e);
        let (vel_next, v2) = self.vel_next.split_at_mut(e);
        let (spin_next, s2) = self.spin_next.split_at_mut(e);
        let (partials, u2) = self.partials.split_at_mut(p);
        let (bond_chunks, c2) = self.bond_chunks.split_at_mut(c);
        let (bond_virial, w2) = self.bond_virial.split_at_mut(c);
        let (overflow, o2) = self.overflow.split_at_mut(o);
        (
            Self {
                force,
                torque,
                internal,
                poses_next,
                vel_next,
                spin_next,
                partials,
                bond_chunks,
                bond_virial,
                overflow,
            },
            Self {
                force: f2,
                torque: t2,
                internal: i2,
                poses_next: p2,
                vel_next: v2,
                spin_next: s2,
                partials: u2,
                bond_chunks: c2,
                bond_virial: w2,
                overflow: o2,
            },
        )
    }
}

/// Runs `work` on each part with its slices, the parts in parallel (halves by
/// `rayon::join`, no allocation); whether every part returned true.
fn for_parts<F>(parts: &[Part], slices: PartSlices, work: &F) -> bool
where
    F: Fn(&Part, PartSlices) -> bool + Sync,
{
    if let [part] = parts {
        return work(part, slices);
    }
    let mid = parts.len() / 2;
    let (left, right) = slices.split_at(&parts[0], &parts[mid]);
    let (a, b) = rayon::join(
        || for_parts(&parts[..mid], left, work),
        || for_parts(&parts[mid..], right, work),
    );
    a && b
}

impl ExplicitSim {
    /// The split bond pass: [`ExplicitSim::scatter_bonds`]'s sums (and, with `wants.sweep`,
    /// its sweep) by the parts of the plan in parallel, with its bits (module documentation).
    /// Returns whether it swept.
    pub(super) fn split_bonds(&mut self, wants: PassWants) -> bool {
        if wants.criterion.is_some() {
            self.split_bonds_as::<true>(wants)
        } else {
            self.split_bonds_as::<false>(wants)
        }
    }

    #[inline(always)]
    fn split_bonds_as<const FAILURE_TEST: bool>(&mut self, wants: PassWants) -> bool {
        // Taken out for the pass, so that the parts borrow it beside the simulation's arrays.
        let mut plan = self
            .pass_plan
            .split
            .take()
            .expect("a split pass runs with its plan");
        let swept = self.run_split::<FAILURE_TEST>(&mut plan, wants);
        self.pass_plan.split = Some(plan);
        swept
    }

    #[inline(always)]
    fn run_split<const FAILURE_TEST: bool>(
        &mut self,
        plan: &mut SplitPlan,
        wants: PassWants,
    ) -> bool {
        self.sums.slots_current = false;
        self.sums.scattered = true;
        let integration = self.integration();
        let shared = Shared {
            arrays: &self.bonds.arrays,
            kappa: &self.bonds.kappa,
            poses: &self.state.poses,
            radii: &self.props.radii,
            delta_t: self.thermal.delta_t,
            wants,
            wanted: SumsWanted {
                thermal: wants.thermal,
                measure: wants.measure,
                periodic: self.cell.is_some(),
            },
            sweep: wants.sweep.then(|| {
                (
                    ElementUpdate::new(integration, &self.props, &self.bounds)
                        .driving_the_next_step(),
                    &self.state.velocity[..],
                    &self.state.spin[..],
                )
            }),
        };
        let (loads, sums, next, update_sums) = (
            &mut self.loads,
            &mut self.sums,
            &mut self.next,
            &mut self.update_sums,
        );
        let parts = &plan.parts;
        let ok = for_parts(
            parts,
            PartSlices::whole(loads, sums, next, update_sums, &mut plan.overflow),
            &|part, s| scatter_part::<FAILURE_TEST>(&shared, part, s),
        );
        // The overflow sides, in each element's incidence order (module documentation).
        for o in &plan.overflow {
            let e = o.element as usize;
            loads.internal_force[e] += o.force;
            loads.internal_torque[e] += o.torque;
            if wants.measure {
                let r2 = 1.0 / (shared.radii[e] * shared.radii[e]);
                sums.bond_internal[e] += o.force.length_squared() + o.torque.length_squared() * r2;
            }
        }
        let Some((update, vel, spin)) = shared.sweep else {
            return false;
        };
        if !ok {
            return false;
        }
        // The rest of each window, now complete.
        let ok = for_parts(
            parts,
            PartSlices::whole(loads, sums, next, update_sums, &mut plan.overflow),
            &|part, s| {
                let mut settle = Settle {
                    update,
                    vel,
                    spin,
                    poses_next: s.poses_next,
                    vel_next: s.vel_next,
                    spin_next: s.spin_next,
                    partials: s.partials,
                    base: part.elements.start,
                    done: part.pure_end,
                    ok: true,
                };
                settle.advance_to(part.elements.end, shared.poses, s.force, s.torque);
                settle.ok
            },
        );
        if !ok {
            return false;
        }
        std::mem::swap(&mut self.state, &mut self.next);
        true
    }
}

/// Part `part` of a split pass: [`ExplicitSim::scatter_bonds`] over its bonds into its
/// window, the sides on earlier windows' elements into its overflow, and with a sweep the
/// window's pure elements updated as they complete. Whether the sweep is still wanted (always
/// true without one).
#[inline(always)]
fn scatter_part<const FAILURE_TEST: bool>(g: &Shared, part: &Part, s: PartSlices) -> bool {
    let PartSlices {
        force,
        torque,
        internal,
        poses_next,
        vel_next,
        spin_next,
        partials,
        bond_chunks,
        bond_virial,
        overflow,
    } = s;
    let PassWants {
        criterion, measure, ..
    } = g.wants;
    let (arrays, kappa, radii) = (g.arrays, g.kappa, g.radii);
    force.fill(DVec3::ZERO);
    torque.fill(DVec3::ZERO);
    if measure {
        internal.fill(0.0);
    }
    let base = part.elements.start;
    let window = part.elements.len();
    let mut settle = g.sweep.map(|(update, vel, spin)| {
        partials.fill(Partial::default());
        Settle {
            update,
            vel,
            spin,
            poses_next,
            vel_next,
            spin_next,
            partials,
            base,
            done: base,
            ok: true,
        }
    });
    let mut out = BlockLoads::default();
    let mut block_ratios = [0.0; BLOCK];
    let mut spilled = 0;
    for (k, (partial, virial)) in bond_chunks
        .iter_mut()
        .zip(bond_virial.iter_mut())
        .enumerate()
    {
        let c = part.chunks.start + k;
        let mut sums = ChunkSums::default();
        let mut lane_worst = [0.0f64; BLOCK];
        let first = c * (BOND_CHUNK / BLOCK);
        let last = (first + BOND_CHUNK / BLOCK).min(part.blocks.end);
        for block in first..last {
            load_block(arrays, block, g.poses, g.delta_t, measure, &mut out);
            let bond0 = block * BLOCK;
            let n = out.len;
            if FAILURE_TEST && let Some(crit) = criterion {
                arrays.failure_ratios(block, &out, crit, &mut block_ratios);
                for (worst, r) in lane_worst.iter_mut().zip(&block_ratios) {
                    *worst = worst.max(*r);
                }
            }
            let ends = arrays.ends(block);
            for l in 0..n {
                sums.add(&out, l, kappa, bond0 + l, g.wanted);
                let (f2, t) = (out.force2(l), [out.torque1(l), out.torque2(l)]);
                for side in 0..2 {
                    let e = ends[side][l] as usize;
                    let (fb, tb) = (f2 * SIDE_SIGN[side], t[side]);
                    // Below the window (wrapping) is an earlier window's element.
                    let local = e.wrapping_sub(base);
                    if local < window {
                        force[local] += fb;
                        torque[local] += tb;
                        if measure {
                            let r2 = 1.0 / (radii[e] * radii[e]);
                            internal[local] += fb.length_squared() + tb.length_squared() * r2;
                        }
                    } else {
                        overflow[spilled] = OverflowSide {
                            element: e as u32,
                            force: fb,
                            torque: tb,
                        };
                        spilled += 1;
                    }
                }
            }
            if let Some(s) = settle.as_mut() {
                let complete = part.complete_after[block - part.blocks.start] as usize;
                if complete >= s.done + SETTLE_BATCH {
                    s.advance_to(complete, g.poses, force, torque);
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
            s.ok = false;
        }
    }
    debug_assert_eq!(spilled, overflow.len());
    match settle {
        Some(mut s) => {
            s.advance_to(part.pure_end, g.poses, force, torque);
            s.ok
        }
        None => true,
    }
}
