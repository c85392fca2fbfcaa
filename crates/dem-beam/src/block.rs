//! The force law of [`BeamBond::load`], evaluated [`BLOCK`] bonds at a time for a solver's
//! hot loop.
//!
//! Why a second implementation: [`BeamBond::load`] is written once over a generic scalar so
//! that the tangent stiffness comes from dual numbers, and one bond at a time it leaves the
//! vector units idle. Here the same formulas, in the same order, run lane-wise over
//! fixed-size arrays that the compiler vectorises, reading only the data the force law needs,
//! struct-of-arrays ([`BondArrays`]). The one difference is the twist angle: atan2 is an
//! opaque library call that no compiler vectorises, so it is replaced by its series, exact to
//! round-off in the range of a stable run; a lane outside that range is recomputed with
//! atan2. The tests hold the two implementations to each other at 1e-12.

use glam::{DQuat, DVec3};

use crate::bond::rotate;
use crate::{BeamBond, BondLoad, ElementPose, FailureCriterion};

/// Bonds per block: enough lanes for any vector width, small enough that a block's inputs,
/// temporaries and outputs stay in the L1 cache.
pub const BLOCK: usize = 16;

/// |s/c| up to which the twist angle comes from the series. 0.05 rad is far beyond the
/// twist of any bond short of breaking; the series below is exact to round-off there.
const SERIES_LIMIT: f64 = 0.05;

/// The force-law data of many bonds, in bond order, by blocks of [`BLOCK`]: what
/// [`BondArrays::load_block`] streams through. Within a block every quantity is an array
/// over the lanes (the last block is padded with copies of its last bond).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BondArrays {
    blocks: Vec<BondBlock>,
    // What only a temperature change or the failure test reads, apart, so that the force
    // pass of an elastic step streams only what it uses.
    thermal: Vec<ThermalBlock>,
    failure: Vec<FailureBlock>,
    len: usize,
}

#[derive(Clone, Debug, PartialEq)]
struct BondBlock {
    /// The two elements of each lane's bond.
    ends: [[u32; BLOCK]; 2],
    /// Body-frame bond direction of end k, component c: `direction[k][c][lane]`.
    direction: [[[f64; BLOCK]; 3]; 2],
    /// Body-frame torsion reference of end k, component c.
    reference: [[[f64; BLOCK]; 3]; 2],
    /// Whether both ends' body-frame vectors are the same in every lane (bonds made between
    /// elements of the same orientation, as from a fresh packing): the kernel then reads only
    /// end 1's, a third less memory traffic per bond.
    shared_body_vectors: bool,
    axial: [f64; BLOCK],
    torsion: [f64; BLOCK],
    bending: [[f64; BLOCK]; 3],
    /// Free length at ΔT = 0, what [`BeamBond::free_length`] gives there, exactly.
    rest_length: [f64; BLOCK],
}

#[derive(Clone, Debug, PartialEq)]
struct ThermalBlock {
    segment: [[f64; BLOCK]; 2],
    expansion: [[f64; BLOCK]; 2],
}

/// What [`BeamBond::failure_stress`] reads, by segment k: `inv_area[k][lane]`.
#[derive(Clone, Debug, PartialEq)]
///
/// As factors, 1/S, r/I, r/J and 1/σ_f: a division costs as much as a dozen multiplications,
/// and these change the ratios by an ulp or two only.
struct FailureBlock {
    /// l₁ / L₀: where the segments join.
    lambda: [f64; BLOCK],
    inv_area: [[f64; BLOCK]; 2],
    bending: [[f64; BLOCK]; 2],
    twisting: [[f64; BLOCK]; 2],
    inv_strength: [[f64; BLOCK]; 2],
}

/// The loads of one block of bonds, lane `l` for bond `BLOCK·block + l`.
#[derive(Clone, Debug)]
pub struct BlockLoads {
    /// Bonds in the block.
    pub len: usize,
    /// Force on element 2, by component (element 1 gets the opposite), N.
    pub force2: [[f64; BLOCK]; 3],
    /// Torque on element 1, N·m.
    pub torque1: [[f64; BLOCK]; 3],
    /// Torque on element 2, N·m.
    pub torque2: [[f64; BLOCK]; 3],
    /// Axial force N, N.
    pub axial_force: [f64; BLOCK],
    /// Bending end moment m₁, N·m.
    pub moment1: [[f64; BLOCK]; 3],
    /// Bending end moment m₂, N·m.
    pub moment2: [[f64; BLOCK]; 3],
    /// Twisting moment, N·m.
    pub twist_moment: [f64; BLOCK],
    /// Chord length, m.
    pub length: [f64; BLOCK],
}

impl Default for BlockLoads {
    fn default() -> Self {
        Self {
            len: 0,
            force2: [[0.0; BLOCK]; 3],
            torque1: [[0.0; BLOCK]; 3],
            torque2: [[0.0; BLOCK]; 3],
            axial_force: [0.0; BLOCK],
            moment1: [[0.0; BLOCK]; 3],
            moment2: [[0.0; BLOCK]; 3],
            twist_moment: [0.0; BLOCK],
            length: [0.0; BLOCK],
        }
    }
}

impl BlockLoads {
    /// Force on element 2 of lane `l`.
    #[inline(always)]
    pub fn force2(&self, l: usize) -> DVec3 {
        DVec3::new(self.force2[0][l], self.force2[1][l], self.force2[2][l])
    }

    /// Torque on element 1 of lane `l`.
    #[inline(always)]
    pub fn torque1(&self, l: usize) -> DVec3 {
        DVec3::new(self.torque1[0][l], self.torque1[1][l], self.torque1[2][l])
    }

    /// Torque on element 2 of lane `l`.
    #[inline(always)]
    pub fn torque2(&self, l: usize) -> DVec3 {
        DVec3::new(self.torque2[0][l], self.torque2[1][l], self.torque2[2][l])
    }

    /// Lane `l` as the [`BondLoad`] that [`BeamBond::load`] returns.
    pub fn load(&self, l: usize) -> BondLoad {
        let f2 = self.force2(l);
        let m = |a: &[[f64; BLOCK]; 3]| DVec3::new(a[0][l], a[1][l], a[2][l]);
        BondLoad {
            force: [-f2, f2],
            torque: [self.torque1(l), self.torque2(l)],
            axial_force: self.axial_force[l],
            end_moments: [m(&self.moment1), m(&self.moment2)],
            twist_moment: self.twist_moment[l],
            length: self.length[l],
        }
    }
}

impl BondArrays {
    /// The force-law data of `bonds` between the elements `ends`, in their order.
    ///
    /// # Panics
    ///
    /// If `ends` and `bonds` differ in length.
    pub fn new(bonds: &[BeamBond], ends: &[[u32; 2]]) -> Self {
        assert_eq!(bonds.len(), ends.len(), "one pair of ends per bond");
        let mut arrays = Self {
            len: bonds.len(),
            ..Self::default()
        };
        for (chunk, chunk_ends) in bonds.chunks(BLOCK).zip(ends.chunks(BLOCK)) {
            let last = |l: usize| l.min(chunk.len() - 1);
            let b = |l: usize| &chunk[last(l)];
            let lanes =
                |f: &dyn Fn(&BeamBond) -> f64| -> [f64; BLOCK] { std::array::from_fn(|l| f(b(l))) };
            let segments = |f: &dyn Fn(&BeamBond, usize) -> f64| -> [[f64; BLOCK]; 2] {
                std::array::from_fn(|k| lanes(&|b| f(b, k)))
            };
            arrays.thermal.push(ThermalBlock {
                segment: segments(&|b, k| b.segment_lengths[k]),
                expansion: segments(&|b, k| b.thermal_expansion[k]),
            });
            arrays.failure.push(FailureBlock {
                lambda: lanes(&|b| b.segment_lengths[0] / b.reference_length()),
                inv_area: segments(&|b, k| 1.0 / b.sections[k].area),
                bending: segments(&|b, k| b.sections[k].radius / b.sections[k].inertia),
                twisting: segments(&|b, k| b.sections[k].radius / b.sections[k].polar),
                inv_strength: segments(&|b, k| 1.0 / b.strength[k]),
            });
            arrays.blocks.push(BondBlock {
                ends: std::array::from_fn(|k| std::array::from_fn(|l| chunk_ends[last(l)][k])),
                direction: std::array::from_fn(|k| {
                    std::array::from_fn(|c| lanes(&|b| b.direction_body[k][c]))
                }),
                reference: std::array::from_fn(|k| {
                    std::array::from_fn(|c| lanes(&|b| b.torsion_reference_body[k][c]))
                }),
                shared_body_vectors: chunk.iter().all(|b| {
                    b.direction_body[0] == b.direction_body[1]
                        && b.torsion_reference_body[0] == b.torsion_reference_body[1]
                }),
                axial: lanes(&|b| b.axial_stiffness),
                torsion: lanes(&|b| b.torsion_stiffness),
                bending: std::array::from_fn(|c| lanes(&|b| b.bending_stiffness[c])),
                rest_length: lanes(&|b| b.free_length(0.0)),
            });
        }
        arrays
    }

    /// Number of bonds.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there is no bond.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Number of blocks, ⌈len / BLOCK⌉.
    pub fn blocks(&self) -> usize {
        self.blocks.len()
    }

    /// The loads of the bonds of block `block` (bonds `BLOCK·block ..`, at most [`BLOCK`])
    /// with the elements in `poses` after a uniform temperature change `delta_t`, into `out`;
    /// lane `l` is what [`BeamBond::load`] gives for bond `BLOCK·block + l`, to round-off.
    ///
    /// # Panics
    ///
    /// If `poses` is empty, or (debug builds) has no entry for an element of the block;
    /// release builds then read the last pose instead, which is not meaningful.
    pub fn load_block(
        &self,
        block: usize,
        poses: &[ElementPose],
        delta_t: f64,
        out: &mut BlockLoads,
    ) {
        let data = &self.blocks[block];
        let first = block * BLOCK;
        let n = BLOCK.min(self.len - first);
        out.len = n;
        // Exactly BeamBond::free_length: at ΔT = 0 that is l₁ + l₂ (1 + 0 = 1 exactly).
        let mut free_length = data.rest_length;
        if delta_t != 0.0 {
            let t = &self.thermal[block];
            let ([l1, l2], [a1, a2]) = (&t.segment, &t.expansion);
            for l in 0..BLOCK {
                free_length[l] = l1[l] * (1.0 + a1[l] * delta_t) + l2[l] * (1.0 + a2[l] * delta_t);
            }
        }
        // A clamp rather than a bounds check, so that the loop has no branch and vectorises.
        debug_assert!(
            data.ends
                .iter()
                .flatten()
                .all(|&e| (e as usize) < poses.len()),
            "a bond end outside the poses"
        );
        assert!(!poses.is_empty(), "bonds need elements");
        let last = poses.len() - 1;
        let vec3 = |a: &[[f64; BLOCK]; 3], l: usize| DVec3::new(a[0][l], a[1][l], a[2][l]);
        // The same values either way; end 1's are already in cache.
        let second = usize::from(!data.shared_body_vectors);
        let input = |l: usize| {
            let p1 = &poses[(data.ends[0][l] as usize).min(last)];
            let p2 = &poses[(data.ends[1][l] as usize).min(last)];
            LaneInput {
                position: [p1.position, p2.position],
                orientation: [p1.orientation, p2.orientation],
                direction: [
                    vec3(&data.direction[0], l),
                    vec3(&data.direction[second], l),
                ],
                reference: [
                    vec3(&data.reference[0], l),
                    vec3(&data.reference[second], l),
                ],
                axial: data.axial[l],
                torsion: data.torsion[l],
                bending: [data.bending[0][l], data.bending[1][l], data.bending[2][l]],
                free_length: free_length[l],
            }
        };
        let mut outside = [false; BLOCK];
        for l in 0..BLOCK {
            let o = lane::<false>(&input(l));
            outside[l] = o.outside;
            store(&mut out.force2, &mut out.torque1, &mut out.torque2, l, &o);
            store_section(&mut out.moment1, &mut out.moment2, l, &o);
            out.axial_force[l] = o.axial_force;
            out.twist_moment[l] = o.twist_moment;
            out.length[l] = o.length;
        }
        for l in 0..n {
            if outside[l] {
                let o = lane::<true>(&input(l));
                store(&mut out.force2, &mut out.torque1, &mut out.torque2, l, &o);
                store_section(&mut out.moment1, &mut out.moment2, l, &o);
                out.axial_force[l] = o.axial_force;
                out.twist_moment[l] = o.twist_moment;
                out.length[l] = o.length;
            }
        }
    }

    /// The failure ratio of each lane of `loads` (from [`BondArrays::load_block`] for
    /// `block`): what [`BeamBond::failure_ratio`] gives for that lane's load, to round-off.
    pub fn failure_ratios(
        &self,
        block: usize,
        loads: &BlockLoads,
        criterion: FailureCriterion,
        ratios: &mut [f64; BLOCK],
    ) {
        let f = &self.failure[block];
        let v = |a: &[[f64; BLOCK]; 3], l: usize| DVec3::new(a[0][l], a[1][l], a[2][l]);
        let principal = criterion == FailureCriterion::MaxPrincipalStress;
        for l in 0..BLOCK {
            // BeamBond::failure_stress, term for term but for the factors.
            let (m1, m2) = (v(&loads.moment1, l), v(&loads.moment2, l));
            let lambda = f.lambda[l];
            let joint = (m1 * (1.0 - lambda) - m2 * lambda).length();
            let ends = [m1.length(), m2.length()];
            let stress = |k: usize| {
                let moment = ends[k].max(joint);
                let sigma = loads.axial_force[l] * f.inv_area[k][l] + moment * f.bending[k][l];
                if principal {
                    let tau = loads.twist_moment[l].abs() * f.twisting[k][l];
                    0.5 * sigma + (0.25 * sigma * sigma + tau * tau).sqrt()
                } else {
                    sigma
                }
            };
            ratios[l] = (stress(0) * f.inv_strength[0][l]).max(stress(1) * f.inv_strength[1][l]);
        }
    }
}

type Lanes3 = [[f64; BLOCK]; 3];

#[inline(always)]
fn store(f2: &mut Lanes3, t1: &mut Lanes3, t2: &mut Lanes3, l: usize, o: &LaneOutput) {
    for c in 0..3 {
        f2[c][l] = o.force2[c];
        t1[c][l] = o.torque1[c];
        t2[c][l] = o.torque2[c];
    }
}

#[inline(always)]
fn store_section(m1: &mut Lanes3, m2: &mut Lanes3, l: usize, o: &LaneOutput) {
    for c in 0..3 {
        m1[c][l] = o.moment1[c];
        m2[c][l] = o.moment2[c];
    }
}

struct LaneInput {
    position: [DVec3; 2],
    orientation: [DQuat; 2],
    direction: [DVec3; 2],
    reference: [DVec3; 2],
    axial: f64,
    torsion: f64,
    bending: [f64; 3],
    free_length: f64,
}

#[derive(Clone, Copy, Default)]
struct LaneOutput {
    force2: DVec3,
    torque1: DVec3,
    torque2: DVec3,
    moment1: DVec3,
    moment2: DVec3,
    axial_force: f64,
    twist_moment: f64,
    length: f64,
    outside: bool,
}

/// One bond: `BeamBond::kinematics` then `BeamBond::generalized_forces`, term for term. With
/// `EXACT` the twist angle is atan2; otherwise its series, and `outside` tells whether the
/// lane was out of the series' range.
#[inline(always)]
fn lane<const EXACT: bool>(inp: &LaneInput) -> LaneOutput {
    let [q1, q2] = inp.orientation;
    let t1 = rotate(q1, inp.direction[0]);
    let t2 = rotate(q2, inp.direction[1]);
    let a1 = rotate(q1, inp.reference[0]);
    let a2 = rotate(q2, inp.reference[1]);
    let chord = inp.position[1] - inp.position[0];

    let length = chord.length();
    let inv_length = 1.0 / length;
    let x = chord * inv_length;
    let axial = (length - inp.free_length) * inp.axial;

    let [k11, k12, k22] = inp.bending;
    let theta1 = x.cross(t1);
    let theta2 = x.cross(t2);
    let m1 = theta1 * k11 + theta2 * k12;
    let m2 = theta1 * k12 + theta2 * k22;

    let xa1 = x.dot(a1);
    let xa2 = x.dot(a2);
    let a1a2 = a1.dot(a2);
    let a1xa2 = a1.cross(a2);
    let s = x.dot(a1xa2);
    let c = a1a2 - xa1 * xa2;
    let (phi, outside) = if EXACT {
        (s.atan2(c), false)
    } else {
        twist_series(s, c)
    };
    let twist = phi * inp.torsion;
    let scale = twist / (s * s + c * c);
    let twist_grad = |ds: DVec3, dc: DVec3| (ds * c - dc * s) * scale;
    let twist_x = twist_grad(a1xa2, -(a1 * xa2 + a2 * xa1));
    let twist_w1 = twist_grad(a2 * xa1 - x * a1a2, a1xa2 - a1.cross(x) * xa2);
    let twist_w2 = twist_grad(x * a1a2 - a1 * xa2, -a1xa2 - a2.cross(x) * xa1);

    let g = t1.cross(m1) + t2.cross(m2) + twist_x;
    let g_perp = g - x * x.dot(g);
    LaneOutput {
        force2: -(x * axial + g_perp * inv_length),
        torque1: -(t1.cross(m1.cross(x)) + twist_w1),
        torque2: -(t2.cross(m2.cross(x)) + twist_w2),
        moment1: m1,
        moment2: m2,
        axial_force: axial,
        twist_moment: twist,
        length,
        outside,
    }
}

/// atan2(s, c) for c > 0 and |s| ≤ 0.05 c by the series of atan(s/c) to z¹¹: the first
/// omitted term is below z¹³/13 < 2e-17 z, under half an ulp. Returns whether (s, c) is
/// outside that range (then the value is meaningless). Evaluated in powers of z⁴ (Estrin)
/// rather than by Horner's rule: half the dependency chain in the middle of the kernel.
#[inline(always)]
fn twist_series(s: f64, c: f64) -> (f64, bool) {
    let z = s / c;
    let z2 = z * z;
    let z4 = z2 * z2;
    let a = 1.0 - z2 * (1.0 / 3.0);
    let b = 1.0 / 5.0 - z2 * (1.0 / 7.0);
    let d = 1.0 / 9.0 - z2 * (1.0 / 11.0);
    let p = a + z4 * (b + z4 * d);
    let inside = c > 0.0 && s.abs() <= SERIES_LIMIT * c;
    (z * p, !inside)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn twist_series_matches_atan2() {
        for k in 0..=2000 {
            let z = SERIES_LIMIT * (k as f64 / 1000.0 - 1.0);
            for c in [1e-3, 0.7, 1.0, 3.0] {
                let s = z * c;
                let (phi, outside) = twist_series(s, c);
                assert!(!outside);
                let want = s.atan2(c);
                assert!(
                    (phi - want).abs() <= 4.0 * f64::EPSILON * want.abs(),
                    "{phi} vs {want} at z = {z}"
                );
            }
        }
        assert!(twist_series(0.2, 1.0).1);
        assert!(twist_series(0.01, -1.0).1);
        assert!(twist_series(f64::NAN, 1.0).1);
    }
}
