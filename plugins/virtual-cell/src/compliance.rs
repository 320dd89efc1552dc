//! Joint compliance under gravity: the non-geometric effect that makes a real arm sag by an
//! amount that depends on its pose.
//!
//! Each compliant joint deflects by `compliance × gravity load about its axis`, the load coming
//! from point masses on the arm (elbow, wrist, tool) placed on the true chain. A revolute joint
//! feels a torque (N·m) and deflects in rad; a prismatic joint feels a force (N) along its axis
//! and deflects in mm.

use nalgebra::{Point3, Vector3};
use robcal_sdk::kinematics::{Chain, JointKind};
use robcal_sdk::{Error, Result};

use crate::frames::joint_axes;

/// Where a point mass sits on the arm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MassSite {
    /// On the axis of joint `i` (0-based), at the origin of the frame that joint acts in:
    /// for the IRB2000 joint 3's axis is the elbow and joint 5's the wrist centre.
    JointAxis(usize),
    /// At the tool centre point.
    Tcp,
}

/// A point mass carried by the arm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointMass {
    /// Where it sits.
    pub site: MassSite,
    /// Its mass (kg).
    pub mass: f64,
}

/// One compliant joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointCompliance {
    /// The joint (0-based, model joint order).
    pub joint: usize,
    /// Deflection per unit load: rad/(N·m) for a revolute joint, mm/N for a prismatic one.
    pub compliance: f64,
}

/// Gravity-induced joint deflection of a serial arm.
#[derive(Debug, Clone, PartialEq)]
pub struct GravityCompliance {
    /// The joints that deflect.
    pub joints: Vec<JointCompliance>,
    /// The masses whose weight loads them.
    pub masses: Vec<PointMass>,
    /// Gravity (m/s²) in the chain's world frame (the robot base frame): `(0, 0, −9.81)` for a
    /// floor-mounted robot.
    pub gravity: Vector3<f64>,
}

impl GravityCompliance {
    /// No compliance at all: a rigid arm.
    pub fn rigid() -> GravityCompliance {
        GravityCompliance {
            joints: Vec::new(),
            masses: Vec::new(),
            gravity: Vector3::new(0.0, 0.0, -9.81),
        }
    }

    /// Checks joint numbers and values against a chain with `joint_count` joints.
    pub fn validate(&self, joint_count: usize) -> Result<()> {
        for jc in &self.joints {
            if jc.joint >= joint_count {
                return Err(Error::Config(format!(
                    "compliance: joint {} does not exist (the robot has {joint_count} joints)",
                    jc.joint + 1
                )));
            }
            if !jc.compliance.is_finite() || jc.compliance < 0.0 {
                return Err(Error::Config(format!(
                    "compliance of joint {}: expected a finite value ≥ 0, got {}",
                    jc.joint + 1,
                    jc.compliance
                )));
            }
        }
        for m in &self.masses {
            if let MassSite::JointAxis(i) = m.site
                && i >= joint_count
            {
                return Err(Error::Config(format!(
                    "compliance: a mass sits on joint {} which does not exist (the robot has \
                     {joint_count} joints)",
                    i + 1
                )));
            }
            if !m.mass.is_finite() || m.mass < 0.0 {
                return Err(Error::Config(format!(
                    "compliance: expected a mass (kg) ≥ 0, got {}",
                    m.mass
                )));
            }
        }
        if !self.gravity.iter().all(|g| g.is_finite()) {
            return Err(Error::Config("compliance: gravity must be finite".into()));
        }
        Ok(())
    }

    /// The joint deflections (rad / mm, one per joint of `chain`) when the arm stands at `q`.
    ///
    /// `chain` must be the true chain (errors folded in, `Chain::with_delta`), so the loads
    /// are those of the real arm. Loads are evaluated at `q` itself: the deflections are small
    /// enough (≪ 1 mrad) that iterating to the deflected pose changes nothing measurable.
    pub fn deflection(&self, chain: &Chain, q: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; q.len()];
        if self.joints.is_empty() || self.masses.is_empty() {
            return out;
        }
        let kinds = chain.joint_kinds();
        let (axes, tcp) = joint_axes(chain, q);
        let tcp = Point3::from(tcp.translation.vector);
        for jc in &self.joints {
            let (Some(axis), Some(kind)) = (axes.get(jc.joint), kinds.get(jc.joint)) else {
                continue;
            };
            let mut load = 0.0;
            for m in &self.masses {
                // Only masses beyond the joint load it.
                let at = match m.site {
                    MassSite::JointAxis(i) if i > jc.joint => axes[i].origin,
                    MassSite::JointAxis(_) => continue,
                    MassSite::Tcp => tcp,
                };
                let force = self.gravity * m.mass; // N
                load += match kind {
                    // τ = a · (r × F), r in m.
                    JointKind::Revolute => axis
                        .direction
                        .dot(&((at - axis.origin) / 1000.0).cross(&force)),
                    JointKind::Prismatic => axis.direction.dot(&force),
                };
            }
            // A positive load turns the joint the positive way: the arm sags with gravity.
            out[jc.joint] = jc.compliance * load;
        }
        out
    }
}
