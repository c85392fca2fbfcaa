//! The energy account: kinetic and elastic energies, the work done on the sample and what
//! damping and breakage took out of it, its balance, and the stability check it makes.

use dem_beam::BeamBond;
use rayon::prelude::*;

use super::contacts::contact_chord;
use super::report::Energies;
use super::state::pair_poses;
use super::timestep;
use super::{BOND_CHUNK, ELEMENT_CHUNK, ExplicitSim};
use crate::{Instability, SolveError, Symptom};

/// The energy account and the ratios the equilibrium test reads.
#[derive(Debug)]
pub(super) struct EnergyAccount {
    pub(super) energy: Energies,
    /// The largest elastic energy seen: the kinetic ratio's scale.
    pub(super) peak_elastic: f64,
    /// The largest Σ |f|² + |t|²/R² of the internal loads seen: the force ratio's scale.
    pub(super) peak_internal: f64,
    /// Energies below this are round-off (J).
    pub(super) energy_floor: f64,
    /// The least Σ |f|² + |t|²/R² the unbalanced-force ratio divides by (N²).
    pub(super) internal_floor: f64,
    /// Whether an edit of the state waits for the account to be rebased.
    pub(super) rebase_pending: bool,
    /// The kinetic and unbalanced-force ratios of the last measured step.
    pub(super) last_ratios: (f64, f64),
}

impl EnergyAccount {
    /// An empty account, with the round-off floors of `beams`.
    pub(super) fn new(beams: &[BeamBond]) -> Self {
        let energy_floor = 1e-20
            * beams
                .iter()
                .map(|b| 0.5 * b.axial_stiffness * b.reference_length().powi(2))
                .sum::<f64>()
                .max(f64::MIN_POSITIVE);
        // Bond forces below a strain of 1e-8 (k L · 1e-8 at each end) are round-off (positions
        // carry ~1e-16 of the sample size, a chord ~1e-14 of its length): the
        // unbalanced-force ratio of a stress-free state compares with them, not with zero.
        let internal_floor = 2e-16
            * beams
                .iter()
                .map(|b| (b.axial_stiffness * b.reference_length()).powi(2))
                .sum::<f64>()
                .max(f64::MIN_POSITIVE);
        Self {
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
            rebase_pending: false,
            last_ratios: (f64::INFINITY, f64::INFINITY),
        }
    }
}

impl ExplicitSim {
    /// Makes the account balance for the current state: state edits (velocities, poses,
    /// new prescribed motions) count as a new initial energy. Deferred to the next step or
    /// [`ExplicitSim::energies`] call, so that editing many elements costs one evaluation.
    pub(super) fn rebase_energy(&mut self) {
        self.account.rebase_pending = false;
        self.ensure_forces();
        self.measure_energy();
        let e = self.account.energy;
        self.account.energy.initial =
            e.mechanical() + e.dissipated + e.released - e.external_work - e.thermal_work;
        self.account.peak_elastic = self.account.peak_elastic.max(e.bonds + e.contacts);
    }

    pub(super) fn bond_energy(&mut self) -> f64 {
        let chunks = self.bonds.ends.len().div_ceil(BOND_CHUNK);
        if self.scratch.sums.len() < chunks {
            self.scratch.sums.resize(chunks, 0.0);
        }
        let (poses, beams, ends, alive) = (
            &self.state.poses,
            &self.bonds.beams,
            &self.bonds.ends,
            &self.bonds.alive,
        );
        let arrays = &self.bonds.arrays;
        let dt = self.thermal.delta_t;
        if let Some(soft) = self.softening.as_deref() {
            // A softened bond holds φ times the intact energy.
            let factor = &soft.factor;
            self.scratch.sums[..chunks]
                .par_iter_mut()
                .enumerate()
                .for_each(|(c, out)| {
                    let mut s = 0.0;
                    for b in c * BOND_CHUNK..((c + 1) * BOND_CHUNK).min(beams.len()) {
                        if alive[b] {
                            s +=
                                factor[b] * beams[b].energy(pair_poses(poses, arrays, ends, b), dt);
                        }
                    }
                    *out = s;
                });
            return self.scratch.sums[..chunks].iter().sum();
        }
        self.scratch.sums[..chunks]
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
        self.scratch.sums[..chunks].iter().sum()
    }

    pub(super) fn contact_energy(&mut self) -> f64 {
        let delta_t = self.thermal.delta_t;
        let chunks = self.contacts.pairs.len().div_ceil(BOND_CHUNK);
        if self.scratch.sums.len() < chunks {
            self.scratch.sums.resize(chunks, 0.0);
        }
        let poses = &self.state.poses;
        let map = self.cell.as_ref().map(|c| c.map);
        self.contacts
            .pairs
            .par_chunks(BOND_CHUNK)
            .zip(self.scratch.sums[..chunks].par_iter_mut())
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
        self.scratch.sums[..chunks].iter().sum()
    }

    pub(super) fn measure_energy(&mut self) {
        let (mut kt, mut kr) = (0.0, 0.0);
        let chunks = self.state.poses.len().div_ceil(ELEMENT_CHUNK);
        if self.scratch.pairs.len() < chunks {
            self.scratch.pairs.resize(chunks, [0.0; 2]);
        }
        self.state
            .velocity
            .par_chunks(ELEMENT_CHUNK)
            .zip(self.state.spin.par_chunks(ELEMENT_CHUNK))
            .zip(self.props.mass.par_chunks(ELEMENT_CHUNK))
            .zip(self.props.inertia.par_chunks(ELEMENT_CHUNK))
            .zip(self.scratch.pairs[..chunks].par_iter_mut())
            .for_each(|((((v, w), m), i), out)| {
                let mut a = [0.0, 0.0];
                for k in 0..v.len() {
                    a[0] += 0.5 * m[k] * v[k].length_squared();
                    a[1] += 0.5 * i[k] * w[k].length_squared();
                }
                *out = a;
            });
        for [a, b] in &self.scratch.pairs[..chunks] {
            kt += a;
            kr += b;
        }
        self.account.energy.kinetic_translational = kt;
        self.account.energy.kinetic_rotational = kr;
        // The bond pass of a measured step summed it already; otherwise one more pass.
        self.account.energy.bonds = match self.sums.bond_energy.take() {
            Some(e) => e,
            None => self.bond_energy(),
        };
        self.account.energy.contacts = if self.contacts.on {
            self.contact_energy()
        } else {
            0.0
        };
    }

    pub(super) fn check_energy(&mut self) -> Result<(), SolveError> {
        self.measure_energy();
        let e = self.account.energy;
        let elastic = e.bonds + e.contacts;
        self.account.peak_elastic = self.account.peak_elastic.max(elastic);
        let kinetic = e.kinetic_translational + e.kinetic_rotational;
        let kinetic_ratio = if self.account.peak_elastic > self.account.energy_floor {
            kinetic / self.account.peak_elastic
        } else if kinetic > self.account.energy_floor {
            f64::INFINITY
        } else {
            0.0
        };
        self.account.last_ratios.0 = kinetic_ratio;
        let supplied = e.initial + e.external_work.abs() + e.thermal_work.abs();
        let mech = e.mechanical();
        if !mech.is_finite()
            || mech > self.params.energy_growth_limit * supplied + self.account.energy_floor
        {
            // The element with the largest kinetic energy shows where it grew.
            let element = (0..self.state.poses.len())
                .max_by(|&a, &b| {
                    let ka = self.props.mass[a] * self.state.velocity[a].length_squared()
                        + self.props.inertia[a] * self.state.spin[a].length_squared();
                    let kb = self.props.mass[b] * self.state.velocity[b].length_squared()
                        + self.props.inertia[b] * self.state.spin[b].length_squared();
                    ka.total_cmp(&kb).then(b.cmp(&a))
                })
                .unwrap_or(0);
            return Err(self.unstable(
                Some(element),
                Symptom::EnergyGrowth {
                    mechanical: mech,
                    supplied,
                    limit: self.params.energy_growth_limit,
                },
            ));
        }
        Ok(())
    }

    pub(super) fn unstable(&self, element: Option<usize>, seen: Symptom) -> SolveError {
        let bond = element
            .and_then(|e| {
                timestep::stiffest_bond(
                    e,
                    &self.bonds.incidence,
                    &self.bonds.inc_start,
                    &self.bonds.beams,
                )
            })
            .map(|b| self.bonds.index.bond_of[b] as usize);
        SolveError::Unstable {
            step: self.clock.step,
            element,
            bond,
            cause: Instability {
                seen,
                time_step: self.clock.dt,
                limit: self.clock.critical.map(|c| c.limit),
            },
        }
    }
}

impl EnergyAccount {
    /// The account's sums and peaks, for a checkpoint ([`super::checkpoint`]).
    pub(super) fn save(&self, w: &mut super::checkpoint::Writer) {
        for x in self.energy.to_array().into_iter().chain([
            self.peak_elastic,
            self.peak_internal,
            self.last_ratios.0,
            self.last_ratios.1,
        ]) {
            w.f64(x);
        }
        w.bool(self.rebase_pending);
    }

    pub(super) fn load(
        &mut self,
        r: &mut super::checkpoint::Reader<'_>,
    ) -> Result<(), crate::SolveError> {
        let mut v = [0.0; 13];
        for x in &mut v {
            *x = r.f64()?;
        }
        self.energy = Energies::from_array(v[..9].try_into().expect("nine"));
        self.peak_elastic = v[9];
        self.peak_internal = v[10];
        self.last_ratios = (v[11], v[12]);
        self.rebase_pending = r.bool()?;
        Ok(())
    }
}
