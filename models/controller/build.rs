//! Links the unwinder statically, so that the controller library needs nothing beyond libc.
//!
//! Rust's std asks the linker for `-lgcc_s` (the shared unwinder). For this cdylib only, a folder
//! is put first on the library path in which `libgcc_s.a` is GCC's static unwinder `libgcc_eh.a`,
//! so the same symbols are linked in and kept private (the cdylib exports only its own symbols).
//! Without a C compiler that knows libgcc_eh.a, the library links libgcc_s as usual.

use std::path::{Path, PathBuf};
use std::process::Command;

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    let compiler = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let Some(unwinder) = Command::new(compiler)
        .arg("-print-file-name=libgcc_eh.a")
        .output()
        .ok()
        .map(|out| PathBuf::from(String::from_utf8_lossy(&out.stdout).trim()))
        .filter(|path| path.is_absolute() && path.is_file())
    else {
        println!("cargo:warning=libgcc_eh.a not found: the controller library will need libgcc_s");
        return;
    };
    let dir = Path::new(&std::env::var("OUT_DIR").expect("cargo sets OUT_DIR")).join("unwinder");
    std::fs::create_dir_all(&dir).expect("create OUT_DIR/unwinder");
    std::fs::copy(&unwinder, dir.join("libgcc_s.a")).expect("copy libgcc_eh.a");
    println!("cargo:rustc-link-arg-cdylib=-L{}", dir.display());
}
