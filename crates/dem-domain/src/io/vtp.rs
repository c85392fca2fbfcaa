//! ParaView PolyData (`.vtp`, VTK XML, ASCII) output.

use std::io::{BufWriter, Write};

use crate::error::DomainError;
use crate::sample::Sample;

/// Writes `sample` as VTK XML PolyData (ASCII): elements as points with point data
/// `radius` (m) and `phase`, bonds as two-point lines with cell data `class` (0 matrix,
/// 1 inclusion, 2 interface) and one Float64 array per `extra_bond_fields` entry (e.g.
/// `("broken", &flags)`), each with one value per bond. In ParaView, show the points with
/// a *Point Gaussian* or *Glyph* (sphere, scale by `radius`) representation.
///
/// # Errors
/// [`DomainError::InvalidCount`] when an extra field does not have one value per bond;
/// [`DomainError::Io`] from the writer.
pub fn write_vtp<W: Write>(
    sample: &Sample,
    extra_bond_fields: &[(&str, &[f64])],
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
    let mut w = BufWriter::new(writer);
    let (n, m) = (sample.len(), sample.bonds.len());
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
    writeln!(w, r#"      <PointData Scalars="radius">"#)?;
    writeln!(
        w,
        r#"        <DataArray type="Float64" Name="radius" format="ascii">"#
    )?;
    for r in &sample.radii {
        writeln!(w, "{r:?}")?;
    }
    writeln!(w, "        </DataArray>")?;
    writeln!(
        w,
        r#"        <DataArray type="UInt8" Name="phase" format="ascii">"#
    )?;
    for p in &sample.phases {
        writeln!(w, "{p}")?;
    }
    writeln!(w, "        </DataArray>")?;
    writeln!(w, "      </PointData>")?;
    writeln!(w, r#"      <CellData Scalars="class">"#)?;
    writeln!(
        w,
        r#"        <DataArray type="UInt8" Name="class" format="ascii">"#
    )?;
    for b in 0..m {
        writeln!(w, "{}", sample.bond_class(b).code())?;
    }
    writeln!(w, "        </DataArray>")?;
    for (name, v) in extra_bond_fields {
        writeln!(
            w,
            r#"        <DataArray type="Float64" Name="{}" format="ascii">"#,
            xml_escape(name)
        )?;
        for x in *v {
            writeln!(w, "{x:?}")?;
        }
        writeln!(w, "        </DataArray>")?;
    }
    writeln!(w, "      </CellData>")?;
    writeln!(w, "      <Points>")?;
    writeln!(
        w,
        r#"        <DataArray type="Float64" Name="Points" NumberOfComponents="3" format="ascii">"#
    )?;
    for p in &sample.positions {
        writeln!(w, "{:?} {:?} {:?}", p.x, p.y, p.z)?;
    }
    writeln!(w, "        </DataArray>")?;
    writeln!(w, "      </Points>")?;
    writeln!(w, "      <Lines>")?;
    writeln!(
        w,
        r#"        <DataArray type="Int64" Name="connectivity" format="ascii">"#
    )?;
    for b in &sample.bonds {
        writeln!(w, "{} {}", b.i, b.j)?;
    }
    writeln!(w, "        </DataArray>")?;
    writeln!(
        w,
        r#"        <DataArray type="Int64" Name="offsets" format="ascii">"#
    )?;
    for k in 0..m {
        writeln!(w, "{}", 2 * (k + 1))?;
    }
    writeln!(w, "        </DataArray>")?;
    writeln!(w, "      </Lines>")?;
    writeln!(w, "    </Piece>")?;
    writeln!(w, "  </PolyData>")?;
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
