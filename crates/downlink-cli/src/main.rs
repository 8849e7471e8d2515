//! `downlink`: information-optimal selective data return from the command line.
//!
//! Parse (clap), validate into typed library values, run, print. Results go to stdout; every
//! error is one line on stderr and exit code 2.

mod args;
mod commands;
mod examples;
mod figures;
mod output;
mod render;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "downlink",
    version,
    about = "Information-optimal selective data return on a hidden Markov chain",
    long_about = "Chooses which images of an ordered traverse to send home so that the scientists \
                  are left least uncertain about the whole traverse (Thompson, Smith and \
                  Wettergreen, ICRA 2008). Entropies are in bits."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the built-in example: the seed paper's Fig. 3 traverse (30 images, 6 returned)
    Demo(commands::demo::DemoArgs),
    /// Choose the images to return within a budget
    Select(commands::select::SelectArgs),
    /// Score a given subset: its expected residual entropy
    Evaluate(commands::evaluate::EvaluateArgs),
    /// Posterior marginals, Viterbi path and log-likelihood of a traverse
    Posterior(commands::posterior::PosteriorArgs),
    /// Estimate a model (supervised counts or Baum-Welch) and write MODEL.toml
    Fit(commands::fit::FitArgs),
    /// Simulate a traverse, choose its downlink and draw it (the seed paper's Fig. 3 and 4)
    Simulate(commands::simulate::SimulateArgs),
    /// Sweep switch and error probabilities over many simulated traverses (the seed paper's Fig. 5)
    Sweep(commands::sweep::SweepArgs),
    /// Redraw figures from a sweep.csv or a selection.json
    Plot(commands::plot::PlotArgs),
    /// Texture classification of images: train, classify, split, manifest
    Texture(commands::texture::TextureArgs),
    /// From a folder of traverse images to a downlink plan and a report
    Run(commands::run::RunArgs),
    /// Score every method on windows of labelled held-out traverses (the seed paper's protocol)
    EvaluateTraverses(commands::evaluate_traverses::EvaluateTraversesArgs),
    /// Label images from the geologists' unit map and the rover's positions
    LabelFromMap(commands::label_from_map::LabelFromMapArgs),
}

/// Restores the default SIGPIPE action so that `downlink ... | head` ends quietly, as Unix tools
/// do, instead of failing on a closed stdout.
fn reset_sigpipe() {
    #[cfg(unix)]
    // SAFETY: setting a signal disposition to its default at start-up, before any thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// Longest error line printed; longer messages (a huge bad value quoted back) are cut in the
/// middle.
const MAX_ERROR: usize = 1000;

/// Prints `downlink: error: MSG` on one line (capped at [`MAX_ERROR`] characters) and returns
/// exit code 2.
fn fail(msg: &str) -> ExitCode {
    let mut msg = clip_words(&downlink::io::clip_quoted(&msg.replace(['\n', '\r'], " ")));
    if msg.chars().count() > MAX_ERROR {
        let head: String = msg.chars().take(MAX_ERROR / 2).collect();
        let tail: String = msg.chars().skip(msg.chars().count() - MAX_ERROR / 2).collect();
        msg = format!("{head} … {tail}");
    }
    eprintln!("downlink: error: {msg}");
    ExitCode::from(2)
}

/// Longest run of non-blank characters kept whole in an error line (a value clap quotes back
/// in single quotes, say); a longer one keeps its first [`downlink::io::VALUE_MAX`] characters.
const MAX_WORD: usize = 160;

/// `msg` with every blank-separated word longer than [`MAX_WORD`] characters cut.
fn clip_words(msg: &str) -> String {
    let words: Vec<String> = msg
        .split(' ')
        .map(|w| {
            if w.chars().count() > MAX_WORD {
                downlink::io::clip(w).into_owned()
            } else {
                w.to_owned()
            }
        })
        .collect();
    words.join(" ")
}

/// Every option of `cmd` and its subcommands that takes a value accepts a negative number
/// (`--stay -0.1` is the value -0.1, refused by its range check, not an unknown flag `-0`).
fn allow_negative_numbers(cmd: clap::Command) -> clap::Command {
    cmd.mut_args(|a| if a.get_action().takes_values() { a.allow_negative_numbers(true) } else { a })
        .mut_subcommands(allow_negative_numbers)
}

/// The subcommands of the deepest command named on the command line, for the message of a
/// missing subcommand.
fn subcommand_names() -> String {
    let mut cmd = Cli::command();
    for arg in std::env::args().skip(1) {
        match cmd.find_subcommand(&arg) {
            Some(sub) => cmd = sub.clone(),
            None => break,
        }
    }
    let names: Vec<&str> = cmd.get_subcommands().map(|c| c.get_name()).collect();
    names.join(", ")
}

/// A clap error on one line: the message and its hints, without the usage block.
fn argument_error(e: &clap::Error) -> String {
    use clap::error::{ContextKind, ContextValue, ErrorKind};
    match e.kind() {
        ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand | ErrorKind::MissingSubcommand => {
            return format!("a command is needed, one of: {} (see --help)", subcommand_names());
        }
        ErrorKind::MissingRequiredArgument => {
            if let Some(ContextValue::Strings(missing)) = e.get(ContextKind::InvalidArg) {
                let s = if missing.len() == 1 { "" } else { "s" };
                return format!(
                    "missing required argument{s}: {} (see --help)",
                    missing.join(", ")
                );
            }
        }
        _ => {}
    }
    let text = e.render().to_string();
    let parts: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| {
            !l.is_empty() && !l.starts_with("Usage:") && !l.starts_with("For more information")
        })
        .collect();
    let joined = parts.join("; ");
    format!("{} (see --help)", joined.strip_prefix("error: ").unwrap_or(&joined))
}

/// Arms the fault injection of the writers from `DOWNLINK_FAULT=N:MODE` (tests only; see
/// `downlink::io::fault`).
fn arm_fault_injection() {
    if let Some((step, fault)) =
        std::env::var("DOWNLINK_FAULT").ok().as_deref().and_then(downlink::io::fault::parse)
    {
        downlink::io::fault::arm(step, fault);
    }
}

fn main() -> ExitCode {
    reset_sigpipe();
    arm_fault_injection();
    let parsed = allow_negative_numbers(examples::with_examples(Cli::command()))
        .try_get_matches()
        .and_then(|m| Cli::from_arg_matches(&m));
    let cli = match parsed {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => e.exit(), // --help, --version: print and exit 0
        Err(e) => return fail(&argument_error(&e)),
    };
    let result = match cli.command {
        Command::Demo(a) => commands::demo::run(a),
        Command::Select(a) => commands::select::run(a),
        Command::Evaluate(a) => commands::evaluate::run(a),
        Command::Posterior(a) => commands::posterior::run(a),
        Command::Fit(a) => commands::fit::run(a),
        Command::Simulate(a) => commands::simulate::run(a),
        Command::Sweep(a) => commands::sweep::run(a),
        Command::Plot(a) => commands::plot::run(a),
        Command::Texture(a) => commands::texture::run(a),
        Command::Run(a) => commands::run::run(a),
        Command::EvaluateTraverses(a) => commands::evaluate_traverses::run(a),
        Command::LabelFromMap(a) => commands::label_from_map::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // Contexts and causes on one line; a cause already quoted by its parent is skipped.
            let mut msg = String::new();
            for cause in e.chain() {
                let text = cause.to_string();
                if !msg.contains(&text) {
                    if !msg.is_empty() {
                        msg.push_str(": ");
                    }
                    msg.push_str(&text);
                }
            }
            fail(&msg)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Cli;
    use clap::CommandFactory;

    #[test]
    fn command_line_definition_is_consistent() {
        Cli::command().debug_assert();
    }

    /// Every subcommand, at any depth, renders its help with a description of every argument.
    #[test]
    fn every_subcommand_has_help() {
        fn walk(cmd: &mut clap::Command, path: &str, seen: &mut usize) {
            let help = cmd.render_long_help().to_string();
            assert!(help.contains("Usage:"), "{path}: no usage in --help");
            if cmd.get_subcommands().next().is_none() && cmd.get_name() != "help" {
                assert!(help.contains("Example:\n  downlink"), "{path}: no example in --help");
            }
            for arg in cmd.get_arguments() {
                let id = arg.get_id().as_str();
                if id != "help" && id != "version" {
                    assert!(arg.get_help().is_some(), "{path}: argument {id} has no help");
                }
            }
            *seen += 1;
            for sub in cmd.get_subcommands_mut() {
                let name = format!("{path} {}", sub.get_name());
                walk(sub, &name, seen);
            }
        }
        let mut seen = 0;
        walk(&mut super::examples::with_examples(Cli::command()), "downlink", &mut seen);
        assert!(seen >= 17, "only {seen} commands walked");
    }
}
