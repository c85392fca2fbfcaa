//! The tensile test of an experiment file (`[test]`): how the specimen is loaded and
//! measured, checked and turned into the solver's test, and described as a calibration law
//! records its protocol.

use serde::{Deserialize, Serialize};

use crate::config::{SampleConfig, Shape, Source};
use crate::{Allowed, ExpError, Problem};

/// A coordinate axis (`[test] load_axis`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Axis {
    /// x.
    X,
    /// y.
    Y,
    /// z.
    Z,
}

impl Axis {
    /// 0, 1 or 2.
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }
}

/// How a specimen is loaded (`[test] protocol`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Protocol {
    /// End faces pulled, lateral motion free (as in André et al. 2012).
    #[default]
    AxialEnds,
    /// End faces pulled and held laterally.
    ClampedEnds,
    /// The homogenised stiffness of a periodic cell (calibration and validation only).
    Periodic,
}

/// The tensile test protocol and solver settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TestConfig {
    /// How the specimen is loaded.
    #[serde(default)]
    pub protocol: Protocol,
    /// The axis the specimen is pulled along: `"x"`, `"y"` or `"z"`. Default: a cylinder's
    /// axis, z; x for a cube.
    #[serde(default)]
    pub load_axis: Option<Axis>,
    /// Thickness of the held end layers (and of the lateral face sets), mm: the elements
    /// whose centre lies within it of a face. Default: two mean element radii.
    #[serde(default)]
    pub end_layer_mm: Option<f64>,
    /// Where E's axial strain is measured: `[a, b]`, two slices at the fractions a < b of
    /// the length (an extensometer, clear of the ends); default: the applied strain.
    #[serde(default)]
    pub strain_gauge: Option<[f64; 2]>,
    /// Applied axial strain.
    #[serde(default = "default_strain")]
    pub strain: f64,
    /// Relative residual of the linear solve.
    #[serde(default = "default_tolerance")]
    pub cg_tolerance: f64,
}

fn default_strain() -> f64 {
    1e-4
}
fn default_tolerance() -> f64 {
    1e-8
}

impl Default for TestConfig {
    fn default() -> Self {
        toml::from_str("").expect("every test key has a default")
    }
}

impl TestConfig {
    /// The load axis on a sample of `shape`: the key's, or the default (a cylinder's axis z,
    /// x otherwise).
    pub fn axis(&self, shape: Shape) -> Axis {
        self.load_axis.unwrap_or(match shape {
            Shape::Cylinder => Axis::Z,
            Shape::Cube | Shape::Periodic => Axis::X,
        })
    }

    /// Checks ranges and builds the solver's test of a sample of `shape`.
    pub fn resolve(
        &self,
        source: &Source,
        prefix: &str,
        shape: Shape,
    ) -> Result<dem_solve::TensileTest, ExpError> {
        let key = |k: &str| format!("{prefix}.{k}");
        let axis = self.axis(shape);
        // A cylinder pulled across its diameter has no constant section, and its ends are
        // two lines on the curved face: not a tensile test.
        if shape == Shape::Cylinder && axis != Axis::Z {
            return Err(source.invalid(&key("load_axis"), Problem::CylinderAcrossItsAxis));
        }
        let section = match shape {
            Shape::Cylinder => dem_solve::CrossSection::Disc,
            Shape::Cube | Shape::Periodic => dem_solve::CrossSection::Rectangle,
        };
        let protocol = match self.protocol {
            Protocol::AxialEnds => dem_solve::TensileProtocol::AxialEnds,
            Protocol::ClampedEnds => dem_solve::TensileProtocol::ClampedEnds,
            Protocol::Periodic => {
                return Err(source.invalid(&key("protocol"), Problem::PeriodicProtocolHere));
            }
        };
        if let Some(t) = self.end_layer_mm {
            source.check(
                &key("end_layer_mm"),
                "end layer thickness",
                t,
                " mm",
                Allowed::Positive,
                None,
            )?;
        }
        if let Some([a, b]) = self.strain_gauge {
            let why = Some("a fraction of the length, the end after the start");
            let gauge = key("strain_gauge");
            source.check(&gauge, "gauge start", a, "", Allowed::Closed(0.0, 1.0), why)?;
            source.check(&gauge, "gauge end", b, "", Allowed::OpenClosed(a, 1.0), why)?;
        }
        Ok(dem_solve::TensileTest {
            axis: axis.index(),
            section,
            end_layer: self.end_layer_mm.map(|t| t * 1e-3),
            strain_region: self.strain_gauge.map(|[a, b]| (a, b)),
            strain: self.strain,
            protocol,
            lateral_region: match protocol {
                dem_solve::TensileProtocol::AxialEnds => (0.0, 1.0),
                dem_solve::TensileProtocol::ClampedEnds => (0.25, 0.75),
            },
            cg: self.solver_settings(source, prefix)?,
            ..Default::default()
        })
    }

    /// Checks `strain` and `cg_tolerance` (whatever the protocol) and gives the CG settings.
    fn solver_settings(
        &self,
        source: &Source,
        prefix: &str,
    ) -> Result<dem_solve::CgParams, ExpError> {
        let key = |k: &str| format!("{prefix}.{k}");
        source.check(
            &key("strain"),
            "strain",
            self.strain,
            "",
            Allowed::NonZeroBelow(0.01),
            Some("a linear test"),
        )?;
        source.check(
            &key("cg_tolerance"),
            "tolerance",
            self.cg_tolerance,
            "",
            Allowed::Open(0.0, 1e-2),
            None,
        )?;
        Ok(dem_solve::CgParams {
            tolerance: self.cg_tolerance,
            ..Default::default()
        })
    }

    /// The specimen of a calibration or validation: a box tensile test, or a periodic cell
    /// (which needs `[sample] shape = "periodic"`, and only it).
    pub fn resolve_specimen(
        &self,
        source: &Source,
        prefix: &str,
        sample: &SampleConfig,
    ) -> Result<crate::specimen::Specimen, ExpError> {
        let periodic_shape = sample.shape == Shape::Periodic;
        if self.protocol == Protocol::Periodic {
            if !periodic_shape {
                return Err(source.invalid(
                    &format!("{prefix}.protocol"),
                    Problem::PeriodicProtocolNeedsCell {
                        shape: sample.shape,
                    },
                ));
            }
            return Ok(crate::specimen::Specimen::Periodic(
                dem_solve::periodic::PeriodicTest {
                    cg: self.solver_settings(source, prefix)?,
                    ..Default::default()
                },
            ));
        }
        if periodic_shape {
            return Err(source.invalid(
                "sample.shape",
                Problem::CellHasNoFaces {
                    table: prefix.to_string(),
                },
            ));
        }
        Ok(crate::specimen::Specimen::Box(self.resolve(
            source,
            prefix,
            sample.shape,
        )?))
    }

    /// The protocol on a sample of `shape` as a calibration law records it. A cube pulled
    /// along x keeps the words laws have always recorded; any other axis or section is
    /// added, so that a law is never applied under a protocol it was not made with.
    pub fn describe(&self, shape: Shape) -> String {
        let ends = match self.protocol {
            Protocol::Periodic => return "periodic cell; E and nu from the isotropic projection of the homogenised 6x6 stiffness (six unit macro strains); no faces".into(),
            Protocol::ClampedEnds => "clamped-ends; E from end reaction over bounding-box area and mean end-face strain; nu from lateral faces, middle half",
            Protocol::AxialEnds => "axial-ends; E from end reaction over bounding-box area and mean end-face strain; nu from lateral faces, whole length",
        };
        let mut text = match (shape, self.axis(shape)) {
            (Shape::Cylinder, _) => {
                format!("{ends}; cylinder pulled along its axis z, disc section")
            }
            (_, Axis::X) => ends.into(),
            (_, axis) => format!("{ends}; pulled along {}", ["x", "y", "z"][axis.index()]),
        };
        if let Some(t) = self.end_layer_mm {
            text.push_str(&format!("; end layers {t} mm"));
        }
        if let Some([a, b]) = self.strain_gauge {
            text.push_str(&format!(
                "; E from the strain between {a} and {b} of the length"
            ));
        }
        text
    }
}
