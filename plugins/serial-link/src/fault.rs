//! Seeded fault injection for the device simulators.
//!
//! Two levels, both configured by one [`FaultSettings`] table (a job file's `[faults]`):
//!
//! - [`FaultyStream`] wraps the stream of one end and spoils what that end *sends*: corrupted
//!   bytes, dropped frames (one [`ByteStream::write_frame`] call is one frame), late answers.
//!   Wrap both ends to disturb both directions.
//! - [`RequestFaults`] is asked by a simulator, per request it received, whether to answer,
//!   stay silent, or hang up.
//!
//! Everything random comes from a ChaCha8 generator seeded by `seed`, so a seed reproduces a
//! run (given the same sequence of writes).

use std::io;
use std::thread;
use std::time::Duration;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robcal_sdk::{Error, Result};
use serde::Deserialize;

use crate::stream::ByteStream;

/// Fault-injection settings.
///
/// ```toml
/// [faults]
/// seed = 7
/// corrupt_probability = 0.01  # per byte sent: one random bit flipped
/// drop_probability = 0.01     # per frame sent: the whole frame is not sent
/// delay_ms = 0                # added before every frame sent
/// silent_after = 10           # requests answered before a silence starts
/// silent_requests = 3         # requests ignored during the silence (0: no silence)
/// disconnect_after = 0        # requests answered before hanging up (0: never)
/// ```
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct FaultSettings {
    /// Seed of the fault generator.
    #[serde(default)]
    pub seed: u64,
    /// Probability that a byte sent has one bit flipped.
    #[serde(default)]
    pub corrupt_probability: f64,
    /// Probability that a frame sent is dropped whole.
    #[serde(default)]
    pub drop_probability: f64,
    /// Delay before every frame sent (ms).
    #[serde(default)]
    pub delay_ms: u64,
    /// Number of requests answered before the silence starts.
    #[serde(default)]
    pub silent_after: u64,
    /// Number of requests ignored during the silence (0 for no silence).
    #[serde(default)]
    pub silent_requests: u64,
    /// Number of requests answered before the simulator disconnects (0: never).
    #[serde(default)]
    pub disconnect_after: u64,
}

impl FaultSettings {
    /// Parses a `[faults]` table's text (the keys above, at top level).
    pub fn from_toml(text: &str) -> Result<Self> {
        let s: FaultSettings =
            toml::from_str(text).map_err(|e| Error::Config(format!("fault settings: {e}")))?;
        s.validate()?;
        Ok(s)
    }

    /// Checks that probabilities lie in [0, 1].
    pub fn validate(&self) -> Result<()> {
        for (name, p) in [
            ("corrupt_probability", self.corrupt_probability),
            ("drop_probability", self.drop_probability),
        ] {
            if !(0.0..=1.0).contains(&p) {
                return Err(Error::Config(format!(
                    "faults.{name}: expected a probability in [0, 1], got {p}"
                )));
            }
        }
        Ok(())
    }

    /// `true` when no fault at all is configured.
    pub fn is_none(&self) -> bool {
        self.corrupt_probability == 0.0
            && self.drop_probability == 0.0
            && self.delay_ms == 0
            && self.silent_requests == 0
            && self.disconnect_after == 0
    }
}

/// What a simulator does with one request it received.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RequestFate {
    /// Answer it normally.
    Answer,
    /// Ignore it: send nothing back.
    Ignore,
    /// Close the connection without answering.
    Disconnect,
}

/// The request-level faults of a simulator: silence and disconnection.
#[derive(Debug, Clone)]
pub struct RequestFaults {
    settings: FaultSettings,
    received: u64,
}

impl RequestFaults {
    /// Request faults from `settings`.
    pub fn new(settings: &FaultSettings) -> Self {
        RequestFaults {
            settings: settings.clone(),
            received: 0,
        }
    }

    /// Decides the fate of the next request received.
    pub fn next_request(&mut self) -> RequestFate {
        let n = self.received;
        self.received += 1;
        let s = &self.settings;
        if s.disconnect_after > 0 && n >= s.disconnect_after {
            return RequestFate::Disconnect;
        }
        if s.silent_requests > 0 && n >= s.silent_after && n < s.silent_after + s.silent_requests {
            return RequestFate::Ignore;
        }
        RequestFate::Answer
    }
}

/// A [`ByteStream`] that corrupts, drops and delays what it sends, as [`FaultSettings`] say.
pub struct FaultyStream<S> {
    inner: Option<S>,
    name: String,
    settings: FaultSettings,
    rng: ChaCha8Rng,
    corrupted: u64,
    dropped: u64,
}

impl<S> std::fmt::Debug for FaultyStream<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FaultyStream")
            .field("name", &self.name)
            .field("settings", &self.settings)
            .finish()
    }
}

impl<S: ByteStream> FaultyStream<S> {
    /// Wraps `inner`; `settings.seed` seeds the fault generator.
    pub fn new(inner: S, settings: &FaultSettings) -> Self {
        let name = inner.port_name().to_string();
        FaultyStream {
            inner: Some(inner),
            name,
            settings: settings.clone(),
            rng: ChaCha8Rng::seed_from_u64(settings.seed),
            corrupted: 0,
            dropped: 0,
        }
    }

    /// Closes the wrapped port: the other end sees a hang-up, and this end only errors.
    pub fn disconnect(&mut self) {
        self.inner = None;
    }

    /// Bytes corrupted and frames dropped so far.
    pub fn injected(&self) -> (u64, u64) {
        (self.corrupted, self.dropped)
    }

    fn inner(&mut self) -> io::Result<&mut S> {
        self.inner.as_mut().ok_or_else(|| {
            io::Error::new(
                io::ErrorKind::NotConnected,
                "disconnected by fault injection",
            )
        })
    }
}

impl<S: ByteStream> ByteStream for FaultyStream<S> {
    fn port_name(&self) -> &str {
        &self.name
    }

    fn write_frame(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.inner()?;
        if self.settings.delay_ms > 0 {
            thread::sleep(Duration::from_millis(self.settings.delay_ms));
        }
        if self.settings.drop_probability > 0.0
            && self.rng.random_bool(self.settings.drop_probability)
        {
            self.dropped += 1;
            return Ok(());
        }
        let mut out = bytes.to_vec();
        if self.settings.corrupt_probability > 0.0 {
            for b in &mut out {
                if self.rng.random_bool(self.settings.corrupt_probability) {
                    *b ^= 1 << self.rng.random_range(0..8u32);
                    self.corrupted += 1;
                }
            }
        }
        self.inner()?.write_frame(&out)
    }

    fn read_byte(&mut self, timeout: Duration) -> io::Result<Option<u8>> {
        self.inner()?.read_byte(timeout)
    }

    fn clear_input(&mut self) -> io::Result<()> {
        self.inner()?.clear_input()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A stream that records what reaches it.
    struct Sink(Vec<Vec<u8>>);
    impl ByteStream for Sink {
        fn port_name(&self) -> &str {
            "sink"
        }
        fn write_frame(&mut self, bytes: &[u8]) -> io::Result<()> {
            self.0.push(bytes.to_vec());
            Ok(())
        }
        fn read_byte(&mut self, _: Duration) -> io::Result<Option<u8>> {
            Ok(None)
        }
        fn clear_input(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    fn run(settings: &FaultSettings) -> Vec<Vec<u8>> {
        let mut s = FaultyStream::new(Sink(Vec::new()), settings);
        for i in 0..2000u32 {
            s.write_frame(&i.to_le_bytes()).unwrap();
        }
        s.inner.take().unwrap().0
    }

    #[test]
    fn a_seed_reproduces_and_rates_are_near_the_settings() {
        let settings = FaultSettings::from_toml(
            "seed = 3\ncorrupt_probability = 0.05\ndrop_probability = 0.1",
        )
        .unwrap();
        let a = run(&settings);
        assert_eq!(a, run(&settings));
        let dropped = 2000 - a.len();
        assert!(
            (120..280).contains(&dropped),
            "dropped {dropped} of 2000 at p = 0.1"
        );
        let other = run(&FaultSettings {
            seed: 4,
            ..settings.clone()
        });
        assert_ne!(a, other);
    }

    #[test]
    fn silence_and_disconnect_follow_the_request_count() {
        let s =
            FaultSettings::from_toml("silent_after = 2\nsilent_requests = 3\ndisconnect_after = 7")
                .unwrap();
        let mut f = RequestFaults::new(&s);
        let fates: Vec<RequestFate> = (0..8).map(|_| f.next_request()).collect();
        use RequestFate::*;
        assert_eq!(
            fates,
            [
                Answer, Answer, Ignore, Ignore, Ignore, Answer, Answer, Disconnect
            ]
        );
    }

    #[test]
    fn bad_probability_and_unknown_key_are_rejected() {
        assert!(
            FaultSettings::from_toml("drop_probability = 1.5")
                .unwrap_err()
                .to_string()
                .contains("drop_probability")
        );
        assert!(
            FaultSettings::from_toml("dropp = 0.1")
                .unwrap_err()
                .to_string()
                .contains("dropp")
        );
    }
}
