//! Do the fitted parameters' standard errors mean what they say? Twins of
//! the shipped rig over many seeds: the truth should lie within two
//! standard errors of each fitted parameter in about 95 % of them.

use frictionlab::acquire::emulate::{emulate, EmulateSpec, EmulatedLaw, SensorModel};
use frictionlab::identify::model_file::FittedBranch;
use frictionlab::identify::{self, FrictionModel, IdentifyOptions, RecordingSetup};
use frictionlab::model::laws::Branch;
use frictionlab::model::rig::RigFile;
use rayon::prelude::*;

use crate::common::rig_path;

const BELT: f64 = 0.0333;
const FS: f64 = 1000.0;
const TARE_S: f64 = 0.5;

/// The noisy twin of the shipped rig (the sensor defaults) at `seed`,
/// `duration_s` long, on a belt moving at `belt` m/s, identified with
/// `options`.
fn identify_twin(
    seed: u64,
    belt: f64,
    duration_s: f64,
    options: &IdentifyOptions,
) -> FrictionModel {
    let mut rig = RigFile::read(&rig_path()).unwrap();
    rig.rig.belt_speed_m_per_s = belt;
    let spec = EmulateSpec {
        rig: rig.clone(),
        rig_path: rig_path(),
        law: EmulatedLaw::paper(),
        duration_s,
        sample_rate_hz: FS,
        settle_s: 0.0,
        rest_s: TARE_S,
        seed,
        sensor: SensorModel::default(),
        belt_speed_m_per_s: Some(belt),
        static_spread: 0.0,
    };
    let e = emulate(&spec).unwrap();
    let cal = frictionlab::acquire::calibrate::calibrate(&e.recording, &rig, Some(TARE_S)).unwrap();
    let physical = rig.physical(&rig_path()).unwrap();
    let mut setup = RecordingSetup::new("twin", physical, &rig);
    setup.tare_s = Some(TARE_S);
    let states = identify::ingest(&cal, &setup).unwrap();
    identify::fit_recordings(&[(states, setup)], options).unwrap()
}

/// One quantity of one fit against the truth.
#[derive(Debug, Clone)]
struct Score {
    name: String,
    fitted: f64,
    truth: f64,
    stderr: f64,
}

impl Score {
    fn z(&self) -> f64 {
        (self.fitted - self.truth) / self.stderr
    }
}

/// The branch `b`'s fitted parameters against the truth's at the fit's
/// fixed parameters (when the forms agree), and its curve at 10 %, 50 %
/// and 90 % of its speed range against the truth's, with the delta-method
/// error of [`FittedBranch::curve_with_band`].
fn scores(label: &str, b: &FittedBranch, truth: &Branch) -> Vec<Score> {
    let mut out = Vec::new();
    if b.form == truth.form() {
        let (_, fixed) = b.values().unwrap();
        let at = b.form.def().refixed(truth.params(), &fixed);
        for (j, name) in b.form.fitted().iter().enumerate() {
            out.push(Score {
                name: format!("{label} {name}"),
                fitted: b.params[*name],
                truth: at[j],
                stderr: b.stderr[*name].unwrap_or(f64::INFINITY),
            });
        }
    }
    let [lo, hi] = b.speed_range;
    let speeds: Vec<f64> = [0.1, 0.5, 0.9].iter().map(|f| lo + f * (hi - lo)).collect();
    let (values, band) = b.curve_with_band(&speeds).unwrap();
    for (k, &v) in speeds.iter().enumerate() {
        let stderr = band
            .as_ref()
            .map_or(f64::INFINITY, |(_, upper)| (upper[k] - values[k]) / 1.96);
        out.push(Score {
            name: format!("{label} T({:.0}%)", [10, 50, 90][k]),
            fitted: values[k],
            truth: truth.eval(v).0,
            stderr,
        });
    }
    out
}

/// Per quantity: over the seeds that determine it, how many put the truth
/// within 2 and 3 standard errors, and the spread of the fitted values over the mean standard
/// error (1 when the errors are right).
struct Coverage {
    name: String,
    within2: usize,
    within3: usize,
    seeds: usize,
    spread_over_se: f64,
    mean_z: f64,
}

fn coverage(runs: &[Vec<Score>]) -> Vec<Coverage> {
    let names: Vec<String> = runs[0].iter().map(|s| s.name.clone()).collect();
    names
        .iter()
        .map(|name| {
            // The seeds whose fit determines the quantity: an infinite
            // error holds any truth and says nothing.
            let s: Vec<&Score> = runs
                .iter()
                .filter_map(|r| r.iter().find(|s| &s.name == name))
                .filter(|s| s.stderr.is_finite())
                .collect();
            let n = s.len() as f64;
            // The spread of the errors, fitted − truth: the truth at the
            // fit's fixed parameters moves from seed to seed with them.
            let error = |s: &Score| s.fitted - s.truth;
            let mean = s.iter().map(|s| error(s)).sum::<f64>() / n;
            let spread =
                (s.iter().map(|s| (error(s) - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
            let mean_se = s.iter().map(|s| s.stderr).sum::<f64>() / n;
            Coverage {
                name: name.clone(),
                within2: s.iter().filter(|s| s.z().abs() <= 2.0).count(),
                within3: s.iter().filter(|s| s.z().abs() <= 3.0).count(),
                seeds: s.len(),
                spread_over_se: spread / mean_se,
                mean_z: s.iter().map(|s| s.z()).sum::<f64>() / n,
            }
        })
        .collect()
}

fn print_table(title: &str, table: &[Coverage]) {
    eprintln!("{title}");
    eprintln!("quantity            ≤2SE  ≤3SE  seeds (determined)  spread/SE  mean z");
    for c in table {
        eprintln!(
            "{:<18} {:>5} {:>5} {:>19} {:>10.2} {:>7.2}",
            c.name, c.within2, c.within3, c.seeds, c.spread_over_se, c.mean_z
        );
    }
}

/// The truth of the twins' law, one branch.
fn truth(positive: bool) -> Branch {
    let EmulatedLaw::Measured {
        positive: p,
        negative: n,
    } = EmulatedLaw::paper()
    else {
        unreachable!("the paper's law is measured branches")
    };
    if positive {
        p
    } else {
        n
    }
}

/// The back-solve's scores of both branches on the twins at `seeds`:
/// the positive branch from a twin on a positive belt, the negative from
/// one on a negative belt.
fn back_solve_scores(seeds: &[u64], duration_s: f64) -> Vec<Vec<Score>> {
    scores_of(seeds, duration_s, &IdentifyOptions::default(), true)
}

/// The scores of the fits by `options` of the positive branch, and with
/// `negative` of the negative one, on the twins at `seeds`.
fn scores_of(
    seeds: &[u64],
    duration_s: f64,
    options: &IdentifyOptions,
    negative: bool,
) -> Vec<Vec<Score>> {
    seeds
        .par_iter()
        .map(|&seed| {
            let mut out = Vec::new();
            let plus = identify_twin(seed, BELT, duration_s, options);
            if let Some(b) = &plus.positive {
                out.extend(scores("T+", b, &truth(true)));
            }
            if negative {
                let minus = identify_twin(seed, -BELT, duration_s, options);
                if let Some(b) = &minus.negative {
                    out.extend(scores(&format!("T- {}", b.form), b, &truth(false)));
                }
            }
            for s in &out {
                eprintln!(
                    "seed {seed}: {:<18} fitted {:.6} truth {:.6} se {:.3e} z {:+.2}",
                    s.name,
                    s.fitted,
                    s.truth,
                    s.stderr,
                    s.z()
                );
            }
            out
        })
        .collect()
}

#[test]
#[ignore = "measurement: cargo test --test it coverage::measure -- --ignored --nocapture"]
fn measure_back_solve_coverage() {
    let seeds: Vec<u64> = (1..=20).collect();
    let t = std::time::Instant::now();
    let runs = back_solve_scores(&seeds, 15.0);
    print_table(
        &format!(
            "back-solve, 20 seeds of 15 s ({:.1} s)",
            t.elapsed().as_secs_f64()
        ),
        &coverage(&runs),
    );
}

#[test]
#[ignore = "measurement: cargo test --test it coverage::measure -- --ignored --nocapture"]
fn measure_output_error_coverage() {
    let seeds: Vec<u64> = (1..=20).collect();
    let t = std::time::Instant::now();
    let options = IdentifyOptions {
        method: identify::Method::OutputError,
        ..IdentifyOptions::default()
    };
    let runs = scores_of(&seeds, 15.0, &options, false);
    print_table(
        &format!(
            "output error, 20 seeds of 15 s ({:.1} s)",
            t.elapsed().as_secs_f64()
        ),
        &coverage(&runs),
    );
}

#[test]
fn back_solve_errors_cover_the_truth_over_20_seeds() {
    // The linear T+ of the shipped rig's noisy twin (the form of the
    // twin's law, so each parameter has a truth: at the fit's vmax), 20
    // seeds of 10 s. With errors that mean what they say, each quantity
    // lies within 2 standard errors of the truth with probability 0.954,
    // and ≥ 17 of 20 with probability 0.98. Measured: 20 of 20 for every
    // quantity (docs/laws.md, "Standard errors"); output error's errors,
    // 2.5 times too small, give 12 and 4 of 20 for ts and tmin.
    let seeds: Vec<u64> = (1..=20).collect();
    let runs = scores_of(&seeds, 10.0, &IdentifyOptions::default(), false);
    let table = coverage(&runs);
    print_table("back-solve, T+, 20 seeds of 10 s", &table);
    let names: Vec<&str> = table.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(
        names,
        ["T+ ts", "T+ tmin", "T+ T(10%)", "T+ T(50%)", "T+ T(90%)"]
    );
    for c in &table {
        assert_eq!(c.seeds, 20, "{}: every seed fits T+", c.name);
        assert!(
            c.within2 >= 17,
            "{}: {} of 20 within 2 SE",
            c.name,
            c.within2
        );
        // Not covered by errors too wide to mean anything: the scatter of
        // the errors over the seeds is at least 0.15 of the mean error
        // (measured 0.26–0.6: the back-solved force's noise, a second
        // derivative, is anticorrelated from sample to sample, so
        // s²·(JᵀWJ)⁻¹ overstates its effect on the fit 2–4 times).
        assert!(
            c.spread_over_se > 0.15,
            "{}: scatter {} of the standard error",
            c.name,
            c.spread_over_se
        );
    }
}

#[test]
fn the_model_and_report_say_the_errors_are_statistical_only() {
    let model = identify_twin(1, BELT, 10.0, &IdentifyOptions::default());
    assert_eq!(
        model.fit.stderr_kind,
        Some(identify::StderrKind::Statistical)
    );
    let json = serde_json::to_value(&model).unwrap();
    assert_eq!(json["fit"]["stderr_kind"], "statistical");
    // The parameter table says so under its rows.
    let rows = frictionlab::report::verdict::param_rows(&model, None);
    assert!(
        rows.ends_with("colspan=\"5\">standard errors: statistical only: the scatter of the data about the fit; the chain&#39;s bias (the filter&#39;s smear near stick/slip transitions) and the misfit of a form that is not the law&#39;s (a fallback) are not in them</td></tr>"),
        "{rows}"
    );
}
