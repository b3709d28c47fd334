//! The brick lab tests of docs/protocols.md §1.3–1.4 on a bonded state: `tt` (direct tension by
//! grips), `tt2` (direct tension by domain strain), `ucs` (unconfined compression by platens),
//! `ucs2` (unconfined compression by domain strain) and `triax` (confined compression of the
//! periodic cell).
//!
//! Sign convention: **tension positive** for stresses and strains (compression negative, as
//! PFC's output), SI units.
//!
//! * [`setup`]: the §1.3 common set-up (boundary balls, gauge balls, measurement sphere, free
//!   brick, re-bonding) for `tt`, `tt2`, `ucs`, `ucs2`.
//! * [`platens`]: the two `ucs` platens, with the specimen ends ground flat (platens at the
//!   former periodic z faces, stress-free ball–platen contacts).
//! * [`record`]: the histories (gauge strains, stresses, secant modulus, Poisson's ratio, broken
//!   bonds against cycles) and the summary computed from them.
//! * [`run`]: the loading loop, the stop conditions and the start/peak/end snapshots.
//! * [`triax`]: the confinement servo and the axial stage of `triax`.
//! * [`output`]: `history.csv`, `stress_strain.svg`, `summary.json`, VTK snapshots.
//! * [`report`]: the combined Markdown report and group figures of a list of runs.
//!
//! ## Stop conditions (docs/protocols.md §1.4)
//! | test | stop when |
//! |---|---|
//! | `tt` | σ_zz < 0.5 × its maximum |
//! | `tt2` | σ_zz < 0.8 × its maximum |
//! | `ucs`, `ucs2` | σ_zz > 0.8 × its minimum (post-peak) |
//! | `triax` | σ_zz > 0.8 × its minimum, or axial strain beyond 15e-3 |
//!
//! The post-peak conditions are tested on every history sample once the axial gauge strain
//! has passed [`LabParams::arm_strain`] (so start-up noise around zero stress cannot stop a
//! run). A run that hits [`LabParams::max_strain`] or [`LabParams::max_cycles`] first ends with
//! [`StopReason::NotReached`]: reported, never a silent success.
//!
//! ## Young's modulus and Poisson's ratio in the summary
//! * `tt`, `tt2`, `ucs`, `ucs2`: **secant at half the peak**: `E = σ_zz/e_zz` at the first sample on
//!   the loading branch where `|σ_zz| ≥ ½|σ_peak|` (linearly interpolated to exactly half the
//!   peak between that sample and the previous one); ν = −(e_xx + e_yy)/(2 e_zz) there.
//! * `triax`: the definition of docs/protocols.md §1.4, `E = (σ_zz − ½(σ_xx + σ_yy))/e_zz` and
//!   ν = −(e_xx + e_yy)/(2 e_zz) at axial strain [`LabParams::modulus_strain`] (2e-4),
//!   interpolated between samples; strains from the periodic cell lengths at the start of the
//!   axial stage.

//!
//! ## Strains
//! Gauge strains (§1.3) for every test but `triax` (the periodic cell's); for `ucs` e_zz comes
//! from the platens ([`platens::Platens::strain`], Lz0 = the periodic cell height).
//!
//! ## Measured (resolution 10, seed 10001, 2275 balls, ε̇ = 1.0 1/s)
//! Timestep ≈ 8.1e-8 s, so a cycle is ≈ 8e-8 of axial strain at ε̇ = 1 (10× more cycles at 0.1).
//!
//! | run | peak σ_zz (MPa) | e_zz at peak | E (GPa) | ν | C/T | cycles |
//! |---|---|---|---|---|---|---|
//! | tt S0 | 8.45 | 3.02e-4 | 30.2 | 0.162 | | 4 020 |
//! | tt2 S0 | 8.30 | 3.17e-4 | 28.1 | 0.148 | | 4 068 |
//! | ucs S0 (platens) | −38.3 | −1.50e-3 | 26.5 | 0.140 | | 20 820 |
//! | ucs2 S0 | −31.6 | −1.21e-3 | 28.1 | 0.149 | 3.81 | 16 164 |
//! | tt2 S10 | 14.7 | 7.79e-4 | 28.1 | 0.149 | | 10 752 |
//! | ucs2 S10 | −105.8 | −3.94e-3 | 27.8 | 0.157 | 7.19 | 49 944 |
//! | tt2 S20-COH | 17.9 | 1.32e-3 | 28.0 | 0.148 | | 22 272 |
//! | ucs2 S20-COH | −186.7 | −7.06e-3 | 27.3 | 0.179 | 10.42 | 93 588 |
//! | triax S0, p = −10 MPa | −91.5 (deviator −81.4) | −3.64e-3 | 27.8 | 0.156 | | 173 535 (servo 483), to 15e-3 |
//!
//! `ucs` vs `ucs2`: E agrees (−5.5 %), the platen peak is 21 % stronger (17.4 % of the larger,
//! outside [`report::METHOD_AGREEMENT`]). It is end restraint by the platens' friction, not a
//! set-up defect: a sweep of [`LabParams::platen_friction`] from the same bonded state (S0,
//! seed 10001, ε̇ = 1, breaks: end quarters/middle half over the run, and up to the peak):
//!
//! | run | res. 10 peak (MPa) | e_zz at peak | E (GPa) | ν | breaks (to peak) | res. 6 peak (MPa) |
//! |---|---|---|---|---|---|---|
//! | `ucs2` | −31.63 | −1.21e-3 | 28.07 | 0.149 | 971/472 (388/184) | −23.53 |
//! | `ucs`, μ = 0 | −26.11 | −1.09e-3 | 26.04 | 0.141 | 865/283 (330/48) | −17.76 |
//! | `ucs`, μ = 0.1 | −34.75 | −1.39e-3 | 26.31 | 0.139 | 1025/620 (384/249) | −24.71 |
//! | `ucs`, μ = 0.25 | −36.80 | −1.47e-3 | 26.52 | 0.140 | 841/1284 (427/365) | −25.83 |
//! | `ucs`, μ = 0.5 (protocol) | −38.30 | −1.50e-3 | 26.53 | 0.140 | 815/1474 (348/451) | −25.62 |
//!
//! Lubricated platens fail at the ends (87 % of the pre-peak breaks in the end quarters) and
//! are 17 % weaker than `ucs2`; rough ones fail through the middle (56 % there) and the
//! strength saturates once the ends stop slipping (μ 0.25 → 0.5: +4 %). `ucs2` itself breaks
//! mostly at its ends (68 % before the peak): its boundary balls are held bilaterally in z
//! but free laterally, an end condition between the two platens. In the peak snapshots
//! (contacts still listed as broken, by distance from the nearer end) 34 % of `ucs2`'s breaks
//! lie within two mean diameters of an end, 51 % lubricated, 16 % at μ = 0.5 (20 % for a
//! uniform spread over the 20 diameters of height). E hardly moves with μ
//! (26.0–26.5 GPa). Resolution 6 shows the same order (μ = 0 < `ucs2` < μ = 0.1 ≤ 0.25 ≈ 0.5);
//! its 8.2 % gap at μ = 0.5 is inside the 8–15 % seed-to-seed spread of single resolution-6
//! runs. With platens touching the rough ends ([`Seating::Touching`], res. 6) `ucs` drops to
//! −5.6 MPa, E 3.5 GPa, ν −0.02.
//!
//! The checks follow from this (docs/protocols.md §1.6): `ucs` and `ucs2` must agree on E
//! within [`report::METHOD_AGREEMENT`], and the `ucs2` peak must lie between the `ucs` peaks on
//! frictionless and on the protocol's rough platens, |ucs(μ=0)| ≤ |ucs2| ≤ |ucs(μ=0.5)|;
//! the peaks themselves are not asked to agree.

pub mod output;
pub mod platens;
pub mod record;
pub mod report;
pub mod run;
pub mod setup;
pub mod triax;

pub use platens::Seating;
pub use record::{LabRow, LabSummary};
pub use run::{
    LabJob, LabOutcome, LiveStage, LiveStatus, Running, STOP_POLL, default_jobs, heartbeat_line,
    run_list, run_list_stoppable, run_list_watched, run_test,
};
pub use setup::{BrickSetup, prepare};

use crate::error::{Result, check_range, invalid};
use serde::{Deserialize, Serialize};

/// One of the lab tests of docs/protocols.md §1.4.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LabTest {
    /// Direct tension: boundary balls fixed (velocity and spin), top ones moving +½·ε̇·Lz0,
    /// bottom ones −½·ε̇·Lz0.
    Tt,
    /// Direct tension: boundary balls' z-velocity fixed and following the domain's affine field
    /// at ε̇_zz = +ε̇.
    Tt2,
    /// Unconfined compression by two platens 1.25× the specimen's cross-section moving toward
    /// each other at ½·ε̇·Lz0 each; ball–platen contacts soft-bond, unbonded, the same E*, κ*,
    /// fric. **Specimen ends ground flat** ([`platens`]): the platens start at the former
    /// periodic z faces (Lz0 = the periodic cell height) and their contacts start stress-free
    /// (incremental normal mode), so the rough cut ends do not seat the platen on a few balls.
    Ucs,
    /// Unconfined compression as `tt2` with ε̇_zz = −ε̇.
    Ucs2,
    /// Confined compression of the periodic cell: servo to isotropic `p`, then σ_xx = σ_yy = p
    /// by servo while ε̇_zz = −ε̇.
    Triax,
}

impl LabTest {
    /// Every test, in the order of docs/protocols.md §1.4.
    pub const ALL: [LabTest; 5] = [
        LabTest::Tt,
        LabTest::Tt2,
        LabTest::Ucs,
        LabTest::Ucs2,
        LabTest::Triax,
    ];

    /// The name used in scenes, folders and reports.
    pub fn name(self) -> &'static str {
        match self {
            LabTest::Tt => "tt",
            LabTest::Tt2 => "tt2",
            LabTest::Ucs => "ucs",
            LabTest::Ucs2 => "ucs2",
            LabTest::Triax => "triax",
        }
    }

    /// The test named `s`; the error lists the names.
    pub fn parse(s: &str) -> Result<LabTest> {
        LabTest::ALL
            .into_iter()
            .find(|t| t.name() == s)
            .ok_or_else(|| {
                invalid(
                    "lab test",
                    format!("{s:?}"),
                    "one of tt, tt2, ucs, ucs2, triax",
                )
            })
    }

    /// True for the tension tests (peak is a maximum); false for compression (a minimum).
    pub fn is_tension(self) -> bool {
        matches!(self, LabTest::Tt | LabTest::Tt2)
    }

    /// The post-peak fraction of §1.4: stop once σ_zz has fallen to this fraction of its
    /// extreme (0.5 for `tt`, 0.8 otherwise).
    pub fn stop_fraction(self) -> f64 {
        match self {
            LabTest::Tt => 0.5,
            _ => 0.8,
        }
    }
}

/// What to run: a test, its strain rate and, for `triax`, the confinement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LabSpec {
    /// The test.
    pub test: LabTest,
    /// Axial strain rate magnitude ε̇ (1/s), > 0; the sign comes from the test.
    pub rate: f64,
    /// Confining stress p (Pa, tension positive: −1e5 is 100 kPa of compression), `triax` only.
    pub confinement: Option<f64>,
    /// Run name (folder under the output directory), e.g. `tt-S0`.
    pub name: String,
    /// Bonded-variant tag for reports (e.g. `S0`).
    pub variant: String,
}

impl LabSpec {
    /// A spec with the default name [`LabSpec::default_name`].
    pub fn new(test: LabTest, rate: f64, confinement: Option<f64>, variant: &str) -> LabSpec {
        LabSpec {
            test,
            rate,
            confinement,
            name: Self::default_name(test, rate, confinement, variant),
            variant: variant.to_string(),
        }
    }

    /// `<test>-<variant>`, then `-r<rate>` when the rate is not 1, then `-p<kPa>kPa` for
    /// `triax` (the magnitude of p), e.g. `tt-S0-r0.1`, `triax-S0-p500kPa`.
    pub fn default_name(
        test: LabTest,
        rate: f64,
        confinement: Option<f64>,
        variant: &str,
    ) -> String {
        let mut s = format!("{}-{variant}", test.name());
        if rate != 1.0 {
            s.push_str(&format!("-r{rate}"));
        }
        if let Some(p) = confinement {
            s.push_str(&format!("-p{}kPa", p.abs() / 1e3));
        }
        s
    }

    /// Checks the rate, the confinement (required, finite and < 0 for `triax`; not allowed
    /// otherwise) and the name.
    pub fn validate(&self) -> Result<()> {
        check_range("lab strain rate (1/s)", self.rate, 1e-9, 1e3, "[1e-9, 1e3]")?;
        match (self.test, self.confinement) {
            (LabTest::Triax, Some(p)) => {
                check_range(
                    "triax confinement (Pa)",
                    p,
                    f64::MIN,
                    -1e-9,
                    "< 0 (compression)",
                )?;
            }
            (LabTest::Triax, None) => {
                return Err(invalid(
                    "triax confinement (Pa)",
                    "none",
                    "< 0 (compression)",
                ));
            }
            (t, Some(p)) => {
                return Err(invalid(
                    &format!("confinement of `{}`", t.name()),
                    p,
                    "only `triax` takes a confinement",
                ));
            }
            (_, None) => {}
        }
        if !crate::scene::valid_name(&self.name) {
            return Err(invalid(
                "lab run name",
                format!("{:?}", self.name),
                "letters, digits, `-`, `_`, `.`",
            ));
        }
        Ok(())
    }
}

/// Settings shared by the tests; `Default` is docs/protocols.md §1.3–1.4 (the `triax` servo at
/// its tight tolerances, 1e-5 and ratio 1e-5: see [`triax`] for what that costs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LabParams {
    /// Bond every contact with gap ≤ this (m) after the free brick is made (§1.3 step 4).
    pub gap: f64,
    /// Strain between history samples (-): samples every `max(1, round(sample_strain/(ε̇·Δt)))`
    /// cycles.
    pub sample_strain: f64,
    /// Post-peak stop conditions are armed once |e_zz| reaches this (-).
    pub arm_strain: f64,
    /// Safety cap on |e_zz| (-): beyond it the run has not reached its stop condition.
    pub max_strain: f64,
    /// Safety cap on the cycles of the loading stage.
    pub max_cycles: u64,
    /// `triax`: servo gain (1/(Pa·s)), 1e-5 as docs/protocols.md §1.4 says.
    pub servo_gain: f64,
    /// `triax`: relative tolerance of the isotropic confinement stage.
    pub servo_tolerance: f64,
    /// `triax`: average ratio required at the end of the confinement stage.
    pub servo_ratio: f64,
    /// `triax`: cycle cap of the confinement stage.
    pub servo_max_cycles: u64,
    /// `triax`: axial strain (magnitude, -) at which E and ν are taken (2e-4).
    pub modulus_strain: f64,
    /// `triax`: axial strain (magnitude, -) at which the test stops (15e-3).
    pub triax_strain: f64,
    /// VTK snapshots (start, peak, end) when writing outputs.
    pub vtk: bool,
    /// `ucs`: how the platens meet the specimen ends (default: ground flat).
    pub seating: Seating,
    /// `ucs`: friction coefficient μ of the ball–platen contacts (-), finite and ≥ 0: 0 is a
    /// lubricated platen, the bonded model's 0.5 a rough one. `None` (the default) is
    /// the "same fric" of docs/protocols.md §1.4: the `fric` of the bonded state's contact template.
    pub platen_friction: Option<f64>,
    /// `ucs`: multiplier λb (-, finite, ≥ 0) of the ball–platen contacts' unbonded bending
    /// limit `λb·|Fn|·R̄/4` (their `sb_bmul`); `None` (the default): the template's (1).
    pub platen_bmul: Option<f64>,
    /// `ucs`: multiplier λt (-, finite, ≥ 0) of the ball–platen contacts' unbonded twisting
    /// limit `λt·(2/3)·μ·|Fn|·R̄` (their `sb_tmul`); `None` (the default): the template's (1).
    pub platen_tmul: Option<f64>,
    /// Safety factor (-, in (0, 1]) of the run's automatic timestep, Δt = safety × the stable
    /// estimate (s), in place of the bonded state's own (the genesis `safety`, 0.8 by
    /// default). `None` (the default): the state's own. On a state with a fixed timestep any
    /// value is an error naming `timestep_safety`. It trades speed for accuracy: cycles (and
    /// wall time) grow as 1/safety; [`crate::scene::safety`] measures what it costs in the
    /// results.
    pub timestep_safety: Option<f64>,
    /// Recompute interval (cycles, ≥ 1) of the run's automatic timestep, in place of the
    /// bonded state's own (1, every cycle, for every state a genesis makes):
    /// [`crate::solver::Solver::set_timestep_interval`]. `None` (the default): the state's
    /// own. 0 is an error naming `timestep_interval`, and so is any value on a state with a
    /// fixed timestep. It trades accuracy for speed: a recompute costs about a fifth of a
    /// bonded cycle's instructions, and between recomputes Δt lags the contacts made since;
    /// [`crate::scene::safety`] (`intervals`) measures what it costs in the results.
    pub timestep_interval: Option<u32>,
    /// Draw the run's figure compression positive (stress and strain negated, the
    /// geomechanics habit) instead of tension positive; the files' numbers are unchanged.
    pub compression_positive: bool,
    /// Energy bookkeeping of the loading stage (scene key `energies`; default false): the run's
    /// summary gets its energy balance ([`LabSummary::energy`], [`crate::energy`]). The
    /// results are the same bits either way.
    pub energies: bool,
}

impl Default for LabParams {
    fn default() -> Self {
        LabParams {
            gap: 0.0,
            sample_strain: 1e-6,
            arm_strain: 1e-5,
            max_strain: 0.05,
            max_cycles: 5_000_000,
            servo_gain: 1e-5,
            servo_tolerance: 1e-5,
            servo_ratio: 1e-5,
            servo_max_cycles: 500_000,
            modulus_strain: 2e-4,
            triax_strain: 15e-3,
            vtk: true,
            seating: Seating::GroundFlat,
            platen_friction: None,
            platen_bmul: None,
            platen_tmul: None,
            timestep_safety: None,
            timestep_interval: None,
            compression_positive: false,
            energies: false,
        }
    }
}

impl LabParams {
    /// Checks every range; the error names the field.
    pub fn validate(&self) -> Result<()> {
        let big = f64::MAX;
        check_range("lab gap (m)", self.gap, f64::MIN, big, "finite")?;
        check_range(
            "sample_strain",
            self.sample_strain,
            1e-12,
            1e-2,
            "[1e-12, 1e-2]",
        )?;
        check_range("arm_strain", self.arm_strain, 0.0, 0.1, "[0, 0.1]")?;
        check_range("max_strain", self.max_strain, 1e-9, 1.0, "(0, 1]")?;
        check_range(
            "servo_gain",
            self.servo_gain,
            f64::MIN_POSITIVE,
            big,
            "(0, inf)",
        )?;
        check_range(
            "servo_tolerance",
            self.servo_tolerance,
            1e-12,
            1.0,
            "[1e-12, 1]",
        )?;
        check_range("servo_ratio", self.servo_ratio, 1e-12, 1.0, "[1e-12, 1]")?;
        check_range("modulus_strain", self.modulus_strain, 1e-9, 0.1, "(0, 0.1]")?;
        check_range("triax_strain", self.triax_strain, 1e-9, 1.0, "(0, 1]")?;
        if let Some(mu) = self.platen_friction {
            check_range("platen_friction", mu, 0.0, big, "finite, >= 0")?;
        }
        for (key, m) in [
            ("platen_bmul", self.platen_bmul),
            ("platen_tmul", self.platen_tmul),
        ] {
            if let Some(m) = m {
                check_range(key, m, 0.0, big, "finite, >= 0")?;
            }
        }
        if let Some(f) = self.timestep_safety {
            check_range("timestep_safety", f, 1e-6, 1.0, "(0, 1]")?;
        }
        if self.timestep_interval == Some(0) {
            return Err(invalid(
                "timestep_interval",
                0,
                crate::solver::TIMESTEP_INTERVAL_ALLOWED,
            ));
        }
        if self.max_cycles == 0 {
            return Err(invalid("max_cycles", 0, ">= 1"));
        }
        if self.servo_max_cycles == 0 {
            return Err(invalid("servo_max_cycles", 0, ">= 1"));
        }
        Ok(())
    }
}

/// Why a lab run ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum StopReason {
    /// The post-peak condition of §1.4 was met.
    PostPeak,
    /// `triax` only: the axial strain passed [`LabParams::triax_strain`] (a §1.4 stop).
    AxialStrain,
    /// A safety cap came first: the run did **not** reach its stop condition (the text says
    /// which cap).
    NotReached(String),
}

impl StopReason {
    /// True when the run ended on a §1.4 stop condition.
    pub fn reached(&self) -> bool {
        !matches!(self, StopReason::NotReached(_))
    }

    /// Short text for tables and `summary.json`.
    pub fn text(&self) -> String {
        match self {
            StopReason::PostPeak => "post-peak".into(),
            StopReason::AxialStrain => "axial strain limit".into(),
            StopReason::NotReached(why) => format!("did not reach its stop condition: {why}"),
        }
    }
}
