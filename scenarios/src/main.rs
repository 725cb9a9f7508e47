fn main() -> std::process::ExitCode {
    swarmsim::main_with(std::env::args_os())
}
