//! One output value per command, printed either as text or as JSON (`--json`).

use anyhow::{Context, Result};
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};

/// A command's result: serialised for `--json`, rendered as text otherwise.
pub trait Output: Serialize {
    /// The human-readable rendering (tables, the traverse picture).
    fn text(&self) -> String;
}

/// Prints `out` on stdout, as pretty JSON or as text. A failed write (a full disk) is an
/// error, not a panic.
pub fn emit<T: Output>(out: &T, json: bool) -> Result<()> {
    let mut text = if json { serde_json::to_string_pretty(out)? } else { out.text() };
    if !text.ends_with('\n') {
        text.push('\n');
    }
    let mut stdout = std::io::stdout().lock();
    stdout.write_all(text.as_bytes()).and_then(|()| stdout.flush()).context("stdout: cannot write")
}

/// Paths as the strings outputs show.
pub fn shown(paths: &[PathBuf]) -> Vec<String> {
    paths.iter().map(|p| p.display().to_string()).collect()
}

/// `wrote PATH` lines.
pub fn wrote(paths: &[String]) -> String {
    paths.iter().map(|p| format!("wrote {p}\n")).collect()
}

/// Creates the output folder `dir` (and its parents).
pub fn create_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create", dir.display()))
}

/// A progress bar on stderr, hidden when stderr is not a terminal.
pub fn progress_bar(len: u64, what: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len);
    let template =
        format!("{{elapsed_precise}} [{{bar:40}}] {{pos}}/{{len}} {what} ({{eta}} left)");
    if let Ok(style) = indicatif::ProgressStyle::with_template(&template) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}

/// Refuses an output that is one of the command's inputs (the same file by another name
/// included), before anything is read or written.
pub fn refuse_input_as_output(out: &Path, inputs: &[&Path]) -> Result<()> {
    let Ok(target) = out.canonicalize() else { return Ok(()) };
    for input in inputs {
        if input.canonicalize().is_ok_and(|p| p == target) {
            anyhow::bail!(
                "{}: --out is an input of this command; write to another file",
                out.display()
            );
        }
    }
    Ok(())
}

/// Refuses, before any work, an output folder that exists and is not a folder (a file, a FIFO,
/// a device); the writer refuses it too, this only saves the work.
pub fn check_output_folder(dir: &Path) -> Result<()> {
    match std::fs::metadata(dir) {
        Ok(m) if !m.is_dir() => anyhow::bail!(
            "{}: exists and is not a folder; --out names the folder to write into",
            dir.display()
        ),
        _ => Ok(()),
    }
}
