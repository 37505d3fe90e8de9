//! Heat maps: a value per grid cell through a colour scale, the cells
//! whose value is NaN marked, and the colour bar beside the plot.
//!
//! The scale is viridis (perceptually uniform and colour-blind safe):
//! matplotlib's table sampled at nine equally spaced points, linear in
//! between (exact at the nine, within a few 1/255 elsewhere). NaN cells are light grey with a dark grey × over
//! them, and the bar has a key for them below it.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::axes::{ticks, TickFormat};
use super::figure::{Figure, PlotError, SeriesKind};
use super::{FONT_FAMILY, TICK_PX};

/// The fill of a NaN cell.
pub const NAN_FILL: (u8, u8, u8) = (0xD9, 0xD9, 0xD9);
/// The × over a NaN cell.
pub const NAN_MARK: (u8, u8, u8) = (0x59, 0x59, 0x59);
/// Width of the colour bar's strip, in pixels.
pub(super) const BAR_STRIP: u32 = 120;

/// Maps values to colours: `lo` to the scale's first colour, `hi` to its
/// last, linearly between, clamped outside.
#[derive(Debug, Clone, PartialEq)]
pub struct ColourScale {
    /// The bar's label (the quantity, with its unit).
    pub label: String,
    pub lo: f64,
    pub hi: f64,
}

impl ColourScale {
    /// A scale over the finite values of `z` (±1 around 0, or ±5 % around
    /// the value, when they are all equal; [0, 1] when none is finite).
    pub fn over(label: impl Into<String>, z: &[f64]) -> ColourScale {
        let finite = z.iter().copied().filter(|v| v.is_finite());
        let lo = finite.clone().fold(f64::INFINITY, f64::min);
        let hi = finite.fold(f64::NEG_INFINITY, f64::max);
        let (lo, hi) = if !lo.is_finite() {
            (0.0, 1.0)
        } else if lo == hi {
            let d = if lo == 0.0 { 1.0 } else { lo.abs() * 0.05 };
            (lo - d, hi + d)
        } else {
            (lo, hi)
        };
        ColourScale {
            label: label.into(),
            lo,
            hi,
        }
    }

    /// The colour of `v`; [`NAN_FILL`] for NaN.
    pub fn colour(&self, v: f64) -> (u8, u8, u8) {
        if v.is_nan() {
            return NAN_FILL;
        }
        let t = if self.hi > self.lo {
            (v - self.lo) / (self.hi - self.lo)
        } else {
            0.5
        };
        viridis(t)
    }
}

/// Viridis at `t` ∈ [0, 1] (clamped).
pub fn viridis(t: f64) -> (u8, u8, u8) {
    /// matplotlib's viridis at 0, 1/8, …, 1.
    const ANCHORS: [(u8, u8, u8); 9] = [
        (0x44, 0x01, 0x54),
        (0x47, 0x2D, 0x7B),
        (0x3B, 0x52, 0x8B),
        (0x2C, 0x72, 0x8E),
        (0x21, 0x91, 0x8C),
        (0x28, 0xAE, 0x80),
        (0x5E, 0xC9, 0x62),
        (0xAD, 0xDC, 0x30),
        (0xFD, 0xE7, 0x25),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let f = t * 8.0;
    let i = (f.floor() as usize).min(7);
    let w = f - i as f64;
    let (a, b) = (ANCHORS[i], ANCHORS[i + 1]);
    let mix = |x: u8, y: u8| (f64::from(x) + w * (f64::from(y) - f64::from(x))).round() as u8;
    (mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The scale of the figure's first heat series, if it has one.
pub(super) fn scale_of(fig: &Figure) -> Option<&ColourScale> {
    fig.series.iter().find_map(|s| match &s.kind {
        SeriesKind::Heat { scale, .. } => Some(scale),
        _ => None,
    })
}

fn rgb((r, g, b): (u8, u8, u8)) -> RGBColor {
    RGBColor(r, g, b)
}

/// Draws the colour bar, its ticks, its label and the NaN key into the
/// strip `area`, the bar spanning `top..bottom` pixel rows of the plot.
pub(super) fn draw_colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fig: &Figure,
    scale: &ColourScale,
    (top, bottom): (i32, i32),
) -> Result<(), PlotError> {
    let e = |err: DrawingAreaErrorKind<DB::ErrorType>| PlotError::Draw {
        id: fig.id.clone(),
        message: err.to_string(),
    };
    let (x0, x1) = (12, 32);
    let h = (bottom - top).max(2);
    let steps = 128;
    for k in 0..steps {
        let t0 = f64::from(k) / f64::from(steps);
        let t1 = f64::from(k + 1) / f64::from(steps);
        let y_hi = bottom - (t1 * f64::from(h)).round() as i32;
        let y_lo = bottom - (t0 * f64::from(h)).round() as i32;
        let c = viridis(0.5 * (t0 + t1));
        area.draw(&Rectangle::new([(x0, y_hi), (x1, y_lo)], rgb(c).filled()))
            .map_err(e)?;
    }
    area.draw(&Rectangle::new(
        [(x0, top), (x1, bottom)],
        BLACK.stroke_width(1),
    ))
    .map_err(e)?;
    let tick_values = ticks(scale.lo, scale.hi, 6);
    let fmt = TickFormat::for_ticks(scale.lo, scale.hi, &tick_values);
    let style = TextStyle::from((FONT_FAMILY, TICK_PX).into_font()).color(&BLACK);
    for v in tick_values {
        let t = (v - scale.lo) / (scale.hi - scale.lo);
        let y = bottom - (t * f64::from(h)).round() as i32;
        area.draw(&PathElement::new(vec![(x1, y), (x1 + 4, y)], BLACK))
            .map_err(e)?;
        area.draw(&Text::new(fmt.format(v), (x1 + 7, y - 6), style.clone()))
            .map_err(e)?;
    }
    area.draw(&Text::new(
        scale.label.clone(),
        (x0 - 4, top - 22),
        style.clone(),
    ))
    .map_err(e)?;
    // The NaN key.
    let ky = bottom + 28;
    draw_nan_cell(area, [(x0, ky), (x1, ky + 14)]).map_err(e)?;
    area.draw(&Text::new("NaN", (x1 + 7, ky), style))
        .map_err(e)?;
    Ok(())
}

/// A NaN cell: grey fill and a × corner to corner.
pub(super) fn draw_nan_cell<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    [(ax, ay), (bx, by)]: [(i32, i32); 2],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    area.draw(&Rectangle::new(
        [(ax, ay), (bx, by)],
        rgb(NAN_FILL).filled(),
    ))?;
    let mark = rgb(NAN_MARK).stroke_width(1);
    area.draw(&PathElement::new(vec![(ax, ay), (bx, by)], mark))?;
    area.draw(&PathElement::new(vec![(ax, by), (bx, ay)], mark))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_runs_from_dark_purple_to_yellow() {
        // matplotlib's ends and middle: #440154, #21918C, #FDE725.
        assert_eq!(viridis(0.0), (0x44, 0x01, 0x54));
        assert_eq!(viridis(0.5), (0x21, 0x91, 0x8C));
        assert_eq!(viridis(1.0), (0xFD, 0xE7, 0x25));
        assert_eq!(viridis(-3.0), viridis(0.0));
        assert_eq!(viridis(f64::NAN), viridis(0.0));
        // Half-way between two anchors: their mean.
        assert_eq!(viridis(1.0 / 16.0), (0x46, 0x17, 0x68));
        // Luminance rises monotonically (what makes it readable in grey).
        let lum = |c: (u8, u8, u8)| {
            0.2126 * f64::from(c.0) + 0.7152 * f64::from(c.1) + 0.0722 * f64::from(c.2)
        };
        let l: Vec<f64> = (0..=40)
            .map(|i| lum(viridis(f64::from(i) / 40.0)))
            .collect();
        assert!(l.windows(2).all(|w| w[1] > w[0]), "{l:?}");
    }

    #[test]
    fn the_scale_spans_the_finite_values_and_marks_nan() {
        let s = ColourScale::over("λ1", &[f64::NAN, -0.2, 0.3, 0.1]);
        assert_eq!((s.lo, s.hi), (-0.2, 0.3));
        assert_eq!(s.colour(-0.2), viridis(0.0));
        assert_eq!(s.colour(0.3), viridis(1.0));
        assert_eq!(s.colour(9.0), viridis(1.0));
        assert_eq!(s.colour(f64::NAN), NAN_FILL);
        let flat = ColourScale::over("p", &[2.0, 2.0]);
        assert!((flat.lo - 1.9).abs() < 1e-12 && (flat.hi - 2.1).abs() < 1e-12);
        let none = ColourScale::over("p", &[f64::NAN]);
        assert_eq!((none.lo, none.hi), (0.0, 1.0));
    }
}
