//! Reading a sample state back: the header, then each CSV checked against its checksum,
//! its columns and the header's counts, every value parsed exactly.

use super::*;

/// The lines of a CSV file after its header, checked against the expected columns: `(line
/// number, fields)`.
fn rows<'a>(
    file: &'static str,
    text: &'a str,
    columns: &[&str],
    count: usize,
) -> Result<Vec<(usize, Vec<&'a str>)>, DomainError> {
    let mut lines = text.split_terminator('\n').enumerate();
    let header = lines.next().map(|(_, l)| l).unwrap_or_default();
    if header != columns.join(",") {
        return Err(csv_err(
            file,
            1,
            format!("header `{header}`, expected `{}`", columns.join(",")),
        ));
    }
    let mut out = Vec::with_capacity(count);
    for (k, line) in lines {
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != columns.len() {
            return Err(csv_err(
                file,
                k + 1,
                format!(
                    "{} fields, the header has {} columns",
                    fields.len(),
                    columns.len()
                ),
            ));
        }
        out.push((k + 1, fields));
    }
    if out.len() != count {
        return Err(csv_err(
            file,
            out.len() + 2,
            format!(
                "{} rows, the header file says {count}: the file is truncated or was not \
                 written with this header",
                out.len()
            ),
        ));
    }
    if !text.ends_with('\n') {
        return Err(csv_err(
            file,
            out.len() + 1,
            "the last line has no end: the file is truncated",
        ));
    }
    Ok(out)
}

/// One field of a row, parsed.
fn field<T: std::str::FromStr>(
    file: &str,
    line: usize,
    columns: &[&str],
    fields: &[&str],
    c: usize,
) -> Result<T, DomainError> {
    fields[c].parse().map_err(|_| {
        csv_err(
            file,
            line,
            format!("column `{}`: cannot parse `{}`", columns[c], fields[c]),
        )
    })
}

/// A finite float field.
fn real(
    file: &str,
    line: usize,
    columns: &[&str],
    fields: &[&str],
    c: usize,
) -> Result<f64, DomainError> {
    let v: f64 = field(file, line, columns, fields, c)?;
    if !v.is_finite() {
        return Err(csv_err(
            file,
            line,
            format!("column `{}`: {v} is not finite", columns[c]),
        ));
    }
    Ok(v)
}

fn vec3(
    file: &str,
    line: usize,
    columns: &[&str],
    fields: &[&str],
    c: usize,
) -> Result<DVec3, DomainError> {
    Ok(DVec3::new(
        real(file, line, columns, fields, c)?,
        real(file, line, columns, fields, c + 1)?,
        real(file, line, columns, fields, c + 2)?,
    ))
}

/// The 1-based line of byte `offset` of `text`.
fn line_at(text: &[u8], offset: usize) -> usize {
    text[..offset.min(text.len())]
        .iter()
        .filter(|&&c| c == b'\n')
        .count()
        + 1
}

/// Reads a state written by [`write_state`].
///
/// # Errors
/// [`DomainError::StateVersion`] for a header of another format or version;
/// [`DomainError::Csv`] naming the file (`state`, `elements` or `bonds`) and the line of a
/// malformed, truncated or inconsistent one; [`DomainError::StateChecksum`] for a CSV file
/// that parses but is not the one its header was written with; [`DomainError::Io`] from
/// the readers.
pub fn read_state<R1: Read, R2: Read, R3: Read>(
    mut header: R1,
    mut elements: R2,
    mut bonds: R3,
) -> Result<SampleState, DomainError> {
    let mut h_bytes = Vec::new();
    header.read_to_end(&mut h_bytes)?;
    let json_err = |e: serde_json::Error| csv_err("state", e.line().max(1), e.to_string());
    let v: Version = serde_json::from_slice(&h_bytes).map_err(json_err)?;
    if v.format.as_deref() != Some(STATE_FORMAT) || v.version != Some(STATE_VERSION) {
        return Err(DomainError::StateVersion {
            format: v.format,
            version: v.version,
            supported: STATE_VERSION,
        });
    }
    let h: Header = serde_json::from_slice(&h_bytes).map_err(json_err)?;
    let text = |r: &mut dyn Read, file: &'static str| -> Result<String, DomainError> {
        let mut bytes = Vec::new();
        r.read_to_end(&mut bytes)?;
        String::from_utf8(bytes).map_err(|e| {
            let at = e.utf8_error().valid_up_to();
            let line = line_at(e.as_bytes(), at);
            csv_err(file, line, "not UTF-8 text")
        })
    };
    let (e_text, b_text) = (text(&mut elements, "elements")?, text(&mut bonds, "bonds")?);

    let n = h.elements;
    let mut columns: Vec<&str> = ELEMENT_COLUMNS.to_vec();
    if h.velocities {
        columns.extend(VELOCITY_COLUMNS);
    }
    let rows_e = rows("elements", &e_text, &columns, n)?;
    let file = "elements";
    let mut positions = Vec::with_capacity(n);
    let mut radii = Vec::with_capacity(n);
    let mut phases = Vec::with_capacity(n);
    let mut poses = Vec::with_capacity(n);
    let mut velocities = h.velocities.then(|| Vec::with_capacity(n));
    for (k, (line, f)) in rows_e.iter().enumerate() {
        let line = *line;
        let id: usize = field(file, line, &columns, f, 0)?;
        if id != k {
            return Err(csv_err(
                file,
                line,
                format!("column `id`: expected {k}, found {id}"),
            ));
        }
        positions.push(vec3(file, line, &columns, f, 1)?);
        let r = real(file, line, &columns, f, 4)?;
        if r <= 0.0 {
            return Err(csv_err(
                file,
                line,
                format!("column `radius_m`: {r} is not > 0"),
            ));
        }
        radii.push(r);
        let ph: u8 = field(file, line, &columns, f, 5)?;
        if !h.phases.is_empty() && ph as usize >= h.phases.len() {
            return Err(csv_err(
                file,
                line,
                format!(
                    "column `phase`: phase {ph}, the header has {} phases",
                    h.phases.len()
                ),
            ));
        }
        phases.push(ph);
        let position = vec3(file, line, &columns, f, 6)?;
        let w = real(file, line, &columns, f, 9)?;
        let [x, y, z] = vec3(file, line, &columns, f, 10)?.to_array();
        poses.push(Pose {
            position,
            orientation: DQuat::from_xyzw(x, y, z, w),
        });
        if let Some(v) = velocities.as_mut() {
            v.push([
                vec3(file, line, &columns, f, 13)?,
                vec3(file, line, &columns, f, 16)?,
            ]);
        }
    }

    let m = h.bonds;
    let mut columns: Vec<&str> = bond_columns().to_vec();
    if h.stiffness_factors {
        columns.push(FACTOR_COLUMN);
    }
    let columns = &columns[..];
    let rows_b = rows("bonds", &b_text, columns, m)?;
    let mut factors = Vec::with_capacity(if h.stiffness_factors { m } else { 0 });
    let file = "bonds";
    let mut list = Vec::with_capacity(m);
    let mut references = Vec::with_capacity(m);
    let mut alive = Vec::with_capacity(m);
    let mut broken = Vec::with_capacity(m);
    for (line, f) in &rows_b {
        let line = *line;
        let i: u32 = field(file, line, columns, f, 0)?;
        let j: u32 = field(file, line, columns, f, 1)?;
        if i >= j || j as usize >= n {
            return Err(csv_err(
                file,
                line,
                format!("columns `i`,`j`: {i}-{j} is not a bond i < j of {n} elements"),
            ));
        }
        let mut shift = [0i8; 3];
        for (a, s) in shift.iter_mut().enumerate() {
            *s = field(file, line, columns, f, 2 + a)?;
        }
        list.push(Bond { i, j, shift });
        references.push(BondReference {
            segment_lengths: [
                real(file, line, columns, f, 5)?,
                real(file, line, columns, f, 6)?,
            ],
            direction_body: [
                vec3(file, line, columns, f, 7)?,
                vec3(file, line, columns, f, 10)?,
            ],
            torsion_reference_body: [
                vec3(file, line, columns, f, 13)?,
                vec3(file, line, columns, f, 16)?,
            ],
        });
        let a = match f[19] {
            "1" => true,
            "0" => false,
            other => {
                return Err(csv_err(
                    file,
                    line,
                    format!("column `alive`: `{other}` is neither 1 nor 0"),
                ));
            }
        };
        alive.push(a);
        if h.stiffness_factors {
            let phi = real(file, line, columns, f, 23)?;
            if !(0.0..=1.0).contains(&phi) {
                return Err(csv_err(
                    file,
                    line,
                    format!("column `{FACTOR_COLUMN}`: {phi} is not in [0, 1]"),
                ));
            }
            factors.push(phi);
        }
        let empty = f[20..23].iter().all(|s| s.is_empty());
        broken.push(if empty {
            None
        } else if a {
            return Err(csv_err(
                file,
                line,
                "a live bond (`alive` 1) has a break in `broken_*`",
            ));
        } else {
            Some(BondBreak {
                order: field(file, line, columns, f, 20)?,
                delta_t: real(file, line, columns, f, 21)?,
                step: field(file, line, columns, f, 22)?,
            })
        });
    }
    for (name, bytes, sum) in [
        ("elements", e_text.as_bytes(), &h.elements_fnv1a64),
        ("bonds", b_text.as_bytes(), &h.bonds_fnv1a64),
    ] {
        if fnv1a64(bytes) != *sum {
            return Err(DomainError::StateChecksum { file: name });
        }
    }
    let header_line = |key: &str| {
        let k = format!("\"{key}\"");
        h_bytes
            .windows(k.len())
            .position(|w| w == k.as_bytes())
            .map_or(1, |at| line_at(&h_bytes, at))
    };
    let check3 = |key: &str, v: [f64; 3], positive: bool| -> Result<DVec3, DomainError> {
        if v.iter().all(|x| x.is_finite() && (!positive || *x > 0.0)) {
            Ok(DVec3::from_array(v))
        } else {
            Err(csv_err(
                "state",
                header_line(key),
                format!("`{key}`: {v:?} is not finite (and > 0 where a length)"),
            ))
        }
    };
    let cell_of = |key: &str, v: [f64; 3]| -> Result<PeriodicCell, DomainError> {
        PeriodicCell::new(check3(key, v, true)?)
    };
    let container = match h.container {
        ContainerRecord::Cuboid { min_m, max_m } => Container::Cuboid {
            min: check3("min_m", min_m, false)?,
            max: check3("max_m", max_m, false)?,
        },
        ContainerRecord::Cylinder {
            base_center_m,
            radius_m,
            height_m,
        } => Container::Cylinder {
            base_center: check3("base_center_m", base_center_m, false)?,
            radius: check3("radius_m", [radius_m; 3], true)?.x,
            height: check3("height_m", [height_m; 3], true)?.x,
        },
        ContainerRecord::Periodic { lengths_m } => {
            Container::Periodic(cell_of("lengths_m", lengths_m)?)
        }
    };
    let periodic = matches!(container, Container::Periodic(_));
    if !periodic && let Some(k) = list.iter().position(|b| b.shift != [0; 3]) {
        return Err(csv_err(
            "bonds",
            rows_b[k].0,
            "a bond with an image shift in a sample that is not periodic",
        ));
    }
    let cell_map = match h.cell_map {
        Some(rows) => {
            let r = rows.map(|r| check3("cell_map", r, false));
            let [a, b, c] = r;
            Some(DMat3::from_cols(a?, b?, c?).transpose())
        }
        None => None,
    };
    let mut sample = Sample::new(positions, radii, container);
    sample.phases = phases;
    sample.bonds = list;
    for i in &h.inclusions {
        sample.inclusions.push(Inclusion {
            center: check3("center_m", i.center_m, false)?,
            radius: check3("radius_m", [i.radius_m; 3], true)?.x,
        });
    }
    if !h.delta_t_k.is_finite() {
        return Err(csv_err(
            "state",
            header_line("delta_t_k"),
            "`delta_t_k` is not finite",
        ));
    }
    Ok(SampleState {
        sample,
        references,
        alive,
        broken,
        poses,
        velocities,
        cell_map,
        delta_t: h.delta_t_k,
        reference_temperature_c: h.reference_temperature_c,
        steps: h.steps,
        phases: h.phases,
        interface: h.interface,
        stiffness_factors: h.stiffness_factors.then_some(factors),
    })
}
