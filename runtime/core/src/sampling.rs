//! Demo frame selection: bracket sampling seeded with the episode seed.
//!
//! The video is split into T equal brackets and one frame is drawn from each; the first
//! and last frames are always taken (METHOD.md). The generator is SplitMix64, so the
//! Python side could reproduce a choice, and a replay with the same seed picks the same
//! frames.

use heapless::Vec;

/// Most frames a model may take.
pub const MAX_MODEL_FRAMES: usize = 32;

/// SplitMix64: small, fast, and good enough for picking frames.
#[derive(Clone, Copy, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A value in `0..n` (n > 0); the modulo bias is below 2^-40 for any frame count.
    pub fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n
    }
}

/// Indices of `t` frames out of `n`, non-decreasing; `None` when `n` or `t` is zero or
/// `t` exceeds [`MAX_MODEL_FRAMES`]. With `n < t` frames repeat.
pub fn bracket_sample(n: u16, t: u16, seed: u64) -> Option<Vec<u16, MAX_MODEL_FRAMES>> {
    if n == 0 || t == 0 || t as usize > MAX_MODEL_FRAMES {
        return None;
    }
    let (n32, t32) = (n as u32, t as u32);
    let mut rng = SplitMix64::new(seed);
    let mut out = Vec::new();
    for i in 0..t32 {
        let lo = i * n32 / t32;
        let hi = ((i + 1) * n32 / t32).max(lo + 1).min(n32);
        let pick = if i == 0 {
            0
        } else if i == t32 - 1 {
            n32 - 1
        } else {
            lo + rng.below((hi - lo) as u64) as u32
        };
        // t ≤ MAX_MODEL_FRAMES, checked above
        let _ = out.push(pick.min(n32 - 1) as u16);
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_and_last_forced_one_per_bracket() {
        for seed in 0..50 {
            let idx = bracket_sample(100, 10, seed).unwrap();
            assert_eq!(idx.len(), 10);
            assert_eq!(idx[0], 0);
            assert_eq!(idx[9], 99);
            for (i, &f) in idx.iter().enumerate().skip(1).take(8) {
                assert!((i as u16 * 10..(i as u16 + 1) * 10).contains(&f), "{idx:?}");
            }
        }
    }

    #[test]
    fn deterministic_and_seed_dependent() {
        assert_eq!(bracket_sample(73, 10, 7), bracket_sample(73, 10, 7));
        let differs = (0..20).any(|s| bracket_sample(73, 10, s) != bracket_sample(73, 10, 7));
        assert!(differs);
    }

    #[test]
    fn short_videos_and_bad_sizes() {
        let idx = bracket_sample(3, 10, 1).unwrap();
        assert_eq!(idx.len(), 10);
        assert!(idx.iter().all(|&f| f < 3));
        assert!(idx.windows(2).all(|w| w[0] <= w[1]));
        assert_eq!(idx[9], 2);
        assert_eq!(bracket_sample(1, 1, 0).unwrap().as_slice(), &[0]);
        assert!(bracket_sample(0, 10, 0).is_none());
        assert!(bracket_sample(10, 0, 0).is_none());
        assert!(bracket_sample(10, 33, 0).is_none());
    }
}
