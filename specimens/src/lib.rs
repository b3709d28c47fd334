//! specimens (under construction)
