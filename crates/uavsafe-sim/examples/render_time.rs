//! Milliseconds per whole render at 346×260 of four acquisitions' views (the drone's pose and the
//! person at `N` instants from 0.5 to 2.5 s, seed 1): best and median. Run it on one thread to
//! compare builds side by side.
//!
//! `RAYON_NUM_THREADS=1 cargo run --release -p uavsafe-sim --example render_time -- [N]`

use uavsafe_sim::acquisition::{Setup, SimConfig};
use uavsafe_sim::render::{Image, Renderer};
use uavsafe_sim::table;

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(60)
        .max(1);
    let cfg = SimConfig::default();
    let r = Renderer::new(cfg.intrinsics, cfg.mount);
    let mut img = Image::new(1, 1);
    for name in ["f-aisles-1", "h-wall-1", "f-shelves-benches-1", "f-gate-1"] {
        let spec = table::acquisitions(1)
            .into_iter()
            .find(|a| a.name == name)
            .expect("in the table");
        let setup = Setup::for_spec(&spec, 3.0);
        let mut ms = Vec::with_capacity(n);
        for i in 0..n {
            let t = 0.5 + 2.0 * i as f64 / n as f64;
            let pose = setup.drone.pose(t);
            let body: Vec<_> = setup
                .walker
                .as_ref()
                .map(|w| w.body(t).to_vec())
                .unwrap_or_default();
            let t0 = std::time::Instant::now();
            r.render(&setup.world, &pose, &body, &mut img);
            ms.push(t0.elapsed().as_secs_f64() * 1e3);
        }
        ms.sort_by(f64::total_cmp);
        println!(
            "{name}: best {:.2} ms, median {:.2} ms ({n} renders)",
            ms[0],
            ms[n / 2]
        );
    }
}
