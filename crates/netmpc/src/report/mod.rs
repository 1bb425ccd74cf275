//! `report.html`: one self-contained page per command (simulate, campaign, compare,
//! design) that a control engineer reads first: what ran (design hash, scenario, seeds,
//! netmpc version, machine), the headline numbers, the figures (SVG inline) and the claims
//! table of the design. No external file, script, font or network access: the page opens
//! from disk in any browser (docs/results.md, "Reports").
mod claims;
mod html;
pub mod pages;

pub use claims::claims_section;
pub use html::escape;

use crate::plots::common::Figure;
use netmpc_sim::provenance::Provenance;
use std::fmt::Write as _;
use std::path::Path;

/// A report being assembled: sections in order, rendered by [`Report::render`].
pub struct Report {
    title: String,
    body: String,
}

impl Report {
    /// A report titled `title` (e.g. `netmpc simulate: robot / paper`).
    pub fn new(title: &str) -> Self {
        Self {
            title: title.to_string(),
            body: String::new(),
        }
    }

    /// A section heading.
    pub fn heading(&mut self, text: &str) -> &mut Self {
        let _ = writeln!(self.body, "<h2>{}</h2>", escape(text));
        self
    }

    /// A paragraph of plain text.
    pub fn para(&mut self, text: &str) -> &mut Self {
        let _ = writeln!(self.body, "<p>{}</p>", escape(text));
        self
    }

    /// Preformatted text (e.g. the design summary).
    pub fn pre(&mut self, text: &str) -> &mut Self {
        let _ = writeln!(self.body, "<pre>{}</pre>", escape(text));
        self
    }

    /// A two-column table of (name, value) rows.
    pub fn kv(&mut self, id: &str, rows: &[(String, String)]) -> &mut Self {
        let _ = writeln!(self.body, "<table class=\"kv\" id=\"{}\">", escape(id));
        for (k, v) in rows {
            let _ = writeln!(
                self.body,
                "<tr><th>{}</th><td>{}</td></tr>",
                escape(k),
                escape(v)
            );
        }
        self.body.push_str("</table>\n");
        self
    }

    /// A table with a header row; the first column is text, the others right-aligned.
    pub fn table(&mut self, id: &str, header: &[String], rows: &[Vec<String>]) -> &mut Self {
        let _ = writeln!(
            self.body,
            "<table class=\"grid\" id=\"{}\"><tr>",
            escape(id)
        );
        for h in header {
            let _ = write!(self.body, "<th>{}</th>", escape(h));
        }
        self.body.push_str("</tr>\n");
        for r in rows {
            self.body.push_str("<tr>");
            for (i, c) in r.iter().enumerate() {
                let cls = if i == 0 { "" } else { " class=\"num\"" };
                let _ = write!(self.body, "<td{cls}>{}</td>", escape(c));
            }
            self.body.push_str("</tr>\n");
        }
        self.body.push_str("</table>\n");
        self
    }

    /// What ran: the provenance block as a table.
    pub fn provenance(&mut self, p: &Provenance) -> &mut Self {
        self.heading("What ran");
        let seeds = if p.seeds.len() <= 12 {
            p.seeds
                .iter()
                .map(u64::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        } else {
            format!(
                "{} seeds: {}, ... (all in the JSON/CSV)",
                p.seeds.len(),
                p.seeds[..6]
                    .iter()
                    .map(u64::to_string)
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        };
        let m = &p.machine;
        let mut rows = vec![
            ("command".to_string(), format!("netmpc {}", p.command)),
            ("netmpc version".into(), p.netmpc_version.clone()),
            ("design".into(), p.design_file.clone()),
            ("design content hash".into(), p.design_content_hash.clone()),
            ("design sha256".into(), p.design_sha256.clone()),
        ];
        if !p.scenario_file.is_empty() {
            rows.push((
                "scenario".into(),
                format!("{} ({})", p.scenario_name, p.scenario_file),
            ));
            rows.push(("scenario sha256".into(), p.scenario_sha256.clone()));
            rows.push(("seeds".into(), seeds));
            if let Some(b) = p.base_seed {
                rows.push(("base seed S".into(), b.to_string()));
            }
            rows.push(("runs K, shard".into(), format!("{}, {}", p.runs, p.shard)));
        }
        rows.push((
            "machine".into(),
            format!(
                "{} ({} {}, {} CPUs{})",
                m.hostname,
                m.os,
                m.arch,
                m.cpus,
                if m.cpu.is_empty() {
                    String::new()
                } else {
                    format!(", {}", m.cpu)
                }
            ),
        ));
        rows.push((
            "written (Unix time, s)".into(),
            p.created_unix_s.to_string(),
        ));
        self.kv("provenance", &rows)
    }

    /// Figures, inline SVG, each with a caption.
    pub fn figures(&mut self, figs: &[Figure]) -> &mut Self {
        for f in figs {
            let _ = writeln!(
                self.body,
                "<figure id=\"fig-{}\">{}<figcaption>{}</figcaption></figure>",
                escape(&f.stem),
                svg_body(&f.svg),
                escape(&caption(&f.stem))
            );
        }
        self
    }

    /// Raw HTML (already escaped), e.g. [`claims_section`].
    pub fn raw(&mut self, html: &str) -> &mut Self {
        self.body.push_str(html);
        self
    }

    /// The whole page.
    pub fn render(&self) -> String {
        html::page(&self.title, &self.body)
    }

    /// Write the page atomically (creating its directory).
    pub fn save(&self, path: &Path) -> anyhow::Result<()> {
        use anyhow::Context;
        if let Some(d) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(d)
                .with_context(|| format!("{}: cannot create the directory", d.display()))?;
        }
        netmpc_design::fsio::write_atomic(path, self.render().as_bytes())
            .with_context(|| format!("{}: cannot write", path.display()))
    }
}

/// The SVG text without its XML declaration (inline in HTML).
fn svg_body(svg: &str) -> &str {
    match svg.find("<svg") {
        Some(i) => &svg[i..],
        None => svg,
    }
}

/// The caption of a figure by stem (the files are `STEM.png` / `STEM.svg`).
pub fn caption(stem: &str) -> String {
    let what = match stem {
        "path" => "Robot path and reference path (paper Fig. 3).",
        "states" => "States over time with the bounds of X_op; data-loss samples shaded (paper Fig. 4).",
        "inputs" => "Inputs: min-max envelope and mean per time bin, the bounds of U, and a strip with the share of saturated samples (paper Fig. 5).",
        "network" => "Information ages tau_sc, tau_ca with the design thresholds; loss and uncertified-command timeline.",
        "set_index" => "Index of the selected set over time, by family.",
        "sets" => "Sets T_0..T_N of both families, T_sup and X_op projected on pairs of states, with the trajectory coloured by certified / uncertified command.",
        "compare_states" => "States of the three schemes on identical channel tapes, data loss shaded, and the network ages.",
        "compare_inputs" => "Inputs of the three schemes with the bounds of U.",
        "compare_band" => "||x(t)|| over every seed: median and min-max band per scheme.",
        "campaign" => "Empirical distributions over the runs: IAE, escapes and settling time.",
        "design_volume" => "Log-volume of each one-step set T_i per step i, by family.",
        "design_extents" => "Extent of each set along every state axis, as a share of x_max.",
        _ => "",
    };
    format!("{stem}: {what}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn page_is_self_contained_and_escaped() {
        let mut r = Report::new("t <1>");
        r.heading("a & b")
            .kv("k", &[("x<".into(), "\"y\"".into())])
            .figures(&[Figure {
                stem: "states".into(),
                svg: "<?xml version=\"1.0\"?>\n<svg width=\"2\"></svg>".into(),
            }]);
        let h = r.render();
        assert!(h.starts_with("<!DOCTYPE html>"));
        assert!(h.contains("t &lt;1&gt;") && h.contains("a &amp; b"));
        assert!(h.contains("<th>x&lt;</th><td>&quot;y&quot;</td>"));
        assert!(h.contains("<figure id=\"fig-states\"><svg width=\"2\"></svg>"));
        assert!(!h.contains("<?xml"));
        // Nothing is loaded from elsewhere.
        for bad in [
            "src=\"http",
            "href=\"http",
            "<script src",
            "@import",
            "url(http",
        ] {
            assert!(!h.contains(bad), "{bad}");
        }
    }
}
