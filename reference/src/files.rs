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
//! Inputs and outputs never meet: every file [`read_regular`] reads is noted by identity (device and inode, so
//! symlinks and hard links compare equal); an output registered before the work ([`register_output`]) that is
//! then read as an input is refused at that read, and [`atomic_write`] refuses to replace a file this process
//! read. Temporary files have unpredictable names, are created exclusively (a planted link is never followed),
//! are synced before the rename, and are removed if SIGINT or SIGTERM arrives meanwhile ([`install_signal_cleanup`]).
//!
//! [`memory_limit`]: the bytes a single load or image may plan to use (the machine's memory and the process's
//! address-space limit, or `--max-memory`).
use std::fs::{File, OpenOptions};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicPtr, AtomicU64, Ordering};
use std::sync::Mutex;

/// A file's identity: (device, inode) on Unix; elsewhere its canonical path's hash.
type Identity = (u64, u64);

fn identity_of(m: &std::fs::Metadata, path: &Path) -> Identity {
    #[cfg(unix)]
    {
        let _ = path;
        use std::os::unix::fs::MetadataExt;
        (m.dev(), m.ino())
    }
    #[cfg(not(unix))]
    {
        let _ = m;
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf()).hash(&mut h);
        (0, h.finish())
    }
}

/// The files this process read as inputs, and the outputs it will write (registered before the work).
static INPUTS: Mutex<Vec<(Identity, PathBuf)>> = Mutex::new(Vec::new());
static OUTPUTS: Mutex<Vec<(Option<Identity>, PathBuf, String)>> = Mutex::new(Vec::new());

/// Register an output path before the work (`what` names it in messages, e.g. "-o"): an input read later that is
/// this file (through any link) is refused at the read, so the run stops before it could overwrite its input.
/// Fails if the output is already one of the inputs read.
pub fn register_output(path: &Path, what: &str) -> Result<(), String> {
    let id = std::fs::metadata(path).ok().filter(|m| m.is_file()).map(|m| identity_of(&m, path));
    if let Some(id) = id {
        if let Some((_, inp)) = INPUTS.lock().unwrap_or_else(|e| e.into_inner()).iter().find(|(i, _)| *i == id) {
            return Err(format!(
                "{what} {} is the input {}; refusing to overwrite it",
                printable(&path.display().to_string()),
                printable(&inp.display().to_string())
            ));
        }
    }
    OUTPUTS.lock().unwrap_or_else(|e| e.into_inner()).push((id, path.to_path_buf(), what.to_string()));
    Ok(())
}

/// Inputs are noted once the program asks for it ([`guard_process`]): a library caller that reads a file and then
/// replaces it on purpose is not refused.
static GUARD: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// The command line's protections for this process: inputs noted and never overwritten, and temporaries removed
/// on SIGINT, SIGTERM and SIGHUP ([`install_signal_cleanup`]).
pub fn guard_process() {
    GUARD.store(true, Ordering::SeqCst);
    install_signal_cleanup();
}

/// Note an input by identity; an error if it is a registered output.
fn note_input(path: &Path, m: &std::fs::Metadata) -> Result<(), String> {
    if !GUARD.load(Ordering::SeqCst) {
        return Ok(());
    }
    let id = identity_of(m, path);
    if let Some((_, out, what)) =
        OUTPUTS.lock().unwrap_or_else(|e| e.into_inner()).iter().find(|(i, _, _)| *i == Some(id))
    {
        return Err(format!(
            "is also this run's output {what} {}; refusing to render over an input (choose another output name)",
            printable(&out.display().to_string())
        ));
    }
    let mut v = INPUTS.lock().unwrap_or_else(|e| e.into_inner());
    if !v.iter().any(|(i, _)| *i == id) {
        v.push((id, path.to_path_buf()));
    }
    Ok(())
}

/// Stop treating `path` as an input: for a program's own cache file that it read, found unusable and will write
/// again (the audit's cached references).
pub fn forget_input(path: &Path) {
    if let Ok(m) = std::fs::metadata(path) {
        let id = identity_of(&m, path);
        INPUTS.lock().unwrap_or_else(|e| e.into_inner()).retain(|(i, _)| *i != id);
    }
}

/// The input `path` is (by identity), if this process read it.
pub fn input_at(path: &Path) -> Option<PathBuf> {
    let m = std::fs::metadata(path).ok()?;
    let id = identity_of(&m, path);
    INPUTS.lock().unwrap_or_else(|e| e.into_inner()).iter().find(|(i, _)| *i == id).map(|(_, p)| p.clone())
}

/// Text from an input (a name, URI or path) made safe to print: control characters (escape sequences, newlines,
/// carriage returns, bidirectional overrides) are shown escaped, so a file cannot retitle the terminal, erase
/// lines or forge a line of output.
pub fn printable(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        let bidi = matches!(c, '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}' | '\u{200e}' | '\u{200f}');
        if c.is_control() || bidi {
            o.extend(c.escape_default());
        } else {
            o.push(c);
        }
    }
    o
}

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

/// An input opened without blocking: a regular file, noted as this run's input.
fn open_input(path: &Path) -> Result<(File, std::fs::Metadata), String> {
    let f = open_nonblocking(path).map_err(|e| e.to_string())?;
    let m = f.metadata().map_err(|e| e.to_string())?;
    if !m.is_file() {
        return Err(format!("is {}, not a regular file", describe_kind(m.file_type())));
    }
    note_input(path, &m)?;
    Ok((f, m))
}

/// Read a whole regular file of at most `max` bytes. Errors are one phrase (no path; the caller names the file).
pub fn read_regular(path: &Path, max: u64) -> Result<Vec<u8>, String> {
    let (f, m) = open_input(path)?;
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

/// The first `n` bytes of a regular file (all of it if shorter): a glTF buffer's declared bytes, so that a file
/// much larger than its declaration (a sparse 2 GB file) costs only what was declared.
pub fn read_regular_prefix(path: &Path, n: u64) -> Result<Vec<u8>, String> {
    let (f, m) = open_input(path)?;
    let mut out = Vec::with_capacity(m.len().min(n) as usize);
    f.take(n).read_to_end(&mut out).map_err(|e| e.to_string())?;
    Ok(out)
}

/// Fail unless `path` is a regular file (following symlinks), without opening it in a way that can block.
pub fn check_regular(path: &Path) -> Result<u64, String> {
    let m = std::fs::metadata(path).map_err(|e| e.to_string())?;
    if !m.is_file() {
        return Err(format!("is {}, not a regular file", describe_kind(m.file_type())));
    }
    // (the check before an EXR is read: an input from here on)
    note_input(path, &m)?;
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

/// The address space this process may still map under `ulimit -v` (None: no limit): what a thread pool's stacks
/// must fit in, checked before the threads start (a thread whose signal stack cannot be mapped aborts the process).
pub fn address_space_left() -> Option<u64> {
    let limit = proc_value("/proc/self/limits", "Max address space", 0)?;
    let used = proc_value("/proc/self/status", "VmSize:", 0).map_or(0, |kb| kb * 1024);
    Some(limit.saturating_sub(used))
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
            let t = std::fs::canonicalize(path)
                .map_err(|_| format!("{} is a symlink to nothing (a dangling link is not followed)", path.display()))?;
            let tm = std::fs::metadata(&t).map_err(|e| format!("{}: {e}", t.display()))?;
            if !tm.is_file() {
                return Err(format!(
                    "{} is a symlink to {}, not to a regular file; refusing to replace it",
                    path.display(),
                    describe_kind(tm.file_type())
                ));
            }
            t
        }
        Ok(m) if m.is_file() => path.to_path_buf(),
        Ok(m) => {
            return Err(format!(
                "{} is {}, not a regular file; refusing to replace it",
                path.display(),
                describe_kind(m.file_type())
            ))
        }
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

/// A temporary name beside the target that another user cannot predict (a per-process random key, hashed with a
/// counter), so that nothing can be planted there in advance; it is still created exclusively.
fn temp_beside(dir: &Path, name: &std::ffi::OsStr) -> PathBuf {
    use std::hash::BuildHasher;
    let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    let r = std::collections::hash_map::RandomState::new().hash_one((n, std::process::id()));
    dir.join(format!(".{}.tmp-{r:016x}", name.to_string_lossy()))
}

/// Temporary files being written, for the signal handler (slots of leaked C strings: a handler may read a slot
/// while another thread clears it, so a string is never freed).
const MAX_LIVE: usize = 64;
static LIVE: [AtomicPtr<std::ffi::c_char>; MAX_LIVE] = [const { AtomicPtr::new(std::ptr::null_mut()) }; MAX_LIVE];

/// A temporary file the signal handler removes while it lives.
struct Tracked(Option<usize>);

impl Tracked {
    fn new(tmp: &Path) -> Tracked {
        #[cfg(unix)]
        {
            use std::os::unix::ffi::OsStrExt;
            let Ok(c) = std::ffi::CString::new(tmp.as_os_str().as_bytes()) else { return Tracked(None) };
            let p = c.into_raw();
            for (i, slot) in LIVE.iter().enumerate() {
                if slot.compare_exchange(std::ptr::null_mut(), p, Ordering::SeqCst, Ordering::SeqCst).is_ok() {
                    return Tracked(Some(i));
                }
            }
            // all slots busy: this one is not removed on a signal (64 writes at once: not this program)
            drop(unsafe { std::ffi::CString::from_raw(p) });
        }
        #[cfg(not(unix))]
        let _ = tmp;
        Tracked(None)
    }
}

impl Drop for Tracked {
    fn drop(&mut self) {
        if let Some(i) = self.0 {
            LIVE[i].store(std::ptr::null_mut(), Ordering::SeqCst);
        }
    }
}

/// SIGINT asks the render to stop (`stop_on_interrupt`) instead of ending the process: once, while armed
static STOP_ON_INTERRUPT: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
static INTERRUPTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Arm (or disarm) the gentle SIGINT: while armed, the first SIGINT only sets [`interrupted`], which the CPU
/// render loop reads to finish the image with the samples it has (every pixel gets at least one); a second
/// SIGINT ends the process as before.
pub fn stop_on_interrupt(armed: bool) {
    // (a new arming starts clean: an earlier render's interrupt must not stop this one)
    if armed {
        INTERRUPTED.store(false, Ordering::SeqCst);
    }
    STOP_ON_INTERRUPT.store(armed, Ordering::SeqCst);
}

/// Disarm [`stop_on_interrupt`] and say whether a SIGINT came meanwhile (the flag is cleared, so renders after
/// this one run to their budget).
pub fn disarm_interrupt() -> bool {
    STOP_ON_INTERRUPT.store(false, Ordering::SeqCst);
    INTERRUPTED.swap(false, Ordering::SeqCst)
}

/// A SIGINT arrived while [`stop_on_interrupt`] was armed.
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::Relaxed)
}

#[cfg(unix)]
extern "C" fn on_signal(sig: libc::c_int) {
    if sig == libc::SIGINT && STOP_ON_INTERRUPT.swap(false, Ordering::SeqCst) {
        INTERRUPTED.store(true, Ordering::SeqCst);
        const SAY: &[u8] =
            b"\nirrcache: interrupted: finishing the image with the samples so far (Ctrl-C again to quit now)\n";
        unsafe { libc::write(2, SAY.as_ptr().cast(), SAY.len()) };
        return;
    }
    // async-signal-safe only: unlink, then die of the same signal (exit status 128 + sig, as before)
    for slot in LIVE.iter() {
        let p = slot.load(Ordering::SeqCst);
        if !p.is_null() {
            unsafe { libc::unlink(p) };
        }
    }
    unsafe {
        libc::signal(sig, libc::SIG_DFL);
        libc::raise(sig);
    }
}

/// On SIGINT, SIGTERM and SIGHUP, remove the temporary files being written (the outputs they would replace stay
/// as they were), then end as the signal would have.
pub fn install_signal_cleanup() {
    #[cfg(unix)]
    for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
        unsafe { libc::signal(sig, on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t) };
    }
}

/// Write through a new temporary file beside the resolved target and rename it over the target, only while the
/// target is still absent or a regular file. `write` fills the (already created, empty) temporary path.
pub fn atomic_write(path: &Path, write: impl FnOnce(&Path) -> Result<(), String>) -> Result<(), String> {
    let target = resolve_output(path, false)?;
    if let Some(inp) = input_at(&target) {
        return Err(format!(
            "{} is the input {} of this run; refusing to overwrite it",
            printable(&path.display().to_string()),
            printable(&inp.display().to_string())
        ));
    }
    let dir = target.parent().unwrap_or(Path::new("."));
    let tmp = temp_beside(dir, target.file_name().unwrap_or_default());
    // create_new: O_EXCL, so a link planted at the temporary name is never followed
    OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&tmp)
        .map_err(|e| format!("cannot create a file in {}: {e}", dir.display()))?;
    let _tracked = Tracked::new(&tmp);
    let fail = |e: String| {
        let _ = std::fs::remove_file(&tmp);
        Err(e)
    };
    if let Err(e) = write(&tmp) {
        return fail(e);
    }
    // on the disk before the rename, so that a crash leaves the old file or the new one, never a torn one
    if let Err(e) = File::open(&tmp).and_then(|f| f.sync_all()) {
        return fail(format!("syncing {}: {e}", tmp.display()));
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
        Ok(m) => {
            return fail(format!(
                "{} is now {}, not a regular file; refusing to replace it",
                target.display(),
                describe_kind(m.file_type())
            ))
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return fail(format!("{}: {e}", target.display())),
    }
    std::fs::rename(&tmp, &target).or_else(|e| fail(e.to_string()))?;
    let _ = File::open(dir).and_then(|d| d.sync_all());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn printable_escapes_control_characters_only() {
        assert_eq!(printable("plain/π.gltf"), "plain/π.gltf");
        assert_eq!(printable("a\u{1b}]0;x\u{7}b\nc\rd"), "a\\u{1b}]0;x\\u{7}b\\nc\\rd");
        assert!(!printable("\u{202e}evil").contains('\u{202e}'));
    }

    #[test]
    fn a_prefix_read_takes_only_the_declared_bytes() {
        let d = tempfile::tempdir().unwrap();
        let f = d.path().join("big.bin");
        std::fs::OpenOptions::new().create(true).truncate(true).write(true).open(&f).unwrap().set_len(1 << 20).unwrap();
        assert_eq!(read_regular_prefix(&f, 160).unwrap().len(), 160);
        assert_eq!(read_regular_prefix(&f, 1 << 21).unwrap().len(), 1 << 20, "a shorter file is read whole");
    }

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
