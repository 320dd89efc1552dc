//! ROMER measuring-arm plugin: exports the [`RomerArm`] of `robcal-romer-link` as the
//! measuring device `romer`. The record format, codec and simulator live in that crate;
//! protocol notes in `plugins/romer/PROTOCOL.md`.

pub use robcal_romer_link::*;

robcal_sdk::export_plugin! {
    name: "romer",
    device "romer": "ROMER measuring arm over a serial ASCII point stream (profile: a reconstruction)"
        => RomerArm::from_settings,
}
