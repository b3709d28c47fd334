//! The list of built-in models, and a macro that turns a model name into a type.
//!
//! Drivers are generic over [`contact_api::ContactModel`], so a command-line name must be mapped
//! to a type once, at the edge. [`with_model!`](crate::with_model) does it: adding a model to
//! bondlab is one line in [`MODEL_NAMES`] and one arm in the macro.

use contact_api::{ContactModel, PropertySpec};

/// Names of the built-in models, in the order `bondlab models` lists them.
pub const MODEL_NAMES: &[&str] = &[
    crate::Linear::NAME,
    crate::SoftBond::NAME,
    crate::SpringNetwork::NAME,
];

/// Name, description and property table of one model.
#[derive(Debug, Clone, Copy)]
pub struct ModelInfo {
    /// Model name.
    pub name: &'static str,
    /// One-paragraph description.
    pub description: &'static str,
    /// Property table.
    pub properties: &'static [PropertySpec],
}

/// The [`ModelInfo`] of a model type.
pub fn info<M: ContactModel>() -> ModelInfo {
    ModelInfo {
        name: M::NAME,
        description: M::description(),
        properties: M::properties(),
    }
}

/// Every built-in model's [`ModelInfo`].
pub fn catalog() -> Vec<ModelInfo> {
    MODEL_NAMES
        .iter()
        .map(|n| {
            crate::with_model!(n, M => info::<M>()).expect("every listed name maps to a model")
        })
        .collect()
}

/// Error for a model name that is not built in.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown model `{0}` (known: {known})", known = MODEL_NAMES.join(", "))]
pub struct UnknownModel(pub String);

/// Runs an expression with a type alias bound to the model named at run time.
///
/// Evaluates to `Result<T, UnknownModel>`.
///
/// ```
/// use contact_api::ContactModel;
/// let n = models::with_model!("linear", M => M::properties().len()).unwrap();
/// assert!(n > 5);
/// assert!(models::with_model!("nope", M => M::NAME).is_err());
/// ```
#[macro_export]
macro_rules! with_model {
    ($name:expr, $m:ident => $body:expr) => {{
        let name: &str = $name;
        match name {
            "linear" => {
                #[allow(dead_code)]
                type $m = $crate::Linear;
                Ok($body)
            }
            "softbond" => {
                #[allow(dead_code)]
                type $m = $crate::SoftBond;
                Ok($body)
            }
            "springnetwork" => {
                #[allow(dead_code)]
                type $m = $crate::SpringNetwork;
                Ok($body)
            }
            other => Err($crate::registry::UnknownModel(other.to_string())),
        }
    }};
}
