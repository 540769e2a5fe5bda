//! Atomic file writes: the bytes go to `NAME.partial` (created as `File::create` creates files,
//! mode 0666 less the umask), are synced, and the file is renamed over `NAME`, so that a reader
//! never sees half a file and a killed writer leaves only a `.partial` behind.

use std::io::Write;
use std::path::{Path, PathBuf};

/// `path` with `.partial` appended to its file name.
pub fn partial_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(".partial");
    path.with_file_name(name)
}

/// Writes `bytes` to `path` atomically. The error says what failed ("cannot write: ..." or
/// "cannot rename the written file into place: ..."), without the path.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), String> {
    let tmp = partial_path(path);
    let written = std::fs::File::create(&tmp).and_then(|mut f| {
        f.write_all(bytes)?;
        f.sync_all()
    });
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(format!("cannot write: {e}"));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        format!("cannot rename the written file into place: {e}")
    })
}
