//! Scratch folders in the temp folder named for the process that made them, and the sweep of
//! those whose process is gone.

use std::path::{Path, PathBuf};

use anyhow::Context;

/// A fresh folder `PREFIX<pid>` under `tmp`, after removing the folders of that prefix left by
/// processes that are gone (killed before they could remove their own).
pub(crate) fn fresh(tmp: &Path, prefix: &str) -> anyhow::Result<PathBuf> {
    remove_stale(tmp, prefix);
    let dir = tmp.join(format!("{prefix}{}", std::process::id()));
    std::fs::create_dir_all(&dir).with_context(|| dir.display().to_string())?;
    Ok(dir)
}

/// Removes the folders `PREFIX<pid>` under `tmp` whose process is gone. Where there is no
/// `/proc` to ask, or a live process has the id, the folder stays.
fn remove_stale(tmp: &Path, prefix: &str) {
    let proc = Path::new("/proc");
    if !proc.join("self").exists() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(tmp) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name();
        let pid = name
            .to_str()
            .and_then(|n| n.strip_prefix(prefix))
            .and_then(|p| p.parse::<u32>().ok());
        if let Some(pid) = pid
            && !proc.join(pid.to_string()).exists()
        {
            std::fs::remove_dir_all(e.path()).ok();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dead_processs_folder_goes_and_a_live_ones_stays() {
        let tmp = tempfile::tempdir().unwrap();
        // Process ids are below 2^22 on Linux: this one is no process's.
        let dead = tmp.path().join("uavsafe-t-4294967");
        let live = tmp.path().join(format!("uavsafe-t-{}", std::process::id()));
        let other = tmp.path().join("uavsafe-u-4294967");
        for d in [&dead, &live, &other] {
            std::fs::create_dir_all(d.join("x")).unwrap();
        }
        let fresh = fresh(tmp.path(), "uavsafe-t-").unwrap();
        assert_eq!(fresh, live);
        assert!(!dead.exists() || !Path::new("/proc/self").exists());
        assert!(live.join("x").exists() && other.exists());
    }
}
