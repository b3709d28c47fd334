//! Contact kinematics, persistence, conservation, checkpoints and thread-count determinism.

use contact_api::ContactModel;
use models::{Linear, NormalUpdate};
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_pcg::Pcg64;
use specimens::genesis::genesis_template;
use specimens::{
    Balls, Boundary, BrickParams, ContactTemplate, Domain, Fixity, Solver, SolverParams, Timestep,
    distribute,
};

const R: f64 = 1e-3;

fn linear(kn: f64, ks: f64, fric: f64) -> ContactTemplate<Linear> {
    ContactTemplate::new(Linear {
        kn,
        ks,
        fric,
        ..Default::default()
    })
}

fn fixed(dt: f64) -> SolverParams {
    SolverParams {
        timestep: Timestep::Fixed(dt),
        ..Default::default()
    }
}

fn big_box() -> Domain {
    Domain::periodic(Vector3::repeat(-0.05), Vector3::repeat(0.05)).unwrap()
}

fn pair(x2: Vector3<f64>) -> Balls {
    let mut b = Balls::new();
    b.add(Vector3::zeros(), R, 2000.0).unwrap();
    b.add(x2, R, 2000.0).unwrap();
    b
}

#[test]
fn overlapping_pair_repels_with_kn_times_overlap_and_compressive_stress() {
    let delta = 1e-5;
    let s = Solver::new(
        pair(Vector3::new(2.0 * R - delta, 0.0, 0.0)),
        big_box(),
        linear(1e5, 4e4, 0.5),
        fixed(1e-7),
    )
    .unwrap();
    let f = s.balls().force();
    assert!((f[0].x + 1e5 * delta).abs() < 1e-9, "{:?}", f[0]);
    assert!((f[1].x - 1e5 * delta).abs() < 1e-9);
    let sigma = s.cell_stress();
    let expected = -1e5 * delta * (2.0 * R - delta) / s.domain().volume();
    assert!((sigma[(0, 0)] - expected).abs() < 1e-9 * expected.abs());
    assert!(sigma[(1, 1)].abs() < 1e-12 && s.coordination_number() == 1.0);
}

#[test]
fn tangential_motion_gives_shear_force_and_lever_arm_torques() {
    let delta = 1e-5;
    let ks = 4e4;
    let dt = 1e-7;
    let mut balls = pair(Vector3::new(2.0 * R - delta, 0.0, 0.0));
    balls.fixity_mut()[0] = Fixity::ALL;
    balls.fixity_mut()[1] = Fixity::ALL;
    balls.vel_mut()[1] = Vector3::new(0.0, 0.01, 0.0);
    let mut s = Solver::new(balls, big_box(), linear(1e5, ks, 10.0), fixed(dt)).unwrap();
    s.step().unwrap();
    let o = s.contacts().outputs()[0];
    // End 2 moved +y relative to end 1: end 1 is dragged along +y (t1 = +y here). The global
    // force also has a tiny y part from the turned normal, so check the local shear force.
    let fs = ks * 0.01 * dt;
    let local = s.contacts().states()[0].force;
    assert!((s.contacts().frame(0).t1 - Vector3::y()).norm() < 1e-6);
    assert!((local.y - fs).abs() < 1e-9 * fs, "{local:?}");
    let a = R - 0.5 * delta;
    assert!(
        (o.torque1.z - a * fs).abs() < 1e-6 * a * fs,
        "{:?}",
        o.torque1
    );
    assert!(
        (o.torque2.z - a * fs).abs() < 1e-6 * a * fs,
        "{:?}",
        o.torque2
    );
    // Spin of ball 1 about z moves its contact point +y: end 2 sees the opposite relative slip.
    let mut balls = pair(Vector3::new(2.0 * R - delta, 0.0, 0.0));
    balls.fixity_mut()[0] = Fixity::ALL;
    balls.fixity_mut()[1] = Fixity::ALL;
    balls.spin_mut()[0] = Vector3::new(0.0, 0.0, 10.0);
    let mut s = Solver::new(balls, big_box(), linear(1e5, ks, 10.0), fixed(dt)).unwrap();
    s.step().unwrap();
    let fs = -ks * 10.0 * a * dt;
    let local = s.contacts().states()[0].force;
    assert!((local.y - fs).abs() < 1e-6 * fs.abs(), "{local:?}");
}

#[test]
fn periodic_image_velocity_from_the_strain_rate_reaches_the_contact() {
    let l = 0.01;
    let d = Domain::periodic(Vector3::zeros(), Vector3::repeat(l)).unwrap();
    let mut b = Balls::new();
    b.add(Vector3::new(l - 0.9 * R, 0.005, 0.005), R, 2000.0)
        .unwrap();
    b.add(Vector3::new(0.9 * R, 0.005, 0.005), R, 2000.0)
        .unwrap();
    let kn = 1e5;
    let tmpl = ContactTemplate::new(Linear {
        kn,
        ks: 0.0,
        mode: NormalUpdate::Incremental,
        ..Default::default()
    });
    let dt = 1e-7;
    let mut s = Solver::new(b, d, tmpl, fixed(dt)).unwrap();
    assert_eq!(s.contacts().len(), 1);
    let rate = -2.0;
    s.domain_mut()
        .set_strain_rate(Vector3::new(rate, 0.0, 0.0))
        .unwrap();
    s.step().unwrap();
    let o = s.contacts().outputs()[0];
    // Ball 2's image sits at +L: it approaches at ε̇·L, so the incremental normal force is
    // kn·ε̇·L·dt on ball 1 along +x... as a compression: force on ball 1 points away (−x).
    let expected = kn * rate * s.domain().lengths().x * dt;
    assert!(
        (o.force.x - expected).abs() < 1e-9 * expected.abs(),
        "{:?} vs {expected}",
        o.force
    );
    assert!(o.branch.x > 0.0 && o.branch.x < 2.0 * R);
}

fn random_scene(seed: u64, n_target_res: f64) -> Solver<Linear> {
    let p = BrickParams {
        resolution: n_target_res,
        ..Default::default()
    };
    let domain = p.domain().unwrap();
    let (rmin, rmax) = p.radii();
    let mut rng = Pcg64::seed_from_u64(seed);
    let mut balls = distribute(&domain, 0.45, rmin, rmax, 2000.0, &mut rng).unwrap();
    for (i, v) in balls.vel_mut().iter_mut().enumerate() {
        *v = Vector3::new(
            (i % 7) as f64 - 3.0,
            (i % 5) as f64 - 2.0,
            (i % 3) as f64 - 1.0,
        ) * 1e-2;
    }
    let params = SolverParams {
        damping: 0.0,
        timestep: Timestep::Auto {
            safety: 0.8,
            interval: 1,
        },
        seed,
        ..Default::default()
    };
    let mut tmpl = genesis_template(&p);
    tmpl.model.fric = 0.5;
    Solver::new(balls, domain, tmpl, params).unwrap()
}

#[test]
fn contact_forces_balance_and_history_survives_rebuilds() {
    let mut s = random_scene(3, 4.0);
    s.domain_mut()
        .set_strain_rate(Vector3::new(-1.0, -1.0, -1.0))
        .unwrap();
    s.cycle(300).unwrap();
    assert!(s.rebuild_count() > 1);
    // Action–reaction: the contact forces sum to zero (no gravity, no applied loads).
    let total: Vector3<f64> = s.balls().force().iter().sum();
    let scale: f64 = s.contacts().outputs().iter().map(|o| o.force.norm()).sum();
    assert!(total.norm() < 1e-12 * scale, "{total:?} vs {scale}");
    // A forced rebuild keeps every contact's history.
    let before = s.contacts().clone();
    s.rebuild().unwrap();
    let after = s.contacts();
    let mut matched = 0;
    for (c, p) in before.pairs().iter().enumerate() {
        if let Ok(k) = after.pairs().binary_search(p) {
            assert_eq!(before.states()[c], after.states()[k]);
            assert_eq!(before.frame(c), after.frame(k));
            matched += 1;
        } else {
            assert!(!before.outputs()[c].active, "an active contact was dropped");
        }
    }
    assert!(matched > 0 && before.active_count() == after.active_count());
    let sheared = after.states().iter().filter(|st| st.force.y != 0.0).count();
    assert!(sheared > 0);
}

#[test]
fn separated_contacts_are_removed_at_the_next_rebuild() {
    let mut balls = pair(Vector3::new(2.0 * R - 1e-6, 0.0, 0.0));
    balls.vel_mut()[1] = Vector3::new(1.0, 0.0, 0.0);
    let mut s = Solver::new(balls, big_box(), linear(1e3, 0.0, 0.0), fixed(1e-5)).unwrap();
    assert_eq!(s.contacts().len(), 1);
    s.cycle(200).unwrap();
    assert_eq!(s.contacts().len(), 0);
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
    v.push(s.timestep().to_bits());
    v.extend(s.domain().lengths().iter().map(|c| c.to_bits()));
    v
}

#[test]
fn restored_run_continues_bit_identically() {
    let mut a = random_scene(5, 4.0);
    a.domain_mut()
        .set_strain_rate(Vector3::new(-0.5, 0.2, -1.0))
        .unwrap();
    a.cycle(150).unwrap();
    let dir = std::env::temp_dir().join(format!("bondlab-ck-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("state.ck");
    a.save(&path).unwrap();
    assert!(!dir.join("state.ck.tmp").exists());
    let mut b = Solver::<Linear>::load(&path).unwrap();
    assert_eq!(bits(&a), bits(&b));
    a.cycle(300).unwrap();
    b.cycle(300).unwrap();
    assert!(a.rebuild_count() > 2);
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a.cycle_count(), b.cycle_count());
    // Wrong files are rejected with a clear error, never a panic.
    std::fs::write(dir.join("junk.ck"), b"not a checkpoint").unwrap();
    assert!(Solver::<Linear>::load(&dir.join("junk.ck")).is_err());
    let mut bytes = std::fs::read(&path).unwrap();
    bytes.truncate(bytes.len() / 2);
    assert!(Solver::<Linear>::from_checkpoint_bytes(&bytes, &path).is_err());
    assert!(Solver::<Linear>::load(&dir.join("missing.ck")).is_err());
    std::fs::remove_dir_all(&dir).ok();
}

/// With the timestep recomputed every 7 cycles, a state saved between two recomputes (and one
/// saved on the cycle before a recompute, whose force pass has already prepared the fused
/// estimate) continues bit for bit: the interval and the cycle count travel with the state.
#[test]
fn restored_run_with_a_timestep_interval_continues_bit_identically() {
    let dir = std::env::temp_dir().join(format!("bondlab-ck-iv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for saved_at in [150, 153] {
        let mut a = random_scene(7, 4.0);
        a.set_timestep_interval(7).unwrap();
        a.domain_mut()
            .set_strain_rate(Vector3::new(-0.5, 0.2, -1.0))
            .unwrap();
        a.cycle(saved_at).unwrap();
        let path = dir.join(format!("state-{saved_at}.ck"));
        a.save(&path).unwrap();
        let mut b = Solver::<Linear>::load(&path).unwrap();
        assert_eq!(b.params().timestep, a.params().timestep);
        assert_eq!(bits(&a), bits(&b));
        let mut dts = Vec::new();
        for _ in 0..30 {
            a.cycle(1).unwrap();
            b.cycle(1).unwrap();
            assert_eq!(
                bits(&a),
                bits(&b),
                "saved at {saved_at}, cycle {}",
                a.cycle_count()
            );
            dts.push(a.timestep());
        }
        // The timestep is held between recomputes and changes at them.
        let changes = dts.windows(2).filter(|w| w[0] != w[1]).count();
        assert!((1..=5).contains(&changes), "{changes} changes in {dts:?}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            // Res 6: enough contacts for the contact loop to split into several tasks.
            let mut s = random_scene(11, 6.0);
            s.domain_mut()
                .set_strain_rate(Vector3::new(-1.0, -1.0, -1.0))
                .unwrap();
            s.cycle(200).unwrap();
            assert!(s.contacts().len() > 1100, "{}", s.contacts().len());
            (bits(&s), s.cell_stress(), s.average_ratio())
        })
    };
    let one = run(1);
    let two = run(2);
    assert_eq!(one.0, two.0);
    assert_eq!(one.1, two.1);
    assert_eq!(one.2.to_bits(), two.2.to_bits());
}

#[test]
fn bad_settings_are_errors() {
    let b = || pair(Vector3::new(3.0 * R, 0.0, 0.0));
    let mut p = fixed(1e-7);
    p.damping = 1.5;
    assert!(Solver::new(b(), big_box(), linear(1.0, 1.0, 0.0), p).is_err());
    assert!(Solver::new(b(), big_box(), linear(-1.0, 1.0, 0.0), fixed(1e-7)).is_err());
    assert!(Solver::new(b(), big_box(), linear(1.0, 1.0, 0.0), fixed(0.0)).is_err());
    let tiny = Domain::new(
        Vector3::zeros(),
        Vector3::repeat(3e-3),
        [Boundary::Periodic; 3],
    )
    .unwrap();
    assert!(Solver::new(b(), tiny, linear(1.0, 1.0, 0.0), fixed(1e-7)).is_err());
    // Automatic timestep with no contact at all has nothing to work from.
    let far = pair(Vector3::new(0.02, 0.0, 0.0));
    assert!(
        Solver::new(
            far,
            big_box(),
            linear(1.0, 1.0, 0.0),
            SolverParams::default()
        )
        .is_err()
    );
    let _ = Linear::NAME;
}

#[test]
fn vtu_files_round_trip_through_the_reader() {
    let mut s = random_scene(2, 4.0);
    s.cycle(20).unwrap();
    let dir = std::env::temp_dir().join(format!("bondlab-vtk-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    specimens::vtk::write_balls_vtu(&s, &dir.join("balls.vtu")).unwrap();
    specimens::vtk::write_contacts_vtu(&s, &dir.join("contacts.vtu")).unwrap();
    let mut pvd = specimens::vtk::Pvd::default();
    pvd.push(s.time(), "balls.vtu", 0);
    pvd.push(s.time(), "contacts.vtu", 1);
    pvd.write(&dir.join("run.pvd")).unwrap();
    let b =
        specimens::vtk::read_vtu(&std::fs::read_to_string(dir.join("balls.vtu")).unwrap()).unwrap();
    assert_eq!(b.n_points, s.balls().len());
    let radius = b.array("radius").unwrap();
    assert!(
        radius
            .iter()
            .zip(s.balls().radius())
            .all(|(a, r)| a.to_bits() == r.to_bits())
    );
    let pts = b.array("points").unwrap();
    assert_eq!(
        pts[3..6],
        [
            s.balls().pos()[1].x,
            s.balls().pos()[1].y,
            s.balls().pos()[1].z
        ]
    );
    let c = specimens::vtk::read_vtu(&std::fs::read_to_string(dir.join("contacts.vtu")).unwrap())
        .unwrap();
    assert_eq!(c.n_cells, s.contacts().active_count());
    assert_eq!(c.n_points, 2 * c.n_cells);
    let fnorm = c.array("normal_force").unwrap();
    assert!(fnorm.iter().all(|f| *f <= 0.0) && fnorm.iter().any(|f| *f < 0.0));
    assert!(c.array("bond_status").unwrap().iter().all(|x| *x == 0.0));
    assert!(specimens::vtk::read_vtu("<VTKFile>").is_err());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn replacing_the_model_keeps_pairs_and_frames_and_resets_forces() {
    let mut s = random_scene(4, 4.0);
    s.cycle(50).unwrap();
    let pairs = s.contacts().pairs().to_vec();
    let frames: Vec<_> = s.contacts().frames().collect();
    let stiff = ContactTemplate::new(Linear {
        fric: 0.5,
        ..Default::default()
    })
    .with_method(contact_api::Method::Deformability {
        emod: 5e8,
        kratio: 2.0,
    });
    let mut t = s.replace_model(stiff).unwrap();
    assert_eq!(t.contacts().pairs(), &pairs[..]);
    assert_eq!(t.contacts().frames().collect::<Vec<_>>(), frames);
    assert!(
        t.contacts()
            .states()
            .iter()
            .all(|st| st.force == Vector3::zeros())
    );
    assert!(t.balls().vel().iter().all(|v| *v == Vector3::zeros()));
    let k0 = t.contacts().models()[0].kn;
    // Methods with a gap filter: only overlapping contacts are changed.
    let n = t
        .apply_method(
            &contact_api::Method::Deformability {
                emod: 1e9,
                kratio: 2.0,
            },
            contact_api::GapInterval::up_to(0.0),
        )
        .unwrap();
    let overlapping = t
        .contacts()
        .outputs()
        .iter()
        .filter(|o| o.gap <= 0.0)
        .count();
    assert_eq!(n, overlapping);
    assert!(n > 0 && n < pairs.len());
    t.refresh_forces(true);
    t.recompute_timestep().unwrap();
    t.cycle(10).unwrap();
    assert!(t.contacts().models().iter().any(|m| m.kn > 1.9 * k0));
}

#[test]
fn sphere_stress_of_an_enclosed_cluster_equals_the_cell_sum() {
    let d = Domain::new(
        Vector3::repeat(-0.02),
        Vector3::repeat(0.02),
        [Boundary::Stop; 3],
    )
    .unwrap();
    let mut b = Balls::new();
    let pts = [
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(1.9e-3, 0.2e-3, 0.0),
        Vector3::new(0.3e-3, 1.95e-3, -0.1e-3),
        Vector3::new(0.5e-3, 0.4e-3, 1.9e-3),
    ];
    for p in pts {
        b.add(p, R, 2000.0).unwrap();
    }
    let mut s = Solver::new(b, d, linear(1e5, 4e4, 0.5), fixed(1e-7)).unwrap();
    s.balls_mut().spin_mut()[1] = Vector3::new(3.0, -2.0, 1.0);
    s.cycle(3).unwrap();
    let (sig, n) = s.sphere_stress(Vector3::zeros(), 0.01).unwrap();
    let v_in: f64 = s.balls().solid_volume();
    let cell = s.cell_stress() * s.domain().volume();
    let back = sig * (v_in / (1.0 - n));
    assert!(
        (back - cell).norm() < 1e-12 * cell.norm(),
        "{back} vs {cell}"
    );
    assert!(cell[(0, 0)] < 0.0);
    // Porosity of the sphere from the intersection volumes.
    assert!((n - (1.0 - v_in / (4.0 / 3.0 * std::f64::consts::PI * 1e-6))).abs() < 1e-12);
    assert!(s.sphere_stress(Vector3::zeros(), -1.0).is_err());
}

#[test]
fn lens_volume_limits() {
    use specimens::measure::{lens_volume, sphere_volume};
    assert_eq!(lens_volume(1.0, 0.1, 2.0), 0.0);
    assert!((lens_volume(1.0, 0.1, 0.5) - sphere_volume(0.1)).abs() < 1e-15);
    // Continuity at both ends of the partial range.
    assert!((lens_volume(1.0, 0.1, 0.9 + 1e-9) - sphere_volume(0.1)).abs() < 1e-9);
    assert!(lens_volume(1.0, 0.1, 1.1 - 1e-9) < 1e-12);
    // Half of the small ball when its centre sits on a large sphere (flat limit).
    assert!((lens_volume(1e6, 0.1, 1e6) / sphere_volume(0.1) - 0.5).abs() < 1e-4);
}

#[test]
fn switching_an_axis_to_stop_drops_the_contacts_across_it() {
    let mut s = random_scene(8, 4.0);
    s.cycle(20).unwrap();
    let crossing = |s: &Solver<Linear>, k: usize| {
        let pos = s.balls().pos();
        let l = s.domain().lengths()[k];
        s.contacts()
            .pairs()
            .iter()
            .zip(s.contacts().outputs())
            .filter(|(p, o)| {
                let raw = pos[p[1] as usize] - pos[p[0] as usize];
                (raw[k] - o.branch[k]).abs() > 0.5 * l
            })
            .count()
    };
    let before = crossing(&s, 2);
    assert!(before > 0);
    let removed = s
        .set_condition([Boundary::Periodic, Boundary::Periodic, Boundary::Stop])
        .unwrap();
    assert!(removed >= before);
    assert_eq!(crossing(&s, 2), 0);
    assert!(crossing(&s, 0) > 0);
    s.cycle(20).unwrap();
    assert_eq!(crossing(&s, 2), 0);
    // Enlarging the stopped box keeps the specimen and its contacts.
    let n = s.contacts().len();
    let (lo, hi) = (s.domain().lo() * 1.5, s.domain().hi() * 1.5);
    s.set_extent(lo, hi).unwrap();
    assert!(s.contacts().len() <= n && s.contacts().len() > n / 2);
}

#[test]
fn bonding_needs_a_model_with_a_bond_method_and_map_contacts_is_reproducible() {
    let s = random_scene(6, 4.0);
    let e = specimens::bond_all(s, linear(1e5, 4e4, 0.5), 0.0);
    assert!(matches!(
        e,
        Err(specimens::SpecimenError::Contact(
            contact_api::ContactError::UnsupportedMethod { .. }
        ))
    ));
    let draw = || {
        let mut s = random_scene(6, 4.0);
        s.map_contacts(|m, _, _, rng| {
            use rand::RngExt;
            m.fric = rng.random_range(0.0..1.0);
            Ok(())
        })
        .unwrap();
        s.contacts()
            .models()
            .iter()
            .map(|m| m.fric.to_bits())
            .collect::<Vec<_>>()
    };
    let a = draw();
    assert_eq!(a, draw());
    assert!(a.windows(2).any(|w| w[0] != w[1]));
}

#[test]
fn elastic_head_on_collision_conserves_momentum_and_energy() {
    let mut balls = pair(Vector3::new(2.0 * R + 1e-5, 0.0, 0.0));
    balls.vel_mut()[0] = Vector3::new(0.5, 0.0, 0.0);
    let mut s = Solver::new(balls, big_box(), linear(1e5, 0.0, 0.0), fixed(2e-7)).unwrap();
    let m = s.balls().mass()[0];
    let e0 = 0.5 * m * 0.25;
    s.cycle(3000).unwrap();
    let v = s.balls().vel();
    assert!((m * (v[0].x + v[1].x) - m * 0.5).abs() < 1e-12 * m);
    // Velocities exchanged, kinetic energy recovered (leapfrog, no damping).
    assert!(v[0].x.abs() < 1e-3 && (v[1].x - 0.5).abs() < 1e-3, "{v:?}");
    let e1 = 0.5 * m * (v[0].norm_squared() + v[1].norm_squared());
    assert!((e1 - e0).abs() < 1e-3 * e0);
    assert_eq!(s.contacts().active_count(), 0);
}

#[test]
fn local_damping_scales_the_accelerating_force_by_one_minus_alpha() {
    let mut b = Balls::new();
    b.add(Vector3::zeros(), R, 2000.0).unwrap();
    b.applied_force_mut()[0] = Vector3::new(1e-3, 0.0, 0.0);
    b.vel_mut()[0] = Vector3::new(1e-3, 0.0, 0.0);
    let mut p = fixed(1e-4);
    p.damping = 0.7;
    let mut s = Solver::new(b, big_box(), linear(1e5, 0.0, 0.0), p).unwrap();
    let m = s.balls().mass()[0];
    s.cycle(1).unwrap();
    let dv = s.balls().vel()[0].x - 1e-3;
    assert!((dv - 0.3 * 1e-3 / m * 1e-4).abs() < 1e-12 * dv.abs().max(1e-30));
    // Moving against the force: the force is amplified by 1 + α.
    s.balls_mut().vel_mut()[0] = Vector3::new(-1.0, 0.0, 0.0);
    s.cycle(1).unwrap();
    let dv = s.balls().vel()[0].x + 1.0;
    assert!((dv - 1.7 * 1e-3 / m * 1e-4).abs() < 1e-9 * dv);
    // The average ratio of a single loaded ball with no contacts is 1.
    assert!((s.average_ratio() - 1.0).abs() < 1e-12);
}

#[test]
fn automatic_timestep_follows_the_stiffness_formula() {
    let delta = 1e-5;
    let (kn, ks) = (1e5, 1e4);
    let p = SolverParams {
        timestep: Timestep::Auto {
            safety: 0.5,
            interval: 1,
        },
        ..Default::default()
    };
    let s = Solver::new(
        pair(Vector3::new(2.0 * R - delta, 0.0, 0.0)),
        big_box(),
        linear(kn, ks, 0.5),
        p,
    )
    .unwrap();
    let m = s.balls().mass()[0];
    let i = s.balls().inertia()[0];
    let a = R - 0.5 * delta;
    let t_trans = (m / kn).sqrt(); // x axis: normal stiffness
    let t_rot = (i / (ks * a * a)).sqrt(); // y, z axes: shear lever arm
    let expected = 0.5 * t_trans.min(t_rot);
    assert!(
        (s.timestep() - expected).abs() < 1e-12 * expected,
        "{} vs {expected}",
        s.timestep()
    );
}

#[test]
fn calm_in_run_zeroes_free_velocities_but_not_fixed_ones() {
    let mut s = random_scene(9, 4.0);
    s.balls_mut().fixity_mut()[0] = Fixity::VELOCITY;
    s.balls_mut().vel_mut()[0] = Vector3::new(0.0, 0.0, 1e-3);
    let r = s
        .run(
            &specimens::RunOptions {
                max_cycles: 10,
                calm_every: Some(5),
                ratio_limit: None,
            },
            |_| std::ops::ControlFlow::Continue(()),
        )
        .unwrap();
    assert_eq!(r.cycles, 10);
    assert!(s.balls().vel()[1..].iter().all(|v| *v == Vector3::zeros()));
    assert_eq!(s.balls().vel()[0], Vector3::new(0.0, 0.0, 1e-3));
    // A callback can stop the run.
    let mut seen = 0;
    let r = s
        .run(
            &specimens::RunOptions {
                max_cycles: 100,
                ..Default::default()
            },
            |_| {
                seen += 1;
                if seen == 3 {
                    std::ops::ControlFlow::Break(())
                } else {
                    std::ops::ControlFlow::Continue(())
                }
            },
        )
        .unwrap();
    assert_eq!((r.cycles, r.reason), (3, specimens::StopReason::Callback));
}

#[test]
fn event_and_bond_counters() {
    let mut balls = pair(Vector3::new(2.0 * R + 1e-7, 0.0, 0.0));
    balls.vel_mut()[0] = Vector3::new(0.1, 0.0, 0.0);
    let mut s = Solver::new(balls, big_box(), linear(1e5, 0.0, 0.0), fixed(1e-7)).unwrap();
    let mut activated = 0;
    for _ in 0..20 {
        s.cycle(1).unwrap();
        activated += s.count_events(contact_api::Events::ACTIVATED);
    }
    assert_eq!(activated, 1);
    assert_eq!(s.bond_counts(), [1, 0, 0, 0, 0, 0]);
}

#[test]
fn proximity_creates_contacts_across_small_gaps() {
    let make = |proximity: f64| {
        let p = SolverParams {
            timestep: Timestep::Fixed(1e-7),
            skin: Some(1e-6),
            proximity,
            ..Default::default()
        };
        Solver::new(
            pair(Vector3::new(2.0 * R + 1e-5, 0.0, 0.0)),
            big_box(),
            linear(1e5, 0.0, 0.0),
            p,
        )
        .unwrap()
    };
    assert_eq!(make(0.0).contacts().len(), 0);
    let s = make(2e-5);
    assert_eq!(s.contacts().len(), 1);
    assert!((s.contacts().outputs()[0].gap - 1e-5).abs() < 1e-12);
    assert_eq!(s.contacts().active_count(), 0);
}

#[test]
fn fixed_velocity_components_follow_the_affine_field_under_a_strain_rate() {
    let mut b = Balls::new();
    b.add(Vector3::new(0.01, 0.02, 0.0), R, 2000.0).unwrap();
    b.add(Vector3::new(-0.02, 0.0, 0.0), R, 2000.0).unwrap();
    b.fixity_mut()[0] = Fixity::VELOCITY;
    b.applied_force_mut()[1] = Vector3::new(0.0, 1e-6, 0.0);
    let mut s = Solver::new(b, big_box(), linear(1e5, 0.0, 0.0), fixed(1e-4)).unwrap();
    s.domain_mut()
        .set_strain_rate(Vector3::new(-1.0, 0.5, 0.0))
        .unwrap();
    s.cycle(1).unwrap();
    let v = s.balls().vel();
    assert_eq!(v[0], Vector3::new(-0.01, 0.01, 0.0));
    // Free balls move only under forces.
    assert_eq!(v[1].x, 0.0);
    assert!(v[1].y > 0.0);
}

/// Energy bookkeeping is opt-in (`Solver::set_energies`): with it off the laws book no
/// dissipation, and nothing else moves by a bit. A compressed frictional packing slips, so the
/// run with bookkeeping on must show slip dissipation, the run with it off none; the stored
/// strain energy (read from the forces) is the same in both.
#[test]
fn energies_off_changes_only_the_energies() {
    let run = |energies: bool| {
        let mut s = random_scene(5, 5.0);
        s.set_energies(energies);
        assert_eq!(s.energies(), energies);
        s.domain_mut()
            .set_strain_rate(Vector3::new(-1.0, -1.0, -1.0))
            .unwrap();
        s.cycle(300).unwrap();
        (bits(&s), s.cell_stress(), s.contact_energies())
    };
    let (off, on) = (run(false), run(true));
    assert_eq!(off.0, on.0, "positions, velocities and spins");
    assert_eq!(off.1, on.1, "cell stress");
    let (e_off, e_on) = (off.2, on.2);
    assert!(e_on.slip > 0.0, "{e_on:?}");
    assert_eq!(e_off.total_dissipated(), 0.0, "{e_off:?}");
    assert_eq!(e_off.strain.to_bits(), e_on.strain.to_bits());
    assert!(e_on.strain > 0.0);
}
