//! The virtual cell behind the serial simulators: [`VirtualController`] as the backend of an
//! IRB2000 [`ArapServer`](robcal_irb2000::arap::ArapServer) and [`VirtualArm`] as the backend
//! of a [`RomerServer`](robcal_romer::RomerServer), so the real ARAP/ROMER client plugins can
//! be driven over pseudo-terminals against the simulated cell.
//!
//! Only with the `serial` feature (see this crate's Cargo.toml for why it is off by default).

use nalgebra::Isometry3;
use robcal_irb2000::arap::{ControllerBackend, ErrorCode, StatusReport, error_codes};
use robcal_romer::RomerBackend;
use robcal_sdk::{Measurement, MeasurementDevice, Result, RobotController};

use crate::arm::VirtualArm;
use crate::cell::MoveRefusal;
use crate::controller::VirtualController;

impl MoveRefusal {
    /// The ARAP error code the IRB2000 controller answers with for this refusal.
    pub fn arap_code(self) -> u16 {
        match self {
            MoveRefusal::JointLimit => error_codes::JOINT_LIMIT,
            MoveRefusal::Unreachable => error_codes::UNREACHABLE,
            MoveRefusal::BadTarget => error_codes::BAD_MESSAGE,
        }
    }
}

impl VirtualController {
    /// The ARAP code for a failed request: the cell's refusal, or "not ready" when the cell
    /// itself is gone (replaced by a newer controller).
    fn arap_error(&self) -> ErrorCode {
        let refusal = self.cell().with(|c| c.last_refusal()).ok().flatten();
        ErrorCode(refusal.map_or(error_codes::NOT_READY, MoveRefusal::arap_code))
    }
}

impl ControllerBackend for VirtualController {
    fn joints(&mut self) -> std::result::Result<Vec<f64>, ErrorCode> {
        RobotController::joints(self).map_err(|_| ErrorCode(error_codes::NOT_READY))
    }

    fn tcp(&mut self) -> std::result::Result<Isometry3<f64>, ErrorCode> {
        RobotController::tcp(self).map_err(|_| ErrorCode(error_codes::NOT_READY))
    }

    fn move_joints(&mut self, target: &[f64]) -> std::result::Result<(), ErrorCode> {
        RobotController::move_joints(self, target).map_err(|_| self.arap_error())
    }

    fn move_linear(&mut self, target: &Isometry3<f64>) -> std::result::Result<(), ErrorCode> {
        RobotController::move_linear(self, target).map_err(|_| self.arap_error())
    }

    fn status(&mut self) -> StatusReport {
        match self.cell().with(|c| c.last_refusal()) {
            Ok(refusal) => StatusReport {
                ready: true,
                errors: refusal.map(MoveRefusal::arap_code).into_iter().collect(),
            },
            Err(_) => StatusReport {
                ready: false,
                errors: vec![error_codes::NOT_READY],
            },
        }
    }
}

impl RomerBackend for VirtualArm {
    fn measure(&mut self) -> Result<Measurement> {
        MeasurementDevice::measure(self)
    }
}
