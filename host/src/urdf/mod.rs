//! URDF in and out: a robot model from the URDF chain between two links
//! ([`import::import`]), and a URDF whose joint origins carry a calibrated model
//! ([`export::export`]). See `docs/urdf.md`.

pub mod export;
pub mod import;
mod origin;
pub mod parse;

pub use export::{Exported, FrameJoint, export};
pub use import::{ErrorRule, Imported, import};
pub use parse::{Urdf, UrdfJoint, UrdfJointType};
