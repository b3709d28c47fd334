//! The law of motion and the stable timestep.
//!
//! ## Law of motion (leapfrog, equivalent to velocity Verlet)
//! Velocities are stored at half steps. Each cycle, for every free component `k` of a ball with
//! unbalanced force `F` (contact + applied + gravity, from the last force computation):
//! `F_k ← F_k − α·|F_k|·sign(v_k)` (local non-viscous damping, α ∈ [0, 1), `sign(0) = 0`,
//! `v_k` the velocity entering this update), then `v_k ← v_k + F_k/m·Δt`, and `x ← x + v·Δt`.
//! Spins follow the same rule with the moment and the moment of inertia (no gyroscopic term:
//! spheres). Fixed velocity components keep their value, or take the domain's affine field
//! `ε̇_k·(x_k − c_k)` while a strain rate is set; fixed spin components keep their value.
//!
//! ## Automatic timestep
//! For each ball, over its contacts active at the last step, with the models' effective
//! stiffnesses `(kn, ks, k_twist, k_bend)`, unit normal `n` and lever arm `a = r + g/2`:
//! `K_t,i = Σ kn·n_i² + ks·(1 − n_i²)`,
//! `K_r,i = Σ k_twist·n_i² + (k_bend + ks·a²)·(1 − n_i²)`;
//! `Δt_b = min_i (√(m/K_t,i), √(I/K_r,i))`, and `Δt = safety · min_b Δt_b`.
//! Ball–facet contacts add to the sums of their ball in the same way (lever arm `R + g/2`);
//! the wall, being kinematic, needs no step.

use crate::body::{Balls, Fixity};
use crate::contact::wall::WallContactSet;
use crate::contact::{ContactSet, MIN_BALLS_PER_TASK, isa};
use crate::domain::Domain;
use contact_api::{ContactModel, EffectiveStiffness};
use nalgebra::Vector3;
use rayon::prelude::*;

/// `sign(v)` with `sign(0) = 0` (and `sign(NaN) = 0`), as selects.
#[inline(always)]
fn sign(v: f64) -> f64 {
    let p = if v > 0.0 { 1.0 } else { 0.0 };
    let m = if v < 0.0 { 1.0 } else { 0.0 };
    p - m
}

/// Affine-field constants of the domain *before* its update in a cycle (fixed velocity
/// components follow `ε̇·(x − centre)` of that domain).
#[derive(Debug, Clone, Copy)]
pub(crate) struct AffineField {
    affine: bool,
    rate: Vector3<f64>,
    centre: Vector3<f64>,
}

impl AffineField {
    pub(crate) fn of(domain: &Domain) -> Self {
        AffineField {
            affine: domain.has_strain_rate(),
            rate: domain.strain_rate(),
            centre: domain.centre(),
        }
    }
}

/// One leapfrog update of every ball (see the module docs; the affine field of the domain
/// before its update), adding `v·Δt` to `disp`; then, with the updated domain `after`, the
/// periodic wrap and stop faces of [`apply_boundaries`]; returns the largest squared
/// displacement since the last rebuild (`+inf` when some entry is not finite). One parallel
/// pass: every ball is independent, so the results are those of three separate passes.
pub(crate) fn integrate_wrap(
    balls: &mut Balls,
    field: AffineField,
    after: &Domain,
    dt: f64,
    damping: f64,
    disp: &mut [Vector3<f64>],
) -> f64 {
    let (pos, vel, spin, force, moment, mass, inertia, fixity) = balls.integration_view();
    let k = Integrator::new(
        [force, moment],
        [mass, inertia],
        fixity,
        field,
        after,
        dt,
        damping,
    );
    let avx2 = isa::has_avx2();
    (
        pos.par_chunks_mut(MIN_BALLS_PER_TASK),
        vel.par_chunks_mut(MIN_BALLS_PER_TASK),
        spin.par_chunks_mut(MIN_BALLS_PER_TASK),
        disp.par_chunks_mut(MIN_BALLS_PER_TASK),
    )
        .into_par_iter()
        .enumerate()
        .map(|(chunk, (x, v, w, dx))| {
            let base = chunk * MIN_BALLS_PER_TASK;
            let mut e = [0.0; 2];
            if avx2 {
                // SAFETY: the CPU has AVX2 (checked at run time just above).
                #[cfg(target_arch = "x86_64")]
                return unsafe { k.chunk_avx2::<false>(base, x, v, w, dx, &mut e) };
            }
            k.chunk::<false>(base, x, v, w, dx, &mut e)
        })
        .reduce(|| 0.0, f64::max)
}

/// [`integrate_wrap`] that also returns the energy the law of motion took out in this cycle
/// (J, ≥ 0 but for round-off): `[local damping, stop faces]`. The damping term is the work of
/// the damping force over the step, `−f_d·½(v_old + v_new)·Δt` per free component (the
/// velocity average is what the leapfrog's kinetic energy change uses, so the balance closes
/// term by term); the stop-face term is the kinetic energy of the components a stop face
/// zeroes. Summed per chunk in a fixed order, so the totals do not depend on the threads.
/// The motion is bit for bit that of [`integrate_wrap`] (only `energies = true` runs this).
pub(crate) fn integrate_wrap_energy(
    balls: &mut Balls,
    field: AffineField,
    after: &Domain,
    dt: f64,
    damping: f64,
    disp: &mut [Vector3<f64>],
) -> (f64, [f64; 2]) {
    let (pos, vel, spin, force, moment, mass, inertia, fixity) = balls.integration_view();
    let k = Integrator::new(
        [force, moment],
        [mass, inertia],
        fixity,
        field,
        after,
        dt,
        damping,
    );
    let chunks: Vec<(f64, [f64; 2])> = (
        pos.par_chunks_mut(MIN_BALLS_PER_TASK),
        vel.par_chunks_mut(MIN_BALLS_PER_TASK),
        spin.par_chunks_mut(MIN_BALLS_PER_TASK),
        disp.par_chunks_mut(MIN_BALLS_PER_TASK),
    )
        .into_par_iter()
        .enumerate()
        .map(|(chunk, (x, v, w, dx))| {
            let mut e = [0.0; 2];
            let d = k.chunk::<true>(chunk * MIN_BALLS_PER_TASK, x, v, w, dx, &mut e);
            (d, e)
        })
        .collect();
    let mut max_d2 = 0.0f64;
    let mut lost = [0.0; 2];
    for (d, e) in chunks {
        max_d2 = max_d2.max(d);
        lost[0] += e[0];
        lost[1] += e[1];
    }
    (max_d2, lost)
}

/// What the law of motion reads, shared by the parallel chunks.
struct Integrator<'a> {
    force: &'a [Vector3<f64>],
    moment: &'a [Vector3<f64>],
    mass: &'a [f64],
    inertia: &'a [f64],
    fixity: &'a [Fixity],
    field: AffineField,
    after: &'a Domain,
    dt: f64,
    damping: f64,
    any_stop: bool,
}

impl<'a> Integrator<'a> {
    /// The law of motion over these per-ball loads `[force, moment]`, `[mass, inertia]` and
    /// fixities, with the domain `after` its update (for the wrap and stop faces).
    fn new(
        [force, moment]: [&'a [Vector3<f64>]; 2],
        [mass, inertia]: [&'a [f64]; 2],
        fixity: &'a [Fixity],
        field: AffineField,
        after: &'a Domain,
        dt: f64,
        damping: f64,
    ) -> Self {
        Integrator {
            force,
            moment,
            mass,
            inertia,
            fixity,
            field,
            after,
            dt,
            damping,
            any_stop: (0..3).any(|k| !after.is_periodic(k)),
        }
    }

    /// [`Integrator::chunk`] compiled for AVX2 (same operations, so the same bits).
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn chunk_avx2<const E: bool>(
        &self,
        base: usize,
        x: &mut [Vector3<f64>],
        v: &mut [Vector3<f64>],
        w: &mut [Vector3<f64>],
        dx: &mut [Vector3<f64>],
        e: &mut [f64; 2],
    ) -> f64 {
        self.chunk::<E>(base, x, v, w, dx, e)
    }

    /// Balls `base..base + x.len()`; returns their largest squared displacement. With `E`,
    /// adds the energy taken out to `e` ([`integrate_wrap_energy`]); without, `e` is untouched
    /// and the code is that of the plain law of motion.
    #[inline(always)]
    fn chunk<const E: bool>(
        &self,
        base: usize,
        x: &mut [Vector3<f64>],
        v: &mut [Vector3<f64>],
        w: &mut [Vector3<f64>],
        dx: &mut [Vector3<f64>],
        e: &mut [f64; 2],
    ) -> f64 {
        let mut max_d2 = 0.0f64;
        let items = x.iter_mut().zip(v).zip(w).zip(dx).enumerate();
        for (k, (((x, v), w), dx)) in items {
            let s = self.ball::<E>(base + k, x, v, w, dx, e);
            max_d2 = max_d2.max(s);
        }
        max_d2
    }

    /// One ball; returns its squared displacement since the last rebuild (`+inf` if not
    /// finite).
    #[inline(always)]
    fn ball<const E: bool>(
        &self,
        b: usize,
        x: &mut Vector3<f64>,
        v: &mut Vector3<f64>,
        w: &mut Vector3<f64>,
        dx: &mut Vector3<f64>,
        e: &mut [f64; 2],
    ) -> f64 {
        let AffineField {
            affine,
            rate,
            centre,
        } = self.field;
        let (dt, damping) = (self.dt, self.damping);
        let fix = self.fixity[b];
        let inv_m = 1.0 / self.mass[b];
        let inv_i = 1.0 / self.inertia[b];
        let f = self.force[b];
        let t = self.moment[b];
        // The damping force's work over the step (E only): f_d·½(v_old + v_new)·Δt.
        let damp_work = |e: &mut [f64; 2], fd: f64, old: f64, new: f64| {
            if E {
                e[0] -= fd * 0.5 * (old + new) * dt;
            }
        };
        if fix == Fixity::FREE {
            for k in 0..3 {
                let (v0, w0) = (v[k], w[k]);
                let fd = -damping * f[k].abs() * sign(v[k]);
                let fk = f[k] + fd;
                v[k] += fk * inv_m * dt;
                let td = -damping * t[k].abs() * sign(w[k]);
                let tk = t[k] + td;
                w[k] += tk * inv_i * dt;
                damp_work(e, fd, v0, v[k]);
                damp_work(e, td, w0, w[k]);
            }
        } else {
            for k in 0..3 {
                if fix.velocity(k) {
                    if affine {
                        v[k] = rate[k] * (x[k] - centre[k]);
                    }
                } else {
                    let v0 = v[k];
                    let fd = -damping * f[k].abs() * sign(v[k]);
                    let fk = f[k] + fd;
                    v[k] += fk * inv_m * dt;
                    damp_work(e, fd, v0, v[k]);
                }
                if !fix.spin(k) {
                    let w0 = w[k];
                    let td = -damping * t[k].abs() * sign(w[k]);
                    let tk = t[k] + td;
                    w[k] += tk * inv_i * dt;
                    damp_work(e, td, w0, w[k]);
                }
            }
        }
        let step = *v * dt;
        *x += step;
        *dx += step;
        // Boundaries with the updated domain.
        self.after.wrap(x);
        if self.any_stop && self.after.outside_stop_faces(x) {
            for k in 0..3 {
                if !fix.velocity(k) {
                    if E {
                        e[1] += 0.5 * self.mass[b] * v[k] * v[k];
                    }
                    v[k] = 0.0;
                }
                if !fix.spin(k) {
                    if E {
                        e[1] += 0.5 * self.inertia[b] * w[k] * w[k];
                    }
                    w[k] = 0.0;
                }
            }
        }
        // Displacement for the Verlet check (max is exact in any order).
        let s = dx.norm_squared();
        if s.is_finite() { s } else { f64::INFINITY }
    }
}

/// Wraps positions on periodic axes and stops balls outside stop faces.
pub(crate) fn apply_boundaries(balls: &mut Balls, domain: &Domain) {
    let any_stop = (0..3).any(|k| !domain.is_periodic(k));
    let (pos, vel, spin, _, _, _, _, fixity) = balls.integration_view();
    (pos.par_iter_mut(), vel.par_iter_mut(), spin.par_iter_mut())
        .into_par_iter()
        .enumerate()
        .with_min_len(MIN_BALLS_PER_TASK)
        .for_each(|(b, (x, v, w))| {
            domain.wrap(x);
            if any_stop && domain.outside_stop_faces(x) {
                let fix = fixity[b];
                for k in 0..3 {
                    if !fix.velocity(k) {
                        v[k] = 0.0;
                    }
                    if !fix.spin(k) {
                        w[k] = 0.0;
                    }
                }
            }
        });
}

/// The per-contact terms of the timestep sums of the module docs, computed once per contact
/// (not once per end) with the same operations, so the per-ball sums are unchanged bit for bit.
/// The contact kernel writes them too, right after a contact's step, when the next cycle
/// needs a timestep ([`crate::contact::ContactSet::compute_forces`]); the gather then sums them
/// per ball ([`add_terms`], [`ball_timestep`]) in the same order as pass 2 below.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct StiffnessTerms {
    /// `kn·n_i² + ks·(1 − n_i²)`.
    kt: [f64; 3],
    /// `k_twist·n_i²`.
    twist: [f64; 3],
    /// `1 − n_i²`.
    perp: [f64; 3],
    /// `k_bend`.
    bend: f64,
    /// `ks`.
    shear: f64,
    /// `g/2` (m): the lever arm of a ball of radius r is `r + g/2`.
    half_gap: f64,
}

impl StiffnessTerms {
    /// The terms of a contact that does not count.
    pub(crate) const UNUSED: StiffnessTerms = StiffnessTerms {
        kt: [0.0; 3],
        twist: [0.0; 3],
        perp: [0.0; 3],
        bend: 0.0,
        shear: 0.0,
        half_gap: 0.0,
    };

    /// Marks the contact as not counted: all terms zero, so [`add_terms`] may add them
    /// without a branch (adding `+0.0` leaves every sum as it is).
    #[inline(always)]
    pub(crate) fn set_unused(&mut self) {
        *self = StiffnessTerms::UNUSED;
    }

    /// The terms of a counted contact with effective stiffness `st`, unit normal `n` and gap
    /// `gap` (m).
    #[inline(always)]
    pub(crate) fn of(st: &EffectiveStiffness, n: &Vector3<f64>, gap: f64) -> StiffnessTerms {
        let mut t = StiffnessTerms::UNUSED;
        for i in 0..3 {
            let n2 = n[i] * n[i];
            t.kt[i] = st.normal * n2 + st.shear * (1.0 - n2);
            t.twist[i] = st.twist * n2;
            t.perp[i] = 1.0 - n2;
        }
        t.bend = st.bend;
        t.shear = st.shear;
        t.half_gap = 0.5 * gap;
        t
    }
}

/// Adds contact terms `t` to the translational and rotational sums `kt`, `kr` of a ball of
/// radius `r` (m). A contact that does not count has all terms zero
/// ([`StiffnessTerms::UNUSED`]) and adds `+0.0` everywhere: no branch, which would
/// mispredict on the mix of counted and idle contacts.
#[inline(always)]
pub(crate) fn add_terms(kt: &mut Vector3<f64>, kr: &mut Vector3<f64>, t: &StiffnessTerms, r: f64) {
    let arm = r + t.half_gap;
    for i in 0..3 {
        kt[i] += t.kt[i];
        kr[i] += t.twist[i] + (t.bend + t.shear * arm * arm) * t.perp[i];
    }
}

/// The ball's stable step `min_i (√(m/K_t,i), √(I/K_r,i))` from its sums (s; `+inf` when it
/// has no stiffness). `min_i √(m/K_i) = √(m/max_i K_i)` exactly (division and √ are monotonic
/// and correctly rounded): two square roots per ball instead of six.
#[inline(always)]
pub(crate) fn ball_timestep(kt: &Vector3<f64>, kr: &Vector3<f64>, mass: f64, inertia: f64) -> f64 {
    let (kt, kr) = (kt.max(), kr.max());
    let mut t = f64::INFINITY;
    if kt > 0.0 {
        t = (mass / kt).sqrt();
    }
    if kr > 0.0 {
        t = t.min((inertia / kr).sqrt());
    }
    t
}

/// The estimate of [`stable_timestep`] from a per-ball minimum (`None` unless finite and > 0).
#[inline]
pub(crate) fn timestep_estimate(min_ball_dt: f64) -> Option<f64> {
    (min_ball_dt.is_finite() && min_ball_dt > 0.0).then_some(min_ball_dt)
}

thread_local! {
    /// Scratch for [`stable_timestep`], reused between calls (it only grows).
    static TERMS: std::cell::RefCell<Vec<StiffnessTerms>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Stable timestep estimate before the safety factor (s); `None` when no ball has stiffness.
/// With `all_contacts`, inactive contacts count too (used before any force exists).
pub(crate) fn stable_timestep<M: ContactModel>(
    balls: &Balls,
    contacts: &ContactSet<M>,
    walls: &WallContactSet<M>,
    all_contacts: bool,
) -> Option<f64> {
    let radius = balls.radius();
    let mass = balls.mass();
    let inertia = balls.inertia();
    let outputs = contacts.outputs();
    let models = contacts.models();
    let states = contacts.states();
    let mut terms = TERMS.with(|t| std::mem::take(&mut *t.borrow_mut()));
    // Every entry is rewritten below, so no clearing (it would be a memset of the whole list).
    terms.resize(contacts.len(), StiffnessTerms::default());
    // Pass 1, per contact: the model's stiffness and the normal's terms.
    terms
        .par_chunks_mut(MIN_BALLS_PER_TASK)
        .enumerate()
        .for_each(|(chunk, out)| {
            let base = chunk * MIN_BALLS_PER_TASK;
            for (k, t) in out.iter_mut().enumerate() {
                let c = base + k;
                let o = &outputs[c];
                if !(o.active || all_contacts) {
                    t.set_unused();
                    continue;
                }
                let st = models[c].effective_stiffness(&states[c], &contacts.geometry(c, radius));
                *t = StiffnessTerms::of(&st, &contacts.frame(c).normal, o.gap);
            }
        });
    // Pass 2, per ball, its contacts in the fixed order of the adjacency.
    let dt = {
        let terms = &terms;
        (0..balls.len())
            .into_par_iter()
            .with_min_len(MIN_BALLS_PER_TASK)
            .map(|b| {
                let mut kt = Vector3::<f64>::zeros();
                let mut kr = Vector3::<f64>::zeros();
                for &e in contacts.ball_contacts(b) {
                    add_terms(&mut kt, &mut kr, &terms[(e >> 1) as usize], radius[b]);
                }
                for c in walls.ball_range(b) {
                    let o = &walls.outputs()[c];
                    if !(o.active || all_contacts) || !o.gap.is_finite() {
                        continue;
                    }
                    let k = walls.models()[c]
                        .effective_stiffness(&walls.states()[c], &walls.geometry(c, radius));
                    let n = walls.frames()[c].normal;
                    let arm = radius[b] + 0.5 * o.gap;
                    for i in 0..3 {
                        let n2 = n[i] * n[i];
                        kt[i] += k.normal * n2 + k.shear * (1.0 - n2);
                        kr[i] += k.twist * n2 + (k.bend + k.shear * arm * arm) * (1.0 - n2);
                    }
                }
                ball_timestep(&kt, &kr, mass[b], inertia[b])
            })
            .reduce(|| f64::INFINITY, f64::min)
    };
    TERMS.with(|t| *t.borrow_mut() = terms);
    timestep_estimate(dt)
}

#[cfg(test)]
mod tests {
    use crate::contact::ContactTemplate;
    use crate::solver::{Solver, SolverParams, Timestep};
    use models::Linear;

    /// A dense, moving, spinning periodic packing with the automatic timestep.
    fn solver(interval: u32) -> Solver<Linear> {
        let (domain, balls, law) = crate::test_packing::moving_packing(21);
        let params = SolverParams {
            timestep: Timestep::Auto {
                safety: 0.8,
                interval,
            },
            ..Default::default()
        };
        Solver::new(balls, domain, ContactTemplate::new(law), params).unwrap()
    }

    /// The timestep estimated in the force and gather passes is bit for bit the one of the
    /// separate computation (the reference clears the estimate before every cycle), with
    /// contacts opening and closing, every and every third cycle, and after the balls' masses
    /// and the contacts' stiffnesses are changed between cycles (which must discard it).
    #[test]
    fn fused_timestep_is_the_separate_one() {
        for interval in [1, 3] {
            let mut fused = solver(interval);
            let mut reference = fused.clone();
            let mut used = 0;
            let mut dts = std::collections::BTreeSet::new();
            for cycle in 0..120 {
                if cycle == 40 {
                    for s in [&mut fused, &mut reference] {
                        s.balls_mut().mass_mut()[7] *= 0.25;
                    }
                }
                if cycle == 80 {
                    for s in [&mut fused, &mut reference] {
                        for m in s.contacts_mut().distinct_models_mut() {
                            m.kn *= 4.0;
                        }
                    }
                }
                used += usize::from(fused.dt_next.is_some());
                reference.dt_next = None;
                fused.step().unwrap();
                reference.step().unwrap();
                assert_eq!(
                    fused.timestep().to_bits(),
                    reference.timestep().to_bits(),
                    "interval {interval}, cycle {cycle}"
                );
                dts.insert(fused.timestep().to_bits());
            }
            // The fused estimate was used (all but the discarded cycles), the step changed
            // (activity, mass, stiffness), and the motion is the same.
            let due = 120 / interval as usize;
            assert!(used + 3 >= due && used <= due, "{used} of {due}");
            assert!(dts.len() >= 3, "{}", dts.len());
            let bits = |s: &Solver<Linear>| {
                let b = s.balls();
                b.pos()
                    .iter()
                    .chain(b.vel())
                    .chain(b.spin())
                    .flat_map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
                    .collect::<Vec<_>>()
            };
            assert!(bits(&fused) == bits(&reference));
        }
    }
}
