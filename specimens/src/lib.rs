//! specimens (under construction)

pub mod geometry;
