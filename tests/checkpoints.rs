//! Killed coolings (explicit and sequentially linear, of a box and of a periodic cell) go on
//! from their last checkpoint: `kill -9` at a random point after the first checkpoint, then `dem run --resume`, gives the damage history, the case
//! (E, ν, broken bonds, steps) and the figure table of the uninterrupted run, byte for byte,
//! in a box and in a periodic cell, on one and two threads.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::util::{Dir, path, summary};

const CONFIGS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs");

/// How a test changes a shipped config, and runs it.
struct Case {
    /// The config in `configs/`.
    name: &'static str,
    /// Checkpoints every this many steps or events.
    every: u64,
    /// The sequentially linear solver instead of the config's explicit one (full size: long
    /// enough to be killed in).
    sequential: bool,
    /// Elements of the cooled sample instead of the config's.
    elements: Option<usize>,
}

/// The config of `case`, checkpointing every `case.every` steps or events.
fn config(d: &Dir, case: &Case) -> std::path::PathBuf {
    let text = std::fs::read_to_string(format!("{CONFIGS}/{}", case.name)).unwrap();
    let mut text = text.replace(
        "[cooling]\n",
        &format!("[cooling]\ncheckpoint_steps = {}\n", case.every),
    );
    if case.sequential {
        text = text
            .replace("solver = \"explicit\"", "solver = \"sequential\"")
            .replace("[strength]\nelements = 3000", "[strength]\nelements = 600");
    }
    if let Some(n) = case.elements {
        text = text.replace("elements = 3000\nshape", &format!("elements = {n}\nshape"));
    }
    d.file(
        case.name,
        &format!("allow_protocol_mismatch = true\n{text}"),
    )
}

fn args<'a>(
    case: &Case,
    config: &'a str,
    law: &'a str,
    out: &'a str,
    threads: &'a str,
) -> Vec<&'a str> {
    let mut v = vec!["--quiet", "--threads", threads, "run", config];
    if !case.sequential {
        v.push("--quick");
    }
    v.extend(["--law", law, "--out", out]);
    v
}

/// What a run ends with, without its wall times and resume mark.
fn results(out: &std::path::Path) -> (serde_json::Value, String, Vec<Vec<String>>) {
    let mut case = summary(out)["result"]["cases"][0].clone();
    let c = case.as_object_mut().unwrap();
    for k in [
        "cooling_wall_s",
        "halving_wall_s",
        "wall_s",
        "resumed_from_step",
    ] {
        c.remove(k);
    }
    let history = std::fs::read_to_string(out.join("damage_history.csv")).unwrap();
    let fig7 = crate::util::csv_without(&out.join("fig7.csv"), &["wall_s"]);
    (case, history, fig7)
}

/// A pseudo-random delay of up to `max_ms` from the clock (printed, so a failure can be
/// told apart).
fn random_ms(max_ms: u64) -> u64 {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos() as u64;
    (nanos.wrapping_mul(6364136223846793005) >> 33) % max_ms
}

fn killed_and_resumed(case: Case) {
    let name = case.name;
    let d = Dir::new();
    let cfg = config(&d, &case);
    let law = &crate::saved::law().1;
    let whole = d.join("whole");
    let out = Command::new(env!("CARGO_BIN_EXE_dem"))
        .args(args(&case, path(&cfg), path(law), path(&whole), "1"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let want = results(&whole);
    assert!(
        !whole.join("checkpoints").exists()
            || std::fs::read_dir(whole.join("checkpoints"))
                .unwrap()
                .next()
                .is_none(),
        "a finished case leaves no checkpoint"
    );
    for threads in ["1", "2"] {
        let cut = d.join(&format!("cut{threads}"));
        let ckpt = cut.join("checkpoints/fraction0.300_sample0.ckpt");
        let mut child = Command::new(env!("CARGO_BIN_EXE_dem"))
            .args(args(&case, path(&cfg), path(law), path(&cut), threads))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let started = Instant::now();
        while !ckpt.exists() {
            assert!(
                child.try_wait().unwrap().is_none(),
                "the run ended before its first checkpoint"
            );
            assert!(started.elapsed() < Duration::from_secs(120));
            std::thread::sleep(Duration::from_millis(5));
        }
        let delay = random_ms(300);
        std::thread::sleep(Duration::from_millis(delay));
        let finished = child.try_wait().unwrap().is_some();
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        assert!(
            !finished,
            "{name}: the run ended {delay} ms after its first checkpoint"
        );
        assert!(ckpt.exists(), "the last checkpoint stays");
        let mut resume = args(&case, path(&cfg), path(law), path(&cut), threads);
        resume.push("--resume");
        let out = Command::new(env!("CARGO_BIN_EXE_dem"))
            .args(&resume)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let case = &summary(&cut)["result"]["cases"][0];
        let from = case["resumed_from_step"].as_u64().unwrap_or(0);
        println!(
            "{name}, {threads} threads: killed {delay} ms after the first checkpoint, resumed from step {from}"
        );
        assert!(from > 0, "resumed from step {from}");
        assert!(
            results(&cut) == want,
            "{name}, {threads} threads, killed {delay} ms in"
        );
        assert!(!ckpt.exists(), "the finished case's checkpoint is removed");
    }
}

#[test]
fn a_killed_explicit_box_cooling_resumes_to_the_same_bytes() {
    killed_and_resumed(Case {
        name: "cooling.toml",
        every: 400,
        sequential: false,
        elements: None,
    });
}

#[test]
fn a_killed_explicit_cell_cooling_resumes_to_the_same_bytes() {
    killed_and_resumed(Case {
        name: "cooling_periodic.toml",
        every: 400,
        sequential: false,
        elements: None,
    });
}

#[test]
fn a_killed_sequential_box_cooling_resumes_to_the_same_bytes() {
    killed_and_resumed(Case {
        name: "cooling.toml",
        every: 10,
        sequential: true,
        elements: None,
    });
}

/// 600 elements: about 110 events of 30 ms (debug build), so a kill within 300 ms of the
/// first checkpoint (event 5) always lands inside the cooling.
#[test]
fn a_killed_sequential_cell_cooling_resumes_to_the_same_bytes() {
    killed_and_resumed(Case {
        name: "cooling_periodic.toml",
        every: 5,
        sequential: true,
        elements: Some(600),
    });
}

#[test]
fn a_corrupted_checkpoint_is_refused_and_kept() {
    let d = Dir::new();
    let case = Case {
        name: "cooling.toml",
        every: 400,
        sequential: false,
        elements: None,
    };
    let cfg = config(&d, &case);
    let law = &crate::saved::law().1;
    let out = d.join("run");
    let ckpt = out.join("checkpoints/fraction0.300_sample0.ckpt");
    let mut child = Command::new(env!("CARGO_BIN_EXE_dem"))
        .args(args(&case, path(&cfg), path(law), path(&out), "1"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    while !ckpt.exists() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "ended before a checkpoint"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let bytes = std::fs::read(&ckpt).unwrap();
    std::fs::write(&ckpt, &bytes[..bytes.len() / 2]).unwrap();
    let mut resume = args(&case, path(&cfg), path(law), path(&out), "1");
    resume.push("--resume");
    let run = Command::new(env!("CARGO_BIN_EXE_dem"))
        .args(&resume)
        .output()
        .unwrap();
    assert!(!run.status.success());
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        err.contains(path(&ckpt)) && err.contains("truncated"),
        "{err}"
    );
    assert!(ckpt.exists(), "a refused checkpoint stays");
}
