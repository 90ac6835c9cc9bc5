//! Puts `memory.x` on the linker path, links with cortex-m-rt's `link.x`, and checks that
//! the model to embed was given.

use std::path::PathBuf;
use std::{env, fs};

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    fs::copy("memory.x", out.join("memory.x")).expect("copy memory.x to OUT_DIR");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rustc-link-arg=-Tlink.x");
    // Sections keep their natural alignment instead of page alignment (smaller image).
    println!("cargo:rustc-link-arg=--nmagic");
    println!("cargo:rerun-if-changed=memory.x");
    println!("cargo:rerun-if-env-changed=DSRNET_MODEL");
    match env::var_os("DSRNET_MODEL") {
        // `include_bytes!` resolves relative paths against the source file, not the shell's
        // directory: insist on an absolute one so the error is here, not a confusing one later.
        Some(p) if PathBuf::from(&p).is_absolute() && PathBuf::from(&p).is_file() => {
            println!("cargo:rerun-if-changed={}", PathBuf::from(p).display());
        }
        Some(p) => panic!(
            "DSRNET_MODEL={} must be the absolute path of an existing .dsr file",
            PathBuf::from(p).display()
        ),
        None => panic!(
            "set DSRNET_MODEL to the .dsr file to embed in flash, e.g. \
             DSRNET_MODEL=$PWD/student.dsr cargo build --release"
        ),
    }
}
