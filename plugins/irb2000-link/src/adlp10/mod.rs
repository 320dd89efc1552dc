//! ADLP10, the link layer of the IRB2000 (S3) computer link, as a profile.
//!
//! **RECONSTRUCTION.** ABB's S3 computer-link manual, which specifies ADLP10, is not public.
//! The default [`Adlp10Profile`] follows the STX/DLE/ETX handshake of the 3964R family:
//!
//! ```text
//! sender   STX                 data (DLE doubled) DLE ETX BCC
//! receiver      DLE                                            DLE (or NAK)
//! ```
//!
//! Verify every value (control characters, block check, timeouts, retries, who wins a
//! collision) against the manual or a capture of real traffic, and change the profile, not the
//! code. See `plugins/irb2000/PROTOCOL.md`.
//!
//! The same [`Adlp10Link`] serves both ends: the computer side (`ArapController`) and the
//! controller side (`ArapServer`), so the two cannot drift apart.

mod block;
mod link;
mod profile;

pub use block::{BlockReader, FrameError, ReadStep, decode_block, encode_block};
pub use link::{Adlp10Link, LinkError, LinkStats};
pub use profile::{Adlp10Profile, BidCharacter, BlockCheck, Role};
