//! Writes that either happen whole or not at all: a temporary file beside the target, flushed
//! to disk (`fsync`), renamed over the target, and the folder synced, so that a crash or a
//! `SIGKILL` at any moment leaves either the old file or the new one, never a torn one.

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// The temporary path used while `path` is written.
pub fn temporary_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".partial");
    path.with_file_name(name)
}

/// Writes what `fill` produces to `path` atomically.
pub fn write_with(
    path: &Path,
    fill: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let tmp = temporary_path(path);
    let file = OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .open(&tmp)?;
    let mut writer = BufWriter::with_capacity(1 << 20, file);
    fill(&mut writer)?;
    let file = writer.into_inner().map_err(|e| e.into_error())?;
    file.sync_all()?;
    drop(file);
    std::fs::rename(&tmp, path)?;
    if let Some(dir) = path.parent() {
        // the rename itself is durable once the folder is synced (not possible everywhere)
        if let Ok(d) = File::open(if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        }) {
            let _ = d.sync_all();
        }
    }
    Ok(())
}

/// Checks, before any work, that `path` can later be written by [`write_with`]: it is not a
/// folder, and a file beside it can be created (a probe of this process's own, so that a
/// writer of `path` elsewhere keeps its temporary file), leaving a file already at `path` (an
/// earlier report) untouched.
pub fn check_writable(path: &Path) -> std::io::Result<()> {
    if path.is_dir() {
        return Err(std::io::Error::other(format!(
            "{} is a folder",
            path.display()
        )));
    }
    let mut name = temporary_path(path).into_os_string();
    name.push(format!(".check-{}", std::process::id()));
    let tmp = PathBuf::from(name);
    OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .open(&tmp)?;
    std::fs::remove_file(&tmp)
}

/// Writes `bytes` to `path` atomically.
pub fn write(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_with(path, |w| w.write_all(bytes))
}

/// Writes `value` as pretty-printed JSON to `path` atomically.
pub fn write_json(path: &Path, value: &impl serde::Serialize) -> std::io::Result<()> {
    let text = serde_json::to_string_pretty(value).expect("the value serialises to JSON");
    write(path, text.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checking_a_report_path_keeps_the_earlier_report() {
        let dir = std::env::temp_dir().join(format!("sedlbm-check-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let report = dir.join("report.md");
        std::fs::write(&report, "earlier").unwrap();
        check_writable(&report).unwrap();
        assert_eq!(std::fs::read_to_string(&report).unwrap(), "earlier");
        assert!(!temporary_path(&report).exists());
        // a folder is not a report path
        assert!(check_writable(&dir).is_err());
        // a folder that does not exist is reported, not created
        assert!(check_writable(&dir.join("missing").join("report.md")).is_err());
        assert!(!dir.join("missing").exists());
        write(&report, b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&report).unwrap(), "new");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_folder_is_claimed_once_and_a_stale_claim_taken_over() {
        let dir = std::env::temp_dir().join(format!("sedlbm-lock-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        {
            let _held = FolderLock::acquire(&dir).unwrap();
            assert!(dir.join(".lock").exists());
        }
        assert!(!dir.join(".lock").exists());
        // pid 1 always runs: its claim is respected
        std::fs::write(dir.join(".lock"), "1").unwrap();
        assert!(FolderLock::acquire(&dir)
            .unwrap_err()
            .contains("in use by process 1"));
        // a pid that does not run: taken over
        std::fs::write(dir.join(".lock"), "4000000000").unwrap();
        let taken = FolderLock::acquire(&dir).unwrap();
        assert_eq!(
            std::fs::read_to_string(dir.join(".lock")).unwrap(),
            std::process::id().to_string()
        );
        drop(taken);
        // an empty lock is waited for: its creator may be writing it
        std::fs::write(dir.join(".lock"), "").unwrap();
        let writer = {
            let lock = dir.join(".lock");
            std::thread::spawn(move || {
                std::thread::sleep(std::time::Duration::from_millis(50));
                std::fs::write(lock, "1").unwrap();
            })
        };
        assert!(FolderLock::acquire(&dir)
            .unwrap_err()
            .contains("in use by process 1"));
        writer.join().unwrap();
        // one that stays empty is abandoned: taken over
        std::fs::write(dir.join(".lock"), "").unwrap();
        assert!(FolderLock::acquire(&dir).is_ok());
        // garbage that holds no id (not even UTF-8) likewise
        std::fs::write(dir.join(".lock"), [0xff, 0xfe, 0x00]).unwrap();
        assert!(FolderLock::acquire(&dir).is_ok());
        // a guard whose lock was replaced meanwhile leaves the new owner's lock alone
        let held = FolderLock::acquire(&dir).unwrap();
        std::fs::write(dir.join(".lock"), "1").unwrap();
        drop(held);
        assert_eq!(std::fs::read_to_string(dir.join(".lock")).unwrap(), "1");
        std::fs::remove_file(dir.join(".lock")).unwrap();
        // no temporary file is left beside the lock
        let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
        assert!(left.is_empty(), "{left:?}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn replaces_the_file_and_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("sedlbm-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.txt");
        write(&path, b"one").unwrap();
        write(&path, b"two").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"two");
        assert!(!temporary_path(&path).exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

/// An exclusive claim on a folder for one process: the file `.lock` holds the owner's process
/// id and is removed when the guard is dropped. A lock whose owner no longer runs (killed with
/// SIGKILL, say) is taken over; one whose owner runs is refused.
///
/// The lock appears with its content already written: the id goes to a file of this process's
/// own, which is then hard-linked to `.lock` (the link fails if `.lock` exists), so another
/// process never reads a lock that is there but still empty. Where the file system has no hard
/// links, `.lock` is created exclusively and then written; an empty lock is then re-read for
/// two seconds before it counts as abandoned. A lock released while another process looks at
/// it is not removed by that process, and a guard removes the lock only while it holds its own
/// id. What remains: two processes that find the same stale lock at the same instant may both
/// take it over.
#[derive(Debug)]
pub struct FolderLock {
    path: PathBuf,
}

fn process_alive(pid: u32) -> bool {
    // where /proc is absent the owner is assumed alive (the safe side)
    !Path::new("/proc/self").exists() || Path::new(&format!("/proc/{pid}")).exists()
}

/// How long an empty lock file may still be its creator's, being written.
const EMPTY_LOCK_GRACE: std::time::Duration = std::time::Duration::from_secs(2);

/// What an existing lock file says.
enum LockOwner {
    /// The process id it holds.
    Process(u32),
    /// It no longer exists (released meanwhile).
    Gone,
    /// It holds no id, still after [`EMPTY_LOCK_GRACE`] (abandoned while being created, or
    /// garbage).
    NoId,
}

/// Reads the lock file at `path`; an error where it exists but cannot be read.
fn lock_owner(path: &Path) -> Result<LockOwner, String> {
    let start = std::time::Instant::now();
    loop {
        match std::fs::read(path) {
            Ok(bytes) => match String::from_utf8_lossy(&bytes).trim().parse::<u32>() {
                Ok(pid) => return Ok(LockOwner::Process(pid)),
                Err(_) if start.elapsed() < EMPTY_LOCK_GRACE => {
                    std::thread::sleep(std::time::Duration::from_millis(20))
                }
                Err(_) => return Ok(LockOwner::NoId),
            },
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(LockOwner::Gone),
            Err(e) => {
                return Err(format!(
                    "{}: {e}; if no sedlbm process uses the folder, delete the file",
                    path.display()
                ))
            }
        }
    }
}

/// Creates `path` holding `content` if it does not exist; `Ok(false)` if it does.
fn create_lock_file(path: &Path, content: &str) -> Result<bool, String> {
    let err = |p: &Path, e: std::io::Error| format!("{}: {e}", p.display());
    let own = path.with_file_name(format!(".lock.{}", std::process::id()));
    std::fs::write(&own, content).map_err(|e| err(&own, e))?;
    let linked = std::fs::hard_link(&own, path);
    let _ = std::fs::remove_file(&own);
    match linked {
        Ok(()) => Ok(true),
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Ok(false),
        // no hard links here: exclusive creation, then the id
        Err(_) => match OpenOptions::new().write(true).create_new(true).open(path) {
            Ok(mut f) => {
                write!(f, "{content}").map_err(|e| err(path, e))?;
                Ok(true)
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Ok(false),
            Err(e) => Err(err(path, e)),
        },
    }
}

impl FolderLock {
    /// Claims `dir` (which must exist).
    pub fn acquire(dir: &Path) -> Result<Self, String> {
        let path = dir.join(".lock");
        let me = std::process::id();
        for _ in 0..8 {
            if create_lock_file(&path, &me.to_string())? {
                return Ok(Self { path });
            }
            match lock_owner(&path)? {
                LockOwner::Process(pid) if pid != me && process_alive(pid) => {
                    return Err(format!(
                        "{} is in use by process {pid}; wait for it or stop it first",
                        dir.display()
                    ))
                }
                // released meanwhile: try again, removing nothing (it may be another's now)
                LockOwner::Gone => {}
                // a stale lock (its owner is gone) or one without an id: take it over
                LockOwner::Process(_) | LockOwner::NoId => {
                    let _ = std::fs::remove_file(&path);
                }
            }
        }
        Err(format!("cannot claim {}", dir.display()))
    }
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        // only a lock that is still ours (not taken over meanwhile as stale) is removed
        if let Ok(LockOwner::Process(pid)) = lock_owner(&self.path) {
            if pid == std::process::id() {
                let _ = std::fs::remove_file(&self.path);
            }
        }
    }
}
