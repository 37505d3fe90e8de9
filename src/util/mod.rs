//! Small pieces several stages share.
//!
//! - [`sha256`]: SHA-256 of bytes and files (the `sha2` crate), as lower-case
//!   hex, for provenance and sweep definitions.
//! - [`staged`]: files and directories that appear whole or not at all.
//! - [`interpolate_over`]: a signal with marked samples bridged by straight
//!   lines (despiked spikes, readings outside a sensor's range).

pub mod sha256;
pub mod staged;

/// `x` with every run of marked samples replaced by the straight line
/// between the samples around it (a run at an end takes the nearest
/// unmarked sample; with every sample marked, `x` is returned as it is).
pub fn interpolate_over(x: &[f64], marked: &[bool]) -> Vec<f64> {
    let n = x.len();
    let mut out = x.to_vec();
    let mut i = 0;
    while i < n {
        if !marked[i] {
            i += 1;
            continue;
        }
        let lo = i;
        while i < n && marked[i] {
            i += 1;
        }
        let (before, after) = (lo.checked_sub(1), (i < n).then_some(i));
        for (j, o) in out.iter_mut().enumerate().take(i).skip(lo) {
            *o = match (before, after) {
                (Some(b), Some(a)) => x[b] + (x[a] - x[b]) * (j - b) as f64 / (a - b) as f64,
                (Some(b), None) => x[b],
                (None, Some(a)) => x[a],
                (None, None) => x[j],
            };
        }
    }
    out
}
