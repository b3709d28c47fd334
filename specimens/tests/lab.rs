//! The brick lab tests on a small bonded brick (resolution 5, ~280 balls; genesis ~25k cycles,
//! each test a few thousand): the set-up, `tt` end to end with its files and reproducibility,
//! `ucs2` against `tt`, the `ucs` platens (seating, reactions, a whole run against `ucs2`),
//! run lists on 1 and 2 jobs, and the `triax` servo with the safety cap.

use specimens::bonding::{BondVariant, bond_variant};
use specimens::domain::Boundary;
use specimens::lab::platens::{self, Seating};
use specimens::lab::{LabJob, LabParams, LabSpec, LabTest, prepare, run_list, run_test};
use specimens::{BrickParams, Solver, brick_genesis};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

fn bonded() -> &'static Solver<models::SoftBond> {
    static S: OnceLock<Solver<models::SoftBond>> = OnceLock::new();
    S.get_or_init(|| {
        let p = BrickParams {
            resolution: 5.0,
            ..Default::default()
        };
        let (iso, _) = brick_genesis(&p).expect("genesis");
        bond_variant(iso, &BondVariant::default()).expect("bond").0
    })
}

/// The default `tt` of the bonded state, run alone (what a scene's `tt-current` must equal).
fn solo_tt() -> specimens::lab::LabOutcome {
    run_test(
        bonded(),
        &LabSpec::new(LabTest::Tt, 1.0, None, "current"),
        &LabParams::default(),
        None,
    )
    .expect("tt")
}

/// A fresh output folder `name` holding the bonded state as `start.ckpt`: (folder, file).
fn saved_start(name: &str) -> (PathBuf, PathBuf) {
    let out = out_dir(name);
    std::fs::create_dir_all(&out).unwrap();
    let ckpt = out.join("start.ckpt");
    bonded().save(&ckpt).expect("save");
    (out, ckpt)
}

fn out_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn setup_makes_a_free_brick_with_grips_gauges_and_sphere() {
    let mut s = bonded().clone();
    let l = s.domain().lengths();
    let c = s.domain().centre();
    let bonds_before = s.bond_counts()[1];
    let st = prepare(&mut s, 0.0).expect("set-up");
    // Grips on both ends, and only near the z faces (within one ball diameter + skin).
    assert!(!st.top.is_empty() && !st.bottom.is_empty());
    let reach = 2.0 * s.balls().max_radius() + s.skin();
    for &b in &st.top {
        assert!(s.balls().pos()[b].z > c.z + 0.5 * l.z - reach, "ball {b}");
    }
    for &b in &st.bottom {
        assert!(s.balls().pos()[b].z < c.z - 0.5 * l.z + reach, "ball {b}");
    }
    // The dropped contacts are the periodic ones: what is left is a free brick.
    assert!(st.removed > 0);
    assert_eq!(s.domain().condition(), [Boundary::Stop; 3]);
    assert!((s.domain().lengths() - 1.5 * l).norm() < 1e-12 * l.norm());
    assert_eq!(
        st.rebonded, 0,
        "a fresh bonded state has every touching contact bonded"
    );
    assert!(st.bonds < bonds_before && bonds_before - st.bonds <= st.removed);
    // The inactive contacts were dropped and the list rebuilt: what is not active now is an
    // open, unbonded pair within the search distance (a fresh contact), nothing else.
    for ((m, st), o) in s
        .contacts()
        .models()
        .iter()
        .zip(s.contacts().states())
        .zip(s.contacts().outputs())
    {
        assert!(
            o.active || (o.gap > 0.0 && !contact_api::ContactModel::bond_status(m, st).is_bonded()),
            "{o:?}"
        );
    }
    // Gauges span the cell (within a ball diameter of each face) and give zero strain now.
    for k in 0..3 {
        assert!(st.gauge_lengths[k] > l[k] - 4.0 * s.balls().max_radius());
        assert!(st.gauge_lengths[k] <= l[k] + 2.0 * s.balls().max_radius());
    }
    assert_eq!(st.strains(s.balls().pos()), nalgebra::Vector3::zeros());
    assert!((st.sphere_radius - 0.45 * l.min()).abs() < 1e-15);
    // A second set-up on a stop domain is refused with a clear message.
    let e = prepare(&mut s, 0.0).unwrap_err().to_string();
    assert!(e.contains("periodic"), "{e}");
}

#[test]
fn tt_breaks_in_tension_writes_its_files_and_repeats_bit_for_bit() {
    let out = out_dir("lab-tt");
    let spec = LabSpec::new(LabTest::Tt, 1.0, None, "S0");
    let params = LabParams::default();
    let a = run_test(bonded(), &spec, &params, Some(&out)).expect("tt");
    let s = &a.summary;
    assert!(s.reached, "{}", s.stop_reason);
    assert_eq!(s.stop_reason, "post-peak");
    // Brittle bonds of σc = 20 MPa: the brick fails in tension at a fraction of σc (a few
    // MPa; the PFC example gives ~8 MPa), with E of the order of E* = 50 GPa (a few tenths).
    assert!(
        s.peak_stress_pa > 2e6 && s.peak_stress_pa < 20e6,
        "{}",
        s.peak_stress_pa
    );
    assert!(s.strain_at_peak > 0.0 && s.strain_at_peak < 1e-3);
    assert!(
        s.youngs_modulus_pa > 5e9 && s.youngs_modulus_pa < 50e9,
        "{}",
        s.youngs_modulus_pa
    );
    assert!(
        s.poisson_ratio > 0.0 && s.poisson_ratio < 0.5,
        "{}",
        s.poisson_ratio
    );
    // Peak/E is the strain at peak for a linear pre-peak branch, to within the curvature.
    let ratio = s.peak_stress_pa / s.youngs_modulus_pa / s.strain_at_peak;
    assert!(ratio > 0.7 && ratio <= 1.05, "{ratio}");
    assert!(s.bonds_broken_tension > 0 && s.bonds_broken_tension < s.bonds_total);
    assert_eq!(
        s.bonds_broken_shear, 0,
        "S0 in tension: no shear failure expected"
    );
    // The stop condition: the last sample is below half the running peak, no earlier armed
    // sample was.
    let mut max = 0.0f64;
    for (k, r) in a.rows.iter().enumerate() {
        max = max.max(r.stress[2]);
        let stops = r.strain[2] >= params.arm_strain && r.stress[2] < 0.5 * max;
        assert_eq!(stops, k + 1 == a.rows.len(), "row {k}");
    }
    // Files.
    let dir = out.join(&spec.name);
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
    for key in [
        "test",
        "variant",
        "strain_rate",
        "confinement_pa",
        "peak_stress_pa",
        "strain_at_peak",
        "youngs_modulus_pa",
        "poisson_ratio",
        "bonds_total",
        "bonds_broken_tension",
        "bonds_broken_shear",
        "cycles",
        "wall_seconds",
        "balls",
        "stop_reason",
    ] {
        assert!(json.get(key).is_some(), "summary.json lacks {key}");
    }
    assert_eq!(json["test"], "tt");
    assert_eq!(json["peak_stress_pa"].as_f64(), Some(s.peak_stress_pa));
    let csv = std::fs::read_to_string(dir.join("history.csv")).unwrap();
    assert_eq!(csv.lines().count(), a.rows.len() + 1);
    assert!(csv.starts_with("cycle,e_xx,e_yy,e_zz,sxx_pa,syy_pa,szz_pa,secant_modulus_pa"));
    assert!(
        std::fs::read_to_string(dir.join("stress_strain.svg"))
            .unwrap()
            .contains("<svg")
    );
    // The PNG twin: the PNG signature and the 900 x 600 IHDR (width, height big-endian at
    // bytes 16..24).
    let png = std::fs::read(dir.join("stress_strain.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(&png[12..16], b"IHDR");
    assert_eq!(u32::from_be_bytes(png[16..20].try_into().unwrap()), 900);
    assert_eq!(u32::from_be_bytes(png[20..24].try_into().unwrap()), 600);
    for snap in ["start", "peak", "end"] {
        let c = std::fs::read_to_string(dir.join(format!("vtk/{snap}-contacts.vtu"))).unwrap();
        assert!(c.contains("bond_status"), "{snap}");
    }
    // Reproducible: without files, and on 2 threads, the same rows bit for bit.
    let b = specimens::bench::in_pool(2, || run_test(bonded(), &spec, &params, None))
        .expect("tt again");
    assert_eq!(a.rows, b.rows);
    assert_eq!(a.summary.cycles, b.summary.cycles);
}

#[test]
fn ucs2_is_several_times_stronger_than_tt2_and_fails_post_peak() {
    let params = LabParams::default();
    let t = run_test(
        bonded(),
        &LabSpec::new(LabTest::Tt2, 1.0, None, "S0"),
        &params,
        None,
    )
    .expect("tt2");
    let c = run_test(
        bonded(),
        &LabSpec::new(LabTest::Ucs2, 1.0, None, "S0"),
        &params,
        None,
    )
    .expect("ucs2");
    assert!(t.summary.reached && c.summary.reached);
    assert!(t.summary.peak_stress_pa > 0.0 && c.summary.peak_stress_pa < 0.0);
    let ct = c.summary.peak_stress_pa.abs() / t.summary.peak_stress_pa;
    assert!(ct > 2.0 && ct < 20.0, "compression/tension ratio {ct}");
    // Same elastic brick both ways: secant moduli within 25 %.
    let (et, ec) = (t.summary.youngs_modulus_pa, c.summary.youngs_modulus_pa);
    assert!((et - ec).abs() < 0.25 * et, "{et} vs {ec}");
    // Post-peak: the last sample has risen above 0.8 × the minimum.
    let last = c.rows.last().unwrap().stress[2];
    assert!(last > 0.8 * c.summary.peak_stress_pa);
    assert!(c.summary.bonds_broken_tension > 0);
}

#[test]
fn triax_servo_reaches_confinement_and_the_cycle_cap_is_reported() {
    let p = -1e6;
    let params = LabParams {
        max_cycles: 3000,
        ..Default::default()
    };
    let spec = LabSpec::new(LabTest::Triax, 1.0, Some(p), "S0");
    assert_eq!(spec.name, "triax-S0-p1000kPa");
    let o = run_test(bonded(), &spec, &params, None).expect("triax");
    let s = &o.summary;
    // The isotropic stage met the tolerance 1e-5 of docs/protocols.md §1.4 on every axis.
    let first = o.rows[0];
    for k in 0..3 {
        assert!(
            (first.stress[k] - p).abs() <= 1e-5 * p.abs(),
            "{:?}",
            first.stress
        );
    }
    assert!(s.servo_cycles.unwrap() < params.servo_max_cycles);
    // 3000 cycles is past 2e-4 of axial strain but far from the peak: E is there, the run
    // says it did not reach its stop condition.
    assert!(!s.reached);
    assert!(s.stop_reason.contains("did not reach"), "{}", s.stop_reason);
    assert!(
        s.youngs_modulus_pa > 5e9 && s.youngs_modulus_pa < 50e9,
        "{}",
        s.youngs_modulus_pa
    );
    assert!(s.poisson_ratio > 0.0 && s.poisson_ratio < 0.5);
    // Periodic: no ends, no zones, no platens.
    assert_eq!((s.bonds_broken_ends, s.bonds_broken_middle), (None, None));
    assert_eq!(s.platen_friction, None);
    // The lateral servo holds sxx, syy near p while szz grows in compression.
    let last = o.rows.last().unwrap();
    assert!(last.stress[2] < p - 1e6);
    for k in 0..2 {
        assert!(
            (last.stress[k] - p).abs() < 0.05 * p.abs(),
            "{:?}",
            last.stress
        );
    }
    // Bad input is an error naming the value, not a panic.
    let bad = LabSpec::new(LabTest::Triax, 1.0, Some(1e5), "S0");
    let e = run_test(bonded(), &bad, &params, None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("confinement") && e.contains("100000"), "{e}");
}

#[test]
fn ucs_platens_sit_at_the_former_faces_start_stress_free_and_carry_the_sphere_stress() {
    let mut s = bonded().clone();
    let st = prepare(&mut s, 0.0).expect("set-up");
    let (c, l) = (st.sphere_centre, st.cell_lengths);
    let rate = 1.0;
    let p =
        platens::install(&mut s, &st, rate, Seating::GroundFlat, None, [None; 2]).expect("platens");
    // Ends ground flat: the planes are the former periodic z faces, Lz0 the cell height.
    let w = s.walls();
    assert_eq!(w[p.top].facet_vertices(0)[0].z, c.z + 0.5 * l.z);
    assert_eq!(w[p.bottom].facet_vertices(0)[0].z, c.z - 0.5 * l.z);
    assert!((p.lz0 - l.z).abs() <= 1e-15 * l.z);
    assert!((w[p.top].area() - 1.25f64.powi(2) * l.x * l.y).abs() < 1e-12 * l.x * l.y);
    assert_eq!(w[p.top].velocity().z, -0.5 * rate * l.z);
    assert_eq!(w[p.bottom].velocity().z, 0.5 * rate * l.z);
    // Balls of the rough ends overlap the planes, yet no contact carries a force: stress-free.
    let overlapping = s
        .wall_contacts()
        .outputs()
        .iter()
        .filter(|o| o.gap < 0.0)
        .count();
    assert!(
        overlapping >= 4,
        "{overlapping} balls overlap the platen planes"
    );
    assert_eq!(s.wall_force(p.top).unwrap(), nalgebra::Vector3::zeros());
    assert_eq!(s.wall_force(p.bottom).unwrap(), nalgebra::Vector3::zeros());
    assert_eq!(p.stress(&s).unwrap(), 0.0);
    // The platen strain is −ε̇·t (closed form of two walls at ∓½ε̇·Lz0), t the time cycled.
    let t0 = s.time();
    s.cycle(2000).expect("cycles");
    let t = s.time() - t0;
    let e = p.strain(&s);
    assert!(
        (e + rate * t).abs() < 1e-9 * rate * t,
        "{e} vs {}",
        -rate * t
    );
    // Elastic loading (|e_zz| ~ 1.7e-4, a sixth of the strain at peak): the platen reaction
    // is the force through every cross-section, but spread over the whole cell section
    // A = Lx·Ly, while the cut lateral faces (one loose ball layer each side, of the 5 balls
    // across at resolution 5) carry less than the core the sphere measures: the platen mean
    // is below the sphere's σ_zz by about that area fraction, (4.3/5)² ≈ 0.74, and never above.
    let sp = p.stress(&s).unwrap();
    let (sphere, _) = s.sphere_stress(st.sphere_centre, st.sphere_radius).unwrap();
    let sz = sphere[(2, 2)];
    assert!(sp < 0.0 && sz < 0.0, "platens {sp}, sphere {sz}");
    let f = sp / sz;
    assert!(f > 0.6 && f < 1.02, "platens {sp} vs sphere {sz}: {f}");
    // Compression only: both platens are pushed outward, the lateral reactions are friction
    // (bounded by fric = 0.5 times the normal reaction).
    let (ft, fb) = (
        s.wall_force(p.top).unwrap(),
        s.wall_force(p.bottom).unwrap(),
    );
    assert!(ft.z > 0.0 && fb.z < 0.0);
    assert!(ft.xy().norm() <= 0.5 * ft.z && fb.xy().norm() <= 0.5 * -fb.z);
}

#[test]
fn touching_platens_sit_on_the_outermost_balls_and_non_softbond_is_refused() {
    let mut s = bonded().clone();
    let st = prepare(&mut s, 0.0).expect("set-up");
    let p =
        platens::install(&mut s, &st, 1.0, Seating::Touching, None, [None; 2]).expect("platens");
    // Touching: no ball overlaps a platen, the outermost one touches it (to round-off), and
    // Lz0 is longer than the cell (the cut ends stick out).
    let gaps: Vec<f64> = s.wall_contacts().outputs().iter().map(|o| o.gap).collect();
    let min = gaps.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(min.abs() < 1e-15, "{min}");
    assert!(p.lz0 > st.cell_lengths.z);
    // Only round-off overlaps: well below 1 Pa (the peak is tens of MPa).
    assert!(
        p.stress(&s).unwrap().abs() < 1.0,
        "{}",
        p.stress(&s).unwrap()
    );
    // The platen contacts need soft-bond's `sb_mode`; a linear state gets an error naming it.
    let mut lin = bonded()
        .clone()
        .replace_model(specimens::ContactTemplate::new(models::Linear::default()))
        .expect("linear copy");
    let e = platens::install(&mut lin, &st, 1.0, Seating::GroundFlat, None, [None; 2])
        .unwrap_err()
        .to_string();
    assert!(e.contains("sb_mode") && e.contains("linear"), "{e}");
    let mut s = bonded().clone();
    let st = prepare(&mut s, 0.0).expect("set-up");
    let e = platens::install(&mut s, &st, 0.0, Seating::GroundFlat, None, [None; 2])
        .unwrap_err()
        .to_string();
    assert!(e.contains("ucs strain rate") && e.contains('0'), "{e}");
    // A negative moment-limit multiplier is an error naming its key.
    for (mul, key) in [
        ([Some(-1.0), None], "platen_bmul"),
        ([None, Some(f64::NAN)], "platen_tmul"),
    ] {
        let mut s = bonded().clone();
        let st = prepare(&mut s, 0.0).expect("set-up");
        let e = platens::install(&mut s, &st, 1.0, Seating::GroundFlat, None, mul)
            .unwrap_err()
            .to_string();
        assert!(e.contains(key), "{e}");
    }
}

#[test]
fn platen_friction_zero_gives_no_platen_shear_and_bad_values_name_the_key() {
    let st0 = {
        let mut s = bonded().clone();
        let st = prepare(&mut s, 0.0).expect("set-up");
        (s, st)
    };
    // Shear force of every active ball–platen contact (N): the force minus its normal part.
    let shear = |s: &Solver<models::SoftBond>| -> (f64, f64) {
        let c = s.wall_contacts();
        let (mut fs, mut fn_) = (0.0, 0.0);
        for (o, f) in c.outputs().iter().zip(c.frames()) {
            if o.active {
                let n = o.force.dot(&f.normal);
                fs += (o.force - f.normal * n).norm();
                fn_ += n.abs();
            }
        }
        (fs, fn_)
    };
    let mut out = Vec::new();
    for mu in [Some(0.0), None] {
        let (mut s, st) = st0.clone();
        let p = platens::install(&mut s, &st, 1.0, Seating::GroundFlat, mu, [None; 2])
            .expect("platens");
        // None: the "same fric" of docs/protocols.md §1.4, the bonded template's 0.5.
        assert_eq!(p.friction, mu.unwrap_or(0.5));
        // Elastic loading to |e_zz| ~ 1.7e-4: the specimen widens under the platens.
        s.cycle(2000).expect("cycles");
        let (fs, fn_) = shear(&s);
        let (ft, fb) = (
            s.wall_force(p.top).unwrap(),
            s.wall_force(p.bottom).unwrap(),
        );
        assert!(fn_ > 0.0 && ft.z > 0.0 && fb.z < 0.0, "{fn_} {ft} {fb}");
        out.push((fs, fn_, ft, fb));
    }
    // Lubricated: Coulomb's limit μ·|Fn| = 0, so no contact and no platen carries a shear
    // force (to the round-off of the frame, 1e-12 of the normal force).
    let (fs, fn_, ft, fb) = out[0];
    assert!(fs <= 1e-12 * fn_, "shear {fs} N against normal {fn_} N");
    assert!(ft.xy().norm() <= 1e-12 * ft.z && fb.xy().norm() <= -1e-12 * fb.z);
    // Rough (0.5): the platens hold the widening ends, a shear force of at least 0.1 % of the
    // normal one, and never above the Coulomb limit.
    let (fs, fn_, ..) = out[1];
    assert!(
        fs > 1e-3 * fn_ && fs <= 0.5 * fn_ * (1.0 + 1e-9),
        "{fs} vs {fn_}"
    );
    // Bad values: an error naming the key, the value and the range, from the platens and from
    // the lab parameters.
    for bad in [-0.1, f64::NAN, f64::INFINITY] {
        let (mut s, st) = st0.clone();
        let e = platens::install(&mut s, &st, 1.0, Seating::GroundFlat, Some(bad), [None; 2])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("platen_friction") && e.contains(&bad.to_string()) && e.contains(">= 0"),
            "{e}"
        );
        let params = LabParams {
            platen_friction: Some(bad),
            ..Default::default()
        };
        let spec = LabSpec::new(LabTest::Ucs, 1.0, None, "S0");
        let e = run_test(bonded(), &spec, &params, None)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("platen_friction") && e.contains(&bad.to_string()),
            "{e}"
        );
    }
}

#[test]
fn platen_friction_scene_key_is_parsed_named_and_checked() {
    use specimens::scene::{self, Step};
    let head = "[genesis]\nresolution = 5.0\n\n[[steps]]\nkind = \"genesis\"\n\n[[steps]]\nkind = \"lab\"\n";
    let parse = |extra: &str| scene::parse(Path::new("s.toml"), &format!("{head}{extra}"));
    let ok = parse("test = \"ucs\"\nplaten_friction = 0.25\n").expect("key");
    let Some(Step::Lab { params, spec, .. }) = ok.steps.last() else {
        panic!("a lab step");
    };
    assert_eq!(params.platen_friction, Some(0.25));
    assert_eq!(spec.name, "ucs-current-mu0.25");
    let ok = parse("test = \"ucs\"\n").expect("default");
    let Some(Step::Lab { params, spec, .. }) = ok.steps.last() else {
        panic!("a lab step");
    };
    assert_eq!(
        (params.platen_friction, spec.name.as_str()),
        (None, "ucs-current")
    );
    for (bad, shown) in [("-0.5", "-0.5"), ("nan", "NaN"), ("inf", "inf")] {
        let e = parse(&format!("test = \"ucs\"\nplaten_friction = {bad}\n"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("line 10, `platen_friction`")
                && e.contains(shown)
                && e.contains("finite, >= 0"),
            "{e}"
        );
    }
    let e = parse("test = \"ucs2\"\nplaten_friction = 0.0\n")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`platen_friction`") && e.contains("only `ucs`"),
        "{e}"
    );
}

fn list(specs: &[LabSpec]) -> Vec<LabJob> {
    specs
        .iter()
        .map(|spec| LabJob {
            state: 0,
            spec: spec.clone(),
            params: LabParams {
                vtk: false,
                ..Default::default()
            },
        })
        .collect()
}

#[test]
fn ucs_agrees_with_ucs2_and_run_lists_give_the_same_results_on_one_and_two_jobs() {
    let states = [bonded().clone()];
    let specs = [
        LabSpec::new(LabTest::Ucs, 1.0, None, "S0"),
        LabSpec::new(LabTest::Ucs2, 1.0, None, "S0"),
        LabSpec::new(LabTest::Tt, 1.0, None, "S0"),
    ];
    let jobs = list(&specs);
    let mut seen = Vec::new();
    let two = run_list(&states, &jobs, None, 2, |k, r| {
        assert!(r.is_ok());
        seen.push(k);
    })
    .expect("list");
    seen.sort();
    assert_eq!(seen, [0, 1, 2], "one call per finished run");
    let two: Vec<_> = two.into_iter().map(|r| r.expect("run")).collect();
    let (u, u2) = (&two[0].summary, &two[1].summary);
    assert_eq!((u.test.as_str(), u2.test.as_str()), ("ucs", "ucs2"));
    assert!(
        u.reached && u2.reached,
        "{} / {}",
        u.stop_reason,
        u2.stop_reason
    );
    // The two compression methods: rough platens (μ 0.5) confine the ends, so their peak is
    // at least the domain-strain one (the upper side of the platen bracket
    // |ucs(μ=0)| ≤ |ucs2| ≤ |ucs(μ=0.5)| that verify checks at resolutions 6 and 10), and
    // within 40 % of it (resolution 5 has ~3 balls per end); E within 30 % (the platen strain
    // includes the end zones). Measured 1.34 since the lab set-up rebuilds its contact list;
    // 1.12 before, when contacts missed by the list made the specimen fail early
    // (docs/stability.md §4.3).
    assert!(u.peak_stress_pa < 0.0, "{}", u.peak_stress_pa);
    let ratio = u.peak_stress_pa / u2.peak_stress_pa;
    assert!((1.0..1.4).contains(&ratio), "ucs/ucs2 peak {ratio}");
    let er = u.youngs_modulus_pa / u2.youngs_modulus_pa;
    assert!(er > 0.7 && er < 1.3, "ucs/ucs2 E {er}");
    assert!(
        u.poisson_ratio > 0.0 && u.poisson_ratio < 0.5,
        "{}",
        u.poisson_ratio
    );
    // Post-peak stop: the last sample has risen above 0.8 × the minimum.
    let last = two[0].rows.last().unwrap().stress[2];
    assert!(last > 0.8 * u.peak_stress_pa && u.bonds_broken_tension > 0);
    // Every break is in the end quarters or the middle half, once; the platen friction is
    // the bonded model's.
    for r in [u, u2] {
        let (e, m) = (r.bonds_broken_ends.unwrap(), r.bonds_broken_middle.unwrap());
        assert_eq!(
            e + m,
            r.bonds_broken_tension + r.bonds_broken_shear,
            "{}",
            r.name
        );
        let (pe, pm) = (
            r.bonds_broken_ends_at_peak.unwrap(),
            r.bonds_broken_middle_at_peak.unwrap(),
        );
        assert!(pe <= e && pm <= m, "{}: {pe}/{pm} of {e}/{m}", r.name);
    }
    assert_eq!((u.platen_friction, u2.platen_friction), (Some(0.5), None));
    // One job: the same rows and summaries bit for bit, wall time aside.
    let one = run_list(&states, &jobs[..1], None, 1, |_, _| {}).expect("list");
    let one = one.into_iter().next().unwrap().expect("run");
    assert_eq!(one.rows, two[0].rows);
    let strip = |s: &specimens::lab::LabSummary| specimens::lab::LabSummary {
        wall_seconds: 0.0,
        ..s.clone()
    };
    assert_eq!(strip(&one.summary), strip(&two[0].summary));
    let solo = run_test(&states[0], &specs[2], &jobs[2].params, None).expect("tt");
    assert_eq!(solo.rows, two[2].rows);
    assert_eq!(strip(&solo.summary), strip(&two[2].summary));
    // Bad input: zero jobs is refused; a bad state index fails that run only.
    let e = run_list(&states, &jobs, None, 0, |_, _| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("lab jobs") && e.contains("[1, 1024]"), "{e}");
    let mut bad = jobs[..1].to_vec();
    bad[0].state = 3;
    let r = run_list(&states, &bad, None, 2, |_, _| {}).expect("list");
    let e = r[0].as_ref().unwrap_err().to_string();
    assert!(e.contains("lab state index") && e.contains("< 1"), "{e}");
}

#[test]
fn consecutive_scene_lab_steps_run_as_one_list_in_scene_order() {
    use specimens::scene::{self, Quiet, RunOptions};
    let (out, ckpt) = saved_start("lab-scene-batch");
    let text = format!(
        "jobs = 2\n[output]\nvtk = false\n\n[[steps]]\nkind = \"restore\"\nfile = {:?}\n\n\
         [[steps]]\nkind = \"lab\"\ntest = \"tt2\"\n\n[[steps]]\nkind = \"lab\"\ntest = \"tt\"\n",
        ckpt.display().to_string()
    );
    let sc = scene::parse(&out.join("batch.toml"), &text).expect("scene");
    assert_eq!(sc.jobs, Some(2));
    let run = scene::run_scene(&sc, &RunOptions::new(out.join("run")), &mut Quiet).expect("run");
    let names: Vec<_> = run.lab.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["tt2-current", "tt-current"], "scene order");
    assert!(out.join("run/lab-report.md").exists());
    assert!(out.join("run/lab-tension.svg").exists());
    assert!(out.join("run/lab-tension.png").exists());
    assert!(out.join("run/tt-current/summary.json").exists());
    // The same numbers as the run alone (a restored checkpoint continues bit for bit).
    let solo = solo_tt();
    let t = &run.lab[1];
    assert_eq!(
        (t.peak_stress_pa, t.strain_at_peak, t.cycles),
        (
            solo.summary.peak_stress_pa,
            solo.summary.strain_at_peak,
            solo.summary.cycles
        )
    );
}

#[test]
fn scenes_into_one_folder_make_one_report_of_all_their_runs() {
    use specimens::lab::output::read_run;
    use specimens::lab::report::{RUN_INDEX, stored_runs, write_combined_report};
    use specimens::scene::{self, Quiet, RunOptions};
    let (out, ckpt) = saved_start("lab-scene-combined");
    let dir = out.join("run");
    let scene_with = |labs: &str| {
        let text = format!(
            "jobs = 2\n[output]\nvtk = false\n\n[[steps]]\nkind = \"restore\"\nfile = {:?}\n{labs}",
            ckpt.display().to_string()
        );
        scene::parse(&out.join("s.toml"), &text).expect("scene")
    };
    // The first scene: `tt`, and a `tt2` capped before its peak (not reached: a failed check).
    let a = scene_with(
        "\n[[steps]]\nkind = \"lab\"\ntest = \"tt\"\n\n[[steps]]\nkind = \"lab\"\ntest = \"tt2\"\nname = \"tt2-redo\"\nmax_cycles = 200\n",
    );
    let ra = scene::run_scene(&a, &RunOptions::new(&dir), &mut Quiet).expect("scene a");
    assert_eq!(ra.lab_report, ra.lab, "a fresh folder: only its own runs");
    assert!(!ra.lab[1].reached);
    assert!(
        ra.lab_checks
            .iter()
            .any(|c| c.name == "tt2-redo reached its stop condition")
    );
    let md = std::fs::read_to_string(dir.join("lab-report.md")).unwrap();
    assert!(md.contains("did not reach its stop condition"), "{md}");
    // A folder that is not a run is skipped.
    std::fs::create_dir_all(dir.join("notes")).unwrap();
    // The second scene: `tt2`, and `tt2-redo` again to its stop: it replaces the first's.
    let b = scene_with(
        "\n[[steps]]\nkind = \"lab\"\ntest = \"tt2\"\n\n[[steps]]\nkind = \"lab\"\ntest = \"tt2\"\nname = \"tt2-redo\"\n",
    );
    let rb = scene::run_scene(&b, &RunOptions::new(&dir), &mut Quiet).expect("scene b");
    let names: Vec<_> = rb.lab_report.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(
        names,
        ["tt-current", "tt2-current", "tt2-redo"],
        "earlier runs, then this scene's"
    );
    assert!(rb.lab_report.iter().all(|s| s.reached));
    assert_eq!(
        rb.lab_report[0], ra.lab[0],
        "summary.json reads back as written"
    );
    assert_eq!(&rb.lab_report[1..], &rb.lab[..]);
    let md = std::fs::read_to_string(dir.join("lab-report.md")).unwrap();
    for n in names {
        assert_eq!(md.matches(&format!("| {n} |")).count(), 1, "{n} in\n{md}");
    }
    // The check that needs both scenes: `tt` from the first, `tt2` from the second.
    let tt = rb
        .lab_checks
        .iter()
        .find(|c| c.name == "tt vs tt2 peak (current)")
        .expect("tt vs tt2 check");
    assert!(md.contains("| tt vs tt2 peak (current) |"), "{md}");
    assert!(md.contains(&tt.detail));
    assert!(
        !md.contains("tt2-redo reached its stop condition")
            && !md.contains("did not reach its stop condition"),
        "the capped tt2-redo is gone:\n{md}"
    );
    let svg = std::fs::read_to_string(dir.join("lab-tension.svg")).unwrap();
    assert!(
        svg.contains("tt-current") && svg.contains("tt2-current"),
        "both scenes' curves"
    );
    assert_eq!(
        std::fs::read_to_string(dir.join(RUN_INDEX)).unwrap(),
        "tt-current\ntt2-current\ntt2-redo\n"
    );
    // history.csv reads back bit for bit: the curve is the run's.
    let solo = solo_tt();
    let back = read_run(&dir.join("tt-current"))
        .expect("read")
        .expect("a run");
    assert_eq!(back.rows, solo.rows);
    assert!(read_run(&dir.join("notes")).expect("read").is_none());
    // Bad files are errors naming the file, not a panic nor a run left out.
    let good = std::fs::read(dir.join("tt-current/history.csv")).unwrap();
    std::fs::write(
        dir.join("tt-current/history.csv"),
        format!("{}\n1,2,3\n", specimens::lab::record::HEADER),
    )
    .unwrap();
    let e = stored_runs(&dir).unwrap_err().to_string();
    assert!(
        e.contains("tt-current/history.csv") && e.contains("line 2: 3 columns"),
        "{e}"
    );
    std::fs::write(dir.join("tt-current/history.csv"), good).unwrap();
    std::fs::write(dir.join("tt2-current/summary.json"), "{\"name\": 1}").unwrap();
    let e = write_combined_report(&dir, &[], false)
        .unwrap_err()
        .to_string();
    assert!(e.contains("tt2-current/summary.json"), "{e}");
}
