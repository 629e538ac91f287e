//! The `tracer` binary: parse the command line, run, print the error once.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let config = cli::Cli::parse().config();
    match tracer::run::run(&config) {
        Ok(summary) => {
            if let Some(trace) = summary.trace {
                print!("{trace}");
                if !trace.ends_with('\n') {
                    println!();
                }
            }
            eprintln!("{}", summary.line);
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("{e}");
            ExitCode::from(e.exit_code())
        }
    }
}
