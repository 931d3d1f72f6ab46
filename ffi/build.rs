//! Tells the tests which target and host they run on (the cc crate needs
//! both to find the C compiler).
fn main() {
    for var in ["TARGET", "HOST"] {
        let value = std::env::var(var).unwrap_or_default();
        println!("cargo:rustc-env=ORAMG_FFI_{var}={value}");
    }
    println!("cargo:rerun-if-changed=build.rs");
}
