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
//!
//! ## Example: close a linear contact by 1 µm, then slide it
//! ```
//! use contact_api::ContactGeometry;
//! use harness::{ContactSetup, DriverConfig, Segment, run};
//! use models::Linear;
//!
//! let model = Linear { kn: 1e6, ks: 5e5, fric: 0.5, ..Default::default() };
//! let contact = ContactSetup::new("c1", model, ContactGeometry::balls(1e-3, 1e-3))
//!     .with_motion([Segment::close(100, 1e-2), Segment::slide(1000, 1e-2, [1.0, 0.0])]);
//! let config = DriverConfig { dt: 1e-6, record_every: 10, ..Default::default() };
//! let run = run(&config, vec![contact]).unwrap();
//! let last = run.contacts[0].history.records.last().unwrap();
//! assert!((last.normal_force + 1.0).abs() < 1e-9); // 1 N compression = kn * 1 µm
//! assert!((last.shear_force_magnitude() - 0.5).abs() < 1e-9); // Coulomb: fric * |Fn|
//! ```
//!
//! CSV columns (long format): `contact`, then [`record::COLUMNS`] in order, then `bond_status`
//! and `events`; units are listed in [`record::COLUMNS`] and [`report::csv::column_units`].

#![warn(missing_docs)]

pub mod conformance;
pub mod driver;
pub mod error;
pub mod history;
pub mod motion;
pub mod protocol;
pub mod record;
pub mod report;
pub mod verify;

pub use driver::{ContactSetup, ContextSource, DriverConfig, Run, Stepper, StopRule, run};
pub use error::HarnessError;
pub use motion::Segment;
pub use protocol::{ProtocolReport, VERIFY_PLAN, parse_overrides, protocol_names, run_protocol};
pub use record::Record;
pub use verify::Check;
