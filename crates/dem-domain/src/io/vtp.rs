//! ParaView PolyData (`.vtp`, VTK XML) output, ASCII or raw-appended binary.
//!
//! Elements are points with point data `radius` (m) and `phase`; bonds are two-point lines
//! with cell data `class` (0 matrix, 1 inclusion, 2 interface) plus any per-bond f64 fields
//! the caller passes (e.g. `broken`, `stress`). In ParaView, show the points with a
//! *Point Gaussian* or *Glyph* (sphere, scale by `radius`) representation.

use std::io::{BufWriter, Write};

use crate::error::DomainError;
use crate::sample::Sample;

/// Encoding of the data arrays.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum VtpFormat {
    /// Human-readable numbers (shortest round-trip floats). Default.
    #[default]
    Ascii,
    /// Raw little-endian bytes in an `<AppendedData encoding="raw">` block (UInt64
    /// headers): about 3× smaller and much faster to write and load for large samples.
    RawAppended,
}

enum Data<'a> {
    F64(Vec<f64>),
    F64Ref(&'a [f64]),
    U8(Vec<u8>),
    I64(Vec<i64>),
}

impl Data<'_> {
    fn vtk_type(&self) -> &'static str {
        match self {
            Data::F64(_) | Data::F64Ref(_) => "Float64",
            Data::U8(_) => "UInt8",
            Data::I64(_) => "Int64",
        }
    }

    fn byte_len(&self) -> usize {
        match self {
            Data::F64(v) => 8 * v.len(),
            Data::F64Ref(v) => 8 * v.len(),
            Data::U8(v) => v.len(),
            Data::I64(v) => 8 * v.len(),
        }
    }

    fn write_ascii<W: Write>(&self, w: &mut W, ncomp: usize) -> std::io::Result<()> {
        macro_rules! rows {
            ($v:expr, $fmt:literal) => {
                for row in $v.chunks(ncomp) {
                    for (k, x) in row.iter().enumerate() {
                        if k > 0 {
                            write!(w, " ")?;
                        }
                        write!(w, $fmt, x)?;
                    }
                    writeln!(w)?;
                }
            };
        }
        match self {
            Data::F64(v) => rows!(v, "{:?}"),
            Data::F64Ref(v) => rows!(v, "{:?}"),
            Data::U8(v) => rows!(v, "{}"),
            Data::I64(v) => rows!(v, "{}"),
        }
        Ok(())
    }

    fn write_raw<W: Write>(&self, w: &mut W) -> std::io::Result<()> {
        w.write_all(&(self.byte_len() as u64).to_le_bytes())?;
        match self {
            Data::F64(v) => v.iter().try_for_each(|x| w.write_all(&x.to_le_bytes())),
            Data::F64Ref(v) => v.iter().try_for_each(|x| w.write_all(&x.to_le_bytes())),
            Data::U8(v) => w.write_all(v),
            Data::I64(v) => v.iter().try_for_each(|x| w.write_all(&x.to_le_bytes())),
        }
    }
}

struct Array<'a> {
    name: String,
    ncomp: usize,
    data: Data<'a>,
}

/// Writes `sample` as ASCII VTK XML PolyData; see [`write_vtp_with`].
///
/// # Errors
/// [`DomainError::InvalidCount`] when an extra field does not have one value per bond;
/// [`DomainError::Io`] from the writer.
pub fn write_vtp<W: Write>(
    sample: &Sample,
    extra_bond_fields: &[(&str, &[f64])],
    writer: W,
) -> Result<(), DomainError> {
    write_vtp_with(sample, extra_bond_fields, VtpFormat::Ascii, writer)
}

/// Writes `sample` as VTK XML PolyData in the given encoding: points with `radius` and
/// `phase`, bonds as lines with `class` and one Float64 cell array per
/// `extra_bond_fields` entry (one value per bond).
///
/// # Errors
/// [`DomainError::InvalidCount`] when an extra field does not have one value per bond;
/// [`DomainError::Io`] from the writer.
pub fn write_vtp_with<W: Write>(
    sample: &Sample,
    extra_bond_fields: &[(&str, &[f64])],
    format: VtpFormat,
    writer: W,
) -> Result<(), DomainError> {
    for (_, v) in extra_bond_fields {
        if v.len() != sample.bonds.len() {
            return Err(DomainError::InvalidCount {
                name: "extra_bond_fields",
                value: v.len(),
                reason: "each bond field needs one value per bond",
            });
        }
    }
    let (n, m) = (sample.len(), sample.bonds.len());
    let arr = |name: &str, ncomp, data| Array {
        name: name.to_owned(),
        ncomp,
        data,
    };
    let point_data = vec![
        arr("radius", 1, Data::F64Ref(&sample.radii)),
        arr("phase", 1, Data::U8(sample.phases.clone())),
    ];
    let mut cell_data = vec![arr(
        "class",
        1,
        Data::U8((0..m).map(|b| sample.bond_class(b).code()).collect()),
    )];
    if sample.periodic_cell().is_some() {
        // A bond through a cell face is drawn between the two elements inside the cell,
        // across it: flag those so a viewer can hide them.
        cell_data.push(arr(
            "crosses_cell",
            1,
            Data::U8(
                sample
                    .bonds
                    .iter()
                    .map(|b| u8::from(b.shift != [0; 3]))
                    .collect(),
            ),
        ));
    }
    for (name, v) in extra_bond_fields {
        cell_data.push(arr(&xml_escape(name), 1, Data::F64Ref(v)));
    }
    let points = vec![arr(
        "Points",
        3,
        Data::F64(sample.positions.iter().flat_map(|p| p.to_array()).collect()),
    )];
    let lines = vec![
        arr(
            "connectivity",
            2,
            Data::I64(
                sample
                    .bonds
                    .iter()
                    .flat_map(|b| [b.i as i64, b.j as i64])
                    .collect(),
            ),
        ),
        arr(
            "offsets",
            1,
            Data::I64((1..=m as i64).map(|k| 2 * k).collect()),
        ),
    ];

    let mut w = BufWriter::new(writer);
    let mut offset = 0usize;
    let mut appended: Vec<&Array<'_>> = Vec::new();
    let mut section = |w: &mut BufWriter<W>,
                       open: &str,
                       close: &str,
                       arrays: &'_ [Array<'_>]|
     -> std::io::Result<()> {
        writeln!(w, "      {open}")?;
        for a in arrays {
            let comps = if a.ncomp == 3 {
                r#" NumberOfComponents="3""#
            } else {
                ""
            };
            match format {
                VtpFormat::Ascii => {
                    writeln!(
                        w,
                        r#"        <DataArray type="{}" Name="{}"{comps} format="ascii">"#,
                        a.data.vtk_type(),
                        a.name
                    )?;
                    a.data.write_ascii(w, a.ncomp)?;
                    writeln!(w, "        </DataArray>")?;
                }
                VtpFormat::RawAppended => {
                    writeln!(
                        w,
                        r#"        <DataArray type="{}" Name="{}"{comps} format="appended" offset="{offset}"/>"#,
                        a.data.vtk_type(),
                        a.name
                    )?;
                    offset += 8 + a.data.byte_len();
                }
            }
        }
        writeln!(w, "      {close}")?;
        Ok(())
    };
    writeln!(w, r#"<?xml version="1.0"?>"#)?;
    writeln!(
        w,
        r#"<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64">"#
    )?;
    writeln!(w, "  <PolyData>")?;
    writeln!(
        w,
        r#"    <Piece NumberOfPoints="{n}" NumberOfVerts="0" NumberOfLines="{m}" NumberOfStrips="0" NumberOfPolys="0">"#
    )?;
    section(
        &mut w,
        r#"<PointData Scalars="radius">"#,
        "</PointData>",
        &point_data,
    )?;
    section(
        &mut w,
        r#"<CellData Scalars="class">"#,
        "</CellData>",
        &cell_data,
    )?;
    section(&mut w, "<Points>", "</Points>", &points)?;
    section(&mut w, "<Lines>", "</Lines>", &lines)?;
    writeln!(w, "    </Piece>")?;
    writeln!(w, "  </PolyData>")?;
    if format == VtpFormat::RawAppended {
        appended.extend(point_data.iter());
        appended.extend(cell_data.iter());
        appended.extend(points.iter());
        appended.extend(lines.iter());
        writeln!(w, r#"  <AppendedData encoding="raw">"#)?;
        write!(w, "_")?;
        for a in appended {
            a.data.write_raw(&mut w)?;
        }
        writeln!(w)?;
        writeln!(w, "  </AppendedData>")?;
    }
    writeln!(w, "</VTKFile>")?;
    w.flush()?;
    Ok(())
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}
