fn main() -> std::process::ExitCode {
    robcal::cli::main()
}
