//! A printed summary per contact: peaks, breakage, dissipation by mechanism, final state.

use crate::driver::{ContactHistory, Extreme};
use contact_api::BondStatus;
use std::fmt::Write;

/// The numbers a user reads first after a run, for one contact.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactSummary {
    /// Contact label.
    pub label: String,
    /// Model name.
    pub model: &'static str,
    /// Steps driven.
    pub steps: u64,
    /// Peak tensile normal force (> 0) with its stress and the opening there, if any.
    pub peak_tension: Option<Extreme>,
    /// Peak compressive normal force (< 0), if any.
    pub peak_compression: Option<Extreme>,
    /// Peak shear force magnitude (N), if non-zero.
    pub peak_shear_force: Option<f64>,
    /// Failure mode: `tension`, `shear`, `none` (still bonded or never loaded to failure), or
    /// `no bond` (the contact was never bonded).
    pub failure_mode: &'static str,
    /// Normal displacement (opening) at breakage (m), if it broke.
    pub opening_at_breakage: Option<f64>,
    /// Step of breakage, if it broke.
    pub breakage_step: Option<u64>,
    /// Final dissipated energy by mechanism `(column name, J)`, slip to breakage.
    pub dissipated: Vec<(&'static str, f64)>,
    /// Final stored strain energy (J).
    pub strain_energy: f64,
    /// Final work done on the contact (J).
    pub work: f64,
    /// Final bond status.
    pub final_status: BondStatus,
    /// Final normal and shear force magnitude (N).
    pub final_forces: (f64, f64),
    /// Whether the contact carried load at the end.
    pub final_active: bool,
}

impl ContactSummary {
    /// Builds the summary of one history (`None` when it has no record).
    pub fn of(h: &ContactHistory) -> Option<Self> {
        let last = h.records.last()?;
        let failure_mode = match h.peaks.breakage {
            Some(b) => b.mode.label(),
            None if h.initial_status.is_bonded() => "none",
            None => "no bond",
        };
        Some(ContactSummary {
            label: h.label.clone(),
            model: h.model,
            steps: h.steps,
            peak_tension: h.peaks.tension,
            peak_compression: h.peaks.compression,
            peak_shear_force: h.peaks.shear.map(|s| s.0),
            failure_mode,
            opening_at_breakage: h.peaks.breakage.map(|b| b.normal_displacement),
            breakage_step: h.peaks.breakage.map(|b| b.step),
            dissipated: last.energies.named()[1..].to_vec(),
            strain_energy: last.energies.strain,
            work: last.work,
            final_status: last.bond_status,
            final_forces: (last.normal_force, last.shear_force_magnitude()),
            final_active: last.active,
        })
    }

    /// Sum of the dissipated energies (J).
    pub fn total_dissipated(&self) -> f64 {
        self.dissipated.iter().map(|(_, e)| e).sum()
    }
}

fn extreme_text(e: &Option<Extreme>) -> String {
    match e {
        None => "none".to_string(),
        Some(e) => {
            let stress = e
                .stress
                .map(|s| format!(", stress {s:.6e} Pa"))
                .unwrap_or_default();
            format!(
                "{:.6e} N{stress} at normal displacement {:.6e} m (step {})",
                e.force, e.normal_displacement, e.step
            )
        }
    }
}

/// Renders summaries as indented plain text, one block per contact.
pub fn render(summaries: &[ContactSummary]) -> String {
    let mut s = String::new();
    for c in summaries {
        let _ = writeln!(
            s,
            "contact `{}` (model {}, {} steps)",
            c.label, c.model, c.steps
        );
        let _ = writeln!(
            s,
            "  peak tensile force:     {}",
            extreme_text(&c.peak_tension)
        );
        let _ = writeln!(
            s,
            "  peak compressive force: {}",
            extreme_text(&c.peak_compression)
        );
        if let Some(fs) = c.peak_shear_force {
            let _ = writeln!(s, "  peak shear force:       {fs:.6e} N");
        }
        let _ = write!(s, "  failure mode:           {}", c.failure_mode);
        match (c.opening_at_breakage, c.breakage_step) {
            (Some(u), Some(step)) => {
                let _ = writeln!(s, " at normal displacement {u:.6e} m (step {step})");
            }
            _ => s.push('\n'),
        }
        let _ = writeln!(
            s,
            "  energy: work {:.6e} J = strain {:.6e} J + dissipated {:.6e} J",
            c.work,
            c.strain_energy,
            c.total_dissipated()
        );
        for (name, e) in c.dissipated.iter().filter(|(_, e)| *e != 0.0) {
            let _ = writeln!(
                s,
                "    {:<18} {e:.6e} J",
                name.trim_start_matches("energy_")
            );
        }
        let _ = writeln!(
            s,
            "  final: {}, {}, normal force {:.6e} N, shear force {:.6e} N",
            c.final_status.label(),
            if c.final_active { "active" } else { "inactive" },
            c.final_forces.0,
            c.final_forces.1
        );
    }
    s
}

/// Summaries of every history with at least one record.
pub fn summarize(histories: &[ContactHistory]) -> Vec<ContactSummary> {
    histories.iter().filter_map(ContactSummary::of).collect()
}
