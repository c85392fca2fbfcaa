//! Brittle bond failure: the bonds a step takes over their strength are removed, the largest
//! failure ratios first, and recorded with the state they broke in.

use super::ExplicitSim;
use super::params::Failure;
use super::report::BrokenBond;
use super::state::{BondSlot, pair_poses};

/// The damage record: the broken bonds in the order they broke, and the strain gauge that
/// labels them.
#[derive(Debug, Default)]
pub(super) struct Damage {
    pub(super) broken: Vec<BrokenBond>,
    /// The bonds over their strength in the current step, (ratio, bond).
    pub(super) candidates: Vec<(f64, u32)>,
    /// The strain gauge: axis, the two element sets, their initial distance.
    pub(super) gauge: Option<(usize, Vec<u32>, Vec<u32>, f64)>,
}

impl ExplicitSim {
    /// Whether a bond broke.
    pub(super) fn break_over_one(&mut self) -> bool {
        let Failure::Brittle {
            max_per_step,
            criterion,
        } = self.params.failure
        else {
            return false;
        };
        self.collect_candidates(criterion);
        if self.damage.candidates.is_empty() {
            return false;
        }
        let cap = max_per_step
            .unwrap_or(usize::MAX)
            .min(self.damage.candidates.len());
        for k in 0..cap {
            let (r, b) = self.damage.candidates[k];
            self.remove_bond(b, r);
        }
        true
    }

    pub(super) fn remove_bond(&mut self, b: u32, ratio: f64) {
        let bu = b as usize;
        let mut energy = self.bonds.beams[bu].energy(
            pair_poses(&self.state.poses, &self.bonds.arrays, &self.bonds.ends, bu),
            self.thermal.delta_t,
        );
        if let Some(s) = self.softening.as_deref_mut() {
            // A softened bond holds φ times the intact energy; one removed by hand stops
            // softening.
            energy *= s.factor[bu];
            s.active.retain(|&a| a != b);
        }
        self.bonds.alive[bu] = false;
        self.bonds.index.alive[self.bonds.index.bond_of[bu] as usize] = false;
        // From now on the kernel gives it zero loads and ratio: the bond passes add them
        // without asking which bonds are alive.
        self.bonds.arrays.cut(bu);
        self.sums.slots[bu] = BondSlot::default();
        self.bonds.live -= 1;
        self.account.energy.released += energy;
        self.damage.broken.push(BrokenBond {
            bond: self.bonds.index.bond_of[bu],
            step: self.clock.step,
            time: self.clock.time,
            delta_t: self.thermal.delta_t,
            strain: self.gauge_strain(),
            ratio,
            energy,
        });
        if self.contacts.on {
            self.contacts.broken_since.push(b);
        } else {
            // The first break: the list is made from the grid.
            self.contacts.on = true;
            self.contacts.refresh_due = true;
        }
    }
}

impl Damage {
    /// The broken bonds, for a checkpoint ([`super::checkpoint`]).
    pub(super) fn save(&self, w: &mut super::checkpoint::Writer) {
        w.len(self.broken.len());
        for b in &self.broken {
            w.u32(b.bond);
            w.u64(b.step);
            for x in [b.time, b.delta_t, b.ratio, b.energy] {
                w.f64(x);
            }
            w.opt_f64(b.strain);
        }
    }

    pub(super) fn load(
        &mut self,
        r: &mut super::checkpoint::Reader<'_>,
    ) -> Result<(), crate::SolveError> {
        let n = r.len(53)?;
        self.broken.clear();
        for _ in 0..n {
            let (bond, step) = (r.u32()?, r.u64()?);
            let (time, delta_t, ratio, energy) = (r.f64()?, r.f64()?, r.f64()?, r.f64()?);
            self.broken.push(BrokenBond {
                bond,
                step,
                time,
                delta_t,
                strain: r.opt_f64()?,
                ratio,
                energy,
            });
        }
        Ok(())
    }
}
