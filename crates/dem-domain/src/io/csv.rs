//! CSV sample files.
//!
//! Elements: header `id,x_m,y_m,z_m,radius_m,phase`, one line per element, `id` = 0, 1, 2...
//! Bonds: header `i,j` followed by any number of named f64 columns (e.g.
//! `young_modulus_pa,radius_ratio`), carried in [`Sample::bond_fields`]. Floats are written
//! in Rust's shortest round-trip representation, so write → read is bit-exact. Columns may
//! come in any order on reading; unknown element columns are ignored. Files are read by
//! [`read_table`], the workspace's one CSV rule set: quoted fields, `,` or `;` delimiters,
//! a byte-order mark, `#` comments and blank lines are all accepted. A CSV-loaded sample has no inclusions and its container is the bounding box of
//! the spheres.
//!
//! Periodic samples: the bonds file has three more columns `shift_x,shift_y,shift_z`, the
//! integer image shift of each bond ([`Bond::shift`]). The cell itself is not in the files;
//! read such a sample back with [`read_csv_periodic`] and its cell. [`read_csv`] refuses
//! non-zero shifts, since without the cell those bonds would join the wrong images.

use std::io::{BufWriter, Read, Write};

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

fn csv_err(file: &str, line: usize, message: impl Into<String>) -> DomainError {
    DomainError::Csv {
        file: file.to_owned(),
        line,
        message: message.into(),
    }
}

/// A CSV table as read by [`read_table`]: the header's trimmed column names and the rows,
/// each with its 1-based line number in the file.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// The header's column names.
    pub header: Vec<String>,
    /// The header's line number (after any leading comments and blank lines).
    pub header_line: usize,
    /// `(line number, fields)`, one per row, as many fields as the header has columns.
    pub rows: Vec<(usize, Vec<String>)>,
}

impl Table {
    /// The index of column `name`.
    ///
    /// # Errors
    /// [`DomainError::Csv`] naming the header line when the column is missing.
    pub fn column(&self, file: &str, name: &str) -> Result<usize, DomainError> {
        self.header
            .iter()
            .position(|c| c == name)
            .ok_or_else(|| csv_err(file, self.header_line, format!("missing column `{name}`")))
    }
}

/// Reads a user CSV table: the one rule set for every CSV file the workspace reads.
///
/// * a header line, then rows with as many fields as it has columns;
/// * fields separated by `,`, or by `;` when the header has more `;` than `,` (spreadsheets
///   in locales with a decimal comma write those);
/// * fields may be quoted (`"a,b"`, `""` for a quote inside), and are trimmed of spaces;
/// * a UTF-8 byte-order mark at the start is skipped; lines starting with `#` are comments;
///   blank lines are skipped.
///
/// `file` names the table in errors (`"elements"`, `"bonds"`, or the caller's choice); the
/// caller, which knows the path, adds it.
///
/// # Errors
/// [`DomainError::Csv`] with the line number for an empty table, a row whose field count
/// differs from the header's, an unclosed quote or text that is not UTF-8;
/// [`DomainError::Io`] from the reader.
pub fn read_table<R: Read>(mut reader: R, file: &str) -> Result<Table, DomainError> {
    let mut bytes = Vec::new();
    reader.read_to_end(&mut bytes)?;
    let text = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(&bytes);
    let header_text = text
        .split(|&c| c == b'\n')
        .find(|l| !l.starts_with(b"#") && !l.trim_ascii().is_empty())
        .unwrap_or_default();
    let count = |d: u8| header_text.iter().filter(|&&c| c == d).count();
    let delimiter = if count(b';') > count(b',') {
        b';'
    } else {
        b','
    };
    let mut records = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .delimiter(delimiter)
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(text);
    // The csv crate's own line count skips comment lines; users count every line.
    let mut lines = LineCount {
        text,
        byte: 0,
        line: 1,
    };
    let mut header: Option<(usize, Vec<String>)> = None;
    let mut rows = Vec::new();
    let mut record = csv::StringRecord::new();
    loop {
        let more = records.read_record(&mut record).map_err(|e| {
            let line = e.position().map_or(0, |p| lines.at(p.byte()));
            let message = match e.kind() {
                csv::ErrorKind::Utf8 { err, .. } => {
                    format!("field {} is not UTF-8 text", err.field() + 1)
                }
                _ => e.to_string(),
            };
            csv_err(file, line, message)
        })?;
        if !more {
            break;
        }
        // A line of spaces is one empty field once trimmed: blank, like an empty line.
        if record.len() == 1 && record[0].is_empty() {
            continue;
        }
        let line = record.position().map_or(0, |p| lines.at(p.byte()));
        let fields: Vec<String> = record.iter().map(str::to_owned).collect();
        match &header {
            None => header = Some((line, fields)),
            Some((_, cols)) => {
                if fields.len() != cols.len() {
                    return Err(csv_err(
                        file,
                        line,
                        format!(
                            "{} fields, the header has {} columns",
                            fields.len(),
                            cols.len()
                        ),
                    ));
                }
                rows.push((line, fields));
            }
        }
    }
    let Some((header_line, header)) = header else {
        return Err(csv_err(
            file,
            1,
            format!("{file} file is empty: header required"),
        ));
    };
    Ok(Table {
        header,
        header_line,
        rows,
    })
}

/// 1-based line numbers of records, asked for in increasing order.
struct LineCount<'a> {
    text: &'a [u8],
    byte: usize,
    line: usize,
}

impl LineCount<'_> {
    /// The line of the record the csv crate places at `byte`: it places a record where it
    /// started reading, before the comment and blank lines it skipped.
    fn at(&mut self, byte: u64) -> usize {
        let mut byte = (byte as usize).min(self.text.len());
        while let Some(end) = self.text[byte..].iter().position(|&c| c == b'\n') {
            let l = &self.text[byte..byte + end];
            if !(l.starts_with(b"#") || l.trim_ascii().is_empty()) {
                break;
            }
            byte += end + 1;
        }
        if byte < self.byte {
            self.byte = 0;
            self.line = 1;
        }
        self.line += self.text[self.byte..byte]
            .iter()
            .filter(|&&c| c == b'\n')
            .count();
        self.byte = byte;
        self.line
    }
}

fn parse<T: std::str::FromStr>(
    file: &str,
    s: &str,
    line: usize,
    col: &str,
) -> Result<T, DomainError> {
    s.parse()
        .map_err(|_| csv_err(file, line, format!("column `{col}`: cannot parse `{s}`")))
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
            "elements",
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
        .map(|c| t.column("elements", c))
        .collect::<Result<_, _>>()?;
    let n = t.rows.len();
    let mut positions = Vec::with_capacity(n);
    let mut radii = Vec::with_capacity(n);
    let mut phases = Vec::with_capacity(n);
    for (k, (line, f)) in t.rows.iter().enumerate() {
        let id: usize = parse("elements", &f[idx[0]], *line, "id")?;
        if id != k {
            return Err(csv_err(
                "elements",
                *line,
                format!("column `id`: expected {k}, found {id}"),
            ));
        }
        let mut xyz = [0.0; 3];
        for a in 0..3 {
            let v: f64 = parse("elements", &f[idx[1 + a]], *line, ELEMENT_COLUMNS[1 + a])?;
            if !v.is_finite() {
                return Err(csv_err(
                    "elements",
                    *line,
                    format!("column `{}`: not finite", ELEMENT_COLUMNS[1 + a]),
                ));
            }
            xyz[a] = v;
        }
        let r: f64 = parse("elements", &f[idx[4]], *line, "radius_m")?;
        if !(r.is_finite() && r > 0.0) {
            return Err(csv_err(
                "elements",
                *line,
                format!("column `radius_m`: {r} is not > 0"),
            ));
        }
        let ph: u8 = parse("elements", &f[idx[5]], *line, "phase")?;
        positions.push(DVec3::from_array(xyz));
        radii.push(r);
        phases.push(ph);
    }

    let t = read_table(bonds, "bonds")?;
    let ci = t.column("bonds", "i")?;
    let cj = t.column("bonds", "j")?;
    let shift_cols: Option<Vec<usize>> = if t.header.iter().any(|c| c == SHIFT_COLUMNS[0]) {
        Some(
            SHIFT_COLUMNS
                .iter()
                .map(|c| t.column("bonds", c))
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
        let i: u32 = parse("bonds", &f[ci], *line, "i")?;
        let j: u32 = parse("bonds", &f[cj], *line, "j")?;
        for (v, c) in [(i, "i"), (j, "j")] {
            if v as usize >= n {
                return Err(csv_err(
                    "bonds",
                    *line,
                    format!("column `{c}`: element {v} does not exist: the elements CSV has {n}"),
                ));
            }
        }
        if i == j {
            return Err(csv_err(
                "bonds",
                *line,
                format!("columns `i`,`j`: self-bond {i}-{i}"),
            ));
        }
        let vals = extra
            .iter()
            .map(|(k, name)| parse::<f64>("bonds", &f[*k], *line, name))
            .collect::<Result<Vec<_>, _>>()?;
        let mut shift = [0i8; 3];
        if let Some(cols) = &shift_cols {
            for (a, &c) in cols.iter().enumerate() {
                shift[a] = parse("bonds", &f[c], *line, SHIFT_COLUMNS[a])?;
            }
        }
        if !periodic && shift != [0; 3] {
            return Err(csv_err(
                "bonds",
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
                "bonds",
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
