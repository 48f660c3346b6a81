//! Files the program writes: whole or not at all.

use std::io;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Every file this process wrote ([`write_atomic`]), for [`not_written`].
static WRITTEN: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Writes `contents` to `path` through a temporary file beside it, renamed over `path` once
/// complete: a failed write (a full disk) leaves the previous file, or none, never half a CSV
/// row or an unterminated JSON.
pub fn write_atomic(path: &Path, contents: &[u8]) -> io::Result<()> {
    let name = path
        .file_name()
        .ok_or_else(|| io::Error::other("no file name"))?
        .to_string_lossy();
    let tmp = path.with_file_name(format!(".{name}.tmp-{}", std::process::id()));
    let written = std::fs::write(&tmp, contents).and_then(|()| std::fs::rename(&tmp, path));
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    } else if let Ok(mut w) = WRITTEN.lock() {
        w.push(path.canonicalize().unwrap_or_else(|_| path.to_path_buf()));
    }
    written
}

/// The files under `dir` (its subfolders too) that this process did not write: what an earlier
/// run left in a reused `--out`, beside a `summary.json` that does not list them. Sorted.
pub fn not_written(dir: &Path) -> Vec<PathBuf> {
    let written = WRITTEN.lock().map(|w| w.clone()).unwrap_or_default();
    let mut out = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                todo.push(p);
            } else {
                let c = p.canonicalize().unwrap_or_else(|_| p.clone());
                if !written.contains(&c) {
                    out.push(p);
                }
            }
        }
    }
    out.sort();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_write_replaces_the_file_whole_and_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("oc-files-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("a.csv");
        write_atomic(&f, b"old").unwrap();
        write_atomic(&f, b"new,row\n").unwrap();
        assert_eq!(std::fs::read(&f).unwrap(), b"new,row\n");
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1, "{names:?}");
        // A file beside it that this process did not write is what `not_written` finds.
        std::fs::write(dir.join("old.svg"), b"<svg/>").unwrap();
        assert_eq!(not_written(&dir), vec![dir.join("old.svg")]);
        // A write that cannot happen (the folder is gone) reports it.
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(write_atomic(&f, b"x").is_err());
    }
}
