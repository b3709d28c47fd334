//! The repository stands alone: every document it cites is in it.
//!
//! Walks every tracked text file (`git ls-files`, or the tree without `target/`, `.git/` and
//! `out/` when git is not there) and fails on
//! * a reference to the design folder beside the checkout or its environment variable;
//! * a cited Markdown file that does not exist: a repo-relative path (`docs/…`, `specimens/…`,
//!   `../x.md` from a file in `docs/`), or a bare name that only exists under `docs/` (so a
//!   bare spec file name is caught), or a Markdown link target;
//! * a cited section (`§N.M` after a cited file, on the same line) or link anchor (`#…`) that
//!   has no heading in that file.
//!
//! It also checks that each model page in `docs/models/` carries the property table that
//! `bondlab models NAME` prints, so that page cannot drift from the code.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Design notes that live outside the repository: a bare mention of one is a citation the
/// repository cannot resolve. Spelled in parts so this file does not itself name them.
const SPEC_NOTES: [&str; 3] = [
    concat!("decisions", ".md"),
    concat!("architecture", ".md"),
    concat!("style", ".md"),
];
fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Tracked files (relative paths), or a walk of the tree when git cannot list them.
fn files(root: &Path) -> Vec<PathBuf> {
    let listed = Command::new("git")
        .arg("-C")
        .arg(root)
        .args([
            "ls-files",
            "-z",
            "--cached",
            "--others",
            "--exclude-standard",
        ])
        .output()
        .ok()
        .filter(|o| o.status.success());
    if let Some(o) = listed {
        return String::from_utf8_lossy(&o.stdout)
            .split('\0')
            .filter(|s| !s.is_empty())
            .map(PathBuf::from)
            .filter(|p| root.join(p).is_file())
            .collect();
    }
    let mut out = Vec::new();
    let mut stack = vec![PathBuf::new()];
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(root.join(&dir)) else {
            continue;
        };
        for e in entries.flatten() {
            let rel = dir.join(e.file_name());
            let name = e.file_name().to_string_lossy().into_owned();
            if e.path().is_dir() {
                if !matches!(name.as_str(), "target" | ".git" | "out") {
                    stack.push(rel);
                }
            } else {
                out.push(rel);
            }
        }
    }
    out
}

/// The text of a file, or `None` for binary or very large files (data, images).
fn text(path: &Path) -> Option<String> {
    let meta = std::fs::metadata(path).ok()?;
    if meta.len() > 1 << 20 {
        return None;
    }
    let bytes = std::fs::read(path).ok()?;
    if bytes.contains(&0) {
        return None;
    }
    String::from_utf8(bytes).ok()
}

/// GitHub's anchor of a heading: lower case, spaces to `-`, anything else but letters, digits,
/// `-` and `_` dropped.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            c if c.is_alphanumeric() || c == '-' || c == '_' => Some(c),
            _ => None,
        })
        .collect()
}

/// A Markdown file's headings: their section numbers (`## 1.2 Name` or `## 1. Name` give
/// `1.2`, `1`) and their anchors. Lines inside code fences are not headings.
fn headings(md: &str) -> (BTreeSet<String>, BTreeSet<String>) {
    let (mut numbers, mut anchors) = (BTreeSet::new(), BTreeSet::new());
    let mut fenced = false;
    for line in md.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        let Some(rest) = line.strip_prefix('#') else {
            continue;
        };
        if fenced {
            continue;
        }
        let title = rest.trim_start_matches('#');
        if !title.starts_with(' ') {
            continue;
        }
        anchors.insert(slug(title));
        let first = title.split_whitespace().next().unwrap_or("");
        let number = first.trim_end_matches('.');
        if !number.is_empty() && number.split('.').all(|p| p.parse::<u32>().is_ok()) {
            numbers.insert(number.to_string());
        }
    }
    (numbers, anchors)
}

fn path_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '/' | '-')
}

/// One `*.md` token of a line: the path, the anchor after `#` if any, and where it ends.
struct Cited {
    path: String,
    /// The target of a Markdown link `[…](path)`: it must exist.
    link: bool,
    anchor: Option<String>,
    end: usize,
}

fn md_tokens(line: &str) -> Vec<Cited> {
    let mut out = Vec::new();
    let mut from = 0;
    while let Some(k) = line[from..].find(".md") {
        let at = from + k;
        let mut end = at + 3;
        from = end;
        if line[end..]
            .chars()
            .next()
            .is_some_and(|c| c.is_alphanumeric() || c == '_')
        {
            continue;
        }
        let start = line[..at]
            .char_indices()
            .rev()
            .take_while(|&(_, c)| path_char(c))
            .last()
            .map_or(at, |(i, _)| i);
        let path = line[start..at + 3].to_string();
        if path == ".md" || path.contains("://") || line[..start].ends_with("://") {
            continue;
        }
        let mut anchor = None;
        if let Some(rest) = line[end..].strip_prefix('#') {
            let a: String = rest
                .chars()
                .take_while(|&c| c.is_alphanumeric() || c == '-' || c == '_')
                .collect();
            end += 1 + a.len();
            anchor = Some(a);
        }
        let link = line[..start].ends_with("](");
        out.push(Cited {
            path,
            link,
            anchor,
            end,
        });
    }
    out
}

/// The section numbers cited after a file on its line, up to the next `.md`: `§1.2`,
/// `§ 3`, and both ends of a range `§1.3–1.4`.
fn sections(after: &str) -> Vec<String> {
    let stop = after.find(".md").unwrap_or(after.len());
    let mut out = Vec::new();
    for part in after[..stop].split('§').skip(1) {
        let mut rest = part.trim_start();
        loop {
            let n: String = rest
                .chars()
                .take_while(|c| c.is_ascii_digit() || *c == '.')
                .collect();
            let n = n.trim_end_matches('.').to_string();
            if n.is_empty() {
                break;
            }
            rest = &rest[n.len()..];
            out.push(n);
            match rest.chars().next() {
                Some(c @ ('–' | '-')) => rest = &rest[c.len_utf8()..],
                _ => break,
            }
        }
    }
    out
}

/// Resolves a cited Markdown path from the file `from`: `Some(Some(path))` when it exists,
/// `Some(None)` when it must exist and does not, `None` when it is not a repository file
/// (an output such as `out/verify.md` or `lab-report.md`).
fn resolve(
    root: &Path,
    from: &Path,
    cited: &str,
    link: bool,
    top: &BTreeSet<String>,
    docs_names: &BTreeSet<String>,
) -> Option<Option<PathBuf>> {
    let dir = from.parent().unwrap_or(Path::new(""));
    let candidates = [dir.join(cited), PathBuf::from(cited)];
    let exists = candidates
        .iter()
        .find(|c| root.join(c).is_file())
        .map(|c| normalise(c));
    let first = cited.split('/').next().unwrap_or("");
    let must = link
        || if cited.contains('/') {
            first == "." || first == ".." || top.contains(first)
        } else {
            docs_names.contains(cited)
                || SPEC_NOTES.contains(&cited)
                || cited.starts_with("background-")
        };
    match (exists, must) {
        (Some(p), _) => Some(Some(p)),
        (None, true) => Some(None),
        (None, false) => None,
    }
}

/// `a/b/../c` → `a/c`, dropping `.` parts.
fn normalise(p: &Path) -> PathBuf {
    let mut out: Vec<String> = Vec::new();
    for c in p.components() {
        match c.as_os_str().to_string_lossy().as_ref() {
            "." => {}
            ".." => {
                out.pop();
            }
            s => out.push(s.to_string()),
        }
    }
    out.iter().collect()
}

/// Every problem found in the repository's files, as `file:line: what`.
fn problems(root: &Path) -> Vec<String> {
    let files = files(root);
    let top: BTreeSet<String> = files
        .iter()
        .filter_map(|f| {
            let mut c = f.components();
            let first = c.next()?.as_os_str().to_string_lossy().into_owned();
            c.next().map(|_| first)
        })
        .collect();
    let docs_names: BTreeSet<String> = files
        .iter()
        .filter(|f| f.starts_with("docs") && f.extension().is_some_and(|e| e == "md"))
        .filter_map(|f| f.file_name().map(|n| n.to_string_lossy().into_owned()))
        .collect();
    // Built from parts, so this file does not trip its own check.
    let forbidden = [
        concat!("..", "/shared"),
        concat!("/work", "/shared"),
        concat!("BONDLAB", "_SHARED"),
    ];
    let mut out = Vec::new();
    // This file holds bad citations on purpose, as test data.
    let this = Path::new(file!());
    for f in files.iter().filter(|f| f.as_path() != this) {
        let Some(body) = text(&root.join(f)) else {
            continue;
        };
        for (k, line) in body.lines().enumerate() {
            let at = format!("{}:{}", f.display(), k + 1);
            for bad in forbidden {
                if line.contains(bad) {
                    out.push(format!("{at}: refers to `{bad}`, outside the repository"));
                }
            }
            for c in md_tokens(line) {
                let Some(found) = resolve(root, f, &c.path, c.link, &top, &docs_names) else {
                    continue;
                };
                let Some(target) = found else {
                    out.push(format!("{at}: cites `{}`, which does not exist", c.path));
                    continue;
                };
                let Some(md) = text(&root.join(&target)) else {
                    continue;
                };
                let (numbers, anchors) = headings(&md);
                for s in sections(&line[c.end..]) {
                    if !numbers.contains(&s) {
                        out.push(format!(
                            "{at}: cites {} §{s}, which has no heading numbered {s}",
                            c.path
                        ));
                    }
                }
                if let Some(a) = c.anchor.filter(|a| !a.is_empty())
                    && !anchors.contains(&a)
                {
                    out.push(format!(
                        "{at}: links {}#{a}, which has no such heading",
                        c.path
                    ));
                }
            }
        }
    }
    out
}

#[test]
fn every_cited_file_and_section_exists() {
    let found = problems(&root());
    assert!(
        found.is_empty(),
        "{} citation problem(s):\n{}",
        found.len(),
        found.join("\n")
    );
}

/// A scratch repository with one good and one bad citation of each kind: the check must
/// report every bad one and none of the good ones.
#[test]
fn the_check_finds_bad_citations() {
    let dir = std::env::temp_dir().join(format!("bondlab-docs-citations-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("docs/models")).unwrap();
    std::fs::create_dir_all(dir.join("src")).unwrap();
    let w = |p: &str, s: &str| std::fs::write(dir.join(p), s).unwrap();
    w(
        "docs/guide.md",
        "# Guide\n\n## 1. Start\n\n### 1.2 More\n\n```sh\n# 9. not a heading\n```\n\n\
         See [the model](models/m.md#2-law) and [bad](models/m.md#9-nothing), \
         [gone](gone.md), [up](../src/lib.rs).\n",
    );
    w("docs/models/m.md", "# M\n\n## 2. Law\n");
    let shared = concat!("..", "/shared/data");
    let spec = SPEC_NOTES[0];
    w(
        "src/lib.rs",
        &format!(
            "//! docs/guide.md §1.2 and §1, docs/guide.md §1.3–1.4, docs/nope.md, \
             guide.md, lab-report.md, out/verify.md, {shared}, {spec}\n"
        ),
    );
    let mut found = problems(&dir);
    found.sort();
    let _ = std::fs::remove_dir_all(&dir);
    let expect = [
        "docs/guide.md:11: cites `gone.md`, which does not exist",
        "docs/guide.md:11: links models/m.md#9-nothing, which has no such heading",
        concat!(
            "src/lib.rs:1: cites `decisions",
            ".md`, which does not exist"
        ),
        "src/lib.rs:1: cites `docs/nope.md`, which does not exist",
        "src/lib.rs:1: cites `guide.md`, which does not exist",
        "src/lib.rs:1: cites docs/guide.md §1.3, which has no heading numbered 1.3",
        "src/lib.rs:1: cites docs/guide.md §1.4, which has no heading numbered 1.4",
    ];
    let mut expect: Vec<String> = expect.iter().map(|s| s.to_string()).collect();
    expect.push(format!(
        "src/lib.rs:1: refers to `{}`, outside the repository",
        concat!("..", "/shared")
    ));
    expect.sort();
    assert_eq!(found, expect);
}

/// The property table of a model as `docs/models/NAME.md` must carry it.
fn property_table(info: &models::registry::ModelInfo) -> String {
    let cell = |s: &str| s.replace('|', "\\|");
    let mut t = String::from(
        "| property | unit | default | access | range | meaning |\n|---|---|---|---|---|---|\n",
    );
    for p in info.properties {
        let rw = match p.access {
            contact_api::Access::ReadWrite => "rw",
            contact_api::Access::ReadOnly => "ro",
        };
        t.push_str(&format!(
            "| `{}` | {} | {} | {rw} | {} | {} |\n",
            p.name,
            cell(p.unit),
            cell(p.default),
            cell(p.range),
            cell(p.description)
        ));
    }
    t
}

#[test]
fn model_pages_carry_the_property_tables() {
    let root = root();
    let mut bad = Vec::new();
    for info in models::catalog() {
        let page = root.join("docs/models").join(format!("{}.md", info.name));
        let table = property_table(&info);
        match std::fs::read_to_string(&page) {
            Ok(md) if md.contains(&table) => {}
            Ok(_) => bad.push(format!(
                "{}: property table differs from the code's; expected:\n{table}",
                page.display()
            )),
            Err(e) => bad.push(format!("{}: {e}", page.display())),
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}
