//! The gather: each element's loads summed from its bonds' slots (or taken from the serial
//! pass's sums) and its contacts, damped, and the second half kick; then what follows from
//! the elements' partial sums (dissipation, reactions, the unbalanced-force ratio).

use dem_beam::ElementPose;
use glam::DVec3;
use rayon::prelude::*;

use super::contacts::Contacts;
use super::params::Damping;
use super::state::{Bonds, Partial, PassSums, SIDE_SIGN};
use super::step::Stages;
use super::update::ElementUpdate;
use super::{ELEMENT_CHUNK, ExplicitSim};
use crate::SolveError;

impl ExplicitSim {
    pub(super) fn gather(&mut self, stages: Stages) -> Result<(), SolveError> {
        let inputs = GatherInputs {
            stages,
            update: ElementUpdate::new(self.integration(), &self.props, &self.bounds),
            radii: &self.props.radii,
            poses: &self.state.poses,
            bonds: &self.bonds,
            sums: &self.sums,
            contacts: &self.contacts,
        };
        // The common step of a run: the bond sums scattered by the serial pass, no contacts,
        // nothing measured. Compiled apart, without the other stages' tests.
        let common = self.sums.scattered && !self.contacts.on && stages.kick && !stages.measure;
        self.loads
            .force
            .par_chunks_mut(ELEMENT_CHUNK)
            .zip(self.loads.torque.par_chunks_mut(ELEMENT_CHUNK))
            .zip(self.loads.internal_force.par_chunks_mut(ELEMENT_CHUNK))
            .zip(self.loads.internal_torque.par_chunks_mut(ELEMENT_CHUNK))
            .zip(self.state.velocity.par_chunks_mut(ELEMENT_CHUNK))
            .zip(self.state.spin.par_chunks_mut(ELEMENT_CHUNK))
            .zip(self.update_sums.chunks.par_iter_mut())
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

    /// What follows the elements' update of a step, from their partial sums: the energy
    /// dissipated, the contact refresh test, the unbalanced-force ratio of a measured step,
    /// the reactions; or the error of a non-finite load.
    pub(super) fn settle(&mut self, stages: Stages) -> Result<(), SolveError> {
        let mut total = Partial::default();
        for p in &self.update_sums.chunks {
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
            let bond = self.bonds.incidence
                [self.bonds.inc_start[e] as usize..self.bonds.inc_start[e + 1] as usize]
                .iter()
                .map(|&c| (c >> 1) as usize)
                .find(|&b| {
                    let s = &self.sums.slots[b];
                    !(s.f2.is_finite() && s.t[0].is_finite() && s.t[1].is_finite())
                });
            let mut err = self.unstable(Some(e), crate::Symptom::NonFiniteLoad { element: e });
            if let (Some(b), SolveError::Unstable { bond: slot, .. }) = (bond, &mut err) {
                *slot = Some(self.bonds.index.bond_of[b] as usize);
            }
            return Err(err);
        }
        if stages.kick {
            self.account.energy.dissipated += total.dissipated;
        }
        if self.contacts.on {
            let margin = self.contacts.margin;
            if total.moved > 0.25 * margin * margin {
                self.contacts.refresh_due = true;
            }
        }
        if stages.measure {
            self.account.peak_internal = self.account.peak_internal.max(total.internal);
            let force_ratio = (total.unbalanced
                / self.account.peak_internal.max(self.account.internal_floor))
            .sqrt();
            self.account.last_ratios.1 = force_ratio;
        }
        // Reactions R = m ü − F_int on the prescribed DOFs.
        for s in &mut self.bounds.sets {
            let mut r = [0.0; 6];
            for &e in &s.boundary.elements {
                let e = e as usize;
                for d in 0..3 {
                    if s.mask & (1 << d) != 0 {
                        r[d] += self.props.mass[e] * s.now[2][d] - self.loads.internal_force[e][d];
                    }
                    if s.mask & (8 << d) != 0 {
                        r[3 + d] += self.props.inertia[e] * s.now[2][3 + d]
                            - self.loads.internal_torque[e][d];
                    }
                }
            }
            s.reaction = r;
        }
        Ok(())
    }
}

/// What the gather reads: the components, but for the element chunk it writes
/// ([`ElementChunk`]), which is why the element radii and poses are taken apart from the rest
/// of their components.
pub(super) struct GatherInputs<'a> {
    pub(super) stages: Stages,
    pub(super) update: ElementUpdate<'a>,
    pub(super) radii: &'a [f64],
    pub(super) poses: &'a [ElementPose],
    pub(super) bonds: &'a Bonds,
    pub(super) sums: &'a PassSums,
    pub(super) contacts: &'a Contacts,
}

/// The element arrays of one chunk the gather writes.
pub(super) struct ElementChunk<'a> {
    pub(super) force: &'a mut [DVec3],
    pub(super) torque: &'a mut [DVec3],
    pub(super) fint: &'a mut [DVec3],
    pub(super) tint: &'a mut [DVec3],
    pub(super) vel: &'a mut [DVec3],
    pub(super) spin: &'a mut [DVec3],
}

/// The gather of the elements from `base` on: their loads summed, damped, and the second
/// half kick. `COMMON` is the common step ([`ExplicitSim::gather`]): which stages run is then
/// a constant (sums scattered, kick on, no contacts, nothing measured), and the compiler
/// leaves the others out.
#[inline(always)]
pub(super) fn gather_chunk<const COMMON: bool>(
    g: &GatherInputs,
    base: usize,
    chunk: ElementChunk,
) -> Partial {
    let ElementChunk {
        force,
        torque,
        fint,
        tint,
        vel,
        spin,
    } = chunk;
    let GatherInputs {
        radii,
        poses,
        bonds,
        sums,
        contacts,
        ..
    } = *g;
    let (slots, bond_internal) = (&sums.slots[..], &sums.bond_internal[..]);
    let (inc, inc_start) = (&bonds.incidence[..], &bonds.inc_start[..]);
    let (cforce, cinc, cinc_start, refresh_pos) = (
        &contacts.force[..],
        &contacts.incidence[..],
        &contacts.inc_start[..],
        &contacts.refresh_positions[..],
    );
    let scattered = COMMON || sums.scattered;
    let contacts_on = !COMMON && contacts.on;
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
