//! # harness — drive contact models one contact at a time, record, report, verify
//!
//! * [`driver`]: prescribe relative motion histories ([`motion::Segment`]) on independent
//!   contacts of one model and record them ([`record::Record`]).
//! * [`report`]: CSV (long and wide), SVG plots and a text summary, written atomically.
//! * [`protocol`]: named protocols (`pull`, `shear`) generic over any
//!   [`contact_api::ContactModel`], with closed-form [`verify::Check`]s.
//!
//! Conventions are those of `contact-api`: contact frame `(n, t1, t2)`, motion of end 2
//! relative to end 1 (opening positive), forces and moments on end 1, tension positive, SI units.

pub mod driver;
pub mod error;
pub mod motion;
pub mod protocol;
pub mod record;
pub mod report;
pub mod verify;

pub use driver::{ContactSetup, ContextSource, DriverConfig, Run, StopRule, run};
pub use error::HarnessError;
pub use motion::Segment;
pub use protocol::{ProtocolReport, protocol_names, run_protocol};
pub use record::Record;
pub use verify::Check;
