//! The axis box: clipping lines and bands to it, and plotters' mapping of
//! data to pixels.

use super::decimation::{decimate_indices, is_sorted};

/// The axis box in data units.
#[derive(Debug, Clone, Copy)]
pub(super) struct Rect {
    pub(super) x0: f64,
    pub(super) x1: f64,
    pub(super) y0: f64,
    pub(super) y1: f64,
}

impl Rect {
    pub(super) fn contains(&self, (x, y): (f64, f64)) -> bool {
        x >= self.x0 && x <= self.x1 && y >= self.y0 && y <= self.y1
    }

    fn clamp(&self, (x, y): (f64, f64)) -> (f64, f64) {
        (x.clamp(self.x0, self.x1), y.clamp(self.y0, self.y1))
    }

    /// Position as fractions of the box, (0, 0) lower left.
    pub(super) fn unit(&self, (x, y): (f64, f64)) -> (f64, f64) {
        (
            (x - self.x0) / (self.x1 - self.x0),
            (y - self.y0) / (self.y1 - self.y0),
        )
    }
}

/// Runs of consecutive points whose coordinates are all finite.
pub(super) fn finite_runs(pts: impl Iterator<Item = (f64, f64)>) -> Vec<Vec<(f64, f64)>> {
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
pub(super) fn clip_polyline(run: &[(f64, f64)], r: &Rect) -> Vec<Vec<(f64, f64)>> {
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
pub(super) fn clip_polygon(poly: Vec<(f64, f64)>, r: &Rect) -> Vec<(f64, f64)> {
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
pub(super) fn decimate_piece(piece: Vec<(f64, f64)>, r: &Rect, buckets: usize) -> Vec<(f64, f64)> {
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
pub(super) struct Pixels {
    pub(super) rect: Rect,
    pub(super) w: u32,
    pub(super) h: u32,
}

impl Pixels {
    pub(super) fn of(&self, p: (f64, f64)) -> (i64, i64) {
        let (t, u) = self.rect.unit(p);
        let w = f64::from(self.w.saturating_sub(1));
        let h = f64::from(self.h.saturating_sub(1));
        ((w * t + 1e-3).floor() as i64, (-h * u - 1e-3).ceil() as i64)
    }

    /// Drops each point that lands on the pixel of the point before it:
    /// plotters would draw a zero-length segment there, so the drawing is
    /// unchanged. A path that collapses to one pixel keeps its two ends.
    pub(super) fn dedupe(&self, path: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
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
