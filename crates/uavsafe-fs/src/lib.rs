//! uavsafe-fs: the one rule for what the project writes and for names it reads from files.
//!
//! - [`atomic`]: every file and folder is written under a temporary name unique to its writer
//!   (`.NAME.tmp-PID-N[.EXT]` in the same folder), fsynced, renamed to its final name and its
//!   folder fsynced, so a killed or crashed process leaves either the previous content or the new
//!   one, never half a file that looks complete.
//! - [`name`]: names and relative paths read from a user's files may not leave their folder.

pub mod atomic;
pub mod error;
pub mod name;

pub use atomic::{
    AtomicFile, PendingDir, PendingFile, create_dir_all, is_temporary_name, write_atomic,
    write_atomic_with,
};
pub use error::FsError;
