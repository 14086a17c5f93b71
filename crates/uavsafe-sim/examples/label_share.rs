//! Present/absent frame counts of every acquisition of the table, from the labels' geometry alone
//! (`acquisition::frame_labels`, no sensor simulated), and how the people in view are framed: the
//! share of boxes cut by the image edge (a person too close, or walking in or out) and the median
//! box height, and the share of small boxes (a far subject).
//!
//! `cargo run --release -p uavsafe-sim --example label_share -- [DURATION_S] [SEED] [NAME...]`

use uavsafe_sim::acquisition::{Setup, SimConfig, frame_labels};
use uavsafe_sim::table;

/// The upper bound of the eval report's "small" box-height bin: the same far subjects.
const SMALL: f32 = uavsafe_eval::HEIGHT_BINS[0].2 as f32;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let duration: f64 = args.first().map_or(Ok(10.0), |s| s.parse())?;
    let seed: u64 = args.get(1).map_or(Ok(1), |s| s.parse())?;
    let only = &args[args.len().min(2)..];
    let cfg = SimConfig::default();
    let (mut present, mut total) = (0usize, 0usize);
    let (mut cut, mut heights, mut small) = (0usize, Vec::new(), 0usize);
    for spec in table::acquisitions(seed) {
        if !only.is_empty() && !only.contains(&spec.name) {
            continue;
        }
        let setup = Setup::for_spec(&spec, duration);
        let labels = frame_labels(&setup, &cfg, duration)?;
        let p = labels.iter().filter(|l| l.present).count();
        let far = labels
            .iter()
            .filter(|l| l.present && l.bbox[3] - l.bbox[1] < SMALL)
            .count();
        let trace: String = labels
            .iter()
            .step_by(3)
            .map(|l| if l.present { '#' } else { '.' })
            .collect();
        println!(
            "{:<22} {:>4}/{:<4} small {far:>4} {trace}",
            spec.name,
            p,
            labels.len()
        );
        present += p;
        small += far;
        total += labels.len();
        for l in labels.iter().filter(|l| l.present) {
            let [x1, y1, x2, y2] = l.bbox;
            // Within half a pixel of the 346 × 260 image's border.
            if x1 <= 0.005 || y1 <= 0.005 || x2 >= 0.995 || y2 >= 0.995 {
                cut += 1;
            }
            heights.push(y2 - y1);
        }
    }
    heights.sort_by(f32::total_cmp);
    println!(
        "small boxes (under {SMALL} of the image high) {small} of {present}: {:.1} %",
        100.0 * small as f64 / present.max(1) as f64
    );
    println!(
        "boxes cut by the image edge {:.1} %, median box height {:.2} of the image",
        100.0 * cut as f64 / present.max(1) as f64,
        heights.get(heights.len() / 2).copied().unwrap_or(0.0)
    );
    println!(
        "present {present} absent {} of {total} frames: absent share {:.1} %",
        total - present,
        100.0 * (total - present) as f64 / total.max(1) as f64
    );
    Ok(())
}
