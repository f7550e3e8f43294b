//! The layers of `src/lib.rs` are true: every top-level module uses (`crate::…` outside comments)
//! only the modules listed above it in the crate docs' layout list.

use std::collections::BTreeSet;
use std::path::Path;

/// The modules in the order of the crate docs' list (`//! * [`name`]…`).
fn layers() -> Vec<String> {
    let lib =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/lib.rs")).unwrap();
    lib.lines()
        .filter_map(|l| l.strip_prefix("//! * [`"))
        .map(|l| l.split('`').next().unwrap().to_owned())
        .collect()
}

/// The `.rs` files of a folder, recursively.
fn sources(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The code of a file without its comments (line comments and doc comments).
fn code(text: &str) -> String {
    text.lines()
        .map(|l| match l.find("//") {
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The top-level modules that `crate::` paths in `code` name, `crate::{a, b::c}` included.
fn used_modules(code: &str) -> BTreeSet<String> {
    let mut used = BTreeSet::new();
    let ident = |s: &str| -> String {
        s.trim_start()
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect()
    };
    for (at, _) in code.match_indices("crate::") {
        let rest = &code[at + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let end = group.find('}').unwrap_or(group.len());
            used.extend(group[..end].split(',').map(ident).filter(|s| !s.is_empty()));
        } else {
            used.insert(ident(rest));
        }
    }
    used
}

#[test]
fn the_layer_list_names_every_module_once() {
    let layers = layers();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut modules: Vec<String> = std::fs::read_dir(&src)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir() && p.join("mod.rs").is_file())
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    modules.sort();
    let mut listed = layers.clone();
    listed.sort();
    assert_eq!(listed, modules, "src/lib.rs's layout list");
}

#[test]
fn every_module_uses_only_the_layers_above_it() {
    let layers = layers();
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut violations = Vec::new();
    for (k, module) in layers.iter().enumerate() {
        let mut files = Vec::new();
        sources(&src.join(module), &mut files);
        for f in files {
            let text = std::fs::read_to_string(&f).unwrap();
            for used in used_modules(&code(&text)) {
                let Some(j) = layers.iter().position(|m| *m == used) else {
                    continue; // `crate::Foo` of a type re-exported at the root, if any
                };
                if j > k {
                    violations.push(format!("{} uses `{used}` (below `{module}`)", f.display()));
                }
            }
        }
    }
    assert!(violations.is_empty(), "{}", violations.join("\n"));
}

#[test]
fn the_scanner_sees_grouped_and_plain_paths_but_not_comments() {
    let text =
        "use crate::{model::NX, sim};\n// crate::jobs\nlet x = crate::ocp::f(); /// crate::bench";
    let used = used_modules(&code(text));
    let expect: BTreeSet<String> = ["model", "ocp", "sim"].map(String::from).into();
    assert_eq!(used, expect);
}
