//! `cargo xtask bench`: the speed table of docs/performance.md, measured on this machine.
//!
//! It builds the release `dem` binary and the `explicit_speed` example, runs them as a user
//! would, and writes what they print into a dated table with the host, the commit and the
//! commands, between the page's `<!-- bench:start -->` and `<!-- bench:end -->` markers. The
//! rest of the page is left alone. Timings on a shared machine move with its load: the table
//! says when and where it was measured, and comparisons belong to runs made back to back.
//!
//! What it runs: the explicit step at each size on one and two threads, with the failure test
//! and frozen (`explicit_speed`, best of five short runs, and the solver's stage counters on
//! one and two threads); the static tensile test at each size (`dem bench`); one explicit box cooling
//! (`dem run configs/cooling.toml`, with the law of a quick calibration made first, untimed).
//! This machine's memory bandwidth (the `memory_bandwidth` example: STREAM triad, one thread
//! and all), and the ceiling it sets on the explicit step: bandwidth over the bytes the bond
//! pass streams per bond update (80 frozen, 120 with the failure test; the gathers of both
//! ends' poses and the write-back of their loads come on top, so the true ceiling is lower).
//!
//! LAMMPS, where its Python module imports (the PyPI wheel `lammps`, with its BPM package): the
//! same packing at each explicit size up to 100k elements (`peer_export`), `docs/peers/lammps_bpm_break.in` on one
//! process (`bpm/rotational` with its breaking test on), bond-updates per second from the
//! "Loop time" of its timed run, beside `dem`'s one-thread failure-test figure. Yade and
//! ESyS-Particle are not run: `docs/peers/` has their scripts, run by hand.

use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;
use std::time::Instant;

/// What to measure.
pub(crate) struct Plan {
    /// Element counts of the explicit step.
    pub(crate) explicit_sizes: Vec<usize>,
    /// Element counts of the static tensile test.
    pub(crate) static_sizes: Vec<usize>,
    /// Whether to time the cooling of `configs/cooling.toml`.
    pub(crate) cooling: bool,
}

/// Bytes the bond pass streams per bond update, frozen and with the failure test (bonds made at
/// the identity orientation; docs/performance.md, "Cost of one step per bond").
const STREAMED_BYTES: [(&str, f64); 2] = [("frozen", 80.0), ("failure test", 120.0)];

/// One explicit figure: M bond-updates/s.
struct ExplicitRow {
    elements: usize,
    threads: usize,
    failure: &'static str,
    rate: f64,
}

/// The largest sample the peers run: LAMMPS's timed 2200 steps of `lammps_bpm_break.in`
/// take about 40 minutes at a million elements on a 2-core machine.
const PEER_MAX_ELEMENTS: usize = 100_000;

/// Runs `plan` and writes the table into `root/docs/performance.md`; returns the table.
///
/// # Errors
/// A build or run that fails, or output that does not parse, as a message.
pub(crate) fn bench(root: &Path, plan: &Plan) -> Result<String, String> {
    run_ok(
        Command::new(env!("CARGO"))
            .current_dir(root)
            .args(["build", "--release", "-p", "dem-exp", "--bin", "dem"])
            .args(["--example", "explicit_speed"]),
    )?;
    run_ok(Command::new(env!("CARGO")).current_dir(root).args([
        "build",
        "--release",
        "-p",
        "dem-solve",
        "--example",
        "memory_bandwidth",
    ]))?;
    eprintln!("memory bandwidth");
    let bandwidth = bandwidth_rows(&run_ok(&mut Command::new(
        root.join("target/release/examples/memory_bandwidth"),
    ))?);
    let dem = root.join("target/release/dem");
    let speed = root.join("target/release/examples/explicit_speed");
    let mut explicit = Vec::new();
    let mut stages = Vec::new();
    for &n in &plan.explicit_sizes {
        eprintln!("explicit step, {n} elements");
        let out = run_ok(Command::new(&speed).arg(n.to_string()))?;
        for line in out.lines() {
            if let Some(row) = explicit_row(n, line) {
                explicit.push(row);
            } else if line.contains(" thread(s), ") && line.contains("per bond-update") {
                stages.push((n, line.trim().to_string()));
            }
        }
    }
    let mut statics = Vec::new();
    for &n in &plan.static_sizes {
        eprintln!("static tensile test, {n} elements");
        let out = run_ok(
            Command::new(&dem)
                .args(["bench", "--quiet", "--steps", "10", "--elements"])
                .arg(n.to_string()),
        )?;
        let line = out
            .lines()
            .rev()
            .find(|l| l.starts_with('{'))
            .ok_or(format!(
                "dem bench --elements {n}: no result line in {out:?}"
            ))?;
        statics.push((
            n,
            json_number(line, "static_cg_s")?,
            json_number(line, "cg_iterations")?,
            json_number(line, "threads")?,
        ));
    }
    let mut peers = Vec::new();
    if lammps_imports() {
        run_ok(Command::new(env!("CARGO")).current_dir(root).args([
            "build",
            "--release",
            "-p",
            "dem-exp",
            "--example",
            "peer_export",
        ]))?;
        for &n in plan
            .explicit_sizes
            .iter()
            .filter(|&&n| n <= PEER_MAX_ELEMENTS)
        {
            eprintln!("LAMMPS, {n} elements");
            peers.push((n, lammps_rate(root, n)?));
        }
    } else {
        eprintln!("LAMMPS not run: python3 cannot start it (pip install lammps mpich)");
    }
    let cooling = if plan.cooling {
        eprintln!("cooling of configs/cooling.toml");
        let out = std::env::temp_dir().join(format!("dem-bench-cooling-{}", std::process::id()));
        // The cooling needs a law; a quick calibration makes one in seconds, untimed.
        run_ok(
            Command::new(&dem)
                .current_dir(root)
                .args([
                    "--quiet",
                    "run",
                    "configs/calibration.toml",
                    "--quick",
                    "--out",
                ])
                .arg(out.join("calibration")),
        )?;
        let start = Instant::now();
        run_ok(
            Command::new(&dem)
                .current_dir(root)
                .args(["--quiet", "run", "configs/cooling.toml", "--law"])
                .arg(out.join("calibration/calibration_law.toml"))
                .arg("--out")
                .arg(out.join("cooling")),
        )?;
        let wall = start.elapsed().as_secs_f64();
        let _ = std::fs::remove_dir_all(&out);
        Some(wall)
    } else {
        None
    };
    let table = render(
        plan,
        &explicit,
        &stages,
        &statics,
        &peers,
        &bandwidth,
        cooling,
        &host(root),
    );
    let page = root.join("docs/performance.md");
    let text = std::fs::read_to_string(&page).map_err(|e| format!("{}: {e}", page.display()))?;
    let replaced = replace_between(&text, "<!-- bench:start -->", "<!-- bench:end -->", &table)
        .ok_or(format!(
            "{}: no <!-- bench:start --> … <!-- bench:end --> markers",
            page.display()
        ))?;
    std::fs::write(&page, replaced).map_err(|e| format!("{}: {e}", page.display()))?;
    Ok(table)
}

/// `python3`, with the `lib` folder of its prefix on the library path: the `mpich` wheel that
/// the `lammps` wheel loads puts `libmpi` there, where the loader does not look by itself.
fn python() -> Command {
    let mut cmd = Command::new("python3");
    if let Ok(out) = Command::new("python3")
        .args(["-c", "import sys; print(sys.prefix)"])
        .output()
    {
        let lib = format!("{}/lib", String::from_utf8_lossy(&out.stdout).trim());
        let path = match std::env::var("LD_LIBRARY_PATH") {
            Ok(p) if !p.is_empty() => format!("{lib}:{p}"),
            _ => lib,
        };
        cmd.env("LD_LIBRARY_PATH", path);
    }
    cmd
}

/// `(threads, GB/s)` of the `memory_bandwidth` example's `threads N: X GB/s` lines.
fn bandwidth_rows(out: &str) -> Vec<(usize, f64)> {
    out.lines()
        .filter_map(|l| {
            let rest = l.strip_prefix("threads ")?;
            let (threads, gb) = rest.split_once(": ")?;
            Some((
                threads.parse().ok()?,
                gb.strip_suffix(" GB/s")?.parse().ok()?,
            ))
        })
        .collect()
}

/// Whether `python3` can start LAMMPS.
fn lammps_imports() -> bool {
    python()
        .args([
            "-c",
            "import lammps; lammps.lammps(cmdargs=['-screen', 'none', '-log', 'none']).close()",
        ])
        .output()
        .is_ok_and(|o| o.status.success())
}

/// LAMMPS's M bond-updates/s on the packing of `n` elements: bonds × steps over the loop time
/// of the break script's timed (last) run.
fn lammps_rate(root: &Path, n: usize) -> Result<f64, String> {
    let dir = std::env::temp_dir().join(format!("dem-bench-lammps-{n}-{}", std::process::id()));
    run_ok(
        Command::new(root.join("target/release/examples/peer_export"))
            .arg(n.to_string())
            .arg(&dir),
    )?;
    let script = "lammps_bpm_break.in";
    std::fs::copy(root.join("docs/peers").join(script), dir.join(script))
        .map_err(|e| format!("{script}: {e}"))?;
    run_ok(python().current_dir(&dir).args([
        "-c",
        &format!(
            "import lammps; L = lammps.lammps(cmdargs=['-screen', 'none', '-log', 'log.lammps']); L.file('{script}'); L.close()"
        ),
    ]))?;
    let read = |f: &str| std::fs::read_to_string(dir.join(f)).map_err(|e| format!("{f}: {e}"));
    let rate = loop_rate(&read("data.lmp")?, &read("log.lammps")?);
    let _ = std::fs::remove_dir_all(&dir);
    rate.ok_or(format!(
        "LAMMPS at {n} elements: no bond count in data.lmp or no loop time in log.lammps"
    ))
}

/// M bond-updates/s from a LAMMPS data file's bond count and the last "Loop time of T on P
/// procs for S steps" of its log.
fn loop_rate(data: &str, log: &str) -> Option<f64> {
    // The header's `N bonds` line (the title line above it may end in "bonds" too).
    let bonds: f64 = data.lines().find_map(|l| {
        let mut words = l.split_whitespace();
        let count = words.next()?.parse().ok()?;
        (words.next() == Some("bonds") && words.next().is_none()).then_some(count)
    })?;
    let line = log.lines().rev().find(|l| l.starts_with("Loop time of "))?;
    let words: Vec<&str> = line.split_whitespace().collect();
    let seconds: f64 = words.get(3)?.parse().ok()?;
    let steps: f64 = words.get(8)?.parse().ok()?;
    Some(bonds * steps / seconds / 1e6)
}

/// Runs `cmd`, its standard output if it succeeds.
fn run_ok(cmd: &mut Command) -> Result<String, String> {
    let shown = format!("{cmd:?}");
    let out = cmd.output().map_err(|e| format!("{shown}: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "{shown} failed ({}): {}",
            out.status,
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// A run figure of `explicit_speed`: `  2 thread(s), frozen   : 40.10 M bond-updates/s`.
fn explicit_row(elements: usize, line: &str) -> Option<ExplicitRow> {
    let (threads, rest) = line.trim().split_once(" thread(s), ")?;
    let (name, rate) = rest.split_once(':')?;
    let rate = rate
        .trim()
        .strip_suffix(" M bond-updates/s")?
        .parse()
        .ok()?;
    Some(ExplicitRow {
        elements,
        threads: threads.parse().ok()?,
        failure: if name.trim().starts_with("frozen") {
            "frozen"
        } else {
            "failure test"
        },
        rate,
    })
}

/// The number of `key` in a JSON object line.
fn json_number(line: &str, key: &str) -> Result<f64, String> {
    let value: serde_json::Value =
        serde_json::from_str(line).map_err(|e| format!("{e} in {line}"))?;
    value
        .get(key)
        .and_then(serde_json::Value::as_f64)
        .ok_or(format!("no number {key} in {line}"))
}

/// The machine, the date and the code, as the table's heading states them.
struct Host {
    cpu: String,
    vector: &'static str,
    cores: usize,
    date: String,
    commit: String,
}

fn host(root: &Path) -> Host {
    let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let cpu = cpuinfo
        .lines()
        .find_map(|l| l.strip_prefix("model name").and_then(|r| r.split_once(':')))
        .map_or("unknown CPU".into(), |(_, m)| m.trim().to_string());
    let flags = cpuinfo
        .lines()
        .find_map(|l| l.strip_prefix("flags"))
        .unwrap_or_default();
    let has = |f: &str| flags.split_whitespace().any(|x| x == f);
    let vector = if has("avx512f") {
        "AVX-512"
    } else if has("avx2") {
        "AVX2"
    } else {
        "no AVX2"
    };
    let git = |args: &[&str]| {
        Command::new("git")
            .current_dir(root)
            .args(args)
            .output()
            .ok()
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let mut commit = git(&["rev-parse", "--short", "HEAD"]).unwrap_or_else(|| "unknown".into());
    if git(&["status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| !s.is_empty()) {
        commit.push_str(" with uncommitted changes");
    }
    let date = Command::new("date")
        .args(["-u", "+%Y-%m-%d %H:%M UTC"])
        .output()
        .ok()
        .map_or("unknown date".into(), |o| {
            String::from_utf8_lossy(&o.stdout).trim().to_string()
        });
    Host {
        cpu,
        vector,
        cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
        date,
        commit,
    }
}

fn render(
    plan: &Plan,
    explicit: &[ExplicitRow],
    stages: &[(usize, String)],
    statics: &[(usize, f64, f64, f64)],
    peers: &[(usize, f64)],
    bandwidth: &[(usize, f64)],
    cooling: Option<f64>,
    host: &Host,
) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "Measured {} on {} ({}, {} cores), code {}, by `cargo xtask bench` (explicit sizes {:?}, static sizes {:?}).\n",
        host.date,
        host.cpu,
        host.vector,
        host.cores,
        host.commit,
        plan.explicit_sizes,
        plan.static_sizes
    );
    if !explicit.is_empty() {
        t.push_str("Explicit step, M bond-updates/s (`explicit_speed N`, best of five runs; random packings of `dem bench`, cn 6.5):\n\n");
        t.push_str("| elements | threads | failure test | frozen |\n|---:|---:|---:|---:|\n");
        let mut keys: Vec<(usize, usize)> =
            explicit.iter().map(|r| (r.elements, r.threads)).collect();
        keys.dedup();
        for (n, th) in keys {
            let get = |f: &str| {
                explicit
                    .iter()
                    .find(|r| r.elements == n && r.threads == th && r.failure == f)
                    .map_or("–".into(), |r| format!("{:.1}", r.rate))
            };
            let _ = writeln!(
                t,
                "| {n} | {th} | {} | {} |",
                get("failure test"),
                get("frozen")
            );
        }
        t.push('\n');
    }
    if !stages.is_empty() {
        t.push_str("Stages of the step inside a run, one and two threads (the solver's counters; the bond pass includes the sweep's element updates):\n\n");
        for (n, line) in stages {
            let _ = writeln!(t, "- {n} elements: {line}");
        }
        t.push('\n');
    }
    if !bandwidth.is_empty() {
        let list: Vec<String> = bandwidth
            .iter()
            .map(|(th, gb)| format!("{th} thread(s) {gb:.1} GB/s"))
            .collect();
        let _ = writeln!(
            t,
            "Memory bandwidth (STREAM triad, `memory_bandwidth`): {}. The ceiling it sets on the explicit step, from the bytes the bond pass streams alone (80 per bond update frozen, 120 with the failure test; the poses gathered and the loads written back come on top), and the share of it reached:\n",
            list.join(", ")
        );
        t.push_str("| elements | threads | failure test: ceiling, M/s (reached) | frozen: ceiling, M/s (reached) |\n|---:|---:|---:|---:|\n");
        let mut keys: Vec<(usize, usize)> =
            explicit.iter().map(|r| (r.elements, r.threads)).collect();
        keys.dedup();
        for (n, th) in keys {
            let Some(&(_, gb)) = bandwidth.iter().find(|(t, _)| *t == th) else {
                continue;
            };
            let cell = |failure: &str| {
                let bytes = STREAMED_BYTES
                    .iter()
                    .find(|(f, _)| *f == failure)
                    .map_or(f64::NAN, |(_, b)| *b);
                let ceiling = gb * 1e9 / bytes / 1e6;
                let reached = explicit
                    .iter()
                    .find(|r| r.elements == n && r.threads == th && r.failure == failure)
                    .map_or("–".into(), |r| {
                        format!("{:.0} %", 100.0 * r.rate / ceiling)
                    });
                format!("{ceiling:.0} ({reached})")
            };
            let _ = writeln!(
                t,
                "| {n} | {th} | {} | {} |",
                cell("failure test"),
                cell("frozen")
            );
        }
        t.push('\n');
    }
    if !peers.is_empty() {
        t.push_str("LAMMPS (`bpm/rotational`, breaking test on, no pair forces, one process; `docs/peers/lammps_bpm_break.in` on the same packing) against `dem` on one thread with its failure test, M bond-updates/s:\n\n");
        t.push_str("| elements | LAMMPS | dem | ratio |\n|---:|---:|---:|---:|\n");
        for &(n, rate) in peers {
            let ours = explicit
                .iter()
                .find(|r| r.elements == n && r.threads == 1 && r.failure == "failure test")
                .map(|r| r.rate);
            let _ = writeln!(
                t,
                "| {n} | {rate:.2} | {} | {} |",
                ours.map_or("–".into(), |r| format!("{r:.1}")),
                ours.map_or("–".into(), |r| format!("{:.1}×", r / rate))
            );
        }
        t.push('\n');
    }
    if !statics.is_empty() {
        t.push_str("Static tensile test (`dem bench --elements N`, CG with smoothed-aggregation multigrid):\n\n");
        t.push_str("| elements | threads | solve, s | CG iterations |\n|---:|---:|---:|---:|\n");
        for (n, s, it, th) in statics {
            let _ = writeln!(t, "| {n} | {th} | {s:.2} | {it} |");
        }
        t.push('\n');
    }
    if let Some(wall) = cooling {
        let _ = writeln!(
            t,
            "Explicit cooling of `configs/cooling.toml` (`dem run`, all cores, with the law of a quick calibration): {wall:.1} s.\n"
        );
    }
    t
}

/// `text` with what lies between `start` and `end` replaced by `body`.
fn replace_between(text: &str, start: &str, end: &str, body: &str) -> Option<String> {
    let a = text.find(start)? + start.len();
    let b = a + text[a..].find(end)?;
    Some(format!("{}\n{}{}", &text[..a], body, &text[b..]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_example_output_and_the_markers_are_read() {
        let r = explicit_row(
            10000,
            "  2 thread(s), frozen                : 40.10 M bond-updates/s",
        )
        .unwrap();
        assert_eq!((r.threads, r.failure, r.rate), (2, "frozen", 40.10));
        assert!(explicit_row(10000, "  kernel alone: 45.00 M loads/s").is_none());
        let line = r#"{"elements":2000,"threads":2,"static_cg_s":0.10496,"cg_iterations":21}"#;
        assert_eq!(json_number(line, "cg_iterations").unwrap(), 21.0);
        assert_eq!(json_number(line, "static_cg_s").unwrap(), 0.10496);
        let page = "a\n<!-- s -->\nold\n<!-- e -->\nb\n";
        assert_eq!(
            replace_between(page, "<!-- s -->", "<!-- e -->", "new\n").unwrap(),
            "a\n<!-- s -->\nnew\n<!-- e -->\nb\n"
        );
        assert!(replace_between("no markers", "<!-- s -->", "<!-- e -->", "x").is_none());
        // LAMMPS's data header and log lines, as its 2025 release writes them: 32,500 bonds
        // for 2000 steps in 20 s are 3.25 M bond-updates/s.
        let data =
            "dem sample, 10000 elements, 32500 bonds\n\n10000 atoms\n32500 bonds\n1 bond types\n";
        let log = "Loop time of 2.5 on 1 procs for 200 steps with 10000 atoms\n\nLoop time of 20 on 1 procs for 2000 steps with 10000 atoms\n";
        assert_eq!(loop_rate(data, log), Some(3.25));
        assert_eq!(loop_rate(data, "no run"), None);
        let out = "arrays of 256 MB (check 1.0)\nthreads 1: 12.50 GB/s\nthreads 2: 20.00 GB/s\n";
        assert_eq!(bandwidth_rows(out), vec![(1, 12.5), (2, 20.0)]);
    }
}
