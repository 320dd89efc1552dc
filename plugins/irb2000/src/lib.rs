//! ABB IRB2000 robot model (Table 1) and its ARAP/ADLP10 controller link
//!
//! - [`model`]: the Table 1 kinematic model, served as a robot-model component.
//! - [`adlp10`]: the ADLP10 link layer as a profile (a RECONSTRUCTION after 3964R).
//! - [`arap`]: the ARAP application layer as a profile, its codec, the computer-side
//!   [`arap::ArapController`] and the controller-side [`arap::ArapServer`].

pub mod adlp10;
pub mod arap;
pub mod model;
