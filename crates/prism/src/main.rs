//! `prism`, the command-line face of the Prism ray tracer.
//!
//! `main` parses the command line and dispatches to one module per subcommand; every error
//! ends here, is printed as `error: <message: causes>` on stderr, and exits with status 2.

mod bench_cmd;
mod bench_rays;
mod cli;
mod compare_cmd;
mod explain_cmd;
mod info_cmd;
mod integrator_arg;
mod progress;
mod render_cmd;
mod scene_input;
mod stats;
mod time_arg;
mod view;

use clap::Parser;
use cli::{Cli, Command};
use std::process::ExitCode;

/// Exit status for invalid input and failed runs (clap uses the same for usage errors).
const EXIT_FAILURE: u8 = 2;

fn main() -> ExitCode {
    let result = match Cli::parse().into_command() {
        Command::Render(args) => render_cmd::run(&args),
        Command::Compare(args) => compare_cmd::run(&args),
        Command::Info(args) => info_cmd::run(&args),
        Command::Bench(args) => bench_cmd::run(&args),
        Command::Explain(args) => explain_cmd::run(&args),
        Command::View(args) => view::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", error_message(&e));
            ExitCode::from(EXIT_FAILURE)
        }
    }
}

/// `error`'s message followed by its causes, `: `-separated. A cause whose text the message
/// already shows (errors that print their source themselves) is not repeated.
fn error_message(error: &anyhow::Error) -> String {
    let mut message = String::new();
    for cause in error.chain() {
        let text = cause.to_string();
        if message.contains(&text) {
            continue;
        }
        if !message.is_empty() {
            message.push_str(": ");
        }
        message.push_str(&text);
    }
    message
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn causes_are_joined_once() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "gone");
        let e = anyhow::Error::new(io)
            .context("a.toml: cannot read")
            .context("loading");
        assert_eq!(error_message(&e), "loading: a.toml: cannot read: gone");

        #[derive(Debug)]
        struct SelfPrinting(std::io::Error);
        impl std::fmt::Display for SelfPrinting {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                write!(f, "x.png: cannot write: {}", self.0)
            }
        }
        impl std::error::Error for SelfPrinting {
            fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
                Some(&self.0)
            }
        }
        let e = anyhow::Error::new(SelfPrinting(std::io::Error::other("disk full")));
        assert_eq!(error_message(&e), "x.png: cannot write: disk full");
    }
}
