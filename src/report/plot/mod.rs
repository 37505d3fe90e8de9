//! Plots: figures as data, rendered to SVG and PNG.
//!
//! A [`Figure`] is plain data (series of `f64` pairs, labels, optional axis
//! ranges); [`svg`] and [`png`] draw it with plotters. Nothing here panics on
//! bad data: every problem is a [`PlotError`] naming the figure (and the
//! series, where one is at fault).
//!
//! What the SVG holds, so that the HTML report can be checked:
//! - the document is one `<svg width=".." height=".." viewBox="0 0 W H"
//!   xmlns="http://www.w3.org/2000/svg">` element, no XML prolog, so it can
//!   be inlined and scaled with CSS;
//! - a white `<rect>` background;
//! - a line series: one `<polyline fill="none" opacity="1" stroke="#RRGGBB"
//!   stroke-width="2" points="x,y x,y ..">` per unbroken run (a NaN starts a
//!   new run; a run leaving the axis box is cut at the box); integer pixel
//!   coordinates, a point on the same pixel as the one before it dropped; a
//!   run with x non-decreasing and longer than 4 points per pixel column is
//!   first [`decimate`]d to the columns;
//! - a points series: one `<circle r="3" fill="#RRGGBB" stroke="none">` per
//!   point inside the axis box, at most one per 2 × 2 pixel cell;
//! - a band: one `<polygon opacity="0.25" fill="#RRGGBB" points="..">` per
//!   unbroken run (x, lower and upper all finite), the upper edge left to
//!   right and then the lower edge right to left, cut at the axis box; bands
//!   are drawn before every other series, so they lie underneath;
//! - grid lines are `<line stroke="#E1E1E1">`; the two axes and the tick
//!   marks are two-point `<polyline stroke="#000000" stroke-width="1">`s;
//!   title, tick labels, axis labels and legend entries are `<text
//!   font-family="sans-serif">` (the browser's font, not the embedded one);
//! - with two or more labelled series, a legend: two `<rect>`s (background
//!   and border), then one sample per entry (a short `<polyline>` for a
//!   line, a `<circle>` for points, a filled `<rect>` for a band) and a
//!   `<text>` per label.
//!
//! Colours come from the Okabe–Ito palette ([`Colour::rgb`], [`Colour::hex`];
//! the SVG writes them as upper-case `#RRGGBB`).

use std::collections::HashSet;
use std::fmt::Display;
use std::sync::OnceLock;

use plotters::coord::ranged1d::{BoldPoints, Ranged};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

/// The embedded font (the ab_glyph text backend has no system fonts).
const FONT_BYTES: &[u8] = include_bytes!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/assets/fonts/DejaVuSans.ttf"
));
/// The family name the font is registered under and that the SVG names.
const FONT_FAMILY: &str = "sans-serif";

/// Smallest drawable figure, in pixels (width, height).
pub const MIN_SIZE: (u32, u32) = (200, 150);
/// Largest figure side, in pixels.
pub const MAX_SIDE: u32 = 8192;

const TITLE_PX: f64 = 18.0;
const DESC_PX: f64 = 14.0;
const TICK_PX: f64 = 12.0;
const LEGEND_PX: f64 = 13.0;
const LINE_WIDTH: u32 = 2;
const POINT_RADIUS: i32 = 3;
/// Points closer than this many pixels (same cell) are drawn once.
const POINT_CELL: i64 = 2;
const BAND_ALPHA: f64 = 0.25;
const GRID: RGBColor = RGBColor(0xE1, 0xE1, 0xE1);

/// The Okabe–Ito palette: black, orange, sky blue, bluish green, yellow,
/// blue, vermillion, reddish purple.
pub const OKABE_ITO: [(u8, u8, u8); 8] = [
    (0x00, 0x00, 0x00),
    (0xE6, 0x9F, 0x00),
    (0x56, 0xB4, 0xE9),
    (0x00, 0x9E, 0x73),
    (0xF0, 0xE4, 0x42),
    (0x00, 0x72, 0xB2),
    (0xD5, 0x5E, 0x00),
    (0xCC, 0x79, 0xA7),
];

/// A colour from a fixed, colour-blind-safe palette (Okabe–Ito), by role.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Colour {
    /// Blue `#0072B2`.
    Measured,
    /// Vermillion `#D55E00`.
    Simulated,
    /// Bluish green `#009E73`.
    Fit,
    /// Sky blue `#56B4E9` (drawn translucent when filled).
    Band,
    /// Any other series: orange, reddish purple, black, yellow, then the
    /// role colours (blue, vermillion, bluish green, sky blue), cycling.
    Other(usize),
}

impl Colour {
    /// The colour's sRGB components.
    pub fn rgb(self) -> (u8, u8, u8) {
        const OTHER: [usize; 8] = [1, 7, 0, 4, 5, 6, 3, 2];
        match self {
            Colour::Measured => OKABE_ITO[5],
            Colour::Simulated => OKABE_ITO[6],
            Colour::Fit => OKABE_ITO[3],
            Colour::Band => OKABE_ITO[2],
            Colour::Other(i) => OKABE_ITO[OTHER[i % OTHER.len()]],
        }
    }

    /// `#RRGGBB`, upper case, as plotters writes it into the SVG.
    pub fn hex(self) -> String {
        let (r, g, b) = self.rgb();
        format!("#{r:02X}{g:02X}{b:02X}")
    }

    fn plotters(self) -> RGBColor {
        let (r, g, b) = self.rgb();
        RGBColor(r, g, b)
    }
}

/// How a series is drawn.
#[derive(Debug, Clone, PartialEq)]
pub enum SeriesKind {
    /// A polyline through the points in order; NaN breaks it.
    Line,
    /// A small filled circle per point.
    Points,
    /// A filled band between `y` (lower) and `upper`
    Band { upper: Vec<f64> },
}

/// One series of a figure.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// The legend entry; an empty label keeps the series out of the legend.
    pub label: String,
    pub kind: SeriesKind,
    pub colour: Colour,
    pub x: Vec<f64>,
    /// The values (for a band, the lower edge).
    pub y: Vec<f64>,
}

impl Series {
    /// A line series.
    pub fn line(
        label: impl Into<String>,
        colour: Colour,
        x: impl Into<Vec<f64>>,
        y: impl Into<Vec<f64>>,
    ) -> Series {
        Series {
            label: label.into(),
            kind: SeriesKind::Line,
            colour,
            x: x.into(),
            y: y.into(),
        }
    }

    /// A points (scatter) series.
    pub fn points(
        label: impl Into<String>,
        colour: Colour,
        x: impl Into<Vec<f64>>,
        y: impl Into<Vec<f64>>,
    ) -> Series {
        Series {
            kind: SeriesKind::Points,
            ..Series::line(label, colour, x, y)
        }
    }

    /// A band between `lower` and `upper`.
    pub fn band(
        label: impl Into<String>,
        colour: Colour,
        x: impl Into<Vec<f64>>,
        lower: impl Into<Vec<f64>>,
        upper: impl Into<Vec<f64>>,
    ) -> Series {
        Series {
            kind: SeriesKind::Band {
                upper: upper.into(),
            },
            ..Series::line(label, colour, x, lower)
        }
    }
}

/// A figure: what to draw, independent of the output format.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// File stem and HTML id, e.g. "fig19_overlay_x".
    pub id: String,
    pub title: String,
    /// With unit, e.g. "t (s)".
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// Axis ranges; None: the data's range (all series, NaN skipped) with
    /// 3 % margins; a degenerate range (all equal) widened by ±1 when the
    /// value is 0, else by ±|v|·0.05. With an explicit x range and no y
    /// range, the y range covers the points whose x lies inside the x range.
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
}

impl Figure {
    /// An empty figure with automatic ranges.
    pub fn new(
        id: impl Into<String>,
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Figure {
        Figure {
            id: id.into(),
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: Vec::new(),
            x_range: None,
            y_range: None,
        }
    }

    /// Adds a series.
    pub fn push(mut self, series: Series) -> Figure {
        self.series.push(series);
        self
    }

    /// Adds a line series.
    pub fn line(
        self,
        label: impl Into<String>,
        colour: Colour,
        x: impl Into<Vec<f64>>,
        y: impl Into<Vec<f64>>,
    ) -> Figure {
        self.push(Series::line(label, colour, x, y))
    }

    /// Adds a points series.
    pub fn points(
        self,
        label: impl Into<String>,
        colour: Colour,
        x: impl Into<Vec<f64>>,
        y: impl Into<Vec<f64>>,
    ) -> Figure {
        self.push(Series::points(label, colour, x, y))
    }

    /// Adds a band between `lower` and `upper`.
    pub fn band(
        self,
        label: impl Into<String>,
        colour: Colour,
        x: impl Into<Vec<f64>>,
        lower: impl Into<Vec<f64>>,
        upper: impl Into<Vec<f64>>,
    ) -> Figure {
        self.push(Series::band(label, colour, x, lower, upper))
    }

    /// Sets the x axis range.
    pub fn with_x_range(mut self, lo: f64, hi: f64) -> Figure {
        self.x_range = Some((lo, hi));
        self
    }

    /// Sets the y axis range.
    pub fn with_y_range(mut self, lo: f64, hi: f64) -> Figure {
        self.y_range = Some((lo, hi));
        self
    }

    /// Checks the series' lengths.
    pub fn validate(&self) -> Result<(), PlotError> {
        for s in &self.series {
            if s.x.len() != s.y.len() {
                return Err(PlotError::LengthMismatch {
                    id: self.id.clone(),
                    label: s.label.clone(),
                    x_len: s.x.len(),
                    y_len: s.y.len(),
                });
            }
            if let SeriesKind::Band { upper } = &s.kind {
                if upper.len() != s.y.len() {
                    return Err(PlotError::BandLength {
                        id: self.id.clone(),
                        label: s.label.clone(),
                        lower_len: s.y.len(),
                        upper_len: upper.len(),
                    });
                }
            }
        }
        Ok(())
    }

    /// The axis ranges the renderers use: `((x_lo, x_hi), (y_lo, y_hi))`.
    pub fn ranges(&self) -> Result<Ranges, PlotError> {
        self.validate()?;
        let x = match self.x_range {
            Some((lo, hi)) => self.explicit_range("x", lo, hi)?,
            None => {
                let (lo, hi) = min_max(self.finite_points().map(|(x, _)| x)).ok_or_else(|| {
                    PlotError::NoData {
                        id: self.id.clone(),
                    }
                })?;
                self.padded("x", lo, hi)?
            }
        };
        let y = match self.y_range {
            Some((lo, hi)) => self.explicit_range("y", lo, hi)?,
            None => {
                let explicit_x = self.x_range.is_some();
                let inside = |px: f64| !explicit_x || (x.0..=x.1).contains(&px);
                let found = min_max(
                    self.finite_points()
                        .filter(|&(px, _)| inside(px))
                        .map(|(_, py)| py),
                );
                let (lo, hi) = match found {
                    Some(r) => r,
                    None if self.finite_points().next().is_none() => {
                        return Err(PlotError::NoData {
                            id: self.id.clone(),
                        })
                    }
                    None => {
                        return Err(PlotError::NoDataInRange {
                            id: self.id.clone(),
                            lo: x.0,
                            hi: x.1,
                        })
                    }
                };
                self.padded("y", lo, hi)?
            }
        };
        Ok((x, y))
    }

    /// Every finite (x, y) pair of every series (a band's both edges).
    fn finite_points(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.series.iter().flat_map(|s| {
            let upper: &[f64] = match &s.kind {
                SeriesKind::Band { upper } => upper,
                _ => &[],
            };
            let lower = s.x.iter().zip(&s.y).map(|(&x, &y)| (x, y));
            let upper = s.x.iter().zip(upper).map(|(&x, &y)| (x, y));
            lower
                .chain(upper)
                .filter(|(x, y)| x.is_finite() && y.is_finite())
        })
    }

    fn explicit_range(
        &self,
        axis: &'static str,
        lo: f64,
        hi: f64,
    ) -> Result<(f64, f64), PlotError> {
        let bad = |why: &'static str| PlotError::BadRange {
            id: self.id.clone(),
            axis,
            lo,
            hi,
            why,
        };
        if !lo.is_finite() || !hi.is_finite() {
            return Err(bad("is not finite"));
        }
        if lo >= hi {
            return Err(bad("is empty or reversed (need lo < hi)"));
        }
        check_width(lo, hi).map_err(bad)?;
        Ok((lo, hi))
    }

    fn padded(&self, axis: &'static str, lo: f64, hi: f64) -> Result<(f64, f64), PlotError> {
        let scale = lo.abs().max(hi.abs());
        let (a, b) = if hi - lo <= scale * 1e-12 {
            let mid = lo + (hi - lo) / 2.0;
            let half = if mid == 0.0 { 1.0 } else { mid.abs() * 0.05 };
            (mid - half, mid + half)
        } else {
            let m = 0.03 * (hi - lo);
            (lo - m, hi + m)
        };
        let bad = |why: &'static str| PlotError::BadRange {
            id: self.id.clone(),
            axis,
            lo: a,
            hi: b,
            why,
        };
        if !a.is_finite() || !b.is_finite() {
            return Err(bad("from the data is not finite (values too large)"));
        }
        check_width(a, b).map_err(bad)?;
        Ok((a, b))
    }
}

fn check_width(lo: f64, hi: f64) -> Result<(), &'static str> {
    let width = hi - lo;
    if !width.is_finite() {
        return Err("is too wide to draw");
    }
    if width <= lo.abs().max(hi.abs()) * 1e-12 {
        return Err("is too narrow to draw");
    }
    Ok(())
}

/// An axis range, `(lo, hi)`.
pub type AxisRange = (f64, f64);
/// The x and y axis ranges, `((x_lo, x_hi), (y_lo, y_hi))`.
pub type Ranges = (AxisRange, AxisRange);

fn min_max(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values.fold(None, |acc, v| match acc {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

/// Why a figure could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("figure `{id}` has no finite points to draw")]
    NoData { id: String },
    #[error("figure `{id}` has no finite points with x inside its x range [{lo}, {hi}]")]
    NoDataInRange { id: String, lo: f64, hi: f64 },
    #[error("figure `{id}`, series `{label}`: x has {x_len} values but y has {y_len}")]
    LengthMismatch {
        id: String,
        label: String,
        x_len: usize,
        y_len: usize,
    },
    #[error("figure `{id}`, band `{label}`: lower edge has {lower_len} values but upper has {upper_len}")]
    BandLength {
        id: String,
        label: String,
        lower_len: usize,
        upper_len: usize,
    },
    #[error("figure `{id}`: {axis} range [{lo}, {hi}] {why}")]
    BadRange {
        id: String,
        axis: &'static str,
        lo: f64,
        hi: f64,
        why: &'static str,
    },
    #[error(
        "figure `{id}`: size {width}x{height} px is outside the drawable {min_w}x{min_h} .. {max}x{max}",
        min_w = MIN_SIZE.0,
        min_h = MIN_SIZE.1,
        max = MAX_SIDE
    )]
    Size { id: String, width: u32, height: u32 },
    #[error("figure `{id}`: the embedded font could not be loaded")]
    Font { id: String },
    #[error("figure `{id}`: drawing failed: {message}")]
    Draw { id: String, message: String },
    #[error("figure `{id}`: PNG encoding failed: {message}")]
    Encode { id: String, message: String },
}

/// Renders the figure as a standalone SVG document starting with `<svg`
/// (width, height and viewBox set; no XML prolog), ready to inline in HTML.
pub fn svg(fig: &Figure, size: (u32, u32)) -> Result<String, PlotError> {
    render_svg(fig, size, Opts::default())
}

/// Renders the figure as RGB8 PNG bytes.
pub fn png(fig: &Figure, size: (u32, u32)) -> Result<Vec<u8>, PlotError> {
    let rgb = render_rgb(fig, size, Opts::default())?;
    encode_png(fig, size, &rgb)
}

/// Reduce a long line series for drawing: keep, per pixel column bucket, the
/// first, min, max and last point (in x order), so the drawn envelope is
/// unchanged; series shorter than `4 * buckets` are returned unchanged.
///
/// The buckets split the finite x range evenly. A point with a non-finite x
/// or y is kept (as the break it draws), runs of them collapsed to one.
/// Input that cannot be decimated without changing the drawing (x not
/// non-decreasing, x and y of different lengths, fewer than two distinct x,
/// `buckets == 0`) is returned unchanged too.
pub fn decimate(x: &[f64], y: &[f64], buckets: usize) -> (Vec<f64>, Vec<f64>) {
    let unchanged = || (x.to_vec(), y.to_vec());
    if x.len() != y.len() || buckets == 0 || x.len() < buckets.saturating_mul(4) {
        return unchanged();
    }
    let finite = || {
        x.iter()
            .zip(y)
            .filter(|(a, b)| a.is_finite() && b.is_finite())
            .map(|(a, _)| *a)
    };
    let Some((lo, hi)) = min_max(finite()) else {
        return unchanged();
    };
    if lo >= hi || !(hi - lo).is_finite() || !is_sorted(finite()) {
        return unchanged();
    }
    let pts: Vec<(f64, f64)> = x.iter().copied().zip(y.iter().copied()).collect();
    let keep = decimate_indices(&pts, (lo, hi), buckets);
    keep.iter().map(|&i| pts[i]).unzip()
}

fn is_sorted(mut values: impl Iterator<Item = f64>) -> bool {
    let Some(mut prev) = values.next() else {
        return true;
    };
    for v in values {
        if v < prev {
            return false;
        }
        prev = v;
    }
    true
}

/// The indices [`decimate`] keeps, for points bucketed on the grid `lo..hi`
/// split in `buckets`; points left or right of the grid form one bucket each.
fn decimate_indices(pts: &[(f64, f64)], (lo, hi): (f64, f64), buckets: usize) -> Vec<usize> {
    struct Bucket {
        id: i64,
        first: usize,
        min: usize,
        max: usize,
        last: usize,
    }
    fn flush(bucket: &mut Option<Bucket>, out: &mut Vec<usize>) {
        if let Some(b) = bucket.take() {
            let mut keep = [b.first, b.min, b.max, b.last];
            keep.sort_unstable();
            let mut prev = None;
            for i in keep {
                if prev != Some(i) {
                    out.push(i);
                    prev = Some(i);
                }
            }
        }
    }
    let n = buckets as i64;
    let bucket_of = |x: f64| -> i64 {
        let t = (x - lo) / (hi - lo);
        if t < 0.0 {
            -1
        } else if t > 1.0 {
            n
        } else {
            ((t * buckets as f64).floor() as i64).min(n - 1)
        }
    };
    let mut out = Vec::new();
    let mut current: Option<Bucket> = None;
    let mut last_was_break = false;
    for (i, &(x, y)) in pts.iter().enumerate() {
        if !(x.is_finite() && y.is_finite()) {
            flush(&mut current, &mut out);
            if !last_was_break {
                out.push(i);
            }
            last_was_break = true;
            continue;
        }
        last_was_break = false;
        let id = bucket_of(x);
        match &mut current {
            Some(b) if b.id == id => {
                if y < pts[b.min].1 {
                    b.min = i;
                }
                if y > pts[b.max].1 {
                    b.max = i;
                }
                b.last = i;
            }
            _ => {
                flush(&mut current, &mut out);
                current = Some(Bucket {
                    id,
                    first: i,
                    min: i,
                    max: i,
                    last: i,
                });
            }
        }
    }
    flush(&mut current, &mut out);
    out
}

// ---------------------------------------------------------------------------
// Rendering

#[derive(Debug, Clone, Copy)]
struct Opts {
    /// Decimate long line series to the plot width (off only in tests).
    decimate: bool,
    /// Draw lines segment by segment: plotters 0.3.7 rasterises a wide
    /// polyline as one polygon whose inner miter joins shoot far out of the
    /// plot at sharp turns (noisy data), so the bitmap gets one quad per
    /// segment instead. The SVG keeps polylines (the browser joins them).
    segments: bool,
}

impl Default for Opts {
    fn default() -> Self {
        Opts {
            decimate: true,
            segments: false,
        }
    }
}

/// Validates the figure and size, registers the font; returns the ranges.
fn prepare(fig: &Figure, (w, h): (u32, u32)) -> Result<Ranges, PlotError> {
    if w < MIN_SIZE.0 || h < MIN_SIZE.1 || w > MAX_SIDE || h > MAX_SIDE {
        return Err(PlotError::Size {
            id: fig.id.clone(),
            width: w,
            height: h,
        });
    }
    let ranges = fig.ranges()?;
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT_BYTES).is_ok()
    });
    if !ok {
        return Err(PlotError::Font { id: fig.id.clone() });
    }
    Ok(ranges)
}

fn render_svg(fig: &Figure, size: (u32, u32), opts: Opts) -> Result<String, PlotError> {
    let ranges = prepare(fig, size)?;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, size).into_drawing_area();
        draw_figure(&root, fig, ranges, opts)?;
        root.present().map_err(draw_error(fig))?;
    }
    // SVGBackend writes no prolog today; strip one should a version add it.
    if let Some(start) = out.find("<svg") {
        if start > 0 {
            out.drain(..start);
        }
    }
    Ok(out)
}

/// Draws into an RGB8 buffer of `w * h * 3` bytes.
fn render_rgb(fig: &Figure, size: (u32, u32), opts: Opts) -> Result<Vec<u8>, PlotError> {
    let ranges = prepare(fig, size)?;
    let opts = Opts {
        segments: true,
        ..opts
    };
    let mut buf = vec![0u8; size.0 as usize * size.1 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        draw_figure(&root, fig, ranges, opts)?;
        root.present().map_err(draw_error(fig))?;
    }
    Ok(buf)
}

fn encode_png(fig: &Figure, (w, h): (u32, u32), rgb: &[u8]) -> Result<Vec<u8>, PlotError> {
    let encode_error = |e: png::EncodingError| PlotError::Encode {
        id: fig.id.clone(),
        message: e.to_string(),
    };
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(encode_error)?;
    writer.write_image_data(rgb).map_err(encode_error)?;
    writer.finish().map_err(encode_error)?;
    Ok(out)
}

fn draw_error<E: Display>(fig: &Figure) -> impl Fn(E) -> PlotError + '_ {
    move |e| PlotError::Draw {
        id: fig.id.clone(),
        message: e.to_string(),
    }
}

/// How tick values are written: fixed with `decimals`, or scientific with
/// `decimals` in the mantissa.
#[derive(Debug, Clone, Copy)]
struct TickFormat {
    scientific: bool,
    decimals: usize,
    step: f64,
}

impl TickFormat {
    fn for_ticks(lo: f64, hi: f64, ticks: &[f64]) -> TickFormat {
        let step = ticks
            .windows(2)
            .map(|w| w[1] - w[0])
            .filter(|d| *d > 0.0)
            .fold(f64::INFINITY, f64::min);
        let step = if step.is_finite() { step } else { hi - lo };
        let mag = lo.abs().max(hi.abs());
        let step_exp = (step.log10() + 1e-9).floor();
        let scientific = !(1e-3..1e6).contains(&mag);
        let decimals = if scientific {
            (mag.log10() + 1e-9).floor() - step_exp
        } else {
            -step_exp
        };
        TickFormat {
            scientific,
            decimals: decimals.clamp(0.0, 12.0) as usize,
            step,
        }
    }

    fn format(&self, v: f64) -> String {
        let v = if v.abs() < self.step * 1e-6 { 0.0 } else { v };
        if self.scientific {
            if v == 0.0 {
                "0".to_string()
            } else {
                format!("{:.*e}", self.decimals, v)
            }
        } else {
            format!("{:.*}", self.decimals, v)
        }
    }
}

fn ticks(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    RangedCoordf64::from(lo..hi).key_points(BoldPoints(n))
}

fn text_width(text: &str, px: f64) -> u32 {
    (FONT_FAMILY, px)
        .into_font()
        .box_size(text)
        .map(|(w, _)| w)
        .unwrap_or((text.chars().count() as f64 * px * 0.6) as u32)
}

/// The axis box in data units.
#[derive(Debug, Clone, Copy)]
struct Rect {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

impl Rect {
    fn contains(&self, (x, y): (f64, f64)) -> bool {
        x >= self.x0 && x <= self.x1 && y >= self.y0 && y <= self.y1
    }

    fn clamp(&self, (x, y): (f64, f64)) -> (f64, f64) {
        (x.clamp(self.x0, self.x1), y.clamp(self.y0, self.y1))
    }

    /// Position as fractions of the box, (0, 0) lower left.
    fn unit(&self, (x, y): (f64, f64)) -> (f64, f64) {
        (
            (x - self.x0) / (self.x1 - self.x0),
            (y - self.y0) / (self.y1 - self.y0),
        )
    }
}

/// Runs of consecutive points whose coordinates are all finite.
fn finite_runs(pts: impl Iterator<Item = (f64, f64)>) -> Vec<Vec<(f64, f64)>> {
    let mut runs = vec![];
    let mut cur: Vec<(f64, f64)> = vec![];
    for (x, y) in pts {
        if x.is_finite() && y.is_finite() {
            cur.push((x, y));
        } else if !cur.is_empty() {
            runs.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        runs.push(cur);
    }
    runs
}

/// The part of a segment inside the box.
struct Clipped {
    a: (f64, f64),
    b: (f64, f64),
    /// The segment was cut at its start: it enters the box.
    entered: bool,
    /// The segment was cut at its end: it leaves the box.
    left: bool,
}

/// Liang–Barsky: the part of segment p→q inside the box.
fn clip_segment(p: (f64, f64), q: (f64, f64), r: &Rect) -> Option<Clipped> {
    let (dx, dy) = (q.0 - p.0, q.1 - p.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (pk, qk) in [
        (-dx, p.0 - r.x0),
        (dx, r.x1 - p.0),
        (-dy, p.1 - r.y0),
        (dy, r.y1 - p.1),
    ] {
        if pk == 0.0 {
            if qk < 0.0 {
                return None;
            }
        } else {
            let t = qk / pk;
            if pk < 0.0 {
                if t > t1 {
                    return None;
                }
                t0 = t0.max(t);
            } else {
                if t < t0 {
                    return None;
                }
                t1 = t1.min(t);
            }
        }
    }
    let at = |t: f64| r.clamp((p.0 + t * dx, p.1 + t * dy));
    let a = if t0 > 0.0 { at(t0) } else { p };
    let b = if t1 < 1.0 { at(t1) } else { q };
    Some(Clipped {
        a,
        b,
        entered: t0 > 0.0,
        left: t1 < 1.0,
    })
}

/// Splits a polyline into the pieces inside the box.
fn clip_polyline(run: &[(f64, f64)], r: &Rect) -> Vec<Vec<(f64, f64)>> {
    let mut pieces = vec![];
    let mut cur: Vec<(f64, f64)> = vec![];
    let mut flush = |cur: &mut Vec<(f64, f64)>| {
        if cur.len() >= 2 {
            pieces.push(std::mem::take(cur));
        } else {
            cur.clear();
        }
    };
    for w in run.windows(2) {
        match clip_segment(w[0], w[1], r) {
            None => flush(&mut cur),
            Some(Clipped {
                a,
                b,
                entered,
                left,
            }) => {
                if entered || cur.is_empty() {
                    flush(&mut cur);
                    cur.push(a);
                }
                cur.push(b);
                if left {
                    flush(&mut cur);
                }
            }
        }
    }
    flush(&mut cur);
    pieces
}

/// Sutherland–Hodgman: the polygon cut to the box.
fn clip_polygon(poly: Vec<(f64, f64)>, r: &Rect) -> Vec<(f64, f64)> {
    type Inside = fn(&Rect, (f64, f64)) -> bool;
    type Cross = fn(&Rect, (f64, f64), (f64, f64)) -> (f64, f64);
    fn at_x(p: (f64, f64), q: (f64, f64), x: f64) -> (f64, f64) {
        let t = (x - p.0) / (q.0 - p.0);
        (x, p.1 + t * (q.1 - p.1))
    }
    fn at_y(p: (f64, f64), q: (f64, f64), y: f64) -> (f64, f64) {
        let t = (y - p.1) / (q.1 - p.1);
        (p.0 + t * (q.0 - p.0), y)
    }
    let edges: [(Inside, Cross); 4] = [
        (|r, p| p.0 >= r.x0, |r, p, q| at_x(p, q, r.x0)),
        (|r, p| p.0 <= r.x1, |r, p, q| at_x(p, q, r.x1)),
        (|r, p| p.1 >= r.y0, |r, p, q| at_y(p, q, r.y0)),
        (|r, p| p.1 <= r.y1, |r, p, q| at_y(p, q, r.y1)),
    ];
    let mut poly = poly;
    for (inside, cross) in edges {
        if poly.is_empty() {
            break;
        }
        let input = std::mem::take(&mut poly);
        let mut prev = input[input.len() - 1];
        for &cur in &input {
            match (inside(r, cur), inside(r, prev)) {
                (true, true) => poly.push(cur),
                (true, false) => {
                    poly.push(cross(r, prev, cur));
                    poly.push(cur);
                }
                (false, true) => poly.push(cross(r, prev, cur)),
                (false, false) => {}
            }
            prev = cur;
        }
    }
    poly.into_iter().map(|p| r.clamp(p)).collect()
}

/// Decimates a piece on the grid of the plot's columns when it is long.
fn decimate_piece(piece: Vec<(f64, f64)>, r: &Rect, buckets: usize) -> Vec<(f64, f64)> {
    if buckets == 0
        || piece.len() < buckets.saturating_mul(4)
        || !is_sorted(piece.iter().map(|p| p.0))
    {
        return piece;
    }
    decimate_indices(&piece, (r.x0, r.x1), buckets)
        .into_iter()
        .map(|i| piece[i])
        .collect()
}

/// plotters' own data→pixel rule for the plot (relative to its corner):
/// `col = floor((w - 1) * t + 1e-3)`, `row = ceil(-(h - 1) * u - 1e-3)`
/// from the bottom row, so that two points given the same pixel here are
/// given the same pixel by plotters too.
#[derive(Debug, Clone, Copy)]
struct Pixels {
    rect: Rect,
    w: u32,
    h: u32,
}

impl Pixels {
    fn of(&self, p: (f64, f64)) -> (i64, i64) {
        let (t, u) = self.rect.unit(p);
        let w = f64::from(self.w.saturating_sub(1));
        let h = f64::from(self.h.saturating_sub(1));
        ((w * t + 1e-3).floor() as i64, (-h * u - 1e-3).ceil() as i64)
    }

    /// Drops each point that lands on the pixel of the point before it:
    /// plotters would draw a zero-length segment there, so the drawing is
    /// unchanged. A path that collapses to one pixel keeps its two ends.
    fn dedupe(&self, path: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
        let Some(&last) = path.last() else {
            return path;
        };
        let mut out: Vec<(f64, f64)> = Vec::with_capacity(path.len().min(4096));
        let mut prev = None;
        for p in path {
            let px = self.of(p);
            if prev != Some(px) {
                out.push(p);
                prev = Some(px);
            }
        }
        if out.len() == 1 && out[0] != last {
            out.push(last);
        }
        out
    }
}

/// A coarse occupancy grid of the plot, to put the legend where data is not.
struct Occupancy {
    cells: Vec<bool>,
}

impl Occupancy {
    const N: usize = 20;

    fn new() -> Self {
        Occupancy {
            cells: vec![false; Self::N * Self::N],
        }
    }

    fn mark(&mut self, r: &Rect, p: (f64, f64)) {
        let (u, v) = r.unit(p);
        if !(0.0..=1.0).contains(&u) || !(0.0..=1.0).contains(&v) {
            return;
        }
        let n = Self::N as f64;
        let i = ((u * n) as usize).min(Self::N - 1);
        let j = ((v * n) as usize).min(Self::N - 1);
        self.cells[j * Self::N + i] = true;
    }

    fn mark_path(&mut self, r: &Rect, path: &[(f64, f64)]) {
        for w in path.windows(2) {
            let (a, b) = (r.unit(w[0]), r.unit(w[1]));
            let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
            let steps = ((len * 2.0 * Self::N as f64).ceil() as usize).clamp(1, 100);
            for k in 0..=steps {
                let t = k as f64 / steps as f64;
                self.mark(
                    r,
                    (
                        w[0].0 + t * (w[1].0 - w[0].0),
                        w[0].1 + t * (w[1].1 - w[0].1),
                    ),
                );
            }
        }
        if let [p] = path {
            self.mark(r, *p);
        }
    }

    /// Where a legend of `size` pixels on a plot of `plot` pixels covers the
    /// fewest marked cells: the corners first, then the edges' middles and
    /// the centre (the first of equals wins).
    fn best_place(&self, size: (u32, u32), plot: (u32, u32)) -> SeriesLabelPosition {
        use SeriesLabelPosition::*;
        let n = Self::N;
        let cells = |px: u32, of: u32| {
            let f = (f64::from(px) + 10.0) / f64::from(of.max(1));
            ((f * n as f64).ceil() as usize).clamp(1, n)
        };
        let (cw, ch) = (cells(size.0, plot.0), cells(size.1, plot.1));
        // Columns from the left, rows from the bottom; 0, 1, 2 = start,
        // middle, end.
        let span = |at: usize, len: usize| match at {
            0 => 0..len,
            1 => (n - len) / 2..(n - len) / 2 + len,
            _ => n - len..n,
        };
        let count = |col: usize, row: usize| -> usize {
            let is = span(col, cw);
            span(row, ch)
                .flat_map(|j| is.clone().map(move |i| (i, j)))
                .filter(|&(i, j)| self.cells[j * n + i])
                .count()
        };
        [
            (UpperRight, 2, 2),
            (UpperLeft, 0, 2),
            (LowerRight, 2, 0),
            (LowerLeft, 0, 0),
            (UpperMiddle, 1, 2),
            (LowerMiddle, 1, 0),
            (MiddleRight, 2, 1),
            (MiddleLeft, 0, 1),
            (MiddleMiddle, 1, 1),
        ]
        .into_iter()
        .map(|(p, col, row)| (p, count(col, row)))
        .min_by_key(|(_, c)| *c)
        .map(|(p, _)| p)
        .unwrap_or(UpperRight)
    }
}

fn draw_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &Figure,
    ((x0, x1), (y0, y1)): Ranges,
    opts: Opts,
) -> Result<(), PlotError> {
    let e = draw_error::<DrawingAreaErrorKind<DB::ErrorType>>(fig);
    root.fill(&WHITE).map_err(&e)?;
    let (w, h) = root.dim_in_pixel();

    // Layout: margins, title, label areas; tick counts from the plot size.
    let (m_top, m_bottom, m_left, m_right) = (10u32, 6u32, 8u32, 24u32);
    let title_h = if fig.title.is_empty() {
        0
    } else {
        TITLE_PX as u32 + 12
    };
    let x_area = (TICK_PX + DESC_PX) as u32 + 24;
    let approx_plot_h = h.saturating_sub(m_top + m_bottom + title_h + x_area).max(1);
    let nx = (w / 90).clamp(3, 10) as usize;
    let ny = (approx_plot_h / 45).clamp(3, 10) as usize;
    let xfmt = TickFormat::for_ticks(x0, x1, &ticks(x0, x1, nx));
    let y_ticks = ticks(y0, y1, ny);
    let yfmt = TickFormat::for_ticks(y0, y1, &y_ticks);
    let widest = y_ticks
        .iter()
        .map(|v| text_width(&yfmt.format(*v), TICK_PX))
        .max()
        .unwrap_or(0);
    let y_area = (widest + DESC_PX as u32 + 24).min(w * 2 / 5);

    let mut builder = ChartBuilder::on(root);
    builder
        .margin_top(m_top)
        .margin_bottom(m_bottom)
        .margin_left(m_left)
        .margin_right(m_right)
        .x_label_area_size(x_area)
        .y_label_area_size(y_area);
    if !fig.title.is_empty() {
        builder.caption(&fig.title, (FONT_FAMILY, TITLE_PX));
    }
    let mut chart = builder.build_cartesian_2d(x0..x1, y0..y1).map_err(&e)?;

    let format_x = |v: &f64| xfmt.format(*v);
    let format_y = |v: &f64| yfmt.format(*v);
    {
        let mut mesh = chart.configure_mesh();
        mesh.x_labels(nx)
            .y_labels(ny)
            .x_label_formatter(&format_x)
            .y_label_formatter(&format_y)
            .max_light_lines(0)
            .bold_line_style(GRID)
            .axis_style(BLACK)
            .label_style((FONT_FAMILY, TICK_PX))
            .axis_desc_style((FONT_FAMILY, DESC_PX));
        if !fig.x_label.is_empty() {
            mesh.x_desc(fig.x_label.as_str());
        }
        if !fig.y_label.is_empty() {
            mesh.y_desc(fig.y_label.as_str());
        }
        mesh.draw().map_err(&e)?;
    }

    let (pw, ph) = chart.plotting_area().dim_in_pixel();
    let rect = Rect { x0, x1, y0, y1 };
    // plotters maps the axis range onto pixel columns 0 ..= pw - 1 with
    // column = floor((pw - 1) * t): pw - 1 buckets on the axis range are
    // exactly those columns (the last column only holds t = 1).
    let buckets = if opts.decimate {
        (pw as usize).saturating_sub(1)
    } else {
        0
    };
    let pixels = Pixels { rect, w: pw, h: ph };
    let mut occupancy = Occupancy::new();

    // Bands first, so that lines and points stay on top of them.
    for s in &fig.series {
        let SeriesKind::Band { upper } = &s.kind else {
            continue;
        };
        let style = s.colour.plotters().mix(BAND_ALPHA).filled();
        let triples = s.x.iter().zip(&s.y).zip(upper);
        let mut polygons = vec![];
        let mut lower_run: Vec<(f64, f64)> = vec![];
        let mut upper_run: Vec<(f64, f64)> = vec![];
        let mut finish = |lower_run: &mut Vec<(f64, f64)>, upper_run: &mut Vec<(f64, f64)>| {
            if lower_run.len() >= 2 {
                let lower = decimate_piece(std::mem::take(lower_run), &rect, buckets);
                let upper = decimate_piece(std::mem::take(upper_run), &rect, buckets);
                let mut poly = upper;
                poly.extend(lower.into_iter().rev());
                let poly = pixels.dedupe(clip_polygon(poly, &rect));
                if poly.len() >= 3 {
                    polygons.push(poly);
                }
            }
            lower_run.clear();
            upper_run.clear();
        };
        for ((&x, &lo), &hi) in triples {
            if x.is_finite() && lo.is_finite() && hi.is_finite() {
                lower_run.push((x, lo));
                upper_run.push((x, hi));
            } else {
                finish(&mut lower_run, &mut upper_run);
            }
        }
        finish(&mut lower_run, &mut upper_run);
        for poly in &polygons {
            occupancy.mark_path(&rect, poly);
        }
        chart
            .draw_series(polygons.into_iter().map(|p| Polygon::new(p, style)))
            .map_err(&e)?;
    }

    for s in &fig.series {
        let colour = s.colour.plotters();
        let pts = s.x.iter().copied().zip(s.y.iter().copied());
        match s.kind {
            SeriesKind::Band { .. } => {}
            SeriesKind::Line => {
                let pieces: Vec<Vec<(f64, f64)>> = finite_runs(pts)
                    .iter()
                    .flat_map(|run| clip_polyline(run, &rect))
                    .map(|piece| pixels.dedupe(decimate_piece(piece, &rect, buckets)))
                    .collect();
                for piece in &pieces {
                    occupancy.mark_path(&rect, piece);
                }
                let style = colour.stroke_width(LINE_WIDTH);
                if opts.segments {
                    let segments = pieces.iter().flat_map(|p| p.windows(2));
                    chart
                        .draw_series(segments.map(|w| PathElement::new(w.to_vec(), style)))
                        .map_err(&e)?;
                } else {
                    chart
                        .draw_series(pieces.into_iter().map(|p| PathElement::new(p, style)))
                        .map_err(&e)?;
                }
            }
            SeriesKind::Points => {
                // One circle per 2 x 2 pixel cell: a dense cloud of 7 px
                // dots looks the same (its edge moves by at most 1.4 px) at
                // a fraction of the elements.
                let mut seen = HashSet::new();
                let kept: Vec<(f64, f64)> = pts
                    .filter(|&(x, y)| x.is_finite() && y.is_finite() && rect.contains((x, y)))
                    .filter(|&p| {
                        let (c, r) = pixels.of(p);
                        seen.insert((c.div_euclid(POINT_CELL), r.div_euclid(POINT_CELL)))
                    })
                    .collect();
                for p in &kept {
                    occupancy.mark(&rect, *p);
                }
                let style = colour.filled();
                chart
                    .draw_series(
                        kept.into_iter()
                            .map(|p| Circle::new(p, POINT_RADIUS, style)),
                    )
                    .map_err(&e)?;
            }
        }
    }

    // The legend, in the figure's series order, when it tells series apart.
    let labelled: Vec<&Series> = fig.series.iter().filter(|s| !s.label.is_empty()).collect();
    if labelled.len() >= 2 {
        // plotters' legend box: 30 px sample area, 10 px margins, lines of
        // the label font.
        let widest = labelled
            .iter()
            .map(|s| text_width(&s.label, LEGEND_PX))
            .max()
            .unwrap_or(0);
        let legend = (
            widest + 30 + 20,
            labelled.len() as u32 * (LEGEND_PX as u32 + 4) + 20,
        );
        let place = occupancy.best_place(legend, (pw, ph));
        for s in labelled {
            let colour = s.colour.plotters();
            let anno = chart
                .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
                .map_err(&e)?;
            anno.label(s.label.as_str());
            match s.kind {
                SeriesKind::Line => {
                    let style = colour.stroke_width(LINE_WIDTH);
                    anno.legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
                }
                SeriesKind::Points => {
                    let style = colour.filled();
                    anno.legend(move |(x, y)| Circle::new((x + 10, y), POINT_RADIUS, style));
                }
                SeriesKind::Band { .. } => {
                    let style = colour.mix(BAND_ALPHA).filled();
                    anno.legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], style));
                }
            }
        }
        chart
            .configure_series_labels()
            .position(place)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .label_font((FONT_FAMILY, LEGEND_PX))
            .draw()
            .map_err(&e)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    // --- a small SVG reader: enough for what plotters writes ---------------

    /// Every `<tag ...>` element's attributes, in document order.
    fn elements(svg: &str, tag: &str) -> Vec<HashMap<String, String>> {
        let open = format!("<{tag} ");
        let mut out = vec![];
        let mut rest = svg;
        while let Some(at) = rest.find(&open) {
            rest = &rest[at + open.len()..];
            let end = rest.find('>').expect("unterminated tag");
            out.push(attributes(&rest[..end]));
            rest = &rest[end..];
        }
        out
    }

    fn attributes(mut s: &str) -> HashMap<String, String> {
        let mut map = HashMap::new();
        while let Some(eq) = s.find("=\"") {
            let key = s[..eq].trim().to_string();
            let after = &s[eq + 2..];
            let close = after.find('"').expect("unterminated attribute");
            map.insert(key, after[..close].to_string());
            s = &after[close + 1..];
        }
        map
    }

    /// `<text>` elements: (attributes, content).
    fn texts(svg: &str) -> Vec<(HashMap<String, String>, String)> {
        let mut out = vec![];
        let mut rest = svg;
        while let Some(at) = rest.find("<text ") {
            rest = &rest[at + 6..];
            let end = rest.find('>').unwrap();
            let attrs = attributes(&rest[..end]);
            let close = rest.find("</text>").unwrap();
            let content = rest[end + 1..close]
                .trim()
                .replace("&lt;", "<")
                .replace("&gt;", ">")
                .replace("&quot;", "\"")
                .replace("&apos;", "'")
                .replace("&amp;", "&");
            out.push((attrs, content));
            rest = &rest[close..];
        }
        out
    }

    fn parse_points(s: &str) -> Vec<(f64, f64)> {
        s.split_whitespace()
            .map(|p| {
                let (x, y) = p.split_once(',').unwrap();
                (x.parse().unwrap(), y.parse().unwrap())
            })
            .collect()
    }

    fn num(attrs: &HashMap<String, String>, key: &str) -> f64 {
        attrs[key].parse().unwrap()
    }

    /// Polylines of one stroke colour, as pixel point lists.
    fn polylines(svg: &str, stroke: &str) -> Vec<Vec<(f64, f64)>> {
        elements(svg, "polyline")
            .into_iter()
            .filter(|a| a["stroke"] == stroke)
            .map(|a| parse_points(&a["points"]))
            .collect()
    }

    /// The data→pixel mapping of the plot, read from the drawn axes (the
    /// longest black horizontal and vertical polylines) and the known
    /// ranges, inverted with plotters' rule `p = p0 + floor(len * t)`.
    struct Axes {
        left: f64,
        right: f64,
        top: f64,
        bottom: f64,
        x: (f64, f64),
        y: (f64, f64),
    }

    impl Axes {
        fn read(svg: &str, x: (f64, f64), y: (f64, f64)) -> Axes {
            let black = polylines(svg, "#000000");
            let span = |p: &Vec<(f64, f64)>, horizontal: bool| {
                if horizontal {
                    (p[1].0 - p[0].0).abs()
                } else {
                    (p[1].1 - p[0].1).abs()
                }
            };
            let longest = |horizontal: bool| {
                black
                    .iter()
                    .filter(|p| p.len() == 2)
                    .filter(|p| {
                        if horizontal {
                            p[0].1 == p[1].1
                        } else {
                            p[0].0 == p[1].0
                        }
                    })
                    .max_by(|a, b| span(a, horizontal).total_cmp(&span(b, horizontal)))
                    .cloned()
                    .expect("axis line")
            };
            let xa = longest(true);
            let ya = longest(false);
            Axes {
                left: xa[0].0.min(xa[1].0),
                right: xa[0].0.max(xa[1].0),
                top: ya[0].1.min(ya[1].1),
                bottom: ya[0].1.max(ya[1].1),
                x,
                y,
            }
        }

        fn data_x(&self, px: f64) -> f64 {
            let t = (px - self.left + 0.5) / (self.right - self.left);
            self.x.0 + t * (self.x.1 - self.x.0)
        }

        fn data_y(&self, py: f64) -> f64 {
            let t = (self.bottom - py + 0.5) / (self.bottom - self.top);
            self.y.0 + t * (self.y.1 - self.y.0)
        }

        /// Half a pixel (plus plotters' 1e-3 px bias) in data units.
        fn tol_x(&self) -> f64 {
            0.502 * (self.x.1 - self.x.0) / (self.right - self.left)
        }

        fn tol_y(&self) -> f64 {
            0.502 * (self.y.1 - self.y.0) / (self.bottom - self.top)
        }
    }

    fn parabola(n: usize) -> (Vec<f64>, Vec<f64>) {
        let x: Vec<f64> = (0..n).map(|i| i as f64 / (n - 1) as f64).collect();
        let y = x.iter().map(|v| v * v).collect();
        (x, y)
    }

    /// A deterministic wiggly signal with spikes, sorted in x.
    fn noisy(n: usize) -> (Vec<f64>, Vec<f64>) {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let x: Vec<f64> = (0..n).map(|i| i as f64 / (n - 1) as f64 * 3.0).collect();
        let y = x
            .iter()
            .map(|&t| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                let r = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
                let spike = if state % 997 < 1 { 3.0 } else { 0.0 };
                (7.0 * t).sin() + 0.3 * r + spike
            })
            .collect();
        (x, y)
    }

    const SIZE: (u32, u32) = (640, 480);

    // --- SVG content ----------------------------------------------------------

    #[test]
    fn svg_line_points_map_back_to_data() {
        let (x, y) = parabola(50);
        let fig = Figure::new("fig_parabola", "y = x²", "x (m)", "y (m²)")
            .line("x²", Colour::Measured, x.clone(), y.clone())
            .with_x_range(0.0, 1.0)
            .with_y_range(0.0, 1.0);
        let svg = svg(&fig, SIZE).unwrap();
        let lines = polylines(&svg, &Colour::Measured.hex());
        assert_eq!(lines.len(), 1, "one unbroken line");
        let line = &lines[0];
        assert_eq!(line.len(), 50, "short series drawn as is");

        let axes = Axes::read(&svg, (0.0, 1.0), (0.0, 1.0));
        assert!(axes.right - axes.left > 400.0 && axes.bottom - axes.top > 250.0);
        for (i, &(px, py)) in line.iter().enumerate() {
            let (dx, dy) = (axes.data_x(px), axes.data_y(py));
            assert!(
                (dx - x[i]).abs() <= axes.tol_x(),
                "point {i}: x {dx} vs {}",
                x[i]
            );
            assert!(
                (dy - y[i]).abs() <= axes.tol_y(),
                "point {i}: y {dy} vs {}",
                y[i]
            );
        }
        // The ends sit on the plot's corners.
        assert_eq!(line[0], (axes.left, axes.bottom));
        assert_eq!(line[49], (axes.right, axes.top));

        // Tick labels: numbers below the x axis and left of the y axis, each
        // written at the pixel of its own value, together covering the range.
        let texts = texts(&svg);
        let ticks = |below: bool| -> Vec<(f64, f64)> {
            texts
                .iter()
                .filter_map(|(a, t)| t.parse::<f64>().ok().map(|v| (a, v)))
                .filter(|(a, _)| {
                    if below {
                        num(a, "y") > axes.bottom
                    } else {
                        num(a, "x") < axes.left
                    }
                })
                .map(|(a, v)| (if below { num(a, "x") } else { num(a, "y") }, v))
                .collect()
        };
        let (xt, yt) = (ticks(true), ticks(false));
        assert!(
            xt.len() >= 3 && yt.len() >= 3,
            "x ticks {xt:?}, y ticks {yt:?}"
        );
        for &(px, v) in &xt {
            assert!(
                (axes.data_x(px) - v).abs() <= axes.tol_x(),
                "x tick {v} at {px}"
            );
        }
        for &(py, v) in &yt {
            assert!(
                (axes.data_y(py) - v).abs() <= axes.tol_y(),
                "y tick {v} at {py}"
            );
        }
        for t in [&xt, &yt] {
            let (lo, hi) = min_max(t.iter().map(|p| p.1)).unwrap();
            assert!(lo <= 1e-9 && hi >= 1.0 - 1e-9, "ticks {t:?} cover [0, 1]");
        }
        // Title and axis labels are there, escaped as needed.
        for s in ["y = x²", "x (m)", "y (m²)"] {
            assert!(texts.iter().any(|(_, t)| t == s), "text {s}");
        }
        // A single labelled series: no legend.
        assert!(!texts.iter().any(|(_, t)| t == "x²"));
    }

    #[test]
    fn svg_is_an_inlineable_document() {
        let (x, y) = parabola(10);
        let fig = Figure::new("fig_doc", "T", "x", "y").line("", Colour::Fit, x, y);
        let svg = svg(&fig, (400, 300)).unwrap();
        assert!(svg.starts_with("<svg "), "{}", &svg[..40]);
        assert!(svg.trim_end().ends_with("</svg>"));
        let root = &elements(&svg, "svg")[0];
        assert_eq!(root["width"], "400");
        assert_eq!(root["height"], "300");
        assert_eq!(root["viewBox"], "0 0 400 300");
        assert_eq!(root["xmlns"], "http://www.w3.org/2000/svg");
        assert_eq!(svg.matches("<svg").count(), 1);
        // The white background.
        let bg = &elements(&svg, "rect")[0];
        assert_eq!(bg["fill"], "#FFFFFF");
        assert_eq!(
            (bg["width"].as_str(), bg["height"].as_str()),
            ("400", "300")
        );
    }

    #[test]
    fn nan_splits_a_line_into_two_polylines() {
        let x: Vec<f64> = (0..20).map(f64::from).collect();
        let mut y: Vec<f64> = x.iter().map(|v| v.sin()).collect();
        y[10] = f64::NAN;
        let fig = Figure::new("fig_nan", "gap", "t (s)", "F (N)").line(
            "F",
            Colour::Simulated,
            x.clone(),
            y,
        );
        let svg = svg(&fig, SIZE).unwrap();
        let lines = polylines(&svg, &Colour::Simulated.hex());
        assert_eq!(lines.len(), 2, "{lines:?}");
        assert_eq!((lines[0].len(), lines[1].len()), (10, 9));
        // Nothing is drawn across the gap: the first run ends left of the
        // second's start.
        let (xr, yr) = fig.ranges().unwrap();
        let axes = Axes::read(&svg, xr, yr);
        assert!((axes.data_x(lines[0][9].0) - 9.0).abs() <= axes.tol_x());
        assert!((axes.data_x(lines[1][0].0) - 11.0).abs() <= axes.tol_x());
        // And the PNG draws it too, without failing.
        assert!(png(&fig, SIZE).is_ok());
    }

    #[test]
    fn explicit_range_clips_lines_to_the_axes() {
        let (x, y) = noisy(400);
        let fig = Figure::new("fig_clip", "clipped", "x", "y")
            .line("", Colour::Measured, x, y)
            .with_x_range(0.5, 2.0)
            .with_y_range(-0.5, 0.5);
        let svg = svg(&fig, SIZE).unwrap();
        let axes = Axes::read(&svg, (0.5, 2.0), (-0.5, 0.5));
        let lines = polylines(&svg, &Colour::Measured.hex());
        assert!(lines.len() > 2, "the wiggle leaves and re-enters the box");
        for p in lines.iter().flatten() {
            assert!(p.0 >= axes.left && p.0 <= axes.right, "{p:?}");
            assert!(p.1 >= axes.top && p.1 <= axes.bottom, "{p:?}");
        }
    }

    #[test]
    fn points_and_band_render_as_circles_and_polygon() {
        let x: Vec<f64> = (0..30).map(|i| f64::from(i) * 0.1).collect();
        let mid: Vec<f64> = x.iter().map(|v| v.cos()).collect();
        let lower: Vec<f64> = mid.iter().map(|v| v - 0.2).collect();
        let upper: Vec<f64> = mid.iter().map(|v| v + 0.3).collect();
        let px: Vec<f64> = (0..25).map(|i| f64::from(i) * 0.12).collect();
        let py: Vec<f64> = px.iter().map(|v| v.cos() + 0.05).collect();
        let fig = Figure::new("fig_mix", "mix", "t (s)", "v (m/s)")
            .band(
                "95 % band",
                Colour::Band,
                x.clone(),
                lower.clone(),
                upper.clone(),
            )
            .points("measured", Colour::Measured, px, py)
            .line("fit", Colour::Fit, x.clone(), mid);
        let svg = svg(&fig, SIZE).unwrap();

        let circles: Vec<_> = elements(&svg, "circle")
            .into_iter()
            .filter(|c| c["fill"] == Colour::Measured.hex())
            .collect();
        assert_eq!(circles.len(), 25 + 1, "25 points and the legend's sample");
        assert!(circles.iter().all(|c| c["r"] == "3"));

        let polygons: Vec<_> = elements(&svg, "polygon")
            .into_iter()
            .filter(|p| p["fill"] == Colour::Band.hex())
            .collect();
        assert_eq!(polygons.len(), 1);
        assert_eq!(polygons[0]["opacity"], "0.25");
        let poly = parse_points(&polygons[0]["points"]);
        assert_eq!(poly.len(), 60, "upper edge then lower edge");
        let (xr, yr) = fig.ranges().unwrap();
        let axes = Axes::read(&svg, xr, yr);
        let first = (axes.data_x(poly[0].0), axes.data_y(poly[0].1));
        let last = (axes.data_x(poly[59].0), axes.data_y(poly[59].1));
        assert!(
            (first.0 - x[0]).abs() <= axes.tol_x() && (first.1 - upper[0]).abs() <= axes.tol_y()
        );
        assert!((last.0 - x[0]).abs() <= axes.tol_x() && (last.1 - lower[0]).abs() <= axes.tol_y());
        let turn = (axes.data_x(poly[29].0), axes.data_y(poly[29].1));
        assert!(
            (turn.0 - x[29]).abs() <= axes.tol_x() && (turn.1 - upper[29]).abs() <= axes.tol_y()
        );

        // Three labelled series: a legend with every label, in order, and a
        // filled swatch for the band.
        let labels: Vec<String> = texts(&svg)
            .into_iter()
            .map(|(_, t)| t)
            .filter(|t| ["95 % band", "measured", "fit"].contains(&t.as_str()))
            .collect();
        assert_eq!(labels, ["95 % band", "measured", "fit"]);
        let swatches = elements(&svg, "rect")
            .into_iter()
            .filter(|r| r["fill"] == Colour::Band.hex())
            .count();
        assert_eq!(swatches, 1);

        // A NaN in the band splits it in two polygons.
        let mut broken = fig.clone();
        if let SeriesKind::Band { upper } = &mut broken.series[0].kind {
            upper[15] = f64::NAN;
        }
        let svg = super::svg(&broken, SIZE).unwrap();
        let polygons = elements(&svg, "polygon")
            .into_iter()
            .filter(|p| p["fill"] == Colour::Band.hex())
            .count();
        assert_eq!(polygons, 2);
    }

    // --- ranges and errors ------------------------------------------------------

    fn close(a: (f64, f64), b: (f64, f64)) -> bool {
        (a.0 - b.0).abs() < 1e-12 && (a.1 - b.1).abs() < 1e-12
    }

    #[test]
    fn ranges_have_margins_explicit_ranges_and_degenerate_widening() {
        let x: Vec<f64> = (0..=10).map(f64::from).collect();
        let y: Vec<f64> = x.iter().map(|v| v * 0.4 - 1.0).collect(); // -1 ..= 3
        let fig =
            Figure::new("fig_r", "", "", "").line("a", Colour::Measured, x.clone(), y.clone());
        let (xr, yr) = fig.ranges().unwrap();
        assert!(close(xr, (-0.3, 10.3)), "{xr:?}");
        assert!(close(yr, (-1.12, 3.12)), "{yr:?}");

        // NaN skipped; a band's upper edge counts; all series count.
        let mut y2 = y.clone();
        y2[3] = f64::NAN;
        let fig2 = Figure::new("fig_r2", "", "", "")
            .line("a", Colour::Measured, x.clone(), y2)
            .band(
                "b",
                Colour::Band,
                vec![2.0, f64::NAN, 12.0],
                vec![0.0, 50.0, 0.0],
                vec![1.0, 60.0, 5.0],
            );
        let (xr, yr) = fig2.ranges().unwrap();
        assert!(close(xr, (-0.36, 12.36)), "{xr:?}");
        assert!(close(yr, (-1.18, 5.18)), "{yr:?}");

        // Explicit x: used as is, and y covers the points inside it only.
        let fig3 = fig.clone().with_x_range(2.0, 4.0);
        let (xr, yr) = fig3.ranges().unwrap();
        assert_eq!(xr, (2.0, 4.0));
        assert!(close(yr, (-0.2 - 0.024, 0.6 + 0.024)), "{yr:?}");
        let fig4 = fig.clone().with_y_range(-5.0, 5.0);
        assert_eq!(fig4.ranges().unwrap().1, (-5.0, 5.0));

        // Degenerate: all equal.
        let flat = Figure::new("fig_flat", "", "", "").line(
            "",
            Colour::Fit,
            vec![1.0, 1.0],
            vec![5.0, 5.0],
        );
        let (xr, yr) = flat.ranges().unwrap();
        assert!(close(xr, (0.95, 1.05)), "{xr:?}");
        assert!(close(yr, (4.75, 5.25)), "{yr:?}");
        let zero =
            Figure::new("fig_zero", "", "", "").points("", Colour::Fit, vec![0.0], vec![0.0]);
        assert_eq!(zero.ranges().unwrap(), ((-1.0, 1.0), (-1.0, 1.0)));
        let neg =
            Figure::new("fig_neg", "", "", "").points("", Colour::Fit, vec![-2.0], vec![-2.0]);
        assert!(close(neg.ranges().unwrap().0, (-2.1, -1.9)));
        // And it draws.
        assert!(svg(&zero, SIZE).is_ok());
        assert!(svg(&flat, SIZE).is_ok());
    }

    #[test]
    fn errors_name_the_figure_and_the_series() {
        let msg = |r: Result<Ranges, PlotError>| r.unwrap_err().to_string();

        let bad = Figure::new("fig_len", "", "", "").line(
            "force",
            Colour::Measured,
            vec![1.0, 2.0],
            vec![1.0],
        );
        let m = msg(bad.ranges());
        assert!(
            m.contains("fig_len") && m.contains("force") && m.contains('2') && m.contains('1'),
            "{m}"
        );
        assert!(matches!(
            svg(&bad, SIZE),
            Err(PlotError::LengthMismatch { .. })
        ));
        assert!(matches!(
            png(&bad, SIZE),
            Err(PlotError::LengthMismatch { .. })
        ));

        let band = Figure::new("fig_band", "", "", "").band(
            "spread",
            Colour::Band,
            vec![1.0, 2.0],
            vec![0.0, 0.0],
            vec![1.0],
        );
        let m = msg(band.ranges());
        assert!(m.contains("fig_band") && m.contains("spread"), "{m}");
        assert!(matches!(band.ranges(), Err(PlotError::BandLength { .. })));

        let empty = Figure::new("fig_empty", "", "", "");
        assert!(msg(empty.ranges()).contains("fig_empty"));
        let nan = Figure::new("fig_nan_only", "", "", "").line(
            "v",
            Colour::Fit,
            vec![f64::NAN, 1.0],
            vec![1.0, f64::INFINITY],
        );
        let m = msg(nan.ranges());
        assert!(m.contains("fig_nan_only") && m.contains("no finite"), "{m}");
        assert!(matches!(svg(&nan, SIZE), Err(PlotError::NoData { .. })));
        assert!(matches!(png(&nan, SIZE), Err(PlotError::NoData { .. })));

        let ok = Figure::new("fig_ok", "", "", "").line(
            "v",
            Colour::Fit,
            vec![0.0, 1.0],
            vec![0.0, 1.0],
        );
        for (lo, hi) in [
            (f64::NAN, 1.0),
            (0.0, f64::INFINITY),
            (1.0, 1.0),
            (2.0, 1.0),
            (-f64::MAX, f64::MAX),
        ] {
            let m = msg(ok.clone().with_x_range(lo, hi).ranges());
            assert!(m.contains("fig_ok") && m.contains("x range"), "{m}");
            let m = msg(ok.clone().with_y_range(lo, hi).ranges());
            assert!(m.contains("fig_ok") && m.contains("y range"), "{m}");
        }
        let outside = ok.clone().with_x_range(5.0, 6.0);
        assert!(msg(outside.ranges()).contains("fig_ok"));
        let huge = Figure::new("fig_huge", "", "", "").points(
            "",
            Colour::Fit,
            vec![-1e308, 1e308],
            vec![0.0, 1.0],
        );
        assert!(msg(huge.ranges()).contains("fig_huge"));

        for size in [
            (0, 480),
            (640, 0),
            (0, 0),
            (20, 20),
            (100_000, 100_000),
            (u32::MAX, u32::MAX),
        ] {
            let e = svg(&ok, size).unwrap_err();
            assert!(
                matches!(e, PlotError::Size { .. }) && e.to_string().contains("fig_ok"),
                "{e}"
            );
            assert!(matches!(png(&ok, size), Err(PlotError::Size { .. })));
        }
        // The smallest allowed size draws.
        assert!(png(&ok, MIN_SIZE).is_ok());
    }

    // --- decimation -------------------------------------------------------------

    #[test]
    fn decimate_keeps_bucket_extremes_ends_and_order() {
        let (x, y) = noisy(10_000);
        let buckets = 100;
        let (dx, dy) = decimate(&x, &y, buckets);
        assert!(
            dx.len() <= 4 * buckets && dx.len() >= 2 * buckets,
            "{}",
            dx.len()
        );
        assert_eq!(dx.len(), dy.len());
        assert_eq!((dx[0], dy[0]), (x[0], y[0]));
        assert_eq!((dx[dx.len() - 1], dy[dy.len() - 1]), (x[9999], y[9999]));
        assert!(dx.windows(2).all(|w| w[0] <= w[1]), "sorted by x");
        // Every kept point is an original one.
        let originals: HashSet<(u64, u64)> = x
            .iter()
            .zip(&y)
            .map(|(a, b)| (a.to_bits(), b.to_bits()))
            .collect();
        assert!(dx
            .iter()
            .zip(&dy)
            .all(|(a, b)| originals.contains(&(a.to_bits(), b.to_bits()))));
        // Each bucket's min and max survive (buckets recomputed here).
        let bucket = |v: f64| {
            ((v - x[0]) / (x[9999] - x[0]) * buckets as f64)
                .floor()
                .min(buckets as f64 - 1.0) as usize
        };
        let mut mins = vec![f64::INFINITY; buckets];
        let mut maxs = vec![f64::NEG_INFINITY; buckets];
        for (&a, &b) in x.iter().zip(&y) {
            mins[bucket(a)] = mins[bucket(a)].min(b);
            maxs[bucket(a)] = maxs[bucket(a)].max(b);
        }
        let mut kept_min = vec![f64::INFINITY; buckets];
        let mut kept_max = vec![f64::NEG_INFINITY; buckets];
        for (&a, &b) in dx.iter().zip(&dy) {
            kept_min[bucket(a)] = kept_min[bucket(a)].min(b);
            kept_max[bucket(a)] = kept_max[bucket(a)].max(b);
        }
        assert_eq!(mins, kept_min);
        assert_eq!(maxs, kept_max);
    }

    #[test]
    fn decimate_leaves_short_or_unsuitable_input_unchanged() {
        let (x, y) = noisy(399);
        assert_eq!(
            decimate(&x, &y, 100),
            (x.clone(), y.clone()),
            "shorter than 4 * buckets"
        );
        assert_eq!(decimate(&x, &y, 0), (x.clone(), y.clone()));
        assert_eq!(decimate(&x, &y[..10], 10), (x.clone(), y[..10].to_vec()));
        let mut shuffled = x.clone();
        shuffled.swap(3, 300);
        assert_eq!(decimate(&shuffled, &y, 10), (shuffled.clone(), y.clone()));
        let same = vec![1.0; 399];
        assert_eq!(
            decimate(&same, &y, 10),
            (same.clone(), y.clone()),
            "one distinct x"
        );
        // A NaN survives as the break it draws.
        let (x, mut y) = noisy(4000);
        y[2000] = f64::NAN;
        let (dx, dy) = decimate(&x, &y, 50);
        assert!(dx.len() < 400);
        let gap = dy.iter().position(|v| v.is_nan()).expect("break kept");
        assert_eq!(dx[gap], x[2000]);
        assert!(dx[gap - 1] <= x[1999] && dx[gap + 1] >= x[2001]);
    }

    /// Per plot column, the top and bottom rows of pixels near `colour`.
    fn column_extents(
        rgb: &[u8],
        (w, h): (u32, u32),
        colour: (u8, u8, u8),
    ) -> Vec<Option<(usize, usize)>> {
        let (w, h) = (w as usize, h as usize);
        let near = |i: usize| {
            let p = &rgb[i * 3..i * 3 + 3];
            (p[0] as i32 - colour.0 as i32).abs()
                + (p[1] as i32 - colour.1 as i32).abs()
                + (p[2] as i32 - colour.2 as i32).abs()
                < 40
        };
        (0..w)
            .map(|c| {
                let rows: Vec<usize> = (0..h).filter(|&r| near(r * w + c)).collect();
                rows.first().map(|&top| (top, *rows.last().unwrap()))
            })
            .collect()
    }

    #[test]
    fn decimated_line_draws_the_same_envelope() {
        let (x, y) = noisy(30_000);
        let fig =
            Figure::new("fig_long", "long", "t (s)", "F (N)").line("F", Colour::Measured, x, y);
        let opts = Opts {
            decimate: false,
            ..Opts::default()
        };
        let full = render_rgb(&fig, SIZE, opts).unwrap();
        let thin = render_rgb(&fig, SIZE, Opts::default()).unwrap();
        let a = column_extents(&full, SIZE, Colour::Measured.rgb());
        let b = column_extents(&thin, SIZE, Colour::Measured.rgb());
        let drawn = a.iter().filter(|c| c.is_some()).count();
        assert!(drawn > 400, "the line spans the plot: {drawn} columns");
        let mut worst = 0usize;
        for (c, (ea, eb)) in a.iter().zip(&b).enumerate() {
            match (ea, eb) {
                (Some((t0, b0)), Some((t1, b1))) => {
                    worst = worst.max(t0.abs_diff(*t1)).max(b0.abs_diff(*b1))
                }
                (None, None) => {}
                _ => panic!("column {c}: drawn in one and not the other"),
            }
        }
        // Buckets are the pixel columns: the extents agree but for the pixel
        // that rounding a wide stroke's corners may move (the stroke's
        // direction at a column's extreme differs between the two).
        assert!(worst <= 1, "envelopes differ by {worst} px");
        let exact = a
            .iter()
            .zip(&b)
            .filter(|(ea, eb)| ea.is_some() && ea == eb)
            .count();
        assert!(
            exact * 4 >= drawn * 3,
            "{exact} of {drawn} columns agree exactly"
        );
        assert_ne!(full, thin, "the two renders did draw different point sets");

        // And the SVG stays small: about four points per plot column.
        let svg = svg(&fig, SIZE).unwrap();
        let lines = polylines(&svg, &Colour::Measured.hex());
        let points: usize = lines.iter().map(Vec::len).sum();
        assert!(points <= 4 * SIZE.0 as usize, "{points} points drawn");
        assert!(svg.len() < 120_000, "{} bytes", svg.len());
    }

    #[test]
    fn long_loops_are_drawn_pixel_exact_with_repeats_dropped() {
        // A friction loop: x not monotone, so no column decimation; the
        // points that repeat the previous pixel are dropped, nothing else.
        let n = 30_000;
        let (x, y): (Vec<f64>, Vec<f64>) = (0..n)
            .map(|i| {
                let a = i as f64 / n as f64 * 3.0 * std::f64::consts::TAU;
                let r = 1.0 + 0.02 * (i as f64 / n as f64);
                (r * a.cos(), r * a.sin() + 0.3 * (3.0 * a).sin())
            })
            .unzip();
        let fig = Figure::new("fig_loop", "loop", "v (m/s)", "F (N)")
            .line("", Colour::Simulated, x.clone(), y.clone())
            .with_x_range(-1.2, 1.2)
            .with_y_range(-1.5, 1.5);
        let svg_text = svg(&fig, SIZE).unwrap();
        let lines = polylines(&svg_text, &Colour::Simulated.hex());
        assert_eq!(lines.len(), 1);
        let drawn = &lines[0];
        assert!(drawn.len() < n / 5, "{} points drawn", drawn.len());
        let axes = Axes::read(&svg_text, (-1.2, 1.2), (-1.5, 1.5));
        let (w, h) = (axes.right - axes.left, axes.bottom - axes.top);
        let mut expected: Vec<(f64, f64)> = vec![];
        for (&a, &b) in x.iter().zip(&y) {
            let t = (a + 1.2) / 2.4;
            let u = (b + 1.5) / 3.0;
            let p = (
                axes.left + (w * t + 1e-3).floor(),
                axes.bottom + (-h * u - 1e-3).ceil(),
            );
            if expected.last() != Some(&p) {
                expected.push(p);
            }
        }
        assert_eq!(drawn, &expected);
    }

    #[test]
    fn legend_goes_where_the_data_is_not() {
        let n = 2000;
        let (x, y): (Vec<f64>, Vec<f64>) = (0..n)
            .map(|i| {
                let a = i as f64 / n as f64 * std::f64::consts::TAU;
                (a.cos(), a.sin())
            })
            .unzip();
        let ring = Figure::new("fig_ring", "ring", "x", "y")
            .line("outer", Colour::Simulated, x.clone(), y.clone())
            .points(
                "inner",
                Colour::Measured,
                x.iter().map(|v| v * 0.8).collect::<Vec<_>>(),
                y.iter().map(|v| v * 0.8).collect::<Vec<_>>(),
            );
        let (x, y) = parabola(100);
        let rising = Figure::new("fig_rise", "rise", "x", "y")
            .line("a", Colour::Measured, x.clone(), y.clone())
            .line("b", Colour::Fit, x.clone(), x);
        for fig in [ring, rising] {
            let svg_text = svg(&fig, SIZE).unwrap();
            let legend = elements(&svg_text, "rect")
                .into_iter()
                .find(|r| r["opacity"] == "0.85")
                .expect("legend background");
            let (lx, ly) = (num(&legend, "x"), num(&legend, "y"));
            let (lw, lh) = (num(&legend, "width"), num(&legend, "height"));
            let inside =
                |&(px, py): &(f64, f64)| px > lx && px < lx + lw && py > ly && py < ly + lh;
            let mut data: Vec<(f64, f64)> = vec![];
            for c in [Colour::Simulated, Colour::Measured, Colour::Fit] {
                // The legend's own samples are short two-point lines.
                for line in polylines(&svg_text, &c.hex()) {
                    if line.len() > 2 {
                        data.extend(line);
                    }
                }
            }
            for c in elements(&svg_text, "circle") {
                data.push((num(&c, "cx"), num(&c, "cy")));
            }
            let covered: Vec<_> = data.iter().filter(|p| inside(p)).collect();
            // Only the legend's own point sample may sit inside it.
            assert!(
                covered.len() <= 1,
                "{}: {covered:?} under the legend",
                fig.id
            );
        }
    }

    // --- PNG ----------------------------------------------------------------------

    #[test]
    fn png_decodes_as_rgb8_with_background_line_and_text() {
        let (x, y) = parabola(200);
        let fig = Figure::new("fig_png", "Friction force", "t (s)", "F (N)").line(
            "F",
            Colour::Measured,
            x,
            y,
        );
        let bytes = png(&fig, SIZE).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        let decoder = ::png::Decoder::new(std::io::Cursor::new(&bytes));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), SIZE);
        assert_eq!(info.color_type, ::png::ColorType::Rgb);
        assert_eq!(info.bit_depth, ::png::BitDepth::Eight);
        let px = |x: usize, y: usize| {
            let i = (y * info.line_size) + x * 3;
            (buf[i], buf[i + 1], buf[i + 2])
        };
        assert_eq!(px(0, 0), (255, 255, 255));
        assert_eq!(px(639, 479), (255, 255, 255));
        let m = Colour::Measured.rgb();
        let line = (0..480)
            .flat_map(|y| (0..640).map(move |x| (x, y)))
            .filter(|&(x, y)| px(x, y) == m)
            .count();
        assert!(line > 300, "{line} pixels in the Measured colour");
        // The title (black, centred at the top) was rasterised with the font.
        let dark = (0..30)
            .flat_map(|y| (100..540).map(move |x| (x, y)))
            .filter(|&(x, y)| {
                let (r, g, b) = px(x, y);
                r < 90 && g < 90 && b < 90
            });
        let dark: Vec<_> = dark.collect();
        assert!(
            dark.len() > 50,
            "{} dark pixels in the title band",
            dark.len()
        );
        let (lo, hi) = min_max(dark.iter().map(|p| p.0 as f64)).unwrap();
        assert!(
            lo > 200.0 && hi < 440.0,
            "title centred: columns {lo}..{hi}"
        );
        // And it matches the raw buffer the encoder was given.
        assert_eq!(buf, render_rgb(&fig, SIZE, Opts::default()).unwrap());
    }

    #[test]
    fn odd_figures_draw_or_fail_cleanly() {
        let line = |x: Vec<f64>, y: Vec<f64>| {
            Figure::new("fig_odd", "", "", "").line("", Colour::Fit, x, y)
        };
        let ranges = [
            (0.0, 1e-300),
            (1e300, 1.000001e300),
            (-1e300, 1e300),
            (0.0, 5e-320),
            (-1e-9, 1e-9),
            (123456.0, 123456.001),
        ];
        for (lo, hi) in ranges {
            let fig = line(vec![lo, hi], vec![lo, hi]);
            let ranged = fig.clone().with_x_range(lo, hi).with_y_range(lo, hi);
            for f in [&fig, &ranged] {
                if let Ok(svg) = svg(f, (320, 240)) {
                    assert!(svg.starts_with("<svg"));
                }
                let _ = png(f, (320, 240));
            }
        }
        // Infinities are breaks, a lone point draws nothing, data wholly
        // outside an explicit range draws nothing: none of it fails.
        let inf = line(
            vec![0.0, 1.0, 2.0, 3.0, 4.0],
            vec![1.0, f64::INFINITY, 2.0, f64::NEG_INFINITY, 3.0],
        )
        .line("lone", Colour::Other(3), vec![2.5], vec![2.5])
        .points(
            "",
            Colour::Other(1),
            vec![f64::NAN, 1.0],
            vec![1.0, f64::NAN],
        )
        .band("", Colour::Band, Vec::new(), Vec::new(), Vec::new());
        let svg_text = svg(&inf, SIZE).unwrap();
        assert_eq!(
            polylines(&svg_text, &Colour::Fit.hex()).len(),
            0,
            "no run has two points"
        );
        assert!(png(&inf, SIZE).is_ok());
        let away = line(vec![10.0, 11.0], vec![10.0, 11.0])
            .with_x_range(0.0, 1.0)
            .with_y_range(0.0, 1.0);
        assert!(polylines(&svg(&away, SIZE).unwrap(), &Colour::Fit.hex()).is_empty());
        // A segment crossing the box from far outside is cut at the box.
        let across = line(vec![-1e12, 1e12], vec![-1e12, 1e12])
            .with_x_range(0.0, 1.0)
            .with_y_range(0.0, 1.0);
        let svg_text = svg(&across, SIZE).unwrap();
        let lines = polylines(&svg_text, &Colour::Fit.hex());
        let axes = Axes::read(&svg_text, (0.0, 1.0), (0.0, 1.0));
        assert_eq!(
            lines,
            [vec![(axes.left, axes.bottom), (axes.right, axes.top)]]
        );
        // Long, odd text is escaped and does not break the layout.
        let text = Figure::new("fig_text", "<a & \"b\"> ".repeat(20), "x <m>", "")
            .line("a", Colour::Measured, vec![0.0, 1.0], vec![0.0, 1.0])
            .line("b & c", Colour::Simulated, vec![0.0, 1.0], vec![1.0, 0.0]);
        let svg_text = svg(&text, MIN_SIZE).unwrap();
        assert!(svg_text.contains("x &lt;m&gt;") && svg_text.contains("b &amp; c"));
        assert!(png(&text, MIN_SIZE).is_ok());
    }

    // --- small pieces ----------------------------------------------------------------

    #[test]
    fn tick_format_chooses_digits_from_the_step() {
        let f = |lo: f64, hi: f64, n: usize| {
            let t = ticks(lo, hi, n);
            let fmt = TickFormat::for_ticks(lo, hi, &t);
            t.iter().map(|v| fmt.format(*v)).collect::<Vec<_>>()
        };
        assert_eq!(f(0.0, 1.0, 6), ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]);
        assert_eq!(f(0.0, 100.0, 6), ["0", "20", "40", "60", "80", "100"]);
        assert_eq!(f(-0.05, 0.05, 3), ["-0.05", "0.00", "0.05"]);
        let tiny = f(0.0, 4e-6, 5);
        assert_eq!(tiny[0], "0");
        assert!(tiny[1..].iter().all(|s| s.contains('e')), "{tiny:?}");
        let big = f(1e6, 3e6, 3);
        assert!(big.iter().all(|s| s.contains("e6")), "{big:?}");
        // Distinct labels for distinct ticks.
        let labels = f(1.0, 1.0 + 1e-4, 10);
        assert_eq!(
            labels.iter().collect::<HashSet<_>>().len(),
            labels.len(),
            "{labels:?}"
        );
    }

    #[test]
    fn colours_are_okabe_ito() {
        assert_eq!(Colour::Measured.hex(), "#0072B2");
        assert_eq!(Colour::Simulated.hex(), "#D55E00");
        assert_eq!(Colour::Fit.hex(), "#009E73");
        assert_eq!(Colour::Band.hex(), "#56B4E9");
        assert_eq!(Colour::Other(0).hex(), "#E69F00");
        assert_eq!(Colour::Other(8), Colour::Other(8));
        assert_eq!(Colour::Other(8).rgb(), Colour::Other(0).rgb());
        let all: HashSet<_> = (0..8).map(|i| Colour::Other(i).rgb()).collect();
        assert_eq!(all, OKABE_ITO.into_iter().collect());
    }
}
