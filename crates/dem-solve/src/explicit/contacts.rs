//! Post-failure contacts: once a bond has broken, element pairs that come closer than the
//! sum of their radii repel with a linear spring on the overlap (module documentation,
//! "Contacts"). The list is rebuilt from the cell grid ([`super::contact::CellGrid`]) once an
//! element has moved half the search margin; each refresh may lower an automatic time step.

use dem_beam::ElementPose;
use glam::{DMat3, DVec3};
use rayon::prelude::*;

use super::cell::outer;
use super::contact::CellGrid;
use super::params::TimeStep;
use super::state::Bonds;
use super::{BOND_CHUNK, ExplicitSim};

/// The contacts: the listed pairs and their forces, what a refresh reads, and the
/// per-element constants a new contact is made from.
#[derive(Debug)]
pub(super) struct Contacts {
    /// Whether contacts are evaluated (from the first broken bond on).
    pub(super) on: bool,
    /// The search margin, m: pairs closer than R_i + R_j + margin are listed, and the list
    /// is rebuilt once an element has moved half of it.
    pub(super) margin: f64,
    /// Whether the list must be rebuilt before the next contact pass.
    pub(super) refresh_due: bool,
    /// The bonds (by pass position) broken since the list was made, whose pairs the next
    /// contact pass lists first ([`ExplicitSim::list_broken_pairs`]).
    pub(super) broken_since: Vec<u32>,
    pub(super) grid: CellGrid,
    /// The listed pairs, sorted by their ends.
    pub(super) pairs: Vec<ContactPair>,
    /// The previous list's buffer, reused by the next refresh.
    pub(super) spare: Vec<ContactPair>,
    /// Each pair's force on its second element, N.
    pub(super) force: Vec<DVec3>,
    /// CSR incidence of the pairs, coded `pair << 1 | side`.
    pub(super) inc_start: Vec<u32>,
    pub(super) incidence: Vec<u32>,
    /// The positions at the last refresh.
    pub(super) refresh_positions: Vec<DVec3>,
    /// Per contact chunk, Σ F₁ ⊗ d (periodic cells) and the thermal sum (see `contact_pass`).
    pub(super) virial: Vec<DMat3>,
    pub(super) thermal: Vec<f64>,
    /// Per element, the mean axial stiffness of its bonds (N/m): a new contact between two
    /// elements that were not bonded gets the mean of theirs.
    pub(super) default_stiffness: Vec<f64>,
    /// Per element, the CTE of its bonds' segments on its side (1/K): what its contacts'
    /// rest distances expand with.
    pub(super) element_expansion: Vec<f64>,
}

impl Contacts {
    /// No contact yet among the elements of `radii` joined by `bonds`, searched within
    /// `margin` (a fraction of the smallest radius, [`super::ContactParams::margin`]).
    pub(super) fn new(bonds: &Bonds, radii: &[f64], margin: f64) -> Self {
        let n = radii.len();
        let nb = bonds.len();
        let global_kn = if nb > 0 {
            bonds.beams.iter().map(|b| b.axial_stiffness).sum::<f64>() / nb as f64
        } else {
            0.0
        };
        let default_stiffness = (0..n)
            .map(|e| {
                let row =
                    &bonds.incidence[bonds.inc_start[e] as usize..bonds.inc_start[e + 1] as usize];
                if row.is_empty() {
                    global_kn
                } else {
                    row.iter()
                        .map(|&c| bonds.beams[(c >> 1) as usize].axial_stiffness)
                        .sum::<f64>()
                        / row.len() as f64
                }
            })
            .collect();
        let element_expansion = {
            let mut sum = vec![0.0f64; n];
            let mut count = vec![0u32; n];
            for (beam, ends) in bonds.beams.iter().zip(&bonds.ends) {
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
        Self {
            margin: margin * radii.iter().copied().fold(f64::INFINITY, f64::min),
            on: false,
            refresh_due: false,
            broken_since: Vec::new(),
            grid: CellGrid::default(),
            pairs: Vec::new(),
            spare: Vec::new(),
            force: Vec::new(),
            inc_start: vec![0; n + 1],
            incidence: Vec::new(),
            refresh_positions: Vec::new(),
            virial: Vec::new(),
            thermal: Vec::new(),
            default_stiffness,
            element_expansion,
        }
    }
}

/// One listed pair.

#[derive(Clone, Copy, Debug, Default)]
pub(super) struct ContactPair {
    pub(super) ends: [u32; 2],
    pub(super) stiffness: f64,
    /// Rest distance at ΔT = 0; at ΔT it is `rest + expansion·ΔT`.
    pub(super) rest: f64,
    /// d(rest)/dΔT: the rest distance grows and shrinks with the two elements, as their
    /// bonds' free lengths do (m/K).
    pub(super) expansion: f64,
    /// In a periodic cell, the reference offset k∘L₀ of the image of `ends[1]` in contact
    /// (world offset F·(k∘L₀)); zero in a box.
    pub(super) image: DVec3,
}

impl ExplicitSim {
    pub(super) fn refresh_contacts(&mut self) {
        let margin = self.contacts.margin;
        let positions: Vec<DVec3> = self.state.poses.iter().map(|p| p.position).collect();
        let old = std::mem::take(&mut self.contacts.pairs);
        let mut pairs = std::mem::take(&mut self.contacts.spare);
        pairs.clear();
        {
            // The components the listing reads, beside the grid it borrows mutably.
            let (bonds, radii, delta_t) = (&self.bonds, &self.props.radii, self.thermal.delta_t);
            let (mean_kn, expansion) = (
                &self.contacts.default_stiffness,
                &self.contacts.element_expansion,
            );
            let scale = self.params.contact.stiffness_scale;
            let map = self.cell.as_ref().map(|c| c.map);
            let mut list = |i: u32, j: u32, image: DVec3| {
                let (start, end) = (bonds.inc_start[i as usize], bonds.inc_start[i as usize + 1]);
                let mut broken_k = None;
                for &code in &bonds.incidence[start as usize..end as usize] {
                    let b = (code >> 1) as usize;
                    let other = bonds.ends[b][1 - (code & 1) as usize];
                    if other == j {
                        if bonds.alive[b] {
                            return;
                        }
                        broken_k = Some(bonds.beams[b].axial_stiffness);
                    }
                }
                let k = broken_k.unwrap_or(0.5 * (mean_kn[i as usize] + mean_kn[j as usize]));
                // A pair listed before keeps its rest distance while listed.
                let (rest, grow) = match old.binary_search_by_key(&[i, j], |c| c.ends) {
                    Ok(k) => (old[k].rest, old[k].expansion),
                    Err(_) => {
                        let chord = positions[j as usize] - positions[i as usize]
                            + map.map_or(DVec3::ZERO, |f| f * image);
                        rest_at_listing(
                            [radii[i as usize], radii[j as usize]],
                            [expansion[i as usize], expansion[j as usize]],
                            chord,
                            delta_t,
                        )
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
                    .contacts
                    .grid
                    .periodic_pairs_within(&positions, radii, margin, &c.cell, c.map, &mut list),
                None => self
                    .contacts
                    .grid
                    .pairs_within(&positions, radii, margin, |i, j| list(i, j, DVec3::ZERO)),
            }
        }
        pairs.sort_unstable_by_key(|c| c.ends);
        self.contacts.pairs = pairs;
        self.contacts.spare = old;
        self.contacts.broken_since.clear();
        self.index_contacts();
        self.contacts.refresh_positions = positions;
        self.contacts.refresh_due = false;
        self.contact_time_step();
    }

    /// Lists the pairs of the bonds broken since the list was made, without a search of the
    /// grid: a step that breaks bonds (most steps of a cooling once it cracks) would otherwise
    /// pay a search over the whole sample. Each pair gets what a refresh would give it (its
    /// broken bond's axial stiffness, a rest distance of R_i + R_j or its current distance if
    /// smaller, the bond's image in a cell), and is listed whatever its distance: until the
    /// next refresh, which the motion since the last one still decides, every element stays
    /// within half the margin of where it was then, so no other pair can come into touch
    /// unlisted. The other pairs keep their listing until that refresh.
    pub(super) fn list_broken_pairs(&mut self) {
        let mut broken = std::mem::take(&mut self.contacts.broken_since);
        let mut added: Vec<ContactPair> = broken
            .iter()
            .map(|&b| self.broken_pair(b as usize))
            .collect();
        added.sort_unstable_by_key(|c| c.ends);
        broken.clear();
        self.contacts.broken_since = broken;
        let old = std::mem::take(&mut self.contacts.pairs);
        let mut merged = std::mem::take(&mut self.contacts.spare);
        merged.clear();
        merged.reserve(old.len() + added.len());
        // Both sorted by ends, and no pair in both (a pair is listed only once its bond is
        // broken).
        let (mut a, mut b) = (old.iter().peekable(), added.iter().peekable());
        while let (Some(x), Some(y)) = (a.peek(), b.peek()) {
            if x.ends < y.ends {
                merged.push(**x);
                a.next();
            } else {
                merged.push(**y);
                b.next();
            }
        }
        merged.extend(a);
        merged.extend(b);
        self.contacts.pairs = merged;
        self.contacts.spare = old;
        self.index_contacts();
        self.contact_time_step();
    }

    /// The contact a refresh would list for the pair of broken bond `b` (pass position).
    fn broken_pair(&self, b: usize) -> ContactPair {
        let [p, q] = self.bonds.ends[b];
        // The reference offset of the bond's second end, the image the pair is in touch by.
        let (offset, map) = match self.cell.as_deref() {
            Some(c) => (
                c.crossing
                    .binary_search_by_key(&(b as u32), |&(k, _)| k)
                    .map_or(DVec3::ZERO, |k| c.crossing[k].1),
                Some(c.map),
            ),
            None => (DVec3::ZERO, None),
        };
        let (i, j, image) = if p < q {
            (p as usize, q as usize, offset)
        } else {
            (q as usize, p as usize, -offset)
        };
        let (radii, expansion) = (&self.props.radii, &self.contacts.element_expansion);
        let chord = self.state.poses[j].position - self.state.poses[i].position
            + map.map_or(DVec3::ZERO, |f| f * image);
        let (rest, expansion) = rest_at_listing(
            [radii[i], radii[j]],
            [expansion[i], expansion[j]],
            chord,
            self.thermal.delta_t,
        );
        ContactPair {
            ends: [i as u32, j as u32],
            stiffness: self.bonds.beams[b].axial_stiffness * self.params.contact.stiffness_scale,
            rest,
            expansion,
            image,
        }
    }

    /// The contacts' forces and incidence, made again for the current list.
    fn index_contacts(&mut self) {
        self.contacts.force.clear();
        self.contacts
            .force
            .resize(self.contacts.pairs.len(), DVec3::ZERO);
        let n = self.state.poses.len();
        self.contacts.inc_start.clear();
        self.contacts.inc_start.resize(n + 1, 0);
        for c in &self.contacts.pairs {
            self.contacts.inc_start[c.ends[0] as usize + 1] += 1;
            self.contacts.inc_start[c.ends[1] as usize + 1] += 1;
        }
        for e in 0..n {
            self.contacts.inc_start[e + 1] += self.contacts.inc_start[e];
        }
        self.contacts.incidence.clear();
        self.contacts
            .incidence
            .resize(2 * self.contacts.pairs.len(), 0);
        let mut fill = self.contacts.inc_start.clone();
        for (k, c) in self.contacts.pairs.iter().enumerate() {
            for side in 0..2 {
                let e = c.ends[side] as usize;
                self.contacts.incidence[fill[e] as usize] = ((k as u32) << 1) | side as u32;
                fill[e] += 1;
            }
        }
    }

    /// With an automatic step, adds the contacts' Gershgorin rows (k n nᵀ: at most
    /// k·√3·(1/m_i + 1/√(m_i m_j)) per translational row) to the bonds' (kept from the
    /// reference state, broken bonds included, so the bound stays conservative) and lowers
    /// the time step if the contacts made the sample stiffer than the step allows.
    pub(super) fn contact_time_step(&mut self) {
        let TimeStep::Auto { safety } = self.params.time_step else {
            return;
        };
        let mut extra = vec![0.0f64; self.state.poses.len()];
        for c in &self.contacts.pairs {
            let [i, j] = [c.ends[0] as usize, c.ends[1] as usize];
            let cross = 1.0 / (self.props.mass[i] * self.props.mass[j]).sqrt();
            let k = c.stiffness * 3f64.sqrt();
            extra[i] += k * (1.0 / self.props.mass[i] + cross);
            extra[j] += k * (1.0 / self.props.mass[j] + cross);
        }
        let worst = self
            .clock
            .bond_rows
            .iter()
            .zip(&extra)
            .map(|(r, x)| r[0].max(r[1]).max(r[2]) + x)
            .fold(0.0, f64::max);
        if worst > 0.0 {
            let dt = safety * 2.0 / worst.sqrt();
            if dt < self.clock.dt {
                self.clock.dt = dt;
                self.clock.reductions += 1;
            }
        }
    }

    /// The contact forces, and per chunk their virial (periodic cells) and their thermal
    /// sum Σ N·d(rest)/dΔT (N = −k·overlap, compression negative, as a bond's N κ).
    pub(super) fn contact_pass(&mut self) {
        let poses = &self.state.poses;
        let contacts = &self.contacts.pairs;
        let map = self.cell.as_ref().map(|c| c.map);
        let delta_t = self.thermal.delta_t;
        let chunks = contacts.len().div_ceil(BOND_CHUNK);
        self.contacts.virial.resize(chunks, DMat3::ZERO);
        self.contacts.thermal.resize(chunks, 0.0);
        self.contacts
            .force
            .par_chunks_mut(BOND_CHUNK)
            .zip(self.contacts.virial.par_iter_mut())
            .zip(self.contacts.thermal.par_iter_mut())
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
}

/// The rest distance at ΔT = 0 and its d/dΔT of a pair listed for the first time, with radii
/// `radii`, its elements' CTEs `expansion` and chord `chord` at `delta_t`. A contact is born
/// unloaded: its rest distance is R_i + R_j, or the distance at its first listing if that is
/// smaller (pairs overlapping in the packing, or brought closer by thermal shrinkage). The two
/// elements expand with the temperature as their bonds do (R(1 + α ΔT)), and so does the rest
/// distance: a uniform thermal shrinkage loads no contact.
fn rest_at_listing(radii: [f64; 2], expansion: [f64; 2], chord: DVec3, delta_t: f64) -> (f64, f64) {
    let [ri, rj] = radii;
    let alpha = (ri * expansion[0] + rj * expansion[1]) / (ri + rj);
    let rest = (ri + rj).min(chord.length() / (1.0 + alpha * delta_t));
    (rest, rest * alpha)
}

/// A contact's chord from its first element to (the image of) its second; `map` is the
/// periodic cell's F, `None` in a box.
#[inline]
pub(super) fn contact_chord(poses: &[ElementPose], map: Option<DMat3>, c: &ContactPair) -> DVec3 {
    let d = poses[c.ends[1] as usize].position - poses[c.ends[0] as usize].position;
    match map {
        Some(f) => d + f * c.image,
        None => d,
    }
}

impl Contacts {
    /// The contact list and what decides its next refresh, for a checkpoint
    /// ([`super::checkpoint`]).
    pub(super) fn save(&self, w: &mut super::checkpoint::Writer) {
        w.bool(self.on);
        w.bool(self.refresh_due);
        w.len(self.pairs.len());
        for c in &self.pairs {
            w.u32(c.ends[0]);
            w.u32(c.ends[1]);
            w.f64(c.stiffness);
            w.f64(c.rest);
            w.f64(c.expansion);
            w.vec3(c.image);
        }
        w.vec3s(&self.force);
        w.u32s(&self.inc_start);
        w.u32s(&self.incidence);
        w.vec3s(&self.refresh_positions);
        w.u32s(&self.broken_since);
    }

    pub(super) fn load(
        &mut self,
        r: &mut super::checkpoint::Reader<'_>,
    ) -> Result<(), crate::SolveError> {
        self.on = r.bool()?;
        self.refresh_due = r.bool()?;
        let n = r.len(56)?;
        self.pairs.clear();
        for _ in 0..n {
            self.pairs.push(ContactPair {
                ends: [r.u32()?, r.u32()?],
                stiffness: r.f64()?,
                rest: r.f64()?,
                expansion: r.f64()?,
                image: r.vec3()?,
            });
        }
        self.force = r.vec3s()?;
        self.inc_start = r.u32s()?;
        self.incidence = r.u32s()?;
        self.refresh_positions = r.vec3s()?;
        self.broken_since = r.u32s()?;
        Ok(())
    }
}
