//! The bonding step of docs/protocols.md §1.2 with its variants: from an "iso" state, soft-bond at
//! every contact (deformability E*, κ*, friction), bonds at gaps up to g, tensile strength and
//! cohesion optionally drawn per contact from a normal distribution truncated at zero, softening
//! factor ζ and cut γ per variant.

use crate::contact::ContactTemplate;
use crate::error::{Result, check_range};
use crate::genesis::bond_all;
use crate::solver::Solver;
use contact_api::{ContactModel, Method, PropertyValue};
use models::SoftBond;
use rand::RngExt;
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

/// One bonded variant (a row of the §1.2 table). `Default` is S0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BondVariant {
    /// Tag; the state is saved as `bonded-<tag>`.
    pub tag: String,
    /// Softening factor ζ (`sb_soft`), ≥ 0.
    #[serde(default)]
    pub soft: f64,
    /// Softening cut γ (`sb_cut`), in [0, 1].
    #[serde(default = "one")]
    pub cut: f64,
    /// Mean tensile strength σc (Pa), ≥ 0 (`sb_ten`).
    #[serde(default = "ten")]
    pub ten: f64,
    /// Standard deviation of σc over the contacts (Pa), ≥ 0; 0 = uniform.
    #[serde(default)]
    pub ten_std: f64,
    /// Mean cohesion c (Pa), ≥ 0 (`sb_coh`).
    #[serde(default = "coh")]
    pub coh: f64,
    /// Standard deviation of c (Pa), ≥ 0.
    #[serde(default)]
    pub coh_std: f64,
    /// Deformability E* (Pa), > 0.
    #[serde(default = "emod")]
    pub emod: f64,
    /// κ* = kn/ks, ≥ 0.
    #[serde(default = "kratio")]
    pub kratio: f64,
    /// Friction coefficient (`fric`), ≥ 0.
    #[serde(default = "fric")]
    pub fric: f64,
    /// Bond every contact with gap ≤ g (m).
    #[serde(default)]
    pub gap: f64,
}

fn one() -> f64 {
    1.0
}
fn ten() -> f64 {
    20e6
}
fn coh() -> f64 {
    100e6
}
fn emod() -> f64 {
    50e9
}
fn kratio() -> f64 {
    2.5
}
fn fric() -> f64 {
    0.5
}

impl Default for BondVariant {
    fn default() -> Self {
        BondVariant {
            tag: "S0".into(),
            soft: 0.0,
            cut: one(),
            ten: ten(),
            ten_std: 0.0,
            coh: coh(),
            coh_std: 0.0,
            emod: emod(),
            kratio: kratio(),
            fric: fric(),
            gap: 0.0,
        }
    }
}

impl BondVariant {
    /// Checks every range; the error names the key (`sb_soft`, `cut`, …).
    pub fn validate(&self) -> Result<()> {
        let big = f64::MAX;
        check_range("soft", self.soft, 0.0, big, "[0, inf)")?;
        check_range("cut", self.cut, 0.0, 1.0, "[0, 1]")?;
        check_range("ten", self.ten, 0.0, big, "[0, inf)")?;
        check_range("ten_std", self.ten_std, 0.0, big, "[0, inf)")?;
        check_range("coh", self.coh, 0.0, big, "[0, inf)")?;
        check_range("coh_std", self.coh_std, 0.0, big, "[0, inf)")?;
        check_range("emod", self.emod, f64::MIN_POSITIVE, big, "(0, inf)")?;
        check_range("kratio", self.kratio, 0.0, big, "[0, inf)")?;
        check_range("fric", self.fric, 0.0, big, "[0, inf)")?;
        check_range("gap", self.gap, f64::MIN, big, "finite")?;
        if self.tag.is_empty()
            || !self
                .tag
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
        {
            return Err(crate::error::invalid(
                "tag",
                format!("{:?}", self.tag),
                "non-empty, letters, digits, `-`, `_`, `.`",
            ));
        }
        Ok(())
    }

    /// The state name, `bonded-<tag>`.
    pub fn state_name(&self) -> String {
        format!("bonded-{}", self.tag)
    }

    /// The soft-bond template: properties set by name, deformability at creation.
    pub fn template(&self) -> Result<ContactTemplate<SoftBond>> {
        self.validate()?;
        let mut m = SoftBond::default();
        for (k, v) in [
            ("fric", self.fric),
            ("sb_ten", self.ten),
            ("sb_coh", self.coh),
            ("sb_soft", self.soft),
            ("sb_cut", self.cut),
        ] {
            m.set_property(k, &PropertyValue::Scalar(v))?;
        }
        Ok(ContactTemplate::new(m).with_method(Method::Deformability {
            emod: self.emod,
            kratio: self.kratio,
        }))
    }
}

/// A normal draw `N(mean, std)` truncated at zero (rejection; after 64 rejections, 0).
/// Box–Muller on the solver's stream, so draws depend only on the seed and the contact order.
pub fn truncated_normal(rng: &mut Pcg64, mean: f64, std: f64) -> f64 {
    if std <= 0.0 {
        return mean.max(0.0);
    }
    for _ in 0..64 {
        let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
        let u2: f64 = rng.random();
        let z = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
        let x = mean + std * z;
        if x >= 0.0 {
            return x;
        }
    }
    0.0
}

/// Bonds a copy of `iso` with `variant` (docs/protocols.md §1.2): model replaced at every contact
/// (forces, moments, velocities and spins zeroed), bonds at gap ≤ g, then, where a standard
/// deviation is set, σc and c drawn per contact in contact order from the solver's stream.
/// Returns the bonded solver and the number of bonds made.
pub fn bond_variant<M: ContactModel>(
    iso: Solver<M>,
    variant: &BondVariant,
) -> Result<(Solver<SoftBond>, usize)> {
    let (mut s, n) = bond_all(iso, variant.template()?, variant.gap)?;
    if variant.ten_std > 0.0 || variant.coh_std > 0.0 {
        let v = variant.clone();
        s.map_contacts(|m, _, _, rng| {
            if v.ten_std > 0.0 {
                let x = truncated_normal(rng, v.ten, v.ten_std);
                m.set_property("sb_ten", &PropertyValue::Scalar(x))?;
            }
            if v.coh_std > 0.0 {
                let x = truncated_normal(rng, v.coh, v.coh_std);
                m.set_property("sb_coh", &PropertyValue::Scalar(x))?;
            }
            Ok(())
        })?;
    }
    Ok((s, n))
}
