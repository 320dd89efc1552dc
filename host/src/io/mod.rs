//! Files in and out, with one error convention: `file:line:column: message`, `column` being the
//! CSV field number and the field named by its header ([`csv`]).
//!
//! Measurement, joint and target CSVs, laser-tracker files of three reflectors, robot model
//! files, the acquisition journal and output files. Nothing here knows of plugins or of the pipeline.

pub mod csv;
pub mod joints;
pub mod journal;
pub mod limits;
pub mod measurements;
pub mod output;
pub mod plan_file;
pub mod robot;
pub mod targets;
pub mod three_reflectors;
pub mod units;

pub use joints::{read_joint_rows, read_joints};
pub use measurements::{MeasuredPoint, MeasurementSet};
pub use output::{OutputFiles, write_stdout, write_text};
pub use robot::{load_robot, read_robot};
pub use targets::{TargetRow, read_targets};
