//! The [`Sample`] type: element geometry, phases, bonds and the container it was packed in.

use glam::DVec3;

use crate::error::DomainError;
use crate::periodic::{ImageShift, PeriodicCell};

/// A cohesive bond between elements `i` and `j`, always with `i < j`.
///
/// In a periodic sample the bond joins `x_i` to the image `x_j + shift∘L` of `j`
/// ([`Sample::bond_vector`]); the shift is zero otherwise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Bond {
    /// Index of the first element (the smaller one).
    pub i: u32,
    /// Index of the second element (the larger one).
    pub j: u32,
    /// Cell offset of the far end (`j`'s image); `[0, 0, 0]` outside periodic cells.
    pub shift: ImageShift,
}

impl Bond {
    /// A bond between `a` and `b` in canonical order (`i < j`), without image shift.
    pub fn new(a: u32, b: u32) -> Self {
        Self::with_shift(a, b, [0; 3])
    }

    /// A bond from `a` to the image of `b` shifted by `shift` cells, in canonical order:
    /// when `a > b` the ends swap and the shift changes sign, so the bond is the same.
    pub fn with_shift(a: u32, b: u32, shift: ImageShift) -> Self {
        if a < b {
            Self { i: a, j: b, shift }
        } else {
            Self {
                i: b,
                j: a,
                shift: shift.map(|s| s.saturating_neg()),
            }
        }
    }
}

/// The bounding shape a sample was packed in (SI, m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Container {
    /// An axis-aligned box.
    Cuboid {
        /// Lower corner, m.
        min: DVec3,
        /// Upper corner, m.
        max: DVec3,
    },
    /// A cylinder with its axis along z.
    Cylinder {
        /// Centre of the bottom disc, m.
        base_center: DVec3,
        /// Radius, m.
        radius: f64,
        /// Height along +z, m.
        height: f64,
    },
    /// A periodic cell `[0, L)`: no walls, bonds cross the faces with an image shift.
    Periodic(PeriodicCell),
}

impl Container {
    /// Volume of the container, m³.
    pub fn volume(&self) -> f64 {
        match *self {
            Container::Cuboid { min, max } => {
                let e = max - min;
                e.x * e.y * e.z
            }
            Container::Cylinder { radius, height, .. } => {
                std::f64::consts::PI * radius * radius * height
            }
            Container::Periodic(cell) => cell.volume(),
        }
    }

    /// The periodic cell, if the container is one.
    pub fn periodic_cell(&self) -> Option<&PeriodicCell> {
        match self {
            Container::Periodic(cell) => Some(cell),
            _ => None,
        }
    }

    /// Axis-aligned bounding box of the container, `(min, max)`.
    pub fn aabb(&self) -> (DVec3, DVec3) {
        match *self {
            Container::Cuboid { min, max } => (min, max),
            Container::Cylinder {
                base_center,
                radius,
                height,
            } => (
                base_center - DVec3::new(radius, radius, 0.0),
                base_center + DVec3::new(radius, radius, height),
            ),
            Container::Periodic(cell) => (DVec3::ZERO, cell.lengths()),
        }
    }

    /// Distance from `p` to the nearest container wall (positive inside, negative outside);
    /// infinite in a periodic cell, which has no walls.
    pub fn wall_distance(&self, p: DVec3) -> f64 {
        match *self {
            Container::Cuboid { min, max } => {
                let a = p - min;
                let b = max - p;
                a.min(b).min_element()
            }
            Container::Cylinder {
                base_center,
                radius,
                height,
            } => {
                let d = p - base_center;
                let rho = (d.x * d.x + d.y * d.y).sqrt();
                (radius - rho).min(d.z).min(height - d.z)
            }
            Container::Periodic(_) => f64::INFINITY,
        }
    }

    /// Scales the container about the origin by `s`.
    pub(crate) fn scaled(&self, s: f64) -> Container {
        match *self {
            Container::Cuboid { min, max } => Container::Cuboid {
                min: min * s,
                max: max * s,
            },
            Container::Cylinder {
                base_center,
                radius,
                height,
            } => Container::Cylinder {
                base_center: base_center * s,
                radius: radius * s,
                height: height * s,
            },
            Container::Periodic(cell) => Container::Periodic(cell.scaled(s)),
        }
    }

    /// Smallest extent of the container (edge or diameter), m.
    pub fn min_extent(&self) -> f64 {
        match *self {
            Container::Cuboid { min, max } => (max - min).min_element(),
            Container::Cylinder { radius, height, .. } => (2.0 * radius).min(height),
            Container::Periodic(cell) => cell.min_length(),
        }
    }
}

/// A spherical inclusion (phase 1) of the composite, SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inclusion {
    /// Centre, m.
    pub center: DVec3,
    /// Radius, m.
    pub radius: f64,
}

/// Class of a bond from the phases of its two ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BondClass {
    /// Both ends in the matrix (phase 0).
    Matrix,
    /// Both ends in the same non-matrix phase (and, where the inclusions are known, in the
    /// same inclusion).
    Inclusion,
    /// Ends in different phases, or in two different inclusions ([`Sample::is_bridge`]).
    Interface,
}

impl BondClass {
    /// Numeric code used in output files: 0 matrix, 1 inclusion, 2 interface.
    pub fn code(self) -> u8 {
        match self {
            BondClass::Matrix => 0,
            BondClass::Inclusion => 1,
            BondClass::Interface => 2,
        }
    }
}

/// A face of the container, for boundary-condition element sets.
///
/// Cuboid faces are `XMin..ZMax`; cylinder faces are `Bottom`, `Top`, `Lateral`. The names
/// are total over both shapes: on a cuboid `Bottom`/`Top` mean `ZMin`/`ZMax` and `Lateral`
/// is the union of the four side faces; on a cylinder `ZMin`/`ZMax` mean `Bottom`/`Top` and
/// `XMin..YMax` are the tangent planes of its bounding box.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Face {
    /// Plane `x = min.x`.
    XMin,
    /// Plane `x = max.x`.
    XMax,
    /// Plane `y = min.y`.
    YMin,
    /// Plane `y = max.y`.
    YMax,
    /// Plane `z = min.z`.
    ZMin,
    /// Plane `z = max.z`.
    ZMax,
    /// Cylinder bottom disc (`z = base`).
    Bottom,
    /// Cylinder top disc (`z = base + height`).
    Top,
    /// Cylinder lateral surface.
    Lateral,
}

/// Names accepted by [`Sample::named_set`].
pub const SET_NAMES: [&str; 10] = [
    "x_min", "x_max", "y_min", "y_max", "z_min", "z_max", "bottom", "top", "lateral", "all",
];

/// A bonded DEM sample: spherical elements, their phases, cohesive bonds and the container.
///
/// Invariants kept by every function of this crate: `positions`, `radii` and `phases` have
/// the same length; `bonds` are `i < j`, sorted and unique; every `bond_fields` column has
/// one value per bond. In a periodic sample ([`Container::Periodic`]) the centres lie in
/// the cell `[0, L)` and a bond's [`shift`](Bond::shift) says which image of `j` it reaches;
/// elsewhere every shift is zero.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Element centres, m.
    pub positions: Vec<DVec3>,
    /// Element radii, m.
    pub radii: Vec<f64>,
    /// Phase id per element: 0 = matrix, 1 = inclusion (more phases allowed).
    pub phases: Vec<u8>,
    /// Bonds, `i < j`, sorted, unique.
    pub bonds: Vec<Bond>,
    /// Optional named per-bond f64 columns (e.g. `young_modulus_pa`), one value per bond,
    /// carried through sample files untouched.
    pub bond_fields: Vec<(String, Vec<f64>)>,
    /// The shape the sample was packed in.
    pub container: Container,
    /// The inclusions placed in the sample (empty for a single-phase sample).
    pub inclusions: Vec<Inclusion>,
}

impl Sample {
    /// A sample without bonds nor inclusions, all elements in phase 0.
    pub fn new(positions: Vec<DVec3>, radii: Vec<f64>, container: Container) -> Self {
        let n = positions.len();
        Self {
            positions,
            radii,
            phases: vec![0; n],
            bonds: Vec::new(),
            bond_fields: Vec::new(),
            container,
            inclusions: Vec::new(),
        }
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// `true` when the sample has no element.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Mean coordination number `cn = 2 · bonds / elements` over the whole sample.
    ///
    /// This is a calibration-protocol choice: every element counts, including the looser
    /// layer along the walls, so the value is what the bonding step targets and what a
    /// calibration table indexed by cn refers to. A bulk-only cn would be higher by a few
    /// tenths. Returns 0 for an empty sample.
    pub fn coordination_number(&self) -> f64 {
        if self.is_empty() {
            0.0
        } else {
            2.0 * self.bonds.len() as f64 / self.len() as f64
        }
    }

    /// Number of bonds of every element.
    pub fn degrees(&self) -> Vec<u32> {
        let mut d = vec![0u32; self.len()];
        for b in &self.bonds {
            d[b.i as usize] += 1;
            d[b.j as usize] += 1;
        }
        d
    }

    /// Histogram of element coordination: entry `k` counts the elements with `k` bonds.
    pub fn coordination_histogram(&self) -> Vec<usize> {
        histogram(&self.degrees())
    }

    /// Class of bond `b` from the phases of its two ends.
    ///
    /// # Panics
    /// If `b` is not a valid bond index.
    pub fn bond_class(&self, b: usize) -> BondClass {
        let bond = self.bonds[b];
        let (pi, pj) = (self.phases[bond.i as usize], self.phases[bond.j as usize]);
        if pi != pj || self.is_bridge(b) {
            BondClass::Interface
        } else if pi == 0 {
            BondClass::Matrix
        } else {
            BondClass::Inclusion
        }
    }

    /// Σ element volumes of `phase` / Σ all element volumes (0 for an empty sample).
    pub fn phase_volume_fraction(&self, phase: u8) -> f64 {
        let (mut num, mut den) = (0.0, 0.0);
        for (r, &p) in self.radii.iter().zip(&self.phases) {
            let v = r * r * r;
            den += v;
            if p == phase {
                num += v;
            }
        }
        if den > 0.0 { num / den } else { 0.0 }
    }

    /// Σ element volumes / container volume.
    pub fn packing_fraction(&self) -> f64 {
        let v: f64 =
            self.radii.iter().map(|r| r * r * r).sum::<f64>() * 4.0 / 3.0 * std::f64::consts::PI;
        v / self.container.volume()
    }

    /// Mean element radius, m (0 for an empty sample).
    pub fn mean_radius(&self) -> f64 {
        if self.is_empty() {
            0.0
        } else {
            self.radii.iter().sum::<f64>() / self.len() as f64
        }
    }

    /// Elements whose centre lies within one mean diameter of `face` (distance from the
    /// centre to the face plane, or to the lateral surface, ≤ 2 · mean radius), sorted.
    ///
    /// See [`Face`] for how the names map onto each container shape. A periodic cell has no
    /// faces: its "faces" are the cell planes, and the sets the elements next to them.
    pub fn face_set(&self, face: Face) -> Vec<u32> {
        self.face_layer(face, 2.0 * self.mean_radius())
    }

    /// Elements whose centre lies within `thickness` (m) of `face`, sorted: [`Sample::face_set`]
    /// with a layer of another thickness (a protocol that holds thicker or thinner ends).
    pub fn face_layer(&self, face: Face, thickness: f64) -> Vec<u32> {
        let band = thickness;
        let (lo, hi) = self.container.aabb();
        let cyl = match self.container {
            Container::Cylinder {
                base_center,
                radius,
                ..
            } => Some((base_center, radius)),
            Container::Cuboid { .. } | Container::Periodic(_) => None,
        };
        let test = |p: DVec3| -> bool {
            match face {
                Face::XMin => p.x - lo.x <= band,
                Face::XMax => hi.x - p.x <= band,
                Face::YMin => p.y - lo.y <= band,
                Face::YMax => hi.y - p.y <= band,
                Face::ZMin | Face::Bottom => p.z - lo.z <= band,
                Face::ZMax | Face::Top => hi.z - p.z <= band,
                Face::Lateral => match cyl {
                    Some((c, r)) => {
                        let d = p - c;
                        r - (d.x * d.x + d.y * d.y).sqrt() <= band
                    }
                    None => {
                        p.x - lo.x <= band
                            || hi.x - p.x <= band
                            || p.y - lo.y <= band
                            || hi.y - p.y <= band
                    }
                },
            }
        };
        (0..self.len() as u32)
            .filter(|&i| test(self.positions[i as usize]))
            .collect()
    }

    /// Element set by name: one of [`SET_NAMES`] (`"x_min"`, ..., `"lateral"`, `"all"`).
    pub fn named_set(&self, name: &str) -> Result<Vec<u32>, DomainError> {
        let face = match name {
            "x_min" => Face::XMin,
            "x_max" => Face::XMax,
            "y_min" => Face::YMin,
            "y_max" => Face::YMax,
            "z_min" => Face::ZMin,
            "z_max" => Face::ZMax,
            "bottom" => Face::Bottom,
            "top" => Face::Top,
            "lateral" => Face::Lateral,
            "all" => return Ok((0..self.len() as u32).collect()),
            _ => {
                return Err(DomainError::UnknownSet {
                    name: name.to_owned(),
                    valid: SET_NAMES.join(", "),
                });
            }
        };
        Ok(self.face_set(face))
    }

    /// Axis-aligned bounding box of the spheres (not of the centres), `(min, max)`.
    /// Both are zero for an empty sample.
    pub fn bounding_box(&self) -> (DVec3, DVec3) {
        if self.is_empty() {
            return (DVec3::ZERO, DVec3::ZERO);
        }
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = DVec3::splat(f64::NEG_INFINITY);
        for (p, &r) in self.positions.iter().zip(&self.radii) {
            lo = lo.min(*p - DVec3::splat(r));
            hi = hi.max(*p + DVec3::splat(r));
        }
        (lo, hi)
    }

    /// Fabric tensor of the bond directions, `F = mean(n ⊗ n)` with `n` the unit vector
    /// from `i` to `j`. Trace 1; an isotropic bond network gives `I/3`. Zero without bonds.
    pub fn fabric_tensor(&self) -> [[f64; 3]; 3] {
        let mut f = [[0.0; 3]; 3];
        let mut count = 0usize;
        for b in 0..self.bonds.len() {
            let d = self.bond_vector(b);
            let len = d.length();
            if len <= 0.0 {
                continue;
            }
            let n = (d / len).to_array();
            for a in 0..3 {
                for c in 0..3 {
                    f[a][c] += n[a] * n[c];
                }
            }
            count += 1;
        }
        if count > 0 {
            for row in &mut f {
                for v in row {
                    *v /= count as f64;
                }
            }
        }
        f
    }

    /// Largest entry of `|F − I/3|` for the [`fabric tensor`](Self::fabric_tensor):
    /// 0 for an isotropic bond network.
    pub fn fabric_deviator_max(&self) -> f64 {
        let f = self.fabric_tensor();
        let mut m: f64 = 0.0;
        for a in 0..3 {
            for c in 0..3 {
                let iso = if a == c { 1.0 / 3.0 } else { 0.0 };
                m = m.max((f[a][c] - iso).abs());
            }
        }
        m
    }

    /// Normalised length `d_ij / (R_i + R_j)` of bond `b`.
    pub fn bond_normalised_length(&self, b: usize) -> f64 {
        let bond = self.bonds[b];
        let (i, j) = (bond.i as usize, bond.j as usize);
        self.bond_vector(b).length() / (self.radii[i] + self.radii[j])
    }

    /// The periodic cell, if the sample is periodic.
    pub fn periodic_cell(&self) -> Option<&PeriodicCell> {
        self.container.periodic_cell()
    }

    /// Vector from element `i` to element `j` of bond `b`: `x_j + shift∘L − x_i` in a
    /// periodic cell, `x_j − x_i` otherwise.
    ///
    /// # Panics
    /// If `b` is not a valid bond index.
    pub fn bond_vector(&self, b: usize) -> DVec3 {
        let bond = self.bonds[b];
        let d = self.positions[bond.j as usize] - self.positions[bond.i as usize];
        match self.periodic_cell() {
            Some(cell) => d + cell.offset(bond.shift),
            None => d,
        }
    }

    /// The inclusion holding element `e`'s centre (minimum image in a periodic cell): the
    /// nearest relative to its radius, `None` when there is none or `e` lies outside it.
    ///
    /// # Panics
    /// If `e` is not a valid element index.
    pub fn inclusion_of(&self, e: usize) -> Option<usize> {
        let p = self.positions[e];
        let reach = |inc: &Inclusion| {
            let d = p - inc.center;
            let d = match self.periodic_cell() {
                Some(cell) => cell.minimum_image(d),
                None => d,
            };
            d.length() / inc.radius
        };
        self.inclusions
            .iter()
            .enumerate()
            .map(|(k, inc)| (k, reach(inc)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .filter(|(_, r)| *r <= 1.0)
            .map(|(k, _)| k)
    }

    /// Whether bond `b` joins two different inclusions. Two spheres placed side by side end
    /// up a few micrometres apart, closer than one element, so their surface elements bond:
    /// a cohesive bridge the material does not have (separate alumina spheres in glass touch
    /// through a matrix film, they are not sintered together). A bridge is an interface, and
    /// the mechanical model gives it the matrix material (dem-solve's `bond_materials`).
    /// Without it the bridges tie the inclusions into one rigid skeleton (all 15 inclusions
    /// of a 15 % sample, through 42 bridges), whose shrinking glass pockets put the interface
    /// in radial tension at 45 %.
    ///
    /// # Panics
    /// If `b` is not a valid bond index.
    pub fn is_bridge(&self, b: usize) -> bool {
        let bond = self.bonds[b];
        let (i, j) = (bond.i as usize, bond.j as usize);
        if self.phases[i] == 0 || self.phases[i] != self.phases[j] || self.inclusions.len() < 2 {
            return false;
        }
        match (self.inclusion_of(i), self.inclusion_of(j)) {
            (Some(a), Some(b)) => a != b,
            _ => false,
        }
    }

    /// Vector from element `i` to element `j`: the minimum image in a periodic cell.
    ///
    /// # Panics
    /// If `i` or `j` is not a valid element index.
    pub fn separation(&self, i: usize, j: usize) -> DVec3 {
        let d = self.positions[j] - self.positions[i];
        match self.periodic_cell() {
            Some(cell) => cell.minimum_image(d),
            None => d,
        }
    }

    /// Largest pair overlap relative to the smaller radius, by brute force over all pairs
    /// (O(N²); meant for tests and small samples; minimum images in a periodic cell).
    /// Positive means overlap.
    pub fn max_overlap_brute_force(&self) -> f64 {
        let mut worst = f64::NEG_INFINITY;
        for i in 0..self.len() {
            for j in i + 1..self.len() {
                let d = self.separation(i, j).length();
                let ov = (self.radii[i] + self.radii[j] - d) / self.radii[i].min(self.radii[j]);
                worst = worst.max(ov);
            }
        }
        worst
    }
}

/// Entry `k` counts the values equal to `k`.
pub(crate) fn histogram(deg: &[u32]) -> Vec<usize> {
    let max = deg.iter().copied().max().unwrap_or(0) as usize;
    let mut h = vec![0usize; if deg.is_empty() { 0 } else { max + 1 }];
    for &d in deg {
        h[d as usize] += 1;
    }
    h
}
