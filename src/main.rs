fn main() -> std::process::ExitCode {
    bounce::cli::main()
}
