//! The paper's figures (Figs 2-14) and the baseline comparison, drawn with plotters into SVG
//! and PNG from [`Trace`]s.
//!
//! Text is laid out with the DejaVu Sans font embedded in the binary (`assets/fonts/`,
//! Bitstream Vera licence) and registered through ab_glyph: with system fonts plotters needs
//! fontconfig, and bitmap text without a font feature panics. Long logs are decimated to at most
//! [`MAX_POINTS`] samples per line, invisible at print size, so a figure renders in milliseconds.

use crate::report::trace::{decimate, Trace};
use crate::report::{ReportError, Study, TraceProblem};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Once;

/// DejaVu Sans, embedded so figures render identically without system fonts.
static FONT: &[u8] = include_bytes!("../../../../assets/fonts/DejaVuSans.ttf");
/// The family name figures ask for; registered once per process.
const FAMILY: &str = "sans-serif";
/// Most samples drawn per line.
pub const MAX_POINTS: usize = 1500;

static REGISTER: Once = Once::new();

/// Registers the embedded font with plotters (idempotent, thread-safe).
fn register_font() {
    REGISTER.call_once(|| {
        // The bytes are a valid TrueType file checked in with the sources; a failure here is a
        // build defect, which the figure tests catch.
        let _ = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT);
    });
}

/// Why plotters could not draw or write a figure. plotters' error type is generic over the
/// drawing backend (an I/O error for SVG, an image error for PNG), so what is kept is its
/// message, which is what the report prints.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PlotError {
    /// Drawing onto the backend failed.
    #[error("{0}")]
    Draw(String),
    /// Writing the drawn figure to its file failed.
    #[error("{0}")]
    Present(String),
}

type Plot = Result<(), PlotError>;

fn pe<E: std::fmt::Display>(e: E) -> PlotError {
    PlotError::Draw(e.to_string())
}

/// A figure that can be drawn onto any plotters backend.
trait Figure {
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Plot;
}

/// Draws `fig` into `dir/stem.svg` and `dir/stem.png`, returning both paths.
fn save<F: Figure>(fig: &F, dir: &Path, stem: &str) -> Result<Vec<PathBuf>, ReportError> {
    register_font();
    let svg = dir.join(format!("{stem}.svg"));
    let png = dir.join(format!("{stem}.png"));
    let fail = |path: &Path, source: PlotError| ReportError::Figure {
        path: path.to_owned(),
        source,
    };
    {
        let root = SVGBackend::new(&svg, fig.size()).into_drawing_area();
        fig.draw(&root).map_err(|r| fail(&svg, r))?;
        root.present()
            .map_err(|e| fail(&svg, PlotError::Present(e.to_string())))?;
    }
    {
        let root = BitMapBackend::new(&png, fig.size()).into_drawing_area();
        fig.draw(&root).map_err(|r| fail(&png, r))?;
        root.present()
            .map_err(|e| fail(&png, PlotError::Present(e.to_string())))?;
    }
    Ok(vec![svg, png])
}

/// Line colours for runs beside the main one (Tableau 10).
const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// How a run is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Emphasis {
    /// Solid, dark, on top (the paper's original run).
    Main,
    /// Faded colour (the paper's additional runs).
    Faded,
    /// Solid colour (comparisons where no run is the main one).
    Normal,
}

/// One run in a figure.
#[derive(Clone, Copy, Debug)]
pub struct Run<'a> {
    /// Its data.
    pub trace: &'a Trace,
    /// How it is drawn.
    pub emphasis: Emphasis,
}

impl<'a> Run<'a> {
    /// The main run of a figure.
    pub fn main(trace: &'a Trace) -> Self {
        Self {
            trace,
            emphasis: Emphasis::Main,
        }
    }
    /// An additional, faded run.
    pub fn faded(trace: &'a Trace) -> Self {
        Self {
            trace,
            emphasis: Emphasis::Faded,
        }
    }
    /// A run of equal standing.
    pub fn normal(trace: &'a Trace) -> Self {
        Self {
            trace,
            emphasis: Emphasis::Normal,
        }
    }
}

fn style_of(emphasis: Emphasis, index: usize) -> ShapeStyle {
    let c = PALETTE[index % PALETTE.len()];
    match emphasis {
        Emphasis::Main => BLACK.stroke_width(2),
        Emphasis::Faded => c.mix(0.45).stroke_width(1),
        Emphasis::Normal => c.stroke_width(2),
    }
}

/// A quantity drawn in one panel of a time-series figure.
#[derive(Clone, Copy)]
pub struct Channel {
    /// Axis label, with unit.
    pub label: &'static str,
    /// Value at sample `k`.
    pub value: fn(&Trace, usize) -> f64,
    /// A reference drawn dashed for the first run (e.g. ψ_d), if any.
    pub reference: Option<fn(&Trace, usize) -> f64>,
}

const fn ch(label: &'static str, value: fn(&Trace, usize) -> f64) -> Channel {
    Channel {
        label,
        value,
        reference: None,
    }
}

/// Position errors `e_x, e_y, e_z` (Figs 3, 8, 11).
pub const POSITION_ERRORS: [Channel; 3] = [
    ch("e_x (m)", |t, k| t.error(k)[0]),
    ch("e_y (m)", |t, k| t.error(k)[1]),
    ch("e_z (m)", |t, k| t.error(k)[2]),
];
/// Velocity errors (Fig. 4).
pub const VELOCITY_ERRORS: [Channel; 3] = [
    ch("e_vx (m/s)", |t, k| t.error(k)[6]),
    ch("e_vy (m/s)", |t, k| t.error(k)[7]),
    ch("e_vz (m/s)", |t, k| t.error(k)[8]),
];
/// Attitude ψ, θ, φ in degrees with the desired attitude dashed (Fig. 5).
pub const ATTITUDE: [Channel; 3] = [
    Channel {
        label: "ψ (deg)",
        value: |t, k| t.x[k][3].to_degrees(),
        reference: Some(|t, k| t.x_d[k][3].to_degrees()),
    },
    Channel {
        label: "θ (deg)",
        value: |t, k| t.x[k][4].to_degrees(),
        reference: Some(|t, k| t.x_d[k][4].to_degrees()),
    },
    Channel {
        label: "φ (deg)",
        value: |t, k| t.x[k][5].to_degrees(),
        reference: Some(|t, k| t.x_d[k][5].to_degrees()),
    },
];
/// Operator deviations `u_o = u − u_d` (Figs 6, 9, 12).
pub const OPERATOR: [Channel; 4] = [
    ch("u_o,T (N)", |t, k| t.u_o[k][0]),
    ch("u_o,τφ (N m)", |t, k| t.u_o[k][1]),
    ch("u_o,τθ (N m)", |t, k| t.u_o[k][2]),
    ch("u_o,τψ (N m)", |t, k| t.u_o[k][3]),
];
/// Adversary inputs applied to the plant (Figs 7, 10, 13).
pub const ADVERSARY: [Channel; 4] = [
    ch("u_a,1", |t, k| t.u_a[k][0]),
    ch("u_a,2", |t, k| t.u_a[k][1]),
    ch("u_a,3", |t, k| t.u_a[k][2]),
    ch("u_a,4", |t, k| t.u_a[k][3]),
];
/// Position-error norm and tilt (baseline comparison).
pub const ERROR_AND_TILT: [Channel; 2] = [
    ch("|e_ξ| (m)", |t, k| t.position_error_norm(k)),
    ch("tilt (deg)", |t, k| t.tilt(k).to_degrees()),
];

/// Stacked time-series panels, one per channel, every run in every panel.
struct TimePanels<'a> {
    title: String,
    channels: &'a [Channel],
    runs: &'a [Run<'a>],
    /// Horizontal level lines drawn in every panel (label, value).
    levels: Vec<(String, f64)>,
}

/// Finite (min, max) of `values`, widened so that the axis is never empty.
fn padded_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    let pad = if span > 1e-12 {
        0.05 * span
    } else {
        lo.abs().max(1e-3) * 0.1
    };
    (lo - pad, hi + pad)
}

fn time_range(runs: &[Run<'_>]) -> (f64, f64) {
    let lo = runs
        .iter()
        .filter_map(|r| r.trace.t.first())
        .fold(f64::INFINITY, |a, &b| a.min(b));
    let hi = runs
        .iter()
        .filter_map(|r| r.trace.t.last())
        .fold(f64::NEG_INFINITY, |a, &b| a.max(b));
    if lo.is_finite() && hi > lo {
        (lo, hi)
    } else {
        (0.0, 1.0)
    }
}

impl Figure for TimePanels<'_> {
    fn size(&self) -> (u32, u32) {
        (1000, 130 + 190 * self.channels.len() as u32)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Plot {
        root.fill(&WHITE).map_err(pe)?;
        let root = root.titled(&self.title, (FAMILY, 24)).map_err(pe)?;
        let panels = root.split_evenly((self.channels.len(), 1));
        let (t0, t1) = time_range(self.runs);
        let last = self.channels.len() - 1;
        for (p, (area, chan)) in panels.iter().zip(self.channels).enumerate() {
            let idx: Vec<Vec<usize>> = self
                .runs
                .iter()
                .map(|r| decimate(r.trace.len(), MAX_POINTS))
                .collect();
            let values = self.runs.iter().zip(&idx).flat_map(|(r, ix)| {
                let tr = r.trace;
                ix.iter().map(move |&k| (chan.value)(tr, k))
            });
            let refs = chan.reference.into_iter().flat_map(|f| {
                self.runs
                    .first()
                    .into_iter()
                    .zip(idx.first())
                    .flat_map(move |(r, ix)| ix.iter().map(move |&k| f(r.trace, k)))
            });
            let levels = self.levels.iter().map(|l| l.1);
            let (y0, y1) = padded_range(values.chain(refs).chain(levels));
            let mut chart = ChartBuilder::on(area)
                .margin(8)
                .margin_right(30)
                .x_label_area_size(if p == last { 40 } else { 20 })
                .y_label_area_size(80)
                .build_cartesian_2d(t0..t1, y0..y1)
                .map_err(pe)?;
            chart
                .configure_mesh()
                .y_desc(chan.label)
                .x_desc(if p == last { "t (s)" } else { "" })
                .label_style((FAMILY, 14))
                .axis_desc_style((FAMILY, 16))
                .light_line_style(WHITE.mix(0.0))
                .draw()
                .map_err(pe)?;
            for (level, (name, v)) in self.levels.iter().enumerate() {
                let style = PALETTE[(level + 3) % PALETTE.len()].stroke_width(2);
                chart
                    .draw_series(DashedLineSeries::new([(t0, *v), (t1, *v)], 8, 5, style))
                    .map_err(pe)?
                    .label(name.clone())
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], style));
            }
            if let (Some(f), Some(r), Some(ix)) = (chan.reference, self.runs.first(), idx.first()) {
                let pts: Vec<(f64, f64)> =
                    ix.iter().map(|&k| (r.trace.t[k], f(r.trace, k))).collect();
                let style = RGBColor(200, 30, 30).stroke_width(1);
                chart
                    .draw_series(DashedLineSeries::new(pts, 6, 4, style))
                    .map_err(pe)?
                    .label("desired")
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], style));
            }
            // Faded runs first, the main run on top.
            let mut order: Vec<usize> = (0..self.runs.len()).collect();
            order.sort_by_key(|&i| self.runs[i].emphasis == Emphasis::Main);
            for i in order {
                let run = &self.runs[i];
                let style = style_of(run.emphasis, i);
                let pts: Vec<(f64, f64)> = idx[i]
                    .iter()
                    .map(|&k| (run.trace.t[k], (chan.value)(run.trace, k)))
                    .filter(|(_, v)| v.is_finite())
                    .collect();
                let series = chart.draw_series(LineSeries::new(pts, style)).map_err(pe)?;
                if p == 0 {
                    series
                        .label(run.trace.label.clone())
                        .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], style));
                }
            }
            if p == 0 || !self.levels.is_empty() || chan.reference.is_some() {
                chart
                    .configure_series_labels()
                    .position(SeriesLabelPosition::UpperRight)
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK.mix(0.3))
                    .label_font((FAMILY, 13))
                    .draw()
                    .map_err(pe)?;
            }
        }
        Ok(())
    }
}

/// Writes a stacked time-series figure `dir/stem.{svg,png}`.
pub fn time_panels(
    dir: &Path,
    stem: &str,
    title: &str,
    channels: &[Channel],
    runs: &[Run<'_>],
) -> Result<Vec<PathBuf>, ReportError> {
    check_runs(runs)?;
    save(
        &TimePanels {
            title: title.into(),
            channels,
            runs,
            levels: Vec::new(),
        },
        dir,
        stem,
    )
}

fn check_runs(runs: &[Run<'_>]) -> Result<(), ReportError> {
    if runs.is_empty() {
        return Err(ReportError::Trace {
            run: String::new(),
            source: TraceProblem::NoRuns,
        });
    }
    for r in runs {
        r.trace.validate()?;
        if r.trace.is_empty() {
            return Err(ReportError::Trace {
                run: r.trace.name.clone(),
                source: TraceProblem::NoSamples,
            });
        }
    }
    Ok(())
}

/// Fig. 2: the 3D trajectory (height = −z, NED) with the desired circle, and its projections
/// on the (x, y), (x, z) and (y, z) planes.
struct Trajectory<'a> {
    title: String,
    runs: &'a [Run<'a>],
}

impl Figure for Trajectory<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, 1000)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Plot {
        root.fill(&WHITE).map_err(pe)?;
        let root = root.titled(&self.title, (FAMILY, 24)).map_err(pe)?;
        let areas = root.split_evenly((2, 2));
        let idx: Vec<Vec<usize>> = self
            .runs
            .iter()
            .map(|r| decimate(r.trace.len(), MAX_POINTS))
            .collect();
        // Coordinates: (x, y, h) with h = −z the height above the start.
        let actual = |i: usize| -> Vec<[f64; 3]> {
            let tr = self.runs[i].trace;
            idx[i]
                .iter()
                .map(|&k| [tr.x[k][0], tr.x[k][1], -tr.x[k][2]])
                .collect()
        };
        let desired: Vec<[f64; 3]> = {
            let tr = self.runs[0].trace;
            idx[0]
                .iter()
                .map(|&k| [tr.x_d[k][0], tr.x_d[k][1], -tr.x_d[k][2]])
                .collect()
        };
        let all: Vec<Vec<[f64; 3]>> = (0..self.runs.len()).map(actual).collect();
        let axis = |a: usize| padded_range(all.iter().flatten().chain(&desired).map(|p| p[a]));
        let (rx, ry, rh) = (axis(0), axis(1), axis(2));
        let red = RGBColor(220, 30, 30).stroke_width(2);

        // 3D view.
        {
            let mut chart = ChartBuilder::on(&areas[0])
                .margin(10)
                .caption("3D (height = −z)", (FAMILY, 16))
                .build_cartesian_3d(rx.0..rx.1, rh.0..rh.1, ry.0..ry.1)
                .map_err(pe)?;
            chart.with_projection(|mut p| {
                p.pitch = 0.45;
                p.yaw = 0.6;
                p.scale = 0.85;
                p.into_matrix()
            });
            chart
                .configure_axes()
                .label_style((FAMILY, 11))
                .light_grid_style(BLACK.mix(0.08))
                .max_light_lines(3)
                .draw()
                .map_err(pe)?;
            chart
                .draw_series(LineSeries::new(
                    desired.iter().map(|p| (p[0], p[2], p[1])),
                    red,
                ))
                .map_err(pe)?
                .label("desired")
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], red));
            for (i, pts) in all.iter().enumerate() {
                let style = style_of(self.runs[i].emphasis, i);
                chart
                    .draw_series(LineSeries::new(
                        pts.iter().map(|p| (p[0], p[2], p[1])),
                        style,
                    ))
                    .map_err(pe)?
                    .label(self.runs[i].trace.label.clone())
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], style));
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperLeft)
                .background_style(WHITE.mix(0.8))
                .label_font((FAMILY, 13))
                .draw()
                .map_err(pe)?;
        }
        // Projections.
        type Plane<'s> = (usize, usize, &'s str, &'s str, (f64, f64), (f64, f64));
        let planes: [Plane<'_>; 3] = [
            (0, 1, "x (m)", "y (m)", rx, ry),
            (0, 2, "x (m)", "height −z (m)", rx, rh),
            (1, 2, "y (m)", "height −z (m)", ry, rh),
        ];
        for (area, (a, b, la, lb, ra, rb)) in areas[1..].iter().zip(planes) {
            let mut chart = ChartBuilder::on(area)
                .margin(10)
                .margin_right(25)
                .x_label_area_size(40)
                .y_label_area_size(60)
                .build_cartesian_2d(ra.0..ra.1, rb.0..rb.1)
                .map_err(pe)?;
            chart
                .configure_mesh()
                .x_desc(la)
                .y_desc(lb)
                .label_style((FAMILY, 13))
                .axis_desc_style((FAMILY, 15))
                .light_line_style(WHITE.mix(0.0))
                .draw()
                .map_err(pe)?;
            chart
                .draw_series(LineSeries::new(desired.iter().map(|p| (p[a], p[b])), red))
                .map_err(pe)?;
            for (i, pts) in all.iter().enumerate() {
                let style = style_of(self.runs[i].emphasis, i);
                chart
                    .draw_series(LineSeries::new(pts.iter().map(|p| (p[a], p[b])), style))
                    .map_err(pe)?;
            }
        }
        Ok(())
    }
}

/// Writes Fig. 2 (`dir/stem.{svg,png}`): the first run's desired path in red, each run's path.
pub fn trajectory(
    dir: &Path,
    stem: &str,
    title: &str,
    runs: &[Run<'_>],
) -> Result<Vec<PathBuf>, ReportError> {
    check_runs(runs)?;
    save(
        &Trajectory {
            title: title.into(),
            runs,
        },
        dir,
        stem,
    )
}

/// Fig. 14: running attenuation ratio `∫ Q + R_s / ∫ |u_a|²` (eq. 62) on a log axis, with the
/// γ² level (the bound of eq. 62) and the γ level (the paper's Fig. 14 reads "below 4").
struct Attenuation<'a> {
    title: String,
    runs: &'a [Run<'a>],
    gamma: f64,
}

impl Figure for Attenuation<'_> {
    fn size(&self) -> (u32, u32) {
        (1000, 520)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Plot {
        root.fill(&WHITE).map_err(pe)?;
        let root = root.titled(&self.title, (FAMILY, 22)).map_err(pe)?;
        let series: Vec<Vec<(f64, f64)>> = self
            .runs
            .iter()
            .map(|r| {
                decimate(r.trace.len(), MAX_POINTS)
                    .into_iter()
                    .filter_map(|k| r.trace.running_attenuation(k).map(|v| (r.trace.t[k], v)))
                    .filter(|(_, v)| v.is_finite() && *v > 0.0)
                    .collect()
            })
            .collect();
        let g2 = self.gamma * self.gamma;
        let vals = series.iter().flatten().map(|p| p.1).chain([g2, self.gamma]);
        let (lo, hi) = vals.fold((f64::INFINITY, 0.0_f64), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
        let (lo, hi) = (lo / 2.0, hi * 2.0);
        let (t0, t1) = time_range(self.runs);
        let mut chart = ChartBuilder::on(&root)
            .margin(10)
            .margin_right(30)
            .x_label_area_size(40)
            .y_label_area_size(80)
            .build_cartesian_2d(t0..t1, (lo..hi).log_scale())
            .map_err(pe)?;
        chart
            .configure_mesh()
            .x_desc("t (s)")
            .y_desc("∫(Q + R_s) / ∫|u_a|²")
            .label_style((FAMILY, 14))
            .axis_desc_style((FAMILY, 16))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(pe)?;
        for (i, (label, v)) in [
            (format!("γ² = {g2}"), g2),
            (format!("γ = {}", self.gamma), self.gamma),
        ]
        .into_iter()
        .enumerate()
        {
            let style = PALETTE[3 + i].stroke_width(2);
            chart
                .draw_series(DashedLineSeries::new([(t0, v), (t1, v)], 8, 5, style))
                .map_err(pe)?
                .label(label)
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], style));
        }
        for (i, pts) in series.into_iter().enumerate() {
            let style = style_of(self.runs[i].emphasis, i);
            chart
                .draw_series(LineSeries::new(pts, style))
                .map_err(pe)?
                .label(self.runs[i].trace.label.clone())
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], style));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK.mix(0.3))
            .label_font((FAMILY, 13))
            .draw()
            .map_err(pe)?;
        Ok(())
    }
}

/// Writes Fig. 14 (`dir/stem.{svg,png}`) for the attenuation test run(s) at level `gamma`.
pub fn attenuation(
    dir: &Path,
    stem: &str,
    title: &str,
    runs: &[Run<'_>],
    gamma: f64,
) -> Result<Vec<PathBuf>, ReportError> {
    check_runs(runs)?;
    save(
        &Attenuation {
            title: title.into(),
            runs,
            gamma,
        },
        dir,
        stem,
    )
}

/// The runs behind the paper's figures; absent studies skip their figures.
#[derive(Clone, Debug, Default)]
pub struct PaperFigures<'a> {
    /// The main mission (Figs 2-7).
    pub main: Option<&'a Trace>,
    /// The noise runs beside the main one (Figs 8-10).
    pub noise: Vec<&'a Trace>,
    /// The buffer-study runs (Figs 11-13); the first is drawn solid.
    pub buffer: Vec<&'a Trace>,
    /// The attenuation test run(s) (Fig. 14).
    pub attenuation: Vec<&'a Trace>,
    /// Attenuation level γ of the game.
    pub gamma: f64,
    /// Controllers compared on the same mission (learned first, then the baselines).
    pub comparison: Vec<&'a Trace>,
    /// The global study's main missions (the quadratic and the pre-trained critic, with
    /// and without the error clip, and in saturated coordinates without it).
    pub global: Vec<&'a Trace>,
}

/// The figure stems of each study, in the report's order: the one list that
/// [`write_paper_figures`] writes and `report.md` shows under the study's table.
pub const MAIN_FIGURES: [&str; 6] = [
    "fig02_trajectory_3d",
    "fig03_position_errors",
    "fig04_velocity_errors",
    "fig05_attitude",
    "fig06_operator",
    "fig07_adversary",
];
/// The noise study's figures (Figs 8-10).
pub const NOISE_FIGURES: [&str; 3] = [
    "fig08_noise_position_errors",
    "fig09_noise_operator",
    "fig10_noise_adversary",
];
/// The buffer study's figures (Figs 11-13).
pub const BUFFER_FIGURES: [&str; 3] = [
    "fig11_buffer_position_errors",
    "fig12_buffer_operator",
    "fig13_buffer_adversary",
];
/// The attenuation test's figure (Fig. 14).
pub const ATTENUATION_FIGURES: [&str; 1] = ["fig14_attenuation"];
/// The baseline comparison's figures.
pub const BASELINE_FIGURES: [&str; 3] = [
    "cmp01_baselines_trajectory",
    "cmp02_baselines_error_tilt",
    "cmp03_baselines_operator",
];

/// The global study's figure: the main mission's position error and tilt with each critic,
/// with and without the error clip, and in saturated coordinates without it.
pub const GLOBAL_FIGURES: [&str; 1] = ["glo01_main_error_tilt"];

/// Every figure the global study's section shows: the main missions, then the value checks
/// ([`VALUE_FIGURES`], written when the study checks a critic file).
const GLOBAL_STUDY_FIGURES: [&str; 4] = [
    GLOBAL_FIGURES[0],
    VALUE_FIGURES[0],
    VALUE_FIGURES[1],
    VALUE_FIGURES[2],
];

/// The figures of `study` (none for the studies shown as tables only).
pub fn figure_stems(study: Study) -> &'static [&'static str] {
    match study {
        Study::Main => &MAIN_FIGURES,
        Study::Noise => &NOISE_FIGURES,
        Study::Buffer => &BUFFER_FIGURES,
        Study::Attenuation => &ATTENUATION_FIGURES,
        Study::Baselines => &BASELINE_FIGURES,
        Study::Mismatch => &MISMATCH_FIGURES,
        Study::Global => &GLOBAL_STUDY_FIGURES,
        Study::PaperLiteral | Study::Integral | Study::Vehicles | Study::Gamma => &[],
    }
}

/// The model-mismatch study's figures: RMS position error and largest tilt per controller
/// and plant difference, one panel per adversary.
pub const MISMATCH_FIGURES: [&str; 2] = ["mis01_mismatch_rms", "mis02_mismatch_tilt"];

/// One run of the model-mismatch study, as its figures draw it.
#[derive(Clone, Debug, PartialEq)]
pub struct MismatchRun {
    /// How the plant differs from the model (the sweep point's case, e.g.
    /// `truth.vehicle.mass = 0.575`; empty for the exact model).
    pub case: String,
    /// The adversary (`none`, `worst_case_gare`).
    pub adversary: String,
    /// The controller's name.
    pub controller: String,
    /// RMS position error over the last window, m (`None` if not flown).
    pub rms_m: Option<f64>,
    /// Largest tilt, degrees.
    pub max_tilt_deg: f64,
    /// Whether the run completed (neither diverged, crashed nor failed to start).
    pub completed: bool,
}

/// Which number of a [`MismatchRun`] a mismatch figure shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum MismatchMetric {
    /// RMS position error, log scale.
    Rms,
    /// Largest tilt, linear scale.
    Tilt,
}

/// Grouped bars: one group per plant difference, one bar per controller, one panel per
/// adversary; a run that did not complete is a red cross at the top of its slot. The cases
/// are numbered on the axis and spelled out below the panels.
struct MismatchBars<'a> {
    title: String,
    metric: MismatchMetric,
    runs: &'a [MismatchRun],
}

/// The distinct values of `f` over `runs`, in order of first appearance.
fn distinct<'a>(runs: &'a [MismatchRun], f: impl Fn(&'a MismatchRun) -> &'a str) -> Vec<&'a str> {
    let mut out: Vec<&str> = Vec::new();
    for r in runs {
        let v = f(r);
        if !out.contains(&v) {
            out.push(v);
        }
    }
    out
}

impl MismatchBars<'_> {
    fn value(&self, r: &MismatchRun) -> Option<f64> {
        let v = match self.metric {
            MismatchMetric::Rms => r.rms_m?,
            MismatchMetric::Tilt => r.max_tilt_deg,
        };
        (r.completed && v.is_finite() && (self.metric == MismatchMetric::Tilt || v > 0.0))
            .then_some(v)
    }
}

impl Figure for MismatchBars<'_> {
    fn size(&self) -> (u32, u32) {
        let cases = distinct(self.runs, |r| r.case.as_str()).len() as u32;
        let panels = distinct(self.runs, |r| r.adversary.as_str()).len().max(1) as u32;
        (1300, 90 + 330 * panels + 22 * (cases + 1))
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Plot {
        root.fill(&WHITE).map_err(pe)?;
        let root = root.titled(&self.title, (FAMILY, 22)).map_err(pe)?;
        let cases = distinct(self.runs, |r| r.case.as_str());
        let adversaries = distinct(self.runs, |r| r.adversary.as_str());
        let controllers = distinct(self.runs, |r| r.controller.as_str());
        let legend_h = 22 * (cases.len() as u32 + 1);
        let (_, h) = root.dim_in_pixel();
        let (plots, legend) = root.split_vertically(h.saturating_sub(legend_h));
        let panels = plots.split_evenly((adversaries.len().max(1), 1));
        let values: Vec<f64> = self.runs.iter().filter_map(|r| self.value(r)).collect();
        let (lo, hi) = match self.metric {
            MismatchMetric::Rms => {
                let (lo, hi) = values.iter().fold((f64::INFINITY, 0.0_f64), |(lo, hi), v| {
                    (lo.min(*v), hi.max(*v))
                });
                if lo.is_finite() {
                    (lo / 3.0, hi * 5.0)
                } else {
                    (1e-3, 1.0)
                }
            }
            MismatchMetric::Tilt => (0.0, values.iter().fold(1.0_f64, |a, v| a.max(*v)) * 1.15),
        };
        let n = cases.len().max(1) as f64;
        let width = 0.8 / controllers.len().max(1) as f64;
        for (panel, adversary) in panels.iter().zip(&adversaries) {
            let caption = format!("adversary: {adversary}");
            let y_desc = match self.metric {
                MismatchMetric::Rms => "RMS |ξ − ξ_d|, last window (m)",
                MismatchMetric::Tilt => "largest tilt (deg)",
            };
            macro_rules! bars {
                ($chart:expr, $top:expr, $bottom:expr) => {{
                    let mut chart = $chart;
                    chart
                        .configure_mesh()
                        .x_labels(cases.len() * 2 + 1)
                        .x_label_formatter(&|x| {
                            let i = x.floor() as usize;
                            if (x - i as f64 - 0.5).abs() < 0.26 && i < cases.len() {
                                format!("case {}", i + 1)
                            } else {
                                String::new()
                            }
                        })
                        .y_label_formatter(&|v: &f64| match self.metric {
                            MismatchMetric::Rms => format!("{v:.0e}"),
                            MismatchMetric::Tilt => format!("{v:.0}"),
                        })
                        .y_desc(y_desc)
                        .label_style((FAMILY, 14))
                        .axis_desc_style((FAMILY, 15))
                        .light_line_style(WHITE.mix(0.0))
                        .draw()
                        .map_err(pe)?;
                    for (ci, controller) in controllers.iter().enumerate() {
                        let colour = PALETTE[ci % PALETTE.len()];
                        let mut first = true;
                        for (k, case) in cases.iter().enumerate() {
                            let Some(r) = self.runs.iter().find(|r| {
                                r.case == *case
                                    && r.adversary == *adversary
                                    && r.controller == *controller
                            }) else {
                                continue;
                            };
                            let x0 = k as f64 + 0.1 + ci as f64 * width;
                            let series = match self.value(r) {
                                Some(v) => chart
                                    .draw_series([Rectangle::new(
                                        [(x0, $bottom), (x0 + width * 0.9, v)],
                                        colour.mix(0.8).filled(),
                                    )])
                                    .map_err(pe)?,
                                None => chart
                                    .draw_series([Cross::new(
                                        (x0 + width * 0.45, $top),
                                        6,
                                        RED.stroke_width(2),
                                    )])
                                    .map_err(pe)?,
                            };
                            if first {
                                series.label(controller.to_string()).legend(move |(x, y)| {
                                    Rectangle::new([(x, y - 5), (x + 14, y + 5)], colour.filled())
                                });
                                first = false;
                            }
                        }
                    }
                    chart
                        .configure_series_labels()
                        .position(SeriesLabelPosition::UpperLeft)
                        .background_style(WHITE.mix(0.85))
                        .border_style(BLACK.mix(0.3))
                        .label_font((FAMILY, 13))
                        .draw()
                        .map_err(pe)?;
                }};
            }
            match self.metric {
                MismatchMetric::Rms => {
                    let top = hi / 1.5;
                    bars!(
                        panel_builder(panel, &caption)
                            .build_cartesian_2d(0.0..n, (lo..hi).log_scale())
                            .map_err(pe)?,
                        top,
                        lo
                    )
                }
                MismatchMetric::Tilt => {
                    let top = hi * 0.95;
                    bars!(
                        panel_builder(panel, &caption)
                            .build_cartesian_2d(0.0..n, lo..hi)
                            .map_err(pe)?,
                        top,
                        lo
                    )
                }
            }
        }
        let mut y = 4;
        legend
            .draw(&Text::new(
                "cases (× in red: the run did not complete):".to_string(),
                (90, y),
                (FAMILY, 14),
            ))
            .map_err(pe)?;
        for (k, case) in cases.iter().enumerate() {
            y += 22;
            let text = if case.is_empty() {
                "the exact model".to_string()
            } else {
                (*case).to_string()
            };
            legend
                .draw(&Text::new(
                    format!("case {}: {text}", k + 1),
                    (90, y),
                    (FAMILY, 14),
                ))
                .map_err(pe)?;
        }
        Ok(())
    }
}

/// A captioned chart on one panel of a mismatch figure.
fn panel_builder<'a, 'b, DB: DrawingBackend>(
    panel: &'a DrawingArea<DB, Shift>,
    caption: &str,
) -> ChartBuilder<'a, 'b, DB> {
    let mut b = ChartBuilder::on(panel);
    b.caption(caption, (FAMILY, 16))
        .margin(8)
        .margin_right(20)
        .x_label_area_size(30)
        .y_label_area_size(90);
    b
}

/// Writes the model-mismatch study's figures into `dir` (none without runs).
pub fn mismatch(dir: &Path, runs: &[MismatchRun]) -> Result<Vec<Written>, ReportError> {
    if runs.is_empty() {
        return Ok(Vec::new());
    }
    let mut out = Vec::new();
    for (stem, metric, title) in [
        (
            MISMATCH_FIGURES[0],
            MismatchMetric::Rms,
            "Model mismatch: RMS position error over the last window per controller and plant difference",
        ),
        (
            MISMATCH_FIGURES[1],
            MismatchMetric::Tilt,
            "Model mismatch: largest tilt per controller and plant difference",
        ),
    ] {
        let fig = MismatchBars {
            title: title.into(),
            metric,
            runs,
        };
        let files = save(&fig, dir, stem)?;
        out.push(Written {
            stem: stem.into(),
            title: title.into(),
            files,
        });
    }
    Ok(out)
}

/// The attack study's figure.
pub const ATTACK_FIGURES: [&str; 1] = ["atk01_attack_gains"];

/// Bars of the empirical gain per controller (diverged: drawn to the top, labelled), the
/// linear bound as a black tick, γ dashed; log scale.
struct AttackGains<'a> {
    study: &'a crate::report::AttackStudy,
}

impl Figure for AttackGains<'_> {
    fn size(&self) -> (u32, u32) {
        (1000, 520)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Plot {
        root.fill(&WHITE).map_err(pe)?;
        let title = format!(
            "Worst attack found per controller (∫|u_a|² = {}, {} flights each)",
            self.study.energy, self.study.budget
        );
        let root = root.titled(&title, (FAMILY, 22)).map_err(pe)?;
        let rows = &self.study.rows;
        let finite = rows
            .iter()
            .filter(|r| r.diverged_at_s.is_none())
            .map(|r| r.gain)
            .chain(rows.iter().filter_map(|r| r.linear_bound))
            .chain(rows.iter().map(|r| r.gamma))
            .filter(|v| v.is_finite() && *v > 0.0);
        let (lo, hi) = finite.fold((f64::INFINITY, 0.0_f64), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
        let (lo, hi) = if lo.is_finite() {
            (lo / 2.0, hi * 4.0)
        } else {
            (0.1, 10.0)
        };
        let n = rows.len().max(1);
        let mut chart = ChartBuilder::on(&root)
            .margin(10)
            .margin_right(30)
            .x_label_area_size(40)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..n as f64, (lo..hi).log_scale())
            .map_err(pe)?;
        let names: Vec<String> = rows.iter().map(|r| r.controller.clone()).collect();
        chart
            .configure_mesh()
            .x_labels(n * 2 + 1)
            .x_label_formatter(&|x| {
                let i = x.floor() as usize;
                if (x - i as f64 - 0.5).abs() < 0.26 && i < names.len() {
                    names[i].clone()
                } else {
                    String::new()
                }
            })
            .y_desc("empirical gain sqrt(∫(Q + R_s) / ∫|u_a|²)")
            .label_style((FAMILY, 14))
            .axis_desc_style((FAMILY, 16))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(pe)?;
        for (i, r) in rows.iter().enumerate() {
            let x = i as f64;
            let top = if r.diverged_at_s.is_some() {
                hi
            } else {
                r.gain
            };
            let colour = PALETTE[i % PALETTE.len()];
            chart
                .draw_series([Rectangle::new(
                    [(x + 0.2, lo), (x + 0.8, top)],
                    colour.mix(0.7).filled(),
                )])
                .map_err(pe)?;
            let label = match r.diverged_at_s {
                Some(t) => format!("diverged at {t:.2} s"),
                None => format!("{:.3}", r.gain),
            };
            let y = if r.diverged_at_s.is_some() {
                hi / 1.6
            } else {
                r.gain * 1.15
            };
            chart
                .draw_series([Text::new(label, (x + 0.22, y), (FAMILY, 14))])
                .map_err(pe)?;
            if let Some(b) = r.linear_bound {
                chart
                    .draw_series(LineSeries::new(
                        [(x + 0.1, b), (x + 0.9, b)],
                        BLACK.stroke_width(3),
                    ))
                    .map_err(pe)?;
            }
        }
        let gammas: Vec<f64> = rows.iter().map(|r| r.gamma).collect();
        if let Some(g) = gammas.first().copied().filter(|g| g.is_finite()) {
            let style = PALETTE[3].stroke_width(2);
            chart
                .draw_series(DashedLineSeries::new(
                    [(0.0, g), (n as f64, g)],
                    8,
                    5,
                    style,
                ))
                .map_err(pe)?
                .label(format!("γ = {g}"))
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], style));
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                .map_err(pe)?
                .label("hover bound (linearisation, or identified)")
                .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK.stroke_width(3)));
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK.mix(0.3))
                .label_font((FAMILY, 13))
                .draw()
                .map_err(pe)?;
        }
        Ok(())
    }
}

/// Writes the attack study's figure into `dir`.
pub fn attack_gains(
    dir: &Path,
    study: &crate::report::AttackStudy,
) -> Result<Written, ReportError> {
    let stem = ATTACK_FIGURES[0];
    let files = save(&AttackGains { study }, dir, stem)?;
    Ok(Written {
        stem: stem.into(),
        title: format!(
            "Attack study: the worst attack's empirical gain per controller (bars), the hover \
             bound (black) and γ (dashed), ∫|u_a|² = {}",
            study.energy
        ),
        files,
    })
}

/// The γ study's figure, drawn from its attack table.
pub const GAMMA_FIGURES: [&str; 1] = ["gam01_gain_vs_gamma"];

/// Empirical gain and linear bound against γ (log-log): the claim of eq. (62) holds where
/// the gain lies below the diagonal `gain = γ`.
struct GammaGains<'a> {
    study: &'a crate::report::AttackStudy,
}

impl Figure for GammaGains<'_> {
    fn size(&self) -> (u32, u32) {
        (900, 560)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Plot {
        root.fill(&WHITE).map_err(pe)?;
        let title = format!(
            "Worst attack found against γ (∫|u_a|² = {}, {} flights each)",
            self.study.energy, self.study.budget
        );
        let root = root.titled(&title, (FAMILY, 22)).map_err(pe)?;
        let mut rows: Vec<&crate::report::AttackRow> = self.study.rows.iter().collect();
        rows.sort_by(|a, b| a.gamma.total_cmp(&b.gamma));
        let positive = |v: &f64| v.is_finite() && *v > 0.0;
        let (glo, ghi) = rows
            .iter()
            .map(|r| r.gamma)
            .filter(positive)
            .fold((f64::INFINITY, 0.0_f64), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            });
        let (xlo, xhi) = if glo.is_finite() {
            (glo / 1.2, ghi * 1.2)
        } else {
            (0.5, 8.0)
        };
        let (lo, hi) = rows
            .iter()
            .filter(|r| r.diverged_at_s.is_none())
            .map(|r| r.gain)
            .chain(rows.iter().filter_map(|r| r.linear_bound))
            .chain([xlo, xhi])
            .filter(positive)
            .fold((f64::INFINITY, 0.0_f64), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            });
        let (lo, hi) = (lo / 1.5, hi * 2.0);
        let mut chart = ChartBuilder::on(&root)
            .margin(10)
            .margin_right(30)
            .x_label_area_size(45)
            .y_label_area_size(80)
            .build_cartesian_2d((xlo..xhi).log_scale(), (lo..hi).log_scale())
            .map_err(pe)?;
        chart
            .configure_mesh()
            .x_desc("γ")
            .y_desc("gain")
            .label_style((FAMILY, 14))
            .axis_desc_style((FAMILY, 16))
            .draw()
            .map_err(pe)?;
        let claim = PALETTE[3].stroke_width(2);
        chart
            .draw_series(DashedLineSeries::new([(xlo, xlo), (xhi, xhi)], 8, 5, claim))
            .map_err(pe)?
            .label("gain = γ (the claim holds below)")
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], claim));
        let linear: Vec<(f64, f64)> = rows
            .iter()
            .filter_map(|r| r.linear_bound.map(|b| (r.gamma, b)))
            .collect();
        chart
            .draw_series(LineSeries::new(linear.clone(), BLACK.stroke_width(2)))
            .map_err(pe)?
            .label("hover bound (linearisation, or identified)")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK.stroke_width(2)));
        chart
            .draw_series(linear.iter().map(|&p| Circle::new(p, 4, BLACK.filled())))
            .map_err(pe)?;
        let colour = PALETTE[0];
        let finite: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.diverged_at_s.is_none())
            .map(|r| (r.gamma, r.gain))
            .collect();
        chart
            .draw_series(LineSeries::new(finite.clone(), colour.stroke_width(3)))
            .map_err(pe)?
            .label("empirical gain (a lower bound on the true gain)")
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(3)));
        chart
            .draw_series(finite.iter().map(|&p| Circle::new(p, 5, colour.filled())))
            .map_err(pe)?;
        for r in rows.iter().filter(|r| r.diverged_at_s.is_some()) {
            let top = hi / 1.3;
            chart
                .draw_series([TriangleMarker::new((r.gamma, top), 7, colour.filled())])
                .map_err(pe)?;
            chart
                .draw_series([Text::new(
                    format!("diverged at {:.2} s", r.diverged_at_s.unwrap_or_default()),
                    (r.gamma, top / 1.25),
                    (FAMILY, 13),
                )])
                .map_err(pe)?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK.mix(0.3))
            .label_font((FAMILY, 13))
            .draw()
            .map_err(pe)?;
        Ok(())
    }
}

/// Writes the γ study's figure into `dir`.
pub fn gamma_gains(dir: &Path, study: &crate::report::AttackStudy) -> Result<Written, ReportError> {
    let stem = GAMMA_FIGURES[0];
    let files = save(&GammaGains { study }, dir, stem)?;
    Ok(Written {
        stem: stem.into(),
        title: format!(
            "γ study: the worst attack's empirical gain and the hover bound against γ, with \
             the claim's boundary gain = γ (dashed), ∫|u_a|² = {}",
            study.energy
        ),
        files,
    })
}

/// A written figure: its number/name stem and the files.
#[derive(Clone, Debug, PartialEq)]
pub struct Written {
    /// File stem, e.g. `fig03_position_errors`.
    pub stem: String,
    /// Human title (also the markdown caption).
    pub title: String,
    /// The SVG and PNG paths.
    pub files: Vec<PathBuf>,
}

/// Writes every figure whose runs are present into `dir` (created if missing).
pub fn write_paper_figures(
    dir: &Path,
    figs: &PaperFigures<'_>,
) -> Result<Vec<Written>, ReportError> {
    std::fs::create_dir_all(dir).map_err(|e| ReportError::Io {
        path: dir.to_owned(),
        source: e,
    })?;
    let mut out = Vec::new();
    let mut put = |stem: &str, title: &str, files: Vec<PathBuf>| {
        out.push(Written {
            stem: stem.into(),
            title: title.into(),
            files,
        });
    };
    if let Some(main) = figs.main {
        let runs = [Run::main(main)];
        let t = "Fig. 2: trajectory of the main mission (desired circle in red)";
        put(
            MAIN_FIGURES[0],
            t,
            trajectory(dir, MAIN_FIGURES[0], t, &runs)?,
        );
        let panels: [(&str, &str, &[Channel]); 5] = [
            (
                MAIN_FIGURES[1],
                "Fig. 3: position tracking errors",
                &POSITION_ERRORS,
            ),
            (
                MAIN_FIGURES[2],
                "Fig. 4: velocity tracking errors",
                &VELOCITY_ERRORS,
            ),
            (
                MAIN_FIGURES[3],
                "Fig. 5: attitude (desired dashed)",
                &ATTITUDE,
            ),
            (
                MAIN_FIGURES[4],
                "Fig. 6: operator signals u_o = u − u_d",
                &OPERATOR,
            ),
            (
                MAIN_FIGURES[5],
                "Fig. 7: adversary inputs applied to the plant",
                &ADVERSARY,
            ),
        ];
        for (stem, title, chans) in panels {
            put(stem, title, time_panels(dir, stem, title, chans, &runs)?);
        }
        if !figs.noise.is_empty() {
            let mut runs = vec![Run::main(main)];
            runs.extend(figs.noise.iter().map(|t| Run::faded(t)));
            let panels: [(&str, &str, &[Channel]); 3] = [
                (
                    NOISE_FIGURES[0],
                    "Fig. 8: position errors, noise study",
                    &POSITION_ERRORS,
                ),
                (
                    NOISE_FIGURES[1],
                    "Fig. 9: operator signals, noise study",
                    &OPERATOR,
                ),
                (
                    NOISE_FIGURES[2],
                    "Fig. 10: adversary inputs, noise study",
                    &ADVERSARY,
                ),
            ];
            for (stem, title, chans) in panels {
                put(stem, title, time_panels(dir, stem, title, chans, &runs)?);
            }
        }
    }
    if !figs.buffer.is_empty() {
        let runs: Vec<Run<'_>> = figs.buffer.iter().map(|t| Run::normal(t)).collect();
        let panels: [(&str, &str, &[Channel]); 3] = [
            (
                BUFFER_FIGURES[0],
                "Fig. 11: position errors, buffer study",
                &POSITION_ERRORS,
            ),
            (
                BUFFER_FIGURES[1],
                "Fig. 12: operator signals, buffer study",
                &OPERATOR,
            ),
            (
                BUFFER_FIGURES[2],
                "Fig. 13: adversary inputs, buffer study",
                &ADVERSARY,
            ),
        ];
        for (stem, title, chans) in panels {
            put(stem, title, time_panels(dir, stem, title, chans, &runs)?);
        }
    }
    if !figs.attenuation.is_empty() {
        let runs: Vec<Run<'_>> = figs.attenuation.iter().map(|t| Run::main(t)).collect();
        let (stem, title) = (
            ATTENUATION_FIGURES[0],
            "Fig. 14: running attenuation ratio, attenuation test",
        );
        put(
            stem,
            title,
            attenuation(dir, stem, title, &runs, figs.gamma)?,
        );
    }
    if !figs.comparison.is_empty() {
        let runs: Vec<Run<'_>> = figs.comparison.iter().map(|t| Run::normal(t)).collect();
        let (stem, title) = (
            BASELINE_FIGURES[0],
            "Controllers on the main mission: trajectories",
        );
        put(stem, title, trajectory(dir, stem, title, &runs)?);
        let (stem, title) = (
            BASELINE_FIGURES[1],
            "Controllers on the main mission: position error and tilt",
        );
        put(
            stem,
            title,
            time_panels(dir, stem, title, &ERROR_AND_TILT, &runs)?,
        );
        let (stem, title) = (
            BASELINE_FIGURES[2],
            "Controllers on the main mission: operator signals",
        );
        put(
            stem,
            title,
            time_panels(dir, stem, title, &OPERATOR, &runs)?,
        );
    }
    if !figs.global.is_empty() {
        let runs: Vec<Run<'_>> = figs.global.iter().map(|t| Run::normal(t)).collect();
        let (stem, title) = (
            GLOBAL_FIGURES[0],
            "Main mission: quadratic and pre-trained critics, error clip on and off, saturated coordinates",
        );
        put(
            stem,
            title,
            time_panels(dir, stem, title, &ERROR_AND_TILT, &runs)?,
        );
    }
    Ok(out)
}

/// The global study's value figures: `V̂(e₀)` against the rollout return of each critic's
/// own greedy pair at held-out points, and slices of both values over `(e_x, e_z)`; the
/// plain critics, then both in the study's saturated coordinates, then the file with the
/// unactuated value term in its own game.
pub const VALUE_FIGURES: [&str; 3] = [
    "glo02_value_check",
    "glo03_value_check_saturated",
    "glo04_value_check_unactuated",
];

/// The numbers behind [`VALUE_FIGURES`]: plain data, so the figure knows no critic.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ValueFigure {
    /// Envelope fraction of the held-out points.
    pub fraction: f64,
    /// `(return, V̂(e₀))` of the pre-trained critic's rollouts that returned.
    pub critic: Vec<(f64, f64)>,
    /// The same for the hover GARE quadratic.
    pub gare: Vec<(f64, f64)>,
    /// Rollouts that left the game's domain: pre-trained critic, GARE quadratic.
    pub diverged: (usize, usize),
    /// Half-width of the slices in `e_x` and `e_z` (m).
    pub extent: f64,
    /// Points per side of the slices.
    pub n: usize,
    /// `V̂` of the pre-trained critic on the slice, row `i` at `e_z` index `i`, column `j`
    /// at `e_x` index `j` (both from `-extent` to `extent`).
    pub slice_critic: Vec<f64>,
    /// The hover GARE quadratic on the same slice.
    pub slice_gare: Vec<f64>,
    /// Both critics in saturated coordinates (`controller.critic_saturation`): the values,
    /// returns and slices are of `V̂(σ(e))`.
    pub saturated: bool,
    /// The pre-trained critic with its kinematic value term: its values and slice are of
    /// `V̂(σ(e)) + ψ(e)` (the GARE quadratic's stay `V̂(σ(e))`).
    pub kinematic_value: bool,
    /// The pre-trained critic with its unactuated value term in place of the kinematic one:
    /// its values and slice are of `V̂(σ(e)) + ψ_act(e)`.
    pub unactuated_value: bool,
    /// The pseudo-Huber position widths of the file's game, m (`inf`: that axis quadratic;
    /// `None`: the quadratic position cost); the returns are of that game.
    pub position_cost: Option<[f64; 3]>,
}

/// Dark blue through teal and green to yellow, for `t` in `[0, 1]`.
fn colour_ramp(t: f64) -> RGBColor {
    const STOPS: [(f64, [f64; 3]); 4] = [
        (0.0, [68.0, 1.0, 84.0]),
        (0.35, [49.0, 104.0, 142.0]),
        (0.7, [53.0, 183.0, 121.0]),
        (1.0, [253.0, 231.0, 37.0]),
    ];
    let t = t.clamp(0.0, 1.0);
    let k = STOPS.iter().rposition(|s| s.0 <= t).unwrap_or(0).min(2);
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    let u = (t - a.0) / (b.0 - a.0);
    let c = |i: usize| (a.1[i] + u * (b.1[i] - a.1[i])).round() as u8;
    RGBColor(c(0), c(1), c(2))
}

struct ValuePanels<'a> {
    data: &'a ValueFigure,
}

impl ValuePanels<'_> {
    fn scatter<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Plot {
        let d = self.data;
        let all = d.critic.iter().chain(&d.gare).flat_map(|&(a, b)| [a, b]);
        let (lo, hi) = all
            .filter(|v| v.is_finite() && *v > 0.0)
            .fold((f64::INFINITY, 0.0_f64), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            });
        let (lo, hi) = if lo.is_finite() {
            (lo / 2.0, hi * 2.0)
        } else {
            (1e-3, 1.0)
        };
        let caption = format!(
            "{} held-out points, {} % of the envelope (diverged: {} and {})",
            d.critic.len() + d.diverged.0,
            100.0 * d.fraction,
            d.diverged.0,
            d.diverged.1
        );
        let mut chart = ChartBuilder::on(area)
            .caption(caption, (FAMILY, 16))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d((lo..hi).log_scale(), (lo..hi).log_scale())
            .map_err(pe)?;
        chart
            .configure_mesh()
            .x_desc("rollout return of the critic's greedy pair")
            .y_desc("V̂(e₀)")
            .label_style((FAMILY, 13))
            .axis_desc_style((FAMILY, 15))
            .draw()
            .map_err(pe)?;
        chart
            .draw_series(LineSeries::new([(lo, lo), (hi, hi)], BLACK.mix(0.5)))
            .map_err(pe)?;
        // The GARE's smaller dots on top, so that both show where they coincide.
        let critic = if d.unactuated_value {
            "pre-trained critic + unactuated term"
        } else if d.kinematic_value {
            "pre-trained critic + kinematic term"
        } else {
            "pre-trained critic"
        };
        for (pts, colour, size, label) in [
            (&d.critic, PALETTE[0], 5, critic),
            (&d.gare, PALETTE[1], 2, "hover GARE quadratic"),
        ] {
            chart
                .draw_series(
                    pts.iter()
                        .map(|&(a, b)| Circle::new((a, b), size, colour.filled())),
                )
                .map_err(pe)?
                .label(label)
                .legend(move |(x, y)| Circle::new((x + 10, y), size, colour.filled()));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font((FAMILY, 14))
            .draw()
            .map_err(pe)?;
        Ok(())
    }

    fn slice<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        values: &[f64],
        title: &str,
        range: (f64, f64),
    ) -> Plot {
        let d = self.data;
        let e = d.extent;
        let (lo, hi) = range;
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!("{title}: log10 V̂ over (e_x, e_z), {lo:.1} (dark) to {hi:.1}"),
                (FAMILY, 16),
            )
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(-e..e, -e..e)
            .map_err(pe)?;
        chart
            .configure_mesh()
            .x_desc("e_x (m)")
            .y_desc("e_z (m)")
            .label_style((FAMILY, 13))
            .axis_desc_style((FAMILY, 15))
            .disable_mesh()
            .draw()
            .map_err(pe)?;
        let n = d.n.max(2);
        let h = 2.0 * e / (n - 1) as f64;
        let cells = (0..n).flat_map(|i| (0..n).map(move |j| (i, j)));
        chart
            .draw_series(cells.filter_map(|(i, j)| {
                let v = *values.get(i * n + j)?;
                let (x, z) = (-e + j as f64 * h, -e + i as f64 * h);
                let t = if v > 0.0 && v.is_finite() {
                    (v.log10() - lo) / (hi - lo)
                } else {
                    0.0
                };
                Some(Rectangle::new(
                    [(x - h / 2.0, z - h / 2.0), (x + h / 2.0, z + h / 2.0)],
                    colour_ramp(t).filled(),
                ))
            }))
            .map_err(pe)?;
        Ok(())
    }
}

impl Figure for ValuePanels<'_> {
    fn size(&self) -> (u32, u32) {
        (1500, 560)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Plot {
        root.fill(&WHITE).map_err(pe)?;
        let root = root
            .titled(
                "Is the value the value? V̂(e₀) against the return, and V̂ far from the reference",
                (FAMILY, 22),
            )
            .map_err(pe)?;
        let panels = root.split_evenly((1, 3));
        self.scatter(&panels[0])?;
        // One colour scale for both slices: log10 V̂ over their positive values.
        let d = self.data;
        let logs = d
            .slice_critic
            .iter()
            .chain(&d.slice_gare)
            .filter(|v| **v > 0.0 && v.is_finite())
            .map(|v| v.log10());
        let (lo, hi) = logs.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
        let range = if lo < hi { (lo, hi) } else { (0.0, 1.0) };
        let (critic, gare) = if d.unactuated_value {
            (
                "the critic at σ(e) + ψ_act(e)",
                "hover GARE quadratic at σ(e)",
            )
        } else if d.saturated && d.kinematic_value {
            (
                "pre-trained critic at σ(e) + ψ(e)",
                "hover GARE quadratic at σ(e)",
            )
        } else if d.saturated {
            ("pre-trained critic at σ(e)", "hover GARE quadratic at σ(e)")
        } else {
            ("pre-trained critic", "hover GARE quadratic")
        };
        self.slice(&panels[1], &d.slice_critic, critic, range)?;
        self.slice(&panels[2], &d.slice_gare, gare, range)?;
        Ok(())
    }
}

/// Writes one of the global study's value figures ([`VALUE_FIGURES`]: the second when
/// `data` is of saturated coordinates, the third with the unactuated term).
pub fn value_check(dir: &Path, data: &ValueFigure) -> Result<Written, ReportError> {
    let (stem, title) = if data.unactuated_value {
        let game = match data.position_cost {
            Some(w) => format!(
                "the game with pseudo-Huber position widths {} m",
                w.map(|c| c.to_string()).join(", ")
            ),
            None => "the quadratic game".to_string(),
        };
        (
            VALUE_FIGURES[2],
            format!(
                "Global study, {game}, saturated coordinates with the unactuated value term: \
                 V̂(σ(e₀)) + ψ_act(e₀) against the rollout return at held-out points, and log10 \
                 of it over (e_x, e_z)"
            ),
        )
    } else if data.saturated && data.kinematic_value {
        (
            VALUE_FIGURES[1],
            "Global study, saturated coordinates with the kinematic value term: V̂(σ(e₀)) + ψ(e₀) against the rollout return at held-out points, and log10 of it over (e_x, e_z)".to_string(),
        )
    } else if data.saturated {
        (
            VALUE_FIGURES[1],
            "Global study, saturated coordinates: V̂(σ(e₀)) against the rollout return at held-out points, and log10 V̂(σ(e)) over (e_x, e_z)".to_string(),
        )
    } else {
        (
            VALUE_FIGURES[0],
            "Global study: V̂(e₀) against the rollout return at held-out points, and log10 V̂ over (e_x, e_z)".to_string(),
        )
    };
    let files = save(&ValuePanels { data }, dir, stem)?;
    Ok(Written {
        stem: stem.into(),
        title,
        files,
    })
}
