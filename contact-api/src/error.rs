//! Errors raised by the contract: bad property names, values out of range, unsupported methods.

use thiserror::Error;

/// Every error a contact model may raise when it is configured.
///
/// The per-step law never fails: it is only called on parameters that passed
/// [`crate::ContactModel::validate`]. Errors carry the model, the property and the allowed range so
/// a CLI or scene loader can print one clear line.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ContactError {
    /// A property name the model does not know.
    #[error("model `{model}` has no property `{name}` (known: {known})")]
    UnknownProperty {
        /// Model name, e.g. `linear`.
        model: &'static str,
        /// The name that was asked for.
        name: String,
        /// Comma-separated list of the model's property names.
        known: String,
    },
    /// A property that can be read but not written (a reported quantity).
    #[error("property `{name}` of model `{model}` is read-only")]
    ReadOnly {
        /// Model name.
        model: &'static str,
        /// Property name.
        name: String,
    },
    /// A value outside the allowed range, NaN, or of the wrong kind.
    #[error("invalid value {value} for `{name}` of model `{model}`: allowed {allowed}")]
    InvalidValue {
        /// Model name.
        model: &'static str,
        /// Property (or method argument) name.
        name: String,
        /// The offending value, as text.
        value: String,
        /// The allowed range or kind, as text.
        allowed: String,
    },
    /// A method the model does not implement (e.g. `compute-stiffness` on `linear`).
    #[error("model `{model}` does not support method `{method}`")]
    UnsupportedMethod {
        /// Model name.
        model: &'static str,
        /// Method name.
        method: &'static str,
    },
    /// A method that needs geometry the contact does not have (e.g. radii for deformability).
    #[error("method `{method}` of model `{model}` cannot be applied: {reason}")]
    MethodNotApplicable {
        /// Model name.
        model: &'static str,
        /// Method name.
        method: &'static str,
        /// Why not.
        reason: String,
    },
}

impl ContactError {
    /// Shorthand for [`ContactError::InvalidValue`].
    pub fn invalid(
        model: &'static str,
        name: &str,
        value: impl std::fmt::Display,
        allowed: &str,
    ) -> Self {
        ContactError::InvalidValue {
            model,
            name: name.to_string(),
            value: value.to_string(),
            allowed: allowed.to_string(),
        }
    }
}
