//! A sequentially linear cooling between two events as checkpoint bytes, and back: the
//! state of [`super::Breaking`], the warm start and the hierarchies built.

use super::*;

impl Breaking {
    /// The cooling between two events as checkpoint bytes: this state, the warm start `u`,
    /// whether the last event broke bonds, and the hierarchies built.
    pub(super) fn checkpoint(
        &self,
        params: &CoolingParams,
        u: &[f64],
        after_break: bool,
        rebuilds: usize,
    ) -> Vec<u8> {
        use crate::explicit::checkpoint::{Writer, debug_hash, frame};
        let mut w = Writer::default();
        w.u64(debug_hash(params));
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
        frame(&w.buf)
    }

    /// Goes on from checkpoint bytes ([`Breaking::checkpoint`]): fills this state and `u`,
    /// gives `after_break` and the hierarchies built.
    pub(super) fn restore(
        &mut self,
        bytes: &[u8],
        params: &CoolingParams,
        u: &mut Vec<f64>,
    ) -> Result<(bool, usize), SolveError> {
        use crate::explicit::CheckpointProblem;
        use crate::explicit::checkpoint::{Reader, debug_hash, unframe};
        let mismatch = |what| SolveError::Checkpoint(CheckpointProblem::Mismatch { what });
        let mut r = Reader::new(unframe(bytes)?);
        if r.u64()? != debug_hash(params) {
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
        self.resumed_from_event = Some(self.solves);
        Ok((after_break, v[4]))
    }
}
