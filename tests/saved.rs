//! Cool once, test many: a cooling saves its cooled sample, a tensile run reads it back
//! and measures the bits of E the cooling measured, along x, y and z; the state's files are
//! recorded with their hashes; a bad state is refused before any compute.

use std::sync::OnceLock;

use crate::util::{Dir, path, sha256sum, summary};

const CONFIGS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs");

/// A quick law, made once for this module.
pub(crate) fn law() -> &'static (Dir, std::path::PathBuf) {
    static LAW: OnceLock<(Dir, std::path::PathBuf)> = OnceLock::new();
    LAW.get_or_init(|| {
        let d = Dir::new();
        let cal = d.join("cal");
        dem_ok!(
            "run",
            &format!("{CONFIGS}/calibration.toml"),
            "--quick",
            "--out",
            path(&cal)
        );
        let law = cal.join("calibration_law.toml");
        (d, law)
    })
}

/// `configs/<name>` with `save_state = true` in its `[cooling]`, run in quick mode into
/// `out`; gives the summary's first case.
fn cool_and_save(d: &Dir, name: &str, out: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(format!("{CONFIGS}/{name}")).unwrap();
    // The box law serves the cell too: the damage, not the law, is under test here.
    let text = text.replace("[cooling]\n", "[cooling]\nsave_state = true\n");
    run_quick(d, name, &text, out);
    summary(out)["result"]["cases"][0].clone()
}

/// The experiment `text`, written as `name`, run in quick mode with the module's law into
/// `out` (the box law serves a cell too: protocol mismatch allowed).
fn run_quick(d: &Dir, name: &str, text: &str, out: &std::path::Path) {
    let config = d.file(name, &format!("allow_protocol_mismatch = true\n{text}"));
    dem_ok!(
        "run",
        path(&config),
        "--quick",
        "--law",
        path(&law().1),
        "--out",
        path(out)
    );
}

#[test]
fn a_saved_softened_box_tests_by_its_secant_stiffness_to_the_bits_the_cooling_measured() {
    let d = Dir::new();
    let text = std::fs::read_to_string(format!("{CONFIGS}/cooling.toml")).unwrap();
    // The quick sample's elements need G_f above ~94 J/m² for the glass (below, a bond
    // would snap back); alumina bonds stay brittle.
    let text = text
        .replace("[cooling]\n", "[cooling]\nsave_state = true\n")
        .replace(
            "thermal_expansion_per_k = 11.6e-6",
            "thermal_expansion_per_k = 11.6e-6\nfracture_energy_j_m2 = 200.0",
        );
    let cool = d.join("cool");
    run_quick(&d, "soft.toml", &text, &cool);
    let case = summary(&cool)["result"]["cases"][0].clone();
    let state = cool.join("states/fraction0.300_sample0/state.json");
    let bonds = std::fs::read_to_string(state.with_file_name("bonds.csv")).unwrap();
    assert!(bonds.lines().next().unwrap().ends_with("stiffness_factor"));
    let tensile = d.file(
        "tensile.toml",
        &format!(
            "kind = \"tensile\"\n[sample]\nstate = \"{}\"\n[test]\nprotocol = \"axial_ends\"\nstrain = 1e-4\ncg_tolerance = 1e-8\n",
            path(&state)
        ),
    );
    let out = d.join("tensile");
    dem_ok!("run", path(&tensile), "--out", path(&out));
    let result: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("result.json")).unwrap()).unwrap();
    assert_eq!(
        result["young_modulus_gpa"].as_f64().unwrap().to_bits(),
        case["e_cracks_gpa"].as_f64().unwrap().to_bits(),
        "{} against the cooling's {}",
        result["young_modulus_gpa"],
        case["e_cracks_gpa"]
    );
}

#[test]
fn a_saved_cooled_box_tests_to_the_bits_the_cooling_measured() {
    let d = Dir::new();
    let cool = d.join("cool");
    let case = cool_and_save(&d, "cooling.toml", &cool);
    let state = cool.join("states/fraction0.300_sample0/state.json");
    for f in ["state.json", "elements.csv", "bonds.csv"] {
        assert!(state.with_file_name(f).is_file(), "{f}");
    }
    // The same [test] as the cooling's (configs/cooling.toml).
    let tensile = d.file(
        "tensile.toml",
        &format!(
            "kind = \"tensile\"\naxes = [\"x\", \"y\", \"z\"]\n[sample]\nstate = \"{}\"\n[test]\nprotocol = \"axial_ends\"\nstrain = 1e-4\ncg_tolerance = 1e-8\n",
            path(&state)
        ),
    );
    let out = d.join("tensile");
    dem_ok!("run", path(&tensile), "--out", path(&out));
    let result: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("result.json")).unwrap()).unwrap();
    let x = &result["axes"][0];
    assert_eq!(x["axis"], "x");
    assert_eq!(
        x["young_modulus_gpa"].as_f64().unwrap().to_bits(),
        case["e_cracks_gpa"].as_f64().unwrap().to_bits(),
        "E along x: {x} against the cooling's {}",
        case["e_cracks_gpa"]
    );
    assert_eq!(
        x["poisson_ratio"].as_f64().unwrap().to_bits(),
        case["nu_cracks"].as_f64().unwrap().to_bits()
    );
    let undamaged = case["e_no_cracks_gpa"].as_f64().unwrap();
    for a in 0..3 {
        let e = result["axes"][a]["young_modulus_gpa"].as_f64().unwrap();
        assert!(e > 0.0 && e < undamaged, "axis {a}: {e} GPa");
    }
    let broken: u64 = case["broken_by_class"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert_eq!(result["damage"]["broken_bonds"].as_u64(), Some(broken));
    assert_eq!(result["damage"]["delta_t_k"].as_f64(), Some(-430.0));

    // The state's three files are in the provenance, with their hashes.
    let inputs = summary(&out)["inputs"].clone();
    for (key, file) in [
        ("sample.state", "state.json"),
        ("sample.state/elements.csv", "elements.csv"),
        ("sample.state/bonds.csv", "bonds.csv"),
    ] {
        let input = inputs
            .as_array()
            .unwrap()
            .iter()
            .find(|i| i["key"] == key)
            .unwrap_or_else(|| panic!("{key} missing in {inputs}"));
        let f = state.with_file_name(file);
        assert_eq!(input["sha256"], sha256sum(&f), "{key}");
        assert_eq!(
            input["absolute"].as_str().unwrap(),
            path(&std::fs::canonicalize(&f).unwrap())
        );
    }
}

#[test]
fn a_saved_cooled_cell_is_tested_along_each_axis() {
    let d = Dir::new();
    let cool = d.join("cool");
    let case = cool_and_save(&d, "cooling_periodic.toml", &cool);
    let state = cool.join("states/fraction0.300_sample0/state.json");
    let header: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&state).unwrap()).unwrap();
    assert_eq!(header["container"]["shape"], "periodic");
    assert!(
        header["cell_map"].is_array(),
        "an explicit cooling's cell is saved"
    );
    let tensile = d.file(
        "tensile.toml",
        &format!(
            "kind = \"tensile\"\naxes = [\"z\", \"x\"]\n[sample]\nstate = \"{}\"\n",
            path(&state)
        ),
    );
    let out = d.join("tensile");
    dem_ok!("run", path(&tensile), "--out", path(&out));
    let result: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("result.json")).unwrap()).unwrap();
    assert_eq!(result["axes"][0]["axis"], "z");
    let undamaged = case["e_no_cracks_gpa"].as_f64().unwrap();
    for a in 0..2 {
        let e = result["axes"][a]["young_modulus_gpa"].as_f64().unwrap();
        assert!(e > 0.0 && e < undamaged, "axis {a}: {e} GPa");
    }
}

#[test]
fn a_bad_saved_sample_is_refused_before_any_compute() {
    let d = Dir::new();
    // A small state of a box, written by the library.
    let mut s = dem_domain::pack(&dem_domain::PackingParams {
        n_elements: 120,
        seed: 5,
        ..Default::default()
    })
    .unwrap();
    dem_domain::bond_to_coordination(&mut s, &Default::default()).unwrap();
    let glass = dem_beam::BeamMaterial::elastic(600e9, 0.4);
    let model = dem_solve::BondedModel::from_sample(&s, &[glass], dem_solve::InterfaceRule::Series)
        .unwrap();
    let state = dem_solve::save_state(
        &s,
        &model.beams,
        &[("glass", glass)],
        dem_solve::InterfaceRule::Series,
    )
    .unwrap();
    let dir = d.join("state");
    dem_exp::samples::write_state(&dir, &state).unwrap();
    let header = dir.join("state.json");
    let config = |extra: &str| {
        d.file(
            "t.toml",
            &format!(
                "kind = \"tensile\"\n{extra}[sample]\nstate = \"{}\"\n",
                path(&header)
            ),
        )
    };
    // It runs as it is.
    dem_ok!("run", path(&config("")), "--out", path(&d.join("ok")));

    // Materials given beside a state that has its own.
    let out = d.join("beam");
    let err = dem_err!(
        "run",
        path(&config(
            "[beam]\nyoung_modulus_gpa = 1.0\nradius_ratio = 0.5\n"
        )),
        "--out",
        path(&out)
    );
    assert!(
        err.contains("key `beam`") && err.contains("drop [beam]"),
        "{err}"
    );
    assert!(!out.exists());

    // A truncated bonds file: its path and line, no output folder.
    let bonds = dir.join("bonds.csv");
    let text = std::fs::read_to_string(&bonds).unwrap();
    let lines = text.lines().count();
    let cut = text.trim_end().rfind('\n').unwrap() + 1;
    std::fs::write(&bonds, &text[..cut]).unwrap();
    let out = d.join("cut");
    let err = dem_err!("run", path(&config("")), "--out", path(&out));
    assert!(
        err.contains(path(&bonds)) && err.contains(&format!("line {lines}")),
        "{err}"
    );
    assert!(!out.exists());

    // A state of another version.
    std::fs::write(&bonds, &text).unwrap();
    let h = std::fs::read_to_string(&header).unwrap();
    std::fs::write(&header, h.replace("\"version\": 1", "\"version\": 9")).unwrap();
    let err = dem_err!("run", path(&config("")), "--out", path(&out));
    assert!(
        err.contains("version 9") && err.contains(path(&header)),
        "{err}"
    );
    assert!(!out.exists());

    // A kind that packs its own samples.
    std::fs::write(&header, h).unwrap();
    let bad = d.file(
        "cal.toml",
        &crate::util::SMALL_SWEEP.replace(
            "[sample]\n",
            &format!("[sample]\nstate = \"{}\"\n", path(&header)),
        ),
    );
    let err = dem_err!("run", path(&bad), "--out", path(&out));
    assert!(err.contains("key `sample.state`"), "{err}");
}

/// The volume-fraction study saves every cooled case; re-testing each saved case with the
/// tensile kind, without cooling again, gives the bits of E and ν the study reported for it
/// (the recipe of docs/experiments.md, "Re-testing a study's saved samples").
#[test]
fn every_case_of_a_saved_study_retests_to_the_bits_it_reported() {
    let d = Dir::new();
    let text = std::fs::read_to_string(format!("{CONFIGS}/fig7.toml")).unwrap();
    let text = text
        .replace(
            "fractions = [0.0, 0.15, 0.30, 0.45]",
            "fractions = [0.0, 0.30]",
        )
        .replace("halving_check = true", "halving_check = false")
        .replace("[cooling]\n", "[cooling]\nsave_state = true\n");
    let study = d.join("fig7");
    run_quick(&d, "fig7.toml", &text, &study);
    let cases = summary(&study)["result"]["cases"].clone();
    let cases = cases.as_array().unwrap();
    assert_eq!(cases.len(), 2);
    for case in cases {
        let name = format!(
            "fraction{:.3}_sample{}",
            case["fraction_target"].as_f64().unwrap(),
            case["sample"]
        );
        // The study's [test] (configs/fig7.toml), on the saved case.
        let retest = d.file(
            &format!("{name}.toml"),
            &format!(
                "kind = \"tensile\"\n[sample]\nstate = \"{}\"\n[test]\nprotocol = \"axial_ends\"\nstrain = 1e-4\ncg_tolerance = 1e-8\n",
                path(&study.join("states").join(&name).join("state.json"))
            ),
        );
        let out = d.join(&format!("retest_{name}"));
        dem_ok!("run", path(&retest), "--out", path(&out));
        let result: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("result.json")).unwrap())
                .unwrap();
        for (got, want) in [
            ("young_modulus_gpa", "e_cracks_gpa"),
            ("poisson_ratio", "nu_cracks"),
        ] {
            assert_eq!(
                result[got].as_f64().unwrap().to_bits(),
                case[want].as_f64().unwrap().to_bits(),
                "{name}: {got} {} against the study's {want} {}",
                result[got],
                case[want]
            );
        }
        let broken: u64 = case["broken_by_class"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap())
            .sum();
        assert_eq!(result["damage"]["broken_bonds"].as_u64(), Some(broken));
    }
}

/// `configs/cooling.toml` cooled sequentially in quick mode to `end_c`, saving its sample.
fn cool_sequentially_to(d: &Dir, end_c: f64, out: &std::path::Path) -> serde_json::Value {
    cool_config_sequentially_to(d, "cooling.toml", end_c, out)
}

/// `configs/<name>` cooled sequentially in quick mode to `end_c`, saving its sample.
fn cool_config_sequentially_to(
    d: &Dir,
    name: &str,
    end_c: f64,
    out: &std::path::Path,
) -> serde_json::Value {
    let text = std::fs::read_to_string(format!("{CONFIGS}/{name}")).unwrap();
    let text = text
        .replace(
            "solver = \"explicit\"",
            "solver = \"sequential\"\nsave_state = true",
        )
        .replace(
            "end_temperature_c = 20.0",
            &format!("end_temperature_c = {end_c:?}"),
        );
    run_quick(d, &format!("cool{end_c}_{name}"), &text, out);
    summary(out)["result"]["cases"][0].clone()
}

/// A `cooling` of the saved sample `state` from `start_c` to `end_c`.
fn cooling_of(
    d: &Dir,
    name: &str,
    state: &std::path::Path,
    start_c: f64,
    end_c: f64,
    extra: &str,
) -> std::path::PathBuf {
    d.file(
        name,
        &format!(
            "kind = \"cooling\"\n[sample]\nstate = \"{}\"\n[cooling]\nstart_temperature_c = {start_c:?}\nend_temperature_c = {end_c:?}\nwindow = 0.01\nsave_state = true\n{extra}[test]\nprotocol = \"axial_ends\"\nstrain = 1e-4\ncg_tolerance = 1e-8\n",
            path(state)
        ),
    )
}

fn result(out: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("result.json")).unwrap()).unwrap()
}

/// 450 → 100 °C saved, then the `cooling` kind on the saved sample 100 → 20 °C, against
/// 450 → 20 °C in one go; then heated back to the stress-free 450 °C. The restarted first
/// solve has no warm start, so the split need not give the bits of one go: the broken
/// bonds agree to 2 % and E to 0.1 %. Heating breaks nothing and leaves E to the bit.
#[test]
fn a_saved_sample_cooled_again_and_heated_back() {
    let d = Dir::new();
    let whole = cool_sequentially_to(&d, 20.0, &d.join("whole"));
    let part = cool_sequentially_to(&d, 100.0, &d.join("part"));
    let count = |c: &serde_json::Value| -> u64 {
        c["broken_by_class"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap())
            .sum()
    };
    let (all, early) = (count(&whole), count(&part));
    assert!(
        early > 0 && early < all,
        "{early} of {all} broken by 100 °C"
    );
    let saved = d.join("part/states/fraction0.300_sample0/state.json");
    let again = d.join("again");
    let watched = "[snapshots]\nevery_events = 5\n";
    dem_ok!(
        "run",
        path(&cooling_of(&d, "again.toml", &saved, 100.0, 20.0, watched)),
        "--out",
        path(&again)
    );
    let r = result(&again);
    assert_eq!(r["before"]["broken_bonds"].as_u64(), Some(early));
    let split = r["after"]["broken_bonds"].as_u64().unwrap();
    assert_eq!(r["newly_broken"].as_u64(), Some(split - early));
    // Its snapshots: |ΔT| from the stress-free 450 °C, from past 350 K to 430 K, and the
    // final crack pattern holds every broken bond, the saved ones included.
    let series = again.join("snapshots/cooling");
    let entries = crate::util::read_pvd(&series.join("series.pvd"));
    let times: Vec<f64> = entries.chunks(4).map(|g| g[0].0).collect();
    assert!(times.len() >= 2 && times.windows(2).all(|w| w[0] <= w[1]));
    assert!(
        times[0] >= 350.0 && (times.last().unwrap() - 430.0).abs() < 1e-9,
        "{times:?}"
    );
    let last = times.len() - 1;
    let cracks = crate::util::read_vtp(&series.join(format!("cracks_{last:04}.vtp")));
    assert_eq!(cracks.count("NumberOfLines") as u64, split);
    assert!(
        split.abs_diff(all) as f64 <= 0.02 * all as f64,
        "{split} bonds broken in two goes, {all} in one"
    );
    let (e_split, e_whole) = (
        r["e_after_gpa"].as_f64().unwrap(),
        whole["e_cracks_gpa"].as_f64().unwrap(),
    );
    assert!(
        (e_split - e_whole).abs() <= 1e-3 * e_whole,
        "E {e_split} GPa in two goes, {e_whole} in one"
    );
    println!("two goes: {split} bonds, E {e_split} GPa; one go: {all} bonds, E {e_whole} GPa");
    // The E before is that of the saved sample, as its cooling measured it.
    assert_eq!(
        r["e_before_gpa"].as_f64().unwrap().to_bits(),
        part["e_cracks_gpa"].as_f64().unwrap().to_bits()
    );

    // Back to the stress-free temperature: the load only falls.
    let heat = d.join("heat");
    dem_ok!(
        "run",
        path(&cooling_of(
            &d,
            "heat.toml",
            &again.join("state/state.json"),
            20.0,
            450.0,
            ""
        )),
        "--out",
        path(&heat)
    );
    let h = result(&heat);
    assert_eq!(h["newly_broken"].as_u64(), Some(0));
    assert_eq!(h["after"]["broken_bonds"].as_u64(), Some(split));
    assert_eq!(h["after"]["delta_t_k"].as_f64(), Some(0.0));
    assert_eq!(
        h["e_after_gpa"].as_f64().unwrap().to_bits(),
        r["e_after_gpa"].as_f64().unwrap().to_bits()
    );

    // A schedule that does not start where the sample is, and the explicit solver, are
    // refused with their key, before anything is written.
    for (name, start, extra, key) in [
        ("late.toml", 30.0, "", "cooling.start_temperature_c"),
        (
            "explicit.toml",
            20.0,
            "solver = \"explicit\"\n",
            "cooling.solver",
        ),
    ] {
        let cfg = cooling_of(
            &d,
            name,
            &again.join("state/state.json"),
            start,
            450.0,
            extra,
        );
        let out = d.join(&format!("refused_{name}"));
        let err = dem_err!("run", path(&cfg), "--out", path(&out));
        assert!(err.contains(name) && err.contains(key), "{err}");
        assert!(!out.exists());
    }
}

/// A result folder's `result.json` without its stage times, and its `damage_history.csv`.
fn cooled_again(out: &std::path::Path) -> (serde_json::Value, String) {
    let mut r = result(out);
    r.as_object_mut().unwrap().remove("stages");
    let history = std::fs::read_to_string(out.join("damage_history.csv")).unwrap();
    (r, history)
}

/// A saved periodic cell cooled again, on one and two threads: the same results, and the
/// damage of the saved one kept at the head.
#[test]
fn a_saved_cell_cooled_again_gives_the_same_results_on_one_and_two_threads() {
    let d = Dir::new();
    let part = cool_config_sequentially_to(&d, "cooling_periodic.toml", 100.0, &d.join("part"));
    let saved = d.join("part/states/fraction0.300_sample0/state.json");
    let cfg = d.file(
        "again.toml",
        &format!(
            "kind = \"cooling\"\n[sample]\nstate = \"{}\"\n[cooling]\nstart_temperature_c = 100.0\nend_temperature_c = 20.0\n[test]\nprotocol = \"periodic\"\n",
            path(&saved)
        ),
    );
    let runs = ["1", "2"].map(|threads| {
        let out = d.join(&format!("again{threads}"));
        dem_ok!("--threads", threads, "run", path(&cfg), "--out", path(&out));
        cooled_again(&out)
    });
    assert!(runs[0] == runs[1], "1 and 2 threads differ");
    let r = &runs[0].0;
    let early: u64 = part["broken_by_class"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert_eq!(r["before"]["broken_bonds"].as_u64(), Some(early));
    assert!(r["after"]["broken_bonds"].as_u64().unwrap() > early);
    assert_eq!(
        r["e_before_gpa"].as_f64().unwrap().to_bits(),
        part["e_cracks_gpa"].as_f64().unwrap().to_bits()
    );
}
