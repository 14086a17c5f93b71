//! `cargo bench -p uavsafe-eval`: PR evaluation rate, and scikit-learn's when UAVSAFE_PYTHON is set.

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
}
