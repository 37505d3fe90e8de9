//! Conditioning of a driven recording: the zero-phase elliptic low-pass of
//! position and force, the derivatives, the stick mask and the
//! parallel-filtered columns of the slipping samples (see the parent's
//! module documentation).

use super::*;

/// One conditioned driven recording.
#[derive(Debug, Clone, PartialEq)]
pub struct Conditioned {
    pub name: String,
    pub t0_s: f64,
    pub dt_s: f64,
    /// Calibrated position, m, and drive force, N, as recorded.
    pub x_raw: Vec<f64>,
    pub force_raw: Vec<f64>,
    /// Filtered position, velocity, acceleration and force.
    pub x: Vec<f64>,
    pub v: Vec<f64>,
    pub a: Vec<f64>,
    pub force: Vec<f64>,
    pub guide_speed_m_per_s: f64,
    /// The samples the fit may use.
    pub used: Vec<bool>,
    /// Samples taken as stuck to the guide (|v_rel| inside the band, or a
    /// sign change): their friction force is whatever holds the body.
    pub stick: Vec<bool>,
    /// The filtered slip indicator, filt(1 − stick), and the filtered
    /// force of the slipping samples, filt((1 − stick)·F): the two sides
    /// of the parallel-filtered model.
    pub slip_weight: Vec<f64>,
    pub force_slip: Vec<f64>,
    /// filt((1 − stick)·a), the raw acceleration of the slipping samples
    /// filtered: the mass's column.
    pub accel_slip: Vec<f64>,
    /// Σ over the fitted samples of the squared noise the position's white
    /// noise puts into `accel_slip` (measured on white noise of the same
    /// σ): the errors-in-variables term the normal equations subtract, or
    /// the mass comes out low by that fraction of the acceleration's
    /// energy.
    pub accel_noise_energy: f64,
    /// The conditioning filter (unit DC gain).
    pub sos: Sos,
    pub filter: FilterUsed,
    pub sigma_x_m: f64,
    pub sigma_v_m_per_s: f64,
    pub band_m_per_s: f64,
}

impl Conditioned {
    /// v_rel of sample `i`.
    pub fn v_rel(&self, i: usize) -> f64 {
        self.guide_speed_m_per_s - self.v[i]
    }

    /// The times of the samples in `range` and the body's position there
    /// relative to the guide, x − v_guide·t: the motion a dynamic law runs
    /// along.
    pub fn motion_relative_to_guide(&self, range: std::ops::Range<usize>) -> (Vec<f64>, Vec<f64>) {
        range
            .map(|i| {
                let t = self.t0_s + i as f64 * self.dt_s;
                (t, self.x[i] - self.guide_speed_m_per_s * t)
            })
            .unzip()
    }

    /// The samples the fit may use.
    pub fn used_count(&self) -> usize {
        self.used.iter().filter(|&&u| u).count()
    }
}

/// The elliptic low-pass of a driven recording: `cutoff` (or the rig
/// file's) with the rig file's order, ripple and attenuation; defaults
/// order 6, 0.1 dB, 60 dB and a 25th of the sample rate.
///
/// # Errors
/// [`DrivenError::Setting`] for a cutoff at or above Nyquist.
pub fn filter_spec(
    conditioning: Option<&Conditioning>,
    cutoff: Option<f64>,
    sample_rate_hz: f64,
) -> Result<EllipticSpec, DrivenError> {
    let (mut order, mut rp, mut rs, mut fc) = (6, 0.1, 60.0, sample_rate_hz / 25.0);
    if let Some(FilterSpec::Elliptic {
        order: o,
        ripple_db,
        attenuation_db,
        cutoff_hz,
    }) = conditioning.and_then(|c| c.filter.as_ref())
    {
        if let Auto::Value(o) = o {
            order = *o;
        }
        rp = *ripple_db;
        rs = *attenuation_db;
        if let Auto::Value(c) = cutoff_hz {
            fc = *c;
        }
    }
    if let Some(c) = cutoff {
        fc = c;
    }
    if !(fc.is_finite() && fc > 0.0 && fc < 0.5 * sample_rate_hz) {
        return Err(DrivenError::Setting {
            setting: "cutoff_hz",
            value: fc.to_string(),
            expected: "a low-pass cutoff above 0 and below the Nyquist frequency",
        });
    }
    Ok(EllipticSpec::lowpass(order, rp, rs, fc, sample_rate_hz))
}
/// The robust standard deviation of white noise on `x` from its third
/// differences (Var Δ³ = 20σ²), which a smooth signal barely touches.
pub(super) fn noise_sigma(x: &[f64]) -> f64 {
    let mut d: Vec<f64> = x
        .windows(4)
        .map(|w| (w[3] - 3.0 * w[2] + 3.0 * w[1] - w[0]).abs())
        .collect();
    if d.is_empty() {
        return 0.0;
    }
    let mid = d.len() / 2;
    let (_, median, _) = d.select_nth_unstable_by(mid, f64::total_cmp);
    1.4826 * *median / 20f64.sqrt()
}

/// The velocity noise per unit of white position noise after filtering
/// with `sos` and differentiating: measured on 2¹⁵ samples of unit white
/// noise (fixed seed), away from the ends.
pub(super) fn velocity_noise_gain(sos: &Sos, dt: f64) -> f64 {
    let n = 1 << 15;
    let mut noise = Noise::new(0x5eed);
    let w: Vec<f64> = (0..n).map(|_| noise.gaussian()).collect();
    let Ok(f) = sos.filtfilt(&w, PadLen::Decay) else {
        return f64::NAN;
    };
    let Ok(v) = central_difference(&f, dt) else {
        return f64::NAN;
    };
    let core = &v[n / 8..n - n / 8];
    (core.iter().map(|x| x * x).sum::<f64>() / core.len() as f64).sqrt()
}

/// The three-point second difference (x[i+1] − 2x[i] + x[i−1])/dt², the
/// ends copied from their neighbours.
pub(super) fn second_difference(x: &[f64], dt: f64) -> Vec<f64> {
    let n = x.len();
    let mut a = vec![0.0; n];
    for i in 1..n.saturating_sub(1) {
        a[i] = (x[i + 1] - 2.0 * x[i] + x[i - 1]) / (dt * dt);
    }
    if n >= 3 {
        a[0] = a[1];
        a[n - 1] = a[n - 2];
    }
    a
}

/// Samples either side of a stick that the fit leaves out: the band's edge
/// is where slip and stick are least surely told apart.
pub(super) const AMBIGUOUS_SAMPLES: usize = 2;

/// Sets `mask` within `k` samples of every marked sample.
pub(super) fn dilate(marked: &[bool], k: usize) -> Vec<bool> {
    let n = marked.len();
    let mut out = vec![false; n];
    let mut last: Option<usize> = None;
    for i in 0..n {
        if marked[i] {
            last = Some(i);
        }
        if last.is_some_and(|j| i - j <= k) {
            out[i] = true;
        }
    }
    let mut next: Option<usize> = None;
    for i in (0..n).rev() {
        if marked[i] {
            next = Some(i);
        }
        if next.is_some_and(|j| j - i <= k) {
            out[i] = true;
        }
    }
    out
}

/// Conditions one calibrated recording: filter, differentiate, and mark
/// the samples the fit may use.
///
/// # Errors
/// [`DrivenError`] for a recording too short for the filter, or a filter
/// that cannot be designed.
#[allow(clippy::too_many_arguments)]
pub fn condition(
    name: &str,
    t0_s: f64,
    dt_s: f64,
    x_m: Vec<f64>,
    force_n: Vec<f64>,
    guide_speed_m_per_s: f64,
    spec: &EllipticSpec,
    settings: &DrivenSettings,
) -> Result<Conditioned, DrivenError> {
    let design = spec
        .design()
        .map_err(|e| data_error(name, format!("filter design: {e}")))?;
    let sos = design.sos.with_unit_dc_gain();
    let smear = impulse_halfwidth(&sos, settings.smear_tolerance);
    let n = x_m.len();
    if smear == usize::MAX || n < 8 * smear.max(8) {
        return Err(data_error(
            name,
            format!(
                "{n} samples: too short for the {} Hz filter, whose step response is {} \
                 samples wide (expected at least 8 times that)",
                spec.cutoff_hz[0], smear
            ),
        ));
    }
    let filt = |s: &[f64]| {
        sos.filtfilt(s, PadLen::Decay)
            .map_err(|e| data_error(name, format!("filter: {e}")))
    };
    let (x, force) = rayon::join(|| filt(&x_m), || filt(&force_n));
    let (x, force) = (x?, force?);
    let diff = |s: &[f64]| {
        central_difference(s, dt_s).map_err(|e| data_error(name, format!("differentiate: {e}")))
    };
    let v = diff(&x)?;
    let a = diff(&v)?;
    let sigma_x = noise_sigma(&x_m);
    let sigma_v = sigma_x * velocity_noise_gain(&sos, dt_s);
    // A floor: the velocity a round-off of the position gives.
    let scale = x_m.iter().fold(0.0f64, |m, &x| m.max(x.abs()));
    let floor = 1e-12 * scale.max(1e-9) / dt_s;
    let band = (settings.band_sigmas * sigma_v).max(floor);
    let stick = stick_mask(&v, guide_speed_m_per_s, band, smear);
    let slip: Vec<f64> = stick.iter().map(|&k| if k { 0.0 } else { 1.0 }).collect();
    let slip_force: Vec<f64> = force_n.iter().zip(&slip).map(|(f, w)| f * w).collect();
    // The acceleration of the slipping samples, filtered: from the raw
    // position's three-point second differences (x[i+1] − 2x[i] + x[i−1])/dt²,
    // whose response, sinc²(ωdt/2), is closest to the force channel's
    // (the position is read at instants, the force averaged over a sample).
    let a_raw = second_difference(&x_m, dt_s);
    let slip_accel: Vec<f64> = a_raw.iter().zip(&slip).map(|(a, w)| a * w).collect();
    drop(a_raw);
    let ((slip_weight, force_slip), accel_slip) = rayon::join(
        || rayon::join(|| filt(&slip), || filt(&slip_force)),
        || filt(&slip_accel),
    );
    let (slip_weight, force_slip, accel_slip) = (slip_weight?, force_slip?, accel_slip?);
    // Fitted: slipping samples clear of the band's edges (where the
    // classification is least sure) and of the filter's end transients.
    let mut bad = dilate(&stick, AMBIGUOUS_SAMPLES);
    let edge = 3 * smear.max(1);
    for i in (0..edge.min(n)).chain(n.saturating_sub(edge)..n) {
        bad[i] = true;
    }
    let used: Vec<bool> = bad.iter().map(|b| !b).collect();
    let accel_noise_energy = accel_noise_energy(sigma_x, dt_s, &slip, &used, edge, filt)?;
    Ok(Conditioned {
        name: name.to_string(),
        t0_s,
        dt_s,
        x_raw: x_m,
        force_raw: force_n,
        x,
        v,
        a,
        force,
        guide_speed_m_per_s,
        used,
        stick,
        slip_weight,
        force_slip,
        accel_slip,
        accel_noise_energy,
        sos,
        filter: FilterUsed {
            order: spec.order,
            ripple_db: spec.ripple_db,
            attenuation_db: spec.attenuation_db,
            cutoff_hz: spec.cutoff_hz[0],
            smear_samples: smear,
        },
        sigma_x_m: sigma_x,
        sigma_v_m_per_s: sigma_v,
        band_m_per_s: band,
    })
}

/// The stick mask: samples with |v_rel| below the band or where its sign
/// changes, widened by the filter's smear.
fn stick_mask(v: &[f64], guide_speed_m_per_s: f64, band: f64, smear: usize) -> Vec<bool> {
    let n = v.len();
    let v_rel: Vec<f64> = v.iter().map(|v| guide_speed_m_per_s - v).collect();
    let mut stick: Vec<bool> = v_rel.iter().map(|w| w.abs() < band).collect();
    for i in 1..n {
        if v_rel[i].signum() != v_rel[i - 1].signum() {
            stick[i] = true;
            stick[i - 1] = true;
        }
    }
    // The filtered velocity is smeared across a stick's ends: a stuck
    // sample can show |v_rel| above the band within the smear of one. Taking
    // a slipping sample for stuck only drops its equation; the reverse
    // would give it the wrong friction. So the stick mask is widened by the
    // smear.
    dilate(&stick, smear)
}

/// The energy that white position noise of σ puts into the filtered
/// acceleration column over the fitted samples, for the
/// errors-in-variables correction: the same operations on white noise of σ
/// (a fixed seed), over the first 2¹⁷ samples (the mask's statistics do not
/// change along a recording) and scaled to all, counted clear of the
/// window's own end (its filtering transient) and of `edge`.
fn accel_noise_energy(
    sigma_x: f64,
    dt_s: f64,
    slip: &[f64],
    used: &[bool],
    edge: usize,
    filt: impl Fn(&[f64]) -> Result<Vec<f64>, DrivenError>,
) -> Result<f64, DrivenError> {
    let n = slip.len();
    let window = n.min(1 << 17);
    let noise_energy = {
        let mut g = Noise::new(0x0a55);
        let w: Vec<f64> = (0..window).map(|_| sigma_x * g.gaussian()).collect();
        let a_w: Vec<f64> = second_difference(&w, dt_s)
            .iter()
            .zip(slip)
            .map(|(a, k)| a * k)
            .collect();
        filt(&a_w)?
    };
    let counted = if window == n {
        n
    } else {
        window.saturating_sub(edge)
    };
    let (energy, in_window) = noise_energy[..counted]
        .iter()
        .zip(used)
        .filter(|(_, &u)| u)
        .fold((0.0, 0usize), |(e, k), (v, _)| (e + v * v, k + 1));
    let total_used = used.iter().filter(|&&u| u).count();
    Ok(if in_window > 0 {
        energy * total_used as f64 / in_window as f64
    } else {
        0.0
    })
}
