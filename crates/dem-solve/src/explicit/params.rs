//! The parameters of an explicit simulation and of its scenes: time step, damping, failure,
//! contacts, temperature schedules, prescribed motions and the equilibrium test. Each field
//! says its unit and default.

use dem_beam::FailureCriterion;

use crate::SolveError;

use super::{DEFAULT_LOCAL_DAMPING, DEFAULT_PACKING_FRACTION, DEFAULT_TIME_STEP_SAFETY};

/// How the time step is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TimeStep {
    /// `safety · 2/ω_max` with ω_max from [`super::critical_time_step`].
    Auto {
        /// Fraction of the stability limit, in (0, 1).
        safety: f64,
    },
    /// A user time step, s (not checked against the stability limit).
    Fixed(f64),
}

impl Default for TimeStep {
    fn default() -> Self {
        TimeStep::Auto {
            safety: DEFAULT_TIME_STEP_SAFETY,
        }
    }
}

/// Damping for quasi-static runs (applied to free DOFs only, translations and rotations).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Damping {
    /// No damping: the energy is conserved.
    None,
    /// Cundall's local non-viscous damping, F_d,k = −α |F_k| sign(v_k) per component.
    Local {
        /// α in [0, 1).
        alpha: f64,
    },
    /// Mass-proportional viscous damping, F_d = −c m v and T_d = −c I ω.
    Viscous {
        /// c, 1/s.
        coefficient: f64,
    },
    /// Both: local damping, plus a weak viscous part that also stops what local damping
    /// cannot (fragments flying or spinning free, on which no force acts).
    Combined {
        /// Local α.
        alpha: f64,
        /// Viscous c, 1/s.
        coefficient: f64,
    },
}

impl Default for Damping {
    fn default() -> Self {
        Damping::Local {
            alpha: DEFAULT_LOCAL_DAMPING,
        }
    }
}

/// Whether bonds can break.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Failure {
    /// No failure test ("numerically frozen" sample).
    Frozen,
    /// Brittle failure: a bond whose [`dem_beam::BeamBond::failure_ratio`] exceeds 1 is removed.
    Brittle {
        /// Which stress is compared with the strength.
        criterion: FailureCriterion,
        /// At most this many bonds per step (those with the largest ratios); `None`: all.
        max_per_step: Option<usize>,
    },
}

impl Default for Failure {
    fn default() -> Self {
        Failure::Brittle {
            criterion: FailureCriterion::MaxNormalStress,
            max_per_step: None,
        }
    }
}

/// Post-failure contact settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactParams {
    /// Multiplies the default contact stiffness (see the module documentation).
    pub stiffness_scale: f64,
    /// Search margin as a fraction of the smallest radius: pairs closer than
    /// R_i + R_j + margin are listed, and the list is rebuilt once an element has moved
    /// half the margin.
    pub margin: f64,
}

impl Default for ContactParams {
    fn default() -> Self {
        Self {
            stiffness_scale: 1.0,
            margin: 0.2,
        }
    }
}

/// How an explicit simulation spreads its bond pass over threads. Every choice gives the same
/// bits (tested); they differ in speed only.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Par {
    /// The bond pass on the calling thread: each bond's loads added straight into its
    /// elements' sums, and inside a run, in a box without contacts, each element finished as
    /// soon as its sums are complete.
    Seq,
    /// The same pass split over the current rayon pool's threads: contiguous ranges of
    /// bonds (a few per thread, handed out by work stealing), each adding into its own window
    /// of elements and finishing them there, the few loads on an earlier window's elements
    /// added after the join. On a one-thread pool, or with fewer than two chunks of bonds,
    /// [`Par::Seq`].
    Rayon,
    /// [`Par::Rayon`].
    #[default]
    Auto,
}

/// Solver settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExplicitParams {
    /// Time step choice.
    pub time_step: TimeStep,
    /// Mass (and inertia) scaling factor s ≥ 1 for quasi-static runs; 1 for dynamics.
    pub mass_scaling: f64,
    /// Damping.
    pub damping: Damping,
    /// Failure.
    pub failure: Failure,
    /// Contacts after failure.
    pub contact: ContactParams,
    /// Packing fraction φ in the Love–Weber element volume V_i = 4/3 π R³ / φ.
    pub packing_fraction: f64,
    /// Steps between equilibrium and energy-growth checks.
    pub check_interval: u64,
    /// The run stops with [`crate::SolveError::Unstable`] when the mechanical energy exceeds this
    /// many times the energy supplied (initial + |external work| + |thermal work|).
    pub energy_growth_limit: f64,
    /// How the bond pass uses threads (default [`Par::Auto`]).
    pub par: Par,
}

impl ExplicitParams {
    /// Checks every field against its documented range.
    ///
    /// # Errors
    /// [`SolveError::OutOfRange`] naming the first field out of range.
    pub fn validate(&self) -> Result<(), SolveError> {
        self.time_step.validate()?;
        check(
            "ExplicitParams::mass_scaling",
            self.mass_scaling,
            "finite and > 0",
            |s| s.is_finite() && s > 0.0,
        )?;
        self.damping.validate()?;
        self.failure.validate()?;
        self.contact.validate()?;
        check(
            "ExplicitParams::packing_fraction",
            self.packing_fraction,
            "in (0, 1]",
            |p| p > 0.0 && p <= 1.0,
        )?;
        check(
            "ExplicitParams::check_interval",
            self.check_interval as f64,
            "at least 1 step",
            |k| k >= 1.0,
        )?;
        check(
            "ExplicitParams::energy_growth_limit",
            self.energy_growth_limit,
            "finite and ≥ 1",
            |g| g.is_finite() && g >= 1.0,
        )
    }
}

/// `Ok` if `ok(value)`, else the out-of-range error of `name`.
fn check(
    name: &'static str,
    value: f64,
    expected: &'static str,
    ok: impl Fn(f64) -> bool,
) -> Result<(), SolveError> {
    if ok(value) {
        Ok(())
    } else {
        Err(SolveError::OutOfRange {
            name,
            value,
            expected,
        })
    }
}

impl TimeStep {
    /// Checks the step or the safety factor against its range.
    ///
    /// # Errors
    /// [`SolveError::OutOfRange`].
    pub fn validate(&self) -> Result<(), SolveError> {
        match *self {
            TimeStep::Fixed(dt) => check("TimeStep::Fixed", dt, "finite and > 0 s", |dt| {
                dt.is_finite() && dt > 0.0
            }),
            TimeStep::Auto { safety } => {
                check("TimeStep::Auto::safety", safety, "in (0, 1)", |s| {
                    s > 0.0 && s < 1.0
                })
            }
        }
    }
}

impl Damping {
    /// Checks the coefficients against their ranges.
    ///
    /// # Errors
    /// [`SolveError::OutOfRange`].
    pub fn validate(&self) -> Result<(), SolveError> {
        let alpha = |a: f64| {
            check("Damping::alpha", a, "in [0, 1)", |a| {
                (0.0..1.0).contains(&a)
            })
        };
        let viscous = |c: f64| {
            check("Damping::coefficient", c, "finite and ≥ 0 1/s", |c| {
                c.is_finite() && c >= 0.0
            })
        };
        match *self {
            Damping::None => Ok(()),
            Damping::Local { alpha: a } => alpha(a),
            Damping::Viscous { coefficient } => viscous(coefficient),
            Damping::Combined {
                alpha: a,
                coefficient,
            } => alpha(a).and(viscous(coefficient)),
        }
    }
}

impl Failure {
    /// Checks the cap on bonds per step.
    ///
    /// # Errors
    /// [`SolveError::OutOfRange`] for a cap of zero bonds per step.
    pub fn validate(&self) -> Result<(), SolveError> {
        match *self {
            Failure::Brittle {
                max_per_step: Some(0),
                ..
            } => Err(SolveError::OutOfRange {
                name: "Failure::Brittle::max_per_step",
                value: 0.0,
                expected: "at least 1 bond per step, or None for all",
            }),
            _ => Ok(()),
        }
    }
}

impl ContactParams {
    /// Checks the stiffness scale and the search margin.
    ///
    /// # Errors
    /// [`SolveError::OutOfRange`].
    pub fn validate(&self) -> Result<(), SolveError> {
        check(
            "ContactParams::stiffness_scale",
            self.stiffness_scale,
            "finite and > 0",
            |s| s.is_finite() && s > 0.0,
        )?;
        check(
            "ContactParams::margin",
            self.margin,
            "finite and > 0 (a fraction of the smallest radius)",
            |m| m.is_finite() && m > 0.0,
        )
    }
}

impl Default for ExplicitParams {
    fn default() -> Self {
        Self {
            time_step: TimeStep::default(),
            mass_scaling: 1.0,
            damping: Damping::default(),
            failure: Failure::default(),
            contact: ContactParams::default(),
            packing_fraction: DEFAULT_PACKING_FRACTION,
            check_interval: 50,
            energy_growth_limit: 2.0,
            par: Par::default(),
        }
    }
}

/// A uniform temperature history: linear from `start` to `end` at `rate` (K/s, magnitude),
/// then held. Temperatures in K or °C alike; the bonds see ΔT = T − `reference` (the
/// stress-free temperature).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoolingSchedule {
    /// Temperature at the time the schedule is attached.
    pub start: f64,
    /// Final temperature.
    pub end: f64,
    /// Rate of change, K/s (> 0; the sign comes from start → end).
    pub rate: f64,
    /// Stress-free reference temperature.
    pub reference: f64,
}

impl CoolingSchedule {
    /// Checks that the temperatures are finite and the rate finite and positive.
    ///
    /// # Errors
    /// [`SolveError::OutOfRange`] naming the first field out of range.
    pub fn validate(&self) -> Result<(), SolveError> {
        let finite = |name, t: f64| check(name, t, "finite", f64::is_finite);
        finite("CoolingSchedule::start", self.start)?;
        finite("CoolingSchedule::end", self.end)?;
        finite("CoolingSchedule::reference", self.reference)?;
        check(
            "CoolingSchedule::rate",
            self.rate,
            "finite and > 0 K/s",
            |r| r.is_finite() && r > 0.0,
        )
    }

    /// Temperature `elapsed` seconds after the start.
    pub fn temperature(&self, elapsed: f64) -> f64 {
        let span = self.end - self.start;
        let reached = self.rate * elapsed.max(0.0);
        if reached >= span.abs() {
            self.end
        } else {
            self.start + span.signum() * reached
        }
    }

    /// Time from start to end, s.
    pub fn duration(&self) -> f64 {
        (self.end - self.start).abs() / self.rate
    }

    /// ΔT relative to the reference, `elapsed` seconds after the start.
    pub fn delta_t(&self, elapsed: f64) -> f64 {
        self.temperature(elapsed) - self.reference
    }
}

/// A prescribed motion of the selected DOFs of a boundary set, relative to the poses at the
/// time it is attached. DOFs 0..3: translations (m), 3..6: rotations about the element centre
/// (world-frame rotation vector components, rad).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Motion {
    /// Constant velocity (m/s, rad/s).
    Velocity([f64; 6]),
    /// Displacement reaching `target` along a smooth ramp u = target·(1 − cos πτ/T)/2 over
    /// `ramp_time` T (s), then held; T = 0 applies it at once.
    Displacement {
        /// Final displacement (m, rad).
        target: [f64; 6],
        /// Ramp duration, s.
        ramp_time: f64,
    },
}

impl Motion {
    /// (u, u̇, ü) at `tau` seconds after attachment.
    pub(super) fn eval(&self, tau: f64) -> [[f64; 6]; 3] {
        match *self {
            Motion::Velocity(v) => [v.map(|x| x * tau), v, [0.0; 6]],
            Motion::Displacement { target, ramp_time } => {
                if tau >= ramp_time || ramp_time <= 0.0 {
                    [target, [0.0; 6], [0.0; 6]]
                } else {
                    let w = std::f64::consts::PI / ramp_time;
                    let (s, c) = (w * tau).sin_cos();
                    [
                        target.map(|x| x * 0.5 * (1.0 - c)),
                        target.map(|x| x * 0.5 * w * s),
                        target.map(|x| x * 0.5 * w * w * c),
                    ]
                }
            }
        }
    }
}

/// A boundary set whose selected DOFs follow a prescribed motion; the other DOFs are free.
#[derive(Clone, Debug, PartialEq)]
pub struct Boundary {
    /// Element indices.
    pub elements: Vec<u32>,
    /// Which DOFs are prescribed (translations x, y, z, rotations x, y, z).
    pub dofs: [bool; 6],
    /// Their motion.
    pub motion: Motion,
}

impl Boundary {
    /// All six DOFs held fixed.
    pub fn fixed(elements: Vec<u32>) -> Self {
        Self {
            elements,
            dofs: [true; 6],
            motion: Motion::Velocity([0.0; 6]),
        }
    }
}

/// When a run has reached equilibrium.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Equilibrium {
    /// Kinetic energy over the largest elastic energy seen in the run.
    pub kinetic_ratio: f64,
    /// Unbalanced force over internal force (see [`crate::RunReport::force_ratio`]).
    pub force_ratio: f64,
    /// Steps after which the run gives up with [`crate::SolveError::NoEquilibrium`].
    pub max_steps: u64,
}

impl Default for Equilibrium {
    fn default() -> Self {
        Self {
            kinetic_ratio: 1e-10,
            force_ratio: 1e-6,
            max_steps: 1_000_000,
        }
    }
}
