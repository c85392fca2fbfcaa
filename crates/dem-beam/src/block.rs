//! The force law of [`BeamBond::load`], evaluated [`BLOCK`] bonds at a time for a solver's
//! hot loop.
//!
//! Why a second implementation: [`BeamBond::load`] is written once over a generic scalar so
//! that the tangent stiffness comes from dual numbers, and one bond at a time it leaves the
//! vector units idle. Here the same law runs lane-wise, several bonds per instruction,
//! reading only the data the force law needs, struct-of-arrays ([`BondArrays`]), and
//! arranged for fewer multiplications, which bound its speed:
//! - products summed by fused multiply-adds (one rounding each, the same on every machine);
//! - the twist's gradients with their scalar factors gathered, T ∂φ = (T c ∂s − T s ∂c) /
//!   (s² + c²) with T c / (s² + c²) and T s / (s² + c²) formed once;
//! - end 2's torque from the balance of moments about end 1, t₂ = −t₁ − (x₂ − x₁) × f₂,
//!   exact because the energy does not change under a rigid rotation (a cross product
//!   instead of the bending and twisting terms of end 2);
//! - the twist angle by its series: atan2 is an opaque library call that no compiler
//!   vectorises, and the series is exact to round-off in the range of a stable run; a lane
//!   outside that range is recomputed with atan2.
//!
//! The tests hold the two implementations to each other to the round-off of the terms that
//! cancel (a few ulps of k_n·L in a force).
//!
//! The kernel is compiled three times and [`BondArrays`] picks one per machine
//! ([`KernelIsa`]) through pulp, whose dispatch is the safe form of `#[target_feature]`:
//! - for the build's target, on `Wide` packs that the compiler vectorises (SSE2 on a
//!   generic x86-64 build);
//! - for x86-64-v3, on one AVX2 register of four f64 (pulp's intrinsics, `SimdPack`);
//! - for x86-64-v4, on one AVX-512 register of eight: measured 84 M against 54 M loads/s
//!   for AVX2 on a Sapphire Rapids core (`cargo bench -p dem-beam --bench bond_kernel`), as
//!   the 32 registers also hold the force law's forty live values that spill from AVX2's 16.
//!
//! All give the same bits: lane-wise IEEE operations in the same order, the fused
//! multiply-adds rounded once on each (`f64::mul_add` on the generic path; a processor
//! without FMA computes them in software, exactly and slowly).
//!
//! One module of some length on purpose: the struct-of-arrays layout of [`BondArrays`] and
//! the lane kernel that streams it (`lane`, `LaneInput`) change together, field for field,
//! and the order of their operations is what keeps the bits equal to [`BeamBond::load`].

use glam::DVec3;

use crate::lanes::{Num, Pack, Q, SimdPack, V3, WIDTH, Wide};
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
    /// The body-frame vectors of the blocks where they are not end 1's direction and the
    /// torsion reference the kernel derives from it ([`BondBlock::frames`]).
    frames: Vec<FrameBlock>,
    // What only a temperature change or the failure test reads, apart, so that the force
    // pass of an elastic step streams only what it uses.
    thermal: Vec<ThermalBlock>,
    failure: Vec<FailureBlock>,
    /// Segment 2's factors of the failure blocks where they differ from segment 1's.
    failure_second: Vec<SegmentFactors>,
    /// Per block, the world offset added to end 2's position, by component: a bond that
    /// joins element 1 to an image of element 2 in a periodic cell. Empty when no bond does.
    images: Vec<[[f64; BLOCK]; 3]>,
    len: usize,
    isa: KernelIsa,
}

/// The instructions [`BondArrays::load_block`] runs on, chosen once per machine when the
/// arrays are built ([`KernelIsa::detect`]).
///
/// All give the same bits: the kernel is the same code compiled for each, lane-wise IEEE
/// operations (fused multiply-adds included) in the same order, so a result does not depend
/// on the machine it was computed on.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum KernelIsa {
    /// Whatever the build targets (SSE2 on a generic x86-64 build).
    #[default]
    Generic,
    /// x86-64-v3 (AVX2 and FMA, four f64 per instruction), on a machine that has it.
    X86V3,
    /// x86-64-v4 (AVX-512, eight f64 per instruction), on a machine that has it.
    X86V4,
}

impl KernelIsa {
    /// The best this machine runs.
    pub fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            if pulp::x86::V4::is_available() {
                return Self::X86V4;
            }
            if pulp::x86::V3::is_available() {
                return Self::X86V3;
            }
        }
        Self::Generic
    }

    /// `op` compiled for these instructions and run on them, or `op` back on the generic
    /// path (or on a machine without them).
    #[inline(always)]
    pub(crate) fn run<Op: pulp::WithSimd>(self, op: Op) -> Result<Op::Output, Op> {
        #[cfg(target_arch = "x86_64")]
        match self {
            Self::X86V4 => {
                if let Some(simd) = pulp::x86::V4::try_new() {
                    return Ok(pulp::Simd::vectorize(simd, op));
                }
            }
            Self::X86V3 => {
                if let Some(simd) = pulp::x86::V3::try_new() {
                    return Ok(pulp::Simd::vectorize(simd, op));
                }
            }
            Self::Generic => {}
        }
        Err(op)
    }

    /// Whether this machine runs these instructions.
    pub fn is_available(self) -> bool {
        match self {
            Self::Generic => true,
            #[cfg(target_arch = "x86_64")]
            Self::X86V3 => pulp::x86::V3::is_available(),
            #[cfg(target_arch = "x86_64")]
            Self::X86V4 => pulp::x86::V4::is_available(),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }
}

/// [`BondArrays::kernel`] as pulp runs it: inside a function compiled for the detected
/// instructions, on one register of them ([`SimdPack`]); everything it calls is inlined into
/// it, so compiled for them too.
struct Kernel<'a, const ENERGY: bool> {
    arrays: &'a BondArrays,
    block: usize,
    poses: &'a [ElementPose],
    delta_t: f64,
    out: &'a mut BlockLoads,
}

impl<const ENERGY: bool> pulp::WithSimd for Kernel<'_, ENERGY> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        let zero = SimdPack::zero(simd);
        (self.arrays).kernel::<_, ENERGY>(self.block, self.poses, self.delta_t, self.out, zero)
    }
}

/// [`BondArrays::ratios`] as pulp runs it, like [`Kernel`].
struct Ratios<'a> {
    arrays: &'a BondArrays,
    block: usize,
    loads: &'a BlockLoads,
    criterion: FailureCriterion,
    ratios: &'a mut [f64; BLOCK],
}

impl pulp::WithSimd for Ratios<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        let zero = SimdPack::zero(simd);
        (self.arrays).ratios(self.block, self.loads, self.criterion, self.ratios, zero)
    }
}

/// What the elastic force pass streams per block: 80 bytes per bond (ends 8, end 1's body
/// direction 24, five stiffnesses 40, rest length 8), plus 72 in a [`FrameBlock`] for a
/// block whose bonds were not all made between elements of the identity orientation.
#[derive(Clone, Debug, PartialEq)]
struct BondBlock {
    /// The two elements of each lane's bond.
    ends: [[u32; BLOCK]; 2],
    /// End 1's body-frame bond direction, component c: `direction[c][lane]`.
    direction: [[f64; BLOCK]; 3],
    /// Where in [`BondArrays::frames`] the block's other body-frame vectors are, if needed.
    /// They are not when every lane's two ends have the same body-frame vectors and the
    /// torsion reference is what [`BeamBond::new`] makes from the direction
    /// (`any_orthonormal_vector`), to the bit: bonds made between elements of the identity
    /// orientation, as from a fresh packing. The kernel then derives the reference (a
    /// division and a few products per bond, against 72 bytes streamed).
    frames: Option<u32>,
    axial: [f64; BLOCK],
    torsion: [f64; BLOCK],
    bending: [[f64; BLOCK]; 3],
    /// Free length at ΔT = 0, what [`BeamBond::free_length`] gives there, exactly.
    rest_length: [f64; BLOCK],
}

/// A block's body-frame vectors besides end 1's direction, component c.
#[derive(Clone, Debug, PartialEq)]
struct FrameBlock {
    /// End 2's bond direction.
    direction2: [[f64; BLOCK]; 3],
    /// Torsion reference of end k: `reference[k][c][lane]`.
    reference: [[[f64; BLOCK]; 3]; 2],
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
    /// Segment 1's factors; segment 2's too unless `second` says where they are.
    first: SegmentFactors,
    /// Where in [`BondArrays::failure_second`] segment 2's factors are, if they differ from
    /// segment 1's in a lane. They do not in a bond inside one phase (the two segments have
    /// the same section and strength): the test then streams 40 bytes per bond, not 72.
    second: Option<u32>,
}

/// One segment's failure-stress factors, by lane.
#[derive(Clone, Debug, PartialEq)]
struct SegmentFactors {
    inv_area: [f64; BLOCK],
    bending: [f64; BLOCK],
    twisting: [f64; BLOCK],
    inv_strength: [f64; BLOCK],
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
    /// Elastic energy, J (only from [`BondArrays::load_block_with_energy`]): what
    /// [`BeamBond::energy`] gives, as ½ (δ N + θ₁·m₁ + θ₂·m₂ + φ T) from the loads already
    /// formed (δ the stretch, θ the end rotations, φ the twist).
    pub energy: [f64; BLOCK],
    /// The kernel's own scratch, here so that a caller's one `BlockLoads` per thread spares
    /// it a 2 KB clear per block.
    poses: PoseLanes,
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
            energy: [0.0; BLOCK],
            poses: PoseLanes::default(),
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

    /// The chord x₂ − x₁ of lane `l` (with its image offset, if any), m.
    #[inline(always)]
    pub fn chord(&self, l: usize) -> DVec3 {
        let p = &self.poses.position;
        DVec3::new(
            p[1][0][l] - p[0][0][l],
            p[1][1][l] - p[0][1][l],
            p[1][2][l] - p[0][2][l],
        )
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
            isa: KernelIsa::detect(),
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
            let factors = |k: usize| SegmentFactors {
                inv_area: lanes(&|b| 1.0 / b.sections[k].area),
                bending: lanes(&|b| b.sections[k].radius / b.sections[k].inertia),
                twisting: lanes(&|b| b.sections[k].radius / b.sections[k].polar),
                inv_strength: lanes(&|b| 1.0 / b.strength[k]),
            };
            let (first, second) = (factors(0), factors(1));
            let same = |a: &[f64; BLOCK], b: &[f64; BLOCK]| {
                a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
            };
            let symmetric = same(&first.inv_area, &second.inv_area)
                && same(&first.bending, &second.bending)
                && same(&first.twisting, &second.twisting)
                && same(&first.inv_strength, &second.inv_strength);
            arrays.failure.push(FailureBlock {
                lambda: lanes(&|b| b.segment_lengths[0] / b.reference_length()),
                first,
                second: (!symmetric).then(|| {
                    arrays.failure_second.push(second);
                    (arrays.failure_second.len() - 1) as u32
                }),
            });
            let bits = |v: DVec3| v.to_array().map(f64::to_bits);
            let derived = chunk.iter().all(|b| {
                let [d1, d2] = b.direction_body.map(bits);
                let [p1, p2] = b.torsion_reference_body.map(bits);
                let d = b.direction_body[0];
                let p = derived_reference(V3::new(d.x, d.y, d.z));
                d1 == d2 && p1 == p2 && p1 == [p.x, p.y, p.z].map(f64::to_bits)
            });
            let vectors = |f: &dyn Fn(&BeamBond) -> DVec3| -> [[f64; BLOCK]; 3] {
                std::array::from_fn(|c| lanes(&|b| f(b)[c]))
            };
            let frames = (!derived).then(|| {
                arrays.frames.push(FrameBlock {
                    direction2: vectors(&|b| b.direction_body[1]),
                    reference: [
                        vectors(&|b| b.torsion_reference_body[0]),
                        vectors(&|b| b.torsion_reference_body[1]),
                    ],
                });
                (arrays.frames.len() - 1) as u32
            });
            arrays.blocks.push(BondBlock {
                ends: std::array::from_fn(|k| std::array::from_fn(|l| chunk_ends[last(l)][k])),
                direction: vectors(&|b| b.direction_body[0]),
                frames,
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

    /// The instructions the kernel runs on.
    pub fn isa(&self) -> KernelIsa {
        self.isa
    }

    /// Runs the kernel on `isa` (if this machine has it; on the generic path otherwise): for
    /// tests and benchmarks, as the result is the same.
    pub fn set_isa(&mut self, isa: KernelIsa) {
        self.isa = if isa.is_available() {
            isa
        } else {
            KernelIsa::Generic
        };
    }

    /// Sets the world offset o_b added to end 2's position of bond b (a periodic image:
    /// the bond vector is x₂ + o_b − x₁), for every bond listed; the others keep theirs
    /// (zero until set).
    ///
    /// # Panics
    ///
    /// If a bond index is out of range.
    pub fn set_image_offsets(&mut self, offsets: impl IntoIterator<Item = (usize, DVec3)>) {
        if self.images.is_empty() {
            self.images = vec![[[0.0; BLOCK]; 3]; self.blocks.len()];
        }
        for (b, o) in offsets {
            assert!(b < self.len, "bond {b} of {}", self.len);
            let lanes = self.lanes_of(b);
            let image = &mut self.images[b / BLOCK];
            for c in 0..3 {
                image[c][lanes.clone()].fill(o[c]);
            }
        }
    }

    /// The lanes that hold bond `b`: its own, and the padding lanes after the last bond,
    /// which copy it.
    fn lanes_of(&self, b: usize) -> std::ops::Range<usize> {
        if b + 1 == self.len {
            b % BLOCK..BLOCK
        } else {
            b % BLOCK..b % BLOCK + 1
        }
    }

    /// Takes bond `b` out of the force law (a broken bond): its stiffnesses become zero, so
    /// that the kernel gives it zero loads and energy and a zero failure ratio, and a solver
    /// need not test which bonds are alive in its hot loop. The zeros may be negative; added
    /// to a sum that starts at +0 they leave it as it was, to the bit (round to nearest never
    /// gives −0 from +0 and anything else).
    ///
    /// # Panics
    ///
    /// If `b` is out of range.
    pub fn cut(&mut self, b: usize) {
        assert!(b < self.len, "bond {b} of {}", self.len);
        let lanes = self.lanes_of(b);
        let block = &mut self.blocks[b / BLOCK];
        block.axial[lanes.clone()].fill(0.0);
        block.torsion[lanes.clone()].fill(0.0);
        for c in 0..3 {
            block.bending[c][lanes.clone()].fill(0.0);
        }
    }

    /// Scales bond `b`'s stiffnesses to `factor` (in [0, 1]) times those of `bond` (the
    /// intact beam it was made from): a softening bond's secant ([`crate::Softening`]), whose
    /// loads and energy are then `factor` times the intact ones at the same deformation. Its
    /// failure ratio becomes zero: a solver that softens a bond follows it by its own
    /// measure, and the ratio test of the intact bonds need not skip it.
    ///
    /// # Panics
    ///
    /// If `b` is out of range.
    pub fn soften(&mut self, b: usize, bond: &BeamBond, factor: f64) {
        assert!(b < self.len, "bond {b} of {}", self.len);
        let lanes = self.lanes_of(b);
        let block = &mut self.blocks[b / BLOCK];
        block.axial[lanes.clone()].fill(bond.axial_stiffness * factor);
        block.torsion[lanes.clone()].fill(bond.torsion_stiffness * factor);
        for c in 0..3 {
            block.bending[c][lanes.clone()].fill(bond.bending_stiffness[c] * factor);
        }
        let failure = &mut self.failure[b / BLOCK];
        failure.first.inv_strength[lanes.clone()].fill(0.0);
        if let Some(k) = failure.second {
            self.failure_second[k as usize].inv_strength[lanes].fill(0.0);
        }
    }

    /// The world offset on end 2 of bond `b` ([`BondArrays::set_image_offsets`]; zero when
    /// none was set).
    pub fn image_offset(&self, b: usize) -> DVec3 {
        self.images.get(b / BLOCK).map_or(DVec3::ZERO, |image| {
            DVec3::new(
                image[0][b % BLOCK],
                image[1][b % BLOCK],
                image[2][b % BLOCK],
            )
        })
    }

    /// The two elements of each lane of block `block`, `ends(block)[k][lane]` for end k (the
    /// last block's padding lanes repeat its last bond): what a solver that adds the loads
    /// into the elements' sums reads, already streamed by the kernel.
    #[inline]
    pub fn ends(&self, block: usize) -> &[[u32; BLOCK]; 2] {
        &self.blocks[block].ends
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
        self.dispatch::<false>(block, poses, delta_t, out)
    }

    /// [`BondArrays::load_block`], and the bonds' elastic energies into
    /// [`BlockLoads::energy`] (apart, as keeping the energy's terms live to the end costs the
    /// kernel a seventh of its speed: for the steps that measure).
    pub fn load_block_with_energy(
        &self,
        block: usize,
        poses: &[ElementPose],
        delta_t: f64,
        out: &mut BlockLoads,
    ) {
        self.dispatch::<true>(block, poses, delta_t, out)
    }

    #[inline(always)]
    fn dispatch<const ENERGY: bool>(
        &self,
        block: usize,
        poses: &[ElementPose],
        delta_t: f64,
        out: &mut BlockLoads,
    ) {
        let op = Kernel::<ENERGY> {
            arrays: self,
            block,
            poses,
            delta_t,
            out,
        };
        if let Err(k) = self.isa.run(op) {
            self.kernel::<_, ENERGY>(k.block, k.poses, k.delta_t, k.out, Wide([0.0; WIDTH]))
        }
    }

    #[inline(always)]
    fn kernel<T: Pack, const ENERGY: bool>(
        &self,
        block: usize,
        poses: &[ElementPose],
        delta_t: f64,
        out: &mut BlockLoads,
        zero: T,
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
        // The poses first, into arrays over the lanes: in the same loop as the force law the
        // indexed loads keep the compiler from vectorising that across the lanes.
        let pose = &mut out.poses;
        for at in (0..BLOCK).step_by(T::LANES) {
            zero.gather_poses(poses, &data.ends, last, at, pose);
        }
        if let Some(image) = self.images.get(block) {
            for c in 0..3 {
                for l in 0..BLOCK {
                    pose.position[1][c][l] += image[c][l];
                }
            }
        }
        let frames = data.frames.map(|k| &self.frames[k as usize]);
        let mut outside = [false; BLOCK];
        for at in (0..BLOCK).step_by(T::LANES) {
            let inp =
                LaneInput::gather(data, frames, &out.poses, &free_length, |a| zero.load(a, at));
            let o = lane::<_, ENERGY>(&inp);
            let mut st = |src: T, dst: &mut [f64; BLOCK]| src.store(dst, at);
            o.store(&mut st, out);
            for i in 0..T::LANES {
                let (s, c) = (o.sin.lane(i), o.cos.lane(i));
                outside[at + i] = !((c > 0.0) & (s.abs() <= SERIES_LIMIT * c));
            }
        }
        for l in 0..n {
            if outside[l] {
                let inp = LaneInput::gather(data, frames, &out.poses, &free_length, |a| a[l]);
                let o = lane::<_, ENERGY>(&inp);
                o.store(&mut |src: f64, dst: &mut [f64; BLOCK]| dst[l] = src, out);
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
        let op = Ratios {
            arrays: self,
            block,
            loads,
            criterion,
            ratios,
        };
        if let Err(r) = self.isa.run(op) {
            self.ratios(block, loads, criterion, r.ratios, Wide([0.0; WIDTH]))
        }
    }

    /// `BeamBond::failure_stress`, lane-wise, term for term but for the factors (products
    /// and sums rounded one by one, as the one-bond code rounds them: no fused multiply-add).
    #[inline(always)]
    fn ratios<T: Pack>(
        &self,
        block: usize,
        loads: &BlockLoads,
        criterion: FailureCriterion,
        ratios: &mut [f64; BLOCK],
        zero: T,
    ) {
        let f = &self.failure[block];
        let segments = [
            &f.first,
            f.second
                .map_or(&f.first, |k| &self.failure_second[k as usize]),
        ];
        let principal = criterion == FailureCriterion::MaxPrincipalStress;
        // Both segments have the same factors when `second` is none, and the normal stress
        // N/S + M r/I grows with M in floating point too (correctly rounded operations are
        // monotonic): the larger of the two ratios is then the one of the largest moment, to
        // the bit, from one square root instead of three (sqrt is monotonic as well).
        let symmetric = f.second.is_none() && !principal;
        for at in (0..BLOCK).step_by(T::LANES) {
            let get = |a: &[f64; BLOCK]| zero.load(a, at);
            let v = |a: &[[f64; BLOCK]; 3]| V3::new(get(&a[0]), get(&a[1]), get(&a[2]));
            let squared = |m: V3<T>| m.x * m.x + m.y * m.y + m.z * m.z;
            let (m1, m2) = (v(&loads.moment1), v(&loads.moment2));
            let lambda = get(&f.lambda);
            let rest = zero.splat(1.0) - lambda;
            let joint = V3::new(
                m1.x * rest - m2.x * lambda,
                m1.y * rest - m2.y * lambda,
                m1.z * rest - m2.z * lambda,
            );
            let axial = get(&loads.axial_force);
            let ratio = if symmetric {
                let s = segments[0];
                let moment = squared(m1).max(squared(m2)).max(squared(joint)).sqrt();
                let sigma = axial * get(&s.inv_area) + moment * get(&s.bending);
                sigma * get(&s.inv_strength)
            } else {
                let joint = squared(joint).sqrt();
                let ends = [squared(m1).sqrt(), squared(m2).sqrt()];
                let twist = get(&loads.twist_moment).abs();
                // (A function, not a closure: the compiler did not inline the closure, which
                // then ran outside the instruction set's features, a call per segment.)
                let r1 =
                    segment_ratio(segments[0], at, axial, ends[0].max(joint), twist, principal);
                let r2 =
                    segment_ratio(segments[1], at, axial, ends[1].max(joint), twist, principal);
                r1.max(r2)
            };
            ratio.store(ratios, at);
        }
    }
}

/// One segment's failure ratio from its factors `s` (lanes `at ..`), the axial force, the
/// larger bending moment and the twisting moment: `BeamBond::failure_stress` over the
/// strength.
#[inline(always)]
fn segment_ratio<T: Pack>(
    s: &SegmentFactors,
    at: usize,
    axial: T,
    moment: T,
    twist: T,
    principal: bool,
) -> T {
    let sigma = axial * axial.load(&s.inv_area, at) + moment * axial.load(&s.bending, at);
    let sigma = if principal {
        let tau = twist * axial.load(&s.twisting, at);
        axial.splat(0.5) * sigma + (axial.splat(0.25) * sigma * sigma + tau * tau).sqrt()
    } else {
        sigma
    };
    sigma * axial.load(&s.inv_strength, at)
}

/// Both ends' poses of a block's lanes: `position[k][c][lane]`, `orientation[k][xyzw][lane]`.
#[derive(Clone, Debug, Default)]
pub(crate) struct PoseLanes {
    pub(crate) position: [[[f64; BLOCK]; 3]; 2],
    pub(crate) orientation: [[[f64; BLOCK]; 4]; 2],
}

struct LaneInput<T> {
    position: [V3<T>; 2],
    orientation: [Q<T>; 2],
    direction: [V3<T>; 2],
    reference: [V3<T>; 2],
    axial: T,
    torsion: T,
    bending: [T; 3],
    free_length: T,
}

impl<T: Num> LaneInput<T> {
    /// The inputs `get` picks from each of a block's arrays over the lanes.
    #[inline(always)]
    fn gather(
        data: &BondBlock,
        frames: Option<&FrameBlock>,
        pose: &PoseLanes,
        free_length: &[f64; BLOCK],
        get: impl Fn(&[f64; BLOCK]) -> T,
    ) -> Self {
        let v = |a: &[[f64; BLOCK]; 3]| V3::new(get(&a[0]), get(&a[1]), get(&a[2]));
        let q = |a: &[[f64; BLOCK]; 4]| Q {
            v: V3::new(get(&a[0]), get(&a[1]), get(&a[2])),
            w: get(&a[3]),
        };
        let d1 = v(&data.direction);
        let (direction, reference) = match frames {
            Some(f) => (
                [d1, v(&f.direction2)],
                [v(&f.reference[0]), v(&f.reference[1])],
            ),
            None => {
                let p = derived_reference(d1);
                ([d1, d1], [p, p])
            }
        };
        Self {
            position: [v(&pose.position[0]), v(&pose.position[1])],
            orientation: [q(&pose.orientation[0]), q(&pose.orientation[1])],
            direction,
            reference,
            axial: get(&data.axial),
            torsion: get(&data.torsion),
            bending: [
                get(&data.bending[0]),
                get(&data.bending[1]),
                get(&data.bending[2]),
            ],
            free_length: get(free_length),
        }
    }
}

struct LaneOutput<T> {
    force2: V3<T>,
    torque1: V3<T>,
    torque2: V3<T>,
    moment1: V3<T>,
    moment2: V3<T>,
    axial_force: T,
    twist_moment: T,
    length: T,
    /// When asked for.
    energy: Option<T>,
    /// The twist's sine and cosine (times the projected lengths), for the series' range.
    sin: T,
    cos: T,
}

impl<T: Num> LaneOutput<T> {
    #[inline(always)]
    fn store(&self, put: &mut impl FnMut(T, &mut [f64; BLOCK]), out: &mut BlockLoads) {
        let mut v = |src: V3<T>, dst: &mut [[f64; BLOCK]; 3]| {
            let [x, y, z] = dst;
            put(src.x, x);
            put(src.y, y);
            put(src.z, z);
        };
        v(self.force2, &mut out.force2);
        v(self.torque1, &mut out.torque1);
        v(self.torque2, &mut out.torque2);
        v(self.moment1, &mut out.moment1);
        v(self.moment2, &mut out.moment2);
        put(self.axial_force, &mut out.axial_force);
        put(self.twist_moment, &mut out.twist_moment);
        put(self.length, &mut out.length);
        if let Some(energy) = self.energy {
            put(energy, &mut out.energy);
        }
    }
}

/// The torsion reference [`BeamBond::new`] makes for the direction `d`,
/// `DVec3::any_orthonormal_vector` (glam's, after Duff et al. 2017) term for term.
#[inline(always)]
fn derived_reference<T: Num>(d: V3<T>) -> V3<T> {
    let sign = d.z.signum();
    let a = d.z.splat(-1.0) / (sign + d.z);
    let b = d.x * d.y * a;
    V3::new(b, sign + d.y * d.y * a, -d.y)
}

/// One bond per lane: the law of `BeamBond::kinematics` then `BeamBond::generalized_forces`,
/// arranged as the module documentation says, with the twist angle by [`Num::twist_angle`].
#[inline(always)]
fn lane<T: Num, const ENERGY: bool>(inp: &LaneInput<T>) -> LaneOutput<T> {
    let [q1, q2] = inp.orientation;
    let t1 = q1.rotate(inp.direction[0]);
    let t2 = q2.rotate(inp.direction[1]);
    let a1 = q1.rotate(inp.reference[0]);
    let a2 = q2.rotate(inp.reference[1]);
    let chord = inp.position[1] - inp.position[0];

    // 1/L as L/L², the square root and the division side by side rather than one after
    // the other: both start from L², off the kernel's longest chain of dependent operations.
    let length2 = chord.fma_dot(chord);
    let length = length2.sqrt();
    let inv_length = length * (length2.splat(1.0) / length2);
    let x = chord.scale(inv_length);
    let stretch = length - inp.free_length;
    let axial = stretch * inp.axial;

    let [k11, k12, k22] = inp.bending;
    let theta1 = x.fma_cross(t1);
    let theta2 = x.fma_cross(t2);
    let m1 = theta1.mul_add(k11, theta2.scale(k12));
    let m2 = theta1.mul_add(k12, theta2.scale(k22));

    let xa1 = x.fma_dot(a1);
    let xa2 = x.fma_dot(a2);
    let a1a2 = a1.fma_dot(a2);
    let a1xa2 = a1.fma_cross(a2);
    let s = x.fma_dot(a1xa2);
    let c = xa1.mul_add(-xa2, a1a2);
    let phi = s.twist_angle(c);
    let twist = phi * inp.torsion;
    // The twist's gradients times its moment, T ∂φ = T (c ∂s − s ∂c) / (s² + c²), with
    // the factors of each vector gathered: with respect to x (as if x were free) and to
    // end 1's rotation.
    // (By a reciprocal that does not wait for the twist angle's series.)
    let k = twist * (s.splat(1.0) / s.mul_add(s, c * c));
    let (kc, ks) = (k * c, k * s);
    let twist_x = a1xa2.mul_add(kc, a1.mul_add(ks * xa2, a2.scale(ks * xa1)));
    let twist_w1 = a2.mul_add(
        kc * xa1,
        x.mul_add(
            -(kc * a1a2),
            a1.fma_cross(x).mul_add(ks * xa2, a1xa2.scale(-ks)),
        ),
    );

    let g = t1.fma_cross(m1) + t2.fma_cross(m2) + twist_x;
    let g_perp = x.mul_add(-x.fma_dot(g), g);
    let force2 = -x.mul_add(axial, g_perp.scale(inv_length));
    let torque1 = -(t1.fma_cross(m1.fma_cross(x)) + twist_w1);
    // End 2's torque from the balance of moments about end 1, which the energy's invariance
    // under rotation makes exact: t₁ + t₂ + (x₂ − x₁) × f₂ = 0.
    let torque2 = -(torque1 + chord.fma_cross(force2));
    let energy = ENERGY.then(|| {
        length.splat(0.5)
            * (theta1.fma_dot(m1) + stretch.mul_add(axial, theta2.fma_dot(m2) + phi * twist))
    });
    LaneOutput {
        force2,
        torque1,
        torque2,
        moment1: m1,
        moment2: m2,
        axial_force: axial,
        twist_moment: twist,
        length,
        energy,
        sin: s,
        cos: c,
    }
}

/// atan2(s, c) for c > 0 and |s| ≤ [`SERIES_LIMIT`]·c by the series of atan(s/c) to z¹¹:
/// the first omitted term is below z¹³/13 < 2e-17 z, under half an ulp; meaningless outside
/// that range (the caller tests it). Evaluated in powers of z⁴ (Estrin) rather than by
/// Horner's rule: half the dependency chain in the middle of the kernel.
#[inline(always)]
pub(crate) fn twist_series<T: Num>(s: T, c: T) -> T {
    let k = |v: f64| s.splat(v);
    let z = s / c;
    let z2 = z * z;
    let z4 = z2 * z2;
    let a = k(1.0) - z2 * k(1.0 / 3.0);
    let b = k(1.0 / 5.0) - z2 * k(1.0 / 7.0);
    let d = k(1.0 / 9.0) - z2 * k(1.0 / 11.0);
    let p = a + z4 * (b + z4 * d);
    z * p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reference_is_derived_for_bonds_made_at_the_identity_orientation() {
        let m = crate::BeamMaterial::elastic(100e9, 0.5);
        let pose = |x: f64, y: f64, z: f64, q: glam::DQuat| ElementPose {
            position: DVec3::new(x, y, z),
            orientation: q,
        };
        let q = glam::DQuat::from_rotation_y(0.3);
        let (mut fresh, mut rotated) = (vec![], vec![]);
        for (k, d) in [
            (0.8, 0.1, 0.2),
            (-0.1, 0.9, 0.3),
            (0.2, -0.3, -0.9),
            (0.6, -0.8, 0.1),
        ]
        .into_iter()
        .cycle()
        .take(BLOCK + 3)
        .enumerate()
        {
            // (Directions with no zero component: the derivation need not reproduce the
            // sign of a zero, and such a block keeps its vectors.)
            let x = 1.0 + k as f64 * 1e-3;
            let ends = |q| [pose(0.0, 0.0, 0.0, q), pose(x * d.0, x * d.1, x * d.2, q)];
            fresh.push(BeamBond::new(ends(glam::DQuat::IDENTITY), [0.5, 0.5], [&m, &m]).unwrap());
            rotated.push(BeamBond::new(ends(q), [0.5, 0.5], [&m, &m]).unwrap());
        }
        let ends = vec![[0, 1]; fresh.len()];
        assert!(BondArrays::new(&fresh, &ends).frames.is_empty());
        assert_eq!(BondArrays::new(&rotated, &ends).frames.len(), 2);
    }

    #[test]
    fn twist_series_matches_atan2() {
        for k in 0..=2000 {
            let z = SERIES_LIMIT * (k as f64 / 1000.0 - 1.0);
            for c in [1e-3, 0.7, 1.0, 3.0] {
                let s = z * c;
                let phi = twist_series(s, c);
                let want = s.atan2(c);
                assert!(
                    (phi - want).abs() <= 4.0 * f64::EPSILON * want.abs(),
                    "{phi} vs {want} at z = {z}"
                );
            }
        }
    }
}
