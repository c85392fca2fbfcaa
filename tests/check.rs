//! `dem check` and the memory estimate: a file is checked without running, and a run that
//! cannot fit is refused with its estimate before anything is computed or written.

use std::path::{Path, PathBuf};

use crate::util::{Dir, path};

const CONFIGS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs");

#[test]
fn check_prints_what_a_run_would_use_and_writes_nothing() {
    let d = Dir::new();
    let config = format!("{CONFIGS}/tensile.toml");
    let out = dem_ok!("check", &config);
    for part in [
        "a tensile experiment, valid",
        "experiment = ",
        "sha256",
        "memory: about",
        "run time: about",
        "resolved configuration",
        "\"elements\": 5000",
    ] {
        assert!(out.contains(part), "{part:?} missing from:\n{out}");
    }
    // Quick mode is checked as it would run: smaller samples.
    let quick = dem_ok!("check", &config, "--quick");
    assert!(!quick.contains("\"elements\": 5000"), "{quick}");
    assert!(std::fs::read_dir(&d.path).unwrap().next().is_none());
}

#[test]
fn a_run_that_cannot_fit_is_refused_before_it_starts() {
    let d = Dir::new();
    // 10⁹ elements: terabytes.
    let huge = d.file(
        "huge.toml",
        "kind = \"sample\"\n[sample]\nelements = 1000000000\ncoordination = 6.0\n",
    );
    let out = d.join("huge_out");
    let err = dem_err!("run", path(&huge), "--out", path(&out));
    assert!(
        err.contains("huge.toml") && err.contains("GB") && err.contains("1.000e9 elements"),
        "{err}"
    );
    assert!(!out.exists(), "a refused run leaves no folder");
    let err = dem_err!("check", path(&huge));
    assert!(err.contains("--max-memory-gb"), "{err}");
    let err = dem_err!("sample", path(&huge), "--out", path(&out));
    assert!(err.contains("1.000e9 elements") && !out.exists(), "{err}");

    // A 1 µm inclusion at 30 % of a sample of 0.1 mm elements: billions of inclusions.
    let tiny = d.file(
        "tiny.toml",
        "kind = \"sample\"\n[sample]\nelements = 3000\ncoordination = 6.0\n[inclusion]\ndiameter_um = 1.0\nvolume_fraction = 0.3\n",
    );
    let err = dem_err!("run", path(&tiny), "--out", path(&d.join("tiny_out")));
    assert!(err.contains("inclusions") && err.contains("GB"), "{err}");

    // The limit is the user's to set: a small run under a tiny limit is refused, and a
    // limit that is not a positive number is an error naming the option.
    let small = format!("{CONFIGS}/sample.toml");
    let err = dem_err!(
        "run",
        &small,
        "--out",
        path(&d.join("small")),
        "--max-memory-gb",
        "0.001"
    );
    assert!(err.contains("0.0 GB it may use"), "{err}");
    let err = dem_err!("check", &small, "--max-memory-gb", "-2");
    assert!(err.contains("--max-memory-gb"), "{err}");
    dem_ok!("check", &small, "--max-memory-gb", "8");
}

#[test]
fn a_flag_the_kind_would_ignore_is_refused_before_it_starts() {
    let d = Dir::new();
    let refused = |config: &Path, flags: &[&str], flag: &str| {
        let out = d.join("out");
        let mut args = vec!["run", path(config), "--out", path(&out)];
        args.extend(flags);
        let run = crate::util::run(&args);
        let err = String::from_utf8_lossy(&run.stderr).into_owned();
        assert!(!run.status.success(), "{flags:?} accepted");
        assert!(err.contains(flag), "{flags:?}: {err}");
        assert!(!out.exists(), "{flags:?}: a refused run leaves no folder");
    };
    // A sample experiment writes the sample asked for: quick mode would not shrink it.
    let sample = PathBuf::from(format!("{CONFIGS}/sample.toml"));
    refused(&sample, &["--quick"], "--quick");
    let err = dem_err!("check", path(&sample), "--quick");
    assert!(err.contains("elements"), "{err}");
    // One case: nothing finished to skip.
    let tensile = PathBuf::from(format!("{CONFIGS}/tensile.toml"));
    refused(&tensile, &["--resume"], "--resume");
    refused(&sample, &["--resume"], "--resume");
    // A sample read from CSV has no size for quick mode to take down.
    let csv = d.join("csv");
    dem_ok!(
        "sample",
        path(&sample),
        "--format",
        "csv",
        "--out",
        path(&csv)
    );
    let imported = d.file(
        "imported.toml",
        &format!(
            "kind = \"tensile\"\n[sample]\nelements_csv = \"{}\"\nbonds_csv = \"{}\"\n[beam]\nyoung_modulus_gpa = 600.0\nradius_ratio = 0.5\n",
            path(&csv.join("elements.csv")),
            path(&csv.join("bonds.csv"))
        ),
    );
    refused(&imported, &["--quick"], "elements_csv");
}
