//! One module per subcommand.

pub mod bench;
pub mod bench_all;
pub mod bench_compare;
pub mod bench_infer;
pub mod calibrate;
pub mod convert;
pub mod detect;
pub mod eval;
pub mod experiment;
pub mod export;
pub mod inspect;
pub mod preview;
pub mod scratch;
pub mod simulate;
pub mod train;
