//! How each report prints on a terminal: `Display` on every report type
//! of the layer at the edges, and small wrappers for the reports whose
//! lines need something the report does not hold (the file a model went
//! to, the wall time).

use std::fmt;
use std::path::Path;

use super::acquire::{CalibrateReport, EmulateReport, InspectReport};
use super::compare::{CompareReport, RunReport};
use super::dynamics::{BifurcationReport, MapReport, PoincareReport};
use super::filter::{ApplyReport, DesignReport};
use super::identify::IngestReport;
use super::reproduce::Reproduced;
use super::simulate::{ParamsReport, SimulateReport};
use super::sweep::MergeReport;
use crate::analysis::lyapunov::Spectrum;
use crate::analysis::series::SeriesSpectrum;
use crate::condition::MinimumOrder;
use crate::identify::FrictionModel;
use crate::identify::SegmentSummary;

/// " ± e" for a standard error, nothing without one.
pub(crate) fn plus_minus(stderr: Option<f64>) -> String {
    stderr.map_or_else(String::new, |e| format!(" ± {e:.2e}"))
}

fn period(p: Option<f64>) -> String {
    p.map_or("-".to_string(), |p| format!("{p:.4} s"))
}

impl fmt::Display for SimulateReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "simulated τ ∈ [{}, {}] ({} law, {} conventions, {} contact, {})",
            self.t_start, self.t_end, self.law, self.conventions, self.contact, self.rig_kind
        )?;
        for (kind, n) in &self.events {
            writeln!(f, "  {kind:<14} {n}")?;
        }
        write!(
            f,
            "  stick fraction {:.4}, {} steps ({} rejected), {:.3} ms",
            self.stick_fraction,
            self.steps,
            self.rejected_steps,
            self.wall_time_s * 1e3
        )?;
        if let Some(p) = &self.trajectory {
            write!(
                f,
                "\n  trajectory: {} ({} rows)",
                p.display(),
                self.rows_written
            )?;
        }
        if let Some(p) = &self.events_file {
            write!(f, "\n  events: {}", p.display())?;
        }
        Ok(())
    }
}

impl fmt::Display for ParamsReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{} ({})", self.rig.display(), self.kind)?;
        for (name, v) in &self.params {
            writeln!(f, "  {name:<8} {v:.6}")?;
        }
        let s = &self.scales;
        writeln!(f, "scales")?;
        writeln!(
            f,
            "  omega    {:.6} rad/s (time unit {:.6e} s)",
            s.omega_rad_per_s, s.time_s
        )?;
        writeln!(f, "  length   {:.6e} m", s.length_m)?;
        writeln!(f, "  velocity {:.6e} m/s", s.velocity_m_per_s)?;
        write!(f, "  force    {:.6} N", s.force_n)
    }
}

impl fmt::Display for InspectReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.text().trim_end_matches('\n'))
    }
}

impl fmt::Display for EmulateReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "wrote {} ({} samples of {}) and {}",
            self.recording.display(),
            self.samples,
            self.channels.join(", "),
            self.truth.display()
        )?;
        let events: Vec<String> = self
            .events
            .iter()
            .map(|(k, n)| format!("{k} {n}"))
            .collect();
        write!(
            f,
            "  events: {}; stick fraction {:.3}",
            events.join(", "),
            self.stick_fraction
        )
    }
}

impl fmt::Display for CalibrateReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: {} samples at {} Hz -> {}",
            self.recording.display(),
            self.samples,
            self.sample_rate_hz,
            self.output.display()
        )
    }
}

impl CalibrateReport {
    /// One line per channel with readings outside its range.
    pub fn warnings(&self) -> Vec<String> {
        self.out_of_range.iter().map(|r| r.to_string()).collect()
    }
}

impl fmt::Display for IngestReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = &self.segments;
        write!(
            f,
            "{}: {} samples -> {}; {} slip events, stick fraction {:.3}, mean breakaway interval {}",
            self.recording.display(),
            s.samples,
            self.output.display(),
            s.slip_events,
            s.stick_fraction,
            period(s.period_s)
        )?;
        segment_details(f, s)
    }
}

/// The verdict, the staircase's slips, the samples per event, the statics
/// and the conditioning's warnings of one recording, one line each.
fn segment_details(f: &mut fmt::Formatter<'_>, s: &SegmentSummary) -> fmt::Result {
    if let (Some(r), Some(e)) = (s.regime, &s.regime_evidence) {
        write!(f, "\n    regime {r}: {}", e.reason)?;
        if let Some(o) = e.oscillation.filter(|o| o.beyond_noise) {
            let freq = o
                .frequency_hz
                .map_or_else(|| "no dominant frequency".into(), |h| format!("{h:.4} Hz"));
            write!(
                f,
                "; it oscillates: {freq}, amplitude {:.3e} m, friction {:.3e} N rms",
                o.amplitude_m, o.rms_n
            )?;
        }
    }
    if let (Some(fr), Some(v)) = (s.sliding_friction_n, s.sliding_speed_m_per_s) {
        let se = plus_minus(fr.stderr);
        write!(
            f,
            "\n    sliding friction {:.5}{se} N at {v:.4e} m/s",
            fr.value
        )?;
        if let Some(mu) = s.sliding_coefficient {
            let se = plus_minus(mu.stderr);
            write!(f, " (F/N {:.5}{se})", mu.value)?;
        }
        if let Some(a) = s.sliding_averaging {
            write!(
                f,
                "; {} samples worth {:.0} independent ones (blocks of {})",
                a.samples, a.effective_samples, a.block_samples
            )?;
        }
    }
    if let Some(v) = s.verdict.as_deref().filter(|v| *v != "stick-slip") {
        write!(f, "\n    {v}")?;
    }
    if let Some(c) = &s.staircase {
        write!(
            f,
            "\n    staircase ({} samples searched): {} slips of {}–{} samples (median {}), {} spikes removed, stick velocity {:.4e} m/s",
            c.searched_samples,
            c.events,
            c.duration_samples[0],
            c.duration_samples[2],
            c.duration_samples[1],
            c.spikes,
            c.stick_velocity_m_per_s
        )?;
    }
    if let Some(e) = &s.fit_samples {
        write!(
            f,
            "\n    fit samples per slip: {}–{} (median {}), {} in all",
            e.min, e.max, e.median, e.total
        )?;
    }
    for (name, st) in [
        ("slip+", &s.statics_positive),
        ("slip-", &s.statics_negative),
    ] {
        if let Some(st) = st {
            write!(
                f,
                "\n    breakaway into {name}: {:.4} ± {:.4} N (sd {:.4}, {} events)",
                st.mean, st.mean_stderr, st.std, st.count
            )?;
            if let Some(a) = &st.ageing {
                let se = |v: Option<f64>| {
                    v.map_or_else(|| " (undetermined)".into(), |e| format!(" ± {e:.1e}"))
                };
                write!(
                    f,
                    "; ageing Fs = s0 + B·ln(1 + t/t0), s0 {:.4}{}, B {:.4}{}, t0 {:.3e} s{}",
                    a.s0,
                    se(a.s0_stderr),
                    a.b,
                    se(a.b_stderr),
                    a.t0_s,
                    se(a.t0_stderr_s),
                )?;
            }
            for w in st.warnings() {
                write!(f, "\n    warning: {w}")?;
            }
        }
    }
    for w in &s.warnings {
        write!(f, "\n    warning: {w}")?;
    }
    Ok(())
}

/// A fitted model and the file it was written to.
pub struct ModelSummary<'a> {
    pub model: &'a FrictionModel,
    pub out: &'a Path,
}

impl fmt::Display for ModelSummary<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let model = self.model;
        write!(
            f,
            "wrote {} ({} points, rmse {:.4})",
            self.out.display(),
            model.fit.n,
            model.fit.rmse
        )?;
        let estimate = |e: &crate::driven::Estimate| match e.stderr {
            Some(s) => format!("{:.5} ± {s:.2e}", e.value),
            None => format!("{:.5} (not identifiable)", e.value),
        };
        if let Some(m) = &model.mass_kg {
            write!(f, "\n  mass: {} kg", estimate(m))?;
        } else if let Some(d) = &model.driven {
            write!(f, "\n  mass: {} kg (from the rig file)", d.mass_kg)?;
        }
        if let Some(o) = &model.offset_n {
            write!(f, "\n  offset: {} N", estimate(o))?;
        }
        if let Some(d) = &model.driven {
            for r in &d.recordings {
                write!(
                    f,
                    "\n  {}: {} of {} samples fitted ({} near reversals, at rest or at the ends \
                     left out: |v_rel| < {:.3e} m/s and the filter's {}-sample smear), residual {:.4} N rms",
                    r.input,
                    r.used,
                    r.samples,
                    r.excluded,
                    r.reversal_band_m_per_s,
                    r.filter.smear_samples,
                    r.residual_rms_n
                )?;
            }
        }
        for (name, b) in model.branches() {
            let params: Vec<String> = b
                .params
                .iter()
                .map(|(k, v)| match b.stderr.get(k) {
                    Some(Some(e)) => format!("{k} {v:.5} ± {e:.2e}"),
                    Some(None) => format!("{k} {v:.5} (not identifiable)"),
                    None => format!("{k} {v:.5} (fixed)"),
                })
                .collect();
            write!(f, "\n  {name} ({}): {}", b.form, params.join(", "))?;
            if let Some(l) = &b.static_limit {
                write!(
                    f,
                    "\n    static limit {:.5} ± {:.2e} (mean of {} {}): {}",
                    l.value, l.stderr, l.count, l.source, l.reason
                )?;
            }
            for w in &b.warnings {
                write!(f, "\n    warning: {w}")?;
            }
        }
        if model.positive.is_none() && model.negative.is_none() {
            write!(
                f,
                "\n  no branch: the model holds the recordings' steady points only"
            )?;
        }
        if let Some(d) = &model.dynamic {
            dynamic_lines(f, d)?;
        }
        let points: Vec<String> = model
            .fit
            .steady_points
            .iter()
            .map(|p| {
                let se = plus_minus(p.stderr);
                format!("{:.5}{se} at {:.4e} m/s", p.friction, p.speed_m_per_s)
            })
            .collect();
        if !points.is_empty() {
            write!(
                f,
                "\n  {} steady point(s): {}",
                points.len(),
                crate::util::first_few(&points, "the model file's fit.steady_points")
            )?;
        }
        for n in &model.fit.notes {
            write!(f, "\n  note: {n}")?;
        }
        for (input, s) in &model.segments {
            write!(
                f,
                "\n  {input}: {} slip events, mean breakaway interval {}, stick fraction {:.3}",
                s.slip_events,
                period(s.period_s),
                s.stick_fraction
            )?;
            segment_details(f, s)?;
        }
        Ok(())
    }
}

impl fmt::Display for CompareReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let m = &self.metrics;
        let num = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{v:.4}"));
        write!(
            f,
            "{}: verdict {}; dominant period {} s measured, {} s simulated; displacement NRMSE {:.2} % resynchronised, {:.2} % free run (within 5 % for {}); stick fraction {} / {}; report {}",
            self.recording.display(),
            self.verdict.as_str().unwrap_or("—"),
            num(m.period_s.measured),
            num(m.period_s.simulated),
            100.0 * m.displacement_resync.nrmse,
            100.0 * m.displacement.nrmse,
            m.free_run_horizon_s
                .map_or("the whole window".to_string(), |h| format!("{h:.3} s")),
            num(m.stick_fraction.measured),
            num(m.stick_fraction.simulated),
            self.report.display()
        )
    }
}

/// A run's report and how long it took.
pub struct RunSummary<'a> {
    pub run: &'a RunReport,
    pub wall_time_s: f64,
}

impl fmt::Display for RunSummary<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "model: {}", self.run.model.display())?;
        for r in &self.run.reports {
            writeln!(f, "{r}")?;
        }
        write!(
            f,
            "report: {} ({:.1} s)",
            self.run.index.display(),
            self.wall_time_s
        )
    }
}

impl fmt::Display for PoincareReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} section points from t = {} to {} (largest residual {:.1e}, {} failed landings)",
            self.points, self.t_start, self.t_end, self.max_residual, self.failed_landings
        )
    }
}

impl fmt::Display for BifurcationReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} values of {}, {} section points, {} failed values, {:.1} s: {}",
            self.values,
            self.parameter,
            self.points,
            self.failed_values,
            self.wall_time_s,
            self.output.display()
        )?;
        if let Some((v, why)) = &self.first_failure {
            write!(f, "\nfirst failure at {} = {v}: {why}", self.parameter)?;
        }
        Ok(())
    }
}

impl fmt::Display for MapReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} cells ({} failed, {} NaN) in {:.1} s: {}",
            self.cells,
            self.failed_cells,
            self.nan_cells,
            self.wall_time_s,
            self.output.display()
        )?;
        if let Some(p) = &self.plot {
            write!(f, "\n  heat map: {}", p.display())?;
        }
        Ok(())
    }
}

/// A Lyapunov spectrum (either method) and how long it took.
pub struct LyapunovSummary<'a, S> {
    pub spectrum: &'a S,
    pub wall_time_s: f64,
    /// The series method's points per step.
    pub ratio: usize,
}

fn exponents(l: &[f64]) -> String {
    l.iter()
        .map(|x| format!("{x:.6}"))
        .collect::<Vec<_>>()
        .join(", ")
}

impl fmt::Display for LyapunovSummary<'_, Spectrum> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let sp = self.spectrum;
        match &sp.confidence {
            Some(c) => {
                let with: Vec<String> = sp
                    .exponents
                    .iter()
                    .zip(&c.uncertainty)
                    .map(|(l, u)| {
                        if l.is_finite() {
                            format!("{l:.6} ± {u:.6}")
                        } else {
                            format!("{l}")
                        }
                    })
                    .collect();
                write!(f, "Lyapunov exponents: {} ({})", with.join(", "), c.kind)?;
            }
            None => write!(f, "Lyapunov exponents: {}", exponents(&sp.exponents))?,
        }
        write!(
            f,
            " (sum of the finite ones {:.6}; mean contraction {:.6}; {} events, {} singular) in {:.2} s",
            sp.sum_of_finite,
            sp.mean_contraction,
            sp.events,
            sp.singular_events,
            self.wall_time_s
        )
    }
}

impl fmt::Display for LyapunovSummary<'_, SeriesSpectrum> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let sp = self.spectrum;
        write!(
            f,
            "Lyapunov exponents (series, R = {}): {} ({} fits, {} skipped, {} samples) in {:.2} s",
            self.ratio,
            exponents(&sp.exponents),
            sp.fits,
            sp.skipped,
            sp.samples,
            self.wall_time_s
        )
    }
}

/// One reproduced target and the directory it went to.
pub struct ReproducedSummary<'a> {
    pub reproduced: &'a Reproduced,
    pub dir: &'a Path,
}

impl fmt::Display for ReproducedSummary<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let r = self.reproduced;
        write!(
            f,
            "{}: {} files in {}",
            r.target,
            r.files.len(),
            self.dir.display()
        )?;
        for finding in r.differences() {
            write!(
                f,
                "\n  differs from the paper ({} reading): {}",
                finding.reading,
                finding.text()
            )?;
        }
        for note in &r.notes {
            write!(f, "\n  note: {note}")?;
        }
        Ok(())
    }
}

impl fmt::Display for MergeReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "merged {} parts, {} rows of sweep {}: {}",
            self.parts,
            self.rows,
            &self.definition_sha256[..12.min(self.definition_sha256.len())],
            self.output.display()
        )
    }
}

impl fmt::Display for DesignReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.text().trim_end_matches('\n'))
    }
}

impl fmt::Display for MinimumOrder {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let natural: Vec<String> = self.natural_hz.iter().map(|f| format!("{f}")).collect();
        write!(
            f,
            "order {} ({}, natural frequency {} Hz)",
            self.order,
            self.band,
            natural.join(",")
        )
    }
}

impl fmt::Display for ApplyReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: {} samples, wrote {} ({})",
            self.input.display(),
            self.samples,
            self.output.display(),
            self.columns_added.join(", ")
        )?;
        if let Some(n) = self.despiked {
            write!(f, "\n  despiking replaced {n} samples")?;
        }
        if let Some(tv) = &self.total_variation {
            write!(
                f,
                "\n  total variation λ {}: duality gap {:.3e} ({:.3e} of the objective {:.6e}), \
                 {} iterations{}",
                tv.lambda,
                tv.duality_gap,
                tv.relative_gap,
                tv.objective,
                tv.iterations,
                if tv.polished {
                    ", exact on its active set"
                } else {
                    ""
                }
            )?;
        }
        if let Some(m) = &self.motions {
            let ms = |v: Option<f64>| v.map_or("-".to_string(), |s| format!("{:.4} s", s));
            write!(
                f,
                "\n  motions (noise {:e} m/s, event {:e} m/s): {}, median motion {}, median \
                 stick {}, stick fraction {:.4}",
                m.thresholds.noise_m_per_s,
                m.thresholds.event_m_per_s,
                m.motions.len(),
                ms(m.median_motion_s),
                ms(m.median_stick_s),
                m.stick_fraction
            )?;
        }
        Ok(())
    }
}

/// A dynamic law's lines: the law and its parameters, the presliding
/// measured and simulated, the candidates' held-out errors.
fn dynamic_lines(
    f: &mut fmt::Formatter<'_>,
    d: &crate::identify::dynamic::DynamicSummary,
) -> fmt::Result {
    match &d.fit {
        Some(fit) => {
            let params: Vec<String> = fit
                .law
                .def()
                .params(fit.elements)
                .iter()
                .map(|spec| {
                    let k = &spec.name;
                    let v = fit
                        .params
                        .get(k)
                        .copied()
                        .or(spec.fixed_at)
                        .unwrap_or(f64::NAN);
                    match fit.stderr.get(k) {
                        Some(Some(e)) => format!("{k} {v:.5e} ± {e:.2e}"),
                        Some(None) => format!("{k} {v:.5e} (not identifiable)"),
                        None => format!("{k} {v:.5e} (fixed)"),
                    }
                })
                .collect();
            let elements = if fit.law.def().has_elements() {
                format!(", {} elements", fit.elements)
            } else {
                String::new()
            };
            write!(
                f,
                "\n  dynamic law {}{elements}: {}; force NRMSE {:.2} % over the moving samples (static curve alone: {:.2} %)",
                fit.law,
                params.join(", "),
                100.0 * d.nrmse_moving,
                100.0 * d.static_nrmse
            )?;
            for w in &fit.warnings {
                write!(f, "\n    warning: {w}")?;
            }
        }
        None => write!(f, "\n  no dynamic law: the static curve alone (memoryless)")?,
    }
    let p = &d.measured_presliding;
    write!(
        f,
        "\n  presliding measured over {} reversals: stiffness {:.4e} N/m, break-away displacement {:.4e} m",
        p.reversals, p.stiffness_n_per_m, p.breakaway_m
    )?;
    if let Some(s) = &d.simulated_presliding {
        write!(
            f,
            "; the law's: {:.4e} N/m, {:.4e} m",
            s.stiffness_n_per_m, s.breakaway_m
        )?;
    }
    let scores: Vec<String> = d
        .candidates
        .iter()
        .map(|c| {
            let name = if c.elements > 1 {
                format!("{}({})", c.name, c.elements)
            } else {
                c.name.clone()
            };
            match (c.heldout_rmse, c.heldout_rmse_se) {
                (Some(r), Some(se)) => format!("{name} {r:.4e} ± {se:.1e}"),
                _ => format!("{name} —"),
            }
        })
        .collect();
    write!(
        f,
        "\n  held-out strokes (RMS over moving samples): {}\n  chosen: {}",
        scores.join(", "),
        d.reason
    )
}

impl fmt::Display for crate::app::tribometer::TribometerIngestReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "wrote {} ({} samples from t = {:.4} s to {:.4} s; {} strokes, position resolution {:.3e} m, top speed {:.4e} m/s)",
            self.out.display(),
            self.samples,
            self.window_s[0],
            self.window_s[1],
            self.strokes,
            self.resolution_m,
            self.top_speed_m_per_s
        )?;
        for w in &self.warnings {
            write!(f, "\n  warning: {w}")?;
        }
        Ok(())
    }
}

impl fmt::Display for crate::app::driven::DrivenIngestReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "wrote {} ({} samples, {} fittable; cutoff {} Hz, smear {} samples, position noise \
             {:.3e} m, reversal band {:.3e} m/s)",
            self.out.display(),
            self.samples,
            self.fitted_samples,
            self.cutoff_hz,
            self.smear_samples,
            self.noise_position_m,
            self.reversal_band_m_per_s
        )?;
        for w in &self.warnings {
            write!(f, "\n  warning: {w}")?;
        }
        Ok(())
    }
}

impl fmt::Display
    for crate::app::compare::CompareReport<crate::compare::tribometer::TribometerMetrics>
{
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let m = &self.metrics;
        write!(
            f,
            "{}: verdict {}; friction force along the measured motion: NRMSE {:.2} % over the moving samples (static curve alone {:.2} %); report {}",
            self.recording.display(),
            self.verdict.as_str().unwrap_or("—"),
            100.0 * m.force_nrmse,
            100.0 * m.static_nrmse,
            self.report.display()
        )?;
        if let (Some(a), Some(b)) = (m.stiffness_error_percent, m.breakaway_error_percent) {
            write!(
                f,
                "\n  presliding stiffness within {a:.1} %, break-away displacement within {b:.1} % of the measured"
            )?;
        }
        for w in &self.warnings {
            write!(f, "\n  warning: {w}")?;
        }
        Ok(())
    }
}

impl fmt::Display for crate::app::compare::CompareReport<crate::driven::compare::DrivenMetrics> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let m = &self.metrics;
        write!(
            f,
            "{}: verdict {}; drive force predicted from the motion within {:.2} % (fitted samples, \
             {:.2} % all); open loop restarted every {} s: position NRMSE {:.2} %, velocity \
             NRMSE {:.2} %; report {}",
            self.recording.display(),
            self.verdict.as_str().unwrap_or("—"),
            m.force_relative_error_fitted_percent,
            m.force_relative_error_percent,
            m.restart_s,
            100.0 * m.position.nrmse,
            100.0 * m.velocity.nrmse,
            self.report.display()
        )
    }
}

impl fmt::Display for crate::app::driven::DrivenRunReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "model: {}", self.model.display())?;
        for r in &self.reports {
            writeln!(f, "{r}")?;
        }
        write!(f, "report: {}", self.index.display())
    }
}

impl fmt::Display for crate::app::init::InitReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let [rig, run] = &self.files[..] else {
            return Ok(());
        };
        write!(
            f,
            "wrote {} and {}: put your values in the rig file and your recording's name in \
             run.toml, then `frictionlab params --rig {}` (the rig's scales) and `frictionlab \
             run --manifest {}`",
            rig.display(),
            run.display(),
            rig.display(),
            run.display()
        )
    }
}
