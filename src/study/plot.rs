//! Figures of a sweep (`DIR/figures/<name>.svg` and `.png`), drawn with
//! plotters; the text uses DejaVu Sans embedded in the binary (the `dejavu`
//! crate), so nothing is needed from the system.
//!
//! What a reviewer asks of a figure is done here rather than left to the
//! plotting crate's defaults: log axes get a tick at every decade (and
//! labelled 2 and 5 ticks where they span under two decades), legends sit
//! beside the plot, not on the data, keys are shown by their physical names
//! and units, error bars have caps and a caption line says what they are,
//! zeros on a log axis and laminar points are marked rather than dropped, and
//! titles carry the values the figure holds fixed, taken from the cases run.

use crate::study::sweep::{
    point_stats, FigureKind, FigureSpec, PointStats, Row, Status, Sweep, SweepMode,
};
use crate::study::text::Kerned;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

type Res = Result<(), Box<dyn std::error::Error>>;

pub(crate) const FONT: &str = "sans-serif";

pub(crate) fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        for style in [FontStyle::Normal, FontStyle::Bold] {
            let bytes = match style {
                FontStyle::Bold => dejavu::sans::bold(),
                _ => dejavu::sans::regular(),
            };
            // The embedded font is valid; a failure here would leave text undrawn.
            let _ = plotters::style::register_font(FONT, style, bytes);
        }
    });
}

/// Colour-blind-safe palette (Okabe & Ito), then greys.
const COLOURS: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
    RGBColor(240, 228, 66),
];

pub fn colour(i: usize) -> RGBColor {
    COLOURS[i % COLOURS.len()]
}

// ---------------------------------------------------------------------------
// Human names of case keys.

/// How a case key is shown: a name, a symbol, the unit shown and the
/// conversion from the SI value (shown = value * scale + offset).
#[derive(Debug, Clone, PartialEq)]
pub struct KeyName {
    pub name: String,
    pub symbol: String,
    pub unit: String,
    pub scale: f64,
    pub offset: f64,
}

impl KeyName {
    /// An axis label: "gas velocity v (m/s)".
    pub fn label(&self) -> String {
        let mut s = self.name.clone();
        if !self.symbol.is_empty() {
            s.push(' ');
            s.push_str(&self.symbol);
        }
        if !self.unit.is_empty() {
            s.push_str(&format!(" ({})", self.unit));
        }
        s
    }

    /// A value with its unit: "v = 2 m/s", "T = 20 °C".
    pub fn value(&self, v: &serde_json::Value) -> String {
        let who = if self.symbol.is_empty() {
            &self.name
        } else {
            &self.symbol
        };
        match v.as_f64() {
            Some(x) => {
                let shown = number(x * self.scale + self.offset);
                if self.unit.is_empty() || self.unit == "-" {
                    format!("{who} = {shown}")
                } else {
                    format!("{who} = {shown} {}", self.unit)
                }
            }
            None => format!("{who} = {}", crate::study::sweep::cell(v)),
        }
    }
}

/// The human name of a dotted case key; keys not in the table are named
/// from their last part, its unit suffix turned into a unit.
pub fn key_name(key: &str) -> KeyName {
    let k = |name: &str, symbol: &str, unit: &str, scale: f64, offset: f64| KeyName {
        name: name.into(),
        symbol: symbol.into(),
        unit: unit.into(),
        scale,
        offset,
    };
    match key {
        "particles.diameter_m" => k("initial diameter", "dₚᵢ", "μm", 1e6, 0.0),
        "particles.count" => k("initial particle number", "Nₚᵢ", "", 1.0, 0.0),
        "particles.density_kg_m3" => k("particle density", "ρₚ", "kg/m³", 1.0, 0.0),
        "gas.velocity_m_s" => k("gas velocity", "v", "m/s", 1.0, 0.0),
        "gas.temperature_k" => k("gas temperature", "T", "°C", 1.0, -273.15),
        "gas.pressure_pa" => k("gas pressure", "p", "kPa", 1e-3, 0.0),
        "domain.edge_m" => k("box edge", "L", "mm", 1e3, 0.0),
        "run.dt_s" => k("time step", "Δt", "s", 1.0, 0.0),
        "run.end_time_s" => k("end time", "t_end", "s", 1.0, 0.0),
        "run.seed" => k("seed", "", "", 1.0, 0.0),
        "collision.detection" => k("collision detection", "", "", 1.0, 0.0),
        "collision.hamaker_j" => k("Hamaker constant", "A", "J", 1.0, 0.0),
        "collision.restitution" => k("restitution coefficient", "e", "", 1.0, 0.0),
        "collision.friction" => k("friction coefficient", "μ", "", 1.0, 0.0),
        "turbulence.k_m2_s2" => k("turbulent kinetic energy", "k", "m²/s²", 1.0, 0.0),
        "turbulence.epsilon_m2_s3" => k("dissipation rate", "ε", "m²/s³", 1.0, 0.0),
        "motion.velocity_std_m_s" => k("velocity spread", "σᵥ", "m/s", 1.0, 0.0),
        _ => {
            let last = key.rsplit('.').next().unwrap_or(key);
            let units: [(&str, &str); 12] = [
                ("_m2_s2", "m²/s²"),
                ("_m2_s3", "m²/s³"),
                ("_m2_s", "m²/s"),
                ("_kg_m3", "kg/m³"),
                ("_pa_s", "Pa s"),
                ("_m_s", "m/s"),
                ("_pa", "Pa"),
                ("_j", "J"),
                ("_k", "K"),
                ("_m", "m"),
                ("_s", "s"),
                ("_kg", "kg"),
            ];
            let (stem, unit) = units
                .iter()
                .find_map(|(suffix, unit)| last.strip_suffix(suffix).map(|s| (s, *unit)))
                .unwrap_or((last, ""));
            k(&stem.replace('_', " "), "", unit, 1.0, 0.0)
        }
    }
}

/// The shown x of a figure: its label, scale and offset (the spec's, else the key's).
fn x_axis(f: &FigureSpec) -> KeyName {
    let mut n = key_name(f.x.as_deref().unwrap_or(""));
    if let Some(s) = f.x_scale {
        n.scale = s;
    }
    if let Some(o) = f.x_offset {
        n.offset = o;
    }
    if !f.x_label.is_empty() {
        n.name = f.x_label.clone();
        n.symbol.clear();
        n.unit.clear();
    }
    n
}

/// A number written briefly: `2`, `0.15`, `5e-4`.
pub fn number(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (0.1..1e6).contains(&a) {
        let s = format!("{v:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        // Four significant digits (fixed decimals would drop those of 0.00152).
        sci_trim(&format!("{v:.3e}"))
    }
}

fn sci_trim(t: &str) -> String {
    match t.split_once('e') {
        Some((m, e)) => {
            let m = m.trim_end_matches('0').trim_end_matches('.');
            let e: i32 = e.parse().unwrap_or(0);
            if e == 0 {
                m.to_string()
            } else if e > -4 && e < 0 {
                // 0.0015 reads better than 1.5e-3.
                let v: f64 = format!("{m}e{e}").parse().unwrap_or(0.0);
                let s = format!("{:.6}", v);
                s.trim_end_matches('0').trim_end_matches('.').to_string()
            } else {
                format!("{m}e{e}")
            }
        }
        None => t.to_string(),
    }
}

// ---------------------------------------------------------------------------
// Axes.

/// One axis, in drawing coordinates (log10 of the value on a log axis).
#[derive(Debug, Clone)]
pub struct Axis {
    pub log: bool,
    pub lo: f64,
    pub hi: f64,
    /// Labelled ticks (drawing coordinates).
    pub major: Vec<f64>,
    /// Unlabelled minor ticks.
    pub minor: Vec<f64>,
}

/// Ticks of a log axis over [lo, hi] (log10 values): every decade; where the
/// axis spans under three decades also 2 and 5 (labelled), under one decade
/// every integer multiple (labelled); the remaining multiples as minor ticks
/// while the span is under seven decades.
pub fn log_ticks(lo: f64, hi: f64) -> (Vec<f64>, Vec<f64>) {
    let span = hi - lo;
    let labelled: &[u32] = if span < 1.0 {
        &[1, 2, 3, 4, 5, 6, 7, 8, 9]
    } else if span < 3.0 {
        &[1, 2, 5]
    } else {
        &[1]
    };
    let (mut major, mut minor) = (Vec::new(), Vec::new());
    let first = lo.floor() as i32;
    let last = hi.ceil() as i32;
    for e in first..=last {
        for m in 1..=9u32 {
            let t = e as f64 + (m as f64).log10();
            if t < lo - 1e-9 || t > hi + 1e-9 {
                continue;
            }
            if labelled.contains(&m) {
                major.push(t);
            } else if span < 7.0 {
                minor.push(t);
            }
        }
    }
    (major, minor)
}

/// Ticks of a linear axis: steps of 1, 2 or 5 times a power of ten, about six of them.
pub fn linear_ticks(lo: f64, hi: f64) -> (Vec<f64>, f64) {
    let raw = (hi - lo).abs() / 6.0;
    if raw <= 0.0 || !raw.is_finite() {
        return (vec![lo], 1.0);
    }
    let p = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * p)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * p);
    let mut ticks = Vec::new();
    let mut k = (lo / step).ceil();
    while k * step <= hi + step * 1e-9 {
        let t = k * step;
        ticks.push(if t.abs() < step * 1e-9 { 0.0 } else { t });
        k += 1.0;
    }
    (ticks, step)
}

impl Axis {
    /// An axis over the values given (non-positive ones ignored on a log axis).
    pub fn fit(values: impl Iterator<Item = f64>, log: bool, from_zero: bool) -> Axis {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in values.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
            let t = if log { v.log10() } else { v };
            lo = lo.min(t);
            hi = hi.max(t);
        }
        if !lo.is_finite() {
            (lo, hi) = if log { (-1.0, 1.0) } else { (0.0, 1.0) };
        }
        if from_zero && !log {
            lo = lo.min(0.0);
        }
        if hi - lo <= 0.0 && from_zero && !log && hi == 0.0 {
            (lo, hi) = (0.0, 1.0);
        } else if hi - lo <= 0.0 {
            let pad = if log {
                0.3
            } else if lo == 0.0 {
                1.0
            } else {
                lo.abs() * 0.1
            };
            (lo, hi) = (lo - pad, hi + pad);
        } else {
            let pad = 0.05 * (hi - lo);
            hi += pad;
            if !(from_zero && !log && lo == 0.0) {
                lo -= pad;
            }
        }
        Axis::new(lo, hi, log)
    }

    pub fn new(lo: f64, hi: f64, log: bool) -> Axis {
        let (major, minor) = if log {
            log_ticks(lo, hi)
        } else {
            (linear_ticks(lo, hi).0, Vec::new())
        };
        Axis {
            log,
            lo,
            hi,
            major,
            minor,
        }
    }

    /// The drawing coordinate of a value; `None` for a non-positive value on a log axis.
    pub fn at(&self, v: f64) -> Option<f64> {
        if !v.is_finite() || (self.log && v <= 0.0) {
            None
        } else if self.log {
            Some(v.log10())
        } else {
            Some(v)
        }
    }

    /// The label of a tick.
    pub fn label(&self, t: f64) -> String {
        if !self.log {
            let step = linear_ticks(self.lo, self.hi).1;
            let big = self.lo.abs().max(self.hi.abs());
            if big >= 1e5 || (big < 1e-2 && big > 0.0) {
                // Each tick in its own power of ten, so that the last of
                // 2e4 ... 1e5 reads 10⁵, not 10×10⁴.
                if t == 0.0 {
                    return "0".into();
                }
                let e = (t.abs().log10() + 1e-9).floor() as i32;
                let m = t / 10f64.powi(e);
                return if (m - 1.0).abs() < 1e-9 {
                    format!("10{}", superscript(&e.to_string()))
                } else {
                    format!("{}×10{}", number(m), superscript(&e.to_string()))
                };
            }
            let decimals = (-step.log10().floor()).max(0.0) as usize;
            return format!("{t:.decimals$}");
        }
        let e = (t + 1e-9).floor();
        let m = 10f64.powf(t - e).round() as i64;
        let e = e as i32;
        let v = m as f64 * 10f64.powi(e);
        // Plain numbers when every tick of the axis reads well so, else powers of ten.
        if self.lo >= -2.0 - 1e-9 && self.hi < 4.0 {
            number(v)
        } else if m == 1 {
            format!("10{}", superscript(&e.to_string()))
        } else {
            format!("{m}×10{}", superscript(&e.to_string()))
        }
    }

    pub(crate) fn coord(&self) -> TickedAxis {
        TickedAxis(self.clone())
    }
}

/// An axis as a plotters coordinate: linear in drawing coordinates, with
/// exactly our ticks (bold: labelled; light: minor).
pub(crate) struct TickedAxis(pub(crate) Axis);

impl Ranged for TickedAxis {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let a = &self.0;
        let f = (v - a.lo) / (a.hi - a.lo);
        limit.0 + (f * (limit.1 - limit.0) as f64).round() as i32
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.0.minor.clone()
        } else {
            self.0.major.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.0.lo..self.0.hi
    }
}

// ---------------------------------------------------------------------------
// Figures.

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Style {
    /// Markers joined by lines.
    Line,
    /// Markers only.
    Scatter,
    /// A histogram outline over bins of the given width, centred on the x values.
    Steps(f64),
    /// A dashed black curve without markers (a fit).
    Dashed,
}

/// A point: x, y, the ends of its error bar (NaN: none), laminar flow there.
#[derive(Debug, Clone, Copy)]
pub struct Pt {
    pub x: f64,
    pub y: f64,
    pub lo: f64,
    pub hi: f64,
    pub laminar: bool,
}

impl Pt {
    /// A point with a bar of +-sd (none where sd is NaN or 0).
    pub fn new(x: f64, y: f64, sd: f64) -> Pt {
        let sd = if sd.is_finite() && sd > 0.0 {
            sd
        } else {
            f64::NAN
        };
        Pt {
            x,
            y,
            lo: y - sd,
            hi: y + sd,
            laminar: false,
        }
    }

    /// A pooled value and its 95 % interval (none: an undefined point).
    pub fn pooled(x: f64, pooled: Option<(f64, [f64; 2])>) -> Pt {
        let (y, [lo, hi]) = pooled.unwrap_or((f64::NAN, [f64::NAN; 2]));
        Pt {
            x,
            y,
            lo,
            hi,
            laminar: false,
        }
    }

    fn has_bar(&self) -> bool {
        self.hi.is_finite() && self.lo.is_finite() && self.hi > self.lo
    }
}

#[derive(Debug, Clone)]
pub struct Series {
    pub label: String,
    pub points: Vec<Pt>,
    pub style: Style,
    /// Index into the palette and the marker shapes.
    pub colour: usize,
    pub marker: usize,
}

/// One plot of a figure.
#[derive(Debug, Clone)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub log_x: bool,
    pub log_y: bool,
    /// A linear y axis starts at 0.
    pub y_from_zero: bool,
    pub series: Vec<Series>,
    /// Axis ranges shared with other panels (small multiples); else fitted to the data.
    pub x_axis: Option<Axis>,
    pub y_axis: Option<Axis>,
    /// Drawn in light grey behind the series, for comparison (small multiples).
    pub reference: Option<Series>,
}

impl Panel {
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Panel {
        Panel {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            log_x: false,
            log_y: false,
            y_from_zero: false,
            series: Vec::new(),
            x_axis: None,
            y_axis: None,
            reference: None,
        }
    }

    pub(crate) fn axes(&self) -> (Axis, Axis) {
        let pts = || {
            self.series
                .iter()
                .chain(self.reference.iter())
                .flat_map(|s| s.points.iter())
        };
        let x = self.x_axis.clone().unwrap_or_else(|| {
            let half = |s: &Series| match s.style {
                Style::Steps(w) => w / 2.0,
                _ => 0.0,
            };
            let xs = self.series.iter().flat_map(|s| {
                s.points
                    .iter()
                    .flat_map(move |p| [p.x - half(s), p.x + half(s)])
            });
            Axis::fit(xs, self.log_x, false)
        });
        let y = self.y_axis.clone().unwrap_or_else(|| {
            let ys = pts().flat_map(|p| {
                if p.has_bar() {
                    [p.y, p.lo, p.hi]
                } else {
                    [p.y; 3]
                }
            });
            Axis::fit(ys, self.log_y, self.y_from_zero)
        });
        (x, y)
    }

    /// Whether a point is drawn at the bottom of the axis: a zero (or
    /// negative) on a log y axis.
    fn at_floor(&self, p: &Pt) -> bool {
        self.log_y && p.y.is_finite() && p.y <= 0.0
    }
}

/// A whole figure: a title, panels in a grid, caption lines below, its size.
#[derive(Debug, Clone)]
pub struct Figure {
    pub title: String,
    pub panels: Vec<Panel>,
    pub columns: usize,
    pub caption: Vec<String>,
    /// Size of one panel, inches, and the resolution.
    pub panel_in: (f64, f64),
    pub dpi: f64,
}

impl Figure {
    /// Pixel size of the whole figure.
    pub fn size_px(&self) -> (u32, u32) {
        let cols = self.columns.clamp(1, self.panels.len().max(1));
        let rows = self.panels.len().div_ceil(cols).max(1);
        let w = (cols as f64 * self.panel_in.0 * self.dpi).round() as u32;
        let h = (rows as f64 * self.panel_in.1 * self.dpi + self.title_px() * 2.2).round() as u32
            + self.caption_px();
        (w, h)
    }

    fn pt(&self, points: f64) -> f64 {
        pt(self.dpi, points)
    }

    fn title_px(&self) -> f64 {
        self.pt(13.0)
    }

    fn caption_px(&self) -> u32 {
        let lines = self.caption_lines().len();
        if lines == 0 {
            0
        } else {
            (self.pt(9.0) * (1.5 * lines as f64 + 1.0)).round() as u32
        }
    }

    /// The caption wrapped to the figure's width (DejaVu Sans averages about
    /// 0.55 em a character).
    fn caption_lines(&self) -> Vec<String> {
        let cols = self.columns.clamp(1, self.panels.len().max(1));
        let width = cols as f64 * self.panel_in.0 * self.dpi - self.pt(20.0);
        let max = ((width / (0.55 * self.pt(9.0))) as usize).max(20);
        let mut out = Vec::new();
        for line in &self.caption {
            let mut current = String::new();
            for word in line.split(' ') {
                if !current.is_empty() && current.chars().count() + 1 + word.chars().count() > max {
                    out.push(std::mem::take(&mut current));
                    current.push_str("    ");
                } else if !current.is_empty() {
                    current.push(' ');
                }
                current.push_str(word);
            }
            out.push(current);
        }
        out
    }
}

pub(crate) type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<TickedAxis, TickedAxis>>;

/// Pixels of `points` at `dpi`.
pub(crate) fn pt(dpi: f64, points: f64) -> f64 {
    points * dpi / 72.0
}

/// Where the frames of charts differ between pictures.
pub(crate) struct FrameStyle {
    /// Room for the y tick labels, points.
    pub y_label_area_pt: f64,
    /// Grid lines at the labelled ticks, and between them.
    pub bold_grid: ShapeStyle,
    pub light_grid: ShapeStyle,
    /// The axis lines and the tick marks' length, points (None: plotters' own).
    pub axes: Option<(ShapeStyle, f64)>,
}

/// A chart on `area` at `dpi`: the caption, each axis with its description
/// and labelled ticks, and the grid and axes of `style`.
pub(crate) fn framed_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    caption: &str,
    (xa, x_desc): (&Axis, &str),
    (ya, y_desc): (&Axis, &str),
    dpi: f64,
    style: &FrameStyle,
) -> Result<Chart<'a, DB>, Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    let px = |p: f64| pt(dpi, p);
    let font = (FONT, px(10.0)).into_font();
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (FONT, px(11.0)).into_font())
        .margin(px(8.0) as u32)
        .x_label_area_size(px(34.0) as u32)
        .y_label_area_size(px(style.y_label_area_pt) as u32)
        .build_cartesian_2d(xa.coord(), ya.coord())?;
    let xf = |v: &f64| xa.label(*v);
    let yf = |v: &f64| ya.label(*v);
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(x_desc)
        .y_desc(y_desc)
        .label_style(font.clone())
        .axis_desc_style(font)
        .x_label_formatter(&xf)
        .y_label_formatter(&yf)
        .bold_line_style(style.bold_grid)
        .light_line_style(style.light_grid);
    if let Some((axis, tick_pt)) = style.axes {
        mesh.axis_style(axis)
            .set_all_tick_mark_size(px(tick_pt) as u32);
    }
    mesh.draw()?;
    Ok(chart)
}

/// Markers: circle, square, triangle, diamond, then again.
fn draw_marker<DB: DrawingBackend>(
    chart: &mut Chart<DB>,
    at: (f64, f64),
    shape: usize,
    r: i32,
    style: ShapeStyle,
) -> Res
where
    DB::ErrorType: 'static,
{
    let e = || EmptyElement::at(at);
    match shape % 4 {
        0 => chart.draw_series(std::iter::once(e() + Circle::new((0, 0), r, style)))?,
        1 => chart.draw_series(std::iter::once(
            e() + Rectangle::new([(-r, -r), (r, r)], style),
        ))?,
        2 => chart.draw_series(std::iter::once(
            e() + Polygon::new(vec![(0, -r - 1), (r + 1, r), (-r - 1, r)], style),
        ))?,
        _ => chart.draw_series(std::iter::once(
            e() + Polygon::new(
                vec![(0, -r - 1), (r + 1, 0), (0, r + 1), (-r - 1, 0)],
                style,
            ),
        ))?,
    };
    Ok(())
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel, fig: &Figure) -> Res
where
    DB::ErrorType: 'static,
{
    let px = |points: f64| fig.pt(points);
    let line_w = (px(1.1)).round().max(1.0) as u32;
    let r = px(2.6).round().max(2.0) as i32;
    // The legend goes beside the plot, in a column as wide as its longest entry.
    let legend: Vec<&Series> = p.series.iter().filter(|s| !s.label.is_empty()).collect();
    let legend_font = px(9.0);
    // The legend is as wide as its longest label set in the font (a guess
    // per character left a quarter of the figure empty), plus its sample.
    let legend_style = TextStyle::from((FONT, legend_font).into_font());
    let longest = legend
        .iter()
        .filter_map(|s| area.estimate_text_size(&s.label, &legend_style).ok())
        .map(|(w, _)| w)
        .max()
        .unwrap_or(0);
    let (w, _) = area.dim_in_pixel();
    let legend_w = if legend.is_empty() {
        0
    } else {
        (longest + px(40.0) as u32).min(w * 2 / 5)
    };
    let (plot_area, legend_area) = area.split_horizontally(w - legend_w);
    let (xa, ya) = p.axes();
    let frame = FrameStyle {
        y_label_area_pt: 58.0,
        bold_grid: RGBColor(210, 210, 210).stroke_width(1),
        light_grid: RGBColor(238, 238, 238).stroke_width(1),
        axes: Some((BLACK.stroke_width(1), 3.0)),
    };
    let mut chart = framed_chart(
        &plot_area,
        &p.title,
        (&xa, &p.x_label),
        (&ya, &p.y_label),
        fig.dpi,
        &frame,
    )?;
    let floor = ya.lo;
    let to = |q: &Pt| -> Option<(f64, f64)> {
        let x = xa.at(q.x)?;
        if p.at_floor(q) {
            return Some((x, floor));
        }
        Some((x, ya.at(q.y)?))
    };
    let cap = px(3.5).round() as i32;
    if let Some(reference) = &p.reference {
        let grey = RGBColor(170, 170, 170);
        if let Style::Steps(wd) = reference.style {
            // Filled, so that it reads as the background the series is compared with.
            for outline in step_paths(&reference.points, wd, &xa, &ya) {
                chart.draw_series(std::iter::once(Polygon::new(
                    outline.clone(),
                    grey.mix(0.35).filled(),
                )))?;
                chart.draw_series(std::iter::once(PathElement::new(
                    outline,
                    grey.stroke_width(line_w),
                )))?;
            }
        }
    }
    for s in &p.series {
        let c = colour(s.colour);
        let stroke = c.stroke_width(line_w + 1);
        match s.style {
            Style::Line | Style::Dashed => {
                let pts: Vec<(f64, f64)> = s
                    .points
                    .iter()
                    .filter(|q| !p.at_floor(q))
                    .filter_map(to)
                    .collect();
                if s.style == Style::Dashed {
                    chart.draw_series(DashedLineSeries::new(
                        pts,
                        px(6.0) as u32,
                        px(3.5) as u32,
                        BLACK.stroke_width(line_w + 1),
                    ))?;
                } else {
                    chart.draw_series(LineSeries::new(pts, stroke))?;
                }
            }
            Style::Steps(wd) => {
                for outline in step_paths(&s.points, wd, &xa, &ya) {
                    chart.draw_series(std::iter::once(PathElement::new(
                        outline,
                        c.stroke_width(line_w + 1),
                    )))?;
                }
            }
            Style::Scatter => {}
        }
        // Error bars: a vertical line with a cap at each end.
        for q in s.points.iter().filter(|q| q.has_bar()) {
            let (Some(x), Some(_)) = (xa.at(q.x), to(q)) else {
                continue;
            };
            let hi = ya.at(q.hi);
            let lo = ya.at(q.lo).unwrap_or(floor).max(floor);
            let Some(hi) = hi else { continue };
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(x, lo), (x, hi)],
                c.stroke_width(line_w),
            )))?;
            for end in [lo, hi] {
                chart.draw_series(std::iter::once(
                    EmptyElement::at((x, end))
                        + PathElement::new(vec![(-cap, 0), (cap, 0)], c.stroke_width(line_w)),
                ))?;
            }
        }
        if matches!(s.style, Style::Line | Style::Scatter) {
            for q in &s.points {
                let Some(at) = to(q) else { continue };
                if q.laminar {
                    chart.draw_series(std::iter::once(
                        EmptyElement::at(at)
                            + Circle::new((0, 0), 2 * r + 2, BLACK.stroke_width(line_w)),
                    ))?;
                }
                if p.at_floor(q) {
                    // A zero on a log axis: an open downward triangle on the axis.
                    chart.draw_series(std::iter::once(
                        EmptyElement::at(at)
                            + Polygon::new(
                                vec![(-r - 2, -2 * r - 3), (r + 2, -2 * r - 3), (0, -1)],
                                c.mix(0.25).filled(),
                            )
                            + PathElement::new(
                                vec![
                                    (-r - 2, -2 * r - 3),
                                    (r + 2, -2 * r - 3),
                                    (0, -1),
                                    (-r - 2, -2 * r - 3),
                                ],
                                c.stroke_width(line_w),
                            ),
                    ))?;
                    continue;
                }
                draw_marker(&mut chart, at, s.marker, r, c.filled())?;
            }
        }
    }
    // The legend.
    if !legend.is_empty() {
        let line_h = (legend_font * 1.6) as i32;
        let top = px(30.0) as i32;
        let x0 = px(4.0) as i32;
        let sample = px(22.0) as i32;
        let text = TextStyle::from((FONT, legend_font).into_font())
            .pos(Pos::new(HPos::Left, VPos::Center));
        for (k, s) in legend.iter().enumerate() {
            let y = top + k as i32 * line_h;
            let c = colour(s.colour);
            match s.style {
                Style::Dashed => {
                    let mut x = x0;
                    while x < x0 + sample {
                        legend_area.draw(&PathElement::new(
                            vec![(x, y), ((x + 6).min(x0 + sample), y)],
                            BLACK.stroke_width(line_w + 1),
                        ))?;
                        x += 10;
                    }
                }
                Style::Steps(_) | Style::Line => {
                    legend_area.draw(&PathElement::new(
                        vec![(x0, y), (x0 + sample, y)],
                        c.stroke_width(line_w + 1),
                    ))?;
                }
                Style::Scatter => {}
            }
            if matches!(s.style, Style::Line | Style::Scatter) {
                let m: DynElement<DB, (i32, i32)> = match s.marker % 4 {
                    0 => Circle::new((x0 + sample / 2, y), r, c.filled()).into_dyn(),
                    1 => Rectangle::new(
                        [(x0 + sample / 2 - r, y - r), (x0 + sample / 2 + r, y + r)],
                        c.filled(),
                    )
                    .into_dyn(),
                    2 => Polygon::new(
                        vec![
                            (x0 + sample / 2, y - r - 1),
                            (x0 + sample / 2 + r + 1, y + r),
                            (x0 + sample / 2 - r - 1, y + r),
                        ],
                        c.filled(),
                    )
                    .into_dyn(),
                    _ => Polygon::new(
                        vec![
                            (x0 + sample / 2, y - r - 1),
                            (x0 + sample / 2 + r + 1, y),
                            (x0 + sample / 2, y + r + 1),
                            (x0 + sample / 2 - r - 1, y),
                        ],
                        c.filled(),
                    )
                    .into_dyn(),
                };
                legend_area.draw(&m)?;
            }
            legend_area.draw_text(&s.label, &text, (x0 + sample + px(6.0) as i32, y))?;
        }
    }
    Ok(())
}

/// The outline of a histogram over bins of width `w` centred on the points;
/// an empty bin (zero count on a log axis) drops to the axis floor.
/// The outlines of a histogram of bins of width `w`, one per run of
/// adjacent non-empty bins, each rising from the axis and falling back to
/// it: empty bins (missing, or zero on a log axis) are not drawn, so that
/// they do not run as a line along the bottom of the plot.
fn step_paths(points: &[Pt], w: f64, xa: &Axis, ya: &Axis) -> Vec<Vec<(f64, f64)>> {
    let mut paths: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut path: Vec<(f64, f64)> = Vec::new();
    let mut last_hi = f64::NAN;
    let close = |path: &mut Vec<(f64, f64)>, paths: &mut Vec<Vec<(f64, f64)>>, at: f64| {
        if !path.is_empty() {
            path.push((at, ya.lo));
            paths.push(std::mem::take(path));
        }
    };
    for q in points {
        let (Some(a), Some(b), Some(y)) = (
            xa.at(q.x - w / 2.0),
            xa.at(q.x + w / 2.0),
            ya.at(q.y).filter(|_| !(ya.log && q.y <= 0.0)),
        ) else {
            close(&mut path, &mut paths, last_hi);
            continue;
        };
        let y = y.max(ya.lo);
        // A gap between bins is an empty bin: the outline ends there.
        if last_hi.is_finite() && (a - last_hi).abs() > 1e-9 * (a.abs() + 1.0) {
            close(&mut path, &mut paths, last_hi);
        }
        if path.is_empty() {
            path.push((a, ya.lo));
        }
        path.push((a, y));
        path.push((b, y));
        last_hi = b;
    }
    close(&mut path, &mut paths, last_hi);
    paths
}

fn draw_figure<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, fig: &Figure) -> Res
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let root = root.titled(&fig.title, (FONT, fig.title_px()).into_font())?;
    let (_, h) = root.dim_in_pixel();
    let caption_h = fig.caption_px();
    let (main, caption) = root.split_vertically(h - caption_h);
    let cols = fig.columns.clamp(1, fig.panels.len().max(1));
    let rows = fig.panels.len().div_ceil(cols).max(1);
    let areas = main.split_evenly((rows, cols));
    for (a, p) in areas.iter().zip(&fig.panels) {
        draw_panel(a, p, fig)?;
    }
    let style = TextStyle::from((FONT, fig.pt(9.0)).into_font());
    for (k, line) in fig.caption_lines().iter().enumerate() {
        let y = (fig.pt(9.0) * (0.3 + 1.5 * k as f64)) as i32;
        caption.draw_text(line, &style, (fig.pt(10.0) as i32, y))?;
    }
    main.present()?;
    Ok(())
}

/// Draws a figure into `<stem>.svg` and `<stem>.png`.
pub fn render(stem: &Path, fig: &Figure) -> Result<Vec<PathBuf>, String> {
    register_font();
    let size = fig.size_px();
    let svg = stem.with_extension("svg");
    let png = stem.with_extension("png");
    draw_figure(SVGBackend::new(&svg, size).into_drawing_area(), fig)
        .map_err(|e| format!("cannot draw {}: {e}", svg.display()))?;
    draw_figure(
        Kerned(BitMapBackend::new(&png, size)).into_drawing_area(),
        fig,
    )
    .map_err(|e| format!("cannot draw {}: {e}", png.display()))?;
    Ok(vec![svg, png])
}

// ---------------------------------------------------------------------------
// From a sweep to figures.

/// The points of a figure about key `x`: (series label, x raw value, stats),
/// keeping in a one-at-a-time sweep only points with the other keys at base.
fn select<'a>(
    sweep: &Sweep,
    stats: &'a [PointStats],
    f: &FigureSpec,
) -> Vec<(String, serde_json::Value, &'a PointStats)> {
    let xi = f.x.as_deref().and_then(|k| sweep.key_index(k));
    let si = f.series.as_deref().and_then(|k| sweep.key_index(k));
    let mut out = Vec::new();
    for p in stats.iter().filter(|p| p.ok > 0) {
        let values = &sweep.cases[p.first_case].values;
        let mut label = Vec::new();
        let mut keep = true;
        for (k, value) in values.iter().enumerate().take(sweep.varied) {
            if Some(k) == xi {
                continue;
            }
            let at_base = same(value, &sweep.base_values[k]);
            if Some(k) == si || sweep.spec.mode == SweepMode::Product {
                label.push(key_name(&sweep.keys[k]).value(value));
            } else if !at_base {
                keep = false;
            }
        }
        if keep {
            let xv = xi.map_or(serde_json::Value::Null, |i| values[i].clone());
            out.push((label.join(", "), xv, p));
        }
    }
    out
}

fn same(a: &serde_json::Value, b: &serde_json::Value) -> bool {
    match (a.as_f64(), b.as_f64()) {
        (Some(x), Some(y)) => x == y,
        _ => a == b,
    }
}

/// The values a figure holds fixed, from the cases run: the headline keys of
/// the model (d_pi, N_pi, v, T, and the detection when not the default) that
/// are neither the figure's x nor a series key nor varied with them.
pub fn fixed_values(sweep: &Sweep, f: &FigureSpec) -> Vec<String> {
    let Some(first) = sweep.cases.first() else {
        return Vec::new();
    };
    let Ok(case) = serde_json::to_value(&first.case) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for key in [
        "particles.diameter_m",
        "particles.count",
        "gas.velocity_m_s",
        "gas.temperature_k",
    ] {
        if f.x.as_deref() == Some(key) || f.series.as_deref() == Some(key) {
            continue;
        }
        let value = match sweep.key_index(key) {
            // Varied in a product sweep, or linked to a varied key: not fixed.
            Some(i) if i >= sweep.varied || sweep.spec.mode == SweepMode::Product => continue,
            // Fig. 9 gathers every point: no varied key is fixed there.
            Some(_) if f.kind == FigureKind::Stokes => continue,
            Some(i) => sweep.base_values[i].clone(),
            None => match crate::study::sweep::json_at(&case, key) {
                Some(v) => v.clone(),
                None => continue,
            },
        };
        out.push(key_name(key).value(&value));
    }
    out
}

/// What made a figure's cases beyond its fixed values, for its title: the
/// motion model and the detection mode (where the sweep does not vary
/// them: rates differ by orders of magnitude between models), and every key
/// linked to a varied one, with the range it was moved over.
pub fn made_with(sweep: &Sweep, f: &FigureSpec) -> Vec<String> {
    let Some(case) = sweep
        .cases
        .first()
        .and_then(|c| serde_json::to_value(&c.case).ok())
    else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for (key, what) in [
        ("motion.model", "motion"),
        ("collision.detection", "detection"),
    ] {
        let varied = sweep.key_index(key).is_some() || f.series.as_deref() == Some(key);
        if let (false, Some(v)) = (varied, crate::study::sweep::json_at(&case, key)) {
            out.push(format!("{} {what}", crate::study::sweep::cell(v)));
        }
    }
    for (i, key) in sweep.keys.iter().enumerate().skip(sweep.varied) {
        let name = key_name(key);
        let shown: Vec<f64> = sweep
            .cases
            .iter()
            .filter_map(|c| c.values[i].as_f64())
            .map(|x| x * name.scale + name.offset)
            .collect();
        let (lo, hi) = shown
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
                (lo.min(x), hi.max(x))
            });
        let who = if name.symbol.is_empty() {
            name.name.clone()
        } else {
            name.symbol.clone()
        };
        let unit = if name.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", name.unit)
        };
        if lo.is_finite() && lo < hi {
            out.push(format!(
                "{who} linked, {} → {}{unit}",
                number(lo),
                number(hi)
            ));
        } else {
            out.push(format!("{who} linked"));
        }
    }
    out
}

/// The caption line naming the overrides every case of a sweep ran with:
/// the file's `set`, then the command line's `--set`.
fn overrides_line(sweep: &Sweep) -> String {
    let base = sweep
        .spec
        .base
        .file_name()
        .map_or(String::new(), |n| n.to_string_lossy().into_owned());
    let mut parts = Vec::new();
    if !sweep.spec.set.is_empty() {
        parts.push(format!(
            "set = [{}] from the sweep file",
            sweep.spec.set.join(", ")
        ));
    }
    if !sweep.extra_set.is_empty() {
        parts.push(format!(
            "--set {} from the command line",
            sweep.extra_set.join(" --set ")
        ));
    }
    if parts.is_empty() {
        format!("Cases: {base} with the varied keys only (no overrides).")
    } else {
        format!("Cases: {base} with {}.", parts.join(" and "))
    }
}

fn title(sweep: &Sweep, f: &FigureSpec, default: &str, extra: &str) -> String {
    let head = if f.title.is_empty() {
        default.to_string()
    } else {
        f.title.clone()
    };
    let fixed = fixed_values(sweep, f);
    let made = made_with(sweep, f);
    let mut parts = Vec::new();
    if !extra.is_empty() {
        parts.push(extra.to_string());
    }
    if !fixed.is_empty() {
        parts.push(fixed.join(", "));
    }
    if !made.is_empty() {
        parts.push(made.join(", "));
    }
    if parts.is_empty() {
        head
    } else {
        format!("{head} ({})", parts.join("; "))
    }
}

/// "3 replicates" or "2-3 replicates" (where some failed).
fn replicates_text(points: &[&PointStats]) -> String {
    let lo = points.iter().map(|p| p.ok).min().unwrap_or(0);
    let hi = points.iter().map(|p| p.ok).max().unwrap_or(0);
    let n = if lo == hi {
        format!("{lo}")
    } else {
        format!("{lo}-{hi}")
    };
    format!("{n} replicate{}", if hi == 1 { "" } else { "s" })
}

/// What a figure's error bars are.
#[derive(Clone, Copy, PartialEq)]
enum Bars {
    /// ±1 sample standard deviation over the replicates.
    Spread,
    /// The pooled 95 % interval of a count or frequency (f_a/f_c: Wilson).
    Pooled,
}

/// The caption lines about error bars, few collisions, zeros and laminar points.
fn caption(fig: &Figure, what: &str, points: &[&PointStats], bars: Bars) -> Vec<String> {
    let mut lines = Vec::new();
    let reps = replicates_text(points);
    let single = points.iter().all(|p| p.ok < 2);
    lines.push(match bars {
        Bars::Spread if single => format!("{what}: one run per point ({reps}): no error bars."),
        Bars::Spread => format!(
            "{what}: mean over {reps} per point (seeds base_seed + r); error bars (capped): ±1 sample standard deviation (n − 1) over the replicates."
        ),
        Bars::Pooled => format!(
            "{what}: pooled over {reps} per point (seeds base_seed + r: total count over total box volume × time); error bars (capped): 95 % interval, exact Poisson of the total count, widened where the runs scatter more than Poisson counts (f_a/f_c: Wilson of summed agglomerations over summed collisions)."
        ),
    });
    let few = points.iter().filter(|p| p.warning.is_some()).count();
    if few > 0 {
        lines.push(format!(
            "{few} point{} with fewer than 30 collisions in all: see the `warning` column of stats.csv for the seeds that would reach ±10 %.",
            if few == 1 { "" } else { "s" }
        ));
    }
    let zeros = fig.panels.iter().any(|p| {
        p.series.iter().any(|s| {
            matches!(s.style, Style::Line | Style::Scatter)
                && s.points.iter().any(|q| p.at_floor(q))
        })
    });
    if zeros {
        lines.push("▽ on the bottom axis: a value of 0, which a log axis cannot show.".into());
    }
    let undefined: usize = fig
        .panels
        .iter()
        .flat_map(|p| p.series.iter())
        .filter(|s| matches!(s.style, Style::Line | Style::Scatter))
        .flat_map(|s| s.points.iter())
        .filter(|q| q.y.is_nan())
        .count();
    if undefined > 0 {
        lines.push(format!(
            "{undefined} point{} without a value (f_a/f_c of a point without collisions) not drawn.",
            if undefined == 1 { "" } else { "s" }
        ));
    }
    let laminar = fig
        .panels
        .iter()
        .any(|p| p.series.iter().any(|s| s.points.iter().any(|q| q.laminar)));
    if laminar {
        lines.push("Ringed points: laminar pipe flow (Re < 2300), where the k-ε turbulence estimate is used outside its range.".into());
    }
    lines
}

fn figure(f: &FigureSpec, title: String, panels: Vec<Panel>, columns: usize) -> Figure {
    Figure {
        title,
        panels,
        columns,
        caption: Vec::new(),
        panel_in: (f.width_in, f.height_in),
        dpi: f.dpi,
    }
}

/// The frequencies figure: f_c, f_a, f_fc against x; and f_a/f_c.
pub fn frequencies_figure(sweep: &Sweep, stats: &[PointStats], f: &FigureSpec) -> Figure {
    let xn = x_axis(f);
    let sel = select(sweep, stats, f);
    let mut groups: BTreeMap<String, Vec<(f64, &PointStats)>> = BTreeMap::new();
    for (label, xv, p) in &sel {
        if let Some(x) = xv.as_f64() {
            groups
                .entry(label.clone())
                .or_default()
                .push((x * xn.scale + xn.offset, p));
        }
    }
    let mut freq = Panel::new("collision frequencies", &xn.label(), "frequency (m⁻³ s⁻¹)");
    freq.log_x = f.log_x;
    freq.log_y = true;
    let mut ratio = Panel::new("agglomeration share f_a/f_c", &xn.label(), "f_a/f_c (-)");
    ratio.log_x = f.log_x;
    ratio.y_from_zero = true;
    let several = groups.len() > 1;
    for (g, (label, mut pts)) in groups.into_iter().enumerate() {
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let prefix = if label.is_empty() {
            String::new()
        } else {
            format!("{label}: ")
        };
        for (m, (metric, name)) in [
            ("f_c_per_m3_s", "f_c, collisions"),
            ("f_a_per_m3_s", "f_a, agglomerations"),
            ("f_fc_per_m3_s", "f_fc, friction collisions"),
        ]
        .into_iter()
        .enumerate()
        {
            freq.series.push(Series {
                label: format!("{prefix}{name}"),
                points: pts
                    .iter()
                    .map(|(x, p)| Pt {
                        laminar: p.laminar,
                        ..Pt::pooled(*x, p.pooled(metric))
                    })
                    .collect(),
                style: Style::Line,
                colour: if several { g } else { m },
                marker: m,
            });
        }
        ratio.series.push(Series {
            // One curve needs no legend: the axis says what it is.
            label: label.clone(),
            points: pts
                .iter()
                .map(|(x, p)| Pt {
                    laminar: p.laminar,
                    ..Pt::pooled(*x, p.pooled("f_a_over_f_c"))
                })
                .collect(),
            style: Style::Line,
            colour: g,
            marker: 0,
        });
    }
    let default = format!("Collision frequencies against {}", xn.name);
    let mut fig = figure(f, title(sweep, f, &default, ""), vec![freq, ratio], 2);
    let used: Vec<&PointStats> = sel.iter().map(|s| s.2).collect();
    fig.caption = caption(&fig, "Points", &used, Bars::Pooled);
    fig
}

/// The final size distribution of a run directory: (end time, bin width um,
/// bin centre um keyed in 1e-6 um -> count).
fn final_distribution(run_dir: &Path) -> Result<(f64, f64, BTreeMap<i64, f64>), String> {
    let path = run_dir.join("size_distribution.csv");
    let mut r = csv::Reader::from_path(&path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let mut rows: Vec<(f64, f64, f64, f64)> = Vec::new();
    for rec in r.deserialize::<(f64, f64, f64, f64)>() {
        rows.push(rec.map_err(|e| format!("{}: {e}", path.display()))?);
    }
    let t_end = rows.iter().map(|r| r.0).fold(f64::NEG_INFINITY, f64::max);
    let width = rows.first().map_or(f64::NAN, |r| r.2 - r.1);
    // Bin centres keyed in units of 1e-6 um, so replicates' bins line up.
    let bins = rows
        .into_iter()
        .filter(|r| r.0 == t_end)
        .map(|r| ((0.5 * (r.1 + r.2) * 1e6).round() as i64, r.3))
        .collect();
    Ok((t_end, width, bins))
}

/// One series per value of `x`: the mean count per bin over replicates at the
/// end time, as steps; more than three series are drawn as small multiples
/// (one panel each, shared axes, the first series in grey behind the others).
/// One log-y panel per series, titled by its label, on axes shared by all,
/// each after the first drawn over the first as a reference: size
/// distributions side by side.
pub(crate) fn small_multiples(series: &[Series], x_label: &str, y_label: &str) -> Vec<Panel> {
    let mut all = Panel::new("", x_label, y_label);
    all.log_y = true;
    all.series = series.to_vec();
    let (xa, ya) = all.axes();
    series
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let mut p = Panel::new(&s.label, x_label, y_label);
            p.log_y = true;
            p.x_axis = Some(xa.clone());
            p.y_axis = Some(ya.clone());
            p.series = vec![Series {
                label: String::new(),
                ..s.clone()
            }];
            if k > 0 {
                p.reference = Some(series[0].clone());
            }
            p
        })
        .collect()
}

pub fn size_figure(
    sweep: &Sweep,
    rows: &[Row],
    stats: &[PointStats],
    f: &FigureSpec,
    out: &Path,
) -> Result<Figure, String> {
    let xn = x_axis(f);
    let sel = select(sweep, stats, f);
    let mut entries: Vec<(f64, String, &PointStats)> = sel
        .iter()
        .map(|(label, xv, p)| {
            let shown = xn.value(xv);
            let l = if label.is_empty() {
                shown
            } else {
                format!("{shown}, {label}")
            };
            (xv.as_f64().unwrap_or(0.0), l, *p)
        })
        .collect();
    entries.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Points of different initial particle numbers are compared as shares
    // of their initial number: absolute counts would differ by N_pi alone.
    let initial = |p: &PointStats| sweep.cases[p.first_case].case.particles.count() as f64;
    let normalise = entries
        .iter()
        .any(|e| initial(e.2) != initial(entries[0].2));
    let mut series = Vec::new();
    let (mut t_end, mut width) = (f64::NAN, f64::NAN);
    for (k, (_, label, p)) in entries.iter().enumerate() {
        let per = if normalise { 1.0 / initial(p) } else { 1.0 };
        let mut bins: BTreeMap<i64, Vec<f64>> = BTreeMap::new();
        let runs: Vec<&Row> = rows
            .iter()
            .filter(|r| r.status == Status::Ok && sweep.cases[r.case].point == p.point)
            .collect();
        for (j, r) in runs.iter().enumerate() {
            let (t, w, dist) = final_distribution(&Sweep::run_dir(out, &sweep.cases[r.case]))?;
            (t_end, width) = (t, w);
            for (b, n) in dist {
                let v = bins.entry(b).or_insert_with(|| vec![0.0; runs.len()]);
                v[j] = n * per;
            }
        }
        series.push(Series {
            label: label.clone(),
            points: bins
                .into_iter()
                .map(|(b, v)| {
                    let (m, s) = crate::study::sweep::mean_std(&v);
                    Pt::new(b as f64 * 1e-6, m, s)
                })
                .collect(),
            style: Style::Steps(width),
            colour: k,
            marker: k,
        });
    }
    for s in &mut series {
        s.style = Style::Steps(width);
    }
    let bin = if width.is_finite() {
        format!("{} μm", number(width))
    } else {
        "size".into()
    };
    let x_label = "diameter d (μm)";
    let y_label = if normalise {
        format!("particles per {bin} bin / Nₚᵢ")
    } else {
        format!("particles per {bin} bin")
    };
    let when = if t_end.is_finite() {
        format!("at t = {} s", number(t_end))
    } else {
        String::new()
    };
    let default = format!("Size distributions, one per {}", xn.name);
    let head = title(sweep, f, &default, &when);
    let used: Vec<&PointStats> = entries.iter().map(|e| e.2).collect();
    let mut fig = if series.len() <= 3 {
        let mut p = Panel::new("", x_label, &y_label);
        p.log_y = true;
        p.series = series;
        figure(f, head, vec![p], 1)
    } else {
        let panels = small_multiples(&series, x_label, &y_label);
        let mut fig = figure(f, head, panels, 3);
        fig.panel_in = (f.width_in * 0.6, f.height_in * 0.75);
        fig
    };
    fig.caption = caption(&fig, "Steps", &used, Bars::Spread);
    if fig.panels.len() > 1 {
        fig.caption.push(format!(
            "Grey area: {} (the first panel), for comparison.",
            fig.panels[0].title
        ));
    }
    Ok(fig)
}

/// A power-law fit y = a x^b by least squares in log-log: (a, b, r^2, n).
pub fn power_fit(points: &[(f64, f64)]) -> Option<(f64, f64, f64, usize)> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|p| p.0 > 0.0 && p.1 > 0.0 && p.0.is_finite() && p.1.is_finite())
        .map(|p| (p.0.ln(), p.1.ln()))
        .collect();
    let n = pts.len();
    if n < 2 {
        return None;
    }
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n as f64;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n as f64;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let syy: f64 = pts.iter().map(|p| (p.1 - my).powi(2)).sum();
    if sxx == 0.0 {
        return None;
    }
    let b = sxy / sxx;
    let a = (my - b * mx).exp();
    let r2 = if syy > 0.0 {
        sxy * sxy / (sxx * syy)
    } else {
        1.0
    };
    Some((a, b, r2, n))
}

/// The fit a x^b drawn over [lo, hi] where it is a share, 0 < f_a/f_c <= 1
/// (the power law leaves that range for small Stk when b < 0): 121 points,
/// with the end where it reaches 1 placed exactly.
pub fn fit_curve(a: f64, b: f64, lo: f64, hi: f64) -> Vec<(f64, f64)> {
    let mut pts: Vec<(f64, f64)> = (0..=120)
        .map(|i| lo * (hi / lo).powf(i as f64 / 120.0))
        .map(|x| (x, a * x.powf(b)))
        .filter(|p| p.1 > 0.0 && p.1 <= 1.0)
        .collect();
    if b != 0.0 && a > 0.0 {
        // Where a x^b = 1.
        let x1 = a.powf(-1.0 / b);
        if x1 > lo && x1 < hi {
            pts.push((x1, 1.0));
            pts.sort_by(|p, q| p.0.total_cmp(&q.0));
        }
    }
    pts
}

/// `text` in Unicode superscripts (digits, sign, point as a raised dot),
/// which DejaVu Sans has: "-0.613" becomes "⁻⁰·⁶¹³".
pub fn superscript(text: &str) -> String {
    text.chars()
        .map(|c| match c {
            '0' => '⁰',
            '1' => '¹',
            '2' => '²',
            '3' => '³',
            '4' => '⁴',
            '5' => '⁵',
            '6' => '⁶',
            '7' => '⁷',
            '8' => '⁸',
            '9' => '⁹',
            '-' => '⁻',
            '+' => '⁺',
            '.' => '·',
            other => other,
        })
        .collect()
}

/// f_a/f_c against Stk (eq. 12) over all points, grouped by the key each point
/// varies (one-at-a-time) or by `series`, with the power-law fit of all of them.
pub fn stokes_figure(
    sweep: &Sweep,
    stats: &[PointStats],
    f: &FigureSpec,
) -> (Figure, Option<(f64, f64, f64, usize)>) {
    let si = f.series.as_deref().and_then(|k| sweep.key_index(k));
    let mut groups: BTreeMap<String, Vec<Pt>> = BTreeMap::new();
    let mut all = Vec::new();
    let mut used = Vec::new();
    for p in stats.iter().filter(|p| p.ok > 0) {
        let values = &sweep.cases[p.first_case].values;
        let label = match si {
            Some(i) => key_name(&sweep.keys[i]).value(&values[i]),
            None if sweep.spec.mode == SweepMode::OneAtATime => (0..sweep.varied)
                .find(|&k| !same(&values[k], &sweep.base_values[k]))
                .map_or("base case".into(), |k| {
                    format!("varying {}", key_name(&sweep.keys[k]).label())
                }),
            None => "all points".into(),
        };
        let (x, _) = p.metric("stk_eq12");
        let pt = Pt {
            laminar: p.laminar,
            ..Pt::pooled(x, p.pooled("f_a_over_f_c"))
        };
        // Laminar points are drawn, not fitted: their k-epsilon turbulence is
        // used outside its range.
        if !pt.laminar {
            all.push((x, pt.y));
        }
        groups.entry(label).or_default().push(pt);
        used.push(p);
    }
    let fit = power_fit(&all);
    let mut panel = Panel::new("", "Stokes number Stk, eq. (12) (-)", "f_a/f_c (-)");
    panel.log_x = true;
    panel.y_from_zero = true;
    panel.series = groups
        .into_iter()
        .enumerate()
        .map(|(k, (label, points))| Series {
            label,
            points,
            style: Style::Scatter,
            colour: k,
            marker: k,
        })
        .collect();
    // The base case last, so that the points varied from it, which sit at
    // the same Stk, do not hide it.
    panel.series.sort_by_key(|s| s.label == "base case");
    if let Some((a, b, r2, _)) = fit {
        let xs: Vec<f64> = all
            .iter()
            .map(|p| p.0)
            .filter(|x| x.is_finite() && *x > 0.0)
            .collect();
        let lo = xs.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        panel.series.push(Series {
            label: format!(
                "fit: f_a/f_c = {} Stk{} (r² = {r2:.2})",
                number(crate::output::rates::significant(a, 3)),
                superscript(&format!("{:.3}", b))
            ),
            points: fit_curve(a, b, lo, hi)
                .into_iter()
                .map(|(x, y)| Pt::new(x, y, f64::NAN))
                .collect(),
            style: Style::Dashed,
            colour: 0,
            marker: 0,
        });
    }
    let default = "f_a/f_c against the Stokes number";
    let mut fig = figure(f, title(sweep, f, default, ""), vec![panel], 1);
    fig.caption = caption(
        &fig,
        "Points (one per parameter point)",
        &used,
        Bars::Pooled,
    );
    if fit.is_some() {
        fig.caption.push(
            "Dashed: least-squares power law in log-log over all points but the laminar ones, drawn where 0 < f_a/f_c ≤ 1."
                .into(),
        );
    }
    (fig, fit)
}

/// Draws every figure of the sweep into `out/figures/`; returns the files written.
pub fn draw_figures(sweep: &Sweep, rows: &[Row], out: &Path) -> Result<Vec<PathBuf>, String> {
    if sweep.spec.figures.is_empty() {
        return Ok(Vec::new());
    }
    let dir = out.join("figures");
    std::fs::create_dir_all(&dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let stats = point_stats(sweep, rows);
    let mut files = Vec::new();
    for f in &sweep.spec.figures {
        let stem = dir.join(&f.name);
        let mut fig = match f.kind {
            FigureKind::Frequencies => frequencies_figure(sweep, &stats, f),
            FigureKind::SizeDistribution => size_figure(sweep, rows, &stats, f, out)?,
            FigureKind::Stokes => {
                let (fig, fit) = stokes_figure(sweep, &stats, f);
                let path = dir.join(format!("{}_fit.csv", f.name));
                let text = match fit {
                    Some((a, b, r2, n)) => {
                        format!("model,a,b,r2,points\n\"f_a/f_c = a * Stk^b\",{a},{b},{r2},{n}\n")
                    }
                    None => "model,a,b,r2,points\n\"f_a/f_c = a * Stk^b\",NaN,NaN,NaN,0\n".into(),
                };
                std::fs::write(&path, text)
                    .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
                files.push(path);
                fig
            }
        };
        fig.caption.push(overrides_line(sweep));
        files.extend(render(&stem, &fig)?);
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_bins_are_not_drawn_along_a_log_axis() {
        let w = 0.1e-6;
        // Two adjacent bins, a zero, a gap of missing bins, one more bin.
        let pts: Vec<Pt> = [(5.0, 10.0), (5.1, 20.0), (5.2, 0.0), (6.2, 3.0)]
            .iter()
            .map(|&(d, n)| Pt::new(d * 1e-6, n, f64::NAN))
            .collect();
        let xa = Axis::new(4.9e-6, 6.4e-6, false);
        let ya = Axis::new(0.0, 2.0, true);
        let paths = step_paths(&pts, w, &xa, &ya);
        assert_eq!(paths.len(), 2, "{paths:?}");
        // Each outline rises from the axis and falls back to it once: no
        // stretch runs along the bottom.
        for p in &paths {
            let on_floor = p.iter().filter(|q| q.1 == ya.lo).count();
            assert_eq!(on_floor, 2, "{p:?}");
        }
        assert_eq!(paths[0].len(), 6);
        assert_eq!(paths[1].len(), 4);
    }
}
