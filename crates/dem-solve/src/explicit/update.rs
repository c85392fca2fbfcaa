//! One element's update in a step: damping, the half kicks and the drift, and the rotation of
//! a chunk of orientations. One code for the kick/drift pass, the gather and the sweep, so
//! that they give the same bits whichever runs it.

use dem_beam::{ElementPose, KernelIsa};
use glam::{DMat3, DVec3};

use super::ExplicitSim;
use super::params::Damping;
use super::state::{Boundaries, ElementProps, SetState};

/// One element's damping and half kicks and drift, for [`ExplicitSim::kick_drift`], the
/// gather, and a bond pass that runs them as it completes the elements
/// ([`ExplicitSim::scatter_bonds`]): one code, so the same bits either way.
#[derive(Clone, Copy)]
pub(super) struct ElementUpdate<'a> {
    pub(super) dt: f64,
    pub(super) h: f64,
    pub(super) damping: Damping,
    pub(super) step_map: Option<DMat3>,
    /// Whether the drift's prescribed motions are the sets' `ahead` (the next step's)
    /// rather than the current step's.
    pub(super) ahead: bool,
    pub(super) sets: &'a [SetState],
    pub(super) inv_m: &'a [f64],
    pub(super) inv_i: &'a [f64],
    pub(super) mass: &'a [f64],
    pub(super) inertia: &'a [f64],
    pub(super) mask: &'a [u8],
    pub(super) set_of: &'a [u32],
    pub(super) anchor: &'a [DVec3],
    pub(super) isa: KernelIsa,
}

/// What every element update of a step shares: the time step, the damping and the kernel's
/// instruction set.
#[derive(Clone, Copy)]
pub(super) struct Integration {
    /// The time step, s.
    pub(super) dt: f64,
    pub(super) damping: Damping,
    pub(super) isa: KernelIsa,
}

impl ExplicitSim {
    /// What every element update of the next step shares.
    pub(super) fn integration(&self) -> Integration {
        Integration {
            dt: self.clock.dt,
            damping: self.params.damping,
            isa: self.bonds.arrays.isa(),
        }
    }
}

impl<'a> ElementUpdate<'a> {
    /// The update of `props` under the prescribed motions `bounds` by `integration`, its
    /// drift to the current step's prescribed positions with no cell map. Holds slices, not
    /// the components: the hot loops then index them without a second indirection.
    pub(super) fn new(
        integration: Integration,
        props: &'a ElementProps,
        bounds: &'a Boundaries,
    ) -> Self {
        let Integration { dt, damping, isa } = integration;
        Self {
            dt,
            h: 0.5 * dt,
            damping,
            step_map: None,
            ahead: false,
            sets: &bounds.sets,
            inv_m: &props.inv_mass,
            inv_i: &props.inv_inertia,
            mass: &props.mass,
            inertia: &props.inertia,
            mask: &bounds.mask,
            set_of: &bounds.set_of,
            anchor: &bounds.anchor,
            isa,
        }
    }

    /// The same update with its drift mapped by a periodic cell's `step_map` (if any).
    pub(super) fn mapped_by(self, step_map: Option<DMat3>) -> Self {
        Self { step_map, ..self }
    }

    /// The same update with its drift to the next step's prescribed positions (the sets'
    /// `ahead`): the kick and drift a sweep carries into this step
    /// ([`super::step::Stages::carry`]).
    pub(super) fn driving_the_next_step(self) -> Self {
        Self {
            ahead: true,
            ..self
        }
    }
}

/// What [`ElementUpdate::damp_and_kick`] gives.
pub(super) struct Kicked {
    /// The damped loads.
    pub(super) ft: DVec3,
    pub(super) tt: DVec3,
    /// The step's end velocity and spin (with `kick`).
    pub(super) v: DVec3,
    pub(super) w: DVec3,
    /// The loads on the free components, for the unbalanced-force ratio.
    pub(super) fu: DVec3,
    pub(super) tu: DVec3,
    /// The work of the damping over the step, dt (f_d·v + t_d·w).
    pub(super) work: f64,
}

impl ElementUpdate<'_> {
    /// Element `e`'s damped loads from its sums `(f, t)` and mid-step velocity and spin
    /// `(v, w)`, and with `kick` the second half kick.
    #[inline(always)]
    pub(super) fn damp_and_kick(
        &self,
        e: usize,
        f: DVec3,
        t: DVec3,
        v: DVec3,
        w: DVec3,
        kick: bool,
    ) -> Kicked {
        let m = self.mask[e];
        // Damping on free components, with the mid-step velocity.
        let (mut fd, mut td) = match self.damping {
            Damping::None => (DVec3::ZERO, DVec3::ZERO),
            Damping::Local { alpha } => (-alpha * f.abs() * sign(v), -alpha * t.abs() * sign(w)),
            Damping::Viscous { coefficient } => (
                -coefficient * self.mass[e] * v,
                -coefficient * self.inertia[e] * w,
            ),
            Damping::Combined { alpha, coefficient } => (
                -alpha * f.abs() * sign(v) - coefficient * self.mass[e] * v,
                -alpha * t.abs() * sign(w) - coefficient * self.inertia[e] * w,
            ),
        };
        if m != 0 {
            for d in 0..3 {
                if m & (1 << d) != 0 {
                    fd[d] = 0.0;
                }
                if m & (8 << d) != 0 {
                    td[d] = 0.0;
                }
            }
        }
        let ft = f + fd;
        let tt = t + td;
        let mut out = Kicked {
            ft,
            tt,
            v,
            w,
            fu: f,
            tu: t,
            work: 0.0,
        };
        if kick {
            let h = self.h;
            out.v = v + ft * (h * self.inv_m[e]);
            out.w = w + tt * (h * self.inv_i[e]);
            if m != 0 {
                let s = &self.sets[self.set_of[e] as usize];
                for d in 0..3 {
                    if m & (1 << d) != 0 {
                        out.v[d] = s.now[1][d];
                        out.fu[d] = 0.0;
                    }
                    if m & (8 << d) != 0 {
                        out.w[d] = s.now[1][3 + d];
                        out.tu[d] = 0.0;
                    }
                }
            }
            out.work = self.dt * (fd.dot(out.v) + td.dot(out.w));
        }
        out
    }

    /// Element `e`'s mid-step velocity and spin from `(v, w)` and its loads `(f, t)`, and its
    /// new position in `pose` (the orientation follows in [`ElementUpdate::rotate`]).
    #[inline(always)]
    pub(super) fn kick_drift(
        &self,
        e: usize,
        pose: &mut ElementPose,
        v: DVec3,
        w: DVec3,
        f: DVec3,
        t: DVec3,
    ) -> (DVec3, DVec3) {
        let (dt, h) = (self.dt, self.h);
        let m = self.mask[e];
        let mut v = v + f * (h * self.inv_m[e]);
        let mut w = w + t * (h * self.inv_i[e]);
        let mut x = pose.position + v * dt;
        if let Some(g) = self.step_map {
            x = g * x;
        }
        if m != 0 {
            let s = &self.sets[self.set_of[e] as usize];
            let (u, rate) = if self.ahead {
                (&s.ahead[0], &s.ahead[1])
            } else {
                (&s.now[0], &s.half_rate)
            };
            for d in 0..3 {
                if m & (1 << d) != 0 {
                    let target = self.anchor[e][d] + u[d];
                    v[d] = (target - pose.position[d]) / dt;
                    x[d] = target;
                }
                if m & (8 << d) != 0 {
                    w[d] = rate[3 + d];
                }
            }
        }
        pose.position = x;
        (v, w)
    }

    /// The orientations of a chunk by its new spins, in lanes (the chunk is in cache).
    #[inline(always)]
    pub(super) fn rotate(&self, poses: &mut [ElementPose], spins: &[DVec3]) {
        self.isa.rotate_poses(poses, spins, self.dt);
    }
}

#[inline(always)]
pub(super) fn sign(v: DVec3) -> DVec3 {
    let s = |x: f64| {
        if x > 0.0 {
            1.0
        } else if x < 0.0 {
            -1.0
        } else {
            0.0
        }
    };
    DVec3::new(s(v.x), s(v.y), s(v.z))
}
