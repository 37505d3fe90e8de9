//! Flags several commands share, and the parsers that turn flag text into
//! typed values before any work starts.

use std::path::PathBuf;

use frictionlab::acquire::ReadOptions;
use frictionlab::analysis::Coordinate;
use frictionlab::app::SimulateSpec;
use frictionlab::model::{Contact, Conventions, LawKind, RigKind, PARAM_NAMES};

/// `NAME=VALUE` with NAME a model parameter (`--param`).
pub fn parameter(text: &str) -> Result<(String, f64), String> {
    let (name, value) = text
        .split_once('=')
        .ok_or_else(|| format!("`{text}`: expected NAME=VALUE"))?;
    let name = name.trim();
    if !PARAM_NAMES.contains(&name) {
        return Err(format!(
            "unknown parameter `{name}`; known: {}",
            PARAM_NAMES.join(", ")
        ));
    }
    let v: f64 = value
        .trim()
        .parse()
        .map_err(|_| format!("`{name}`: `{value}` is not a number"))?;
    Ok((name.to_string(), v))
}

/// A comma-separated list of numbers, as one flag value.
#[derive(Debug, Clone, PartialEq)]
pub struct Numbers(pub Vec<f64>);

/// A comma-separated list of numbers (`--x0`).
pub fn numbers(text: &str) -> Result<Numbers, String> {
    text.split(',')
        .map(|v| v.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map(Numbers)
        .map_err(|_| format!("`{text}` is not a comma-separated list of numbers"))
}

/// `I/N` (`--shard`).
pub fn shard(text: &str) -> Result<frictionlab::app::sweep::Shard, String> {
    frictionlab::app::sweep::Shard::parse(text).map_err(|e| e.to_string())
}

/// A section (`--section`).
pub fn section(text: &str) -> Result<frictionlab::analysis::poincare::Section, String> {
    text.parse()
        .map_err(|e: frictionlab::analysis::AnalysisError| e.to_string())
}

/// Two coordinates, `x1,y1` (`--plot-axes`).
pub fn axes(text: &str) -> Result<[Coordinate; 2], String> {
    let bad = || format!("`{text}`: expected two of x1,x2,y1,y2");
    let one = |s: &str| {
        Coordinate::ALL
            .into_iter()
            .find(|c| c.name() == s.trim())
            .ok_or_else(bad)
    };
    match text.split(',').collect::<Vec<_>>().as_slice() {
        [a, b] => Ok([one(a)?, one(b)?]),
        _ => Err(bad()),
    }
}

/// `scipy`, `decay` or a number of samples (`--padlen`).
pub fn padlen(text: &str) -> Result<frictionlab::condition::PadLen, String> {
    use frictionlab::condition::PadLen;
    match text {
        "scipy" => Ok(PadLen::Scipy),
        "decay" => Ok(PadLen::Decay),
        n => n
            .parse::<usize>()
            .map(PadLen::Samples)
            .map_err(|_| format!("`{n}`: expected `scipy`, `decay` or a number of samples")),
    }
}

/// How to read recordings that do not carry their own sampling.
#[derive(clap::Args)]
pub struct ReadArgs {
    /// Sample rate for tables without a time column (and TDMS channels
    /// without wf_increment).
    #[arg(long)]
    pub sample_rate_hz: Option<f64>,
    /// The time column of a CSV/Parquet recording (default t, time or time_s).
    #[arg(long)]
    pub time_column: Option<String>,
    /// Readings outside a channel's range_volts are refused unless asked
    /// for: clip them to the range (counted and reported).
    #[arg(long, conflicts_with = "drop_outliers")]
    pub clip: bool,
    /// Readings outside a channel's range_volts are refused unless asked
    /// for: replace them by interpolation between their neighbours (counted
    /// and reported).
    #[arg(long)]
    pub drop_outliers: bool,
    /// Tables: read the rows from this time on, s (a start that is not
    /// uniformly sampled, or not wanted).
    #[arg(long)]
    pub from_s: Option<f64>,
}

impl ReadArgs {
    pub fn options(&self) -> ReadOptions {
        use frictionlab::acquire::calibrate::Repair;
        ReadOptions {
            sample_rate_hz: self.sample_rate_hz,
            time_column: self.time_column.clone(),
            repair: match (self.clip, self.drop_outliers) {
                (true, _) => Repair::Clip,
                (false, true) => Repair::DropOutliers,
                (false, false) => Repair::Refuse,
            },
            from_s: self.from_s,
        }
    }
}

/// The model flags shared by simulate, poincare, bifurcation, lyapunov
/// and map.
#[derive(clap::Args)]
pub struct ModelArgs {
    /// A parameter, NAME=VALUE (repeatable); names: alpha1 alpha2 beta1
    /// beta2 beta3 eta1 eta2 eta12 gamma1 gamma2 vb mu0 mud. Unset ones take
    /// the seed's Fig. 6 values (beta1 = alpha1 + 1).
    #[arg(long = "param", value_name = "NAME=VALUE", value_parser = parameter)]
    pub params: Vec<(String, f64)>,
    /// A named variant of a caption's set (its parameters, law,
    /// conventions, contact and x0; docs/reproduction.md); --config and
    /// the other flags override it.
    #[arg(long, value_enum)]
    pub preset: Option<frictionlab::model::paper::Preset>,
    /// A TOML file with the same names (and law, conventions, contact,
    /// rig_kind, x0, t_start, t_end, dt_out, rtol, atol); flags override it.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// Friction law (default mu1).
    #[arg(long, value_enum)]
    pub law: Option<LawKind>,
    /// The equations of motion (default derived).
    #[arg(long, value_enum)]
    pub conventions: Option<Conventions>,
    /// The contact when the normal force reaches zero (default unilateral).
    #[arg(long, value_enum)]
    pub contact: Option<Contact>,
    /// The rig (default two-dof).
    #[arg(long, value_enum)]
    pub rig_kind: Option<RigKind>,
    /// Initial state x1,x2,y1,y2 (block-only: x1,x2); default all zero.
    #[arg(long, value_name = "x1,x2,y1,y2", allow_hyphen_values = true, value_parser = numbers)]
    pub x0: Option<Numbers>,
    /// Relative tolerance (default 1e-9).
    #[arg(long)]
    pub rtol: Option<f64>,
    /// Absolute tolerance (default 1e-12).
    #[arg(long)]
    pub atol: Option<f64>,
}

impl ModelArgs {
    /// The config file (if any) overlaid with the flags.
    pub fn spec(&self) -> frictionlab::Result<SimulateSpec> {
        let preset = self.preset.map(SimulateSpec::preset).unwrap_or_default();
        let base = match &self.config {
            Some(path) => preset.overlay(SimulateSpec::read(path)?),
            None => preset,
        };
        let mut flags = SimulateSpec::default();
        for (name, value) in &self.params {
            flags.set_param(name, *value)?;
        }
        flags.law = self.law;
        flags.conventions = self.conventions;
        flags.contact = self.contact;
        flags.rig_kind = self.rig_kind;
        flags.x0 = self.x0.clone().map(|n| n.0);
        flags.rtol = self.rtol;
        flags.atol = self.atol;
        Ok(base.overlay(flags))
    }
}

/// A cutoff in Hz or `auto` (`--cutoff-hz`).
pub fn cutoff(text: &str) -> Result<frictionlab::model::rig::Auto<f64>, String> {
    use frictionlab::model::rig::Auto;
    if text == "auto" {
        return Ok(Auto::Auto);
    }
    match text.parse::<f64>() {
        Ok(hz) if hz.is_finite() && hz > 0.0 => Ok(Auto::Value(hz)),
        _ => Err(format!("`{text}`: expected a cutoff in Hz (> 0) or `auto`")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cutoff_is_hz_or_auto() {
        use frictionlab::model::rig::Auto;
        assert_eq!(cutoff("auto").unwrap(), Auto::Auto);
        assert_eq!(cutoff("50").unwrap(), Auto::Value(50.0));
        for bad in ["0", "-3", "inf", "fast"] {
            let e = cutoff(bad).unwrap_err();
            assert!(e.contains(bad) && e.contains("auto"), "{e}");
        }
    }

    #[test]
    fn parameters_are_checked_before_any_work() {
        assert_eq!(parameter("alpha1=2.5").unwrap(), ("alpha1".into(), 2.5));
        assert_eq!(parameter(" mu0 = 1.1 ").unwrap(), ("mu0".into(), 1.1));
        let e = parameter("gamma1").unwrap_err();
        assert!(e.contains("NAME=VALUE"), "{e}");
        let e = parameter("gamma1=abc").unwrap_err();
        assert!(e.contains("abc") && e.contains("not a number"), "{e}");
        let e = parameter("gamma9=1").unwrap_err();
        assert!(e.contains("gamma9") && e.contains("alpha1"), "{e}");
    }

    #[test]
    fn lists_axes_and_padding_parse_or_say_why() {
        assert_eq!(
            numbers("0,-0.1, 0,1e-3").unwrap(),
            Numbers(vec![0.0, -0.1, 0.0, 1e-3])
        );
        assert!(numbers("0,x").is_err());
        assert_eq!(axes("x1,y2").unwrap(), [Coordinate::X1, Coordinate::Y2]);
        assert!(axes("x1").unwrap_err().contains("two of"));
        assert!(axes("x1,z").is_err());
        assert_eq!(
            padlen("17").unwrap(),
            frictionlab::condition::PadLen::Samples(17)
        );
        assert!(padlen("long").unwrap_err().contains("decay"));
        assert!(shard("5/4").is_err() && shard("2/4").is_ok());
        assert!(section("plane:0,1,0,0").unwrap_err().contains("offset"));
    }
}
