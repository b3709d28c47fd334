//! Test-case generation and a minimal single-contact driver used by the checks.

use super::Subject;
use contact_api::{
    ContactEnds, ContactFrame, ContactGeometry, ContactModel, ContactResponse, GapInterval, Method,
    StepInput,
};
use nalgebra::Vector3;
use proptest::prelude::*;
use serde::{Deserialize, Serialize};

pub(crate) type V3 = Vector3<f64>;

/// The kinds of contact geometry a subject supports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum GeometryKind {
    /// Two balls (radii drawn independently in `[1e-4, 1]` m, extreme: `[1e-6, 1e3]` m).
    BallBall,
    /// A ball against a facet (end 2).
    BallFacet,
    /// Two faces of a known area and lattice length.
    Faces,
}

impl GeometryKind {
    /// Builds the ends from two uniforms in `[0, 1)`, spanning `decades` decades below `top` (m).
    pub(crate) fn ends(self, a: f64, b: f64, top: f64, decades: f64) -> ContactEnds {
        let len = |u: f64| top * 10f64.powf(-decades * u);
        match self {
            GeometryKind::BallBall => ContactEnds::BallBall {
                r1: len(a),
                r2: len(b),
            },
            GeometryKind::BallFacet => ContactEnds::BallFacet { r: len(a) },
            GeometryKind::Faces => {
                let r = len(a);
                ContactEnds::Faces {
                    area: std::f64::consts::PI * r * r,
                    length: len(b),
                }
            }
        }
    }
}

/// One drawn test case: parameters, geometry, a loading history in unit numbers, and a few
/// property-specific uniforms.
#[derive(Debug, Clone)]
pub(crate) struct Case<M> {
    pub model: M,
    pub ends: ContactEnds,
    /// Displacement scale (m); rotations are scaled by `scale / min_radius`.
    pub scale: f64,
    /// Bond the contact at the touch gap before the history.
    pub bonded: bool,
    /// Each step: 3 translation, 3 rotation and 3 spare numbers in `[-1, 1]`.
    pub steps: Vec<[f64; 9]>,
    /// Property-specific uniforms in `[0, 1)`.
    pub aux: [f64; 4],
}

impl<M> Case<M> {
    /// Translation and rotation of step `i`, with the normal component biased by `bias`.
    pub fn motion(&self, i: usize, bias: f64) -> (V3, V3) {
        let s = &self.steps[i];
        let rs = self.scale / self.ends.min_radius();
        (
            V3::new(
                self.scale * (s[0] + bias),
                self.scale * s[1],
                self.scale * s[2],
            ),
            V3::new(rs * s[3], rs * s[4], rs * s[5]),
        )
    }
}

/// Strategy for [`Case`]: parameters from `params`, geometry among `kinds`, histories of
/// `1..=max_steps` steps; `bond` enables the bonded variant (half the cases).
pub(crate) fn cases<M: ContactModel>(
    params: &BoxedStrategy<M>,
    kinds: Vec<GeometryKind>,
    max_steps: usize,
    bond: bool,
) -> impl Strategy<Value = Case<M>> {
    let n = kinds.len();
    (
        params.clone(),
        0..n,
        prop::array::uniform2(0.0..1.0f64),
        -9.0..-3.0f64,
        any::<bool>(),
        prop::collection::vec(prop::array::uniform9(-1.0..1.0f64), 1..=max_steps.max(1)),
        prop::array::uniform4(0.0..1.0f64),
    )
        .prop_map(move |(model, k, g, e, b, steps, aux)| {
            let ends = kinds[k].ends(g[0], g[1], 1.0, 4.0);
            Case {
                model,
                scale: ends.min_radius() * 10f64.powf(e),
                ends,
                bonded: bond && b,
                steps,
                aux,
            }
        })
}

/// A minimal driver for one contact: keeps the gap, the frame, and the last response.
pub(crate) struct Run<'s, M: ContactModel> {
    pub subject: &'s Subject<M>,
    pub model: M,
    pub state: M::State,
    pub geometry: ContactGeometry,
    pub frame: ContactFrame,
    pub dt: f64,
    pub mass: f64,
    pub elastic_only: bool,
    pub last: ContactResponse,
    /// The translation actually passed in the last step (after the gap rounding of [`Run::input`]).
    pub last_du: V3,
}

impl<'s, M: ContactModel> Run<'s, M> {
    /// A fresh contact at the subject's touch gap.
    pub fn at_touch(subject: &'s Subject<M>, model: M, ends: ContactEnds) -> Self {
        let gap = (subject.touch_gap)(&model);
        Run {
            subject,
            model,
            state: M::State::default(),
            geometry: ContactGeometry { gap, ends },
            frame: ContactFrame::from_normal_and_t1(V3::x(), V3::y()),
            dt: 1e-3,
            mass: 1.0,
            elastic_only: false,
            last: ContactResponse::default(),
            last_du: V3::zeros(),
        }
    }

    /// The touch gap of this run's model.
    pub fn touch(&self) -> f64 {
        (self.subject.touch_gap)(&self.model)
    }

    /// Bonds the contact at its current gap; checks that it reports bonded afterwards.
    pub fn bond(&mut self) -> Result<(), String> {
        let method = Method::Bond {
            gap: GapInterval::up_to(self.geometry.gap.max(self.touch())),
        };
        self.model
            .apply_method(&mut self.state, &self.geometry, &method)
            .map_err(|e| format!("subject declares can_bond but Method::Bond failed: {e}"))?;
        if !self.model.bond_status(&self.state).is_bonded() {
            return Err(format!(
                "Method::Bond at gap {} returned Ok but bond_status is {:?}",
                self.geometry.gap,
                self.model.bond_status(&self.state)
            ));
        }
        Ok(())
    }

    /// The input of one step (the gap is advanced by `du.x`).
    ///
    /// `du.x` is first rounded to the increment the stored gap can represent exactly
    /// (`(gap + du.x) − gap`, exact by Sterbenz/Fast2Sum), so that `gap_new − gap_old == du.x` holds
    /// without rounding and a model may use either without the two disagreeing.
    pub fn input(&mut self, mut du: V3, dtheta: V3) -> StepInput {
        let new_gap = self.geometry.gap + du.x;
        du.x = new_gap - self.geometry.gap;
        self.geometry.gap = new_gap;
        let mut input = StepInput::new(self.geometry, du, dtheta, self.dt);
        input.inertial_mass = self.mass;
        input.elastic_only = self.elastic_only;
        input
    }

    /// One step with contact-frame increments.
    pub fn step(&mut self, du: V3, dtheta: V3) -> ContactResponse {
        let input = self.input(du, dtheta);
        self.last_du = input.du;
        let ctx = (self.subject.context)(&self.frame, &input);
        self.last = self.model.step(&mut self.state, &input, &ctx);
        self.last
    }
}

/// `|a - b|` over a vector, as a scalar.
pub(crate) fn dist(a: &V3, b: &V3) -> f64 {
    (a - b).norm()
}

/// Rotation of the shear/bending components `(y, z)` by `alpha` about `x`.
pub(crate) fn rot_yz(v: &V3, alpha: f64) -> V3 {
    let (s, c) = alpha.sin_cos();
    V3::new(v.x, c * v.y - s * v.z, s * v.y + c * v.z)
}

/// Short text for a response in a counterexample.
pub(crate) fn show(r: &ContactResponse) -> String {
    format!(
        "force [{:e}, {:e}, {:e}] moment [{:e}, {:e}, {:e}] active {}",
        r.force.x, r.force.y, r.force.z, r.moment.x, r.moment.y, r.moment.z, r.active
    )
}
