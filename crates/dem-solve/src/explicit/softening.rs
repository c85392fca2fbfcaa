//! Softening bond failure, regularised by a fracture energy ([`dem_beam::softening`]): a bond
//! that reaches its strength is not removed but follows a linear softening line on its own
//! damage, which only grows, until it carries nothing; what it dissipates on the way is its
//! work to failure ([`crate::BondedModel::fracture_work`]), whatever the element size.
//!
//! # The equivalent measure
//!
//! The onset is the brittle criterion: an intact bond softens once its failure ratio ρ (the
//! block kernel's, [`dem_beam::BondArrays::failure_ratios`]) exceeds 1. From then on its
//! damage follows the equivalent ratio κ = √(U₀/U_p), with U₀ the elastic energy the intact
//! bond would hold at the current deformation and U_p = U₀/ρ² taken at the onset: κ = ρ at the
//! peak, and κ = ρ along any proportional path, where U₀ ∝ ρ². The secant factor is
//! φ(κ_max) = [1 − (κ_max − 1)/(κ_u − 1)]/κ_max (`Softening::stiffness_factor`), with the
//! ultimate ratio κ_u = W_b/U_p of the bond's work to failure W_b. While the damage grows the
//! bond's energy is φ U₀ = φ U_p κ², and the energy it dissipates, −∫ U₀ dφ = U_p ∫ κ² (−φ′) dκ,
//! is U_p κ_u = W_b to full failure, on any loading path and in any mix of tension, bending
//! and torsion (the failure ratio alone would give mode-dependent energies: a bond failing in
//! bending holds at most a quarter of the energy of one failing in tension). A bond whose W_b does
//! not exceed U_p at its onset (in practice a bond twisted hard, which the normal-stress
//! criterion does not see) breaks brittle.
//!
//! # In the step
//!
//! The softened bond's stiffnesses in the kernel's arrays are φ times the intact ones
//! ([`dem_beam::BondArrays::soften`]), so its loads and energy are φ times the intact ones;
//! its kernel ratio is zero, and the softening bonds are followed from a list of them, after
//! the bond pass: each one's U₀ from its beam, its κ, and, when κ exceeds κ_max, its new φ,
//! with the energy (φ_old − φ_new) U₀ booked as released at the current deformation. The new
//! factor acts from the next step on (the step's loads are those of the factors it started
//! with, in either bond pass); a bond whose φ reaches zero is removed as a broken one,
//! releasing the φ U₀ left, and that step's loads are evaluated again. Without a fracture
//! work in the model none of this exists and the brittle step runs unchanged.

use dem_beam::{BLOCK, BlockLoads, FailureCriterion};

use super::state::pair_poses;
use super::{BOND_CHUNK, ExplicitSim};

/// The softening bonds' state, in the bond pass's order.
#[derive(Debug)]
pub(super) struct SofteningState {
    /// W_b, J: what each bond dissipates to full failure; 0 for a bond that breaks brittle.
    pub(super) work: Vec<f64>,
    /// U_p, J: the intact elastic energy at κ = 1 (0 before the onset).
    pub(super) onset: Vec<f64>,
    /// κ_max, the largest equivalent ratio so far (0 before the onset).
    pub(super) peak: Vec<f64>,
    /// φ, the secant stiffness factor (1 intact, 0 broken by softening).
    pub(super) factor: Vec<f64>,
    /// The bonds softening now, in the order they started.
    pub(super) active: Vec<u32>,
    /// The energy released by softening and by the final break of softened bonds, J.
    pub(super) dissipated: f64,
}

impl SofteningState {
    /// The state of intact bonds with the works to failure `work` (pass order).
    pub(super) fn new(work: Vec<f64>) -> Self {
        let n = work.len();
        Self {
            work,
            onset: vec![0.0; n],
            peak: vec![0.0; n],
            factor: vec![1.0; n],
            active: Vec::new(),
            dissipated: 0.0,
        }
    }

    /// φ(κ) on the line that ends at κ_u (`Softening::stiffness_factor`, inlined: κ_u is per
    /// bond and known only at its onset).
    fn secant(kappa: f64, ultimate: f64) -> f64 {
        if kappa <= 1.0 {
            1.0
        } else if kappa >= ultimate {
            0.0
        } else {
            (1.0 - (kappa - 1.0) / (ultimate - 1.0)) / kappa
        }
    }

    pub(super) fn save(&self, w: &mut super::checkpoint::Writer) {
        w.f64s(&self.onset);
        w.f64s(&self.peak);
        w.f64s(&self.factor);
        w.u32s(&self.active);
        w.f64(self.dissipated);
    }

    pub(super) fn load(
        &mut self,
        r: &mut super::checkpoint::Reader<'_>,
    ) -> Result<(), crate::SolveError> {
        let n = self.work.len();
        let (onset, peak, factor, active) = (r.f64s()?, r.f64s()?, r.f64s()?, r.u32s()?);
        if onset.len() != n || peak.len() != n || factor.len() != n {
            return Err(crate::SolveError::Checkpoint(
                super::checkpoint::CheckpointProblem::Mismatch {
                    what: "softening bonds",
                },
            ));
        }
        (self.onset, self.peak, self.factor, self.active) = (onset, peak, factor, active);
        self.dissipated = r.f64()?;
        Ok(())
    }
}

impl ExplicitSim {
    /// The failure stage of a simulation with softening bonds: the intact bonds over their
    /// strength start softening (or break, if brittle), the softening ones follow their law.
    /// Returns (whether a stiffness changed, whether a bond broke).
    pub(super) fn soften_step(&mut self, criterion: FailureCriterion) -> (bool, bool) {
        let max_per_step = match self.params.failure {
            super::params::Failure::Brittle { max_per_step, .. } => max_per_step,
            super::params::Failure::Frozen => return (false, false),
        };
        let (mut changed, mut broke) = (false, false);
        self.collect_candidates(criterion);
        let mut brittle_left = max_per_step.unwrap_or(usize::MAX);
        let dt = self.thermal.delta_t;
        for k in 0..self.damage.candidates.len() {
            let (r, b) = self.damage.candidates[k];
            let bu = b as usize;
            let s = self
                .softening
                .as_deref_mut()
                .expect("a softening simulation");
            if s.work[bu] > 0.0 {
                let poses = pair_poses(&self.state.poses, &self.bonds.arrays, &self.bonds.ends, bu);
                let u0 = self.bonds.beams[bu].energy(poses, dt);
                let onset = u0 / (r * r);
                let ultimate = s.work[bu] / onset;
                if ultimate > r {
                    let phi = SofteningState::secant(r, ultimate);
                    s.onset[bu] = onset;
                    s.peak[bu] = r;
                    s.factor[bu] = phi;
                    s.active.push(b);
                    let released = (1.0 - phi) * u0;
                    s.dissipated += released;
                    self.account.energy.released += released;
                    self.bonds.arrays.soften(bu, &self.bonds.beams[bu], phi);
                    changed = true;
                    continue;
                }
            }
            if brittle_left > 0 {
                brittle_left -= 1;
                self.remove_bond(b, r);
                broke = true;
            }
        }
        // The bonds that soften: each one's κ from its intact energy.
        let mut k = 0;
        while k < self.softening.as_ref().map_or(0, |s| s.active.len()) {
            let s = self
                .softening
                .as_deref_mut()
                .expect("a softening simulation");
            let b = s.active[k];
            let bu = b as usize;
            let poses = pair_poses(&self.state.poses, &self.bonds.arrays, &self.bonds.ends, bu);
            let u0 = self.bonds.beams[bu].energy(poses, dt);
            let kappa = (u0 / s.onset[bu]).sqrt();
            if kappa > s.peak[bu] {
                s.peak[bu] = kappa;
                let ultimate = s.work[bu] / s.onset[bu];
                let phi = SofteningState::secant(kappa, ultimate);
                if phi <= 0.0 {
                    // Fully softened: removed, releasing the φ U₀ it still held.
                    s.dissipated += s.factor[bu] * u0;
                    s.active.swap_remove(k);
                    self.remove_bond(b, kappa);
                    if let Some(s) = self.softening.as_deref_mut() {
                        s.factor[bu] = 0.0;
                    }
                    broke = true;
                    changed = true;
                    continue;
                }
                let released = (s.factor[bu] - phi) * u0;
                s.factor[bu] = phi;
                s.dissipated += released;
                self.account.energy.released += released;
                self.bonds.arrays.soften(bu, &self.bonds.beams[bu], phi);
                changed = true;
            }
            k += 1;
        }
        (changed, broke)
    }

    /// The live bonds over their strength in the current step, largest ratio first, into
    /// `damage.candidates`: only the chunks with a live bond over 1 (usually none) are
    /// scanned, their ratios evaluated again from the same poses (the same bits).
    pub(super) fn collect_candidates(&mut self, criterion: FailureCriterion) {
        self.damage.candidates.clear();
        let (mut out, mut ratios) = (BlockLoads::default(), [0.0; BLOCK]);
        for (c, p) in self.sums.bond_chunks.iter().enumerate() {
            if p[1] > 1.0 {
                let first = c * (BOND_CHUNK / BLOCK);
                let last = (first + BOND_CHUNK / BLOCK).min(self.bonds.arrays.blocks());
                for block in first..last {
                    self.bonds.arrays.load_block(
                        block,
                        &self.state.poses,
                        self.thermal.delta_t,
                        &mut out,
                    );
                    self.bonds
                        .arrays
                        .failure_ratios(block, &out, criterion, &mut ratios);
                    for (l, &r) in ratios[..out.len].iter().enumerate() {
                        let b = block * BLOCK + l;
                        if r > 1.0 && self.bonds.alive[b] {
                            self.damage.candidates.push((r, b as u32));
                        }
                    }
                }
            }
        }
        self.damage
            .candidates
            .sort_unstable_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    }
}
