//! Small pieces several stages share.
//!
//! - [`sha256`]: SHA-256 of bytes and files (the `sha2` crate), as lower-case
//!   hex, for provenance and sweep definitions.

pub mod sha256;
