//! Per-agent random generators. Every agent draws only from its own generator, seeded from
//! (scenario seed, role, id), so an episode is the same whether its agents share a process or
//! each run in their own.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Who owns a generator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Role {
    World,
    Organizer,
    Pursuer,
    Evader,
}

impl Role {
    fn tag(self) -> u64 {
        match self {
            Role::World => 0x57,
            Role::Organizer => 0x4f,
            Role::Pursuer => 0x50,
            Role::Evader => 0x45,
        }
    }
}

/// SplitMix64 finaliser: spreads nearby inputs (seed 1, 2, …) over the whole 64-bit space.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The 64-bit seed of one agent's generator.
pub fn agent_seed(seed: u64, role: Role, id: u32) -> u64 {
    mix(mix(mix(seed) ^ role.tag()) ^ u64::from(id))
}

/// The generator of one agent. ChaCha8 is portable and its stream is fixed by the seed, so
/// runs are reproducible across machines and builds.
pub fn agent_rng(seed: u64, role: Role, id: u32) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(agent_seed(seed, role, id))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn streams_are_distinct_and_reproducible() {
        let a: u64 = agent_rng(1, Role::Pursuer, 0).random();
        let b: u64 = agent_rng(1, Role::Pursuer, 1).random();
        let c: u64 = agent_rng(1, Role::Evader, 0).random();
        let d: u64 = agent_rng(2, Role::Pursuer, 0).random();
        assert_eq!(a, agent_rng(1, Role::Pursuer, 0).random::<u64>());
        assert!(a != b && a != c && a != d && b != c);
    }
}
