//! models (under construction)
