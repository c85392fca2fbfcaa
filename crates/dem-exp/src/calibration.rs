//! The calibration sweep (the paper's Tab. 2 grid) and the laws fitted to it.
//!
//! A case is one (sample, cn): the k-th packing bonded to cn, then a static tensile test for
//! every (E_m, r_m) of the grid, each on its own assembled model. The first E_m of each r_m
//! is solved from the affine guess; the next ones start from the field of the one before
//! (on cubes), which is their exact answer if E_M ∝ E_m holds: CG accepts it when it meets
//! the tolerance on the new model's system and iterates otherwise, so the proportionality is
//! still checked on every test, at the cost of an assembly and a residual instead of a
//! multigrid set-up and 20–50 iterations. Cases are stored one file each and can be resumed
//! and sharded.

use std::collections::BTreeMap;
use std::sync::Mutex;
use std::time::Instant;

use dem_beam::BeamMaterial;
use dem_calib::{CalibrationFits, CalibrationLaw, CalibrationPoint, Provenance, calibrate};
use dem_domain::Sample;
use serde::{Deserialize, Serialize};

use crate::config::{CN_DEFINITION, SampleConfig, Source, TestConfig, check_cn, spelling};
use crate::run::{RunOptions, StageTime, Stopwatch, run_cases};
use crate::samples::{self, SampleInfo};
use crate::store::{write_atomic, write_json};
use crate::{Allowed, ExpError};

/// A calibration experiment file.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationExperiment {
    /// Free text.
    #[serde(default)]
    pub description: Option<String>,
    /// How samples are made (its `coordination` is ignored: the sweep sets cn).
    #[serde(default)]
    pub sample: SampleConfig,
    /// The tensile test.
    #[serde(default)]
    pub test: TestConfig,
    /// The grid.
    pub sweep: SweepConfig,
}

/// The Tab. 2 grid.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepConfig {
    /// Beam Young's moduli E_m, GPa.
    pub young_modulus_gpa: Vec<f64>,
    /// Radius ratios r_m.
    pub radius_ratio: Vec<f64>,
    /// Coordination numbers.
    pub coordination: Vec<f64>,
    /// Random samples per grid point.
    pub samples: usize,
}

/// One tensile test of a case.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TestRecord {
    /// E_m, GPa.
    pub micro_young_modulus_gpa: f64,
    /// r_m.
    pub radius_ratio: f64,
    /// Measured E_M, GPa.
    pub young_modulus_gpa: f64,
    /// Measured ν_M.
    pub poisson_ratio: f64,
    /// CG iterations.
    pub iterations: usize,
    /// Final relative residual.
    pub residual: f64,
    /// Wall time of the solve, s.
    pub wall_s: f64,
}

/// One finished case.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CaseResult {
    /// Sample index in the series.
    pub sample: u32,
    /// The sample made.
    pub info: SampleInfo,
    /// Its tests.
    pub tests: Vec<TestRecord>,
    /// Wall time of the case, s.
    pub wall_s: f64,
}

/// What a calibration run produced.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CalibrationOutcome {
    /// The law (None when this shard did not have every case).
    pub law: Option<CalibrationLaw>,
    /// The fits behind it.
    pub fits: Option<CalibrationFits>,
    /// Number of tensile tests in the store.
    pub tests: usize,
    /// Largest relative deviation from E_M ∝ E_m over the sweep (NaN without the law).
    #[serde(deserialize_with = "crate::store::nan_if_null")]
    pub linearity_deviation: f64,
    /// Σ of the cases' wall times, s: the sweep's compute time even when it was resumed.
    pub case_seconds: f64,
    /// Stage times.
    pub stages: Vec<StageTime>,
}

impl CalibrationExperiment {
    /// Checks the file's values.
    pub fn validate(&self, source: &Source) -> Result<(), ExpError> {
        self.sample.validate(source, "sample")?;
        self.sample.refuse_imported(source, "calibration")?;
        self.test.resolve_specimen(source, "test", &self.sample)?;
        let s = &self.sweep;
        source.distinct(
            "sweep.young_modulus_gpa",
            "beam modulus",
            &s.young_modulus_gpa,
            9,
        )?;
        source.distinct("sweep.radius_ratio", "radius ratio", &s.radius_ratio, 12)?;
        source.distinct(
            "sweep.coordination",
            "coordination number",
            &s.coordination,
            2,
        )?;
        let enough =
            |key: &str, what, given, min, reason| source.at_least(key, what, given, min, reason);
        enough(
            "sweep.young_modulus_gpa",
            "beam moduli",
            s.young_modulus_gpa.len(),
            1,
            None,
        )?;
        for &e in &s.young_modulus_gpa {
            source.check(
                "sweep.young_modulus_gpa",
                "beam modulus",
                e,
                " GPa",
                Allowed::Positive,
                None,
            )?;
        }
        enough(
            "sweep.radius_ratio",
            "radius ratios",
            s.radius_ratio.len(),
            4,
            Some("f1 and f2 are cubics"),
        )?;
        for &r in &s.radius_ratio {
            source.check(
                "sweep.radius_ratio",
                "radius ratio",
                r,
                "",
                crate::config::BEAM_RADIUS_RATIO,
                Some(crate::config::BEAM_RADIUS_RATIO_REASON),
            )?;
        }
        enough(
            "sweep.coordination",
            "coordination numbers",
            s.coordination.len(),
            5,
            Some("g1 has four parameters"),
        )?;
        for &cn in &s.coordination {
            check_cn(source, "sweep.coordination", cn)?;
        }
        enough(
            "sweep.samples",
            "samples per grid point",
            s.samples,
            1,
            None,
        )?;
        Ok(())
    }

    /// Runs the sweep and fits the laws.
    pub fn run(
        &self,
        source: &Source,
        options: &RunOptions,
    ) -> Result<CalibrationOutcome, ExpError> {
        let clock = Stopwatch::start();
        let specimen = self.test.resolve_specimen(source, "test", &self.sample)?;
        let cases: Vec<(u32, f64)> = (0..self.sweep.samples as u32)
            .flat_map(|k| self.sweep.coordination.iter().map(move |&cn| (k, cn)))
            .collect();
        let packings: Mutex<BTreeMap<u32, Sample>> = Mutex::new(BTreeMap::new());
        let packing = |k: u32| -> Result<Sample, ExpError> {
            if let Some(s) = packings.lock().expect("no poisoned lock").get(&k) {
                return Ok(s.clone());
            }
            let s = samples::pack(&self.sample, k as u64)?;
            packings
                .lock()
                .expect("no poisoned lock")
                .insert(k, s.clone());
            Ok(s)
        };
        let (results, complete) = run_cases(
            options,
            &cases,
            |&(k, cn)| format!("sample{k}_cn{cn:05.2}"),
            |&(k, cn)| {
                let start = Instant::now();
                let mut sample = packing(k)?;
                let info = samples::bond(&mut sample, cn, self.sample.seed + k as u64)?;
                let mut tests = vec![];
                for &r in &self.sweep.radius_ratio {
                    let mut earlier = None;
                    for &em in &self.sweep.young_modulus_gpa {
                        let material = BeamMaterial::elastic(em * 1e9, r);
                        let (result, field) =
                            specimen.measure_from(&sample, &[material], earlier.as_ref())?;
                        earlier = field;
                        tests.push(TestRecord {
                            micro_young_modulus_gpa: em,
                            radius_ratio: r,
                            young_modulus_gpa: result.young_modulus / 1e9,
                            poisson_ratio: result.poisson_ratio,
                            iterations: result.iterations,
                            residual: result.residual,
                            wall_s: result.wall_seconds,
                        });
                    }
                }
                Ok(CaseResult {
                    sample: k,
                    info,
                    tests,
                    wall_s: start.elapsed().as_secs_f64(),
                })
            },
            "calibration",
        )?;
        let mut stages = vec![clock.stage("sweep")];
        let results: Vec<CaseResult> = results.into_iter().flatten().collect();
        write_sweep_csv(options, &results)?;
        let points: Vec<CalibrationPoint> = results
            .iter()
            .flat_map(|c| {
                c.tests.iter().map(move |t| CalibrationPoint {
                    cn: c.info.target_cn,
                    micro_young_modulus: t.micro_young_modulus_gpa * 1e9,
                    radius_ratio: t.radius_ratio,
                    young_modulus: t.young_modulus_gpa * 1e9,
                    poisson_ratio: t.poisson_ratio,
                    sample: c.sample,
                })
            })
            .collect();
        let tests = points.len();
        let case_seconds = results.iter().map(|c| c.wall_s).sum::<f64>();
        if !complete {
            return Ok(CalibrationOutcome {
                law: None,
                fits: None,
                tests,
                linearity_deviation: f64::NAN,
                case_seconds,
                stages,
            });
        }
        let provenance = Provenance {
            protocol: self.test.describe(self.sample.shape),
            cn_definition: CN_DEFINITION.into(),
            packing: format!(
                "{} of {} elements, radii uniform with max/min {:.4}, FIRE jamming (dem-domain), bonds to the closest pairs",
                spelling(&self.sample.shape),
                self.sample.elements,
                self.sample.radius_max_over_min
            ),
            elements_per_sample: self.sample.elements,
            samples_per_point: self.sweep.samples,
            seeds: (0..self.sweep.samples as u64)
                .map(|k| self.sample.seed + k)
                .collect(),
            code_version: crate::VERSION.into(),
        };
        let (law, fits) = calibrate(&points, provenance)?;
        let linearity_deviation = fits
            .per_cn
            .iter()
            .map(|f| f.linearity_deviation)
            .fold(0.0, f64::max);
        crate::law_file::write(&options.out.join("calibration_law.toml"), &law)?;
        write_json(&options.out.join("fits.json"), &fits)?;
        figures(&options.out, &results, &law, &fits)?;
        stages.push(clock.stage("fits"));
        Ok(CalibrationOutcome {
            law: Some(law),
            fits: Some(fits),
            tests,
            linearity_deviation,
            case_seconds,
            stages,
        })
    }
}

fn write_sweep_csv(options: &RunOptions, results: &[CaseResult]) -> Result<(), ExpError> {
    let mut csv = String::from(
        "sample,seed,cn_target,cn,elements,bonds,E_m_gpa,r_m,E_M_gpa,nu_M,iterations,residual,wall_s\n",
    );
    for c in results {
        for t in &c.tests {
            csv.push_str(&format!(
                "{},{},{},{},{},{},{},{},{},{},{},{:e},{:.4}\n",
                c.sample,
                c.info.seed,
                c.info.target_cn,
                c.info.cn,
                c.info.elements,
                c.info.bonds,
                t.micro_young_modulus_gpa,
                t.radius_ratio,
                t.young_modulus_gpa,
                t.poisson_ratio,
                t.iterations,
                t.residual,
                t.wall_s
            ));
        }
    }
    write_atomic(&options.out.join("sweep.csv"), csv.as_bytes())
}

/// The paper's Figs. 3–6 from the sweep and the fitted law.
pub fn figures(
    out: &std::path::Path,
    results: &[CaseResult],
    law: &CalibrationLaw,
    fits: &CalibrationFits,
) -> Result<(), ExpError> {
    use crate::plot::{Chart, Mark, Series};
    use dem_calib::fit::{cubic, tanh_law};
    let curve = |f: &dyn Fn(f64) -> f64, lo: f64, hi: f64| -> Vec<(f64, f64)> {
        (0..=60)
            .map(|k| lo + (hi - lo) * k as f64 / 60.0)
            .map(|x| (x, f(x)))
            .collect()
    };
    let [r_lo, r_hi] = law.radius_ratio_range;
    let shown: Vec<f64> = {
        let cns: Vec<f64> = fits.per_cn.iter().map(|f| f.cn).collect();
        let pick = [
            0,
            cns.len() / 4,
            cns.len() / 2,
            3 * cns.len() / 4,
            cns.len() - 1,
        ];
        let mut v: Vec<f64> = pick.iter().map(|&i| cns[i]).collect();
        v.dedup();
        v
    };
    // Fig. 3: ν_M against r_m, data and f1, for a few cn.
    let mut series = vec![];
    for (g, &cn) in shown.iter().enumerate() {
        let f = fits
            .per_cn
            .iter()
            .find(|f| f.cn == cn)
            .expect("shown cn is fitted");
        let c = [
            f.f1.params[0],
            f.f1.params[1],
            f.f1.params[2],
            f.f1.params[3],
        ];
        series.push(
            Series::new(
                format!("f1, cn = {cn}"),
                Mark::Line,
                curve(&|r| cubic(&c, r), r_lo, r_hi),
            )
            .in_group(g),
        );
        let pts = results
            .iter()
            .filter(|c| c.info.target_cn == cn)
            .flat_map(|c| c.tests.iter().map(|t| (t.radius_ratio, t.poisson_ratio)));
        series.push(Series::new(format!("data, cn = {cn}"), Mark::Points, pts).in_group(g));
    }
    Chart {
        title: "Fig. 3 — ν_M = f1(r_m)".into(),
        x_label: "radius ratio r_m".into(),
        y_label: "macroscopic Poisson's ratio ν_M".into(),
        series,
        note: None,
    }
    .save(&out.join("fig3_f1"))?;

    // Fig. 4: E_M against r_m at one cn (the paper's cn = 6), every E_m.
    let cn4 = fits
        .per_cn
        .iter()
        .map(|f| f.cn)
        .min_by(|a, b| (a - 6.0).abs().total_cmp(&(b - 6.0).abs()))
        .expect("fits exist");
    let f = fits
        .per_cn
        .iter()
        .find(|f| f.cn == cn4)
        .expect("cn4 fitted");
    let c = [
        f.f2.params[0],
        f.f2.params[1],
        f.f2.params[2],
        f.f2.params[3],
    ];
    let mut moduli: Vec<f64> = results
        .iter()
        .flat_map(|c| c.tests.iter().map(|t| t.micro_young_modulus_gpa))
        .collect();
    moduli.sort_by(f64::total_cmp);
    moduli.dedup();
    let mut series = vec![];
    for (g, &em) in moduli.iter().enumerate() {
        series.push(
            Series::new(
                format!("f2, E_m = {em} GPa"),
                Mark::Line,
                curve(&|r| em * cubic(&c, r), r_lo, r_hi),
            )
            .in_group(g),
        );
        let pts = results
            .iter()
            .filter(|c| c.info.target_cn == cn4)
            .flat_map(|c| {
                c.tests
                    .iter()
                    .filter(|t| t.micro_young_modulus_gpa == em)
                    .map(|t| (t.radius_ratio, t.young_modulus_gpa))
            });
        series.push(Series::new(format!("data, E_m = {em} GPa"), Mark::Points, pts).in_group(g));
    }
    Chart {
        title: format!("Fig. 4 — E_M = f2(E_m, r_m) at cn = {cn4}"),
        x_label: "radius ratio r_m".into(),
        y_label: "macroscopic Young's modulus E_M (GPa)".into(),
        series,
        note: None,
    }
    .save(&out.join("fig4_f2"))?;

    // Figs. 5 and 6: coefficients against cn, data and g laws.
    let (cn_lo, cn_hi) = (law.cn_range[0], law.cn_range[1]);
    for (fig, name, law_rows, which) in [(5, "f1", &law.g1, 1), (6, "f2", &law.g2, 2)] {
        let mut series = vec![];
        for (k, coef) in ["a", "b", "c", "d"].iter().enumerate() {
            let p = law_rows[k];
            let g = move |cn: f64| {
                if which == 1 {
                    tanh_law(&p, cn)
                } else {
                    cubic(&p, cn)
                }
            };
            series.push(
                Series::new(
                    format!("g{which} for {coef}{which}"),
                    Mark::Line,
                    curve(&g, cn_lo, cn_hi),
                )
                .in_group(k),
            );
            let pts = fits.per_cn.iter().map(|f| {
                (
                    f.cn,
                    if which == 1 {
                        f.f1.params[k]
                    } else {
                        f.f2.params[k]
                    },
                )
            });
            series
                .push(Series::new(format!("{coef}{which} per cn"), Mark::Points, pts).in_group(k));
        }
        let kind = if which == 1 {
            "A + B tanh(C (cn − 7) + D)"
        } else {
            "A + B cn + C cn² + D cn³"
        };
        Chart {
            title: format!("Fig. {fig} — coefficients of {name} against cn: {kind}"),
            x_label: "coordination number cn".into(),
            y_label: "coefficient".into(),
            series,
            note: None,
        }
        .save(&out.join(format!("fig{fig}_g{which}")))?;
    }
    Ok(())
}
