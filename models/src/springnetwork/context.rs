//! The per-step input of the Poisson correction: the mean stress of the two blocks.

use contact_api::ContactFrame;
use nalgebra::{Matrix3, Vector3};

/// Mean stress `σ̄ = ½(σ₁ + σ₂)` of the two ends of a contact, **in contact-frame components**
/// `(n, t1, t2)` (Pa, tension positive, symmetric).
///
/// The driver (assembly solver or single-contact harness) fills it each step with the block
/// stresses of the previous step (`σ = (1/V)·Σ (x_c − x_b) ⊗ F_c` over the block's contacts and
/// applied facet loads, symmetrised; docs/models/springnetwork.md §4), rotated into the contact frame with
/// [`PoissonInput::from_global`]. The default is zero stress, i.e. no correction. The contact
/// frame is used (not the global one) because the law sees only frame components, and only four
/// of the six components matter: `σ̄_{t1t1}`, `σ̄_{t2t2}` (normal part) and `σ̄_{n t1}`, `σ̄_{n t2}`
/// (shear part).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PoissonInput {
    /// `σ̄` in contact-frame components: row/column 0 = `n`, 1 = `t1`, 2 = `t2` (Pa).
    pub stress: Matrix3<f64>,
}

impl PoissonInput {
    /// From a mean stress already in contact-frame components (Pa); symmetrised.
    pub fn local(stress: Matrix3<f64>) -> Self {
        PoissonInput {
            stress: (stress + stress.transpose()) * 0.5,
        }
    }

    /// From the two blocks' stresses in global components (Pa): `σ̄ = ½(σ₁ + σ₂)`, symmetrised
    /// and rotated into the frame, `σ̄_local = R·σ̄·Rᵀ` with `R` the rows `n`, `t1`, `t2`.
    pub fn from_global(
        frame: &ContactFrame,
        stress1: &Matrix3<f64>,
        stress2: &Matrix3<f64>,
    ) -> Self {
        let mean = (stress1 + stress2) * 0.5;
        let sym = (mean + mean.transpose()) * 0.5;
        let r = frame.matrix();
        PoissonInput {
            stress: r * sym * r.transpose(),
        }
    }

    /// The fictitious force `ν·((tr σ̄)·I − σ̄)·n·A` on end 1 (N), contact frame, tension
    /// positive: normal part `ν·A·(σ̄_{t1t1} + σ̄_{t2t2})`, shear part `−ν·A·(σ̄_{n t1}, σ̄_{n t2})`
    /// when `with_shear` (`sn_non_diag = 1`), zero shear otherwise.
    #[inline]
    pub fn force(&self, poisson: f64, area: f64, with_shear: bool) -> Vector3<f64> {
        let s = &self.stress;
        let c = poisson * area;
        let normal = c * (s[(1, 1)] + s[(2, 2)]);
        if with_shear {
            Vector3::new(normal, -c * s[(0, 1)], -c * s[(0, 2)])
        } else {
            Vector3::new(normal, 0.0, 0.0)
        }
    }
}
