//! Outputs that appear whole or not at all.
//!
//! A file or directory `NAME` is written under a temporary name beside it,
//! `.NAME.PID.tmp` (PID the writing process), and renamed into place once
//! complete. A directory that replaces an earlier one moves the earlier
//! one aside to `.NAME.PID.old` first and removes it after the new one is
//! in place, so the earlier report stays readable until the new one is
//! whole. Temporaries left by a process that was killed (its PID no longer
//! running) are removed by the next write of the same name; an earlier
//! directory caught between its two renames is put back.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

/// The folder `path` is in (`.` for a bare name) and its file name.
///
/// # Errors
/// A path without a file name (`/`, `..`).
pub fn split(path: &Path) -> io::Result<(PathBuf, String)> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .filter(|n| *n != "." && *n != "..")
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "not a file or folder name"))?
        .to_string_lossy()
        .into_owned();
    Ok((dir, name))
}

/// The temporary name of `name` for this process, with `suffix` (`tmp`
/// or `old`).
pub fn temporary(dir: &Path, name: &str, suffix: &str) -> PathBuf {
    dir.join(format!(".{name}.{}.{suffix}", std::process::id()))
}

/// Whether a process with this id is running. Without `/proc` (not Linux)
/// every process is taken to be running, so nothing of another's is
/// removed.
fn running(pid: u32) -> bool {
    let proc = Path::new("/proc");
    !proc.is_dir() || proc.join(pid.to_string()).exists()
}

/// The temporaries of `name` in `dir` left by processes no longer running:
/// `(path, is_old)`.
fn stale(dir: &Path, name: &str) -> Vec<(PathBuf, bool)> {
    let Ok(entries) = fs::read_dir(dir) else {
        return Vec::new();
    };
    let prefix = format!(".{name}.");
    let own = std::process::id();
    entries
        .flatten()
        .filter_map(|e| {
            let file = e.file_name().to_string_lossy().into_owned();
            let rest = file.strip_prefix(&prefix)?;
            let (pid, suffix) = rest.split_once('.')?;
            let pid: u32 = pid.parse().ok()?;
            let is_old = match suffix {
                "tmp" => false,
                "old" => true,
                _ => return None,
            };
            (pid != own && !running(pid)).then(|| (e.path(), is_old))
        })
        .collect()
}

/// Removes what killed writers of `name` left in `dir`; an earlier
/// directory moved aside but never replaced is renamed back to `name`.
pub fn clean(dir: &Path, name: &str) {
    let target = dir.join(name);
    for (path, is_old) in stale(dir, name) {
        if is_old && !target.exists() && fs::rename(&path, &target).is_ok() {
            continue;
        }
        let _ = if path.is_dir() {
            fs::remove_dir_all(&path)
        } else {
            fs::remove_file(&path)
        };
    }
}

/// Writes the directory `target` whole: `fill` writes into a fresh
/// temporary directory beside it, which replaces `target` once `fill`
/// has succeeded. On failure nothing new is left behind and an earlier
/// `target` is untouched.
///
/// `is_ours` says whether an existing `target` may be replaced (it holds
/// an earlier output of the same kind): a folder that does not is refused
/// rather than deleted.
///
/// # Errors
/// `fill`'s error, or an [`io::Error`] (wrapped by `io`) creating,
/// renaming or removing.
pub fn write_dir<T, E>(
    target: &Path,
    is_ours: impl Fn(&Path) -> bool,
    io: impl Fn(&Path, &'static str, io::Error) -> E,
    fill: impl FnOnce(&Path) -> Result<T, E>,
) -> Result<T, E> {
    let (dir, name) = split(target).map_err(|e| io(target, "write", e))?;
    fs::create_dir_all(&dir).map_err(|e| io(&dir, "create", e))?;
    clean(&dir, &name);
    if target.exists() {
        let empty = fs::read_dir(target).is_ok_and(|mut d| d.next().is_none());
        if !(target.is_dir() && (empty || is_ours(target))) {
            return Err(io(
                target,
                "replace",
                io::Error::new(
                    io::ErrorKind::AlreadyExists,
                    "it exists and is not an earlier output of this command; \
                     choose another output folder or remove it",
                ),
            ));
        }
    }
    let tmp = temporary(&dir, &name, "tmp");
    if tmp.exists() {
        fs::remove_dir_all(&tmp).map_err(|e| io(&tmp, "remove", e))?;
    }
    fs::create_dir(&tmp).map_err(|e| io(&tmp, "create", e))?;
    let discard = |tmp: &Path| {
        let _ = fs::remove_dir_all(tmp);
    };
    let value = match fill(&tmp) {
        Ok(v) => v,
        Err(e) => {
            discard(&tmp);
            return Err(e);
        }
    };
    let old = temporary(&dir, &name, "old");
    let had_old = target.exists();
    if had_old {
        if let Err(e) = fs::rename(target, &old) {
            discard(&tmp);
            return Err(io(target, "move aside", e));
        }
    }
    if let Err(e) = fs::rename(&tmp, target) {
        if had_old {
            let _ = fs::rename(&old, target);
        }
        discard(&tmp);
        return Err(io(target, "move into place", e));
    }
    if had_old {
        let _ = fs::remove_dir_all(&old);
    }
    Ok(value)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d =
            std::env::temp_dir().join(format!("frictionlab-staged-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    fn io_err(p: &Path, action: &'static str, e: io::Error) -> String {
        format!("{}: {action}: {e}", p.display())
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_failed_fill_leaves_the_earlier_directory_and_no_temporary() {
        let d = scratch("fail");
        let target = d.join("report");
        let ok = write_dir(
            &target,
            |_| true,
            io_err,
            |t| fs::write(t.join("a.txt"), "first").map_err(|e| e.to_string()),
        );
        assert!(ok.is_ok());
        let failed: Result<(), String> = write_dir(
            &target,
            |_| true,
            io_err,
            |t| {
                fs::write(t.join("a.txt"), "second").unwrap();
                Err("the figure failed".into())
            },
        );
        assert_eq!(failed.unwrap_err(), "the figure failed");
        assert_eq!(fs::read_to_string(target.join("a.txt")).unwrap(), "first");
        assert_eq!(names(&d), ["report"]);
        let _ = fs::remove_dir_all(&d);
    }

    #[test]
    fn a_new_directory_replaces_the_old_one_whole() {
        let d = scratch("replace");
        let target = d.join("report");
        fs::create_dir_all(&target).unwrap();
        fs::write(target.join("stale.svg"), "old").unwrap();
        write_dir(
            &target,
            |_| true,
            io_err,
            |t| fs::write(t.join("new.svg"), "new").map_err(|e| e.to_string()),
        )
        .unwrap();
        assert_eq!(names(&target), ["new.svg"]);
        assert_eq!(names(&d), ["report"]);
        let _ = fs::remove_dir_all(&d);
    }

    #[test]
    fn a_folder_that_is_not_an_earlier_output_is_refused_not_deleted() {
        let d = scratch("foreign");
        let target = d.join("thesis");
        fs::create_dir_all(&target).unwrap();
        fs::write(target.join("chapter1.tex"), "precious").unwrap();
        let e = write_dir(
            &target,
            |p| p.join("report.html").exists(),
            io_err,
            |_| Ok::<(), String>(()),
        )
        .unwrap_err();
        assert!(e.contains("not an earlier output"), "{e}");
        assert_eq!(
            fs::read_to_string(target.join("chapter1.tex")).unwrap(),
            "precious"
        );
        let _ = fs::remove_dir_all(&d);
    }

    #[test]
    fn temporaries_of_dead_writers_are_cleaned_and_a_stranded_old_one_restored() {
        let d = scratch("stale");
        // No process has these ids (above Linux's pid_max): their temporaries
        // are stale.
        let dead_tmp = d.join(".report.4294967295.tmp");
        fs::create_dir_all(&dead_tmp).unwrap();
        fs::write(d.join(".index.html.4294967295.tmp"), "half").unwrap();
        let dead_old = d.join(".report.4294967294.old");
        fs::create_dir_all(&dead_old).unwrap();
        fs::write(dead_old.join("report.html"), "earlier").unwrap();
        // Someone else's file that merely looks similar stays.
        fs::write(d.join(".report.notes"), "mine").unwrap();
        clean(&d, "report");
        clean(&d, "index.html");
        assert_eq!(names(&d), [".report.notes", "report"]);
        assert_eq!(
            fs::read_to_string(d.join("report/report.html")).unwrap(),
            "earlier"
        );
        let _ = fs::remove_dir_all(&d);
    }
}
