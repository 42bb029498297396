//! The seeded random streams of a run and of a Monte Carlo draw.
//!
//! Every random process draws from its own stream of one xoshiro256++ sequence
//! (`rand_xoshiro`): the seed through SplitMix64 (`seed_from_u64`), then one 2^128-step jump
//! per [`Stream::index`], so that no two streams of one seed overlap. The same seed gives the
//! same numbers on every platform, and making a stream neither allocates nor fails; a draw
//! from it (`rand_distr`'s `StandardNormal`, `StandardUniform`) neither allocates nor panics,
//! so the plant may draw in its per-tick code.

use rand_xoshiro::rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// A random process of a run or of a draw, each with its own stream of the seed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    /// The ocean current's Gauss-Markov processes.
    Current,
    /// The other disturbance's band-limited noise.
    Disturbance,
    /// A Monte Carlo draw's plant-model factors.
    DrawModel,
    /// A Monte Carlo draw's sensor-suite factors.
    DrawSensors,
    /// Channel `i`'s sensor: its noise, bias walk and rate noise.
    Sensor(usize),
}

impl Stream {
    /// How many 2^128-step jumps from the seeded state the stream starts.
    pub fn index(self) -> u64 {
        match self {
            Self::Current => 0,
            Self::Disturbance => 1,
            Self::DrawModel => 2,
            Self::DrawSensors => 3,
            Self::Sensor(i) => 4 + i as u64,
        }
    }
}

/// The generator of `stream` under `seed` (module docs).
pub fn stream(seed: u64, stream: Stream) -> Xoshiro256PlusPlus {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    for _ in 0..stream.index() {
        rng.jump();
    }
    rng
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_xoshiro::rand_core::Rng;

    #[test]
    fn a_stream_is_the_seeded_sequence_jumped_by_its_index() {
        let mut jumped = Xoshiro256PlusPlus::seed_from_u64(42);
        for _ in 0..6 {
            jumped.jump();
        }
        assert_eq!(stream(42, Stream::Sensor(2)), jumped);
        assert_eq!(
            stream(42, Stream::Current),
            Xoshiro256PlusPlus::seed_from_u64(42)
        );
    }

    #[test]
    fn the_streams_of_one_seed_differ_and_repeat() {
        let all = [
            Stream::Current,
            Stream::Disturbance,
            Stream::DrawModel,
            Stream::DrawSensors,
            Stream::Sensor(0),
            Stream::Sensor(8),
        ];
        let first: Vec<u64> = all.iter().map(|&s| stream(7, s).next_u64()).collect();
        for (i, a) in first.iter().enumerate() {
            for b in &first[i + 1..] {
                assert_ne!(a, b);
            }
        }
        let again: Vec<u64> = all.iter().map(|&s| stream(7, s).next_u64()).collect();
        assert_eq!(first, again);
        assert_ne!(stream(7, Stream::Current), stream(8, Stream::Current));
    }
}
