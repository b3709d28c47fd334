//! One module per subcommand.

pub mod models;
pub mod protocol;
pub mod verify;
