//! Writing a run folder: the [`RunFolder`] writer that grid and arena experiments share (in
//! the lab, and in the launcher for a process graph's run), atomic and durable file writes
//! (the learner service's checkpoints) and a small CSV writer.
//!
//! It knows nothing of experiments, plots or the bus, so the runtime can write files without
//! depending on the lab.
//!
//! ```
//! let dir = std::env::temp_dir().join(format!("runfolder-doc-{}", std::process::id()));
//! let mut f = runfolder::RunFolder::new(&dir);
//! let mut csv = runfolder::Csv::new(&["trial", "success"]);
//! csv.row(["0", "1"]);
//! f.put("trials.csv", csv.as_str()).unwrap();
//! let mut summary = serde_json::json!({ "runs": 1 });
//! f.finish(&mut summary, |_| "# run\n".to_string()).unwrap();
//! assert_eq!(summary["files"][0], "trials.csv");
//! # std::fs::remove_dir_all(&dir).unwrap();
//! ```
//!
//! # Layout
//! - [`write_atomic`], [`write_durable`]: whole-file writes that never leave a torn file.
//! - [`RunFolder`]: the files of a run folder and its `summary.json` / `summary.md`.
//! - [`Csv`]: a header and rows, quoted where needed.
#![deny(missing_docs)]

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde_json::Value;

/// A file could not be written.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {path}: {source}")]
pub struct WriteError {
    /// The file.
    pub path: PathBuf,
    /// The cause.
    #[source]
    pub source: std::io::Error,
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, then renamed over the
/// target, so a crash of the process never leaves a torn file and an older copy survives a
/// failed write. (Not flushed to the disk: for results that can be recomputed; see
/// [`write_durable`] for checkpoints.)
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    write_impl(path, bytes, false)
}

/// As [`write_atomic`], and the data is flushed to the disk before the rename, so even a power
/// loss leaves either the old or the new file (learner checkpoints).
pub fn write_durable(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    write_impl(path, bytes, true)
}

fn write_impl(path: &Path, bytes: &[u8], durable: bool) -> Result<(), WriteError> {
    use std::io::Write;
    let werr = |source| WriteError { path: path.to_path_buf(), source };
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).map_err(werr)?;
        }
    }
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let mut f = std::fs::File::create(&tmp).map_err(werr)?;
    let written = f.write_all(bytes).and_then(|()| if durable { f.sync_all() } else { Ok(()) });
    drop(f);
    if let Err(e) = written.and_then(|()| std::fs::rename(&tmp, path)) {
        // A full disk leaves the old file whole; the partial copy goes, so as not to hold
        // the space it took.
        let _ = std::fs::remove_file(&tmp);
        return Err(werr(e));
    }
    if durable {
        // The rename itself is durable once the folder holding it is synced.
        let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
        std::fs::File::open(dir).and_then(|d| d.sync_all()).map_err(werr)?;
    }
    Ok(())
}

/// A run folder being written. Every file goes through [`RunFolder::put`], so the `files`
/// list that [`RunFolder::finish`] puts into `summary.json` is what was written; `finish`
/// then writes `summary.json` and `summary.md`. Grid and arena experiments write theirs with
/// it.
#[derive(Debug)]
pub struct RunFolder {
    dir: PathBuf,
    files: Vec<String>,
    json_newline: bool,
}

impl RunFolder {
    /// A folder at `dir` (created with its first file); JSON files end with a newline.
    pub fn new(dir: &Path) -> Self {
        RunFolder { dir: dir.to_path_buf(), files: Vec::new(), json_newline: true }
    }

    /// JSON files without a final newline, as grid run folders have always been written.
    pub fn without_json_newline(mut self) -> Self {
        self.json_newline = false;
        self
    }

    /// Writes the file `name` (a path relative to the folder) and lists it.
    pub fn put(&mut self, name: &str, text: &str) -> Result<(), WriteError> {
        write_atomic(&self.dir.join(name), text.as_bytes())?;
        self.files.push(name.to_string());
        Ok(())
    }

    /// Writes `v` as pretty JSON to `name` and lists it.
    pub fn put_json(&mut self, name: &str, v: &Value) -> Result<(), WriteError> {
        let text = self.json_text(v);
        self.put(name, &text)
    }

    /// Lists `summary.json` and `summary.md` here (once), ahead of files written after them.
    pub fn list_summary(&mut self) {
        if !self.files.iter().any(|f| f == "summary.json") {
            self.files.extend(["summary.json".to_string(), "summary.md".to_string()]);
        }
    }

    /// Puts the list of files into `summary` under `"files"`, writes `summary.json` and the
    /// `summary.md` that `markdown` renders from it, and returns that Markdown.
    pub fn finish(self, summary: &mut Value, markdown: impl FnOnce(&Value) -> String) -> Result<String, WriteError> {
        self.finish_with(summary, |s, files| s["files"] = Value::from(files), markdown)
    }

    /// [`RunFolder::finish`] for a typed summary: `set_files` puts the list of files into
    /// it; `summary.json` is written through a [`Value`], so its keys come out sorted.
    pub fn finish_with<T: serde::Serialize>(
        mut self,
        summary: &mut T,
        set_files: impl FnOnce(&mut T, Vec<String>),
        markdown: impl FnOnce(&T) -> String,
    ) -> Result<String, WriteError> {
        self.list_summary();
        set_files(summary, std::mem::take(&mut self.files));
        let md = markdown(summary);
        write_summary(&self.dir, "summary.json", &*summary, self.json_newline, &md)?;
        Ok(md)
    }

    fn json_text(&self, v: &Value) -> String {
        // A Value always serialises.
        let mut s = serde_json::to_string_pretty(v).unwrap_or_default();
        if self.json_newline {
            s.push('\n');
        }
        s
    }
}

/// Writes the document `doc` of a folder `dir` as `name` (`summary.json`, or `sweep.json`
/// for a sweep) and its Markdown `md` as `summary.md`: pretty JSON through a [`Value`], so
/// the keys come out sorted, ending with a newline when `newline`. [`RunFolder::finish`]
/// writes a run folder's with it, and folders that only gather others' (a sweep, the pen's
/// comparisons) write theirs with it directly.
pub fn write_summary<T: serde::Serialize + ?Sized>(
    dir: &Path,
    name: &str,
    doc: &T,
    newline: bool,
    md: &str,
) -> Result<(), WriteError> {
    let path = dir.join(name);
    let v = serde_json::to_value(doc).map_err(|e| WriteError { path: path.clone(), source: e.into() })?;
    // A Value always serialises.
    let mut text = serde_json::to_string_pretty(&v).unwrap_or_default();
    if newline {
        text.push('\n');
    }
    write_atomic(&path, text.as_bytes())?;
    write_atomic(&dir.join("summary.md"), md.as_bytes())
}

/// Builds a CSV text: a header row and rows of already-formatted cells.
///
/// Cells containing a comma, a quote or a newline are quoted.
#[derive(Debug, Default, Clone)]
pub struct Csv {
    text: String,
    cols: usize,
}

impl Csv {
    /// A CSV with the given column names.
    pub fn new(header: &[&str]) -> Self {
        let mut c = Csv { text: String::new(), cols: header.len() };
        c.push_row(header.iter().map(|s| s.to_string()));
        c
    }

    /// Appends a row (must have as many cells as the header).
    pub fn row<I, S>(&mut self, cells: I)
    where
        I: IntoIterator<Item = S>,
        S: ToString,
    {
        self.push_row(cells.into_iter().map(|s| s.to_string()));
    }

    fn push_row(&mut self, cells: impl Iterator<Item = String>) {
        let mut n = 0;
        for (i, cell) in cells.enumerate() {
            if i > 0 {
                self.text.push(',');
            }
            if cell.contains([',', '"', '\n']) {
                let _ = write!(self.text, "\"{}\"", cell.replace('"', "\"\""));
            } else {
                self.text.push_str(&cell);
            }
            n += 1;
        }
        debug_assert_eq!(n, self.cols, "CSV row width differs from its header");
        self.text.push('\n');
    }

    /// The CSV text.
    pub fn as_str(&self) -> &str {
        &self.text
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_quotes_where_needed() {
        let mut c = Csv::new(&["a", "b"]);
        c.row(["1", "x,y"]);
        c.row([2.5.to_string(), "say \"hi\"".to_string()]);
        assert_eq!(c.as_str(), "a,b\n1,\"x,y\"\n2.5,\"say \"\"hi\"\"\"\n");
    }

    #[test]
    fn atomic_write_replaces_whole_file() {
        let dir = std::env::temp_dir().join(format!("lcsbot-lab-out-{}", std::process::id()));
        let p = dir.join("sub/file.txt");
        write_atomic(&p, b"first").unwrap();
        write_durable(&p, b"second").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "second");
        assert!(!dir.join("sub/file.txt.tmp").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
