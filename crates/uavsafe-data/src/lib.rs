//! uavsafe-data: see Cargo.toml description. Modules are added as the crate grows.
