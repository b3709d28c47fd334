//! Golden closed-form checks of the PFC linear law (docs/models/linear.md §1–4).
//!
//! Every expected value is derived in a comment from the law itself, independently of the model's
//! code. Sign convention: tension positive, force on end 1, `du` = motion of end 2 relative to
//! end 1 (`du.x > 0` opens). Where the numbers are chosen binary-exact (powers of two) the
//! comparison is exact; elsewhere it is to 1e-12 relative.

use contact_api::*;
use models::common::{Dashpot, DashpotMode};
use models::{Linear, LinearState, NormalUpdate};
use nalgebra::Vector3;

type V3 = Vector3<f64>;

/// A single contact driven by contact-frame increments; keeps the gap consistent with `du.x`.
struct Contact {
    m: Linear,
    s: LinearState,
    g: ContactGeometry,
    dt: f64,
    mass: f64,
}

impl Contact {
    fn new(m: Linear, gap: f64) -> Self {
        Contact {
            m,
            s: LinearState::default(),
            g: ContactGeometry::balls(1e-3, 2e-3).with_gap(gap),
            dt: 1e-4,
            mass: 1.0,
        }
    }
    fn step(&mut self, du: V3) -> ContactResponse {
        self.g.gap += du.x;
        let mut input = StepInput::new(self.g, du, V3::zeros(), self.dt);
        input.inertial_mass = self.mass;
        self.m.step(&mut self.s, &input, &())
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs()) + 1e-300
}

fn linear(kn: f64, ks: f64, fric: f64, mode: NormalUpdate) -> Linear {
    Linear {
        kn,
        ks,
        fric,
        mode,
        ..Default::default()
    }
}

#[test]
fn absolute_mode_normal_force_is_minus_kn_times_overlap_on_any_path() {
    // F_n = −kn·δ with δ = rgap − gap, whatever the path (loading, unloading, reloading).
    for rgap in [0.0, 2e-6, -1e-6] {
        let mut c = Contact::new(
            Linear {
                rgap,
                ..linear(1e7, 0.0, 0.0, NormalUpdate::Absolute)
            },
            rgap,
        );
        for dux in [-1e-6, -2e-6, 0.5e-6, 1e-6, -3e-6, 0.25e-6] {
            let r = c.step(V3::new(dux, 0.0, 0.0));
            let overlap = rgap - c.g.gap;
            assert!(
                close(r.force.x, -1e7 * overlap),
                "rgap {rgap}: {} vs {}",
                r.force.x,
                -1e7 * overlap
            );
        }
    }
}

#[test]
fn incremental_mode_matches_absolute_after_loading_from_contact() {
    // Incremental: F_n ← F_n + kn·du.x from F_n = 0 at the touch gap, so after any path that
    // stays in contact F_n = kn·Σdu.x = −kn·δ, the absolute value. Binary-exact numbers.
    let kn = 1024.0;
    let mut inc = Contact::new(linear(kn, 0.0, 0.0, NormalUpdate::Incremental), 0.0);
    let mut abs = Contact::new(linear(kn, 0.0, 0.0, NormalUpdate::Absolute), 0.0);
    for k in 0..8 {
        let dux = if k == 5 {
            2f64.powi(-12)
        } else {
            -(2f64.powi(-11))
        };
        let (ri, ra) = (
            inc.step(V3::new(dux, 0.0, 0.0)),
            abs.step(V3::new(dux, 0.0, 0.0)),
        );
        assert_eq!(ri.force.x, ra.force.x, "step {k}");
        assert_eq!(ri.force.x, kn * inc.g.gap, "step {k}");
    }
    // 7 closing steps of 2^-11 and one opening of 2^-12: δ = 7·2^-11 − 2^-12 = 13·2^-12, F = −13/4.
    assert_eq!(inc.s.force.x, -13.0 / 4.0);
}

#[test]
fn shear_slip_plateau_unloading_and_reloading() {
    // kn = 1024, δ = 2^-10 → Fn = −1; ks = 512, μ = 1/2 → plateau |Fs| = μ·kn·δ = 1/2, reached at
    // u_y = 1/2 / 512 = 2^-10, i.e. after 8 shear steps of 2^-13 (exactly at a step boundary, so
    // the trapezoidal slip energy equals the closed form plateau × plastic slip).
    let (kn, ks, mu) = (1024.0, 512.0, 0.5);
    let du = 2f64.powi(-13);
    for mode in [NormalUpdate::Absolute, NormalUpdate::Incremental] {
        let mut c = Contact::new(linear(kn, ks, mu, mode), 0.0);
        let r = c.step(V3::new(-(2f64.powi(-10)), 0.0, 0.0));
        assert_eq!(r.force.x, -1.0);
        let plateau = 0.5;
        // Loading: Fs = min(ks·u, plateau).
        let mut u = 0.0;
        for k in 1..=12 {
            u += du;
            let r = c.step(V3::new(0.0, du, 0.0));
            let want = (ks * u).min(plateau);
            assert_eq!(r.force.y, want, "{mode:?} loading step {k}");
            let slipping =
                c.m.property(&c.s, &c.g, "lin_slip")
                    .unwrap()
                    .as_scalar()
                    .unwrap();
            assert_eq!(
                slipping,
                if k > 8 { 1.0 } else { 0.0 },
                "{mode:?} slip flag at step {k}"
            );
        }
        // Slip energy = plateau × (u − u_y) = 1/2 · 4·2^-13; strain = Fn²/2kn + Fs²/2ks.
        let e = c.m.energies(&c.s);
        assert_eq!(e.slip, 0.5 * 4.0 * du);
        assert_eq!(e.strain, 1.0 / (2.0 * kn) + 0.25 / (2.0 * ks));
        // Unloading: each reversed step lowers Fs by ks·du = 1/16; from +1/2 it reaches −1/2 after
        // 16 steps and then stays on the negative plateau.
        let mut fs = plateau;
        for k in 1..=20 {
            let r = c.step(V3::new(0.0, -du, 0.0));
            fs = (fs - ks * du).max(-plateau);
            assert_eq!(r.force.y, fs, "{mode:?} unloading step {k}");
        }
        // Reloading: back up elastically with the same stiffness.
        for k in 1..=4 {
            let r = c.step(V3::new(0.0, du, 0.0));
            fs += ks * du;
            assert_eq!(r.force.y, fs, "{mode:?} reloading step {k}");
        }
        // Total slip: 4 + 4 plateau steps of 2^-13 at |Fs| = 1/2.
        assert_eq!(c.m.energies(&c.s).slip, 0.5 * 8.0 * du);
        assert_eq!(c.s.force.x, -1.0);
    }
}

#[test]
fn activation_correction_counts_only_the_part_of_the_step_in_contact() {
    // §2.2 step 2: on the step the contact becomes active while closing, c = δ/|du.x| with
    // δ = rgap − gap_new the overlap at the end of the step (PFC: c = −δ/Δu_n). A contact that goes
    // from gap g = 1 µm to overlap δ = 3 µm moves |du.x| = g + δ = 4 µm, 3/4 of it in contact:
    //   normal: absolute F_n = −kn·δ; incremental F_n = c·kn·du.x = −(3/4)·kn·4 µm = −kn·δ (same);
    //   shear:  F_s = c·ks·du_s = (3/4)·ks·du_s.
    let (kn, ks) = (1e6, 4e5);
    let (g, delta) = (1e-6, 3e-6);
    let du = V3::new(-(g + delta), 2e-6, -1e-6);
    for mode in [NormalUpdate::Absolute, NormalUpdate::Incremental] {
        for open_first in [false, true] {
            let mut c = Contact::new(
                linear(kn, ks, 10.0, mode),
                if open_first { 2.0 * g } else { g },
            );
            if open_first {
                // An open step first: the contact stays inactive and carries nothing.
                let r = c.step(V3::new(-g, 0.0, 0.0));
                assert!(!r.active && r.force == V3::zeros());
            }
            let r = c.step(du);
            assert!(close(c.g.gap, -delta));
            assert!(close(r.force.x, -kn * delta), "{mode:?}: {}", r.force.x);
            assert!(
                close(r.force.y, 0.75 * ks * 2e-6),
                "{mode:?}: {}",
                r.force.y
            );
            assert!(
                close(r.force.z, -0.75 * ks * 1e-6),
                "{mode:?}: {}",
                r.force.z
            );
            // The next step is a full step in contact (c = 1).
            let r = c.step(V3::new(-1e-6, 1e-6, 0.0));
            assert!(close(r.force.x, -kn * (delta + 1e-6)));
            assert!(close(r.force.y, 0.75 * ks * 2e-6 + ks * 1e-6));
        }
    }
}

#[test]
fn dashpot_forces_in_every_mode() {
    // c_n = 2β_n√(m·kn), c_s = 2β_s√(m·ks); F_d = c·du/dt (tension positive on end 1, so a closing
    // du.x < 0 gives a compressive dashpot force and opening a tensile one).
    let (kn, ks, mass, dt): (f64, f64, f64, f64) = (4e6, 1e6, 2.5e-3, 1e-5);
    let (bn, bs) = (0.3, 0.2);
    let cn = 2.0 * bn * (mass * kn).sqrt(); // 2·0.3·100 = 60 N·s/m
    let cs = 2.0 * bs * (mass * ks).sqrt(); // 2·0.2·50 = 20 N·s/m
    assert!(close(cn, 60.0) && close(cs, 20.0));
    let make = |mode: i64, fric: f64| Linear {
        dashpot: Dashpot {
            nratio: bn,
            sratio: bs,
            mode: DashpotMode::from_code(mode).unwrap(),
        },
        ..linear(kn, ks, fric, NormalUpdate::Absolute)
    };
    let run = |m: Linear, steps: &[V3]| {
        let mut c = Contact::new(m, 0.0);
        c.dt = dt;
        c.mass = mass;
        steps
            .iter()
            .map(|du| (c.step(*du), c.s.force))
            .collect::<Vec<_>>()
    };
    for mode in 0..4 {
        let no_tension = mode & 1 == 1;
        let slip_cut = mode & 2 == 2;
        // Closing at 0.1 m/s with a sticking shear of 0.05 m/s: full dashpots in every mode.
        let out = run(make(mode, 10.0), &[V3::new(-1e-6, 5e-7, 0.0); 3]);
        for (r, spring) in &out {
            assert!(close(r.force.x - spring.x, cn * -1e-6 / dt), "mode {mode}");
            assert!(close(r.force.y - spring.y, cs * 5e-7 / dt), "mode {mode}");
        }
        // Opening fast from a small overlap: after closing 2 µm and opening 1 µm the spring gives
        // F_n = −kn·δ = −4e6·1e-6 = −4 N, and opening 1 µm in 10 µs gives F_dn = 60·0.1 = +6 N, so
        // the total is tensile (+2 N) in modes 0 and 2 and is cut to 0 in modes 1 and 3 (the
        // dashpot becomes −F_n).
        let out = run(
            make(mode, 10.0),
            &[V3::new(-2e-6, 0.0, 0.0), V3::new(1e-6, 0.0, 0.0)],
        );
        let (r, spring) = out[1];
        assert!(close(spring.x, -4.0));
        let want = if no_tension {
            0.0
        } else {
            -4.0 + cn * 1e-6 / dt
        };
        assert!(
            (r.force.x - want).abs() < 1e-12,
            "mode {mode}: {} vs {want}",
            r.force.x
        );
        // Slipping (μ small): modes 2 and 3 drop the shear dashpot.
        let out = run(
            make(mode, 0.01),
            &[V3::new(-1e-6, 0.0, 0.0), V3::new(0.0, 1e-5, 0.0)],
        );
        let (r, spring) = out[1];
        assert!(close(spring.y, 0.01 * 4.0), "plateau μ·|Fn| = 0.04");
        let want = if slip_cut { 0.0 } else { cs * 1e-5 / dt };
        assert!(
            close(r.force.y - spring.y, want),
            "mode {mode}: {}",
            r.force.y - spring.y
        );
    }
}

#[test]
fn effective_stiffness_has_the_dashpot_correction() {
    // k_eff = k/(√(1+β²) − β)²; β = 3/4 gives √(25/16) − 3/4 = 1/2, so k_eff = 4k.
    for (beta, factor) in [(0.0, 1.0), (0.75, 4.0)] {
        let m = Linear {
            dashpot: Dashpot {
                nratio: beta,
                sratio: beta,
                mode: DashpotMode::Full,
            },
            ..linear(3e6, 1e6, 0.5, NormalUpdate::Absolute)
        };
        let k = m.effective_stiffness(&LinearState::default(), &ContactGeometry::balls(1.0, 1.0));
        assert!(
            close(k.normal, factor * 3e6) && close(k.shear, factor * 1e6),
            "β {beta}: {k:?}"
        );
        assert_eq!((k.twist, k.bend), (0.0, 0.0));
    }
}

#[test]
fn deformability_sets_kn_from_the_effective_modulus() {
    // kn = E*·π·r²/L, r = min(R1, R2), L = R1 + R2; ball–facet r = L = R; ks = kn/κ*.
    let (emod, kratio) = (2e9, 2.5);
    let pi = std::f64::consts::PI;
    let cases = [
        (ContactGeometry::balls(1e-3, 3e-3), emod * pi * 1e-6 / 4e-3),
        (ContactGeometry::balls(3e-3, 1e-3), emod * pi * 1e-6 / 4e-3),
        (ContactGeometry::ball_facet(2e-3), emod * pi * 2e-3),
    ];
    for (g, kn) in cases {
        let mut m = Linear::default();
        m.apply_method(
            &mut LinearState::default(),
            &g,
            &Method::Deformability { emod, kratio },
        )
        .unwrap();
        assert!(
            close(m.kn, kn) && close(m.ks, kn / kratio),
            "{g:?}: kn {} ks {}",
            m.kn,
            m.ks
        );
        let back = m
            .property(&LinearState::default(), &g, "emod")
            .unwrap()
            .as_scalar()
            .unwrap();
        assert!(close(back, emod), "emod reads back {back}");
        let kr = m
            .property(&LinearState::default(), &g, "kratio")
            .unwrap()
            .as_scalar()
            .unwrap();
        assert!(close(kr, kratio));
    }
    // κ* = 0 means ks = 0.
    let mut m = Linear::default();
    let g = ContactGeometry::balls(1e-3, 1e-3);
    m.apply_method(
        &mut LinearState::default(),
        &g,
        &Method::Deformability { emod, kratio: 0.0 },
    )
    .unwrap();
    assert_eq!(m.ks, 0.0);
    // A user area A gives r = √(A/π), L = 2r: kn = E*·A/(2√(A/π)).
    let a = 4e-6;
    let mut m = Linear {
        user_area: a,
        ..Default::default()
    };
    m.apply_method(
        &mut LinearState::default(),
        &g,
        &Method::Deformability { emod, kratio },
    )
    .unwrap();
    assert!(close(m.kn, emod * a / (2.0 * (a / pi).sqrt())));
}
