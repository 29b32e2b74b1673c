//! Debian splits libapriltag: the image and matrix helpers (`image_u8_*`, `matd_*`) the
//! `apriltag` crate calls live in `libapriltag-utils.so`, which `apriltag.pc` does not
//! name. Link it when it sits beside libapriltag; an upstream build has one library.

use std::path::Path;
use std::process::Command;

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    if std::env::var_os("CARGO_FEATURE_APRILTAG").is_none() {
        return; // no detector in this build, nothing to link
    }
    let libdir = Command::new("pkg-config")
        .args(["--variable=libdir", "apriltag"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string());
    let dirs = libdir.into_iter().chain([
        "/usr/lib/x86_64-linux-gnu".to_string(),
        "/usr/lib".to_string(),
    ]);
    for dir in dirs {
        if Path::new(&dir).join("libapriltag-utils.so").exists() {
            println!("cargo:rustc-link-search=native={dir}");
            println!("cargo:rustc-link-lib=dylib=apriltag-utils");
            return;
        }
    }
}
