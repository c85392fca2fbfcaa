//! Making samples from experiment settings: packing, inclusions, bonding, CSV samples made
//! elsewhere, and writing them (CSV, ParaView, LAMMPS).

use std::path::{Path, PathBuf};

use dem_domain::{
    BondSelection, BondingParams, ContainerShape, Inclusion, InclusionParams, PackingParams,
    PvdEntry, RadiusDistribution, Sample, Snapshot, VtpFormat,
};
use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::config::{SampleConfig, Shape, Source};
use crate::store::write_atomic;
use crate::{Allowed, ExpError, Problem};

/// What was made, for summaries.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SampleInfo {
    /// Packing seed.
    pub seed: u64,
    /// Elements.
    pub elements: usize,
    /// Bonds.
    pub bonds: usize,
    /// Requested cn.
    pub target_cn: f64,
    /// Achieved cn (2·bonds/elements).
    pub cn: f64,
    /// Packing fraction of the container.
    pub packing_fraction: f64,
    /// Elements that had < 3 bonds before the bonding fixed them.
    pub low_coordination_fixed: usize,
    /// Longest bond over (R_i + R_j) (NaN for a sample read from files).
    #[serde(deserialize_with = "crate::store::nan_if_null")]
    pub max_bond_length_ratio: f64,
    /// Inclusions in the sample.
    #[serde(default)]
    pub inclusions: usize,
    /// Volume fraction of the inclusion phase (phase 1), by element volumes.
    #[serde(default)]
    pub inclusion_fraction: f64,
    /// Bonds by class: matrix, inclusion, interface (bridges between two inclusions count
    /// as interfaces).
    #[serde(default)]
    pub bonds_by_class: [usize; 3],
    /// Files written, in the output folder (`dem sample`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub files: Vec<String>,
}

impl SampleInfo {
    /// What `sample` is, with the bonding's report: cn asked for, elements it had to give a
    /// third bond, longest bond over (R_i + R_j).
    pub fn of(
        sample: &Sample,
        seed: u64,
        target_cn: f64,
        low_coordination_fixed: usize,
        max_bond_length_ratio: f64,
    ) -> Self {
        let mut bonds_by_class = [0; 3];
        for b in 0..sample.bonds.len() {
            bonds_by_class[sample.bond_class(b).code() as usize] += 1;
        }
        SampleInfo {
            seed,
            elements: sample.len(),
            bonds: sample.bonds.len(),
            target_cn,
            cn: sample.coordination_number(),
            packing_fraction: sample.packing_fraction(),
            low_coordination_fixed,
            max_bond_length_ratio,
            inclusions: sample.inclusions.len(),
            inclusion_fraction: sample.phase_volume_fraction(1),
            bonds_by_class,
            files: Vec::new(),
        }
    }
}

/// Packs the `k`-th sample of a series (seed = `cfg.seed + k`), without bonds.
pub fn pack(cfg: &SampleConfig, k: u64) -> Result<Sample, ExpError> {
    let params = PackingParams {
        n_elements: cfg.elements,
        container: match cfg.shape {
            Shape::Periodic => ContainerShape::periodic_cube(),
            Shape::Cylinder => ContainerShape::Cylinder {
                height_over_diameter: 2.0,
            },
            Shape::Cube => ContainerShape::Cuboid { aspect: DVec3::ONE },
        },
        radius_distribution: if cfg.radius_max_over_min == 1.0 {
            RadiusDistribution::Monodisperse
        } else {
            RadiusDistribution::Uniform {
                max_over_min: cfg.radius_max_over_min,
            }
        },
        mean_radius_m: cfg.element_radius_mm * 1e-3,
        seed: cfg.seed + k,
        ..Default::default()
    };
    Ok(dem_domain::pack(&params)?)
}

/// Bonds a packed sample to `cn`.
pub fn bond(sample: &mut Sample, cn: f64, seed: u64) -> Result<SampleInfo, ExpError> {
    let report = dem_domain::bond_to_coordination(
        sample,
        &BondingParams {
            target_cn: cn,
            ..Default::default()
        },
    )?;
    Ok(SampleInfo::of(
        sample,
        seed,
        cn,
        report.n_low_coordination,
        report.max_normalised_length,
    ))
}

/// Loads a sample from element and bond CSV files named relative to the experiment file.
pub fn load_csv(source: &Source, elements: &Path, bonds: &Path) -> Result<Sample, ExpError> {
    let base = source.path.parent().unwrap_or(Path::new("."));
    let open = |p: &Path| {
        let full = base.join(p);
        std::fs::File::open(&full)
            .map(std::io::BufReader::new)
            .map_err(|e| ExpError::io(&full, e))
    };
    let (e, b) = (open(elements)?, open(bonds)?);
    let in_file = |err: dem_domain::DomainError| {
        use dem_domain::{DomainError, SampleDefect};
        let bonds_file = match &err {
            DomainError::Csv { file, .. } => file == "bonds",
            DomainError::Implausible(d) => matches!(**d, SampleDefect::BondTooLong { .. }),
            _ => false,
        };
        ExpError::SampleFile {
            path: base.join(if bonds_file { bonds } else { elements }),
            source: err,
        }
    };
    let sample = dem_domain::read_csv(e, b).map_err(in_file)?;
    // A sample of another code, or edited by hand, may not be a bonded packing at all:
    // refused here rather than measured.
    sample
        .check_plausible(&dem_domain::PlausibleLimits::default())
        .map_err(in_file)?;
    Ok(sample)
}

/// The inclusions of `dem sample` (the `[inclusion]` table): placed at random to a volume
/// fraction, as the volume-fraction kinds do, or given one by one in `list`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SampleInclusions {
    /// Inclusion diameter, µm: of the placed inclusions, and of listed ones without their own.
    #[serde(default)]
    pub diameter_um: Option<f64>,
    /// Accepted |achieved − target| of a placed fraction, by element volumes.
    #[serde(default = "fraction_tolerance")]
    pub fraction_tolerance: f64,
    /// Fraction to place, by element volumes (the volume-fraction kinds list theirs in the
    /// top-level `fractions`).
    #[serde(default)]
    pub volume_fraction: Option<f64>,
    /// Inclusions given one by one, instead of placed.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub list: Vec<InclusionAt>,
}

fn fraction_tolerance() -> f64 {
    0.015
}

impl Default for SampleInclusions {
    /// No inclusions.
    fn default() -> Self {
        Self {
            diameter_um: None,
            fraction_tolerance: fraction_tolerance(),
            volume_fraction: None,
            list: Vec::new(),
        }
    }
}

/// One inclusion of `[[inclusion.list]]`: its centre, absolute or within the container's
/// bounding box (known only once the sample is packed), and its diameter.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InclusionAt {
    /// Centre, mm.
    #[serde(default)]
    pub center_mm: Option<[f64; 3]>,
    /// Centre as fractions of the container's bounding box along x, y, z (0.5, 0.5, 0.5 is
    /// the middle).
    #[serde(default)]
    pub center_in_box: Option<[f64; 3]>,
    /// Diameter, µm (default: the table's `diameter_um`).
    #[serde(default)]
    pub diameter_um: Option<f64>,
}

impl SampleInclusions {
    /// Checks ranges and which keys go together; `fraction` is the fraction to place, if
    /// any (from `volume_fraction`, the file's `fractions` or the command line).
    pub fn validate(&self, source: &Source, fraction: Option<f64>) -> Result<(), ExpError> {
        if let Some(d) = self.diameter_um {
            source.check(
                "inclusion.diameter_um",
                "inclusion diameter",
                d,
                " µm",
                Allowed::Positive,
                None,
            )?;
        }
        source.check(
            "inclusion.fraction_tolerance",
            "fraction tolerance",
            self.fraction_tolerance,
            "",
            Allowed::Positive,
            None,
        )?;
        if let Some(f) = fraction {
            source.check(
                "inclusion.volume_fraction",
                "inclusion volume fraction",
                f,
                "",
                Allowed::Closed(0.0, 0.6),
                Some("equal spheres jam near 0.64"),
            )?;
            if f > 0.0 && !self.list.is_empty() {
                return Err(source.invalid(
                    "inclusion.list",
                    Problem::OneOf("a volume fraction to place", "a list of inclusions"),
                ));
            }
            if f > 0.0 && self.diameter_um.is_none() {
                return Err(source.invalid(
                    "inclusion.diameter_um",
                    Problem::Missing {
                        key: "diameter_um",
                        needed_by: "placing inclusions to a volume fraction",
                        of: None,
                    },
                ));
            }
        }
        for (k, at) in self.list.iter().enumerate() {
            if at.center_mm.is_some() == at.center_in_box.is_some() {
                return Err(source.invalid(
                    &format!("inclusion.list.{k}"),
                    Problem::OneOf("center_mm", "center_in_box"),
                ));
            }
            match at.diameter_um.or(self.diameter_um) {
                Some(d) => source.check(
                    "inclusion.list.diameter_um",
                    "inclusion diameter",
                    d,
                    " µm",
                    Allowed::Positive,
                    None,
                )?,
                None => {
                    return Err(source.invalid(
                        &format!("inclusion.list.{k}"),
                        Problem::Missing {
                            key: "diameter_um (its own or the table's)",
                            needed_by: "a listed inclusion",
                            of: None,
                        },
                    ));
                }
            }
            for v in at.center_in_box.iter().flatten() {
                source.check(
                    "inclusion.list.center_in_box",
                    "inclusion centre in the box",
                    *v,
                    "",
                    Allowed::Closed(0.0, 1.0),
                    Some("fractions of the container's bounding box"),
                )?;
            }
        }
        Ok(())
    }

    /// Puts the inclusions in a sample not yet bonded: the listed ones, or `fraction`
    /// placed at random (seed `seed`, as the volume-fraction kinds place their first
    /// sample's).
    pub fn apply(
        &self,
        sample: &mut Sample,
        fraction: Option<f64>,
        seed: u64,
    ) -> Result<(), ExpError> {
        if !self.list.is_empty() {
            let (lo, hi) = sample.container.aabb();
            let list: Vec<Inclusion> = self
                .list
                .iter()
                .map(|at| Inclusion {
                    center: match (at.center_mm, at.center_in_box) {
                        (Some(c), _) => DVec3::from_array(c) * 1e-3,
                        (None, Some(f)) => lo + (hi - lo) * DVec3::from_array(f),
                        (None, None) => unreachable!("validated"),
                    },
                    radius: 0.5e-6 * at.diameter_um.or(self.diameter_um).expect("validated"),
                })
                .collect();
            dem_domain::set_inclusions(sample, &list, 1)?;
        } else if let Some(f) = fraction.filter(|&f| f > 0.0) {
            dem_domain::place_inclusions(
                sample,
                &InclusionParams {
                    diameter_m: self.diameter_um.expect("validated") * 1e-6,
                    volume_fraction: f,
                    tolerance: self.fraction_tolerance,
                    seed,
                    ..Default::default()
                },
            )?;
        }
        Ok(())
    }
}

/// A file format `dem sample` writes (`--format`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum SampleFormat {
    /// `elements.csv` and `bonds.csv`, which `elements_csv` / `bonds_csv` read back.
    Csv,
    /// ParaView / OVITO: `sample.vtp` (bonds), `sample_spheres.vtp` (elements),
    /// `sample_box.vtp` (container or periodic cell), `sample.pvd` (the three as parts).
    Vtk,
    /// `sample.data`: a LAMMPS data file, atom style bpm/sphere, bond types by class.
    Lammps,
}

/// The formats written when none is asked for.
pub const DEFAULT_FORMATS: [SampleFormat; 2] = [SampleFormat::Csv, SampleFormat::Vtk];

/// Writes `sample` in `formats` into `out` with the given bond fields (one value per bond);
/// gives the names of the files written.
pub fn write_formats(
    out: &Path,
    sample: &Sample,
    formats: &[SampleFormat],
    bond_fields: &[(&str, &[f64])],
) -> Result<Vec<String>, ExpError> {
    let mut snap = Snapshot::new(sample);
    for (name, v) in bond_fields {
        snap = snap.bond_field(name, 1, v)?;
    }
    write_snapshot(out, &snap, formats)
}

/// Writes a snapshot (its sample, current positions and fields) in `formats` into `out`;
/// gives the names of the files written. CSV and LAMMPS files hold the sample alone.
pub fn write_snapshot(
    out: &Path,
    snap: &Snapshot<'_>,
    formats: &[SampleFormat],
) -> Result<Vec<String>, ExpError> {
    let sample = snap.sample();
    let mut files = Vec::new();
    let mut put = |name: &str, bytes: &[u8]| -> Result<(), ExpError> {
        write_atomic(&out.join(name), bytes)?;
        files.push(name.to_string());
        Ok(())
    };
    for f in formats {
        match f {
            SampleFormat::Csv => {
                let (mut e, mut b) = (Vec::new(), Vec::new());
                dem_domain::write_csv(sample, &mut e, &mut b)?;
                put("elements.csv", &e)?;
                put("bonds.csv", &b)?;
            }
            SampleFormat::Vtk => {
                let format = VtpFormat::Ascii;
                let (mut bonds, mut spheres, mut cell, mut pvd) =
                    (Vec::new(), Vec::new(), Vec::new(), Vec::new());
                snap.write_bonds(BondSelection::All, format, &mut bonds)?;
                snap.write_spheres(format, &mut spheres)?;
                dem_domain::write_box(&sample.container, format, &mut cell)?;
                let parts = ["sample.vtp", "sample_spheres.vtp", "sample_box.vtp"];
                let entries: Vec<PvdEntry> = parts
                    .iter()
                    .zip(0..)
                    .map(|(file, part)| PvdEntry {
                        time: 0.0,
                        part,
                        file: file.to_string(),
                    })
                    .collect();
                dem_domain::write_pvd(&entries, &mut pvd)?;
                put(parts[0], &bonds)?;
                put(parts[1], &spheres)?;
                put(parts[2], &cell)?;
                put("sample.pvd", &pvd)?;
            }
            SampleFormat::Lammps => {
                let mut d = Vec::new();
                dem_domain::write_lammps_data(
                    sample,
                    &dem_domain::LammpsOptions {
                        title: format!(
                            "dem sample: {} elements, {} bonds; bond types 1 matrix, 2 inclusion, 3 interface, 4 bridge",
                            sample.len(),
                            sample.bonds.len()
                        ),
                        ..Default::default()
                    },
                    &mut d,
                )?;
                put("sample.data", &d)?;
            }
        }
    }
    Ok(files)
}

/// The files of a sample state: its header (the path an experiment file names), and the
/// element and bond CSV files beside it.
pub fn state_files(header: &Path) -> [std::path::PathBuf; 3] {
    let dir = header.parent().unwrap_or(Path::new("."));
    [
        header.to_path_buf(),
        dir.join(STATE_ELEMENTS),
        dir.join(STATE_BONDS),
    ]
}

/// The header of a sample state folder.
pub const STATE_HEADER: &str = "state.json";
/// Its elements file.
pub const STATE_ELEMENTS: &str = "elements.csv";
/// Its bonds file.
pub const STATE_BONDS: &str = "bonds.csv";

/// Reads the sample state whose header is `header` (with `elements.csv` and `bonds.csv`
/// beside it); an error names the file it is in.
pub fn read_state(header: &Path) -> Result<dem_domain::SampleState, ExpError> {
    let files = state_files(header);
    let open = |p: &Path| {
        std::fs::File::open(p)
            .map(std::io::BufReader::new)
            .map_err(|e| ExpError::io(p, e))
    };
    let [h, e, b] = [open(&files[0])?, open(&files[1])?, open(&files[2])?];
    dem_domain::read_state(h, e, b).map_err(|err| {
        use dem_domain::DomainError;
        let k = match &err {
            DomainError::Csv { file, .. } if file == "elements" => 1,
            DomainError::Csv { file, .. } if file == "bonds" => 2,
            DomainError::StateChecksum { file: "elements" } => 1,
            DomainError::StateChecksum { file: "bonds" } => 2,
            _ => 0,
        };
        ExpError::SampleFile {
            path: files[k].clone(),
            source: err,
        }
    })
}

/// Writes `state` into the folder `dir` (`state.json`, `elements.csv`, `bonds.csv`, each
/// atomically); gives the header's path.
pub fn write_state(dir: &Path, state: &dem_domain::SampleState) -> Result<PathBuf, ExpError> {
    let (mut h, mut e, mut b) = (Vec::new(), Vec::new(), Vec::new());
    dem_domain::write_state(state, &mut h, &mut e, &mut b)?;
    // The CSV files first: a header is only ever beside the files it checks.
    write_atomic(&dir.join(STATE_ELEMENTS), &e)?;
    write_atomic(&dir.join(STATE_BONDS), &b)?;
    let header = dir.join(STATE_HEADER);
    write_atomic(&header, &h)?;
    Ok(header)
}
