//! `frictionlab rsf`: simulate a velocity step and invert it back from the
//! command line, and invert the real velocity steps of `fixtures/velocity-steps`.

use crate::common::{bin, repo, run_ok, scratch};

#[test]
fn a_simulated_step_is_inverted_back_from_the_command_line() {
    let dir = scratch("rsf_cli");
    let table = dir.join("step.csv");
    let out = run_ok(
        bin()
            .args([
                "rsf",
                "simulate",
                "--a",
                "0.009",
                "--b",
                "0.012",
                "--dc-m",
                "15e-6",
                "--evolution",
                "slip",
                "--stiffness-per-m",
                "800",
                "--step",
                "1e-6,40e-6,10e-6,300e-6",
                "--dt-out",
                "0.1",
                "--out",
            ])
            .arg(&table),
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("above it, steady sliding is stable") || text.contains("below it"),
        "{text}"
    );
    // k_c = (b − a)/Dc = 200 /m < 800: stable.
    assert!(text.contains("above it"), "{text}");
    let fit = dir.join("fit.json");
    let out = run_ok(
        bin()
            .args(["rsf", "invert"])
            .arg(&table)
            .args([
                "--time-column",
                "t_s",
                "--displacement-column",
                "load_point_m",
                "--displacement-scale",
                "1",
                "--friction-column",
                "mu",
                "--evolution",
                "slip",
                "--json",
                "--out",
            ])
            .arg(&fit),
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let p = &report["fit"]["params"];
    for (name, want) in [
        ("a", 0.009),
        ("b1", 0.012),
        ("dc1_m", 15e-6),
        ("stiffness_per_m", 800.0),
    ] {
        let got = p[name]["value"].as_f64().unwrap();
        // The step found in the displacement to a fraction of the 0.1 s
        // sample, the rest exact: 1e-3.
        assert!(
            (got / want - 1.0).abs() < 1e-3,
            "{name}: {got} against {want}"
        );
    }
    assert_eq!(report["fit"]["converged"], true);
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&fit).unwrap()).unwrap();
    assert_eq!(written["law"]["evolution"], "slip");
}

#[test]
fn real_velocity_steps_are_inverted_and_their_correlated_residuals_flagged() {
    for (file, v1, v2) in [
        ("velstep4_BRAVA_expb819_basalt.txt", 3e-6, 10e-6),
        ("velstep3_TR2_exp013_sepiolite.txt", 0.2e-6, 2e-6),
    ] {
        let path = repo(&format!("fixtures/velocity-steps/{file}"));
        let dir = scratch("rsf_real");
        let out = run_ok(
            bin()
                .args(["rsf", "invert"])
                .arg(&path)
                .args(["--json", "--out"])
                .arg(dir.join("fit.json")),
        );
        let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let fit = &report["fit"];
        // The protocol found in the displacement: the step's speeds within
        // 5 % of the lab's nominal ones.
        let speeds: Vec<f64> = fit["protocol"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s[1].as_f64().unwrap())
            .collect();
        assert!(
            (speeds[0] / v1 - 1.0).abs() < 0.05 && (speeds[1] / v2 - 1.0).abs() < 0.05,
            "{file}: {speeds:?}"
        );
        assert_eq!(fit["converged"], true, "{file}");
        // The friction explained to the record's scatter: μ spans 0.014 and
        // 0.05; the fit's RMS under 2e-3.
        let rmse = fit["rmse"].as_f64().unwrap();
        assert!(rmse < 2e-3, "{file}: rmse {rmse}");
        let a = fit["params"]["a"]["value"].as_f64().unwrap();
        assert!(a > 1e-3 && a < 0.05, "{file}: a = {a}");
        // Lab noise is not white: the residuals are correlated, and the
        // fit says its errors are statistical only and too small.
        let r1 = fit["residual_lag1_correlation"].as_f64().unwrap();
        assert!(r1 > 0.5, "{file}: lag-1 r {r1}");
        let warned = fit["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w.as_str().unwrap().contains("statistical only"));
        assert!(warned, "{file}: {:?}", fit["warnings"]);
    }
}

#[test]
fn a_missing_column_is_named_with_the_columns_there_are() {
    let path = repo("fixtures/velocity-steps/velstep4_BRAVA_expb819_basalt.txt");
    let out = bin()
        .args(["rsf", "invert"])
        .arg(&path)
        .args(["--friction-column", "mu", "--out", "/dev/null"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("`mu`") && err.contains("`Friction`") && err.contains("velstep4"),
        "{err}"
    );
}

#[test]
fn stick_slip_fits_are_refused_on_a_rig_with_an_angle_body_and_write_nothing() {
    // The shipped belt rig is a two-dof rig: a state law's fit through the
    // spring–slider simulator is for block-only rigs, and the refusal
    // names the recording and why, before any fit and without output.
    let dir = scratch("rsf-stick-slip-two-dof");
    let out = dir.join("fit.json");
    let run = bin()
        .current_dir(repo(""))
        .args(["rsf", "stick-slip", "recordings/belt_positive.lvm"])
        .args(["--rig", "recordings/rig.toml", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success(), "{err}");
    assert!(err.contains("belt_positive.lvm"), "{err}");
    assert!(err.contains("block-only"), "{err}");
    assert!(!out.exists());
}

/// `rsf emulate` on the paper-on-paper rig (fixtures/colas2019/rig.toml):
/// the twin's files, against what the physics says of them.
fn emulate(dir: &std::path::Path, name: &str, extra: &[&str]) -> std::path::PathBuf {
    let out = dir.join(name);
    run_ok(
        bin()
            .args(["rsf", "emulate", "--rig"])
            .arg(repo("fixtures/colas2019/rig.toml"))
            .args([
                "--mu0", "0.35", "--a", "0.005", "--b", "0.008", "--dc-m", "0.5e-6",
            ])
            .args(["--v0-m-per-s", "42e-6"])
            .args(if extra.contains(&"--duration-s") {
                &[][..]
            } else {
                &["--duration-s", "12"][..]
            })
            .args(extra)
            .arg("--out")
            .arg(&out),
    );
    out
}

#[test]
fn emulated_stick_slip_loads_the_spring_at_the_pulling_speed_and_states_its_truth() {
    let dir = scratch("rsf-emulate");
    let clean = emulate(&dir, "clean.csv", &[]);
    let t = frictionlab::table::read(&clean).unwrap();
    assert_eq!(t.names(), ["t_s", "force_over_weight"]);
    let time = frictionlab::table::f64_column(&t, "t_s", &clean).unwrap();
    let mu = frictionlab::table::f64_column(&t, "force_over_weight", &clean).unwrap();
    assert_eq!(time.len(), 12_001);
    assert_eq!(time[1000], 1.0);
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("clean.csv.truth.json")).unwrap())
            .unwrap();
    assert_eq!(truth["law"]["a"], 0.005);
    let onsets: Vec<f64> = truth["stick_onsets_s"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    // A limit cycle: stick onsets evenly spaced (to the sampling).
    assert!(onsets.len() >= 3, "{onsets:?}");
    let gaps: Vec<f64> = onsets.windows(2).map(|w| w[1] - w[0]).collect();
    assert!(gaps.iter().all(|g| (g - gaps[0]).abs() <= 2e-3), "{gaps:?}");
    // While the block sticks, the spring's far end moves at the pulling
    // speed: the channel (force over weight, −k/(m·g) per metre of x)
    // rises at k·V/(m·g) = 168·42e-6/0.301167 = 0.023429 /s, less the
    // regularised law's creep (under 2 %) — the rig frame and the gain
    // through an independent closed form.
    let want = 168.0 * 42e-6 / 0.301167;
    let k0 = ((onsets[0] + 0.5 * gaps[0] * 0.25) * 1000.0) as usize;
    let k1 = ((onsets[0] + 0.5 * gaps[0]) * 1000.0) as usize;
    let slope = (mu[k1] - mu[k0]) / (time[k1] - time[k0]);
    assert!(
        slope < want && slope > 0.98 * want,
        "{slope} against {want}"
    );
    // Noise: the seed's, reproducible, of the standard deviation asked for.
    let a = emulate(&dir, "a.csv", &["--noise-volts", "0.001", "--seed", "4"]);
    let b = emulate(&dir, "b.csv", &["--noise-volts", "0.001", "--seed", "4"]);
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    let noisy = frictionlab::table::f64_column(
        &frictionlab::table::read(&a).unwrap(),
        "force_over_weight",
        &a,
    )
    .unwrap();
    let n = noisy.len() as f64;
    let sd = (noisy
        .iter()
        .zip(&mu)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    // 12 001 samples: the SD within 3 % (≈ 5 of its standard errors).
    assert!((sd / 0.001 - 1.0).abs() < 0.03, "{sd}");
}

#[test]
fn emulation_is_refused_on_a_rig_with_an_angle_body_and_for_bad_settings() {
    let dir = scratch("rsf-emulate-refused");
    for (rig, extra, says) in [
        ("recordings/rig.toml", vec![], "block-only"),
        (
            "fixtures/colas2019/rig.toml",
            vec!["--duration-s=-1"],
            "duration-s",
        ),
        (
            "fixtures/colas2019/rig.toml",
            vec!["--noise-volts=-0.1"],
            "noise-volts",
        ),
    ] {
        let out = dir.join("twin.csv");
        let run = bin()
            .args(["rsf", "emulate", "--rig"])
            .arg(repo(rig))
            .args(["--a", "0.005", "--b", "0.008", "--dc-m", "0.5e-6"])
            .args(&extra)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&run.stderr);
        assert!(
            !run.status.success() && err.contains(says),
            "{rig} {extra:?}: {err}"
        );
        assert!(!out.exists() && !dir.join("twin.csv.truth.json").exists());
    }
}

#[test]
fn a_start_file_without_a_law_is_refused_by_name_and_nothing_is_written() {
    let dir = scratch("rsf-start-bad");
    let twin = emulate(&dir, "twin.csv", &["--noise-volts", "0.0005"]);
    let start = dir.join("start.json");
    std::fs::write(&start, "{\"law\": {\"a\": 0.005}}").unwrap();
    let out = dir.join("fit.json");
    let run = bin()
        .args(["rsf", "stick-slip"])
        .arg(&twin)
        .arg("--rig")
        .arg(repo("fixtures/colas2019/rig.toml"))
        .arg("--start")
        .arg(&start)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success(), "{err}");
    assert!(
        err.contains("start") && err.contains("start.json") && err.contains("mu0"),
        "{err}"
    );
    assert!(!out.exists());
}

/// `identify` of an `rsf emulate` twin with `law` (a, b) and `extra`
/// settings, 0.5 mV of noise (0.9 µm of x): the model file's segment.
fn regime_of(
    dir: &std::path::Path,
    name: &str,
    law: [&str; 2],
    extra: &[&str],
) -> serde_json::Value {
    let twin = dir.join(name);
    run_ok(
        bin()
            .args(["rsf", "emulate", "--rig"])
            .arg(repo("fixtures/colas2019/rig.toml"))
            .args([
                "--mu0", "0.35", "--a", law[0], "--b", law[1], "--dc-m", "0.5e-6",
            ])
            .args(["--v0-m-per-s", "42e-6", "--noise-volts", "0.0005"])
            .args(extra)
            .arg("--out")
            .arg(&twin),
    );
    let model = dir.join(format!("{name}.model.json"));
    run_ok(
        bin()
            .arg("identify")
            .arg(&twin)
            .arg("--rig")
            .arg(repo("fixtures/colas2019/rig.toml"))
            .args(["--time-column", "t_s", "--out"])
            .arg(&model),
    );
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&model).unwrap()).unwrap();
    // The model's one segment (keyed by the recording's path).
    let segments = m["segments"].as_object().expect("segments");
    assert_eq!(segments.len(), 1);
    segments.values().next().unwrap().clone()
}

#[test]
fn rate_and_state_twins_creep_slide_and_stick_slip_and_each_is_named() {
    // The paper-on-paper rig at 42 µm/s with a rate-and-state law:
    // - velocity strengthening (a > b), from a contact aged at V/100, the
    //   first 0.7 s of the loading: the block lags the surface more and
    //   more without a slip (creep). The staircase detector reads the
    //   smooth lag as two steps below the noise of one sample; they are no
    //   slips, and the recording is an answer, not an error;
    // - the same law after the kick and 20 s: steady sliding at μss(V) = μ0
    //   (v0 = V), the friction within 1 % of it;
    // - velocity weakening (b > a, k below (b − a)/Dc): stick–slip.
    let dir = scratch("rsf-regimes");
    let creep = regime_of(
        &dir,
        "creep.csv",
        ["0.008", "0.005"],
        &["--duration-s", "0.7", "--start-speed-m-per-s", "0.42e-6"],
    );
    assert_eq!(creep["regime"], "creep", "{creep}");
    let r = creep["regime_evidence"]["follow_ratio"].as_f64().unwrap();
    assert!(r > 0.5 && r < 0.99, "follow ratio {r}");
    let steady = regime_of(
        &dir,
        "steady.csv",
        ["0.008", "0.005"],
        &["--duration-s", "10"],
    );
    assert_eq!(steady["regime"], "steady-sliding", "{steady}");
    let mu = steady["sliding_coefficient"]["value"].as_f64().unwrap();
    assert!((mu.abs() / 0.35 - 1.0).abs() < 0.01, "μ {mu}");
    let slips = regime_of(
        &dir,
        "slips.csv",
        ["0.005", "0.008"],
        &["--duration-s", "12"],
    );
    assert_eq!(slips["regime"], "stick-slip", "{slips}");
}

#[test]
fn a_stick_slip_fit_writes_its_report_verdict_first() {
    // 20 s of the twin (five stick onsets, four legs), started from its
    // truth for two iterations: the report's verdict passes (drops and
    // stick times within 10 %, NRMSE within 5 %, k/N below the law's
    // critical stiffness), its figures and tables are there, and the fit
    // file beside it.
    let dir = scratch("rsf-stick-slip-report");
    let twin = emulate(
        &dir,
        "twin.csv",
        &["--duration-s", "20", "--noise-volts", "0.0005"],
    );
    let report = dir.join("report");
    let out = run_ok(
        bin()
            .args(["rsf", "stick-slip"])
            .arg(&twin)
            .arg("--rig")
            .arg(repo("fixtures/colas2019/rig.toml"))
            .args(["--time-column", "t_s", "--max-iters", "2", "--start"])
            .arg(dir.join("twin.csv.truth.json"))
            .arg("--out")
            .arg(dir.join("fit.json"))
            .arg("--report")
            .arg(&report),
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("report.html"), "{text}");
    let metrics: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(report.join("metrics.json")).unwrap())
            .unwrap();
    assert_eq!(metrics["verdict"], "pass", "{}", metrics["criteria"]);
    assert_eq!(metrics["criteria"].as_array().unwrap().len(), 4);
    let page = std::fs::read_to_string(report.join("report.html")).unwrap();
    let verdict = page.find("Verdict").unwrap();
    assert!(verdict < page.find("state_law_overlay").unwrap());
    for f in [
        "state_law_overlay.svg",
        "state_law_theta.png",
        "state_law_steady_state.svg",
        "overlay.csv",
    ] {
        assert!(report.join(f).exists(), "{f}");
    }
    assert!(dir.join("fit.json").exists());
}
