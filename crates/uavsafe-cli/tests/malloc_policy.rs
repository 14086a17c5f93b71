//! The allocator policy of `src/malloc.rs`, checked in a process of its own (`harness = false`):
//! glibc fixes its arena count at the first allocation of a second thread, which libtest makes
//! before any test runs, so only a `main` that sets the policy first sees what `uavsafe` sees.
//!
//! glibc's default serves a block above 32 MiB (its largest mmap threshold) with a mapping of its
//! own, in every thread; with the policy set, a 64 MiB block comes from the heap, in the main thread
//! and in one the process starts later (the experiment runner trains in such threads). glibc counts
//! the bytes it holds in mappings of their own in `mallinfo2().hblkhd`.

#[path = "../src/malloc.rs"]
mod malloc;

/// Bytes in blocks glibc mapped on their own while a 64 MiB block was live.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn mapped_bytes_with_a_64_mib_block() -> usize {
    let block = std::hint::black_box(vec![1u8; 64 << 20]);
    // SAFETY: mallinfo2 only reads glibc's counters.
    let mapped = unsafe { libc::mallinfo2() }.hblkhd;
    drop(block);
    mapped
}

fn main() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        if malloc::user_set_policy() {
            println!("skipped: the environment sets the allocator, so the policy stands aside");
            return;
        }
        assert!(malloc::keep_freed_memory(), "mallopt refused the policy");
        let main = mapped_bytes_with_a_64_mib_block();
        assert!(main < 64 << 20, "main thread: {main} bytes mapped");
        let other = std::thread::spawn(mapped_bytes_with_a_64_mib_block)
            .join()
            .unwrap();
        assert!(other < 64 << 20, "second thread: {other} bytes mapped");
        println!(
            "malloc policy: 64 MiB blocks come from the heap in the main and a second thread: ok"
        );
    }
}
