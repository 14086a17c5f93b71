//! One module per subcommand.

pub mod bench;
pub mod calibrate;
pub mod convert;
pub mod eval;
pub mod experiment;
pub mod inspect;
pub mod preview;
pub mod simulate;
pub mod train;
