//! Genesis of the brick specimen (docs/protocols.md §1.1): overlapping random placement, relaxation
//! with a stiff frictionless linear law, and the isotropic servo.

use crate::body::Balls;
use crate::contact::ContactTemplate;
use crate::domain::Domain;
use crate::error::{Result, SpecimenError, check_range, invalid};
use crate::measure::{Servo, sphere_volume};
use crate::solver::{RunOptions, Solver, SolverParams, StopReason, Timestep};
use contact_api::Method;
use models::Linear;
use nalgebra::{Matrix3, Vector3};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use std::ops::ControlFlow;

/// Overlapping random placement (PFC `ball distribute`): radii uniform in `[rmin, rmax]` (m),
/// centres uniform in the domain (periodic axes wrap, so balls may straddle faces; on stop axes
/// the whole ball lies inside). Balls are added until their total volume, overlaps ignored,
/// reaches `(1 − porosity)·V_box`; the ball that reaches it is kept. Per ball the stream gives
/// the radius, then x, y, z.
pub fn distribute(
    domain: &Domain,
    porosity: f64,
    rmin: f64,
    rmax: f64,
    density: f64,
    rng: &mut Pcg64,
) -> Result<Balls> {
    check_range("porosity", porosity, 0.0, 1.0 - 1e-12, "[0, 1)")?;
    check_range("rmin (m)", rmin, f64::MIN_POSITIVE, f64::MAX, "(0, inf)")?;
    check_range("rmax (m)", rmax, rmin, f64::MAX, "[rmin, inf)")?;
    let target = (1.0 - porosity) * domain.volume();
    let expected = target / sphere_volume(0.5 * (rmin + rmax));
    if expected > 5e7 {
        return Err(invalid("ball count", expected, "at most 5e7 balls"));
    }
    let (lo, len) = (domain.lo(), domain.lengths());
    let mut balls = Balls::new();
    let mut vol = 0.0;
    while vol < target {
        let r = if rmax > rmin {
            rng.random_range(rmin..=rmax)
        } else {
            rmin
        };
        let mut x = Vector3::zeros();
        for k in 0..3 {
            let u: f64 = rng.random();
            x[k] = if domain.is_periodic(k) {
                lo[k] + u * len[k]
            } else {
                if len[k] <= 2.0 * r {
                    return Err(invalid("domain size for distribute", len[k], "> 2 rmax"));
                }
                lo[k] + r + u * (len[k] - 2.0 * r)
            };
        }
        balls.add(x, r, density)?;
        vol += sphere_volume(r);
    }
    Ok(balls)
}

/// Parameters of the brick genesis; `Default` is docs/protocols.md §1.1 (resolution 10).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BrickParams {
    /// Balls across the lateral width (-), > 0.
    pub resolution: f64,
    /// Mean diameter (m).
    pub d_avg: f64,
    /// d_max/d_min (-), ≥ 1.
    pub size_ratio: f64,
    /// Target porosity of the placement (-).
    pub porosity: f64,
    /// Density (kg/m³).
    pub density: f64,
    /// Local damping α.
    pub damping: f64,
    /// Linear deformability E* (Pa).
    pub emod: f64,
    /// Linear κ* = kn/ks.
    pub kratio: f64,
    /// Friction coefficient of the genesis contacts.
    pub fric: f64,
    /// Random seed.
    pub seed: u64,
    /// Relaxation cycles, and the calm interval inside them.
    pub relax_cycles: u64,
    /// Calm interval of the relaxation.
    pub relax_calm: u64,
    /// Average ratio reached after the relaxation.
    pub relax_ratio: f64,
    /// Isotropic target (Pa, tension positive: −1e5 is 100 kPa of compression).
    pub iso_stress: f64,
    /// Servo gain (1/(Pa·s)).
    pub servo_gain: f64,
    /// Servo relative tolerance.
    pub servo_tolerance: f64,
    /// Average ratio required at the iso state.
    pub iso_ratio: f64,
    /// Timestep safety factor.
    pub safety: f64,
    /// Upper bound on the cycles of each solve phase (error beyond it).
    pub max_cycles: u64,
}

impl Default for BrickParams {
    fn default() -> Self {
        BrickParams {
            resolution: 10.0,
            d_avg: 2.5e-3,
            size_ratio: 1.66,
            porosity: 0.36,
            density: 2000.0,
            damping: 0.7,
            emod: 1e8,
            kratio: 2.5,
            fric: 0.0,
            seed: 10001,
            relax_cycles: 1000,
            relax_calm: 100,
            relax_ratio: 5e-3,
            iso_stress: -1e5,
            servo_gain: 1e-4,
            servo_tolerance: 1e-2,
            iso_ratio: 1e-3,
            safety: 0.8,
            max_cycles: 2_000_000,
        }
    }
}

impl BrickParams {
    /// Radii bounds `(rmin, rmax)` (m): `d_min = 2·d_avg/(1 + ratio)`, `d_max = ratio·d_min`.
    pub fn radii(&self) -> (f64, f64) {
        let dmin = 2.0 * self.d_avg / (1.0 + self.size_ratio);
        (0.5 * dmin, 0.5 * self.size_ratio * dmin)
    }

    /// The periodic brick domain: x, y in ±½·res·d_avg, z in ±res·d_avg.
    pub fn domain(&self) -> Result<Domain> {
        check_range("resolution", self.resolution, 1e-9, 1e6, "(0, 1e6]")?;
        check_range(
            "d_avg (m)",
            self.d_avg,
            f64::MIN_POSITIVE,
            f64::MAX,
            "(0, inf)",
        )?;
        let h = 0.5 * self.resolution * self.d_avg;
        Domain::periodic(Vector3::new(-h, -h, -2.0 * h), Vector3::new(h, h, 2.0 * h))
    }
}

/// What the genesis reached.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GenesisReport {
    /// Number of balls.
    pub balls: usize,
    /// Cycles of the relaxation (fixed cycles + solve).
    pub relax_cycles: u64,
    /// Cycles of the servo.
    pub servo_cycles: u64,
    /// Cell stress at the iso state (Pa), tension positive.
    pub stress: Matrix3<f64>,
    /// Average ratio at the iso state.
    pub ratio: f64,
    /// Porosity (overlaps ignored).
    pub porosity: f64,
    /// Coordination number.
    pub coordination: f64,
}

/// The linear genesis contact template: `fric`, deformability `(emod, kratio)` at creation.
pub fn genesis_template(p: &BrickParams) -> ContactTemplate<Linear> {
    ContactTemplate::new(Linear {
        fric: p.fric,
        ..Default::default()
    })
    .with_method(Method::Deformability {
        emod: p.emod,
        kratio: p.kratio,
    })
}

/// The phases of [`brick_genesis_observed`], in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GenesisPhase {
    /// The fixed relaxation cycles with calm (`relax_cycles`).
    Relax,
    /// Cycling to the relaxation ratio.
    RelaxSolve,
    /// The isotropic servo.
    Servo,
}

/// Runs docs/protocols.md §1.1 and returns the solver at the "iso" state (strain rates zeroed).
/// After the placement the balls are renumbered in Morton order ([`Balls::spatial_order`]).
pub fn brick_genesis(p: &BrickParams) -> Result<(Solver<Linear>, GenesisReport)> {
    brick_genesis_observed(p, |_, _| {})
}

/// [`brick_genesis`] calling `observe` after every cycle (progress, histories, snapshots);
/// the observer only reads, so the result is the same bit for bit.
pub fn brick_genesis_observed<F>(
    p: &BrickParams,
    observe: F,
) -> Result<(Solver<Linear>, GenesisReport)>
where
    F: FnMut(GenesisPhase, &Solver<Linear>) + Send,
{
    brick_genesis_with(p, genesis_template(p), observe)
}

/// [`brick_genesis_observed`] with another genesis contact law: the same placement, phases
/// and stop criteria, with every contact made from `template` (e.g. a Hertz law whose
/// stiffness grows with the overlap). `p.emod`, `p.kratio` and `p.fric` are not read: they
/// are the linear law's, and `template` carries the whole parameter set.
pub fn brick_genesis_with<M, F>(
    p: &BrickParams,
    template: ContactTemplate<M>,
    mut observe: F,
) -> Result<(Solver<M>, GenesisReport)>
where
    M: contact_api::ContactModel,
    F: FnMut(GenesisPhase, &Solver<M>) + Send,
{
    brick_genesis_until(p, template, |phase, s| {
        observe(phase, s);
        ControlFlow::Continue(())
    })
}

/// [`brick_genesis_with`] whose observer may end it early: `ControlFlow::Break` after any
/// cycle stops the genesis there and returns [`SpecimenError::Stopped`] (a genesis cut short
/// is no specimen; running it again from the start gives the uninterrupted result, bit for
/// bit). While it returns `Continue` the result is [`brick_genesis_with`]'s.
pub fn brick_genesis_until<M, F>(
    p: &BrickParams,
    template: ContactTemplate<M>,
    mut observe: F,
) -> Result<(Solver<M>, GenesisReport)>
where
    M: contact_api::ContactModel,
    F: FnMut(GenesisPhase, &Solver<M>) -> ControlFlow<()> + Send,
{
    let mut stopped = false;
    let domain = p.domain()?;
    let (rmin, rmax) = p.radii();
    let mut rng = Pcg64::seed_from_u64(p.seed);
    let mut balls = distribute(&domain, p.porosity, rmin, rmax, p.density, &mut rng)?;
    // Ball ids in space-filling-curve order: neighbours close in memory.
    let order = balls.spatial_order(domain.lo());
    balls.permute(&order)?;
    let params = SolverParams {
        damping: p.damping,
        timestep: Timestep::Auto {
            safety: p.safety,
            interval: 1,
        },
        seed: p.seed,
        ..Default::default()
    };
    let mut s = Solver::new(balls, domain, template, params)?;
    s.rng = rng; // continue the placement stream
    // Relaxation: fixed cycles with calm, then solve to the ratio.
    s.run(
        &RunOptions {
            max_cycles: p.relax_cycles,
            calm_every: Some(p.relax_calm.max(1)),
            ratio_limit: None,
        },
        |s| {
            let f = observe(GenesisPhase::Relax, s);
            stopped = f.is_break();
            f
        },
    )?;
    if stopped {
        return Err(SpecimenError::Stopped);
    }
    let r = s.run(
        &RunOptions {
            max_cycles: p.max_cycles,
            calm_every: None,
            ratio_limit: Some(p.relax_ratio),
        },
        |s| {
            let f = observe(GenesisPhase::RelaxSolve, s);
            stopped = f.is_break();
            f
        },
    )?;
    if stopped {
        return Err(SpecimenError::Stopped);
    }
    if r.reason != StopReason::Ratio {
        return Err(not_converged("relaxation", r.cycles, r.ratio));
    }
    let relax_cycles = p.relax_cycles + r.cycles;
    let servo = Servo::isotropic(p.iso_stress, p.servo_gain, p.servo_tolerance, p.iso_ratio)?;
    let mut err = None;
    let r = s.run(
        &RunOptions {
            max_cycles: p.max_cycles,
            ..Default::default()
        },
        |s| match servo.update(s) {
            Ok(st) if st.reached => ControlFlow::Break(()),
            Ok(_) => {
                let f = observe(GenesisPhase::Servo, s);
                stopped = f.is_break();
                f
            }
            Err(e) => {
                err = Some(e);
                ControlFlow::Break(())
            }
        },
    )?;
    if let Some(e) = err {
        return Err(e);
    }
    if stopped {
        return Err(SpecimenError::Stopped);
    }
    s.domain_mut().set_strain_rate(Vector3::zeros())?;
    if r.reason != StopReason::Callback {
        return Err(not_converged("isotropic servo", r.cycles, r.ratio));
    }
    let report = GenesisReport {
        balls: s.balls().len(),
        relax_cycles,
        servo_cycles: r.cycles,
        stress: s.cell_stress(),
        ratio: s.average_ratio(),
        porosity: s.porosity(),
        coordination: s.coordination_number(),
    };
    Ok((s, report))
}

fn not_converged(phase: &str, cycles: u64, ratio: f64) -> SpecimenError {
    invalid(
        &format!("genesis {phase}: no convergence after {cycles} cycles"),
        format!("ratio {ratio:.3e}"),
        "raise max_cycles or check the parameters",
    )
}

/// The bonding step of docs/protocols.md §1.2, generic over the bonded model `N` (soft-bond):
/// from a solver at its "iso" state, replace the model at every existing contact by `template`
/// (its methods, e.g. deformability, applied with each contact's geometry; contact forces,
/// moments and history reset; ball velocities and spins zeroed), then bond every contact whose
/// gap is at most `gap` (m) with `Method::Bond`, recompute the forces and the timestep. Returns
/// the bonded solver and the number of contacts bonded. Models without a bond method give
/// `ContactError::UnsupportedMethod`.
pub fn bond_all<M: contact_api::ContactModel, N: contact_api::ContactModel>(
    iso: Solver<M>,
    template: ContactTemplate<N>,
    gap: f64,
) -> Result<(Solver<N>, usize)> {
    check_range("bond gap (m)", gap, f64::MIN, f64::MAX, "finite")?;
    let mut s = iso.replace_model(template)?;
    let interval = contact_api::GapInterval::up_to(gap);
    let n = s.apply_method(&Method::Bond { gap: interval }, interval)?;
    s.refresh_forces(true);
    s.recompute_timestep()?;
    Ok((s, n))
}
