//! The README's Layout block names every crate of the workspace, every module of each library
//! crate and every integration test file of every crate (the binary's included), and names no
//! crate that does not exist, so that it cannot fall behind the tree.

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The text of the README's `## Layout` code block.
fn layout_block() -> String {
    let readme = fs::read_to_string(root().join("README.md")).unwrap();
    let section = readme.split("\n## Layout\n").nth(1).expect("README has a Layout section");
    let block = section.split("```text\n").nth(1).expect("Layout has a text block");
    block.split("```").next().unwrap().to_owned()
}

/// The words of the README's `## Layout` code block.
fn layout_words() -> BTreeSet<String> {
    layout_block()
        .split(|c: char| !(c.is_alphanumeric() || c == '_' || c == '-'))
        .filter(|w| !w.is_empty())
        .map(str::to_owned)
        .collect()
}

/// File stems (or folder names) in `dir` with extension `ext` (folders: any name).
fn entries(dir: &Path, ext: &str, with_dirs: bool) -> Vec<String> {
    let Ok(read) = fs::read_dir(dir) else { return Vec::new() };
    let mut out = Vec::new();
    for e in read.map(Result::unwrap) {
        let p = e.path();
        if p.is_dir() {
            if with_dirs {
                out.push(e.file_name().to_string_lossy().into_owned());
            }
        } else if p.extension().is_some_and(|x| x == ext) {
            out.push(p.file_stem().unwrap().to_string_lossy().into_owned());
        }
    }
    out.sort();
    out
}

#[test]
fn layout_names_every_crate_module_and_test_file() {
    let words = layout_words();
    let mut missing = Vec::new();
    for krate in entries(&root().join("crates"), "", true) {
        if !words.contains(&krate) {
            missing.push(format!("crate {krate}"));
        }
        let dir = root().join("crates").join(&krate);
        // The binary's modules are its subcommands, named as a pattern; its tests are listed.
        if krate != "downlink-cli" {
            for m in entries(&dir.join("src"), "rs", true) {
                if m != "lib" && !words.contains(&m) {
                    missing.push(format!("module {krate}/src/{m}"));
                }
            }
        }
        for t in entries(&dir.join("tests"), "rs", false) {
            if !words.contains(&t) {
                missing.push(format!("test file {krate}/tests/{t}.rs"));
            }
        }
    }
    assert!(missing.is_empty(), "README Layout does not name: {}", missing.join(", "));
}

#[test]
fn layout_names_no_crate_that_does_not_exist() {
    let block = layout_block();
    let named: BTreeSet<&str> = block
        .split_whitespace()
        .filter_map(|w| w.strip_prefix("crates/"))
        .filter_map(|w| w.split('/').next())
        .filter(|w| !w.is_empty())
        .collect();
    assert!(named.len() >= 2, "the Layout block names its crates as crates/NAME/: {named:?}");
    let stale: Vec<&str> =
        named.into_iter().filter(|k| !root().join("crates").join(k).is_dir()).collect();
    assert!(stale.is_empty(), "README Layout names crates that do not exist: {stale:?}");
}

#[test]
fn the_core_crate_has_no_image_fft_or_plotting_dependency() {
    let manifest = fs::read_to_string(root().join("crates/downlink-core/Cargo.toml")).unwrap();
    let deps = manifest.split("[dependencies]").nth(1).unwrap();
    let deps = deps.split("[dev-dependencies]").next().unwrap();
    for banned in ["image", "realfft", "rustfft", "plotters", "dejavu", "downlink-"] {
        let named = deps.lines().any(|l| l.trim_start().starts_with(banned));
        assert!(!named, "downlink-core depends on {banned}");
    }
}
