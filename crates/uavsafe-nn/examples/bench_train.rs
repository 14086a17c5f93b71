//! Prints `bench_train` as JSON: `cargo run --release -p uavsafe-nn --example bench_train -- [BATCH] [STEPS] [HEIGHT] [WIDTH]`
//! (defaults 16, 3, 260, 346; the paper's cross-fusion model on the flex backend).

use uavsafe_nn::{ModelConfig, TrainConfig, bench_train};

fn main() {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("numeric arguments"))
        .collect();
    let arg = |i: usize, d: usize| args.get(i).copied().unwrap_or(d);
    let model = ModelConfig {
        height: arg(2, 260),
        width: arg(3, 346),
        ..ModelConfig::paper()
    };
    let config = TrainConfig::paper(model);
    match bench_train(&config, arg(0, 16), arg(1, 3)) {
        Ok(r) => println!("{}", serde_json::to_string(&r).expect("serializable")),
        Err(e) => {
            eprintln!("bench_train: {e}");
            std::process::exit(1);
        }
    }
}
