//! Rendering: the SVG and bitmap backends, the embedded font, and the
//! drawing of a figure's axes, series and legend.

use std::collections::HashSet;
use std::fmt::Display;
use std::sync::OnceLock;

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::axes::{text_width, ticks, TickFormat};
use super::figure::{Figure, PlotError, Ranges, Series, SeriesKind};
use super::geometry::{clip_polygon, clip_polyline, decimate_piece, finite_runs, Pixels, Rect};
use super::heat;
use super::legend::Occupancy;
use super::{
    BAND_ALPHA, DESC_PX, DOT_RADIUS, FONT_BYTES, FONT_FAMILY, GRID, LEGEND_PX, LINE_WIDTH,
    MAX_SIDE, MIN_SIZE, POINT_CELL, POINT_RADIUS, TICK_PX, TITLE_PX,
};

#[derive(Debug, Clone, Copy)]
pub(super) struct Opts {
    /// Decimate long line series to the plot width (off only in tests).
    pub(super) decimate: bool,
    /// Draw lines segment by segment: plotters 0.3.7 rasterises a wide
    /// polyline as one polygon whose inner miter joins shoot far out of the
    /// plot at sharp turns (noisy data), so the bitmap gets one quad per
    /// segment instead. The SVG keeps polylines (the browser joins them).
    pub(super) segments: bool,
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

pub(super) fn render_svg(fig: &Figure, size: (u32, u32), opts: Opts) -> Result<String, PlotError> {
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
pub(super) fn render_rgb(fig: &Figure, size: (u32, u32), opts: Opts) -> Result<Vec<u8>, PlotError> {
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

pub(super) fn encode_png(
    fig: &Figure,
    (w, h): (u32, u32),
    rgb: &[u8],
) -> Result<Vec<u8>, PlotError> {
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

/// The chart a figure is drawn on: data coordinates on both axes.
type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

fn draw_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &Figure,
    ranges: Ranges,
    opts: Opts,
) -> Result<(), PlotError> {
    let ((x0, x1), (y0, y1)) = ranges;
    let e = draw_error::<DrawingAreaErrorKind<DB::ErrorType>>(fig);
    root.fill(&WHITE).map_err(&e)?;
    let (w, h) = root.dim_in_pixel();
    // A heat map keeps a strip on the right for its colour bar.
    let scale = heat::scale_of(fig);
    let (root, strip) = match scale {
        Some(_) => {
            let (main, strip) = root.split_horizontally(w.saturating_sub(heat::BAR_STRIP));
            (main, Some(strip))
        }
        None => (root.clone(), None),
    };
    let root = &root;
    let w = if strip.is_some() {
        w.saturating_sub(heat::BAR_STRIP)
    } else {
        w
    };

    let layout = Layout::of(fig, (w, h), ranges);
    let mut chart = layout.chart(root, fig, ranges)?;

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
    let mut plot = Plot {
        fig,
        rect,
        pixels: Pixels { rect, w: pw, h: ph },
        buckets,
        segments: opts.segments,
        occupancy: Occupancy::new(),
    };

    // Heat-map cells and bands first, so that lines and points stay on top
    // of them.
    for s in &fig.series {
        if let SeriesKind::Heat { z, cell, scale } = &s.kind {
            plot.draw_heat(&mut chart, s, z, *cell, scale)?;
        }
    }
    for s in &fig.series {
        if let SeriesKind::Band { upper } = &s.kind {
            plot.draw_band(&mut chart, s, upper)?;
        }
    }
    for s in &fig.series {
        match s.kind {
            SeriesKind::Band { .. } | SeriesKind::Heat { .. } => {}
            SeriesKind::Line => plot.draw_line(&mut chart, s)?,
            SeriesKind::Points | SeriesKind::Dots => plot.draw_points(&mut chart, s)?,
        }
    }

    draw_legend(&mut chart, fig, &plot.occupancy, (pw, ph))?;
    if let (Some(strip), Some(scale)) = (&strip, scale) {
        let (_, rows) = chart.plotting_area().get_pixel_range();
        heat::draw_colour_bar(strip, fig, scale, (rows.start, rows.end))?;
    }
    Ok(())
}

/// A figure's layout: margins, title and label areas, and the ticks'
/// counts and formats, chosen from the plot size.
struct Layout {
    /// The margins: top, bottom, left, right.
    margins: (u32, u32, u32, u32),
    /// The height of the x axis' label area.
    x_area: u32,
    /// The width of the y axis' label area.
    y_area: u32,
    /// The number of ticks on the x axis.
    nx: usize,
    /// The number of ticks on the y axis.
    ny: usize,
    /// The format of the x axis' ticks.
    xfmt: TickFormat,
    /// The format of the y axis' ticks.
    yfmt: TickFormat,
}

impl Layout {
    /// The layout of `fig` on an area of `w` x `h` pixels.
    fn of(fig: &Figure, (w, h): (u32, u32), ((x0, x1), (y0, y1)): Ranges) -> Layout {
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
        Layout {
            margins: (m_top, m_bottom, m_left, m_right),
            x_area,
            y_area,
            nx,
            ny,
            xfmt,
            yfmt,
        }
    }

    /// Builds the chart on `root` with this layout and draws its title,
    /// grid, axes and their labels.
    fn chart<'a, DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        fig: &Figure,
        ((x0, x1), (y0, y1)): Ranges,
    ) -> Result<Chart<'a, DB>, PlotError> {
        let e = draw_error::<DrawingAreaErrorKind<DB::ErrorType>>(fig);
        let (m_top, m_bottom, m_left, m_right) = self.margins;
        let mut builder = ChartBuilder::on(root);
        builder
            .margin_top(m_top)
            .margin_bottom(m_bottom)
            .margin_left(m_left)
            .margin_right(m_right)
            .x_label_area_size(self.x_area)
            .y_label_area_size(self.y_area);
        if !fig.title.is_empty() {
            builder.caption(&fig.title, (FONT_FAMILY, TITLE_PX));
        }
        let mut chart = builder.build_cartesian_2d(x0..x1, y0..y1).map_err(&e)?;

        let format_x = |v: &f64| self.xfmt.format(*v);
        let format_y = |v: &f64| self.yfmt.format(*v);
        {
            let mut mesh = chart.configure_mesh();
            mesh.x_labels(self.nx)
                .y_labels(self.ny)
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
        Ok(chart)
    }
}

/// The plot area series are drawn in: its data rectangle and pixels, the
/// decimation's buckets, whether lines go segment by segment, and what the
/// series drawn so far cover (for the legend's place).
struct Plot<'f> {
    fig: &'f Figure,
    rect: Rect,
    pixels: Pixels,
    buckets: usize,
    segments: bool,
    occupancy: Occupancy,
}

impl Plot<'_> {
    /// Draws a heat map's cells, a × on each NaN cell.
    fn draw_heat<DB: DrawingBackend>(
        &mut self,
        chart: &mut Chart<'_, DB>,
        s: &Series,
        z: &[f64],
        cell: (f64, f64),
        scale: &heat::ColourScale,
    ) -> Result<(), PlotError> {
        let e = draw_error::<DrawingAreaErrorKind<DB::ErrorType>>(self.fig);
        let rect = self.rect;
        let (hw, hh) = (0.5 * cell.0, 0.5 * cell.1);
        let clamp = |(x, y): (f64, f64)| (x.clamp(rect.x0, rect.x1), y.clamp(rect.y0, rect.y1));
        let mut cells = Vec::new();
        let mut marks = Vec::new();
        for ((&x, &y), &v) in s.x.iter().zip(&s.y).zip(z) {
            if !(x.is_finite() && y.is_finite()) {
                continue;
            }
            let a = clamp((x - hw, y + hh));
            let b = clamp((x + hw, y - hh));
            if a.0 >= b.0 || a.1 <= b.1 {
                continue;
            }
            let (r, g, bl) = scale.colour(v);
            cells.push(Rectangle::new([a, b], RGBColor(r, g, bl).filled()));
            if v.is_nan() {
                marks.push(vec![a, b]);
                marks.push(vec![(a.0, b.1), (b.0, a.1)]);
            }
            self.occupancy.mark(&rect, (x, y));
        }
        chart.draw_series(cells).map_err(&e)?;
        let (r, g, b) = heat::NAN_MARK;
        let mark = RGBColor(r, g, b).stroke_width(1);
        chart
            .draw_series(marks.into_iter().map(|m| PathElement::new(m, mark)))
            .map_err(&e)?;
        Ok(())
    }

    /// Draws a band between the series' `y` (lower) and `upper`, one
    /// polygon per finite run.
    fn draw_band<DB: DrawingBackend>(
        &mut self,
        chart: &mut Chart<'_, DB>,
        s: &Series,
        upper: &[f64],
    ) -> Result<(), PlotError> {
        let e = draw_error::<DrawingAreaErrorKind<DB::ErrorType>>(self.fig);
        let (rect, pixels, buckets) = (self.rect, self.pixels, self.buckets);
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
            self.occupancy.mark_path(&rect, poly);
        }
        chart
            .draw_series(polygons.into_iter().map(|p| Polygon::new(p, style)))
            .map_err(&e)?;
        Ok(())
    }

    /// Draws a line series: its finite runs, clipped to the plot and
    /// decimated.
    fn draw_line<DB: DrawingBackend>(
        &mut self,
        chart: &mut Chart<'_, DB>,
        s: &Series,
    ) -> Result<(), PlotError> {
        let e = draw_error::<DrawingAreaErrorKind<DB::ErrorType>>(self.fig);
        let rect = self.rect;
        let colour = s.colour.plotters();
        let pts = s.x.iter().copied().zip(s.y.iter().copied());
        let pieces: Vec<Vec<(f64, f64)>> = finite_runs(pts)
            .iter()
            .flat_map(|run| clip_polyline(run, &rect))
            .map(|piece| {
                self.pixels
                    .dedupe(decimate_piece(piece, &rect, self.buckets))
            })
            .collect();
        for piece in &pieces {
            self.occupancy.mark_path(&rect, piece);
        }
        let style = colour.stroke_width(LINE_WIDTH);
        if self.segments {
            let segments = pieces.iter().flat_map(|p| p.windows(2));
            chart
                .draw_series(segments.map(|w| PathElement::new(w.to_vec(), style)))
                .map_err(&e)?;
        } else {
            chart
                .draw_series(pieces.into_iter().map(|p| PathElement::new(p, style)))
                .map_err(&e)?;
        }
        Ok(())
    }

    /// Draws a points or dots series: a circle per occupied pixel cell.
    fn draw_points<DB: DrawingBackend>(
        &mut self,
        chart: &mut Chart<'_, DB>,
        s: &Series,
    ) -> Result<(), PlotError> {
        let e = draw_error::<DrawingAreaErrorKind<DB::ErrorType>>(self.fig);
        let rect = self.rect;
        let colour = s.colour.plotters();
        let pts = s.x.iter().copied().zip(s.y.iter().copied());
        // One circle per 2 x 2 pixel cell: a dense cloud of 7 px
        // dots looks the same (its edge moves by at most 1.4 px) at
        // a fraction of the elements. Dots: one per pixel.
        let (radius, cell) = if s.kind == SeriesKind::Dots {
            (DOT_RADIUS, 1)
        } else {
            (POINT_RADIUS, POINT_CELL)
        };
        let mut seen = HashSet::new();
        let kept: Vec<(f64, f64)> = pts
            .filter(|&(x, y)| x.is_finite() && y.is_finite() && rect.contains((x, y)))
            .filter(|&p| {
                let (c, r) = self.pixels.of(p);
                seen.insert((c.div_euclid(cell), r.div_euclid(cell)))
            })
            .collect();
        for p in &kept {
            self.occupancy.mark(&rect, *p);
        }
        let style = colour.filled();
        chart
            .draw_series(kept.into_iter().map(|p| Circle::new(p, radius, style)))
            .map_err(&e)?;
        Ok(())
    }
}

/// Draws the legend, in the figure's series order, when it tells series
/// apart, in the place of the plot the series cover least.
fn draw_legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    fig: &Figure,
    occupancy: &Occupancy,
    (pw, ph): (u32, u32),
) -> Result<(), PlotError> {
    let e = draw_error::<DrawingAreaErrorKind<DB::ErrorType>>(fig);
    let labelled: Vec<&Series> = fig.series.iter().filter(|s| !s.label.is_empty()).collect();
    if labelled.len() < 2 {
        return Ok(());
    }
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
            SeriesKind::Points | SeriesKind::Dots => {
                let style = colour.filled();
                anno.legend(move |(x, y)| Circle::new((x + 10, y), POINT_RADIUS, style));
            }
            SeriesKind::Band { .. } | SeriesKind::Heat { .. } => {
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
    Ok(())
}
