//! A list of lab runs together: the summary table, the internal-consistency checks of
//! docs/protocols.md §1.6, and one figure per group (`lab-tension`, `lab-compression`,
//! `lab-triax`, each as `.svg` and `.png`) with `lab-report.md` linking the SVG ones.
//!
//! [`write_report`] covers the runs it is given; [`write_combined_report`] (what a scene
//! writes) covers as well the runs earlier scenes left in the same folder, so scenes run one
//! after the other into one folder (the S0 list, then the S10 and S20-COH ones) end with one
//! report of them all and the checks that need runs of several scenes.
//!
//! # Which runs a check compares
//!
//! A check takes its runs by test, variant and strain rate (and only runs that reached their
//! stop); `ucs` candidates are first narrowed to the roughest platen friction of their rate
//! (the platens of docs/protocols.md §1.4; a lubricated run is a comparison run). A list may still hold
//! several runs of one test, variant and rate that differ in their timestep: in its safety
//! factor (lab key `timestep_safety`, e.g. a convergence check or a coarse probe) or in how
//! often it is recomputed (lab key `timestep_interval`). Each run is then at a *step*: its
//! effective safety factor ([`LabSummary::timestep_safety`]), its effective recompute interval
//! ([`LabSummary::timestep_interval`]; read as 1 in a summary written before it was recorded)
//! and whether either was an override ([`LabSummary::timestep_safety_overridden`],
//! [`LabSummary::timestep_interval_overridden`]). Steps are preferred in this order: the
//! state's own timestep (no override of either) first; then the smaller safety factor (the
//! finer, more accurate Δt); then the smaller interval (1, every cycle, first); a fixed
//! timestep after every automatic one. A check takes the first step at which **every** run it
//! needs exists, and there the first such run in list order: so its runs are all at the
//! state's own timestep when they can be, else all at one overridden safety and interval, and
//! an overridden run (safety or interval) is never compared with one at the state's own
//! timestep, nor with one at another safety or interval, while a set at one step exists. Only
//! when no step has them all does it take each run at its own preferred step, and its detail
//! then says that the timesteps differ and gives each run's. A check whose runs share an
//! overridden timestep names it (the interval too when it is not 1) and the runs in its
//! detail. The `triax` check takes the first step with two or more `triax` runs of the
//! variant, else the preferred run of each confinement. The `ucs2` bracket takes the first
//! step with a `ucs2` run and `ucs` runs at two platen frictions.

use super::output::{
    FigureSign, bad_file, figure_series, lab_figure, mpa_text, read_run, write_figure,
};
use super::{LabOutcome, LabRow, LabSpec, LabSummary, LabTest};
use crate::checkpoint::atomic_write;
use crate::error::{Result, SpecimenError};
use harness::report::plot::Panel;
use std::cmp::Ordering;
use std::fmt::Write as _;
use std::path::Path;

/// One internal-consistency check between runs.
#[derive(Debug, Clone, PartialEq)]
pub struct Consistency {
    /// What is compared, e.g. `tt vs tt2 peak (S0)`.
    pub name: String,
    /// The numbers behind it.
    pub detail: String,
    /// Whether it holds.
    pub passed: bool,
}

/// Relative tolerance (of the larger magnitude) of "the two methods agree": on the peak for
/// `tt` and `tt2`, on Young's modulus for `ucs` and `ucs2` (docs/protocols.md §1.6).
pub const METHOD_AGREEMENT: f64 = 0.10;

/// The timestep a run was made at, as the checks tell runs apart: whether it was an override
/// of the state's own (of the safety factor, [`LabSummary::timestep_safety_overridden`], or of
/// the recompute interval, [`LabSummary::timestep_interval_overridden`]), the effective safety
/// ([`LabSummary::timestep_safety`], `None` for a fixed timestep) and the effective recompute
/// interval ([`LabSummary::timestep_interval`]; `None` for a fixed timestep, and 1 for an
/// automatic one in a summary written before the interval was recorded: every state a scene
/// could make then recomputed every cycle).
#[derive(Debug, Clone, Copy)]
struct Step {
    overridden: bool,
    safety: Option<f64>,
    interval: Option<u32>,
}

fn step(r: &LabSummary) -> Step {
    Step {
        overridden: r.timestep_safety_overridden || r.timestep_interval_overridden,
        safety: r.timestep_safety,
        interval: effective_interval(r),
    }
}

/// [`LabSummary::timestep_interval`], 1 where an automatic timestep's was not recorded.
fn effective_interval(r: &LabSummary) -> Option<u32> {
    r.timestep_interval
        .or_else(|| r.timestep_safety.is_some().then_some(1))
}

/// The preference order of [`Step`]s: the state's own timestep (neither its safety nor its
/// interval overridden) before an override; then the smaller safety factor (the smaller Δt,
/// the more accurate integration); then the smaller recompute interval (1, every cycle,
/// first: Δt never lags the contacts); a fixed timestep after every automatic one.
fn step_order(a: &Step, b: &Step) -> Ordering {
    a.overridden
        .cmp(&b.overridden)
        .then_with(|| match (a.safety, b.safety) {
            (Some(x), Some(y)) => x.total_cmp(&y),
            (Some(_), None) => Ordering::Less,
            (None, Some(_)) => Ordering::Greater,
            (None, None) => Ordering::Equal,
        })
        .then_with(|| match (a.interval, b.interval) {
            (Some(x), Some(y)) => x.cmp(&y),
            (Some(_), None) => Ordering::Less,
            (None, Some(_)) => Ordering::Greater,
            (None, None) => Ordering::Equal,
        })
}

fn at(r: &LabSummary, s: &Step) -> bool {
    step_order(&step(r), s).is_eq()
}

/// The distinct [`Step`]s of `runs`, the preferred first.
fn steps<'a>(runs: impl IntoIterator<Item = &'a LabSummary>) -> Vec<Step> {
    let mut v: Vec<Step> = Vec::new();
    for r in runs {
        if !v.iter().any(|s| at(r, s)) {
            v.push(step(r));
        }
    }
    v.sort_by(step_order);
    v
}

/// The preferred run of `cands`: the first in list order of those at the preferred [`Step`].
fn best<'a>(cands: &[&'a LabSummary]) -> Option<&'a LabSummary> {
    let s = *steps(cands.iter().copied()).first()?;
    cands.iter().copied().find(|r| at(r, &s))
}

/// The runs of `test`, `variant` and `rate` that reached their stop, in list order; for `ucs`
/// with several platen frictions (a lubricated comparison run beside the protocol's) only
/// those with the roughest platens, which are the example's ("same fric" as the bonds, docs/protocols.md §1.4).
fn candidates<'a>(
    runs: &'a [LabSummary],
    test: &str,
    variant: &str,
    rate: f64,
) -> Vec<&'a LabSummary> {
    let matching: Vec<&LabSummary> = runs
        .iter()
        .filter(|r| r.test == test && r.variant == variant && r.strain_rate == rate && r.reached)
        .collect();
    if test == "ucs" {
        let top = matching
            .iter()
            .map(|r| platen_mu(r))
            .fold(f64::NEG_INFINITY, f64::max);
        matching
            .into_iter()
            .filter(|r| platen_mu(r) == top)
            .collect()
    } else {
        matching
    }
}

/// One run per role of a check (`roles[k]`: the candidates of role k, in list order).
struct Picked<'a> {
    /// The chosen run of each role.
    runs: Vec<&'a LabSummary>,
    /// Whether all of them are at one [`Step`].
    same_step: bool,
}

/// The runs a check compares (the rule of the module docs): of the first [`Step`] in
/// [`step_order`] at which every role has a run, each role's first run there; when no step
/// has them all, each role's [`best`] run (`same_step` false: the detail says so). `None`
/// when a role has no run.
fn pick<'a>(roles: &[Vec<&'a LabSummary>]) -> Option<Picked<'a>> {
    if roles.iter().any(Vec::is_empty) {
        return None;
    }
    for s in steps(roles.iter().flatten().copied()) {
        let runs: Option<Vec<&LabSummary>> = roles
            .iter()
            .map(|c| c.iter().copied().find(|r| at(r, &s)))
            .collect();
        if let Some(runs) = runs {
            return Some(Picked {
                runs,
                same_step: true,
            });
        }
    }
    Some(Picked {
        runs: roles.iter().map(|c| best(c)).collect::<Option<_>>()?,
        same_step: false,
    })
}

/// A run's timestep as the details show it: `0.5 (override)`, `0.8 (state's own)`,
/// `0.8 every 10 cycles (override)` (the interval only when it is not 1 or was an override)
/// or `fixed timestep`.
fn safety_text(r: &LabSummary) -> String {
    let Some(f) = r.timestep_safety else {
        return "fixed timestep".into();
    };
    let every = match effective_interval(r) {
        Some(n) if n != 1 || r.timestep_interval_overridden => format!(" every {n} cycles"),
        _ => String::new(),
    };
    let whose = if step(r).overridden {
        "override"
    } else {
        "state's own"
    };
    format!("{f}{every} ({whose})")
}

/// What a check's detail says of the timesteps of its runs: nothing when they are all at one
/// [`Step`] without an override; the common timestep when they share an overridden one; each
/// run's when they differ (no set of runs at one step existed).
fn step_note(runs: &[&LabSummary], same_step: bool) -> String {
    let names = || {
        runs.iter()
            .map(|r| r.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    match runs.first() {
        None => String::new(),
        Some(r) if same_step && !step(r).overridden => String::new(),
        Some(r) if same_step => {
            format!("; timestep safety {} for {}", safety_text(r), names())
        }
        Some(_) => {
            let each = runs
                .iter()
                .map(|r| format!("{} {}", r.name, safety_text(r)))
                .collect::<Vec<_>>()
                .join(", ");
            let one_interval = runs
                .windows(2)
                .all(|w| effective_interval(w[0]) == effective_interval(w[1]));
            if one_interval {
                format!("; timestep safety differs, no runs at one safety: {each}")
            } else {
                format!(
                    "; timestep safety or recompute interval differs, no runs at one timestep: \
                     {each}"
                )
            }
        }
    }
}

/// The platen friction of a `ucs` run (−∞ when not recorded, so it never counts as roughest).
fn platen_mu(r: &LabSummary) -> f64 {
    r.platen_friction.unwrap_or(f64::NEG_INFINITY)
}

/// The platen bracket of docs/protocols.md §1.6 for `variant`: with `ucs` at rate 1.0 run at
/// two or more platen frictions (the protocol's μ = 0.5 and a frictionless μ = 0 run),
/// |peak of the smoothest| ≤ |peak of `ucs2`| ≤ |peak of the roughest|. `ucs2`'s ends are held
/// in z and free laterally, so its end restraint lies between frictionless and rough platens,
/// and so must its strength; this replaces asking the two peaks to agree, which end restraint
/// does not allow. `None` without the runs. The three runs are of the first [`Step`] (in
/// [`step_order`]) that has a `ucs2` run and `ucs` runs at two frictions, each the first in
/// list order of its friction there; without such a step, the [`best`] run of the smoothest
/// and roughest `ucs` and of `ucs2`, and the detail gives their safeties.
fn ucs2_bracket(runs: &[LabSummary], variant: &str) -> Option<Consistency> {
    let ucs: Vec<&LabSummary> = runs
        .iter()
        .filter(|r| {
            r.test == "ucs"
                && r.variant == variant
                && r.strain_rate == 1.0
                && r.reached
                && r.platen_friction.is_some()
        })
        .collect();
    let mid = candidates(runs, "ucs2", variant, 1.0);
    /// The runs of `u` at its smoothest and at its roughest platens, each in list order;
    /// `None` unless `u` has two frictions.
    fn ends<'a>(u: &[&'a LabSummary]) -> Option<[Vec<&'a LabSummary>; 2]> {
        let lo = u.iter().map(|r| platen_mu(r)).fold(f64::INFINITY, f64::min);
        let hi = u
            .iter()
            .map(|r| platen_mu(r))
            .fold(f64::NEG_INFINITY, f64::max);
        (lo < hi)
            .then(|| [lo, hi].map(|m| u.iter().copied().filter(|r| platen_mu(r) == m).collect()))
    }
    let mut chosen = None;
    for s in steps(ucs.iter().chain(&mid).copied()) {
        let u: Vec<&LabSummary> = ucs.iter().copied().filter(|r| at(r, &s)).collect();
        let m = mid.iter().copied().find(|r| at(r, &s));
        if let (Some([lo, hi]), Some(m)) = (ends(&u), m) {
            chosen = Some(([lo[0], m, hi[0]], true));
            break;
        }
    }
    let ([lo, mid, hi], same_step) = match chosen {
        Some(c) => c,
        None => {
            let [lo, hi] = ends(&ucs)?;
            ([best(&lo)?, best(&mid)?, best(&hi)?], false)
        }
    };
    let (a, b, c) = (
        lo.peak_stress_pa.abs(),
        mid.peak_stress_pa.abs(),
        hi.peak_stress_pa.abs(),
    );
    Some(Consistency {
        name: format!(
            "|ucs(mu={})| <= |ucs2| <= |ucs(mu={})| peak ({variant})",
            platen_mu(lo),
            platen_mu(hi)
        ),
        detail: format!(
            "ucs platen friction {}: {a:.4e} <= ucs2 {b:.4e} <= ucs platen friction {}: {c:.4e} Pa{}",
            platen_mu(lo),
            platen_mu(hi),
            step_note(&[lo, mid, hi], same_step)
        ),
        passed: a <= b && b <= c,
    })
}

/// The `ucs2` and `tt2` runs at rate 1.0 of `variant` behind its compression/tension ratio.
fn ratio_roles<'a>(runs: &'a [LabSummary], variant: &str) -> [Vec<&'a LabSummary>; 2] {
    [
        candidates(runs, "ucs2", variant, 1.0),
        candidates(runs, "tt2", variant, 1.0),
    ]
}

/// |peak| of the first run over |peak| of the second.
fn ratio(c: &LabSummary, t: &LabSummary) -> f64 {
    c.peak_stress_pa.abs() / t.peak_stress_pa.abs()
}

/// Compression/tension strength ratio of a variant: |peak of `ucs2`| / |peak of `tt2`| at rate
/// 1.0 (the same loading method both ways; -, dimensionless). With several runs of a test
/// (runs differing in timestep safety or recompute interval) the two are picked by the rule of
/// the module docs: at the state's own timestep where both have one, else both at one
/// overridden safety and interval (the smallest such), else each test's preferred run. `None`
/// without both runs.
pub fn compression_tension_ratio(runs: &[LabSummary], variant: &str) -> Option<f64> {
    let p = pick(&ratio_roles(runs, variant))?;
    Some(ratio(p.runs[0], p.runs[1]))
}

fn variants(runs: &[LabSummary]) -> Vec<String> {
    let mut v: Vec<String> = Vec::new();
    for r in runs {
        if !v.contains(&r.variant) {
            v.push(r.variant.clone());
        }
    }
    v
}

/// The checks of docs/protocols.md §1.6 that the given runs allow (each needs its runs,
/// reached their stop):
/// * `tt` vs `tt2` peak within [`METHOD_AGREEMENT`], per variant, at rate 1.0;
/// * `ucs` vs `ucs2` Young's modulus within [`METHOD_AGREEMENT`], per variant, at rate 1.0
///   (the `ucs` run with the protocol's platens, the roughest, see the module docs): the
///   elastic response does not depend on the end restraint, the peak does;
/// * when `ucs` was also run with smoother platens: the peak bracket
///   |ucs(μ=0)| ≤ |ucs2| ≤ |ucs(μ=0.5)| (`ucs2_bracket`);
/// * rate-0.1 peak magnitude ≤ rate-1.0 peak magnitude, per test and variant;
/// * the compression/tension ratio of S10 and of S20-COH above S0's;
/// * the `triax` peak deviator magnitude strictly growing with the confinement magnitude.
///
/// Every run that did not reach its stop condition is a failed check of its own.
///
/// Where several runs could serve (runs differing only in timestep safety or recompute
/// interval), the runs of a check are chosen by the rule of the module docs: all at the
/// state's own timestep where possible, else all at one overridden safety and interval (the
/// smallest), and the detail names the timestep whenever an override is involved.
pub fn consistency(runs: &[LabSummary]) -> Vec<Consistency> {
    let mut out = Vec::new();
    for r in runs.iter().filter(|r| !r.reached) {
        out.push(Consistency {
            name: format!("{} reached its stop condition", r.name),
            detail: r.stop_reason.clone(),
            passed: false,
        });
    }
    for v in variants(runs) {
        let tt = [
            candidates(runs, "tt", &v, 1.0),
            candidates(runs, "tt2", &v, 1.0),
        ];
        if let Some(p) = pick(&tt) {
            let (a, b) = (p.runs[0], p.runs[1]);
            let (pa, pb) = (a.peak_stress_pa.abs(), b.peak_stress_pa.abs());
            // Relative to the larger magnitude, so the check is symmetric in a and b.
            let dev = (pa - pb).abs() / pa.max(pb);
            out.push(Consistency {
                name: format!("tt vs tt2 peak ({v})"),
                detail: format!(
                    "{pa:.4e} vs {pb:.4e} Pa: {:.1} % (allowed {:.0} %){}",
                    100.0 * dev,
                    100.0 * METHOD_AGREEMENT,
                    step_note(&p.runs, p.same_step)
                ),
                passed: dev <= METHOD_AGREEMENT,
            });
        }
        let ucs = [
            candidates(runs, "ucs", &v, 1.0),
            candidates(runs, "ucs2", &v, 1.0),
        ];
        if let Some(p) = pick(&ucs) {
            let (a, b) = (p.runs[0], p.runs[1]);
            let (ea, eb) = (a.youngs_modulus_pa, b.youngs_modulus_pa);
            let dev = (ea - eb).abs() / ea.abs().max(eb.abs());
            let mu = a
                .platen_friction
                .map_or(String::new(), |m| format!(" (platen friction {m})"));
            out.push(Consistency {
                name: format!("ucs vs ucs2 E ({v})"),
                detail: format!(
                    "{ea:.4e} vs {eb:.4e} Pa: {:.1} % (allowed {:.0} %){mu}{}",
                    100.0 * dev,
                    100.0 * METHOD_AGREEMENT,
                    step_note(&p.runs, p.same_step)
                ),
                // A NaN modulus (no elastic fit) fails.
                passed: dev <= METHOD_AGREEMENT,
            });
        }
        out.extend(ucs2_bracket(runs, &v));
        for t in LabTest::ALL {
            let roles = [
                candidates(runs, t.name(), &v, 1.0),
                candidates(runs, t.name(), &v, 0.1),
            ];
            if let Some(p) = pick(&roles) {
                let (fast, slow) = (p.runs[0], p.runs[1]);
                let (pf, ps) = (fast.peak_stress_pa.abs(), slow.peak_stress_pa.abs());
                out.push(Consistency {
                    name: format!("{} rate 0.1 peak <= rate 1.0 peak ({v})", t.name()),
                    detail: format!("{ps:.4e} vs {pf:.4e} Pa{}", step_note(&p.runs, p.same_step)),
                    passed: ps <= pf,
                });
            }
        }
    }
    for v in ["S10", "S20-COH"] {
        // The four runs at one step where possible, S0's pair as well as the variant's.
        let [c0, t0] = ratio_roles(runs, "S0");
        let [c, t] = ratio_roles(runs, v);
        if let Some(p) = pick(&[c0, t0, c, t]) {
            let (base, r) = (ratio(p.runs[0], p.runs[1]), ratio(p.runs[2], p.runs[3]));
            out.push(Consistency {
                name: format!("compression/tension ratio {v} > S0"),
                detail: format!("{r:.3} vs {base:.3}{}", step_note(&p.runs, p.same_step)),
                passed: r > base,
            });
        }
    }
    for v in variants(runs) {
        let tri: Vec<&LabSummary> = runs
            .iter()
            .filter(|r| {
                r.test == "triax"
                    && r.variant == v
                    && r.reached
                    && r.confinement_pa.is_some()
                    && r.peak_deviator_pa.is_some()
            })
            .collect();
        // The runs of the first step with two or more; else the preferred run per
        // confinement.
        let one_step = steps(tri.iter().copied()).into_iter().find_map(|s| {
            let at_s: Vec<&LabSummary> = tri.iter().copied().filter(|r| at(r, &s)).collect();
            (at_s.len() >= 2).then_some(at_s)
        });
        let same_step = one_step.is_some();
        let mut chosen = one_step.unwrap_or_else(|| {
            let mut per_p: Vec<&LabSummary> = Vec::new();
            for r in &tri {
                if per_p.iter().any(|q| q.confinement_pa == r.confinement_pa) {
                    continue;
                }
                let same_p: Vec<&LabSummary> = tri
                    .iter()
                    .copied()
                    .filter(|q| q.confinement_pa == r.confinement_pa)
                    .collect();
                per_p.extend(best(&same_p));
            }
            per_p
        });
        if chosen.len() < 2 {
            continue;
        }
        let key = |r: &LabSummary| r.confinement_pa.map_or(f64::NAN, f64::abs);
        chosen.sort_by(|a, b| key(a).total_cmp(&key(b)));
        let q = |r: &LabSummary| r.peak_deviator_pa.map_or(f64::NAN, f64::abs);
        let grows = chosen.windows(2).all(|w| q(w[1]) > q(w[0]));
        let detail = chosen
            .iter()
            .map(|r| format!("{:.0} kPa: {:.3e}", key(r) / 1e3, q(r)))
            .collect::<Vec<_>>()
            .join(", ");
        out.push(Consistency {
            name: format!("triax peak deviator grows with confinement ({v})"),
            detail: format!("{detail}{}", step_note(&chosen, same_step)),
            passed: grows,
        });
    }
    out
}

fn num(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.4e}")
    } else {
        "-".into()
    }
}

/// The bonds broken in the end quarters and the middle half, `ends/middle`, over the run and
/// up to the peak (`-` for `triax`).
fn zones(r: &LabSummary) -> String {
    match (
        r.bonds_broken_ends,
        r.bonds_broken_middle,
        r.bonds_broken_ends_at_peak,
        r.bonds_broken_middle_at_peak,
    ) {
        (Some(e), Some(m), Some(pe), Some(pm)) => format!("{e}/{m} ({pe}/{pm})"),
        _ => "-".into(),
    }
}

/// The summary table in Markdown: test, variant, rate, confinement, platen friction (`ucs`),
/// timestep safety factor (-, marked `(override)` when the run set it,
/// [`LabSummary::timestep_safety_overridden`]), timestep recompute interval (cycles, marked
/// the same way, [`LabSummary::timestep_interval_overridden`]) and timestep at the start of
/// loading (s), peak,
/// strain at peak, E, ν, compression/tension ratio (on `ucs2` rows), bonds broken
/// (tension/shear of total, and end quarters/middle half), cycles, wall time, stop.
pub fn markdown_table(runs: &[LabSummary]) -> String {
    let mut s = String::from(
        "| run | test | variant | rate (1/s) | p (Pa) | platen fric | dt safety | dt interval | dt (s) | peak szz (Pa) | e_zz at peak | E (Pa) | nu | C/T | bonds broken t/s of total | broken ends/middle (to peak) | cycles | wall (s) | stop |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in runs {
        let ct = if r.test == "ucs2" {
            compression_tension_ratio(runs, &r.variant).map_or("-".into(), |x| format!("{x:.2}"))
        } else {
            "-".into()
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {ct} | {}/{} of {} | {} | {} | {:.1} | {} |",
            r.name,
            r.test,
            r.variant,
            r.strain_rate,
            r.confinement_pa.map_or("-".into(), |p| format!("{p:.3e}")),
            r.platen_friction.map_or("-".into(), |m| format!("{m}")),
            match (r.timestep_safety, r.timestep_safety_overridden) {
                (Some(f), true) => format!("{f} (override)"),
                (Some(f), false) => format!("{f}"),
                (None, _) => "-".into(),
            },
            match (r.timestep_interval, r.timestep_interval_overridden) {
                (Some(n), true) => format!("{n} (override)"),
                (Some(n), false) => format!("{n}"),
                (None, _) => "-".into(),
            },
            num(r.timestep_s),
            num(r.peak_stress_pa),
            num(r.strain_at_peak),
            num(r.youngs_modulus_pa),
            if r.poisson_ratio.is_finite() {
                format!("{:.3}", r.poisson_ratio)
            } else {
                "-".into()
            },
            r.bonds_broken_tension,
            r.bonds_broken_shear,
            r.bonds_total,
            zones(r),
            r.cycles,
            r.wall_seconds,
            r.stop_reason
        );
    }
    s
}

/// The summary table as plain text for a terminal: run, rate, peak σ_zz, e_zz at peak, E,
/// ν, compression/tension ratio (on `ucs2` rows), bonds broken in tension/shear and in the end
/// quarters/middle half, cycles, wall time and a note when the run did not reach its stop
/// condition.
pub fn text_table(runs: &[LabSummary]) -> String {
    let w = runs.iter().map(|r| r.name.len()).max().unwrap_or(4).max(4);
    let mut s = format!(
        "{:<w$} {:>7} {:>12} {:>11} {:>11} {:>7} {:>6} {:>11} {:>21} {:>9} {:>9}\n",
        "run",
        "rate",
        "peak (Pa)",
        "e at peak",
        "E (Pa)",
        "nu",
        "C/T",
        "broken t/s",
        "ends/mid (to peak)",
        "cycles",
        "wall (s)"
    );
    for r in runs {
        let ct = if r.test == "ucs2" {
            compression_tension_ratio(runs, &r.variant).map_or("-".into(), |x| format!("{x:.2}"))
        } else {
            "-".into()
        };
        let _ = writeln!(
            s,
            "{:<w$} {:>7} {:>12} {:>11} {:>11} {:>7} {:>6} {:>11} {:>21} {:>9} {:>9.1}{}",
            r.name,
            r.strain_rate,
            num3(r.peak_stress_pa),
            num3(r.strain_at_peak),
            num3(r.youngs_modulus_pa),
            if r.poisson_ratio.is_finite() {
                format!("{:.3}", r.poisson_ratio)
            } else {
                "-".into()
            },
            ct,
            format!("{}/{}", r.bonds_broken_tension, r.bonds_broken_shear),
            zones(r),
            r.cycles,
            r.wall_seconds,
            if r.reached {
                String::new()
            } else {
                format!("  {}", r.stop_reason)
            }
        );
    }
    s
}

fn num3(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.3e}")
    } else {
        "-".into()
    }
}

/// The consistency checks in Markdown.
pub fn markdown_checks(checks: &[Consistency]) -> String {
    let mut s = String::from("| check | numbers | result |\n|---|---|---|\n");
    for c in checks {
        let _ = writeln!(
            s,
            "| {} | {} | {} |",
            c.name,
            c.detail,
            if c.passed { "pass" } else { "FAIL" }
        );
    }
    s
}

/// Writes `lab-report.md` and the group figures into `dir` for `runs` alone (in their
/// order); returns the consistency checks. Runs already in `dir` are not read (see
/// [`write_combined_report`] for that).
pub fn write_report(
    dir: &Path,
    runs: &[(LabSpec, LabOutcome)],
    compression_positive: bool,
) -> Result<Vec<Consistency>> {
    let entries: Vec<Entry> = runs
        .iter()
        .map(|(sp, o)| (sp.test, &o.summary, o.rows.as_slice()))
        .collect();
    write_files(dir, &entries, FigureSign::of(compression_positive))
}

/// The run index of a folder: the names of the runs its `lab-report.md` covers, one a line,
/// in the report's order (written by [`write_combined_report`], read by [`stored_runs`]).
pub const RUN_INDEX: &str = "lab-runs.txt";

/// The lab runs in `dir` (each a folder `dir/<run name>/` holding `summary.json` and
/// `history.csv`, [`read_run`]), in a stable order: first those [`RUN_INDEX`] lists, in its
/// order, then any others sorted by name (byte order). Folders without `summary.json` are not
/// runs and are skipped, as are index lines naming no such folder (a run deleted since).
/// A missing `dir` holds no runs. Errors name the file: an unreadable folder or index, a
/// `summary.json` or `history.csv` that cannot be parsed, a run without its `history.csv`.
pub fn stored_runs(dir: &Path) -> Result<Vec<LabOutcome>> {
    let io = |path: &Path| {
        let path = path.display().to_string();
        move |e| SpecimenError::Io { path, source: e }
    };
    let entries = match std::fs::read_dir(dir) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        r => r.map_err(io(dir))?,
    };
    let mut folders = Vec::new();
    for e in entries {
        let path = e.map_err(io(dir))?.path();
        // Run names are ASCII ([`LabSpec::validate`]): a folder whose name is not UTF-8 is
        // not one.
        if let Some(name) = path.file_name().and_then(|n| n.to_str())
            && path.is_dir()
        {
            folders.push(name.to_string());
        }
    }
    folders.sort();
    let index_path = dir.join(RUN_INDEX);
    let index = match std::fs::read_to_string(&index_path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => String::new(),
        r => r.map_err(io(&index_path))?,
    };
    let mut order: Vec<String> = Vec::new();
    for name in index.lines().map(str::trim).filter(|n| !n.is_empty()) {
        if folders.iter().any(|f| f == name) && !order.iter().any(|o| o == name) {
            order.push(name.to_string());
        }
    }
    for f in folders {
        if !order.contains(&f) {
            order.push(f);
        }
    }
    let mut runs = Vec::new();
    for name in order {
        if let Some(r) = read_run(&dir.join(&name))? {
            runs.push(r);
        }
    }
    Ok(runs)
}

/// What [`write_combined_report`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct CombinedReport {
    /// Every run the report covers, in its order: the earlier ones, then the given ones.
    pub runs: Vec<LabSummary>,
    /// How many of [`CombinedReport::runs`] (the first ones) were read from the folder.
    pub earlier: usize,
    /// The consistency checks over [`CombinedReport::runs`].
    pub checks: Vec<Consistency>,
}

/// Writes `lab-report.md`, the group figures and [`RUN_INDEX`] into `dir` for every lab run
/// there: the runs earlier scenes left ([`stored_runs`], curves from their `history.csv`),
/// then `runs` (the current scene's, in their order). A run of `runs` replaces the stored
/// run of the same name (its folder; the current scene has just rewritten it) and takes its
/// place at the end. In a folder with no earlier runs this is [`write_report`] plus the
/// index.
pub fn write_combined_report(
    dir: &Path,
    runs: &[(LabSpec, LabOutcome)],
    compression_positive: bool,
) -> Result<CombinedReport> {
    let earlier: Vec<(LabTest, LabOutcome)> = stored_runs(dir)?
        .into_iter()
        .filter(|o| !runs.iter().any(|(sp, _)| sp.name == o.summary.name))
        .map(|o| {
            // `read_summary` has checked the test name already; a second look costs nothing.
            let path = dir.join(&o.summary.name).join("summary.json");
            LabTest::parse(&o.summary.test)
                .map(|t| (t, o))
                .map_err(|e| bad_file(&path, e))
        })
        .collect::<Result<_>>()?;
    let mut entries: Vec<Entry> = earlier
        .iter()
        .map(|(t, o)| (*t, &o.summary, o.rows.as_slice()))
        .collect();
    entries.extend(
        runs.iter()
            .map(|(sp, o)| (sp.test, &o.summary, o.rows.as_slice())),
    );
    let checks = write_files(dir, &entries, FigureSign::of(compression_positive))?;
    let mut index: String = earlier
        .iter()
        .map(|(_, o)| o.summary.name.as_str())
        .chain(runs.iter().map(|(sp, _)| sp.name.as_str()))
        .flat_map(|n| [n, "\n"])
        .collect();
    if index.is_empty() {
        index.push('\n');
    }
    atomic_write(&dir.join(RUN_INDEX), index.as_bytes())?;
    Ok(CombinedReport {
        runs: entries.iter().map(|(_, s, _)| (*s).clone()).collect(),
        earlier: earlier.len(),
        checks,
    })
}

/// A run as the report needs it: its test (which curve), its summary, its history.
type Entry<'a> = (LabTest, &'a LabSummary, &'a [LabRow]);

/// How far apart two peaks may be (ratio of magnitudes) and still share a panel of a group
/// figure: a much stronger line would flatten the others.
const PANEL_RATIO: f64 = 1.5;

/// The same for the strain reached (ratio of the largest |e_zz|): a much longer line would
/// squeeze the others into a corner.
const PANEL_STRAIN_RATIO: f64 = 2.5;

/// The panels of a group figure: the lines sorted by |peak| and cut where a peak passes
/// [`PANEL_RATIO`] times the first of its panel, or its largest |e_zz| [`PANEL_STRAIN_RATIO`]
/// times that one's (so the 10 MPa triax curve gets a panel of its own and the low
/// confinements stay readable); within a panel, the given order. Each panel's title gives
/// its confinements (`triax`) or its range of peaks.
fn panels(lines: Vec<(harness::report::plot::Series, Option<f64>)>, triax: bool) -> Vec<Panel> {
    let peak = |s: &harness::report::plot::Series| s.mark.as_ref().map_or(0.0, |m| m.at.1.abs());
    let reach = |s: &harness::report::plot::Series| {
        s.points
            .iter()
            .map(|p| p.0.abs())
            .filter(|x| x.is_finite())
            .fold(0.0, f64::max)
    };
    let mut order: Vec<usize> = (0..lines.len()).collect();
    order.sort_by(|&a, &b| peak(&lines[a].0).total_cmp(&peak(&lines[b].0)));
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for k in order {
        let (s, first) = (&lines[k].0, groups.last().map(|g| &lines[g[0]].0));
        match first {
            Some(f)
                if peak(s) <= PANEL_RATIO * peak(f)
                    && reach(s) <= PANEL_STRAIN_RATIO * reach(f)
                    && reach(f) <= PANEL_STRAIN_RATIO * reach(s) =>
            {
                groups.last_mut().expect("a first line").push(k)
            }
            _ => groups.push(vec![k]),
        }
    }
    let several = groups.len() > 1;
    groups
        .into_iter()
        .map(|mut g| {
            g.sort_unstable();
            let title = if !several {
                String::new()
            } else if triax {
                let ps: Vec<f64> = g.iter().filter_map(|&k| lines[k].1).map(f64::abs).collect();
                let lo = ps.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = ps.iter().copied().fold(0.0, f64::max);
                if lo == hi {
                    format!("p = {}", confinement_text(lo))
                } else {
                    format!("p = {} to {}", confinement_text(lo), confinement_text(hi))
                }
            } else {
                let pk: Vec<f64> = g.iter().map(|&k| peak(&lines[k].0)).collect();
                let lo = pk.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = pk.iter().copied().fold(0.0, f64::max);
                if g.len() == 1 {
                    format!("|peak| {}", mpa_text(hi * 1e6))
                } else {
                    format!("|peak| {} to {}", mpa_text(lo * 1e6), mpa_text(hi * 1e6))
                }
            };
            Panel {
                title,
                series: g.iter().map(|&k| lines[k].0.clone()).collect(),
            }
        })
        .collect()
}

/// A confinement magnitude (Pa) in kPa below 1 MPa, else MPa.
fn confinement_text(p: f64) -> String {
    if p < 1e6 {
        format!("{} kPa", p / 1e3)
    } else {
        format!("{} MPa", p / 1e6)
    }
}

/// `lab-report.md` and the group figures of `runs`, in their order, drawn in `sign`'s
/// convention.
fn write_files(dir: &Path, runs: &[Entry], sign: FigureSign) -> Result<Vec<Consistency>> {
    let summaries: Vec<LabSummary> = runs.iter().map(|(_, s, _)| (*s).clone()).collect();
    let checks = consistency(&summaries);
    let mut md = String::from("# Lab tests (docs/protocols.md §1.3–1.4)\n\n");
    md.push_str(
        "Stresses in Pa, tension positive (compression negative); strains extension positive.\n\n",
    );
    md.push_str(&markdown_table(&summaries));
    md.push_str("\n## Consistency checks\n\n");
    md.push_str(&markdown_checks(&checks));
    md.push_str("\n## Figures\n\n");
    let _ = writeln!(
        md,
        "Stresses in MPa and strains in %, {}; each peak marked.\n",
        match sign {
            FigureSign::TensionPositive => "tension and extension positive",
            FigureSign::CompressionPositive => "compression and shortening positive",
        }
    );
    type Pick<'a> = &'a dyn Fn(LabTest) -> bool;
    let groups: [(&str, &str, Pick, LabTest); 3] = [
        (
            "lab-tension.svg",
            "tension (tt, tt2)",
            &|t| t.is_tension(),
            LabTest::Tt,
        ),
        (
            "lab-compression.svg",
            "unconfined compression (ucs, ucs2)",
            &|t| matches!(t, LabTest::Ucs | LabTest::Ucs2),
            LabTest::Ucs,
        ),
        (
            "lab-triax.svg",
            "triaxial compression",
            &|t| t == LabTest::Triax,
            LabTest::Triax,
        ),
    ];
    for (file, title, pick, axis_test) in groups {
        let lines: Vec<_> = runs
            .iter()
            .filter(|(t, _, rows)| pick(*t) && !rows.is_empty())
            .map(|(t, s, rows)| (figure_series(&s.name, *t, rows, sign), s.confinement_pa))
            .collect();
        if lines.is_empty() {
            continue;
        }
        let panels = panels(lines, axis_test == LabTest::Triax);
        let width = if panels.len() > 1 { 1500 } else { 1100 };
        let fig = lab_figure(title, axis_test, sign, (width, 650), panels, true);
        write_figure(&dir.join(file), &fig)?;
        let _ = writeln!(md, "![{title}]({file})\n");
    }
    atomic_write(&dir.join("lab-report.md"), md.as_bytes())?;
    Ok(checks)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn summary(test: &str, variant: &str, rate: f64, p: Option<f64>, peak: f64) -> LabSummary {
        LabSummary {
            name: format!("{test}-{variant}-{rate}-{p:?}"),
            test: test.into(),
            variant: variant.into(),
            strain_rate: rate,
            confinement_pa: p,
            peak_stress_pa: peak,
            strain_at_peak: 0.0,
            peak_deviator_pa: p.map(|p| peak - p),
            youngs_modulus_pa: 1e10,
            poisson_ratio: 0.2,
            modulus_definition: String::new(),
            bonds_total: 100,
            bonds_broken_tension: 1,
            bonds_broken_shear: 0,
            bonds_broken_ends: p.is_none().then_some(0),
            bonds_broken_middle: p.is_none().then_some(1),
            bonds_broken_ends_at_peak: p.is_none().then_some(0),
            bonds_broken_middle_at_peak: p.is_none().then_some(0),
            platen_friction: (test == "ucs").then_some(0.5),
            timestep_safety: Some(0.8),
            timestep_safety_overridden: false,
            timestep_interval: Some(1),
            timestep_interval_overridden: false,
            timestep_s: 1e-7,
            cycles: 10,
            servo_cycles: None,
            wall_seconds: 0.0,
            balls: 10,
            stop_reason: "post-peak".into(),
            reached: true,
            energy: None,
        }
    }

    #[test]
    fn checks_pass_and_fail_on_the_numbers() {
        let mut runs = vec![
            summary("tt", "S0", 1.0, None, 5e6),
            summary("tt2", "S0", 1.0, None, 5.3e6),
            summary("tt", "S0", 0.1, None, 4.9e6),
            summary("ucs2", "S0", 1.0, None, -30e6),
            summary("tt2", "S10", 1.0, None, 6e6),
            summary("ucs2", "S10", 1.0, None, -60e6),
            summary("triax", "S0", 1.0, Some(-1e5), -40e6),
            summary("triax", "S0", 1.0, Some(-1e6), -45e6),
        ];
        let c = consistency(&runs);
        assert_eq!(c.len(), 4, "{c:?}");
        assert!(c.iter().all(|c| c.passed), "{c:?}");
        assert!((compression_tension_ratio(&runs, "S10").unwrap() - 10.0).abs() < 1e-12);
        // tt2 12 % off, a slower run stronger, a weaker triax at higher p, a run that never
        // stopped: four failures.
        runs[1].peak_stress_pa = 5.7e6;
        runs[2].peak_stress_pa = 5.1e6;
        runs[7].peak_stress_pa = -20e6;
        runs[7].peak_deviator_pa = Some(-19e6);
        runs.push(summary("ucs2", "S20-COH", 1.0, None, -1e6));
        runs[8].reached = false;
        let c = consistency(&runs);
        assert_eq!(c.iter().filter(|c| !c.passed).count(), 4, "{c:?}");
    }

    #[test]
    fn a_line_much_stronger_or_longer_than_the_others_gets_a_panel_of_its_own() {
        use harness::report::plot::{Mark, Series};
        // Peak |q| and strain reach of the five triax confinements at resolution 4.
        let line = |peak: f64, reach: f64| Series {
            label: format!("{peak}"),
            points: vec![(0.0, 0.0), (-reach, peak)],
            mark: Some(Mark {
                at: (-reach, peak),
                text: String::new(),
            }),
        };
        let lines = vec![
            (line(-76.9, 0.66), Some(-10e6)),
            (line(-44.9, 0.19), Some(-1e6)),
            (line(-41.8, 0.18), Some(-500e3)),
            (line(-40.0, 0.17), Some(-100e3)),
            (line(-39.7, 0.17), Some(-10e3)),
        ];
        let p = panels(lines.clone(), true);
        assert_eq!(p.len(), 2, "{p:?}");
        assert_eq!(p[0].title, "p = 10 kPa to 1 MPa");
        // List order kept within a panel.
        let labels: Vec<&str> = p[0].series.iter().map(|s| s.label.as_str()).collect();
        assert_eq!(labels, ["-44.9", "-41.8", "-40", "-39.7"]);
        assert_eq!(p[1].title, "p = 10 MPa");
        // Lines within 1.5x in peak and 2.5x in strain share one untitled panel.
        let p = panels(lines[1..].to_vec(), true);
        assert_eq!((p.len(), p[0].title.as_str()), (1, ""));
        // A line three times longer but no stronger is split off too.
        let p = panels(vec![lines[1].clone(), (line(-44.0, 0.6), None)], false);
        assert_eq!(p.len(), 2);
        assert_eq!(p[0].title, "|peak| 44.00 MPa");
    }

    #[test]
    fn ucs_checks_its_modulus_against_ucs2_and_its_slower_run() {
        let ok =
            |name: &str, c: &[Consistency]| c.iter().find(|c| c.name == name).map(|c| c.passed);
        let e = "ucs vs ucs2 E (S0)";
        let mut runs = vec![
            summary("ucs2", "S0", 1.0, None, -30e6),
            summary("ucs", "S0", 1.0, None, -38e6),
            summary("ucs", "S0", 0.1, None, -37.9e6),
        ];
        runs[0].youngs_modulus_pa = 28.1e9;
        runs[1].youngs_modulus_pa = 26.5e9;
        let c = consistency(&runs);
        assert_eq!(c.len(), 2, "{c:?}");
        // The peaks are 21 % apart, which end restraint allows; E 1.6 of 28.1 GPa = 5.7 %:
        // within 10 %; the slower run is weaker.
        assert_eq!(ok(e, &c), Some(true), "{c:?}");
        let d = &c.iter().find(|c| c.name == e).unwrap().detail;
        assert!(
            d.starts_with("2.6500e10 vs 2.8100e10 Pa: 5.7 % (allowed 10 %)"),
            "{d}"
        );
        assert_eq!(
            ok("ucs rate 0.1 peak <= rate 1.0 peak (S0)", &c),
            Some(true)
        );
        // 25 vs 28.1 GPa: 11.0 % of the larger, a failure; the rate check compares magnitudes
        // (−38.1 MPa is the stronger compression although the larger number).
        runs[1].youngs_modulus_pa = 25e9;
        runs[2].peak_stress_pa = -38.1e6;
        let c = consistency(&runs);
        assert_eq!(ok(e, &c), Some(false), "{c:?}");
        assert_eq!(
            ok("ucs rate 0.1 peak <= rate 1.0 peak (S0)", &c),
            Some(false)
        );
        // 9.9 % apart passes whichever is the larger; no modulus (NaN) fails; a ucs that did
        // not reach its stop takes no part and is a failure of its own.
        runs[1].youngs_modulus_pa = 28.1e9 * 0.901;
        assert_eq!(ok(e, &consistency(&runs)), Some(true));
        runs[1].youngs_modulus_pa = 28.1e9 / 0.901;
        assert_eq!(ok(e, &consistency(&runs)), Some(true));
        runs[1].youngs_modulus_pa = f64::NAN;
        assert_eq!(ok(e, &consistency(&runs)), Some(false));
        runs[1].reached = false;
        let c = consistency(&runs);
        assert_eq!(ok(e, &c), None, "{c:?}");
        assert_eq!(
            ok(&format!("{} reached its stop condition", runs[1].name), &c),
            Some(false)
        );
    }

    #[test]
    fn a_lubricated_ucs_run_brackets_ucs2_and_leaves_the_protocol_checks_to_the_rough_one() {
        let ok =
            |name: &str, c: &[Consistency]| c.iter().find(|c| c.name == name).map(|c| c.passed);
        let mut smooth = summary("ucs", "S0", 1.0, None, -26e6);
        smooth.platen_friction = Some(0.0);
        smooth.name = "ucs-S0-mu0".into();
        smooth.youngs_modulus_pa = 20e9;
        // The smooth run first: the agreement and rate checks still take the rough one.
        let mut runs = vec![
            smooth,
            summary("ucs2", "S0", 1.0, None, -31.6e6),
            summary("ucs", "S0", 1.0, None, -38.3e6),
            summary("ucs", "S0", 0.1, None, -37.7e6),
        ];
        let c = consistency(&runs);
        let bracket = "|ucs(mu=0)| <= |ucs2| <= |ucs(mu=0.5)| peak (S0)";
        assert_eq!(ok(bracket, &c), Some(true), "{c:?}");
        let d = &c.iter().find(|c| c.name == bracket).unwrap().detail;
        assert!(
            d.starts_with(
                "ucs platen friction 0: 2.6000e7 <= ucs2 3.1600e7 <= ucs platen friction 0.5: 3.8300e7 Pa"
            ),
            "{d}"
        );
        // E of the rough run (1e10, as ucs2's) is compared, not the smooth one's 2e10.
        let agree = c.iter().find(|c| c.name == "ucs vs ucs2 E (S0)").unwrap();
        assert!(
            agree.passed && agree.detail.starts_with("1.0000e10 vs 1.0000e10 Pa: 0.0 %"),
            "{agree:?}"
        );
        assert_eq!(
            ok("ucs rate 0.1 peak <= rate 1.0 peak (S0)", &c),
            Some(true),
            "37.7 <= 38.3, not 37.7 <= 26"
        );
        // ucs2 above the rough platens or below the smooth ones fails; one platen friction
        // only gives no bracket.
        runs[1].peak_stress_pa = -40e6;
        assert_eq!(ok(bracket, &consistency(&runs)), Some(false));
        runs[1].peak_stress_pa = -25e6;
        assert_eq!(ok(bracket, &consistency(&runs)), Some(false));
        runs.remove(0);
        assert_eq!(ok(bracket, &consistency(&runs)), None);
        assert!(consistency(&runs).iter().all(|c| !c.name.contains("mu=")));
    }

    /// `r` made with the lab key `timestep_safety = f` (Δt scaled from the state's 0.8 one).
    fn overridden(mut r: LabSummary, f: f64) -> LabSummary {
        r.name = format!("{}-safety{f}", r.name);
        r.timestep_s *= f / 0.8;
        r.timestep_safety = Some(f);
        r.timestep_safety_overridden = true;
        r
    }

    /// `r` made with the lab key `timestep_interval = n` (the state's own safety, 0.8).
    fn every(mut r: LabSummary, n: u32) -> LabSummary {
        r.name = format!("{}-interval{n}", r.name);
        r.timestep_interval = Some(n);
        r.timestep_interval_overridden = true;
        r
    }

    fn check<'a>(name: &str, c: &'a [Consistency]) -> &'a Consistency {
        c.iter()
            .find(|c| c.name == name)
            .unwrap_or_else(|| panic!("no check {name:?} in {c:?}"))
    }

    #[test]
    fn checks_use_the_run_at_the_states_own_timestep_before_an_overridden_one() {
        // A coarse tt2 probe (safety 1.0, 40 % stronger) listed first, then the state's own.
        let mut runs = vec![
            overridden(summary("tt2", "S0", 1.0, None, 7e6), 1.0),
            summary("tt", "S0", 1.0, None, 5e6),
            summary("tt2", "S0", 1.0, None, 5.3e6),
            summary("ucs2", "S0", 1.0, None, -30e6),
        ];
        let c = consistency(&runs);
        let tt = check("tt vs tt2 peak (S0)", &c);
        assert_eq!(
            tt.detail, "5.0000e6 vs 5.3000e6 Pa: 5.7 % (allowed 10 %)",
            "{tt:?}"
        );
        assert!(tt.passed, "{tt:?}");
        // The ratio of the table is the same tt2's: 30 / 5.3, not 30 / 7.
        let r = compression_tension_ratio(&runs, "S0").unwrap();
        assert!((r - 30.0 / 5.3).abs() < 1e-12, "{r}");
        // The other way round (the state's own run off, the probe close) the check fails: it
        // still takes the state's own run, wherever it stands in the list.
        runs[0].peak_stress_pa = 5.1e6;
        runs[2].peak_stress_pa = 6e6;
        runs.swap(0, 2);
        let c = consistency(&runs);
        let tt = check("tt vs tt2 peak (S0)", &c);
        assert!(
            !tt.passed && tt.detail.starts_with("5.0000e6 vs 6.0000e6 Pa: 16.7 %"),
            "{tt:?}"
        );
        // Only one check formed, from one pair: the probe is no check of its own.
        assert_eq!(c.len(), 1, "{c:?}");
    }

    #[test]
    fn overridden_runs_are_compared_at_equal_safety_and_the_detail_names_it() {
        // No run at the state's own timestep: tt at two safeties, tt2 at 0.5 only. The check
        // takes the tt at 0.5 (equal safety), not the finer 0.25 listed first.
        let mut runs = vec![
            overridden(summary("tt", "S0", 1.0, None, 4e6), 0.25),
            overridden(summary("tt", "S0", 1.0, None, 6e6), 0.5),
            overridden(summary("tt2", "S0", 1.0, None, 6.1e6), 0.5),
        ];
        let c = consistency(&runs);
        let tt = check("tt vs tt2 peak (S0)", &c);
        assert_eq!(
            tt.detail,
            "6.0000e6 vs 6.1000e6 Pa: 1.6 % (allowed 10 %); timestep safety 0.5 (override) \
             for tt-S0-1-None-safety0.5, tt2-S0-1-None-safety0.5",
            "{tt:?}"
        );
        assert!(tt.passed);
        // A tt2 at 0.25 as well: both steps have a pair; the smaller safety is preferred.
        runs.push(overridden(summary("tt2", "S0", 1.0, None, 5.2e6), 0.25));
        let c = consistency(&runs);
        let tt = check("tt vs tt2 peak (S0)", &c);
        assert!(
            tt.detail.starts_with("4.0000e6 vs 5.2000e6 Pa: 23.1 %")
                && tt.detail.contains("timestep safety 0.25 (override)")
                && !tt.passed,
            "{tt:?}"
        );
        // No pair at one step at all: the check still forms, from each test's preferred run
        // (the state's own tt, the finest tt2), and says that the safeties differ.
        let runs = vec![
            overridden(summary("tt2", "S0", 1.0, None, 5.2e6), 0.5),
            overridden(summary("tt2", "S0", 1.0, None, 5.1e6), 0.25),
            summary("tt", "S0", 1.0, None, 5e6),
        ];
        let c = consistency(&runs);
        let tt = check("tt vs tt2 peak (S0)", &c);
        assert_eq!(
            tt.detail,
            "5.0000e6 vs 5.1000e6 Pa: 2.0 % (allowed 10 %); timestep safety differs, no runs at \
             one safety: tt-S0-1-None 0.8 (state's own), tt2-S0-1-None-safety0.25 0.25 (override)",
            "{tt:?}"
        );
        assert!(tt.passed);
    }

    #[test]
    fn rate_triax_ratio_and_bracket_checks_keep_to_one_timestep_safety() {
        let mut smooth = summary("ucs", "S0", 1.0, None, -26e6);
        smooth.platen_friction = Some(0.0);
        let runs = vec![
            // A slower ucs at a coarse override, stronger than the rate-1.0 run: not used.
            overridden(summary("ucs", "S0", 0.1, None, -40e6), 1.0),
            summary("ucs", "S0", 1.0, None, -38.3e6),
            summary("ucs", "S0", 0.1, None, -37.7e6),
            // A ucs2 probe outside the bracket, listed before the state's own ucs2.
            overridden(summary("ucs2", "S0", 1.0, None, -45e6), 1.0),
            smooth,
            summary("ucs2", "S0", 1.0, None, -31.6e6),
            // triax: a probe at 1 MPa weaker than the 100 kPa run would break the growth.
            summary("triax", "S0", 1.0, Some(-1e5), -40e6),
            overridden(summary("triax", "S0", 1.0, Some(-1e6), -20e6), 1.0),
            summary("triax", "S0", 1.0, Some(-1e6), -45e6),
            // S10's tt2 and ucs2 only overridden, S0's tt2 at both: the ratio check takes
            // S0's pair at S10's safety.
            overridden(summary("tt2", "S0", 1.0, None, 5e6), 0.5),
            overridden(summary("ucs2", "S0", 1.0, None, -20e6), 0.5),
            summary("tt2", "S0", 1.0, None, 5.3e6),
            overridden(summary("tt2", "S10", 1.0, None, 6e6), 0.5),
            overridden(summary("ucs2", "S10", 1.0, None, -60e6), 0.5),
        ];
        let c = consistency(&runs);
        let rate = check("ucs rate 0.1 peak <= rate 1.0 peak (S0)", &c);
        assert!(
            rate.passed && rate.detail == "3.7700e7 vs 3.8300e7 Pa",
            "{rate:?}"
        );
        let br = check("|ucs(mu=0)| <= |ucs2| <= |ucs(mu=0.5)| peak (S0)", &c);
        assert!(br.passed && br.detail.contains("ucs2 3.1600e7"), "{br:?}");
        let tri = check("triax peak deviator grows with confinement (S0)", &c);
        assert!(
            tri.passed && tri.detail == "100 kPa: 3.990e7, 1000 kPa: 4.400e7",
            "{tri:?}"
        );
        let ct = check("compression/tension ratio S10 > S0", &c);
        // S10 60/6 = 10 against S0 at 0.5: 20/5 = 4 (at the state's own: 31.6/5.3 = 5.96).
        assert!(
            ct.passed
                && ct
                    .detail
                    .starts_with("10.000 vs 4.000; timestep safety 0.5 (override)"),
            "{ct:?}"
        );
        let r = compression_tension_ratio(&runs, "S0").unwrap();
        assert!((r - 31.6 / 5.3).abs() < 1e-12, "{r}");
    }

    #[test]
    fn an_interval_override_is_a_timestep_of_its_own_for_the_checks() {
        // A tt2 recomputing Δt every 200 cycles (listed first, 20 % off), then the state's
        // own: the check takes the state's own, and the probe forms no check of its own.
        let runs = vec![
            every(summary("tt2", "S0", 1.0, None, 6.4e6), 200),
            summary("tt", "S0", 1.0, None, 5e6),
            summary("tt2", "S0", 1.0, None, 5.3e6),
        ];
        let c = consistency(&runs);
        assert_eq!(c.len(), 1, "{c:?}");
        let tt = check("tt vs tt2 peak (S0)", &c);
        assert_eq!(
            tt.detail, "5.0000e6 vs 5.3000e6 Pa: 5.7 % (allowed 10 %)",
            "{tt:?}"
        );
        // The interval given explicitly as the state's own 1 is still an override: not
        // paired with a run at the state's own timestep while an own pair exists.
        let runs = vec![
            every(summary("tt", "S0", 1.0, None, 7e6), 1),
            summary("tt", "S0", 1.0, None, 5e6),
            summary("tt2", "S0", 1.0, None, 5.3e6),
        ];
        let tt = check("tt vs tt2 peak (S0)", &consistency(&runs)).clone();
        assert!(
            tt.passed && tt.detail.starts_with("5.0000e6 vs 5.3000e6"),
            "{tt:?}"
        );
        // Overridden runs only: compared at equal interval (50, where both tests have one),
        // not tt's finer 10 listed first; the detail names safety and interval.
        let mut runs = vec![
            every(summary("tt", "S0", 1.0, None, 4e6), 10),
            every(summary("tt", "S0", 1.0, None, 6e6), 50),
            every(summary("tt2", "S0", 1.0, None, 6.1e6), 50),
        ];
        let tt = check("tt vs tt2 peak (S0)", &consistency(&runs)).clone();
        assert_eq!(
            tt.detail,
            "6.0000e6 vs 6.1000e6 Pa: 1.6 % (allowed 10 %); timestep safety 0.8 every 50 \
             cycles (override) for tt-S0-1-None-interval50, tt2-S0-1-None-interval50",
            "{tt:?}"
        );
        // A safety override at interval 1 and an interval override at the same safety are
        // different timesteps too: with no pair at one step, each test's preferred run, and
        // the detail says what differs.
        runs = vec![
            every(summary("tt", "S0", 1.0, None, 5e6), 50),
            overridden(summary("tt2", "S0", 1.0, None, 5.2e6), 0.8),
        ];
        let tt = check("tt vs tt2 peak (S0)", &consistency(&runs)).clone();
        assert_eq!(
            tt.detail,
            "5.0000e6 vs 5.2000e6 Pa: 3.8 % (allowed 10 %); timestep safety or recompute \
             interval differs, no runs at one timestep: tt-S0-1-None-interval50 0.8 every 50 \
             cycles (override), tt2-S0-1-None-safety0.8 0.8 (override)",
            "{tt:?}"
        );
        // Among overrides the smaller safety comes first, then the smaller interval.
        let a = step(&every(summary("tt", "S0", 1.0, None, 5e6), 10));
        let b = step(&every(summary("tt", "S0", 1.0, None, 5e6), 50));
        let c = step(&overridden(summary("tt", "S0", 1.0, None, 5e6), 0.5));
        let d = step(&summary("tt", "S0", 1.0, None, 5e6));
        assert_eq!(step_order(&a, &b), Ordering::Less);
        assert_eq!(step_order(&c, &a), Ordering::Less);
        assert_eq!(step_order(&d, &c), Ordering::Less);
        // The table shows the interval beside the safety, marked when overridden.
        let md = markdown_table(&[
            every(summary("tt", "S0", 1.0, None, 5e6), 50),
            summary("tt2", "S0", 1.0, None, 5.3e6),
        ]);
        let lines: Vec<&str> = md.lines().collect();
        assert!(
            lines[0].contains("| dt safety | dt interval | dt (s) |"),
            "{md}"
        );
        assert!(
            lines[2].contains("| 0.8 | 50 (override) | 1.0000e-7 |"),
            "{md}"
        );
        assert!(lines[3].contains("| 0.8 | 1 | 1.0000e-7 |"), "{md}");
    }

    #[test]
    fn a_summary_written_before_the_interval_reads_as_interval_1_of_the_states_own() {
        let dir = std::env::temp_dir().join(format!("bondlab-old-interval-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("summary.json");
        let mut json =
            serde_json::to_value(every(summary("tt2", "S0", 1.0, None, 5e6), 10)).unwrap();
        std::fs::write(&path, json.to_string()).unwrap();
        let back = super::super::output::read_summary(&path).unwrap();
        assert_eq!(
            (back.timestep_interval, back.timestep_interval_overridden),
            (Some(10), true)
        );
        let obj = json.as_object_mut().unwrap();
        for k in ["timestep_interval", "timestep_interval_overridden"] {
            assert!(obj.remove(k).is_some(), "{k}");
        }
        std::fs::write(&path, json.to_string()).unwrap();
        let mut old = super::super::output::read_summary(&path).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(
            (old.timestep_interval, old.timestep_interval_overridden),
            (None, false)
        );
        assert_eq!(old.timestep_safety, Some(0.8));
        // An old run pairs with a new one at the state's own timestep (interval 1): same step,
        // so the check forms without a timestep note.
        old.name = "tt2-old".into();
        old.peak_stress_pa = 5.3e6;
        let runs = vec![summary("tt", "S0", 1.0, None, 5e6), old];
        let tt = check("tt vs tt2 peak (S0)", &consistency(&runs)).clone();
        assert_eq!(tt.detail, "5.0000e6 vs 5.3000e6 Pa: 5.7 % (allowed 10 %)");
        // Its table cell says the interval was not recorded.
        assert!(markdown_table(&runs[1..]).contains("| 0.8 | - | 1.0000e-7 |"));
    }

    #[test]
    fn a_summary_written_before_the_override_flag_reads_as_the_states_own() {
        let dir = std::env::temp_dir().join(format!("bondlab-old-summary-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("summary.json");
        let mut json =
            serde_json::to_value(overridden(summary("tt2", "S0", 1.0, None, 5e6), 0.5)).unwrap();
        // Round trip with the field: the override is read back.
        std::fs::write(&path, json.to_string()).unwrap();
        let back = super::super::output::read_summary(&path).unwrap();
        assert!(back.timestep_safety_overridden && back.timestep_safety == Some(0.5));
        // Without it (and without the safety and timestep, older still): it loads, no
        // override.
        let obj = json.as_object_mut().unwrap();
        for k in [
            "timestep_safety_overridden",
            "timestep_safety",
            "timestep_s",
        ] {
            assert!(obj.remove(k).is_some(), "{k}");
        }
        std::fs::write(&path, json.to_string()).unwrap();
        let old = super::super::output::read_summary(&path).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        assert!(!old.timestep_safety_overridden);
        assert_eq!(old.timestep_safety, None);
        assert!(old.timestep_s.is_nan());
        assert_eq!(old.peak_stress_pa, 5e6);
    }
}
