//! The cohesive beam bond: construction, energy, forces and torques, tangent stiffness.
//!
//! # Model
//!
//! Two rigid spherical elements (centres P₁, P₂, orientations q₁, q₂) are joined by a
//! clamped–clamped Euler–Bernoulli beam along their chord (André et al. 2012). The beam is
//! split at the contact point into two segments of lengths l_k = L₀·R_k/(R₁+R₂); segment k has
//! the section and modulus of element k's phase, so a bond inside one phase is a uniform beam
//! and an interface bond is two beams in series.
//!
//! Deformation measures, all objective (invariant under a rigid motion of both elements):
//!
//! - axial: L = |P₂ − P₁| against the free length L_f(ΔT) = Σ_k l_k (1 + α_k ΔT);
//! - bending: with x = (P₂ − P₁)/L the chord and t_k = q_k d_k the bond direction frozen in
//!   element k at creation, θ_k = x × t_k is the rotation of end k relative to the chord;
//! - torsion: φ, the angle about x between the projections of a reference vector a_k = q_k p_k
//!   frozen in each element (p ⟂ bond at creation).
//!
//! The energy is
//!
//! ```text
//! U = ½ k_n (L − L_f)² + ½ (K₁₁ θ₁·θ₁ + 2 K₁₂ θ₁·θ₂ + K₂₂ θ₂·θ₂) + ½ k_t φ²
//! ```
//!
//! with k_n = 1/Σ l_k/(E_k S_k), k_t = 1/Σ l_k/(G_k J_k), and the 2×2 end-rotation stiffness K
//! the inverse of the flexibility of a beam with linear moment distribution (for a uniform
//! beam K = (EI/L₀)·[[4, 2], [2, 4]], the classical clamped–clamped relations).
//!
//! Forces and torques are the *exact* gradient of U with respect to the positions and to
//! world-frame spins ω_k (q_k ← exp(ω_k) q_k):
//!
//! ```text
//! m_k = Σ_j K_kj θ_j                                 (bending end moments)
//! g   = Σ_k t_k × m_k + k_t φ ∂φ/∂x                  (energy gradient w.r.t. the chord)
//! F₂  = −k_n (L − L_f) x − (I − x xᵀ) g / L ,   F₁ = −F₂
//! T_k = −t_k × (m_k × x) − k_t φ ∂φ/∂ω_k
//! ```
//!
//! For small rotations (t_k ≈ x) this is the published form F₂ ≈ −N x + (m₁ + m₂) × x / L,
//! T_k ≈ −m_k ∓ k_t φ x, with the shear taken from the end moments over the *current* length.
//! Because U is invariant under rigid translations and rotations, linear and angular momentum
//! balance to round-off, whatever the deformation.

use glam::{DQuat, DVec3};

use crate::real::{Dual, Real, V3};
use crate::{BeamError, BeamMaterial, Section};

/// The position and orientation of one element, as the kernel reads them.
///
/// Aligned to a cache line: the block kernel reads a bond end's 56 bytes at random, and
/// unaligned seven in eight of them would straddle two lines.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(align(64))]
pub struct ElementPose {
    /// Centre, m.
    pub position: DVec3,
    /// Orientation (unit quaternion, body → world).
    pub orientation: DQuat,
}

impl ElementPose {
    /// A pose with the identity orientation.
    pub fn at(position: DVec3) -> Self {
        Self {
            position,
            orientation: DQuat::IDENTITY,
        }
    }
}

/// Which failure stress the bond reports; see [`BeamBond::failure_stress`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FailureCriterion {
    /// σ = N/S + r·|M⊥|/I: the largest normal (fibre) stress of the section, tension
    /// positive. This is the cohesive-beam criterion of André et al. (2013); torsion is
    /// ignored, as in GranOO's beam criterion.
    #[default]
    MaxNormalStress,
    /// The largest principal stress σ/2 + √(σ²/4 + τ²) with τ = |M_t|·r/J at the outer
    /// fibre: also breaks bonds loaded mainly in torsion.
    MaxPrincipalStress,
}

/// Everything one bond exerts on its two elements in one state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BondLoad {
    /// Forces on element 1 and element 2, N (they sum to zero).
    pub force: [DVec3; 2],
    /// Torques on element 1 and element 2, N·m.
    pub torque: [DVec3; 2],
    /// Axial force N = k_n (L − L_f), N, tension positive.
    pub axial_force: f64,
    /// Bending end moments m₁, m₂ (perpendicular to the chord), N·m.
    pub end_moments: [DVec3; 2],
    /// Twisting moment k_t φ, N·m.
    pub twist_moment: f64,
    /// Current chord length L, m.
    pub length: f64,
}

/// A cohesive Euler–Bernoulli beam bond between two elements.
///
/// Plain data, `Copy`, no allocation: a solver keeps a `Vec<BeamBond>` beside its
/// struct-of-arrays element state and calls [`BeamBond::load`] in its hot loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BeamBond {
    /// Reference lengths of the two segments (element centre to contact point), m. Their sum
    /// is the free length L₀ at the reference temperature.
    pub segment_lengths: [f64; 2],
    /// Thermal expansion coefficient of each segment, 1/K.
    pub thermal_expansion: [f64; 2],
    /// Axial stiffness k_n, N/m.
    pub axial_stiffness: f64,
    /// Torsion stiffness k_t, N·m/rad.
    pub torsion_stiffness: f64,
    /// End-rotation bending stiffness [K₁₁, K₁₂, K₂₂], N·m/rad.
    pub bending_stiffness: [f64; 3],
    /// The bond direction frozen in each element's body frame.
    pub direction_body: [DVec3; 2],
    /// The torsion reference vector frozen in each element's body frame.
    pub torsion_reference_body: [DVec3; 2],
    /// The section of each segment.
    pub sections: [Section; 2],
    /// Failure stress of each segment, Pa.
    pub strength: [f64; 2],
}

impl BeamBond {
    /// Bonds two elements in their current poses, which become the stress-free reference at
    /// the reference temperature (ΔT = 0).
    ///
    /// Element k has radius `radii[k]` (m) and phase parameters `materials[k]`. The beam
    /// radius of segment k is r_μ,k = r_m,k · (R₁ + R₂)/2.
    pub fn new(
        poses: [ElementPose; 2],
        radii: [f64; 2],
        materials: [&BeamMaterial; 2],
    ) -> Result<Self, BeamError> {
        for m in materials {
            m.validate()?;
        }
        for r in radii {
            if !(r.is_finite() && r > 0.0) {
                return Err(BeamError::InvalidParameter {
                    name: "element radius",
                    value: r,
                    allowed: "a finite value > 0 m",
                });
            }
        }
        let chord = poses[1].position - poses[0].position;
        let length = chord.length();
        if !(length.is_finite() && length > 1e-9 * (radii[0] + radii[1])) {
            return Err(BeamError::DegenerateBond { length });
        }
        let e0 = chord / length;
        let p0 = e0.any_orthonormal_vector();
        let segment_lengths = [
            length * radii[0] / (radii[0] + radii[1]),
            length * radii[1] / (radii[0] + radii[1]),
        ];
        let frame = |k: usize, v: DVec3| poses[k].orientation.inverse() * v;
        Ok(Self::with_geometry(
            segment_lengths,
            [frame(0, e0), frame(1, e0)],
            [frame(0, p0), frame(1, p0)],
            radii,
            materials,
        ))
    }

    /// The beam [`BeamBond::new`] made, from its reference geometry (what a saved sample
    /// keeps of each bond): the two segment lengths, and the bond direction and torsion
    /// reference frozen in each element's body frame. The stiffnesses, sections and
    /// strengths follow from `radii` and `materials` as in [`BeamBond::new`], bit for bit.
    ///
    /// # Errors
    /// [`BeamError::InvalidParameter`] for an invalid material, radius or segment length,
    /// or a direction that is not finite.
    pub fn from_reference(
        segment_lengths: [f64; 2],
        direction_body: [DVec3; 2],
        torsion_reference_body: [DVec3; 2],
        radii: [f64; 2],
        materials: [&BeamMaterial; 2],
    ) -> Result<Self, BeamError> {
        for m in materials {
            m.validate()?;
        }
        for (name, v) in [
            ("element radius", radii[0]),
            ("element radius", radii[1]),
            ("segment length", segment_lengths[0]),
            ("segment length", segment_lengths[1]),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(BeamError::InvalidParameter {
                    name,
                    value: v,
                    allowed: "a finite value > 0 m",
                });
            }
        }
        for v in direction_body.iter().chain(&torsion_reference_body) {
            if !v.is_finite() {
                return Err(BeamError::InvalidParameter {
                    name: "body-frame direction",
                    value: v.length(),
                    allowed: "a finite unit vector",
                });
            }
        }
        Ok(Self::with_geometry(
            segment_lengths,
            direction_body,
            torsion_reference_body,
            radii,
            materials,
        ))
    }

    /// The beam of checked geometry and materials.
    fn with_geometry(
        segment_lengths: [f64; 2],
        direction_body: [DVec3; 2],
        torsion_reference_body: [DVec3; 2],
        radii: [f64; 2],
        materials: [&BeamMaterial; 2],
    ) -> Self {
        let mean_radius = 0.5 * (radii[0] + radii[1]);
        let sections = [
            Section::circular(materials[0].radius_ratio * mean_radius),
            Section::circular(materials[1].radius_ratio * mean_radius),
        ];
        let flex = |f: &dyn Fn(usize) -> f64| -> f64 {
            (0..2).map(|k| segment_lengths[k] / f(k)).sum::<f64>()
        };
        let axial_stiffness = 1.0 / flex(&|k| materials[k].young_modulus * sections[k].area);
        let torsion_stiffness = 1.0 / flex(&|k| materials[k].shear_modulus() * sections[k].polar);
        let bending_stiffness = end_rotation_stiffness(
            segment_lengths,
            [
                materials[0].young_modulus * sections[0].inertia,
                materials[1].young_modulus * sections[1].inertia,
            ],
        );
        Self {
            segment_lengths,
            thermal_expansion: [
                materials[0].thermal_expansion,
                materials[1].thermal_expansion,
            ],
            axial_stiffness,
            torsion_stiffness,
            bending_stiffness,
            direction_body,
            torsion_reference_body,
            sections,
            strength: [materials[0].strength, materials[1].strength],
        }
    }

    /// The free length at the reference temperature, L₀, m.
    pub fn reference_length(&self) -> f64 {
        self.segment_lengths[0] + self.segment_lengths[1]
    }

    /// The coefficients of LAMMPS's `bond_style bpm/rotational` for this beam, in
    /// `bond_coeff` order: `Kr Ks Kt Kb Fcr Fcs Tct Tcb γn γs γr γt`.
    ///
    /// Stiffnesses: Kr = k_n (= E S / L), Kt = k_t (= G J / L), and from the end-rotation
    /// stiffnesses, which for a uniform beam are K₁₁ = K₂₂ = 4 E I / L and K₁₂ = 2 E I / L,
    /// Kb = (K₁₁ − K₁₂) / 2 (= E I / L) and Ks = 2 (K₁₁ + K₁₂) / L² (= 12 E I / L³); a beam
    /// of two phases gets the same expressions of its own K₁₁ and K₁₂. Thresholds: Fcr = min_k
    /// σ_f,k S_k (the axial force that breaks the weaker segment in pure tension) and Tcb =
    /// min_k σ_f,k I_k / r_k (likewise in pure bending); Fcs and Tct are 1e30, never reached,
    /// because the beam's criterion ([`FailureCriterion::MaxNormalStress`]) has no shear or
    /// torsion term. LAMMPS combines the four as Fr/Fcr + (Fs/Fcs)² + Tt/Tct + (Tb/Tcb)² > 1,
    /// so a bond loaded in tension and bending at once breaks later there than here: the
    /// thresholds are the pure-mode ones, not the same criterion. The damping coefficients
    /// are 0 (this crate's damping is the solver's, not the bond's). An unbreakable
    /// segment's thresholds are 1e30 too.
    pub fn bpm_rotational_coefficients(&self) -> [f64; 12] {
        const NEVER: f64 = 1e30;
        let l = self.reference_length();
        let [k11, k12, _] = self.bending_stiffness;
        let finite_or_never = |v: f64| if v.is_finite() { v.min(NEVER) } else { NEVER };
        let fcr = finite_or_never(
            (self.strength[0] * self.sections[0].area)
                .min(self.strength[1] * self.sections[1].area),
        );
        let tcb = finite_or_never(
            (self.strength[0] * self.sections[0].inertia / self.sections[0].radius)
                .min(self.strength[1] * self.sections[1].inertia / self.sections[1].radius),
        );
        [
            self.axial_stiffness,
            2.0 * (k11 + k12) / (l * l),
            self.torsion_stiffness,
            0.5 * (k11 - k12),
            fcr,
            NEVER,
            NEVER,
            tcb,
            0.0,
            0.0,
            0.0,
            0.0,
        ]
    }

    /// The free length L_f = Σ_k l_k (1 + α_k ΔT) after a uniform temperature change
    /// `delta_t` (K) from the reference: each half expands with its own phase's CTE.
    #[inline]
    pub fn free_length(&self, delta_t: f64) -> f64 {
        self.segment_lengths[0] * (1.0 + self.thermal_expansion[0] * delta_t)
            + self.segment_lengths[1] * (1.0 + self.thermal_expansion[1] * delta_t)
    }

    /// dL_f/dΔT, m/K: what the static solver's thermal load vector is made of.
    pub fn free_length_per_kelvin(&self) -> f64 {
        self.segment_lengths[0] * self.thermal_expansion[0]
            + self.segment_lengths[1] * self.thermal_expansion[1]
    }

    /// Forces, torques and section resultants in the given poses after a uniform
    /// temperature change `delta_t` (K).
    #[inline]
    pub fn load(&self, poses: [ElementPose; 2], delta_t: f64) -> BondLoad {
        let kin = self.kinematics::<f64>(&poses);
        let g = self.generalized_forces(&kin, self.free_length(delta_t));
        let f2 = g.force2.to_f64();
        BondLoad {
            force: [-f2, f2],
            torque: [g.torque[0].to_f64(), g.torque[1].to_f64()],
            axial_force: g.axial_force,
            end_moments: [g.moments[0].to_f64(), g.moments[1].to_f64()],
            twist_moment: g.twist_moment,
            length: g.length,
        }
    }

    /// The elastic energy stored in the bond, J.
    pub fn energy(&self, poses: [ElementPose; 2], delta_t: f64) -> f64 {
        let kin = self.kinematics::<f64>(&poses);
        let length = kin.chord.length();
        let x = kin.chord.scale(1.0 / length);
        let theta = [x.cross(kin.tangent[0]), x.cross(kin.tangent[1])];
        let [k11, k12, k22] = self.bending_stiffness;
        let (s, c) = twist_sin_cos(x, kin.reference[0], kin.reference[1]);
        let phi = s.atan2(c);
        let stretch = length - self.free_length(delta_t);
        0.5 * self.axial_stiffness * stretch * stretch
            + 0.5
                * (k11 * theta[0].dot(theta[0])
                    + 2.0 * k12 * theta[0].dot(theta[1])
                    + k22 * theta[1].dot(theta[1]))
            + 0.5 * self.torsion_stiffness * phi * phi
    }

    /// The tangent stiffness about the given state: K = −∂g/∂u with generalised forces
    /// g = (F₁, T₁, F₂, T₂) and degrees of freedom u = (P₁, ω₁, P₂, ω₂), ω_k world-frame
    /// spins. Row-major, SI units (N/m, N/rad, N·m/m, N·m/rad).
    ///
    /// Exact to round-off (forward-mode differentiation of the force law). At a stress-free
    /// state it is symmetric, positive semi-definite, with the six rigid-body modes as its
    /// null space; away from equilibrium the rotational blocks are not symmetric, as for any
    /// spin parametrisation.
    pub fn stiffness(&self, poses: [ElementPose; 2], delta_t: f64) -> [[f64; 12]; 12] {
        type D = Dual<9>;
        let base = self.kinematics::<f64>(&poses);
        let var = |v: V3<f64>, first: usize| {
            V3::new(
                D::variable(v.x, first),
                D::variable(v.y, first + 1),
                D::variable(v.z, first + 2),
            )
        };
        let lift = |v: V3<f64>| V3::<D>::from_f64(v.to_f64());
        let spin = [
            var(V3::new(0.0, 0.0, 0.0), 3),
            var(V3::new(0.0, 0.0, 0.0), 6),
        ];
        // First-order rotation v ← v + ω × v: exact for the first derivative at ω = 0.
        let rotate = |v: V3<f64>, k: usize| lift(v) + spin[k].cross(lift(v));
        let kin = Kinematics {
            chord: var(base.chord, 0),
            tangent: [rotate(base.tangent[0], 0), rotate(base.tangent[1], 1)],
            reference: [rotate(base.reference[0], 0), rotate(base.reference[1], 1)],
        };
        let g = self.generalized_forces(&kin, self.free_length(delta_t));
        let f2 = [g.force2.x, g.force2.y, g.force2.z];
        let t1 = [g.torque[0].x, g.torque[0].y, g.torque[0].z];
        let t2 = [g.torque[1].x, g.torque[1].y, g.torque[1].z];
        let mut rows = [D::constant(0.0); 12];
        for k in 0..3 {
            rows[k] = -f2[k];
            rows[3 + k] = t1[k];
            rows[6 + k] = f2[k];
            rows[9 + k] = t2[k];
        }
        let mut kmat = [[0.0; 12]; 12];
        for (r, row) in rows.iter().enumerate() {
            for k in 0..3 {
                // dp = P₂ − P₁: ∂/∂P₁ = −∂/∂dp, ∂/∂P₂ = +∂/∂dp.
                kmat[r][k] = row.du[k];
                kmat[r][3 + k] = -row.du[3 + k];
                kmat[r][6 + k] = -row.du[k];
                kmat[r][9 + k] = -row.du[6 + k];
            }
        }
        kmat
    }

    /// The failure stress of each segment, Pa, under `load` (from [`BeamBond::load`]).
    ///
    /// The bending moment varies linearly along the beam, M(ξ) = m₁(1−ξ) − m₂ξ, so the
    /// largest stress of a segment is at one of its two ends: the element end or, for a
    /// two-phase bond, the joint between the segments.
    pub fn failure_stress(&self, load: &BondLoad, criterion: FailureCriterion) -> [f64; 2] {
        let [m1, m2] = load.end_moments;
        let lambda = self.segment_lengths[0] / self.reference_length();
        let joint = (m1 * (1.0 - lambda) - m2 * lambda).length();
        let ends = [m1.length(), m2.length()];
        let stress = |s: &Section, moment: f64| {
            let sigma = load.axial_force / s.area + s.radius * moment / s.inertia;
            match criterion {
                FailureCriterion::MaxNormalStress => sigma,
                FailureCriterion::MaxPrincipalStress => {
                    let tau = load.twist_moment.abs() * s.radius / s.polar;
                    0.5 * sigma + (0.25 * sigma * sigma + tau * tau).sqrt()
                }
            }
        };
        let [s1, s2] = &self.sections;
        [
            stress(s1, ends[0].max(joint)),
            stress(s2, ends[1].max(joint)),
        ]
    }

    /// The largest failure stress over strength ratio of the two segments: the bond breaks
    /// when this exceeds 1.
    pub fn failure_ratio(&self, load: &BondLoad, criterion: FailureCriterion) -> f64 {
        let s = self.failure_stress(load, criterion);
        (s[0] / self.strength[0]).max(s[1] / self.strength[1])
    }

    #[inline(always)]
    fn kinematics<T: Real>(&self, poses: &[ElementPose; 2]) -> Kinematics<T> {
        let q = [poses[0].orientation, poses[1].orientation];
        Kinematics {
            chord: V3::from_f64(poses[1].position - poses[0].position),
            tangent: [
                V3::from_f64(rotate(q[0], self.direction_body[0])),
                V3::from_f64(rotate(q[1], self.direction_body[1])),
            ],
            reference: [
                V3::from_f64(rotate(q[0], self.torsion_reference_body[0])),
                V3::from_f64(rotate(q[1], self.torsion_reference_body[1])),
            ],
        }
    }

    /// The force law, written once over [`Real`]; see the module documentation.
    #[inline(always)]
    fn generalized_forces<T: Real>(&self, kin: &Kinematics<T>, free_length: f64) -> Generalized<T> {
        let length = kin.chord.length();
        let inv_length = T::constant(1.0) / length;
        let x = kin.chord.scale(inv_length);
        let [t1, t2] = kin.tangent;
        let [a1, a2] = kin.reference;

        let axial = (length - T::constant(free_length)) * self.axial_stiffness;

        let [k11, k12, k22] = self.bending_stiffness;
        let theta1 = x.cross(t1);
        let theta2 = x.cross(t2);
        let m1 = theta1.scale_f64(k11) + theta2.scale_f64(k12);
        let m2 = theta1.scale_f64(k12) + theta2.scale_f64(k22);

        // Twist φ = atan2(s, c) between the projections of a₁ and a₂ on the plane ⟂ x.
        let (s, c) = twist_sin_cos(x, a1, a2);
        let phi = s.atan2(c);
        let twist = phi * self.torsion_stiffness;
        let scale = twist / (s * s + c * c);
        let xa1 = x.dot(a1);
        let xa2 = x.dot(a2);
        let a1a2 = a1.dot(a2);
        let a1xa2 = a1.cross(a2);
        // k_t φ ∂φ/∂v = k_t φ (c ∂s/∂v − s ∂c/∂v) / (s² + c²)
        let twist_grad = |ds: V3<T>, dc: V3<T>| (ds.scale(c) - dc.scale(s)).scale(scale);
        let twist_x = twist_grad(a1xa2, -(a1.scale(xa2) + a2.scale(xa1)));
        let twist_w1 = twist_grad(
            a2.scale(xa1) - x.scale(a1a2),
            a1xa2 - a1.cross(x).scale(xa2),
        );
        let twist_w2 = twist_grad(
            x.scale(a1a2) - a1.scale(xa2),
            -a1xa2 - a2.cross(x).scale(xa1),
        );

        let g = t1.cross(m1) + t2.cross(m2) + twist_x;
        let g_perp = g - x.scale(x.dot(g));
        let force2 = -(x.scale(axial) + g_perp.scale(inv_length));
        let torque1 = -(t1.cross(m1.cross(x)) + twist_w1);
        let torque2 = -(t2.cross(m2.cross(x)) + twist_w2);
        Generalized {
            force2,
            torque: [torque1, torque2],
            moments: [m1, m2],
            axial_force: axial.value(),
            twist_moment: twist.value(),
            length: length.value(),
        }
    }
}

/// `v` rotated by the unit quaternion `q` = (b, w): v + w t + b × t with t = 2 b × v, 15
/// multiplications where `q * v` takes 24. Both kernels rotate with it, so that they agree
/// bit for bit.
#[inline(always)]
pub(crate) fn rotate(q: DQuat, v: DVec3) -> DVec3 {
    let b = DVec3::new(q.x, q.y, q.z);
    let t = b.cross(v);
    let t = t + t;
    v + t * q.w + b.cross(t)
}

/// (x·(a₁ × a₂), a₁·a₂ − (x·a₁)(x·a₂)): sine and cosine (times the projected lengths) of the
/// angle between the projections of a₁ and a₂ on the plane perpendicular to x.
#[inline(always)]
fn twist_sin_cos<T: Real>(x: V3<T>, a1: V3<T>, a2: V3<T>) -> (T, T) {
    (x.dot(a1.cross(a2)), a1.dot(a2) - x.dot(a1) * x.dot(a2))
}

/// The 2×2 end-rotation stiffness [K₁₁, K₁₂, K₂₂] of a two-segment beam, chord frame.
///
/// With unit end-moment diagrams μ₁(ξ) = 1 − ξ and μ₂(ξ) = ξ, the flexibility is
/// F₁₁ = ∫μ₁²/EI, F₂₂ = ∫μ₂²/EI, F₁₂ = −∫μ₁μ₂/EI (the sign because θ₁ and θ₂ are measured in
/// the same sense), and K = F⁻¹. For a uniform beam K = (EI/L)[[4, 2], [2, 4]].
fn end_rotation_stiffness(segment_lengths: [f64; 2], bending_rigidity: [f64; 2]) -> [f64; 3] {
    let length = segment_lengths[0] + segment_lengths[1];
    let lambda = segment_lengths[0] / length;
    // ∫₀^λ and ∫_λ^1 of (1−ξ)², ξ², ξ(1−ξ).
    let a11 = (1.0 - (1.0 - lambda).powi(3)) / 3.0;
    let b11 = (1.0 - lambda).powi(3) / 3.0;
    let a22 = lambda.powi(3) / 3.0;
    let b22 = (1.0 - lambda.powi(3)) / 3.0;
    let a12 = lambda * lambda / 2.0 - lambda.powi(3) / 3.0;
    let b12 = 1.0 / 6.0 - a12;
    let [ei1, ei2] = bending_rigidity;
    let f11 = length * (a11 / ei1 + b11 / ei2);
    let f22 = length * (a22 / ei1 + b22 / ei2);
    let f12 = -length * (a12 / ei1 + b12 / ei2);
    let det = f11 * f22 - f12 * f12;
    [f22 / det, -f12 / det, f11 / det]
}

struct Kinematics<T> {
    chord: V3<T>,
    tangent: [V3<T>; 2],
    reference: [V3<T>; 2],
}

struct Generalized<T> {
    force2: V3<T>,
    torque: [V3<T>; 2],
    moments: [V3<T>; 2],
    axial_force: f64,
    twist_moment: f64,
    length: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_beam_has_classical_end_rotation_stiffness() {
        let (l, ei) = (2.0e-3, 3.0);
        for lambda in [0.5, 0.3, 0.8] {
            let k = end_rotation_stiffness([lambda * l, (1.0 - lambda) * l], [ei, ei]);
            let want = [4.0 * ei / l, 2.0 * ei / l, 4.0 * ei / l];
            for i in 0..3 {
                assert!(
                    (k[i] - want[i]).abs() < 1e-12 * want[i],
                    "{k:?} vs {want:?}"
                );
            }
        }
    }
}
