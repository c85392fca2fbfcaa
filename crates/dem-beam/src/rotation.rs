//! Turning element orientations by rotation vectors, q ← exp(θ) q renormalised: one pose at a
//! time ([`rotate`]) or many at once in the block kernel's lanes
//! ([`KernelIsa::rotate_poses`]), with the same bits.
//!
//! The time integrator turns every element by θ = ω Δt once a step. One orientation at a
//! time, that is a chain of about seventy dependent scalar operations (the series of the
//! exponential map, a quaternion product, a renormalisation) and cost an explicit step more
//! than the elements' translation; in lanes, eight elements share each instruction. Each
//! lane computes the scalar code's IEEE operations in its order (multiplications and
//! additions only, no fused multiply-add, as glam's quaternion product has none), so every
//! instruction set gives the scalar bits; a lane whose angle or product is outside the
//! series' range is redone by the scalar code.

use glam::{DQuat, DVec3};

use crate::ElementPose;
use crate::block::{BLOCK, KernelIsa};
use crate::lanes::{Num, Pack, SimdPack, WIDTH, Wide};

/// The squared half angle below which [`exp_map`] takes its series (1e-3 rad of half angle:
/// every step of a stable run).
const SERIES_LIMIT: f64 = 1e-6;

/// How far from 1 a squared norm may be for [`renormalize`]'s Newton step.
const NEWTON_LIMIT: f64 = 1e-8;

/// exp(θ) as a unit quaternion, `DQuat::from_scaled_axis(θ)`: for a half angle h = |θ|/2
/// below 1e-3 by its series, sin(h)/h and cos(h) to h⁶ and h⁸, exact to round-off (the next
/// terms are < 1e-22) and free of sqrt and trigonometry.
#[inline(always)]
pub fn exp_map(theta: DVec3) -> DQuat {
    let h2 = 0.25 * theta.length_squared();
    if h2 < SERIES_LIMIT {
        let (s, c) = half_angle_series(h2);
        DQuat::from_xyzw(theta.x * s, theta.y * s, theta.z * s, c)
    } else {
        DQuat::from_scaled_axis(theta)
    }
}

/// `q / |q|`. A product of unit quaternions is unit to an ulp or two, |q|² = 1 + ε, and
/// then one Newton step for 1/√(1 + ε), (3 − |q|²)/2, is exact to round-off (its error is
/// 3ε²/8) and needs neither square root nor division; otherwise glam's normalisation.
#[inline(always)]
pub fn renormalize(q: DQuat) -> DQuat {
    let n2 = q.length_squared();
    if (n2 - 1.0).abs() < NEWTON_LIMIT {
        q * (0.5 * (3.0 - n2))
    } else {
        q.normalize()
    }
}

/// `q` turned by the rotation vector `theta` (in the world frame): renormalize(exp(θ) q).
#[inline(always)]
pub fn rotate(q: DQuat, theta: DVec3) -> DQuat {
    renormalize(exp_map(theta) * q)
}

/// sin(h)/(2h) and cos(h) from h² by their series. Products by the reciprocals of the
/// denominators: divisions, even by a constant, would make the divider the bottleneck.
#[inline(always)]
fn half_angle_series<T: Num>(h2: T) -> (T, T) {
    let one = h2.splat(1.0);
    let s = h2.splat(0.5) * (one - h2 * h2.splat(1.0 / 6.0) * (one - h2 * h2.splat(1.0 / 20.0)));
    let c = one
        - h2.splat(0.5)
            * h2
            * (one - h2 * h2.splat(1.0 / 12.0) * (one - h2 * h2.splat(1.0 / 30.0)));
    (s, c)
}

impl KernelIsa {
    /// Turns pose i by the rotation vector `scale · rates[i]` ([`rotate`]), for i up to the
    /// shorter of the two slices; the same bits on every instruction set.
    pub fn rotate_poses(self, poses: &mut [ElementPose], rates: &[DVec3], scale: f64) {
        let op = Rotation {
            poses,
            rates,
            scale,
        };
        // AVX2 registers even where AVX-512 is available: the lanes are filled by scalar
        // stores into arrays, and the wider loads from them made the rotation slower
        // (`cargo bench -p dem-beam --bench bond_kernel -- rotate_poses`: 251 against 241 M
        // poses/s; in the explicit step 2.75 against 3.1 ns per bond at 10k elements). The
        // bits are the same.
        let isa = match self {
            KernelIsa::X86V4 => KernelIsa::X86V3,
            other => other,
        };
        if let Err(op) = isa.run(op) {
            rotate_lanes(op.poses, op.rates, op.scale, Wide([0.0; WIDTH]));
        }
    }
}

/// [`KernelIsa::rotate_poses`] as pulp runs it.
struct Rotation<'a> {
    poses: &'a mut [ElementPose],
    rates: &'a [DVec3],
    scale: f64,
}

impl pulp::WithSimd for Rotation<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        rotate_lanes(self.poses, self.rates, self.scale, SimdPack::zero(simd));
    }
}

#[inline(always)]
fn rotate_lanes<P: Pack>(poses: &mut [ElementPose], rates: &[DVec3], scale: f64, zero: P) {
    let n = poses.len().min(rates.len());
    let (poses, rates) = (&mut poses[..n], &rates[..n]);
    let mut theta = [[0.0; BLOCK]; 3];
    let mut q = [[0.0; BLOCK]; 4];
    // Per lane, the squared half angle and the product's squared norm: whether the series
    // and the Newton step hold (else the scalar code redoes the lane).
    let (mut half_angle2, mut norm2) = ([0.0; BLOCK], [0.0; BLOCK]);
    let mut poses_blocks = poses.chunks_exact_mut(BLOCK);
    let mut rates_blocks = rates.chunks_exact(BLOCK);
    for (poses, rates) in (&mut poses_blocks).zip(&mut rates_blocks) {
        for l in 0..BLOCK {
            let t = rates[l] * scale;
            (theta[0][l], theta[1][l], theta[2][l]) = (t.x, t.y, t.z);
            let o = poses[l].orientation;
            (q[0][l], q[1][l], q[2][l], q[3][l]) = (o.x, o.y, o.z, o.w);
        }
        for at in (0..BLOCK).step_by(P::LANES) {
            // (Loads one by one: a closure over the packs, as in `array::map`, would be
            // compiled without the instruction set's features.)
            let (tx, ty, tz) = (
                zero.load(&theta[0], at),
                zero.load(&theta[1], at),
                zero.load(&theta[2], at),
            );
            let (x1, y1, z1, w1) = (
                zero.load(&q[0], at),
                zero.load(&q[1], at),
                zero.load(&q[2], at),
                zero.load(&q[3], at),
            );
            // exp_map's series, then glam's product and renormalize's Newton step, in their
            // orders of operations.
            let h2 = zero.splat(0.25) * (tx * tx + ty * ty + tz * tz);
            let (s, w0) = half_angle_series(h2);
            let (x0, y0, z0) = (tx * s, ty * s, tz * s);
            let rx = w0 * x1 + x0 * w1 + y0 * z1 - z0 * y1;
            let ry = w0 * y1 - x0 * z1 + y0 * w1 + z0 * x1;
            let rz = w0 * z1 + x0 * y1 - y0 * x1 + z0 * w1;
            let rw = w0 * w1 - x0 * x1 - y0 * y1 - z0 * z1;
            let n2 = rx * rx + ry * ry + rz * rz + rw * rw;
            let k = zero.splat(0.5) * (zero.splat(3.0) - n2);
            (rx * k).store(&mut q[0], at);
            (ry * k).store(&mut q[1], at);
            (rz * k).store(&mut q[2], at);
            (rw * k).store(&mut q[3], at);
            h2.store(&mut half_angle2, at);
            n2.store(&mut norm2, at);
        }
        for l in 0..BLOCK {
            if half_angle2[l] < SERIES_LIMIT && (norm2[l] - 1.0).abs() < NEWTON_LIMIT {
                poses[l].orientation = DQuat::from_xyzw(q[0][l], q[1][l], q[2][l], q[3][l]);
            } else {
                redo(
                    &mut poses[l],
                    DVec3::new(theta[0][l], theta[1][l], theta[2][l]),
                );
            }
        }
    }
    for (pose, rate) in poses_blocks
        .into_remainder()
        .iter_mut()
        .zip(rates_blocks.remainder())
    {
        pose.orientation = rotate(pose.orientation, *rate * scale);
    }
}

/// A lane outside the series' range, by the scalar code. Not inlined: the compiler would
/// otherwise turn the lane loop into vector code that computes the general exponential map
/// (its sine and cosine) for every lane, in range or not.
#[cold]
#[inline(never)]
fn redo(pose: &mut ElementPose, theta: DVec3) {
    pose.orientation = rotate(pose.orientation, theta);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic uniform sample in [−1, 1).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        }
    }

    #[test]
    fn the_exponential_map_series_matches_glam() {
        let mut rng = Lcg(4);
        for scale in [1e-9, 1e-6, 1e-4, 1.9e-3, 2.1e-3, 0.5] {
            for _ in 0..100 {
                let t = DVec3::new(rng.next(), rng.next(), rng.next()) * scale;
                let (a, b) = (exp_map(t), DQuat::from_scaled_axis(t));
                assert!((a - b).length() < 4e-16, "{t:?}: {a:?} vs {b:?}");
            }
        }
    }

    #[test]
    fn the_newton_renormalisation_matches_glam() {
        let mut rng = Lcg(5);
        // Near unit (the products of a run) and far from it (the fallback).
        for off in [0.0, 1e-16, 1e-12, 1e-9, 1e-3, 0.5] {
            for _ in 0..100 {
                let q = DQuat::from_scaled_axis(DVec3::new(rng.next(), rng.next(), rng.next()));
                let q = q * (1.0 + off * rng.next());
                let (a, b) = (renormalize(q), q.normalize());
                assert!((a - b).length() < 4e-16, "{q:?}: {a:?} vs {b:?}");
                assert!((a.length() - 1.0).abs() < 4e-16);
            }
        }
    }

    #[test]
    fn poses_turn_in_lanes_as_one_at_a_time_on_every_instruction_set() {
        let mut rng = Lcg(6);
        // Not a whole number of blocks; angles inside and outside the series' range, unit
        // and non-unit orientations (both fallbacks), and a NaN rate.
        let n = 5 * BLOCK + 3;
        let poses: Vec<ElementPose> = (0..n)
            .map(|i| {
                let axis = DVec3::new(rng.next(), rng.next(), rng.next());
                let q = DQuat::from_scaled_axis(axis * 3.0);
                let q = if i % 7 == 3 { q * 1.01 } else { q };
                ElementPose {
                    position: DVec3::ZERO,
                    orientation: q,
                }
            })
            .collect();
        let rates: Vec<DVec3> = (0..n)
            .map(|i| {
                let w = DVec3::new(rng.next(), rng.next(), rng.next());
                match i % 11 {
                    5 => w * 1e4,
                    9 if i > BLOCK => DVec3::NAN,
                    _ => w,
                }
            })
            .collect();
        let dt = 1e-4;
        let expected: Vec<DQuat> = poses
            .iter()
            .zip(&rates)
            .map(|(p, w)| rotate(p.orientation, *w * dt))
            .collect();
        for isa in [KernelIsa::Generic, KernelIsa::X86V3, KernelIsa::X86V4] {
            if !isa.is_available() {
                continue;
            }
            let mut turned = poses.clone();
            isa.rotate_poses(&mut turned, &rates, dt);
            for (i, (p, e)) in turned.iter().zip(&expected).enumerate() {
                let (a, b) = (p.orientation.to_array(), e.to_array());
                assert!(
                    a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()),
                    "{isa:?}, pose {i}: {a:?} vs {b:?}"
                );
            }
        }
    }
}
