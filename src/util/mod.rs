//! Small pieces several stages share.
//!
//! - [`sha256`]: SHA-256 of bytes and files (the `sha2` crate), as lower-case
//!   hex, for provenance and sweep definitions.
//! - [`staged`]: files and directories that appear whole or not at all.
//! - [`interpolate_over`]: a signal with marked samples bridged by straight
//!   lines (despiked spikes, readings outside a sensor's range).
//! - [`first_few`]: a long list shortened for a one-line message.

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

#[cfg(test)]
mod tests {
    use super::*;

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
