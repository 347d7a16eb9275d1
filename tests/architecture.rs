//! The module order: every reference from one top-level module of `src/`
//! to another (`use crate::x`, `crate::x::…` in code, `super::…` that
//! leaves the module, `tubemorph::x` in the binary) must be allowed by the
//! table under "Allowed dependencies" in ARCHITECTURE.md, and that table
//! must name every module and allow no cycle. The test reads the table
//! from the document, so the two cannot drift apart.
//!
//! Comments, doc comments (and so doc tests) and string literals are not
//! code and are not read; `#[cfg(test)]` modules are.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// One reference from a file to a top-level module.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
struct Reference {
    /// The top-level module (or `cli` / `main` for the binary) it leaves from.
    from: String,
    /// The top-level module it names.
    to: String,
    /// The module path it names, from the crate root (at least `to`'s own
    /// name, and the next one when the path has it).
    target: Vec<String>,
    file: String,
    line: usize,
}

/// Which crate a file belongs to, and its module path inside it.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Krate {
    Lib,
    Bin,
}

/// `src/`-relative path → crate and module path (`src/mesh/io.rs` → Lib,
/// `[mesh, io]`; `src/mesh/mod.rs` → `[mesh]`; `src/cli/render.rs` → Bin,
/// `[cli, render]`; `src/main.rs` → Bin, `[]`).
fn module_path(rel: &Path) -> (Krate, Vec<String>) {
    let mut parts: Vec<String> = rel
        .iter()
        .map(|p| p.to_string_lossy().into_owned())
        .collect();
    let last = parts.pop().expect("a file name");
    let stem = last.strip_suffix(".rs").expect("a .rs file").to_owned();
    if parts.is_empty() {
        return match stem.as_str() {
            "lib" => (Krate::Lib, vec![]),
            "main" => (Krate::Bin, vec![]),
            _ => (Krate::Lib, vec![stem]),
        };
    }
    if stem != "mod" {
        parts.push(stem);
    }
    let krate = if parts[0] == "cli" {
        Krate::Bin
    } else {
        Krate::Lib
    };
    (krate, parts)
}

/// The node a file belongs to: its top-level module, `main` for
/// `src/main.rs`, `lib` for `src/lib.rs`.
fn node_of(krate: &Krate, path: &[String]) -> String {
    match (krate, path.first()) {
        (_, Some(top)) => top.clone(),
        (Krate::Lib, None) => "lib".into(),
        (Krate::Bin, None) => "main".into(),
    }
}

/// `src` with comments, string and character literals blanked out (newlines kept).
fn strip(src: &str) -> String {
    let c: Vec<char> = src.chars().collect();
    let n = c.len();
    let mut out = String::with_capacity(src.len());
    let blank = |out: &mut String, s: &[char]| {
        for &ch in s {
            out.push(if ch == '\n' { '\n' } else { ' ' });
        }
    };
    let ident = |ch: char| ch.is_alphanumeric() || ch == '_';
    let mut i = 0;
    while i < n {
        let prev_ident = i > 0 && ident(c[i - 1]);
        if c[i] == '/' && c.get(i + 1) == Some(&'/') {
            let end = (i..n).find(|&k| c[k] == '\n').unwrap_or(n);
            blank(&mut out, &c[i..end]);
            i = end;
        } else if c[i] == '/' && c.get(i + 1) == Some(&'*') {
            let (mut depth, mut k) = (1, i + 2);
            while k < n && depth > 0 {
                if c[k] == '/' && c.get(k + 1) == Some(&'*') {
                    depth += 1;
                    k += 2;
                } else if c[k] == '*' && c.get(k + 1) == Some(&'/') {
                    depth -= 1;
                    k += 2;
                } else {
                    k += 1;
                }
            }
            blank(&mut out, &c[i..k]);
            i = k;
        } else if !prev_ident && (c[i] == 'r' || (c[i] == 'b' && c.get(i + 1) == Some(&'r'))) {
            // Raw strings r"…", r#"…"#, br"…" (not raw identifiers r#name).
            let mut k = i + if c[i] == 'b' { 2 } else { 1 };
            let hashes = (k..n).take_while(|&j| c[j] == '#').count();
            k += hashes;
            if c.get(k) == Some(&'"') {
                let close: Vec<char> = std::iter::once('"')
                    .chain(std::iter::repeat_n('#', hashes))
                    .collect();
                let mut e = k + 1;
                while e < n && c[e..].iter().take(close.len()).ne(close.iter()) {
                    e += 1;
                }
                let end = (e + close.len()).min(n);
                blank(&mut out, &c[i..end]);
                i = end;
            } else {
                out.push(c[i]);
                i += 1;
            }
        } else if c[i] == '"' {
            let mut k = i + 1;
            while k < n && c[k] != '"' {
                k += if c[k] == '\\' { 2 } else { 1 };
            }
            let end = (k + 1).min(n);
            blank(&mut out, &c[i..end]);
            i = end;
        } else if c[i] == '\'' {
            // A character literal ('a', '\n', '\u{1b}'), not a lifetime ('a).
            let end = if c.get(i + 1) == Some(&'\\') {
                (i + 2..n).find(|&k| c[k] == '\'').map(|k| k + 1)
            } else if c.get(i + 2) == Some(&'\'') {
                Some(i + 3)
            } else {
                None
            };
            match end {
                Some(end) => {
                    blank(&mut out, &c[i..end]);
                    i = end;
                }
                None => {
                    out.push('\'');
                    i += 1;
                }
            }
        } else {
            out.push(c[i]);
            i += 1;
        }
    }
    out
}

#[derive(Clone, Debug, PartialEq)]
enum Tok {
    Ident(String),
    PathSep,
    Open,
    Close,
    Comma,
    Other,
}

/// Tokens with their line numbers (of stripped text).
fn tokens(code: &str) -> Vec<(Tok, usize)> {
    let c: Vec<char> = code.chars().collect();
    let mut out = Vec::new();
    let (mut i, mut line) = (0, 1);
    while i < c.len() {
        let ch = c[i];
        if ch == '\n' {
            line += 1;
            i += 1;
        } else if ch.is_whitespace() {
            i += 1;
        } else if ch.is_alphabetic() || ch == '_' {
            let start = i;
            while i < c.len() && (c[i].is_alphanumeric() || c[i] == '_') {
                i += 1;
            }
            out.push((Tok::Ident(c[start..i].iter().collect()), line));
        } else if ch == ':' && c.get(i + 1) == Some(&':') {
            out.push((Tok::PathSep, line));
            i += 2;
        } else {
            out.push((
                match ch {
                    '{' => Tok::Open,
                    '}' => Tok::Close,
                    ',' => Tok::Comma,
                    _ => Tok::Other,
                },
                line,
            ));
            i += 1;
        }
    }
    out
}

/// The leading names (up to two) of the paths that start at token `k`:
/// one path `a::b::…`, or each item of a `{…}` group (`self` is skipped;
/// a nested group ends the names of its item).
fn first_names(toks: &[(Tok, usize)], k: usize) -> Vec<(Vec<String>, usize)> {
    let leading = |mut j: usize| -> Vec<String> {
        let mut names = Vec::new();
        while let Some((Tok::Ident(name), _)) = toks.get(j) {
            names.push(name.clone());
            if names.len() == 2 || toks.get(j + 1).map(|t| &t.0) != Some(&Tok::PathSep) {
                break;
            }
            j += 2;
        }
        names
    };
    match toks.get(k) {
        Some((Tok::Ident(_), line)) => vec![(leading(k), *line)],
        Some((Tok::Open, _)) => {
            let (mut depth, mut expect, mut items) = (0usize, true, Vec::new());
            for (j, (t, line)) in toks.iter().enumerate().skip(k) {
                match t {
                    Tok::Open => depth += 1,
                    Tok::Close => {
                        depth -= 1;
                        if depth == 0 {
                            break;
                        }
                    }
                    Tok::Comma if depth == 1 => expect = true,
                    Tok::Ident(name) if depth == 1 && expect => {
                        if name != "self" {
                            items.push((leading(j), *line));
                        }
                        expect = false;
                    }
                    _ => {}
                }
            }
            items
        }
        _ => vec![],
    }
}

/// Crate-root names a path can start with, each mapped to its node.
struct Roots {
    lib: BTreeMap<String, String>,
    bin: BTreeMap<String, String>,
}

impl Roots {
    /// From `src/lib.rs` (`mod x;`, `pub use x::Item;`) and the binary
    /// (`cli`, and `main`'s own items).
    fn read(src: &Path) -> Roots {
        let lib = std::fs::read_to_string(src.join("lib.rs")).expect("src/lib.rs");
        let code = strip(&lib);
        let toks = tokens(&code);
        let mut map = BTreeMap::new();
        for w in toks.windows(2) {
            if let [(Tok::Ident(kw), _), (Tok::Ident(name), _)] = w {
                if kw == "mod" {
                    map.insert(name.clone(), name.clone());
                }
            }
        }
        for k in 0..toks.len() {
            if toks[k].0 == Tok::Ident("use".into()) {
                if let Some((Tok::Ident(module), _)) = toks.get(k + 1) {
                    if map.contains_key(module) {
                        // `pub use module::{A, B}` / `pub use module::A`.
                        for (names, _) in first_names(&toks, k + 3) {
                            if let Some(item) = names.last() {
                                map.insert(item.clone(), module.clone());
                            }
                        }
                    }
                }
            }
        }
        let mut bin = BTreeMap::new();
        bin.insert("cli".to_owned(), "cli".to_owned());
        bin.insert("main".to_owned(), "main".to_owned());
        Roots { lib: map, bin }
    }
}

/// Every reference in one file that names a top-level module other than
/// the file's own. `rel` is the path below `src/`.
fn references(rel: &Path, text: &str, roots: &Roots) -> Result<Vec<Reference>, String> {
    let (krate, path) = module_path(rel);
    let from = node_of(&krate, &path);
    let file = format!("src/{}", rel.display());
    let code = strip(text);
    let toks = tokens(&code);
    let mut out = Vec::new();
    // Inline modules (`mod tests { … }`) change what `super` means.
    let mut inline: Vec<(String, usize)> = Vec::new();
    let mut depth = 0usize;
    let mut k = 0;
    while k < toks.len() {
        let (tok, line) = (&toks[k].0, toks[k].1);
        match tok {
            Tok::Open => depth += 1,
            Tok::Close => {
                depth = depth.saturating_sub(1);
                if inline.last().is_some_and(|&(_, d)| d == depth) {
                    inline.pop();
                }
            }
            Tok::Ident(kw) if kw == "mod" => {
                if let (Some((Tok::Ident(name), _)), Some((Tok::Open, _))) =
                    (toks.get(k + 1), toks.get(k + 2))
                {
                    inline.push((name.clone(), depth));
                }
            }
            Tok::Ident(start) if toks.get(k + 1).map(|t| &t.0) == Some(&Tok::PathSep) => {
                // Not the tail of a longer path (`x::crate` cannot occur, but
                // `foo::super` neither; `self::` stays inside).
                let after_sep = k > 0 && toks[k - 1].0 == Tok::PathSep;
                // (paths, in the binary's namespace, the module they start in)
                type Resolved = (Vec<(Vec<String>, usize)>, bool, Vec<String>);
                let resolved: Option<Resolved> = match start.as_str() {
                    "crate" if !after_sep => {
                        Some((first_names(&toks, k + 2), krate == Krate::Bin, vec![]))
                    }
                    "tubemorph" if !after_sep && krate == Krate::Bin => {
                        Some((first_names(&toks, k + 2), false, vec![]))
                    }
                    "super" if !after_sep => {
                        let mut supers = 1;
                        let mut j = k + 2;
                        while toks.get(j).map(|t| &t.0) == Some(&Tok::Ident("super".into()))
                            && toks.get(j + 1).map(|t| &t.0) == Some(&Tok::PathSep)
                        {
                            supers += 1;
                            j += 2;
                        }
                        let here: Vec<&String> =
                            path.iter().chain(inline.iter().map(|(n, _)| n)).collect();
                        if supers > here.len() {
                            return Err(format!("{file}:{line}: `super` beyond the crate root"));
                        }
                        let base: Vec<String> = here[..here.len() - supers]
                            .iter()
                            .map(|s| s.to_string())
                            .collect();
                        Some((first_names(&toks, j), krate == Krate::Bin, base))
                    }
                    // In a crate root, its modules are named without a prefix
                    // (`cli::main()` in main.rs).
                    name if !after_sep && path.is_empty() && inline.is_empty() => {
                        let table = if krate == Krate::Bin {
                            &roots.bin
                        } else {
                            &roots.lib
                        };
                        table
                            .contains_key(name)
                            .then(|| (first_names(&toks, k), krate == Krate::Bin, vec![]))
                    }
                    _ => None,
                };
                if let Some((paths, in_bin, base)) = resolved {
                    for (names, line) in paths {
                        let target: Vec<String> = base.iter().cloned().chain(names).collect();
                        let Some(name) = target.first() else { continue };
                        let to = if base.is_empty() {
                            let table = if in_bin { &roots.bin } else { &roots.lib };
                            table.get(name).cloned().ok_or_else(|| {
                                format!(
                                    "{file}:{line}: `{name}` is no module or re-export at the crate root"
                                )
                            })?
                        } else {
                            name.clone()
                        };
                        out.push(Reference {
                            from: from.clone(),
                            to,
                            target,
                            file: file.clone(),
                            line,
                        });
                    }
                }
            }
            _ => {}
        }
        k += 1;
    }
    Ok(out)
}

/// Every `.rs` file below `dir`, sorted.
fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let p = entry.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|e| e == "rs") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// The "Allowed dependencies" table: module → the modules it may use.
fn allowed_table(doc: &str) -> Result<BTreeMap<String, BTreeSet<String>>, String> {
    let start = doc
        .lines()
        .position(|l| l.trim() == "## Allowed dependencies")
        .ok_or("ARCHITECTURE.md has no \"## Allowed dependencies\" section")?;
    let mut table = BTreeMap::new();
    for line in doc.lines().skip(start + 1) {
        if line.starts_with("## ") {
            break;
        }
        let cells: Vec<&str> = line.trim().trim_matches('|').split('|').collect();
        if !line.trim_start().starts_with('|') || cells.len() < 2 {
            continue;
        }
        let names = |cell: &str| -> Vec<String> {
            cell.split('`')
                .skip(1)
                .step_by(2)
                .map(|s| s.trim_end_matches('/').to_owned())
                .collect()
        };
        let module = names(cells[0]);
        if module.len() != 1 {
            continue; // the header and the separator row
        }
        let uses: BTreeSet<String> = names(cells[1]).into_iter().collect();
        if table.insert(module[0].clone(), uses).is_some() {
            return Err(format!("`{}` has two rows", module[0]));
        }
    }
    if table.is_empty() {
        return Err("the \"Allowed dependencies\" section has no table rows".into());
    }
    Ok(table)
}

/// A cycle in `graph`, if there is one.
fn find_cycle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        n: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        stack: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        match state.get(n) {
            Some(2) => return None,
            Some(1) => {
                let at = stack.iter().position(|s| s == n).unwrap();
                let mut cycle = stack[at..].to_vec();
                cycle.push(n.to_owned());
                return Some(cycle);
            }
            _ => {}
        }
        state.insert(n.to_owned(), 1);
        stack.push(n.to_owned());
        for m in graph.get(n).into_iter().flatten() {
            if let Some(c) = visit(m, graph, state, stack) {
                return Some(c);
            }
        }
        stack.pop();
        state.insert(n.to_owned(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in graph.keys() {
        if let Some(c) = visit(n, graph, &mut state, &mut Vec::new()) {
            return Some(c);
        }
    }
    None
}

/// The references that `table` does not allow, as messages.
fn violations(refs: &[Reference], table: &BTreeMap<String, BTreeSet<String>>) -> Vec<String> {
    refs.iter()
        .filter(|r| r.to != r.from && !table.get(&r.from).is_some_and(|a| a.contains(&r.to)))
        .map(|r| {
            format!(
                "{}:{}: `{}` uses `{}`, which ARCHITECTURE.md does not allow",
                r.file, r.line, r.from, r.to
            )
        })
        .collect()
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Edges between sibling files of one module (`render/overlay` →
/// `render/raster`: `super::raster` or `crate::render::raster` in
/// `src/render/overlay.rs`); a `mod.rs` and its children are not siblings.
fn sibling_edges(refs: &[Reference]) -> BTreeMap<String, BTreeSet<String>> {
    let mut files: BTreeSet<Vec<String>> = BTreeSet::new();
    let mut sources = Vec::new();
    for r in refs {
        let rel = Path::new(r.file.strip_prefix("src/").unwrap());
        let is_mod = rel.file_name().is_some_and(|n| n == "mod.rs");
        sources.push((module_path(rel).1, is_mod));
    }
    for (path, _) in &sources {
        files.insert(path.clone());
    }
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (r, (path, is_mod)) in refs.iter().zip(&sources) {
        if *is_mod || path.len() < 2 || r.to != r.from {
            continue;
        }
        let parent = &path[..path.len() - 1];
        if r.target.len() > parent.len() && r.target[..parent.len()] == *parent {
            let sibling: Vec<String> = r.target[..=parent.len()].to_vec();
            if sibling != *path && files.contains(&sibling) {
                graph
                    .entry(path.join("/"))
                    .or_default()
                    .insert(sibling.join("/"));
            }
        }
    }
    graph
}

/// All references of `src/` and the nodes (top-level modules, `cli`, `main`).
fn scan() -> (Vec<Reference>, BTreeSet<String>) {
    let src = root().join("src");
    let roots = Roots::read(&src);
    let mut refs = Vec::new();
    let mut nodes = BTreeSet::new();
    for p in rust_files(&src) {
        let rel = p.strip_prefix(&src).unwrap();
        let (krate, path) = module_path(rel);
        let node = node_of(&krate, &path);
        if node == "lib" {
            continue; // the root that declares the modules
        }
        nodes.insert(node);
        let text = std::fs::read_to_string(&p).unwrap();
        refs.extend(references(rel, &text, &roots).unwrap_or_else(|e| panic!("{e}")));
    }
    (refs, nodes)
}

fn table() -> BTreeMap<String, BTreeSet<String>> {
    let doc = std::fs::read_to_string(root().join("ARCHITECTURE.md")).unwrap();
    allowed_table(&doc).unwrap_or_else(|e| panic!("ARCHITECTURE.md: {e}"))
}

#[test]
fn imports_follow_the_documented_order() {
    let (refs, nodes) = scan();
    let table = table();
    let listed: BTreeSet<String> = table.keys().cloned().collect();
    assert_eq!(
        listed, nodes,
        "the Allowed dependencies table must have one row per top-level module of src/"
    );
    for (m, uses) in &table {
        for u in uses {
            assert!(
                listed.contains(u),
                "`{m}` may use `{u}`, which is no module"
            );
            assert_ne!(m, u, "`{m}` lists itself");
        }
    }
    if let Some(cycle) = find_cycle(&table) {
        panic!(
            "the Allowed dependencies table allows a cycle: {}",
            cycle.join(" → ")
        );
    }
    let bad = violations(&refs, &table);
    assert!(
        bad.is_empty(),
        "imports against ARCHITECTURE.md:\n{}",
        bad.join("\n")
    );
    // Not vacuous: the scan sees the pipeline's real edges.
    let edges: BTreeSet<(&str, &str)> = refs
        .iter()
        .map(|r| (r.from.as_str(), r.to.as_str()))
        .collect();
    for e in [
        ("skeleton", "mesh"),
        ("deform", "skeleton"),
        ("sequence", "scene"),
        ("output", "mesh"),
        ("cli", "sequence"),
    ] {
        assert!(edges.contains(&e), "the scan missed {e:?}: {edges:?}");
    }
}

#[test]
fn files_of_a_module_import_no_circle() {
    let (refs, _) = scan();
    let graph = sibling_edges(&refs);
    assert!(
        graph.contains_key("render/raster"),
        "the scan missed render/raster's imports: {graph:?}"
    );
    if let Some(cycle) = find_cycle(&graph) {
        panic!("files import each other in a circle: {}", cycle.join(" → "));
    }
}

#[test]
fn unused_allowances_are_reported() {
    // Not a failure (a module may stop using another), but visible with
    // `--nocapture` so the table can be tightened.
    let (refs, _) = scan();
    let used: BTreeSet<(String, String)> = refs.into_iter().map(|r| (r.from, r.to)).collect();
    for (m, uses) in table() {
        for u in uses {
            if !used.contains(&(m.clone(), u.clone())) {
                println!("`{m}` may use `{u}` but does not");
            }
        }
    }
}

#[test]
fn the_extractor_sees_every_form_and_nothing_else() {
    let roots = Roots {
        lib: [
            "curve", "deform", "limits", "mesh", "output", "render", "sandbox", "scene",
        ]
        .iter()
        .map(|m| (m.to_string(), m.to_string()))
        .chain([("Error".to_string(), "error".to_string())])
        .collect(),
        bin: [("cli".to_string(), "cli".to_string())]
            .into_iter()
            .collect(),
    };
    let snippet = r####"
//! A doc test: use crate::render::Camera;
use super::TriMesh;
use crate::output::atomic;
use crate::{curve::polyline, limits::{self, MAX_VERTICES}, mesh::Weld};
/* a block comment: crate::scene /* nested */ crate::scene */
fn f<'a>(x: &'a str) -> char {
    let _ = crate::sandbox::Sandbox::new();
    let _ = "crate::scene::Scene";
    let _ = r#"crate::scene "quoted" "#;
    let _: crate::Error;
    '{'
}
mod tests {
    use super::*;
    use super::super::deform::Stays;
    use super::super::super::deform::Rig;
}
"####;
    let refs = references(Path::new("mesh/io.rs"), snippet, &roots).unwrap();
    let got: Vec<(&str, usize)> = refs
        .iter()
        .filter(|r| r.to != r.from)
        .map(|r| (r.to.as_str(), r.line))
        .collect();
    assert_eq!(
        got,
        [
            ("output", 4),
            ("curve", 5),
            ("limits", 5),
            ("sandbox", 8),
            ("error", 11),
            ("deform", 17)
        ]
    );
    assert!(refs
        .iter()
        .all(|r| r.from == "mesh" && r.file == "src/mesh/io.rs"));
    let inside: Vec<Vec<&str>> = refs
        .iter()
        .filter(|r| r.to == r.from)
        .map(|r| r.target.iter().map(String::as_str).collect())
        .collect();
    assert_eq!(
        inside,
        [
            vec!["mesh", "TriMesh"],
            vec!["mesh", "Weld"],
            vec!["mesh", "deform", "Stays"]
        ]
    );
    let graph = sibling_edges(&refs);
    assert!(graph.is_empty(), "{graph:?}");
    // Sibling files: super::raster in render/overlay.rs, crate::render::overlay in raster.rs.
    let a = references(
        Path::new("render/overlay.rs"),
        "use super::raster::Proj;",
        &roots,
    )
    .unwrap();
    let b = references(
        Path::new("render/raster.rs"),
        "fn f() { crate::render::overlay::g() }",
        &roots,
    )
    .unwrap();
    let graph = sibling_edges(&[a, b].concat());
    assert!(find_cycle(&graph).is_some(), "{graph:?}");

    // In a mod.rs, `super` is the crate root; in the binary, the library is `tubemorph`.
    let refs = references(
        Path::new("render/mod.rs"),
        "use super::limits::X;\n",
        &roots,
    )
    .unwrap();
    assert_eq!(
        (refs[0].to.as_str(), &refs[0].target[..]),
        ("limits", &["limits".to_string(), "X".to_string()][..])
    );
    let bin = "use tubemorph::scene::Scene;\nuse crate::cli::Args;\nfn main() { cli::main() }\n";
    let refs = references(Path::new("main.rs"), bin, &roots).unwrap();
    let got: Vec<(&str, &str)> = refs
        .iter()
        .map(|r| (r.from.as_str(), r.to.as_str()))
        .collect();
    assert_eq!(got, [("main", "scene"), ("main", "cli"), ("main", "cli")]);
    // An unknown root name is an error, not silence.
    assert!(references(Path::new("mesh/io.rs"), "use crate::nowhere::X;", &roots).is_err());
}

#[test]
fn a_wrong_way_import_fails() {
    // What the real check does with `use crate::output` added to src/mesh.
    let roots = Roots::read(&root().join("src"));
    let refs = references(
        Path::new("mesh/io.rs"),
        "use crate::output::gltf;\nfn f() { crate::sandbox::x() }\n",
        &roots,
    )
    .unwrap();
    let bad = violations(&refs, &table());
    assert_eq!(bad.len(), 1, "{bad:?}");
    assert!(
        bad[0].starts_with("src/mesh/io.rs:1: `mesh` uses `output`"),
        "{bad:?}"
    );

    let mut cyclic = table();
    cyclic.get_mut("mesh").unwrap().insert("output".into());
    assert!(find_cycle(&cyclic).is_some());
}

#[test]
fn the_table_is_read_from_markdown() {
    let doc = "# T\n\n## Allowed dependencies\n\n| module | may use |\n|---|---|\n\
               | `util` | — |\n| `mesh/` | `util`, `curve` |\n\n## Next\n| `x` | `y` |\n";
    let t = allowed_table(doc).unwrap();
    assert_eq!(t.len(), 2);
    assert!(t["util"].is_empty());
    assert_eq!(
        t["mesh"],
        ["curve", "util"].iter().map(|s| s.to_string()).collect()
    );
    assert!(allowed_table("# nothing\n").is_err());
}

/// Struct literals `TriMesh { … }` in `text` (comments and strings
/// stripped), outside its own definition: `file:line` of each.
fn trimesh_literals(rel: &str, text: &str) -> Vec<String> {
    let code = strip(text);
    let mut out = Vec::new();
    for (k, line) in code.lines().enumerate() {
        let mut rest = line;
        while let Some(at) = rest.find("TriMesh {") {
            let before = rest[..at].trim_end();
            let head = before.ends_with("struct")
                || before.ends_with("impl")
                || before.ends_with("for")
                || before.ends_with("->");
            let word = at > 0 && rest[..at].ends_with(|c: char| c.is_alphanumeric() || c == '_');
            if !head && !word {
                out.push(format!("{rel}:{}", k + 1));
            }
            rest = &rest[at + "TriMesh {".len()..];
        }
    }
    out
}

#[test]
fn a_trimesh_is_built_only_by_its_constructors() {
    // ARCHITECTURE.md: "a `TriMesh` is built only by `TriMesh::new` or by
    // `TriMesh::from_valid`"; only `src/mesh/mod.rs` writes the literal.
    let src = root().join("src");
    let mut found = Vec::new();
    for p in rust_files(&src) {
        let rel = p.strip_prefix(&src).unwrap().to_string_lossy().into_owned();
        if rel == "mesh/mod.rs" {
            continue;
        }
        found.extend(trimesh_literals(
            &rel,
            &std::fs::read_to_string(&p).unwrap(),
        ));
    }
    assert!(
        found.is_empty(),
        "TriMesh literals outside mesh/mod.rs: {found:?}"
    );
    // The check itself sees a literal, and not the definition, a return
    // type or a comment.
    let sample = "impl TriMesh {\n}\nfn f() -> TriMesh {\n    TriMesh { positions, triangles }\n}\n// TriMesh { x }\nstruct TriMesh {\n";
    assert_eq!(trimesh_literals("x.rs", sample), vec!["x.rs:4".to_string()]);
}
