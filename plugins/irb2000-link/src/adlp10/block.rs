//! Encoding and incremental decoding of one ADLP10 block (what follows the bid handshake).
//!
//! Wire form: payload with every DLE doubled, then `DLE ETX`, then the block check computed
//! over all of those bytes.

use super::profile::Adlp10Profile;

/// Why a received block was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    /// A DLE followed by something other than DLE or ETX.
    #[error("DLE followed by 0x{0:02x} (expected DLE or ETX)")]
    BadEscape(u8),
    /// The payload grew past the profile's `max_payload`.
    #[error("block longer than {0} bytes")]
    TooLong(usize),
    /// The block check did not match.
    #[error("block check mismatch: received {received:02x?}, computed {computed:02x?}")]
    BadCheck {
        /// Check bytes received.
        received: Vec<u8>,
        /// Check bytes computed over the block.
        computed: Vec<u8>,
    },
    /// The bytes ended before the block did.
    #[error("block incomplete")]
    Incomplete,
    /// Bytes followed the end of the block.
    #[error("{0} bytes after the end of the block")]
    Trailing(usize),
}

/// Encodes `payload` as a block: DLE doubling, `DLE ETX`, block check.
pub fn encode_block(profile: &Adlp10Profile, payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(payload.len() + 4);
    for &b in payload {
        out.push(b);
        if b == profile.dle {
            out.push(profile.dle);
        }
    }
    out.push(profile.dle);
    out.push(profile.etx);
    let check = profile.block_check.compute(&out);
    out.extend(check);
    out
}

/// What one more byte did to a [`BlockReader`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ReadStep {
    /// The block goes on.
    More,
    /// The block ended and checked; here is its payload.
    Done(Vec<u8>),
    /// The block is bad; the reader must be reset before reuse.
    Bad(FrameError),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    Data,
    AfterDle,
    Check,
}

/// Incremental block decoder: feed it bytes as they arrive.
#[derive(Debug, Clone)]
pub struct BlockReader {
    profile: Adlp10Profile,
    state: State,
    payload: Vec<u8>,
    covered: Vec<u8>,
    check: Vec<u8>,
}

impl BlockReader {
    /// A reader for blocks of `profile`.
    pub fn new(profile: &Adlp10Profile) -> Self {
        BlockReader {
            profile: profile.clone(),
            state: State::Data,
            payload: Vec::new(),
            covered: Vec::new(),
            check: Vec::new(),
        }
    }

    /// Forgets a partial block.
    pub fn reset(&mut self) {
        self.state = State::Data;
        self.payload.clear();
        self.covered.clear();
        self.check.clear();
    }

    /// Takes one byte.
    pub fn push(&mut self, b: u8) -> ReadStep {
        let p = &self.profile;
        match self.state {
            State::Data => {
                self.covered.push(b);
                if b == p.dle {
                    self.state = State::AfterDle;
                } else {
                    if self.payload.len() >= p.max_payload {
                        return ReadStep::Bad(FrameError::TooLong(p.max_payload));
                    }
                    self.payload.push(b);
                }
                ReadStep::More
            }
            State::AfterDle => {
                self.covered.push(b);
                if b == p.dle {
                    if self.payload.len() >= p.max_payload {
                        return ReadStep::Bad(FrameError::TooLong(p.max_payload));
                    }
                    self.payload.push(b);
                    self.state = State::Data;
                    ReadStep::More
                } else if b == p.etx {
                    self.state = State::Check;
                    if p.block_check.is_empty() {
                        self.finish()
                    } else {
                        ReadStep::More
                    }
                } else {
                    ReadStep::Bad(FrameError::BadEscape(b))
                }
            }
            State::Check => {
                self.check.push(b);
                if self.check.len() == p.block_check.len() {
                    self.finish()
                } else {
                    ReadStep::More
                }
            }
        }
    }

    fn finish(&mut self) -> ReadStep {
        let computed = self.profile.block_check.compute(&self.covered);
        if computed != self.check {
            return ReadStep::Bad(FrameError::BadCheck {
                received: self.check.clone(),
                computed,
            });
        }
        let payload = std::mem::take(&mut self.payload);
        self.reset();
        ReadStep::Done(payload)
    }
}

/// Decodes exactly one complete block from `bytes`.
pub fn decode_block(profile: &Adlp10Profile, bytes: &[u8]) -> Result<Vec<u8>, FrameError> {
    let mut reader = BlockReader::new(profile);
    for (i, &b) in bytes.iter().enumerate() {
        match reader.push(b) {
            ReadStep::More => {}
            ReadStep::Done(payload) => {
                let rest = bytes.len() - i - 1;
                return if rest == 0 {
                    Ok(payload)
                } else {
                    Err(FrameError::Trailing(rest))
                };
            }
            ReadStep::Bad(e) => return Err(e),
        }
    }
    Err(FrameError::Incomplete)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::adlp10::BlockCheck;

    #[test]
    fn dle_is_doubled_and_bcc_is_xor_of_the_block() {
        let p = Adlp10Profile::default();
        let wire = encode_block(&p, &[0x01, 0x10, 0x07]);
        // 01 10 10 07 10 03, XOR = 01^10^10^07^10^03 = 0x15
        assert_eq!(wire, vec![0x01, 0x10, 0x10, 0x07, 0x10, 0x03, 0x15]);
        assert_eq!(decode_block(&p, &wire).unwrap(), vec![0x01, 0x10, 0x07]);
    }

    #[test]
    fn every_single_bit_flip_is_caught_by_xor() {
        let p = Adlp10Profile::default();
        let wire = encode_block(&p, b"\x10robcal\x10\x03");
        for i in 0..wire.len() {
            for bit in 0..8 {
                let mut w = wire.clone();
                w[i] ^= 1 << bit;
                assert!(
                    decode_block(&p, &w).is_err(),
                    "flip of bit {bit} of byte {i} went unseen"
                );
            }
        }
    }

    #[test]
    fn crc16_blocks_round_trip_and_errors_are_typed() {
        let p = Adlp10Profile {
            block_check: BlockCheck::Crc16,
            ..Default::default()
        };
        let wire = encode_block(&p, b"abc");
        assert_eq!(wire.len(), 3 + 2 + 2);
        assert_eq!(decode_block(&p, &wire).unwrap(), b"abc");
        assert_eq!(decode_block(&p, &wire[..4]), Err(FrameError::Incomplete));
        assert_eq!(
            decode_block(&p, &[0x10, 0x41]),
            Err(FrameError::BadEscape(0x41))
        );
        let mut long = wire.clone();
        long.push(0);
        assert_eq!(decode_block(&p, &long), Err(FrameError::Trailing(1)));
        let small = Adlp10Profile {
            max_payload: 2,
            ..Default::default()
        };
        assert_eq!(decode_block(&small, &wire), Err(FrameError::TooLong(2)));
    }
}
