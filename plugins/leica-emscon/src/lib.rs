pub use robcal_leica_emscon_link as link;
