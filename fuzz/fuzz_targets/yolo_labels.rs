//! Fuzz target: the YOLO label import (`parse_yolo` on one file's text, and `import_yolo` on a
//! folder holding it under a fuzzed name, matched to a few frames).
#![no_main]

#[path = "../common/mod.rs"]
mod common;

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use uavsafe_data::label::{import_yolo, parse_yolo};

fuzz_target!(|data: &[u8]| {
    let [name, text] = common::split(data, 2)[..] else {
        return;
    };
    if let Ok(text) = std::str::from_utf8(text) {
        if let Ok(Some(b)) = parse_yolo(Path::new("fuzz.txt"), text, 0) {
            assert!(b.iter().all(|v| (0.0..=1.0).contains(v)), "box {b:?}");
        }
    }
    // A file name of the fuzzed stem (no separators: one file in the folder).
    let stem: String = String::from_utf8_lossy(name)
        .chars()
        .filter(|c| !matches!(c, '/' | '\\' | '\0'))
        .take(100)
        .collect();
    let dir = common::scratch().join("yolo");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch yolo folder");
    if stem.is_empty() || stem == "." || stem == ".." {
        return;
    }
    if std::fs::write(dir.join(format!("{stem}.txt")), text).is_err() {
        return;
    }
    let frames = [(0, 0), (33_333, 1), (66_667, 2), (i64::MAX, u32::MAX)];
    let _ = import_yolo(&dir, &frames, 0);
});
