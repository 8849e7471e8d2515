//! One example command line per command, shown at the end of its `--help`.

use clap::Command;

/// The example of each command without one of its own, by path below `downlink`. Each works on
/// the files the earlier ones write (`downlink demo --write-traverse t.csv` makes `t.csv`).
const EXAMPLES: [(&str, &str); 12] = [
    ("demo", "downlink demo --write-traverse t.csv"),
    ("select", "downlink select --states 2 --stay 0.9 --accuracy 0.9 --budget 6 t.csv"),
    ("evaluate", "downlink evaluate --states 2 --stay 0.9 --accuracy 0.9 --subset 7,14,20 t.csv"),
    ("posterior", "downlink posterior --states 2 --stay 0.9 --accuracy 0.9 --json t.csv"),
    ("fit", "downlink fit --baum-welch --states 2 --out model.toml t.csv"),
    ("simulate", "downlink simulate --length 100 --budget 10 --seed 1 --out sim"),
    ("sweep", "downlink sweep --trials 50 --out sweep"),
    ("plot", "downlink plot sim/selection.json"),
    ("texture manifest", "downlink texture manifest --images KTH-TIPS --out kth.csv"),
    (
        "texture split",
        "downlink texture split --manifest m.csv --segment-column site --train-out train.csv \
         --test-out test.csv",
    ),
    (
        "texture train",
        "downlink texture train --images DIR --manifest train.csv --segment-column site --out \
         classifier.json",
    ),
    ("texture classify", "downlink texture classify --images DIR --out predictions.csv"),
];

/// `cmd` with each command's example appended to its help (after any text of its own).
pub fn with_examples(cmd: Command) -> Command {
    EXAMPLES.iter().fold(cmd, |cmd, (path, example)| {
        let mut names = path.split(' ');
        let first = names.next().unwrap_or_default();
        let rest: Vec<&str> = names.collect();
        cmd.mut_subcommand(first, |c| add(c, &rest, example))
    })
}

/// Appends `example` to the help of the subcommand at `path` below `cmd`.
fn add(cmd: Command, path: &[&str], example: &str) -> Command {
    match path.split_first() {
        Some((next, rest)) => cmd.mut_subcommand(*next, |c| add(c, rest, example)),
        None => {
            let text = match cmd.get_after_help() {
                Some(h) => format!("{h}\n\nExample:\n  {example}"),
                None => format!("Example:\n  {example}"),
            };
            cmd.after_help(text)
        }
    }
}
