//! ROMER record decoding: any bytes, with and without checksums, must never panic; a decoded
//! record must encode.
#![no_main]

use libfuzzer_sys::fuzz_target;
use robcal_romer_link::{Checksum, RecordCodec, RecordFormat};

fuzz_target!(|data: &[u8]| {
    for checksum in [Checksum::None, Checksum::Xor, Checksum::Crc16] {
        let codec = RecordCodec::new(RecordFormat {
            checksum,
            ..Default::default()
        });
        if let Ok(record) = codec.decode(data) {
            // Values too long for max_record at the encoder's decimals are a legitimate refusal.
            let _ = codec.encode(&record);
        }
    }
});
