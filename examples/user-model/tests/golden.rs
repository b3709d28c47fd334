//! Golden curves: the Hertz–Mindlin law against its closed forms.
//!
//! Tolerances: forces that the law evaluates in closed form (Hertz normal force, the elastic
//! Mindlin branch at fixed overlap, the Coulomb and rolling plateaus) match to 1e-12 relative
//! (a few roundings); accumulated energies to 1e-9 relative (sums over hundreds of steps);
//! the trapezoidal normal residue over a load–unload cycle of N steps is bounded by the
//! quadrature error of the Hertz curve, ~(1/N)² of the peak energy.

use contact_api::{ContactGeometry, ContactModel, StepInput};
use hertz_mindlin::{Hertz, HertzState};
use nalgebra::Vector3;

/// Glass-like spheres: E = 63 GPa, ν = 0.2, radius 1 mm, friction 0.3.
fn glass() -> Hertz {
    Hertz {
        emod: 63e9,
        poisson: 0.2,
        fric: 0.3,
        ..Default::default()
    }
}

const R: f64 = 1e-3;

/// E* and G* written out from E and ν, independently of the model's helpers.
fn moduli(m: &Hertz) -> (f64, f64) {
    let (e, nu) = (m.emod, m.poisson);
    let g = e / (2.0 * (1.0 + nu));
    (e / (2.0 * (1.0 - nu * nu)), g / (2.0 * (2.0 - nu)))
}

fn hertz_force(m: &Hertz, r_star: f64, delta: f64) -> f64 {
    4.0 / 3.0 * moduli(m).0 * r_star.sqrt() * delta.powf(1.5)
}

struct Rig {
    m: Hertz,
    s: HertzState,
    g: ContactGeometry,
    work: f64,
    last: Vector3<f64>,
    last_m: Vector3<f64>,
}

impl Rig {
    fn new(m: Hertz, g: ContactGeometry) -> Rig {
        Rig {
            m,
            s: HertzState::default(),
            g,
            work: 0.0,
            last: Vector3::zeros(),
            last_m: Vector3::zeros(),
        }
    }

    fn step(&mut self, du: Vector3<f64>, dth: Vector3<f64>) -> contact_api::ContactResponse {
        self.g.gap += du.x;
        let r = self
            .m
            .step(&mut self.s, &StepInput::new(self.g, du, dth, 1e-7), &());
        self.work +=
            0.5 * (self.last + r.force).dot(&du) + 0.5 * (self.last_m + r.moment).dot(&dth);
        self.last = r.force;
        self.last_m = r.moment;
        r
    }

    fn balance_error(&self) -> f64 {
        let e = self.m.energies(&self.s);
        (self.work - e.strain - e.total_dissipated()).abs()
    }
}

#[test]
fn hertz_force_overlap_curve_loading_and_unloading() {
    for (g, r_star) in [
        (ContactGeometry::balls(R, R), R / 2.0),
        (ContactGeometry::balls(R, 2.0 * R), 2.0 * R / 3.0),
        (ContactGeometry::ball_facet(R), R),
    ] {
        let m = glass();
        let (e_star, _) = moduli(&m);
        let mut rig = Rig::new(m.clone(), g);
        let (n, d_max) = (1000, 1e-5);
        let step = Vector3::new(-d_max / n as f64, 0.0, 0.0);
        let mut peak_strain: f64 = 0.0;
        for k in 1..=2 * n {
            let dir = if k <= n { 1.0 } else { -1.0 };
            let r = rig.step(step * dir, Vector3::zeros());
            let delta = -rig.g.gap;
            let expected = -hertz_force(&m, r_star, delta.max(0.0));
            assert!(
                (r.force.x - expected).abs() <= 1e-12 * expected.abs().max(1e-300),
                "step {k}: Fn {} vs Hertz {expected}",
                r.force.x
            );
            // Stored energy (8/15) E* sqrt(R*) delta^{5/2}.
            let strain = rig.m.energies(&rig.s).strain;
            let exact = 8.0 / 15.0 * e_star * r_star.sqrt() * delta.max(0.0).powf(2.5);
            assert!(
                (strain - exact).abs() <= 1e-12 * exact.max(1e-300),
                "step {k}"
            );
            peak_strain = peak_strain.max(strain);
            assert!(
                rig.balance_error() <= 1e-9 * peak_strain.max(1e-300),
                "step {k}"
            );
        }
        // Back at touch: the trapezoidal residue of the curve is all that is left, and it is
        // of the order (1/N)² of the peak energy.
        let e = rig.m.energies(&rig.s);
        assert!(e.strain.abs() <= 1e-12 * peak_strain);
        assert!(
            e.slip.abs() <= 1e-5 * peak_strain,
            "residue {} of peak {peak_strain}",
            e.slip
        );
    }
}

#[test]
fn normal_tangent_stiffness_is_the_derivative_of_the_hertz_force() {
    let m = glass();
    let r_star = R / 2.0;
    for delta in [1e-8, 1e-7, 1e-6, 1e-5] {
        let g = ContactGeometry::balls(R, R).with_gap(-delta);
        let k = m.effective_stiffness(&HertzState::default(), &g);
        let h = delta * 1e-4;
        let numeric =
            (hertz_force(&m, r_star, delta + h) - hertz_force(&m, r_star, delta - h)) / (2.0 * h);
        // Central difference: truncation error ~ (h/δ)² = 1e-8.
        assert!((k.normal - numeric).abs() <= 1e-7 * numeric, "δ = {delta}");
        let (e_star, g_star) = moduli(&m);
        let a = (r_star * delta).sqrt();
        assert!((k.normal - 2.0 * e_star * a).abs() <= 1e-12 * k.normal);
        assert!((k.shear - 8.0 * g_star * a).abs() <= 1e-12 * k.shear);
    }
}

#[test]
fn mindlin_tangential_response_then_coulomb_slip() {
    let m = glass();
    let (_, g_star) = moduli(&m);
    let (r_star, delta) = (R / 2.0, 5e-6);
    let mut rig = Rig::new(m.clone(), ContactGeometry::balls(R, R));
    rig.step(Vector3::new(-delta, 0.0, 0.0), Vector3::zeros());
    // Closing in one step leaves the normal trapezoid residue ½Fn·δ − (2/5)Fn·δ in `slip`.
    let fn_mag = hertz_force(&m, r_star, delta);
    let closing = rig.m.energies(&rig.s).slip;
    assert!((closing - 0.1 * fn_mag * delta).abs() <= 1e-12 * fn_mag * delta);
    let kt = 8.0 * g_star * (r_star * delta).sqrt();
    let limit = m.fric * fn_mag;
    let u_slip = limit / kt;
    // Shear along t1 to 3× the elastic range in 600 steps.
    let (n, total) = (600, 3.0 * u_slip);
    let du = Vector3::new(0.0, total / n as f64, 0.0);
    let mut u = 0.0;
    let mut slipped_at = None;
    for k in 1..=n {
        let r = rig.step(du, Vector3::zeros());
        u += du.y;
        let expected = (kt * u).min(limit);
        assert!(
            (r.force.y - expected).abs() <= 1e-12 * limit,
            "step {k}: Fs {} vs {expected}",
            r.force.y
        );
        assert_eq!(r.force.z, 0.0);
        if r.force.y >= limit * (1.0 - 1e-12) && slipped_at.is_none() {
            slipped_at = Some(u);
        }
        assert!(rig.balance_error() <= 1e-9 * rig.work.abs().max(1e-300));
    }
    // Slip dissipation = μ|Fn|·(u − u_slip), up to the kink step (< ½·kt·Δu²).
    let e = rig.m.energies(&rig.s);
    let expected = limit * (total - u_slip);
    assert!(
        (e.slip - closing - expected).abs() <= 0.5 * kt * du.y * du.y + 1e-9 * expected,
        "slip {} vs {expected}",
        e.slip
    );
    // Reversal: elastic unloading with the same stiffness from the plateau.
    let r = rig.step(-du, Vector3::zeros());
    assert!((r.force.y - (limit - kt * du.y)).abs() <= 1e-12 * limit);
    assert!(slipped_at.is_some_and(|u0| (u0 - u_slip).abs() <= du.y));
}

#[test]
fn rolling_resistance_spring_then_limit() {
    let m = Hertz {
        rr_fric: 0.05,
        ..glass()
    };
    let (_, g_star) = moduli(&m);
    let (r_star, delta) = (R / 2.0, 5e-6);
    let mut rig = Rig::new(m.clone(), ContactGeometry::balls(R, R));
    rig.step(Vector3::new(-delta, 0.0, 0.0), Vector3::zeros());
    let kr = 8.0 * g_star * (r_star * delta).sqrt() * r_star * r_star;
    let limit = m.rr_fric * r_star * hertz_force(&m, r_star, delta);
    let dth = Vector3::new(0.0, 0.0, 3.0 * limit / kr / 300.0);
    let mut theta = 0.0;
    for k in 1..=300 {
        let r = rig.step(Vector3::zeros(), dth);
        theta += dth.z;
        let expected = (kr * theta).min(limit);
        assert!((r.moment.z - expected).abs() <= 1e-12 * limit, "step {k}");
        assert_eq!((r.moment.x, r.moment.y), (0.0, 0.0));
    }
    let e = rig.m.energies(&rig.s);
    assert!(e.bending > 0.0 && rig.balance_error() <= 1e-9 * rig.work);
}

#[test]
fn separation_frees_the_contact_and_books_the_stored_energy() {
    let mut rig = Rig::new(glass(), ContactGeometry::balls(R, R));
    rig.step(Vector3::new(-2e-6, 1e-7, 0.0), Vector3::zeros());
    let stored = rig.m.energies(&rig.s).strain;
    let r = rig.step(Vector3::new(3e-6, 0.0, 0.0), Vector3::zeros());
    assert_eq!(r.force, Vector3::zeros());
    assert!(!r.active);
    let e = rig.m.energies(&rig.s);
    assert_eq!(e.strain, 0.0);
    assert!((e.breakage - stored).abs() <= 1e-15 * stored);
}

#[test]
fn the_protocol_driver_reproduces_the_hertz_curve() {
    // bondlab's generic `pull` protocol on a user model: close to 1e-5 m, then open.
    let report = harness::run_protocol::<Hertz>("pull", &[], None).expect("pull runs");
    let m = Hertz::default();
    let h = &report.histories[0];
    let r_star = 1.25e-3 / 2.0; // the protocol's ball pair
    let mut checked = 0;
    for rec in h.records.iter().filter(|r| r.active) {
        let expected = -hertz_force(&m, r_star, -rec.gap);
        assert!(
            (rec.normal_force - expected).abs() <= 1e-12 * expected.abs().max(1e-30),
            "gap {}: {} vs {expected}",
            rec.gap,
            rec.normal_force
        );
        checked += 1;
    }
    assert!(checked > 100, "{checked} active records");
}

#[test]
fn the_cli_registers_hertz_once() {
    use bondlab::{Cli, Registration};
    use models::ModelSet;
    let cli = Cli::new()
        .register(Registration::<Hertz>::new().conformance(hertz_mindlin::conformance_subject));
    assert!(cli.check().is_ok());
    assert_eq!(
        cli.models().names(),
        ["linear", "softbond", "springnetwork", "hertz"]
    );
    // A second model of the same name is an error, as a value.
    let e = cli
        .try_register(Registration::<Hertz>::new())
        .err()
        .expect("hertz is taken");
    assert!(e.to_string().contains("`hertz` is taken"), "{e}");
}
