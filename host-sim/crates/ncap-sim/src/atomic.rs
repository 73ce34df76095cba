//! Atomic file writes: every output file is either complete or absent.
//!
//! The rules every output of the project follows (weights, checkpoints,
//! metrics, baked Rust, MJCF, CSV, PNG, SVG, GIF):
//!
//! * The bytes go to a temporary file created **exclusively** (`O_EXCL`)
//!   with an **unpredictable name** in the target's directory (the
//!   `tempfile` crate), so a link planted under a guessable name cannot
//!   redirect the write; it is flushed to disk and renamed over the target,
//!   so a crash, a kill or a full disk leaves the previous file or none,
//!   never a truncated one.
//! * A target that exists and is not a regular file is never replaced by
//!   one: a character device or FIFO (`--out /dev/stdout`, a pipe) is
//!   written into, as a user expects; a directory is an error.
//! * Every temporary is on a list of the process's live temporaries while
//!   it exists, so that the `ncap` binary's interrupt handler can remove
//!   them ([`remove_live_temporaries`]) before the process dies of SIGINT
//!   or SIGTERM: an interrupted `render` or training leaves nothing behind.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

/// What is at the target path, following links.
enum Target {
    /// Nothing yet, or a regular file: replace it atomically.
    Replace,
    /// A device, FIFO or socket: write into it.
    Stream,
}

fn target(path: &Path) -> std::io::Result<Target> {
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "is a directory",
        )),
        Ok(m) if !m.is_file() => Ok(Target::Stream),
        _ => Ok(Target::Replace),
    }
}

fn parent(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// The temporaries this process has created and not yet renamed or
/// removed.
struct Live {
    /// Set once the process is being interrupted: no new temporary may
    /// then be created, as nothing would remove it.
    closing: bool,
    paths: Vec<PathBuf>,
}

static LIVE: Mutex<Live> = Mutex::new(Live {
    closing: false,
    paths: Vec::new(),
});

fn live() -> MutexGuard<'static, Live> {
    // A panic while the list was held leaves it as consistent as ever: a
    // path is pushed or removed whole.
    LIVE.lock().unwrap_or_else(|e| e.into_inner())
}

/// Remove every temporary this process has not yet renamed over its
/// target, and refuse to create any more. For an interrupt handler that
/// then ends the process: targets keep their previous contents, and no
/// half-written temporary is left beside them. Returns how many were
/// removed.
pub fn remove_live_temporaries() -> usize {
    let mut live = live();
    live.closing = true;
    let paths = std::mem::take(&mut live.paths);
    paths
        .iter()
        .filter(|p| std::fs::remove_file(p).is_ok())
        .count()
}

/// A temporary output file: on the list of live temporaries from its
/// creation until it is renamed over its target or removed on drop.
struct Temporary(Option<tempfile::TempPath>);

impl Temporary {
    /// Create the file `builder` describes in `dir`, opened for writing.
    fn create(builder: &tempfile::Builder, dir: &Path) -> std::io::Result<(Self, std::fs::File)> {
        let (file, path) = builder.tempfile_in(dir)?.into_parts();
        let mut live = live();
        if live.closing {
            drop(path);
            return Err(std::io::Error::new(
                std::io::ErrorKind::Interrupted,
                "interrupted: no new output is written",
            ));
        }
        live.paths.push(path.to_path_buf());
        Ok((Temporary(Some(path)), file))
    }

    fn path(&self) -> &Path {
        self.0.as_deref().unwrap_or(Path::new(""))
    }

    /// Rename the finished temporary over `path` and make the rename
    /// durable. The rename happens while the list is held, so an interrupt
    /// either finds the temporary listed and removes it, or finds it
    /// already renamed.
    fn persist(mut self, path: &Path) -> std::io::Result<()> {
        let Some(tmp) = self.0.take() else {
            return Err(std::io::Error::other("temporary already renamed"));
        };
        let name = tmp.to_path_buf();
        {
            let mut live = live();
            if let Err(e) = tmp.persist(path) {
                // Listed still: dropping `self` removes it.
                self.0 = Some(e.path);
                return Err(e.error);
            }
            live.paths.retain(|p| *p != name);
        }
        if let Ok(d) = std::fs::File::open(parent(path)) {
            let _ = d.sync_all();
        }
        Ok(())
    }
}

impl Drop for Temporary {
    fn drop(&mut self) {
        if let Some(tmp) = self.0.take() {
            let mut live = live();
            live.paths.retain(|p| p.as_path() != &*tmp);
            // Removes the file (if an interrupt has not already).
            drop(tmp);
        }
    }
}

/// A temporary file beside `path`, named `.<name>.<random><suffix>`.
fn temp_beside(path: &Path, suffix: &str) -> std::io::Result<(Temporary, std::fs::File)> {
    let name = path.file_name().ok_or_else(|| {
        std::io::Error::new(std::io::ErrorKind::InvalidInput, "path has no file name")
    })?;
    // The temporary's name must fit wherever the target's does (names are
    // limited to 255 bytes): a short stem of the target's name, then the
    // random part.
    let prefix = format!(".{}.", temp_stem(&name.to_string_lossy()));
    let mut b = tempfile::Builder::new();
    b.prefix(&prefix).suffix(suffix);
    // tempfile creates 0600; an output keeps the mode of the file it
    // replaces, and a new one gets the usual 0644.
    #[cfg(unix)]
    let mode = {
        use std::os::unix::fs::PermissionsExt;
        std::fs::metadata(path)
            .ok()
            .filter(|m| m.is_file())
            .map(|m| m.permissions())
            .unwrap_or_else(|| std::fs::Permissions::from_mode(0o644))
    };
    #[cfg(unix)]
    b.permissions(mode);
    Temporary::create(&b, parent(path))
}

/// Whether `name` is one of the temporary files [`write()`] or
/// [`write_via`] create for the target file named `target`.
pub fn is_temporary_of(name: &str, target: &str) -> bool {
    name.strip_prefix('.')
        .and_then(|rest| rest.strip_prefix(temp_stem(target).as_str()))
        .is_some_and(|rest| rest.starts_with('.') && rest.len() > 1)
}

/// The part of a target's name its temporaries start with: at most 32
/// characters, so a temporary's name fits wherever the target's does
/// (a name is at most 255 bytes; the random part and suffix follow).
fn temp_stem(target: &str) -> String {
    target.chars().take(32).collect()
}

/// Write `bytes` to `path` atomically (see the module's rules).
pub fn write(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    if let Target::Stream = target(path)? {
        let mut f = std::fs::OpenOptions::new().write(true).open(path)?;
        return f.write_all(bytes).and_then(|()| f.flush());
    }
    let (tmp, mut file) = temp_beside(path, ".tmp")?;
    file.write_all(bytes)?;
    file.sync_all()?;
    // On error the temporary file is removed when `tmp` drops.
    tmp.persist(path)
}

/// Produce `path` atomically with a writer that only takes a path (the
/// plotting and GIF backends): `produce` writes a temporary file of the
/// same extension (the backends pick the format by it), which then replaces
/// the target, or is streamed into it if the target is a device or FIFO.
/// If `produce` fails, the target is untouched and the temporary removed.
pub fn write_via<E: From<std::io::Error>>(
    path: &Path,
    produce: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), E> {
    let suffix = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    match target(path)? {
        Target::Stream => {
            // The device's directory (e.g. /dev) is not ours to write in.
            let (tmp, _) = Temporary::create(
                tempfile::Builder::new().prefix(".ncap-").suffix(&suffix),
                &std::env::temp_dir(),
            )?;
            produce(tmp.path())?;
            let bytes = std::fs::read(tmp.path())?;
            write(path, &bytes)?;
            Ok(())
        }
        Target::Replace => {
            let (tmp, _) = temp_beside(path, &suffix)?;
            produce(tmp.path())?;
            std::fs::File::open(tmp.path())?.sync_all()?;
            tmp.persist(path)?;
            Ok(())
        }
    }
}

/// Write several regular files as one change: every file's bytes go to a
/// temporary beside it and are flushed before any target is replaced, so an
/// error while writing (a full disk, a directory without write permission)
/// leaves every target as it was. Only the renames that follow can fail
/// part-way, which needs the file system to fail between two renames.
///
/// A path that is a link is written at the file it names, so the link
/// stays a link. A target that is not a regular file, or is named twice, is
/// refused before anything is written.
pub fn write_all(files: &[(&Path, &[u8])]) -> std::io::Result<()> {
    // An error, with the file it happened to.
    fn naming(path: &Path) -> impl Fn(std::io::Error) -> std::io::Error + Copy + '_ {
        move |e| std::io::Error::new(e.kind(), format!("{}: {e}", path.display()))
    }
    let mut staged: Vec<(Temporary, PathBuf)> = Vec::with_capacity(files.len());
    for (path, bytes) in files {
        let target = match std::fs::canonicalize(path) {
            Ok(resolved) => resolved,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => path.to_path_buf(),
            Err(e) => return Err(e),
        };
        if let Ok(m) = std::fs::metadata(&target) {
            if !m.is_file() {
                return Err(std::io::Error::new(
                    std::io::ErrorKind::InvalidInput,
                    format!("{} is not a regular file", path.display()),
                ));
            }
        }
        if staged.iter().any(|(_, t)| *t == target) {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!("{} is named twice", target.display()),
            ));
        }
        let named = naming(&target);
        let (tmp, mut file) = temp_beside(&target, ".tmp").map_err(named)?;
        file.write_all(bytes).map_err(named)?;
        file.sync_all().map_err(named)?;
        // Dropped on an error above or below: the temporaries go with it.
        staged.push((tmp, target));
    }
    for (tmp, target) in staged {
        tmp.persist(&target).map_err(naming(&target))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh directory, removed when the test passes (kept, for a look,
    /// when it fails).
    struct Scratch(std::path::PathBuf);

    impl std::ops::Deref for Scratch {
        type Target = Path;
        fn deref(&self) -> &Path {
            &self.0
        }
    }

    impl AsRef<Path> for Scratch {
        fn as_ref(&self) -> &Path {
            &self.0
        }
    }

    impl Drop for Scratch {
        fn drop(&mut self) {
            if !std::thread::panicking() {
                let _ = std::fs::remove_dir_all(&self.0);
            }
        }
    }

    fn scratch(name: &str) -> Scratch {
        let d = std::env::temp_dir().join(format!("ncap-atomic-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        Scratch(d)
    }

    fn entries(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn replaces_the_target_and_leaves_no_temporary() {
        let d = scratch("replace");
        let p = d.join("out.json");
        write(&p, b"old").unwrap();
        write(&p, b"new").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"new");
        assert_eq!(entries(&d), ["out.json"]);
    }

    #[cfg(unix)]
    #[test]
    fn a_planted_link_under_the_old_temporary_name_is_not_followed() {
        // The old scheme wrote `.<name>.tmp<pid>`: plant a link there (and
        // under `.tmp`) pointing at a victim file; the write must not touch it.
        let d = scratch("planted");
        let victim = d.join("victim");
        std::fs::write(&victim, b"precious").unwrap();
        for guess in [
            format!(".out.json.tmp{}", std::process::id()),
            ".out.json.tmp".into(),
        ] {
            std::os::unix::fs::symlink(&victim, d.join(guess)).unwrap();
        }
        write(&d.join("out.json"), b"data").unwrap();
        assert_eq!(std::fs::read(&victim).unwrap(), b"precious");
        assert_eq!(std::fs::read(d.join("out.json")).unwrap(), b"data");
    }

    #[test]
    fn a_device_is_written_into_not_replaced() {
        write(Path::new("/dev/null"), b"discarded").unwrap();
        let m = std::fs::metadata("/dev/null").unwrap();
        assert!(!m.is_file(), "/dev/null is still a device");
        write_via(Path::new("/dev/null"), |p| std::fs::write(p, b"x")).unwrap();
        assert!(!std::fs::metadata("/dev/null").unwrap().is_file());
    }

    #[cfg(unix)]
    #[test]
    fn a_new_file_is_0644_and_a_replaced_one_keeps_its_mode() {
        use std::os::unix::fs::PermissionsExt;
        let d = scratch("mode");
        let p = d.join("weights.json");
        write(&p, b"a").unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&p), 0o644);
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o600)).unwrap();
        write(&p, b"b").unwrap();
        assert_eq!(mode(&p), 0o600);
        let png = d.join("plot.png");
        write_via::<std::io::Error>(&png, |t| std::fs::write(t, b"x")).unwrap();
        assert_eq!(mode(&png), 0o644);
    }

    #[test]
    fn a_long_target_name_still_gets_a_temporary() {
        let dir = scratch("long");
        let name = "n".repeat(250);
        let path = dir.join(&name);
        write(&path, b"ok").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"ok");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        assert!(is_temporary_of(
            &format!(".{}.Ab12Cd", "n".repeat(32)),
            &name
        ));
    }

    #[test]
    fn temporaries_are_recognised_by_their_target() {
        assert!(is_temporary_of(
            ".checkpoint.json.Xy12ab.tmp",
            "checkpoint.json"
        ));
        assert!(is_temporary_of(
            ".learning_curve.png.Q1w2e3.png",
            "learning_curve.png"
        ));
        assert!(!is_temporary_of("checkpoint.json", "checkpoint.json"));
        assert!(!is_temporary_of(".checkpoint.json", "checkpoint.json"));
        assert!(!is_temporary_of(".checkpoint.jsonx.tmp", "checkpoint.json"));
        assert!(!is_temporary_of(".notes", "checkpoint.json"));
    }

    #[test]
    fn a_directory_target_is_an_error() {
        let d = scratch("dir");
        assert!(write(&d, b"x").is_err());
    }

    #[test]
    fn a_failed_producer_leaves_the_previous_file_and_no_temporary() {
        let d = scratch("failed");
        let p = d.join("plot.png");
        write(&p, b"previous").unwrap();
        let r: Result<(), std::io::Error> = write_via(&p, |tmp| {
            assert_eq!(tmp.extension().and_then(|e| e.to_str()), Some("png"));
            std::fs::write(tmp, b"half an ima")?;
            Err(std::io::Error::other("killed mid-render"))
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read(&p).unwrap(), b"previous");
        assert_eq!(entries(&d), ["plot.png"]);
        write_via::<std::io::Error>(&p, |tmp| std::fs::write(tmp, b"complete")).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"complete");
        assert_eq!(entries(&d), ["plot.png"]);
    }
    #[test]
    fn write_all_changes_every_file_or_none() {
        let d = scratch("all");
        let a = d.join("a.md");
        let b = d.join("b.md");
        write(&a, b"old a").unwrap();
        write(&b, b"old b").unwrap();
        write_all(&[(&a, b"new a"), (&b, b"new b")]).unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), b"new a");
        assert_eq!(std::fs::read(&b).unwrap(), b"new b");
        // The second target is a directory: the first is left as it was.
        let sub = d.join("sub");
        std::fs::create_dir(&sub).unwrap();
        assert!(write_all(&[(&a, b"newer a"), (&sub, b"x")]).is_err());
        assert_eq!(std::fs::read(&a).unwrap(), b"new a");
        // The same file twice, once through a link.
        #[cfg(unix)]
        {
            let link = d.join("link.md");
            std::os::unix::fs::symlink(&a, &link).unwrap();
            assert!(write_all(&[(&a, b"1"), (&link, b"2")]).is_err());
            assert_eq!(std::fs::read(&a).unwrap(), b"new a");
            // Through a link, the link's target changes and the link stays.
            write_all(&[(&link, b"via link")]).unwrap();
            assert_eq!(std::fs::read(&a).unwrap(), b"via link");
            assert!(std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink());
        }
        assert_eq!(entries(&d), ["a.md", "b.md", "link.md", "sub"]);
    }
}
