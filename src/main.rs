//! The `tetcast` command line: a thin client of the library (see `src/cli/`).

mod cli;

fn main() {
    std::process::exit(cli::run());
}
