//! The open model registry: a list of model *types*, known when the program is compiled, and
//! the dispatch from a model name (a scene key, a `--model` flag) to one of them.
//!
//! Drivers are generic over [`ContactModel`], so a name read at run time must become a type
//! once, at the edge, and everything after that runs monomorphised. A [`ModelSet`] is a
//! type-level list of models ([`With`] cells ending in [`NoModels`]); [`ModelSet::visit`]
//! compares the name with each entry's [`ContactModel::NAME`] and calls the generic method of
//! a [`ModelVisitor`] with the matching type. No trait object and no function pointer stands
//! between the visitor and the model: the whole visited operation (a protocol run, a genesis,
//! a benchmark) is compiled once per registered model.
//!
//! Built-in models are [`Builtins`]; a user adds one with [`ModelSet::with`], which fails with
//! [`RegistryError::NameTaken`] when the name is already registered.
//!
//! ```
//! use contact_api::ContactModel;
//! use models::registry::{Builtins, ModelSet, ModelVisitor};
//!
//! /// An operation generic over the model: how many properties it has.
//! struct CountProperties;
//! impl ModelVisitor for CountProperties {
//!     type Output = usize;
//!     fn visit<M: ContactModel>(self) -> usize {
//!         M::properties().len()
//!     }
//! }
//!
//! let models = Builtins::default();
//! assert!(models.visit("linear", CountProperties).unwrap() > 5);
//! assert!(models.visit("nope", CountProperties).is_err());
//! // A name can be registered once only.
//! assert!(models.clone().with::<models::Linear>().is_err());
//! ```

use contact_api::{ContactModel, PropertySpec};
use std::fmt;
use std::marker::PhantomData;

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

/// An operation run with the model type a name maps to ([`ModelSet::visit`]).
pub trait ModelVisitor {
    /// What the operation returns.
    type Output;
    /// Runs the operation with model type `M`.
    fn visit<M: ContactModel>(self) -> Self::Output;
}

/// An operation run once per registered model, in listing order ([`ModelSet::for_each`]).
pub trait EachModel {
    /// Called with each model type in turn.
    fn each<M: ContactModel>(&mut self);
}

/// Error for a model name that is not registered.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown model `{name}` (known: {known})")]
pub struct UnknownModel {
    /// The name asked for.
    pub name: String,
    /// The registered names, comma separated.
    pub known: String,
}

/// Error when registering a model.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RegistryError {
    /// Another registered model already uses the name.
    #[error(
        "model name `{name}` is taken (registered: {registered}); give the new model another `ContactModel::NAME`"
    )]
    NameTaken {
        /// The name.
        name: &'static str,
        /// Every name registered before, comma separated.
        registered: String,
    },
    /// The name cannot be used in scenes and on the command line.
    #[error(
        "model name `{name}` is not usable (allowed: 1 to 64 characters, lowercase ASCII letters, digits, `-` and `_`, starting with a letter)"
    )]
    BadName {
        /// The name.
        name: &'static str,
    },
}

/// Whether `name` can name a model: `[a-z][a-z0-9_-]{0,63}`.
pub fn valid_model_name(name: &str) -> bool {
    let mut chars = name.chars();
    name.len() <= 64
        && chars.next().is_some_and(|c| c.is_ascii_lowercase())
        && chars.all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-' || c == '_')
}

/// A list of model types with distinct names, built once; see the module docs.
///
/// Implemented by [`NoModels`] and [`With`] only: build a set from [`Builtins`] (or
/// `NoModels`) with [`ModelSet::with`], which checks the name.
pub trait ModelSet: Clone + Send + Sync + 'static {
    /// Appends the names, in listing order (earlier registrations first).
    fn push_names(&self, out: &mut Vec<&'static str>);

    /// Calls `v.visit::<M>()` with the model named `name`, or gives `v` back when no model has
    /// that name (the building block of [`ModelSet::visit`]).
    fn try_visit<V: ModelVisitor>(&self, name: &str, v: V) -> Result<V::Output, V>;

    /// Calls `v.each::<M>()` for every model, in listing order.
    fn for_each<V: EachModel>(&self, v: &mut V);

    /// The names, in listing order.
    fn names(&self) -> Vec<&'static str> {
        let mut out = Vec::new();
        self.push_names(&mut out);
        out
    }

    /// Whether a model of that name is registered.
    fn contains(&self, name: &str) -> bool {
        self.names().contains(&name)
    }

    /// Runs `v` with the model named `name`.
    fn visit<V: ModelVisitor>(&self, name: &str, v: V) -> Result<V::Output, UnknownModel> {
        self.try_visit(name, v).map_err(|_| self.unknown(name))
    }

    /// The [`UnknownModel`] error for `name`, listing the registered names.
    fn unknown(&self, name: &str) -> UnknownModel {
        UnknownModel {
            name: name.to_string(),
            known: self.names().join(", "),
        }
    }

    /// Every model's [`ModelInfo`], in listing order.
    fn catalog(&self) -> Vec<ModelInfo> {
        struct Collect(Vec<ModelInfo>);
        impl EachModel for Collect {
            fn each<M: ContactModel>(&mut self) {
                self.0.push(info::<M>());
            }
        }
        let mut c = Collect(Vec::new());
        self.for_each(&mut c);
        c.0
    }

    /// The same set with model `M` added at the end of the listing.
    ///
    /// Fails when `M::NAME` is already registered or is not a usable name
    /// ([`valid_model_name`]).
    fn with<M: ContactModel>(self) -> Result<With<M, Self>, RegistryError> {
        let (set, check) = self.add::<M>();
        check.map(|()| set)
    }

    /// [`ModelSet::with`] that always returns the larger set, with the check beside it: for
    /// builders that keep the first error to report it later (a set whose check failed must
    /// not be used: a second model of a taken name is unreachable by name).
    fn add<M: ContactModel>(self) -> (With<M, Self>, Result<(), RegistryError>) {
        let check = if !valid_model_name(M::NAME) {
            Err(RegistryError::BadName { name: M::NAME })
        } else {
            let names = self.names();
            if names.contains(&M::NAME) {
                Err(RegistryError::NameTaken {
                    name: M::NAME,
                    registered: names.join(", "),
                })
            } else {
                Ok(())
            }
        };
        let set = With {
            model: PhantomData,
            rest: self,
        };
        (set, check)
    }
}

/// The empty model set.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct NoModels;

impl ModelSet for NoModels {
    fn push_names(&self, _: &mut Vec<&'static str>) {}

    fn try_visit<V: ModelVisitor>(&self, _: &str, v: V) -> Result<V::Output, V> {
        Err(v)
    }

    fn for_each<V: EachModel>(&self, _: &mut V) {}
}

/// A model set: the models of `Rest`, then `M`. Built by [`ModelSet::with`], which checks that
/// the names stay distinct.
pub struct With<M, Rest> {
    // `fn() -> M`: the set holds no `M` value, so it is Send, Sync and Copy whatever `M` is.
    model: PhantomData<fn() -> M>,
    rest: Rest,
}

impl<M, Rest: Clone> Clone for With<M, Rest> {
    fn clone(&self) -> Self {
        With {
            model: PhantomData,
            rest: self.rest.clone(),
        }
    }
}

impl<M: ContactModel, Rest: ModelSet> fmt::Debug for With<M, Rest> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_list().entries(self.names()).finish()
    }
}

impl<M: ContactModel, Rest: ModelSet> ModelSet for With<M, Rest> {
    fn push_names(&self, out: &mut Vec<&'static str>) {
        self.rest.push_names(out);
        out.push(M::NAME);
    }

    fn try_visit<V: ModelVisitor>(&self, name: &str, v: V) -> Result<V::Output, V> {
        if name == M::NAME {
            Ok(v.visit::<M>())
        } else {
            self.rest.try_visit(name, v)
        }
    }

    fn for_each<V: EachModel>(&self, v: &mut V) {
        self.rest.for_each(v);
        v.each::<M>();
    }
}

/// The built-in models, listed linear, softbond, springnetwork.
pub type Builtins =
    With<crate::SpringNetwork, With<crate::SoftBond, With<crate::Linear, NoModels>>>;

impl Default for Builtins {
    fn default() -> Self {
        With {
            model: PhantomData,
            rest: With {
                model: PhantomData,
                rest: With {
                    model: PhantomData,
                    rest: NoModels,
                },
            },
        }
    }
}

/// The built-in model set.
pub fn builtin() -> Builtins {
    Builtins::default()
}

/// Every built-in model's [`ModelInfo`].
pub fn catalog() -> Vec<ModelInfo> {
    builtin().catalog()
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Name;
    impl ModelVisitor for Name {
        type Output = &'static str;
        fn visit<M: ContactModel>(self) -> &'static str {
            M::NAME
        }
    }

    #[test]
    fn builtins_list_in_order_and_dispatch_by_name() {
        let b = builtin();
        assert_eq!(b.names(), ["linear", "softbond", "springnetwork"]);
        for n in b.names() {
            assert_eq!(b.visit(n, Name).unwrap(), n);
        }
        let e = b.visit("hertz", Name).unwrap_err();
        assert_eq!(e.name, "hertz");
        assert_eq!(e.known, "linear, softbond, springnetwork");
        assert_eq!(
            e.to_string(),
            "unknown model `hertz` (known: linear, softbond, springnetwork)"
        );
    }

    #[test]
    fn a_taken_name_is_an_error() {
        let e = builtin().with::<crate::SoftBond>().unwrap_err();
        assert_eq!(
            e,
            RegistryError::NameTaken {
                name: "softbond",
                registered: "linear, softbond, springnetwork".into()
            }
        );
        // The empty set takes any one model, then not the same again.
        let one = NoModels.with::<crate::Linear>().unwrap();
        assert_eq!(one.names(), ["linear"]);
        assert!(one.with::<crate::Linear>().is_err());
    }

    #[test]
    fn model_names_are_checked() {
        for ok in ["linear", "hertz-mindlin", "a", "m2_x"] {
            assert!(valid_model_name(ok), "{ok}");
        }
        for bad in ["", "Hertz", "2d", "a b", "-x", "é", &"x".repeat(65)] {
            assert!(!valid_model_name(bad), "{bad}");
        }
    }
}
