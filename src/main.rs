//! The `tubemorph` command line: parse arguments, run one command, map errors to exit codes.
mod cli;

use std::alloc::{GlobalAlloc, Layout, System};

/// The system allocator, except that running out of memory ends the
/// process with one line and exit status 1 (temporary files removed)
/// instead of an abort. The limits in `tubemorph::limits` keep inputs
/// within a few GiB; this is the last line behind them, for machines (or
/// `ulimit -v`) with less.
struct ExitOnOom;

unsafe impl GlobalAlloc for ExitOnOom {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if p.is_null() {
            out_of_memory(layout.size());
        }
        p
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc_zeroed(layout) };
        if p.is_null() {
            out_of_memory(layout.size());
        }
        p
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if p.is_null() {
            out_of_memory(new_size);
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOCATOR: ExitOnOom = ExitOnOom;

/// Set by the first thread that runs out of memory.
static OUT_OF_MEMORY: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Say so and exit 1, without allocating (once, whichever thread is first).
fn out_of_memory(size: usize) -> ! {
    if OUT_OF_MEMORY.swap(true, std::sync::atomic::Ordering::SeqCst) {
        // Another thread is already saying so and cleaning up.
        loop {
            #[cfg(unix)]
            unsafe {
                libc::pause();
            }
            #[cfg(not(unix))]
            std::thread::sleep(std::time::Duration::from_secs(1));
        }
    }
    let mut line = [0u8; 256];
    let mut n = 0;
    let mut put = |bytes: &[u8]| {
        for &b in bytes {
            if n < line.len() {
                line[n] = b;
                n += 1;
            }
        }
    };
    put(b"tubemorph: out of memory (allocating ");
    let mut digits = [0u8; 20];
    let (mut k, mut v) = (digits.len(), size);
    loop {
        k -= 1;
        digits[k] = b'0' + (v % 10) as u8;
        v /= 10;
        if v == 0 {
            break;
        }
    }
    put(&digits[k..]);
    put(b" bytes failed); the input needs more memory than is available\n");
    #[cfg(unix)]
    unsafe {
        libc::write(2, line.as_ptr().cast(), n);
    }
    tubemorph::output::cleanup::remove_temporary_files(false);
    #[cfg(unix)]
    unsafe {
        libc::_exit(1)
    }
    #[cfg(not(unix))]
    std::process::exit(1)
}

fn main() -> std::process::ExitCode {
    cli::main()
}
