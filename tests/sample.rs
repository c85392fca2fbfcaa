//! `dem sample` on every kind: inclusions placed or listed, phases and bond classes in the
//! files, CSV / ParaView / LAMMPS formats; each file read back by a reader of its own.

use std::path::Path;

use crate::util::{Dir, path, read_vtp};

/// Element rows `x, y, z, radius, phase` and bonds `(i, j)` from the CSV files.
fn read_csv(dir: &Path) -> (Vec<[f64; 5]>, Vec<(usize, usize)>) {
    let e = std::fs::read_to_string(dir.join("elements.csv")).unwrap();
    let mut lines = e.lines();
    assert_eq!(lines.next(), Some("id,x_m,y_m,z_m,radius_m,phase"));
    let elements = lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|t| t.parse().unwrap()).collect();
            [v[1], v[2], v[3], v[4], v[5]]
        })
        .collect();
    let b = std::fs::read_to_string(dir.join("bonds.csv")).unwrap();
    let bonds = b
        .lines()
        .skip(1)
        .map(|l| {
            let mut v = l.split(',').map(|t| t.parse::<usize>().unwrap());
            (v.next().unwrap(), v.next().unwrap())
        })
        .collect();
    (elements, bonds)
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

#[test]
fn a_fig7_config_gives_its_composite_with_phases_and_bond_classes() {
    let d = Dir::new();
    let config = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/fig7_coarse.toml"
    );
    let out = d.join("f7");
    let line = dem_ok!("sample", config, "--fraction", "0.3", "--out", path(&out));
    assert!(line.contains("inclusions"), "{line}");
    let info = json(&out.join("sample.json"));
    let (elements, bonds) = read_csv(&out);
    assert_eq!(elements.len(), 3000);
    assert_eq!(info["bonds"].as_u64().unwrap() as usize, bonds.len());
    // The inclusion phase holds the fraction asked for, by element volumes.
    let v = |e: &[f64; 5]| e[3].powi(3);
    let f = elements.iter().filter(|e| e[4] == 1.0).map(v).sum::<f64>()
        / elements.iter().map(v).sum::<f64>();
    assert!((f - 0.3).abs() <= 0.015, "fraction {f}");
    assert!(info["inclusions"].as_u64().unwrap() > 1);
    // Bond classes in the bonds file against the phases of the bonds' ends.
    let vtp = read_vtp(&out.join("sample.vtp"));
    assert!(vtp.all_finite());
    assert_eq!(vtp.counts["NumberOfLines"], bonds.len());
    let class = vtp.get("CellData", "class");
    let mut by_class = [0usize; 4];
    for (k, &(i, j)) in bonds.iter().enumerate() {
        let (pi, pj) = (elements[i][4], elements[j][4]);
        let c = class[k] as usize;
        by_class[c] += 1;
        match c {
            0 => assert!(pi == 0.0 && pj == 0.0, "bond {k}"),
            1 | 3 => assert!(pi == 1.0 && pj == 1.0, "bond {k}"),
            2 => assert!(pi != pj, "bond {k}"),
            _ => panic!("class {c}"),
        }
    }
    let summary: Vec<usize> = info["bonds_by_class"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap() as usize)
        .collect();
    assert_eq!(
        summary,
        [by_class[0], by_class[1], by_class[2] + by_class[3]]
    );
    assert!(by_class[0] > 0 && by_class[1] > 0 && by_class[2] > 0);
    // Phases per element in the spheres file, one vertex each.
    let spheres = read_vtp(&out.join("sample_spheres.vtp"));
    assert!(spheres.all_finite());
    assert_eq!(spheres.counts["NumberOfVerts"], 3000);
    let phases: Vec<f64> = elements.iter().map(|e| e[4]).collect();
    assert_eq!(spheres.get("PointData", "phase"), &phases[..]);
    let radii: Vec<f64> = elements.iter().map(|e| e[3]).collect();
    assert_eq!(spheres.get("PointData", "radius"), &radii[..]);
    // The collection names the three files as parts of time 0.
    let pvd = std::fs::read_to_string(out.join("sample.pvd")).unwrap();
    let doc = roxmltree::Document::parse(&pvd).unwrap();
    let files: Vec<&str> = doc
        .descendants()
        .filter(|n| n.has_tag_name("DataSet"))
        .map(|n| n.attribute("file").unwrap())
        .collect();
    assert_eq!(
        files,
        ["sample.vtp", "sample_spheres.vtp", "sample_box.vtp"]
    );
    for f in files {
        assert!(out.join(f).is_file());
    }
}

#[test]
fn one_listed_inclusion_sits_at_the_centre_of_the_box() {
    let d = Dir::new();
    let config = d.file(
        "selsing.toml",
        "kind = \"sample\"\n[sample]\nelements = 800\nshape = \"cube\"\nelement_radius_mm = 0.05\ncoordination = 6.0\n\
         [inclusion]\ndiameter_um = 600.0\n[[inclusion.list]]\ncenter_in_box = [0.5, 0.5, 0.5]\n",
    );
    let out = d.join("s");
    dem_ok!("run", path(&config), "--out", path(&out));
    let (elements, _) = read_csv(&out);
    let cell = read_vtp(&out.join("sample_box.vtp"));
    assert!(cell.all_finite());
    let pts = cell.get("Points", "Points");
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in pts.chunks(3) {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let centre: Vec<f64> = (0..3).map(|a| 0.5 * (lo[a] + hi[a])).collect();
    let mut inside = 0;
    for (k, e) in elements.iter().enumerate() {
        let r = (0..3)
            .map(|a| (e[a] - centre[a]).powi(2))
            .sum::<f64>()
            .sqrt();
        let expect = if r < 300e-6 { 1.0 } else { 0.0 };
        assert_eq!(e[4], expect, "element {k} at {r} m from the centre");
        inside += (expect == 1.0) as usize;
    }
    assert!(inside > 20, "{inside} elements in the inclusion");
    assert_eq!(json(&out.join("summary.json"))["result"]["inclusions"], 1);

    // A listed inclusion needs one centre, not two.
    let bad = d.file(
        "bad.toml",
        "kind = \"sample\"\n[sample]\nelements = 100\ncoordination = 6.0\n[inclusion]\ndiameter_um = 100.0\n\
         [[inclusion.list]]\ncenter_mm = [0.1, 0.1, 0.1]\ncenter_in_box = [0.5, 0.5, 0.5]\n",
    );
    let err = dem_err!("sample", path(&bad), "--out", path(&d.join("bad")));
    assert!(
        err.contains("center_mm") && err.contains("center_in_box"),
        "{err}"
    );
}

#[test]
fn lammps_format_has_the_sample_atoms_and_bonds() {
    let d = Dir::new();
    let config = d.file(
        "cell.toml",
        "kind = \"sample\"\n[sample]\nelements = 400\nshape = \"periodic\"\ncoordination = 6.0\n",
    );
    let out = d.join("l");
    dem_ok!(
        "sample",
        path(&config),
        "--format",
        "lammps",
        "--out",
        path(&out)
    );
    let info = json(&out.join("sample.json"));
    assert!(!out.join("elements.csv").exists() && !out.join("sample.vtp").exists());
    let text = std::fs::read_to_string(out.join("sample.data")).unwrap();
    let count = |what: &str| -> usize {
        let l = text.lines().find(|l| l.ends_with(what)).unwrap();
        l.split_whitespace().next().unwrap().parse().unwrap()
    };
    assert_eq!(count(" atoms"), 400);
    assert_eq!(count(" bonds"), info["bonds"].as_u64().unwrap() as usize);
    assert_eq!(count(" bond types"), 4);
    let atoms = text
        .split("Atoms # bpm/sphere\n\n")
        .nth(1)
        .unwrap()
        .split("\n\n")
        .next()
        .unwrap();
    assert_eq!(atoms.lines().count(), 400);
    let bonds = text.split("Bonds\n\n").nth(1).unwrap();
    assert_eq!(
        bonds.lines().filter(|l| !l.trim().is_empty()).count(),
        count(" bonds")
    );
    // The box is the cell, and the bonds file draws no line across it.
    dem_ok!(
        "sample",
        path(&config),
        "--format",
        "vtk",
        "--out",
        path(&d.join("v"))
    );
    let v = read_vtp(&d.join("v").join("sample.vtp"));
    assert!(v.all_finite());
    let box_edge = {
        let l = text.lines().find(|l| l.ends_with("xlo xhi")).unwrap();
        let w: Vec<f64> = l
            .split_whitespace()
            .take(2)
            .map(|t| t.parse().unwrap())
            .collect();
        w[1] - w[0]
    };
    let pts = v.get("Points", "Points");
    let conn = v.get("Lines", "connectivity");
    for seg in conn.chunks(2) {
        let (a, b) = (seg[0] as usize, seg[1] as usize);
        let len = (0..3)
            .map(|k| (pts[3 * a + k] - pts[3 * b + k]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(
            len < 0.25 * box_edge,
            "a line of {len} m in a cell of {box_edge} m"
        );
    }
}

#[test]
fn a_calibration_file_gives_the_sample_of_its_first_cn_or_the_one_asked_for() {
    let d = Dir::new();
    let config = d.file(
        "cal.toml",
        "kind = \"calibration\"\n[sample]\nelements = 300\n[sweep]\nyoung_modulus_gpa = [1000.0]\n\
         radius_ratio = [0.5]\ncoordination = [7.0, 9.0]\nsamples = 1\n",
    );
    dem_ok!("sample", path(&config), "--out", path(&d.join("a")));
    let a = json(&d.join("a").join("sample.json"));
    assert_eq!(a["bonds"], 7 * 300 / 2);
    dem_ok!(
        "sample",
        path(&config),
        "--cn",
        "9",
        "--out",
        path(&d.join("b"))
    );
    let b = json(&d.join("b").join("sample.json"));
    assert_eq!(b["bonds"], 9 * 300 / 2);
    let err = dem_err!(
        "sample",
        path(&config),
        "--cn",
        "99",
        "--out",
        path(&d.join("c"))
    );
    assert!(err.contains("coordination"), "{err}");
}
