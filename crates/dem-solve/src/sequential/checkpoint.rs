//! A sequentially linear cooling between two events as checkpoint bytes, and back: the
//! state of [`super::Breaking`], the warm start and the hierarchies built, and what the
//! loop that runs it keeps beside them (a periodic cell's macro strain).

use super::*;
use crate::explicit::checkpoint::{Reader, Writer};

impl Breaking {
    /// The cooling between two events as checkpoint bytes: `hash` (of the parameters it
    /// must be restored under), this state, the warm start `u`, whether the last event
    /// broke bonds, the hierarchies built, then what `more` writes.
    pub(crate) fn checkpoint(
        &self,
        hash: u64,
        u: &[f64],
        after_break: bool,
        rebuilds: usize,
        more: impl FnOnce(&mut Writer),
    ) -> Vec<u8> {
        let mut w = Writer::default();
        w.u64(hash);
        w.bools(&self.active);
        w.len(self.broken.len());
        for b in &self.broken {
            w.u64(b.bond as u64);
            w.f64(b.delta_t);
            w.u64(b.event as u64);
        }
        w.f64(self.lambda);
        for n in [
            self.solves,
            self.iterations,
            self.cascade_solves,
            self.loose_cascade_solves,
            rebuilds,
        ] {
            w.u64(n as u64);
        }
        w.bool(after_break);
        w.f64s(u);
        more(&mut w);
        crate::explicit::checkpoint::frame(&w.buf)
    }

    /// Goes on from checkpoint bytes ([`Breaking::checkpoint`] with the same `hash`): fills
    /// this state and `u`, reads the rest with `more`, gives `after_break` and the
    /// hierarchies built.
    pub(crate) fn restore(
        &mut self,
        bytes: &[u8],
        hash: u64,
        u: &mut Vec<f64>,
        more: impl FnOnce(&mut Reader) -> Result<(), SolveError>,
    ) -> Result<(bool, usize), SolveError> {
        use crate::explicit::CheckpointProblem;
        let mismatch = |what| SolveError::Checkpoint(CheckpointProblem::Mismatch { what });
        let mut r = Reader::new(crate::explicit::checkpoint::unframe(bytes)?);
        if r.u64()? != hash {
            return Err(mismatch("parameters (CoolingParams)"));
        }
        r.bools_into(&mut self.active, "bond count")?;
        let n = r.len(24)?;
        self.broken.clear();
        for _ in 0..n {
            let bond = r.u64()? as usize;
            if bond >= self.active.len() {
                return Err(mismatch("bond count"));
            }
            self.broken.push(BrokenBond {
                bond,
                delta_t: r.f64()?,
                event: r.u64()? as usize,
            });
        }
        self.lambda = r.f64()?;
        let mut v = [0usize; 5];
        for x in &mut v {
            *x = r.u64()? as usize;
        }
        [
            self.solves,
            self.iterations,
            self.cascade_solves,
            self.loose_cascade_solves,
        ] = [v[0], v[1], v[2], v[3]];
        let after_break = r.bool()?;
        *u = r.f64s()?;
        more(&mut r)?;
        self.resumed_from_event = Some(self.solves);
        Ok((after_break, v[4]))
    }

    /// Whether a checkpoint is due after `state.solves` events: `every_events` since the
    /// last one (at event `last.0`) or `every_seconds` since it (at `last.1`).
    pub(crate) fn checkpoint_due(
        &self,
        c: &SequentialCheckpointing,
        last: &(usize, Instant),
    ) -> bool {
        c.every_events.is_some_and(|n| self.solves - last.0 >= n)
            || c.every_seconds
                .is_some_and(|t| last.1.elapsed().as_secs_f64() >= t)
    }
}
