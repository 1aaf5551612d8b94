//! intel_tex_2's prebuilt kernels hold C++ (its ASTC front end), whose
//! runtime the crate does not link itself: link it here.
fn main() {
    let os = std::env::var("CARGO_CFG_TARGET_OS").unwrap_or_default();
    let env = std::env::var("CARGO_CFG_TARGET_ENV").unwrap_or_default();
    match (os.as_str(), env.as_str()) {
        ("macos" | "ios", _) => println!("cargo:rustc-link-lib=dylib=c++"),
        (_, "msvc") => {}
        _ => println!("cargo:rustc-link-lib=dylib=stdc++"),
    }
}
