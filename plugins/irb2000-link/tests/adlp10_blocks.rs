//! ADLP10 block codec: properties, and what each block check lets through.

use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robcal_irb2000_link::adlp10::{
    Adlp10Profile, BlockCheck, BlockReader, ReadStep, decode_block, encode_block,
};

fn block_check() -> impl Strategy<Value = BlockCheck> {
    prop_oneof![
        Just(BlockCheck::Xor),
        Just(BlockCheck::Crc16),
        Just(BlockCheck::None)
    ]
}

/// Profiles with distinct, otherwise arbitrary control characters.
fn profile() -> impl Strategy<Value = Adlp10Profile> {
    (
        proptest::sample::subsequence((0u8..=255).collect::<Vec<_>>(), 5).prop_shuffle(),
        block_check(),
        1usize..600,
    )
        .prop_map(|(c, check, max)| Adlp10Profile {
            stx: c[0],
            etx: c[1],
            dle: c[2],
            nak: c[3],
            enq: c[4],
            block_check: check,
            max_payload: max,
            ..Default::default()
        })
}

proptest! {
    // Failing cases are printed with their seed; no regression files in the tree.
    #![proptest_config(ProptestConfig { failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn blocks_round_trip(p in profile(), payload in proptest::collection::vec(any::<u8>(), 0..600)) {
        prop_assume!(payload.len() <= p.max_payload);
        let wire = encode_block(&p, &payload);
        prop_assert_eq!(decode_block(&p, &wire), Ok(payload.clone()));
        // The incremental reader agrees, byte by byte, and finishes on the last byte.
        let mut r = BlockReader::new(&p);
        for (i, b) in wire.iter().enumerate() {
            match r.push(*b) {
                ReadStep::More => prop_assert!(i + 1 < wire.len()),
                ReadStep::Done(got) => { prop_assert_eq!(i + 1, wire.len()); prop_assert_eq!(&got, &payload); }
                ReadStep::Bad(e) => prop_assert!(false, "bad at {}: {}", i, e),
            }
        }
    }

    #[test]
    fn arbitrary_bytes_never_panic(p in profile(), bytes in proptest::collection::vec(any::<u8>(), 0..1200)) {
        let _ = decode_block(&p, &bytes);
        let mut r = BlockReader::new(&p);
        for b in bytes {
            if let ReadStep::Bad(_) | ReadStep::Done(_) = r.push(b) {
                r.reset();
            }
        }
    }

    #[test]
    fn single_byte_errors_are_always_caught(payload in proptest::collection::vec(any::<u8>(), 1..100), at in any::<prop::sample::Index>(), flip in 1u8..=255) {
        for check in [BlockCheck::Xor, BlockCheck::Crc16] {
            let p = Adlp10Profile { block_check: check, ..Default::default() };
            let mut wire = encode_block(&p, &payload);
            let i = at.index(wire.len());
            wire[i] ^= flip;
            prop_assert_ne!(decode_block(&p, &wire), Ok(payload.clone()));
        }
    }
}

/// The 3964R XOR BCC misses two flips of the same bit; CRC-16 does not. Measured at the
/// fault-injection rate of the link tests (1 % of bytes get one bit flipped).
#[test]
fn xor_bcc_misses_double_flips() {
    let xor = Adlp10Profile::default();
    let crc = Adlp10Profile {
        block_check: BlockCheck::Crc16,
        ..Default::default()
    };
    let payload = b"\x03\x07\x00\x00\x1d\xb0\x00\x00\x00\x00\x00\x00\x31\x8a".to_vec();
    let mut wire = encode_block(&xor, &payload);
    wire[4] ^= 0x04;
    wire[7] ^= 0x04;
    let accepted = decode_block(&xor, &wire).expect("XOR BCC accepts the double flip");
    assert_ne!(accepted, payload);
    let mut wire = encode_block(&crc, &payload);
    wire[4] ^= 0x04;
    wire[7] ^= 0x04;
    assert!(decode_block(&crc, &wire).is_err());

    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let (mut damaged, mut missed_xor, mut missed_crc) = (0, 0, 0);
    let n = 20_000;
    for _ in 0..n {
        let len = rng.random_range(2..40);
        let payload: Vec<u8> = (0..len).map(|_| rng.random()).collect();
        let wire_len = encode_block(&xor, &payload).len();
        let mut flips = Vec::new();
        for i in 0..wire_len {
            if rng.random_bool(0.01) {
                flips.push((i, 1u8 << rng.random_range(0..8)));
            }
        }
        if flips.is_empty() {
            continue;
        }
        damaged += 1;
        for (profile, missed) in [(&xor, &mut missed_xor), (&crc, &mut missed_crc)] {
            let mut wire = encode_block(profile, &payload);
            for &(i, bit) in &flips {
                if i < wire.len() {
                    wire[i] ^= bit;
                }
            }
            if matches!(decode_block(profile, &wire), Ok(p) if p != payload) {
                *missed += 1;
            }
        }
    }
    eprintln!(
        "{damaged} of {n} blocks damaged: XOR BCC accepted {missed_xor} wrong payloads, CRC-16 {missed_crc}"
    );
    assert!(missed_xor > 0);
    assert!(missed_crc * 10 <= missed_xor);
}
