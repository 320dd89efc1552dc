//! The ADLP10 link profile: every link-layer constant as data.

use robcal_sdk::{Error, Result};
use serde::Deserialize;

/// Which end of the link a station is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    /// The computer (the robcal host).
    Computer,
    /// The robot controller (or its simulator).
    Controller,
}

/// The block check appended after `DLE ETX`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BlockCheck {
    /// One byte: XOR of every byte sent after the bid acknowledgement, `DLE ETX` included
    /// (the 3964R BCC).
    Xor,
    /// Two bytes, least significant first: CRC-16/ARC over the same bytes.
    Crc16,
    /// No block check.
    None,
}

impl BlockCheck {
    /// Number of check bytes on the wire.
    pub fn len(self) -> usize {
        match self {
            BlockCheck::Xor => 1,
            BlockCheck::Crc16 => 2,
            BlockCheck::None => 0,
        }
    }

    /// `true` for [`BlockCheck::None`].
    pub fn is_empty(self) -> bool {
        self.len() == 0
    }

    /// The check bytes of `covered`.
    pub fn compute(self, covered: &[u8]) -> Vec<u8> {
        match self {
            BlockCheck::Xor => vec![covered.iter().fold(0u8, |a, b| a ^ b)],
            BlockCheck::Crc16 => {
                const CRC: crc::Crc<u16> = crc::Crc::<u16>::new(&crc::CRC_16_ARC);
                CRC.checksum(covered).to_le_bytes().to_vec()
            }
            BlockCheck::None => Vec::new(),
        }
    }
}

/// Which control character opens a bid for the line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BidCharacter {
    /// STX (3964R).
    Stx,
    /// ENQ (some ADLP-style links bid with ENQ).
    Enq,
}

/// The ADLP10 link-layer profile (a `[link]` TOML table; every key optional).
///
/// **RECONSTRUCTION** of ABB's ADLP10 after the 3964R family; see the module docs.
///
/// ```toml
/// [link]
/// stx = 0x02
/// etx = 0x03
/// dle = 0x10
/// nak = 0x15
/// enq = 0x05
/// bid = "stx"              # stx | enq
/// block_check = "xor"      # xor | crc16 | none
/// char_timeout_ms = 220    # longest gap between two characters of a block
/// ack_timeout_ms = 2000    # longest wait for DLE/NAK after a bid or a block
/// retries = 5              # further attempts after a failed bid or block
/// priority = "computer"    # who wins when both ends bid at once
/// max_payload = 512        # longest block payload accepted (bytes, before DLE doubling)
/// ```
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Adlp10Profile {
    /// Start of text.
    pub stx: u8,
    /// End of text.
    pub etx: u8,
    /// Data-link escape: the positive acknowledgement, and doubled inside data.
    pub dle: u8,
    /// Negative acknowledgement.
    pub nak: u8,
    /// Enquiry.
    pub enq: u8,
    /// The character a station sends to bid for the line.
    pub bid: BidCharacter,
    /// The block check.
    pub block_check: BlockCheck,
    /// Character timeout inside a block (ms).
    pub char_timeout_ms: u64,
    /// Acknowledgement timeout after a bid or a block (ms).
    pub ack_timeout_ms: u64,
    /// Further attempts after a failed bid or block.
    pub retries: u32,
    /// The role that wins a collision (both ends bidding at once).
    pub priority: Role,
    /// Longest payload accepted (bytes, before DLE doubling).
    pub max_payload: usize,
}

impl Default for Adlp10Profile {
    fn default() -> Self {
        Adlp10Profile {
            stx: 0x02,
            etx: 0x03,
            dle: 0x10,
            nak: 0x15,
            enq: 0x05,
            bid: BidCharacter::Stx,
            block_check: BlockCheck::Xor,
            char_timeout_ms: 220,
            ack_timeout_ms: 2000,
            retries: 5,
            priority: Role::Computer,
            max_payload: 512,
        }
    }
}

impl Adlp10Profile {
    /// Parses a `[link]` table's text and validates it.
    pub fn from_toml(text: &str) -> Result<Self> {
        let p: Adlp10Profile =
            toml::from_str(text).map_err(|e| Error::Config(format!("ADLP10 link profile: {e}")))?;
        p.validate()?;
        Ok(p)
    }

    /// The bid character's value.
    pub fn bid_byte(&self) -> u8 {
        match self.bid {
            BidCharacter::Stx => self.stx,
            BidCharacter::Enq => self.enq,
        }
    }

    /// Checks that the control characters differ and the timeouts are positive.
    pub fn validate(&self) -> Result<()> {
        let chars = [
            ("stx", self.stx),
            ("etx", self.etx),
            ("dle", self.dle),
            ("nak", self.nak),
            ("enq", self.enq),
        ];
        for (i, (na, a)) in chars.iter().enumerate() {
            for (nb, b) in &chars[i + 1..] {
                if a == b {
                    return Err(Error::Config(format!(
                        "link.{na} and link.{nb}: control characters must differ, both are 0x{a:02x}"
                    )));
                }
            }
        }
        if self.char_timeout_ms == 0 || self.ack_timeout_ms == 0 {
            return Err(Error::Config(
                "link.char_timeout_ms and link.ack_timeout_ms: expected positive times (ms)".into(),
            ));
        }
        if self.max_payload == 0 {
            return Err(Error::Config(
                "link.max_payload: expected a positive length (bytes)".into(),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_table_is_the_3964r_default() {
        let p = Adlp10Profile::from_toml("").unwrap();
        assert_eq!(p, Adlp10Profile::default());
        assert_eq!((p.stx, p.dle, p.etx, p.nak), (0x02, 0x10, 0x03, 0x15));
    }

    #[test]
    fn overrides_and_errors() {
        let p = Adlp10Profile::from_toml("block_check = \"crc16\"\nretries = 2\nbid = \"enq\"")
            .unwrap();
        assert_eq!(p.block_check, BlockCheck::Crc16);
        assert_eq!(p.bid_byte(), 0x05);
        let e = Adlp10Profile::from_toml("dle = 0x02")
            .unwrap_err()
            .to_string();
        assert!(e.contains("link.stx and link.dle"), "{e}");
        let e = Adlp10Profile::from_toml("block_chek = \"xor\"")
            .unwrap_err()
            .to_string();
        assert!(e.contains("block_chek"), "{e}");
    }

    #[test]
    fn crc16_arc_check_value() {
        // The catalogue check value of CRC-16/ARC over "123456789" is 0xBB3D.
        assert_eq!(BlockCheck::Crc16.compute(b"123456789"), vec![0x3d, 0xbb]);
        assert_eq!(BlockCheck::Xor.compute(&[0x01, 0x10, 0x03]), vec![0x12]);
    }
}
