//! The integration tests, one crate: the library's stages on twins with
//! known truth and on real recordings, and the binary end to end.

#[path = "../common/mod.rs"]
mod common;

mod acquire;
mod cli;
mod closed_form;
mod compare;
mod condition;
mod coverage;
mod denoise;
mod docs;
mod driven;
mod dynamic;
mod dynamics;
mod form_plugin;
mod fuzz;
mod guards;
mod identify;
mod real_data;
mod regimes;
mod reproduction;
mod rsf;
mod short_slips;
mod stiff_twins;
mod sweep;
mod twin_checks;
mod two_dof;
