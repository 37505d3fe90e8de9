//! Axis ticks: where they go and how their values are written.

use plotters::coord::ranged1d::{BoldPoints, Ranged};
use plotters::coord::types::RangedCoordf64;
use plotters::style::IntoFont;

use super::FONT_FAMILY;

/// How tick values are written: fixed with `decimals`, or scientific with
/// `decimals` in the mantissa.
#[derive(Debug, Clone, Copy)]
pub(super) struct TickFormat {
    scientific: bool,
    decimals: usize,
    step: f64,
}

impl TickFormat {
    pub(super) fn for_ticks(lo: f64, hi: f64, ticks: &[f64]) -> TickFormat {
        let step = ticks
            .windows(2)
            .map(|w| w[1] - w[0])
            .filter(|d| *d > 0.0)
            .fold(f64::INFINITY, f64::min);
        let step = if step.is_finite() { step } else { hi - lo };
        let mag = lo.abs().max(hi.abs());
        let step_exp = (step.log10() + 1e-9).floor();
        let scientific = !(1e-3..1e6).contains(&mag);
        let decimals = if scientific {
            (mag.log10() + 1e-9).floor() - step_exp
        } else {
            -step_exp
        };
        TickFormat {
            scientific,
            decimals: decimals.clamp(0.0, 12.0) as usize,
            step,
        }
    }

    pub(super) fn format(&self, v: f64) -> String {
        let v = if v.abs() < self.step * 1e-6 { 0.0 } else { v };
        if self.scientific {
            if v == 0.0 {
                "0".to_string()
            } else {
                format!("{:.*e}", self.decimals, v)
            }
        } else {
            format!("{:.*}", self.decimals, v)
        }
    }
}

pub(super) fn ticks(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    RangedCoordf64::from(lo..hi).key_points(BoldPoints(n))
}

pub(super) fn text_width(text: &str, px: f64) -> u32 {
    (FONT_FAMILY, px)
        .into_font()
        .box_size(text)
        .map(|(w, _)| w)
        .unwrap_or((text.chars().count() as f64 * px * 0.6) as u32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn tick_format_chooses_digits_from_the_step() {
        let f = |lo: f64, hi: f64, n: usize| {
            let t = ticks(lo, hi, n);
            let fmt = TickFormat::for_ticks(lo, hi, &t);
            t.iter().map(|v| fmt.format(*v)).collect::<Vec<_>>()
        };
        assert_eq!(f(0.0, 1.0, 6), ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]);
        assert_eq!(f(0.0, 100.0, 6), ["0", "20", "40", "60", "80", "100"]);
        assert_eq!(f(-0.05, 0.05, 3), ["-0.05", "0.00", "0.05"]);
        let tiny = f(0.0, 4e-6, 5);
        assert_eq!(tiny[0], "0");
        assert!(tiny[1..].iter().all(|s| s.contains('e')), "{tiny:?}");
        let big = f(1e6, 3e6, 3);
        assert!(big.iter().all(|s| s.contains("e6")), "{big:?}");
        // Distinct labels for distinct ticks.
        let labels = f(1.0, 1.0 + 1e-4, 10);
        assert_eq!(
            labels.iter().collect::<HashSet<_>>().len(),
            labels.len(),
            "{labels:?}"
        );
    }
}
