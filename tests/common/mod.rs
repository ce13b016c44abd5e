//! Helpers shared by the end-to-end tests of the `pairdrag` binary.
#![allow(dead_code)] // each test file uses some of them

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output};
use std::time::{Duration, Instant};

/// The `pairdrag` binary under test.
pub fn pairdrag() -> Command {
    Command::new(env!("CARGO_BIN_EXE_pairdrag"))
}

/// Runs `pairdrag ARGS` to its end.
pub fn run(args: &[&str]) -> Output {
    pairdrag().args(args).output().expect("binary runs")
}

/// What a command printed: stdout, then stderr.
pub fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// What a command printed on stderr.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A JSON file, parsed (the path in the panic message if it cannot be read).
pub fn json(path: &Path) -> serde_json::Value {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_slice(&bytes).unwrap()
}

/// analysis.json without what depends on the clock or on the folder it was read from.
pub fn without_timing(mut v: serde_json::Value) -> serde_json::Value {
    let o = v.as_object_mut().unwrap();
    o.remove("wall_seconds");
    o.remove("bond_rows_per_second");
    o.remove("source");
    v
}

/// Copies the folder `from` with everything under it to `to` (created).
pub fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let target = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), target).unwrap();
        }
    }
}

/// Every file under `root` with the given extension, relative path → bytes.
pub fn files(root: &Path, ext: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = vec![];
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == ext) {
                out.push((
                    p.strip_prefix(root).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                ));
            }
        }
    }
    out.sort();
    out
}

/// Sends SIGTERM to `child` once the run in `run_dir` has written its first segments (it is
/// stepping; 200 ms later, so it is mid-run), and waits for it.
/// Runs `pairdrag ARGS` (stdout and stderr captured) and stops it with SIGTERM once it steps
/// ([`sigterm_once_stepping`]).
pub fn run_stopped_once_stepping(args: &[&str], run_dir: &Path) -> Output {
    let child = pairdrag()
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("binary starts");
    sigterm_once_stepping(child, run_dir)
}

pub fn sigterm_once_stepping(child: Child, run_dir: &Path) -> Output {
    let t0 = Instant::now();
    while !run_dir.join("_parts").exists() && t0.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(Duration::from_millis(200));
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    child.wait_with_output().unwrap()
}
