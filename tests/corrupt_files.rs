//! Truncated and corrupted sample and law files never panic: the CSV readers and the law
//! reader always answer with an error that names the file and the line (or key), or with a
//! sample or law they could read.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::OnceLock;

use dem_domain::{BondingParams, PackingParams, bond_to_coordination, pack, write_csv};
use proptest::prelude::*;

use crate::util::{Dir, path};

/// A small bonded sample's `elements.csv` and `bonds.csv`, as `dem` writes them.
fn sample_files() -> &'static (Vec<u8>, Vec<u8>) {
    static FILES: OnceLock<(Vec<u8>, Vec<u8>)> = OnceLock::new();
    FILES.get_or_init(|| {
        let mut s = pack(&PackingParams {
            n_elements: 120,
            seed: 5,
            ..Default::default()
        })
        .unwrap();
        bond_to_coordination(&mut s, &BondingParams::default()).unwrap();
        let (mut e, mut b) = (Vec::new(), Vec::new());
        write_csv(&s, &mut e, &mut b).unwrap();
        (e, b)
    })
}

/// A law file as a quick calibration writes it (made once, kept for the whole binary).
fn law_file() -> &'static Vec<u8> {
    static LAW: OnceLock<Vec<u8>> = OnceLock::new();
    LAW.get_or_init(|| {
        let d = Dir::new();
        let config = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../configs/calibration.toml"
        );
        let out = d.join("cal");
        dem_ok!("run", config, "--quick", "--out", path(&out));
        std::fs::read(out.join("calibration_law.toml")).unwrap()
    })
}

/// `bytes` cut at `cut` (a fraction of its length) with `byte` written at `at` (likewise),
/// or inserted there.
fn corrupt(bytes: &[u8], cut: f64, at: f64, byte: u8, insert: bool) -> Vec<u8> {
    let mut v = bytes[..((bytes.len() as f64 * cut) as usize).max(1)].to_vec();
    let k = ((v.len() - 1) as f64 * at) as usize;
    if insert {
        v.insert(k, byte);
    } else {
        v[k] = byte;
    }
    v
}

fn corruption() -> impl Strategy<Value = (f64, f64, u8, bool)> {
    (
        prop_oneof![Just(1.0), 0.0..1.0],
        0.0..1.0,
        prop_oneof![
            Just(b','),
            Just(b'\n'),
            Just(b'"'),
            Just(b'-'),
            Just(b'e'),
            Just(b'['),
            Just(b'='),
            Just(0xff),
            any::<u8>()
        ],
        any::<bool>(),
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn a_corrupted_sample_csv_never_panics(
        in_bonds in any::<bool>(),
        (cut, at, byte, insert) in corruption(),
    ) {
        let (e, b) = sample_files();
        let (e, b) = if in_bonds {
            (e.clone(), corrupt(b, cut, at, byte, insert))
        } else {
            (corrupt(e, cut, at, byte, insert), b.clone())
        };
        let read = catch_unwind(AssertUnwindSafe(|| dem_domain::read_csv(&e[..], &b[..])));
        let Ok(read) = read else {
            return Err(TestCaseError::fail("the CSV reader panicked"));
        };
        if let Err(err) = read {
            let message = err.to_string();
            let file = if in_bonds { "bonds" } else { "elements" };
            // An elements file cut short is found where a bond names an element it lost:
            // in the bonds file, saying how many elements the elements file has.
            let lost = !in_bonds && message.contains("does not exist: the elements CSV has");
            prop_assert!(
                message.contains(&format!("{file} CSV, line ")) || lost,
                "not placed in the {file} file: {message}"
            );
        }
    }

    #[test]
    fn a_corrupted_law_file_never_panics((cut, at, byte, insert) in corruption()) {
        let d = Dir::new();
        let file = d.join("law.toml");
        std::fs::write(&file, corrupt(law_file(), cut, at, byte, insert)).unwrap();
        let read = catch_unwind(AssertUnwindSafe(|| dem_exp::law_file::read(&file)));
        let Ok(read) = read else {
            return Err(TestCaseError::fail("the law reader panicked"));
        };
        if let Err(err) = read {
            let message = err.to_string();
            prop_assert!(message.contains(path(&file)), "no file in: {message}");
            // The file is there: whatever is wrong with it, it is not missing.
            prop_assert!(!message.contains("no calibration law here"), "{message}");
        }
    }
}
