//! The bonded network both solvers work on: elements and the beams between them.

use dem_beam::{BeamBond, BeamMaterial, ElementPose};
use glam::DVec3;
use rayon::prelude::*;

use crate::{ModelDefect, SolveError};

/// Elements (reference positions and radii) and the cohesive beams joining them, with
/// orientations taken as the identity in the reference state.
///
/// This is the mechanical view of a sample: which phase an element belongs to only matters
/// through the beam parameters already baked into [`BondedModel::beams`].
#[derive(Clone, Debug)]
pub struct BondedModel {
    /// Reference centres, m.
    pub positions: Vec<DVec3>,
    /// Radii, m.
    pub radii: Vec<f64>,
    /// The two elements of each bond.
    pub ends: Vec<[u32; 2]>,
    /// The beam of each bond, made in the reference state.
    pub beams: Vec<BeamBond>,
    /// The energy each bond dissipates from its strength to full failure when it softens
    /// ([`BondedModel::set_fracture_energies`]), J; 0 for a bond that breaks brittle. Empty
    /// (the default): every bond breaks brittle, by the paper's stress criterion.
    pub fracture_work: Vec<f64>,
}

impl BondedModel {
    /// Makes a beam for every pair in `ends`; `materials(b)` gives the parameters of the two
    /// segments of bond `b` (element `ends[b][0]`'s side first).
    pub fn build(
        positions: Vec<DVec3>,
        radii: Vec<f64>,
        ends: Vec<[u32; 2]>,
        materials: impl Fn(usize) -> [BeamMaterial; 2] + Sync,
    ) -> Result<Self, SolveError> {
        check_topology(&positions, &radii, &ends)?;
        let beams = ends
            .par_iter()
            .enumerate()
            .map(|(b, &[i, j])| {
                let (i, j) = (i as usize, j as usize);
                let [m1, m2] = materials(b);
                BeamBond::new(
                    [ElementPose::at(positions[i]), ElementPose::at(positions[j])],
                    [radii[i], radii[j]],
                    [&m1, &m2],
                )
                .map_err(|source| SolveError::Bond { bond: b, source })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            positions,
            radii,
            ends,
            beams,
            fracture_work: Vec::new(),
        })
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Whether the model has no elements.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// The reference pose of element `i`.
    pub fn reference_pose(&self, i: u32) -> ElementPose {
        ElementPose::at(self.positions[i as usize])
    }

    /// The 12×12 tangent stiffness of bond `b` about the reference state (P₁, ω₁, P₂, ω₂).
    pub fn reference_stiffness(&self, b: usize) -> [[f64; 12]; 12] {
        let [i, j] = self.ends[b];
        self.beams[b].stiffness([self.reference_pose(i), self.reference_pose(j)], 0.0)
    }

    /// [`BondedModel::reference_stiffness`] of every bond, in parallel.
    pub fn reference_stiffnesses(&self) -> Vec<[[f64; 12]; 12]> {
        (0..self.ends.len())
            .into_par_iter()
            .map(|b| self.reference_stiffness(b))
            .collect()
    }

    /// The bounding box of the spheres (centres ± radii).
    pub fn bounding_box(&self) -> (DVec3, DVec3) {
        self.positions.iter().zip(&self.radii).fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), (p, r)| (lo.min(*p - *r), hi.max(*p + *r)),
        )
    }

    /// Connected components of the bond graph: a component id per element, and the number
    /// of components. Ids are numbered by their smallest element, so they are deterministic.
    pub fn components(&self) -> (Vec<u32>, usize) {
        self.active_components(None)
    }

    /// [`BondedModel::components`] counting only the bonds with `active[b]` (unbroken).
    pub fn active_components(&self, active: Option<&[bool]>) -> (Vec<u32>, usize) {
        bond_components(self.len(), &self.ends, active)
    }
}

/// The regularised softening of the bonds ([`dem_beam::softening`]): the energy a bond
/// dissipates to full failure from the material's fracture energy G_f.
///
/// A plane cuts the bonds of a network with an isotropic orientation distribution at
/// Σ_b L_b |cos θ_b| / V = Σ_b L_b / 2V per unit area; if each bond it cuts dissipates g per
/// unit of its section S_b, the plane dissipates g Σ_b S_b L_b / 2V per unit area. Asking for
/// G_f gives one g for the whole sample, g = 2 V G_f / Σ_b S_b L_b: a bond's share of a crack
/// plane is proportional to its section, and the bonds' total section per unit of crack area
/// does not depend on the element size (the crack-band argument of Bažant & Oh 1983 applied
/// to the band of bonds a crack cuts). A bond between two phases takes the smaller G_f of the
/// two, and breaks brittle when either phase has none.
impl BondedModel {
    /// Sets [`BondedModel::fracture_work`] from the fracture energy of each phase
    /// (`energies[p]`, J/m², `None`: brittle), for the bonds of `sample` (the sample this model
    /// was made from); the sample's container gives V. A bond's section S_b is that of its
    /// weaker segment (the smaller S σ_f) and its work g S_b.
    ///
    /// # Errors
    /// [`SolveError::SnapBack`] when a bond is too long to soften with its phase's G_f (its
    /// work to failure would not exceed the elastic energy it holds at its strength in
    /// tension), naming the phase, the element size and the smallest G_f that works;
    /// [`SolveError::OutOfRange`] for a G_f that is not finite and positive;
    /// [`SolveError::LengthMismatch`] for a sample of other bonds.
    pub fn set_fracture_energies(
        &mut self,
        sample: &dem_domain::Sample,
        energies: &[Option<f64>],
    ) -> Result<(), SolveError> {
        if sample.bonds.len() != self.beams.len() {
            return Err(SolveError::LengthMismatch {
                what: "sample bonds",
                expected: self.beams.len(),
                got: sample.bonds.len(),
            });
        }
        if let Some(&g) = energies
            .iter()
            .flatten()
            .find(|g| !(g.is_finite() && **g > 0.0))
        {
            return Err(SolveError::OutOfRange {
                name: "fracture energy (J/m²)",
                value: g,
                expected: "finite and > 0",
            });
        }
        self.fracture_work.clear();
        if energies.iter().all(Option::is_none) {
            return Ok(());
        }
        let energy_of = |e: u32| {
            energies
                .get(sample.phases[e as usize] as usize)
                .copied()
                .flatten()
        };
        // Each bond's governing phase and fracture energy.
        let per_bond: Vec<Option<(u8, f64)>> = (0..self.beams.len())
            .map(|b| {
                let bond = sample.bonds[b];
                if sample.is_bridge(b) {
                    return energies.first().copied().flatten().map(|g| (0, g));
                }
                let (pi, pj) = (
                    sample.phases[bond.i as usize],
                    sample.phases[bond.j as usize],
                );
                match (energy_of(bond.i), energy_of(bond.j)) {
                    (Some(gi), Some(gj)) if gi <= gj => Some((pi, gi)),
                    (Some(_), Some(gj)) => Some((pj, gj)),
                    _ => None,
                }
            })
            .collect();
        let section_length: f64 = self
            .beams
            .iter()
            .map(|b| weaker_section(b) * b.reference_length())
            .sum();
        let share = 2.0 * sample.container.volume() / section_length;
        let mut work = vec![0.0; self.beams.len()];
        // The worst bond (largest G_f it needs) of each phase that fails.
        let mut worst: Option<(u8, f64, f64, f64)> = None;
        for (b, beam) in self.beams.iter().enumerate() {
            let Some((phase, g)) = per_bond[b] else {
                continue;
            };
            let section = weaker_section(beam);
            // The elastic energy at the strength in pure tension, N_f²/(2 k_n).
            let peak = peak_tension(beam);
            let held = 0.5 * peak * peak / beam.axial_stiffness;
            work[b] = g * share * section;
            if work[b] <= held {
                let needed = held / (share * section);
                if worst.is_none_or(|w| needed > w.2) {
                    worst = Some((phase, g, needed, beam.reference_length()));
                }
            }
        }
        if let Some((phase, g, smallest, length)) = worst {
            return Err(SolveError::SnapBack {
                phase,
                fracture_energy: g,
                length,
                element_size: 2.0 * sample.mean_radius(),
                smallest,
            });
        }
        self.fracture_work = work;
        Ok(())
    }

    /// A model whose beams are those of this one with their stiffnesses scaled by
    /// `factors[b]` (a softened bond's secant, [`crate::ExplicitSim::stiffness_factors`]): what
    /// a frozen test of a damaged sample solves with.
    ///
    /// # Errors
    /// [`SolveError::LengthMismatch`] for a slice that is not one factor per bond.
    pub fn with_secant_stiffness(&self, factors: &[f64]) -> Result<Self, SolveError> {
        if factors.len() != self.beams.len() {
            return Err(SolveError::LengthMismatch {
                what: "stiffness factors",
                expected: self.beams.len(),
                got: factors.len(),
            });
        }
        let mut secant = self.clone();
        for (beam, &f) in secant.beams.iter_mut().zip(factors) {
            if f != 1.0 {
                *beam = scaled_beam(beam, f);
            }
        }
        Ok(secant)
    }
}

/// `beam` with its stiffnesses times `factor`: the secant of a softened bond.
pub(crate) fn scaled_beam(beam: &BeamBond, factor: f64) -> BeamBond {
    let mut b = *beam;
    b.axial_stiffness *= factor;
    b.torsion_stiffness *= factor;
    for k in &mut b.bending_stiffness {
        *k *= factor;
    }
    b
}

/// The axial force at which `beam` reaches its strength in pure tension, min_k S_k σ_f,k, N.
pub(crate) fn peak_tension(beam: &BeamBond) -> f64 {
    (0..2)
        .map(|k| beam.sections[k].area * beam.strength[k])
        .fold(f64::INFINITY, f64::min)
}

/// The section of `beam`'s segment that reaches its strength first in tension, m².
pub(crate) fn weaker_section(beam: &BeamBond) -> f64 {
    let k = if beam.sections[0].area * beam.strength[0] <= beam.sections[1].area * beam.strength[1]
    {
        0
    } else {
        1
    };
    beam.sections[k].area
}

/// How a bond between two phases gets its beam (the interface bonds of a composite).
///
/// In every rule each half of the beam expands with the CTE of its own element's phase, so
/// an interface bond's free length follows the radius-weighted mix of the two CTEs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum InterfaceRule {
    /// Two beam segments in series, split at the contact point, each with its own phase's
    /// E_μ, r_m and strength. Default: with it the residual stress field around an inclusion
    /// follows the concentric-sphere solution within a few percent from r/a ≈ 1.3 outwards,
    /// where the weaker-phase rule comes out 8–10 % low (measured on a ~40k-element periodic
    /// cell around one alumina sphere of seven mean element radii, static solver).
    #[default]
    Series,
    /// The whole beam with the parameters (E_μ, r_m, strength) of the phase with the smaller
    /// E_μ: the weak phase governs.
    WeakerPhase,
    /// The arithmetic mean of the two phases' E_μ, r_m and strength.
    Mean,
}

impl BondedModel {
    /// The mechanical model of a bonded sample: phase `p` of the sample uses `phases[p]`;
    /// bonds between phases follow `rule`.
    ///
    /// A periodic sample is refused ([`SolveError::InvalidModel`]): its bonds across the
    /// cell faces only make sense with their image shifts, see
    /// [`crate::periodic::PeriodicModel`].
    pub fn from_sample(
        sample: &dem_domain::Sample,
        phases: &[BeamMaterial],
        rule: InterfaceRule,
    ) -> Result<Self, SolveError> {
        if sample.periodic_cell().is_some() {
            return Err(SolveError::InvalidModel(ModelDefect::PeriodicSample));
        }
        let pair = bond_materials(sample, phases, rule)?;
        let ends: Vec<[u32; 2]> = sample.bonds.iter().map(|b| [b.i, b.j]).collect();
        Self::build(sample.positions.clone(), sample.radii.clone(), ends, pair)
    }
}

/// The two segment materials of each bond of `sample` (element `i`'s side first): phase `p`
/// uses `phases[p]`, bonds between phases follow `rule`.
pub(crate) fn bond_materials<'a>(
    sample: &'a dem_domain::Sample,
    phases: &'a [BeamMaterial],
    rule: InterfaceRule,
) -> Result<impl Fn(usize) -> [BeamMaterial; 2] + Sync + 'a, SolveError> {
    if let Some(p) = sample.phases.iter().find(|&&p| p as usize >= phases.len()) {
        return Err(SolveError::InvalidModel(
            ModelDefect::PhaseWithoutMaterial {
                phase: u32::from(*p),
                materials: phases.len(),
            },
        ));
    }
    let material = |e: u32| phases[sample.phases[e as usize] as usize];
    Ok(move |b: usize| -> [BeamMaterial; 2] {
        let bond = sample.bonds[b];
        let (i, j) = (bond.i, bond.j);
        let (mi, mj) = (material(i), material(j));
        if sample.is_bridge(b) {
            // Two inclusions touch through a matrix film the elements do not resolve.
            return [phases[0], phases[0]];
        }
        if sample.phases[i as usize] == sample.phases[j as usize] {
            return [mi, mj];
        }
        let with_own_cte = |m: BeamMaterial, own: &BeamMaterial| BeamMaterial {
            thermal_expansion: own.thermal_expansion,
            ..m
        };
        match rule {
            InterfaceRule::Series => [mi, mj],
            InterfaceRule::WeakerPhase => {
                let weak = if mi.young_modulus <= mj.young_modulus {
                    mi
                } else {
                    mj
                };
                [with_own_cte(weak, &mi), with_own_cte(weak, &mj)]
            }
            InterfaceRule::Mean => {
                let mean = BeamMaterial {
                    young_modulus: 0.5 * (mi.young_modulus + mj.young_modulus),
                    poisson_ratio: 0.5 * (mi.poisson_ratio + mj.poisson_ratio),
                    radius_ratio: 0.5 * (mi.radius_ratio + mj.radius_ratio),
                    thermal_expansion: 0.0,
                    strength: 0.5 * (mi.strength + mj.strength),
                };
                [with_own_cte(mean, &mi), with_own_cte(mean, &mj)]
            }
        }
    })
}

/// The six face sets of a box-shaped sample, in [`crate::FaceSets`] order.
pub fn face_sets(sample: &dem_domain::Sample) -> crate::FaceSets {
    face_layers(sample, 2.0 * sample.mean_radius())
}

/// The six face sets of `sample` as layers of `thickness` (m) ([`dem_domain::Sample::face_layer`]).
pub fn face_layers(sample: &dem_domain::Sample, thickness: f64) -> crate::FaceSets {
    use dem_domain::Face;
    [
        Face::XMin,
        Face::XMax,
        Face::YMin,
        Face::YMax,
        Face::ZMin,
        Face::ZMax,
    ]
    .map(|f| sample.face_layer(f, thickness))
}

/// Supports that hold each bond-graph component by its first element (`component[e]` of
/// `count`): `dofs(c)` of its DOFs, from the first (3: its translation; 6: all of it).
pub(crate) fn hold_first_of_each(
    component: &[u32],
    count: usize,
    dofs: impl Fn(usize) -> usize,
) -> Vec<bool> {
    let mut fixed = vec![false; 6 * component.len()];
    let mut held = vec![false; count];
    for (e, &c) in component.iter().enumerate() {
        let c = c as usize;
        if !held[c] {
            held[c] = true;
            fixed[6 * e..6 * e + dofs(c)].fill(true);
        }
    }
    fixed
}

/// Connected components of `n` elements joined by the `ends` with `active[b]` (all when
/// `None`), by union–find: a component id per element, numbered by their smallest element
/// so they are deterministic, and the number of components.
pub(crate) fn bond_components(
    n: usize,
    ends: &[[u32; 2]],
    active: Option<&[bool]>,
) -> (Vec<u32>, usize) {
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn find(parent: &mut [u32], mut i: u32) -> u32 {
        while parent[i as usize] != i {
            let p = parent[i as usize];
            parent[i as usize] = parent[p as usize];
            i = p;
        }
        i
    }
    for (bond, &[a, b]) in ends.iter().enumerate() {
        if active.is_some_and(|m| !m[bond]) {
            continue;
        }
        let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
        if ra != rb {
            let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
            parent[hi as usize] = lo;
        }
    }
    let mut id = vec![u32::MAX; n];
    let mut count = 0;
    for i in 0..n {
        let root = find(&mut parent, i as u32) as usize;
        if id[root] == u32::MAX {
            id[root] = count;
            count += 1;
        }
        id[i] = id[root];
    }
    (id, count as usize)
}

/// One radius per position, and every bond between two distinct existing elements.
pub(crate) fn check_topology(
    positions: &[DVec3],
    radii: &[f64],
    ends: &[[u32; 2]],
) -> Result<(), SolveError> {
    if positions.len() != radii.len() {
        return Err(SolveError::InvalidModel(ModelDefect::Count {
            what: "radii",
            got: radii.len(),
            per: "positions",
            expected: positions.len(),
        }));
    }
    let n = positions.len();
    if let Some((b, e)) = ends
        .iter()
        .enumerate()
        .find(|(_, e)| e[0] as usize >= n || e[1] as usize >= n || e[0] == e[1])
    {
        return Err(SolveError::InvalidModel(ModelDefect::BondEnds {
            bond: b,
            ends: *e,
            elements: n,
        }));
    }
    Ok(())
}
