//! The VTK XML PolyData encoding shared by every `.vtp` writer of this crate: one piece of
//! points, optional vertex cells and two-point lines, point and cell arrays, ASCII or
//! raw-appended binary.

use std::io::{BufWriter, Write};

use crate::error::DomainError;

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

/// Small integers (phase, class, flags) are Int32, not UInt8: OVITO's VTP reader takes
/// Int32, Int64, Float32 and Float64 arrays only.
pub(crate) enum Data {
    F64(Vec<f64>),
    I32(Vec<i32>),
    I64(Vec<i64>),
}

impl Data {
    fn vtk_type(&self) -> &'static str {
        match self {
            Data::F64(_) => "Float64",
            Data::I32(_) => "Int32",
            Data::I64(_) => "Int64",
        }
    }

    fn byte_len(&self) -> usize {
        match self {
            Data::F64(v) => 8 * v.len(),
            Data::I32(v) => 4 * v.len(),
            Data::I64(v) => 8 * v.len(),
        }
    }

    fn write_ascii<W: Write>(&self, w: &mut W, ncomp: usize) -> std::io::Result<()> {
        macro_rules! rows {
            ($v:expr, $fmt:literal) => {
                for row in $v.chunks(ncomp.max(1)) {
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
            Data::I32(v) => rows!(v, "{}"),
            Data::I64(v) => rows!(v, "{}"),
        }
        Ok(())
    }

    fn write_raw<W: Write>(&self, w: &mut W) -> std::io::Result<()> {
        w.write_all(&(self.byte_len() as u64).to_le_bytes())?;
        match self {
            Data::F64(v) => v.iter().try_for_each(|x| w.write_all(&x.to_le_bytes())),
            Data::I32(v) => v.iter().try_for_each(|x| w.write_all(&x.to_le_bytes())),
            Data::I64(v) => v.iter().try_for_each(|x| w.write_all(&x.to_le_bytes())),
        }
    }
}

pub(crate) struct Array {
    pub(crate) name: String,
    pub(crate) ncomp: usize,
    pub(crate) data: Data,
}

impl Array {
    pub(crate) fn new(name: &str, ncomp: usize, data: Data) -> Self {
        Self {
            name: xml_escape(name),
            ncomp,
            data,
        }
    }
}

/// One PolyData piece: `points` (x, y, z per point), `verts` vertex cells (one point each),
/// two-point `lines`, and arrays over the points and over the cells (verts then lines, as
/// VTK orders cells: a cell array has `verts.len() + lines.len()` tuples).
pub(crate) struct Piece {
    pub(crate) points: Vec<f64>,
    pub(crate) verts: Vec<i64>,
    pub(crate) lines: Vec<[i64; 2]>,
    pub(crate) point_data: Vec<Array>,
    pub(crate) cell_data: Vec<Array>,
    /// The array ParaView colours by when the file is opened.
    pub(crate) point_scalars: Option<&'static str>,
    pub(crate) cell_scalars: Option<&'static str>,
}

pub(crate) fn write_piece<W: Write>(
    piece: Piece,
    format: VtpFormat,
    writer: W,
) -> Result<(), DomainError> {
    let n = piece.points.len() / 3;
    let (nv, nl) = (piece.verts.len(), piece.lines.len());
    let points = vec![Array::new("Points", 3, Data::F64(piece.points))];
    let verts = vec![
        Array::new("connectivity", 1, Data::I64(piece.verts)),
        Array::new("offsets", 1, Data::I64((1..=nv as i64).collect())),
    ];
    let lines = vec![
        Array::new(
            "connectivity",
            2,
            Data::I64(piece.lines.iter().flatten().copied().collect()),
        ),
        Array::new(
            "offsets",
            1,
            Data::I64((1..=nl as i64).map(|k| 2 * k).collect()),
        ),
    ];
    let mut w = BufWriter::new(writer);
    let mut offset = 0usize;
    let mut section = |w: &mut BufWriter<W>,
                       open: &str,
                       close: &str,
                       arrays: &[Array]|
     -> std::io::Result<()> {
        writeln!(w, "      {open}")?;
        for a in arrays {
            let comps = if a.ncomp > 1 && open != "<Lines>" {
                format!(r#" NumberOfComponents="{}""#, a.ncomp)
            } else {
                String::new()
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
    let scalars = |s: Option<&str>| s.map(|s| format!(r#" Scalars="{s}""#)).unwrap_or_default();
    writeln!(w, r#"<?xml version="1.0"?>"#)?;
    writeln!(
        w,
        r#"<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64">"#
    )?;
    writeln!(w, "  <PolyData>")?;
    writeln!(
        w,
        r#"    <Piece NumberOfPoints="{n}" NumberOfVerts="{nv}" NumberOfLines="{nl}" NumberOfStrips="0" NumberOfPolys="0">"#
    )?;
    section(
        &mut w,
        &format!("<PointData{}>", scalars(piece.point_scalars)),
        "</PointData>",
        &piece.point_data,
    )?;
    section(
        &mut w,
        &format!("<CellData{}>", scalars(piece.cell_scalars)),
        "</CellData>",
        &piece.cell_data,
    )?;
    section(&mut w, "<Points>", "</Points>", &points)?;
    section(&mut w, "<Verts>", "</Verts>", &verts)?;
    section(&mut w, "<Lines>", "</Lines>", &lines)?;
    writeln!(w, "    </Piece>")?;
    writeln!(w, "  </PolyData>")?;
    if format == VtpFormat::RawAppended {
        writeln!(w, r#"  <AppendedData encoding="raw">"#)?;
        write!(w, "_")?;
        for a in piece
            .point_data
            .iter()
            .chain(&piece.cell_data)
            .chain(&points)
            .chain(&verts)
            .chain(&lines)
        {
            a.data.write_raw(&mut w)?;
        }
        writeln!(w)?;
        writeln!(w, "  </AppendedData>")?;
    }
    writeln!(w, "</VTKFile>")?;
    w.flush()?;
    Ok(())
}

pub(crate) fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}
