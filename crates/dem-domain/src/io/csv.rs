//! CSV sample files.
//!
//! Elements: header `id,x_m,y_m,z_m,radius_m,phase`, one line per element, `id` = 0, 1, 2...
//! Bonds: header `i,j` followed by any number of named f64 columns (e.g.
//! `young_modulus_pa,radius_ratio`), carried in [`Sample::bond_fields`]. Floats are written
//! in Rust's shortest round-trip representation, so write → read is bit-exact. Columns may
//! come in any order on reading; unknown element columns are ignored; empty lines are
//! skipped. A CSV-loaded sample has no inclusions and its container is the bounding box of
//! the spheres.
//!
//! Periodic samples: the bonds file has three more columns `shift_x,shift_y,shift_z`, the
//! integer image shift of each bond ([`Bond::shift`]). The cell itself is not in the files;
//! read such a sample back with [`read_csv_periodic`] and its cell. [`read_csv`] refuses
//! non-zero shifts, since without the cell those bonds would join the wrong images.

use std::io::{BufRead, BufReader, BufWriter, Read, Write};

use glam::DVec3;

use crate::error::DomainError;
use crate::periodic::PeriodicCell;
use crate::sample::{Bond, Container, Sample};

const ELEMENT_COLUMNS: [&str; 6] = ["id", "x_m", "y_m", "z_m", "radius_m", "phase"];
const SHIFT_COLUMNS: [&str; 3] = ["shift_x", "shift_y", "shift_z"];

/// Writes `sample` as an elements CSV and a bonds CSV (with its `bond_fields` columns).
///
/// # Errors
/// [`DomainError::Io`] from the writers; [`DomainError::InvalidCount`] when a bond field
/// does not have one value per bond.
pub fn write_csv<W1: Write, W2: Write>(
    sample: &Sample,
    elements: W1,
    bonds: W2,
) -> Result<(), DomainError> {
    for (_, v) in &sample.bond_fields {
        if v.len() != sample.bonds.len() {
            return Err(DomainError::InvalidCount {
                name: "bond_fields",
                value: v.len(),
                reason: "each bond field needs one value per bond",
            });
        }
    }
    let mut e = BufWriter::new(elements);
    writeln!(e, "{}", ELEMENT_COLUMNS.join(","))?;
    for (k, ((p, r), ph)) in sample
        .positions
        .iter()
        .zip(&sample.radii)
        .zip(&sample.phases)
        .enumerate()
    {
        writeln!(e, "{k},{:?},{:?},{:?},{:?},{ph}", p.x, p.y, p.z, r)?;
    }
    e.flush()?;
    let periodic = sample.periodic_cell().is_some();
    let mut b = BufWriter::new(bonds);
    write!(b, "i,j")?;
    if periodic {
        write!(b, ",{}", SHIFT_COLUMNS.join(","))?;
    }
    for (name, _) in &sample.bond_fields {
        write!(b, ",{name}")?;
    }
    writeln!(b)?;
    for (k, bond) in sample.bonds.iter().enumerate() {
        write!(b, "{},{}", bond.i, bond.j)?;
        if periodic {
            let [x, y, z] = bond.shift;
            write!(b, ",{x},{y},{z}")?;
        }
        for (_, v) in &sample.bond_fields {
            write!(b, ",{:?}", v[k])?;
        }
        writeln!(b)?;
    }
    b.flush()?;
    Ok(())
}

fn csv_err(line: usize, message: impl Into<String>) -> DomainError {
    DomainError::Csv {
        line,
        message: message.into(),
    }
}

struct Table {
    header: Vec<String>,
    /// `(line number, fields)`.
    rows: Vec<(usize, Vec<String>)>,
}

fn read_table<R: Read>(reader: R, what: &str) -> Result<Table, DomainError> {
    let mut lines = BufReader::new(reader).lines().enumerate();
    let header = loop {
        match lines.next() {
            None => return Err(csv_err(1, format!("{what} file is empty: header required"))),
            Some((k, l)) => {
                let l = l?;
                if !l.trim().is_empty() {
                    break (k + 1, l);
                }
            }
        }
    };
    let cols: Vec<String> = header.1.split(',').map(|s| s.trim().to_owned()).collect();
    let mut rows = Vec::new();
    for (k, l) in lines {
        let l = l?;
        if l.trim().is_empty() {
            continue;
        }
        let fields: Vec<String> = l.split(',').map(|s| s.trim().to_owned()).collect();
        if fields.len() != cols.len() {
            return Err(csv_err(
                k + 1,
                format!(
                    "{} fields, the header has {} columns",
                    fields.len(),
                    cols.len()
                ),
            ));
        }
        rows.push((k + 1, fields));
    }
    Ok(Table { header: cols, rows })
}

fn column(t: &Table, name: &str, header_line: usize) -> Result<usize, DomainError> {
    t.header
        .iter()
        .position(|c| c == name)
        .ok_or_else(|| csv_err(header_line, format!("missing column `{name}`")))
}

fn parse<T: std::str::FromStr>(s: &str, line: usize, col: &str) -> Result<T, DomainError> {
    s.parse()
        .map_err(|_| csv_err(line, format!("column `{col}`: cannot parse `{s}`")))
}

/// Reads a sample written by [`write_csv`] (or by hand, see the [module docs](self)).
///
/// # Errors
/// [`DomainError::Csv`] with the line number (and column) of a malformed line, a missing
/// column, a non-finite coordinate, a non-positive radius, an id out of sequence, a bond
/// index out of range, a self-bond or a duplicated bond; [`DomainError::Io`] from the
/// readers.
pub fn read_csv<R1: Read, R2: Read>(elements: R1, bonds: R2) -> Result<Sample, DomainError> {
    read_any(elements, bonds, false)
}

/// Reads a periodic sample written by [`write_csv`], in the cell `cell` (which the files do
/// not record).
///
/// # Errors
/// As [`read_csv`], and [`DomainError::Csv`] for an element centre outside the cell
/// `[0, L)`.
pub fn read_csv_periodic<R1: Read, R2: Read>(
    elements: R1,
    bonds: R2,
    cell: PeriodicCell,
) -> Result<Sample, DomainError> {
    let mut s = read_any(elements, bonds, true)?;
    let l = cell.lengths();
    if let Some(k) = s
        .positions
        .iter()
        .position(|p| (0..3).any(|a| !(0.0..l[a]).contains(&p[a])))
    {
        return Err(csv_err(
            k + 2,
            format!("element {k} lies outside the periodic cell [0, {l})"),
        ));
    }
    s.container = Container::Periodic(cell);
    Ok(s)
}

fn read_any<R1: Read, R2: Read>(
    elements: R1,
    bonds: R2,
    periodic: bool,
) -> Result<Sample, DomainError> {
    let t = read_table(elements, "elements")?;
    let idx: Vec<usize> = ELEMENT_COLUMNS
        .iter()
        .map(|c| column(&t, c, 1))
        .collect::<Result<_, _>>()?;
    let n = t.rows.len();
    let mut positions = Vec::with_capacity(n);
    let mut radii = Vec::with_capacity(n);
    let mut phases = Vec::with_capacity(n);
    for (k, (line, f)) in t.rows.iter().enumerate() {
        let id: usize = parse(&f[idx[0]], *line, "id")?;
        if id != k {
            return Err(csv_err(
                *line,
                format!("column `id`: expected {k}, found {id}"),
            ));
        }
        let mut xyz = [0.0; 3];
        for a in 0..3 {
            let v: f64 = parse(&f[idx[1 + a]], *line, ELEMENT_COLUMNS[1 + a])?;
            if !v.is_finite() {
                return Err(csv_err(
                    *line,
                    format!("column `{}`: not finite", ELEMENT_COLUMNS[1 + a]),
                ));
            }
            xyz[a] = v;
        }
        let r: f64 = parse(&f[idx[4]], *line, "radius_m")?;
        if !(r.is_finite() && r > 0.0) {
            return Err(csv_err(*line, format!("column `radius_m`: {r} is not > 0")));
        }
        let ph: u8 = parse(&f[idx[5]], *line, "phase")?;
        positions.push(DVec3::from_array(xyz));
        radii.push(r);
        phases.push(ph);
    }

    let t = read_table(bonds, "bonds")?;
    let ci = column(&t, "i", 1)?;
    let cj = column(&t, "j", 1)?;
    let shift_cols: Option<Vec<usize>> = if t.header.iter().any(|c| c == SHIFT_COLUMNS[0]) {
        Some(
            SHIFT_COLUMNS
                .iter()
                .map(|c| column(&t, c, 1))
                .collect::<Result<_, _>>()?,
        )
    } else {
        None
    };
    let extra: Vec<(usize, String)> = t
        .header
        .iter()
        .enumerate()
        .filter(|(k, _)| *k != ci && *k != cj)
        .filter(|(k, _)| shift_cols.as_ref().is_none_or(|c| !c.contains(k)))
        .map(|(k, s)| (k, s.clone()))
        .collect();
    let mut list: Vec<(Bond, usize, Vec<f64>)> = Vec::with_capacity(t.rows.len());
    for (line, f) in &t.rows {
        let i: u32 = parse(&f[ci], *line, "i")?;
        let j: u32 = parse(&f[cj], *line, "j")?;
        for (v, c) in [(i, "i"), (j, "j")] {
            if v as usize >= n {
                return Err(csv_err(
                    *line,
                    format!("column `{c}`: element {v} does not exist ({n} elements)"),
                ));
            }
        }
        if i == j {
            return Err(csv_err(
                *line,
                format!("columns `i`,`j`: self-bond {i}-{i}"),
            ));
        }
        let vals = extra
            .iter()
            .map(|(k, name)| parse::<f64>(&f[*k], *line, name))
            .collect::<Result<Vec<_>, _>>()?;
        let mut shift = [0i8; 3];
        if let Some(cols) = &shift_cols {
            for (a, &c) in cols.iter().enumerate() {
                shift[a] = parse(&f[c], *line, SHIFT_COLUMNS[a])?;
            }
        }
        if !periodic && shift != [0; 3] {
            return Err(csv_err(
                *line,
                "bond with a non-zero image shift: a periodic sample, read it with \
                 read_csv_periodic and its cell",
            ));
        }
        list.push((Bond::with_shift(i, j, shift), *line, vals));
    }
    list.sort_by_key(|a| a.0);
    for w in list.windows(2) {
        if w[0].0 == w[1].0 {
            return Err(csv_err(
                w[1].1,
                format!(
                    "duplicate bond {}-{} (first on line {})",
                    w[1].0.i, w[1].0.j, w[0].1
                ),
            ));
        }
    }
    let mut bond_fields: Vec<(String, Vec<f64>)> = extra
        .iter()
        .map(|(_, name)| (name.clone(), Vec::with_capacity(list.len())))
        .collect();
    let mut bonds_v = Vec::with_capacity(list.len());
    for (b, _, vals) in list {
        bonds_v.push(b);
        for (field, v) in bond_fields.iter_mut().zip(vals) {
            field.1.push(v);
        }
    }
    let mut s = Sample::new(
        positions,
        radii,
        Container::Cuboid {
            min: DVec3::ZERO,
            max: DVec3::ZERO,
        },
    );
    s.phases = phases;
    s.bonds = bonds_v;
    s.bond_fields = bond_fields;
    let (min, max) = s.bounding_box();
    s.container = Container::Cuboid { min, max };
    Ok(s)
}
