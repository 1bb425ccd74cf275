//! Link the system OpenBLAS (Debian `libopenblas-dev`), which provides the BLAS and
//! LAPACK symbols that Clarabel's PSD cones need. See README "BLAS/LAPACK backend".
fn main() {
    println!("cargo:rustc-link-lib=dylib=openblas");
}
