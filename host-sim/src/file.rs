//! Writing the files a command produces: atomically for files, in place for devices.
//!
//! A file is written through a temporary file beside it and a rename, so a failed write never
//! leaves a half-written file in place and readers never see one. A target that exists and is
//! not a regular file (`/dev/null`, `/dev/stdout`, a named pipe) is written in place: a rename
//! over it would replace the device with a regular file.

use std::io;
use std::path::Path;

/// Writes `contents` to `path` through a temporary file and a rename, so a failed write never
/// leaves a half-written file in place; a device or a pipe ([`is_special`]) is written in place.
pub fn write_atomic(path: &Path, contents: &[u8]) -> io::Result<()> {
    if is_special(path) {
        return std::fs::write(path, contents);
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    std::fs::write(&tmp, contents)?;
    std::fs::rename(&tmp, path)
}

/// Whether `path` names something that exists and is neither a regular file nor a folder: a
/// device (`/dev/null`, `/dev/stdout`), a named pipe or a socket. Such a target is written in
/// place; a temporary file renamed over it would replace the device with a regular file.
pub fn is_special(path: &Path) -> bool {
    std::fs::metadata(path).is_ok_and(|m| !m.is_file() && !m.is_dir())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A file goes through a temporary file, in a folder made if needed, and none is left; a
    /// device counts as special.
    #[test]
    fn files_are_renamed_into_place_and_devices_written_in_place() {
        let dir = std::env::temp_dir().join(format!("host-sim-file-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let path = dir.join("new").join("out.json");
        write_atomic(&path, b"{}").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"{}");
        write_atomic(&path, b"[]").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"[]");
        let names: Vec<_> = std::fs::read_dir(dir.join("new"))
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["out.json"], "no temporary file left");
        assert!(!is_special(&path) && !is_special(&dir) && !is_special(&dir.join("missing")));
        std::fs::remove_dir_all(&dir).unwrap();
        // (Writing to a device is tested with a named pipe, in tests/cli.rs: a failing test must
        // not replace the machine's /dev/null.)
        #[cfg(unix)]
        {
            use std::os::unix::fs::FileTypeExt;
            let null = Path::new("/dev/null");
            if std::fs::metadata(null).is_ok_and(|m| m.file_type().is_char_device()) {
                assert!(is_special(null));
            }
        }
    }
}
