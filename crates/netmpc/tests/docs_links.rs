//! The docs stand alone (issue 14, item 4): every relative link in the README, BENCHMARKS
//! and `docs/` resolves to a file (and its `#anchor` to a heading), and every section
//! reference of the form `docs/NAME.md, "Title"` in the docs and the code names a heading
//! of that page (a heading that starts with the quoted title counts, so that
//! `"Terminal laws"` cites `## Terminal laws (paper 3.1)`).
use std::fs;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn read(p: &Path) -> String {
    fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The headings of a markdown page (text after the `#`s).
fn headings(p: &Path) -> Vec<String> {
    read(p)
        .lines()
        .filter(|l| l.starts_with('#'))
        .map(|l| l.trim_start_matches('#').trim().to_string())
        .collect()
}

/// GitHub's anchor of a heading: lower case, punctuation dropped, spaces to `-`.
fn slug(h: &str) -> String {
    h.to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || *c == '-' || *c == '_' || *c == ' ')
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

fn markdown_pages() -> Vec<PathBuf> {
    let r = root();
    let mut v = vec![r.join("README.md"), r.join("BENCHMARKS.md")];
    let mut docs: Vec<_> = fs::read_dir(r.join("docs"))
        .expect("docs/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    docs.sort();
    v.extend(docs);
    v
}

fn rust_sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in fs::read_dir(dir).expect("readable dir").flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// Markdown link targets `](target)` of a page.
fn link_targets(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find("](") {
        rest = &rest[i + 2..];
        if let Some(j) = rest.find(')') {
            let t = &rest[..j];
            if !t.contains(char::is_whitespace) {
                out.push(t.to_string());
            }
        }
    }
    out
}

#[test]
fn relative_links_resolve() {
    let mut bad = Vec::new();
    let mut checked = 0;
    for page in markdown_pages() {
        for t in link_targets(&read(&page)) {
            if t.contains("://") || t.starts_with("mailto:") {
                continue;
            }
            let (path, anchor) = t.split_once('#').unwrap_or((t.as_str(), ""));
            let target = if path.is_empty() {
                page.clone()
            } else {
                page.parent().unwrap().join(path)
            };
            checked += 1;
            if !target.exists() {
                bad.push(format!("{}: ({t}): no such file", page.display()));
            } else if !anchor.is_empty()
                && target.extension().is_some_and(|x| x == "md")
                && !headings(&target).iter().any(|h| slug(h) == anchor)
            {
                bad.push(format!(
                    "{}: ({t}): no heading with that anchor",
                    page.display()
                ));
            }
        }
    }
    assert!(
        checked > 20,
        "only {checked} links found: the scan is broken"
    );
    assert!(bad.is_empty(), "broken links:\n{}", bad.join("\n"));
}

/// `text` with comment markers removed and whitespace collapsed, so that a reference
/// wrapped over two doc-comment lines reads as one.
fn normalise(text: &str) -> String {
    let joined: Vec<&str> = text
        .lines()
        .map(|l| {
            let t = l.trim_start();
            t.strip_prefix("//!")
                .or_else(|| t.strip_prefix("///"))
                .or_else(|| t.strip_prefix("//"))
                .unwrap_or(t)
        })
        .collect();
    joined
        .join(" ")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

/// A section reference: `docs/PAGE.md §N, "Title"`, `PAGE.md "Title"` or `PAGE.md §N`.
#[derive(Debug, PartialEq)]
struct SectionRef {
    page: String,
    number: Option<String>,
    title: Option<String>,
}

/// The section number of a heading (`3` of `3. Terminal laws`, `3.1` of `3.1 A limit`)
/// and its title.
fn split_number(h: &str) -> (Option<&str>, &str) {
    let end = h
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(h.len());
    let num = h[..end].trim_end_matches('.');
    if !num.is_empty() && h[end..].starts_with(' ') && num.chars().next().unwrap().is_ascii_digit()
    {
        (Some(num), h[end..].trim_start())
    } else {
        (None, h)
    }
}

/// Every section reference of `text`.
fn section_refs(text: &str) -> Vec<SectionRef> {
    let t = normalise(text);
    let mut out = Vec::new();
    let mut from = 0;
    while let Some(i) = t[from..].find(".md") {
        let end = from + i;
        from = end + 3;
        let start = t[..end]
            .rfind(|c: char| !(c.is_alphanumeric() || c == '-' || c == '_'))
            .map_or(0, |k| k + 1);
        let page = &t[start..end];
        let mut after = t[from..].trim_start_matches('`');
        let mut number = None;
        if let Some(r) = after.strip_prefix(" §") {
            let k = r
                .find(|c: char| !(c.is_ascii_digit() || c == '.'))
                .unwrap_or(r.len());
            let n = r[..k].trim_end_matches('.');
            if !n.is_empty() {
                number = Some(n.to_string());
            }
            after = &r[k..];
        }
        let after = after.strip_prefix(',').unwrap_or(after).trim_start();
        let mut title = None;
        if let Some(q) = after.strip_prefix('"') {
            // A title starts like prose (a letter, a digit or a backtick); anything else
            // is code that happens to follow a file name (`"x.md".into(), "..."`).
            let prose = q
                .chars()
                .next()
                .is_some_and(|c| c.is_alphanumeric() || c == '`');
            if let Some(close) = q.find('"').filter(|_| prose) {
                let tt = &q[..close];
                if !tt.contains(';') {
                    title = Some(tt.to_string());
                }
            }
        }
        if number.is_some() || title.is_some() {
            out.push(SectionRef {
                page: format!("{page}.md"),
                number,
                title,
            });
        }
    }
    out
}

/// Why `r` does not resolve against the headings of its page, if it does not. On a page
/// whose sections are numbered, a reference must cite the number.
fn check_ref(r: &SectionRef, heads: &[String]) -> Option<String> {
    let split: Vec<(Option<&str>, &str)> = heads.iter().map(|h| split_number(h)).collect();
    let numbered = split.iter().any(|(n, _)| n.is_some());
    match (&r.number, &r.title) {
        (Some(n), title) => {
            let Some((_, t)) = split.iter().find(|(k, _)| k == &Some(n.as_str())) else {
                return Some(format!("no section §{n}"));
            };
            match title {
                Some(want) if !t.starts_with(want.as_str()) => {
                    Some(format!("§{n} is \"{t}\", not \"{want}\""))
                }
                _ => None,
            }
        }
        (None, Some(want)) => match split.iter().find(|(_, t)| t.starts_with(want.as_str())) {
            None => Some("no heading with that title".into()),
            Some((Some(n), _)) if numbered => Some(format!("cite the section number: §{n}")),
            Some(_) => None,
        },
        (None, None) => None,
    }
}

#[test]
fn section_references_name_a_heading() {
    let r = root();
    let mut files = markdown_pages();
    rust_sources(&r.join("crates"), &mut files);
    let mut bad = Vec::new();
    let mut checked = 0;
    for f in files {
        for sr in section_refs(&read(&f)) {
            let p = r.join("docs").join(&sr.page);
            if !p.exists() {
                continue; // not a docs/ page (e.g. README.md, "...")
            }
            checked += 1;
            if let Some(why) = check_ref(&sr, &headings(&p)) {
                bad.push(format!(
                    "{}: docs/{} {:?} {:?}: {why}",
                    f.display(),
                    sr.page,
                    sr.number,
                    sr.title
                ));
            }
        }
    }
    assert!(
        checked > 30,
        "only {checked} references found: the scan is broken"
    );
    assert!(
        bad.is_empty(),
        "section references without a heading:\n{}",
        bad.join("\n")
    );
}

#[test]
fn the_scanners_find_what_they_should() {
    assert_eq!(
        slug("Conditions (21)-(24) and T_sup"),
        "conditions-21-24-and-t_sup"
    );
    assert_eq!(
        link_targets("see [a](docs/x.md#y) and [b](http://e)"),
        ["docs/x.md#y", "http://e"]
    );
    let refs = section_refs("//! text (docs/theory.md, \"Growth and\n//! saturated directions\")");
    assert_eq!(
        refs,
        [SectionRef {
            page: "theory.md".into(),
            number: None,
            title: Some("Growth and saturated directions".into())
        }]
    );
    let refs = section_refs("see `docs/x.md` §3.1, \"A limit\" and x.md §12.");
    assert_eq!(refs[0].number.as_deref(), Some("3.1"));
    assert_eq!(refs[0].title.as_deref(), Some("A limit"));
    assert_eq!(
        (refs[1].number.as_deref(), refs[1].title.as_deref()),
        (Some("12"), None)
    );
    let heads: Vec<String> = ["2. Terminal laws (paper 3.1)", "3.1 A limit"]
        .map(String::from)
        .to_vec();
    let r = |n: Option<&str>, t: Option<&str>| SectionRef {
        page: "theory.md".into(),
        number: n.map(String::from),
        title: t.map(String::from),
    };
    assert_eq!(
        check_ref(&r(Some("2"), Some("Terminal laws")), &heads),
        None
    );
    assert_eq!(check_ref(&r(Some("3.1"), None), &heads), None);
    assert!(check_ref(&r(Some("3"), None), &heads).is_some());
    assert!(check_ref(&r(Some("2"), Some("A limit")), &heads).is_some());
    assert!(check_ref(&r(None, Some("Terminal laws")), &heads).is_some_and(|w| w.contains("§2")));
    assert_eq!(
        split_number("Conditions (21)-(24)"),
        (None, "Conditions (21)-(24)")
    );
}
