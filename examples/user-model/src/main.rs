//! `hertz-bondlab`: bondlab's command line with the Hertz–Mindlin model registered beside the
//! built-in ones (and its conformance subject, so `verify` checks it too).
//!
//! ```text
//! hertz-bondlab models hertz
//! hertz-bondlab protocol shear --model hertz --set fric=0.3
//! hertz-bondlab run scenes/hertz-quick.toml
//! ```

use bondlab::{Cli, Registration};
use hertz_mindlin::{Hertz, conformance_subject};
use std::process::ExitCode;

fn main() -> ExitCode {
    Cli::new()
        .register(Registration::<Hertz>::new().conformance(conformance_subject))
        .run()
}
