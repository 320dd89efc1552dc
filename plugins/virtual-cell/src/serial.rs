//! The virtual cell behind the serial simulators: [`VirtualController`] as the backend of an
//! IRB2000 [`ArapServer`](robcal_irb2000_link::arap::ArapServer) and [`VirtualArm`] as the backend
//! of a [`RomerServer`](robcal_romer_link::RomerServer), so the real ARAP/ROMER client plugins can
//! be driven over pseudo-terminals against the simulated cell.

use nalgebra::Isometry3;
use robcal_irb2000_link::arap::{ControllerBackend, ErrorCode, StatusReport, error_codes};
use robcal_romer_link::RomerBackend;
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

/// The ARAP controller simulator and the ROMER arm simulator serving one virtual cell on
/// pseudo-terminals, each on its own thread, until [`PtySimulators::stop`] or drop.
///
/// Point an `ArapController` at [`PtySimulators::arap_path`] and a `RomerArm` at
/// [`PtySimulators::romer_path`] (with the same link and record profiles as the servers).
pub struct PtySimulators {
    arap_path: String,
    romer_path: String,
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    threads: Vec<std::thread::JoinHandle<Result<()>>>,
    /// The slave ends stay open so the terminals do not hang up between client opens.
    _slaves: Vec<robcal_serial_link::TTYPort>,
}

impl std::fmt::Debug for PtySimulators {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PtySimulators")
            .field("arap_path", &self.arap_path)
            .field("romer_path", &self.romer_path)
            .finish_non_exhaustive()
    }
}

impl PtySimulators {
    /// Creates the cell from `controller` (virtual controller settings TOML), attaches an arm
    /// from `arm` (virtual arm settings TOML; its `cell` defaults to the controller's), and
    /// starts the servers with `arap_server` ([`robcal_irb2000_link::arap::ArapServerSettings`]
    /// TOML) and `romer_server` ([`robcal_romer_link::RomerServerSettings`] TOML).
    pub fn start(
        controller: &str,
        arm: &str,
        arap_server: &str,
        romer_server: &str,
    ) -> Result<PtySimulators> {
        use robcal_irb2000_link::arap::{ArapServer, ArapServerSettings};
        use robcal_romer_link::{RomerServer, RomerServerSettings};
        use robcal_sdk::Error;
        use robcal_serial_link::SerialStream;

        let controller_settings = crate::ControllerSettings::from_toml(controller)?;
        let arm_error =
            |e: toml::de::Error| Error::Config(format!("virtual-cell arm settings: {e}"));
        let mut arm_settings: crate::ArmSettings = toml::from_str(arm).map_err(arm_error)?;
        if !toml::from_str::<toml::Table>(arm)
            .map_err(arm_error)?
            .contains_key("cell")
        {
            arm_settings.cell = controller_settings.cell.clone();
        }
        let arap_settings = ArapServerSettings::from_toml(arap_server)?;
        let romer_settings = RomerServerSettings::from_toml(romer_server)?;
        let controller = VirtualController::new(&controller_settings)?;
        let arm = VirtualArm::new(&arm_settings)?;
        let pty = |what: &str| {
            SerialStream::pty_pair()
                .map_err(|e| Error::Device(format!("{what} simulator: no pseudo-terminal: {e}")))
        };
        let (arap_master, arap_path, arap_slave) = pty("ARAP")?;
        let (romer_master, romer_path, romer_slave) = pty("ROMER")?;
        let mut arap = ArapServer::new(arap_master, &arap_settings, controller)?;
        let mut romer = RomerServer::new(romer_master, &romer_settings, arm)?;
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let (s1, s2) = (stop.clone(), stop.clone());
        let threads = vec![
            std::thread::spawn(move || arap.serve_until(&s1).map(|_| ())),
            std::thread::spawn(move || romer.serve_until(&s2).map(|_| ())),
        ];
        Ok(PtySimulators {
            arap_path,
            romer_path,
            stop,
            threads,
            _slaves: vec![arap_slave, romer_slave],
        })
    }

    /// The device path an `ArapController` opens (`[port] path`).
    pub fn arap_path(&self) -> &str {
        &self.arap_path
    }

    /// The device path a `RomerArm` opens (`[port] path`).
    pub fn romer_path(&self) -> &str {
        &self.romer_path
    }

    /// Stops both servers and reports the first error either of them ended with.
    pub fn stop(mut self) -> Result<()> {
        self.shutdown()
    }

    fn shutdown(&mut self) -> Result<()> {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
        let mut outcome = Ok(());
        for thread in self.threads.drain(..) {
            let result = thread.join().unwrap_or_else(|_| {
                Err(robcal_sdk::Error::Panic(
                    "a serial simulator thread panicked".into(),
                ))
            });
            if outcome.is_ok() {
                outcome = result;
            }
        }
        outcome
    }
}

impl Drop for PtySimulators {
    fn drop(&mut self) {
        let _ = self.shutdown();
    }
}
