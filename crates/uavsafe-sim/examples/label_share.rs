//! Present/absent frame counts of every acquisition of the table, from the labels' geometry alone
//! (`acquisition::frame_labels`, no sensor simulated).
//!
//! `cargo run --release -p uavsafe-sim --example label_share -- [DURATION_S] [SEED] [NAME...]`

use uavsafe_sim::acquisition::{Setup, SimConfig, frame_labels};
use uavsafe_sim::table;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let duration: f64 = args.first().map_or(Ok(10.0), |s| s.parse())?;
    let seed: u64 = args.get(1).map_or(Ok(1), |s| s.parse())?;
    let only = &args[args.len().min(2)..];
    let cfg = SimConfig::default();
    let (mut present, mut total) = (0usize, 0usize);
    for spec in table::acquisitions(seed) {
        if !only.is_empty() && !only.contains(&spec.name) {
            continue;
        }
        let setup = Setup::for_spec(&spec, duration);
        let labels = frame_labels(&setup, &cfg, duration)?;
        let p = labels.iter().filter(|l| l.present).count();
        let trace: String = labels
            .iter()
            .step_by(3)
            .map(|l| if l.present { '#' } else { '.' })
            .collect();
        println!("{:<22} {:>4}/{:<4} {trace}", spec.name, p, labels.len());
        present += p;
        total += labels.len();
    }
    println!(
        "present {present} absent {} of {total} frames: absent share {:.1} %",
        total - present,
        100.0 * (total - present) as f64 / total.max(1) as f64
    );
    Ok(())
}
