//! Robot program formats: read the Cartesian targets of a program and write compensated values
//! back into the same text, changing only the bytes of the target numbers.
//!
//! - [`Rapid`] (`rapid`): ABB RAPID modules (`.mod`, `.modx`, `.prg`): `robtarget`
//!   declarations and arrays, inline and `Offs(p, dx, dy, dz)` targets of
//!   `MoveL`/`MoveJ`/`MoveC`, the `tooldata` and `wobjdata` the moves use.
//! - [`Krl`] (`krl`): KUKA KRL data files (`.dat`): `E6POS`, `POS` and `FRAME` declarations.
//!
//! Both read a target's configuration data on the robot's joints (RAPID `confdata`, KRL
//! Status and Turn) to name its inverse-kinematics solution, and declare the flange and the
//! robot's base frame (`tool0`, `wobj0`) where a program uses them.
//!
//! Units: mm; RAPID orientations are quaternions `[q1, q2, q3, q4]` = `[w, x, y, z]`, KRL's
//! `A, B, C` are degrees with R = Rz(A)·Ry(B)·Rx(C).

mod confdata;
mod configuration;
mod frames;
mod krl;
mod rapid;
mod status_turn;
mod text;

pub use krl::Krl;
pub use rapid::Rapid;

robcal_sdk::export_plugin! {
    name: "robot-programs",
    program_format "rapid": "ABB RAPID modules: robtarget declarations and inline MoveL/MoveJ/MoveC targets"
        => |_: &str| Ok(Rapid),
    program_format "krl": "KUKA KRL .dat files: E6POS, POS and FRAME declarations"
        => |_: &str| Ok(Krl),
}
