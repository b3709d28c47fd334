//! Kinematic walls and ball–facet contacts: closed-form statics and impacts, edge and vertex
//! normals, ball–facet deformability, a squeezed packing, checkpoints, VTK and thread-count
//! determinism.

use contact_api::{ContactModel, GapInterval, Method};
use models::{Linear, SoftBond};
use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use specimens::{
    Balls, Boundary, ContactTemplate, Domain, Solver, SolverParams, Timestep, Wall, distribute,
};
use std::f64::consts::PI;

const R: f64 = 1e-3;
const RHO: f64 = 2000.0;

fn linear(kn: f64, ks: f64) -> ContactTemplate<Linear> {
    ContactTemplate::new(Linear {
        kn,
        ks,
        ..Default::default()
    })
}

fn fixed(dt: f64) -> SolverParams {
    SolverParams {
        timestep: Timestep::Fixed(dt),
        ..Default::default()
    }
}

fn stop_box() -> Domain {
    Domain::new(
        Vector3::repeat(-0.05),
        Vector3::repeat(0.05),
        [Boundary::Stop; 3],
    )
    .unwrap()
}

fn one_ball(x: Vector3<f64>) -> Balls {
    let mut b = Balls::new();
    b.add(x, R, RHO).unwrap();
    b
}

fn mass(r: f64) -> f64 {
    RHO * 4.0 / 3.0 * PI * r.powi(3)
}

#[test]
fn ball_rests_on_a_floor_at_mg_over_kn_and_the_floor_carries_mg() {
    // Linear ball–facet deformability: kn = E*·π·r²/L with r = L = R, so kn = E*·π·R.
    let emod = 1e8;
    let kn = emod * PI * R;
    let m = mass(R);
    let g = Vector3::new(0.0, 0.0, -9.81);
    let dt = 0.1 * (m / kn).sqrt();
    let params = SolverParams {
        damping: 0.7,
        gravity: g,
        ..fixed(dt)
    };
    let mut s = Solver::new(
        one_ball(Vector3::new(0.0, 0.0, R)),
        stop_box(),
        linear(1e5, 0.0),
        params,
    )
    .unwrap();
    let floor =
        Wall::rectangle("floor", Vector3::zeros(), Vector3::z(), [2.0 * R, 2.0 * R]).unwrap();
    let tmpl = ContactTemplate::new(Linear::default())
        .with_method(Method::Deformability { emod, kratio: 2.5 });
    let w = s.add_wall(floor, tmpl).unwrap();
    assert_eq!(s.wall_contacts().len(), 1);
    assert!((s.wall_contacts().models()[0].kn - kn).abs() < 1e-12 * kn);
    let rep = s.solve(1e-9, 100_000).unwrap();
    assert!(rep.ratio <= 1e-9, "{rep:?}");
    let overlap = -s.wall_contacts().outputs()[0].gap;
    let expected = m * 9.81 / kn;
    assert!(
        (overlap - expected).abs() < 1e-6 * expected,
        "{overlap} vs {expected}"
    );
    // The reaction on the floor is the ball's weight, pointing down.
    let f = s.wall_force(w).unwrap();
    assert!((f - g * m).norm() < 1e-6 * m * 9.81, "{f:?}");
    // The normal points from the ball to the floor.
    assert!((s.wall_contacts().frames()[0].normal + Vector3::z()).norm() < 1e-12);
}

#[test]
fn the_automatic_timestep_adds_the_wall_stiffness() {
    // Ball 0 on the floor under ball 1; shear stiffness 0 so only translation limits the step:
    // Δt = √(m/(kn_bb + kn_wall)) for ball 0, which has both contacts along z.
    let mut b = Balls::new();
    b.add(Vector3::new(0.0, 0.0, R - 1e-7), R, RHO).unwrap();
    b.add(Vector3::new(0.0, 0.0, 3.0 * R - 2e-7), R, RHO)
        .unwrap();
    let (kbb, kw) = (1e5, 3e5);
    let mut s = Solver::new(b, stop_box(), linear(kbb, 0.0), SolverParams::default()).unwrap();
    let m = mass(R);
    assert!((s.timestep() - (m / kbb).sqrt()).abs() < 1e-12 * s.timestep());
    let floor = Wall::rectangle("floor", Vector3::zeros(), Vector3::z(), [R, R]).unwrap();
    s.add_wall(floor, linear(kw, 0.0)).unwrap();
    let expected = (m / (kbb + kw)).sqrt();
    assert!(
        (s.timestep() - expected).abs() < 1e-12 * expected,
        "{} vs {expected}",
        s.timestep()
    );
}

#[test]
fn a_ball_bounces_off_a_moving_wall_as_in_the_wall_frame() {
    // Wall x = 0 facing −x, moving at −W; ball approaching at +u. Elastic linear spring: in the
    // wall frame the ball comes in at u + W and leaves at the same speed, so it ends at
    // −(u + 2W); contact lasts half a period π√(m/kn); the largest overlap is (u + W)·√(m/kn).
    let (u, wv, kn) = (0.5, 0.3, 1e5);
    let m = mass(R);
    let t0 = (m / kn).sqrt();
    let dt = t0 / 200.0;
    let mut balls = one_ball(Vector3::new(-R - 1e-5, 0.0, 0.0));
    balls.vel_mut()[0] = Vector3::new(u, 0.0, 0.0);
    let mut s = Solver::new(balls, stop_box(), linear(kn, 0.0), fixed(dt)).unwrap();
    let wall = Wall::rectangle("w", Vector3::zeros(), -Vector3::x(), [5.0 * R, 5.0 * R]).unwrap();
    let w = s.add_wall(wall, linear(kn, 0.0)).unwrap();
    s.set_wall_velocity(w, Vector3::new(-wv, 0.0, 0.0)).unwrap();
    let (mut active, mut max_overlap, mut max_force) = (0u64, 0.0f64, 0.0f64);
    for _ in 0..2000 {
        s.step().unwrap();
        if let Some(o) = s.wall_contacts().outputs().first()
            && o.active
        {
            active += 1;
            max_overlap = max_overlap.max(-o.gap);
            max_force = max_force.max(s.wall_force(w).unwrap().x);
        }
    }
    let v = s.balls().vel()[0];
    let expected = -(u + 2.0 * wv);
    assert!((v.x - expected).abs() < 1e-3 * expected.abs(), "{v:?}");
    assert!(v.y.abs() < 1e-15 && v.z.abs() < 1e-15);
    let duration = active as f64 * dt;
    assert!(
        (duration - PI * t0).abs() <= 2.0 * dt,
        "{duration} vs {}",
        PI * t0
    );
    let peak = (u + wv) * t0;
    assert!(
        (max_overlap - peak).abs() < 1e-3 * peak,
        "{max_overlap} vs {peak}"
    );
    // The wall is pushed along +x (away from the ball) by kn·overlap at the peak.
    assert!((max_force - kn * peak).abs() < 2e-3 * kn * peak);
    // The wall moved exactly −W per unit time.
    let t = s.time();
    assert!((s.walls()[w].translation().x + wv * t).abs() < 1e-12 * wv * t);
}

#[test]
fn a_wall_approaching_from_beyond_the_skin_is_detected_in_time() {
    // The ball is at rest, so only the wall's own displacement can trigger the rebuild that
    // finds the contact: without it the wall would pass the ball. Elastic: the ball leaves at
    // 2W (the wall frame reflection).
    let (wv, kn) = (0.5, 1e5);
    let m = mass(R);
    let dt = (m / kn).sqrt() / 200.0;
    let mut s = Solver::new(
        one_ball(Vector3::zeros()),
        stop_box(),
        linear(kn, 0.0),
        fixed(dt),
    )
    .unwrap();
    let gap0 = 10.0 * s.skin();
    let wall = Wall::rectangle(
        "w",
        Vector3::new(R + gap0, 0.0, 0.0),
        -Vector3::x(),
        [5.0 * R, 5.0 * R],
    )
    .unwrap();
    let w = s.add_wall(wall, linear(kn, 0.0)).unwrap();
    assert_eq!(s.wall_contacts().len(), 0);
    s.set_wall_velocity(w, Vector3::new(-wv, 0.0, 0.0)).unwrap();
    let rebuilds = s.rebuild_count();
    let cycles = (gap0 / wv / dt) as u64 + 2000;
    s.cycle(cycles).unwrap();
    assert!(s.rebuild_count() >= rebuilds + 9, "{}", s.rebuild_count());
    let v = s.balls().vel()[0].x;
    assert!((v + 2.0 * wv).abs() < 1e-3 * 2.0 * wv, "{v}");
}

#[test]
fn wall_contact_history_survives_rebuilds() {
    let mut s = floor_scene(8);
    s.cycle(100).unwrap();
    let before = s.wall_contacts().clone();
    s.rebuild().unwrap();
    let after = s.wall_contacts();
    let mut matched = 0;
    for (c, k) in before.keys().iter().enumerate() {
        if let Ok(j) = after.keys().binary_search(k) {
            assert_eq!(before.states()[c], after.states()[j]);
            assert_eq!(before.frames()[c], after.frames()[j]);
            matched += 1;
        } else {
            assert!(
                !before.outputs()[c].active,
                "an active wall contact was dropped"
            );
        }
    }
    assert!(matched > 300 && before.active_count() == after.active_count());
    // Rolling and sliding balls: stored shear forces, turned with their frames.
    let sheared = (0..after.len())
        .filter(|&c| after.outputs()[c].active)
        .filter(|&c| after.states()[c].force.y != 0.0 || after.states()[c].force.z != 0.0)
        .count();
    assert!(sheared > 30, "{sheared} of {}", after.active_count());
}

#[test]
fn edge_and_vertex_contacts_push_along_the_oblique_normal() {
    let kn = 1e5;
    let delta = 1e-5;
    // Floor of half size 2R; a ball beyond the edge x = 2R (at 45° above it) and one beyond the
    // corner (2R, 2R) (along the body diagonal), both overlapping the edge/corner by δ.
    let d = R - delta;
    let edge_dir = Vector3::new(1.0, 0.0, 1.0).normalize();
    let corner_dir = Vector3::new(1.0, 1.0, 1.0).normalize();
    for (point, dir) in [
        (Vector3::new(2.0 * R, 0.3 * R, 0.0), edge_dir),
        (Vector3::new(2.0 * R, 2.0 * R, 0.0), corner_dir),
    ] {
        let x = point + dir * d;
        let mut s = Solver::new(one_ball(x), stop_box(), linear(kn, 0.0), fixed(1e-7)).unwrap();
        let floor =
            Wall::rectangle("floor", Vector3::zeros(), Vector3::z(), [2.0 * R, 2.0 * R]).unwrap();
        s.add_wall(floor, linear(kn, 0.0)).unwrap();
        let c = s.wall_contacts();
        assert_eq!(c.len(), 1);
        let n = c.frames()[0].normal;
        assert!((n + dir).norm() < 1e-12, "{n:?} vs {:?}", -dir);
        let o = c.outputs()[0];
        assert!((o.gap + delta).abs() < 1e-15);
        // Compression pushes the ball away from the edge/corner: F = kn·δ along dir.
        assert!((o.force - dir * (kn * delta)).norm() < 1e-9 * kn * delta);
        assert!((s.balls().force()[0] - o.force).norm() < 1e-15);
        // Contact point: the middle of the overlap, R − δ/2 from the centre.
        assert!((o.point - (x - dir * (R - 0.5 * delta))).norm() < 1e-15);
        // Lever arm along n: no torque from a normal force.
        assert!(o.torque.norm() < 1e-15 * kn * delta * R);
    }
    // Below the plane the facet is not seen (one-sided), even overlapping the edge.
    let x = Vector3::new(2.0 * R, 0.0, 0.0) + Vector3::new(1.0, 0.0, -1.0).normalize() * d;
    let mut s = Solver::new(one_ball(x), stop_box(), linear(kn, 0.0), fixed(1e-7)).unwrap();
    let floor =
        Wall::rectangle("floor", Vector3::zeros(), Vector3::z(), [2.0 * R, 2.0 * R]).unwrap();
    s.add_wall(floor, linear(kn, 0.0)).unwrap();
    assert_eq!(s.wall_contacts().len(), 0);
}

#[test]
fn spinning_ball_on_a_floor_gets_friction_against_the_slip() {
    // Contact-point velocity of a ball spinning about y on a fixed floor: v_c = ω×(−R ẑ) =
    // −ωR x̂ for ω = ω ŷ. The floor drags the contact point back: shear force +x on the ball
    // after one step, ks·ωR·Δt.
    let (kn, ks, w) = (1e5, 4e4, 10.0);
    let dt = 1e-7;
    let mut balls = one_ball(Vector3::new(0.0, 0.0, R - 1e-6));
    balls.spin_mut()[0] = Vector3::new(0.0, w, 0.0);
    let mut s = Solver::new(balls, stop_box(), linear(kn, ks), fixed(dt)).unwrap();
    let floor = Wall::rectangle("floor", Vector3::zeros(), Vector3::z(), [R, R]).unwrap();
    let law = ContactTemplate::new(Linear {
        kn,
        ks,
        fric: 1.0,
        ..Default::default()
    });
    s.add_wall(floor, law).unwrap();
    s.step().unwrap();
    let o = s.wall_contacts().outputs()[0];
    let arm = R + 0.5 * o.gap;
    let expected = ks * w * arm * dt;
    assert!(
        (o.force.x - expected).abs() < 1e-6 * expected,
        "{:?}",
        o.force
    );
    // The shear force opposes the spin: torque about y is negative.
    assert!(o.torque.y < 0.0);
    let mut balls = one_ball(Vector3::new(0.0, 0.0, R - 1e-6));
    balls.spin_mut()[0] = Vector3::new(0.0, w, 0.0);
    let mut s2 = Solver::new(balls, stop_box(), linear(kn, ks), fixed(dt)).unwrap();
    let floor = Wall::rectangle("floor", Vector3::zeros(), Vector3::z(), [R, R]).unwrap();
    let law = ContactTemplate::new(Linear {
        kn,
        ks,
        fric: 1.0,
        ..Default::default()
    });
    let w2 = s2.add_wall(floor, law).unwrap();
    // A moving floor adds its velocity: a floor at −ω·a·x̂ cancels the slip.
    let v_floor = -w * (R - 0.5e-6);
    s2.set_wall_velocity(w2, Vector3::new(v_floor, 0.0, 0.0))
        .unwrap();
    s2.step().unwrap();
    let o2 = s2.wall_contacts().outputs()[0];
    // Residual: the lever arm shrank by 6e-11 m during the step (the ball settles), 6e-5 of it.
    assert!(o2.force.x.abs() < 1e-4 * expected, "{:?}", o2.force);
}

#[test]
fn soft_bond_ball_facet_deformability_and_section() {
    // Soft-bond ball–facet: L = R_ball, R̄ = λ·R_ball, kn = E*/L, ks = kn/κ*; unbonded
    // compression F = kn·A·δ with A = π·R̄².
    let (emod, kratio, lambda, delta) = (50e9, 2.5, 0.8, 1e-8);
    let tmpl = ContactTemplate::new(SoftBond {
        rmul: lambda,
        fric: 0.5,
        ..Default::default()
    })
    .with_method(Method::Deformability { emod, kratio });
    let mut s = Solver::new(
        one_ball(Vector3::new(0.0, 0.0, R - delta)),
        stop_box(),
        tmpl.clone(),
        fixed(1e-8),
    )
    .unwrap();
    let floor = Wall::rectangle("floor", Vector3::zeros(), Vector3::z(), [R, R]).unwrap();
    let w = s.add_wall(floor, tmpl).unwrap();
    let c = s.wall_contacts();
    let m = &c.models()[0];
    let kn = emod / R;
    assert!((m.kn - kn).abs() < 1e-12 * kn, "{}", m.kn);
    assert!((m.ks - kn / kratio).abs() < 1e-12 * kn);
    let g = c.contact_geometry(0, s.balls().radius()).unwrap();
    assert_eq!(g.ends, contact_api::ContactEnds::BallFacet { r: R });
    let sec = m.section(&g);
    assert!((sec.radius - lambda * R).abs() < 1e-18);
    let area = PI * (lambda * R).powi(2);
    let f = kn * area * delta;
    let got = s.wall_force(w).unwrap();
    assert!((got.z + f).abs() < 1e-6 * f, "{got:?} vs {f}");
    assert!(got.x.abs() < 1e-12 * f && got.y.abs() < 1e-12 * f);
    assert_eq!(s.wall_bond_counts()[0], 1);
    assert_eq!(s.bond_counts().iter().sum::<usize>(), 0);
}

#[test]
fn sphere_stress_of_a_ball_between_two_platens_is_closed_form() {
    // One ball pressed by δ into a floor and a lid; the sphere (radius 2R) holds the whole ball,
    // so 1 − n = V_b/V_sphere and σ_zz = Σ (x_c − x_b)_z·F_z / V_sphere = −2·(R − δ/2)·kn·δ/V.
    let (kn, delta) = (1e5, 1e-6);
    let mut s = Solver::new(
        one_ball(Vector3::zeros()),
        stop_box(),
        linear(kn, 0.0),
        fixed(1e-8),
    )
    .unwrap();
    let lo = Wall::rectangle(
        "bottom",
        Vector3::new(0.0, 0.0, -R + delta),
        Vector3::z(),
        [R, R],
    )
    .unwrap();
    let hi = Wall::rectangle(
        "top",
        Vector3::new(0.0, 0.0, R - delta),
        -Vector3::z(),
        [R, R],
    )
    .unwrap();
    let b = s.add_wall(lo, linear(kn, 0.0)).unwrap();
    let t = s.add_wall(hi, linear(kn, 0.0)).unwrap();
    assert_eq!(s.wall_id("top"), Some(t));
    let (sig, _) = s.sphere_stress(Vector3::zeros(), 2.0 * R).unwrap();
    let v = 4.0 / 3.0 * PI * (2.0 * R).powi(3);
    let expected = -2.0 * (R - 0.5 * delta) * kn * delta / v;
    assert!(
        (sig[(2, 2)] - expected).abs() < 1e-9 * expected.abs(),
        "{sig}"
    );
    assert!(sig[(0, 0)].abs() < 1e-12 * expected.abs());
    // Equal and opposite platen forces; the ball is in balance; the cell stress ignores walls.
    let (fb, ft) = (s.wall_force(b).unwrap(), s.wall_force(t).unwrap());
    assert!((fb.z + kn * delta).abs() < 1e-9 * kn * delta);
    assert_eq!(fb, -ft);
    assert!(s.balls().force()[0].norm() < 1e-12 * kn * delta);
    assert_eq!(s.cell_stress(), nalgebra::Matrix3::zeros());
    // The average ratio counts the wall contacts in the denominator: 0/(2·kn·δ) = 0 here.
    assert!(s.average_ratio() < 1e-12);
}

/// A brick-like packing: random radii, periodic in x and y, between a floor and a lid that
/// cover the whole periodic width; soft-bond unbonded everywhere (ball–ball and ball–wall).
fn squeeze_scene(seed: u64) -> (Solver<SoftBond>, usize, usize) {
    let half = 2.5e-3;
    let domain = Domain::new(
        Vector3::new(-half, -half, -2.0 * half),
        Vector3::new(half, half, 2.0 * half),
        [Boundary::Periodic, Boundary::Periodic, Boundary::Stop],
    )
    .unwrap();
    let mut rng = Pcg64::seed_from_u64(seed);
    let balls = distribute(&domain, 0.42, 0.35e-3, 0.55e-3, RHO, &mut rng).unwrap();
    let tmpl = ContactTemplate::new(SoftBond {
        fric: 0.5,
        ..Default::default()
    })
    .with_method(Method::Deformability {
        emod: 1e8,
        kratio: 2.5,
    });
    let params = SolverParams {
        damping: 0.7,
        timestep: Timestep::Auto {
            safety: 0.8,
            interval: 1,
        },
        seed,
        ..Default::default()
    };
    let mut s = Solver::new(balls, domain, tmpl.clone(), params).unwrap();
    // Platens 1.25× the periodic width (the box covers the rest), just outside the balls.
    let zmin = (0..s.balls().len())
        .map(|k| s.balls().pos()[k].z - s.balls().radius()[k])
        .fold(f64::INFINITY, f64::min);
    let zmax = (0..s.balls().len())
        .map(|k| s.balls().pos()[k].z + s.balls().radius()[k])
        .fold(f64::NEG_INFINITY, f64::max);
    let size = [1.25 * half, 1.25 * half];
    let bottom =
        Wall::rectangle("bottom", Vector3::new(0.0, 0.0, zmin), Vector3::z(), size).unwrap();
    let top = Wall::rectangle("top", Vector3::new(0.0, 0.0, zmax), -Vector3::z(), size).unwrap();
    let b = s.add_wall(bottom, tmpl.clone()).unwrap();
    let t = s.add_wall(top, tmpl).unwrap();
    (s, b, t)
}

#[test]
fn a_packing_squeezed_between_platens_balances_and_the_sphere_stress_matches() {
    let (mut s, b, t) = squeeze_scene(21);
    // Relax the random placement between the fixed platens, then squeeze at ±v.
    s.run(
        &specimens::RunOptions {
            max_cycles: 1500,
            calm_every: Some(100),
            ratio_limit: None,
        },
        |_| std::ops::ControlFlow::Continue(()),
    )
    .unwrap();
    let v = 0.05;
    s.set_wall_velocity(b, Vector3::new(0.0, 0.0, v)).unwrap();
    s.set_wall_velocity(t, Vector3::new(0.0, 0.0, -v)).unwrap();
    s.cycle(1500).unwrap();
    s.set_wall_velocity(b, Vector3::zeros()).unwrap();
    s.set_wall_velocity(t, Vector3::zeros()).unwrap();
    let rep = s.solve(1e-5, 40_000).unwrap();
    assert!(rep.ratio <= 1e-5, "{rep:?}");
    let (fb, ft) = (s.wall_force(b).unwrap(), s.wall_force(t).unwrap());
    assert!(fb.z < 0.0 && ft.z > 0.0, "{fb:?} {ft:?}");
    // Equilibrium (no gravity): the two platen forces are equal and opposite, to the ratio.
    assert!((fb + ft).norm() < 1e-3 * fb.z.abs(), "{fb:?} {ft:?}");
    // Axial stress from the platens: −F/A with A the periodic cross-section; the sphere (about
    // 60 balls) agrees within 5 % (1.3 % measured).
    let area = s.domain().lengths().x * s.domain().lengths().y;
    let sigma_wall = -0.5 * (ft.z - fb.z) / area;
    let zc = 0.5 * (s.walls()[b].centroid().z + s.walls()[t].centroid().z);
    let radius = 0.9 * 0.5 * s.domain().lengths().x;
    let (sig, _) = s.sphere_stress(Vector3::new(0.0, 0.0, zc), radius).unwrap();
    assert!(sig[(2, 2)] < 0.0);
    assert!(
        (sig[(2, 2)] / sigma_wall - 1.0).abs() < 0.05,
        "sphere {} vs platens {sigma_wall}",
        sig[(2, 2)]
    );
    assert!(s.wall_contacts().active_count() > 10);
}

fn bits(s: &Solver<Linear>) -> Vec<u64> {
    let b = s.balls();
    let mut v: Vec<u64> = Vec::new();
    for k in 0..b.len() {
        for x in [
            b.pos()[k],
            b.vel()[k],
            b.spin()[k],
            b.force()[k],
            b.moment()[k],
        ] {
            v.extend(x.iter().map(|c| c.to_bits()));
        }
    }
    for st in s.contacts().states() {
        v.extend(st.force.iter().map(|c| c.to_bits()));
    }
    for st in s.wall_contacts().states() {
        v.extend(st.force.iter().map(|c| c.to_bits()));
    }
    for w in 0..s.walls().len() {
        v.extend(s.wall_force(w).unwrap().iter().map(|c| c.to_bits()));
        for x in s.walls()[w].vertices() {
            v.extend(x.iter().map(|c| c.to_bits()));
        }
    }
    v.push(s.timestep().to_bits());
    v
}

/// Two layers of balls on a floor under gravity, periodic in x and y, a lid coming down:
/// several hundred ball–facet contacts, so the wall loop splits into several tasks.
fn floor_scene(seed: u64) -> Solver<Linear> {
    let r0 = 0.5e-3;
    let n = 16;
    let w = n as f64 * 2.0 * r0;
    let domain = Domain::new(
        Vector3::new(0.0, 0.0, -2e-3),
        Vector3::new(w, w, 6e-3),
        [Boundary::Periodic, Boundary::Periodic, Boundary::Stop],
    )
    .unwrap();
    let mut rng = Pcg64::seed_from_u64(seed);
    let mut balls = Balls::new();
    for layer in 0..2 {
        for i in 0..n {
            for j in 0..n {
                let r = r0 * rng.random_range(0.8..1.0);
                let jx = rng.random_range(-0.1..0.1) * r0;
                let jy = rng.random_range(-0.1..0.1) * r0;
                let z = if layer == 0 {
                    r - rng.random_range(0.0..0.02) * r0
                } else {
                    3.0 * r0
                };
                let x = Vector3::new(
                    (2 * i + 1) as f64 * r0 + jx,
                    (2 * j + 1) as f64 * r0 + jy,
                    z,
                );
                balls.add(x, r, RHO).unwrap();
            }
        }
    }
    for (i, v) in balls.vel_mut().iter_mut().enumerate() {
        *v = Vector3::new((i % 5) as f64 - 2.0, (i % 3) as f64 - 1.0, 0.0) * 1e-2;
    }
    let params = SolverParams {
        timestep: Timestep::Auto {
            safety: 0.8,
            interval: 1,
        },
        gravity: Vector3::new(0.0, 0.0, -9.81),
        seed,
        ..Default::default()
    };
    let law = ContactTemplate::new(Linear {
        fric: 0.5,
        ..Default::default()
    })
    .with_method(Method::Deformability {
        emod: 1e8,
        kratio: 2.5,
    });
    let mut s = Solver::new(balls, domain, law.clone(), params).unwrap();
    let c = Vector3::new(0.5 * w, 0.5 * w, 0.0);
    let floor = Wall::rectangle("floor", c, Vector3::z(), [0.5 * w, 0.5 * w]).unwrap();
    let lid = Wall::rectangle(
        "lid",
        c + Vector3::new(0.0, 0.0, 3.95 * r0),
        -Vector3::z(),
        [0.5 * w, 0.5 * w],
    )
    .unwrap();
    s.add_wall(floor, law.clone()).unwrap();
    let l = s.add_wall(lid, law).unwrap();
    s.set_wall_velocity(l, Vector3::new(0.0, 0.0, -0.2))
        .unwrap();
    s
}

#[test]
fn restored_run_with_walls_continues_bit_identically() {
    let mut a = floor_scene(5);
    a.cycle(100).unwrap();
    let dir = std::env::temp_dir().join(format!("bondlab-walls-ck-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("state.ck");
    a.save(&path).unwrap();
    let mut b = Solver::<Linear>::load(&path).unwrap();
    assert_eq!(bits(&a), bits(&b));
    let r0 = a.rebuild_count();
    a.cycle(200).unwrap();
    b.cycle(200).unwrap();
    assert!(a.rebuild_count() > r0 + 1, "{}", a.rebuild_count());
    assert!(a.walls()[1].translation().z < -1e-5);
    assert_eq!(bits(&a), bits(&b));
    // An old-format file (version 1) is rejected with a message naming the versions: the
    // version is the postcard varint right after the 8 magic bytes.
    let mut bytes = std::fs::read(&path).unwrap();
    assert_eq!(bytes[8], specimens::checkpoint::FORMAT_VERSION as u8);
    bytes[8] = 1;
    let e = Solver::<Linear>::from_checkpoint_bytes(&bytes, &path)
        .err()
        .unwrap();
    assert!(e.to_string().contains("format version 1"), "{e}");
    let current = format!("version {}", specimens::checkpoint::FORMAT_VERSION);
    assert!(e.to_string().contains(&current), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn results_with_walls_do_not_depend_on_the_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut s = floor_scene(11);
            s.cycle(150).unwrap();
            assert!(s.wall_contacts().len() > 300, "{}", s.wall_contacts().len());
            let sphere = s
                .sphere_stress(Vector3::new(4e-3, 4e-3, 1e-3), 3e-3)
                .unwrap()
                .0;
            (bits(&s), s.average_ratio(), sphere)
        })
    };
    let one = run(1);
    let two = run(2);
    assert_eq!(one.0, two.0);
    assert_eq!(one.1.to_bits(), two.1.to_bits());
    assert_eq!(one.2, two.2);
}

#[test]
fn walls_vtu_round_trips_and_facet_forces_sum_to_the_wall_force() {
    let mut s = floor_scene(2);
    s.cycle(30).unwrap();
    let dir = std::env::temp_dir().join(format!("bondlab-walls-vtk-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("walls.vtu");
    specimens::vtk::write_walls_vtu(&s, &path).unwrap();
    let c = specimens::vtk::read_vtu(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(c.n_cells, 4);
    assert_eq!(c.n_points, 12);
    assert_eq!(c.array("wall").unwrap(), &[0.0, 0.0, 1.0, 1.0]);
    let vel = c.array("velocity").unwrap();
    assert_eq!(vel[3 * 2 + 2], -0.2);
    assert_eq!(vel[2], 0.0);
    let force = c.array("force").unwrap();
    for w in 0..2 {
        let total = s.wall_force(w).unwrap();
        let sum: Vector3<f64> = (0..2)
            .map(|f| {
                let k = 3 * (2 * w + f);
                Vector3::new(force[k], force[k + 1], force[k + 2])
            })
            .sum();
        assert!(
            (sum - total).norm() <= 1e-12 * total.norm(),
            "{sum:?} {total:?}"
        );
        assert!(total.norm() > 0.0);
    }
    // The floor carries roughly the weight of the bottom layer plus what the lid adds; it
    // pushes down (the balls press on it).
    assert!(s.wall_force(0).unwrap().z < 0.0);
    let pts = c.array("points").unwrap();
    let v0 = s.walls()[1].facet_vertices(0)[0];
    assert_eq!(&pts[18..21], &[v0.x, v0.y, v0.z]);
    let normal = c.array("normal").unwrap();
    assert_eq!(&normal[6..9], &[0.0, 0.0, -1.0]);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn replacing_the_model_carries_walls_and_their_contacts_over() {
    let mut s = floor_scene(4);
    s.cycle(20).unwrap();
    let n_wall = s.wall_contacts().len();
    let keys = s.wall_contacts().keys().to_vec();
    let lid_z = s.walls()[1].centroid().z;
    let tmpl = ContactTemplate::new(SoftBond {
        fric: 0.5,
        ..Default::default()
    })
    .with_method(Method::Deformability {
        emod: 1e9,
        kratio: 2.5,
    });
    let mut sb = s.replace_model(tmpl.clone()).unwrap();
    assert_eq!(sb.walls().len(), 2);
    assert_eq!(sb.walls()[1].centroid().z, lid_z);
    assert_eq!(sb.walls()[1].velocity().z, -0.2);
    assert_eq!(sb.wall_contacts().len(), n_wall);
    assert_eq!(sb.wall_contacts().keys(), &keys[..]);
    assert_eq!(sb.wall_contacts().template(1), Some(&tmpl));
    let r = sb.balls().radius()[keys[0][0] as usize];
    assert!((sb.wall_contacts().models()[0].kn - 1e9 / r).abs() < 1e-6 * 1e9 / r);
    // Ball–ball bonding leaves the wall contacts unbonded; the wall method is separate.
    sb.apply_method(
        &Method::Bond {
            gap: GapInterval::up_to(0.0),
        },
        GapInterval::up_to(0.0),
    )
    .unwrap();
    assert_eq!(sb.wall_bond_counts()[1], 0);
    sb.refresh_forces(true);
    sb.recompute_timestep().unwrap();
    sb.cycle(20).unwrap();
    assert!(sb.wall_force(0).unwrap().z < 0.0);
}

#[test]
fn bad_wall_input_is_an_error() {
    let mut s = Solver::new(
        one_ball(Vector3::zeros()),
        stop_box(),
        linear(1e5, 0.0),
        fixed(1e-7),
    )
    .unwrap();
    let w = Wall::rectangle("a", Vector3::new(0.0, 0.0, -R), Vector3::z(), [R, R]).unwrap();
    s.add_wall(w.clone(), linear(1e5, 0.0)).unwrap();
    let e = s.add_wall(w, linear(1e5, 0.0)).unwrap_err();
    assert!(e.to_string().contains("wall name"), "{e}");
    let e = s.wall_force(3).unwrap_err();
    assert!(e.to_string().contains("wall index"), "{e}");
    assert!(
        s.set_wall_velocity(0, Vector3::new(f64::NAN, 0.0, 0.0))
            .is_err()
    );
    assert!(s.set_wall_velocity(1, Vector3::zeros()).is_err());
    let bad = ContactTemplate::new(Linear {
        kn: -1.0,
        ..Default::default()
    });
    let w2 = Wall::rectangle("b", Vector3::zeros(), Vector3::x(), [R, R]).unwrap();
    assert!(s.add_wall(w2.clone(), bad.clone()).is_err());
    assert!(s.set_wall_template(0, bad).is_err());
    assert_eq!(s.walls().len(), 1);
    assert!(
        s.wall_mut(0)
            .unwrap()
            .translate(Vector3::new(0.0, f64::INFINITY, 0.0))
            .is_err()
    );
    let _ = Linear::NAME;
}
