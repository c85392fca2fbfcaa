//! The `dem` command line on the shipped kinds: sweeps that resume and shard, help, bounds, and each example config in quick mode.

use crate::util::{Dir, SMALL_SWEEP, csv_without, path};

#[test]
fn a_killed_sweep_resumes_to_the_uninterrupted_result() {
    let d = Dir::new();
    let f = d.file("sweep.toml", SMALL_SWEEP);
    let whole = d.join("whole");
    dem_ok!("run", path(&f), "--out", path(&whole));

    // Kill -9 mid-sweep, once some cases are on disk, then resume.
    let killed = d.join("killed");
    let mut child = crate::util::dem()
        .args(["run", path(&f), "--out", path(&killed), "--threads", "1"])
        .spawn()
        .unwrap();
    let cases = killed.join("cases");
    let mut finished = 0;
    for _ in 0..2000 {
        finished = std::fs::read_dir(&cases)
            .map(|r| {
                r.filter(|e| {
                    e.as_ref()
                        .is_ok_and(|e| e.path().extension().is_some_and(|x| x == "json"))
                })
                .count()
            })
            .unwrap_or(0);
        if finished >= 2 || child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let _ = child.kill();
    let _ = child.wait();
    assert!(
        finished >= 1,
        "the sweep wrote no case before it was killed"
    );
    dem_ok!("run", path(&f), "--out", path(&killed), "--resume");
    let drop = ["wall_s"];
    assert_eq!(
        csv_without(&whole.join("sweep.csv"), &drop),
        csv_without(&killed.join("sweep.csv"), &drop)
    );
    assert_eq!(
        std::fs::read_to_string(whole.join("calibration_law.toml")).unwrap(),
        std::fs::read_to_string(killed.join("calibration_law.toml")).unwrap()
    );

    // Resuming into a folder made by another experiment is refused.
    let other = d.file("other.toml", &SMALL_SWEEP.replace("seed = 3", "seed = 4"));
    let err = dem_err!("run", path(&other), "--out", path(&killed), "--resume");
    assert!(err.contains("different experiment"), "{err}");

    // So is resuming a validation after its calibration law changed: its rows would be stale.
    let v = d.file(
        "validation.toml",
        "kind = \"validation\"\nlaw = \"whole/calibration_law.toml\"\ncoordination = [6.5]\nsamples = 1\nextrapolate = true\n[sample]\nelements = 300\nseed = 11\n[[material]]\nname = \"glass\"\nyoung_modulus_gpa = 72.0\npoisson_ratio = 0.23\n",
    );
    let out = d.join("validated");
    dem_ok!("run", path(&v), "--out", path(&out));
    dem_ok!("run", path(&v), "--out", path(&out), "--resume");
    let law = whole.join("calibration_law.toml");
    let text = std::fs::read_to_string(&law).unwrap();
    std::fs::write(&law, format!("{text}\n# recalibrated\n")).unwrap();
    let err = dem_err!("run", path(&v), "--out", path(&out), "--resume");
    assert!(err.contains("different experiment"), "{err}");

    // A law with a NaN coefficient, or its ranges swapped, is refused with the file named.
    let first = text
        .lines()
        .find_map(|l| {
            l.trim()
                .strip_suffix(',')
                .filter(|v| v.parse::<f64>().is_ok())
        })
        .expect("a coefficient line");
    let nan = d.file("nan_law.toml", &text.replacen(first, "nan", 1));
    let inverse = |law: &std::path::Path| {
        dem_err!(
            "inverse",
            path(law),
            "--young-modulus-gpa",
            "72",
            "--poisson-ratio",
            "0.22",
            "--cn",
            "6.5"
        )
    };
    let err = inverse(&nan);
    assert!(
        err.contains("nan_law.toml") && err.contains("g1.0.0") && err.contains("NaN"),
        "{err}"
    );
    let mut table: toml::Table = text.parse().unwrap();
    let range = table["cn_range"].as_array_mut().unwrap();
    range.swap(0, 1);
    let swapped = d.file("swapped_law.toml", &toml::to_string(&table).unwrap());
    let err = inverse(&swapped);
    assert!(
        err.contains("swapped_law.toml") && err.contains("cn_range"),
        "{err}"
    );
}

#[test]
fn two_shards_merged_equal_one_run() {
    let d = Dir::new();
    let f = d.file("sweep.toml", SMALL_SWEEP);
    let whole = d.join("whole");
    dem_ok!("run", path(&f), "--out", path(&whole), "--threads", "2");
    let (a, b) = (d.join("shard1"), d.join("shard2"));
    let out = dem_ok!(
        "run",
        path(&f),
        "--out",
        path(&a),
        "--shard",
        "1/2",
        "--threads",
        "1"
    );
    assert!(out.contains("merge the shards"), "{out}");
    dem_ok!("run", path(&f), "--out", path(&b), "--shard", "2/2");
    let merged = d.join("merged");
    dem_ok!(
        "merge",
        path(&f),
        "--out",
        path(&merged),
        path(&a),
        path(&b)
    );
    let drop = ["wall_s"];
    assert_eq!(
        csv_without(&whole.join("sweep.csv"), &drop),
        csv_without(&merged.join("sweep.csv"), &drop)
    );
    assert_eq!(
        std::fs::read_to_string(whole.join("calibration_law.toml")).unwrap(),
        std::fs::read_to_string(merged.join("calibration_law.toml")).unwrap()
    );
}

#[test]
fn bounds_match_the_hashin_shtrikman_formulas() {
    let out = dem_ok!(
        "bounds",
        "--matrix",
        "72,0.23",
        "--inclusion",
        "340,0.24",
        "--fraction",
        "0.15,0.30,0.45"
    );
    // The Hashin–Shtrikman formulas evaluated independently (Python, double precision), GPa.
    let exact = [
        (87.560_373_957_421_1, 97.854_879_172_830_03),
        (106.893_594_421_411_5, 127.183_348_208_93),
        (131.562_744_132_046, 160.737_584_816_331_2),
    ];
    let rows: Vec<Vec<f64>> = out
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 3);
    for (row, (lo, hi)) in rows.iter().zip(exact) {
        assert!(
            (row[5] / lo - 1.0).abs() < 1e-9 && (row[6] / hi - 1.0).abs() < 1e-9,
            "{row:?}"
        );
    }
    let err = dem_err!(
        "bounds",
        "--matrix",
        "72,0.23",
        "--inclusion",
        "340,0.24",
        "--fraction",
        "1.5"
    );
    assert!(err.contains("[0, 1]"), "{err}");
}

#[test]
fn every_command_has_help_with_an_example() {
    for cmd in ["run", "merge", "sample", "bounds", "inverse", "bench"] {
        let out = dem_ok!(cmd, "--help");
        assert!(out.contains("Example: dem"), "{cmd}: {out}");
    }
}

#[test]
fn the_tensile_config_calibrates_directly_and_writes_its_sample() {
    let d = Dir::new();
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/tensile.toml");
    let out = dem_ok!("run", config, "--quick", "--out", path(&d.join("t")));
    assert!(out.contains("tensile test: E_M = 72.0"), "{out}");
    let result: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("t").join("result.json")).unwrap())
            .unwrap();
    // Direct calibration: ν to its 1e-3 tolerance, E exact by linearity (checked by the final solve).
    assert!((result["poisson_ratio"].as_f64().unwrap() / 0.23 - 1.0).abs() <= 1.001e-3);
    assert!((result["young_modulus_gpa"].as_f64().unwrap() / 72.0 - 1.0).abs() < 1e-6);
    let vtp = std::fs::read_to_string(d.join("t").join("sample.vtp")).unwrap();
    assert!(vtp.contains("axial_force_n") && vtp.contains("<VTKFile"));
    let spheres = std::fs::read_to_string(d.join("t").join("sample_spheres.vtp")).unwrap();
    assert!(
        spheres.contains(r#"Name="displacement" NumberOfComponents="3""#)
            && spheres.contains(r#"Name="rotation_rad" NumberOfComponents="3""#)
    );

    let out = dem_ok!("sample", config, "--out", path(&d.join("s")));
    assert!(out.contains("5000 elements"), "{out}");
    let header = std::fs::read_to_string(d.join("s").join("elements.csv")).unwrap();
    assert!(
        header.starts_with("id,x_m,y_m,z_m,radius_m,phase"),
        "{}",
        &header[..40]
    );
}

#[test]
fn the_cooling_config_runs_explicitly_in_quick_mode() {
    let d = Dir::new();
    let configs = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs");
    let cal = d.join("cal");
    dem_ok!(
        "run",
        &format!("{configs}/calibration.toml"),
        "--quick",
        "--out",
        path(&cal)
    );
    let law = cal.join("calibration_law.toml");
    let inverse = dem_ok!(
        "inverse",
        path(&law),
        "--young-modulus-gpa",
        "72",
        "--poisson-ratio",
        "0.23",
        "--cn",
        "6"
    );
    assert!(
        inverse.contains("r_m = ") && inverse.contains("E_m = "),
        "{inverse}"
    );
    let out = d.join("cool");
    let line = dem_ok!(
        "run",
        &format!("{configs}/cooling.toml"),
        "--quick",
        "--law",
        path(&law),
        "--out",
        path(&out)
    );
    assert!(line.contains("f = 0.") && line.contains("GPa"), "{line}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let case = &summary["result"]["cases"][0];
    let broken = case["broken_by_class"].as_array().unwrap();
    assert_eq!(broken[1], 0, "no alumina bond breaks");
    assert!(
        broken[0].as_u64().unwrap() + broken[2].as_u64().unwrap() > 0,
        "cooling cracks the glass"
    );
    assert!(case["e_cracks_gpa"].as_f64().unwrap() < case["e_no_cracks_gpa"].as_f64().unwrap());
}

#[test]
fn the_sample_config_builds_and_writes_a_sample() {
    let d = Dir::new();
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/sample.toml");
    let out = dem_ok!("run", config, "--out", path(&d.join("s")));
    assert!(out.contains("sample:") && out.contains("cn 6.000"), "{out}");
    for f in [
        "elements.csv",
        "bonds.csv",
        "sample.vtp",
        "summary.json",
        "report.md",
    ] {
        assert!(d.join("s").join(f).is_file(), "{f} missing");
    }
    // A sample made elsewhere, read back from the CSV files just written.
    let again = d.file(
        "again.toml",
        &format!(
            "kind = \"sample\"\n[sample]\nelements_csv = \"{}\"\nbonds_csv = \"{}\"\n",
            path(&d.join("s").join("elements.csv")),
            path(&d.join("s").join("bonds.csv"))
        ),
    );
    let out2 = dem_ok!("run", path(&again), "--out", path(&d.join("s2")));
    assert!(out2.contains("cn 6.000"), "{out2}");
    assert_eq!(
        std::fs::read_to_string(d.join("s").join("bonds.csv")).unwrap(),
        std::fs::read_to_string(d.join("s2").join("bonds.csv")).unwrap()
    );
    let broken = d.file("broken.csv", "id,x_m,y_m,z_m,phase\n0,0,0,0,0\n");
    let bad = d.file(
        "bad.toml",
        &format!(
            "kind = \"sample\"\n[sample]\nelements_csv = \"{}\"\nbonds_csv = \"{}\"\n",
            path(&broken),
            path(&d.join("s").join("bonds.csv"))
        ),
    );
    let err = dem_err!("run", path(&bad), "--out", path(&d.join("s3")));
    assert!(err.contains("radius_m"), "a missing column is named: {err}");
    assert!(!d.join("s3").exists(), "a refused sample leaves no folder");

    // One bonded element moved 1000 m away is refused, with the file and element named.
    let text = std::fs::read_to_string(d.join("s").join("elements.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let header = lines.iter().position(|l| l.contains("x_m")).unwrap();
    let x = lines[header].split(',').position(|c| c == "x_m").unwrap();
    let mut fields: Vec<String> = lines[header + 1].split(',').map(String::from).collect();
    fields[x] = format!("{}", fields[x].parse::<f64>().unwrap() + 1000.0);
    lines[header + 1] = fields.join(",");
    let moved = d.file("moved.csv", &(lines.join("\n") + "\n"));
    let far = d.file(
        "far.toml",
        &format!(
            "kind = \"sample\"\n[sample]\nelements_csv = \"{}\"\nbonds_csv = \"{}\"\n",
            path(&moved),
            path(&d.join("s").join("bonds.csv"))
        ),
    );
    let err = dem_err!("run", path(&far), "--out", path(&d.join("s4")));
    assert!(
        err.contains("moved.csv") && err.contains("element 0") && err.contains("outside"),
        "{err}"
    );
    assert!(!d.join("s4").exists(), "a refused sample leaves no folder");
    // `dem check` reads the sample as a run would.
    let err = dem_err!("check", path(&far));
    assert!(err.contains("moved.csv"), "{err}");
}

#[test]
fn the_periodic_protocol_calibrates_and_validates_in_quick_mode() {
    let d = Dir::new();
    let configs = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs");
    let cal = d.join("cal");
    dem_ok!(
        "run",
        &format!("{configs}/calibration_periodic.toml"),
        "--quick",
        "--out",
        path(&cal)
    );
    let law = cal.join("calibration_law.toml");
    let text = std::fs::read_to_string(&law).unwrap();
    assert!(
        text.contains("periodic cell"),
        "the law records its protocol: {text}"
    );
    let out = d.join("val");
    let line = dem_ok!(
        "run",
        &format!("{configs}/validation_periodic.toml"),
        "--quick",
        "--law",
        path(&law),
        "--out",
        path(&out)
    );
    assert!(line.contains("validation"), "{line}");

    // Fig. 7 on free periodic cells: cooling cracks them and softens them.
    let fig7 = d.join("fig7");
    dem_ok!(
        "run",
        &format!("{configs}/fig7_periodic.toml"),
        "--quick",
        "--law",
        path(&law),
        "--out",
        path(&fig7)
    );
    let csv = std::fs::read_to_string(fig7.join("fig7.csv")).unwrap();
    for row in csv.lines().skip(2) {
        let v: Vec<f64> = row.split(',').map(|x| x.parse().unwrap()).collect();
        assert!(
            v[8] > 0.0 && v[6] < v[4],
            "no damage or no softening: {row}"
        );
    }
    // The explicit solver cools a free periodic cell too: it cracks and softens it.
    let explicit = d.join("explicit");
    dem_ok!(
        "run",
        &format!("{configs}/cooling_periodic.toml"),
        "--quick",
        "--law",
        path(&law),
        "--out",
        path(&explicit)
    );
    let csv = std::fs::read_to_string(explicit.join("fig7.csv")).unwrap();
    let row: Vec<f64> = csv
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .map(|x| x.parse().unwrap())
        .collect();
    assert!(
        row[8] > 0.0 && row[6] < row[4],
        "no damage or no softening: {csv}"
    );

    // A periodic cell has no faces to pull, and a box is not a periodic cell.
    let bad = d.file(
        "bad.toml",
        &SMALL_SWEEP.replace("elements = 300", "elements = 300\nshape = \"periodic\""),
    );
    let err = dem_err!("run", path(&bad), "--out", path(&d.join("bad")));
    assert!(err.contains("shape") && err.contains("periodic"), "{err}");
    let bad = d.file(
        "bad2.toml",
        &format!("{SMALL_SWEEP}[test]\nprotocol = \"periodic\"\n"),
    );
    let err = dem_err!("run", path(&bad), "--out", path(&d.join("bad2")));
    assert!(
        err.contains("bad2.toml:") && err.contains("test.protocol"),
        "{err}"
    );
}
