//! `dem merge` and `--shard`: shards of one configuration merge into what one run writes;
//! anything else is refused with the reason, before anything is computed.

use std::path::Path;

use crate::util::{Dir, SMALL_SWEEP, csv_without, path};

fn cases(folder: &Path) -> usize {
    std::fs::read_dir(folder.join("cases")).map_or(0, |d| d.count())
}

#[test]
fn shards_of_one_configuration_merge_and_nothing_else_does() {
    let d = Dir::new();
    let f = d.file("sweep.toml", SMALL_SWEEP);
    let whole = d.join("whole");
    dem_ok!("run", path(&f), "--out", path(&whole));
    // Three shards named in the three forms: 1-based, 0-based, and a Slurm array task.
    let (a, b, c) = (d.join("a"), d.join("b"), d.join("c"));
    dem_ok!("run", path(&f), "--out", path(&a), "--shard", "1/3");
    dem_ok!("run", path(&f), "--out", path(&b), "--shard", "1:3");
    let slurm = crate::util::dem()
        .args(["run", path(&f), "--out", path(&c), "--shard", "env"])
        .env("SLURM_ARRAY_TASK_ID", "3")
        .env("SLURM_ARRAY_TASK_MIN", "1")
        .env("SLURM_ARRAY_TASK_MAX", "3")
        .env("SLURM_ARRAY_TASK_COUNT", "3")
        .output()
        .unwrap();
    assert!(
        slurm.status.success(),
        "{}",
        String::from_utf8_lossy(&slurm.stderr)
    );
    // Five cases k over three shards: k mod 3 = 0, 1, 2 hold 2, 2 and 1 of them.
    assert_eq!((cases(&a), cases(&b), cases(&c)), (2, 2, 1));

    let merged = d.join("merged");
    dem_ok!(
        "merge",
        path(&f),
        "--out",
        path(&merged),
        path(&a),
        path(&b),
        path(&c)
    );
    let drop = ["wall_s"];
    assert_eq!(
        csv_without(&whole.join("sweep.csv"), &drop),
        csv_without(&merged.join("sweep.csv"), &drop)
    );

    // A shard of another configuration (another element count).
    let other = d.file(
        "other.toml",
        &SMALL_SWEEP.replace("elements = 300", "elements = 310"),
    );
    let o = d.join("o");
    dem_ok!("run", path(&other), "--out", path(&o), "--shard", "3/3");
    let out = d.join("m1");
    let err = dem_err!(
        "merge",
        path(&f),
        "--out",
        path(&out),
        path(&a),
        path(&b),
        path(&o)
    );
    assert!(
        err.contains("different experiment")
            && err.contains("sample.elements")
            && err.contains("310"),
        "{err}"
    );
    assert!(!out.exists(), "a refused merge leaves no folder");

    // The same shard twice, even under another name.
    let err = dem_err!(
        "merge",
        path(&f),
        "--out",
        path(&out),
        path(&a),
        path(&b),
        &format!("{}/", path(&b))
    );
    assert!(err.contains("2/3") && err.contains("once"), "{err}");
    assert!(!out.exists());

    // A shard not given.
    let err = dem_err!("merge", path(&f), "--out", path(&out), path(&a), path(&b));
    assert!(
        err.contains("shard 3 of 3 not given") && err.contains("--compute-missing"),
        "{err}"
    );
    assert!(!out.exists());

    // A shard that did not finish (a case file lost).
    let lost = std::fs::read_dir(c.join("cases"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    std::fs::remove_file(&lost).unwrap();
    let err = dem_err!(
        "merge",
        path(&f),
        "--out",
        path(&out),
        path(&a),
        path(&b),
        path(&c)
    );
    let name = lost.file_stem().unwrap().to_string_lossy().into_owned();
    assert!(err.contains("1 case") && err.contains(&name), "{err}");
    assert!(!out.exists());

    // Told to, the merge computes what is missing and says so; the result is the same.
    let out = crate::util::run(&[
        "merge",
        path(&f),
        "--out",
        path(&d.join("m2")),
        path(&a),
        path(&b),
        "--compute-missing",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(
        said.contains("computed 1 missing cases") && said.contains(&name),
        "{said}"
    );
    assert_eq!(
        csv_without(&whole.join("sweep.csv"), &drop),
        csv_without(&d.join("m2").join("sweep.csv"), &drop)
    );

    // Shards of two splits overlap.
    let half = d.join("half");
    dem_ok!("run", path(&f), "--out", path(&half), "--shard", "2/2");
    let err = dem_err!(
        "merge",
        path(&f),
        "--out",
        path(&d.join("m3")),
        path(&a),
        path(&half)
    );
    assert!(err.contains("same N"), "{err}");

    // A folder no run made.
    std::fs::create_dir_all(d.join("empty")).unwrap();
    let err = dem_err!(
        "merge",
        path(&f),
        "--out",
        path(&d.join("m4")),
        path(&d.join("empty"))
    );
    assert!(err.contains("fingerprint.json"), "{err}");
}

#[test]
fn a_validation_run_with_a_law_merges_only_with_that_law() {
    let d = Dir::new();
    let f = d.file("sweep.toml", SMALL_SWEEP);
    dem_ok!("run", path(&f), "--out", path(&d.join("cal")));
    let law = d.join("cal").join("calibration_law.toml");
    let v = d.file("v.toml", &crate::util::small_validation("elsewhere.toml"));
    let (a, b) = (d.join("a"), d.join("b"));
    dem_ok!(
        "run",
        path(&v),
        "--law",
        path(&law),
        "--out",
        path(&a),
        "--shard",
        "1/2"
    );
    // The same law, copied elsewhere: the shards agree, whatever the law's path.
    let copy = d.join("copy.toml");
    std::fs::copy(&law, &copy).unwrap();
    dem_ok!(
        "run",
        path(&v),
        "--law",
        path(&copy),
        "--out",
        path(&b),
        "--shard",
        "2/2"
    );
    dem_ok!(
        "merge",
        path(&v),
        "--law",
        path(&law),
        "--out",
        path(&d.join("m")),
        path(&a),
        path(&b)
    );
    // Another law is another configuration.
    std::fs::write(
        &copy,
        format!("{}\n# edited\n", std::fs::read_to_string(&law).unwrap()),
    )
    .unwrap();
    let err = dem_err!(
        "merge",
        path(&v),
        "--law",
        path(&copy),
        "--out",
        path(&d.join("m2")),
        path(&a),
        path(&b)
    );
    assert!(
        err.contains("config.law") && err.contains("sha256:"),
        "{err}"
    );
}

#[test]
fn resuming_another_configuration_names_the_key_that_differs() {
    let d = Dir::new();
    let f = d.file("sweep.toml", SMALL_SWEEP);
    let out = d.join("out");
    dem_ok!("run", path(&f), "--out", path(&out));
    // Comments and key order are not the configuration: the resume is accepted.
    let reordered = d.file(
        "reordered.toml",
        "# the same sweep\nkind = \"calibration\"\n[sweep]\nsamples = 1\ncoordination = [5.5, 6.5, 7.5, 8.5, 9.5]\nradius_ratio = [0.2, 0.4, 0.6, 0.8, 1.0]\nyoung_modulus_gpa = [500.0]\n[sample]\nseed = 3\nelements = 300\n",
    );
    dem_ok!("run", path(&reordered), "--out", path(&out), "--resume");
    let other = d.file("other.toml", &SMALL_SWEEP.replace("seed = 3", "seed = 4"));
    let err = dem_err!("run", path(&other), "--out", path(&out), "--resume");
    assert!(
        err.contains("config.sample.seed") && err.contains("is 4 now, 3 there"),
        "{err}"
    );
    let err = dem_err!("run", path(&f), "--out", path(&out), "--resume", "--quick");
    assert!(err.contains("`quick` is true now, false there"), "{err}");
}

#[test]
fn a_folder_without_a_record_and_a_kind_without_a_sweep_are_refused() {
    let d = Dir::new();
    let f = d.file("sweep.toml", SMALL_SWEEP);
    let out = d.join("out");
    dem_ok!("run", path(&f), "--out", path(&out));
    // Cases of a folder that does not say what made them are not resumed.
    std::fs::remove_file(out.join("fingerprint.json")).unwrap();
    let err = dem_err!("run", path(&f), "--out", path(&out), "--resume");
    assert!(
        err.contains("`fingerprint.json` is recorded now, absent there"),
        "{err}"
    );
    // A merge into the folder of another merged experiment is refused too.
    let (a, b) = (d.join("a"), d.join("b"));
    dem_ok!("run", path(&f), "--out", path(&a), "--shard", "1/2");
    dem_ok!("run", path(&f), "--out", path(&b), "--shard", "2/2");
    let merged = d.join("merged");
    dem_ok!(
        "merge",
        path(&f),
        "--out",
        path(&merged),
        path(&a),
        path(&b)
    );
    dem_ok!(
        "merge",
        path(&f),
        "--out",
        path(&merged),
        path(&a),
        path(&b)
    );
    let other = d.file("other.toml", &SMALL_SWEEP.replace("seed = 3", "seed = 4"));
    let (c, e) = (d.join("c"), d.join("e"));
    dem_ok!("run", path(&other), "--out", path(&c), "--shard", "1/2");
    dem_ok!("run", path(&other), "--out", path(&e), "--shard", "2/2");
    let err = dem_err!(
        "merge",
        path(&other),
        "--out",
        path(&merged),
        path(&c),
        path(&e)
    );
    assert!(
        err.contains("config.sample.seed") && merged.join("sweep.csv").is_file(),
        "{err}"
    );

    let tensile = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/tensile.toml");
    let err = dem_err!(
        "run",
        tensile,
        "--out",
        path(&d.join("t")),
        "--shard",
        "1/2"
    );
    assert!(err.contains("--shard") && err.contains("one case"), "{err}");
    assert!(!d.join("t").exists());
}

#[test]
fn a_merge_killed_while_it_computes_finishes_to_the_same_bytes() {
    let d = Dir::new();
    let f = d.file("sweep.toml", SMALL_SWEEP);
    let whole = d.join("whole");
    dem_ok!("run", path(&f), "--out", path(&whole));
    // One shard of three: the merge computes the other three cases itself.
    let a = d.join("a");
    dem_ok!("run", path(&f), "--out", path(&a), "--shard", "1/3");
    let merged = d.join("merged");
    let args = [
        "merge",
        path(&f),
        "--out",
        path(&merged),
        "--compute-missing",
        "--threads",
        "1",
        path(&a),
    ];
    let mut child = crate::util::dem().args(args).spawn().unwrap();
    for _ in 0..4000 {
        if cases(&merged) > 2 || child.try_wait().unwrap().is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    let _ = child.kill();
    let _ = child.wait();
    let out = crate::util::run(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        csv_without(&whole.join("sweep.csv"), &["wall_s"]),
        csv_without(&merged.join("sweep.csv"), &["wall_s"])
    );
    assert_eq!(
        std::fs::read(whole.join("calibration_law.toml")).unwrap(),
        std::fs::read(merged.join("calibration_law.toml")).unwrap()
    );
}
