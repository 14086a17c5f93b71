//! The one rule for names and relative paths read from a user's files (`recording.toml` `name`,
//! `dataset.toml` `name` and `path`): they become parts of output paths (tensor caches, sample
//! frames, run folders), so they must not reach outside the folder they are joined to.

use std::path::{Component, Path};

/// Why `name` may not be used as one path component, or `None` when it may: not empty, no `/`,
/// `\`, NUL or other control character, not `.` or `..`.
pub fn name_problem(name: &str) -> Option<&'static str> {
    if name.is_empty() {
        return Some("is empty");
    }
    if name.contains(['/', '\\']) {
        return Some("contains a path separator");
    }
    if name.chars().any(char::is_control) {
        return Some("contains a control character");
    }
    if name == "." || name == ".." {
        return Some("is `.` or `..`");
    }
    None
}

/// Why `path` may not be joined to a folder, or `None` when it may: relative, made only of
/// normal components (no `..`, no root, no prefix), each a valid name.
pub fn relative_path_problem(path: &Path) -> Option<&'static str> {
    if path.as_os_str().is_empty() {
        return Some("is empty");
    }
    for c in path.components() {
        match c {
            Component::Normal(s) => {
                if let Some(p) = s.to_str().map_or(Some("is not UTF-8"), name_problem) {
                    return Some(p);
                }
            }
            Component::CurDir => {}
            Component::ParentDir => return Some("contains `..`"),
            Component::RootDir | Component::Prefix(_) => return Some("is absolute"),
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_that_leave_their_folder_are_refused() {
        for ok in ["f-aisles-1", "h wall 2", "rec.v2", "é"] {
            assert_eq!(name_problem(ok), None, "{ok}");
        }
        for bad in ["", "..", ".", "../x", "a/b", "a\\b", "a\0b", "/etc"] {
            assert!(name_problem(bad).is_some(), "{bad:?}");
        }
        assert_eq!(relative_path_problem(Path::new("f-aisles-1")), None);
        assert_eq!(relative_path_problem(Path::new("sub/f-aisles-1")), None);
        for bad in ["../x", "/abs", "a/../../b", ""] {
            assert!(relative_path_problem(Path::new(bad)).is_some(), "{bad:?}");
        }
    }
}
