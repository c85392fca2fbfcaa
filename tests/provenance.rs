//! What a result says it was made from: the law and the sample files actually read, each
//! with a path that exists and the hash of its bytes.

use std::path::{Path, PathBuf};

use crate::util::{Dir, SMALL_SWEEP, path, sha256sum, small_validation, summary};

/// The input of `key` in a summary.
fn input<'a>(s: &'a serde_json::Value, key: &str) -> &'a serde_json::Value {
    s["inputs"]
        .as_array()
        .expect("an inputs list")
        .iter()
        .find(|i| i["key"] == key)
        .unwrap_or_else(|| panic!("no input {key} in {}", s["inputs"]))
}

fn real(p: &Path) -> PathBuf {
    std::fs::canonicalize(p).unwrap()
}

#[test]
fn the_law_given_with_the_option_is_the_one_recorded() {
    let d = Dir::new();
    let sweep = d.file("sweep.toml", SMALL_SWEEP);
    dem_ok!("run", path(&sweep), "--out", path(&d.join("cal")));
    let law = d.join("cal").join("calibration_law.toml");
    // The file names a law that is not there; the option's is used.
    std::fs::create_dir_all(d.join("configs")).unwrap();
    let v = d.file(
        "configs/validation.toml",
        &small_validation("../results/calibration/calibration_law.toml"),
    );
    let out = d.join("val");
    dem_ok!("run", path(&v), "--law", path(&law), "--out", path(&out));
    let s = summary(&out);
    let used = input(&s, "law");
    assert_eq!(used["given"], path(&law));
    assert_eq!(used["given_in"], "law_option");
    assert_eq!(used["absolute"], path(&real(&law)));
    assert_eq!(used["sha256"], sha256sum(&law).as_str());
    // The configuration as run names the law it ran with, at a path that exists.
    assert_eq!(s["config"]["law"], path(&real(&law)));
    let exp = input(&s, "experiment");
    assert_eq!(exp["absolute"], path(&real(&v)));
    assert_eq!(exp["sha256"], sha256sum(&v).as_str());
    let copy = std::fs::read_to_string(out.join("experiment.toml")).unwrap();
    assert!(
        copy.starts_with("# Run with --law") && copy.contains(&sha256sum(&law)),
        "{copy}"
    );

    // Without the option, the file's law (relative to the file) is recorded as given there.
    let v2 = d.file(
        "configs/v2.toml",
        &small_validation("../cal/calibration_law.toml"),
    );
    let out2 = d.join("val2");
    dem_ok!("run", path(&v2), "--out", path(&out2));
    let s2 = summary(&out2);
    let used = input(&s2, "law");
    assert_eq!(used["given"], "../cal/calibration_law.toml");
    assert_eq!(used["given_in"], "experiment_file");
    assert_eq!(used["absolute"], path(&real(&law)));
    assert_eq!(s2["config"]["law"], path(&real(&law)));

    // A kind that reads no law refuses the option instead of ignoring it.
    let err = dem_err!(
        "run",
        path(&sweep),
        "--law",
        path(&law),
        "--out",
        path(&d.join("x"))
    );
    assert!(
        err.contains("--law") && err.contains("calibration"),
        "{err}"
    );
    assert!(!d.join("x").exists(), "a refused run writes nothing");
}

#[test]
fn an_imported_sample_is_recorded_with_its_hashes() {
    let d = Dir::new();
    let made = d.join("made");
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/sample.toml");
    dem_ok!("run", config, "--out", path(&made));
    let (e, b) = (made.join("elements.csv"), made.join("bonds.csv"));
    let f = d.file(
        "tensile.toml",
        "kind = \"tensile\"\n[sample]\nelements_csv = \"made/elements.csv\"\nbonds_csv = \"made/bonds.csv\"\n[beam]\nyoung_modulus_gpa = 100.0\nradius_ratio = 0.5\n",
    );
    let out = d.join("t");
    dem_ok!("run", path(&f), "--out", path(&out));
    let s = summary(&out);
    for (key, file) in [("sample.elements_csv", &e), ("sample.bonds_csv", &b)] {
        let i = input(&s, key);
        assert_eq!(i["absolute"], path(&real(file)), "{key}");
        assert_eq!(i["sha256"], sha256sum(file).as_str(), "{key}");
    }
    assert_eq!(s["config"]["sample"]["elements_csv"], path(&real(&e)));
}

#[test]
fn a_law_of_another_protocol_is_refused_unless_allowed_and_then_reported() {
    let d = Dir::new();
    let sweep = d.file("sweep.toml", SMALL_SWEEP);
    dem_ok!("run", path(&sweep), "--out", path(&d.join("cal")));
    let text = std::fs::read_to_string(d.join("cal").join("calibration_law.toml")).unwrap();
    assert!(text.contains("protocol = \"axial-ends;"), "{text}");
    // The same coefficients, recorded as made by clamped ends.
    d.file(
        "clamped.toml",
        &text.replace("protocol = \"axial-ends;", "protocol = \"clamped-ends;"),
    );
    let v = d.file("v.toml", &small_validation("clamped.toml"));
    let out = d.join("v");
    let err = dem_err!("run", path(&v), "--out", path(&out));
    assert!(
        err.contains("key `allow_protocol_mismatch`")
            && err.contains("clamped-ends;")
            && err.contains("\"axial-ends;"),
        "{err}"
    );
    assert!(!out.exists(), "refused before anything is written");
    let fig7 = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/fig7.toml"
    ))
    .unwrap()
    .replace(
        "../results/calibration/calibration_law.toml",
        "clamped.toml",
    );
    let f = d.file("fig7.toml", &fig7);
    let err = dem_err!("run", path(&f), "--quick", "--out", path(&out));
    assert!(err.contains("key `allow_protocol_mismatch`"), "{err}");
    let t = d.file(
        "t.toml",
        "kind = \"tensile\"\n[sample]\nelements = 300\ncoordination = 6.5\n[target]\nyoung_modulus_gpa = 72.0\npoisson_ratio = 0.23\nmethod = \"law\"\nlaw = \"clamped.toml\"\n",
    );
    let err = dem_err!("run", path(&t), "--out", path(&out));
    assert!(
        err.contains("key `target.allow_protocol_mismatch`"),
        "{err}"
    );
    assert!(!out.exists());

    // Allowed, it runs, says so, and the summary and report keep the difference.
    let allowed = d.file(
        "allowed.toml",
        &small_validation("clamped.toml").replace(
            "extrapolate = true",
            "extrapolate = true\nallow_protocol_mismatch = true",
        ),
    );
    let o = crate::util::run(&["run", path(&allowed), "--out", path(&out)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("warning:"),
        "printed"
    );
    let s = summary(&out);
    let w = s["warnings"][0].as_str().unwrap_or_default();
    assert!(w.contains("clamped-ends;"), "{}", s["warnings"]);
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        report.contains("**Warning:**") && report.contains("clamped-ends;"),
        "{report}"
    );
}
