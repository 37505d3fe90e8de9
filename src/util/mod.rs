//! Small pieces several stages share.
//!
//! - [`sha256`]: SHA-256 of bytes and files (the `sha2` crate), as lower-case
//!   hex, for provenance and sweep definitions.
//! - [`staged`]: files and directories that appear whole or not at all.
//! - [`interpolate_over`]: a signal with marked samples bridged by straight
//!   lines (despiked spikes, readings outside a sensor's range).
//! - [`first_few`]: a long list shortened for a one-line message.
//! - [`rmse_nrmse`]: a simulation's RMSE against a measurement and its
//!   NRMSE (over the measured range) on chosen samples.

pub mod sha256;
pub mod staged;

/// Items a message names before it says how many more there are.
pub const FEW: usize = 3;

/// `items` for a one-line message: all of them when there are at most
/// [`FEW`], otherwise the first few, how many more, and `whole`, where the
/// full list is (for example "the model file's `fit.listed_cycles.never_slip`").
/// Three items are enough to recognise a pattern and keep the line short.
pub fn first_few(items: &[String], whole: &str) -> String {
    if items.len() <= FEW {
        return items.join(", ");
    }
    format!(
        "{}, … and {} more (all {} in {whole})",
        items[..FEW].join(", "),
        items.len() - FEW,
        items.len()
    )
}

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

/// The RMSE of `simulated` against `measured` over the samples `keep`
/// keeps, and the NRMSE: the RMSE over the measured range there (NaN for a
/// flat measurement).
pub fn rmse_nrmse(measured: &[f64], simulated: &[f64], keep: &[bool]) -> (f64, f64) {
    let (mut ss, mut n) = (0.0, 0usize);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for ((m, s), &k) in measured.iter().zip(simulated).zip(keep) {
        if k {
            ss += (m - s).powi(2);
            n += 1;
            lo = lo.min(*m);
            hi = hi.max(*m);
        }
    }
    let rmse = (ss / n.max(1) as f64).sqrt();
    (rmse, if hi > lo { rmse / (hi - lo) } else { f64::NAN })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rmse_nrmse_counts_only_the_kept_samples() {
        // One sample off by 2 among four: RMSE √(4/4) = 1 over a measured
        // range of 3; without that sample, nothing is off.
        let measured = [0.0, 1.0, 2.0, 3.0];
        let simulated = [0.0, 1.0, 2.0, 5.0];
        let (rmse, nrmse) = rmse_nrmse(&measured, &simulated, &[true; 4]);
        assert_eq!(rmse, 1.0);
        assert!((nrmse - 1.0 / 3.0).abs() < 1e-15);
        let (rmse, nrmse) = rmse_nrmse(&measured, &simulated, &[true, true, true, false]);
        assert_eq!((rmse, nrmse), (0.0, 0.0));
        assert!(rmse_nrmse(&[1.0, 1.0], &[1.0, 2.0], &[true, true])
            .1
            .is_nan());
    }

    #[test]
    fn first_few_names_a_short_list_whole_and_a_long_one_by_count() {
        let short: Vec<String> = (0..FEW).map(|i| format!("c{i}")).collect();
        assert_eq!(first_few(&short, "x"), "c0, c1, c2");
        let long: Vec<String> = (0..346)
            .map(|i| format!("cycle {i} (sample {})", 100 * i))
            .collect();
        let line = first_few(&long, "the model file");
        assert!(
            line.starts_with("cycle 0 (sample 0), cycle 1 (sample 100)"),
            "{line}"
        );
        assert!(
            line.ends_with("… and 343 more (all 346 in the model file)"),
            "{line}"
        );
        assert!(!line.contains("cycle 3 "), "{line}");
        assert!(line.chars().count() < 200, "{line}");
    }
}
