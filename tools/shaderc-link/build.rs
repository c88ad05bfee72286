//! Debian's `libshaderc_combined.a` lacks glslang, so whoever links shaderc
//! statically (obsdet's build script) also needs glslang, SPIRV-Tools and
//! libstdc++. A build script cannot add link flags to itself, so this
//! build-dependency prints them (see shared BUILD-NOTES.md).
use std::path::Path;

const STATIC_LIBS: &[&str] = &[
    "glslang",
    "MachineIndependent",
    "OSDependent",
    "GenericCodeGen",
    "OGLCompiler",
    "SPIRV",
    "SPIRV-Tools-opt",
    "SPIRV-Tools",
    "HLSL",
];

fn main() {
    println!("cargo:rerun-if-env-changed=SHADERC_LIB_DIR");
    let dir = std::env::var("SHADERC_LIB_DIR").unwrap_or_else(|_| multiarch_dir());
    // Only when the Debian libraries are present: with shaderc's
    // build-from-source feature they are not needed.
    if !Path::new(&dir).join("libglslang.a").exists() {
        return;
    }
    println!("cargo:rustc-link-search=native={dir}");
    for lib in STATIC_LIBS {
        if Path::new(&dir).join(format!("lib{lib}.a")).exists() {
            println!("cargo:rustc-link-lib=static={lib}");
        }
    }
    println!("cargo:rustc-link-lib=dylib=stdc++");
}

fn multiarch_dir() -> String {
    let arch = std::env::var("CARGO_CFG_TARGET_ARCH").unwrap_or_else(|_| "x86_64".into());
    format!("/usr/lib/{arch}-linux-gnu")
}
