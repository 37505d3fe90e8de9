//! The registry's rules, the roles' rules and the docs' entries.

use super::*;

#[test]
fn every_built_in_form_keeps_the_rules_and_round_trips_its_name() {
    for form in BUILT_IN {
        form.check_definition().unwrap();
        assert_eq!(form.name().parse::<Form>().unwrap(), form);
        let json = serde_json::to_string(&form).unwrap();
        assert_eq!(json, format!("\"{}\"", form.name()));
        assert_eq!(serde_json::from_str::<Form>(&json).unwrap(), form);
        // The fixed parameters are those of role Fixed, after the fitted.
        assert!(form.fitted_specs().iter().all(|p| !p.is_fixed()));
        assert!(form.fixed_specs().iter().all(Param::is_fixed));
    }
    let e = "colomb".parse::<Form>().unwrap_err().to_string();
    assert!(
        e.contains("`colomb`") && e.contains("double-exponential"),
        "{e}"
    );
}

#[test]
fn dimensions_mirror_and_scale_as_their_units() {
    // Mirroring negates what carries a force; scaling divides by the
    // unit's force and speed powers.
    assert_eq!(Dim::Force.mirrored(2.0), -2.0);
    assert_eq!(Dim::ForcePerSpeed.mirrored(2.0), -2.0);
    assert_eq!(Dim::Speed.mirrored(2.0), 2.0);
    assert_eq!(Dim::InverseSpeed.mirrored(2.0), 2.0);
    let (f, v) = (4.0, 0.5);
    assert_eq!(Dim::Force.scaled(2.0, f, v), 0.5);
    assert_eq!(Dim::Speed.scaled(2.0, f, v), 4.0);
    assert_eq!(Dim::InverseSpeed.scaled(2.0, f, v), 1.0);
    assert_eq!(Dim::ForcePerSpeed.scaled(2.0, f, v), 0.25);
}

/// A definition of a name and parameters (that may break a rule).
struct Broken(&'static str, &'static [Param]);

impl FormDef for Broken {
    fn name(&self) -> &'static str {
        self.0
    }
    fn formula(&self) -> &'static str {
        "-"
    }
    fn about(&self) -> &'static str {
        "-"
    }
    fn params(&self) -> &'static [Param] {
        self.1
    }
    fn value(&self, p: &[f64], _v: f64) -> f64 {
        p[0]
    }
    fn value_log_grad(&self, p: &[f64], _v: f64, g: &mut [f64]) -> f64 {
        g[0] = 1.0;
        p[0]
    }
    fn eval(&self, p: &[f64], _v: f64) -> (f64, f64) {
        (p[0], 0.0)
    }
}

#[test]
fn registration_refuses_a_broken_definition_and_a_taken_name() {
    const NO_STATIC: [Param; 1] = [Param::free("a", Dim::Force, Role::Level, "")];
    const FIXED_FIRST: [Param; 2] = [
        Param::free("ts", Dim::Force, Role::Static, ""),
        Param::free("v", Dim::Speed, Role::Fixed(FixedBy::LargestSpeed), ""),
    ];
    const FIXED_BETWEEN: [Param; 3] = [
        Param::free("ts", Dim::Force, Role::Static, ""),
        Param::free("v", Dim::Speed, Role::Fixed(FixedBy::LargestSpeed), ""),
        Param::free("a", Dim::Force, Role::Level, ""),
    ];
    const TWICE: [Param; 2] = [
        Param::free("ts", Dim::Force, Role::Static, ""),
        Param::free("ts", Dim::Force, Role::Level, ""),
    ];
    static A: Broken = Broken("broken-test-form", &NO_STATIC);
    static B: Broken = Broken("broken-test-form", &FIXED_BETWEEN);
    static C: Broken = Broken("broken-test-form", &TWICE);
    for (def, why) in [
        (&A as &dyn FormDef, "Static"),
        (&B, "fixed parameters after"),
        (&C, "distinct"),
    ] {
        let e = Form::register(def).unwrap_err().to_string();
        assert!(e.contains(why), "{e}");
    }
    // A fixed parameter last is fine; the name of a built-in form is taken.
    static FINE: Broken = Broken("broken-test-form", &FIXED_FIRST);
    assert!(Form::of(&FINE).check_definition().is_ok());
    static TAKEN: Broken = Broken("linear", &FIXED_FIRST);
    let e = Form::register(&TAKEN).unwrap_err().to_string();
    assert!(e.contains("a name no other form has"), "{e}");
    // The built-in forms register as themselves.
    assert_eq!(Form::register(linear::FORM.def()).unwrap(), linear::FORM);
}

#[test]
fn each_form_value_gradient_and_slope_agree_with_differences() {
    // Every built-in form at a typical parameter set: value_log_grad's
    // value is value's, its gradient a central difference of value in
    // each fitted parameter (∂/∂ln θ for decay speeds), and eval's slope a
    // central difference in v. h = 1e-6 relative leaves truncation ~1e-12
    // and round-off ~1e-10 of the scale: 1e-7 relative.
    let cases: [(Form, &[f64]); 8] = [
        (linear::FORM, &[3.6, 0.9, 0.27]),
        (coulomb_viscous::FORM, &[1.0, 0.3]),
        (negative_slope::FORM, &[1.2, 2.5]),
        (stribeck::FORM, &[1.2, 0.7, 0.05]),
        (stribeck_shape::FORM, &[1.2, 0.7, 0.05, 2.0]),
        (stribeck_shape::FORM, &[1.2, 0.7, 0.05, 0.6]),
        (stribeck_viscous::FORM, &[1.2, 0.7, 0.05, 0.4]),
        (double_exponential::FORM, &[-5.9, 0.4, 0.03, 1.1, 0.3, 0.01]),
    ];
    for (form, p) in cases {
        let def = form.def();
        let k = form.fitted_specs().len();
        for v in [0.02, 0.1, 0.25] {
            let mut g = [0.0; MAX_FITTED];
            let t = def.value_log_grad(p, v, &mut g);
            assert_eq!(t, def.value(p, v), "{form}");
            for j in 0..k {
                let log = form.fitted_specs()[j].is_log();
                let h = 1e-6 * p[j].abs().max(1e-3);
                let at = |d: f64| {
                    let mut q = p.to_vec();
                    q[j] += d;
                    def.value(&q, v)
                };
                let mut fd = (at(h) - at(-h)) / (2.0 * h);
                if log {
                    fd *= p[j];
                }
                assert!(
                    (g[j] - fd).abs() <= 1e-7 * (1.0 + fd.abs()),
                    "{form} ∂/∂{}: {} vs {fd}",
                    form.fitted()[j],
                    g[j]
                );
            }
            let (te, slope) = def.eval(p, v);
            assert!(
                (te - t).abs() <= 4.0 * f64::EPSILON * t.abs().max(1.0),
                "{form}"
            );
            let h = 1e-6;
            let fd = (def.eval(p, v + h).0 - def.eval(p, v - h).0) / (2.0 * h);
            assert!(
                (slope - fd).abs() <= 1e-7 * (1.0 + fd.abs()),
                "{form} slope {slope} vs {fd}"
            );
        }
    }
}

#[test]
fn refixed_keeps_the_curve() {
    // The same curve at other fixed parameters: equal values at every
    // speed (the linear form's line through (0, ts); the double
    // exponential's amplitudes moved with the origin).
    for (form, p, fixed) in [
        (linear::FORM, vec![3.6, 0.9, 0.27], vec![0.2]),
        (
            double_exponential::FORM,
            vec![-5.9, 0.4, 0.03, 1.1, 0.3, 0.0],
            vec![0.02],
        ),
    ] {
        let q = form.def().refixed(&p, &fixed);
        for v in [0.0, 0.05, 0.2] {
            let (a, b) = (form.def().value(&p, v), form.def().value(&q, v));
            assert!((a - b).abs() < 1e-12, "{form} at {v}: {a} vs {b}");
        }
    }
}

#[test]
fn the_docs_entry_names_every_parameter_with_its_unit() {
    let e = coulomb_viscous::FORM.doc_entry();
    assert!(e.starts_with("```text\nT(v) = tc + cv·v\n```"), "{e}");
    assert!(
        e.contains("| `cv` | N·s/m (or s/m) | yes | the viscous slope |"),
        "{e}"
    );
    let e = linear::FORM.doc_entry();
    assert!(
        e.contains("| `vmax` | m/s | fixed | the largest slip speed in the branch's data |"),
        "{e}"
    );
}

#[test]
fn the_shaped_stribeck_at_exponent_one_is_stribeck() {
    // (v/vs)^1 = v/vs: the same curve and slope, to rounding, at zero slip
    // and across four decades of speed; δ = 2 falls as a Gaussian.
    for v in [0.0, 1e-4, 3e-3, 0.05, 0.4, 2.0] {
        let (a, da) = stribeck_shape::branch(1.2, 0.7, 0.05, 1.0).eval(v);
        let (b, db) = stribeck::branch(1.2, 0.7, 0.05).eval(v);
        assert!(
            (a - b).abs() <= 1e-15 && (da - db).abs() <= 1e-12 * db.abs(),
            "{v}"
        );
        let (g, _) = stribeck_shape::branch(1.2, 0.7, 0.05, 2.0).eval(v);
        let want = 0.7 + 0.5 * (-(v / 0.05_f64).powi(2)).exp();
        assert!((g - want).abs() <= 1e-15, "{v}: {g} vs {want}");
    }
    // The slope at zero slip stays finite below δ = 1.
    assert!(stribeck_shape::branch(1.2, 0.7, 0.05, 0.6)
        .eval(0.0)
        .1
        .is_finite());
}
