//! Shared plotting helpers: the bundled font, rendering one figure to SVG text (and PNG),
//! the axis labels, and the decimation that keeps SVGs small without changing the picture.
use anyhow::anyhow;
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

/// Render the figure `$draw(root, ...)` of size `($w, $h)` into SVG text; evaluates to
/// `anyhow::Result<String>`. `$draw` must be a generic function
/// `fn<DB: DrawingBackend>(&DrawingArea<DB, Shift>, ...) -> anyhow::Result<()>`.
#[macro_export]
macro_rules! render_svg {
    (($w:expr, $h:expr), $draw:ident ( $($arg:expr),* )) => {{
        use plotters::prelude::*;
        $crate::plots::common::ensure_font();
        (|| -> anyhow::Result<String> {
            let mut text = String::new();
            {
                let root = SVGBackend::with_string(&mut text, ($w, $h)).into_drawing_area();
                root.fill(&WHITE).map_err($crate::plots::common::perr)?;
                $draw(&root, $($arg),*)?;
                root.present().map_err($crate::plots::common::perr)?;
            }
            Ok(text)
        })()
    }};
}

/// Render the figure `$draw(root, ...)` into `$dir/$stem.png` and `$dir/$stem.svg`, both
/// of size `($w, $h)`, each written atomically (`netmpc_design::fsio`); evaluates to
/// `anyhow::Result<Figure>` (the SVG text is kept for the HTML report).
#[macro_export]
macro_rules! render_both {
    ($dir:expr, $stem:expr, ($w:expr, $h:expr), $draw:ident ( $($arg:expr),* )) => {{
        use plotters::prelude::*;
        $crate::plots::common::ensure_font();
        let png = $dir.join(format!("{}.png", $stem));
        let svg = $dir.join(format!("{}.svg", $stem));
        (|| -> anyhow::Result<$crate::plots::common::Figure> {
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
            let text = $crate::render_svg!(($w, $h), $draw($($arg),*))?;
            netmpc_design::fsio::write_atomic(&svg, text.as_bytes())?;
            Ok($crate::plots::common::Figure {
                stem: $stem.to_string(),
                svg: text,
            })
        })()
    }};
}

/// One figure drawn: its file stem and its SVG text (for the HTML report).
#[derive(Clone, Debug)]
pub struct Figure {
    pub stem: String,
    pub svg: String,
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

/// Half-open time intervals `[t_a, t_b)` of the samples where `flag` is set, with spans
/// closer than `gap` merged and each at least `gap` wide (with `gap` about a pixel: a span
/// narrower than a pixel would not show, and a gap narrower than one adds SVG bytes, not
/// information).
pub fn intervals(t: &[f64], flag: &[bool], dt: f64, gap: f64) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::new();
    let mut start: Option<f64> = None;
    for (k, f) in flag.iter().enumerate() {
        match (*f, start) {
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
    let mut merged: Vec<(f64, f64)> = Vec::with_capacity(out.len());
    for (a, b) in out {
        match merged.last_mut() {
            Some(l) if a - l.1 <= gap => l.1 = b,
            _ => merged.push((a, b.max(a + gap))),
        }
    }
    merged
}

/// Min-max decimation of a time series into at most `4 * bins` points: for each of
/// `bins` equal runs of samples, the first, the smallest, the largest and the last, in
/// time order. At `bins` about the plot width in pixels the drawn line is the same (every
/// vertical extent of every pixel column is kept), however many samples there are.
pub fn decimate(t: &[f64], y: &[f64], bins: usize) -> Vec<(f64, f64)> {
    let n = t.len().min(y.len());
    if n <= 4 * bins.max(1) {
        return drop_flat(t.iter().copied().zip(y.iter().copied()).take(n).collect());
    }
    let per = n.div_ceil(bins.max(1));
    let mut out = Vec::with_capacity(4 * bins);
    for s in (0..n).step_by(per) {
        let e = (s + per).min(n);
        let (mut lo, mut hi) = (s, s);
        for i in s..e {
            if y[i] < y[lo] {
                lo = i;
            }
            if y[i] > y[hi] {
                hi = i;
            }
        }
        let mut idx = [s, lo, hi, e - 1];
        idx.sort_unstable();
        let mut last = usize::MAX;
        for i in idx {
            if i != last {
                out.push((t[i], y[i]));
                last = i;
            }
        }
    }
    drop_flat(out)
}

/// Remove the middle point of every three consecutive points with the same value (a
/// flat run draws the same line from its two ends).
fn drop_flat(p: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(p.len());
    for (i, q) in p.iter().enumerate() {
        let flat =
            i > 0 && i + 1 < p.len() && out.last().is_some_and(|l| l.1 == q.1) && p[i + 1].1 == q.1;
        if !flat {
            out.push(*q);
        }
    }
    out
}

/// Keep the points of a 2-D polyline that move at least `(dx, dy)` (about a pixel) from
/// the last kept one, and the last point.
pub fn thin_2d(p: &[(f64, f64)], dx: f64, dy: f64) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::new();
    for q in p {
        match out.last() {
            Some(l) if (q.0 - l.0).abs() < dx && (q.1 - l.1).abs() < dy => {}
            _ => out.push(*q),
        }
    }
    if let (Some(l), Some(o)) = (p.last(), out.last()) {
        if l != o {
            out.push(*l);
        }
    }
    out
}

/// Split a time series into runs without the jumps of a wrapped angle (a step larger
/// than `jump`), so no line is drawn across a wrap.
pub fn split_series(p: &[(f64, f64)], jump: f64) -> Vec<Vec<(f64, f64)>> {
    split_at_jumps(p, f64::INFINITY, jump)
}

/// Split a polyline where a step jumps by more than `jx` in x or `jy` in y.
pub fn split_at_jumps(p: &[(f64, f64)], jx: f64, jy: f64) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for q in p {
        if let Some(last) = cur.last() {
            if (q.0 - last.0).abs() > jx || (q.1 - last.1).abs() > jy {
                out.push(std::mem::take(&mut cur));
            }
        }
        cur.push(*q);
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// The names, units and kinds of a design's states and inputs: the one place figures and
/// reports take their labels from.
#[derive(Clone, Debug)]
pub struct Labels {
    /// Axis label of each state, e.g. `e_theta (rad)`.
    pub states: Vec<String>,
    /// Axis label of each input.
    pub inputs: Vec<String>,
    /// Whether state `i` is an angle that wraps at +-pi (its jumps are not drawn).
    pub angle: Vec<bool>,
}

/// The labels of a design: the names and units of the model file's `[[state]]` and
/// `[[input]]` tables (`ModelRecord::signals`, docs/model-format.md "Named states and
/// inputs"); for an unnamed robot design its error states and torque deviations; `x0..`,
/// `u0..` for any other plant.
pub fn labels(design: &netmpc_design::artifact::DesignArtifact) -> Labels {
    let n = design.model.vertices[0].phi.nrows();
    let m = design.model.vertices[0].g.ncols();
    let robot = design.model.robot.is_some() && n == 5 && m == 2;
    let mut angle = vec![false; n];
    if robot {
        angle[3] = true;
    }
    let label = |s: &netmpc_design::signals::Signal| {
        if s.unit.is_empty() {
            s.name.clone()
        } else {
            format!("{} ({})", s.name, s.unit)
        }
    };
    if !design.model.signals.is_empty() {
        let sig = design.model.signals();
        return Labels {
            states: sig.states.iter().map(label).collect(),
            inputs: sig.inputs.iter().map(label).collect(),
            angle,
        };
    }
    if robot {
        let states = [
            "e_x (m)",
            "e_y (m)",
            "e_v (m/s)",
            "e_theta (rad)",
            "e_omega (rad/s)",
        ];
        let inputs = ["u~ T_L (N m)", "u~ T_R (N m)"];
        Labels {
            states: states.iter().map(|s| s.to_string()).collect(),
            inputs: inputs.iter().map(|s| s.to_string()).collect(),
            angle,
        }
    } else {
        Labels {
            states: (0..n).map(|i| format!("x{i}")).collect(),
            inputs: (0..m).map(|i| format!("u{i}")).collect(),
            angle,
        }
    }
}

/// Axis labels of the states and inputs of a design ([`labels`]).
pub fn axis_labels(design: &netmpc_design::artifact::DesignArtifact) -> (Vec<String>, Vec<String>) {
    let l = labels(design);
    (l.states, l.inputs)
}

/// The palette of every figure.
pub mod colours {
    use plotters::style::RGBColor;
    pub const C_BLUE: RGBColor = RGBColor(31, 119, 180);
    pub const C_ORANGE: RGBColor = RGBColor(255, 127, 14);
    pub const C_GREEN: RGBColor = RGBColor(44, 160, 44);
    pub const C_RED: RGBColor = RGBColor(214, 39, 40);
    pub const C_GREY: RGBColor = RGBColor(127, 127, 127);
    pub const C_PURPLE: RGBColor = RGBColor(148, 103, 189);
    pub const C_LIGHT_BLUE: RGBColor = RGBColor(174, 199, 232);
    /// Data-loss shading.
    pub const C_SHADE: RGBColor = RGBColor(255, 220, 220);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_every_extreme_and_the_ends() {
        let t: Vec<f64> = (0..100_000).map(|k| k as f64).collect();
        // Chattering between +-1 with one spike.
        let mut y: Vec<f64> = (0..100_000)
            .map(|k| if k % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        y[54_321] = 7.0;
        let d = decimate(&t, &y, 500);
        assert!(d.len() <= 2000, "{}", d.len());
        assert_eq!(d.first(), Some(&(0.0, 1.0)));
        assert_eq!(d.last(), Some(&(99_999.0, -1.0)));
        assert!(d.contains(&(54_321.0, 7.0)));
        // Every bin keeps both levels: the band is still drawn full height.
        let per = 100_000 / 500;
        for b in 0..500 {
            let (a, e) = ((b * per) as f64, ((b + 1) * per) as f64);
            let inb: Vec<f64> = d
                .iter()
                .filter(|p| p.0 >= a && p.0 < e)
                .map(|p| p.1)
                .collect();
            assert!(
                inb.contains(&-1.0) && inb.iter().any(|v| *v >= 1.0),
                "bin {b}"
            );
        }
        assert!(d.windows(2).all(|w| w[0].0 < w[1].0));
    }

    #[test]
    fn intervals_merge_closer_than_the_gap() {
        let t = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
        let f = [true, false, true, true, false, true];
        assert_eq!(
            intervals(&t, &f, 1.0, 0.0),
            vec![(0.0, 1.0), (2.0, 4.0), (5.0, 6.0)]
        );
        assert_eq!(intervals(&t, &f, 1.0, 1.0), vec![(0.0, 6.0)]);
    }

    #[test]
    fn wrapped_angles_are_split() {
        let p = [(0.0, 3.1), (1.0, -3.1), (2.0, -3.0)];
        let s = split_series(&p, std::f64::consts::PI);
        assert_eq!(s.len(), 2);
        assert_eq!(s[1], vec![(1.0, -3.1), (2.0, -3.0)]);
    }
}
