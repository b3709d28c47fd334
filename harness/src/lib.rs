//! harness (under construction)
pub mod conformance;
