//! Snapshots and logs of the runs that change a sample (`[snapshots]` and `[log]`): `.vtp`
//! series indexed by a `.pvd` (and, on request, LAMMPS dump frames and data files), written
//! while a cooling or heating runs or a tensile test to failure breaks bonds, and the
//! explicit run's log CSV.
//!
//! A [`Watch`] is the runs' observer ([`dem_solve::observe`]): the explicit loops ask it
//! before every step, the sequentially linear ones after every event, whether the state is
//! due; it writes the due ones into its folder and keeps the first write error, which the
//! run then reports. Without `[snapshots]` and `[log]` a run is given no observer at all.
//!
//! Each snapshot `k` is four files: `bonds_k.vtp` (every bond, with `alive`), `cracks_k.vtp`
//! (the broken bonds alone), `spheres_k.vtp` (the elements) and `box_k.vtp` (the container
//! or the current periodic cell), `k` with four digits; `series.pvd` indexes them as parts
//! 0–3 of each time value and is rewritten after every snapshot, so an interrupted run
//! leaves a readable series. With the `lammps` format, snapshot `k` also writes
//! `atoms_k.dump` and `bonds_k.dump` / `cracks_k.dump` (LAMMPS `dump custom` and `dump local`
//! frames of the elements, the intact and the broken bonds, for OVITO) and `sample_k.data`
//! (a LAMMPS data file of the damaged sample: reference positions, the intact bonds, one bond
//! type per bond with its `bpm/rotational` coefficients).

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

use dem_beam::FailureCriterion;
use dem_domain::{BondSelection, PvdEntry, Sample, Snapshot, VtpFormat};
use dem_solve::{BondedModel, Cadence, EventObserver, EventState, ExplicitSim, Moment};
use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::config::Source;
use crate::store::write_atomic;
use crate::{Allowed, ExpError, Problem};

/// When and what to write (`[snapshots]`). Without the section a `cooling` run writes its
/// final state and a `volume_fraction` run writes none.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SnapshotConfig {
    /// Every n time steps of an explicit run.
    #[serde(default)]
    pub every_steps: Option<u64>,
    /// Every n events of a sequentially linear run.
    #[serde(default)]
    pub every_events: Option<u64>,
    /// Whenever the temperature change |ΔT| passes a multiple of this, K (either solver).
    #[serde(default)]
    pub every_kelvin: Option<f64>,
    /// The state at the end of the run too.
    #[serde(default = "yes")]
    pub final_state: bool,
    /// The optional fields; all of them when absent. `radius`, `phase`, `element`,
    /// `broken_share`, and the bonds' `bond`, `class` and `alive`, are always written.
    #[serde(default)]
    pub fields: Option<Vec<SnapshotField>>,
    /// How the arrays are stored.
    #[serde(default)]
    pub encoding: Encoding,
    /// What the `.pvd` gives as each snapshot's time value; by default |ΔT| in a cooling,
    /// the applied strain in a tensile test.
    #[serde(default)]
    pub time_value: Option<TimeValue>,
    /// The files of each snapshot: `vtk` (the `.vtp` files and the `.pvd`, always) and
    /// `lammps` (dump frames and a data file).
    #[serde(default = "vtk_only")]
    pub formats: Vec<SnapshotFormat>,
}

fn vtk_only() -> Vec<SnapshotFormat> {
    vec![SnapshotFormat::Vtk]
}

/// A file family of the snapshots (`[snapshots] formats`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SnapshotFormat {
    /// ParaView `.vtp` files indexed by `series.pvd` (always written).
    Vtk,
    /// LAMMPS `dump custom` / `dump local` frames and a data file, for OVITO and LAMMPS.
    Lammps,
}

fn yes() -> bool {
    true
}

impl Default for SnapshotConfig {
    /// The final state only.
    fn default() -> Self {
        Self {
            every_steps: None,
            every_events: None,
            every_kelvin: None,
            final_state: true,
            fields: None,
            encoding: Encoding::default(),
            time_value: None,
            formats: vtk_only(),
        }
    }
}

/// An optional snapshot field (`[snapshots] fields`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SnapshotField {
    /// Points: current − reference position, m (`displacement`).
    Displacement,
    /// Points: velocity, m/s (`velocity`; explicit runs).
    Velocity,
    /// Points: angular velocity, rad/s (`spin`; explicit runs).
    Spin,
    /// Points: rotation vector, rad (`rotation_rad`; sequentially linear runs).
    Rotation,
    /// Points: the virial stress tensor, Pa, 9 components row-major, tension positive
    /// (`stress_pa`; explicit runs and sequentially linear boxes).
    Stress,
    /// Bonds: axial force, N, tension positive (`axial_force_n`; as `stress`).
    AxialForce,
    /// Bonds: failure stress over strength, 1 at failure (`failure_ratio`; as `stress`).
    FailureRatio,
    /// Bonds: the temperature at which the bond broke, °C, NaN for an intact one
    /// (`break_temperature_c`).
    BreakTemperature,
    /// Bonds: the time step (explicit) or event (sequential) at which it broke, −1 for an
    /// intact one (`break_step`).
    BreakStep,
}

/// The array encoding of the snapshots' `.vtp` files (`[snapshots] encoding`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Encoding {
    /// Readable numbers (default).
    #[default]
    Ascii,
    /// Raw little-endian bytes appended: about 3× smaller and faster; ParaView reads it.
    Binary,
}

/// The time value of each snapshot in the `.pvd` (`[snapshots] time_value`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeValue {
    /// |ΔT| from the stress-free start, K: grows in a cooling and a heating alike
    /// (default).
    #[default]
    TemperatureChangeK,
    /// The temperature, °C (ParaView sorts the values: a cooling plays from the end).
    TemperatureC,
    /// The time step (explicit) or event (sequential).
    Step,
    /// Simulated time, s (0 in a sequentially linear run).
    TimeS,
    /// The applied axial strain of a tensile test to failure (its default; tensile tests
    /// only).
    Strain,
}

/// The explicit run's log (`[log]`).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LogConfig {
    /// A row every n time steps.
    pub every_steps: u64,
}

/// The header of an explicit run's log CSV.
pub const LOG_HEADER: &str = "step,time_s,temperature_c,kinetic_j,elastic_j,dissipated_j,released_j,kinetic_ratio,force_ratio,broken_bonds,sxx_pa,syy_pa,szz_pa,syz_pa,sxz_pa,sxy_pa";

impl SnapshotConfig {
    /// Checks the section's values (`key` names it).
    pub fn validate(&self, source: &Source, key: &str) -> Result<(), ExpError> {
        for (name, v) in [
            ("every_steps", self.every_steps),
            ("every_events", self.every_events),
        ] {
            if let Some(v) = v {
                source.at_least(
                    &format!("{key}.{name}"),
                    "snapshot interval",
                    usize::try_from(v).unwrap_or(usize::MAX),
                    1,
                    None,
                )?;
            }
        }
        if let Some(k) = self.every_kelvin {
            source.check(
                &format!("{key}.every_kelvin"),
                "snapshot temperature interval",
                k,
                " K",
                Allowed::Positive,
                None,
            )?;
        }
        Ok(())
    }

    /// Checks what a tensile test to failure cannot show: a cadence in steps or kelvin, a
    /// time value of temperature or time, fields of temperature or explicit runs.
    pub fn validate_for_tensile(&self, source: &Source, key: &str) -> Result<(), ExpError> {
        self.validate(source, key)?;
        let not_here = |k: &str, what, advice| {
            Err(source.invalid(
                &format!("{key}.{k}"),
                Problem::NotUsedHere {
                    kind: "tensile test to failure",
                    what,
                    advice,
                },
            ))
        };
        if self.every_steps.is_some() {
            return not_here("every_steps", "time steps", "give every_events");
        }
        if self.every_kelvin.is_some() {
            return not_here("every_kelvin", "a temperature", "give every_events");
        }
        if self
            .time_value
            .is_some_and(|t| !matches!(t, TimeValue::Strain | TimeValue::Step))
        {
            return not_here(
                "time_value",
                "a temperature or time",
                "give \"strain\" (default) or \"step\" (the event)",
            );
        }
        for f in self.fields.iter().flatten() {
            if matches!(
                f,
                SnapshotField::Velocity | SnapshotField::Spin | SnapshotField::BreakTemperature
            ) {
                return not_here(
                    "fields",
                    "velocity, spin or break_temperature",
                    "a sequentially linear test has no velocities and runs at one temperature",
                );
            }
        }
        Ok(())
    }

    /// Checks what a cooling cannot show: the time value of a tensile test.
    pub fn validate_for_cooling(&self, source: &Source, key: &str) -> Result<(), ExpError> {
        self.validate(source, key)?;
        if self.time_value == Some(TimeValue::Strain) {
            return Err(source.invalid(
                &format!("{key}.time_value"),
                Problem::NotUsedHere {
                    kind: "cooling",
                    what: "an applied strain",
                    advice: "give temperature_change_k, temperature_c, step or time_s",
                },
            ));
        }
        Ok(())
    }

    fn lammps(&self) -> bool {
        self.formats.contains(&SnapshotFormat::Lammps)
    }

    /// Whether a field needs the bonds' loads (a sequentially linear run computes them
    /// from its model only then).
    fn wants_bond_loads(&self) -> bool {
        self.wants(SnapshotField::Stress)
            || self.wants(SnapshotField::AxialForce)
            || self.wants(SnapshotField::FailureRatio)
    }

    fn wants(&self, f: SnapshotField) -> bool {
        self.fields.as_ref().is_none_or(|l| l.contains(&f))
    }

    fn format(&self) -> VtpFormat {
        match self.encoding {
            Encoding::Ascii => VtpFormat::Ascii,
            Encoding::Binary => VtpFormat::RawAppended,
        }
    }
}

impl LogConfig {
    /// Checks the section's values (`key` names it).
    pub fn validate(&self, source: &Source, key: &str) -> Result<(), ExpError> {
        source.at_least(
            &format!("{key}.every_steps"),
            "log interval",
            usize::try_from(self.every_steps).unwrap_or(usize::MAX),
            1,
            None,
        )
    }
}

/// The observer of one run: its snapshots into `dir`, its log into `log_path`.
pub struct Watch<'a> {
    sample: &'a Sample,
    snapshots: Option<&'a SnapshotConfig>,
    log: Option<(u64, PathBuf, String)>,
    dir: PathBuf,
    /// The stress-free temperature of a cooling, °C; `None` for a tensile test, which has
    /// no temperature.
    start_c: Option<f64>,
    criterion: FailureCriterion,
    /// Each bond's `bpm/rotational` coefficients, for the LAMMPS data files.
    lammps_coeffs: Option<Vec<Vec<f64>>>,
    /// The mismatch model of a sequentially linear box, for its bond loads and stresses.
    box_model: Option<std::borrow::Cow<'a, BondedModel>>,
    entries: Vec<PvdEntry>,
    due: (bool, bool),
    error: Option<ExpError>,
}

impl<'a> Watch<'a> {
    /// An observer of a run on `sample` that starts stress-free at `start_c` °C, writing
    /// its snapshots into `dir` and its log (explicit runs) at `log`.
    pub fn new(
        sample: &'a Sample,
        snapshots: Option<&'a SnapshotConfig>,
        log: Option<(&LogConfig, PathBuf)>,
        dir: PathBuf,
        start_c: f64,
        criterion: FailureCriterion,
    ) -> Self {
        Self {
            sample,
            snapshots,
            log: log.map(|(c, p)| (c.every_steps, p, format!("{LOG_HEADER}\n"))),
            dir,
            start_c: Some(start_c),
            criterion,
            lammps_coeffs: None,
            box_model: None,
            entries: Vec::new(),
            due: (false, false),
            error: None,
        }
    }

    /// An observer of a sequentially linear tensile test to failure of `model` (built from
    /// `sample`), writing its snapshots into `dir`.
    pub fn for_tensile(
        sample: &'a Sample,
        snapshots: &'a SnapshotConfig,
        dir: PathBuf,
        model: &'a BondedModel,
        criterion: FailureCriterion,
    ) -> Self {
        let mut w =
            Self::new(sample, Some(snapshots), None, dir, 0.0, criterion).with_beams(&model.beams);
        w.start_c = None;
        if snapshots.wants_bond_loads() {
            w.box_model = Some(std::borrow::Cow::Borrowed(model));
        }
        w
    }

    /// The run's beams, for the per-bond coefficients of the LAMMPS data files (needed only
    /// with the `lammps` format).
    pub fn with_beams(mut self, beams: &[dem_beam::BeamBond]) -> Self {
        if self.snapshots.is_some_and(SnapshotConfig::lammps) {
            self.lammps_coeffs = Some(
                beams
                    .iter()
                    .map(|b| b.bpm_rotational_coefficients().to_vec())
                    .collect(),
            );
        }
        self
    }

    /// For a sequentially linear cooling of a box: its model, for the bond loads and
    /// element stresses of the snapshots.
    pub fn with_box_model(mut self, model: &BondedModel) -> Self {
        if self.snapshots.is_some_and(SnapshotConfig::wants_bond_loads) {
            self.box_model = Some(std::borrow::Cow::Owned(
                dem_solve::sequential::mismatch_model(model),
            ));
        }
        self
    }

    fn cadence(&self, sequential: bool) -> Cadence {
        self.snapshots.map_or_else(Cadence::default, |s| Cadence {
            steps: if sequential {
                s.every_events
            } else {
                s.every_steps
            },
            kelvin: s.every_kelvin,
            last: s.final_state,
        })
    }

    /// The first write error, if any: the run's error when it was stopped.
    pub fn take_error(&mut self) -> Option<ExpError> {
        self.error.take()
    }

    /// The run's error: the observer's own if it stopped the run.
    pub fn explain(&mut self, e: dem_solve::SolveError) -> ExpError {
        match (e, self.error.take()) {
            (dem_solve::SolveError::Stopped { .. }, Some(own)) => own,
            (e, _) => e.into(),
        }
    }

    /// The snapshots written, their `.pvd` entries.
    pub fn entries(&self) -> &[PvdEntry] {
        &self.entries
    }

    fn keep<T>(&mut self, r: Result<T, ExpError>) -> ControlFlow<()> {
        match r {
            Ok(_) => ControlFlow::Continue(()),
            Err(e) => {
                self.error = Some(e);
                ControlFlow::Break(())
            }
        }
    }

    /// Writes the final state of an explicit run, if the configuration asks for it (the
    /// explicit loops do not mark their last step).
    pub fn finish_explicit(&mut self, sim: &mut ExplicitSim) -> Result<(), ExpError> {
        if let Some((_, path, text)) = &self.log {
            write_atomic(path, text.as_bytes())?;
        }
        if self.snapshots.is_some_and(|s| s.final_state) {
            self.explicit_snapshot(sim)?;
        }
        Ok(())
    }

    fn time_value(&self, m: &Moment, strain: Option<f64>) -> f64 {
        let default = if self.start_c.is_some() {
            TimeValue::TemperatureChangeK
        } else {
            TimeValue::Strain
        };
        match self.snapshots.and_then(|s| s.time_value).unwrap_or(default) {
            TimeValue::TemperatureChangeK => m.delta_t.abs(),
            TimeValue::TemperatureC => self.start_c.unwrap_or(0.0) + m.delta_t,
            TimeValue::Step => m.step as f64,
            TimeValue::TimeS => m.time,
            TimeValue::Strain => strain.unwrap_or(0.0),
        }
    }

    fn explicit_snapshot(&mut self, sim: &mut ExplicitSim) -> Result<(), ExpError> {
        let Some(cfg) = self.snapshots else {
            return Ok(());
        };
        let moment = sim.moment();
        let positions: Vec<DVec3> = sim.poses().iter().map(|p| p.position).collect();
        let flat = |v: &[DVec3]| -> Vec<f64> { v.iter().flat_map(|x| x.to_array()).collect() };
        let mut points: Vec<(&str, usize, Vec<f64>)> = Vec::new();
        if cfg.wants(SnapshotField::Velocity) {
            points.push(("velocity", 3, flat(sim.velocities())));
        }
        if cfg.wants(SnapshotField::Spin) {
            points.push(("spin", 3, flat(sim.spins())));
        }
        if cfg.wants(SnapshotField::Stress) {
            let s = sim.element_stress();
            points.push((
                "stress_pa",
                9,
                s.iter()
                    .flat_map(|m| m.transpose().to_cols_array())
                    .collect(),
            ));
        }
        let mut bonds: Vec<(&str, usize, Vec<f64>)> = Vec::new();
        if cfg.wants(SnapshotField::AxialForce) || cfg.wants(SnapshotField::FailureRatio) {
            let (axial, ratio) = sim.bond_loads(self.criterion);
            if cfg.wants(SnapshotField::AxialForce) {
                bonds.push(("axial_force_n", 1, axial));
            }
            if cfg.wants(SnapshotField::FailureRatio) {
                bonds.push(("failure_ratio", 1, ratio));
            }
        }
        let m = sim.alive().len();
        let (mut at_c, mut at_step) = (vec![f64::NAN; m], vec![-1.0; m]);
        let start_c = self.start_c.unwrap_or(0.0);
        for b in sim.broken_bonds() {
            at_c[b.bond as usize] = start_c + b.delta_t;
            at_step[b.bond as usize] = b.step as f64;
        }
        if cfg.wants(SnapshotField::BreakTemperature) {
            bonds.push(("break_temperature_c", 1, at_c));
        }
        if cfg.wants(SnapshotField::BreakStep) {
            bonds.push(("break_step", 1, at_step));
        }
        let cell = self.current_cell(
            sim.cell_strain()
                .map(|e| DVec3::new(1.0 + e.x_axis.x, 1.0 + e.y_axis.y, 1.0 + e.z_axis.z)),
        )?;
        let alive = sim.alive().to_vec();
        let positions = cfg.wants(SnapshotField::Displacement).then_some(positions);
        self.write(
            moment,
            None,
            positions.as_deref(),
            &alive,
            &points,
            &bonds,
            cell,
        )
    }

    /// The periodic cell stretched by `stretch` along its axes, for a periodic sample.
    fn current_cell(
        &self,
        stretch: Option<DVec3>,
    ) -> Result<Option<dem_domain::PeriodicCell>, ExpError> {
        match (self.sample.periodic_cell(), stretch) {
            (Some(c), Some(s)) => Ok(Some(dem_domain::PeriodicCell::new(c.lengths() * s)?)),
            _ => Ok(None),
        }
    }

    /// Writes snapshot number `entries.len()` and rewrites the `.pvd`.
    #[allow(clippy::too_many_arguments)]
    fn write(
        &mut self,
        moment: Moment,
        strain: Option<f64>,
        positions: Option<&[DVec3]>,
        alive: &[bool],
        points: &[(&str, usize, Vec<f64>)],
        bonds: &[(&str, usize, Vec<f64>)],
        cell: Option<dem_domain::PeriodicCell>,
    ) -> Result<(), ExpError> {
        let cfg = self.snapshots.expect("only called with snapshots");
        let mut snap = Snapshot::new(self.sample).with_alive(alive)?;
        if let Some(p) = positions {
            snap = snap.with_positions(p)?;
        }
        if let Some(c) = cell {
            snap = snap.with_cell(c)?;
        }
        for (name, c, v) in points {
            snap = snap.point_field(name, *c, v)?;
        }
        for (name, c, v) in bonds {
            snap = snap.bond_field(name, *c, v)?;
        }
        let k = self.entries.len() / 4;
        let format = cfg.format();
        let time = self.time_value(&moment, strain);
        let mut files = Vec::new();
        for (part, stem) in ["bonds", "cracks", "spheres", "box"]
            .into_iter()
            .enumerate()
        {
            let mut bytes = Vec::new();
            match part {
                0 => snap.write_bonds(BondSelection::All, format, &mut bytes)?,
                1 => snap.write_bonds(BondSelection::Broken, format, &mut bytes)?,
                2 => snap.write_spheres(format, &mut bytes)?,
                _ => snap.write_box(format, &mut bytes)?,
            }
            let file = format!("{stem}_{k:04}.vtp");
            write_atomic(&self.dir.join(&file), &bytes)?;
            files.push(PvdEntry {
                time,
                part: part as u32,
                file,
            });
        }
        self.entries.extend(files);
        if cfg.lammps() {
            self.write_lammps(&snap, k, moment.step, alive)?;
        }
        let mut pvd = Vec::new();
        dem_domain::write_pvd(&self.entries, &mut pvd)?;
        write_atomic(&self.dir.join("series.pvd"), &pvd)
    }

    /// Snapshot `k`'s LAMMPS files: the dump frames at `step` and the data file of the
    /// sample with the bonds `alive`.
    fn write_lammps(
        &self,
        snap: &Snapshot<'_>,
        k: usize,
        step: u64,
        alive: &[bool],
    ) -> Result<(), ExpError> {
        let mut bytes = Vec::new();
        dem_domain::write_lammps_dump_atoms(snap, step, &mut bytes)?;
        write_atomic(&self.dir.join(format!("atoms_{k:04}.dump")), &bytes)?;
        for (stem, which) in [
            ("bonds", BondSelection::Intact),
            ("cracks", BondSelection::Broken),
        ] {
            bytes.clear();
            dem_domain::write_lammps_dump_bonds(snap, step, which, &mut bytes)?;
            write_atomic(&self.dir.join(format!("{stem}_{k:04}.dump")), &bytes)?;
        }
        let m = self.sample.bonds.len();
        let types: Vec<u32> = (1..=m as u32).collect();
        bytes.clear();
        dem_domain::write_lammps_data(
            self.sample,
            &dem_domain::LammpsOptions {
                bond_types: dem_domain::LammpsBondTypes::PerBond(&types),
                bond_coeffs: self
                    .lammps_coeffs
                    .as_ref()
                    .map(|rows| dem_domain::LammpsBondCoeffs {
                        style: "bpm/rotational",
                        rows,
                    }),
                alive: Some(alive),
                title: format!(
                    "dem snapshot {k} (step or event {step}): {} elements, {} of {m} bonds intact; bond type b+1 is bond b of bonds.csv, coefficients of bpm/rotational, SI",
                    self.sample.len(),
                    alive.iter().filter(|a| **a).count()
                ),
                ..Default::default()
            },
            &mut bytes,
        )?;
        write_atomic(&self.dir.join(format!("sample_{k:04}.data")), &bytes)
    }

    fn log_row(&mut self, sim: &mut ExplicitSim) {
        let e = sim.energies();
        let (k, f) = sim.equilibrium_ratios();
        let s = sim.macro_stress();
        let m = sim.moment();
        let Some((_, _, text)) = self.log.as_mut() else {
            return;
        };
        let stress = s.map_or_else(
            || ",,,,,".to_string(),
            |s| {
                format!(
                    "{:e},{:e},{:e},{:e},{:e},{:e}",
                    s.x_axis.x, s.y_axis.y, s.z_axis.z, s.z_axis.y, s.z_axis.x, s.y_axis.x
                )
            },
        );
        text.push_str(&format!(
            "{},{:e},{},{:e},{:e},{:e},{:e},{:e},{:e},{},{stress}\n",
            m.step,
            m.time,
            self.start_c.unwrap_or(0.0) + m.delta_t,
            e.kinetic_translational + e.kinetic_rotational,
            e.bonds + e.contacts,
            e.dissipated,
            e.released,
            k,
            f,
            sim.broken_bonds().len(),
        ));
    }

    fn event_snapshot(&mut self, state: &EventState<'_>) -> Result<(), ExpError> {
        let Some(cfg) = self.snapshots else {
            return Ok(());
        };
        let moment = state.moment;
        let positions: Vec<DVec3> = self
            .sample
            .positions
            .iter()
            .zip(state.displacement)
            .map(|(p, u)| *p + *u)
            .collect();
        let mut points: Vec<(&str, usize, Vec<f64>)> = Vec::new();
        if cfg.wants(SnapshotField::Rotation) {
            points.push((
                "rotation_rad",
                3,
                state.rotation.iter().flat_map(|r| r.to_array()).collect(),
            ));
        }
        let mut bonds: Vec<(&str, usize, Vec<f64>)> = Vec::new();
        if let Some(model) = &self.box_model {
            let u: Vec<f64> = state
                .displacement
                .iter()
                .zip(state.rotation)
                .flat_map(|(d, r)| d.to_array().into_iter().chain(r.to_array()))
                .collect();
            let loads: Vec<Option<dem_beam::BondLoad>> = (0..model.ends.len())
                .map(|b| {
                    state.active[b].then(|| {
                        dem_solve::sequential::linear_bond_load(
                            model,
                            b,
                            &model.reference_stiffness(b),
                            &u,
                            moment.delta_t,
                        )
                    })
                })
                .collect();
            if cfg.wants(SnapshotField::Stress) {
                let s = dem_solve::virial_stress(model, &loads, self.sample.packing_fraction());
                points.push((
                    "stress_pa",
                    9,
                    s.iter().flatten().flatten().copied().collect(),
                ));
            }
            if cfg.wants(SnapshotField::AxialForce) {
                bonds.push((
                    "axial_force_n",
                    1,
                    loads
                        .iter()
                        .map(|l| l.map_or(0.0, |l| l.axial_force))
                        .collect(),
                ));
            }
            if cfg.wants(SnapshotField::FailureRatio) {
                bonds.push((
                    "failure_ratio",
                    1,
                    loads
                        .iter()
                        .enumerate()
                        .map(|(b, l)| {
                            l.map_or(0.0, |l| model.beams[b].failure_ratio(&l, self.criterion))
                        })
                        .collect(),
                ));
            }
        }
        let m = state.active.len();
        let (mut at_c, mut at_step) = (vec![f64::NAN; m], vec![-1.0; m]);
        for b in state.broken {
            at_c[b.bond] = self.start_c.unwrap_or(0.0) + b.delta_t;
            at_step[b.bond] = b.event as f64;
        }
        if cfg.wants(SnapshotField::BreakTemperature) && self.start_c.is_some() {
            bonds.push(("break_temperature_c", 1, at_c));
        }
        if cfg.wants(SnapshotField::BreakStep) {
            bonds.push(("break_step", 1, at_step));
        }
        let cell = self.current_cell(
            state
                .cell_strain
                .map(|e| DVec3::new(1.0 + e.x_axis.x, 1.0 + e.y_axis.y, 1.0 + e.z_axis.z)),
        )?;
        let positions = cfg.wants(SnapshotField::Displacement).then_some(positions);
        self.write(
            moment,
            state.strain,
            positions.as_deref(),
            state.active,
            &points,
            &bonds,
            cell,
        )
    }
}

impl dem_solve::StepObserver for Watch<'_> {
    fn due(&mut self, before: &Moment, after: &Moment) -> bool {
        let snap = self.snapshots.is_some() && self.cadence(false).due(before, after);
        let log = self
            .log
            .as_ref()
            .is_some_and(|(n, _, _)| after.step.is_multiple_of(*n));
        self.due = (snap, log);
        snap || log
    }

    fn observe(&mut self, sim: &mut ExplicitSim) -> ControlFlow<()> {
        let (snap, log) = self.due;
        if log {
            self.log_row(sim);
        }
        if snap {
            let r = self.explicit_snapshot(sim);
            return self.keep(r);
        }
        ControlFlow::Continue(())
    }
}

impl EventObserver for Watch<'_> {
    fn due(&mut self, before: &Moment, after: &Moment) -> bool {
        self.snapshots.is_some() && self.cadence(true).due(before, after)
    }

    fn observe(&mut self, state: &EventState<'_>) -> ControlFlow<()> {
        let r = self.event_snapshot(state);
        self.keep(r)
    }
}

/// The folder of a case's snapshots below the run's `out`.
pub fn case_dir(out: &Path, case: &str) -> PathBuf {
    out.join("snapshots").join(case)
}
