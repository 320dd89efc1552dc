//! ARAP reply decoding: any bytes must never panic; a decoded reply must encode.
#![no_main]

use libfuzzer_sys::fuzz_target;
use robcal_irb2000_link::arap::{ArapCodec, ArapProfile, ByteOrder};

fuzz_target!(|data: &[u8]| {
    for byte_order in [ByteOrder::Big, ByteOrder::Little] {
        let codec = ArapCodec::new(ArapProfile {
            byte_order,
            ..Default::default()
        });
        if let Ok((seq, reply)) = codec.decode_reply(data) {
            codec
                .encode_reply(seq, &reply)
                .expect("a decoded reply encodes");
        }
    }
});
