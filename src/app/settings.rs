//! The identification settings every front end takes (the command line's
//! flags, the Python package's keywords), checked against the kind of rig
//! once, here: a belt rig's stick-slip identification and a driven rig's
//! inverse dynamics take different settings, and a setting the rig's kind
//! does not use is refused by name rather than ignored.

use std::path::{Path, PathBuf};

use super::driven::DrivenRequest;
use super::identify::IdentifyRequest;
use super::tribometer::TribometerRequest;
use super::Observer;
use crate::acquire::ReadOptions;
use crate::driven::DrivenSettings;
use crate::error::{Error, Result};
use crate::identify::{FormChoice, FrictionModel, IdentifyOptions, Method, Quantity};
use crate::model::form;
use crate::model::rig::Auto;
use crate::table::Table;

/// How to read, condition and fit recordings, for either kind of rig.
/// `None` and `false` are the defaults of the rig's kind.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct IdentifySettings {
    /// Take sensor offsets from the first `tare_s` seconds (rig at rest).
    pub tare_s: Option<f64>,
    /// Form of the positive branch (default: linear on a belt rig,
    /// coulomb-viscous on a driven one), or `auto` (belt rigs).
    pub positive: Option<FormChoice>,
    /// Form of the negative branch (default: double-exponential on a belt
    /// rig, coulomb-viscous on a driven one), or `auto` (belt rigs).
    pub negative: Option<FormChoice>,
    /// Driven rigs: estimate the moving mass with the friction.
    pub identify_mass: bool,
    /// Driven rigs: one curve for both directions plus an offset force.
    pub symmetric: bool,
    /// Belt rigs: back-solve or output-error.
    pub method: Method,
    /// Fit the coefficient F/N instead of the force.
    pub coefficient: bool,
    /// Belt rigs: slip samples skipped next to each stick/slip boundary.
    pub guard_samples: Option<usize>,
    /// The low-pass cutoff, Hz, or `auto` (belt rigs), instead of the rig
    /// file's.
    pub cutoff_hz: Option<Auto<f64>>,
    /// Belt rigs: |v_rel| below which a sample sticks, m/s.
    pub stick_threshold_m_per_s: Option<f64>,
    /// The belt's (or the driven rig's guide's) speed, m/s: one for all
    /// recordings, or one per recording in order; empty: the rig file's.
    pub belt_speeds_m_per_s: Vec<f64>,
    pub read: ReadOptions,
    /// Tribometers: the dynamic law (`auto`: chosen by held-out strokes).
    pub law: Option<crate::identify::dynamic::LawChoice>,
    /// Tribometers: a GMS law's elements.
    pub elements: Option<usize>,
    /// Tribometers: parameters fixed by default to fit (`sigma2`, `c`).
    pub free: Vec<String>,
}

/// [`Error::Setting`] for the first of the `given` settings that is set:
/// on this rig's kind it should be `expected`.
fn refuse_given(given: &[(&'static str, bool)], expected: &str) -> Result<()> {
    match given.iter().find(|(_, set)| *set) {
        Some((name, _)) => Err(Error::setting(name, "given", expected)),
        None => Ok(()),
    }
}

/// The request for the rig's kind.
#[derive(Debug, Clone)]
pub enum KindRequest {
    Belt(IdentifyRequest),
    Driven(DrivenRequest),
    Tribometer(TribometerRequest),
}

impl IdentifySettings {
    fn quantity(&self) -> Quantity {
        if self.coefficient {
            Quantity::Coefficient
        } else {
            Quantity::Force
        }
    }

    /// The request of a tribometer.
    ///
    /// # Errors
    /// [`Error::Setting`] for a setting of the other kinds.
    pub fn tribometer(&self) -> Result<TribometerRequest> {
        refuse_given(
            &[
                ("identify_mass", self.identify_mass),
                ("symmetric", self.symmetric),
                ("method", self.method != Method::default()),
                ("guard_samples", self.guard_samples.is_some()),
                (
                    "stick_threshold_m_per_s",
                    self.stick_threshold_m_per_s.is_some(),
                ),
                ("cutoff_hz", self.cutoff_hz.is_some()),
                ("belt_speeds_m_per_s", !self.belt_speeds_m_per_s.is_empty()),
            ],
            "nothing on a tribometer (its motion is not filtered: a dynamic law is fitted to the force along the measured motion)",
        )?;
        let defaults = crate::identify::dynamic::DynamicSettings::default();
        Ok(TribometerRequest {
            settings: crate::identify::dynamic::DynamicSettings {
                law: self.law.unwrap_or(defaults.law),
                elements: self.elements,
                positive: self.positive.unwrap_or(defaults.positive),
                negative: self.negative.unwrap_or(defaults.negative),
                free: self.free.clone(),
                ..defaults
            },
            coefficient: self.coefficient,
            tare_s: self.tare_s,
            read: self.read.clone(),
        })
    }

    /// The request of a belt rig (block-only or two-dof).
    ///
    /// # Errors
    /// [`Error::Setting`] for a driven rig's setting.
    pub fn belt(&self) -> Result<IdentifyRequest> {
        refuse_given(
            &[
                ("law", self.law.is_some()),
                ("elements", self.elements.is_some()),
                ("free", !self.free.is_empty()),
            ],
            "a rig file with kind = \"tribometer\" or \"driven\" (a dynamic law is identified from a measured motion and friction force)",
        )?;
        if self.identify_mass || self.symmetric {
            return Err(Error::setting(
                "identify_mass",
                "--identify-mass or --symmetric",
                "a rig file with kind = \"driven\" for these flags",
            ));
        }
        Ok(IdentifyRequest {
            tare_s: self.tare_s,
            belt_speeds_m_per_s: self.belt_speeds_m_per_s.clone(),
            stick_threshold_m_per_s: self.stick_threshold_m_per_s,
            cutoff_hz: self.cutoff_hz,
            options: IdentifyOptions {
                method: self.method,
                positive: self
                    .positive
                    .unwrap_or(FormChoice::Form(form::PAPER_POSITIVE)),
                negative: self
                    .negative
                    .unwrap_or(FormChoice::Form(form::PAPER_NEGATIVE)),
                quantity: self.quantity(),
                guard_samples: self.guard_samples,
                ..IdentifyOptions::default()
            },
            read: self.read.clone(),
        })
    }

    /// The request of a driven rig.
    ///
    /// # Errors
    /// [`Error::Setting`] for a belt rig's setting or an `auto` the driven
    /// identification has no use for.
    pub fn driven(&self) -> Result<DrivenRequest> {
        if self.law.is_none() && (self.elements.is_some() || !self.free.is_empty()) {
            return Err(Error::setting(
                "law",
                "absent",
                "a dynamic law (--law) for --elements and --free",
            ));
        }
        refuse_given(
            &[
                ("method", self.method != Method::default()),
                ("guard_samples", self.guard_samples.is_some()),
                (
                    "stick_threshold_m_per_s",
                    self.stick_threshold_m_per_s.is_some(),
                ),
            ],
            "nothing on a driven rig (a flag of belt rigs' stick-slip identification)",
        )?;
        let form = |choice: Option<FormChoice>, which: &'static str| match choice {
            None => Ok(form::DRIVEN_DEFAULT),
            Some(FormChoice::Form(f)) => Ok(f),
            Some(FormChoice::Auto) => Err(Error::setting(
                which,
                "auto",
                "a form on a driven rig (coulomb-viscous, linear, stribeck, …): auto chooses by \
                 stick-slip cycle, which a driven recording does not have",
            )),
        };
        let cutoff_hz = match self.cutoff_hz {
            None => None,
            Some(Auto::Value(c)) => Some(c),
            Some(Auto::Auto) => {
                return Err(Error::setting(
                    "cutoff_hz",
                    "auto",
                    "a cutoff in Hz on a driven rig (default: the rig file's, else a 25th of \
                     the sample rate)",
                ))
            }
        };
        Ok(DrivenRequest {
            settings: DrivenSettings {
                identify_mass: self.identify_mass,
                symmetric: self.symmetric,
                positive: form(self.positive, "positive")?,
                negative: form(self.negative, "negative")?,
                quantity: self.quantity(),
                cutoff_hz,
                ..DrivenSettings::default()
            },
            tare_s: self.tare_s,
            guide_speeds_m_per_s: self.belt_speeds_m_per_s.clone(),
            read: self.read.clone(),
            dynamic: self
                .law
                .map(|law| crate::identify::dynamic::DynamicSettings {
                    law,
                    elements: self.elements,
                    free: self.free.clone(),
                    ..Default::default()
                }),
        })
    }

    /// The request for the rig file at `rig`, by its `kind`.
    ///
    /// # Errors
    /// [`Error::Rig`] for a rig file that cannot be read, or as
    /// [`IdentifySettings::belt`] and [`IdentifySettings::driven`].
    pub fn for_rig(&self, rig: &Path) -> Result<KindRequest> {
        let kind = crate::model::rig::RigFileKind::of_file(rig)?;
        if kind.is_driven() {
            Ok(KindRequest::Driven(self.driven()?))
        } else if kind.is_tribometer() {
            Ok(KindRequest::Tribometer(self.tribometer()?))
        } else {
            Ok(KindRequest::Belt(self.belt()?))
        }
    }
}

/// Identifies one friction model from `recordings` of the rig at `rig`,
/// of either kind; nothing is written.
///
/// # Errors
/// As [`super::identify::identify_files`] and
/// [`super::driven::identify_files`].
pub fn identify_model(
    recordings: &[PathBuf],
    rig: &Path,
    settings: &IdentifySettings,
    observer: &mut dyn Observer,
) -> Result<FrictionModel> {
    Ok(match settings.for_rig(rig)? {
        KindRequest::Belt(r) => {
            super::identify::identify_files(recordings, rig, &r, observer)?.model
        }
        KindRequest::Driven(r) => {
            super::driven::identify_files(recordings, rig, &r, observer)?.model
        }
        KindRequest::Tribometer(r) => {
            super::tribometer::identify_files(recordings, rig, &r, observer)?.model
        }
    })
}

/// The conditioned table of one recording (what `ingest` writes): a belt
/// rig's states, or a driven rig's `t,x,v,a,force,v_rel,fitted`.
///
/// # Errors
/// As [`super::identify::ingest`] and [`super::driven::ingest`].
pub fn ingest_table(
    recording: &Path,
    rig: &Path,
    settings: &IdentifySettings,
    progress: Option<crate::acquire::Progress>,
) -> Result<Table> {
    match settings.for_rig(rig)? {
        KindRequest::Belt(r) => {
            let (file, physical) = super::load_rig(rig)?;
            let setup = r.setup(&recording.display().to_string(), &file, &physical, 0, 1)?;
            let states =
                super::identify::ingest_file(recording, (rig, &file), &setup, &r.read, progress)?;
            Ok(super::identify::states_table(&states))
        }
        KindRequest::Driven(r) => {
            let (file, physical) = super::driven::load(rig)?;
            let guide = r.guide_for(&physical, 0, 1)?;
            let (c, _) =
                super::driven::condition_file(recording, (rig, &file), guide, &r, progress)?;
            Ok(super::driven::conditioned_table(&c))
        }
        KindRequest::Tribometer(r) => {
            let file = super::tribometer::load(rig)?;
            let m = super::tribometer::measure(recording, (rig, &file), &r, progress)?;
            let st = crate::identify::dynamic::strokes::strokes(&m.t, &m.x);
            Ok(super::tribometer::measured_table(&m, &st))
        }
    }
}

/// What `run` wrote, for either kind of rig.
#[derive(Debug, Clone, serde::Serialize)]
#[serde(untagged)]
pub enum RunOutcome {
    Belt(super::compare::RunReport),
    Driven(super::driven::DrivenRunReport),
    Tribometer(Box<super::tribometer::TribometerRunReport>),
}

/// `run` for the rig file's kind: identify one model from the plan's
/// recordings, compare and report each. `identify_mass` and `symmetric`
/// are a driven rig's and refused on a belt rig.
///
/// # Errors
/// As [`super::compare::run`] and [`super::driven::run`].
pub fn run_any(
    plan: &super::compare::RunPlan,
    identify_mass: bool,
    symmetric: bool,
    observer: &mut dyn Observer,
) -> Result<RunOutcome> {
    // A rig file that cannot be read is the belt path's to report (it
    // names the rig file).
    if crate::driven::is_driven(&plan.rig).unwrap_or(false) {
        let request = DrivenRequest {
            settings: DrivenSettings {
                identify_mass,
                symmetric,
                ..Default::default()
            },
            tare_s: plan.request.tare_s,
            guide_speeds_m_per_s: plan.request.belt_speeds_m_per_s.clone(),
            ..DrivenRequest::default()
        };
        let report = super::driven::run(
            &plan.recordings,
            &plan.rig,
            &plan.model_out,
            &plan.out_dir,
            &request,
            observer,
        )?;
        return Ok(RunOutcome::Driven(report));
    }
    if identify_mass || symmetric {
        return Err(Error::setting(
            "identify_mass",
            "--identify-mass or --symmetric",
            "a rig file with kind = \"driven\" for these flags",
        ));
    }
    if crate::model::rig::RigFileKind::of_file(&plan.rig).is_ok_and(|k| k.is_tribometer()) {
        let request = IdentifySettings {
            tare_s: plan.request.tare_s,
            ..IdentifySettings::default()
        }
        .tribometer()?;
        let report = super::tribometer::run(
            &plan.recordings,
            &plan.rig,
            &plan.model_out,
            &plan.out_dir,
            &request,
            observer,
        )?;
        return Ok(RunOutcome::Tribometer(Box::new(report)));
    }
    Ok(RunOutcome::Belt(super::compare::run(plan, observer)?))
}

/// How a model's simulation is set against a recording, for either kind
/// of rig.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompareWindow {
    /// Belt rigs: the window and the integrator's tolerances.
    pub belt: crate::compare::CompareSettings,
    /// Driven rigs: the open-loop simulation restarts from the measured
    /// state every `restart_s` seconds.
    pub restart_s: f64,
}

impl Default for CompareWindow {
    fn default() -> Self {
        CompareWindow {
            belt: crate::compare::CompareSettings::default(),
            restart_s: crate::driven::compare::DrivenCompareSettings::default().restart_s,
        }
    }
}

/// What `compare` wrote, for the rig's kind.
#[derive(Debug, Clone, serde::Serialize)]
#[serde(untagged)]
pub enum Compared {
    Belt(Box<super::compare::CompareReport>),
    Driven(Box<super::driven::DrivenCompareReport>),
    Tribometer(Box<super::tribometer::TribometerCompareReport>),
}

impl std::fmt::Display for Compared {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Compared::Belt(r) => r.fmt(f),
            Compared::Driven(r) => r.fmt(f),
            Compared::Tribometer(r) => r.fmt(f),
        }
    }
}

impl Compared {
    /// The comparison's caveats.
    pub fn warnings(&self) -> &[String] {
        match self {
            Compared::Belt(r) => &r.warnings,
            Compared::Driven(r) => &r.warnings,
            Compared::Tribometer(r) => &r.warnings,
        }
    }
}

/// The recording's belt (or guide) speed among `settings`' speeds: none
/// or one, since a comparison reads one recording.
fn one_speed(speeds: &[f64]) -> Result<Option<f64>> {
    match speeds {
        [] => Ok(None),
        [v] => Ok(Some(*v)),
        _ => Err(Error::setting(
            "belt_speeds_m_per_s",
            format!("{} speeds", speeds.len()),
            "one speed (a comparison reads one recording)",
        )),
    }
}

/// A comparison's requests for the rig at `rig`, by its kind.
enum CompareRequests {
    Belt(super::compare::CompareRequest),
    Driven(DrivenRequest, crate::driven::compare::DrivenCompareSettings),
    Tribometer(TribometerRequest),
}

impl CompareRequests {
    fn of(settings: &IdentifySettings, rig: &Path, window: &CompareWindow) -> Result<Self> {
        Ok(match settings.for_rig(rig)? {
            KindRequest::Belt(r) => CompareRequests::Belt(super::compare::CompareRequest {
                tare_s: r.tare_s,
                belt_speed_m_per_s: one_speed(&r.belt_speeds_m_per_s)?,
                read: r.read,
                compare: window.belt,
            }),
            KindRequest::Driven(mut r) => {
                r.guide_speeds_m_per_s = one_speed(&r.guide_speeds_m_per_s)?.into_iter().collect();
                let s = crate::driven::compare::DrivenCompareSettings {
                    restart_s: window.restart_s,
                    ..Default::default()
                };
                CompareRequests::Driven(r, s)
            }
            KindRequest::Tribometer(r) => CompareRequests::Tribometer(r),
        })
    }
}

/// The report of `model` (called `model_name` in messages and on the
/// page) against one recording of the rig at `rig`, of either kind, and
/// its metrics as `metrics.json` holds them; nothing is written.
///
/// # Errors
/// As [`super::compare::compare_model`] and
/// [`super::driven::compare_model`], and [`Error::Setting`] for a setting
/// the rig's kind does not take.
pub fn compare_model(
    model: &FrictionModel,
    model_name: &str,
    recording: &Path,
    rig: &Path,
    settings: &IdentifySettings,
    window: &CompareWindow,
    progress: Option<crate::acquire::Progress>,
) -> Result<(crate::report::Report, serde_json::Value)> {
    Ok(match CompareRequests::of(settings, rig, window)? {
        CompareRequests::Belt(r) => {
            let (report, m) =
                super::compare::compare_model(model, model_name, recording, rig, &r, progress)?;
            (report, json(&m))
        }
        CompareRequests::Driven(r, s) => {
            let (report, m) =
                super::driven::compare_model(model, model_name, recording, rig, &r, &s, progress)?;
            (report, json(&m))
        }
        CompareRequests::Tribometer(r) => {
            let (report, m) =
                super::tribometer::compare_model(model, model_name, recording, rig, &r, progress)?;
            (report, json(&m))
        }
    })
}

/// `compare`: the report of the model at `model_path` against one
/// recording of the rig at `rig`, of either kind, written into `out_dir`.
///
/// # Errors
/// As [`compare_model`], and [`Error::Io`] for the model file or the
/// report's files.
pub fn compare(
    model_path: &Path,
    recording: &Path,
    rig: &Path,
    out_dir: &Path,
    settings: &IdentifySettings,
    window: &CompareWindow,
    progress: Option<crate::acquire::Progress>,
) -> Result<Compared> {
    Ok(match CompareRequests::of(settings, rig, window)? {
        CompareRequests::Belt(r) => Compared::Belt(Box::new(super::compare::compare(
            model_path, recording, rig, out_dir, &r, progress,
        )?)),
        CompareRequests::Driven(r, s) => Compared::Driven(Box::new(super::driven::compare(
            model_path, recording, rig, out_dir, &r, &s, progress,
        )?)),
        CompareRequests::Tribometer(r) => Compared::Tribometer(Box::new(
            super::tribometer::compare(model_path, recording, rig, out_dir, &r, progress)?,
        )),
    })
}

/// `m` as JSON: metrics hold numbers and strings only (a NaN becomes
/// `null`), so this cannot fail.
fn json(m: &impl serde::Serialize) -> serde_json::Value {
    serde_json::to_value(m).unwrap_or(serde_json::Value::Null)
}
