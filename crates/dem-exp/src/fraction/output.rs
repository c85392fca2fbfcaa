//! What the study reads and writes besides its cases: measured moduli to compare with,
//! the Fig. 7 table and figure.

use super::*;

pub(super) fn read_experimental(path: &Path) -> Result<Vec<(f64, f64, f64)>, ExpError> {
    let file = std::fs::File::open(path).map_err(|e| ExpError::io(path, e))?;
    let t = dem_domain::io::csv::read_table(file, "experimental data").map_err(|source| {
        ExpError::MeasurementFile {
            path: path.to_path_buf(),
            source,
        }
    })?;
    let csv = |line: usize, problem| ExpError::Csv {
        path: path.to_path_buf(),
        line,
        problem,
    };
    let col = |name: &str| t.header.iter().position(|c| c == name);
    let (Some(fc), Some(ec)) = (col("fraction"), col("young_modulus_gpa")) else {
        return Err(csv(
            t.header_line,
            CsvProblem::MissingColumn {
                found: t.header.join(","),
            },
        ));
    };
    let sc = col("std_gpa");
    let mut out = vec![];
    for (line, v) in &t.rows {
        let num = |k: usize| -> Result<f64, ExpError> {
            v[k].trim()
                .parse()
                .ok()
                .filter(|x: &f64| x.is_finite())
                .ok_or_else(|| {
                    csv(
                        *line,
                        CsvProblem::NotANumber {
                            column: k + 1,
                            name: t.header[k].clone(),
                            value: v[k].clone(),
                        },
                    )
                })
        };
        out.push((num(fc)?, num(ec)?, sc.map(num).transpose()?.unwrap_or(0.0)));
    }
    Ok(out)
}

/// The Fig. 7 column names the reproduction promises.
pub const FIG7_HEADER: &str = "fraction_target,fraction_actual,E_hs_lower_gpa,E_hs_upper_gpa,E_no_cracks_gpa,E_no_cracks_std_gpa,E_cracks_gpa,E_cracks_std_gpa,broken_bond_fraction,wall_s";

pub(super) fn write_outputs(
    out: &Path,
    rows: &[Fig7Row],
    cases: &[FractionCase],
    experimental: &[(f64, f64, f64)],
    m: Isotropic,
    i: Isotropic,
) -> Result<(), ExpError> {
    let mut csv = format!("{FIG7_HEADER}\n");
    for r in rows {
        csv.push_str(&format!(
            "{},{:.4},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.5},{:.2}\n",
            r.fraction_target,
            r.fraction_actual,
            r.e_hs_lower_gpa,
            r.e_hs_upper_gpa,
            r.e_no_cracks_gpa,
            r.e_no_cracks_std_gpa,
            r.e_cracks_gpa,
            r.e_cracks_std_gpa,
            r.broken_bond_fraction,
            r.wall_s
        ));
    }
    write_atomic(&out.join("fig7.csv"), csv.as_bytes())?;
    let mut damage = String::from(
        "fraction_target,sample,temperature_c,broken_matrix,broken_inclusion,broken_interface\n",
    );
    for c in cases {
        for (t, [a, b, d]) in &c.damage_history {
            damage.push_str(&format!(
                "{},{},{t:.3},{a},{b},{d}\n",
                c.fraction_target, c.sample
            ));
        }
    }
    write_atomic(&out.join("damage_history.csv"), damage.as_bytes())?;
    damage_figure(out, cases)?;

    let hs = |lower: bool| {
        (0..=60).map(|k| k as f64 / 100.0).map(move |f| {
            let b = hashin_shtrikman(m, i, f);
            (
                f,
                if lower {
                    b.lower.young_modulus
                } else {
                    b.upper.young_modulus
                } / 1e9,
            )
        })
    };
    let mut series = vec![
        Series::new(
            "HS⁻: Hashin–Shtrikman lower bound (matrix around inclusions)",
            Mark::Dashed,
            hs(true),
        ),
        Series::new(
            "HS⁺: Hashin–Shtrikman upper bound (inclusion phase as matrix)",
            Mark::Dashed,
            hs(false),
        ),
        Series {
            name: "DEM without cracks".into(),
            points: rows
                .iter()
                .map(|r| (r.fraction_actual, r.e_no_cracks_gpa, r.e_no_cracks_std_gpa))
                .collect(),
            // Open rings, larger: at f = 0 the damaged point falls on this one.
            mark: Mark::OpenErrorBars,
            group: None,
        },
        Series {
            name: "DEM with cracks".into(),
            points: rows
                .iter()
                .map(|r| (r.fraction_actual, r.e_cracks_gpa, r.e_cracks_std_gpa))
                .collect(),
            mark: Mark::ErrorBars,
            group: None,
        },
    ];
    let note = if experimental.is_empty() {
        Some("no experimental data given".to_string())
    } else {
        series.push(Series {
            name: "experimental".into(),
            points: experimental.to_vec(),
            mark: Mark::ErrorBars,
            group: None,
        });
        None
    };
    Chart {
        title: "Fig. 7 — Young's modulus against inclusion fraction".into(),
        x_label: "inclusion volume fraction".into(),
        y_label: "Young's modulus E (GPa)".into(),
        series,
        note,
    }
    .save(&out.join("fig7"))
}

/// `damage.png/.svg`: the cumulative broken bonds of each class against temperature, for
/// the first sample of each fraction (every case of a run with at most four).
fn damage_figure(out: &Path, cases: &[FractionCase]) -> Result<(), ExpError> {
    let shown: Vec<&FractionCase> = cases
        .iter()
        .filter(|c| cases.len() <= 4 || c.sample == 0)
        .collect();
    let mut series = vec![];
    for (k, c) in shown.iter().enumerate() {
        let Some(&(t_end, _)) = c.damage_history.last() else {
            continue;
        };
        for (class, name) in [(0, "matrix"), (2, "interface"), (1, "inclusion")] {
            if c.broken_by_class[class] == 0 && class == 1 {
                continue;
            }
            // A step at each event: the count holds until the next one.
            let mut points = vec![];
            let mut last = 0;
            if let Some(&(t0, _)) = c.damage_history.first() {
                points.push((t0, 0.0));
            }
            for &(t, counts) in &c.damage_history {
                points.push((t, last as f64));
                points.push((t, counts[class] as f64));
                last = counts[class];
            }
            points.push((t_end, last as f64));
            let label = if shown.len() > 1 {
                format!("{name}, f = {:.2} #{}", c.fraction_target, c.sample)
            } else {
                name.to_string()
            };
            let mark = if k % 2 == 0 { Mark::Line } else { Mark::Dashed };
            series.push(Series::new(label, mark, points).in_group(class));
        }
    }
    let note = series.is_empty().then(|| "no bond broke".to_string());
    Chart {
        title: "Broken bonds by class during the temperature change".into(),
        x_label: "temperature (°C)".into(),
        y_label: "broken bonds (cumulative)".into(),
        series,
        note,
    }
    .save(&out.join("damage"))
}

#[cfg(test)]
mod tests {
    use super::read_experimental;

    #[test]
    fn experimental_data_is_read_by_the_sample_csv_rules() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("measured.csv");
        let text =
            "\u{feff}# measured\nfraction;young_modulus_gpa;std_gpa\n0,1;\"180\";2.5\n0.3;200;3\n";
        std::fs::write(&path, text).unwrap();
        // `;` delimited, so `0,1` is one field, and not a number.
        let err = read_experimental(&path).unwrap_err().to_string();
        assert!(
            err.contains("measured.csv:3:") && err.contains("(fraction)"),
            "{err}"
        );
        std::fs::write(&path, text.replace("0,1", "0.1")).unwrap();
        assert_eq!(
            read_experimental(&path).unwrap(),
            vec![(0.1, 180.0, 2.5), (0.3, 200.0, 3.0)]
        );
        std::fs::write(&path, "fraction,young_modulus_gpa\n0.1\n").unwrap();
        let err = read_experimental(&path).unwrap_err().to_string();
        assert!(err.contains("line 2") && err.contains("1 fields"), "{err}");
    }
}
