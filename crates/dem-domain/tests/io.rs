//! Sample files: CSV round trip and errors, VTP structure.

use dem_domain::*;
use glam::DVec3;

fn small() -> Sample {
    let mut s = pack(&PackingParams {
        n_elements: 400,
        seed: 2,
        ..Default::default()
    })
    .unwrap();
    bond_to_coordination(&mut s, &BondingParams::default()).unwrap();
    // Values that stress float formatting: tiny, huge, negative, subnormal-ish.
    s.positions[0] = DVec3::new(-1.234_567_890_123_456_7e-7, 1e300, 0.1 + 0.2);
    s.radii[1] = 5e-324;
    s.phases[2] = 1;
    s.phases[3] = 7;
    let nb = s.bonds.len();
    s.bond_fields = vec![
        (
            "young_modulus_pa".into(),
            (0..nb).map(|k| 7.0e10 + k as f64 / 3.0).collect(),
        ),
        (
            "radius_ratio".into(),
            (0..nb).map(|k| (k as f64).sqrt() / 7.0).collect(),
        ),
    ];
    s
}

fn write(s: &Sample) -> (String, String) {
    let (mut e, mut b) = (Vec::new(), Vec::new());
    write_csv(s, &mut e, &mut b).unwrap();
    (String::from_utf8(e).unwrap(), String::from_utf8(b).unwrap())
}

#[test]
fn csv_round_trip_is_bit_exact() {
    let s = small();
    let (e, b) = write(&s);
    assert!(e.starts_with("id,x_m,y_m,z_m,radius_m,phase\n"));
    assert!(b.starts_with("i,j,young_modulus_pa,radius_ratio\n"));
    let t = read_csv(e.as_bytes(), b.as_bytes()).unwrap();
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let pos = |s: &Sample| {
        s.positions
            .iter()
            .flat_map(|p| p.to_array())
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&pos(&s)), bits(&pos(&t)));
    assert_eq!(bits(&s.radii), bits(&t.radii));
    assert_eq!(s.phases, t.phases);
    assert_eq!(s.bonds, t.bonds);
    assert_eq!(s.bond_fields.len(), t.bond_fields.len());
    for ((na, va), (nb, vb)) in s.bond_fields.iter().zip(&t.bond_fields) {
        assert_eq!(na, nb);
        assert_eq!(bits(va), bits(vb));
    }
    // Container of a loaded sample: the spheres' bounding box.
    let (lo, hi) = t.bounding_box();
    assert_eq!(t.container, Container::Cuboid { min: lo, max: hi });
    // Writing again gives the same bytes.
    assert_eq!(write(&t), (e, b));
}

#[test]
fn csv_accepts_unsorted_reordered_bonds() {
    let e = "id,x_m,y_m,z_m,radius_m,phase\n0,0,0,0,1,0\n1,2,0,0,1,0\n2,0,2,0,1,1\n";
    let b = "stress,j,i\n3.5,0,2\n1.5,1,0\n";
    let s = read_csv(e.as_bytes(), b.as_bytes()).unwrap();
    assert_eq!(s.bonds, vec![Bond::new(0, 1), Bond::new(0, 2)]);
    assert_eq!(s.bond_fields, vec![("stress".to_string(), vec![1.5, 3.5])]);
    assert_eq!(s.bond_class(1), BondClass::Interface);
}

fn csv_error(e: &str, b: &str) -> (usize, String) {
    match read_csv(e.as_bytes(), b.as_bytes()) {
        Err(DomainError::Csv { line, message, .. }) => (line, message),
        other => panic!("expected a CSV error, got {other:?}"),
    }
}

#[test]
fn csv_errors_name_line_and_column() {
    let h = "id,x_m,y_m,z_m,radius_m,phase\n";
    let ok_b = "i,j\n";
    let (line, msg) = csv_error(&format!("{h}0,0,0,0,1,0\n1,0,abc,0,1,0\n"), ok_b);
    assert_eq!(line, 3);
    assert!(msg.contains("y_m") && msg.contains("abc"), "{msg}");
    let (line, msg) = csv_error("id,x_m,y_m,z_m,phase\n0,0,0,0,0\n", ok_b);
    assert_eq!(line, 1);
    assert!(msg.contains("missing column `radius_m`"), "{msg}");
    let (line, msg) = csv_error(&format!("{h}0,0,0,0,1\n"), ok_b);
    assert_eq!(line, 2);
    assert!(msg.contains("5 fields"), "{msg}");
    let (line, msg) = csv_error(&format!("{h}0,0,0,0,-1,0\n"), ok_b);
    assert_eq!(line, 2);
    assert!(msg.contains("radius_m"), "{msg}");
    let (line, _) = csv_error(&format!("{h}1,0,0,0,1,0\n"), ok_b);
    assert_eq!(line, 2);
    let (line, _) = csv_error("", ok_b);
    assert_eq!(line, 1);
    let e = format!("{h}0,0,0,0,1,0\n1,2,0,0,1,0\n");
    let (line, msg) = csv_error(&e, "i,j\n0,1\n0,5\n");
    assert_eq!(line, 3);
    assert!(msg.contains("column `j`"), "{msg}");
    let (line, msg) = csv_error(&e, "i,j\n0,1\n1,0\n");
    assert_eq!(line, 3);
    assert!(msg.contains("duplicate"), "{msg}");
    let (line, _) = csv_error(&e, "i,j\n1,1\n");
    assert_eq!(line, 2);
    let (line, msg) = csv_error(&e, "i,k\n0,1\n");
    assert_eq!(line, 1);
    assert!(msg.contains("missing column `j`"), "{msg}");
    let (line, msg) = csv_error(&e, "i,j,stress\n0,1,x\n");
    assert_eq!(line, 2);
    assert!(msg.contains("stress"), "{msg}");
}

#[test]
fn vtp_has_points_lines_and_fields() {
    let s = small();
    let broken: Vec<f64> = (0..s.bonds.len()).map(|k| (k % 2) as f64).collect();
    let mut out = Vec::new();
    write_vtp(&s, &[("broken", &broken)], &mut out).unwrap();
    let x = String::from_utf8(out).unwrap();
    assert!(x.contains(&format!(
        r#"NumberOfPoints="{}" NumberOfVerts="0" NumberOfLines="{}""#,
        s.len(),
        s.bonds.len()
    )));
    for name in [
        "radius",
        "phase",
        "class",
        "broken",
        "connectivity",
        "offsets",
    ] {
        assert!(x.contains(&format!(r#"Name="{name}""#)), "missing {name}");
    }
    assert_eq!(
        x.matches("<DataArray").count(),
        x.matches("</DataArray>").count()
    );
    // Connectivity block lists exactly the bonds.
    // The lines' connectivity, after the (empty) vertex cells'.
    let conn = x.split("<Lines>").nth(1).unwrap();
    let conn = conn
        .split(r#"Name="connectivity" format="ascii">"#)
        .nth(1)
        .unwrap();
    let conn = conn.split("</DataArray>").next().unwrap();
    let ids: Vec<u32> = conn
        .split_whitespace()
        .map(|t| t.parse().unwrap())
        .collect();
    let expect: Vec<u32> = s.bonds.iter().flat_map(|b| [b.i, b.j]).collect();
    assert_eq!(ids, expect);
    // Wrong field length is an error, not a panic.
    let err = write_vtp(&s, &[("broken", &broken[1..])], Vec::new());
    assert!(matches!(err, Err(DomainError::FieldLength { .. })));
}

#[test]
fn vtp_raw_appended_decodes_back() {
    let s = small();
    let stress: Vec<f64> = (0..s.bonds.len()).map(|k| k as f64 * 1.5e6).collect();
    let mut out = Vec::new();
    write_vtp_with(&s, &[("stress", &stress)], VtpFormat::RawAppended, &mut out).unwrap();
    let marker = b"<AppendedData encoding=\"raw\">";
    let at = out.windows(marker.len()).position(|w| w == marker).unwrap();
    let header = std::str::from_utf8(&out[..at]).unwrap();
    let data_start = at
        + marker.len()
        + out[at + marker.len()..]
            .iter()
            .position(|&b| b == b'_')
            .unwrap()
        + 1;
    // Offset of a named array, from the XML header.
    let offset = |name: &str| -> usize {
        // Verts and Lines both have a `connectivity`: the lines' is the last one.
        let tag = header.split(&format!(r#"Name="{name}""#)).last().unwrap();
        let o = tag.split(r#"offset=""#).nth(1).unwrap();
        o[..o.find('"').unwrap()].parse().unwrap()
    };
    let block = |name: &str| -> &[u8] {
        let o = data_start + offset(name);
        let len = u64::from_le_bytes(out[o..o + 8].try_into().unwrap()) as usize;
        &out[o + 8..o + 8 + len]
    };
    let f64s = |b: &[u8]| -> Vec<u64> {
        b.chunks(8)
            .map(|c| u64::from_le_bytes(c.try_into().unwrap()))
            .collect()
    };
    assert_eq!(
        f64s(block("radius")),
        s.radii.iter().map(|r| r.to_bits()).collect::<Vec<_>>()
    );
    assert_eq!(
        f64s(block("stress")),
        stress.iter().map(|r| r.to_bits()).collect::<Vec<_>>()
    );
    let conn: Vec<u64> = f64s(block("connectivity"));
    let expect: Vec<u64> = s
        .bonds
        .iter()
        .flat_map(|b| [b.i as u64, b.j as u64])
        .collect();
    assert_eq!(conn, expect);
    let phases: Vec<u8> = block("phase")
        .chunks(4)
        .map(|c| i32::from_le_bytes(c.try_into().unwrap()) as u8)
        .collect();
    assert_eq!(phases, s.phases);
    let pts = f64s(block("Points"));
    assert_eq!(pts.len(), 3 * s.len());
    assert_eq!(pts[3], s.positions[1].x.to_bits());
    assert!(out.ends_with(b"</VTKFile>\n"));
}

/// The sample written by hand: two bonded elements with one named bond field.
fn hand_sample() -> Sample {
    let e = "id,x_m,y_m,z_m,radius_m,phase\n0,0.5,0,0,1,0\n1,2.25,0,0,1e-3,1\n";
    let b = "i,j,stress\n0,1,1.5\n";
    read_csv(e.as_bytes(), b.as_bytes()).unwrap()
}

#[test]
fn csv_reads_quoted_fields_semicolons_a_bom_and_comments_alike() {
    let expected = hand_sample();
    assert_eq!(expected.positions[1], glam::DVec3::new(2.25, 0.0, 0.0));
    assert_eq!(expected.radii[1], 1e-3);
    let variants = [
        // Quoted fields, a quoted header and spaces around unquoted fields.
        (
            "\"id\",\"x_m\",y_m,z_m,radius_m,phase\n\"0\",\"0.5\", 0 ,0,1,0\n1,2.25,0,0,1e-3,1\n",
            "i,j,\"stress\"\n0,1,\"1.5\"\n",
        ),
        // `;` delimiters (a `,` only inside a quoted header name would not switch them).
        (
            "id;x_m;y_m;z_m;radius_m;phase\n0;0.5;0;0;1;0\n1;2.25;0;0;1e-3;1\n",
            "i;j;stress\n0;1;1.5\n",
        ),
        // A UTF-8 byte-order mark on both files.
        (
            "\u{feff}id,x_m,y_m,z_m,radius_m,phase\n0,0.5,0,0,1,0\n1,2.25,0,0,1e-3,1\n",
            "\u{feff}i,j,stress\n0,1,1.5\n",
        ),
        // Comments before the header and between rows, blank lines, CRLF line ends.
        (
            "# made by hand\r\n\r\nid,x_m,y_m,z_m,radius_m,phase\r\n0,0.5,0,0,1,0\r\n# next\r\n   \r\n1,2.25,0,0,1e-3,1\r\n",
            "# bonds\ni,j,stress\n\n0,1,1.5\n# end\n",
        ),
    ];
    for (e, b) in variants {
        let s = read_csv(e.as_bytes(), b.as_bytes()).unwrap_or_else(|err| panic!("{err}"));
        assert_eq!(s.positions, expected.positions);
        assert_eq!(s.radii, expected.radii);
        assert_eq!(s.phases, expected.phases);
        assert_eq!(s.bonds, expected.bonds);
        assert_eq!(s.bond_fields, expected.bond_fields);
    }
}

#[test]
fn csv_field_with_the_delimiter_inside_quotes_is_one_field() {
    let t = dem_domain::io::csv::read_table("name,value\n\"a, b\",1\n".as_bytes(), "t").unwrap();
    assert_eq!(t.header, ["name", "value"]);
    assert_eq!(t.rows, vec![(2, vec!["a, b".to_string(), "1".to_string()])]);
    let t = dem_domain::io::csv::read_table("name;value\n\"a; \"\"b\"\"\";1,5\n".as_bytes(), "t")
        .unwrap();
    assert_eq!(t.rows[0].1, ["a; \"b\"", "1,5"]);
}

#[test]
fn csv_errors_count_comment_and_blank_lines() {
    let h = "# a comment\n\nid,x_m,y_m,z_m,radius_m,phase\n";
    // A truncated row: the error names its line in the file, comments and blanks included.
    let (line, msg) = csv_error(&format!("{h}0,0,0,0,1,0\n# c\n1,2,0\n"), "i,j\n");
    assert_eq!(line, 6);
    assert!(
        msg.contains("3 fields") && msg.contains("6 columns"),
        "{msg}"
    );
    // A missing column is reported on the header's own line.
    let (line, msg) = csv_error("# x\nid,x_m,y_m,z_m,phase\n0,0,0,0,0\n", "i,j\n");
    assert_eq!(line, 2);
    assert!(msg.contains("radius_m"), "{msg}");
    // An unclosed quote swallows the rest of the file: the error still names a line.
    let e = format!("{h}0,0,0,0,1,0\n");
    match read_csv(e.as_bytes(), "i,j\n\"0,1\n".as_bytes()) {
        Err(DomainError::Csv { file, line, .. }) => {
            assert_eq!(file, "bonds");
            assert!(line >= 2, "{line}");
        }
        other => panic!("expected a CSV error, got {other:?}"),
    }
    // The error says which of the two files is wrong.
    match read_csv(e.as_bytes(), "i,j\n0,x\n".as_bytes()) {
        Err(err @ DomainError::Csv { .. }) => {
            let text = err.to_string();
            assert!(text.starts_with("bonds CSV, line 2"), "{text}");
        }
        other => panic!("expected a CSV error, got {other:?}"),
    }
    // Not UTF-8.
    let mut bad = b"id,x_m,y_m,z_m,radius_m,phase\n0,0,0,0,1,".to_vec();
    bad.extend_from_slice(&[0xff, b'\n']);
    match read_csv(&bad[..], "i,j\n".as_bytes()) {
        Err(DomainError::Csv {
            file,
            line,
            message,
        }) => {
            assert_eq!((file.as_str(), line), ("elements", 2));
            assert!(message.contains("field 6"), "{message}");
        }
        other => panic!("expected a CSV error, got {other:?}"),
    }
}
