//! Signal conditioning against SciPy 1.17 reference values
//! (`fixtures/scipy/signal/*.json`, made once by
//! `tools/gen_signal_fixtures.py`).
//!
//! Tolerances: both sides evaluate the same formulas in double precision,
//! so designs agree to ~1e−13; the bar of 1e−9 leaves room for the
//! pole sensitivity of high orders (an error δ in a pole near the unit
//! circle shows in the response as δ/(1 − |p|)).

use std::path::Path;

use frictionlab::condition::{Band, Complex, ComplexExt, EllipticSpec, OrderSpec, PadLen, Sos};
use serde_json::Value;

fn fixture(name: &str) -> Value {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures/scipy/signal")
        .join(name);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let v: Value = serde_json::from_str(&text).unwrap();
    v["data"].clone()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn complexes(v: &Value) -> Vec<Complex> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|p| Complex::new(p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
        .collect()
}

fn spec(case: &Value) -> EllipticSpec {
    EllipticSpec {
        order: case["order"].as_u64().unwrap() as usize,
        ripple_db: case["ripple_db"].as_f64().unwrap(),
        attenuation_db: case["attenuation_db"].as_f64().unwrap(),
        cutoff_hz: floats(&case["cutoff_hz"]),
        sample_rate_hz: case["sample_rate_hz"].as_f64().unwrap(),
        band: case["band"].as_str().unwrap().parse().unwrap(),
    }
}

/// Largest distance from each root of `ours` to its match in `theirs`,
/// matched greedily (both are multisets of the same size).
fn root_distance(ours: &[Complex], theirs: &[Complex]) -> f64 {
    assert_eq!(ours.len(), theirs.len());
    let mut left: Vec<Complex> = theirs.to_vec();
    let mut worst: f64 = 0.0;
    for r in ours {
        let (i, d) = left
            .iter()
            .enumerate()
            .map(|(i, t)| (i, (*t - *r).abs() / t.abs().max(1.0)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        worst = worst.max(d);
        left.remove(i);
    }
    worst
}

#[test]
fn designs_match_scipy_for_every_band_and_orders_1_to_12() {
    let cases = fixture("designs.json");
    let cases = cases.as_array().unwrap();
    assert_eq!(cases.len(), 96);
    let mut worst_response: f64 = 0.0;
    let mut tied = 0;
    for case in cases {
        let spec = spec(case);
        let label = format!(
            "{} N{} rp{} rs{} {:?}",
            spec.band, spec.order, spec.ripple_db, spec.attenuation_db, spec.cutoff_hz
        );
        let design = spec.design().unwrap_or_else(|e| panic!("{label}: {e}"));

        let dz = root_distance(&design.zpk.zeros, &complexes(&case["zeros"]));
        let dp = root_distance(&design.zpk.poles, &complexes(&case["poles"]));
        assert!(
            dz < 1e-9 && dp < 1e-9,
            "{label}: zeros {dz:e}, poles {dp:e}"
        );
        let k = case["gain"].as_f64().unwrap();
        assert!(
            (design.zpk.gain - k).abs() <= 1e-9 * k.abs(),
            "{label}: gain"
        );

        // The same sections in the same order: nearest pairing reproduced.
        // Where two poles are equally near the unit circle (band filters
        // symmetric about fs/4 have poles p and −p̄), SciPy's choice is
        // decided by round-off; only the response is compared there.
        if tied_radii(&complexes(&case["poles"])) {
            assert!(
                spec.band == Band::Bandpass && spec.cutoff_hz == [150.0, 350.0],
                "{label}: unexpected tie"
            );
            tied += 1;
        } else {
            compare_sections(&design.sos, case, &label);
        }
        let fs = spec.sample_rate_hz;
        for (f, h) in floats(&case["response_hz"])
            .iter()
            .zip(complexes(&case["response"]))
        {
            let d = (design.sos.response(*f, fs) - h).abs();
            worst_response = worst_response.max(d);
            assert!(d < 1e-9, "{label}: response at {f} Hz off by {d:e}");
        }
    }
    assert!(tied <= 12, "{tied} designs with tied poles");
    eprintln!("worst response difference {worst_response:e}");
}

fn tied_radii(poles: &[Complex]) -> bool {
    let upper: Vec<f64> = poles
        .iter()
        .filter(|p| p.im >= 0.0)
        .map(|p| p.abs())
        .collect();
    upper
        .iter()
        .enumerate()
        .any(|(i, a)| upper[i + 1..].iter().any(|b| (a - b).abs() < 1e-9))
}

fn compare_sections(ours: &Sos, case: &Value, label: &str) {
    let design = ours;
    {
        let sos: Vec<Vec<f64>> = case["sos"].as_array().unwrap().iter().map(floats).collect();
        assert_eq!(design.sections().len(), sos.len(), "{label}: sections");
        for (i, (a, b)) in design.sections().iter().zip(&sos).enumerate() {
            let scale = b.iter().fold(1.0_f64, |m, v| m.max(v.abs()));
            for (x, y) in a.iter().zip(b) {
                assert!(
                    (x - y).abs() <= 1e-9 * scale,
                    "{label}: section {i} {a:?} vs {b:?}"
                );
            }
        }
        let zi: Vec<Vec<f64>> = case["zi"].as_array().unwrap().iter().map(floats).collect();
        for (a, b) in design.zi().iter().zip(&zi) {
            for (x, y) in a.iter().zip(b) {
                assert!((x - y).abs() <= 1e-9 * y.abs().max(1.0), "{label}: zi");
            }
        }
    }
}

#[test]
fn zero_phase_filtering_matches_sosfiltfilt() {
    let data = fixture("filtfilt.json");
    let x = floats(&data["x"]);
    for case in data["cases"].as_array().unwrap() {
        let spec = spec(case);
        let sos = spec.design().unwrap().sos;
        let padlen = match case["padlen"].as_u64() {
            None => PadLen::Scipy,
            Some(n) => PadLen::Samples(n as usize),
        };
        let y = sos.filtfilt(&x, padlen).unwrap();
        let want = floats(&case["y"]);
        assert_eq!(y.len(), want.len());
        let worst = y
            .iter()
            .zip(&want)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(
            worst < 1e-9,
            "{} N{} {:?} padlen {:?}: worst {worst:e}",
            spec.band,
            spec.order,
            spec.cutoff_hz,
            padlen
        );
    }
    let causal = EllipticSpec::lowpass(8, 0.1, 60.0, 40.0, 1000.0)
        .design()
        .unwrap()
        .sos
        .filter(&x)
        .unwrap();
    let want = floats(&data["sosfilt_n8_fc40"]);
    let worst = causal
        .iter()
        .zip(&want)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-12, "sosfilt worst {worst:e}");
}

#[test]
fn minimum_orders_match_ellipord() {
    for case in fixture("ellipord.json").as_array().unwrap() {
        // Cases without a sample rate are in units of Nyquist: fs = 2.
        let fs = case["sample_rate_hz"].as_f64().unwrap_or(2.0);
        let spec = OrderSpec {
            passband_hz: floats(&case["passband"]),
            stopband_hz: floats(&case["stopband"]),
            ripple_db: case["ripple_db"].as_f64().unwrap(),
            attenuation_db: case["attenuation_db"].as_f64().unwrap(),
            sample_rate_hz: fs,
        };
        let got = spec.minimum_order().unwrap();
        let order = case["order"].as_u64().unwrap() as usize;
        assert_eq!(got.order, order, "{spec:?}");
        // SciPy's band-stop edges come from fminbound stopped at 1e−5
        // (in prewarped units); ours converge fully.
        let tol = if got.band == Band::Bandstop {
            1e-4
        } else {
            1e-12
        };
        for (a, b) in got.natural_hz.iter().zip(floats(&case["natural"])) {
            assert!((a - b).abs() <= tol * b, "{spec:?}: natural {a} vs {b}");
        }
    }
}

#[test]
fn chosen_order_meets_the_specification_and_one_less_does_not() {
    // Independent of SciPy: design at the minimum order and check the
    // attenuation at the stopband edge; one order less must miss it.
    let (fp, fstop, rp, rs, fs) = (40.0, 60.0, 0.1, 60.0, 1000.0);
    let n = OrderSpec {
        passband_hz: vec![fp],
        stopband_hz: vec![fstop],
        ripple_db: rp,
        attenuation_db: rs,
        sample_rate_hz: fs,
    }
    .minimum_order()
    .unwrap()
    .order;
    let stop_db = |order| {
        let sos = EllipticSpec::lowpass(order, rp, rs, fp, fs)
            .design()
            .unwrap()
            .sos;
        (0..=200)
            .map(|i| fstop + i as f64 * (fs / 2.0 - fstop) / 200.0)
            .map(|f| 20.0 * sos.response(f, fs).abs().log10())
            .fold(f64::NEG_INFINITY, f64::max)
    };
    assert!(stop_db(n) <= -rs + 1e-6, "order {n}: {}", stop_db(n));
    assert!(stop_db(n - 1) > -rs, "order {}: {}", n - 1, stop_db(n - 1));
}

#[test]
fn even_orders_sit_at_minus_rp_at_dc_and_normalise_to_unit_gain() {
    let sos = EllipticSpec::lowpass(6, 0.1, 60.0, 40.0, 1000.0)
        .design()
        .unwrap()
        .sos;
    let dc_db = 20.0 * sos.dc_gain().log10();
    assert!((dc_db + 0.1).abs() < 1e-9, "{dc_db}");
    let unit = sos.with_unit_dc_gain();
    assert!((unit.dc_gain() - 1.0).abs() < 1e-14);
    // A constant passes zero-phase filtering unchanged (steady-state start).
    let x = vec![2.5; 500];
    let y = unit.filtfilt(&x, PadLen::Scipy).unwrap();
    assert!(y.iter().all(|v| (v - 2.5).abs() < 1e-12));
}

#[test]
fn decay_padding_removes_the_edge_transient_of_low_cutoffs() {
    // 5 Hz at 1 kHz: SciPy's padlen (27) is far shorter than the slowest
    // pole's decay; a slow ramp then shows an edge error. Decay padding
    // follows the ramp (the odd extension of a line is the line).
    let sos = EllipticSpec::lowpass(6, 0.1, 60.0, 5.0, 1000.0)
        .design()
        .unwrap()
        .sos
        .with_unit_dc_gain();
    let x: Vec<f64> = (0..5000).map(|i| (i as f64 * 1e-3 * 0.7).sin()).collect();
    let edge_error = |p| {
        let y = sos.filtfilt(&x, p).unwrap();
        y[..50]
            .iter()
            .zip(&x)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    };
    let scipy = edge_error(PadLen::Scipy);
    let decay = edge_error(PadLen::Decay);
    assert!(sos.padlen(PadLen::Decay, x.len()) > 10 * sos.scipy_padlen());
    assert!(decay < scipy / 10.0, "scipy {scipy:e}, decay {decay:e}");
}

#[test]
fn impossible_specifications_are_named() {
    let base = EllipticSpec::lowpass(4, 0.1, 60.0, 50.0, 1000.0);
    let err = |s: EllipticSpec| s.design().unwrap_err().to_string();
    assert!(err(EllipticSpec {
        order: 0,
        ..base.clone()
    })
    .contains("`order`"));
    assert!(err(EllipticSpec {
        order: 21,
        ..base.clone()
    })
    .contains("`order`"));
    assert!(err(EllipticSpec {
        cutoff_hz: vec![500.0],
        ..base.clone()
    })
    .contains("Nyquist"));
    assert!(err(EllipticSpec {
        cutoff_hz: vec![f64::NAN],
        ..base.clone()
    })
    .contains("`cutoff_hz`"));
    assert!(err(EllipticSpec {
        attenuation_db: 0.05,
        ..base.clone()
    })
    .contains("`attenuation_db`"));
    assert!(err(EllipticSpec {
        ripple_db: -1.0,
        ..base.clone()
    })
    .contains("`ripple_db`"));
    assert!(err(EllipticSpec {
        sample_rate_hz: -1000.0,
        ..base.clone()
    })
    .contains("`sample_rate_hz`"));
    assert!(err(EllipticSpec {
        band: Band::Bandpass,
        ..base.clone()
    })
    .contains("2 edge"));
    let band = EllipticSpec {
        band: Band::Bandstop,
        cutoff_hz: vec![200.0, 100.0],
        ..base.clone()
    };
    assert!(err(band).contains("increasing"));
    assert!("notch"
        .parse::<Band>()
        .unwrap_err()
        .to_string()
        .contains("`band`"));

    let order = OrderSpec {
        passband_hz: vec![100.0, 200.0],
        stopband_hz: vec![150.0, 250.0],
        ripple_db: 1.0,
        attenuation_db: 40.0,
        sample_rate_hz: 1000.0,
    };
    assert!(order
        .minimum_order()
        .unwrap_err()
        .to_string()
        .contains("nest"));
    let order = OrderSpec {
        passband_hz: vec![50.0],
        stopband_hz: vec![50.0, 60.0],
        ..order
    };
    assert!(order
        .minimum_order()
        .unwrap_err()
        .to_string()
        .contains("`stopband_hz`"));

    let sos = base.design().unwrap().sos;
    let e = sos
        .filtfilt(&[1.0, f64::NAN, 2.0], PadLen::Samples(0))
        .unwrap_err();
    assert!(e.to_string().contains("sample 1"), "{e}");
    let e = sos.filtfilt(&[0.0; 15], PadLen::Scipy).unwrap_err();
    assert!(e.to_string().contains("padlen 15"), "{e}");
    assert!(Sos::new(vec![[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]]).is_err());
}

#[test]
fn prototype_matches_a_40_digit_reference() {
    // fixtures/mpmath/elliptic_prototype.json: the defining formulas in
    // mpmath at 40 digits (tools/gen_prototype_fixture.py), independent of
    // SciPy and of our Jacobi functions. SciPy's own error is kept beside
    // it: 3e−13 on the poles at N = 11, rp 3, rs 30 (its sn/cn/dn lose
    // digits for parameters near 1).
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/mpmath/elliptic_prototype.json");
    let v: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    for case in v["data"].as_array().unwrap() {
        let n = case["order"].as_u64().unwrap() as usize;
        let (rp, rs) = (
            case["ripple_db"].as_f64().unwrap(),
            case["attenuation_db"].as_f64().unwrap(),
        );
        let zpk = frictionlab::condition::elliptic::prototype(n, rp, rs).unwrap();
        let poles = root_distance(&zpk.poles, &complexes(&case["poles"]));
        let zeros = root_distance(&zpk.zeros, &complexes(&case["zeros"]));
        let scipy = root_distance(&complexes(&case["scipy_poles"]), &complexes(&case["poles"]));
        let k = case["gain"].as_f64().unwrap();
        let gain = (zpk.gain - k).abs() / k;
        eprintln!("N{n} rp{rp} rs{rs}: poles {poles:.1e} (scipy {scipy:.1e}), zeros {zeros:.1e}, gain {gain:.1e}");
        assert!(
            poles < 2e-15 && zeros < 2e-15 && gain < 2e-14,
            "N{n} rp{rp} rs{rs}"
        );
    }
}
