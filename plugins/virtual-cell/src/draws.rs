//! Random draws keyed to what the cell is doing rather than to how many draws came before, so
//! that a run stopped and resumed (a new cell, fresh from its settings) sees the same noise at
//! every point as a run that never stopped.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// One step of SplitMix64: a full-avalanche mix of a 64-bit word.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A generator for the draws of `stream` at model joints `pose` (rad / mm), the `repeat`-th
/// time in a row they are drawn there, for a cell of `seed`.
pub fn at_pose(seed: u64, stream: u64, pose: &[f64], repeat: u64) -> ChaCha8Rng {
    let mut key = mix(seed);
    for q in pose {
        // +0.0 and -0.0 are one pose.
        let q = if *q == 0.0 { 0.0f64 } else { *q };
        key = mix(key ^ q.to_bits());
    }
    key = mix(key ^ repeat);
    let mut rng = ChaCha8Rng::seed_from_u64(key);
    rng.set_stream(stream);
    rng
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn draws_depend_on_seed_pose_and_repeat_only() {
        let draw = |seed, pose: &[f64], repeat| at_pose(seed, 1, pose, repeat).random::<u64>();
        let a = draw(1, &[0.1, 0.2], 0);
        assert_eq!(a, draw(1, &[0.1, 0.2], 0));
        assert_eq!(draw(1, &[0.0, 0.2], 0), draw(1, &[-0.0, 0.2], 0));
        assert_ne!(a, draw(2, &[0.1, 0.2], 0));
        assert_ne!(a, draw(1, &[0.1, 0.2000001], 0));
        assert_ne!(a, draw(1, &[0.1, 0.2], 1));
        // The stream is ChaCha's own: another stream, another sequence.
        assert_ne!(
            at_pose(1, 1, &[0.1], 0).random::<u64>(),
            at_pose(1, 2, &[0.1], 0).random::<u64>()
        );
    }
}
