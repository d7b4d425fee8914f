//! File access that hostile paths cannot turn against the renderer.
//!
//! Reads ([`read_regular`]): only regular files, opened without blocking (a FIFO named as a scene, buffer or
//! cache is refused instead of hanging), size-capped before and while reading (`/dev/zero` cannot fill memory).
//! Error messages name the file and the problem, never its contents.
//!
//! Writes ([`resolve_output`], [`atomic_write`]): an output path is resolved and validated before any work —
//! its folder exists and is writable; the target is absent or a regular file (directories, devices, FIFOs and
//! sockets are refused, never replaced). **Symlinks are followed**: a link to a regular file writes that file
//! (the link stays a link); a dangling link or a link to anything else is refused. The bytes go to a new
//! temporary file beside the (resolved) target, which is renamed over it only while it is still a regular file
//! or absent, so a file is written whole or not at all.
//!
//! [`memory_limit`]: the bytes a single load or image may plan to use (the machine's memory and the process's
//! address-space limit, or `--max-memory`).
use std::fs::{File, OpenOptions};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// What kind of thing is at a path, for messages.
pub fn describe_kind(ft: std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if ft.is_block_device() || ft.is_char_device() {
            return "a device";
        }
        if ft.is_fifo() {
            return "a FIFO";
        }
        if ft.is_socket() {
            return "a socket";
        }
    }
    if ft.is_dir() {
        "a directory"
    } else if ft.is_symlink() {
        "a symlink"
    } else if ft.is_file() {
        "a regular file"
    } else {
        "not a regular file"
    }
}

fn open_nonblocking(path: &Path) -> std::io::Result<File> {
    let mut o = OpenOptions::new();
    o.read(true);
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::fs::OpenOptionsExt;
        o.custom_flags(0o4000); // O_NONBLOCK: opening a FIFO does not wait for a writer
    }
    o.open(path)
}

/// Read a whole regular file of at most `max` bytes. Errors are one phrase (no path; the caller names the file).
pub fn read_regular(path: &Path, max: u64) -> Result<Vec<u8>, String> {
    let f = open_nonblocking(path).map_err(|e| e.to_string())?;
    let m = f.metadata().map_err(|e| e.to_string())?;
    if !m.is_file() {
        return Err(format!("is {}, not a regular file", describe_kind(m.file_type())));
    }
    if m.len() > max {
        return Err(format!("is {} bytes, over the limit of {max} bytes", m.len()));
    }
    let mut out = Vec::with_capacity(m.len() as usize);
    f.take(max + 1).read_to_end(&mut out).map_err(|e| e.to_string())?;
    if out.len() as u64 > max {
        return Err(format!("grew past the limit of {max} bytes while being read"));
    }
    Ok(out)
}

/// Fail unless `path` is a regular file (following symlinks), without opening it in a way that can block.
pub fn check_regular(path: &Path) -> Result<u64, String> {
    let m = std::fs::metadata(path).map_err(|e| e.to_string())?;
    if !m.is_file() {
        return Err(format!("is {}, not a regular file", describe_kind(m.file_type())));
    }
    Ok(m.len())
}

static MEMORY_OVERRIDE: AtomicU64 = AtomicU64::new(0);

/// Override [`memory_limit`] for this process (`--max-memory`); 0 goes back to the machine's default.
pub fn set_memory_limit(bytes: u64) {
    MEMORY_OVERRIDE.store(bytes, Ordering::Relaxed);
}

fn proc_value(file: &str, key: &str, col: usize) -> Option<u64> {
    let s = std::fs::read_to_string(file).ok()?;
    let line = s.lines().find(|l| l.starts_with(key))?;
    let v = line[key.len()..].split_whitespace().nth(col)?;
    v.parse().ok()
}

/// The memory the machine offers this process: physical memory and the address-space limit (`ulimit -v`),
/// whichever is smaller.
pub fn machine_memory() -> u64 {
    let total = proc_value("/proc/meminfo", "MemTotal:", 0).map(|kb| kb * 1024).unwrap_or(16 << 30);
    let as_limit = proc_value("/proc/self/limits", "Max address space", 0).unwrap_or(u64::MAX); // bytes or "unlimited"
    total.min(as_limit)
}

/// Bytes one scene load, image or cache may plan to allocate: `--max-memory` if given, else 3/4 of
/// [`machine_memory`] (the rest is code, threads, the ray caster's own structures).
pub fn memory_limit() -> u64 {
    match MEMORY_OVERRIDE.load(Ordering::Relaxed) {
        0 => machine_memory() / 4 * 3,
        n => n,
    }
}

/// `12.9 GB` for messages.
pub fn human_bytes(b: u64) -> String {
    let b = b as f64;
    if b >= 1e9 {
        format!("{:.1} GB", b / 1e9)
    } else if b >= 1e6 {
        format!("{:.1} MB", b / 1e6)
    } else {
        format!("{:.0} KB", (b / 1e3).ceil())
    }
}

/// Where an output will really be written: the path itself, or the regular file a symlink points to; refused
/// when it is anything but absent or a regular file. The folder's path is canonical, so two spellings of one
/// file compare equal. `probe`: also check the folder is writable by creating (and removing) a file in it.
pub fn resolve_output(path: &Path, probe: bool) -> Result<PathBuf, String> {
    let name = path.file_name().ok_or_else(|| format!("{} is not a file path", path.display()))?;
    let target = match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => {
            let t = std::fs::canonicalize(path).map_err(|_| format!("{} is a symlink to nothing (a dangling link is not followed)", path.display()))?;
            let tm = std::fs::metadata(&t).map_err(|e| format!("{}: {e}", t.display()))?;
            if !tm.is_file() {
                return Err(format!("{} is a symlink to {}, not to a regular file; refusing to replace it", path.display(), describe_kind(tm.file_type())));
            }
            t
        }
        Ok(m) if m.is_file() => path.to_path_buf(),
        Ok(m) => return Err(format!("{} is {}, not a regular file; refusing to replace it", path.display(), describe_kind(m.file_type()))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => path.to_path_buf(),
        Err(e) => return Err(format!("{}: {e}", path.display())),
    };
    let name = target.file_name().unwrap_or(name).to_os_string();
    let dir = target.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let dm = std::fs::metadata(dir).map_err(|_| format!("output directory {} does not exist", dir.display()))?;
    if !dm.is_dir() {
        return Err(format!("output directory {} is not a directory", dir.display()));
    }
    let dir = std::fs::canonicalize(dir).map_err(|e| format!("output directory {}: {e}", dir.display()))?;
    if probe {
        let p = temp_beside(&dir, &name);
        match OpenOptions::new().write(true).create_new(true).open(&p) {
            Ok(_) => {
                let _ = std::fs::remove_file(&p);
            }
            Err(e) => return Err(format!("output directory {} is not writable: {e}", dir.display())),
        }
    }
    Ok(dir.join(name))
}

static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

fn temp_beside(dir: &Path, name: &std::ffi::OsStr) -> PathBuf {
    let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    dir.join(format!(".{}.tmp{}-{n}", name.to_string_lossy(), std::process::id()))
}

/// Write through a new temporary file beside the resolved target and rename it over the target, only while the
/// target is still absent or a regular file. `write` fills the (already created, empty) temporary path.
pub fn atomic_write(path: &Path, write: impl FnOnce(&Path) -> Result<(), String>) -> Result<(), String> {
    let target = resolve_output(path, false)?;
    let dir = target.parent().unwrap_or(Path::new("."));
    let tmp = temp_beside(dir, target.file_name().unwrap_or_default());
    // create_new: O_EXCL, so a link planted at the temporary name is never followed
    OpenOptions::new().write(true).create_new(true).open(&tmp).map_err(|e| format!("cannot create a file in {}: {e}", dir.display()))?;
    let fail = |e: String| {
        let _ = std::fs::remove_file(&tmp);
        Err(e)
    };
    if let Err(e) = write(&tmp) {
        return fail(e);
    }
    match std::fs::symlink_metadata(&tmp) {
        Ok(m) if m.is_file() => {}
        _ => return fail(format!("the temporary file {} was replaced while writing", tmp.display())),
    }
    // the target may have changed during the work: replace only a regular file
    match std::fs::symlink_metadata(&target) {
        Ok(m) if m.is_file() => {
            let _ = std::fs::set_permissions(&tmp, m.permissions());
        }
        Ok(m) => return fail(format!("{} is now {}, not a regular file; refusing to replace it", target.display(), describe_kind(m.file_type()))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return fail(format!("{}: {e}", target.display())),
    }
    std::fs::rename(&tmp, &target).or_else(|e| fail(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_regular_files_under_the_cap_only() {
        let d = tempfile::tempdir().unwrap();
        let f = d.path().join("a.bin");
        std::fs::write(&f, [7u8; 100]).unwrap();
        assert_eq!(read_regular(&f, 100).unwrap().len(), 100);
        assert!(read_regular(&f, 99).unwrap_err().contains("over the limit"));
        assert!(read_regular(d.path(), 1 << 20).unwrap_err().contains("directory"));
        assert!(read_regular(Path::new("/dev/zero"), 1 << 20).unwrap_err().contains("device"));
    }

    #[cfg(unix)]
    #[test]
    fn a_fifo_is_refused_without_blocking() {
        let d = tempfile::tempdir().unwrap();
        let f = d.path().join("fifo");
        assert!(std::process::Command::new("mkfifo").arg(&f).status().unwrap().success());
        let e = read_regular(&f, 1 << 20).unwrap_err();
        assert!(e.contains("FIFO"), "{e}");
        let e = resolve_output(&f, true).unwrap_err();
        assert!(e.contains("FIFO") && e.contains("refusing"), "{e}");
        let e = atomic_write(&f, |_| Ok(())).unwrap_err();
        assert!(e.contains("FIFO"), "{e}");
        use std::os::unix::fs::FileTypeExt;
        assert!(std::fs::symlink_metadata(&f).unwrap().file_type().is_fifo(), "the FIFO is left alone");
    }

    #[test]
    fn outputs_replace_regular_files_and_nothing_else() {
        let d = tempfile::tempdir().unwrap();
        let f = d.path().join("out.txt");
        atomic_write(&f, |t| std::fs::write(t, "one").map_err(|e| e.to_string())).unwrap();
        atomic_write(&f, |t| std::fs::write(t, "two").map_err(|e| e.to_string())).unwrap();
        assert_eq!(std::fs::read_to_string(&f).unwrap(), "two");
        // a directory is never replaced
        let sub = d.path().join("sub");
        std::fs::create_dir(&sub).unwrap();
        assert!(atomic_write(&sub, |_| Ok(())).unwrap_err().contains("directory"));
        assert!(sub.is_dir());
        // a failed write leaves the old file and no temporary file
        assert!(atomic_write(&f, |_| Err("boom".into())).is_err());
        assert_eq!(std::fs::read_to_string(&f).unwrap(), "two");
        let names: Vec<_> = std::fs::read_dir(d.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names.len(), 2, "{names:?}");
        // a missing folder is named
        assert!(resolve_output(&d.path().join("nope/x.exr"), true).unwrap_err().contains("does not exist"));
    }

    #[cfg(unix)]
    #[test]
    fn symlinks_are_followed_to_regular_files_only() {
        let d = tempfile::tempdir().unwrap();
        let real = d.path().join("real.exr");
        std::fs::write(&real, "old").unwrap();
        let link = d.path().join("link.exr");
        std::os::unix::fs::symlink(&real, &link).unwrap();
        assert_eq!(resolve_output(&link, true).unwrap(), std::fs::canonicalize(&real).unwrap());
        atomic_write(&link, |t| std::fs::write(t, "new").map_err(|e| e.to_string())).unwrap();
        assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink(), "the link stays a link");
        assert_eq!(std::fs::read_to_string(&real).unwrap(), "new", "the target is written");
        let dangling = d.path().join("dangling.exr");
        std::os::unix::fs::symlink(d.path().join("nothing"), &dangling).unwrap();
        assert!(resolve_output(&dangling, true).unwrap_err().contains("dangling"));
        let to_dev = d.path().join("null.exr");
        std::os::unix::fs::symlink("/dev/null", &to_dev).unwrap();
        assert!(atomic_write(&to_dev, |_| Ok(())).unwrap_err().contains("device"));
        // two spellings of one output resolve to the same path
        let a = resolve_output(&d.path().join("x.png"), false).unwrap();
        assert_eq!(resolve_output(&d.path().join(".").join("x.png"), false).unwrap(), a);
    }
}
