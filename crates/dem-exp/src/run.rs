//! What every experiment run shares: the output folder, resume and shard settings, progress.

use std::path::PathBuf;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::ExpError;
use crate::store::{CaseStore, Shard};

/// How to run an experiment.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Output folder.
    pub out: PathBuf,
    /// Skip cases already finished in `out`.
    pub resume: bool,
    /// The slice of the sweep to run.
    pub shard: Shard,
    /// No progress bars.
    pub quiet: bool,
    /// Quick mode: smaller samples and sweeps, same pipeline (tests and `--quick`).
    pub quick: bool,
    /// Whether cases not in `out` may be computed (a merge may only finish what its
    /// shards computed, unless told to fill the gaps).
    pub missing: Missing,
    /// The most memory the run may need ([`crate::footprint`]): a run estimated above it is
    /// refused before anything is computed.
    pub memory_limit: MemoryLimit,
}

/// The memory a run may use.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum MemoryLimit {
    /// What the machine has free when the run starts (no limit where that cannot be read).
    #[default]
    Available,
    /// This many bytes (`--max-memory-gb`).
    Bytes(f64),
}

impl MemoryLimit {
    /// The limit in bytes; `None` for no limit.
    pub fn bytes(self) -> Option<f64> {
        match self {
            MemoryLimit::Available => crate::footprint::available_memory(),
            MemoryLimit::Bytes(b) => Some(b),
        }
    }
}

/// What a run does with the cases it owns that are not in its output folder.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Missing {
    /// Computes them.
    #[default]
    Compute,
    /// Refuses, before computing anything, with [`ExpError::MissingCases`].
    Refuse,
}

impl RunOptions {
    /// Defaults for a run into `out`.
    pub fn new(out: impl Into<PathBuf>) -> Self {
        Self {
            out: out.into(),
            resume: false,
            shard: Shard::ALL,
            quiet: true,
            quick: false,
            missing: Missing::Compute,
            memory_limit: MemoryLimit::Available,
        }
    }

    /// Checks that the cases `ids` (those to be computed) may be computed here.
    pub fn may_compute(&self, ids: &[String]) -> Result<(), ExpError> {
        if self.missing == Missing::Refuse && !ids.is_empty() {
            return Err(ExpError::MissingCases {
                folder: self.out.clone(),
                count: ids.len(),
                examples: ids.iter().take(3).cloned().collect(),
            });
        }
        Ok(())
    }

    /// A progress bar with an ETA, hidden in quiet mode.
    pub fn progress(&self, len: usize, what: &str) -> ProgressBar {
        if self.quiet {
            return ProgressBar::hidden();
        }
        let bar = ProgressBar::new(len as u64);
        bar.set_style(
            ProgressStyle::with_template(
                "{msg:>14} [{bar:40}] {pos}/{len} {elapsed_precise} eta {eta}",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        bar.set_message(what.to_string());
        bar
    }
}

/// Wall time of one stage.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub struct StageTime {
    /// Stage name.
    pub stage: String,
    /// Seconds.
    pub wall_s: f64,
}

/// Runs the cases this shard owns (skipping finished ones on resume), each saved
/// atomically as it finishes, and returns every case result present in the store, in case
/// order, plus whether all cases are present.
pub fn run_cases<C, R>(
    options: &RunOptions,
    cases: &[C],
    id: impl Fn(&C) -> String + Sync,
    work: impl Fn(&C) -> Result<R, ExpError> + Sync,
    what: &str,
) -> Result<(Vec<Option<R>>, bool), ExpError>
where
    C: Sync,
    R: Serialize + DeserializeOwned + Send,
{
    let store = CaseStore::new(&options.out);
    let todo: Vec<usize> = (0..cases.len())
        .filter(|&k| options.shard.owns(k))
        .filter(|&k| !(options.resume && store.load::<R>(&id(&cases[k])).is_some()))
        .collect();
    options.may_compute(&todo.iter().map(|&k| id(&cases[k])).collect::<Vec<_>>())?;
    tracing::info!(what, cases = cases.len(), to_run = todo.len(), shard = %options.shard, "sweep");
    let bar = options.progress(todo.len(), what);
    // One case per task: cases are few and long, so rayon must not batch them.
    todo.par_iter()
        .with_max_len(1)
        .try_for_each(|&k| -> Result<(), ExpError> {
            let result = work(&cases[k])?;
            store.save(&id(&cases[k]), &result)?;
            bar.inc(1);
            Ok(())
        })?;
    bar.finish_and_clear();
    let results: Vec<Option<R>> = cases.iter().map(|c| store.load(&id(c))).collect();
    let complete = results.iter().all(Option::is_some);
    Ok((results, complete))
}

/// A stopwatch for stage times.
pub struct Stopwatch(Instant);

impl Stopwatch {
    /// Starts now.
    pub fn start() -> Self {
        Self(Instant::now())
    }
    /// A stage time since start.
    pub fn stage(&self, stage: &str) -> StageTime {
        StageTime {
            stage: stage.to_string(),
            wall_s: self.0.elapsed().as_secs_f64(),
        }
    }
}

/// Mean and sample standard deviation (n − 1; 0 for a single value) of `values`.
pub fn mean_and_std(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = if values.len() > 1 {
        values.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (mean, var.sqrt())
}
