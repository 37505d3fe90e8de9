//! A friction form defined in this file alone, registered at run time,
//! goes through the back-solve fit, the virtual rig (with its truth file),
//! identification, the model file and the simulation of `compare`: adding
//! a form touches no other file.

use std::path::Path;

use crate::common::{rig_path, scratch};
use frictionlab::acquire::emulate::{EmulateSpec, EmulatedLaw, SensorModel};
use frictionlab::app::compare::{compare, CompareRequest};
use frictionlab::app::identify::{identify, IdentifyRequest};
use frictionlab::identify::fit::{fit_branch, BranchData, FitOptions};
use frictionlab::identify::{FormChoice, FrictionModel};
use frictionlab::model::form::{
    double_exponential, Bound, Dim, Domain, Form, FormDef, Param, Role, Seed, SeedData,
};
use frictionlab::model::laws::Branch;
use frictionlab::model::rig::RigFile;

/// T = td + (ts − td)/(1 + v/vs): a rational decay from the static value
/// to a kinetic level, slower than Stribeck's exponential.
struct Rational;

const PARAMS: [Param; 3] = [
    Param::free("ts", Dim::Force, Role::Static, "static value"),
    Param::free("td", Dim::Force, Role::Level, "kinetic level at speed"),
    Param::bounded(
        "vs",
        Dim::Speed,
        Role::DecaySpeed,
        Domain {
            bound: Bound::Positive,
            expected: "a positive velocity",
        },
        Domain {
            bound: Bound::Positive,
            expected: "a decay speed > 0",
        },
        "the speed at which the force is half-way to td",
    ),
];

impl FormDef for Rational {
    fn name(&self) -> &'static str {
        "rational-test-form"
    }
    fn formula(&self) -> &'static str {
        "td + (ts − td)/(1 + v/vs)"
    }
    fn about(&self) -> &'static str {
        "a form of the test suite"
    }
    fn params(&self) -> &'static [Param] {
        &PARAMS
    }
    fn value(&self, p: &[f64], v: f64) -> f64 {
        p[1] + (p[0] - p[1]) / (1.0 + v / p[2])
    }
    fn value_log_grad(&self, p: &[f64], v: f64, g: &mut [f64]) -> f64 {
        let x = v / p[2];
        let d = 1.0 / (1.0 + x);
        g[0] = d;
        g[1] = 1.0 - d;
        // vs·∂T/∂vs = (ts − td)·x·d².
        g[2] = (p[0] - p[1]) * x * d * d;
        p[1] + (p[0] - p[1]) * d
    }
    fn eval(&self, p: &[f64], v: f64) -> (f64, f64) {
        let d = 1.0 / (1.0 + v / p[2]);
        (p[1] + (p[0] - p[1]) * d, -(p[0] - p[1]) * d * d / p[2])
    }
    fn seeds(&self, s: &SeedData) -> Vec<Vec<Seed>> {
        [0.01, 0.03, 0.1, 0.3, 1.0, 3.0]
            .iter()
            .map(|r| vec![Seed::Value(r * s.vmax)])
            .collect()
    }
    fn auto_candidate(&self) -> bool {
        false
    }
}

static RATIONAL: Rational = Rational;

fn form() -> Form {
    Form::register(&RATIONAL).unwrap()
}

#[test]
fn a_registered_form_is_fitted_exactly_and_parses_by_name() {
    let form = form();
    assert_eq!("rational-test-form".parse::<Form>().unwrap(), form);
    // Registering again is a no-op.
    assert_eq!(Form::register(&RATIONAL).unwrap(), form);
    let (ts, td, vs) = (2.0, 0.8, 0.03);
    let speed: Vec<f64> = (0..200).map(|k| 0.001 + 0.0015 * k as f64).collect();
    let force: Vec<f64> = speed
        .iter()
        .map(|&v| td + (ts - td) / (1.0 + v / vs))
        .collect();
    let data = BranchData {
        speed: &speed,
        force: &force,
        weight: None,
    };
    let fit = fit_branch(form, &data, &FitOptions::default()).unwrap();
    // Exact data: the parameters to the solver's tolerance.
    for (name, truth) in [("ts", ts), ("td", td), ("vs", vs)] {
        let got = fit.params[name];
        assert!((got - truth).abs() < 1e-7 * truth, "{name}: {got}");
    }
    // Mirrored and scaled by the dimensions: forces negate, speeds stay.
    let b = Branch::from_params(form, &fit.params).unwrap();
    let m = b.mirrored();
    assert!((m.eval(0.05).0 + b.eval(0.05).0).abs() < 1e-15);
    assert_eq!(m.get("vs"), b.get("vs"));
    // The domain comes from the parameters' bounds.
    let bad = Branch::from_slices(form, &[2.0, 0.8, -0.1], &[]).unwrap();
    let e = bad.check_domain(1.0, 0.3).unwrap_err().to_string();
    assert!(
        e.contains("params.vs") && e.contains("a decay speed > 0"),
        "{e}"
    );
}

#[test]
fn a_registered_form_goes_through_the_virtual_rig_identify_the_model_file_and_compare() {
    let form = form();
    let dir = scratch("form_plugin");
    let truth = Branch::from_slices(form, &[3.63, 1.4, 0.04], &[]).unwrap();
    let mut rig = RigFile::read(&rig_path()).unwrap();
    rig.conditioning = None;
    let spec = EmulateSpec {
        rig: rig.clone(),
        rig_path: rig_path(),
        law: EmulatedLaw::Measured {
            positive: truth,
            negative: double_exponential::branch(-5.94, 9e-4, 0.0342, 1.148, 0.30529, 0.0),
        },
        duration_s: 10.0,
        sample_rate_hz: 5000.0,
        settle_s: 0.0,
        rest_s: 0.5,
        seed: 5,
        sensor: SensorModel::ideal(),
        belt_speed_m_per_s: Some(0.0333),
        static_spread: 0.0,
    };
    let rec = dir.join("rec.csv");
    let report = frictionlab::app::acquire::emulate(&spec, &rec).unwrap();
    assert!(report.events["stick_to_slip"] > 10, "stick-slip");
    // The truth file names the form and its parameters.
    let truth_file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("rec.csv.truth.json")).unwrap())
            .unwrap();
    assert_eq!(truth_file["law"]["positive"]["form"], "rational-test-form");
    assert_eq!(truth_file["law"]["positive"]["vs"], 0.04);
    let rig_file = dir.join("rig.toml");
    std::fs::write(&rig_file, toml::to_string(&rig).unwrap()).unwrap();
    let mut request = IdentifyRequest {
        tare_s: Some(0.5),
        belt_speeds_m_per_s: vec![0.0333],
        ..IdentifyRequest::default()
    };
    request.options.positive = FormChoice::Form(form);
    let model_path = dir.join("model.json");
    identify(
        std::slice::from_ref(&rec),
        &rig_file,
        &request,
        &model_path,
        &mut frictionlab::app::Quiet,
    )
    .unwrap();
    // The model file, read back, holds the form by name.
    let model = FrictionModel::read(&model_path).unwrap();
    let b = model.positive.as_ref().unwrap();
    assert_eq!(b.form, form);
    let fitted = b.branch().unwrap();
    let (lo, hi) = (b.speed_range[0], b.speed_range[1]);
    assert!(hi > 0.1, "the slips reach {hi} m/s");
    for k in 0..=20 {
        let v = lo + (hi - lo) * k as f64 / 20.0;
        let (f, t) = (fitted.eval(v).0, truth.eval(v).0);
        // Noise-free, unfiltered: the back-solve's differencing error,
        // largest near zero slip where the curve bends most (seen: 3.4e-4
        // of ts there, below 7e-5 elsewhere); 5e-4 of ts allowed.
        assert!((f - t).abs() < 5e-4 * 3.63, "v {v}: {f} vs {t}");
    }
    // Simulated on the rig from the measured state: the motion agrees.
    let out = dir.join("report");
    let c = compare(
        &model_path,
        &rec,
        &rig_file,
        &out,
        &CompareRequest::default(),
        None,
    )
    .unwrap();
    // Resynchronised at every stick onset (the free run of this two-dof
    // rig drifts away from any measurement): seen 3.6e-4.
    assert!(
        c.metrics.displacement_resync.nrmse < 2e-3,
        "resynchronised NRMSE {}",
        c.metrics.displacement_resync.nrmse
    );
    let page = std::fs::read_to_string(Path::new(&out).join("report.html")).unwrap();
    assert!(
        page.contains("rational-test-form"),
        "the report names the form"
    );
}
