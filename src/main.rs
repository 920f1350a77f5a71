//! The `cobot` command line: parsing, terminal output and exit codes. The library
//! (`cobot`) does the work and knows nothing of the terminal.

mod cli;

fn main() -> std::process::ExitCode {
    // Rust ignores SIGPIPE, so a closed pipe (`cobot worlds | head`) would make
    // every print fail with a panic; with the default action the process ends
    // quietly, as other command-line tools do.
    #[cfg(unix)]
    // SAFETY: called first, before any thread starts; SIG_DFL is always a valid
    // disposition.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    cli::main()
}
