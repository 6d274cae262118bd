//! ARCHITECTURE.md names every workspace member and top-level folder, so it cannot drift.

use std::path::Path;

#[test]
fn architecture_names_every_member_and_top_level_folder() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let doc = std::fs::read_to_string(root.join("ARCHITECTURE.md")).unwrap();
    let manifest = std::fs::read_to_string(root.join("Cargo.toml")).unwrap();
    let members_line = manifest
        .lines()
        .find(|l| l.trim_start().starts_with("members"))
        .unwrap();
    let members: Vec<&str> = members_line.split('"').skip(1).step_by(2).collect();
    assert!(members.len() >= 4);
    for m in members {
        assert!(
            doc.contains(&format!("`{m}/`")),
            "ARCHITECTURE.md does not describe workspace member `{m}/`"
        );
    }
    for e in std::fs::read_dir(root).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let ignored = name.starts_with('.') && name != ".ci" || name == "target";
        if e.path().is_dir() && !ignored {
            assert!(
                doc.contains(&format!("`{name}/`")),
                "ARCHITECTURE.md does not describe top-level folder `{name}/`"
            );
        }
    }
}

#[test]
fn every_rust_file_says_what_it_is_for() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut stack = vec![root.to_path_buf()];
    let mut missing = Vec::new();
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            let name = e.file_name().to_string_lossy().into_owned();
            if p.is_dir() {
                if !name.starts_with('.') && name != "target" && name != "snapshots" {
                    stack.push(p);
                }
            } else if name.ends_with(".rs") {
                let text = std::fs::read_to_string(&p).unwrap_or_default();
                if !text.trim_start().starts_with("//!") {
                    missing.push(p.strip_prefix(root).unwrap().display().to_string());
                }
            }
        }
    }
    missing.sort();
    assert!(
        missing.is_empty(),
        "files without a leading //! line: {missing:?}"
    );
}
