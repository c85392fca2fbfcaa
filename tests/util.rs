//! Test utilities: a temporary project folder and the `dem` binary.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A small calibration sweep: 25 tests on 300-element samples, five cases.
pub(crate) const SMALL_SWEEP: &str = r#"
kind = "calibration"
[sample]
elements = 300
seed = 3
[sweep]
young_modulus_gpa = [500.0]
radius_ratio = [0.2, 0.4, 0.6, 0.8, 1.0]
coordination = [5.5, 6.5, 7.5, 8.5, 9.5]
samples = 1
"#;

/// A one-row validation of glass on 300 elements with the law at `law`.
pub(crate) fn small_validation(law: &str) -> String {
    format!(
        "kind = \"validation\"\nlaw = \"{law}\"\ncoordination = [6.5]\nsamples = 1\nextrapolate = true\n[sample]\nelements = 300\nseed = 11\n[[material]]\nname = \"glass\"\nyoung_modulus_gpa = 72.0\npoisson_ratio = 0.23\n"
    )
}

/// SHA-256 of a file by the system's `sha256sum`, a hasher this code does not share.
pub(crate) fn sha256sum(p: &Path) -> String {
    let out = Command::new("sha256sum")
        .arg(p)
        .output()
        .expect("sha256sum runs");
    assert!(out.status.success(), "sha256sum {}", p.display());
    String::from_utf8_lossy(&out.stdout)
        .split_whitespace()
        .next()
        .expect("a hash")
        .to_string()
}

/// A `summary.json` as JSON.
pub(crate) fn summary(folder: &Path) -> serde_json::Value {
    let p = folder.join("summary.json");
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&text).expect("summary.json is JSON")
}

/// A temporary folder that holds experiment files and results.
pub(crate) struct Dir {
    _tmp: tempfile::TempDir,
    pub(crate) path: PathBuf,
}

impl Dir {
    pub(crate) fn new() -> Self {
        let tmp = tempfile::tempdir().expect("temporary folder");
        let path = tmp.path().to_path_buf();
        Self { _tmp: tmp, path }
    }

    /// Writes `text` to `name` in the folder and returns its path.
    pub(crate) fn file(&self, name: &str, text: &str) -> PathBuf {
        let p = self.path.join(name);
        std::fs::write(&p, text).expect("write test file");
        p
    }

    pub(crate) fn join(&self, name: &str) -> PathBuf {
        self.path.join(name)
    }
}

/// The `dem` command.
pub(crate) fn dem() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_dem"));
    c.arg("--quiet");
    c
}

/// Runs `dem` with `args`; returns the output.
pub(crate) fn run(args: &[&str]) -> Output {
    dem().args(args).output().expect("dem runs")
}

/// Runs `dem` and asserts success.
macro_rules! dem_ok {
    ($($arg:expr),* $(,)?) => {{
        let out = crate::util::run(&[$($arg),*]);
        assert!(out.status.success(), "dem {:?} failed:\n{}", [$($arg),*], String::from_utf8_lossy(&out.stderr));
        String::from_utf8_lossy(&out.stdout).into_owned()
    }};
}

/// Runs `dem` and asserts failure; returns stderr.
macro_rules! dem_err {
    ($($arg:expr),* $(,)?) => {{
        let out = crate::util::run(&[$($arg),*]);
        assert!(!out.status.success(), "dem {:?} should have failed", [$($arg),*]);
        String::from_utf8_lossy(&out.stderr).into_owned()
    }};
}

/// The rows of a CSV with the named columns dropped (timings differ between runs).
pub(crate) fn csv_without(path: &Path, drop: &[&str]) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let keep: Vec<usize> = (0..header.len())
        .filter(|&k| !drop.contains(&header[k]))
        .collect();
    let mut rows: Vec<Vec<String>> = lines
        .map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            keep.iter().map(|&k| v[k].to_string()).collect()
        })
        .collect();
    rows.sort();
    rows
}

pub(crate) fn path(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// The arrays of an ASCII `.vtp` piece, read by an XML parser, by section and name (NaN kept), and its counts.
pub(crate) struct Vtp {
    pub(crate) counts: HashMap<String, usize>,
    pub(crate) arrays: HashMap<(String, String), (usize, Vec<f64>)>,
}

pub(crate) fn read_vtp(p: &Path) -> Vtp {
    let text = std::fs::read_to_string(p).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    let piece = doc.descendants().find(|n| n.has_tag_name("Piece")).unwrap();
    let counts = piece
        .attributes()
        .map(|a| (a.name().to_string(), a.value().parse().unwrap()))
        .collect();
    let mut arrays = HashMap::new();
    for section in piece.children().filter(|n| n.is_element()) {
        for a in section.children().filter(|n| n.has_tag_name("DataArray")) {
            let values: Vec<f64> = a
                .text()
                .unwrap_or("")
                .split_whitespace()
                .map(|t| t.parse().unwrap())
                .collect();
            let components = a
                .attribute("NumberOfComponents")
                .map_or(1, |c| c.parse().unwrap());
            let name = a.attribute("Name").unwrap_or("").to_string();
            arrays.insert(
                (section.tag_name().name().to_string(), name),
                (components, values),
            );
        }
    }
    Vtp { counts, arrays }
}

impl Vtp {
    pub(crate) fn get(&self, section: &str, name: &str) -> &[f64] {
        &self
            .arrays
            .get(&(section.to_string(), name.to_string()))
            .unwrap_or_else(|| panic!("no {section} array {name}"))
            .1
    }
    pub(crate) fn count(&self, what: &str) -> usize {
        self.counts[what]
    }
    /// Whether every value of every array is finite.
    pub(crate) fn all_finite(&self) -> bool {
        self.arrays
            .values()
            .all(|(_, v)| v.iter().all(|x| x.is_finite()))
    }
}

/// The `.pvd` entries (time, part, file).
pub(crate) fn read_pvd(p: &Path) -> Vec<(f64, u32, String)> {
    let text = std::fs::read_to_string(p).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    doc.descendants()
        .filter(|n| n.has_tag_name("DataSet"))
        .map(|n| {
            (
                n.attribute("timestep").unwrap().parse().unwrap(),
                n.attribute("part").unwrap().parse().unwrap(),
                n.attribute("file").unwrap().to_string(),
            )
        })
        .collect()
}
