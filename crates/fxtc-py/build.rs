//! Extracts the docstrings of the stub `python/fxtc/_fxtc.pyi`, the single source of the
//! Python documentation of `fxtc._fxtc`, into `$OUT_DIR/doc/<qualname>.txt` (`module`,
//! `_noop`, `Controller`, `Controller.step`, ...). The Rust items take them with
//! `#[doc = stub_doc!("Controller.step")]`, so `fxtc._fxtc.X.__doc__` is the stub's text.
//!
//! The parser handles the subset of Python the stub is written in: `def` and `class`
//! statements at the top level or one level inside a class, each followed by a triple-quoted
//! docstring; the text is cleaned like `inspect.cleandoc`.
//!
//! A malformed stub stops the build with a message: failing loudly is what a build script
//! should do, hence the panicking shortcuts allowed here (and only here).
#![allow(clippy::expect_used, clippy::panic, clippy::cast_possible_truncation)]

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::{env, fs};

/// `inspect.cleandoc`: the first line stripped of leading blanks, the common indentation of
/// the other lines removed, leading and trailing blank lines dropped.
fn cleandoc(raw: &str) -> String {
    let lines: Vec<&str> = raw.split('\n').collect();
    let indent = lines
        .iter()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.len() - l.trim_start().len())
        .min()
        .unwrap_or(0);
    let mut out: Vec<String> = Vec::with_capacity(lines.len());
    for (i, line) in lines.iter().enumerate() {
        if i == 0 {
            out.push(line.trim_start().to_owned());
        } else {
            out.push(line.get(indent..).unwrap_or("").trim_end().to_owned());
        }
    }
    while out.first().is_some_and(|l| l.trim().is_empty()) {
        out.remove(0);
    }
    while out.last().is_some_and(|l| l.trim().is_empty()) {
        out.pop();
    }
    out.join("\n")
}

/// The docstring that starts at `lines[start]` (a line whose text begins with `"""`), and
/// the index of the line after it.
fn docstring(lines: &[&str], start: usize) -> (String, usize) {
    let first = lines.get(start).map_or("", |l| l.trim_start());
    let body = first.strip_prefix("\"\"\"").unwrap_or(first);
    if let Some(end) = body.find("\"\"\"") {
        return (cleandoc(body.get(..end).unwrap_or("")), start + 1);
    }
    let mut raw = String::from(body);
    let mut i = start + 1;
    while let Some(line) = lines.get(i) {
        if let Some(end) = line.find("\"\"\"") {
            raw.push('\n');
            raw.push_str(line.get(..end).unwrap_or(""));
            return (cleandoc(&raw), i + 1);
        }
        raw.push('\n');
        raw.push_str(line);
        i += 1;
    }
    panic!("unterminated docstring at line {}", start + 1);
}

/// Every `(qualname, docstring)` of the stub.
fn parse(text: &str) -> Vec<(String, String)> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    let mut class: Option<String> = None;
    let mut i = 0;
    if lines.first().is_some_and(|l| l.starts_with("\"\"\"")) {
        let (doc, next) = docstring(&lines, 0);
        out.push(("module".to_owned(), doc));
        i = next;
    }
    while let Some(line) = lines.get(i) {
        let indent = line.len() - line.trim_start().len();
        let stripped = line.trim_start();
        let head = stripped
            .strip_prefix("class ")
            .map(|r| (true, r))
            .or_else(|| stripped.strip_prefix("def ").map(|r| (false, r)));
        let Some((is_class, rest)) = head else {
            i += 1;
            continue;
        };
        let name: String = rest
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        if indent == 0 {
            class = is_class.then(|| name.clone());
        }
        let qualname = match (&class, indent) {
            (Some(c), 4) => format!("{c}.{name}"),
            _ => name.clone(),
        };
        // The signature ends at the first line ending with ':' once brackets balance.
        let mut depth = 0_i32;
        let mut j = i;
        while let Some(l) = lines.get(j) {
            depth += l.matches(['(', '[']).count() as i32 - l.matches([')', ']']).count() as i32;
            if depth == 0 && l.trim_end().ends_with(':') {
                break;
            }
            j += 1;
        }
        let doc_line = j + 1;
        if lines
            .get(doc_line)
            .is_some_and(|l| l.trim_start().starts_with("\"\"\""))
        {
            let (doc, next) = docstring(&lines, doc_line);
            out.push((qualname, doc));
            i = next;
        } else {
            i = doc_line;
        }
    }
    out
}

fn main() {
    let manifest = PathBuf::from(env::var("CARGO_MANIFEST_DIR").expect("CARGO_MANIFEST_DIR"));
    let stub = manifest.join("../../python/fxtc/_fxtc.pyi");
    println!("cargo:rerun-if-changed={}", stub.display());
    println!("cargo:rerun-if-changed=build.rs");
    let text = fs::read_to_string(&stub)
        .unwrap_or_else(|e| panic!("cannot read the stub {}: {e}", stub.display()));
    let out_dir = PathBuf::from(env::var("OUT_DIR").expect("OUT_DIR")).join("doc");
    fs::create_dir_all(&out_dir).expect("create OUT_DIR/doc");
    let mut index = String::new();
    for (qualname, doc) in parse(&text) {
        assert!(
            !doc.contains('\\'),
            "{qualname}: the stub docstrings are read verbatim and must not contain backslashes"
        );
        write_if_changed(&out_dir.join(format!("{qualname}.txt")), &doc);
        let _ = writeln!(index, "{qualname}");
    }
    write_if_changed(&out_dir.join("index"), &index);
}

/// Writes `text` unless the file already holds it (keeps incremental builds incremental).
fn write_if_changed(path: &Path, text: &str) {
    if fs::read_to_string(path).is_ok_and(|old| old == text) {
        return;
    }
    fs::write(path, text).unwrap_or_else(|e| panic!("cannot write {}: {e}", path.display()));
}
