//! `cargo xtask reproduce --quick`: the whole pipeline at small sizes, end to end.

use std::path::Path;

use crate::util::Dir;

#[test]
fn quick_reproduction_writes_every_promised_file() {
    let d = Dir::new();
    let out = d.join("reproduce");
    let configs = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs"));
    let stages = dem_exp::reproduce::reproduce(configs, &out, true, false, false, false)
        .expect("quick reproduction runs");
    assert_eq!(stages.len(), 3);
    for f in [
        "REPORT.md",
        "summary.json",
        "calibration_law.toml",
        "table3_glass.csv",
        "table4_alumina.csv",
        "fig7.csv",
        "fig7.png",
        "fig7.svg",
        "fig3_f1.png",
        "fig6_g2.svg",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let table = std::fs::read_to_string(out.join("table3_glass.csv")).unwrap();
    assert_eq!(
        table.lines().next().unwrap(),
        "cn,r_m,E_m_gpa,nu_obtained,nu_residual_pct,E_obtained_gpa,E_residual_pct,wall_s"
    );
    assert_eq!(table.lines().count(), 17, "16 cn rows");
    let fig7 = std::fs::read_to_string(out.join("fig7.csv")).unwrap();
    assert_eq!(
        fig7.lines().next().unwrap(),
        "fraction_target,fraction_actual,E_hs_lower_gpa,E_hs_upper_gpa,E_no_cracks_gpa,E_no_cracks_std_gpa,E_cracks_gpa,E_cracks_std_gpa,broken_bond_fraction,wall_s"
    );
    // Physics holds even at quick size: damage softens, and more so with more inclusions.
    let rows: Vec<Vec<f64>> = fig7
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 4);
    assert_eq!(rows[0][8], 0.0, "no damage without inclusions (one CTE)");
    for r in &rows[1..] {
        assert!(
            r[6] < r[4],
            "damaged E below undamaged at fraction {}",
            r[0]
        );
    }
    // Every stage's summary names the law it ran with, where it is, with its hash.
    let law = std::fs::canonicalize(out.join("calibration").join("calibration_law.toml")).unwrap();
    for stage in ["validation", "fig7"] {
        let s = crate::util::summary(&out.join(stage));
        assert_eq!(s["config"]["law"], crate::util::path(&law), "{stage}");
        let used = s["inputs"]
            .as_array()
            .unwrap()
            .iter()
            .find(|i| i["key"] == "law")
            .unwrap_or_else(|| panic!("{stage}: no law among the inputs"));
        assert_eq!(
            used["sha256"],
            crate::util::sha256sum(&law).as_str(),
            "{stage}"
        );
        for i in s["inputs"].as_array().unwrap() {
            let p = i["absolute"].as_str().unwrap();
            assert!(Path::new(p).is_file(), "{stage}: {p} does not exist");
        }
    }
    let report = std::fs::read_to_string(out.join("REPORT.md")).unwrap();
    assert!(
        report.contains("Table 3") && report.contains("Fig. 7") && report.contains("quick mode")
    );
    // A second run resumes: nothing is recomputed, the same files come out.
    let before = std::fs::read_to_string(out.join("calibration").join("sweep.csv")).unwrap();
    dem_exp::reproduce::reproduce(configs, &out, true, false, false, false).unwrap();
    assert_eq!(
        std::fs::read_to_string(out.join("calibration").join("sweep.csv")).unwrap(),
        before,
        "resumed, not recomputed"
    );
    assert_eq!(
        drop_wall(&std::fs::read_to_string(out.join("fig7.csv")).unwrap()),
        drop_wall(&fig7)
    );

    // A companion study beside the reproduction is reported from its typed summary: a
    // copy of the Fig. 7 summary shows the Fig. 7 rows in its section ...
    let summary = std::fs::read_to_string(out.join("fig7").join("summary.json")).unwrap();
    let coarse = d.join("fig7_coarse");
    std::fs::create_dir_all(&coarse).unwrap();
    std::fs::write(coarse.join("summary.json"), &summary).unwrap();
    dem_exp::reproduce::reproduce(configs, &out, true, false, false, false).unwrap();
    let report = std::fs::read_to_string(out.join("REPORT.md")).unwrap();
    let section = report
        .split("## Fig. 7 at 3000 elements")
        .nth(1)
        .expect("the coarse section")
        .split("\n## ")
        .next()
        .unwrap();
    let e_cracks = |row: &Vec<f64>| format!("{:.2} ± {:.2}", row[6], row[7]);
    for row in &rows {
        assert!(section.contains(&e_cracks(row)), "{section}");
    }
    // ... and one whose field was renamed (another code version) is an error naming the
    // file and the field, not a report with blanks.
    std::fs::write(
        coarse.join("summary.json"),
        summary.replace("\"e_cracks_gpa\"", "\"e_damaged_gpa\""),
    )
    .unwrap();
    let err = dem_exp::reproduce::reproduce(configs, &out, true, false, false, false)
        .expect_err("a summary without e_cracks_gpa is refused")
        .to_string();
    assert!(
        err.contains("fig7_coarse") && err.contains("e_cracks_gpa"),
        "{err}"
    );
}

/// A CSV's lines without their last field (the wall time, which a resumed run re-measures).
fn drop_wall(t: &str) -> Vec<String> {
    t.lines()
        .map(|l| l.rsplit_once(',').map_or(l, |x| x.0).to_string())
        .collect()
}
