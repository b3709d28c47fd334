//! What a law reads and returns: declared once per parameter set, so a driver computes only that.
//!
//! A driver that steps many contacts (the assembly solver) asks each contact's model for its
//! [`Requirements`] when it builds or changes its contact set, takes their union, and runs a
//! kernel compiled for that combination: a packing of linear contacts without dashpots gets a
//! kernel that computes no relative rotations, projects no moments and gathers no masses.
//!
//! The declaration is a promise about [`crate::ContactModel::step`]: an input it does not
//! require may hold any value (a driver passes NaN there) without changing a bit of the state
//! or of the response, and a moment it does not declare is always zero. The harness'
//! conformance suite checks the promise by stepping every model twice, once with those inputs
//! poisoned.

/// The inputs a law reads and the outputs it produces, beyond the geometry and the
/// translational increment `du`, which every law reads.
///
/// Requirements depend on the parameter set only (never on the state), so one value covers a
/// contact for its whole life, bonded or not.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Requirements {
    /// Reads [`crate::StepInput::dtheta`], the relative rotation increment.
    pub rotation: bool,
    /// May return a non-zero [`crate::ContactResponse::moment`].
    pub moments: bool,
    /// Reads [`crate::StepInput::inertial_mass`] (dashpots).
    pub inertial_mass: bool,
    /// Reads its [`crate::ContactModel::Context`] (the spring network's block stresses).
    pub context: bool,
}

impl Requirements {
    /// Everything: what a model that declares nothing gets (the safe default).
    pub const ALL: Requirements = Requirements {
        rotation: true,
        moments: true,
        inertial_mass: true,
        context: true,
    };

    /// Nothing beyond the geometry and `du`: a momentless, undamped point contact.
    pub const NONE: Requirements = Requirements {
        rotation: false,
        moments: false,
        inertial_mass: false,
        context: false,
    };

    /// The union of two declarations (what a kernel stepping both must provide).
    #[inline]
    pub fn union(self, other: Requirements) -> Requirements {
        Requirements {
            rotation: self.rotation | other.rotation,
            moments: self.moments | other.moments,
            inertial_mass: self.inertial_mass | other.inertial_mass,
            context: self.context | other.context,
        }
    }

    /// True when a kernel that provides `self` also serves a law that needs `other`.
    #[inline]
    pub fn covers(self, other: Requirements) -> bool {
        self.union(other) == self
    }

    /// Whether the relative rotation must be computed: read by the law, or needed because the
    /// law returns moments (a law with moments that reads no rotation is allowed: its moment
    /// then comes from elsewhere, e.g. a friction limit on a force).
    #[inline]
    pub fn rotational(self) -> bool {
        self.rotation | self.moments
    }

    /// Names of the required items, for reports (`bondlab bench`).
    pub fn names(self) -> Vec<&'static str> {
        [
            (self.rotation, "rotation"),
            (self.moments, "moments"),
            (self.inertial_mass, "inertial_mass"),
            (self.context, "context"),
        ]
        .into_iter()
        .filter_map(|(on, n)| on.then_some(n))
        .collect()
    }
}

impl Default for Requirements {
    fn default() -> Self {
        Requirements::ALL
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn union_and_cover() {
        let a = Requirements {
            moments: true,
            ..Requirements::NONE
        };
        let b = Requirements {
            inertial_mass: true,
            ..Requirements::NONE
        };
        let u = a.union(b);
        assert!(u.moments && u.inertial_mass && !u.rotation && !u.context);
        assert!(u.covers(a) && u.covers(b) && !a.covers(b));
        assert!(Requirements::ALL.covers(u));
        assert!(!Requirements::NONE.covers(a));
        assert!(Requirements::NONE.covers(Requirements::NONE));
        assert_eq!(u.names(), ["moments", "inertial_mass"]);
        assert!(a.rotational() && !b.rotational());
    }
}
