//! The process's glibc allocator policy: keep freed tensor memory instead of giving it back to the
//! kernel after every training step.
//!
//! glibc serves blocks above its mmap threshold with a fresh `mmap` and unmaps them on `free`, and
//! trims the heap top above its trim threshold. A training step allocates and frees the same
//! activation and gradient buffers (tens of MiB each) every time, so each step faulted every page
//! in again: about a million minor page faults in 6 steps at batch 16, 6×260×346 on flex. With mmap
//! off and trimming out of reach those buffers are reused from the heap: 0.2 million faults and
//! 10.1–10.7 → 12.0–12.3 samples/s (`uavsafe bench train --batch 16`, 2 threads), the same peak
//! resident memory. The same holds for libtorch's allocations under `tch`, which go through glibc
//! too. The trade: memory freed after a peak stays with the process until it exits.
//!
//! `uavsafe-sensors`' AEDAT bench includes this file (`#[path]`) to decode under the same policy.

/// Environment variables through which a user sets glibc's allocator policy themselves.
const USER_SETTINGS: [&str; 5] = [
    "GLIBC_TUNABLES",
    "MALLOC_ARENA_MAX",
    "MALLOC_MMAP_MAX_",
    "MALLOC_MMAP_THRESHOLD_",
    "MALLOC_TRIM_THRESHOLD_",
];

/// Turns off glibc's per-block `mmap` and heap trimming for this process, unless the user set an
/// allocator policy in the environment. All threads share the main arena: a thread's own arena
/// (heaps of at most 64 MiB) maps any larger block regardless of the mmap setting, and the
/// experiment runner trains in threads of its own. Call it first in `main`. Returns whether it set
/// the policy (not where the user set one, nor off glibc).
pub fn keep_freed_memory() -> bool {
    !user_set_policy() && set_policy()
}

/// Whether the environment sets glibc's allocator policy (any of [`USER_SETTINGS`], even empty);
/// then [`keep_freed_memory`] leaves it alone.
pub fn user_set_policy() -> bool {
    USER_SETTINGS.iter().any(|k| std::env::var_os(k).is_some())
}

#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn set_policy() -> bool {
    // SAFETY: mallopt only changes allocator parameters (under glibc's own lock); 1 is success.
    unsafe {
        libc::mallopt(libc::M_ARENA_MAX, 1) == 1
            && libc::mallopt(libc::M_MMAP_MAX, 0) == 1
            && libc::mallopt(libc::M_TRIM_THRESHOLD, i32::MAX) == 1
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn set_policy() -> bool {
    false
}
