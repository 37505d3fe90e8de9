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
//!   point inside the axis box, at most one per 2 × 2 pixel cell; a dots
//!   series the same with `r="1"`, at most one per pixel;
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
//! - a heat map: one `<rect>` per cell, filled with its value's colour on
//!   the viridis scale ([`heat`]), a NaN cell filled `#D9D9D9` with a ×
//!   of two `#595959` polylines; beside the plot a colour bar of 128
//!   `<rect>`s, its tick labels and label as `<text>`, and a NaN key (a
//!   marked cell and the text `NaN`) below it.
//!
//! Colours come from the Okabe–Ito palette ([`Colour::rgb`], [`Colour::hex`];
//! the SVG writes them as upper-case `#RRGGBB`).

use plotters::prelude::RGBColor;

mod axes;
mod decimation;
mod figure;
mod geometry;
pub mod heat;
mod legend;
mod render;
#[cfg(test)]
mod tests;

use render::{encode_png, render_rgb, render_svg, Opts};

pub use decimation::decimate;
pub use figure::{AxisRange, Colour, Figure, PlotError, Ranges, Series, SeriesKind, OKABE_ITO};
pub use heat::ColourScale;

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
/// A dot of a dense cloud ([`SeriesKind::Dots`]).
const DOT_RADIUS: i32 = 1;
/// Points closer than this many pixels (same cell) are drawn once.
const POINT_CELL: i64 = 2;
const BAND_ALPHA: f64 = 0.25;
const GRID: RGBColor = RGBColor(0xE1, 0xE1, 0xE1);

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
