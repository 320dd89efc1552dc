//! The import graph of every crate in the repository (`sdk/`, `host/`, `plugins/*`,
//! `examples/*`, `tests/`): no cycle among a crate's files, nor among the entries (modules:
//! a file, or a folder with its `mod.rs` or its `name.rs`) of any of its folders.
//!
//! A crate's module tree is read from its `lib.rs` / `main.rs` and the `mod` items (a
//! `#[path]` attribute is refused, so no file can be missed). Every path in a file is resolved:
//! `use` trees, paths in code, types and patterns, and paths inside macro calls, starting at
//! `crate::`, `super::`, `self::`, a child module, or a module that a `use` brought into scope.
//! A name that a `use` brought into a module stands for the module that defines it, and a
//! `pub use` only hands names on: a `lib.rs` or `mod.rs` re-exporting its children's items is
//! not thereby importing them. `mod` items build the tree and are no imports either, nor is a
//! module's use of its own submodules (a `mod.rs` calling its children): what counts is an
//! import between peers and from a submodule up to its ancestors. Comments,
//! doc links, strings and visibilities (`pub(crate)`) are not imports (syn parses them as what
//! they are). Code under `#[cfg(test)]` is left out: a test may reach across layers.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::{Path, PathBuf};

use proc_macro2::{TokenStream, TokenTree};
use syn::visit::Visit;

/// Cycles known and left open, each as its sorted members (see `cycles` for the naming). A
/// cycle found and not listed fails the test, and so does a listed one no longer found, so the
/// list stays what the tree is.
const OPEN_CYCLES: &[&[&str]] = &[];

/// A module path from the crate root (`["io", "journal"]`); the root is `[]`.
type ModulePath = Vec<String>;

/// One crate (one root file) read: where each module is, and every path its files name.
#[derive(Default)]
struct CrateGraph {
    /// Module → the file it is written in.
    modules: BTreeMap<ModulePath, PathBuf>,
    /// `(module, name) → path`: what a `use` brought into a module's scope under `name`.
    aliases: HashMap<(ModulePath, String), Vec<String>>,
    /// `(module the path is written in, the path's segments)`.
    paths: Vec<(ModulePath, Vec<String>)>,
}

/// File → file → the names the first takes from the second.
type Edges = BTreeMap<String, BTreeMap<String, BTreeSet<String>>>;

/// A cycle: its members and, for each edge between them, the names that tie it.
#[derive(Debug)]
struct Cycle {
    /// `files`, or the folder whose entries form the cycle.
    level: String,
    members: Vec<String>,
    ties: Vec<String>,
}

impl std::fmt::Display for Cycle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "cycle ({}): {}", self.level, self.members.join(", "))?;
        for tie in &self.ties {
            writeln!(f, "    {tie}")?;
        }
        Ok(())
    }
}

fn has_cfg_test(attrs: &[syn::Attribute]) -> bool {
    attrs.iter().any(|a| {
        a.path().is_ident("cfg")
            && a.meta
                .require_list()
                .is_ok_and(|l| l.tokens.to_string().trim() == "test")
    })
}

fn item_attrs(item: &syn::Item) -> &[syn::Attribute] {
    use syn::Item;
    match item {
        Item::Const(i) => &i.attrs,
        Item::Enum(i) => &i.attrs,
        Item::ExternCrate(i) => &i.attrs,
        Item::Fn(i) => &i.attrs,
        Item::ForeignMod(i) => &i.attrs,
        Item::Impl(i) => &i.attrs,
        Item::Macro(i) => &i.attrs,
        Item::Mod(i) => &i.attrs,
        Item::Static(i) => &i.attrs,
        Item::Struct(i) => &i.attrs,
        Item::Trait(i) => &i.attrs,
        Item::TraitAlias(i) => &i.attrs,
        Item::Type(i) => &i.attrs,
        Item::Union(i) => &i.attrs,
        Item::Use(i) => &i.attrs,
        _ => &[],
    }
}

/// Walks one file's syntax tree: modules declared, `use` trees and every other path.
struct FileVisitor<'g> {
    graph: &'g mut CrateGraph,
    file: PathBuf,
    /// Folder of the files of this file's child modules.
    child_dir: PathBuf,
    module: ModulePath,
    /// `mod name;` items: (module, its folder of children candidates).
    declared: Vec<(ModulePath, PathBuf)>,
    /// Inside a `pub use`: names handed on, not taken.
    reexport: bool,
    error: Option<String>,
}

impl FileVisitor<'_> {
    fn use_tree(&mut self, prefix: &mut Vec<String>, tree: &syn::UseTree) {
        match tree {
            syn::UseTree::Path(p) => {
                prefix.push(p.ident.to_string());
                self.use_tree(prefix, &p.tree);
                prefix.pop();
            }
            syn::UseTree::Name(n) => {
                let name = n.ident.to_string();
                let mut path = prefix.clone();
                let alias = if name == "self" {
                    prefix.last().cloned().unwrap_or_default()
                } else {
                    path.push(name.clone());
                    name
                };
                self.used(alias, path);
            }
            syn::UseTree::Rename(r) => {
                let mut path = prefix.clone();
                path.push(r.ident.to_string());
                self.used(r.rename.to_string(), path);
            }
            syn::UseTree::Glob(_) if !self.reexport => {
                let mut path = prefix.clone();
                path.push("*".into());
                self.graph.paths.push((self.module.clone(), path));
            }
            syn::UseTree::Group(g) => {
                for t in &g.items {
                    self.use_tree(prefix, t);
                }
            }
            syn::UseTree::Glob(_) => {}
        }
    }

    fn used(&mut self, alias: String, path: Vec<String>) {
        self.graph
            .aliases
            .insert((self.module.clone(), alias), path.clone());
        if !self.reexport {
            self.graph.paths.push((self.module.clone(), path));
        }
    }

    /// Paths inside a macro call's tokens: `a :: b :: c` runs (not `$crate::…`).
    fn tokens(&mut self, tokens: TokenStream) {
        let trees: Vec<TokenTree> = tokens.into_iter().collect();
        let mut i = 0;
        while i < trees.len() {
            match &trees[i] {
                TokenTree::Group(g) => self.tokens(g.stream()),
                TokenTree::Ident(first)
                    if !(i > 0
                        && matches!(&trees[i - 1], TokenTree::Punct(p) if p.as_char() == '$')) =>
                {
                    let mut path = vec![first.to_string()];
                    while let (
                        Some(TokenTree::Punct(a)),
                        Some(TokenTree::Punct(b)),
                        Some(TokenTree::Ident(next)),
                    ) = (trees.get(i + 1), trees.get(i + 2), trees.get(i + 3))
                    {
                        if a.as_char() != ':' || b.as_char() != ':' {
                            break;
                        }
                        path.push(next.to_string());
                        i += 3;
                    }
                    if path.len() > 1 {
                        self.graph.paths.push((self.module.clone(), path));
                    }
                }
                _ => {}
            }
            i += 1;
        }
    }
}

impl<'ast> Visit<'ast> for FileVisitor<'_> {
    fn visit_item(&mut self, item: &'ast syn::Item) {
        if !has_cfg_test(item_attrs(item)) {
            syn::visit::visit_item(self, item);
        }
    }

    fn visit_item_mod(&mut self, m: &'ast syn::ItemMod) {
        if m.attrs.iter().any(|a| a.path().is_ident("path")) {
            self.error = Some(format!(
                "{}: `mod {}` has a #[path] attribute, which this test does not follow",
                self.file.display(),
                m.ident
            ));
            return;
        }
        let mut module = self.module.clone();
        module.push(m.ident.to_string());
        match &m.content {
            None => self.declared.push((module, self.child_dir.clone())),
            Some((_, items)) => {
                self.graph.modules.insert(module.clone(), self.file.clone());
                let outer = std::mem::replace(&mut self.module, module);
                let dir = self.child_dir.clone();
                self.child_dir = dir.join(m.ident.to_string());
                for item in items {
                    self.visit_item(item);
                }
                self.child_dir = dir;
                self.module = outer;
            }
        }
    }

    fn visit_item_use(&mut self, u: &'ast syn::ItemUse) {
        self.reexport = !matches!(u.vis, syn::Visibility::Inherited);
        self.use_tree(&mut Vec::new(), &u.tree);
        self.reexport = false;
    }

    // `pub(crate)`, `pub(super)`, `pub(in …)` name where an item is seen, not an import.
    fn visit_visibility(&mut self, _: &'ast syn::Visibility) {}

    fn visit_path(&mut self, path: &'ast syn::Path) {
        if path.leading_colon.is_none() {
            let segments = path.segments.iter().map(|s| s.ident.to_string()).collect();
            self.graph.paths.push((self.module.clone(), segments));
        }
        syn::visit::visit_path(self, path);
    }

    fn visit_macro(&mut self, m: &'ast syn::Macro) {
        self.visit_path(&m.path);
        self.tokens(m.tokens.clone());
    }

    // Attributes (doc comments and their links, derives, serde settings) import nothing.
    fn visit_attribute(&mut self, _: &'ast syn::Attribute) {}
}

/// Reads the crate whose root file is `root`; file names are given relative to `base`.
fn read_crate(root: &Path, base: &Path) -> Result<CrateGraph, String> {
    let mut graph = CrateGraph::default();
    let mut pending = vec![(
        Vec::new(),
        root.to_path_buf(),
        root.parent().unwrap().to_path_buf(),
    )];
    while let Some((module, file, child_dir)) = pending.pop() {
        let text =
            std::fs::read_to_string(&file).map_err(|e| format!("{}: {e}", file.display()))?;
        let ast = syn::parse_file(&text).map_err(|e| format!("{}: {e}", file.display()))?;
        let name = file.strip_prefix(base).unwrap_or(&file).to_path_buf();
        graph.modules.insert(module.clone(), name.clone());
        let mut visitor = FileVisitor {
            graph: &mut graph,
            file: name,
            child_dir,
            module,
            declared: Vec::new(),
            reexport: false,
            error: None,
        };
        visitor.visit_file(&ast);
        if let Some(e) = visitor.error {
            return Err(e);
        }
        for (module, dir) in visitor.declared {
            let leaf = module.last().unwrap().clone();
            let flat = dir.join(format!("{leaf}.rs"));
            let nested = dir.join(&leaf).join("mod.rs");
            match (flat.is_file(), nested.is_file()) {
                (true, false) => pending.push((module, flat, dir.join(&leaf))),
                (false, true) => pending.push((module, nested, dir.join(&leaf))),
                _ => {
                    return Err(format!(
                        "module {}: expected exactly one of {} and {}",
                        module.join("::"),
                        flat.display(),
                        nested.display()
                    ));
                }
            }
        }
    }
    Ok(graph)
}

impl CrateGraph {
    /// The module a path starts from, and the segments left: `crate`, `super`, `self`, a
    /// child module or a module a `use` named.
    fn start<'p>(
        &self,
        module: &[String],
        path: &'p [String],
        depth: usize,
    ) -> Option<(ModulePath, &'p [String])> {
        let first = path.first()?;
        match first.as_str() {
            "crate" => Some((Vec::new(), &path[1..])),
            "self" => Some((module.to_vec(), &path[1..])),
            "super" => {
                let mut base = module.to_vec();
                let mut rest = path;
                while rest.first().is_some_and(|s| s == "super") {
                    base.pop()?;
                    rest = &rest[1..];
                }
                Some((base, rest))
            }
            _ => {
                let mut child = module.to_vec();
                child.push(first.clone());
                if self.modules.contains_key(&child) {
                    return Some((module.to_vec(), path));
                }
                let target = self.aliases.get(&(module.to_vec(), first.clone()))?;
                if depth > 8 {
                    return None;
                }
                let (aliased, item) = self.resolve(module, target, depth + 1)?;
                item.is_none().then_some((aliased, &path[1..]))
            }
        }
    }

    /// The module a path lands in and the item it names there (`None`: the path is the module).
    fn resolve(
        &self,
        module: &[String],
        path: &[String],
        depth: usize,
    ) -> Option<(ModulePath, Option<String>)> {
        let (mut at, rest) = self.start(module, path, depth)?;
        for segment in rest {
            at.push(segment.clone());
            if !self.modules.contains_key(&at) {
                at.pop();
                // A name a `use` brought here stands for where it is defined.
                if let Some(target) = self.aliases.get(&(at.clone(), segment.clone()))
                    && depth < 8
                    && let Some(defined) = self.resolve(&at, target, depth + 1)
                {
                    return Some(defined);
                }
                return Some((at, Some(segment.clone())));
            }
        }
        Some((at, None))
    }

    /// File → file edges, with the names taken.
    fn edges(&self) -> Edges {
        let mut edges = Edges::new();
        for (module, path) in &self.paths {
            let Some((target, item)) = self.resolve(module, path, 0) else {
                continue;
            };
            let (from, to) = (&self.modules[module], &self.modules[&target]);
            // A module using its own submodules is what it is made of, not an import between
            // peers (`mod.rs` calling its children, which take shared names from `super`).
            if from == to || (target.len() > module.len() && target.starts_with(module)) {
                continue;
            }
            let name =
                item.unwrap_or_else(|| target.last().cloned().unwrap_or_else(|| "crate".into()));
            edges
                .entry(from.display().to_string())
                .or_default()
                .entry(to.display().to_string())
                .or_default()
                .insert(name);
        }
        edges
    }
}

/// Strongly connected components of more than one node (Tarjan).
fn components(
    nodes: &BTreeSet<String>,
    next: &BTreeMap<String, BTreeSet<String>>,
) -> Vec<Vec<String>> {
    struct State<'a> {
        next: &'a BTreeMap<String, BTreeSet<String>>,
        index: HashMap<&'a str, usize>,
        low: HashMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on_stack: BTreeSet<&'a str>,
        out: Vec<Vec<String>>,
    }
    fn visit<'a>(s: &mut State<'a>, v: &'a str) {
        let i = s.index.len();
        s.index.insert(v, i);
        s.low.insert(v, i);
        s.stack.push(v);
        s.on_stack.insert(v);
        let next = s.next;
        for w in next.get(v).into_iter().flatten() {
            if !s.index.contains_key(w.as_str()) {
                visit(s, w);
                let low = s.low[v].min(s.low[w.as_str()]);
                s.low.insert(v, low);
            } else if s.on_stack.contains(w.as_str()) {
                let low = s.low[v].min(s.index[w.as_str()]);
                s.low.insert(v, low);
            }
        }
        if s.low[v] == s.index[v] {
            let mut members = Vec::new();
            while let Some(w) = s.stack.pop() {
                s.on_stack.remove(w);
                members.push(w.to_string());
                if w == v {
                    break;
                }
            }
            if members.len() > 1 {
                members.sort();
                s.out.push(members);
            }
        }
    }
    let mut s = State {
        next,
        index: HashMap::new(),
        low: HashMap::new(),
        stack: Vec::new(),
        on_stack: BTreeSet::new(),
        out: Vec::new(),
    };
    for v in nodes {
        if !s.index.contains_key(v.as_str()) {
            visit(&mut s, v);
        }
    }
    s.out
}

/// The entry of `folder` a file belongs to: `folder/x` for `folder/x.rs` and everything under
/// `folder/x/` (one module); `None` when the file is not under `folder`.
fn entry_of(folder: &Path, file: &Path) -> Option<String> {
    let first = file.strip_prefix(folder).ok()?.components().next()?;
    let name = first.as_os_str().to_string_lossy();
    let module = name.strip_suffix(".rs").unwrap_or(&name);
    Some(folder.join(module).display().to_string())
}

/// The cycles among `edges`' nodes when each is mapped by `node` (a `None` leaves the edge
/// out), with the file-to-file edges that tie each.
fn cycles_of(level: &str, edges: &Edges, node: impl Fn(&str) -> Option<String>) -> Vec<Cycle> {
    let mut next: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut nodes = BTreeSet::new();
    let mut ties: Vec<(String, String, String)> = Vec::new();
    for (from, targets) in edges {
        for (to, names) in targets {
            let (Some(a), Some(b)) = (node(from), node(to)) else {
                continue;
            };
            if a == b {
                continue;
            }
            nodes.insert(a.clone());
            nodes.insert(b.clone());
            next.entry(a.clone()).or_default().insert(b.clone());
            let names: Vec<&str> = names.iter().map(String::as_str).collect();
            ties.push((a, b, format!("{from} -> {to}: {}", names.join(", "))));
        }
    }
    components(&nodes, &next)
        .into_iter()
        .map(|members| Cycle {
            level: level.to_string(),
            ties: ties
                .iter()
                .filter(|(a, b, _)| members.contains(a) && members.contains(b))
                .map(|(_, _, t)| t.clone())
                .collect(),
            members,
        })
        .collect()
}

/// Every cycle of one crate: among its files, and among the entries of each of its folders.
fn cycles(edges: &Edges) -> Vec<Cycle> {
    let mut out = cycles_of("files", edges, |f| Some(f.to_string()));
    let mut folders = BTreeSet::new();
    for file in edges.keys().chain(edges.values().flat_map(|t| t.keys())) {
        folders.extend(Path::new(file).ancestors().skip(1).map(Path::to_path_buf));
    }
    for folder in folders {
        // Only the deepest common folder of an edge sees it as an edge between two entries.
        let level = format!("folder {}/", folder.display());
        out.extend(cycles_of(&level, edges, |f| {
            entry_of(&folder, Path::new(f))
        }));
    }
    out
}

/// The crate roots of the repository: `lib.rs`, `main.rs` and `bin/*.rs` of every package's
/// `src/`.
fn crate_roots(repo: &Path) -> Vec<PathBuf> {
    let mut packages = vec![repo.join("sdk"), repo.join("host"), repo.join("tests")];
    for group in ["plugins", "examples"] {
        let mut found: Vec<PathBuf> = std::fs::read_dir(repo.join(group))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.join("Cargo.toml").is_file())
            .collect();
        found.sort();
        packages.extend(found);
    }
    let mut roots = Vec::new();
    for package in packages {
        let src = package.join("src");
        for root in ["lib.rs", "main.rs"] {
            if src.join(root).is_file() {
                roots.push(src.join(root));
            }
        }
        if let Ok(bins) = std::fs::read_dir(src.join("bin")) {
            roots.extend(
                bins.map(|e| e.unwrap().path())
                    .filter(|p| p.extension().is_some_and(|e| e == "rs")),
            );
        }
    }
    roots
}

fn repository_cycles() -> (Vec<Cycle>, usize) {
    let repo = robcal_tests::workspace_root();
    let mut all = Vec::new();
    let mut edge_count = 0;
    for root in crate_roots(&repo) {
        let graph = read_crate(&root, &repo).unwrap_or_else(|e| panic!("{e}"));
        let edges = graph.edges();
        edge_count += edges.values().map(BTreeMap::len).sum::<usize>();
        all.extend(cycles(&edges));
    }
    (all, edge_count)
}

#[test]
fn no_import_cycle_in_any_crate_at_file_or_folder_level() {
    let (found, edges) = repository_cycles();
    assert!(
        edges > 300,
        "only {edges} file-to-file imports seen in the whole repository"
    );
    let open: BTreeSet<Vec<String>> = OPEN_CYCLES
        .iter()
        .map(|c| c.iter().map(|s| s.to_string()).collect())
        .collect();
    let new: Vec<String> = found
        .iter()
        .filter(|c| !open.contains(&c.members))
        .map(Cycle::to_string)
        .collect();
    assert!(new.is_empty(), "import cycles:\n{}", new.join("\n"));
    let seen: BTreeSet<&Vec<String>> = found.iter().map(|c| &c.members).collect();
    let closed: Vec<&Vec<String>> = open.iter().filter(|c| !seen.contains(c)).collect();
    assert!(
        closed.is_empty(),
        "listed in OPEN_CYCLES but no longer a cycle (remove them): {closed:?}"
    );
    for c in found.iter().filter(|c| open.contains(&c.members)) {
        eprintln!("open (listed in OPEN_CYCLES): {c}");
    }
}

/// Imports the host is known to have, each written a different way, are seen.
#[test]
fn the_host_s_imports_are_seen() {
    let repo = robcal_tests::workspace_root();
    let graph = read_crate(&repo.join("host/src/lib.rs"), &repo).unwrap();
    let edges = graph.edges();
    let has = |from: &str, to: &str, name: &str| {
        edges
            .get(from)
            .and_then(|t| t.get(to))
            .is_some_and(|n| n.contains(name))
    };
    // `use crate::pipeline::{…}` in a command.
    assert!(
        has(
            "host/src/cmd/run.rs",
            "host/src/pipeline/mod.rs",
            "run_job_observed"
        ),
        "{:?}",
        edges.get("host/src/cmd/run.rs")
    );
    // `super::` from a child up to its parent.
    assert!(
        has(
            "host/src/plan/pool.rs",
            "host/src/plan/mod.rs",
            "PlanningIk"
        ),
        "{:?}",
        edges.get("host/src/plan/pool.rs")
    );
    // A sibling through `super::` and the parent's re-export, to where it is defined.
    assert!(has(
        "host/src/plan/pool.rs",
        "host/src/plan/feasibility.rs",
        "Feasibility"
    ));
    // The binary's crate is its own: main.rs reaches the library by its crate name only.
    let main = read_crate(&repo.join("host/src/main.rs"), &repo).unwrap();
    assert!(main.edges().is_empty());
}

/// The parser on a small tree whose imports are known: a file cycle through `use` groups,
/// `super::` in code, a module brought in by `use … as` and a path inside a macro call;
/// imports in comments, strings and `#[cfg(test)]` code are not seen.
#[test]
fn a_synthetic_tree_s_cycles_are_found_and_named() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("src");
    let files = [
        (
            "lib.rs",
            "mod a;\nmod b;\npub mod c;\nmod e;\nmod f;\nmod g;\nmod h;\nmod i;\n#[cfg(test)]\nmod t;\npub use h::H;\npub const K: u8 = 1;\n",
        ),
        (
            "a.rs",
            "use crate::b::{self, Beta};\nuse crate::c as gamma;\n// use crate::g::G;\npub fn f() { let _ = \"crate::h::H\"; gamma::h(); }\n",
        ),
        ("b.rs", "pub struct Beta;\npub fn g() { super::a::f(); }\n"),
        (
            "c/mod.rs",
            "mod d;\nmod x;\npub struct C;\npub fn h() { let _ = format!(\"{}\", crate::b::Beta); d::D; x::X; }\n",
        ),
        ("c/x.rs", "pub struct X(super::C);\n"),
        ("c/d.rs", "pub struct D;\npub fn k() { crate::a::f() }\n"),
        (
            "e.rs",
            "pub fn e() {}\n#[cfg(test)]\nmod tests { use crate::f::F; }\n",
        ),
        ("f.rs", "pub struct F;\nuse crate::e::e;\n"),
        ("g.rs", "/// See [`crate::h::H`].\npub struct G;\n"),
        (
            "h.rs",
            "pub struct H(crate::g::G);\npub(crate) const L: u8 = crate::K;\n",
        ),
        ("i.rs", "pub fn i(_: crate::H) {}\n"),
        ("t.rs", "use crate::h::H;\n"),
    ];
    for (name, text) in files {
        let path = src.join(name);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, text).unwrap();
    }
    let graph = read_crate(&src.join("lib.rs"), dir.path()).unwrap();
    let edges = graph.edges();
    let names = |from: &str, to: &str| edges.get(from).and_then(|t| t.get(to)).cloned();
    // Through the re-export to where `H` is defined; `lib.rs` itself imports nothing.
    assert_eq!(
        names("src/i.rs", "src/h.rs"),
        Some(BTreeSet::from(["H".to_string()]))
    );
    assert_eq!(
        names("src/h.rs", "src/lib.rs"),
        Some(BTreeSet::from(["K".to_string()]))
    );
    assert!(
        !edges.contains_key("src/lib.rs"),
        "{:?}",
        edges.get("src/lib.rs")
    );
    let found = cycles(&edges);
    let text: Vec<String> = found.iter().map(Cycle::to_string).collect();
    let members: Vec<(&str, Vec<&str>)> = found
        .iter()
        .map(|c| {
            (
                c.level.as_str(),
                c.members.iter().map(String::as_str).collect(),
            )
        })
        .collect();
    assert_eq!(
        members,
        [
            ("files", vec!["src/a.rs", "src/b.rs", "src/c/mod.rs"]),
            ("folder src/", vec!["src/a", "src/b", "src/c"]),
        ],
        "{text:?}"
    );
    let files = &found[0].ties;
    for tie in [
        "src/a.rs -> src/b.rs: Beta, b",
        "src/b.rs -> src/a.rs: f",
        "src/a.rs -> src/c/mod.rs: c, h",
        "src/c/mod.rs -> src/b.rs: Beta",
    ] {
        assert!(files.iter().any(|t| t == tie), "{tie} not in {files:?}");
    }
    assert_eq!(files.len(), 4, "{files:?}");
    // Up from a submodule is an import; down into one is what the parent is made of.
    assert!(names("src/c/x.rs", "src/c/mod.rs").is_some());
    assert!(
        names("src/c/mod.rs", "src/c/x.rs").is_none()
            && names("src/c/mod.rs", "src/c/d.rs").is_none()
    );
    assert!(names("src/c/d.rs", "src/a.rs").is_some());
}

#[test]
fn a_module_file_moved_by_path_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("src");
    std::fs::create_dir_all(&src).unwrap();
    std::fs::write(src.join("lib.rs"), "#[path = \"x.rs\"]\nmod y;\n").unwrap();
    let err = read_crate(&src.join("lib.rs"), dir.path()).err().unwrap();
    assert!(err.contains("#[path]") && err.contains("mod y"), "{err}");
}
