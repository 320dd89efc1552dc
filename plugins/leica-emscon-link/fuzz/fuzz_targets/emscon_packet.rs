//! emScon packet decoding: any bytes, in either direction, must never panic; a decoded packet
//! must encode back to the same bytes.
#![no_main]

use libfuzzer_sys::fuzz_target;
use robcal_leica_emscon_link::{Command, Reply};

fuzz_target!(|data: &[u8]| {
    if let Ok(reply) = Reply::decode(data) {
        assert_eq!(reply.encode(), data);
    }
    if let Ok(command) = Command::decode(data) {
        assert_eq!(command.encode(), data);
    }
});
