//! Checkpoints of an explicit run: everything a run needs to go on, as bytes, and the
//! schedule that writes them from the run loops.
//!
//! A checkpoint is taken between two steps (never inside a fused pair of steps) and holds
//! the dynamic state of every component: poses, velocities and spins, the loads the next
//! kick uses, the alive flags and damage record, the contacts, the temperature and its
//! schedule, the clock (time step included), the energy account, the periodic cell's map
//! and stress, the prescribed motions' state, and the position of the run loop in progress.
//! What a simulation is built from (the model, densities, parameters, damping, gauge) is not
//! in it: [`ExplicitSim::restore`] takes a simulation built and set up as the one saved,
//! and refuses one whose sizes or parameters differ. Each component writes and reads its
//! own part, beside its struct.
//!
//! Layout: the magic `DEMCKPT\0`, a version (u32), the payload's length (u64), the payload,
//! and the FNV-1a 64 of the payload (u64), all little-endian: a truncated or corrupted
//! checkpoint is refused ([`CheckpointProblem`]).

use std::time::Instant;

use glam::{DMat3, DQuat, DVec3};

use super::ExplicitSim;
use crate::SolveError;

/// The checkpoint version this code writes and reads.
pub const CHECKPOINT_VERSION: u32 = 3;
const MAGIC: &[u8; 8] = b"DEMCKPT\0";

/// Why bytes are not a checkpoint this simulation can go on from.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CheckpointProblem {
    /// Not a checkpoint at all.
    #[error("not a dem checkpoint (no DEMCKPT header)")]
    NotACheckpoint,
    /// A checkpoint of another version.
    #[error("checkpoint version {found}, this code reads version {supported}")]
    Version {
        /// The file's.
        found: u32,
        /// This code's.
        supported: u32,
    },
    /// Shorter than it says, or cut inside a field.
    #[error("checkpoint truncated: {needed} bytes needed, {found} present")]
    Truncated {
        /// Bytes the layout needs.
        needed: u64,
        /// Bytes there are.
        found: u64,
    },
    /// The payload is not what was written.
    #[error("checkpoint corrupted: its checksum does not match")]
    Checksum,
    /// The sink could not take a checkpoint (it keeps the reason).
    #[error("the checkpoint could not be written")]
    NotWritten,
    /// Asked for inside a fused pair of steps, where the state is half a step ahead.
    #[error("a checkpoint cannot be taken between two fused steps")]
    BetweenFusedSteps,
    /// Of another simulation: another size, other parameters or another set-up.
    #[error("checkpoint of another simulation: its {what} differs")]
    Mismatch {
        /// What differs.
        what: &'static str,
    },
}

fn problem(p: CheckpointProblem) -> SolveError {
    SolveError::Checkpoint(p)
}

/// FNV-1a, 64 bits.
fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// A checkpoint's bytes around `payload`: magic, version, length, payload, checksum.
pub(crate) fn frame(payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(payload.len() + 28);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&CHECKPOINT_VERSION.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(payload);
    out.extend_from_slice(&fnv1a64(payload).to_le_bytes());
    out
}

/// The payload of a checkpoint's bytes, checked: magic, version, length and checksum.
pub(crate) fn unframe(checkpoint: &[u8]) -> Result<&[u8], SolveError> {
    if checkpoint.len() < 8 || &checkpoint[..8] != MAGIC {
        return Err(problem(CheckpointProblem::NotACheckpoint));
    }
    let mut r = Reader {
        bytes: checkpoint,
        at: 8,
    };
    let version = r.u32()?;
    if version != CHECKPOINT_VERSION {
        return Err(problem(CheckpointProblem::Version {
            found: version,
            supported: CHECKPOINT_VERSION,
        }));
    }
    let n = r.u64()?;
    let needed = 20u64.saturating_add(n).saturating_add(8);
    if (checkpoint.len() as u64) < needed {
        return Err(problem(CheckpointProblem::Truncated {
            needed,
            found: checkpoint.len() as u64,
        }));
    }
    let payload = &checkpoint[20..20 + n as usize];
    let sum = u64::from_le_bytes(
        checkpoint[20 + n as usize..28 + n as usize]
            .try_into()
            .expect("8 bytes"),
    );
    if fnv1a64(payload) != sum || checkpoint.len() as u64 != needed {
        return Err(problem(CheckpointProblem::Checksum));
    }
    Ok(payload)
}

/// The FNV-1a 64 of a value's `Debug` text: what a checkpoint keeps of the parameters it
/// must be restored under.
pub(crate) fn debug_hash(value: &impl std::fmt::Debug) -> u64 {
    fnv1a64(format!("{value:?}").as_bytes())
}

/// Little-endian writer of a checkpoint's payload.
#[derive(Default)]
pub(crate) struct Writer {
    pub(crate) buf: Vec<u8>,
}

impl Writer {
    pub(crate) fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    pub(crate) fn bool(&mut self, v: bool) {
        self.u8(u8::from(v));
    }
    pub(crate) fn u32(&mut self, v: u32) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub(crate) fn u64(&mut self, v: u64) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub(crate) fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    pub(crate) fn vec3(&mut self, v: DVec3) {
        self.f64(v.x);
        self.f64(v.y);
        self.f64(v.z);
    }
    pub(crate) fn quat(&mut self, q: DQuat) {
        for c in q.to_array() {
            self.f64(c);
        }
    }
    pub(crate) fn mat3(&mut self, m: DMat3) {
        for c in m.to_cols_array() {
            self.f64(c);
        }
    }
    pub(crate) fn len(&mut self, n: usize) {
        self.u64(n as u64);
    }
    pub(crate) fn f64s(&mut self, v: &[f64]) {
        self.len(v.len());
        self.buf.reserve(8 * v.len());
        v.iter().for_each(|&x| self.f64(x));
    }
    pub(crate) fn vec3s(&mut self, v: &[DVec3]) {
        self.len(v.len());
        self.buf.reserve(24 * v.len());
        v.iter().for_each(|&x| self.vec3(x));
    }
    pub(crate) fn u32s(&mut self, v: &[u32]) {
        self.len(v.len());
        v.iter().for_each(|&x| self.u32(x));
    }
    pub(crate) fn bools(&mut self, v: &[bool]) {
        self.len(v.len());
        self.buf.extend(v.iter().map(|&b| u8::from(b)));
    }
    pub(crate) fn opt_f64(&mut self, v: Option<f64>) {
        self.bool(v.is_some());
        self.f64(v.unwrap_or(0.0));
    }
}

/// Reader of a checkpoint's payload: every read is checked against its end.
pub(crate) struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    /// A reader of `bytes` from their start.
    pub(crate) fn new(bytes: &'a [u8]) -> Self {
        Self { bytes, at: 0 }
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], SolveError> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len());
        let Some(end) = end else {
            return Err(problem(CheckpointProblem::Truncated {
                needed: (self.at as u64).saturating_add(n as u64),
                found: self.bytes.len() as u64,
            }));
        };
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }
    pub(crate) fn u8(&mut self) -> Result<u8, SolveError> {
        Ok(self.take(1)?[0])
    }
    pub(crate) fn bool(&mut self) -> Result<bool, SolveError> {
        Ok(self.u8()? != 0)
    }
    pub(crate) fn u32(&mut self) -> Result<u32, SolveError> {
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().expect("4 bytes"),
        ))
    }
    pub(crate) fn u64(&mut self) -> Result<u64, SolveError> {
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }
    pub(crate) fn f64(&mut self) -> Result<f64, SolveError> {
        Ok(f64::from_bits(self.u64()?))
    }
    pub(crate) fn vec3(&mut self) -> Result<DVec3, SolveError> {
        Ok(DVec3::new(self.f64()?, self.f64()?, self.f64()?))
    }
    pub(crate) fn quat(&mut self) -> Result<DQuat, SolveError> {
        Ok(DQuat::from_array([
            self.f64()?,
            self.f64()?,
            self.f64()?,
            self.f64()?,
        ]))
    }
    pub(crate) fn mat3(&mut self) -> Result<DMat3, SolveError> {
        let mut a = [0.0; 9];
        for c in &mut a {
            *c = self.f64()?;
        }
        Ok(DMat3::from_cols_array(&a))
    }
    /// A length, checked against what the rest of the payload can hold at `item` bytes each.
    pub(crate) fn len(&mut self, item: usize) -> Result<usize, SolveError> {
        let n = self.u64()?;
        let left = (self.bytes.len() - self.at) as u64;
        if n.saturating_mul(item as u64) > left {
            return Err(problem(CheckpointProblem::Truncated {
                needed: (self.at as u64).saturating_add(n.saturating_mul(item as u64)),
                found: self.bytes.len() as u64,
            }));
        }
        Ok(n as usize)
    }
    /// A length that must be `want` (the simulation's own size of `what`).
    pub(crate) fn len_of(
        &mut self,
        item: usize,
        want: usize,
        what: &'static str,
    ) -> Result<usize, SolveError> {
        let n = self.len(item)?;
        if n != want {
            return Err(problem(CheckpointProblem::Mismatch { what }));
        }
        Ok(n)
    }
    pub(crate) fn vec3s_into(
        &mut self,
        v: &mut [DVec3],
        what: &'static str,
    ) -> Result<(), SolveError> {
        self.len_of(24, v.len(), what)?;
        for x in v {
            *x = self.vec3()?;
        }
        Ok(())
    }
    pub(crate) fn f64s(&mut self) -> Result<Vec<f64>, SolveError> {
        let n = self.len(8)?;
        (0..n).map(|_| self.f64()).collect()
    }
    pub(crate) fn vec3s(&mut self) -> Result<Vec<DVec3>, SolveError> {
        let n = self.len(24)?;
        (0..n).map(|_| self.vec3()).collect()
    }
    pub(crate) fn u32s(&mut self) -> Result<Vec<u32>, SolveError> {
        let n = self.len(4)?;
        (0..n).map(|_| self.u32()).collect()
    }
    pub(crate) fn bools_into(
        &mut self,
        v: &mut [bool],
        what: &'static str,
    ) -> Result<(), SolveError> {
        self.len_of(1, v.len(), what)?;
        for x in v {
            *x = self.bool()?;
        }
        Ok(())
    }
    pub(crate) fn opt_f64(&mut self) -> Result<Option<f64>, SolveError> {
        let some = self.bool()?;
        let v = self.f64()?;
        Ok(some.then_some(v))
    }
}

/// When a run writes checkpoints, and where they go.
pub struct Checkpointing {
    /// A checkpoint after this many steps since the last (or the run's start).
    pub every_steps: Option<u64>,
    /// A checkpoint after this much wall time since the last (or the run's start), s.
    pub every_seconds: Option<f64>,
    /// Takes each checkpoint's bytes (writes them atomically somewhere); an error stops the
    /// run.
    pub sink: CheckpointSink,
}

/// Where a run's checkpoints go: a function of their bytes.
pub type CheckpointSink = Box<dyn FnMut(&[u8]) -> Result<(), SolveError> + Send>;

impl std::fmt::Debug for Checkpointing {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Checkpointing")
            .field("every_steps", &self.every_steps)
            .field("every_seconds", &self.every_seconds)
            .finish_non_exhaustive()
    }
}

/// The checkpoint schedule inside a simulation, and the position of the run loop in progress.
#[derive(Debug, Default)]
pub(super) struct CheckpointState {
    pub(super) schedule: Option<Checkpointing>,
    /// The step and the time of the last checkpoint (or of the schedule's start).
    last: (u64, Option<Instant>),
    /// The step and broken-bond count where the outermost run loop in progress began.
    pub(super) origin: Option<(u64, usize)>,
    /// The same, restored from a checkpoint, for the next run loop to take up.
    pub(super) resumed_origin: Option<(u64, usize)>,
    /// The step where the equilibrium loop in progress began, if one is.
    pub(super) eq_origin: Option<u64>,
    /// The same, restored from a checkpoint.
    pub(super) resumed_eq: Option<u64>,
    /// Checkpoints written.
    pub(super) written: u64,
}

impl ExplicitSim {
    /// Writes a checkpoint through `checkpointing.sink` every `every_steps` steps and every
    /// `every_seconds` of wall time, whichever comes first, from the run loops
    /// ([`ExplicitSim::run_schedule`], [`ExplicitSim::run_to_equilibrium`]). Off by default;
    /// on, it changes no bit of the run.
    pub fn set_checkpointing(&mut self, checkpointing: Checkpointing) {
        self.checkpoints.last = (self.clock.step, Some(Instant::now()));
        self.checkpoints.schedule = Some(checkpointing);
    }

    /// Stops writing checkpoints.
    pub fn clear_checkpointing(&mut self) {
        self.checkpoints.schedule = None;
    }

    /// Checkpoints written so far.
    pub fn checkpoints_written(&self) -> u64 {
        self.checkpoints.written
    }

    /// The run loops' origin: the one a restored checkpoint gives, else the current step.
    pub(super) fn run_origin(&mut self) -> (u64, usize, bool) {
        if let Some(o) = self.checkpoints.origin {
            return (o.0, o.1, false);
        }
        let o = self
            .checkpoints
            .resumed_origin
            .take()
            .unwrap_or((self.clock.step, self.damage.broken.len()));
        self.checkpoints.origin = Some(o);
        (o.0, o.1, true)
    }

    /// Ends the run loop that took the origin (`owner`).
    pub(super) fn end_run(&mut self, owner: bool) {
        if owner {
            self.checkpoints.origin = None;
        }
    }

    /// Whether a checkpoint is due after the next step: that step then ends on a boundary.
    pub(super) fn checkpoint_due(&self) -> bool {
        let Some(s) = &self.checkpoints.schedule else {
            return false;
        };
        let (step, at) = self.checkpoints.last;
        s.every_steps
            .is_some_and(|n| self.clock.step + 1 - step >= n)
            || s.every_seconds
                .zip(at)
                .is_some_and(|(secs, at)| at.elapsed().as_secs_f64() >= secs)
    }

    /// Writes a checkpoint through the schedule's sink (the run loops' one checkpoint spot).
    pub(super) fn write_scheduled_checkpoint(&mut self) -> Result<(), SolveError> {
        let bytes = self.checkpoint()?;
        if let Some(s) = self.checkpoints.schedule.as_mut() {
            (s.sink)(&bytes)?;
        }
        self.checkpoints.last = (self.clock.step, Some(Instant::now()));
        self.checkpoints.written += 1;
        Ok(())
    }

    /// The simulation's dynamic state as checkpoint bytes (module documentation), taken
    /// between two steps.
    ///
    /// # Errors
    /// [`CheckpointProblem::BetweenFusedSteps`] inside a fused pair of steps (never, from
    /// outside the run loops).
    pub fn checkpoint(&mut self) -> Result<Vec<u8>, SolveError> {
        if self.clock.carried {
            return Err(problem(CheckpointProblem::BetweenFusedSteps));
        }
        self.ensure_forces();
        let mut w = Writer::default();
        w.buf
            .reserve(64 * self.state.poses.len() + 8 * self.bonds.len());
        w.buf
            .extend_from_slice(&fnv1a64(format!("{:?}", self.params).as_bytes()).to_le_bytes());
        let origin = self.checkpoints.origin;
        w.bool(origin.is_some());
        let (s0, b0) = origin.unwrap_or((0, 0));
        w.u64(s0);
        w.u64(b0 as u64);
        w.bool(self.checkpoints.eq_origin.is_some());
        w.u64(self.checkpoints.eq_origin.unwrap_or(0));
        self.state.save(&mut w);
        self.loads.save(&mut w);
        self.bonds.save(&mut w);
        self.damage.save(&mut w);
        self.contacts.save(&mut w);
        self.bounds.save(&mut w);
        self.thermal.save(&mut w);
        self.clock.save(&mut w);
        self.account.save(&mut w);
        w.bool(self.cell.is_some());
        if let Some(c) = &self.cell {
            c.save(&mut w);
        }
        w.bool(self.softening.is_some());
        if let Some(s) = &self.softening {
            s.save(&mut w);
        }
        Ok(frame(&w.buf))
    }

    /// Goes on from `checkpoint`: this simulation must be built from the same model,
    /// densities and parameters as the one that wrote it, and set up the same way (damping,
    /// failure, cell control, prescribed sets, strain gauge); the dynamic state, the
    /// temperature schedule and the position of the run loop then come from the checkpoint,
    /// and the next run loop goes on as the saved one would have, bit for bit.
    ///
    /// # Errors
    /// [`SolveError::Checkpoint`] for bytes that are not a whole checkpoint of this version,
    /// or one of another simulation.
    pub fn restore(&mut self, checkpoint: &[u8]) -> Result<(), SolveError> {
        let payload = unframe(checkpoint)?;
        let mut r = Reader::new(payload);
        if r.u64()? != debug_hash(&self.params) {
            return Err(problem(CheckpointProblem::Mismatch {
                what: "parameters (ExplicitParams, damping, failure)",
            }));
        }
        let has_origin = r.bool()?;
        let (s0, b0) = (r.u64()?, r.u64()? as usize);
        let has_eq = r.bool()?;
        let eq = r.u64()?;
        self.state.load(&mut r)?;
        self.loads.load(&mut r)?;
        self.bonds.load(&mut r)?;
        for (slot, _) in self
            .sums
            .slots
            .iter_mut()
            .zip(&self.bonds.alive)
            .filter(|(_, a)| !**a)
        {
            *slot = super::state::BondSlot::default();
        }
        self.damage.load(&mut r)?;
        self.contacts.load(&mut r)?;
        self.bounds.load(&mut r)?;
        self.thermal.load(&mut r)?;
        self.clock.load(&mut r)?;
        self.account.load(&mut r)?;
        if r.bool()? != self.cell.is_some() {
            return Err(problem(CheckpointProblem::Mismatch {
                what: "cell (box or periodic)",
            }));
        }
        if let Some(c) = self.cell.as_mut() {
            c.load(&mut r)?;
            let map = c.map;
            self.bonds.arrays.set_image_offsets(
                c.crossing
                    .iter()
                    .map(|&(b, reference)| (b as usize, map * reference)),
            );
        }
        if r.bool()? != self.softening.is_some() {
            return Err(problem(CheckpointProblem::Mismatch {
                what: "softening (fracture works)",
            }));
        }
        if let Some(s) = self.softening.as_deref_mut() {
            s.load(&mut r)?;
            for (b, &phi) in s.factor.iter().enumerate() {
                if phi != 1.0 && self.bonds.alive[b] {
                    self.bonds.arrays.soften(b, &self.bonds.beams[b], phi);
                }
            }
        }
        self.checkpoints.resumed_origin = has_origin.then_some((s0, b0));
        self.checkpoints.resumed_eq = has_eq.then_some(eq);
        self.checkpoints.origin = None;
        self.checkpoints.eq_origin = None;
        self.checkpoints.last = (self.clock.step, Some(Instant::now()));
        Ok(())
    }
}
