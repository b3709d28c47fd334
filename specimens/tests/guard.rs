//! The divergence guard (`specimens::guard`): an unstable run stops at once with an error
//! naming the cycle, the ball, the timestep and the knob at fault; a stable one is never
//! stopped; the energy terms it relies on are checked against closed forms.

use models::Linear;
use nalgebra::Vector3;
use specimens::contact::ContactTemplate;
use specimens::{Balls, Domain, Fixity, Solver, SolverParams, SpecimenError, Timestep};

const R: f64 = 1e-3;
const RHO: f64 = 2000.0;
const KN: f64 = 1e5;

/// A 4×4×4 grid of balls on a 1.9 mm pitch (every neighbour overlapping by 0.1 mm), periodic,
/// at rest: all the energy is strain energy at the start.
fn grid(params: SolverParams) -> Solver<Linear> {
    let mut b = Balls::new();
    for i in 0..4 {
        for j in 0..4 {
            for k in 0..4 {
                let p = |n: i32| 0.95e-3 + 1.9e-3 * n as f64;
                // A small, fixed disorder, so the modes are not all symmetric.
                let jitter = 1e-5 * (((i * 7 + j * 3 + k) % 5) as f64 - 2.0);
                b.add(Vector3::new(p(i) + jitter, p(j), p(k) - jitter), R, RHO)
                    .unwrap();
            }
        }
    }
    let d = Domain::periodic(Vector3::zeros(), Vector3::repeat(4.0 * 1.9e-3)).unwrap();
    let law = Linear {
        kn: KN,
        ks: 0.4 * KN,
        fric: 0.5,
        ..Default::default()
    };
    Solver::new(b, d, ContactTemplate::new(law), params).unwrap()
}

/// The smallest per-ball `√(m/K)` of the grid (s), from the automatic timestep at safety 1.
fn estimate() -> f64 {
    grid(SolverParams::default()).timestep()
}

fn fixed(dt: f64) -> SolverParams {
    SolverParams {
        timestep: Timestep::Fixed(dt),
        ..Default::default()
    }
}

#[test]
fn a_timestep_past_the_critical_one_is_stopped_naming_the_cycle_ball_and_timestep() {
    let est = estimate();
    for factor in [2.2, 2.5, 5.0, 30.0] {
        let dt = factor * est;
        let mut s = grid(fixed(dt));
        let e = s.cycle(20_000).expect_err("diverges");
        let SpecimenError::Diverged {
            cycle,
            ref at,
            timestep,
            ref why,
            ref knob,
        } = e
        else {
            panic!("{e}");
        };
        assert_eq!(timestep, dt);
        assert!(cycle < 20_000 && cycle == s.cycle_count(), "{cycle}");
        assert!(at.starts_with("ball "), "{at}");
        assert!(knob.contains("fixed timestep"), "{factor}: {knob}");
        let msg = e.to_string();
        assert!(
            msg.contains(&format!("cycle {cycle}")) && msg.contains("timestep") && !why.is_empty(),
            "{msg}"
        );
        println!("factor {factor}: stopped at cycle {cycle}: {why}");
    }
    // Just past the estimate the energy test trips first, while the state is still finite.
    let mut s = grid(fixed(2.2 * est));
    let e = s.cycle(20_000).unwrap_err();
    assert!(e.to_string().contains("kinetic energy"), "{e}");
    assert!(
        s.balls()
            .pos()
            .iter()
            .all(|p| p.iter().all(|x| x.is_finite()))
    );
}

#[test]
fn a_stable_run_is_never_stopped_and_its_energy_stays_in_the_budget() {
    // Safety 1 of the estimate, no damping: an undamped, stable assembly exchanges strain
    // and kinetic energy, K + U constant up to the leapfrog's O(Δt²) error.
    let mut s = grid(SolverParams::default());
    let u0 = s.contact_energies().strain + s.kinetic_energy();
    assert!(u0 > 0.0);
    s.cycle(20_000).expect("stable");
    let e = s.contact_energies().strain + s.kinetic_energy();
    assert!(
        s.kinetic_energy() <= specimens::guard::FACTOR * u0 && e < 2.0 * u0,
        "{e} vs {u0}"
    );
}

#[test]
fn boundary_power_is_force_times_velocity() {
    // One free ball pushed by an applied force F at velocity v: P = F·v. A fixed-velocity ball
    // pressing into a free one: P = −F_contact·v on the fixed one, so positive when it pushes.
    let mut b = Balls::new();
    b.add(Vector3::zeros(), R, RHO).unwrap();
    b.add(Vector3::new(1.9e-3, 0.0, 0.0), R, RHO).unwrap();
    let d = Domain::periodic(Vector3::repeat(-0.02), Vector3::repeat(0.02)).unwrap();
    let law = Linear {
        kn: KN,
        ..Default::default()
    };
    let mut s = Solver::new(b, d, ContactTemplate::new(law), fixed(1e-7)).unwrap();
    let v = 0.01;
    s.balls_mut().fixity_mut()[0] = Fixity::VELOCITY;
    s.balls_mut().vel_mut()[0] = Vector3::new(v, 0.0, 0.0);
    s.cycle(1).unwrap();
    // Overlap 0.1 mm (+ v·Δt): the contact pushes ball 0 back with kn·overlap along −x.
    let f0 = s.balls().force()[0].x;
    assert!(f0 < 0.0);
    let p = s.boundary_power();
    assert!(
        (p - (-f0 * v)).abs() <= 1e-12 * p.abs(),
        "{p} vs {}",
        -f0 * v
    );
    // Kinetic energy counts the free ball only.
    let v1 = s.balls().vel()[1];
    let m = s.balls().mass()[1];
    let i1 = s.balls().inertia()[1];
    let w1 = s.balls().spin()[1];
    let k = 0.5 * m * v1.norm_squared() + 0.5 * i1 * w1.norm_squared();
    assert!((s.kinetic_energy() - k).abs() <= 1e-12 * k.max(1e-300));
}

#[test]
fn a_non_finite_state_names_the_ball_and_what_is_not_finite() {
    let mut s = grid(SolverParams::default());
    s.balls_mut().vel_mut()[5].y = f64::NAN;
    let e = s.cycle(3).unwrap_err().to_string();
    assert!(
        e.contains("ball 5 (position not finite)") && e.contains("non-finite"),
        "{e}"
    );
}
