//! Cylinder squeeze (docs/protocols.md §3) on block specimens.

use contact_api::Method;
use nalgebra::{Point3, Vector3};
use specimens::blocks::lab::{SqueezeOptions, SqueezeResult, cylinder_squeeze};
use specimens::geometry::packing::PackingOptions;
use specimens::geometry::specimen::{
    CylinderSpecimenOptions, Specimen, cylinder_laguerre, cylinder_tet,
};
use specimens::geometry::tetmesh::TetLattice;

fn report(name: &str, r: &SqueezeResult, e_in: f64, nu_in: f64) {
    eprintln!(
        "{name}: blocks {} contacts {} platens {} nu_blocks {} | E/E_in {:.4} (bulk {:.4}, platen centroids {:.4}) nu/nu_in {:.4} (protocol rule {:.4}, bulk {:.4}) drift {:.2e} | strain {:.3e} | wall {:.2} s setup {:.2} s, {:.2e} contact-steps/s",
        r.blocks,
        r.contacts,
        r.platens,
        r.nu_blocks,
        r.e_measured / e_in,
        r.e_interior / e_in,
        r.e_platen_centroids / e_in,
        r.nu_measured / nu_in,
        r.nu_protocol / nu_in,
        r.nu_interior / nu_in,
        r.e_drift,
        r.strain,
        r.wall_seconds,
        r.setup_seconds,
        r.contact_steps_per_second
    );
}

fn protocol_spec(laguerre: bool) -> (Specimen, CylinderSpecimenOptions) {
    let mut opts = CylinderSpecimenOptions {
        replica: None,
        ..CylinderSpecimenOptions::protocol()
    };
    if std::env::var("BLOCKS_HRULE").as_deref() == Ok("dist") {
        opts.contacts.length_rule = specimens::geometry::LengthRule::CentroidDistance;
    }
    let spec = if laguerre {
        cylinder_laguerre(&opts, &PackingOptions::protocol(opts.min, opts.max, 1)).unwrap()
    } else {
        cylinder_tet(&opts, 3.0, 0.2, TetLattice::Kuhn, 1).unwrap()
    };
    (spec, opts)
}

/// The full docs/protocols.md §3 runs (both geometries, soft-bond; run with `--ignored --nocapture`).
#[test]
#[ignore = "protocol-size run, tens of seconds"]
fn protocol_cylinders_softbond() {
    for lag in [false, true] {
        let t = std::time::Instant::now();
        let (spec, opts) = protocol_spec(lag);
        eprintln!("geometry {:.1} s", t.elapsed().as_secs_f64());
        let so = SqueezeOptions {
            cylinder: opts.cylinder,
            ..SqueezeOptions::protocol()
        };
        let sb = models::SoftBond {
            ten: 1e100,
            coh: 1e100,
            ..Default::default()
        };
        let r = cylinder_squeeze(
            &spec,
            &sb,
            &Method::Deformability {
                emod: 80e9,
                kratio: 2.0,
            },
            &so,
        )
        .unwrap();
        report(
            if lag {
                "laguerre softbond"
            } else {
                "tet softbond"
            },
            &r,
            80e9,
            0.25,
        );
        r.write_history_csv(std::path::Path::new(&format!("/tmp/bd/sb_{lag}.csv")))
            .unwrap();
    }
    let _ = (Point3::<f64>::origin(), Vector3::<f64>::zeros());
}

fn sn() -> models::SpringNetwork {
    models::SpringNetwork {
        ten: 1e100,
        coh: 1e100,
        ..Default::default()
    }
}

const SN_METHOD: Method = Method::ComputeStiffness {
    emod: 80e9,
    poisson: 0.25,
};

/// The full docs/protocols.md §3 spring-network runs (`--ignored --nocapture`; BLOCKS_GEOM=tet|lag,
/// BLOCKS_HRULE=dist, BLOCKS_SMOOTH, BLOCKS_NU, BLOCKS_SAFETY, BLOCKS_STEPS).
#[test]
#[ignore = "protocol-size run, tens of seconds"]
fn protocol_cylinders_springnetwork() {
    let which = std::env::var("BLOCKS_GEOM").unwrap_or_else(|_| "tet,lag".into());
    let safety: f64 = std::env::var("BLOCKS_SAFETY")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0.5);
    let steps: u64 = std::env::var("BLOCKS_STEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1600);
    for lag in [false, true] {
        if !which.contains(if lag { "lag" } else { "tet" }) {
            continue;
        }
        let (spec, opts) = protocol_spec(lag);
        let mut so = SqueezeOptions {
            cylinder: opts.cylinder,
            steps,
            ..SqueezeOptions::protocol()
        };
        so.params.timestep = specimens::blocks::BlockTimestep::Scaled(safety);
        so.smooth_platens = std::env::var("BLOCKS_SMOOTH").is_ok();
        // BLOCKS_NU: the input ν (0 shows the bare lattice's own Poisson effect).
        let method = match std::env::var("BLOCKS_NU").ok().and_then(|s| s.parse().ok()) {
            Some(poisson) => Method::ComputeStiffness {
                emod: 80e9,
                poisson,
            },
            None => SN_METHOD,
        };
        let r = cylinder_squeeze(&spec, &sn(), &method, &so).unwrap();
        report(
            if lag {
                "laguerre springnetwork"
            } else {
                "tet springnetwork"
            },
            &r,
            80e9,
            0.25,
        );
        r.write_history_csv(std::path::Path::new(&format!("/tmp/bd/sn_{lag}.csv")))
            .unwrap();
    }
}

fn small_laguerre() -> (Specimen, CylinderSpecimenOptions) {
    let opts = CylinderSpecimenOptions {
        min: Point3::new(-3.6, -3.6, -4.6),
        max: Point3::new(3.6, 3.6, 4.6),
        cylinder: specimens::geometry::trim::Cylinder {
            facets: 32,
            ..specimens::geometry::trim::Cylinder::along_z(Point3::origin(), 3.2, 8.0)
        },
        replica: None,
        ..CylinderSpecimenOptions::protocol()
    };
    let spec = cylinder_laguerre(&opts, &PackingOptions::protocol(opts.min, opts.max, 3)).unwrap();
    (spec, opts)
}

#[test]
fn a_small_laguerre_spring_network_cylinder_lands_on_e_and_nu_and_soft_bond_does_not() {
    let (spec, opts) = small_laguerre();
    let so = SqueezeOptions {
        cylinder: opts.cylinder,
        group: None,
        ..SqueezeOptions::protocol()
    };
    let r = cylinder_squeeze(&spec, &sn(), &SN_METHOD, &so).unwrap();
    report("small laguerre springnetwork", &r, 80e9, 0.25);
    let smooth = cylinder_squeeze(
        &spec,
        &sn(),
        &SN_METHOD,
        &SqueezeOptions {
            smooth_platens: true,
            ..so
        },
    )
    .unwrap();
    report(
        "small laguerre springnetwork, smooth platens",
        &smooth,
        80e9,
        0.25,
    );
    let sb = models::SoftBond {
        ten: 1e100,
        coh: 1e100,
        ..Default::default()
    };
    let b = cylinder_squeeze(
        &spec,
        &sb,
        &Method::Deformability {
            emod: 80e9,
            kratio: 2.0,
        },
        &so,
    )
    .unwrap();
    report("small laguerre softbond", &b, 80e9, 0.25);
    assert!(r.blocks > 100 && r.contacts > 500);
    assert!((r.strain + 1e-5 * 1600.0 * 2.0 / 8.0).abs() < 1e-12);
    assert!(r.e_drift.abs() < 0.01, "secant still moving: {}", r.e_drift);
    // The bulk modulus (rigid platen layers excluded) of the Laguerre lattice is E.
    assert!(
        (r.e_interior / 80e9 - 1.0).abs() < 0.03,
        "bulk E {}",
        r.e_interior
    );
    assert!((smooth.e_interior / 80e9 - 1.0).abs() < 0.03);
    // Smooth platens: no barrelling, ν from the outer blocks' radial strain. A 245-block
    // specimen is surface dominated: +8.5 % here (the protocol-size specimen: +2.9 %).
    assert!(
        (smooth.nu_interior / 0.25 - 1.0).abs() < 0.10,
        "ν {}",
        smooth.nu_interior
    );
    // The same in tension.
    let t = cylinder_squeeze(
        &spec,
        &sn(),
        &SN_METHOD,
        &SqueezeOptions {
            smooth_platens: true,
            tension: true,
            ..so
        },
    )
    .unwrap();
    report("small laguerre springnetwork, tension", &t, 80e9, 0.25);
    assert!(t.strain > 0.0 && t.stress > 0.0);
    assert!((t.e_interior / smooth.e_interior - 1.0).abs() < 1e-3);
    // Soft-bond on the same blocks misses ν by far (it has no Poisson mechanism but geometry).
    assert!(
        (b.nu_measured / 0.25 - 1.0).abs() > 0.2,
        "soft-bond ν {}",
        b.nu_measured
    );
}

#[test]
fn block_cycles_do_not_depend_on_the_thread_count() {
    // The protocol tet cylinder has more contacts than the parallel threshold (4096).
    let (spec, opts) = protocol_spec(false);
    assert!(spec.contacts.len() > 4096);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let so = SqueezeOptions {
                cylinder: opts.cylinder,
                group: None,
                steps: 50,
                ..SqueezeOptions::protocol()
            };
            cylinder_squeeze(&spec, &sn(), &SN_METHOD, &so).unwrap()
        })
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a.history, b.history);
    assert_eq!(a.stress.to_bits(), b.stress.to_bits());
}

/// Speed of the squeeze and the cost of the Poisson correction (issue 7 item 6): the protocol
/// tet cylinder with the spring network at ν = 0.25 and ν = 0, and soft-bond, interleaved in
/// one run (`--ignored --nocapture`).
#[test]
#[ignore = "timing run, tens of seconds"]
fn squeeze_speed_and_poisson_cost() {
    let (spec, opts) = protocol_spec(false);
    let so = SqueezeOptions {
        cylinder: opts.cylinder,
        steps: 800,
        ..SqueezeOptions::protocol()
    };
    let nu0 = Method::ComputeStiffness {
        emod: 80e9,
        poisson: 0.0,
    };
    let sb = models::SoftBond {
        ten: 1e100,
        coh: 1e100,
        ..Default::default()
    };
    let sbm = Method::Deformability {
        emod: 80e9,
        kratio: 2.0,
    };
    let (mut t25, mut t0, mut tsb) = (0.0, 0.0, 0.0);
    let mut n = (0, 0);
    for _ in 0..3 {
        let a = cylinder_squeeze(&spec, &sn(), &SN_METHOD, &so).unwrap();
        let b = cylinder_squeeze(&spec, &sn(), &nu0, &so).unwrap();
        let c = cylinder_squeeze(&spec, &sb, &sbm, &so).unwrap();
        t25 += a.wall_seconds;
        t0 += b.wall_seconds;
        tsb += c.wall_seconds;
        n = (a.blocks, a.contacts);
    }
    let cs = |t: f64| (n.1 as f64 * 800.0 * 3.0) / t;
    eprintln!(
        "tet cylinder {} blocks {} contacts, 3×800 steps: ν=0.25 {:.2} s ({:.3e} contact-steps/s), ν=0 {:.2} s ({:.3e}), soft-bond {:.2} s ({:.3e}); ν=0.25/ν=0 {:.3}, ν=0.25/soft-bond {:.3}",
        n.0,
        n.1,
        t25,
        cs(t25),
        t0,
        cs(t0),
        tsb,
        cs(tsb),
        t25 / t0,
        t25 / tsb
    );
}
