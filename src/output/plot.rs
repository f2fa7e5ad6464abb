//! Time-history plots (PNG and SVG) from a `states.csv`, laid out like the paper's Figs. 3–10:
//! one figure per quantity group with one panel per joint ([`plot_states`]), and any columns on
//! request ([`plot_columns`]).
//!
//! The plots read the CSV back (with the `csv` crate), so they work on files of earlier runs too.
//! Which columns are joints and which are flexible links is read from the header itself: every
//! moving joint `J` has a `tau.J` column (its angle is `J`, its rate `J_dot`), every flexible link
//! `L` has `tip.L.y` and `tip.L.z`.
//!
//! Text is drawn with DejaVu Sans, bundled in the binary (`assets/fonts/`, Bitstream Vera
//! license), so plots look the same on every machine without system fonts.

use std::borrow::Cow;
use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::FontStyle;

pub use super::table::Table;
use super::OutputError;
use crate::model::{JointKind, Model};

/// Font family name under which the bundled font is registered.
const FONT: &str = "sans-serif";
static FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

fn register_font() {
    REGISTER.call_once(|| {
        // The bundled file is a valid TrueType font; a failure here would be a packaging bug,
        // and plotting then reports the missing font as a drawing error instead of panicking.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES);
    });
}

/// Size, formats and labels of the plots.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotOptions {
    /// Image width \[px\]. Default 1000.
    pub width: u32,
    /// Height of one row of panels \[px\]. Default 300.
    pub panel_height: u32,
    /// Write `.png` files. Default true.
    pub png: bool,
    /// Write `.svg` files. Default true.
    pub svg: bool,
    /// Joints whose coordinate is a length (prismatic): labelled `d` \[m\], [m/s] instead of θ
    /// \[rad\], [rad/s]. [`PlotOptions::for_model`] fills it in; a CSV alone does not say.
    pub length_joints: Vec<String>,
}

impl Default for PlotOptions {
    fn default() -> Self {
        PlotOptions {
            width: 1000,
            panel_height: 300,
            png: true,
            svg: true,
            length_joints: Vec::new(),
        }
    }
}

impl PlotOptions {
    /// Defaults, with the prismatic joints of `model` labelled as lengths.
    pub fn for_model(model: &Model) -> Self {
        let length_joints = model
            .joints()
            .filter(|(_, j)| j.kind == JointKind::Prismatic)
            .map(|(_, j)| j.name.clone())
            .collect();
        PlotOptions {
            length_joints,
            ..Self::default()
        }
    }
}

/// Rate of a sampled signal: second-order finite differences on the (possibly non-uniform) grid
/// `t` — central in the interior, one-sided at the ends; exact for quadratics. `t` and `x` have
/// the same length; fewer than two samples give zeros. Units: those of `x` per second.
pub fn rate(t: &[f64], x: &[f64]) -> Vec<f64> {
    let n = t.len().min(x.len());
    let mut d = vec![0.0; n];
    match n {
        0 | 1 => {}
        2 => {
            let r = (x[1] - x[0]) / (t[1] - t[0]);
            d.fill(r);
        }
        _ => {
            for i in 1..n - 1 {
                let (h1, h2) = (t[i] - t[i - 1], t[i + 1] - t[i]);
                d[i] = -h2 / (h1 * (h1 + h2)) * x[i - 1]
                    + (h2 - h1) / (h1 * h2) * x[i]
                    + h1 / (h2 * (h1 + h2)) * x[i + 1];
            }
            let (h1, h2) = (t[1] - t[0], t[2] - t[1]);
            d[0] = -(2.0 * h1 + h2) / (h1 * (h1 + h2)) * x[0] + (h1 + h2) / (h1 * h2) * x[1]
                - h1 / (h2 * (h1 + h2)) * x[2];
            let (h1, h2) = (t[n - 2] - t[n - 3], t[n - 1] - t[n - 2]);
            d[n - 1] = h2 / (h1 * (h1 + h2)) * x[n - 3] - (h1 + h2) / (h1 * h2) * x[n - 2]
                + (2.0 * h2 + h1) / (h2 * (h1 + h2)) * x[n - 1];
        }
    }
    d
}

/// Draws the standard figures of a run into `out_dir` and returns the files written:
/// `theta` (joint coordinates vs t, one panel per joint; the paper's Figs. 3–5), `theta_dot`
/// (their rates; Figs. 6–8) and `tip_<link>` per flexible link (tip deflection along beam y and z
/// and its finite-difference rate; Figs. 9–10), each as `.png` and/or `.svg`.
///
/// With `rigid`, the rigid counterpart's CSV is overlaid: flexible solid, rigid dashed. Columns
/// the rigid file lacks (motors, modes, tips) are not overlaid.
pub fn plot_states(
    states: &Path,
    rigid: Option<&Path>,
    out_dir: &Path,
    opts: &PlotOptions,
) -> Result<Vec<PathBuf>, OutputError> {
    let flex = Table::read(states)?;
    let rigid = rigid.map(Table::read).transpose()?;
    let t = flex.require("t")?;
    if flex.rows() == 0 {
        return Err(OutputError::NothingToPlot {
            path: flex.path().to_path_buf(),
            message: "the file has no data rows".into(),
        });
    }
    let joints = flex.joints();
    if joints.is_empty() {
        return Err(OutputError::NothingToPlot {
            path: flex.path().to_path_buf(),
            message:
                "no `tau.<joint>` columns, so no joints to plot (use plot_columns for other files)"
                    .into(),
        });
    }
    let rigid_t = rigid.as_ref().map(|r| r.require("t")).transpose()?;
    let mut written = Vec::new();

    let mut theta = Figure::new(caption("Link angles", rigid.is_some()), 1);
    let mut theta_dot = Figure::new(caption("Link angular velocities", rigid.is_some()), 1);
    for (k, joint) in joints.iter().enumerate() {
        let sub = subscript(k + 1);
        let length = opts.length_joints.iter().any(|j| j == joint);
        let (sym, unit, rate_unit, rate_title) = if length {
            ("d", "m", "m/s", "Velocity")
        } else {
            ("θ", "rad", "rad/s", "Angular velocity")
        };
        let rate_name = format!("{joint}_dot");
        let mut p = Panel::new(
            format!("Time history of {sym}{sub} ({joint})"),
            format!("{sym}{sub} [{unit}]"),
        );
        let mut pd = Panel::new(
            format!("{rate_title} d{sym}{sub}/dt ({joint})"),
            format!("d{sym}{sub}/dt [{rate_unit}]"),
        );
        p.add(t, Cow::Borrowed(flex.require(joint)?), Style::Flexible);
        pd.add(t, Cow::Borrowed(flex.require(&rate_name)?), Style::Flexible);
        if let (Some(r), Some(rt)) = (&rigid, rigid_t) {
            if let Some(y) = r.column(joint) {
                p.add(rt, Cow::Borrowed(y), Style::Rigid);
            }
            if let Some(y) = r.column(&rate_name) {
                pd.add(rt, Cow::Borrowed(y), Style::Rigid);
            }
        }
        theta.panels.push(p);
        theta_dot.panels.push(pd);
    }
    written.extend(theta.render(&out_dir.join("theta"), opts)?);
    written.extend(theta_dot.render(&out_dir.join("theta_dot"), opts)?);

    for link in flex.flexible_links() {
        let mut fig = Figure::new(format!("Tip deflection of {link} (beam frame)"), 2);
        let mut rates = Vec::with_capacity(2);
        for dir in ["y", "z"] {
            let x = flex.require(&format!("tip.{link}.{dir}"))?;
            let mut p = Panel::new(format!("Tip deflection {dir}"), format!("tip {dir} [m]"));
            p.add(t, Cow::Borrowed(x), Style::Flexible);
            fig.panels.push(p);
            let mut pr = Panel::new(
                format!("Tip deflection velocity {dir}"),
                format!("d(tip {dir})/dt [m/s]"),
            );
            pr.add(t, Cow::Owned(rate(t, x)), Style::Flexible);
            rates.push(pr);
        }
        fig.panels.extend(rates);
        written.extend(fig.render(&out_dir.join(format!("tip_{}", file_safe(link))), opts)?);
    }
    Ok(written)
}

/// Draws the named columns of a CSV against its `t` column, one panel per column, into
/// `<out_stem>.png` and `<out_stem>.svg`; returns the files written. A name that is not a column
/// is an [`OutputError::MissingColumn`] naming it (and listing the columns there are).
pub fn plot_columns<S: AsRef<str>>(
    csv: &Path,
    columns: &[S],
    out_stem: &Path,
) -> Result<Vec<PathBuf>, OutputError> {
    plot_columns_with(csv, None, columns, out_stem, &PlotOptions::default())
}

/// [`plot_columns`] with an optional overlay file (drawn dashed where it has the column) and
/// options.
pub fn plot_columns_with<S: AsRef<str>>(
    csv: &Path,
    overlay: Option<&Path>,
    columns: &[S],
    out_stem: &Path,
    opts: &PlotOptions,
) -> Result<Vec<PathBuf>, OutputError> {
    let table = Table::read(csv)?;
    let other = overlay.map(Table::read).transpose()?;
    let t = table.require("t")?;
    if columns.is_empty() {
        return Err(OutputError::NothingToPlot {
            path: table.path().to_path_buf(),
            message: "no columns requested".into(),
        });
    }
    if table.rows() == 0 {
        return Err(OutputError::NothingToPlot {
            path: table.path().to_path_buf(),
            message: "the file has no data rows".into(),
        });
    }
    let other_t = other.as_ref().map(|o| o.require("t")).transpose()?;
    let stem_name = out_stem
        .file_name()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    let mut fig = Figure::new(stem_name, 1);
    for name in columns {
        let name = name.as_ref();
        let y = table.require(name)?;
        let mut p = Panel::new(name.to_string(), name.to_string());
        p.add(t, Cow::Borrowed(y), Style::Flexible);
        if let (Some(o), Some(ot)) = (&other, other_t) {
            if let Some(y) = o.column(name) {
                p.add(ot, Cow::Borrowed(y), Style::Rigid);
            }
        }
        fig.panels.push(p);
    }
    fig.render(out_stem, opts)
}

fn caption(what: &str, overlay: bool) -> String {
    if overlay {
        format!("{what} — flexible (solid) vs rigid (dashed)")
    } else {
        what.to_string()
    }
}

/// `12` → `₁₂`.
fn subscript(n: usize) -> String {
    n.to_string()
        .chars()
        .map(|c| char::from_u32(0x2080 + c.to_digit(10).unwrap_or(0)).unwrap_or(c))
        .collect()
}

/// A link name usable in a file name.
fn file_safe(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Style {
    /// Solid blue: the run itself.
    Flexible,
    /// Dashed red: the rigid counterpart (or an overlay file).
    Rigid,
}

impl Style {
    fn color(self) -> RGBColor {
        match self {
            Style::Flexible => RGBColor(31, 90, 180),
            Style::Rigid => RGBColor(200, 40, 30),
        }
    }

    fn label(self) -> &'static str {
        match self {
            Style::Flexible => "flexible",
            Style::Rigid => "rigid",
        }
    }
}

struct Line<'a> {
    t: &'a [f64],
    y: Cow<'a, [f64]>,
    style: Style,
}

struct Panel<'a> {
    title: String,
    y_label: String,
    lines: Vec<Line<'a>>,
}

impl<'a> Panel<'a> {
    fn new(title: String, y_label: String) -> Self {
        Panel {
            title,
            y_label,
            lines: Vec::new(),
        }
    }

    fn add(&mut self, t: &'a [f64], y: Cow<'a, [f64]>, style: Style) {
        self.lines.push(Line { t, y, style });
    }

    /// Finite extent of the time axis and of the values over all lines, padded so flat lines
    /// stay visible.
    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let (mut t0, mut t1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for l in &self.lines {
            for (&t, &y) in l.t.iter().zip(l.y.iter()) {
                if t.is_finite() && y.is_finite() {
                    t0 = t0.min(t);
                    t1 = t1.max(t);
                    y0 = y0.min(y);
                    y1 = y1.max(y);
                }
            }
        }
        if t1 <= t0 {
            let c = if t0.is_finite() { t0 } else { 0.0 };
            (t0, t1) = (c - 0.5, c + 0.5);
        }
        if y1 < y0 {
            (y0, y1) = (0.0, 0.0);
        }
        let span = y1 - y0;
        let pad = if span > 0.0 {
            0.05 * span
        } else if y0 != 0.0 {
            0.1 * y0.abs()
        } else {
            1.0
        };
        ((t0, t1), (y0 - pad, y1 + pad))
    }
}

struct Figure<'a> {
    caption: String,
    cols: usize,
    panels: Vec<Panel<'a>>,
}

impl<'a> Figure<'a> {
    fn new(caption: String, cols: usize) -> Self {
        Figure {
            caption,
            cols,
            panels: Vec::new(),
        }
    }

    fn size(&self, opts: &PlotOptions) -> (u32, u32) {
        let rows = self.panels.len().div_ceil(self.cols).max(1) as u32;
        (opts.width.max(200), 50 + rows * opts.panel_height.max(120))
    }

    /// Writes `<stem>.png` and `<stem>.svg` (as the options ask) and returns their paths.
    fn render(&self, stem: &Path, opts: &PlotOptions) -> Result<Vec<PathBuf>, OutputError> {
        register_font();
        let size = self.size(opts);
        let mut out = Vec::new();
        if opts.png {
            let path = with_ext(stem, "png");
            let root = BitMapBackend::new(&path, size).into_drawing_area();
            self.draw(root, size.0)
                .map_err(|message| OutputError::Draw {
                    path: path.clone(),
                    message,
                })?;
            out.push(path);
        }
        if opts.svg {
            let path = with_ext(stem, "svg");
            let root = SVGBackend::new(&path, size).into_drawing_area();
            self.draw(root, size.0)
                .map_err(|message| OutputError::Draw {
                    path: path.clone(),
                    message,
                })?;
            out.push(path);
        }
        Ok(out)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, Shift>,
        width: u32,
    ) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(e)?;
        let body = root.titled(&self.caption, (FONT, 30)).map_err(e)?;
        let rows = self.panels.len().div_ceil(self.cols).max(1);
        let areas = body.split_evenly((rows, self.cols));
        let panel_px = (width as usize / self.cols).saturating_sub(135).max(50);
        for (area, panel) in areas.iter().zip(&self.panels) {
            let ((t0, t1), (y0, y1)) = panel.ranges();
            let mut chart = ChartBuilder::on(area)
                .caption(&panel.title, (FONT, 21))
                .margin(8)
                .margin_right(28)
                .x_label_area_size(44)
                .y_label_area_size(95)
                .build_cartesian_2d(t0..t1, y0..y1)
                .map_err(e)?;
            let x_fmt = |v: &f64| tick(*v, t1 - t0);
            let y_fmt = |v: &f64| tick(*v, y1 - y0);
            chart
                .configure_mesh()
                .x_desc("t [s]")
                .y_desc(panel.y_label.as_str())
                .x_label_formatter(&x_fmt)
                .y_label_formatter(&y_fmt)
                .label_style((FONT, 16))
                .axis_desc_style((FONT, 17))
                .max_light_lines(4)
                .light_line_style(RGBColor(235, 235, 235))
                .bold_line_style(RGBColor(205, 205, 205))
                .draw()
                .map_err(e)?;
            for line in &panel.lines {
                let points = decimate(line.t, &line.y, panel_px);
                let color = line.style.color();
                let style = color.stroke_width(2);
                match line.style {
                    Style::Flexible => chart
                        .draw_series(LineSeries::new(points, style))
                        .map_err(e)?
                        .label(line.style.label())
                        .legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(2))
                        }),
                    Style::Rigid => chart
                        .draw_series(DashedLineSeries::new(points, 9, 6, style))
                        .map_err(e)?
                        .label(line.style.label())
                        .legend(move |(x, y)| {
                            DashedPathElement::new(
                                vec![(x, y), (x + 24, y)],
                                7,
                                4,
                                color.stroke_width(2),
                            )
                        }),
                };
            }
            if panel.lines.len() > 1 {
                chart
                    .configure_series_labels()
                    .label_font((FONT, 16))
                    .background_style(WHITE.mix(0.85))
                    .border_style(RGBColor(150, 150, 150))
                    .position(SeriesLabelPosition::UpperRight)
                    .draw()
                    .map_err(e)?;
            }
        }
        root.present().map_err(e)
    }
}

fn with_ext(stem: &Path, ext: &str) -> PathBuf {
    let mut s = stem.as_os_str().to_owned();
    s.push(".");
    s.push(ext);
    PathBuf::from(s)
}

/// Tick label: enough decimals for the axis span, scientific for very small or large values.
fn tick(v: f64, span: f64) -> String {
    let span = if span > 0.0 && span.is_finite() {
        span
    } else {
        1.0
    };
    let v = if v.abs() < span * 1e-9 { 0.0 } else { v };
    let mag = v.abs().max(span);
    if !(1e-3..1e5).contains(&mag) {
        if v == 0.0 {
            return "0".into();
        }
        return format!("{v:.2e}");
    }
    let decimals = (-(span / 10.0).log10().floor()).clamp(0.0, 6.0) as usize;
    format!("{v:.decimals$}")
}

/// The points of a line, without non-finite samples, reduced for drawing: when there are many
/// more samples than pixels, each of about `pixels` time buckets keeps its first, smallest,
/// largest and last sample (in time order), so the drawn envelope is that of all samples.
fn decimate(t: &[f64], y: &[f64], pixels: usize) -> Vec<(f64, f64)> {
    let finite = |i: &usize| t[*i].is_finite() && y[*i].is_finite();
    let n = t.len().min(y.len());
    if n <= 4 * pixels {
        return (0..n).filter(finite).map(|i| (t[i], y[i])).collect();
    }
    let (t0, t1) = (t[0], t[n - 1]);
    let width = (t1 - t0) / pixels as f64;
    let mut out = Vec::with_capacity(4 * pixels + 4);
    let mut i = 0;
    while i < n {
        let bucket = if width > 0.0 {
            ((t[i] - t0) / width).floor()
        } else {
            0.0
        };
        let mut j = i;
        let (mut lo, mut hi) = (None::<usize>, None::<usize>);
        let (mut first, mut last) = (None::<usize>, None::<usize>);
        while j < n
            && (width <= 0.0 || ((t[j] - t0) / width).floor() == bucket || !t[j].is_finite())
        {
            if finite(&j) {
                first.get_or_insert(j);
                last = Some(j);
                if lo.is_none_or(|k| y[j] < y[k]) {
                    lo = Some(j);
                }
                if hi.is_none_or(|k| y[j] > y[k]) {
                    hi = Some(j);
                }
            }
            j += 1;
        }
        let mut keep: Vec<usize> = [first, lo, hi, last].into_iter().flatten().collect();
        keep.sort_unstable();
        keep.dedup();
        out.extend(keep.into_iter().map(|k| (t[k], y[k])));
        i = j.max(i + 1);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_is_exact_for_quadratics_on_uneven_grids() {
        let t: Vec<f64> = (0..40)
            .map(|i| 0.01 * i as f64 + 0.003 * (i as f64).sin())
            .collect();
        let x: Vec<f64> = t.iter().map(|t| 1.5 - 2.0 * t + 7.0 * t * t).collect();
        for (d, t) in rate(&t, &x).iter().zip(&t) {
            assert!((d - (-2.0 + 14.0 * t)).abs() < 1e-9, "{d} at {t}");
        }
    }

    #[test]
    fn decimation_keeps_the_envelope() {
        let t: Vec<f64> = (0..100_000).map(|i| i as f64 * 1e-4).collect();
        let y: Vec<f64> = t.iter().map(|t| (200.0 * t).sin()).collect();
        let p = decimate(&t, &y, 500);
        assert!(p.len() <= 4 * 501);
        let max = p.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
        let min = p.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
        assert!(max > 0.9999 && min < -0.9999);
        assert!(p.windows(2).all(|w| w[0].0 < w[1].0));
        assert_eq!(p.first().unwrap().0, 0.0);
        assert_eq!(p.last().unwrap().0, t[t.len() - 1]);
    }

    #[test]
    fn ticks_are_short() {
        assert_eq!(tick(0.3, 1.0), "0.3");
        assert_eq!(tick(0.25, 0.5), "0.25");
        assert_eq!(tick(2.0, 10.0), "2");
        assert_eq!(tick(1e-4, 1e-3), "0.0001");
        assert_eq!(tick(2e-5, 1e-4), "2.00e-5");
        assert_eq!(tick(1e-17, 1.0), "0.0");
    }
}
