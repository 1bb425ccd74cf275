//! Figures (PNG and SVG) drawn with plotters and a bundled font
//! (`assets/fonts/DejaVuSans.ttf`), so no system font library is needed.
pub mod campaign;
pub mod common;
pub mod compare;
pub mod design;
pub mod sim;
