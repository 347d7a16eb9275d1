//! How the process's allocator treats freed memory.
//!
//! A rendered frame's buffers are tens of megabytes (a 1280×720 image is
//! ~45 MB of colour, depth and normals), freed when the frame is written
//! and asked for again by the next. glibc's allocator, left to itself,
//! gives blocks that big back to the system and maps fresh pages for the
//! next frame, so every page faults and is cleared again: on this kind of
//! virtual machine ~5 µs a page, ~20 ms of a 1280×720 render on one
//! thread. `tubemorph render` keeps freed memory when it writes images
//! (`--no-images` sequences, `deform` and the rest keep the default, whose
//! peak memory is lower).

/// Keeps freed memory for reuse instead (glibc on Linux; elsewhere nothing):
/// blocks below 32 MiB come from the allocator's heaps rather than their own
/// mappings, a heap is not trimmed back until 1 GiB of it is free, and it
/// grows 256 MiB at a time (address space; pages become resident only when
/// used). Peak memory grows by a few tens of MB (freed blocks stay with the
/// process for reuse until it exits: +45–90 MB on a 1280×720 sequence of a
/// 100k-vertex tube). Safe to call at any time; meant for start-up.
pub fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes glibc's allocator parameters; the values
    // are within its documented limits (a rejected value leaves the default).
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 1 << 30);
        libc::mallopt(libc::M_TOP_PAD, 256 << 20);
    }
}
