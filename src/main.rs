//! The `oramg` command-line tool; the commands live in `cli/`, one module
//! each.

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
