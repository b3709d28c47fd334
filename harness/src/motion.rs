//! Prescribed relative motion: a history is a list of constant-rate segments.
//!
//! All rates are in contact-frame components `(n, t1, t2)` and describe **end 2 relative to end
//! 1**: `velocity.x > 0` opens the contact, `velocity.y`/`velocity.z` shear it along `t1`/`t2`;
//! `spin.x` twists about `n`, `spin.y`/`spin.z` bend about `t1`/`t2`. Each step the driver
//! applies `du = velocity·dt` and `dθ = spin·dt`.

use crate::error::HarnessError;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// One piece of a motion history: `steps` steps at constant rates.
///
/// When `normal_stress` is `Some(σ)` (Pa, tension positive), the normal rate `velocity.x` is
/// ignored: the driver chooses each step's normal increment by feedback so that the normal
/// stress `Fn/A` converges to `σ` (see [`crate::driver::DriverConfig::stress_relaxation`]). The
/// shear velocity and the spin still apply.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    /// Number of steps in the segment (≥ 1).
    pub steps: u64,
    /// Relative translational velocity of end 2 w.r.t. end 1 (m/s, contact frame).
    pub velocity: Vector3<f64>,
    /// Relative rotational velocity of end 2 w.r.t. end 1 (rad/s, contact frame: x twist, y/z
    /// bending).
    pub spin: Vector3<f64>,
    /// Target normal stress (Pa, tension positive) held by feedback, or `None` to prescribe
    /// `velocity.x`.
    pub normal_stress: Option<f64>,
}

impl Segment {
    /// Normal motion at `speed` (m/s): positive opens, negative closes.
    pub fn normal(steps: u64, speed: f64) -> Self {
        Segment {
            steps,
            velocity: Vector3::new(speed, 0.0, 0.0),
            spin: Vector3::zeros(),
            normal_stress: None,
        }
    }

    /// Opening at `speed` (m/s, ≥ 0 expected; the sign is taken as given).
    pub fn open(steps: u64, speed: f64) -> Self {
        Self::normal(steps, speed)
    }

    /// Closing at `speed` (m/s, given as a positive number; the contact moves by `-speed·dt`).
    pub fn close(steps: u64, speed: f64) -> Self {
        Self::normal(steps, -speed)
    }

    /// No relative motion for `steps` steps.
    pub fn hold(steps: u64) -> Self {
        Self::normal(steps, 0.0)
    }

    /// Sliding in the shear plane at `speed` (m/s) along the direction `(t1, t2)` (any non-zero
    /// length; it is normalised). A zero direction gives a hold.
    pub fn slide(steps: u64, speed: f64, direction: [f64; 2]) -> Self {
        let d = Vector3::new(0.0, direction[0], direction[1]);
        let n = d.norm();
        let v = if n > 0.0 { d * (speed / n) } else { d };
        Segment {
            steps,
            velocity: v,
            spin: Vector3::zeros(),
            normal_stress: None,
        }
    }

    /// Bending at `rate` (rad/s) about the shear-plane axis `(t1, t2)` (normalised).
    pub fn bend(steps: u64, rate: f64, axis: [f64; 2]) -> Self {
        let a = Vector3::new(0.0, axis[0], axis[1]);
        let n = a.norm();
        Segment {
            steps,
            velocity: Vector3::zeros(),
            spin: if n > 0.0 { a * (rate / n) } else { a },
            normal_stress: None,
        }
    }

    /// Twisting about the normal at `rate` (rad/s).
    pub fn twist(steps: u64, rate: f64) -> Self {
        Segment {
            steps,
            velocity: Vector3::zeros(),
            spin: Vector3::new(rate, 0.0, 0.0),
            normal_stress: None,
        }
    }

    /// Holds the normal stress at `stress` (Pa, tension positive; compression negative) by
    /// feedback, with no other motion. Chain [`Segment::with_velocity`] or
    /// [`Segment::with_spin`] to shear or rotate meanwhile.
    pub fn normal_stress(steps: u64, stress: f64) -> Self {
        Segment {
            steps,
            velocity: Vector3::zeros(),
            spin: Vector3::zeros(),
            normal_stress: Some(stress),
        }
    }

    /// The same segment with another velocity (m/s, contact frame).
    pub fn with_velocity(mut self, velocity: Vector3<f64>) -> Self {
        self.velocity = velocity;
        self
    }

    /// The same segment with another spin (rad/s, contact frame).
    pub fn with_spin(mut self, spin: Vector3<f64>) -> Self {
        self.spin = spin;
        self
    }

    /// Checks that the rates are finite and `steps ≥ 1`; `index` names the segment in errors.
    pub fn validate(&self, index: usize) -> Result<(), HarnessError> {
        if self.steps == 0 {
            return Err(HarnessError::invalid(
                format!("segment {index} steps"),
                0,
                "an integer >= 1",
            ));
        }
        let finite = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
        if !finite(&self.velocity) {
            return Err(HarnessError::invalid(
                format!("segment {index} velocity"),
                format!("{:?}", self.velocity.as_slice()),
                "finite components (m/s)",
            ));
        }
        if !finite(&self.spin) {
            return Err(HarnessError::invalid(
                format!("segment {index} spin"),
                format!("{:?}", self.spin.as_slice()),
                "finite components (rad/s)",
            ));
        }
        if let Some(s) = self.normal_stress
            && !s.is_finite()
        {
            return Err(HarnessError::invalid(
                format!("segment {index} normal_stress"),
                s,
                "a finite stress (Pa)",
            ));
        }
        Ok(())
    }
}

/// Total number of steps of a history.
pub fn total_steps(segments: &[Segment]) -> u64 {
    segments.iter().map(|s| s.steps).sum()
}
