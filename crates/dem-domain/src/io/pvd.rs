//! ParaView collection files (`.pvd`): a time series of `.vtp` files, each with its time
//! value and part number, opened in ParaView as one source with a time slider.

use std::io::{BufWriter, Write};

use crate::error::{DomainError, invalid};
use crate::io::vtk::xml_escape;

/// One file of a collection.
#[derive(Debug, Clone, PartialEq)]
pub struct PvdEntry {
    /// The time value ParaView shows (a time in s, a temperature in °C, an event count:
    /// whatever the series runs over); finite.
    pub time: f64,
    /// Several files at one time value are parts of one multiblock (e.g. 0 the spheres,
    /// 1 the bonds, 2 the broken bonds, 3 the cell box).
    pub part: u32,
    /// Path of the `.vtp` file, relative to the `.pvd` file (forward slashes).
    pub file: String,
}

/// Writes a `.pvd` collection of `entries`, in the order given.
///
/// # Errors
/// [`DomainError::InvalidParameter`] for a non-finite time; [`DomainError::Io`] from the
/// writer.
pub fn write_pvd<W: Write>(entries: &[PvdEntry], writer: W) -> Result<(), DomainError> {
    if let Some(e) = entries.iter().find(|e| !e.time.is_finite()) {
        return Err(invalid("pvd time", e.time, "must be finite"));
    }
    let mut w = BufWriter::new(writer);
    writeln!(w, r#"<?xml version="1.0"?>"#)?;
    writeln!(
        w,
        r#"<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">"#
    )?;
    writeln!(w, "  <Collection>")?;
    for e in entries {
        writeln!(
            w,
            r#"    <DataSet timestep="{:?}" group="" part="{}" file="{}"/>"#,
            e.time,
            e.part,
            xml_escape(&e.file)
        )?;
    }
    writeln!(w, "  </Collection>")?;
    writeln!(w, "</VTKFile>")?;
    w.flush()?;
    Ok(())
}
