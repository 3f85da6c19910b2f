//! Gives the shared library its SONAME, `libpolicy_ffi.so.<ABI version>` (ELF targets only), so
//! that programs linked against one ABI version never load another. The version is read from
//! `POLICY_ABI_VERSION` in `src/lib.rs`, its one home.

fn main() {
    println!("cargo:rerun-if-changed=src/lib.rs");
    let source = std::fs::read_to_string("src/lib.rs").expect("src/lib.rs");
    let version = source
        .lines()
        .find_map(|line| line.strip_prefix("pub const POLICY_ABI_VERSION: u32 = "))
        .and_then(|rest| rest.strip_suffix(';'))
        .expect("src/lib.rs defines `pub const POLICY_ABI_VERSION: u32 = <n>;`");
    let os = std::env::var("CARGO_CFG_TARGET_OS").unwrap_or_default();
    if matches!(
        os.as_str(),
        "linux" | "android" | "freebsd" | "netbsd" | "openbsd"
    ) {
        println!("cargo:rustc-cdylib-link-arg=-Wl,-soname,libpolicy_ffi.so.{version}");
    }
}
