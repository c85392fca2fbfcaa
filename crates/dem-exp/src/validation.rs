//! Validation of a calibration law (the paper's Tables 3 and 4): for each material and cn,
//! invert the law, build fresh samples (seeds not used in the fit), test, compare.

use std::path::PathBuf;
use std::time::Instant;

use dem_beam::BeamMaterial;
use serde::{Deserialize, Serialize};

use crate::ExpError;
use crate::config::{
    CN_DEFINITION, MaterialConfig, SampleConfig, Source, TestConfig, check_cn, check_materials,
};
use crate::run::{RunOptions, StageTime, Stopwatch, run_cases};
use crate::samples;
use crate::store::write_atomic;

/// A validation experiment file.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ValidationExperiment {
    /// Free text.
    #[serde(default)]
    pub description: Option<String>,
    /// The calibration law file, relative to this file (the `--law` option overrides it).
    pub law: PathBuf,
    /// How the fresh samples are made; use seeds the calibration did not.
    #[serde(default)]
    pub sample: SampleConfig,
    /// The tensile test: the protocol the law was made with.
    #[serde(default)]
    pub test: TestConfig,
    /// Coordination numbers of the table rows.
    pub coordination: Vec<f64>,
    /// Fresh samples per row (results are averaged).
    #[serde(default = "one")]
    pub samples: usize,
    /// Let the inverse extrapolate beyond the law's fitted range (with a warning).
    #[serde(default)]
    pub extrapolate: bool,
    /// Apply a law made under another test protocol or cn definition (the differences are
    /// then printed and written into the summary and report).
    #[serde(default)]
    pub allow_protocol_mismatch: bool,
    /// The materials, one table each.
    pub material: Vec<MaterialConfig>,
}

fn one() -> usize {
    1
}

/// One table row; a row the law cannot reach has NaN for every number (`null` in JSON)
/// and the reason in `warnings`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ValidationRow {
    /// Material name.
    pub material: String,
    /// Coordination number.
    pub cn: f64,
    /// r_m from the law.
    #[serde(deserialize_with = "crate::store::nan_if_null")]
    pub r_m: f64,
    /// E_m from the law, GPa.
    #[serde(deserialize_with = "crate::store::nan_if_null")]
    pub e_m_gpa: f64,
    /// Mean measured ν_M.
    #[serde(deserialize_with = "crate::store::nan_if_null")]
    pub nu_obtained: f64,
    /// |ν_M − target| / target, %.
    #[serde(deserialize_with = "crate::store::nan_if_null")]
    pub nu_residual_pct: f64,
    /// Mean measured E_M, GPa.
    #[serde(deserialize_with = "crate::store::nan_if_null")]
    pub e_obtained_gpa: f64,
    /// |E_M − target| / target, %.
    #[serde(deserialize_with = "crate::store::nan_if_null")]
    pub e_residual_pct: f64,
    /// Wall time of the row (sample building and tests), s.
    pub wall_s: f64,
    /// Warnings of the inverse (extrapolation).
    pub warnings: Vec<String>,
}

/// What a validation run produced.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ValidationOutcome {
    /// The rows, material by material.
    pub rows: Vec<ValidationRow>,
    /// Largest residual over all tested rows, %.
    pub max_residual_pct: f64,
    /// Rows the law cannot reach (reported with the reason, not tested).
    pub unreachable_rows: usize,
    /// Protocol mismatches between the law and this test (empty when they match).
    pub protocol_warnings: Vec<String>,
    /// Stage times.
    pub stages: Vec<StageTime>,
}

impl ValidationExperiment {
    /// Checks the file's values.
    pub fn validate(&self, source: &Source) -> Result<(), ExpError> {
        self.sample.validate(source, "sample")?;
        self.test.resolve_specimen(source, "test", &self.sample)?;
        self.sample.refuse_imported(source, "validation")?;
        source.at_least(
            "coordination",
            "coordination numbers",
            self.coordination.len(),
            1,
            None,
        )?;
        for &cn in &self.coordination {
            check_cn(source, "coordination", cn)?;
        }
        source.distinct("coordination", "coordination number", &self.coordination, 2)?;
        source.at_least(
            "material",
            "[[material]] tables",
            self.material.len(),
            1,
            None,
        )?;
        check_materials(source, &self.material)?;
        if let Some(k) = self
            .material
            .iter()
            .position(|m| m.fracture_energy_j_m2.is_some())
        {
            return Err(source.invalid(
                &format!("material.{k}.fracture_energy_j_m2"),
                crate::Problem::NotUsedHere {
                    kind: "validation",
                    what: "fracture energies",
                    advice: "it measures elastic moduli: leave fracture_energy_j_m2 out",
                },
            ));
        }
        source.at_least("samples", "samples per row", self.samples, 1, None)?;
        Ok(())
    }

    /// Runs the validation with the law at `law_path` (or the file's `law`).
    pub fn run(
        &self,
        source: &Source,
        options: &RunOptions,
        law_path: Option<&std::path::Path>,
    ) -> Result<ValidationOutcome, ExpError> {
        let clock = Stopwatch::start();
        let path = match law_path {
            Some(p) => p.to_path_buf(),
            None => source
                .path
                .parent()
                .unwrap_or(std::path::Path::new("."))
                .join(&self.law),
        };
        let law = crate::law_file::read(&path)?;
        let protocol_warnings =
            law.protocol_differences(&self.test.describe(self.sample.shape), CN_DEFINITION);
        let specimen = self.test.resolve_specimen(source, "test", &self.sample)?;
        // Invert first. A row the law cannot reach is reported as such (its error names the
        // reachable range), not tested; the other rows go on.
        let mut micro = vec![];
        for mat in &self.material {
            for &cn in &self.coordination {
                micro.push(law.inverse(
                    mat.young_modulus_gpa * 1e9,
                    mat.poisson_ratio,
                    cn,
                    self.extrapolate,
                ));
            }
        }
        let rows_per_material = self.coordination.len();
        let cases: Vec<(usize, usize, u32)> = (0..self.material.len())
            .flat_map(|m| {
                (0..rows_per_material)
                    .flat_map(move |c| (0..self.samples as u32).map(move |k| (m, c, k)))
            })
            .filter(|&(m, c, _)| micro[m * rows_per_material + c].is_ok())
            .collect();
        let (results, _) = run_cases(
            options,
            &cases,
            |&(m, c, k)| {
                format!(
                    "{}_cn{:05.2}_sample{k}",
                    self.material[m].name, self.coordination[c]
                )
            },
            |&(m, c, k)| -> Result<(f64, f64, f64), ExpError> {
                let start = Instant::now();
                let Ok(p) = &micro[m * rows_per_material + c] else {
                    unreachable!("unreachable rows are not cases")
                };
                let mut sample = samples::pack(&self.sample, k as u64)?;
                samples::bond(
                    &mut sample,
                    self.coordination[c],
                    self.sample.seed + k as u64,
                )?;
                let material = BeamMaterial::elastic(p.micro_young_modulus, p.radius_ratio);
                let r = specimen.measure(&sample, &[material])?;
                Ok((
                    r.young_modulus,
                    r.poisson_ratio,
                    start.elapsed().as_secs_f64(),
                ))
            },
            "validation",
        )?;
        let mut rows = vec![];
        for (m, mat) in self.material.iter().enumerate() {
            for (c, &cn) in self.coordination.iter().enumerate() {
                let p = match &micro[m * rows_per_material + c] {
                    Ok(p) => p,
                    Err(e) => {
                        let nan = f64::NAN;
                        rows.push(ValidationRow {
                            material: mat.name.clone(),
                            cn,
                            r_m: nan,
                            e_m_gpa: nan,
                            nu_obtained: nan,
                            nu_residual_pct: nan,
                            e_obtained_gpa: nan,
                            e_residual_pct: nan,
                            wall_s: 0.0,
                            warnings: vec![e.to_string()],
                        });
                        continue;
                    }
                };
                let got: Vec<(f64, f64, f64)> = cases
                    .iter()
                    .zip(&results)
                    .filter(|((mm, cc, _), _)| *mm == m && *cc == c)
                    .filter_map(|(_, r)| *r)
                    .collect();
                if got.is_empty() {
                    continue;
                }
                let n = got.len() as f64;
                let e = got.iter().map(|g| g.0).sum::<f64>() / n;
                let nu = got.iter().map(|g| g.1).sum::<f64>() / n;
                rows.push(ValidationRow {
                    material: mat.name.clone(),
                    cn,
                    r_m: p.radius_ratio,
                    e_m_gpa: p.micro_young_modulus / 1e9,
                    nu_obtained: nu,
                    nu_residual_pct: 100.0 * (nu - mat.poisson_ratio).abs() / mat.poisson_ratio,
                    e_obtained_gpa: e / 1e9,
                    e_residual_pct: 100.0 * (e / 1e9 - mat.young_modulus_gpa).abs()
                        / mat.young_modulus_gpa,
                    wall_s: got.iter().map(|g| g.2).sum(),
                    warnings: p.warnings.clone(),
                });
            }
        }
        for mat in &self.material {
            write_table(options, mat, &rows)?;
        }
        let max_residual_pct = rows
            .iter()
            .map(|r| r.nu_residual_pct.max(r.e_residual_pct))
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max);
        let unreachable_rows = rows.iter().filter(|r| r.r_m.is_nan()).count();
        Ok(ValidationOutcome {
            rows,
            max_residual_pct,
            unreachable_rows,
            protocol_warnings,
            stages: vec![clock.stage("validation")],
        })
    }
}

/// The table columns the reproduction promises.
pub const TABLE_HEADER: &str =
    "cn,r_m,E_m_gpa,nu_obtained,nu_residual_pct,E_obtained_gpa,E_residual_pct,wall_s";

fn write_table(
    options: &RunOptions,
    mat: &MaterialConfig,
    rows: &[ValidationRow],
) -> Result<(), ExpError> {
    let mut csv = format!("{TABLE_HEADER}\n");
    for r in rows.iter().filter(|r| r.material == mat.name) {
        csv.push_str(&format!(
            "{},{:.4},{:.2},{:.4},{:.3},{:.2},{:.3},{:.3}\n",
            r.cn,
            r.r_m,
            r.e_m_gpa,
            r.nu_obtained,
            r.nu_residual_pct,
            r.e_obtained_gpa,
            r.e_residual_pct,
            r.wall_s
        ));
    }
    write_atomic(
        &options.out.join(format!("table_{}.csv", mat.name)),
        csv.as_bytes(),
    )
}
