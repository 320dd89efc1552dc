//! ADLP10 block decoding: any bytes, both block checks, must never panic; a decoded payload
//! must encode back to the bytes it came from.
#![no_main]

use libfuzzer_sys::fuzz_target;
use robcal_irb2000_link::adlp10::{
    Adlp10Profile, BlockCheck, BlockReader, ReadStep, decode_block, encode_block,
};

fuzz_target!(|data: &[u8]| {
    for check in [BlockCheck::Xor, BlockCheck::Crc16, BlockCheck::None] {
        let profile = Adlp10Profile {
            block_check: check,
            ..Default::default()
        };
        if let Ok(payload) = decode_block(&profile, data) {
            assert_eq!(encode_block(&profile, &payload), data);
        }
        let mut reader = BlockReader::new(&profile);
        for &b in data {
            if let ReadStep::Done(_) | ReadStep::Bad(_) = reader.push(b) {
                reader.reset();
            }
        }
    }
});
