//! Lab histories and the summary computed from them (units SI, tension positive).

use super::{LabSpec, LabTest, StopReason};
use serde::{Deserialize, Deserializer, Serialize};

/// One history sample of a lab run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LabRow {
    /// Cycles since the start of the loading stage.
    pub cycle: u64,
    /// Strains `(e_xx, e_yy, e_zz)` (-, extension positive): gauge strains (§1.3), or the
    /// periodic cell's for `triax`.
    pub strain: [f64; 3],
    /// Stresses `(σ_xx, σ_yy, σ_zz)` (Pa, tension positive): the measurement sphere, or the
    /// periodic cell for `triax`.
    pub stress: [f64; 3],
    /// Bonds broken in tension since the start of the test.
    pub broken_tension: usize,
    /// Bonds broken in shear since the start of the test.
    pub broken_shear: usize,
    /// Of those, the bonds broken in the end quarters (`|z − centre| > ¼·Lz0`, see
    /// [`LabSummary::bonds_broken_ends`]); 0 for `triax` (no ends).
    pub broken_ends: usize,
}

impl LabRow {
    /// The axial stress measure of the test (Pa): σ_zz, or for `triax` the deviator
    /// `σ_zz − ½(σ_xx + σ_yy)`.
    pub fn axial(&self, test: LabTest) -> f64 {
        match test {
            LabTest::Triax => self.deviator(),
            _ => self.stress[2],
        }
    }

    /// The deviator `σ_zz − ½(σ_xx + σ_yy)` (Pa).
    pub fn deviator(&self) -> f64 {
        self.stress[2] - 0.5 * (self.stress[0] + self.stress[1])
    }

    /// Secant modulus of the test (Pa): [`LabRow::axial`]` / e_zz` (NaN at e_zz = 0).
    pub fn secant(&self, test: LabTest) -> f64 {
        self.axial(test) / self.strain[2]
    }

    /// Poisson's ratio `−(e_xx + e_yy)/(2 e_zz)` (NaN at e_zz = 0).
    pub fn poisson(&self) -> f64 {
        -(self.strain[0] + self.strain[1]) / (2.0 * self.strain[2])
    }
}

/// The CSV header of [`LabRow`]s (`history.csv`).
pub const HEADER: &str = "cycle,e_xx,e_yy,e_zz,sxx_pa,syy_pa,szz_pa,secant_modulus_pa,poisson_ratio,bonds_broken_tension,bonds_broken_shear,bonds_broken_ends";

/// One CSV line of `row` (no newline), columns as [`HEADER`].
pub fn csv_line(row: &LabRow, test: LabTest) -> String {
    let e = row.strain;
    let s = row.stress;
    format!(
        "{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{},{},{}",
        row.cycle,
        e[0],
        e[1],
        e[2],
        s[0],
        s[1],
        s[2],
        row.secant(test),
        row.poisson(),
        row.broken_tension,
        row.broken_shear,
        row.broken_ends
    )
}

/// A number of `summary.json` that serde_json wrote as `null` (it writes NaN and ±∞ so) read
/// back as NaN, the value the summary means by it ("never got there").
pub(crate) fn nan_if_null<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

fn nan() -> f64 {
    f64::NAN
}

/// The safety factor of `s`'s automatic timestep; `None` for a fixed one.
pub(crate) fn auto_safety<M: contact_api::ContactModel>(
    s: &crate::solver::Solver<M>,
) -> Option<f64> {
    match s.params().timestep {
        crate::solver::Timestep::Auto { safety, .. } => Some(safety),
        crate::solver::Timestep::Fixed(_) => None,
    }
}

/// The recompute interval (cycles) of `s`'s automatic timestep; `None` for a fixed one.
pub(crate) fn auto_interval<M: contact_api::ContactModel>(
    s: &crate::solver::Solver<M>,
) -> Option<u32> {
    match s.params().timestep {
        crate::solver::Timestep::Auto { interval, .. } => Some(interval),
        crate::solver::Timestep::Fixed(_) => None,
    }
}

/// What a lab run reports (`summary.json`); stresses in Pa, tension positive. Read back with
/// [`super::output::read_summary`] (a `null` number is NaN again).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LabSummary {
    /// Run name.
    pub name: String,
    /// Test name (`tt`, `tt2`, `ucs2`, `triax`).
    pub test: String,
    /// Bonded-variant tag.
    pub variant: String,
    /// Axial strain rate magnitude (1/s).
    #[serde(deserialize_with = "nan_if_null")]
    pub strain_rate: f64,
    /// Confinement p (Pa, negative), `triax` only.
    pub confinement_pa: Option<f64>,
    /// Peak σ_zz (Pa, signed: the maximum for tension, the minimum for compression).
    #[serde(deserialize_with = "nan_if_null")]
    pub peak_stress_pa: f64,
    /// e_zz at the peak (-, signed).
    #[serde(deserialize_with = "nan_if_null")]
    pub strain_at_peak: f64,
    /// `triax`: the peak deviator `σ_zz − ½(σ_xx + σ_yy)` (Pa, negative); else `None`.
    pub peak_deviator_pa: Option<f64>,
    /// Young's modulus (Pa) by [`LabSummary::modulus_definition`]; NaN (null) when the run
    /// never got there.
    #[serde(deserialize_with = "nan_if_null")]
    pub youngs_modulus_pa: f64,
    /// Poisson's ratio at the same point.
    #[serde(deserialize_with = "nan_if_null")]
    pub poisson_ratio: f64,
    /// How E and ν were taken.
    pub modulus_definition: String,
    /// Intact bonds at the start of the loading stage.
    pub bonds_total: usize,
    /// Bonds broken in tension during the test.
    pub bonds_broken_tension: usize,
    /// Bonds broken in shear during the test.
    pub bonds_broken_shear: usize,
    /// Bonds broken (tension and shear) in the **end quarters** of the specimen,
    /// `|z − centre| > ¼·Lz0` (z of the contact's middle, Lz0 the periodic cell height): the
    /// zones the loading device touches. `None` for `triax` (periodic, no ends).
    pub bonds_broken_ends: Option<usize>,
    /// Bonds broken in the **middle half**, `|z − centre| ≤ ¼·Lz0`. `None` for `triax`.
    pub bonds_broken_middle: Option<usize>,
    /// [`LabSummary::bonds_broken_ends`] up to the peak sample (where the failure that sets
    /// the strength happens, before the post-peak breaks). `None` for `triax`.
    pub bonds_broken_ends_at_peak: Option<usize>,
    /// [`LabSummary::bonds_broken_middle`] up to the peak sample. `None` for `triax`.
    pub bonds_broken_middle_at_peak: Option<usize>,
    /// `ucs`: friction coefficient μ of the ball–platen contacts (-); `None` otherwise.
    pub platen_friction: Option<f64>,
    /// Safety factor (-) of the run's automatic timestep: the state's own or
    /// [`super::LabParams::timestep_safety`]; `None` for a fixed timestep (and in summaries
    /// written before it was recorded).
    #[serde(default)]
    pub timestep_safety: Option<f64>,
    /// True when [`LabSummary::timestep_safety`] is an override
    /// ([`super::LabParams::timestep_safety`] set, lab key `timestep_safety`), false when it is
    /// the bonded state's own (or the timestep is fixed). The consistency checks of
    /// [`super::report`] prefer runs without an override and compare runs of equal safety.
    /// False in summaries written before it was recorded (they read as the state's own).
    #[serde(default)]
    pub timestep_safety_overridden: bool,
    /// Recompute interval (cycles) of the run's automatic timestep: the state's own or
    /// [`super::LabParams::timestep_interval`]; `None` for a fixed timestep, and in summaries
    /// written before it was recorded (every state a scene could make then recomputed every
    /// cycle, and [`super::report`] reads such a run as interval 1).
    #[serde(default)]
    pub timestep_interval: Option<u32>,
    /// True when [`LabSummary::timestep_interval`] is an override
    /// ([`super::LabParams::timestep_interval`] set, lab key `timestep_interval`), false when
    /// it is the bonded state's own (or the timestep is fixed). False in summaries written
    /// before it was recorded.
    #[serde(default)]
    pub timestep_interval_overridden: bool,
    /// Timestep (s) at the start of the loading stage (`triax`: of the confinement stage); it
    /// follows the contacts afterwards. NaN (null) in summaries written before it was
    /// recorded.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub timestep_s: f64,
    /// Cycles of the whole test (confinement stage included).
    pub cycles: u64,
    /// `triax`: cycles of the confinement servo.
    pub servo_cycles: Option<u64>,
    /// Wall time of the test (s).
    #[serde(deserialize_with = "nan_if_null")]
    pub wall_seconds: f64,
    /// Number of balls.
    pub balls: usize,
    /// Why the run stopped ([`StopReason::text`]).
    pub stop_reason: String,
    /// True when it stopped on its §1.4 condition.
    pub reached: bool,
    /// The energy balance of the loading stage (`triax`: both stages), J
    /// ([`crate::energy::EnergyBalance`]); `None` unless the run had `energies = true`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub energy: Option<crate::energy::EnergyBalance>,
}

/// Facts of a run that are not in its rows.
#[derive(Debug, Clone, PartialEq)]
pub struct RunFacts {
    /// Intact bonds at the start of loading.
    pub bonds_total: usize,
    /// Cycles of the whole test.
    pub cycles: u64,
    /// Confinement-stage cycles (`triax`).
    pub servo_cycles: Option<u64>,
    /// Wall time (s).
    pub wall_seconds: f64,
    /// Balls.
    pub balls: usize,
    /// Why it stopped.
    pub stop: StopReason,
    /// `triax`: strain magnitude where E and ν are taken.
    pub modulus_strain: f64,
    /// Breaks `[end quarters, middle half]`; `None` for `triax`.
    pub broken_zones: Option<[usize; 2]>,
    /// `ucs`: the ball–platen friction coefficient.
    pub platen_friction: Option<f64>,
    /// Timestep (s) at the start of the loading (`triax`: confinement) stage.
    pub timestep_s: f64,
    /// Safety factor of the automatic timestep; `None`: fixed.
    pub timestep_safety: Option<f64>,
    /// Whether `timestep_safety` is an override of the state's own
    /// ([`LabSummary::timestep_safety_overridden`]).
    pub timestep_safety_overridden: bool,
    /// Recompute interval of the automatic timestep; `None`: fixed.
    pub timestep_interval: Option<u32>,
    /// Whether `timestep_interval` is an override of the state's own
    /// ([`LabSummary::timestep_interval_overridden`]).
    pub timestep_interval_overridden: bool,
    /// The energy balance (`energies = true` only).
    pub energy: Option<crate::energy::EnergyBalance>,
}

/// Linear interpolation of `f` between rows `a` and `b` at parameter `t` ∈ [0, 1].
fn lerp(a: f64, b: f64, t: f64) -> f64 {
    a + (b - a) * t
}

/// E and ν of a tension/UCS run: secant at half the peak on the loading branch (module docs
/// of [`crate::lab`]). `None` when no sample reached half the peak.
pub fn secant_at_half_peak(rows: &[LabRow], peak_index: usize) -> Option<(f64, f64)> {
    let peak = rows.get(peak_index)?.stress[2];
    let half = 0.5 * peak.abs();
    let k = rows[..=peak_index]
        .iter()
        .position(|r| r.stress[2].abs() >= half && r.stress[2] * peak > 0.0)?;
    let b = &rows[k];
    let (e, s, ex, ey) = if k == 0 {
        (b.strain[2], b.stress[2], b.strain[0], b.strain[1])
    } else {
        let a = &rows[k - 1];
        let (sa, sb) = (a.stress[2].abs(), b.stress[2].abs());
        let t = if sb > sa {
            ((half - sa) / (sb - sa)).clamp(0.0, 1.0)
        } else {
            1.0
        };
        (
            lerp(a.strain[2], b.strain[2], t),
            lerp(a.stress[2], b.stress[2], t),
            lerp(a.strain[0], b.strain[0], t),
            lerp(a.strain[1], b.strain[1], t),
        )
    };
    (e != 0.0).then(|| (s / e, -(ex + ey) / (2.0 * e)))
}

/// E and ν of a `triax` run at |e_zz| = `strain`, interpolated between samples. `None` when
/// the run never got there.
pub fn triax_modulus(rows: &[LabRow], strain: f64) -> Option<(f64, f64)> {
    let k = rows.iter().position(|r| r.strain[2].abs() >= strain)?;
    let b = &rows[k];
    let interp = |f: &dyn Fn(&LabRow) -> f64| -> f64 {
        if k == 0 {
            return f(b);
        }
        let a = &rows[k - 1];
        let (ea, eb) = (a.strain[2].abs(), b.strain[2].abs());
        let t = if eb > ea {
            ((strain - ea) / (eb - ea)).clamp(0.0, 1.0)
        } else {
            1.0
        };
        lerp(f(a), f(b), t)
    };
    let e = interp(&|r| r.strain[2]);
    let q = interp(&|r| r.deviator());
    let lat = interp(&|r| r.strain[0] + r.strain[1]);
    (e != 0.0).then(|| (q / e, -lat / (2.0 * e)))
}

/// Index of the peak of σ_zz: the maximum for tension tests, the minimum otherwise (first
/// one on ties). `None` for no rows.
pub fn peak_index(rows: &[LabRow], test: LabTest) -> Option<usize> {
    let key = |r: &LabRow| {
        if test.is_tension() {
            r.stress[2]
        } else {
            -r.stress[2]
        }
    };
    let mut best: Option<(usize, f64)> = None;
    for (i, r) in rows.iter().enumerate() {
        let v = key(r);
        if best.is_none_or(|(_, b)| v > b) {
            best = Some((i, v));
        }
    }
    best.map(|(i, _)| i)
}

/// The summary of a run from its rows.
pub fn summarise(spec: &LabSpec, rows: &[LabRow], facts: &RunFacts) -> LabSummary {
    let test = spec.test;
    let pk = peak_index(rows, test);
    let (peak, strain_at_peak) = pk.map_or((f64::NAN, f64::NAN), |i| {
        (rows[i].stress[2], rows[i].strain[2])
    });
    let (modulus, definition) = match test {
        LabTest::Triax => (
            triax_modulus(rows, facts.modulus_strain),
            format!(
                "(szz - (sxx + syy)/2)/e_zz at |e_zz| = {:e}",
                facts.modulus_strain
            ),
        ),
        _ => (
            pk.and_then(|i| secant_at_half_peak(rows, i)),
            "secant szz/e_zz at half the peak stress (loading branch)".to_string(),
        ),
    };
    let (e, nu) = modulus.unwrap_or((f64::NAN, f64::NAN));
    let last = rows.last();
    let at_peak = facts.broken_zones.and(pk).map(|i| {
        let r = &rows[i];
        [
            r.broken_ends,
            r.broken_tension + r.broken_shear - r.broken_ends,
        ]
    });
    LabSummary {
        name: spec.name.clone(),
        test: test.name().to_string(),
        variant: spec.variant.clone(),
        strain_rate: spec.rate,
        confinement_pa: spec.confinement,
        peak_stress_pa: peak,
        strain_at_peak,
        peak_deviator_pa: (test == LabTest::Triax)
            .then(|| rows.iter().map(LabRow::deviator).fold(f64::NAN, f64::min)),
        youngs_modulus_pa: e,
        poisson_ratio: nu,
        modulus_definition: definition,
        bonds_total: facts.bonds_total,
        bonds_broken_tension: last.map_or(0, |r| r.broken_tension),
        bonds_broken_shear: last.map_or(0, |r| r.broken_shear),
        bonds_broken_ends: facts.broken_zones.map(|z| z[0]),
        bonds_broken_middle: facts.broken_zones.map(|z| z[1]),
        bonds_broken_ends_at_peak: at_peak.map(|z| z[0]),
        bonds_broken_middle_at_peak: at_peak.map(|z| z[1]),
        platen_friction: facts.platen_friction,
        timestep_safety: facts.timestep_safety,
        timestep_safety_overridden: facts.timestep_safety_overridden,
        timestep_interval: facts.timestep_interval,
        timestep_interval_overridden: facts.timestep_interval_overridden,
        timestep_s: facts.timestep_s,
        cycles: facts.cycles,
        servo_cycles: facts.servo_cycles,
        wall_seconds: facts.wall_seconds,
        balls: facts.balls,
        stop_reason: facts.stop.text(),
        reached: facts.stop.reached(),
        energy: facts.energy,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(e: f64, s: f64, lat: f64) -> LabRow {
        LabRow {
            cycle: 0,
            strain: [lat, lat, e],
            stress: [0.0, 0.0, s],
            broken_tension: 0,
            broken_shear: 0,
            broken_ends: 0,
        }
    }

    #[test]
    fn secant_at_half_peak_interpolates_on_the_loading_branch() {
        // Linear to a peak of 10 MPa at 1e-3 (E = 1e10, nu = 0.2), then a drop.
        let mut rows: Vec<LabRow> = (0..=10)
            .map(|k| {
                let e = 1e-4 * k as f64;
                row(e, 1e10 * e, -0.2 * e)
            })
            .collect();
        rows.push(row(1.1e-3, 2e6, -2.2e-4));
        let pk = peak_index(&rows, LabTest::Tt).unwrap();
        assert_eq!(pk, 10);
        let (e, nu) = secant_at_half_peak(&rows, pk).unwrap();
        assert!((e - 1e10).abs() < 1e-3, "{e}");
        assert!((nu - 0.2).abs() < 1e-12, "{nu}");
        // A softer pre-peak: E at half the peak is the chord to that point, 5 MPa / 7.5e-4.
        let rows = vec![
            row(0.0, 0.0, 0.0),
            row(5e-4, 4e6, 0.0),
            row(1e-3, 6e6, 0.0),
            row(1.5e-3, 10e6, 0.0),
        ];
        let (e, _) = secant_at_half_peak(&rows, 3).unwrap();
        assert!((e - 5e6 / 7.5e-4).abs() / e < 1e-12, "{e}");
    }

    #[test]
    fn compression_peak_is_the_minimum_and_triax_modulus_uses_the_deviator() {
        let rows: Vec<LabRow> = (0..=10)
            .map(|k| {
                let e = -5e-5 * k as f64;
                LabRow {
                    cycle: k,
                    strain: [-0.25 * e, -0.25 * e, e],
                    stress: [-1e6, -1e6, -1e6 + 2e10 * e],
                    broken_tension: 0,
                    broken_shear: 0,
                    broken_ends: 0,
                }
            })
            .collect();
        assert_eq!(peak_index(&rows, LabTest::Ucs2), Some(10));
        let (e, nu) = triax_modulus(&rows, 2e-4).unwrap();
        assert!((e - 2e10).abs() / 2e10 < 1e-9, "{e}");
        assert!((nu - 0.25).abs() < 1e-9, "{nu}");
        assert!(triax_modulus(&rows, 1e-2).is_none());
    }
}
