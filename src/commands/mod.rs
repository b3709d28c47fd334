//! One module per subcommand.

pub mod bench;
#[cfg(feature = "mpi")]
pub mod ensemble;
pub mod eta;
pub mod models;
pub mod protocol;
pub mod run;
pub mod verify;
pub mod verify_blocks;
pub mod verify_brick;
pub mod verify_extremes;
