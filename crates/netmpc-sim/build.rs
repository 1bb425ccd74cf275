//! With the `clarabel-qp` feature, link the system OpenBLAS (Debian `libopenblas-dev`):
//! Clarabel, built with the workspace's `sdp` + `blas-src` + `lapack-src` features,
//! references BLAS/LAPACK symbols. See README "BLAS/LAPACK backend" and
//! `crates/netmpc-design/build.rs`.
fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    if std::env::var_os("CARGO_FEATURE_CLARABEL_QP").is_some() {
        println!("cargo:rustc-link-lib=dylib=openblas");
    }
}
