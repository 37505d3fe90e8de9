//! Where the legend goes: the corner or edge the data leaves free.

use plotters::prelude::SeriesLabelPosition;

use super::geometry::Rect;

/// A coarse occupancy grid of the plot, to put the legend where data is not.
pub(super) struct Occupancy {
    cells: Vec<bool>,
}

impl Occupancy {
    const N: usize = 20;

    pub(super) fn new() -> Self {
        Occupancy {
            cells: vec![false; Self::N * Self::N],
        }
    }

    pub(super) fn mark(&mut self, r: &Rect, p: (f64, f64)) {
        let (u, v) = r.unit(p);
        if !(0.0..=1.0).contains(&u) || !(0.0..=1.0).contains(&v) {
            return;
        }
        let n = Self::N as f64;
        let i = ((u * n) as usize).min(Self::N - 1);
        let j = ((v * n) as usize).min(Self::N - 1);
        self.cells[j * Self::N + i] = true;
    }

    pub(super) fn mark_path(&mut self, r: &Rect, path: &[(f64, f64)]) {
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
    pub(super) fn best_place(&self, size: (u32, u32), plot: (u32, u32)) -> SeriesLabelPosition {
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
