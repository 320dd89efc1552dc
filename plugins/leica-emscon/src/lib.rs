//! Leica laser-tracker plugin: the measuring device `leica-emscon`, a [`LeicaTracker`] over
//! emScon TCP/IP. The packet codec and the simulator live in `robcal-leica-emscon-link`;
//! setup and protocol notes in `docs/tracker.md`.

pub mod settings;
pub mod tracker;

pub use robcal_leica_emscon_link as link;
pub use settings::LeicaTrackerSettings;
pub use tracker::{LeicaTracker, TrackerReading};

robcal_sdk::export_plugin! {
    name: "leica-emscon",
    device "leica-emscon": "Leica laser tracker (AT401/AT901/AT960) over emScon TCP/IP, 3-DoF or 6-DoF"
        => LeicaTracker::from_settings,
}
