//! ARAP request decoding: any bytes must never panic; a decoded request must encode.
#![no_main]

use libfuzzer_sys::fuzz_target;
use robcal_irb2000_link::arap::{ArapCodec, ArapProfile, ByteOrder};

fuzz_target!(|data: &[u8]| {
    for byte_order in [ByteOrder::Big, ByteOrder::Little] {
        let codec = ArapCodec::new(ArapProfile {
            byte_order,
            ..Default::default()
        });
        if let Ok((seq, request)) = codec.decode_request(data) {
            codec
                .encode_request(seq, &request)
                .expect("a decoded request encodes");
        }
    }
});
