//! Generates the Rust types of `pursuit_msgs` from `msg/*.msg`, so the ROS 2 interface files are
//! the one source of truth: a field added, removed, renamed or re-typed there changes the Rust
//! struct (and its CDR layout, which is the field order) on the next build.

use std::{env, fs, path::Path};

#[path = "src/idl.rs"]
mod idl;

fn main() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("msg");
    println!("cargo:rerun-if-changed={}", dir.display());
    println!("cargo:rerun-if-changed=src/idl.rs");
    let mut names: Vec<_> = fs::read_dir(&dir)
        .expect("msg/ directory")
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "msg"))
        .collect();
    names.sort();
    let mut out = String::new();
    for path in &names {
        let stem = path.file_stem().unwrap().to_string_lossy().to_string();
        let text = fs::read_to_string(path).expect("read .msg");
        let spec = idl::parse(&stem, &text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        out.push_str(&idl::rust_source(&spec));
    }
    let dest = Path::new(&env::var("OUT_DIR").unwrap()).join("generated.rs");
    fs::write(dest, out).expect("write generated.rs");
}
