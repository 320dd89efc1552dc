//! Seeded fault injection for the simulated tracker.

use std::time::Duration;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robcal_sdk::{Error, Result};
use serde::Deserialize;

use crate::wire::HEADER_LEN;

/// Faults to inject (the `[faults]` table of the simulator). Each kind draws from its own
/// generator seeded from `seed`, so one kind's setting does not shift another's draws.
///
/// ```toml
/// [faults]
/// seed = 7
/// beam_break_share = 0.05   # share of poses at which the beam breaks …
/// beam_break_requests = 3   # … for this many reflector requests (measure, search, point)
/// disconnect_at = [40]      # request numbers (from 1) at which the server hangs up unanswered
/// late_share = 0.02         # share of requests answered late …
/// late_ms = 100             # … by this much
/// garbage_share = 0.01      # share of requests answered with a garbage packet instead
/// silent_after = 0          # requests answered before the tracker falls silent (0: never)
/// ```
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct TrackerFaultSettings {
    /// Seed of the fault generators.
    #[serde(default)]
    pub seed: u64,
    /// Share of poses at which the beam breaks.
    #[serde(default)]
    pub beam_break_share: f64,
    /// Reflector requests that fail at such a pose.
    #[serde(default)]
    pub beam_break_requests: u32,
    /// Request numbers (counted from 1 over the server's life) at which it hangs up.
    #[serde(default)]
    pub disconnect_at: Vec<u64>,
    /// Share of requests answered late.
    #[serde(default)]
    pub late_share: f64,
    /// Delay of a late answer (ms).
    #[serde(default)]
    pub late_ms: u64,
    /// Share of requests answered with a garbage packet instead of the answer.
    #[serde(default)]
    pub garbage_share: f64,
    /// Requests answered before the tracker stops answering for good (0: never).
    #[serde(default)]
    pub silent_after: u64,
}

impl TrackerFaultSettings {
    /// Checks that shares lie in [0, 1].
    pub fn validate(&self) -> Result<()> {
        for (key, p) in [
            ("beam_break_share", self.beam_break_share),
            ("late_share", self.late_share),
            ("garbage_share", self.garbage_share),
        ] {
            if !(0.0..=1.0).contains(&p) {
                return Err(Error::Config(format!(
                    "faults.{key}: expected a share in [0, 1], got {p}"
                )));
            }
        }
        if self.disconnect_at.contains(&0) {
            return Err(Error::Config(
                "faults.disconnect_at: expected request numbers from 1".into(),
            ));
        }
        Ok(())
    }
}

/// What the server does with one request.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Fate {
    /// Answer after `delay`.
    Answer {
        /// Extra delay before the answer.
        delay: Duration,
    },
    /// Send these bytes instead of the answer.
    Garbage(Vec<u8>),
    /// Close the connection without answering.
    Disconnect,
    /// Send nothing.
    Ignore,
}

/// The fault state of a running simulator.
#[derive(Debug, Clone)]
pub struct TrackerFaults {
    settings: TrackerFaultSettings,
    pose_rng: ChaCha8Rng,
    late_rng: ChaCha8Rng,
    garbage_rng: ChaCha8Rng,
    requests: u64,
    breaks_left: u32,
}

impl TrackerFaults {
    /// Faults from `settings`.
    pub fn new(settings: &TrackerFaultSettings) -> Self {
        let rng = |k: u64| ChaCha8Rng::seed_from_u64(settings.seed.wrapping_mul(4).wrapping_add(k));
        TrackerFaults {
            settings: settings.clone(),
            pose_rng: rng(1),
            late_rng: rng(2),
            garbage_rng: rng(3),
            requests: 0,
            breaks_left: 0,
        }
    }

    /// Decides the fate of the next request received.
    pub fn next_request(&mut self) -> Fate {
        self.requests += 1;
        let n = self.requests;
        let s = &self.settings;
        if s.silent_after > 0 && n > s.silent_after {
            return Fate::Ignore;
        }
        if s.disconnect_at.contains(&n) {
            return Fate::Disconnect;
        }
        // Draw both every time, so each kind's sequence depends on the request count only.
        let garbage = self.garbage_rng.random_bool(s.garbage_share);
        let late = self.late_rng.random_bool(s.late_share);
        if garbage {
            return Fate::Garbage(self.garbage());
        }
        let delay = if late {
            Duration::from_millis(s.late_ms)
        } else {
            Duration::ZERO
        };
        Fate::Answer { delay }
    }

    /// A packet whose header frames it correctly but whose type is none the protocol has.
    fn garbage(&mut self) -> Vec<u8> {
        let len = self.garbage_rng.random_range(HEADER_LEN + 4..=64);
        let mut bytes: Vec<u8> = (0..len).map(|_| self.garbage_rng.random()).collect();
        bytes[..4].copy_from_slice(&(len as u32).to_le_bytes());
        let bad_type: u32 = self.garbage_rng.random_range(1000..=u32::MAX);
        bytes[4..8].copy_from_slice(&bad_type.to_le_bytes());
        bytes
    }

    /// The reflector moved to a new pose: the beam may break there.
    pub fn new_pose(&mut self) {
        self.breaks_left = if self.pose_rng.random_bool(self.settings.beam_break_share) {
            self.settings.beam_break_requests
        } else {
            0
        };
    }

    /// For a reflector request: `true` when the beam is broken for it (one failure used up).
    pub fn beam_broken(&mut self) -> bool {
        if self.breaks_left > 0 {
            self.breaks_left -= 1;
            true
        } else {
            false
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_faults() {
        let s = TrackerFaultSettings {
            seed: 9,
            garbage_share: 0.3,
            late_share: 0.3,
            late_ms: 5,
            ..Default::default()
        };
        let run = || {
            let mut f = TrackerFaults::new(&s);
            (0..50).map(|_| f.next_request()).collect::<Vec<_>>()
        };
        let a = run();
        assert_eq!(a, run());
        assert!(a.iter().any(|f| matches!(f, Fate::Garbage(_))));
        assert!(
            a.iter()
                .any(|f| matches!(f, Fate::Answer { delay } if !delay.is_zero()))
        );
    }

    #[test]
    fn garbage_is_framed_but_never_decodes() {
        let mut f = TrackerFaults::new(&TrackerFaultSettings {
            garbage_share: 1.0,
            ..Default::default()
        });
        for _ in 0..100 {
            let Fate::Garbage(bytes) = f.next_request() else {
                panic!("expected garbage");
            };
            let size = u32::from_le_bytes(bytes[..4].try_into().unwrap()) as usize;
            assert_eq!(size, bytes.len());
            let e = crate::Reply::decode(&bytes).unwrap_err();
            assert_eq!(e.offset, 4, "{e}");
        }
    }

    #[test]
    fn disconnect_and_silence_come_at_their_request_numbers() {
        let mut f = TrackerFaults::new(&TrackerFaultSettings {
            disconnect_at: vec![2],
            silent_after: 3,
            ..Default::default()
        });
        assert!(matches!(f.next_request(), Fate::Answer { .. }));
        assert_eq!(f.next_request(), Fate::Disconnect);
        assert!(matches!(f.next_request(), Fate::Answer { .. }));
        assert_eq!(f.next_request(), Fate::Ignore);
        assert_eq!(f.next_request(), Fate::Ignore);
    }

    #[test]
    fn beam_breaks_hit_their_share_of_poses() {
        let mut f = TrackerFaults::new(&TrackerFaultSettings {
            seed: 11,
            beam_break_share: 0.05,
            beam_break_requests: 1,
            ..Default::default()
        });
        let hits = (0..4000)
            .filter(|_| {
                f.new_pose();
                f.beam_broken()
            })
            .count();
        assert!((150..250).contains(&hits), "{hits} of 4000");
    }

    #[test]
    fn beam_breaks_last_their_request_count() {
        let mut f = TrackerFaults::new(&TrackerFaultSettings {
            beam_break_share: 1.0,
            beam_break_requests: 3,
            ..Default::default()
        });
        f.new_pose();
        assert_eq!(
            (0..5).map(|_| f.beam_broken()).collect::<Vec<_>>(),
            [true, true, true, false, false]
        );
    }
}
