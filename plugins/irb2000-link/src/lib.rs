//! The IRB2000 (S3) computer link, as a plain library (the `irb2000` plugin exports it).
//!
//! - [`adlp10`]: the ADLP10 link layer as a profile (a RECONSTRUCTION after 3964R).
//! - [`arap`]: the ARAP application layer as a profile, its codec, the computer-side
//!   [`arap::ArapController`] and the controller-side [`arap::ArapServer`].
//!
//! Protocol notes: `plugins/irb2000/PROTOCOL.md`.

pub mod adlp10;
pub mod arap;
