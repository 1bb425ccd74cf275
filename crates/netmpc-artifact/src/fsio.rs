//! Safe, atomic file output shared by every writer of the workspace (docs/guarantees.md,
//! "What is atomic").
//!
//! - [`AtomicFile`]: a temporary file created **exclusively** (`create_new`, i.e.
//!   `O_CREAT | O_EXCL`, which never follows a symbolic link, not even a dangling one) under
//!   a random name in the destination's directory; on [`AtomicFile::commit`] it is flushed,
//!   `fsync`ed, renamed over the destination (a link at the destination is replaced, not
//!   followed) and the directory is `fsync`ed. Dropped without commit, the temporary file is
//!   removed: the destination is either the old file or the complete new one.
//! - [`write_atomic`]: the same for a byte string.
//! - [`RunDir`]: an output directory written completely or marked incomplete, never mixed
//!   with an older run: the `INCOMPLETE` marker is written first, the previous run's files
//!   are removed, the outputs are written, and the marker is removed last. A failed or
//!   interrupted command removes the directories it created (if nothing else is in them),
//!   or leaves the marker (with the reason) in a directory that existed before.
//! - [`fmt_f64`]: compact round-trip formatting of floats for CSV files.
use std::fs::{File, OpenOptions};
use std::hash::{BuildHasher, Hasher};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Name of the marker of a run directory that is being written or was not completed.
pub const INCOMPLETE: &str = "INCOMPLETE";

fn random_u64() -> u64 {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u64(COUNTER.fetch_add(1, Ordering::Relaxed));
    h.write_u32(std::process::id());
    if let Ok(d) = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH) {
        h.write_u128(d.as_nanos());
    }
    h.finish()
}

fn parent_dir(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

fn file_stem(path: &Path) -> String {
    path.file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into())
}

/// `fsync` a directory (makes a rename or an unlink in it durable). No-op off Unix.
pub fn sync_dir(dir: &Path) -> io::Result<()> {
    #[cfg(unix)]
    {
        File::open(dir)?.sync_all()?;
    }
    #[cfg(not(unix))]
    let _ = dir;
    Ok(())
}

/// Create a new file exclusively under a random name in `dir` (never follows links).
fn create_exclusive(dir: &Path, stem: &str, private: bool) -> io::Result<(File, PathBuf)> {
    let mut last = None;
    for _ in 0..16 {
        // `.tmp-<random>-<name>`: hidden, and the extension kept (image encoders use it).
        let p = dir.join(format!(".tmp-{:016x}-{stem}", random_u64()));
        let mut o = OpenOptions::new();
        o.write(true).create_new(true);
        #[cfg(unix)]
        if private {
            use std::os::unix::fs::OpenOptionsExt;
            o.mode(0o600);
        }
        #[cfg(not(unix))]
        let _ = private;
        match o.open(&p) {
            Ok(f) => return Ok((f, p)),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => last = Some(e),
            Err(e) => return Err(e),
        }
    }
    Err(last.unwrap_or_else(|| io::Error::other("no free temporary name")))
}

/// A file written under a temporary name and renamed into place on [`commit`](Self::commit).
pub struct AtomicFile {
    out: Option<BufWriter<File>>,
    tmp: PathBuf,
    dest: PathBuf,
}

impl AtomicFile {
    /// Start writing `dest` (nothing visible at `dest` until `commit`).
    pub fn create(dest: &Path) -> io::Result<Self> {
        Self::create_mode(dest, false)
    }

    /// [`create`](Self::create) for a secret: the file is created with mode `0600`.
    pub fn create_private(dest: &Path) -> io::Result<Self> {
        Self::create_mode(dest, true)
    }

    fn create_mode(dest: &Path, private: bool) -> io::Result<Self> {
        let (f, tmp) = create_exclusive(&parent_dir(dest), &file_stem(dest), private)?;
        Ok(Self {
            out: Some(BufWriter::with_capacity(1 << 16, f)),
            tmp,
            dest: dest.to_path_buf(),
        })
    }

    /// The final path.
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    /// Flush, `fsync`, rename over the destination, `fsync` the directory.
    pub fn commit(mut self) -> io::Result<()> {
        let out = self.out.take().expect("not committed yet");
        let f = out.into_inner().map_err(|e| e.into_error())?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&self.tmp, &self.dest)?;
        sync_dir(&parent_dir(&self.dest))
    }
}

impl AtomicFile {
    /// Flush and rename over the destination, without `fsync`: a reader (or a process
    /// that kills this one) sees the old or the new file whole, but a power loss may lose
    /// both. For snapshots taken inside a real-time loop, where an `fsync` can stall for
    /// several milliseconds.
    pub fn commit_unsynced(mut self) -> io::Result<()> {
        let out = self.out.take().expect("not committed yet");
        drop(out.into_inner().map_err(|e| e.into_error())?);
        std::fs::rename(&self.tmp, &self.dest)
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.out.as_mut().expect("open").write(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.out.as_mut().expect("open").flush()
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.out.take().is_some() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// A temporary path reserved for a writer that opens files by name itself (a plotting
/// backend): the file is created exclusively (empty) under a random name beside `dest`;
/// [`commit`](Self::commit) `fsync`s it and renames it over `dest`; dropped, it is removed.
pub struct TempPath {
    tmp: Option<PathBuf>,
    dest: PathBuf,
}

impl TempPath {
    pub fn reserve(dest: &Path) -> io::Result<Self> {
        let (f, tmp) = create_exclusive(&parent_dir(dest), &file_stem(dest), false)?;
        drop(f);
        Ok(Self {
            tmp: Some(tmp),
            dest: dest.to_path_buf(),
        })
    }
    /// The temporary path to write.
    pub fn path(&self) -> &Path {
        self.tmp.as_deref().expect("not committed")
    }
    pub fn commit(mut self) -> io::Result<()> {
        let tmp = self.tmp.take().expect("not committed");
        OpenOptions::new().write(true).open(&tmp)?.sync_all()?;
        std::fs::rename(&tmp, &self.dest)?;
        sync_dir(&parent_dir(&self.dest))
    }
}

impl Drop for TempPath {
    fn drop(&mut self) {
        if let Some(t) = self.tmp.take() {
            let _ = std::fs::remove_file(t);
        }
    }
}

/// Write `bytes` to `path` atomically (see [`AtomicFile`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(bytes)?;
    f.commit()
}

/// [`write_atomic`] without `fsync` ([`AtomicFile::commit_unsynced`]).
pub fn write_atomic_unsynced(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(bytes)?;
    f.commit_unsynced()
}

/// Shortest round-trip decimal of `v`, in scientific notation when `|v|` is tiny or huge
/// (`3.04e-47`, not 47 zeros), so that every CSV value is compact and parses back exactly.
/// An integral value keeps its decimal point (`1.0`, not `1`): a float column whose values
/// all happen to be integral (an input ratio of exactly 1 at the bound of U) is still read
/// as float by pandas and the csv readers that infer types.
pub fn fmt_f64(v: f64) -> String {
    let a = v.abs();
    if v != 0.0 && a.is_finite() && !(1e-5..1e16).contains(&a) {
        format!("{v:e}")
    } else if a.is_finite() && v == v.trunc() {
        format!("{v:.1}")
    } else {
        format!("{v}")
    }
}

/// An output directory written completely or marked incomplete (module doc).
pub struct RunDir {
    dir: PathBuf,
    guard: Option<DirGuard>,
    reason: String,
}

impl RunDir {
    /// Create `dir` (and missing parents), write the `INCOMPLETE` marker, and remove the
    /// files `stale` (names relative to `dir`) an earlier run may have left.
    pub fn prepare(dir: &Path, stale: &[&str]) -> io::Result<Self> {
        let guard = DirGuard::create(dir)?;
        if !dir.is_dir() {
            return Err(io::Error::other("exists and is not a directory"));
        }
        let rd = Self {
            dir: dir.to_path_buf(),
            guard: Some(guard),
            reason: "the command failed before it finished".into(),
        };
        rd.mark("being written (an earlier run's results were removed)")?;
        for name in stale {
            match std::fs::remove_file(dir.join(name)) {
                Ok(()) => {}
                Err(e) if e.kind() == io::ErrorKind::NotFound => {}
                Err(e) => return Err(e),
            }
        }
        sync_dir(dir)?;
        Ok(rd)
    }

    fn mark(&self, why: &str) -> io::Result<()> {
        write_atomic(
            &self.dir.join(INCOMPLETE),
            format!("this directory does not hold a complete run: {why}\n").as_bytes(),
        )
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// `dir/name`.
    pub fn join(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// Set the reason written into the marker if the run does not finish.
    pub fn set_reason(&mut self, why: impl Into<String>) {
        self.reason = why.into();
    }

    /// Every output is written: remove the marker (last).
    pub fn finish(mut self) -> io::Result<()> {
        std::fs::remove_file(self.dir.join(INCOMPLETE))?;
        sync_dir(&self.dir)?;
        if let Some(g) = self.guard.take() {
            g.keep();
        }
        Ok(())
    }
}

impl Drop for RunDir {
    /// Not finished: remove the directories this run created (when they hold nothing but
    /// the marker), else leave the marker with the reason.
    fn drop(&mut self) {
        let Some(g) = self.guard.take() else {
            return;
        };
        if g.created() {
            let _ = std::fs::remove_file(self.dir.join(INCOMPLETE));
        }
        drop(g);
        if self.dir.is_dir() {
            let _ = self.mark(&self.reason);
        }
    }
}

/// Create `dir` (and parents) for a command; the returned guard removes the directories it
/// created unless [`DirGuard::keep`] is called (a failed command leaves no empty directory).
pub struct DirGuard {
    created: Vec<PathBuf>,
}

impl DirGuard {
    pub fn create(dir: &Path) -> io::Result<Self> {
        let mut missing = Vec::new();
        let mut p = dir.to_path_buf();
        while !p.as_os_str().is_empty() && !p.exists() {
            missing.push(p.clone());
            match p.parent() {
                Some(q) => p = q.to_path_buf(),
                None => break,
            }
        }
        let mut created = Vec::new();
        for d in missing.into_iter().rev() {
            match std::fs::create_dir(&d) {
                Ok(()) => created.push(d),
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists => {}
                Err(e) => {
                    drop(Self { created });
                    return Err(e);
                }
            }
        }
        Ok(Self { created })
    }
    /// Whether this guard created any directory.
    pub fn created(&self) -> bool {
        !self.created.is_empty()
    }
    /// The command succeeded: keep the directories.
    pub fn keep(mut self) {
        self.created.clear();
    }
}

impl Drop for DirGuard {
    fn drop(&mut self) {
        for d in self.created.iter().rev() {
            if std::fs::remove_dir(d).is_err() {
                break;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmpdir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!(
            "netmpc-fsio-{tag}-{}-{:x}",
            std::process::id(),
            random_u64()
        ));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[cfg(unix)]
    #[test]
    fn planted_tmp_symlink_is_not_followed() {
        let d = tmpdir("sym");
        let victim = d.join("victim.txt");
        std::fs::write(&victim, "precious").unwrap();
        // The old predictable names.
        std::os::unix::fs::symlink(&victim, d.join("sym.json.tmp")).unwrap();
        std::os::unix::fs::symlink(&victim, d.join("sym.tmp")).unwrap();
        write_atomic(&d.join("sym.json"), b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
        assert_eq!(std::fs::read_to_string(d.join("sym.json")).unwrap(), "new");
        // A link at the destination is replaced, not followed.
        std::os::unix::fs::symlink(&victim, d.join("dest.json")).unwrap();
        write_atomic(&d.join("dest.json"), b"x").unwrap();
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
        assert!(!std::fs::symlink_metadata(d.join("dest.json"))
            .unwrap()
            .file_type()
            .is_symlink());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn uncommitted_file_leaves_nothing() {
        let d = tmpdir("drop");
        std::fs::write(d.join("a.csv"), "old").unwrap();
        {
            let mut f = AtomicFile::create(&d.join("a.csv")).unwrap();
            f.write_all(b"partial").unwrap();
        }
        assert_eq!(std::fs::read_to_string(d.join("a.csv")).unwrap(), "old");
        assert_eq!(std::fs::read_dir(&d).unwrap().count(), 1);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn run_dir_marks_removes_stale_and_cleans_up() {
        let d = tmpdir("run");
        let out = d.join("a/b");
        {
            let _r = RunDir::prepare(&out, &["x.csv"]).unwrap();
            assert!(out.join(INCOMPLETE).exists());
        }
        assert!(!d.join("a").exists(), "created dirs removed on failure");
        std::fs::create_dir_all(&out).unwrap();
        std::fs::write(out.join("x.csv"), "old run").unwrap();
        std::fs::write(out.join("keep.txt"), "user").unwrap();
        {
            let _r = RunDir::prepare(&out, &["x.csv"]).unwrap();
            assert!(!out.join("x.csv").exists());
        }
        assert!(
            out.join(INCOMPLETE).exists(),
            "pre-existing dir stays marked"
        );
        assert!(out.join("keep.txt").exists());
        let r = RunDir::prepare(&out, &["x.csv"]).unwrap();
        write_atomic(&r.join("x.csv"), b"new").unwrap();
        r.finish().unwrap();
        assert!(!out.join(INCOMPLETE).exists());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn dir_guard_removes_what_it_created() {
        let d = tmpdir("guard");
        drop(DirGuard::create(&d.join("p/q")).unwrap());
        assert!(!d.join("p").exists());
        DirGuard::create(&d.join("p/q")).unwrap().keep();
        assert!(d.join("p/q").is_dir());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn floats_are_compact_and_round_trip() {
        for v in [
            0.0,
            1.5,
            -2.25e-47,
            3.04e-47,
            1e20,
            0.1,
            123456.789,
            f64::MIN_POSITIVE,
        ] {
            let s = fmt_f64(v);
            assert!(s.len() < 26, "{s}");
            assert_eq!(s.parse::<f64>().unwrap(), v);
        }
        assert_eq!(fmt_f64(3.04e-47), "3.04e-47");
        assert_eq!(fmt_f64(0.5), "0.5");
        assert_eq!(fmt_f64(f64::NAN), "NaN");
        // integral values keep a decimal point (float columns stay float for pandas)
        assert_eq!(fmt_f64(1.0), "1.0");
        assert_eq!(fmt_f64(-3.0), "-3.0");
        assert_eq!(fmt_f64(0.0), "0.0");
        assert_eq!(fmt_f64(123456.0), "123456.0");
        assert_eq!(fmt_f64(1e20), "1e20");
    }
}
