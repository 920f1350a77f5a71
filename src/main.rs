fn main() -> std::process::ExitCode {
    cobot::cli::main()
}
