//! How long a run will take, estimated from the resolved config before anything is computed,
//! for `dem check`: the solver work the experiment asks for (static tests, coolings, explicit
//! steps, packings, each at its sample's size) times what each costs on 2 cores of the
//! machines in docs/performance.md.
//!
//! The costs, per sample of n elements:
//! - a static tensile test (CG with multigrid): 6.5·10⁻⁵ s · n · max(1, n/10⁵)^0.6 — 0.66 s at
//!   10k elements, 6.2 s at 100k, 251 s at 1M (the growth beyond 100k is the memory traffic);
//!   a sweep of many small tests shares out the cores better, and this estimate is then high
//!   by about two (the reproduction's 1920 tests of 5000 elements: 4.5 min, estimated 10);
//!   a periodic cell's homogenised stiffness, six load cases on one set-up, about as long
//!   (the reproduction's periodic calibration and validation, 1920 + 64 cells of 2000
//!   elements: 4.9 min);
//! - a sequentially linear cooling or test to failure at event window w:
//!   34 s · (n/13,000)^1.75 · (0.01/w) — the events grow with n and as the window narrows,
//!   and each is a solve of size n (the reproduction's Fig. 7 stage: 16 coolings of 13,000
//!   elements at w = 0.01 in 9.6 min; four 50,000-element cells in 24.7 min);
//! - an explicit step: 50 ns per bond update (n·cn/2 bonds; one and two threads are alike at
//!   100k elements);
//! - packing and bonding: 2·10⁻⁵ s · n.
//!
//! It is an order of magnitude, to tell a run of seconds from one of hours before it starts;
//! a cooling's cost depends on how much it cracks, which only the run knows.

use std::fmt;

use serde::Serialize;

const STATIC_SECONDS_PER_ELEMENT: f64 = 6.5e-5;
const STATIC_LINEAR_UP_TO: f64 = 1e5;
const STATIC_GROWTH_EXPONENT: f64 = 0.6;
/// A periodic cell's six load cases against one tensile test.
const PERIODIC_STIFFNESS_IN_TESTS: f64 = 1.0;
const SEQUENTIAL_REFERENCE_SECONDS: f64 = 34.0;
const SEQUENTIAL_REFERENCE_ELEMENTS: f64 = 13000.0;
const SEQUENTIAL_GROWTH_EXPONENT: f64 = 1.75;
const SEQUENTIAL_REFERENCE_WINDOW: f64 = 0.01;
const SECONDS_PER_BOND_UPDATE: f64 = 50e-9;
const PACKING_SECONDS_PER_ELEMENT: f64 = 2e-5;

/// The solver work of a run, added up as it is counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct RunTime {
    /// Estimated wall time on 2 cores, s.
    pub seconds: f64,
}

impl RunTime {
    /// `count` static tensile tests of `elements` elements.
    pub fn static_tests(mut self, count: f64, elements: f64) -> Self {
        let growth = (elements / STATIC_LINEAR_UP_TO)
            .max(1.0)
            .powf(STATIC_GROWTH_EXPONENT);
        self.seconds += count * STATIC_SECONDS_PER_ELEMENT * elements * growth;
        self
    }

    /// `count` homogenised stiffnesses of periodic cells of `elements` elements.
    pub fn periodic_stiffnesses(self, count: f64, elements: f64) -> Self {
        self.static_tests(count * PERIODIC_STIFFNESS_IN_TESTS, elements)
    }

    /// `count` sequentially linear coolings (or tests to failure) of `elements` elements at
    /// the relative event window `window`.
    pub fn sequential_runs(mut self, count: f64, elements: f64, window: f64) -> Self {
        self.seconds += count
            * SEQUENTIAL_REFERENCE_SECONDS
            * (elements / SEQUENTIAL_REFERENCE_ELEMENTS).powf(SEQUENTIAL_GROWTH_EXPONENT)
            * (SEQUENTIAL_REFERENCE_WINDOW / window);
        self
    }

    /// `count` explicit runs of `steps` steps on `elements` elements bonded to `cn`.
    pub fn explicit_runs(mut self, count: f64, steps: f64, elements: f64, cn: f64) -> Self {
        self.seconds += count * steps * elements * cn / 2.0 * SECONDS_PER_BOND_UPDATE;
        self
    }

    /// `count` samples of `elements` elements packed and bonded.
    pub fn packings(mut self, count: f64, elements: f64) -> Self {
        self.seconds += count * PACKING_SECONDS_PER_ELEMENT * elements;
        self
    }
}

impl fmt::Display for RunTime {
    /// One significant figure in the unit that suits it: `about 3 s`, `about 20 min`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = self.seconds;
        let (value, unit) = if s < 90.0 {
            (s, "s")
        } else if s < 5400.0 {
            (s / 60.0, "min")
        } else {
            (s / 3600.0, "h")
        };
        let rounded = if value < 1.0 {
            format!("{value:.1}")
        } else {
            let magnitude = 10f64.powi(value.log10().floor() as i32);
            format!("{:.0}", (value / magnitude).round() * magnitude)
        };
        write!(f, "about {rounded} {unit}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_costs_meet_the_measurements_they_are_taken_from() {
        let close = |a: f64, b: f64| (a / b - 1.0).abs() < 0.1;
        let t = |n| RunTime::default().static_tests(1.0, n).seconds;
        assert!(close(t(1e4), 0.66) && close(t(1e5), 6.19) && close(t(1e6), 251.0));
        let seq = |n, w| RunTime::default().sequential_runs(1.0, n, w).seconds;
        // Fig. 7: 12 coolings at w = 0.01 and 4 at half of it, 9.6 min in all.
        let fig7 = 12.0 * seq(13000.0, 0.01) + 4.0 * seq(13000.0, 0.005);
        assert!((fig7 / 60.0 / 9.6 - 1.0).abs() < 0.25, "{fig7} s");
        // The periodic calibration and validation, 1984 cells of 2000 elements: 4.9 min.
        let cells = RunTime::default()
            .periodic_stiffnesses(1984.0, 2000.0)
            .seconds
            / 60.0;
        assert!((cells / 4.9 - 1.0).abs() < 0.25, "{cells} min");
        // Four 50,000-element cells, 24.7 min.
        let cells = 4.0 * seq(50000.0, 0.01) / 60.0;
        assert!((cells / 24.7 - 1.0).abs() < 0.1, "{cells} min");
    }

    #[test]
    fn it_reads_in_the_unit_that_suits_it() {
        let at = |seconds| RunTime { seconds }.to_string();
        assert_eq!(at(0.04), "about 0.0 s");
        assert_eq!(at(3.2), "about 3 s");
        assert_eq!(at(47.0), "about 50 s");
        assert_eq!(at(1200.0), "about 20 min");
        assert_eq!(at(4.0 * 3600.0), "about 4 h");
    }
}
