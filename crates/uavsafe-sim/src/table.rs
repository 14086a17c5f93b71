//! The acquisition table of the paper (Table II): 13 hover and 17 fly acquisitions over ten sets,
//! each with its background, difficulty, flight mode and walking subject (1–6), and a seed derived
//! from the dataset seed and the acquisition's name.

use crate::acquisition::AcquisitionSpec;
use crate::drone::FlightMode;
use crate::scene::Background;

/// Background difficulty (paper Table II): the data crate's type (one name for both).
pub use uavsafe_data::Difficulty;

/// The ten sets: (mode, background, difficulty, number of captures).
pub const SETS: [(FlightMode, Background, Difficulty, usize); 10] = [
    (FlightMode::Hover, Background::Wall, Difficulty::Easy, 2),
    (
        FlightMode::Hover,
        Background::Benches,
        Difficulty::Medium,
        2,
    ),
    (
        FlightMode::Hover,
        Background::Shelves,
        Difficulty::Medium,
        2,
    ),
    (
        FlightMode::Hover,
        Background::Aisles,
        Difficulty::Challenging,
        7,
    ),
    (FlightMode::Fly, Background::Wall, Difficulty::Easy, 4),
    (
        FlightMode::Fly,
        Background::ShelvesBenches,
        Difficulty::Medium,
        2,
    ),
    (FlightMode::Fly, Background::Gate, Difficulty::Medium, 2),
    (
        FlightMode::Fly,
        Background::Aisles,
        Difficulty::Challenging,
        4,
    ),
    (
        FlightMode::Fly,
        Background::AislesGate,
        Difficulty::Challenging,
        2,
    ),
    (
        FlightMode::Fly,
        Background::AislesWall,
        Difficulty::Challenging,
        3,
    ),
];

/// FNV-1a of `s`, mixed with `seed` (SplitMix64 finaliser).
fn mix(seed: u64, s: &str) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for b in s.bytes() {
        h = (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3);
    }
    let mut z = h ^ seed.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The 30 acquisitions, named `h-wall-1` … `f-aisles-wall-3`; subjects cycle through 1–6.
pub fn acquisitions(seed: u64) -> Vec<AcquisitionSpec> {
    let mut out = Vec::with_capacity(30);
    for (mode, bg, difficulty, n) in SETS {
        let set = format!(
            "{}-{}",
            if mode == FlightMode::Hover { "h" } else { "f" },
            bg.name()
        );
        for i in 1..=n {
            let name = format!("{set}-{i}");
            let subject = (out.len() % 6) as u8 + 1;
            out.push(AcquisitionSpec {
                seed: mix(seed, &name),
                name,
                set: set.clone(),
                background: bg,
                difficulty,
                mode,
                subject,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_matches_the_paper() {
        let t = acquisitions(7);
        assert_eq!(t.len(), 30);
        assert_eq!(t.iter().filter(|a| a.mode == FlightMode::Hover).count(), 13);
        assert_eq!(t.iter().filter(|a| a.set == "h-aisles").count(), 7);
        assert_eq!(t.iter().filter(|a| a.set == "f-aisles-wall").count(), 3);
        assert!(
            t.iter()
                .any(|a| a.name == "f-aisles-1" && a.difficulty == Difficulty::Challenging)
        );
        // Challenging fly acquisitions: the paper's test folds draw from these 9.
        let folds = t
            .iter()
            .filter(|a| a.mode == FlightMode::Fly && a.difficulty == Difficulty::Challenging)
            .count();
        assert_eq!(folds, 9);
        for s in 1..=6 {
            assert_eq!(t.iter().filter(|a| a.subject == s).count(), 5);
        }
        let mut names: Vec<_> = t.iter().map(|a| a.name.clone()).collect();
        names.dedup();
        assert_eq!(names.len(), 30);
        // Seeds differ between acquisitions and follow the dataset seed.
        assert_ne!(t[0].seed, t[1].seed);
        assert_ne!(acquisitions(8)[0].seed, t[0].seed);
        assert_eq!(acquisitions(7), t);
    }
}
