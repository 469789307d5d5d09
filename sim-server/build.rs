//! Checks that the MuJoCo library is where `.cargo/config.toml` says (`MUJOCO_DYNAMIC_LINK_DIR`)
//! and bakes its folder into the binaries' rpath, since `cargo run` does not add outside library
//! folders to the loader path.
use std::path::Path;

fn main() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    let dir = match std::env::var("MUJOCO_DYNAMIC_LINK_DIR") {
        Ok(d) => d,
        Err(_) => panic!(
            "\n\nMUJOCO_DYNAMIC_LINK_DIR is not set (the workspace's .cargo/config.toml sets it to \
             .mujoco/lib).\nInstall MuJoCo 3.17.0 with:\n\n    deploy/install-mujoco.sh\n\n"
        ),
    };
    let lib = Path::new(&dir).join("libmujoco.so");
    println!("cargo::rerun-if-changed={}", lib.display());
    if !lib.exists() {
        panic!(
            "\n\nMuJoCo library not found at {}.\nInstall MuJoCo 3.17.0 (from the PyPI wheel) with:\n\n    \
             deploy/install-mujoco.sh\n\n",
            lib.display()
        );
    }
    println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
}
