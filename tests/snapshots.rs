//! Snapshots and logs of coolings: every `.vtp`, `.pvd` and log file read back by an XML
//! parser and by hand, with the counts, names and values the run's summary and sample give;
//! a cooled two-phase sample breaks matrix and interface bonds only, as many of each class
//! as the summary says; a periodic cell draws no bond longer than the bonding bound. The
//! tensile kind's curves, read back against its own result, and the figures' sizes.

use std::collections::{BTreeSet, HashMap};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use crate::util::{Dir, Vtp, path, read_pvd, read_vtp};

const CONFIGS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs");

/// A quick calibration law (box or periodic protocol), made once for the whole binary.
fn law(periodic: bool) -> PathBuf {
    static LAWS: OnceLock<Dir> = OnceLock::new();
    let d = LAWS.get_or_init(Dir::new);
    let name = if periodic {
        "calibration_periodic"
    } else {
        "calibration"
    };
    let out = d.join(name);
    let file = out.join("calibration_law.toml");
    static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _guard = LOCK.lock().unwrap();
    if !file.exists() {
        dem_ok!(
            "run",
            &format!("{CONFIGS}/{name}.toml"),
            "--quick",
            "--out",
            path(&out)
        );
    }
    file
}

/// A shipped config with its law, solver and extra sections changed.
fn config(d: &Dir, name: &str, solver: &str, law: &Path, extra: &str) -> PathBuf {
    let text = std::fs::read_to_string(format!("{CONFIGS}/{name}.toml")).unwrap();
    let text: String = text
        .lines()
        .map(|l| {
            if l.starts_with("law = ") {
                format!("law = {:?}", path(law))
            } else if l.starts_with("solver = ") {
                format!("solver = {solver:?}")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let file = d.join(&format!("{name}_{solver}.toml"));
    std::fs::write(&file, format!("{text}\n{extra}\n")).unwrap();
    file
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// Checks a series and gives the last snapshot's cracks file and the series' times.
fn check_series(dir: &Path, elements: usize, bonds: usize, fields: &[&str]) -> (Vtp, Vec<f64>) {
    let entries = read_pvd(&dir.join("series.pvd"));
    assert!(!entries.is_empty() && entries.len().is_multiple_of(4));
    let mut times = vec![];
    for (k, group) in entries.chunks(4).enumerate() {
        let parts: Vec<u32> = group.iter().map(|e| e.1).collect();
        assert_eq!(parts, [0, 1, 2, 3]);
        assert!(group.iter().all(|e| e.0 == group[0].0 && e.0.is_finite()));
        times.push(group[0].0);
        for (stem, e) in ["bonds", "cracks", "spheres", "box"].iter().zip(group) {
            assert_eq!(e.2, format!("{stem}_{k:04}.vtp"));
        }
        let spheres = read_vtp(&dir.join(&group[2].2));
        assert_eq!(spheres.count("NumberOfPoints"), elements);
        assert_eq!(spheres.count("NumberOfVerts"), elements);
        for name in ["radius", "phase", "element", "broken_share", "displacement"] {
            let v = spheres.get("PointData", name);
            assert!(v.iter().all(|x| x.is_finite()), "{name}");
        }
        for f in fields {
            let (c, v) = &spheres.arrays[&("PointData".to_string(), f.to_string())];
            assert_eq!(v.len(), c * elements, "{f}");
            assert!(v.iter().all(|x| x.is_finite()), "{f}");
        }
        let all = read_vtp(&dir.join(&group[0].2));
        let ids: BTreeSet<u64> = all
            .get("CellData", "bond")
            .iter()
            .map(|&b| b as u64)
            .collect();
        assert_eq!(ids.len(), bonds, "every bond drawn");
        let alive = all.get("CellData", "alive");
        let broken_at = all.get("CellData", "break_temperature_c");
        let step = all.get("CellData", "break_step");
        for c in 0..alive.len() {
            // A broken bond knows when it broke; an intact one has NaN and -1.
            assert_eq!(alive[c] == 0.0, broken_at[c].is_finite(), "line {c}");
            assert_eq!(alive[c] == 0.0, step[c] >= 0.0, "line {c}");
        }
        for name in ["axial_force_n", "failure_ratio"] {
            if let Some((_, v)) = all.arrays.get(&("CellData".to_string(), name.to_string())) {
                assert!(v.iter().all(|x| x.is_finite()), "{name}");
            }
        }
        let frame = read_vtp(&dir.join(&group[3].2));
        assert_eq!(
            (frame.count("NumberOfPoints"), frame.count("NumberOfLines")),
            (8, 12)
        );
    }
    assert!(times.windows(2).all(|w| w[0] <= w[1]), "{times:?}");
    let last = &entries[entries.len() - 3].2;
    (read_vtp(&dir.join(last)), times)
}

/// Broken bonds by class in a cracks file (matrix, inclusion, interface with bridges),
/// each bond once however many pieces draw it.
fn broken_by_class(cracks: &Vtp) -> [u64; 3] {
    let mut seen = BTreeSet::new();
    let mut counts = [0; 3];
    let (bond, class) = (
        cracks.get("CellData", "bond"),
        cracks.get("CellData", "class"),
    );
    for (b, c) in bond.iter().zip(class) {
        if seen.insert(*b as u64) {
            counts[[0, 1, 2, 2][*c as usize]] += 1;
        }
    }
    counts
}

fn case_counts(summary: &serde_json::Value) -> (usize, usize, [u64; 3]) {
    let case = &summary["result"]["cases"][0];
    let by_class: Vec<u64> = case["broken_by_class"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    let bonds: u64 = case["bonds_by_class"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .sum();
    (
        case["elements"].as_u64().unwrap() as usize,
        bonds as usize,
        [by_class[0], by_class[1], by_class[2]],
    )
}

#[test]
fn a_sequential_cooling_writes_a_series_whose_cracks_are_the_summary() {
    let d = Dir::new();
    let file = config(
        &d,
        "cooling",
        "sequential",
        &law(false),
        "[snapshots]\nevery_events = 40\nevery_kelvin = 100.0\n",
    );
    let out = d.join("out");
    dem_ok!("run", path(&file), "--quick", "--out", path(&out));
    let summary = json(&out.join("summary.json"));
    let (elements, bonds, by_class) = case_counts(&summary);
    let dir = out.join("snapshots/fraction0.300_sample0");
    let (cracks, times) = check_series(&dir, elements, bonds, &["rotation_rad", "stress_pa"]);
    // The physics: glass shrinks onto the alumina; matrix and interface bonds break, no
    // bond inside an inclusion, and the cracks file has the summary's counts.
    assert_eq!(broken_by_class(&cracks), by_class);
    assert_eq!(by_class[1], 0, "no bond inside the alumina breaks");
    assert!(
        by_class[0] + by_class[2] > 0,
        "the cooling cracks the matrix"
    );
    // The last time value is the whole |ΔT|, 430 K.
    assert_eq!(*times.last().unwrap(), 430.0);
    // The damage figure: a PNG of the base size and an SVG that parses.
    assert_eq!(png_size(&out.join("damage.png")), (900, 640));
    let svg = std::fs::read_to_string(out.join("damage.svg")).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    for name in ["matrix", "interface"] {
        assert!(
            doc.descendants()
                .any(|n| n.text().map(str::trim) == Some(name)),
            "no legend entry {name}"
        );
    }
}

#[test]
fn an_explicit_periodic_cooling_writes_its_series_and_its_log() {
    let d = Dir::new();
    let file = config(
        &d,
        "cooling_periodic",
        "explicit",
        &law(true),
        "[snapshots]\nevery_kelvin = 150.0\n[log]\nevery_steps = 250\n",
    );
    let out = d.join("out");
    dem_ok!("run", path(&file), "--quick", "--out", path(&out));
    let summary = json(&out.join("summary.json"));
    let (elements, bonds, by_class) = case_counts(&summary);
    let dir = out.join("snapshots/fraction0.300_sample0");
    let (cracks, times) = check_series(&dir, elements, bonds, &["velocity", "spin", "stress_pa"]);
    assert_eq!(broken_by_class(&cracks), by_class);
    assert_eq!(by_class[1], 0, "no bond inside the alumina breaks");
    // 150 and 300 K on the ramp, and the final state.
    assert_eq!(times.len(), 3, "{times:?}");
    // No drawn bond piece is longer than a bond may be: the bonding cutoff (3 (R_i + R_j)
    // at most), the cell shrunk by the cooling.
    let last = read_pvd(&dir.join("series.pvd"));
    let all = read_vtp(&dir.join(&last[last.len() - 4].2));
    let r_max = all
        .get("PointData", "radius")
        .iter()
        .copied()
        .fold(0.0, f64::max);
    let points = all.get("Points", "Points");
    let conn = all.get("Lines", "connectivity");
    for (k, line) in conn.chunks(2).enumerate() {
        let p = |i: f64| &points[3 * i as usize..3 * i as usize + 3];
        let (a, b) = (p(line[0]), p(line[1]));
        let len = (0..3).map(|c| (a[c] - b[c]).powi(2)).sum::<f64>().sqrt();
        assert!(len <= 3.0 * 2.0 * r_max, "line {k}: {len} m");
    }
    // The log: a row every 250 steps, finite numbers, the broken count rising to the
    // summary's, and the macro stress of the free cell.
    let log = std::fs::read_to_string(out.join("logs/fraction0.300_sample0.csv")).unwrap();
    let mut lines = log.lines();
    assert_eq!(
        lines.next().unwrap(),
        "step,time_s,temperature_c,kinetic_j,elastic_j,dissipated_j,released_j,kinetic_ratio,force_ratio,broken_bonds,sxx_pa,syy_pa,szz_pa,syz_pa,sxz_pa,sxy_pa"
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert!(rows.len() >= 4);
    for (k, r) in rows.iter().enumerate() {
        assert_eq!(r.len(), 16);
        assert_eq!(r[0], 250.0 * (k + 1) as f64);
        assert!(r.iter().all(|v| v.is_finite()), "row {k}: {r:?}");
        assert!(r[2] <= 450.0 && r[2] >= 20.0 - 1e-9);
    }
    assert!(rows.windows(2).all(|w| w[0][9] <= w[1][9]));
    assert!(rows.last().unwrap()[9] <= by_class.iter().sum::<u64>() as f64);
}

#[test]
fn a_cooling_without_snapshots_keys_writes_its_final_state_and_a_bad_interval_is_refused() {
    let d = Dir::new();
    let file = config(
        &d,
        "heating",
        "sequential",
        &law(false),
        "[snapshots]\nevery_events = 0\n",
    );
    let out = d.join("refused");
    let run = crate::util::run(&["run", path(&file), "--quick", "--out", path(&out)]);
    assert!(!run.status.success());
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(err.contains("snapshots.every_events"), "{err}");
    assert!(!out.exists(), "no output folder for a refused config");
    for (extra, key) in [
        ("[snapshots]\nevery_steps = 100\n", "snapshots.every_steps"),
        ("[log]\nevery_steps = 100\n", "log"),
    ] {
        let file = config(&d, "heating", "sequential", &law(false), extra);
        let run = crate::util::run(&["run", path(&file), "--quick", "--out", path(&out)]);
        assert!(!run.status.success(), "{key}");
        let err = String::from_utf8_lossy(&run.stderr);
        assert!(
            err.contains(key) && err.contains("sequentially linear"),
            "{err}"
        );
        assert!(!out.exists());
    }
    let file = config(&d, "heating", "sequential", &law(false), "");
    let out = d.join("out");
    dem_ok!("run", path(&file), "--quick", "--out", path(&out));
    let entries = read_pvd(&out.join("snapshots/fraction0.300_sample0/series.pvd"));
    assert_eq!(entries.len(), 4, "the final state alone");
}

/// Rows of a numeric CSV with its header checked.
fn read_curve(p: &Path, header: &str) -> Vec<(f64, f64)> {
    let text = std::fs::read_to_string(p).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some(header));
    lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|t| t.parse().unwrap()).collect();
            assert_eq!(v.len(), 2);
            assert!(v.iter().all(|x| x.is_finite()));
            (v[0], v[1])
        })
        .collect()
}

/// Width and height from a PNG's IHDR chunk.
fn png_size(p: &Path) -> (u32, u32) {
    let b = std::fs::read(p).unwrap();
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(&b[12..16], b"IHDR");
    let at = |k: usize| u32::from_be_bytes([b[k], b[k + 1], b[k + 2], b[k + 3]]);
    (at(16), at(20))
}

#[test]
fn a_tensile_test_to_failure_writes_its_curves_and_figures() {
    let d = Dir::new();
    let text = std::fs::read_to_string(format!("{CONFIGS}/tensile.toml")).unwrap();
    let file = d.join("tensile.toml");
    std::fs::write(
        &file,
        format!("{text}\n[failure]\nbond_strength_mpa = 30.0\n"),
    )
    .unwrap();
    let out = d.join("out");
    dem_ok!(
        "run",
        path(&file),
        "--quick",
        "--figure-scale",
        "2",
        "--out",
        path(&out)
    );
    let result = json(&out.join("result.json"));
    let e = result["young_modulus_gpa"].as_f64().unwrap() * 1e9;
    let curve = read_curve(&out.join("stress_strain.csv"), "strain,stress_mpa");
    assert_eq!(curve[0], (0.0, 0.0));
    // The first event is the intact sample's linear response: its slope is the elastic
    // test's E, from a solve of its own.
    let (e1, s1) = curve[1];
    assert!(
        (s1 * 1e6 / e1 / e - 1.0).abs() < 1e-4,
        "{} against {e}",
        s1 * 1e6 / e1
    );
    // The peak the result reports is the curve's, and the test went past it.
    let peak = curve.iter().map(|c| c.1).fold(0.0, f64::max);
    let failure = &result["failure"];
    assert!((failure["peak_stress_mpa"].as_f64().unwrap() / peak - 1.0).abs() < 1e-12);
    assert!(curve.last().unwrap().1 < 0.7 * peak + 1e-12);
    assert!(failure["broken"].as_u64().unwrap() > 0);
    // The force–displacement curve is the same envelope, scaled by a length and an area.
    let fd = read_curve(
        &out.join("force_displacement.csv"),
        "displacement_m,force_n",
    );
    assert_eq!(fd.len(), curve.len());
    let (l, a) = (fd[1].0 / curve[1].0, fd[1].1 / (curve[1].1 * 1e6));
    for (p, q) in fd.iter().zip(&curve).skip(1) {
        assert!((p.0 / (q.0 * l) - 1.0).abs() < 1e-9);
        assert!((p.1 / (q.1 * 1e6 * a) - 1.0).abs() < 1e-9);
    }
    // A plausible cube: the length and section of a 700-element cube of 0.1 mm spheres.
    assert!(
        l > 5e-4 && l < 3e-3 && a > 2.5e-7 && a < 9e-6,
        "{l} m, {a} m²"
    );
    for fig in ["stress_strain", "force_displacement"] {
        assert_eq!(png_size(&out.join(format!("{fig}.png"))), (1800, 1280));
        let svg = std::fs::read_to_string(out.join(format!("{fig}.svg"))).unwrap();
        roxmltree::Document::parse(&svg).unwrap();
    }
}

/// A LAMMPS text file's `ITEM:` frame: the items' header lines and the rows after the last.
struct Frame {
    timestep: u64,
    count: usize,
    periodic: bool,
    columns: Vec<String>,
    rows: Vec<Vec<f64>>,
}

fn read_frame(p: &Path, count_item: &str, rows_item: &str) -> Frame {
    let text = std::fs::read_to_string(p).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "ITEM: TIMESTEP", "{}", p.display());
    let timestep = lines[1].parse().unwrap();
    assert_eq!(lines[2], format!("ITEM: NUMBER OF {count_item}"));
    let count: usize = lines[3].parse().unwrap();
    let bounds = lines[4].strip_prefix("ITEM: BOX BOUNDS ").unwrap();
    assert!(bounds == "pp pp pp" || bounds == "ff ff ff", "{bounds}");
    for l in &lines[5..8] {
        let v: Vec<f64> = l.split(' ').map(|t| t.parse().unwrap()).collect();
        assert!(v.len() == 2 && v[0] < v[1]);
    }
    let columns: Vec<String> = lines[8]
        .strip_prefix(&format!("ITEM: {rows_item} "))
        .unwrap()
        .split(' ')
        .map(String::from)
        .collect();
    let rows: Vec<Vec<f64>> = lines[9..]
        .iter()
        .map(|l| l.split(' ').map(|t| t.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), count);
    assert!(rows.iter().all(|r| r.len() == columns.len()));
    Frame {
        timestep,
        count,
        periodic: bounds == "pp pp pp",
        columns,
        rows,
    }
}

impl Frame {
    fn column(&self, name: &str) -> Vec<f64> {
        let c = self.columns.iter().position(|n| n == name).unwrap();
        self.rows.iter().map(|r| r[c]).collect()
    }
}

/// A LAMMPS data file's header counts and its `Atoms`, `Bond Coeffs` and `Bonds` rows.
struct Data {
    counts: HashMap<String, usize>,
    sections: HashMap<String, Vec<Vec<f64>>>,
    coeff_style: Option<String>,
}

fn read_data(p: &Path) -> Data {
    let text = std::fs::read_to_string(p).unwrap();
    let mut counts = HashMap::new();
    let mut sections: HashMap<String, Vec<Vec<f64>>> = HashMap::new();
    let mut current: Option<String> = None;
    let mut coeff_style = None;
    for line in text.lines().skip(1).filter(|l| !l.trim().is_empty()) {
        let head = line.split('#').next().unwrap().trim();
        if ["Atoms", "Bonds", "Bond Coeffs"].contains(&head) {
            if head == "Bond Coeffs" {
                coeff_style = line.split('#').nth(1).map(|s| s.trim().to_string());
            }
            current = Some(head.to_string());
            continue;
        }
        match &current {
            None => {
                let words: Vec<&str> = head.split(' ').collect();
                if let Ok(n) = words[0].parse::<usize>() {
                    counts.insert(words[1..].join(" "), n);
                }
            }
            Some(s) => sections
                .entry(s.clone())
                .or_default()
                .push(head.split(' ').map(|t| t.parse().unwrap()).collect()),
        }
    }
    Data {
        counts,
        sections,
        coeff_style,
    }
}

#[test]
fn a_tensile_test_to_failure_writes_snapshots_and_lammps_files() {
    let d = Dir::new();
    let text = std::fs::read_to_string(format!("{CONFIGS}/tensile.toml")).unwrap();
    let file = d.join("tensile.toml");
    std::fs::write(
        &file,
        format!(
            "{text}\n[failure]\nbond_strength_mpa = 30.0\n\n[snapshots]\nevery_events = 4\nformats = [\"vtk\", \"lammps\"]\n"
        ),
    )
    .unwrap();
    let out = d.join("out");
    dem_ok!("run", path(&file), "--quick", "--out", path(&out));
    let result = json(&out.join("result.json"));
    let failure = &result["failure"];
    let (broken, events) = (
        failure["broken"].as_u64().unwrap() as usize,
        failure["events"].as_u64().unwrap() as usize,
    );
    let dir = out.join("snapshots").join("failure");
    let entries = read_pvd(&dir.join("series.pvd"));
    // One snapshot every 4 events (those that break bonds) and the final state.
    let snapshots = entries.len() / 4;
    assert_eq!(entries.len() % 4, 0);
    assert!(
        snapshots >= 2 && snapshots <= events / 4 + 1,
        "{snapshots} of {events} events"
    );
    // The time value is the applied strain: it never decreases and stays on the curve.
    let curve = read_curve(&out.join("stress_strain.csv"), "strain,stress_mpa");
    let max_strain = curve.iter().map(|c| c.0).fold(0.0, f64::max);
    let times: Vec<f64> = entries.chunks(4).map(|g| g[0].0).collect();
    assert!(times.windows(2).all(|w| w[0] <= w[1]) && times[0] > 0.0);
    assert!(*times.last().unwrap() <= max_strain * (1.0 + 1e-12));
    let mut last_broken = 0;
    for k in 0..snapshots {
        let bonds = read_vtp(&dir.join(format!("bonds_{k:04}.vtp")));
        let cracks = read_vtp(&dir.join(format!("cracks_{k:04}.vtp")));
        let total = bonds.count("NumberOfLines");
        let n = bonds.count("NumberOfPoints");
        // The cracks grow; the LAMMPS frames hold the same bonds, split intact / broken.
        let c = cracks.count("NumberOfLines");
        assert!(c >= last_broken);
        last_broken = c;
        let atoms = read_frame(&dir.join(format!("atoms_{k:04}.dump")), "ATOMS", "ATOMS");
        let intact = read_frame(
            &dir.join(format!("bonds_{k:04}.dump")),
            "ENTRIES",
            "ENTRIES",
        );
        let gone = read_frame(
            &dir.join(format!("cracks_{k:04}.dump")),
            "ENTRIES",
            "ENTRIES",
        );
        assert_eq!(atoms.count, n);
        assert!(!atoms.periodic);
        assert_eq!((intact.count + gone.count, gone.count), (total, c));
        assert_eq!(intact.timestep, atoms.timestep);
        assert!(intact.column("alive").iter().all(|a| *a == 1.0));
        assert!(gone.column("alive").iter().all(|a| *a == 0.0));
        assert!(atoms.rows.iter().flatten().all(|v| v.is_finite()));
        // The dump's positions are the vtp's points (the deformed sample).
        let share = atoms.column("broken_share");
        assert_eq!(share, bonds.get("PointData", "broken_share"));
        for col in ["displacement[1]", "rotation_rad[3]", "stress_pa[9]"] {
            assert_eq!(atoms.column(col).len(), n, "{col}");
        }
        for col in ["axial_force_n", "failure_ratio", "break_step"] {
            assert_eq!(gone.column(col).len(), c, "{col}");
        }
        assert!(gone.column("break_step").iter().all(|e| *e >= 1.0));
    }
    assert_eq!(last_broken, broken);
    // Watching does not change the test: the same curve, bit for bit, without snapshots.
    let plain = d.join("plain.toml");
    std::fs::write(
        &plain,
        format!("{text}\n[failure]\nbond_strength_mpa = 30.0\n"),
    )
    .unwrap();
    let unwatched = d.join("unwatched");
    dem_ok!("run", path(&plain), "--quick", "--out", path(&unwatched));
    assert_eq!(
        std::fs::read(out.join("stress_strain.csv")).unwrap(),
        std::fs::read(unwatched.join("stress_strain.csv")).unwrap()
    );
    // The data file of the last snapshot: the intact bonds, one type per bond with the
    // coefficients of the beam, checked against the beam formulas from the file's own
    // geometry and the calibrated E_μ, r_μ.
    let data = read_data(&dir.join(format!("sample_{:04}.data", snapshots - 1)));
    let atoms = &data.sections["Atoms"];
    let bonds = &data.sections["Bonds"];
    let coeffs = &data.sections["Bond Coeffs"];
    let total = read_vtp(&dir.join("bonds_0000.vtp")).count("NumberOfLines");
    assert_eq!(data.coeff_style.as_deref(), Some("bpm/rotational"));
    assert_eq!(data.counts["atoms"], atoms.len());
    assert_eq!(data.counts["bonds"], total - broken);
    assert_eq!(bonds.len(), total - broken);
    assert_eq!((data.counts["bond types"], coeffs.len()), (total, total));
    let (em, rm) = (
        result["e_m_gpa"].as_f64().unwrap() * 1e9,
        result["r_m"].as_f64().unwrap(),
    );
    let sigma = 30e6;
    let pi = std::f64::consts::PI;
    for row in bonds {
        let (ty, i, j) = (row[1] as usize, row[2] as usize - 1, row[3] as usize - 1);
        let c = &coeffs[ty - 1];
        assert_eq!((c.len(), c[0] as usize), (13, ty));
        let centre = |a: usize| glam::DVec3::new(atoms[a][5], atoms[a][6], atoms[a][7]);
        let l = (centre(j) - centre(i)).length();
        let r = rm * 0.25 * (atoms[i][3] + atoms[j][3]);
        let (s, inertia) = (pi * r * r, pi * r.powi(4) / 4.0);
        let close = |a: f64, b: f64| (a / b - 1.0).abs() < 1e-9;
        assert!(
            close(c[1], em * s / l),
            "Kr {} against {}",
            c[1],
            em * s / l
        );
        assert!(close(c[2], 12.0 * em * inertia / l.powi(3)), "Ks");
        assert!(close(c[4], em * inertia / l), "Kb");
        assert!(close(c[5], sigma * s) && close(c[8], sigma * inertia / r));
        assert!(c[6] >= 1e30 && c[7] >= 1e30 && c[9..].iter().all(|g| *g == 0.0));
    }
}

#[test]
fn tensile_snapshots_a_test_cannot_show_are_refused_before_any_compute() {
    let d = Dir::new();
    let text = std::fs::read_to_string(format!("{CONFIGS}/tensile.toml")).unwrap();
    let failure = "\n[failure]\nbond_strength_mpa = 30.0\n";
    for (name, extra, key) in [
        (
            "nofailure",
            "\n[snapshots]\nevery_events = 2\n",
            "key `snapshots`",
        ),
        (
            "kelvin",
            &format!("{failure}\n[snapshots]\nevery_kelvin = 5.0\n") as &str,
            "key `snapshots.every_kelvin`",
        ),
        (
            "temperature",
            &format!("{failure}\n[snapshots]\ntime_value = \"temperature_c\"\n"),
            "key `snapshots.time_value`",
        ),
        (
            "fields",
            &format!("{failure}\n[snapshots]\nfields = [\"velocity\"]\n"),
            "key `snapshots.fields`",
        ),
    ] {
        let file = d.join(&format!("{name}.toml"));
        std::fs::write(&file, format!("{text}{extra}")).unwrap();
        let out = d.join(name);
        let err = dem_err!("run", path(&file), "--quick", "--out", path(&out));
        assert!(
            err.contains(&format!("{name}.toml")) && err.contains(key),
            "{err}"
        );
        assert!(!out.exists(), "{name}: no output folder");
    }
}
