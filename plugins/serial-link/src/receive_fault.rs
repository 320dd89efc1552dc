//! Faults on what an end *receives*: the other direction of a line whose far end cannot be
//! wrapped (a client inside a plugin, opened by path).
//!
//! [`ReceiveFaultStream`] corrupts received bytes and drops received frames, with the
//! `corrupt_probability`, `drop_probability` and `seed` of a [`FaultSettings`] (its other keys
//! do not apply here). A received frame is the bytes that arrive between two turns of this
//! end (a write, a read timeout, a cleared input) or after a gap of [`FRAME_GAP`]: the links
//! are half-duplex, so the far end sends one frame and waits for an answer.

use std::io;
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::fault::FaultSettings;
use crate::stream::ByteStream;

/// A silence longer than this between two received bytes starts a new frame.
pub const FRAME_GAP: Duration = Duration::from_millis(10);

/// A [`ByteStream`] that corrupts and drops what it receives, as [`FaultSettings`] say.
pub struct ReceiveFaultStream<S> {
    inner: S,
    settings: FaultSettings,
    rng: ChaCha8Rng,
    /// The next byte received starts a frame.
    fresh: bool,
    /// The frame being received is dropped.
    dropping: bool,
    last_byte: Option<Instant>,
    /// A silence longer than this starts a new frame ([`FRAME_GAP`] unless set).
    frame_gap: Duration,
    corrupted: u64,
    dropped: u64,
}

impl<S> std::fmt::Debug for ReceiveFaultStream<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ReceiveFaultStream")
            .field("settings", &self.settings)
            .finish_non_exhaustive()
    }
}

impl<S: ByteStream> ReceiveFaultStream<S> {
    /// Wraps `inner`; `settings.seed` seeds the fault generator.
    pub fn new(inner: S, settings: &FaultSettings) -> Self {
        ReceiveFaultStream {
            inner,
            settings: settings.clone(),
            // A different stream from a send-side FaultyStream with the same seed.
            rng: ChaCha8Rng::seed_from_u64(settings.seed ^ 0x5245_4356),
            fresh: true,
            dropping: false,
            last_byte: None,
            frame_gap: FRAME_GAP,
            corrupted: 0,
            dropped: 0,
        }
    }

    /// The same stream with another silence that starts a new frame. A reader that sees
    /// every turn (a test feeding frames separated by empty reads) sets it long, so a
    /// scheduling pause inside a frame is not taken for the end of one.
    pub fn with_frame_gap(mut self, gap: Duration) -> Self {
        self.frame_gap = gap;
        self
    }

    /// Bytes corrupted and frames dropped so far.
    pub fn injected(&self) -> (u64, u64) {
        (self.corrupted, self.dropped)
    }

    fn turn(&mut self) {
        self.fresh = true;
        self.dropping = false;
    }
}

impl<S: ByteStream> ByteStream for ReceiveFaultStream<S> {
    fn port_name(&self) -> &str {
        self.inner.port_name()
    }

    fn write_frame(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.turn();
        self.inner.write_frame(bytes)
    }

    fn read_byte(&mut self, timeout: Duration) -> io::Result<Option<u8>> {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let Some(mut b) = self.inner.read_byte(left)? else {
                self.turn();
                return Ok(None);
            };
            let now = Instant::now();
            if self.last_byte.is_some_and(|t| now - t > self.frame_gap) {
                self.turn();
            }
            self.last_byte = Some(now);
            if self.fresh {
                self.fresh = false;
                let p = self.settings.drop_probability;
                self.dropping = p > 0.0 && self.rng.random_bool(p);
                if self.dropping {
                    self.dropped += 1;
                }
            }
            if self.dropping {
                continue;
            }
            let p = self.settings.corrupt_probability;
            if p > 0.0 && self.rng.random_bool(p) {
                b ^= 1 << self.rng.random_range(0..8u32);
                self.corrupted += 1;
            }
            return Ok(Some(b));
        }
    }

    fn clear_input(&mut self) -> io::Result<()> {
        self.turn();
        self.inner.clear_input()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::VecDeque;

    /// Frames queued for reading; an empty read between frames, as a half-duplex line has.
    struct Source(VecDeque<Option<u8>>);
    impl ByteStream for Source {
        fn port_name(&self) -> &str {
            "source"
        }
        fn write_frame(&mut self, _: &[u8]) -> io::Result<()> {
            Ok(())
        }
        fn read_byte(&mut self, _: Duration) -> io::Result<Option<u8>> {
            Ok(self.0.pop_front().flatten())
        }
        fn clear_input(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    /// Reads 1000 frames of 10 bytes through the wrapper; returns the frames that arrived.
    fn run(settings: &FaultSettings) -> Vec<Vec<u8>> {
        let mut q = VecDeque::new();
        for f in 0..1000u32 {
            q.extend((0..10u8).map(|k| Some((f as u8) ^ k)));
            q.push_back(None);
        }
        let mut s =
            ReceiveFaultStream::new(Source(q), settings).with_frame_gap(Duration::from_secs(3600));
        let (mut frames, mut current) = (Vec::new(), Vec::new());
        for _ in 0..11_000 {
            match s.read_byte(Duration::ZERO).unwrap() {
                Some(b) => current.push(b),
                None if !current.is_empty() => frames.push(std::mem::take(&mut current)),
                None => {}
            }
        }
        frames
    }

    #[test]
    fn whole_frames_are_dropped_and_bytes_corrupted_at_the_set_rates() {
        let clean = run(&FaultSettings::default());
        assert_eq!(clean.len(), 1000);
        let settings = FaultSettings {
            seed: 5,
            drop_probability: 0.1,
            corrupt_probability: 0.02,
            ..FaultSettings::default()
        };
        let faulty = run(&settings);
        assert!(
            (50..150).contains(&(1000 - faulty.len())),
            "{}",
            faulty.len()
        );
        // Frames arrive whole (10 bytes) or not at all.
        assert!(faulty.iter().all(|f| f.len() == 10));
        let flipped: usize = faulty
            .iter()
            .map(|f| clean.iter().find(|c| *c == f).map_or(1, |_| 0))
            .sum();
        assert!(
            flipped > 50,
            "only {flipped} corrupted frames at 2 % per byte"
        );
        assert_eq!(faulty, run(&settings), "a seed reproduces the faults");
    }
}
