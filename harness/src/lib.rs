//! harness (under construction)
