//! Generates the ROS message types from the vendored definitions in `msg/`.
#![allow(clippy::expect_used)]
use std::path::PathBuf;

fn main() {
    // Read when the script runs, not when it is compiled: a build script
    // compiled for one checkout may be run for another of the same source.
    let manifest = std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR");
    let dir = PathBuf::from(manifest).join("msg");
    println!("cargo:rerun-if-changed={}", dir.display());
    let (tokens, files) =
        roslibrust_codegen::find_and_generate_ros_messages_without_ros_package_path(vec![dir])
            .expect("the vendored ROS messages in msg/ generate");
    for f in files {
        println!("cargo:rerun-if-changed={}", f.display());
    }
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR")).join("msgs.rs");
    std::fs::write(&out, tokens.to_string()).expect("OUT_DIR is writable");
}
