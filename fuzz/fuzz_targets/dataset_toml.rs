//! Fuzz target: `dataset.toml` (`DatasetManifest::load`): errors, never a panic; names and paths
//! that it accepts stay inside the dataset folder.
#![no_main]

#[path = "../common/mod.rs"]
mod common;

use std::path::Component;

use libfuzzer_sys::fuzz_target;
use uavsafe_data::dataset::{DATASET_FILE, DatasetManifest};

fuzz_target!(|data: &[u8]| {
    let dir = common::scratch().join("dataset");
    std::fs::create_dir_all(&dir).expect("scratch dataset folder");
    std::fs::write(dir.join(DATASET_FILE), data).expect("scratch dataset.toml");
    if let Ok(m) = DatasetManifest::load(&dir) {
        for r in &m.recordings {
            assert!(
                r.path
                    .components()
                    .all(|c| matches!(c, Component::Normal(_) | Component::CurDir)),
                "accepted path {:?} leaves the dataset folder",
                r.path
            );
            assert!(!r.name.contains(['/', '\\', '\0']) && r.name != ".." && !r.name.is_empty());
        }
    }
});
