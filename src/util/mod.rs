//! Small pieces several stages share.
//!
//! - [`sha256`]: SHA-256 of bytes and files (the `sha2` crate), as lower-case
//!   hex, for provenance and sweep definitions.
//! - [`staged`]: files and directories that appear whole or not at all.

pub mod sha256;
pub mod staged;
