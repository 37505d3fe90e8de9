//! Peak memory of zero-phase filtering: 10^7 samples (80 MB) through an
//! 8th-order elliptic low-pass. Prints the peak resident set (Linux
//! `VmHWM`) before and after; the filter should add one signal-sized
//! output buffer and nothing more.
//!
//! Run: `cargo run --release --example filtfilt_memory`.

use frictionlab::condition::{EllipticSpec, PadLen};

fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn main() {
    let n = 10_000_000;
    let x: Vec<f64> = (0..n).map(|i| (i as f64 * 2e-3).sin()).collect();
    let before = peak_rss_mb();
    let sos = EllipticSpec::lowpass(8, 0.1, 60.0, 40.0, 1000.0)
        .design()
        .expect("valid design")
        .sos;
    let y = sos.filtfilt(&x, PadLen::Scipy).expect("filters");
    let after = peak_rss_mb();
    println!(
        "signal {:.1} MB; peak RSS {before:.1} MB before, {after:.1} MB after filtering (+{:.1} MB); y[n/2] = {}",
        (n * 8) as f64 / 1e6 / 1.048576,
        after - before,
        y[n / 2]
    );
}
