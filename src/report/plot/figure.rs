//! Figures as data: colours, series, figures, their axis ranges and the
//! errors of drawing them.

use plotters::prelude::RGBColor;

use super::{MAX_SIDE, MIN_SIZE};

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

    pub(super) fn plotters(self) -> RGBColor {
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
    /// A one-pixel dot per point, for dense clouds such as bifurcation
    /// diagrams.
    Dots,
    /// A filled band between `y` (lower) and `upper`
    Band { upper: Vec<f64> },
    /// A heat map: a cell of `cell` = (width, height) centred on each
    /// (x, y), filled with the colour of its `z` on `scale` (NaN cells
    /// grey with a ×); a colour bar beside the plot.
    Heat {
        z: Vec<f64>,
        cell: (f64, f64),
        scale: super::heat::ColourScale,
    },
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
            if let SeriesKind::Heat { z, .. } = &s.kind {
                if z.len() != s.x.len() {
                    return Err(PlotError::HeatLength {
                        id: self.id.clone(),
                        label: s.label.clone(),
                        cells: s.x.len(),
                        values: z.len(),
                    });
                }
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

    /// Every finite (x, y) pair of every series (a band's both edges, a
    /// heat map's cell corners).
    fn finite_points(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.series.iter().flat_map(|s| {
            let upper: &[f64] = match &s.kind {
                SeriesKind::Band { upper } => upper,
                _ => &[],
            };
            let (hw, hh) = match &s.kind {
                SeriesKind::Heat { cell, .. } => (0.5 * cell.0, 0.5 * cell.1),
                _ => (0.0, 0.0),
            };
            let lower = s.x.iter().zip(&s.y).flat_map(move |(&x, &y)| {
                let corners = [(x - hw, y - hh), (x + hw, y + hh)];
                let n = if hw == 0.0 && hh == 0.0 { 1 } else { 2 };
                corners.into_iter().take(n)
            });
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

pub(super) fn min_max(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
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
    #[error("figure `{id}`, heat map `{label}`: {cells} cells but {values} values")]
    HeatLength {
        id: String,
        label: String,
        cells: usize,
        values: usize,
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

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
