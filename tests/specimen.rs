//! The specimen's shape does not change the material: beams calibrated on a cube give the
//! same E_M and ν_M on a cylinder pulled along its axis (up to the sample scatter), and a
//! cylinder is never pulled across its diameter.

use crate::util::{Dir, path};

const SAMPLE: &str = "elements = 3000\nelement_radius_mm = 0.05\ncoordination = 6.5\nseed = 11\n";

fn result(dir: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    serde_json::from_str::<serde_json::Value>(&text).unwrap()["result"].clone()
}

#[test]
fn a_cylinder_along_its_axis_measures_the_material_of_a_cube() {
    let d = Dir::new();
    let cube = d.file(
        "cube.toml",
        &format!(
            "kind = \"tensile\"\n[sample]\nshape = \"cube\"\n{SAMPLE}[target]\nyoung_modulus_gpa = 72.0\npoisson_ratio = 0.23\nmethod = \"direct\"\n"
        ),
    );
    dem_ok!("run", path(&cube), "--out", path(&d.join("cube")));
    let r = result(&d.join("cube"));
    let (em, rm) = (r["e_m_gpa"].as_f64().unwrap(), r["r_m"].as_f64().unwrap());
    let cylinder = d.file(
        "cylinder.toml",
        &format!(
            "kind = \"tensile\"\n[sample]\nshape = \"cylinder\"\n{SAMPLE}[beam]\nyoung_modulus_gpa = {em}\nradius_ratio = {rm}\n"
        ),
    );
    dem_ok!("run", path(&cylinder), "--out", path(&d.join("cylinder")));
    let c = result(&d.join("cylinder"));
    let (e, nu) = (
        c["young_modulus_gpa"].as_f64().unwrap(),
        c["poisson_ratio"].as_f64().unwrap(),
    );
    // Pulled across its diameter over its bounding square, the same cylinder gave 39 GPa.
    assert!((e / 72.0 - 1.0).abs() < 0.05, "E_M = {e} GPa");
    assert!((nu - 0.23).abs() < 0.02, "nu_M = {nu}");

    let across = d.file(
        "across.toml",
        &std::fs::read_to_string(&cylinder)
            .unwrap()
            .replace("[beam]", "[test]\nload_axis = \"x\"\n[beam]"),
    );
    let err = dem_err!("run", path(&across), "--out", path(&d.join("across")));
    assert!(
        err.contains("across.toml") && err.contains("load_axis") && err.contains("along its axis"),
        "{err}"
    );
}

#[test]
fn the_strain_gauge_and_end_layers_are_keys_of_the_test() {
    let d = Dir::new();
    let beam = "[beam]\nyoung_modulus_gpa = 632.4\nradius_ratio = 0.4694\n";
    let run = |name: &str, test: &str| {
        let f = d.file(
            &format!("{name}.toml"),
            &format!("kind = \"tensile\"\n[sample]\n{SAMPLE}[test]\n{test}\n{beam}"),
        );
        dem_ok!("run", path(&f), "--out", path(&d.join(name)));
        result(&d.join(name))["young_modulus_gpa"].as_f64().unwrap()
    };
    let free = run("free", "");
    // Free ends strain the bar uniformly: a gauge in its middle reads the same modulus.
    let gauged = run("gauged", "strain_gauge = [0.3, 0.7]");
    assert!((gauged / free - 1.0).abs() < 0.03, "{gauged} vs {free}");
    // Clamped ends stiffen the whole-length reading, the more so the thicker the held layers.
    let clamped = run("clamped", "protocol = \"clamped_ends\"");
    let thick = run("thick", "protocol = \"clamped_ends\"\nend_layer_mm = 0.3");
    assert!(
        free < clamped && clamped < thick,
        "{free} {clamped} {thick}"
    );

    let bad = d.file(
        "bad.toml",
        &format!("kind = \"tensile\"\n[sample]\n{SAMPLE}[test]\nstrain_gauge = [0.7, 0.3]\n{beam}"),
    );
    let err = dem_err!("run", path(&bad), "--out", path(&d.join("bad")));
    assert!(
        err.contains("bad.toml") && err.contains("strain_gauge"),
        "{err}"
    );
    assert!(!d.join("bad").exists());
}
