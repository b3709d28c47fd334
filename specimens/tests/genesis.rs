use specimens::{BrickParams, brick_genesis};
use std::time::Instant;

#[test]
fn small_brick_reaches_the_isotropic_state() {
    let p = BrickParams {
        resolution: 5.0,
        ..Default::default()
    };
    let t = Instant::now();
    let (s, r) = brick_genesis(&p).expect("genesis");
    let wall = t.elapsed().as_secs_f64();
    eprintln!(
        "res 5: {} balls, relax {} + servo {} cycles, {:.2} s, stress diag [{:.4e} {:.4e} {:.4e}], ratio {:.2e}, porosity {:.4}, coordination {:.3}, dt {:.3e}, rebuilds {}",
        r.balls,
        r.relax_cycles,
        r.servo_cycles,
        wall,
        r.stress[(0, 0)],
        r.stress[(1, 1)],
        r.stress[(2, 2)],
        r.ratio,
        r.porosity,
        r.coordination,
        s.timestep(),
        s.rebuild_count()
    );
    for k in 0..3 {
        let rel = (r.stress[(k, k)] + 1e5).abs() / 1e5;
        assert!(rel <= 1e-2, "component {k}: {}", r.stress[(k, k)]);
    }
    assert!(r.ratio <= 1e-3);
    assert_eq!(s.domain().strain_rate(), nalgebra::Vector3::zeros());
}
