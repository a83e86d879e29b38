//! Freed heap memory handed back to the system between the multigrid
//! set-up's phases. glibc keeps freed blocks below its (self-raising) mmap
//! threshold in its arenas: the per-chunk pieces a parallel product collects
//! stay resident after they are copied into one matrix, and the next phase's
//! large allocations do not reuse them, so they add to the peak.
//! `malloc_trim(0)` releases every free page of every arena.

/// Release the allocator's free pages (glibc on Linux; elsewhere nothing).
pub fn release_free_pages() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: malloc_trim only returns free pages of the allocator's own
    // arenas to the kernel; it touches no live allocation.
    unsafe {
        libc::malloc_trim(0);
    }
}
