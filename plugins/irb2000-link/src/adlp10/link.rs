//! The ADLP10 link: bidding, block transfer, acknowledgement, retries, collisions.

use std::collections::VecDeque;
use std::io;
use std::time::{Duration, Instant};

use robcal_serial_link::ByteStream;

use super::block::{BlockReader, ReadStep, encode_block};
use super::profile::{Adlp10Profile, Role};

/// Why the link could not deliver or receive a block.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// The port failed (closed, hung up, I/O error).
    #[error("serial port {port}: {source}")]
    Io {
        /// Port name.
        port: String,
        /// The I/O error.
        source: io::Error,
    },
    /// Every attempt to deliver a block failed.
    #[error(
        "no acknowledgement from the other end on {port} after {attempts} attempts (last: {last})"
    )]
    NotAcknowledged {
        /// Port name.
        port: String,
        /// Attempts made.
        attempts: u32,
        /// What went wrong the last time.
        last: String,
    },
    /// The payload is longer than the profile allows.
    #[error("block of {len} bytes exceeds the link's max_payload of {max}")]
    TooLong {
        /// Payload length (bytes).
        len: usize,
        /// The profile's limit (bytes).
        max: usize,
    },
}

/// Counters of what the link did, for diagnostics and tests.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LinkStats {
    /// Blocks delivered (positively acknowledged).
    pub sent: u64,
    /// Blocks received and acknowledged.
    pub received: u64,
    /// Failed attempts that were retried or given up.
    pub failed_attempts: u64,
    /// Received blocks refused with NAK.
    pub naks_sent: u64,
    /// Bids that met the other end's bid.
    pub collisions: u64,
}

/// One end of an ADLP10 link over a [`ByteStream`].
pub struct Adlp10Link<S> {
    stream: S,
    profile: Adlp10Profile,
    role: Role,
    reader: BlockReader,
    inbox: VecDeque<Vec<u8>>,
    stats: LinkStats,
}

impl<S> std::fmt::Debug for Adlp10Link<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Adlp10Link")
            .field("role", &self.role)
            .field("stats", &self.stats)
            .finish()
    }
}

enum Answer {
    Ack,
    Refused(String),
    /// The line was taken by the other end's block (received into the inbox).
    Yielded,
}

impl<S: ByteStream> Adlp10Link<S> {
    /// A link end playing `role` on `stream`.
    pub fn new(stream: S, profile: Adlp10Profile, role: Role) -> Self {
        let reader = BlockReader::new(&profile);
        Adlp10Link {
            stream,
            profile,
            role,
            reader,
            inbox: VecDeque::new(),
            stats: LinkStats::default(),
        }
    }

    /// The link's profile.
    pub fn profile(&self) -> &Adlp10Profile {
        &self.profile
    }

    /// The port's name.
    pub fn port_name(&self) -> &str {
        self.stream.port_name()
    }

    /// What the link has done so far.
    pub fn stats(&self) -> LinkStats {
        self.stats
    }

    /// The underlying stream.
    pub fn stream_mut(&mut self) -> &mut S {
        &mut self.stream
    }

    /// Discards stale input and blocks received but not yet taken.
    pub fn clear(&mut self) -> Result<(), LinkError> {
        self.inbox.clear();
        self.stream.clear_input().map_err(|e| self.io(e))
    }

    fn io(&self, source: io::Error) -> LinkError {
        LinkError::Io {
            port: self.stream.port_name().to_string(),
            source,
        }
    }

    fn ms(v: u64) -> Duration {
        Duration::from_millis(v)
    }

    fn write(&mut self, bytes: &[u8]) -> Result<(), LinkError> {
        self.stream.write_frame(bytes).map_err(|e| self.io(e))
    }

    fn read(&mut self, timeout: Duration) -> Result<Option<u8>, LinkError> {
        self.stream.read_byte(timeout).map_err(|e| self.io(e))
    }

    /// Delivers one block: bid, block, acknowledgement, retried up to `retries` more times.
    pub fn send(&mut self, payload: &[u8]) -> Result<(), LinkError> {
        if payload.len() > self.profile.max_payload {
            return Err(LinkError::TooLong {
                len: payload.len(),
                max: self.profile.max_payload,
            });
        }
        let block = encode_block(&self.profile, payload);
        let attempts = self.profile.retries + 1;
        let mut last = String::new();
        let mut failed = 0;
        // Yielding to the other end is not a failure, but must not go on for ever either.
        let mut yields_left = 4 * attempts;
        while failed < attempts {
            match self.attempt(&block)? {
                Answer::Yielded if yields_left > 0 => yields_left -= 1,
                Answer::Yielded => {
                    failed += 1;
                    last = "the other end kept the line".into();
                }
                Answer::Ack => {
                    self.stats.sent += 1;
                    return Ok(());
                }
                Answer::Refused(why) => {
                    failed += 1;
                    self.stats.failed_attempts += 1;
                    last = why;
                }
            }
        }
        Err(LinkError::NotAcknowledged {
            port: self.port_name().to_string(),
            attempts,
            last,
        })
    }

    fn attempt(&mut self, block: &[u8]) -> Result<Answer, LinkError> {
        let bid = self.profile.bid_byte();
        self.write(&[bid])?;
        let deadline = Instant::now() + Self::ms(self.profile.ack_timeout_ms);
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.read(left)? {
                None => {
                    return Ok(Answer::Refused(
                        "timeout waiting for DLE after the bid".into(),
                    ));
                }
                Some(b) if b == self.profile.dle => break,
                Some(b) if b == bid => {
                    // Both ends bid at once: the end without priority yields and receives.
                    self.stats.collisions += 1;
                    if self.role != self.profile.priority {
                        self.receive_block()?;
                        return Ok(Answer::Yielded);
                    }
                }
                Some(b) if b == self.profile.nak => {
                    return Ok(Answer::Refused("NAK to the bid".into()));
                }
                // Noise while waiting: keep listening until the acknowledgement timeout.
                Some(_) => {}
            }
        }
        self.write(block)?;
        let wait = Self::ms(self.profile.ack_timeout_ms);
        match self.read(wait)? {
            None => Ok(Answer::Refused(
                "timeout waiting for DLE after the block".into(),
            )),
            Some(b) if b == self.profile.dle => Ok(Answer::Ack),
            Some(b) if b == self.profile.nak => Ok(Answer::Refused("NAK to the block".into())),
            Some(b) => Ok(Answer::Refused(format!(
                "0x{b:02x} instead of DLE after the block"
            ))),
        }
    }

    /// Waits up to `timeout` for the other end to deliver a block and returns its payload;
    /// `Ok(None)` when none arrived in time. Bad blocks are refused with NAK and waited on.
    pub fn receive(&mut self, timeout: Duration) -> Result<Option<Vec<u8>>, LinkError> {
        if let Some(p) = self.inbox.pop_front() {
            return Ok(Some(p));
        }
        let bid = self.profile.bid_byte();
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.read(left)? {
                None => return Ok(None),
                Some(b) if b == bid => {
                    self.receive_block()?;
                    if let Some(p) = self.inbox.pop_front() {
                        return Ok(Some(p));
                    }
                }
                // Anything else outside a block is line noise or a stale acknowledgement.
                Some(_) => {}
            }
        }
    }

    /// Answers a bid and reads the block; a good one goes to the inbox.
    fn receive_block(&mut self) -> Result<(), LinkError> {
        let dle = self.profile.dle;
        self.write(&[dle])?;
        self.reader.reset();
        let char_timeout = Self::ms(self.profile.char_timeout_ms);
        loop {
            let Some(b) = self.read(char_timeout)? else {
                return self.refuse();
            };
            match self.reader.push(b) {
                ReadStep::More => {}
                ReadStep::Done(payload) => {
                    self.write(&[dle])?;
                    self.stats.received += 1;
                    self.inbox.push_back(payload);
                    return Ok(());
                }
                ReadStep::Bad(_) => {
                    // Let the rest of the bad block pass before refusing it.
                    while self.read(char_timeout)?.is_some() {}
                    return self.refuse();
                }
            }
        }
    }

    fn refuse(&mut self) -> Result<(), LinkError> {
        self.reader.reset();
        self.stats.naks_sent += 1;
        let nak = self.profile.nak;
        self.write(&[nak])
    }
}
