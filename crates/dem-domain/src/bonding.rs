//! Bonding a packing to a target mean coordination number.
//!
//! # Method
//!
//! Candidate pairs are all pairs with `d_ij ≤ c · (R_i + R_j)` (cell list, `c` =
//! [`BondingParams::cutoff_factor`]). They are sorted by normalised length
//! `d_ij / (R_i + R_j)`, ties broken by `(i, j)` so the result is deterministic, and the first
//! `round(cn · N / 2)` are bonded: the closest pairs, whatever their position, so the bond
//! network follows the contact network of the packing and is as isotropic as it.
//!
//! Elements with fewer than 3 bonds make the stiffness matrix of a beam lattice singular
//! (an element with 1 or 2 bonds can spin or swing freely). They are handled according to
//! [`LowCoordination`]: by default each gets bonds to its nearest not-yet-bonded candidates
//! until it has 3, and the same number of the longest bonds whose two ends both keep ≥ 3
//! bonds are dropped elsewhere, so cn stays on target. Either way the
//! [`BondingReport`] says how many there were and what was done.
//!
//! If there are too few candidates (high cn, an element without 3 candidates), the cutoff
//! grows by 25 % up to [`BondingParams::max_cutoff_factor`]; past it the call fails with
//! [`DomainError::CoordinationUnreachable`].
//!
//! In a periodic sample the same rule runs on minimum-image distances: pairs across the
//! cell faces are candidates like any other, so the bulk cn is the target cn (there is no
//! surface layer with fewer bonds), and each bond records the [`Bond::shift`] of the image
//! it reaches. The candidate reach must stay below half the cell
//! ([`DomainError::PeriodicCellTooSmall`] otherwise).

use rayon::prelude::*;

use crate::cell::{neighbour_pairs, neighbour_pairs_periodic};
use crate::error::{DomainError, check_positive};
use crate::sample::{Bond, Sample, histogram};

/// Smallest accepted target coordination number.
pub const MIN_CN: f64 = 3.0;
/// Largest accepted target coordination number.
pub const MAX_CN: f64 = 20.0;

/// What to do with elements that end up with fewer than 3 bonds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LowCoordination {
    /// Bond them to their nearest candidates and drop the longest surplus bonds elsewhere
    /// (default: keeps every element and the target cn).
    #[default]
    AddNearest,
    /// Remove them from the sample (renumbering the others) and bond again.
    Remove,
    /// Leave them (the report still counts them).
    Keep,
}

/// Parameters of [`bond_to_coordination`].
#[derive(Debug, Clone, PartialEq)]
pub struct BondingParams {
    /// Target mean coordination number `2·bonds/elements`, in [`MIN_CN`, `MAX_CN`]. The
    /// study's calibrated range is 5.5–13. Default 6.
    pub target_cn: f64,
    /// Initial candidate cutoff, as a multiple of `R_i + R_j`. Default 1.5: contains about
    /// 8–9 candidate pairs per element in a dense packing, enough for cn 13 plus the
    /// low-coordination fix, while keeping the candidate list small.
    pub cutoff_factor: f64,
    /// Largest cutoff the search may grow to. Default 3: beyond it bonds are no longer
    /// between neighbours.
    pub max_cutoff_factor: f64,
    /// Policy for elements with fewer than 3 bonds. Default [`LowCoordination::AddNearest`].
    pub low_coordination: LowCoordination,
}

impl Default for BondingParams {
    fn default() -> Self {
        Self {
            target_cn: 6.0,
            cutoff_factor: 1.5,
            max_cutoff_factor: 3.0,
            low_coordination: LowCoordination::AddNearest,
        }
    }
}

/// What [`bond_to_coordination`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct BondingReport {
    /// The requested cn.
    pub target_cn: f64,
    /// The cn of the result (`2·bonds/elements`); within `1/N` of the target unless the
    /// low-coordination fix could not drop enough bonds.
    pub achieved_cn: f64,
    /// Number of bonds.
    pub n_bonds: usize,
    /// Candidate cutoff actually used (× `R_i + R_j`).
    pub cutoff_factor: f64,
    /// Elements that had fewer than 3 bonds after the plain shortest-pairs selection.
    pub n_low_coordination: usize,
    /// What was done about them.
    pub action: LowCoordination,
    /// Bonds added to reach 3 bonds per element.
    pub bonds_added: usize,
    /// Longest surplus bonds dropped to keep cn on target.
    pub bonds_removed: usize,
    /// Elements removed from the sample (policy [`LowCoordination::Remove`]).
    pub elements_removed: usize,
    /// Elements still with fewer than 3 bonds at the end (0 unless `Keep`).
    pub n_low_coordination_final: usize,
    /// Largest normalised bond length `d_ij / (R_i + R_j)`.
    pub max_normalised_length: f64,
    /// Entry `k`: number of elements with `k` bonds.
    pub histogram: Vec<usize>,
}

struct Candidates {
    /// `(g, i, j)` sorted by `(g, i, j)`.
    pairs: Vec<(f64, u32, u32)>,
    cutoff: f64,
}

fn bond_of(sample: &Sample, i: u32, j: u32) -> Bond {
    match sample.periodic_cell() {
        Some(cell) => Bond::with_shift(
            i,
            j,
            cell.image_shift(sample.positions[i as usize], sample.positions[j as usize]),
        ),
        None => Bond::new(i, j),
    }
}

fn candidates(
    sample: &Sample,
    m: usize,
    params: &BondingParams,
) -> Result<Candidates, DomainError> {
    let n = sample.len();
    let mut c = params.cutoff_factor;
    loop {
        let raw = match sample.periodic_cell() {
            Some(cell) => neighbour_pairs_periodic(&sample.positions, &sample.radii, c, cell)?,
            None => neighbour_pairs(&sample.positions, &sample.radii, c),
        };
        let mut deg = vec![0u32; n];
        for &(i, j) in &raw {
            deg[i as usize] += 1;
            deg[j as usize] += 1;
        }
        let enough = raw.len() >= m && deg.iter().all(|&d| d >= 3);
        if enough {
            let r = &sample.radii;
            let mut pairs: Vec<(f64, u32, u32)> = raw
                .par_iter()
                .map(|&(i, j)| {
                    let (iu, ju) = (i as usize, j as usize);
                    (sample.separation(iu, ju).length() / (r[iu] + r[ju]), i, j)
                })
                .collect();
            // Keys are unique, so an unstable (parallel) sort is deterministic.
            pairs.par_sort_unstable_by(|a, b| {
                a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2))
            });
            return Ok(Candidates { pairs, cutoff: c });
        }
        if c >= params.max_cutoff_factor {
            return Err(DomainError::CoordinationUnreachable {
                target: params.target_cn,
                cutoff_factor: c,
                candidates: raw.len(),
                max_cn: 2.0 * raw.len() as f64 / n as f64,
            });
        }
        c = (c * 1.25).min(params.max_cutoff_factor);
    }
}

/// Bonds `sample` (replacing any bonds and bond fields) to a mean coordination number of
/// `params.target_cn`. See the [module documentation](self) for the method.
///
/// # Errors
/// [`DomainError::CoordinationOutOfRange`] for a target outside [`MIN_CN`, `MAX_CN`],
/// [`DomainError::InvalidCount`] for fewer than 4 elements,
/// [`DomainError::CoordinationUnreachable`] when the candidates within the largest cutoff
/// do not suffice, [`DomainError::InvalidParameter`] for a bad cutoff,
/// [`DomainError::PeriodicCellTooSmall`] when a periodic cell is narrower than twice the
/// candidate reach.
pub fn bond_to_coordination(
    sample: &mut Sample,
    params: &BondingParams,
) -> Result<BondingReport, DomainError> {
    let cn = params.target_cn;
    if !(cn.is_finite() && (MIN_CN..=MAX_CN).contains(&cn)) {
        return Err(DomainError::CoordinationOutOfRange {
            target: cn,
            min: MIN_CN,
            max: MAX_CN,
        });
    }
    check_positive("cutoff_factor", params.cutoff_factor)?;
    check_positive("max_cutoff_factor", params.max_cutoff_factor)?;
    let mut elements_removed = 0usize;
    let mut first_low: Option<usize> = None;
    for _attempt in 0..20 {
        let n = sample.len();
        if n < 4 {
            return Err(DomainError::InvalidCount {
                name: "elements",
                value: n,
                reason: "bonding needs at least 4 elements (3 bonds each)",
            });
        }
        let m = (cn * n as f64 / 2.0).round() as usize;
        let cand = candidates(sample, m, params)?;
        let mut selected = vec![false; cand.pairs.len()];
        let mut deg = vec![0u32; n];
        for (k, &(_, i, j)) in cand.pairs.iter().take(m).enumerate() {
            selected[k] = true;
            deg[i as usize] += 1;
            deg[j as usize] += 1;
        }
        let low: Vec<u32> = (0..n as u32).filter(|&i| deg[i as usize] < 3).collect();
        first_low.get_or_insert(low.len());
        let (mut added, mut removed) = (0usize, 0usize);
        match params.low_coordination {
            LowCoordination::Remove if !low.is_empty() => {
                remove_elements(sample, &low);
                elements_removed += low.len();
                continue;
            }
            LowCoordination::AddNearest if !low.is_empty() => {
                // Per-element candidate lists, nearest first.
                let mut adj: Vec<Vec<usize>> = vec![Vec::new(); n];
                for (k, &(_, i, j)) in cand.pairs.iter().enumerate() {
                    if deg[i as usize] < 3 {
                        adj[i as usize].push(k);
                    }
                    if deg[j as usize] < 3 {
                        adj[j as usize].push(k);
                    }
                }
                for &e in &low {
                    for &k in &adj[e as usize] {
                        if deg[e as usize] >= 3 {
                            break;
                        }
                        if !selected[k] {
                            selected[k] = true;
                            let (_, i, j) = cand.pairs[k];
                            deg[i as usize] += 1;
                            deg[j as usize] += 1;
                            added += 1;
                        }
                    }
                }
                // Drop the longest surplus bonds whose ends keep ≥ 3 bonds.
                for k in (0..cand.pairs.len()).rev() {
                    if removed >= added {
                        break;
                    }
                    let (_, i, j) = cand.pairs[k];
                    if selected[k] && deg[i as usize] > 3 && deg[j as usize] > 3 {
                        selected[k] = false;
                        deg[i as usize] -= 1;
                        deg[j as usize] -= 1;
                        removed += 1;
                    }
                }
            }
            _ => {}
        }
        let mut bonds: Vec<Bond> = Vec::with_capacity(m + added);
        let mut max_len: f64 = 0.0;
        for (k, &(g, i, j)) in cand.pairs.iter().enumerate() {
            if selected[k] {
                bonds.push(bond_of(sample, i, j));
                max_len = max_len.max(g);
            }
        }
        bonds.sort_unstable();
        sample.bonds = bonds;
        sample.bond_fields.clear();
        return Ok(BondingReport {
            target_cn: cn,
            achieved_cn: sample.coordination_number(),
            n_bonds: sample.bonds.len(),
            cutoff_factor: cand.cutoff,
            n_low_coordination: first_low.unwrap_or(0),
            action: params.low_coordination,
            bonds_added: added,
            bonds_removed: removed,
            elements_removed,
            n_low_coordination_final: deg.iter().filter(|&&d| d < 3).count(),
            max_normalised_length: max_len,
            histogram: histogram(&deg),
        });
    }
    Err(DomainError::InvalidCount {
        name: "elements",
        value: sample.len(),
        reason: "removing elements with fewer than 3 bonds did not converge in 20 rounds",
    })
}

/// Removes the elements listed (ascending) and renumbers; bonds are dropped.
fn remove_elements(sample: &mut Sample, list: &[u32]) {
    let mut keep = vec![true; sample.len()];
    for &i in list {
        keep[i as usize] = false;
    }
    let mut k = 0;
    sample.positions.retain(|_| {
        k += 1;
        keep[k - 1]
    });
    k = 0;
    sample.radii.retain(|_| {
        k += 1;
        keep[k - 1]
    });
    k = 0;
    sample.phases.retain(|_| {
        k += 1;
        keep[k - 1]
    });
    sample.bonds.clear();
    sample.bond_fields.clear();
}
