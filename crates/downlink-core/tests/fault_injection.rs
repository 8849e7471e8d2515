//! Fault injection into the writers: every file-system step of `write_set` and `write_atomic`
//! is made to fail (an I/O error, as a full disk) or to stop dead (a panic that skips every
//! clean-up, as a kill), in turn, and the output folder must then hold one complete set: all old
//! or all new, with the user's own files kept.
//!
//! The fault counter is process-wide, so this file is its own test binary and its tests run
//! one after another under a lock.

use downlink_core::io::fault::{arm, disarm, Fault};
use downlink_core::io::{write_atomic, write_set};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

static LOCK: Mutex<()> = Mutex::new(());

fn fresh_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("downlink-fault-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The regular files of `dir` by name (dot files included).
fn contents(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (e.file_name().into_string().unwrap(), std::fs::read(e.path()).unwrap())
        })
        .collect()
}

/// Names in `dir` starting with a dot.
fn dot_entries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.starts_with('.'))
        .collect()
}

const NAMES: [&str; 4] = ["plan.csv", "plan.json", "report.html", "figure.png"];

fn set(tag: &[u8]) -> Vec<(&'static str, Vec<u8>)> {
    NAMES.iter().map(|n| (*n, [n.as_bytes(), b" of run ", tag].concat())).collect()
}

fn write(dir: &Path, files: &[(&'static str, Vec<u8>)]) -> Result<(), downlink_core::io::IoError> {
    let refs: Vec<(&str, &[u8])> = files.iter().map(|(n, b)| (*n, b.as_slice())).collect();
    write_set(dir, &refs)
}

/// The folder is the old set or the new one, whole, beside the user's file.
fn assert_one_set(out: &Path, old: &[(&str, Vec<u8>)], new: &[(&str, Vec<u8>)], step: u64) {
    let mut got = contents(out);
    assert_eq!(got.remove("notes.txt").as_deref(), Some(b"mine".as_slice()), "step {step}");
    let as_map = |s: &[(&str, Vec<u8>)]| -> BTreeMap<String, Vec<u8>> {
        s.iter().map(|(n, b)| (n.to_string(), b.clone())).collect()
    };
    assert!(got == as_map(old) || got == as_map(new), "step {step}: a mixed set {got:?}");
}

/// Every step of `write_set`, failed with an error: the old set stays whole and nothing is
/// left behind; a kill (panic) at every step: one whole set, and what the killed run left is
/// only its staging folder, which the next run removes once its process is gone.
#[test]
fn every_step_of_a_set_fails_or_dies_cleanly() {
    let _guard = LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let root = fresh_dir("set");
    let out = root.join("out");
    let (old, new) = (set(b"1"), set(b"2"));
    let mut steps_seen = 0;
    for fault in [Fault::Error, Fault::Panic] {
        // Steps: 4 files, 1 hard link (notes.txt), the exchange, the removal of the old set.
        for step in 1..=8u64 {
            let _ = std::fs::remove_dir_all(&root);
            std::fs::create_dir_all(&root).unwrap();
            write(&out, &old).unwrap();
            std::fs::write(out.join("notes.txt"), "mine").unwrap();
            arm(step, fault);
            let result = std::panic::catch_unwind(|| write(&out, &new));
            disarm();
            assert_one_set(&out, &old, &new, step);
            match (fault, &result) {
                (Fault::Error, Ok(Err(e))) => {
                    assert!(e.to_string().contains("injected fault"), "{e}");
                    assert_eq!(contents(&out).get("plan.csv"), Some(&old[0].1), "step {step}");
                    assert_eq!(dot_entries(&root), Vec::<String>::new(), "step {step}");
                    steps_seen += 1;
                }
                (Fault::Panic, Err(_)) => {
                    let left = dot_entries(&root);
                    assert!(left.len() <= 1, "step {step}: {left:?}");
                    for l in &left {
                        assert!(l.starts_with(".out.staging-"), "step {step}: {l}");
                        // As if the killed process were gone: the next run removes its folder.
                        let dead = root.join(".out.staging-4294967295-0");
                        std::fs::rename(root.join(l), dead).unwrap();
                    }
                    write(&out, &new).unwrap();
                    assert_one_set(&out, &new, &new, step);
                    assert_eq!(dot_entries(&root), Vec::<String>::new(), "step {step}");
                    steps_seen += 1;
                }
                // The armed step was past the last one (or the removal of the old set, which
                // never fails the call): the new set is in place.
                (_, Ok(Ok(()))) => {
                    assert_eq!(contents(&out).get("plan.csv"), Some(&new[0].1), "step {step}");
                    assert!(step >= 7, "step {step} did not fire");
                }
                (f, r) => panic!("step {step}, {f:?}: unexpected outcome {r:?}"),
            }
        }
    }
    // Steps 1 to 6 fired for both kinds of fault, and the kill at step 7 too.
    assert!(steps_seen >= 13, "only {steps_seen} faults fired");
    std::fs::remove_dir_all(&root).unwrap();
}

/// `write_atomic`: a failed write or rename leaves the old file and no temporary file; a kill
/// leaves a temporary file that the next write removes once its process is gone.
#[test]
fn every_step_of_an_atomic_write_fails_or_dies_cleanly() {
    let _guard = LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let root = fresh_dir("atomic");
    let path = root.join("model.toml");
    for step in 1..=2u64 {
        write_atomic(&path, b"old").unwrap();
        arm(step, Fault::Error);
        let e = write_atomic(&path, b"new").unwrap_err();
        disarm();
        assert!(e.to_string().starts_with(&path.display().to_string()), "{e}");
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        assert_eq!(dot_entries(&root), Vec::<String>::new(), "step {step}");

        arm(step, Fault::Panic);
        assert!(std::panic::catch_unwind(|| write_atomic(&path, b"new")).is_err());
        disarm();
        assert_eq!(std::fs::read(&path).unwrap(), b"old", "step {step}");
        let left = dot_entries(&root);
        assert_eq!(left.len(), 1, "step {step}: {left:?}");
        assert!(left[0].starts_with(".model.toml.tmp-"), "{left:?}");
        std::fs::rename(root.join(&left[0]), root.join(".model.toml.tmp-4294967295-3")).unwrap();
        write_atomic(&path, b"new").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
        assert_eq!(dot_entries(&root), Vec::<String>::new(), "step {step}");
    }
    std::fs::remove_dir_all(&root).unwrap();
}
