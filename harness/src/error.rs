//! The one error type of the harness: every failure names the value and what was allowed.

use contact_api::ContactError;
use std::path::PathBuf;
use thiserror::Error;

/// Everything that can go wrong while setting up, running or reporting a harness run.
///
/// No harness function panics on bad input; each returns one of these, worded so a CLI can
/// print it as one line.
#[derive(Debug, Error)]
pub enum HarnessError {
    /// The model rejected a property, a method, or its parameter set, for one contact.
    #[error("{contact}: {source}")]
    Model {
        /// Where it happened: ``contact `c1` ``, ``protocol `pull` defaults``, ``--set kn=-1``.
        contact: String,
        /// The model's own error (property, value, allowed range).
        #[source]
        source: ContactError,
    },
    /// A driver or protocol setting outside its allowed range.
    #[error("invalid {name} = {value}: allowed {allowed}")]
    InvalidSetting {
        /// Setting name, e.g. `dt` or `segment 2 steps`.
        name: String,
        /// The offending value, as text.
        value: String,
        /// The allowed range, as text.
        allowed: String,
    },
    /// A constant-normal-stress segment on a model that reports no contact area.
    #[error(
        "contact `{contact}`: segment {segment} holds a normal stress, but model `{model}` reports no \
         contact area (set `user_area`, or prescribe a normal velocity instead)"
    )]
    NoArea {
        /// Contact label.
        contact: String,
        /// Model name.
        model: &'static str,
        /// Index of the segment (0-based).
        segment: usize,
    },
    /// A constant-normal-stress segment while the model reports no positive normal stiffness.
    #[error(
        "contact `{contact}`: normal-stress feedback needs a positive effective normal stiffness, \
         got {stiffness} N/m at step {step}"
    )]
    NoStiffness {
        /// Contact label.
        contact: String,
        /// The stiffness the model reported (N/m).
        stiffness: f64,
        /// Step at which it happened.
        step: u64,
    },
    /// A column name that the records do not have.
    #[error("unknown column `{name}` (known: {known})")]
    UnknownColumn {
        /// The name asked for.
        name: String,
        /// Comma-separated known names.
        known: String,
    },
    /// A protocol name that is not registered.
    #[error("unknown protocol `{name}` (known: {known})")]
    UnknownProtocol {
        /// The name asked for.
        name: String,
        /// Comma-separated known names.
        known: String,
    },
    /// A protocol that exists but cannot run on this model.
    #[error("protocol `{protocol}` cannot run on model `{model}`: {reason}")]
    ProtocolNotApplicable {
        /// Protocol name.
        protocol: String,
        /// Model name.
        model: &'static str,
        /// Why not.
        reason: String,
    },
    /// The output directory cannot be created or written.
    #[error("output directory `{}` is not usable: {reason}", path.display())]
    OutputDir {
        /// The directory.
        path: PathBuf,
        /// The operating system's reason.
        reason: String,
    },
    /// Writing one output file failed.
    #[error("cannot write `{}`: {reason}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// What failed.
        reason: String,
    },
    /// A run with nothing to report (no contact, or no record).
    #[error("nothing to report: {0}")]
    Empty(String),
    /// A protocol file that cannot be read or does not parse (the message names the line and
    /// the key).
    #[error("{}: {message}", path.display())]
    ProtocolFile {
        /// The file.
        path: PathBuf,
        /// What is wrong, with the line and key where the parser knows them.
        message: String,
    },
}

impl HarnessError {
    /// Shorthand for [`HarnessError::InvalidSetting`].
    pub fn invalid(name: impl Into<String>, value: impl std::fmt::Display, allowed: &str) -> Self {
        HarnessError::InvalidSetting {
            name: name.into(),
            value: value.to_string(),
            allowed: allowed.to_string(),
        }
    }

    /// Wraps a model error with the contact it happened on.
    pub fn model(contact: &str, source: ContactError) -> Self {
        HarnessError::Model {
            contact: contact.to_string(),
            source,
        }
    }
}
