//! The bad-input corpus of `shared/badinput/`: every glTF, GLB, OBJ and PLY file goes
//! through `prism_scene::load` in its own thread under a time limit. None may panic or
//! hang; every error names the file. Of the glTF-Validator assets, none that the validator
//! calls valid may be rejected; of the invalid ones, the test prints how many Prism rejects,
//! loads with a warning, and accepts silently, and requires that none is accepted silently
//! and that at least 89 are rejected.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/badinput")
}

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            files(&p, out);
        } else if let Some(ext) = p.extension().and_then(|e| e.to_str())
            && ["gltf", "glb", "obj", "ply"].contains(&ext.to_ascii_lowercase().as_str())
        {
            out.push(p);
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
enum Outcome {
    Rejected(String),
    Warned(usize),
    Silent,
    Panicked,
    TimedOut,
}

fn run(path: &Path) -> Outcome {
    let (tx, rx) = mpsc::channel();
    let p = path.to_owned();
    let handle = std::thread::spawn(move || {
        let r = prism_scene::load(&p);
        let _ = tx.send(match r {
            Err(e) => Outcome::Rejected(e.to_string()),
            // The generated-camera and default-light notes are not problems of the file.
            Ok((_, report)) => {
                let n = report
                    .warnings
                    .iter()
                    .filter(|w| {
                        !w.contains("no usable camera")
                            && !w.contains("no lights:")
                            && !w.contains("has no camera or lights")
                    })
                    .count();
                if n > 0 {
                    Outcome::Warned(n)
                } else {
                    Outcome::Silent
                }
            }
        });
    });
    match rx.recv_timeout(Duration::from_secs(20)) {
        Ok(o) => {
            let _ = handle.join();
            o
        }
        Err(mpsc::RecvTimeoutError::Disconnected) => Outcome::Panicked,
        Err(mpsc::RecvTimeoutError::Timeout) => Outcome::TimedOut,
    }
}

#[test]
fn bad_input_never_panics_or_hangs_and_valid_gltf_loads() {
    let root = corpus();
    let mut all = Vec::new();
    files(&root, &mut all);
    all.sort();
    assert!(all.len() > 300, "corpus not found under {}", root.display());
    let index = std::fs::read_to_string(root.join("gltf-validator-index.tsv")).unwrap();
    let mut has_errors: HashMap<PathBuf, (bool, String)> = HashMap::new();
    for line in index.lines().skip(1) {
        let cols: Vec<&str> = line.split('\t').collect();
        if cols.len() >= 3 {
            let codes = cols.get(5).copied().unwrap_or("").to_owned();
            has_errors.insert(root.join(cols[0]), (cols[2] == "yes", codes));
        }
    }
    let mut failures = Vec::new();
    let (mut rejected, mut warned, mut silent) = (0, 0, 0);
    let mut silent_list = Vec::new();
    let mut by_kind: HashMap<&str, usize> = HashMap::new();
    for path in &all {
        let outcome = run(path);
        *by_kind
            .entry(match &outcome {
                Outcome::Rejected(_) => "rejected",
                Outcome::Warned(_) => "warned",
                Outcome::Silent => "silent",
                Outcome::Panicked => "panicked",
                Outcome::TimedOut => "timed out",
            })
            .or_default() += 1;
        match &outcome {
            Outcome::Panicked | Outcome::TimedOut => {
                failures.push(format!("{}: {outcome:?}", path.display()))
            }
            Outcome::Rejected(msg) => {
                let name = path.file_name().unwrap().to_string_lossy();
                if !msg.contains(name.as_ref()) {
                    failures.push(format!(
                        "{}: error does not name the file: {msg}",
                        path.display()
                    ));
                }
            }
            _ => {}
        }
        if let Some((errors, codes)) = has_errors.get(path) {
            match (&outcome, errors) {
                (Outcome::Rejected(msg), false) => {
                    failures.push(format!("valid file rejected: {msg}"))
                }
                (Outcome::Rejected(_), true) => rejected += 1,
                (Outcome::Warned(_), true) => warned += 1,
                (Outcome::Silent, true) => {
                    silent += 1;
                    silent_list.push(format!(
                        "{} [{codes}]",
                        path.strip_prefix(&root).unwrap().display()
                    ));
                }
                _ => {}
            }
        }
    }
    eprintln!("bad-input corpus: {} files, {by_kind:?}", all.len());
    eprintln!(
        "glTF-Validator files with errors: rejected {rejected}, loaded with a warning {warned}, \
         accepted silently {silent}"
    );
    for s in &silent_list {
        eprintln!("  silent: {s}");
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    // The state this corpus is held to: every invalid file is refused or reported (none
    // silently accepted), and the files whose errors change the image are refused.
    assert_eq!(
        silent,
        0,
        "invalid glTF files accepted without a warning:\n{}",
        silent_list.join("\n")
    );
    assert!(
        rejected >= 89,
        "only {rejected} invalid glTF files rejected (was 89)"
    );
    assert!(
        rejected + warned + silent >= 243,
        "only {} invalid glTF files found in the index (243 expected)",
        rejected + warned + silent
    );
}
