//! With the `cpu-dispatch` feature (the Python package's builds, pyproject.toml) on x86-64
//! Linux, builds the extension a second time for x86-64-v3 (AVX2, FMA, BMI2) and puts it beside
//! the package as `_core_x86_64_v3.abi3.so`; `harpy_rs` loads it instead of the baseline one on
//! a CPU that has those instructions (python/harpy_rs/_cpu.py). The whole library is compiled
//! again, libm and the standard library's inlined code included: dispatching single functions
//! at run time left enough baseline code in the loops to lose the gain (docs/benchmarks.md,
//! "Wheels"). Same source, same profile, same features: bit-identical results.

use std::env;
use std::path::PathBuf;
use std::process::Command;

/// Set in the nested build, so that it does not build itself again.
const NESTED: &str = "HARPY_RS_NESTED_V3_BUILD";

fn main() {
    println!("cargo::rerun-if-changed=build.rs");
    println!("cargo::rerun-if-env-changed={NESTED}");
    let on = |var: &str| env::var_os(var).is_some();
    let target_is = |var: &str, value: &str| env::var(var).is_ok_and(|v| v == value);
    if !on("CARGO_FEATURE_CPU_DISPATCH") || on(NESTED) {
        return;
    }
    let manifest_dir = PathBuf::from(env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let dest = manifest_dir.join("python").join("harpy_rs").join("_core_x86_64_v3.abi3.so");
    if !target_is("CARGO_CFG_TARGET_ARCH", "x86_64")
        || !target_is("CARGO_CFG_TARGET_OS", "linux")
        || env::var("CARGO_CFG_TARGET_FEATURE").is_ok_and(|f| f.split(',').any(|f| f == "avx2"))
    {
        // No second build for this target (or the first already is one): an older second build
        // must not be packed or loaded beside this one.
        let _ = std::fs::remove_file(&dest);
        return;
    }
    // The sources the nested build compiles: a change to any of them rebuilds it.
    for dir in ["rust/src", "Cargo.toml", "Cargo.lock"] {
        println!("cargo::rerun-if-changed={dir}");
    }
    let out_dir = PathBuf::from(env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    let target = env::var("TARGET").expect("cargo sets TARGET");
    // OUT_DIR is <target dir>/[<triple>/]<profile>/build/<package>-<hash>/out: the profile is
    // the folder above "build" (build scripts are told only "debug" or "release").
    let folder = out_dir
        .ancestors()
        .find(|p| p.file_name().is_some_and(|n| n == "build"))
        .and_then(|build| build.parent())
        .and_then(|p| p.file_name())
        .and_then(|n| n.to_str())
        .expect("OUT_DIR lies in <profile>/build")
        .to_owned();
    // The dev profile's folder is "debug"; every other profile's folder is its name.
    let profile = if folder == "debug" { "dev" } else { folder.as_str() };
    let target_dir = manifest_dir.join("target").join("x86-64-v3");
    let mut flags = env::var("CARGO_ENCODED_RUSTFLAGS").unwrap_or_default();
    if !flags.is_empty() {
        flags.push('\x1f');
    }
    flags.push_str("-Ctarget-cpu=x86-64-v3");
    let cargo = env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let status = Command::new(cargo)
        // Only the cdylib, as maturin builds it: with the rlib beside it in one rustc run the
        // profile's fat LTO is not applied (measured: the walk 6 %, a step 12 % slower).
        .args(["rustc", "--lib", "--crate-type", "cdylib", "--features", "python", "--profile", profile])
        .args(["--target", &target])
        .arg("--manifest-path")
        .arg(manifest_dir.join("Cargo.toml"))
        .arg("--target-dir")
        .arg(&target_dir)
        .env(NESTED, "1")
        .env("CARGO_ENCODED_RUSTFLAGS", flags)
        .env_remove("RUSTFLAGS")
        // Its output to stderr: cargo reads a build script's stdout for instructions.
        .stdout(std::process::Stdio::from(std::io::stderr()))
        .status()
        .expect("running cargo for the x86-64-v3 build");
    assert!(status.success(), "the x86-64-v3 build of the extension failed");
    let built = target_dir.join(&target).join(&folder).join("libharpy_rs.so");
    // Through a temporary and a rename: a running interpreter may hold the old file open.
    let tmp = dest.with_extension("so.tmp");
    std::fs::copy(&built, &tmp).expect("copying the x86-64-v3 extension");
    std::fs::rename(&tmp, &dest).expect("placing the x86-64-v3 extension");
}
