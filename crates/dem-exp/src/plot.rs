//! Figures as PNG and SVG, with a bundled font so text renders on machines without fonts.
//!
//! One chart shape serves every figure: an x–y chart of named series, each drawn as a line,
//! as markers, or as markers with vertical error bars. A figure with nothing to show for a
//! series (no experimental data given) says so in its caption instead of inventing points.

use std::path::Path;
use std::sync::Once;

use plotters::prelude::*;

use crate::ExpError;

static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// The figures' scale, as f64 bits: 1 draws 900 × 640 px.
static SCALE: std::sync::atomic::AtomicU64 =
    std::sync::atomic::AtomicU64::new(0x3FF0_0000_0000_0000);

/// The base size of a figure, px, at scale 1.
pub const BASE_SIZE: (u32, u32) = (900, 640);

/// Draws every later figure `scale` times larger (size, text, lines and markers alike): the
/// PNG's resolution; `dem --figure-scale`. 1 by default (900 × 640 px); values outside
/// [0.5, 8] are clamped.
pub fn set_scale(scale: f64) {
    let s = if scale.is_finite() {
        scale.clamp(0.5, 8.0)
    } else {
        1.0
    };
    SCALE.store(s.to_bits(), std::sync::atomic::Ordering::Relaxed);
}

fn scale() -> f64 {
    f64::from_bits(SCALE.load(std::sync::atomic::Ordering::Relaxed))
}

/// `v` px at the current scale.
fn px(v: f64) -> u32 {
    (v * scale()).round().max(1.0) as u32
}
static REGISTER: Once = Once::new();

fn register_font() {
    REGISTER.call_once(|| {
        // The bundled font is valid TrueType; failure here would be a packaging error.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mark {
    /// A polyline through the points.
    Line,
    /// Dashed polyline.
    Dashed,
    /// Circles at the points.
    Points,
    /// Circles with ± error bars (the third value of each point).
    ErrorBars,
    /// Open rings with ± error bars, larger than [`Mark::ErrorBars`]' circles: a second
    /// set of measured points that may fall on the first (Fig. 7 without cracks at f = 0).
    OpenErrorBars,
}

/// One named series: (x, y, error) points.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend text.
    pub name: String,
    /// Points; the error is used by [`Mark::ErrorBars`] only.
    pub points: Vec<(f64, f64, f64)>,
    /// Drawing style.
    pub mark: Mark,
    /// Series with the same group share a colour (a fit and its data); `None`: its own.
    pub group: Option<usize>,
}

impl Series {
    /// A series from (x, y) pairs.
    pub fn new(
        name: impl Into<String>,
        mark: Mark,
        xy: impl IntoIterator<Item = (f64, f64)>,
    ) -> Self {
        Self {
            name: name.into(),
            points: xy.into_iter().map(|(x, y)| (x, y, 0.0)).collect(),
            mark,
            group: None,
        }
    }

    /// The same series in colour group `g`.
    pub fn in_group(self, g: usize) -> Self {
        Self {
            group: Some(g),
            ..self
        }
    }
}

/// A chart.
#[derive(Clone, Debug)]
pub struct Chart {
    /// Title.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// The series.
    pub series: Vec<Series>,
    /// A note printed under the title (e.g. "no experimental data given").
    pub note: Option<String>,
}

const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

impl Chart {
    /// Writes `<stem>.png` and `<stem>.svg`.
    pub fn save(&self, stem: &Path) -> Result<(), ExpError> {
        register_font();
        if let Some(dir) = stem.parent() {
            std::fs::create_dir_all(dir).map_err(|e| ExpError::io(dir, e))?;
        }
        let png = stem.with_extension("png");
        let svg = stem.with_extension("svg");
        let fail = |p: &Path, e: String| ExpError::Plot {
            path: p.to_path_buf(),
            source: e.into(),
        };
        {
            let root = BitMapBackend::new(&png, (px(BASE_SIZE.0 as f64), px(BASE_SIZE.1 as f64)))
                .into_drawing_area();
            self.draw(&root).map_err(|e| fail(&png, e))?;
            root.present().map_err(|e| fail(&png, e.to_string()))?;
        }
        {
            let root = SVGBackend::new(&svg, (px(BASE_SIZE.0 as f64), px(BASE_SIZE.1 as f64)))
                .into_drawing_area();
            self.draw(&root).map_err(|e| fail(&svg, e))?;
            root.present().map_err(|e| fail(&svg, e.to_string()))?;
        }
        Ok(())
    }

    fn bounds(&self) -> ((f64, f64), (f64, f64)) {
        let mut xr = (f64::INFINITY, f64::NEG_INFINITY);
        let mut yr = (f64::INFINITY, f64::NEG_INFINITY);
        for s in &self.series {
            for &(x, y, e) in &s.points {
                if !(x.is_finite() && y.is_finite()) {
                    continue;
                }
                let e = if matches!(s.mark, Mark::ErrorBars | Mark::OpenErrorBars) {
                    e.abs()
                } else {
                    0.0
                };
                xr = (xr.0.min(x), xr.1.max(x));
                yr = (yr.0.min(y - e), yr.1.max(y + e));
            }
        }
        if !xr.0.is_finite() {
            return ((0.0, 1.0), (0.0, 1.0));
        }
        let pad = |(a, b): (f64, f64)| {
            let d = if b > a {
                0.06 * (b - a)
            } else {
                0.5 * a.abs().max(1e-12)
            };
            (a - d, b + d)
        };
        (pad(xr), pad(yr))
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<(), String> {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(err)?;
        let ((x0, x1), (y0, y1)) = self.bounds();
        let caption = match &self.note {
            Some(n) => format!("{} — {n}", self.title),
            None => self.title.clone(),
        };
        let mut chart = ChartBuilder::on(root)
            .caption(caption, ("sans-serif", px(22.0)))
            .margin(px(16.0))
            .x_label_area_size(px(48.0))
            .y_label_area_size(px(72.0))
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        let (dx, dy) = ((x1 - x0) / 10.0, (y1 - y0) / 10.0);
        let x_tick = move |v: &f64| tick(*v, dx);
        let y_tick = move |v: &f64| tick(*v, dy);
        chart
            .configure_mesh()
            .x_label_formatter(&x_tick)
            .y_label_formatter(&y_tick)
            .x_desc(self.x_label.as_str())
            .y_desc(self.y_label.as_str())
            .label_style(("sans-serif", px(15.0)))
            .axis_desc_style(("sans-serif", px(17.0)))
            .draw()
            .map_err(err)?;
        for (k, s) in self.series.iter().enumerate() {
            let color = PALETTE[s.group.unwrap_or(k) % PALETTE.len()];
            let pts: Vec<(f64, f64)> = s
                .points
                .iter()
                .map(|p| (p.0, p.1))
                .filter(|p| p.0.is_finite() && p.1.is_finite())
                .collect();
            // Error bars go under their markers.
            let bar_width = match s.mark {
                Mark::OpenErrorBars => Some(12.0),
                Mark::ErrorBars => Some(8.0),
                _ => None,
            };
            if let Some(width) = bar_width {
                chart
                    .draw_series(
                        s.points
                            .iter()
                            .filter(|p| p.0.is_finite() && p.1.is_finite())
                            .map(|&(x, y, e)| {
                                ErrorBar::new_vertical(
                                    x,
                                    y - e,
                                    y,
                                    y + e,
                                    color.filled(),
                                    px(width),
                                )
                            }),
                    )
                    .map_err(err)?;
            }
            let anno = match s.mark {
                Mark::Line => chart
                    .draw_series(LineSeries::new(pts, color.stroke_width(px(2.0))))
                    .map_err(err)?,
                Mark::Dashed => chart
                    .draw_series(DashedLineSeries::new(
                        pts,
                        px(8.0),
                        px(5.0),
                        color.stroke_width(px(2.0)),
                    ))
                    .map_err(err)?,
                Mark::Points | Mark::ErrorBars => chart
                    .draw_series(
                        pts.into_iter()
                            .map(|p| Circle::new(p, px(4.0) as i32, color.filled())),
                    )
                    .map_err(err)?,
                Mark::OpenErrorBars => chart
                    .draw_series(
                        pts.into_iter()
                            .map(|p| Circle::new(p, px(7.0) as i32, color.stroke_width(px(2.0)))),
                    )
                    .map_err(err)?,
            };
            // The legend draws each mark as the plot does: a fit's line, a dashed bound's
            // dashes, the data's markers.
            let mark = s.mark;
            anno.label(s.name.as_str()).legend(move |(x, y)| {
                // Relative to the legend entry's anchor; one element type for every mark:
                // three dashes (one solid line, or none) and a marker (or none).
                let stroke = color.stroke_width(px(3.0));
                let dash = |a: f64, b: f64, on: bool| {
                    let points = if on {
                        vec![(px(a) as i32, 0), (px(b) as i32, 0)]
                    } else {
                        vec![]
                    };
                    PathElement::new(points, stroke)
                };
                let (lines, marker) = match mark {
                    Mark::Line => (
                        [(0.0, 18.0, true), (0.0, 0.0, false), (0.0, 0.0, false)],
                        None,
                    ),
                    Mark::Dashed => (
                        [(0.0, 5.0, true), (8.0, 13.0, true), (16.0, 21.0, true)],
                        None,
                    ),
                    Mark::Points | Mark::ErrorBars => {
                        ([(0.0, 0.0, false); 3], Some((4.0, color.filled())))
                    }
                    Mark::OpenErrorBars => (
                        [(0.0, 0.0, false); 3],
                        Some((6.0, color.stroke_width(px(2.0)))),
                    ),
                };
                let (r, style) = marker.unwrap_or((0.0, TRANSPARENT.into()));
                let [a, b, c] = lines.map(|(a, b, on)| dash(a, b, on));
                EmptyElement::at((x, y))
                    + a
                    + b
                    + c
                    + Circle::new(
                        (px(9.0) as i32, 0),
                        if r > 0.0 { px(r) as i32 } else { 0 },
                        style,
                    )
            });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", px(15.0)))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(err)?;
        Ok(())
    }
}

/// A tick label with as many decimals as the tick spacing `step` needs, and never `-0`.
fn tick(v: f64, step: f64) -> String {
    let decimals = if step > 0.0 && step.is_finite() {
        (-step.log10().floor()).clamp(0.0, 12.0) as usize
    } else {
        3
    };
    let s = format!("{v:.decimals$}");
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_string()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::tick;

    #[test]
    fn ticks_have_the_decimals_of_their_spacing_and_no_negative_zero() {
        assert_eq!(tick(-0.0, 0.1), "0.0");
        assert_eq!(tick(-1e-17, 0.05), "0.00");
        assert_eq!(tick(0.25, 0.05), "0.25");
        assert_eq!(tick(-0.5, 0.1), "-0.5");
        assert_eq!(tick(120.0, 20.0), "120");
    }
}
