//! Decimation of long line series to the pixel columns they are drawn on.

use super::figure::min_max;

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

pub(super) fn is_sorted(mut values: impl Iterator<Item = f64>) -> bool {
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
pub(super) fn decimate_indices(
    pts: &[(f64, f64)],
    (lo, hi): (f64, f64),
    buckets: usize,
) -> Vec<usize> {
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
