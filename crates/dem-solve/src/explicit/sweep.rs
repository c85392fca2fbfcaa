//! The sweep: inside a run, the serial bond pass also finishes each element once the pass is
//! past its last bond — the gather's damping and second half kick, then the next step's kick
//! and drift — while its data are in cache, into a double buffer that replaces the state
//! only if the step completes without a bond over its strength or a non-finite load.

use dem_beam::ElementPose;
use glam::DVec3;

use super::params::Damping;
use super::state::Partial;
use super::update::ElementUpdate;
use super::{ELEMENT_CHUNK, ExplicitSim};

impl ExplicitSim {
    /// The next step's prescribed motions, as its `step_once` will evaluate them, for a
    /// kick and drift carried into this step ([`Stages::carry`]).
    pub(super) fn look_ahead(&mut self) {
        let (t_next, dt) = (self.clock.time + self.clock.dt, self.clock.dt);
        for s in &mut self.bounds.sets {
            let u = s.boundary.motion.eval(t_next - s.t0)[0];
            s.ahead = [u, std::array::from_fn(|d| (u[d] - s.now[0][d]) / dt)];
        }
    }
}

/// Elements a sweeping bond pass updates at a time ([`ExplicitSim::scatter_bonds`]): enough
/// for the rotations' lanes, few enough to stay in cache.
pub(super) const SETTLE_BATCH: usize = 64;

/// The update of the elements a sweeping bond pass has completed: the gather's damping and
/// second half kick, then the next step's kick and drift, into the `_next` arrays.
pub(super) struct Settle<'a> {
    pub(super) update: ElementUpdate<'a>,
    pub(super) vel: &'a [DVec3],
    pub(super) spin: &'a [DVec3],
    pub(super) poses_next: &'a mut [ElementPose],
    pub(super) vel_next: &'a mut [DVec3],
    pub(super) spin_next: &'a mut [DVec3],
    pub(super) partials: &'a mut [Partial],
    /// The element at index 0 of the `_next` arrays, the loads and the chunk sums (a
    /// multiple of [`ELEMENT_CHUNK`]; 0 but in a split pass, [`super::split`]).
    pub(super) base: usize,
    /// The elements below this are updated.
    pub(super) done: usize,
    /// Whether the update is still wanted (no bond over its strength, no non-finite load).
    pub(super) ok: bool,
}

impl Settle<'_> {
    /// Updates the elements from `done` to `upto` from their complete bond sums (`force` and
    /// `torque` from element `base` on).
    pub(super) fn advance_to(
        &mut self,
        upto: usize,
        poses: &[ElementPose],
        force: &[DVec3],
        torque: &[DVec3],
    ) {
        if !self.ok {
            return;
        }
        let (a, damped, base) = (self.done, self.update.damping != Damping::None, self.base);
        for e in a..upto {
            let k = e - base;
            let (f, t) = (force[k], torque[k]);
            if !(f.is_finite() && t.is_finite()) {
                self.ok = false;
                return;
            }
            let out = self
                .update
                .damp_and_kick(e, f, t, self.vel[e], self.spin[e], true);
            let mut pose = poses[e];
            (self.vel_next[k], self.spin_next[k]) = self
                .update
                .kick_drift(e, &mut pose, out.v, out.w, out.ft, out.tt);
            self.poses_next[k] = pose;
            if damped {
                // In the gather's chunks, so that the sums are the same.
                self.partials[k / ELEMENT_CHUNK].dissipated -= out.work;
            }
        }
        self.update.rotate(
            &mut self.poses_next[a - base..upto - base],
            &self.spin_next[a - base..upto - base],
        );
        self.done = upto;
    }
}
