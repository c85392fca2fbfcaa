//! What a run will hold in memory at its largest, estimated from the resolved config before
//! anything is computed, so that a run that cannot fit is refused with the estimate and the
//! limit instead of aborting part way ("memory allocation of … bytes failed").
//!
//! The estimate is the largest sample of the run times what an element costs in the solver
//! that holds the most, plus the inclusions placed in it:
//! - a static tensile test (every kind that measures E ends with one; the sequentially linear
//!   cooling solves the same system): 9 kB per element — `dem bench` peaks at 2.70 GB
//!   resident at 300k elements and 8.88 GB at 1M on 2 threads, in its multigrid set-up
//!   (docs/performance.md);
//! - packing and bonding alone (`kind = "sample"`): 4 kB per element — a 100k-element
//!   explicit run, packing included, peaks at 405 MB;
//! - 200 B per inclusion (its centre, radius and the placement's lists);
//! - 100 MB for the program itself.
//!
//! It is an order of magnitude, not a promise: it is there to refuse the impossible (10⁹
//! elements, a 1 µm inclusion in a millimetre sample), and a limit (`--max-memory-gb`) can
//! be raised when it errs.

use std::path::Path;

use serde::Serialize;

use crate::ExpError;
use crate::config::SampleConfig;
use crate::run::MemoryLimit;

const STATIC_TEST_BYTES_PER_ELEMENT: f64 = 9e3;
const PACKING_BYTES_PER_ELEMENT: f64 = 4e3;
const BYTES_PER_INCLUSION: f64 = 200.0;
const PROGRAM_BYTES: f64 = 100e6;
/// A sample CSV line is at least this long (`id,x,y,z,r,phase` in full precision is about
/// 100 bytes): an imported sample's element count from its file's size, at most.
const MIN_CSV_BYTES_PER_ELEMENT: f64 = 40.0;
/// The packings' solid fraction, for a sample's volume from its elements'.
const PACKING_FRACTION: f64 = 0.6;

/// The estimate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Footprint {
    /// Elements of the largest sample.
    pub elements: f64,
    /// Inclusions placed in it.
    pub inclusions: f64,
    /// Peak resident memory, bytes.
    pub bytes: f64,
}

/// What runs on the largest sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Solver {
    /// A static tensile test (or the sequentially linear cooling).
    StaticTest,
    /// Packing and bonding only.
    PackingOnly,
}

impl Footprint {
    /// The footprint of `sample` (its CSV files, if imported, relative to `base`) with
    /// `inclusion_fraction` of its volume in inclusions of `inclusion_diameter_um`, under
    /// `solver`; `extra_elements` is another sample of the run (a strength specimen) if
    /// larger.
    pub fn of(
        sample: &SampleConfig,
        base: &Path,
        inclusion: Option<(f64, f64)>,
        extra_elements: usize,
        solver: Solver,
    ) -> Self {
        let elements = match &sample.elements_csv {
            Some(csv) => std::fs::metadata(base.join(csv))
                .map(|m| m.len() as f64 / MIN_CSV_BYTES_PER_ELEMENT)
                .unwrap_or(0.0),
            None => sample.elements as f64,
        }
        .max(extra_elements as f64);
        let r = sample.element_radius_mm * 1e-3;
        let volume = elements * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) / PACKING_FRACTION;
        let inclusions = inclusion.map_or(0.0, |(fraction, diameter_um)| {
            let d = diameter_um * 1e-6;
            fraction * volume / (std::f64::consts::PI / 6.0 * d.powi(3))
        });
        let per_element = match solver {
            Solver::StaticTest => STATIC_TEST_BYTES_PER_ELEMENT,
            Solver::PackingOnly => PACKING_BYTES_PER_ELEMENT,
        };
        Self {
            elements,
            inclusions,
            bytes: PROGRAM_BYTES + elements * per_element + inclusions * BYTES_PER_INCLUSION,
        }
    }
}

impl Footprint {
    /// Refuses the run of `experiment` if the footprint is over `limit`.
    pub fn check(&self, limit: MemoryLimit, experiment: &Path) -> Result<(), ExpError> {
        match limit.bytes() {
            Some(limit) if self.bytes > limit => Err(ExpError::TooLarge {
                experiment: experiment.to_path_buf(),
                footprint: *self,
                limit_bytes: limit,
            }),
            _ => Ok(()),
        }
    }
}

/// The memory this machine has free now, bytes (`MemAvailable` of `/proc/meminfo`); `None`
/// where it cannot be read.
pub fn available_memory() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}
