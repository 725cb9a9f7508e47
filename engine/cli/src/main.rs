//! The `swarmsim` binary: runs [`swarmsim::main_with`] on the process's arguments, after tuning the allocator.

fn main() -> std::process::ExitCode {
    keep_freed_memory();
    end_quietly_on_a_closed_pipe();
    swarmsim::main_with(std::env::args_os())
}

/// The recorders build and drop buffers of a few hundred kilobytes on their
/// own threads every step. glibc's malloc hands such memory back to the
/// kernel and faults it in again at the next one: 37,000 page faults in a
/// 2,000-step recording of 1,000 robots, 8,000 with these limits, and the
/// recorded run 6% quicker (docs/benchmarks.md).
#[allow(unsafe_code)]
fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets two of the allocator's tunables, before any
    // other thread exists; it has no memory-safety preconditions.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 128 << 20);
    }
}

/// Rust ignores SIGPIPE, so printing into a closed pipe (`swarmsim list |
/// head -1`) would panic; with the default action the process ends quietly,
/// as other command-line tools do.
#[allow(unsafe_code)]
fn end_quietly_on_a_closed_pipe() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: restores the default action of one signal before any other thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}
