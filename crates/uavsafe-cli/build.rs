//! Stores the source revision (git commit, `-dirty` when the tree has changes) in the binary, so
//! that checkpoints record which code trained them; with the `tch` feature, records the libtorch
//! folder as the binary's run-time library path, so it starts without `LD_LIBRARY_PATH`.

use std::process::Command;

fn main() {
    let rev = Command::new("git")
        .args(["describe", "--always", "--dirty", "--abbrev=12"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=UAVSAFE_REVISION={rev}");
    println!("cargo:rerun-if-changed=../../.git/HEAD");
    println!("cargo:rerun-if-changed=../../.git/index");
    if std::env::var_os("CARGO_FEATURE_TCH").is_some()
        && let Some(lib) = libtorch_lib()
    {
        println!("cargo:rustc-link-arg-bins=-Wl,-rpath,{lib}");
    }
    println!("cargo:rerun-if-env-changed=LIBTORCH");
    println!("cargo:rerun-if-env-changed=LIBTORCH_USE_PYTORCH");
}

/// The libtorch library folder, found as torch-sys finds it: `$LIBTORCH/lib`, or with
/// `LIBTORCH_USE_PYTORCH` the `torch/lib` of the PyTorch that `python` on `PATH` imports.
fn libtorch_lib() -> Option<String> {
    if let Ok(root) = std::env::var("LIBTORCH") {
        return Some(format!("{root}/lib"));
    }
    std::env::var_os("LIBTORCH_USE_PYTORCH")?;
    ["python", "python3"].iter().find_map(|py| {
        let out = Command::new(py)
            .args([
                "-c",
                "import os, torch; print(os.path.join(os.path.dirname(torch.__file__), 'lib'))",
            ])
            .output()
            .ok()
            .filter(|o| o.status.success())?;
        String::from_utf8(out.stdout)
            .ok()
            .map(|s| s.trim().to_string())
    })
}
