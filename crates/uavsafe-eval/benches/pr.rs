//! `cargo bench -p uavsafe-eval`: PR evaluation rate, and scikit-learn's when UAVSAFE_PYTHON is set;
//! the bootstrap of a paper-sized experiment.

fn main() {
    let python = std::env::var_os("UAVSAFE_PYTHON").map(std::path::PathBuf::from);
    for frames in [1_000, 100_000] {
        let repeats = (1_000_000 / frames).max(3);
        match uavsafe_eval::bench::bench_pr(frames, 1, repeats, python.as_deref()) {
            Ok(b) => println!("{b}"),
            Err(e) => {
                eprintln!("bench failed: {e}");
                std::process::exit(1);
            }
        }
    }
    // The paper's protocol: 5 folds testing on 20 s each (3000 frames), 5 models x 7 sensor
    // combinations, 3 seeds, 2000 resamples.
    match uavsafe_eval::bench::bench_bootstrap(3000, 35, 3, 2000) {
        Ok((s, rate)) => println!(
            "bootstrap of 35 arms x 3 seeds x 3000 frames x 2000 resamples: {s:.2} s ({:.0} M frame visits/s)",
            rate / 1e6
        ),
        Err(e) => {
            eprintln!("bench failed: {e}");
            std::process::exit(1);
        }
    }
}
