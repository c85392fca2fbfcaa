//! A user's mistakes in experiment files, law files and options: each is refused before
//! anything is computed or written, with the file, line, key and what is allowed.

use crate::util::{Dir, SMALL_SWEEP, path};

#[test]
fn a_typo_in_a_key_names_the_file_line_and_key() {
    let d = Dir::new();
    let f = d.file(
        "bad.toml",
        "kind = \"calibration\"\n\n[sample]\nelemnts = 300\n",
    );
    let err = dem_err!("run", path(&f), "--out", path(&d.join("out")));
    assert!(err.contains("bad.toml:4:"), "{err}");
    assert!(err.contains("key `sample.elemnts`"), "{err}");
}

#[test]
fn a_wrong_type_is_rejected_with_its_line() {
    let d = Dir::new();
    let f = d.file(
        "bad.toml",
        "kind = \"calibration\"\n[sample]\nelements = \"many\"\n",
    );
    let err = dem_err!("run", path(&f), "--out", path(&d.join("out")));
    assert!(
        err.contains("bad.toml:3:") && err.contains("key `sample.elements`"),
        "{err}"
    );
}

/// Every choice of the experiment files, as the files spell it: a value that is not one of
/// them is refused with the file, the line, the key and every accepted spelling.
#[test]
fn an_unknown_choice_names_the_file_line_key_and_the_accepted_values() {
    let d = Dir::new();
    let configs = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs");
    let cases: [(&str, &str, &str, &str, &[&str]); 7] = [
        (
            "fig7.toml",
            "kind = \"volume_fraction\"",
            "kind",
            "kind",
            &[
                "calibration",
                "validation",
                "volume_fraction",
                "cooling",
                "tensile",
                "sample",
            ],
        ),
        (
            "fig7.toml",
            "shape = \"cube\"",
            "shape",
            "sample.shape",
            &["cube", "cylinder", "periodic"],
        ),
        (
            "fig7.toml",
            "protocol = \"axial_ends\"",
            "protocol",
            "test.protocol",
            &["axial_ends", "clamped_ends", "periodic"],
        ),
        (
            "fig7.toml",
            "interface = \"series\"",
            "interface",
            "interface",
            &["series", "weaker_phase", "mean"],
        ),
        (
            "cooling.toml",
            "solver = \"explicit\"",
            "solver",
            "cooling.solver",
            &["sequential", "explicit"],
        ),
        (
            "fig7.toml",
            "window = 0.01\nhalving_check",
            "preconditioner",
            "cooling.preconditioner",
            &["multigrid", "block_jacobi"],
        ),
        (
            "tensile.toml",
            "method = \"direct\"",
            "method",
            "target.method",
            &["law", "direct"],
        ),
    ];
    for (file, find, name, key, accepted) in cases {
        let text = std::fs::read_to_string(format!("{configs}/{file}")).unwrap();
        assert!(text.contains(find), "{file} has no {find}");
        // A key not in the file yet goes in just before `find` (its table).
        let bad = if find.starts_with(name) {
            text.replacen(find, &format!("{name} = \"nonsense\""), 1)
        } else {
            text.replacen(find, &format!("{name} = \"nonsense\"\n{find}"), 1)
        };
        let line = bad.lines().position(|l| l.contains("nonsense")).unwrap() + 1;
        let f = d.file(&format!("bad_{name}.toml"), &bad);
        let err = dem_err!("run", path(&f), "--out", path(&d.join("out")));
        assert!(err.contains(&format!("bad_{name}.toml:{line}:")), "{err}");
        assert!(err.contains(&format!("key `{key}`")), "{err}");
        assert!(err.contains("nonsense"), "{err}");
        for value in accepted {
            assert!(
                err.contains(&format!("`{value}`")),
                "{value} not listed: {err}"
            );
        }
    }
    // A file without a kind is told which kinds there are.
    let f = d.file("no_kind.toml", "[sample]\nelements = 300\n");
    let err = dem_err!("run", path(&f), "--out", path(&d.join("out")));
    assert!(
        err.contains("no_kind.toml") && err.contains("`kind`") && err.contains("`tensile`"),
        "{err}"
    );
}

#[test]
fn physical_nonsense_says_what_is_allowed() {
    let d = Dir::new();
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/validation.toml"
    ))
    .unwrap();
    let bad = text.replacen("young_modulus_gpa = 72.0", "young_modulus_gpa = -72.0", 1);
    let line = bad.lines().position(|l| l.contains("-72.0")).unwrap() + 1;
    let f = d.file("v.toml", &bad);
    let err = dem_err!("run", path(&f), "--out", path(&d.join("out")));
    assert!(err.contains(&format!("v.toml:{line}")), "{err}");
    assert!(
        err.contains("material.0.young_modulus_gpa") && err.contains("must be > 0"),
        "{err}"
    );

    let bad = text.replacen("poisson_ratio = 0.23", "poisson_ratio = 0.5", 1);
    let f = d.file("v2.toml", &bad);
    let err = dem_err!("run", path(&f), "--out", path(&d.join("out")));
    assert!(err.contains("(-1, 0.5)"), "{err}");

    let f = d.file("cn.toml", &SMALL_SWEEP.replace("5.5, 6.5", "2.0, 6.5"));
    let err = dem_err!("run", path(&f), "--out", path(&d.join("out")));
    assert!(
        err.contains("unreachable") && err.contains("sweep.coordination"),
        "{err}"
    );

    let fig7 = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/fig7.toml"
    ))
    .unwrap();
    let f = d.file(
        "f.toml",
        &fig7.replacen("thermal_expansion_per_k = 11.6e-6\n", "", 1),
    );
    let err = dem_err!("run", path(&f), "--out", path(&d.join("out")));
    assert!(err.contains("needs thermal_expansion_per_k"), "{err}");
    let f = d.file(
        "f2.toml",
        &fig7.replace(
            "fractions = [0.0, 0.15, 0.30, 0.45]",
            "fractions = [0.0, 0.75]",
        ),
    );
    let err = dem_err!("run", path(&f), "--out", path(&d.join("out")));
    assert!(err.contains("cannot be placed"), "{err}");
    let f = d.file(
        "f4.toml",
        &fig7.replace(
            "window = 0.01\nhalving",
            "density_kg_m3 = -1.0\nwindow = 0.01\nhalving",
        ),
    );
    let err = dem_err!("run", path(&f), "--out", path(&d.join("out")));
    assert!(
        err.contains("key `cooling.density_kg_m3`") && err.contains("-1 kg/m³ must be > 0"),
        "{err}"
    );
    let f = d.file(
        "f3.toml",
        &fig7.replace(
            "../results/calibration/calibration_law.toml",
            "missing_law.toml",
        ),
    );
    let err = dem_err!("run", path(&f), "--out", path(&d.join("out")));
    assert!(err.contains("no calibration law here"), "{err}");
}

#[test]
fn material_names_are_unique_and_cannot_leave_the_output_folder() {
    let d = Dir::new();
    let sweep = d.file("sweep.toml", SMALL_SWEEP);
    dem_ok!("run", path(&sweep), "--out", path(&d.join("cal")));
    let law = d.join("cal").join("calibration_law.toml");
    let glass = crate::util::small_validation("cal/calibration_law.toml");
    std::fs::create_dir_all(d.join("runs")).unwrap();
    let before: Vec<_> = std::fs::read_dir(&d.path)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    let evil = d.file(
        "evil.toml",
        &glass.replace("name = \"glass\"", "name = \"../../evil\""),
    );
    let out = d.join("runs").join("out");
    let err = dem_err!("run", path(&evil), "--law", path(&law), "--out", path(&out));
    assert!(
        err.contains("evil.toml:10: key `material.0.name`") && err.contains("../../evil"),
        "{err}"
    );
    assert!(!out.exists(), "a refused file leaves no output folder");
    let mut after: Vec<_> = std::fs::read_dir(&d.path)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    after.retain(|n| n != "evil.toml");
    assert_eq!(before, after, "nothing written beside the output folder");
    assert_eq!(std::fs::read_dir(d.join("runs")).unwrap().count(), 0);

    // Two materials of one name would share their cases and their table.
    let twice = d.file(
        "twice.toml",
        &format!(
            "{glass}[[material]]\nname = \"glass\"\nyoung_modulus_gpa = 340.0\npoisson_ratio = 0.24\n"
        ),
    );
    let err = dem_err!("run", path(&twice), "--out", path(&out));
    assert!(
        err.contains("twice.toml:14: key `material.1.name`") && err.contains("material.0.name"),
        "{err}"
    );
    assert!(!out.exists());
}

#[test]
fn negative_numbers_are_values_and_bad_values_name_their_key() {
    let d = Dir::new();
    let sweep = d.file("sweep.toml", SMALL_SWEEP);
    dem_ok!("run", path(&sweep), "--out", path(&d.join("cal")));
    let law = d.join("cal").join("calibration_law.toml");
    let inverse = |nu: &str, cn: &str| {
        crate::util::run(&[
            "inverse",
            path(&law),
            "--young-modulus-gpa",
            "72",
            "--poisson-ratio",
            nu,
            "--cn",
            cn,
        ])
    };
    // An auxetic target reaches the law, which says it cannot give it.
    let out = inverse("-0.1", "6");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("-0.1") && err.contains("cannot be reached"),
        "{err}"
    );
    let err = String::from_utf8_lossy(&inverse("0.7", "6").stderr).into_owned();
    assert!(
        err.contains("key `--poisson-ratio`: Poisson's ratio 0.7 must lie in (-1, 0.5)"),
        "{err}"
    );
    let err = String::from_utf8_lossy(&inverse("0.2", "-6").stderr).into_owned();
    assert!(err.contains("key `--cn`: coordination number -6"), "{err}");
    let err = dem_err!("bounds", "--matrix", "72,0.23", "--inclusion", "-5,0.2");
    assert!(
        err.contains("key `inclusion`") && err.contains("-5"),
        "{err}"
    );
    let out = dem_ok!(
        "bounds",
        "--matrix",
        "72,-0.2",
        "--inclusion",
        "340,0.24",
        "--fraction",
        "0"
    );
    // At fraction 0 both bounds are the matrix: E = 72 GPa, ν = -0.2.
    let row: Vec<f64> = out
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    assert!(
        (row[5] - 72.0).abs() < 1e-9 && (row[7] + 0.2).abs() < 1e-12,
        "{out}"
    );

    // A beam radius ratio of 30 is named as such, not as what it does to the solver.
    let beam = d.file(
        "beam.toml",
        "kind = \"tensile\"\n[sample]\nelements = 300\ncoordination = 6.0\n[beam]\nyoung_modulus_gpa = 100.0\nradius_ratio = 30.0\n",
    );
    let err = dem_err!("run", path(&beam), "--out", path(&d.join("b")));
    assert!(
        err.contains("beam.toml:7: key `beam.radius_ratio`") && err.contains(" 30 "),
        "{err}"
    );
    let wide = d.file("wide.toml", &SMALL_SWEEP.replace("[0.2, 0.4", "[30.0, 0.4"));
    let err = dem_err!("run", path(&wide), "--out", path(&d.join("w")));
    assert!(
        err.contains("key `sweep.radius_ratio`") && err.contains(" 30 "),
        "{err}"
    );

    // A file that is not there is named with the key that names it.
    let absent = d.file(
        "absent.toml",
        "kind = \"sample\"\n[sample]\nelements_csv = \"nothere.csv\"\nbonds_csv = \"nothere_either.csv\"\n",
    );
    let err = dem_err!("run", path(&absent), "--out", path(&d.join("a")));
    assert!(
        err.contains("absent.toml:3: key `sample.elements_csv`") && err.contains("nothere.csv"),
        "{err}"
    );
    let err = dem_err!(
        "run",
        path(&d.file(
            "v.toml",
            &crate::util::small_validation("cal/calibration_law.toml")
        )),
        "--law",
        "nolaw.toml",
        "--out",
        path(&d.join("a"))
    );
    assert!(err.contains("key `--law`: nolaw.toml"), "{err}");
    assert!(!d.join("a").exists());
}

#[test]
fn a_measurement_that_is_not_a_finite_number_is_refused_with_its_file_and_line() {
    let d = Dir::new();
    let sweep = d.file("sweep.toml", SMALL_SWEEP);
    dem_ok!("run", path(&sweep), "--out", path(&d.join("cal")));
    let fig7 = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/fig7.toml"
    ))
    .unwrap()
    .replace(
        "law = \"../results/calibration/calibration_law.toml\"",
        "law = \"cal/calibration_law.toml\"\nexperimental_csv = \"measured.csv\"",
    );
    let f = d.file("fig7.toml", &fig7);
    d.file(
        "measured.csv",
        "fraction,young_modulus_gpa\n0.15,88\n0.30,nan\n",
    );
    let err = dem_err!("run", path(&f), "--quick", "--out", path(&d.join("f")));
    assert!(
        err.contains("measured.csv:3:")
            && err.contains("young_modulus_gpa")
            && err.contains("\"nan\""),
        "{err}"
    );
}

#[test]
fn what_can_be_checked_is_refused_before_anything_is_written() {
    let d = Dir::new();
    let out = d.join("out");
    let refused = |name: &str, text: &str, args: &[&str]| -> String {
        let f = d.file(name, text);
        let mut all = vec!["run", path(&f), "--out", path(&out)];
        all.extend_from_slice(args);
        let o = crate::util::run(&all);
        assert!(!o.status.success(), "{name} should be refused");
        assert!(
            !out.exists(),
            "{name}: a refused file leaves no output folder"
        );
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    // 6.504 and 6.5 would share the case `cn06.50`.
    let err = refused(
        "twice.toml",
        &SMALL_SWEEP.replace(
            "[5.5, 6.5, 7.5, 8.5, 9.5]",
            "[5.5, 6.5, 7.5, 8.5, 9.5, 6.504]",
        ),
        &[],
    );
    assert!(
        err.contains("twice.toml:9: key `sweep.coordination`")
            && err.contains("6.504")
            && err.contains("entries 2 and 6"),
        "{err}"
    );
    let glass = crate::util::small_validation("law.toml");
    let err = refused(
        "empty.toml",
        &glass.replace("coordination = [6.5]", "coordination = []"),
        &[],
    );
    assert!(
        err.contains("empty.toml:3: key `coordination`: 0 coordination numbers given"),
        "{err}"
    );
    let err = refused(
        "imported.toml",
        &glass.replace(
            "seed = 11",
            "seed = 11\nelements_csv = \"e.csv\"\nbonds_csv = \"b.csv\"",
        ),
        &[],
    );
    assert!(
        err.contains("key `sample.elements_csv`") && err.contains("tensile"),
        "{err}"
    );

    let fig7 = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/fig7.toml"
    ))
    .unwrap();
    let below = fig7.replace("end_temperature_c = 20.0", "end_temperature_c = -300.0");
    assert_ne!(below, fig7);
    let err = refused("cold.toml", &below, &["--quick"]);
    assert!(
        err.contains("key `cooling.end_temperature_c`: temperature -300 °C must be finite and at least -273.15"),
        "{err}"
    );
    let err = refused(
        "window.toml",
        &fig7.replace(
            "[strength]\nelements = 3000\nwindow = 0.01",
            "[strength]\nelements = 3000\nwindow = nan",
        ),
        &["--quick"],
    );
    assert!(
        err.contains("key `strength.window`: window NaN must lie in [0, 0.1)"),
        "{err}"
    );
    let err = refused(
        "none.toml",
        &fig7.replace("fractions = [0.0, 0.15, 0.30, 0.45]", "fractions = []"),
        &["--quick"],
    );
    assert!(
        err.contains("key `fractions`: 0 inclusion fractions given"),
        "{err}"
    );
    let err = refused(
        "same.toml",
        &fig7.replace(
            "fractions = [0.0, 0.15, 0.30, 0.45]",
            "fractions = [0.0, 0.15, 0.1500001]",
        ),
        &["--quick"],
    );
    assert!(
        err.contains("key `fractions`") && err.contains("entries 2 and 3"),
        "{err}"
    );
}

#[test]
fn every_shipped_config_passes_the_checks() {
    let configs = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs"));
    for e in std::fs::read_dir(configs).unwrap() {
        let p = e.unwrap().path();
        // Only the law a study names may be missing here: it is made by a calibration.
        match dem_exp::experiment::Prepared::new(&p, false, dem_exp::store::Shard::ALL, None) {
            Ok(_) | Err(dem_exp::ExpError::MissingInput { .. }) => {}
            Err(e) => panic!("{}: {e}", p.display()),
        }
    }
}

#[test]
fn a_law_with_a_number_that_is_not_finite_is_refused_with_its_key() {
    let d = Dir::new();
    let sweep = d.file("sweep.toml", SMALL_SWEEP);
    dem_ok!("run", path(&sweep), "--out", path(&d.join("cal")));
    let text = std::fs::read_to_string(d.join("cal").join("calibration_law.toml")).unwrap();
    // The second coefficient of the first g1 row.
    let second = text
        .split("g1 = [")
        .nth(1)
        .unwrap()
        .split(',')
        .nth(1)
        .unwrap()
        .trim()
        .to_string();
    let bad = d.file("nan_law.toml", &text.replacen(&second, "nan", 1));
    let err = dem_err!(
        "inverse",
        path(&bad),
        "--young-modulus-gpa",
        "72",
        "--poisson-ratio",
        "0.2",
        "--cn",
        "6"
    );
    assert!(
        err.contains("nan_law.toml:6: key `g1.0.1`: NaN is not a finite number"),
        "{err}"
    );
}

#[test]
fn a_thread_count_far_above_the_cores_is_refused() {
    let cores = std::thread::available_parallelism().unwrap().get();
    let many = (8 * cores + 1).to_string();
    for n in ["0", many.as_str()] {
        let err = dem_err!(
            "--threads",
            n,
            "bounds",
            "--matrix",
            "72,0.23",
            "--inclusion",
            "340,0.24"
        );
        assert!(
            err.contains(&format!("--threads {n}")) && err.contains(&format!("{cores} cores")),
            "{err}"
        );
    }
    dem_ok!(
        "--threads",
        &(8 * cores).to_string(),
        "bounds",
        "--matrix",
        "72,0.23",
        "--inclusion",
        "340,0.24"
    );
}

#[test]
fn a_fracture_energy_is_checked_and_refused_where_bonds_cannot_soften() {
    let d = Dir::new();
    let config = |name: &str| {
        std::fs::read_to_string(format!(
            "{}/../../configs/{name}",
            env!("CARGO_MANIFEST_DIR")
        ))
        .unwrap()
    };
    let with_energy = |text: &str, key: &str, g: &str| {
        text.replacen(key, &format!("{key}fracture_energy_j_m2 = {g}\n"), 1)
    };
    let validation = config("validation.toml");
    let bad = with_energy(&validation, "poisson_ratio = 0.23\n", "-4.0");
    let line = bad
        .lines()
        .position(|l| l.contains("fracture_energy_j_m2"))
        .unwrap()
        + 1;
    let f = d.file("v.toml", &bad);
    let err = dem_err!("run", path(&f), "--out", path(&d.join("out")));
    assert!(err.contains(&format!("v.toml:{line}")), "{err}");
    assert!(
        err.contains("key `material.0.fracture_energy_j_m2`") && err.contains("-4 J/m²"),
        "{err}"
    );
    let f = d.file(
        "v2.toml",
        &with_energy(&validation, "poisson_ratio = 0.23\n", "8.0"),
    );
    let err = dem_err!("run", path(&f), "--out", path(&d.join("out")));
    assert!(
        err.contains("material.0.fracture_energy_j_m2")
            && err.contains("validation experiments do not read fracture energies"),
        "{err}"
    );
    // The sequentially linear cooling (fig7's) and a periodic cell have no softening bonds.
    for (file, kind) in [
        ("fig7.toml", "sequentially linear cooling"),
        ("cooling_periodic.toml", "periodic-cell cooling"),
    ] {
        let f = d.file(
            file,
            &with_energy(&config(file), "thermal_expansion_per_k = 11.6e-6\n", "8.0"),
        );
        let err = dem_err!("run", path(&f), "--out", path(&d.join("out")));
        assert!(
            err.contains("material.0.fracture_energy_j_m2")
                && err.contains(&format!("{kind} experiments do not read fracture energies")),
            "{err}"
        );
        assert!(!d.join("out").exists(), "nothing is written");
    }
}
