//! The runtime's own reader of tract NNEF archives (`awda-run convert` writes them).
//!
//! tract-nnef's reader registers every tract-core operator's loader and a model
//! transform that builds the full reader, so a binary that links it keeps all of
//! tract-core whatever one model uses. This reader knows only the operators the
//! project's models are converted to ([`build::KNOWN`]) and wires them with tract-core
//! directly, which lets the deploy build drop the rest (docs/BENCHMARKS.md, "The deploy
//! build"). A test checks that it gives tract-nnef's outputs bit for bit on the shipped
//! models.

pub mod build;
pub mod syntax;
pub mod tensor;

use std::collections::HashMap;
use std::io::Read;
use std::path::Path;
use tract_core::internal::*;

/// Reads an archive (`.nnef.tar`) or an unpacked folder into a typed model.
pub fn read(path: &Path) -> TractResult<TypedModel> {
    let files = if path.is_dir() {
        folder(path)?
    } else {
        archive(path)?
    };
    let mut graph = None;
    let mut tensors = HashMap::new();
    for (name, bytes) in files {
        if name == "graph.nnef" {
            graph = Some(String::from_utf8(bytes).context("graph.nnef is not UTF-8 text")?);
        } else if let Some(label) = name.strip_suffix(".dat") {
            let t = tensor::read(&bytes).with_context(|| format!("tensor file {name}"))?;
            tensors.insert(label.to_string(), t.into_arc_tensor());
        }
    }
    let text = graph.context("no graph.nnef in the archive")?;
    let graph = syntax::parse(&text).map_err(|e| anyhow!("{e}"))?;
    build::build(&graph, &tensors)
}

/// Every regular file of a tar archive, by its path inside it.
fn archive(path: &Path) -> TractResult<Vec<(String, Vec<u8>)>> {
    let file = std::fs::File::open(path).with_context(|| format!("opening {}", path.display()))?;
    let mut tar = tar::Archive::new(file);
    let mut files = Vec::new();
    for entry in tar.entries().context("not a tar archive")? {
        let mut entry = entry.context("a damaged tar entry")?;
        if !entry.header().entry_type().is_file() {
            continue;
        }
        let name = entry.path().context("a tar entry without a path")?;
        let name = name.to_string_lossy().trim_start_matches("./").to_string();
        let mut bytes = Vec::new();
        entry
            .read_to_end(&mut bytes)
            .with_context(|| format!("reading {name} (archive truncated?)"))?;
        files.push((name, bytes));
    }
    Ok(files)
}

/// Every file under an unpacked archive folder, by its path relative to it.
fn folder(root: &Path) -> TractResult<Vec<(String, Vec<u8>)>> {
    let mut files = Vec::new();
    let mut todo = vec![root.to_path_buf()];
    while let Some(dir) = todo.pop() {
        for entry in
            std::fs::read_dir(&dir).with_context(|| format!("listing {}", dir.display()))?
        {
            let path = entry?.path();
            if path.is_dir() {
                todo.push(path);
            } else {
                let rel = path
                    .strip_prefix(root)?
                    .to_string_lossy()
                    .replace('\\', "/");
                let bytes =
                    std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?;
                files.push((rel, bytes));
            }
        }
    }
    Ok(files)
}
