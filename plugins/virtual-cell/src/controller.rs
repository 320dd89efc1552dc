//! The simulated robot controller.

use nalgebra::Isometry3;
use robcal_sdk::kinematics::ik::{IkOptions, inverse_kinematics};
use robcal_sdk::{ControllerStatus, Error, Result, RobotController};

use crate::cell::{Cell, CellHandle, MoveRefusal};
use crate::settings::ControllerSettings;

/// A simulated robot controller (a [`RobotController`]) driving the robot of a simulated
/// [`Cell`], which it creates from its settings.
///
/// It refuses joint targets outside the joint limits, reports encoder-quantised joints and
/// the TCP of its own nominal model rounded to the TCP resolution, and moves linearly by
/// inverse kinematics on that model.
#[derive(Debug)]
pub struct VirtualController {
    cell: CellHandle,
    ik: IkOptions,
}

impl VirtualController {
    /// A controller from its TOML settings table (see [`ControllerSettings`]); creates, or
    /// replaces, the cell named by `cell`.
    pub fn from_settings(settings: &str) -> Result<VirtualController> {
        VirtualController::new(&ControllerSettings::from_toml(settings)?)
    }

    /// A controller from parsed settings; creates, or replaces, the cell named by `cell`.
    pub fn new(settings: &ControllerSettings) -> Result<VirtualController> {
        let cell = Cell::from_settings(settings)?;
        Ok(VirtualController {
            cell: CellHandle::install(cell),
            ik: IkOptions::default(),
        })
    }

    /// The handle of the cell this controller drives (to inspect the simulated truth).
    pub fn cell(&self) -> &CellHandle {
        &self.cell
    }
}

impl RobotController for VirtualController {
    fn joints(&mut self) -> Result<Vec<f64>> {
        self.cell.with(|c| c.reported_joints())
    }

    fn tcp(&mut self) -> Result<Isometry3<f64>> {
        self.cell.with(|c| c.controller_tcp())
    }

    fn move_joints(&mut self, target: &[f64]) -> Result<()> {
        self.cell.with(|c| c.move_joints(target))?
    }

    fn move_linear(&mut self, target: &Isometry3<f64>) -> Result<()> {
        let ik = &self.ik;
        self.cell.with(|c| {
            let seed = c.commanded().to_vec();
            match inverse_kinematics(c.controller_chain(), target, &seed, &[], ik) {
                Ok(q) => c.move_model_joints(&q),
                Err(e) => {
                    let p = target.translation.vector;
                    let error = Error::Invalid(format!(
                        "virtual controller: no joint solution for the linear target \
                         ({:.3}, {:.3}, {:.3}) mm: {e}",
                        p.x, p.y, p.z
                    ));
                    Err(c.refuse(MoveRefusal::Unreachable, error))
                }
            }
        })?
    }

    fn status(&mut self) -> Result<ControllerStatus> {
        // The robot always completes an accepted move before returning, so it is always ready;
        // a refused move leaves its reason in the errors until the next move succeeds.
        self.cell.with(|c| ControllerStatus {
            ready: true,
            errors: c
                .last_refusal()
                .iter()
                .map(|r| r.as_str().to_owned())
                .collect(),
        })
    }
}
