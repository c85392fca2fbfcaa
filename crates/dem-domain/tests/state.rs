//! Sample state files: save → load → save gives the same bytes and the same bits, and a
//! file of another version, truncated or corrupted, is a typed error naming file and line.

use dem_domain::*;
use glam::{DMat3, DQuat, DVec3};
use proptest::prelude::*;

/// Samples made so far, by (periodic, elements, seed): packing is the slow part.
type Made = Vec<((bool, usize, u64), Sample)>;

fn bonded(periodic: bool, n: usize, seed: u64) -> Sample {
    static MADE: std::sync::Mutex<Made> = std::sync::Mutex::new(Vec::new());
    let key = (periodic, n, seed);
    if let Some((_, s)) = MADE.lock().unwrap().iter().find(|(k, _)| *k == key) {
        return s.clone();
    }
    let mut s = pack(&PackingParams {
        n_elements: n,
        seed,
        container: if periodic {
            ContainerShape::periodic_cube()
        } else {
            ContainerShape::default()
        },
        ..Default::default()
    })
    .unwrap();
    bond_to_coordination(&mut s, &BondingParams::default()).unwrap();
    MADE.lock().unwrap().push((key, s.clone()));
    s
}

/// A state with every kind of content: damage, poses, velocities, a strained cell,
/// inclusions, phase parameters, and floats that stress the formatting.
fn state(periodic: bool) -> SampleState {
    let mut s = bonded(periodic, 150, 3);
    s.inclusions.push(Inclusion {
        center: DVec3::new(1e-4, 2e-4, 3e-4),
        radius: 1.5e-4,
    });
    s.phases[3] = 1;
    let m = s.bonds.len();
    let references = (0..m)
        .map(|b| {
            let x = b as f64;
            BondReference {
                segment_lengths: [5e-5 + x * 1e-9, 4e-5 / 3.0],
                direction_body: [DVec3::new(0.1 + 0.2, -0.0, 1.0), DVec3::X],
                torsion_reference_body: [DVec3::new(5e-324, 1e300, -x), DVec3::Y / 3.0],
            }
        })
        .collect();
    let phases = vec![
        PhaseRecord {
            name: "glass".into(),
            parameters: [("young_modulus_pa".to_string(), 6.0e11), ("b".into(), -0.1)]
                .into_iter()
                .collect(),
        },
        PhaseRecord {
            name: "alumina".into(),
            parameters: [("young_modulus_pa".to_string(), 3.5e12)]
                .into_iter()
                .collect(),
        },
    ];
    let mut st = SampleState::undamaged(s, references, phases, "series".into()).unwrap();
    for (order, b) in [7usize, 2, 11].into_iter().enumerate() {
        st.alive[b] = false;
        st.broken[b] = Some(BondBreak {
            order: order as u32,
            delta_t: -123.456_789_012_345_67 - order as f64,
            step: 1000 + order as u64,
        });
    }
    st.alive[20] = false;
    for (k, p) in st.poses.iter_mut().enumerate() {
        p.position += DVec3::splat(1e-9 * k as f64 / 7.0);
        p.orientation = DQuat::from_rotation_y(1e-3 * k as f64);
    }
    st.velocities = Some(
        (0..st.poses.len())
            .map(|k| [DVec3::splat(k as f64 / 3.0), DVec3::new(-1e-20, 0.0, 1.0)])
            .collect(),
    );
    if periodic {
        st.cell_map = Some(DMat3::from_diagonal(DVec3::new(
            1.0 - 1e-3,
            1.0,
            1.0 + 1e-17,
        )));
    }
    st.delta_t = -430.0 / 7.0;
    st.reference_temperature_c = Some(450.0);
    st.steps = 123_456_789;
    st
}

fn save(st: &SampleState) -> [Vec<u8>; 3] {
    let (mut h, mut e, mut b) = (Vec::new(), Vec::new(), Vec::new());
    write_state(st, &mut h, &mut e, &mut b).unwrap();
    [h, e, b]
}

fn load(files: &[Vec<u8>; 3]) -> Result<SampleState, DomainError> {
    read_state(&files[0][..], &files[1][..], &files[2][..])
}

/// Bit-for-bit equality of two states (`==` would take -0.0 for 0.0).
fn same_bits(a: &SampleState, b: &SampleState) {
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
    let bits = |s: &SampleState| -> Vec<u64> {
        let mut v: Vec<u64> = vec![s.delta_t.to_bits()];
        for r in &s.references {
            v.extend(r.segment_lengths.map(f64::to_bits));
            for d in r.direction_body.iter().chain(&r.torsion_reference_body) {
                v.extend(d.to_array().map(f64::to_bits));
            }
        }
        for p in &s.poses {
            v.extend(p.position.to_array().map(f64::to_bits));
            v.extend(p.orientation.to_array().map(f64::to_bits));
        }
        v.extend(
            s.sample
                .positions
                .iter()
                .flat_map(|p| p.to_array().map(f64::to_bits)),
        );
        v.extend(s.sample.radii.iter().map(|r| r.to_bits()));
        v
    };
    assert_eq!(bits(a), bits(b));
}

#[test]
fn save_load_save_gives_the_same_bytes_and_bits() {
    for periodic in [false, true] {
        let st = state(periodic);
        let files = save(&st);
        let back = load(&files).unwrap();
        assert_eq!(back, st);
        same_bits(&back, &st);
        assert_eq!(save(&back), files, "periodic {periodic}");
        assert_eq!(
            back.broken_in_order()
                .iter()
                .map(|b| b.0)
                .collect::<Vec<_>>(),
            [7, 2, 11]
        );
    }
}

#[test]
fn the_files_are_read_by_an_independent_csv_and_json_reader() {
    let st = state(true);
    let [h, e, b] = save(&st);
    let header: serde_json::Value = serde_json::from_slice(&h).unwrap();
    assert_eq!(header["version"], STATE_VERSION);
    assert_eq!(header["bonds"], st.sample.bonds.len());
    let cell = st.sample.periodic_cell().unwrap().lengths();
    assert_eq!(header["container"]["lengths_m"][0].as_f64(), Some(cell.x));
    let elements = dem_domain::io::csv::read_table(&e[..], "elements").unwrap();
    let x = elements.column("elements", "pose_x_m").unwrap();
    for (k, (_, row)) in elements.rows.iter().enumerate() {
        assert_eq!(row[x].parse::<f64>().unwrap(), st.poses[k].position.x);
    }
    let bonds = dem_domain::io::csv::read_table(&b[..], "bonds").unwrap();
    let l = bonds.column("bonds", "segment_i_m").unwrap();
    let alive = bonds.column("bonds", "alive").unwrap();
    for (k, (_, row)) in bonds.rows.iter().enumerate() {
        assert_eq!(
            row[l].parse::<f64>().unwrap(),
            st.references[k].segment_lengths[0]
        );
        assert_eq!(row[alive] == "1", st.alive[k]);
    }
}

#[test]
fn another_version_is_a_typed_error() {
    let [h, e, b] = save(&state(false));
    let text = String::from_utf8(h).unwrap();
    let other = text.replace("\"version\": 1", "\"version\": 2");
    match read_state(other.as_bytes(), &e[..], &b[..]) {
        Err(DomainError::StateVersion {
            version: Some(2),
            supported: 1,
            ..
        }) => {}
        r => panic!("a version error expected, got {r:?}"),
    }
    let err = read_state(&b"{\"elements\": 3}"[..], &e[..], &b[..]).unwrap_err();
    assert!(
        matches!(err, DomainError::StateVersion { version: None, .. }),
        "{err}"
    );
}

#[test]
fn a_changed_digit_is_caught_by_the_checksum_or_the_line() {
    let [h, e, mut b] = save(&state(false));
    // A digit of the third row's first segment length: still a number.
    let text = String::from_utf8(b.clone()).unwrap();
    let line3 = text.split('\n').nth(3).unwrap();
    let at = text.find(line3).unwrap() + line3.find(",5.").unwrap() + 3;
    b[at] = if b[at] == b'9' { b'1' } else { b'9' };
    let err = read_state(&h[..], &e[..], &b[..]).unwrap_err();
    assert!(
        matches!(err, DomainError::StateChecksum { file: "bonds" }),
        "{err}"
    );
    // A letter in a number: the file and the line.
    b[at] = b'x';
    let err = read_state(&h[..], &e[..], &b[..]).unwrap_err();
    match &err {
        DomainError::Csv {
            file,
            line,
            message,
        } => {
            assert_eq!((file.as_str(), *line), ("bonds", 4), "{message}");
            assert!(message.contains("segment_i_m"), "{message}");
        }
        _ => panic!("{err}"),
    }
}

#[test]
fn a_truncated_file_names_its_file_and_line() {
    let [h, e, b] = save(&state(true));
    // Cut at a line end: a missing row, seen through the header's count.
    let lines = b.iter().filter(|&&c| c == b'\n').count();
    let cut = b
        .iter()
        .take(b.len() - 1)
        .rposition(|&c| c == b'\n')
        .unwrap()
        + 1;
    let err = read_state(&h[..], &e[..], &b[..cut]).unwrap_err();
    match &err {
        DomainError::Csv { file, line, .. } => assert_eq!((file.as_str(), *line), ("bonds", lines)),
        _ => panic!("{err}"),
    }
    let err = read_state(&h[..h.len() / 2], &e[..], &b[..]).unwrap_err();
    assert!(
        matches!(&err, DomainError::Csv { file, .. } if file == "state"),
        "{err}"
    );
    let err = read_state(&h[..], &e[..e.len() - 3], &b[..]).unwrap_err();
    assert!(
        matches!(&err, DomainError::Csv { file, .. } if file == "elements"),
        "{err}"
    );
}

fn files() -> &'static [Vec<u8>; 3] {
    static FILES: std::sync::OnceLock<[Vec<u8>; 3]> = std::sync::OnceLock::new();
    FILES.get_or_init(|| save(&state(true)))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// Any truncation of any one file is an error; any one-byte change is an error or
    /// (where it changes nothing the state holds, or a header number) a state; never a
    /// panic.
    #[test]
    fn truncated_or_corrupted_files_never_panic(
        which in 0usize..3,
        cut in 0.0f64..1.0,
        at in 0.0f64..1.0,
        byte in any::<u8>(),
        truncate in any::<bool>(),
    ) {
        let mut f = files().clone();
        let v = &mut f[which];
        if truncate {
            let keep = (v.len() as f64 * cut) as usize;
            // Up to the last closing quote or digit of the header, or the last newline of
            // a CSV file: every shorter cut loses something.
            v.truncate(keep.min(v.len() - 2));
            prop_assert!(load(&f).is_err());
        } else {
            let k = ((v.len() - 1) as f64 * at) as usize;
            v[k] = byte;
            let r = std::panic::catch_unwind(|| load(&f));
            prop_assert!(r.is_ok());
            if which > 0 && files()[which][k] != byte {
                prop_assert!(r.unwrap().is_err());
            }
        }
    }

    /// Any state of finite floats round-trips bit for bit.
    #[test]
    fn any_finite_floats_round_trip(
        bits in proptest::collection::vec(any::<u64>(), 12),
    ) {
        let finite = |k: usize| {
            let v = f64::from_bits(bits[k]);
            if v.is_finite() { v } else { 1.0 }
        };
        let positive = |k: usize| {
            let v = finite(k).abs();
            if v > 0.0 { v } else { 1.0 }
        };
        let mut st = state(false);
        st.references[0].segment_lengths = [positive(0), positive(1)];
        st.references[1].direction_body[0] = DVec3::new(finite(2), finite(3), finite(4));
        st.poses[0].orientation = DQuat::from_xyzw(finite(5), finite(6), finite(7), finite(8));
        st.delta_t = finite(9);
        st.phases[0].parameters.insert("x".into(), finite(10));
        st.broken[7].as_mut().unwrap().delta_t = finite(11);
        let files = save(&st);
        let back = load(&files).unwrap();
        same_bits(&back, &st);
        prop_assert_eq!(save(&back), files);
    }
}
