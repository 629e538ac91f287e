//! The `tracer` binary: parse the command line, run, print the error once.

mod cli;

use std::io::Write;
use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    // Before any thread starts (see its docs): SIGINT/SIGTERM remove the temporaries.
    tracer::output::temporaries::install_signal_handlers();
    let cli = match cli::Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // `tracer compare … --json` promises one JSON object whatever goes wrong,
            // a bad flag included; help and version print as ever.
            let args: Vec<String> = std::env::args().collect();
            let usage = !matches!(
                e.kind(),
                clap::error::ErrorKind::DisplayHelp
                    | clap::error::ErrorKind::DisplayVersion
                    | clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            );
            if usage && args.iter().any(|a| a == "compare") && args.iter().any(|a| a == "--json") {
                let message = e.render().to_string();
                let _ = write!(std::io::stderr(), "{message}");
                let first = message.lines().next().unwrap_or("error: bad arguments");
                let _ = writeln!(
                    std::io::stdout(),
                    "{}",
                    tracer::compare::error_json(&tracer::error::Error::Input(first.to_string()))
                );
                return ExitCode::from(2);
            }
            e.exit()
        }
    };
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
    if let Some(cli::Command::Serve(args)) = cli.command {
        let config = tracer::serve::ServeConfig {
            scene: args.scene,
            port: args.port,
        };
        return match tracer::serve::run(&config) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                let _ = writeln!(std::io::stderr(), "{e}");
                ExitCode::from(e.exit_code())
            }
        };
    }
    if let Some(cli::Command::Rt(args)) = cli.command {
        return match tracer::run::rt(
            &args.input,
            &args.output,
            [args.xres, args.yres],
            (args.shading, args.depth),
        ) {
            Ok(notes) => {
                for note in notes {
                    let _ = writeln!(std::io::stderr(), "{note}");
                }
                ExitCode::SUCCESS
            }
            Err(e) => {
                let _ = writeln!(std::io::stderr(), "{e}");
                ExitCode::from(e.exit_code())
            }
        };
    }
    if let Some(cli::Command::Compare(args)) = cli.command {
        let json = args.json;
        return match tracer::compare::run(&args.config()) {
            Ok(outcome) => {
                let mut out = std::io::stdout().lock();
                // A closed pipe (`| head -1`) ends the report as its reader asked, and
                // the verdict stands; any other failure (`> /dev/full`) is exit 1, a
                // file that could not be written.
                match writeln!(out, "{}", outcome.report(json)).and_then(|()| out.flush()) {
                    Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
                        let _ = writeln!(
                            std::io::stderr(),
                            "error: cannot write the comparison to standard output: {e}"
                        );
                        ExitCode::from(1)
                    }
                    _ => ExitCode::from(if outcome.pass { 0 } else { 1 }),
                }
            }
            Err(e) => {
                let _ = writeln!(std::io::stderr(), "{e}");
                if json {
                    let _ = writeln!(std::io::stdout(), "{}", tracer::compare::error_json(&e));
                }
                ExitCode::from(e.exit_code())
            }
        };
    }
    if let Some(cli::Command::Grade(args)) = cli.command {
        return match tracer::compare::class::grade_class(&args.config()) {
            Ok(sheet) => {
                let mut out = std::io::stdout().lock();
                let written = writeln!(out, "{}", sheet.table()).and_then(|()| out.flush());
                let _ = writeln!(std::io::stderr(), "{}", sheet.summary());
                match written {
                    Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
                        let _ = writeln!(
                            std::io::stderr(),
                            "error: cannot write the score sheet to standard output: {e}"
                        );
                        ExitCode::from(1)
                    }
                    _ => ExitCode::from(if sheet.all_pass() { 0 } else { 1 }),
                }
            }
            Err(e) => {
                let _ = writeln!(std::io::stderr(), "{e}");
                ExitCode::from(e.exit_code())
            }
        };
    }
    if let Some(cli::Command::Figures(args)) = cli.command {
        return match tracer::doc_figures::regenerate(&args.out, args.check, cli::doc_run_config) {
            Ok(summary) => {
                let _ = writeln!(std::io::stderr(), "{}", summary.line(&args.out, args.check));
                if args.check && !summary.changed.is_empty() {
                    ExitCode::from(1)
                } else {
                    ExitCode::SUCCESS
                }
            }
            Err(e) => {
                let _ = writeln!(std::io::stderr(), "{e}");
                ExitCode::from(e.exit_code())
            }
        };
    }
    let config = cli.run.config();
    match tracer::run::run(&config) {
        Ok(summary) => {
            let mut status = ExitCode::SUCCESS;
            for warning in &summary.warnings {
                let _ = writeln!(std::io::stderr(), "{warning}");
            }
            // The --pixel traces went to stdout as they were computed; a closed pipe
            // (`tracer --pixel … | head -1`) ended them quietly, as the reader asked, and
            // any other failure (`> /dev/full`) lost them and is an error.
            if let Some(e) = &summary.trace_error {
                let _ = writeln!(
                    std::io::stderr(),
                    "error: cannot write the --pixel trace to standard output: {e}"
                );
                status = ExitCode::from(1);
            }
            let _ = writeln!(std::io::stderr(), "{}", summary.line);
            status
        }
        Err(e) => {
            let _ = writeln!(std::io::stderr(), "{e}");
            ExitCode::from(e.exit_code())
        }
    }
}
