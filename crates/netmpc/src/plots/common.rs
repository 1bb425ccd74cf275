//! Shared plotting helpers: the bundled font, rendering one figure to PNG and SVG, and
//! reading back `trace.csv`.
use anyhow::{anyhow, Context};
use std::collections::HashMap;
use std::path::Path;
use std::sync::Once;

static FONT: Once = Once::new();

/// Register the bundled DejaVu Sans as "sans-serif" (once per process). plotters is
/// built without system fonts; text would panic without this.
pub fn ensure_font() {
    FONT.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            plotters::style::FontStyle::Normal,
            include_bytes!("../../../../assets/fonts/DejaVuSans.ttf"),
        );
    });
}

/// Map a plotters error into anyhow.
pub fn perr<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow!("plotting failed: {e:?}")
}

/// Render the figure `$draw(root)` into `$dir/$stem.png` and `$dir/$stem.svg`, both of
/// size `($w, $h)`; evaluates to `anyhow::Result<()>`. `$draw` must be a generic function
/// `fn<DB: DrawingBackend>(DrawingArea<DB, Shift>, ...) -> anyhow::Result<()>`.
#[macro_export]
macro_rules! render_both {
    ($dir:expr, $stem:expr, ($w:expr, $h:expr), $draw:ident ( $($arg:expr),* )) => {{
        use plotters::prelude::*;
        $crate::plots::common::ensure_font();
        let png = $dir.join(format!("{}.png", $stem));
        let svg = $dir.join(format!("{}.svg", $stem));
        // Both written atomically (netmpc_design::fsio): the PNG into an exclusive
        // temporary file renamed into place, the SVG rendered into memory.
        (|| -> anyhow::Result<()> {
            {
                let tmp = netmpc_design::fsio::TempPath::reserve(&png)?;
                {
                    let root = BitMapBackend::new(tmp.path(), ($w, $h)).into_drawing_area();
                    root.fill(&WHITE).map_err($crate::plots::common::perr)?;
                    $draw(&root, $($arg),*)?;
                    root.present().map_err($crate::plots::common::perr)?;
                }
                tmp.commit()?;
            }
            {
                let mut text = String::new();
                {
                    let root = SVGBackend::with_string(&mut text, ($w, $h)).into_drawing_area();
                    root.fill(&WHITE).map_err($crate::plots::common::perr)?;
                    $draw(&root, $($arg),*)?;
                    root.present().map_err($crate::plots::common::perr)?;
                }
                netmpc_design::fsio::write_atomic(&svg, text.as_bytes())?;
            }
            Ok(())
        })()
    }};
}

/// A numeric CSV table read back by column name (string columns kept separately).
pub struct Table {
    pub cols: HashMap<String, usize>,
    pub num: Vec<Vec<f64>>,
    pub text: Vec<Vec<String>>,
}

impl Table {
    /// Read a CSV with a header line. Non-numeric fields are NaN in `num` and kept in
    /// `text`.
    pub fn read(path: &Path) -> anyhow::Result<Table> {
        let s = std::fs::read_to_string(path)
            .with_context(|| format!("{}: cannot read", path.display()))?;
        let mut lines = s.lines();
        let header = lines
            .next()
            .with_context(|| format!("{}: empty", path.display()))?;
        let names: Vec<&str> = header.split(',').collect();
        let cols = names
            .iter()
            .enumerate()
            .map(|(i, n)| (n.to_string(), i))
            .collect();
        let mut num = vec![Vec::new(); names.len()];
        let mut text = vec![Vec::new(); names.len()];
        for line in lines.filter(|l| !l.is_empty()) {
            for (i, f) in line.split(',').enumerate().take(names.len()) {
                num[i].push(f.parse().unwrap_or(f64::NAN));
                text[i].push(f.to_string());
            }
        }
        Ok(Table { cols, num, text })
    }
    pub fn col(&self, name: &str) -> anyhow::Result<&[f64]> {
        let i = *self
            .cols
            .get(name)
            .with_context(|| format!("no column {name}"))?;
        Ok(&self.num[i])
    }
    pub fn text_col(&self, name: &str) -> anyhow::Result<&[String]> {
        let i = *self
            .cols
            .get(name)
            .with_context(|| format!("no column {name}"))?;
        Ok(&self.text[i])
    }
    pub fn has(&self, name: &str) -> bool {
        self.cols.contains_key(name)
    }
}

/// `[lo, hi]` of finite values, padded by 5 % (and never empty).
pub fn range(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-9 + 1e-3 * hi.abs().max(lo.abs()));
    (lo - pad, hi + pad)
}

/// Half-open sample intervals `[t_a, t_b)` where `flag` is set, as time pairs.
pub fn intervals(t: &[f64], flag: &[f64], dt: f64) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    let mut start: Option<f64> = None;
    for (k, f) in flag.iter().enumerate() {
        match (*f > 0.5, start) {
            (true, None) => start = Some(t[k]),
            (false, Some(s)) => {
                out.push((s, t[k]));
                start = None;
            }
            _ => {}
        }
    }
    if let (Some(s), Some(last)) = (start, t.last()) {
        out.push((s, last + dt));
    }
    out
}

/// Axis labels of the states and inputs of a design: the robot's named error states and
/// torque deviations, or `x0..`, `u0..` for any other plant.
pub fn axis_labels(design: &netmpc_design::artifact::DesignArtifact) -> (Vec<String>, Vec<String>) {
    let n = design.model.vertices[0].phi.nrows();
    let m = design.model.vertices[0].g.ncols();
    if design.model.robot.is_some() {
        let states = [
            "e_x (m)",
            "e_y (m)",
            "e_v (m/s)",
            "e_theta (rad)",
            "e_omega (rad/s)",
        ];
        let inputs = ["u~ T_L (N m)", "u~ T_R (N m)"];
        (
            states.iter().map(|s| s.to_string()).collect(),
            inputs.iter().map(|s| s.to_string()).collect(),
        )
    } else {
        (
            (0..n).map(|i| format!("x{i}")).collect(),
            (0..m).map(|i| format!("u{i}")).collect(),
        )
    }
}
