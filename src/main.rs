//! The `tracer` binary: parse the command line, run, print the error once.

mod cli;

use std::io::Write;
use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    if let Some(cli::Command::Report(args)) = cli.command {
        return match tracer::report::run(&args.config()) {
            Ok((_, line)) => {
                let _ = writeln!(std::io::stderr(), "{line}");
                ExitCode::SUCCESS
            }
            Err(e) => {
                let _ = writeln!(std::io::stderr(), "{e}");
                ExitCode::from(e.exit_code())
            }
        };
    }
    let config = cli.run.config();
    // Output goes through `write!` rather than `print!`: a closed pipe
    // (`tracer --pixel … | head -1`) must end the output quietly, not panic.
    match tracer::run::run(&config) {
        Ok(summary) => {
            if let Some(trace) = summary.trace {
                let mut out = std::io::stdout().lock();
                let newline = if trace.ends_with('\n') { "" } else { "\n" };
                let _ = write!(out, "{trace}{newline}").and_then(|()| out.flush());
            }
            let _ = writeln!(std::io::stderr(), "{}", summary.line);
            ExitCode::SUCCESS
        }
        Err(e) => {
            let _ = writeln!(std::io::stderr(), "{e}");
            ExitCode::from(e.exit_code())
        }
    }
}
