//! Snapshot, box, collection and LAMMPS files, read back by a reader of their own: an XML
//! parser for the VTK files, a line parser for the LAMMPS data file.

use std::collections::HashMap;

use dem_domain::*;
use glam::DVec3;

/// A `.vtp` piece as a reader sees it.
struct Vtp {
    n_points: usize,
    n_verts: usize,
    n_lines: usize,
    points: Vec<DVec3>,
    verts: Vec<i64>,
    lines: Vec<[usize; 2]>,
    /// Name → (components, values).
    point: HashMap<String, (usize, Vec<f64>)>,
    cell: HashMap<String, (usize, Vec<f64>)>,
    point_order: Vec<String>,
    cell_order: Vec<String>,
}

fn numbers(node: roxmltree::Node<'_, '_>) -> Vec<f64> {
    node.text()
        .unwrap_or("")
        .split_whitespace()
        .map(|t| t.parse::<f64>().unwrap())
        .collect()
}

fn parse(text: &str) -> Vtp {
    let doc = roxmltree::Document::parse(text).unwrap();
    let root = doc.root_element();
    assert_eq!(root.attribute("type"), Some("PolyData"));
    let piece = root
        .descendants()
        .find(|n| n.has_tag_name("Piece"))
        .unwrap();
    let count = |k: &str| piece.attribute(k).unwrap().parse::<usize>().unwrap();
    let section = |tag: &str| piece.children().find(|n| n.has_tag_name(tag)).unwrap();
    let arrays = |tag: &str| {
        let mut map = HashMap::new();
        let mut order = Vec::new();
        for a in section(tag)
            .children()
            .filter(|n| n.has_tag_name("DataArray"))
        {
            let name = a.attribute("Name").unwrap().to_string();
            let comps = a
                .attribute("NumberOfComponents")
                .map_or(1, |c| c.parse().unwrap());
            order.push(name.clone());
            map.insert(name, (comps, numbers(a)));
        }
        (map, order)
    };
    let named = |tag: &str, name: &str| {
        section(tag)
            .children()
            .find(|n| n.attribute("Name") == Some(name))
            .map(numbers)
            .unwrap()
    };
    let pts = named("Points", "Points");
    let (point, point_order) = arrays("PointData");
    let (cell, cell_order) = arrays("CellData");
    let conn = named("Lines", "connectivity");
    let offsets = named("Lines", "offsets");
    assert_eq!(offsets.len() * 2, conn.len());
    assert!(
        offsets
            .iter()
            .enumerate()
            .all(|(k, &o)| o == 2.0 * (k + 1) as f64)
    );
    let verts = named("Verts", "connectivity");
    assert_eq!(named("Verts", "offsets").len(), verts.len());
    Vtp {
        n_points: count("NumberOfPoints"),
        n_verts: count("NumberOfVerts"),
        n_lines: count("NumberOfLines"),
        points: pts
            .chunks(3)
            .map(|c| DVec3::new(c[0], c[1], c[2]))
            .collect(),
        verts: verts.iter().map(|&v| v as i64).collect(),
        lines: conn
            .chunks(2)
            .map(|c| [c[0] as usize, c[1] as usize])
            .collect(),
        point,
        cell,
        point_order,
        cell_order,
    }
}

/// Three elements on the x axis, bonds 0–1 and 1–2, element 2 in an inclusion.
fn hand_sample() -> Sample {
    let e = "id,x_m,y_m,z_m,radius_m,phase\n0,0,0,0,0.5,0\n1,1,0,0,0.5,0\n2,2,0,0,0.25,1\n";
    read_csv(e.as_bytes(), "i,j\n0,1\n1,2\n".as_bytes()).unwrap()
}

/// A periodic cell of `elements` elements packed with `seed` and bonded by default.
fn bonded_periodic_cell(elements: usize, seed: u64) -> Sample {
    let mut s = pack(&PackingParams {
        n_elements: elements,
        container: ContainerShape::periodic_cube(),
        seed,
        ..Default::default()
    })
    .unwrap();
    bond_to_coordination(&mut s, &BondingParams::default()).unwrap();
    s
}

fn text(f: impl FnOnce(&mut Vec<u8>)) -> String {
    let mut out = Vec::new();
    f(&mut out);
    String::from_utf8(out).unwrap()
}

#[test]
fn bonds_file_has_the_hand_checked_header_and_arrays() {
    let s = hand_sample();
    let moved = [
        DVec3::new(0.0, 0.0, 0.0),
        DVec3::new(1.0, 0.5, 0.0),
        DVec3::new(2.0, 0.0, -0.25),
    ];
    let alive = [true, false];
    let force = [10.0, -2.5];
    let x = text(|out| {
        Snapshot::new(&s)
            .with_positions(&moved)
            .unwrap()
            .with_alive(&alive)
            .unwrap()
            .bond_field("axial_force_n", 1, &force)
            .unwrap()
            .write_bonds(BondSelection::All, VtpFormat::Ascii, out)
            .unwrap()
    });
    let head: Vec<&str> = x.lines().take(6).collect();
    assert_eq!(
        head,
        [
            r#"<?xml version="1.0"?>"#,
            r#"<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64">"#,
            "  <PolyData>",
            r#"    <Piece NumberOfPoints="3" NumberOfVerts="0" NumberOfLines="2" NumberOfStrips="0" NumberOfPolys="0">"#,
            r#"      <PointData Scalars="radius">"#,
            r#"        <DataArray type="Float64" Name="radius" format="ascii">"#,
        ]
    );
    for tag in [
        r#"<DataArray type="Int32" Name="phase" format="ascii">"#,
        r#"<DataArray type="Int32" Name="class" format="ascii">"#,
        r#"<DataArray type="Int32" Name="alive" format="ascii">"#,
        r#"<DataArray type="Float64" Name="displacement" NumberOfComponents="3" format="ascii">"#,
    ] {
        assert!(x.contains(tag), "{tag}");
    }
    let v = parse(&x);
    assert_eq!((v.n_points, v.n_verts, v.n_lines), (3, 0, 2));
    assert_eq!(v.points, moved);
    assert_eq!(v.lines, [[0, 1], [1, 2]]);
    assert_eq!(
        v.point_order,
        [
            "radius",
            "phase",
            "element",
            "displacement",
            "broken_share",
            "ghost"
        ]
    );
    assert_eq!(v.point["radius"].1, [0.5, 0.5, 0.25]);
    assert_eq!(v.point["phase"].1, [0.0, 0.0, 1.0]);
    assert_eq!(v.point["displacement"].0, 3);
    assert_eq!(
        v.point["displacement"].1,
        [0.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, -0.25]
    );
    // Element 1 has one of its two bonds broken, element 2 its only one.
    assert_eq!(v.point["broken_share"].1, [0.0, 0.5, 1.0]);
    assert_eq!(v.point["ghost"].1, [0.0; 3]);
    assert_eq!(v.cell_order, ["bond", "class", "alive", "axial_force_n"]);
    assert_eq!(v.cell["bond"].1, [0.0, 1.0]);
    assert_eq!(v.cell["class"].1, [0.0, 2.0], "matrix, then interface");
    assert_eq!(v.cell["alive"].1, [1.0, 0.0]);
    assert_eq!(v.cell["axial_force_n"].1, force);

    // The crack pattern alone, and the intact bonds alone.
    let broken = parse(&text(|out| {
        Snapshot::new(&s)
            .with_alive(&alive)
            .unwrap()
            .write_bonds(BondSelection::Broken, VtpFormat::Ascii, out)
            .unwrap()
    }));
    assert_eq!(broken.lines, [[1, 2]]);
    assert_eq!(broken.cell["bond"].1, [1.0]);
    let intact = parse(&text(|out| {
        Snapshot::new(&s)
            .with_alive(&alive)
            .unwrap()
            .write_bonds(BondSelection::Intact, VtpFormat::Ascii, out)
            .unwrap()
    }));
    assert_eq!(intact.lines, [[0, 1]]);
    // Without alive flags nothing is broken.
    let none = parse(&text(|out| {
        Snapshot::new(&s)
            .write_bonds(BondSelection::Broken, VtpFormat::Ascii, out)
            .unwrap()
    }));
    assert_eq!(none.n_lines, 0);
    assert!(!none.cell.contains_key("alive"));
}

#[test]
fn spheres_file_has_one_vertex_per_element_and_tensor_fields() {
    let s = hand_sample();
    let stress: Vec<f64> = (0..27).map(|k| k as f64 * 1e6 - 3e6).collect();
    let velocity = [1.0, 2.0, 3.0, 0.0, 0.0, 0.0, -1.0, -2.0, -3.0];
    let x = text(|out| {
        Snapshot::new(&s)
            .point_field("stress_pa", 9, &stress)
            .unwrap()
            .point_field("velocity_m_s", 3, &velocity)
            .unwrap()
            .write_spheres(VtpFormat::Ascii, out)
            .unwrap()
    });
    assert!(x.contains(
        r#"<Piece NumberOfPoints="3" NumberOfVerts="3" NumberOfLines="0" NumberOfStrips="0" NumberOfPolys="0">"#
    ));
    assert!(x.contains(
        r#"<DataArray type="Float64" Name="stress_pa" NumberOfComponents="9" format="ascii">"#
    ));
    let v = parse(&x);
    assert_eq!(v.verts, [0, 1, 2]);
    assert_eq!(v.points, s.positions);
    assert_eq!(v.point["stress_pa"], (9, stress.clone()));
    assert_eq!(v.point["velocity_m_s"], (3, velocity.to_vec()));
    assert_eq!(v.point["radius"].1, s.radii);
    assert!(v.cell.is_empty());
    assert!(
        v.point
            .values()
            .all(|(_, vals)| vals.iter().all(|x| x.is_finite()))
    );
}

#[test]
fn field_mistakes_are_typed_errors() {
    let s = hand_sample();
    let snap = || Snapshot::new(&s);
    match snap().point_field("stress", 9, &[0.0; 26]) {
        Err(DomainError::FieldLength {
            expected: 27,
            got: 26,
            per: "element",
            ..
        }) => {}
        other => panic!("{other:?}"),
    }
    match snap().bond_field("f", 1, &[0.0; 3]) {
        Err(DomainError::FieldLength {
            expected: 2,
            got: 3,
            per: "bond",
            ..
        }) => {}
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        snap().point_field("v", 2, &[0.0; 6]),
        Err(DomainError::FieldShape { .. })
    ));
    assert!(matches!(
        snap().point_field("radius", 1, &[0.0; 3]),
        Err(DomainError::FieldShape { .. })
    ));
    assert!(matches!(
        snap()
            .bond_field("f", 1, &[0.0; 2])
            .unwrap()
            .bond_field("f", 1, &[0.0; 2]),
        Err(DomainError::FieldShape { .. })
    ));
    assert!(matches!(
        snap().with_positions(&[DVec3::ZERO; 2]),
        Err(DomainError::FieldLength { .. })
    ));
    assert!(matches!(
        snap().with_alive(&[true]),
        Err(DomainError::FieldLength { .. })
    ));
    let err = snap()
        .bond_field("f", 3, &[0.0; 2])
        .unwrap_err()
        .to_string();
    assert!(err.contains("`f`") && err.contains("expected 6"), "{err}");
}

#[test]
fn raw_appended_snapshot_decodes_back() {
    let s = hand_sample();
    let stress: Vec<f64> = (0..27).map(|k| (k as f64).sqrt()).collect();
    let mut out = Vec::new();
    Snapshot::new(&s)
        .point_field("stress", 9, &stress)
        .unwrap()
        .write_spheres(VtpFormat::RawAppended, &mut out)
        .unwrap();
    let marker = b"<AppendedData encoding=\"raw\">";
    let at = out.windows(marker.len()).position(|w| w == marker).unwrap();
    let header = std::str::from_utf8(&out[..at]).unwrap();
    let start = at
        + marker.len()
        + out[at + marker.len()..]
            .iter()
            .position(|&b| b == b'_')
            .unwrap()
        + 1;
    let block = |name: &str| -> Vec<u64> {
        let tag = header.split(&format!(r#"Name="{name}""#)).nth(1).unwrap();
        let o = tag.split(r#"offset=""#).nth(1).unwrap();
        let o: usize = o[..o.find('"').unwrap()].parse().unwrap();
        let o = start + o;
        let len = u64::from_le_bytes(out[o..o + 8].try_into().unwrap()) as usize;
        out[o + 8..o + 8 + len]
            .chunks(8)
            .map(|c| u64::from_le_bytes(c.try_into().unwrap()))
            .collect()
    };
    assert_eq!(
        block("stress"),
        stress.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
    );
    assert_eq!(block("element"), [0, 1, 2]);
    assert!(header.contains(r#"NumberOfVerts="3""#));
}

/// The shortest image of `b` seen from `a` in a cell of edges `l`, by trying all 27.
fn nearest_image_distance(l: DVec3, a: DVec3, b: DVec3) -> f64 {
    let mut best = f64::INFINITY;
    for sx in -1..=1 {
        for sy in -1..=1 {
            for sz in -1..=1 {
                let o = DVec3::new(sx as f64, sy as f64, sz as f64) * l;
                best = best.min((b + o - a).length());
            }
        }
    }
    best
}

#[test]
fn a_bond_through_a_face_is_drawn_to_the_face_on_both_sides() {
    // Cell of 1 m; elements at x = 0.05 and 0.95: their bond, 0.1 m long, runs through x = 0.
    let cell = PeriodicCell::cube(1.0).unwrap();
    let mut s = Sample::new(
        vec![DVec3::new(0.05, 0.5, 0.5), DVec3::new(0.95, 0.5, 0.5)],
        vec![0.05, 0.05],
        Container::Periodic(cell),
    );
    s.bonds = vec![Bond::with_shift(0, 1, [-1, 0, 0])];
    let v = parse(&text(|out| {
        Snapshot::new(&s)
            .write_bonds(BondSelection::All, VtpFormat::Ascii, out)
            .unwrap()
    }));
    assert_eq!(v.n_lines, 2);
    assert_eq!(v.n_points, 4);
    let seg = |k: usize| (v.points[v.lines[k][0]], v.points[v.lines[k][1]]);
    let ((a0, a1), (b0, b1)) = (seg(0), seg(1));
    assert_eq!(a0, DVec3::new(0.05, 0.5, 0.5));
    assert!((a1 - DVec3::new(0.0, 0.5, 0.5)).length() < 1e-15, "{a1}");
    assert!((b0 - DVec3::new(1.0, 0.5, 0.5)).length() < 1e-15, "{b0}");
    assert_eq!(b1, DVec3::new(0.95, 0.5, 0.5));
    assert_eq!(v.point["ghost"].1, [0.0, 0.0, 1.0, 1.0]);
    assert_eq!(v.point["element"].1, [0.0, 1.0, 0.0, 1.0]);
    assert_eq!(v.cell["bond"].1, [0.0, 0.0]);
}

#[test]
fn no_drawn_periodic_bond_is_longer_than_the_longest_bond() {
    let s = bonded_periodic_cell(400, 3);
    let l = s.periodic_cell().unwrap().lengths();
    // Bond lengths by brute force over the images, not through the cell's own geometry.
    let lengths: Vec<f64> = s
        .bonds
        .iter()
        .map(|b| nearest_image_distance(l, s.positions[b.i as usize], s.positions[b.j as usize]))
        .collect();
    let bound = lengths.iter().copied().fold(0.0, f64::max);
    let r_max = s.radii.iter().copied().fold(0.0, f64::max);
    assert!(
        bound <= 3.0 * 2.0 * r_max,
        "bonds within the largest cutoff"
    );
    // The straight line between the two elements crosses the cell for some bonds.
    let across = s
        .bonds
        .iter()
        .filter(|b| {
            (s.positions[b.j as usize] - s.positions[b.i as usize]).length()
                > 0.25 * l.min_element()
        })
        .count();
    assert!(across > 10, "{across} bonds cross a face");
    let v = parse(&text(|out| {
        Snapshot::new(&s)
            .write_bonds(BondSelection::All, VtpFormat::Ascii, out)
            .unwrap()
    }));
    assert!(v.n_lines > s.bonds.len());
    let mut drawn = vec![0.0; s.bonds.len()];
    for (k, [a, b]) in v.lines.iter().enumerate() {
        let len = (v.points[*a] - v.points[*b]).length();
        assert!(len <= bound * (1.0 + 1e-12), "segment {k}: {len} > {bound}");
        drawn[v.cell["bond"].1[k] as usize] += len;
    }
    for (b, (d, l)) in drawn.iter().zip(&lengths).enumerate() {
        assert!(
            (d - l).abs() <= 1e-12 * l.max(1.0) * 10.0,
            "bond {b}: drawn {d}, is {l}"
        );
    }
    let eps = 1e-12 * l.max_element();
    assert!(
        v.points
            .iter()
            .all(|p| (0..3).all(|a| p[a] >= -eps && p[a] <= l[a] + eps))
    );
    assert_eq!(
        v.point["ghost"].1.iter().filter(|&&g| g == 0.0).count(),
        s.len()
    );
}

#[test]
fn the_box_file_is_the_cell() {
    let cell = PeriodicCell::new(DVec3::new(1.0, 2.0, 3.0)).unwrap();
    let v = parse(&text(|out| {
        write_box(&Container::Periodic(cell), VtpFormat::Ascii, out).unwrap()
    }));
    assert_eq!((v.n_points, v.n_lines), (8, 12));
    let mut lengths: Vec<f64> = v
        .lines
        .iter()
        .map(|[a, b]| (v.points[*a] - v.points[*b]).length())
        .collect();
    lengths.sort_by(f64::total_cmp);
    assert_eq!(
        lengths,
        [1.0, 1.0, 1.0, 1.0, 2.0, 2.0, 2.0, 2.0, 3.0, 3.0, 3.0, 3.0]
    );
    let lo = v.points.iter().fold(DVec3::INFINITY, |a, p| a.min(*p));
    let hi = v.points.iter().fold(DVec3::NEG_INFINITY, |a, p| a.max(*p));
    assert_eq!((lo, hi), (DVec3::ZERO, DVec3::new(1.0, 2.0, 3.0)));
}

#[test]
fn pvd_lists_the_files_with_their_times() {
    let entries = [
        PvdEntry {
            time: 450.0,
            part: 0,
            file: "step0_bonds.vtp".into(),
        },
        PvdEntry {
            time: 20.5,
            part: 1,
            file: "a&b.vtp".into(),
        },
    ];
    let x = text(|out| write_pvd(&entries, out).unwrap());
    assert_eq!(
        x,
        concat!(
            "<?xml version=\"1.0\"?>\n",
            "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n",
            "  <Collection>\n",
            "    <DataSet timestep=\"450.0\" group=\"\" part=\"0\" file=\"step0_bonds.vtp\"/>\n",
            "    <DataSet timestep=\"20.5\" group=\"\" part=\"1\" file=\"a&amp;b.vtp\"/>\n",
            "  </Collection>\n",
            "</VTKFile>\n"
        )
    );
    let doc = roxmltree::Document::parse(&x).unwrap();
    let files: Vec<(&str, &str)> = doc
        .descendants()
        .filter(|n| n.has_tag_name("DataSet"))
        .map(|n| {
            (
                n.attribute("timestep").unwrap(),
                n.attribute("file").unwrap(),
            )
        })
        .collect();
    assert_eq!(files, [("450.0", "step0_bonds.vtp"), ("20.5", "a&b.vtp")]);
    let bad = [PvdEntry {
        time: f64::NAN,
        part: 0,
        file: "x.vtp".into(),
    }];
    assert!(matches!(
        write_pvd(&bad, Vec::new()),
        Err(DomainError::InvalidParameter { .. })
    ));
}

/// A LAMMPS data file as a reader sees it: header counts, box, atoms and bonds.
struct Data {
    counts: HashMap<String, usize>,
    bounds: [(f64, f64); 3],
    atoms: Vec<Vec<f64>>,
    bonds: Vec<[usize; 4]>,
}

fn parse_lammps(text: &str) -> Data {
    let mut counts = HashMap::new();
    let mut bounds = [(0.0, 0.0); 3];
    let (mut atoms, mut bonds) = (Vec::new(), Vec::new());
    let mut section = "";
    for line in text.lines().skip(1) {
        let line = line.split('#').next().unwrap().trim();
        if line.is_empty() {
            continue;
        }
        match line {
            "Atoms" | "Bonds" => {
                section = if line == "Atoms" { "atoms" } else { "bonds" };
                continue;
            }
            _ => {}
        }
        let w: Vec<&str> = line.split_whitespace().collect();
        match section {
            "atoms" => atoms.push(w.iter().map(|t| t.parse().unwrap()).collect()),
            "bonds" => bonds.push([0, 1, 2, 3].map(|k| w[k].parse().unwrap())),
            _ if w.len() == 4 && w[3].ends_with("hi") => {
                let a = ["xhi", "yhi", "zhi"]
                    .iter()
                    .position(|x| *x == w[3])
                    .unwrap();
                bounds[a] = (w[0].parse().unwrap(), w[1].parse().unwrap());
            }
            _ => {
                counts.insert(w[1..].join(" "), w[0].parse().unwrap());
            }
        }
    }
    Data {
        counts,
        bounds,
        atoms,
        bonds,
    }
}

#[test]
fn lammps_data_file_reads_back() {
    let s = hand_sample();
    let x = text(|out| write_lammps_data(&s, &LammpsOptions::default(), out).unwrap());
    let head: Vec<&str> = x.lines().take(7).collect();
    assert_eq!(
        head,
        [
            "dem sample",
            "",
            "3 atoms",
            "2 atom types",
            "2 bonds",
            "4 bond types",
            ""
        ]
    );
    assert!(x.contains("\nAtoms # bpm/sphere\n\n1 1 1 1.0 2500.0 0.0 0.0 0.0\n"));
    let d = parse_lammps(&x);
    assert_eq!(d.counts["atoms"], 3);
    assert_eq!(d.counts["bonds"], 2);
    assert_eq!(d.atoms.len(), 3);
    // id, molecule, type (phase + 1), diameter, density, x, y, z.
    assert_eq!(d.atoms[2], [3.0, 1.0, 2.0, 0.5, 2500.0, 2.0, 0.0, 0.0]);
    assert_eq!(
        d.bonds,
        [[1, 1, 1, 2], [2, 3, 2, 3]],
        "matrix, then interface"
    );
    for (a, (lo, hi)) in d.bounds.iter().enumerate() {
        for atom in &d.atoms {
            let r = 0.5 * atom[3];
            assert!(atom[5 + a] - r > *lo && atom[5 + a] + r < *hi);
        }
    }
    let types = [7, 9];
    let d = parse_lammps(&text(|out| {
        write_lammps_data(
            &s,
            &LammpsOptions {
                bond_types: LammpsBondTypes::PerBond(&types),
                ..Default::default()
            },
            out,
        )
        .unwrap()
    }));
    assert_eq!(d.counts["bond types"], 9);
    assert_eq!([d.bonds[0][1], d.bonds[1][1]], [7, 9]);
    assert!(matches!(
        write_lammps_data(
            &s,
            &LammpsOptions {
                bond_types: LammpsBondTypes::PerBond(&[1]),
                ..Default::default()
            },
            Vec::new()
        ),
        Err(DomainError::FieldLength { .. })
    ));
}

#[test]
fn lammps_periodic_box_is_the_cell_with_every_atom_inside() {
    let s = bonded_periodic_cell(200, 5);
    let l = s.periodic_cell().unwrap().lengths();
    let d = parse_lammps(&text(|out| {
        write_lammps_data(&s, &LammpsOptions::default(), out).unwrap()
    }));
    assert_eq!(d.counts["bonds"], s.bonds.len());
    assert_eq!(d.bonds.len(), s.bonds.len());
    assert_eq!(d.atoms.len(), s.len());
    for a in 0..3 {
        assert_eq!(d.bounds[a], (0.0, l[a]));
    }
    assert!(
        d.atoms
            .iter()
            .all(|at| (0..3).all(|a| at[5 + a] >= 0.0 && at[5 + a] < l[a]))
    );
    assert!(d.atoms.iter().all(|at| at.iter().all(|x| x.is_finite())));
}

#[test]
fn inclusions_given_as_a_list_label_the_elements_inside() {
    let mut s = pack(&PackingParams {
        n_elements: 600,
        seed: 4,
        ..Default::default()
    })
    .unwrap();
    let (lo, hi) = s.container.aabb();
    let centre = 0.5 * (lo + hi);
    let radius = 0.3 * (hi - lo).min_element();
    let report = set_inclusions(
        &mut s,
        &[Inclusion {
            center: centre,
            radius,
        }],
        1,
    )
    .unwrap();
    let inside: Vec<bool> = s
        .positions
        .iter()
        .map(|p| (*p - centre).length() < radius)
        .collect();
    assert!(inside.iter().filter(|&&x| x).count() > 20);
    for (k, &i) in inside.iter().enumerate() {
        assert_eq!(s.phases[k], u8::from(i), "element {k}");
    }
    assert_eq!(report.n_inclusions, 1);
    assert_eq!(
        report.n_elements_in_inclusions,
        inside.iter().filter(|&&x| x).count()
    );
    let two = [
        Inclusion {
            center: centre,
            radius,
        },
        Inclusion {
            center: centre + DVec3::new(radius, 0.0, 0.0),
            radius,
        },
    ];
    assert!(matches!(
        set_inclusions(&mut s, &two, 1),
        Err(DomainError::InvalidParameter { .. })
    ));
    let outside = [Inclusion {
        center: hi + DVec3::ONE,
        radius,
    }];
    assert!(matches!(
        set_inclusions(&mut s, &outside, 1),
        Err(DomainError::InvalidParameter { .. })
    ));
}

#[test]
fn a_stretched_cell_draws_the_stretched_sample() {
    let s = bonded_periodic_cell(300, 6);
    let l = s.periodic_cell().unwrap().lengths();
    // The cell and every position stretched by 10 % along x: an affine state.
    let stretch = DVec3::new(1.1, 1.0, 1.0);
    let moved: Vec<DVec3> = s.positions.iter().map(|p| *p * stretch).collect();
    let cell = PeriodicCell::new(l * stretch).unwrap();
    let snap = Snapshot::new(&s)
        .with_positions(&moved)
        .unwrap()
        .with_cell(cell)
        .unwrap();
    let v = parse(&text(|out| {
        snap.write_bonds(BondSelection::All, VtpFormat::Ascii, out)
            .unwrap()
    }));
    let reference = parse(&text(|out| {
        Snapshot::new(&s)
            .write_bonds(BondSelection::All, VtpFormat::Ascii, out)
            .unwrap()
    }));
    // The same pieces, each stretched.
    assert_eq!(v.lines, reference.lines);
    for (p, q) in v.points.iter().zip(&reference.points) {
        assert!(
            (*p - *q * stretch).length() <= 1e-12 * l.max_element(),
            "{p} vs {q}"
        );
    }
    let b = parse(&text(|out| snap.write_box(VtpFormat::Ascii, out).unwrap()));
    let hi = b.points.iter().fold(DVec3::ZERO, |a, p| a.max(*p));
    assert_eq!(hi, l * stretch);
    let boxed = Sample::new(
        vec![DVec3::ZERO],
        vec![1.0],
        Container::Cuboid {
            min: DVec3::splat(-1.0),
            max: DVec3::ONE,
        },
    );
    assert!(matches!(
        Snapshot::new(&boxed).with_cell(cell),
        Err(DomainError::FieldShape { .. })
    ));
}

#[test]
fn lammps_data_file_leaves_out_broken_bonds_and_carries_coefficients() {
    let s = hand_sample();
    let rows = vec![vec![1.0, 2.0], vec![3.0, 4.5]];
    let types = [1, 2];
    let x = text(|out| {
        write_lammps_data(
            &s,
            &LammpsOptions {
                bond_types: LammpsBondTypes::PerBond(&types),
                bond_coeffs: Some(LammpsBondCoeffs {
                    style: "bpm/rotational",
                    rows: &rows,
                }),
                alive: Some(&[false, true]),
                ..Default::default()
            },
            out,
        )
        .unwrap()
    });
    assert!(x.contains("\n1 bonds\n2 bond types\n"));
    assert!(x.contains("\nBond Coeffs # bpm/rotational\n\n1 1.0 2.0\n2 3.0 4.5\n"));
    // The one intact bond, renumbered from 1, keeps its type and ends.
    assert!(x.ends_with("\nBonds\n\n1 2 2 3\n"), "{x}");
    let bad = |rows: &[Vec<f64>]| {
        write_lammps_data(
            &s,
            &LammpsOptions {
                bond_types: LammpsBondTypes::PerBond(&types),
                bond_coeffs: Some(LammpsBondCoeffs {
                    style: "bpm/rotational",
                    rows,
                }),
                ..Default::default()
            },
            Vec::new(),
        )
    };
    assert!(matches!(
        bad(&[vec![1.0]]),
        Err(DomainError::FieldLength { .. })
    ));
    assert!(matches!(
        bad(&[vec![1.0], vec![f64::NAN]]),
        Err(DomainError::FieldShape { .. })
    ));
    assert!(matches!(
        bad(&[vec![1.0], vec![1.0, 2.0]]),
        Err(DomainError::FieldShape { .. })
    ));
}

#[test]
fn lammps_dump_frames_hold_every_element_and_the_selected_bonds() {
    let s = bonded_periodic_cell(200, 5);
    let l = s.periodic_cell().unwrap().lengths();
    let m = s.bonds.len();
    let alive: Vec<bool> = (0..m).map(|b| b % 3 != 0).collect();
    let velocity: Vec<f64> = (0..3 * s.len()).map(|k| k as f64).collect();
    let force: Vec<f64> = (0..m).map(|b| -(b as f64)).collect();
    let snap = Snapshot::new(&s)
        .with_alive(&alive)
        .unwrap()
        .point_field("velocity", 3, &velocity)
        .unwrap()
        .bond_field("axial_force_n", 1, &force)
        .unwrap();
    let atoms = text(|out| write_lammps_dump_atoms(&snap, 42, out).unwrap());
    let lines: Vec<&str> = atoms.lines().collect();
    assert_eq!(
        lines[..5],
        [
            "ITEM: TIMESTEP",
            "42",
            "ITEM: NUMBER OF ATOMS",
            &s.len().to_string(),
            "ITEM: BOX BOUNDS pp pp pp"
        ]
    );
    assert_eq!(
        lines[8],
        "ITEM: ATOMS id mol type radius x y z broken_share vx vy vz"
    );
    let rows: Vec<Vec<f64>> = lines[9..]
        .iter()
        .map(|l| l.split(' ').map(|t| t.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), s.len());
    for (e, r) in rows.iter().enumerate() {
        assert_eq!(r.len(), 11);
        assert_eq!((r[0], r[3]), ((e + 1) as f64, s.radii[e]));
        assert!(
            (0..3).all(|a| r[4 + a] >= 0.0 && r[4 + a] < l[a]),
            "inside the cell"
        );
        assert_eq!(r[8..], velocity[3 * e..3 * e + 3]);
    }
    // broken_share from the alive flags, counted here by hand.
    let mut per = vec![(0, 0); s.len()];
    for (b, bond) in s.bonds.iter().enumerate() {
        for e in [bond.i as usize, bond.j as usize] {
            per[e].0 += usize::from(!alive[b]);
            per[e].1 += 1;
        }
    }
    for (e, r) in rows.iter().enumerate() {
        let want = if per[e].1 == 0 {
            0.0
        } else {
            per[e].0 as f64 / per[e].1 as f64
        };
        assert_eq!(r[7], want);
    }
    for (which, keep) in [
        (BondSelection::Intact, true),
        (BondSelection::Broken, false),
    ] {
        let bonds = text(|out| write_lammps_dump_bonds(&snap, 42, which, out).unwrap());
        let lines: Vec<&str> = bonds.lines().collect();
        let want: Vec<usize> = (0..m).filter(|&b| alive[b] == keep).collect();
        assert_eq!(lines[3], want.len().to_string());
        assert_eq!(
            lines[8],
            "ITEM: ENTRIES index batom1 batom2 bclass alive axial_force_n"
        );
        for (line, &b) in lines[9..].iter().zip(&want) {
            let v: Vec<f64> = line.split(' ').map(|t| t.parse().unwrap()).collect();
            let bond = s.bonds[b];
            assert_eq!(
                v,
                [
                    b as f64,
                    f64::from(bond.i + 1),
                    f64::from(bond.j + 1),
                    0.0,
                    f64::from(u8::from(keep)),
                    -(b as f64)
                ]
            );
        }
        assert_eq!(lines.len(), 9 + want.len());
    }
}
