//! The same config and seed give the same results on one and two threads, for every
//! experiment kind and every solver path: box and periodic specimens, static tensile tests,
//! explicit and sequentially linear coolings, a heating. Each shipped config runs in quick
//! mode on 1 and 2 threads, and every result file is compared but for the wall times.

use std::collections::BTreeMap;
use std::path::Path;

use crate::util::{Dir, path};

const CONFIGS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs");

/// A timing, not a result: a JSON key or CSV column that names a wall time.
fn is_timing(name: &str) -> bool {
    name.contains("wall") || name.ends_with("_seconds")
}

fn without_timings(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(map) => {
            map.retain(|k, _| !is_timing(k));
            map.values_mut().for_each(without_timings);
        }
        serde_json::Value::Array(items) => items.iter_mut().for_each(without_timings),
        _ => {}
    }
}

/// Every result file below `dir` by its relative path, timings removed. The per-case files
/// of `cases/` are left out: they are the resumable caches of the results compared here,
/// and hold their wall times unnamed.
fn results(dir: &Path) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    let mut pending = vec![dir.to_path_buf()];
    while let Some(d) = pending.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let p = entry.unwrap().path();
            let rel = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
            if p.is_dir() {
                if rel != "cases" {
                    pending.push(p);
                }
                continue;
            }
            let text = || std::fs::read_to_string(&p).unwrap();
            let kept = match p.extension().and_then(|e| e.to_str()) {
                Some("json") => {
                    let mut v: serde_json::Value = serde_json::from_str(&text()).unwrap();
                    without_timings(&mut v);
                    v.to_string()
                }
                Some("csv") => {
                    let text = text();
                    let mut lines = text.lines();
                    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
                    let keep = |row: &str| {
                        row.split(',')
                            .zip(&header)
                            .filter(|(_, h)| !is_timing(h))
                            .map(|(v, _)| v)
                            .collect::<Vec<_>>()
                            .join(",")
                    };
                    std::iter::once(keep(&header.join(",")))
                        .chain(lines.map(keep))
                        .collect::<Vec<_>>()
                        .join("\n")
                }
                Some("toml" | "vtp" | "txt") => text(),
                // Figures and the report draw the values compared above.
                _ => continue,
            };
            out.insert(rel, kept);
        }
    }
    out
}

/// Runs `config` (in quick mode, if it has one) on 1 and 2 threads (with `law`, if any) into `d`, asserts
/// the results are the same, and gives the one-thread folder.
fn same_on_one_and_two_threads(d: &Dir, config: &str, law: Option<&Path>) -> std::path::PathBuf {
    let file = format!("{CONFIGS}/{config}.toml");
    let outs = ["1", "2"].map(|threads| {
        let out = d.join(&format!("{config}_{threads}"));
        let mut args = vec!["run", &file, "--threads", threads, "--out", path(&out)];
        // A sample experiment writes the sample asked for (`--quick` is refused there).
        if config != "sample" {
            args.push("--quick");
        }
        if let Some(law) = law {
            args.extend(["--law", path(law)]);
        }
        let run = crate::util::run(&args);
        assert!(
            run.status.success(),
            "{config} on {threads} thread(s): {}",
            String::from_utf8_lossy(&run.stderr)
        );
        out
    });
    let (one, two) = (results(&outs[0]), results(&outs[1]));
    assert!(one.contains_key("summary.json"), "{config}: no summary");
    assert_eq!(
        one.keys().collect::<Vec<_>>(),
        two.keys().collect::<Vec<_>>(),
        "{config}: the same files"
    );
    for (name, a) in &one {
        assert!(
            a == &two[name],
            "{config}: {name} differs between 1 and 2 threads"
        );
    }
    outs[0].clone()
}

#[test]
fn every_box_kind_gives_the_same_results_on_one_and_two_threads() {
    let d = Dir::new();
    // Static tensile tests of boxes (the calibration sweep), which also make the law.
    let cal = same_on_one_and_two_threads(&d, "calibration", None);
    let law = cal.join("calibration_law.toml");
    for config in ["tensile", "sample"] {
        same_on_one_and_two_threads(&d, config, None);
    }
    for config in [
        "validation",
        // Explicit cooling, then the frozen static test.
        "cooling",
        // Sequentially linear coolings (volume fraction sweep) and a heating.
        "fig7_coarse",
        "heating",
    ] {
        same_on_one_and_two_threads(&d, config, Some(&law));
    }
}

#[test]
fn every_periodic_kind_gives_the_same_results_on_one_and_two_threads() {
    let d = Dir::new();
    // Homogenised cells (static), which also make the periodic law.
    let cal = same_on_one_and_two_threads(&d, "calibration_periodic", None);
    let law = cal.join("calibration_law.toml");
    // Explicit and sequentially linear coolings of cells.
    for config in ["cooling_periodic", "fig7_periodic"] {
        same_on_one_and_two_threads(&d, config, Some(&law));
    }
}
