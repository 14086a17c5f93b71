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

/// Environment variables through which a user sets glibc's allocator policy themselves; when any is
/// set, [`keep_freed_memory`] leaves the policy alone.
const USER_SETTINGS: [&str; 4] = [
    "GLIBC_TUNABLES",
    "MALLOC_MMAP_MAX_",
    "MALLOC_MMAP_THRESHOLD_",
    "MALLOC_TRIM_THRESHOLD_",
];

/// Turns off glibc's per-block `mmap` and heap trimming for this process, unless the user set an
/// allocator policy in the environment. Call it first in `main`. Does nothing off glibc.
pub fn keep_freed_memory() {
    if !USER_SETTINGS.iter().any(|k| std::env::var_os(k).is_some()) {
        set_policy();
    }
}

#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn set_policy() -> bool {
    // SAFETY: mallopt only changes allocator parameters (under glibc's own lock); 1 is success.
    unsafe {
        libc::mallopt(libc::M_MMAP_MAX, 0) == 1
            && libc::mallopt(libc::M_TRIM_THRESHOLD, i32::MAX) == 1
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn set_policy() -> bool {
    false
}

#[cfg(all(test, target_os = "linux", target_env = "gnu"))]
mod tests {
    use super::*;

    /// glibc's default serves any block above 32 MiB (its largest mmap threshold) with a mapping
    /// of its own; with the policy set, a 64 MiB block comes from the heap. glibc marks a mapped
    /// chunk with bit 1 (IS_MMAPPED) of the size word just before the block.
    #[test]
    fn a_large_block_comes_from_the_heap_not_a_mapping_of_its_own() {
        assert!(set_policy());
        let block = vec![1u8; 64 << 20];
        // SAFETY: glibc's chunk header precedes every block it returns.
        let size_word = unsafe { *(block.as_ptr() as *const usize).sub(1) };
        assert_eq!(size_word & 2, 0, "the block was mmapped");
        assert!(size_word >= 64 << 20, "not a chunk header: {size_word:#x}");
    }
}
