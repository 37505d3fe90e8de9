//! The seed paper's parameter sets, verbatim from its figure captions
//! (`MODEL.md`, "Paper figure parameters"): nondimensional parameters by
//! name, the initial states the captions give, and the measured law's
//! Fig. 19 set. `reproduce`, the tests and the benchmarks all take them
//! from here.
//!
//! Parameters a caption does not give keep their defaults ([`Params`]:
//! η = 0, β1 = α1 + 1).

use serde::Serialize;

use super::{Contact, Conventions, LawKind, Params, PARAM_NAMES};

/// How the captions' sets are read: the model options the paper leaves
/// open (MODEL.md, "Contact and the block-only rig"). Every reading keeps
/// the captions' numbers; only the options differ.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Reading {
    /// The physical one, the default for rigs: unilateral contact (no
    /// friction while N ≤ 0), derived conventions, β1 = α1 + 1.
    Physical,
    /// The paper's own: the normal force 1 − β2·y1 − η2·y2 may change sign
    /// (bilateral contact, no contact loss), derived conventions,
    /// β1 = α1 + 1.
    Paper,
}

impl Reading {
    /// Both readings, the physical first.
    pub const ALL: [Reading; 2] = [Reading::Physical, Reading::Paper];

    /// `physical` or `paper`.
    pub fn name(self) -> &'static str {
        match self {
            Reading::Physical => "physical",
            Reading::Paper => "paper",
        }
    }

    /// The contact this reading takes.
    pub fn contact(self) -> Contact {
        match self {
            Reading::Physical => Contact::Unilateral,
            Reading::Paper => Contact::Bilateral,
        }
    }

    /// The equations of motion this reading takes.
    pub fn conventions(self) -> Conventions {
        Conventions::Derived
    }
}

impl std::fmt::Display for Reading {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A named variant of a caption's set: the model options, besides the
/// physical reading, that come closest to what the paper shows where that
/// reading differs from it in kind (docs/reproduction.md, "Figs. 8 and 10,
/// looked into"). A preset only names a variant; the model's defaults (the
/// physical reading) stay as they are.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    /// The Fig. 8 set with Eq. (1)–(2) as printed (x0 = 0, μ1): a
    /// quasi-periodic orbit, as the paper's Fig. 8 and Table 1 report,
    /// under either contact. The derived model gives a 1-periodic one.
    Fig8Printed,
}

impl Preset {
    /// Every preset.
    pub const ALL: [Preset; 1] = [Preset::Fig8Printed];

    /// `fig8-printed`.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Fig8Printed => "fig8-printed",
        }
    }

    /// The caption's parameters the preset takes.
    pub fn set(self) -> &'static [(&'static str, f64)] {
        match self {
            Preset::Fig8Printed => FIG8,
        }
    }

    /// Its friction law.
    pub fn law(self) -> LawKind {
        LawKind::Mu1
    }

    /// Its equations of motion.
    pub fn conventions(self) -> Conventions {
        match self {
            Preset::Fig8Printed => Conventions::Printed,
        }
    }

    /// Its contact: the physical one, unless the variant needs the
    /// other.
    pub fn contact(self) -> Contact {
        Contact::Unilateral
    }

    /// Its initial state (the caption's).
    pub fn x0(self) -> [f64; 4] {
        match self {
            Preset::Fig8Printed => [0.0; 4],
        }
    }
}

impl std::fmt::Display for Preset {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

pub const FIG2: &[(&str, f64)] = &[
    ("alpha1", 3.0),
    ("alpha2", 1.159),
    ("beta2", 0.577),
    ("beta3", 1.825),
    ("gamma1", 0.203),
    ("gamma2", 0.813),
    ("vb", 0.6),
    ("mu0", 0.7),
    ("mud", 0.18),
];
pub const FIG3: &[(&str, f64)] = &[
    ("alpha1", 2.4),
    ("alpha2", 0.928),
    ("beta2", 0.84),
    ("beta3", 2.2),
    ("gamma1", 0.203),
    ("gamma2", 0.813),
    ("vb", 0.2),
    ("mu0", 0.7),
    ("mud", 0.6),
];
pub const FIG4: &[(&str, f64)] = &[
    ("alpha1", 2.4),
    ("alpha2", 0.927),
    ("beta2", 2.304),
    ("beta3", 2.8),
    ("gamma1", 0.289),
    ("gamma2", 1.0),
    ("vb", 0.55),
    ("mu0", 1.28),
    ("mud", 0.3),
];
pub const FIG5: &[(&str, f64)] = &[
    ("alpha1", 2.83),
    ("alpha2", 1.093),
    ("beta2", 1.873),
    ("beta3", 2.441),
    ("gamma1", 0.132),
    ("gamma2", 0.66),
    ("vb", 0.4),
    ("mu0", 1.3),
];
pub const FIG6: &[(&str, f64)] = &[
    ("alpha1", 2.4),
    ("alpha2", 0.927),
    ("beta2", 2.304),
    ("beta3", 2.8),
    ("gamma1", 0.289),
    ("gamma2", 0.999),
    ("vb", 0.55),
    ("mu0", 1.28),
];
pub const FIG7: &[(&str, f64)] = &[
    ("alpha1", 2.5),
    ("alpha2", 0.966),
    ("beta2", 3.712),
    ("beta3", 2.125),
    ("gamma1", 0.577),
    ("gamma2", 2.047),
    ("vb", 0.63),
    ("mu0", 3.3),
    ("mud", 0.3),
];
pub const FIG8: &[(&str, f64)] = &[
    ("alpha1", 2.874),
    ("alpha2", 1.111),
    ("beta2", 0.412),
    ("beta3", 2.472),
    ("gamma1", 0.035),
    ("gamma2", 0.141),
    ("vb", 0.1),
    ("mu0", 0.28),
];
pub const FIG9: &[(&str, f64)] = &[
    ("alpha1", 4.5),
    ("alpha2", 1.739),
    ("beta2", 6.766),
    ("beta3", 3.333),
    ("gamma1", 0.976),
    ("gamma2", 3.551),
    ("vb", 0.689),
    ("mu0", 2.9),
];
pub const FIG11: &[(&str, f64)] = &[
    ("alpha2", 1.093),
    ("beta2", 1.729),
    ("beta3", 2.441),
    ("gamma1", 0.152),
    ("gamma2", 0.609),
    ("vb", 0.1),
    ("mu0", 1.2),
    ("mud", 0.3),
];

pub const X_NEG: [f64; 4] = [0.0, -0.1, -0.1, -0.1];
pub const X_FIG6: [f64; 4] = [0.0, -0.1, 0.0, -0.1];

/// The Fig. 19 set (the measured law on the real rig): α1 = 1.87, α2 = 0.72,
/// β1 = 2.87, β2 = 1.62, β3 = 2.47, η = 0, vb = 0.06, μ0 = 1.1.
pub const FIG19: &[(&str, f64)] = &[
    ("alpha1", 1.87),
    ("alpha2", 0.72),
    ("beta1", 2.87),
    ("beta2", 1.62),
    ("beta3", 2.47),
    ("vb", 0.06),
    ("mu0", 1.1),
];

/// The parameters of a caption's set, the rest at their defaults.
///
/// # Panics
/// Never for the sets of this module (every name is a parameter and every
/// value valid); a bad set passed in is a bug.
pub fn params(set: &[(&str, f64)]) -> Params {
    let mut p = Params::default();
    for (name, value) in set {
        debug_assert!(PARAM_NAMES.contains(name));
        p.set(name, *value)
            .expect("the paper's sets hold valid parameters");
    }
    p
}

/// The Fig. 4 set.
pub fn fig4() -> Params {
    params(FIG4)
}

/// The Fig. 6 set.
pub fn fig6() -> Params {
    params(FIG6)
}

/// The Fig. 9 set.
pub fn fig9() -> Params {
    params(FIG9)
}

/// The Fig. 2 set with α1 free (the Fig. 10 sweep's base).
pub fn fig2() -> Params {
    params(FIG2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_name_variants_of_a_caption_set_and_keep_its_numbers() {
        let p = Preset::Fig8Printed;
        assert_eq!(p.set(), FIG8);
        assert_eq!(p.conventions(), Conventions::Printed);
        assert_ne!(p.conventions(), Conventions::default());
        assert_eq!(p.to_string(), "fig8-printed");
        assert!(Preset::ALL.contains(&p));
    }

    #[test]
    fn the_physical_reading_is_the_models_default() {
        assert_eq!(Reading::Physical.contact(), Contact::default());
        assert_eq!(Reading::Physical.conventions(), Conventions::default());
        assert_eq!(Reading::Paper.contact(), Contact::Bilateral);
    }

    #[test]
    fn every_set_builds_and_keeps_its_values() {
        for set in [FIG2, FIG3, FIG4, FIG5, FIG6, FIG7, FIG8, FIG9, FIG11, FIG19] {
            let p = params(set);
            for (name, value) in set {
                assert_eq!(p.get(name), Some(*value), "{name}");
            }
        }
        // Every figure's β2 equals μ0·(β3 − 1) (MODEL.md), which confirms
        // the transcription of the captions.
        for set in [FIG4, FIG6, FIG9] {
            let p = params(set);
            assert!((p.beta2 - p.mu0 * (p.beta3 - 1.0)).abs() < 1e-2, "{set:?}");
        }
    }
}
