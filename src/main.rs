//! The `cobot` command line: parsing, terminal output and exit codes. The library
//! (`cobot`) does the work and knows nothing of the terminal.

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
