//! Files in and out, whole or not at all.
//!
//! An output path is checked before any work ([`Output::check`]): its folder
//! exists and is writable, and it is not a folder itself. A regular file (new
//! or replaced) is written into a temporary file that has no name until it
//! is complete (`O_TMPFILE`, then `linkat` and a rename into place), so no
//! exit, not even an abort, leaves a temporary file behind; where the file
//! system has no `O_TMPFILE`, the temporary file is named and removed on
//! error, on drop and, once [`remove_temporaries_on_signals`] is called, on
//! SIGINT, SIGTERM, SIGHUP, SIGQUIT and SIGABRT. Anything that is not a
//! regular file (a device, a FIFO, `-`, `/dev/stdout`, `/dev/fd/N`) is
//! written directly, streaming, and never renamed over. Several outputs of
//! one command go through one [`Outputs`]: all are moved into place at
//! [`Outputs::commit`], or none.
//!
//! Input files are read with a bound that holds for pipes and devices too.
//!
//! The list of named temporary files a signal must remove is the crate's only
//! process-wide state; it is used only where `O_TMPFILE` is missing (and for
//! the instant between naming an `O_TMPFILE` file and renaming it).

use std::fs::File;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// Bytes of the buffer between a writer and its file.
pub const WRITE_BUFFER: usize = 1 << 20;

/// Why an output file could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The path names no file (`/`, `..`, empty, ending in `/`).
    #[error("{} is not a file path", path.display())]
    NotAFile {
        /// The path.
        path: PathBuf,
    },
    /// The path is a folder.
    #[error("{} is a folder, not a file", path.display())]
    IsAFolder {
        /// The path.
        path: PathBuf,
    },
    /// The folder it would be written in does not exist (or is not a folder).
    #[error("cannot create {}: the folder {} does not exist", path.display(), dir.display())]
    NoFolder {
        /// The output path.
        path: PathBuf,
        /// Its folder.
        dir: PathBuf,
    },
    /// The file or its folder cannot be written.
    #[error("{}: cannot write {}", path.display(), what.display())]
    NotWritable {
        /// The output path.
        path: PathBuf,
        /// The folder (or device) that refuses.
        what: PathBuf,
        /// Why.
        #[source]
        source: io::Error,
    },
    /// A file descriptor named by the path (`/dev/fd/N`) is not open.
    #[error("{}: file descriptor {fd} is not open", path.display())]
    NoDescriptor {
        /// The output path.
        path: PathBuf,
        /// The descriptor.
        fd: i32,
        /// Why.
        #[source]
        source: io::Error,
    },
    /// The temporary file (or the device) could not be opened.
    #[error("cannot create {}", path.display())]
    Create {
        /// The output path.
        path: PathBuf,
        /// Why.
        #[source]
        source: io::Error,
    },
    /// Writing failed.
    #[error("writing failed")]
    Io(#[from] io::Error),
    /// The exporter refused (a size limit) or its writer failed.
    #[error(transparent)]
    Export(#[from] crate::export::ExportError),
    /// The finished file could not be moved into place.
    #[error("cannot write {}", path.display())]
    Rename {
        /// The output path.
        path: PathBuf,
        /// Why.
        #[source]
        source: io::Error,
    },
}

/// An output path, checked: where and how it will be written.
#[derive(Debug)]
pub struct Output {
    path: PathBuf,
    kind: Kind,
}

#[derive(Debug)]
enum Kind {
    /// A regular file, new or replaced, at `target` (the path with its
    /// symbolic links followed): written through a temporary file.
    File { target: PathBuf },
    /// A descriptor of this process (`-`, `/dev/stdout`, `/dev/fd/N`): a
    /// duplicate of it, written directly.
    Descriptor(File),
    /// Not a regular file (a device, a FIFO): opened and written directly.
    Direct { target: PathBuf },
}

impl Output {
    /// Checks `path` as an output before any work: `-` (standard output), a
    /// descriptor, a device or FIFO that can be written, or a file (new or
    /// not) in a folder that exists and can be written.
    pub fn check(path: impl AsRef<Path>) -> Result<Output, OutputError> {
        let path = path.as_ref().to_path_buf();
        let kind = classify(&path)?;
        Ok(Output { path, kind })
    }

    /// The path as given.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Whether it is written directly (not a regular file: nothing to move
    /// into place, and what is written is out at once).
    pub fn is_direct(&self) -> bool {
        !matches!(self.kind, Kind::File { .. })
    }

    /// Whether it is this process's standard output (`-`, `/dev/stdout`,
    /// `/dev/fd/1`, or a descriptor open on the same file).
    pub fn is_stdout(&self) -> bool {
        match &self.kind {
            Kind::Descriptor(f) => same_file_as_stdout(f),
            _ => false,
        }
    }
}

/// Writes several outputs all or none: regular files are written into
/// temporary files and moved into place together by [`Outputs::commit`];
/// dropped without a commit (an error), it leaves none of them.
///
/// A file is in place (whole, under its name) once committed, but it stays
/// in the page cache until the system writes it out; [`Outputs::with_sync`]
/// makes each file durable (`fsync` before the rename) at the cost of
/// waiting for the disk.
#[derive(Debug, Default)]
pub struct Outputs {
    staged: Vec<(PathBuf, Temp)>,
    sync: bool,
}

impl Outputs {
    /// No output yet; files are not synced to the disk.
    pub fn new() -> Outputs {
        Outputs::default()
    }

    /// These outputs, each regular file synced to the disk (`fsync`) before
    /// it is moved into place when `sync` is true.
    pub fn with_sync(mut self, sync: bool) -> Outputs {
        self.sync = sync;
        self
    }

    /// Writes `out` with `write`: a regular file into its temporary file
    /// (moved into place at [`Outputs::commit`]), anything else directly now.
    pub fn write<E>(
        &mut self,
        out: &Output,
        write: impl FnOnce(&mut dyn Write) -> Result<(), E>,
    ) -> Result<(), E>
    where
        E: From<OutputError>,
    {
        match &out.kind {
            Kind::File { target } => {
                let dir = folder_of(target);
                let temp = Temp::create(dir, target).map_err(|source| OutputError::Create {
                    path: out.path.clone(),
                    source,
                })?;
                let mut w = io::BufWriter::with_capacity(WRITE_BUFFER, temp.file());
                write(&mut w)?;
                w.flush().map_err(OutputError::Io)?;
                drop(w);
                if self.sync {
                    temp.file().sync_all().map_err(OutputError::Io)?;
                }
                self.staged.push((target.clone(), temp));
                Ok(())
            }
            Kind::Descriptor(file) => write_direct(file, write),
            Kind::Direct { target } => {
                let file = std::fs::OpenOptions::new()
                    .write(true)
                    .open(target)
                    .map_err(|source| OutputError::Create {
                        path: out.path.clone(),
                        source,
                    })?;
                write_direct(&file, write)
            }
        }
    }

    /// Moves every written regular file into place. Should one fail, the
    /// ones this call already moved are removed again and the rest dropped.
    pub fn commit(mut self) -> Result<(), OutputError> {
        let staged = std::mem::take(&mut self.staged);
        let mut done: Vec<PathBuf> = Vec::with_capacity(staged.len());
        let mut rest = staged.into_iter();
        while let Some((target, temp)) = rest.next() {
            if let Err(source) = temp.persist(&target) {
                for p in &done {
                    let _ = std::fs::remove_file(p);
                }
                // The rest are dropped (and so removed) with the iterator.
                drop(rest);
                return Err(OutputError::Rename {
                    path: target,
                    source,
                });
            }
            done.push(target);
        }
        Ok(())
    }
}

/// Writes `path` whole or not at all: [`Output::check`], then one
/// [`Outputs`] written and committed. A failure leaves no half-written file
/// (and no temporary one).
pub fn write_atomic<E>(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> Result<(), E>,
) -> Result<(), E>
where
    E: From<OutputError>,
{
    let out = Output::check(path)?;
    let mut outputs = Outputs::new();
    outputs.write(&out, write)?;
    outputs.commit()?;
    Ok(())
}

fn write_direct<E>(
    file: &File,
    write: impl FnOnce(&mut dyn Write) -> Result<(), E>,
) -> Result<(), E>
where
    E: From<OutputError>,
{
    let mut w = io::BufWriter::with_capacity(WRITE_BUFFER, file);
    write(&mut w)?;
    w.flush().map_err(OutputError::Io)?;
    Ok(())
}

/// The folder a file at `target` lives in (`.` for a bare name).
fn folder_of(target: &Path) -> &Path {
    match target.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// Most symbolic links followed from an output path.
const MAX_LINKS: usize = 40;

fn classify(path: &Path) -> Result<Kind, OutputError> {
    let not_a_file = || OutputError::NotAFile {
        path: path.to_path_buf(),
    };
    if path.as_os_str() == "-" {
        return descriptor(path, 1);
    }
    let text = path.as_os_str().as_encoded_bytes();
    if text.is_empty() || text.ends_with(b"/") || path.file_name().is_none() {
        return Err(not_a_file());
    }
    // Follow the links of the last component: to a descriptor of this
    // process, or to the file they end at (which may not exist yet).
    let mut target = path.to_path_buf();
    for _ in 0..MAX_LINKS {
        if let Some(fd) = descriptor_number(&target) {
            return descriptor(path, fd);
        }
        match std::fs::symlink_metadata(&target) {
            Ok(m) if m.file_type().is_symlink() => {
                let link = std::fs::read_link(&target).map_err(|source| OutputError::Create {
                    path: path.to_path_buf(),
                    source,
                })?;
                target = folder_of(&target).join(link);
            }
            _ => break,
        }
    }
    match std::fs::metadata(&target) {
        Ok(m) if m.is_dir() => Err(OutputError::IsAFolder {
            path: path.to_path_buf(),
        }),
        Ok(m) if m.is_file() => {
            check_folder(path, &target)?;
            Ok(Kind::File { target })
        }
        Ok(_) => {
            writable(&target, false).map_err(|source| OutputError::NotWritable {
                path: path.to_path_buf(),
                what: target.clone(),
                source,
            })?;
            Ok(Kind::Direct { target })
        }
        // Missing, or under something that is not a folder: its folder is checked.
        Err(e)
            if matches!(
                e.kind(),
                io::ErrorKind::NotFound | io::ErrorKind::NotADirectory
            ) =>
        {
            if target.file_name().is_none() {
                return Err(not_a_file());
            }
            check_folder(path, &target)?;
            Ok(Kind::File { target })
        }
        Err(source) => Err(OutputError::Create {
            path: path.to_path_buf(),
            source,
        }),
    }
}

/// The folder of `target` exists, is a folder and can be written.
fn check_folder(path: &Path, target: &Path) -> Result<(), OutputError> {
    let dir = folder_of(target);
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => writable(dir, true).map_err(|source| OutputError::NotWritable {
            path: path.to_path_buf(),
            what: dir.to_path_buf(),
            source,
        }),
        _ => Err(OutputError::NoFolder {
            path: path.to_path_buf(),
            dir: dir.to_path_buf(),
        }),
    }
}

/// `Some(n)` when `path` names descriptor `n` of this process
/// (`/proc/self/fd/n`, `/dev/fd/n`, `/proc/<pid>/fd/n`).
fn descriptor_number(path: &Path) -> Option<i32> {
    let n: i32 = path.file_name()?.to_str()?.parse().ok()?;
    let parent = std::fs::canonicalize(path.parent()?).ok()?;
    let own = Path::new("/proc").join(std::process::id().to_string());
    let is_fd_dir = parent == own.join("fd")
        || (parent.starts_with(own.join("task")) && parent.file_name()? == "fd");
    is_fd_dir.then_some(n)
}

#[cfg(unix)]
mod sys {
    //! The system calls behind outputs: permissions, descriptors,
    //! unnamed temporary files and the signal handler.

    use std::ffi::CString;
    use std::fs::File;
    use std::io;
    use std::os::unix::ffi::OsStrExt;
    use std::os::unix::fs::OpenOptionsExt;
    use std::os::unix::io::{AsRawFd, FromRawFd};
    use std::path::Path;
    use std::sync::atomic::{AtomicPtr, Ordering};

    fn c_path(p: &Path) -> io::Result<CString> {
        CString::new(p.as_os_str().as_bytes())
            .map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, "a NUL byte in the path"))
    }

    /// `access(W_OK)` (and `X_OK` for a folder), as the effective user.
    pub(super) fn writable(p: &Path, folder: bool) -> io::Result<()> {
        let c = c_path(p)?;
        let mode = libc::W_OK | if folder { libc::X_OK } else { 0 };
        // SAFETY: a valid C string; faccessat reads it only.
        let r = unsafe { libc::faccessat(libc::AT_FDCWD, c.as_ptr(), mode, libc::AT_EACCESS) };
        if r == 0 {
            Ok(())
        } else {
            Err(io::Error::last_os_error())
        }
    }

    /// A duplicate of descriptor `fd` (close-on-exec).
    pub(super) fn dup(fd: i32) -> io::Result<File> {
        // SAFETY: fcntl on any integer is safe; a new descriptor is owned by the File.
        let new = unsafe { libc::fcntl(fd, libc::F_DUPFD_CLOEXEC, 3) };
        if new < 0 {
            return Err(io::Error::last_os_error());
        }
        // SAFETY: `new` is a fresh descriptor nothing else owns.
        Ok(unsafe { File::from_raw_fd(new) })
    }

    /// Whether `f` is open on the same file as descriptor 1.
    pub(super) fn same_as_stdout(f: &File) -> bool {
        let stat = |fd: i32| {
            let mut s = std::mem::MaybeUninit::<libc::stat>::uninit();
            // SAFETY: fstat fills the struct on success.
            (unsafe { libc::fstat(fd, s.as_mut_ptr()) } == 0).then(|| {
                // SAFETY: initialised by the successful fstat.
                let s = unsafe { s.assume_init() };
                (s.st_dev, s.st_ino)
            })
        };
        matches!((stat(f.as_raw_fd()), stat(1)), (Some(a), Some(b)) if a == b)
    }

    /// An unnamed file in `dir` (`O_TMPFILE`), or `None` where the file
    /// system (or the kernel, or a missing `/proc`) does not allow one.
    pub(super) fn unnamed_in(dir: &Path) -> io::Result<Option<File>> {
        if !Path::new("/proc/self/fd").is_dir() {
            return Ok(None);
        }
        match std::fs::OpenOptions::new()
            .write(true)
            .custom_flags(libc::O_TMPFILE)
            .mode(0o666)
            .open(dir)
        {
            Ok(f) => Ok(Some(f)),
            Err(e)
                if matches!(
                    e.raw_os_error(),
                    Some(libc::EOPNOTSUPP | libc::EISDIR | libc::EINVAL | libc::ENOENT)
                ) =>
            {
                Ok(None)
            }
            Err(e) => Err(e),
        }
    }

    /// Gives the unnamed file `f` the name `to` (which must not exist).
    pub(super) fn link(f: &File, to: &Path) -> io::Result<()> {
        let from = c_path(&Path::new("/proc/self/fd").join(f.as_raw_fd().to_string()))?;
        let to = c_path(to)?;
        // SAFETY: valid C strings.
        let r = unsafe {
            libc::linkat(
                libc::AT_FDCWD,
                from.as_ptr(),
                libc::AT_FDCWD,
                to.as_ptr(),
                libc::AT_SYMLINK_FOLLOW,
            )
        };
        if r == 0 {
            Ok(())
        } else {
            Err(io::Error::last_os_error())
        }
    }

    /// Slots of the named temporary files a signal removes: leaked C
    /// strings, null when free. Never freed, so the handler can read one
    /// while another thread clears its slot.
    static PENDING: [AtomicPtr<libc::c_char>; 64] =
        [const { AtomicPtr::new(std::ptr::null_mut()) }; 64];

    /// A named temporary file's place in the list of those a signal removes.
    #[derive(Debug)]
    pub(super) struct Pending(Option<usize>);

    impl Pending {
        /// Lists `p` (when a slot is free).
        pub(super) fn add(p: &Path) -> Pending {
            let Ok(c) = c_path(p) else {
                return Pending(None);
            };
            let raw = c.into_raw();
            for (i, slot) in PENDING.iter().enumerate() {
                if slot
                    .compare_exchange(
                        std::ptr::null_mut(),
                        raw,
                        Ordering::SeqCst,
                        Ordering::SeqCst,
                    )
                    .is_ok()
                {
                    return Pending(Some(i));
                }
            }
            // SAFETY: `raw` came from into_raw and was stored nowhere.
            drop(unsafe { CString::from_raw(raw) });
            Pending(None)
        }
    }

    impl Drop for Pending {
        fn drop(&mut self) {
            if let Some(i) = self.0 {
                // The string is leaked on purpose (see PENDING).
                PENDING[i].store(std::ptr::null_mut(), Ordering::SeqCst);
            }
        }
    }

    extern "C" fn on_signal(sig: libc::c_int) {
        for slot in &PENDING {
            let p = slot.load(Ordering::SeqCst);
            if !p.is_null() {
                // SAFETY: a C string that is never freed; unlink is async-signal-safe.
                unsafe { libc::unlink(p) };
            }
        }
        // SAFETY: signal and raise are async-signal-safe; the default
        // action then ends the process as the signal would have.
        unsafe {
            libc::signal(sig, libc::SIG_DFL);
            libc::raise(sig);
        }
    }

    /// The signals whose default action ends the process and that a user
    /// or the allocator sends during a long write.
    const SIGNALS: [libc::c_int; 5] = [
        libc::SIGINT,
        libc::SIGTERM,
        libc::SIGHUP,
        libc::SIGQUIT,
        libc::SIGABRT,
    ];

    /// Installs the handler for each of [`SIGNALS`] whose action is the default.
    pub(super) fn install() {
        for sig in SIGNALS {
            // SAFETY: sigaction with a zeroed struct reads the current action;
            // the handler installed is async-signal-safe.
            unsafe {
                let mut old: libc::sigaction = std::mem::zeroed();
                if libc::sigaction(sig, std::ptr::null(), &mut old) != 0
                    || old.sa_sigaction != libc::SIG_DFL
                {
                    continue;
                }
                let mut new: libc::sigaction = std::mem::zeroed();
                new.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
                libc::sigemptyset(&mut new.sa_mask);
                new.sa_flags = libc::SA_RESETHAND;
                libc::sigaction(sig, &new, std::ptr::null_mut());
            }
        }
    }
}

#[cfg(not(unix))]
mod sys {
    //! Outputs without Unix: named temporary files only.

    use std::fs::File;
    use std::io;
    use std::path::Path;

    pub(super) fn writable(_: &Path, _: bool) -> io::Result<()> {
        Ok(())
    }
    pub(super) fn dup(_: i32) -> io::Result<File> {
        Err(io::Error::other("descriptors are not supported here"))
    }
    pub(super) fn same_as_stdout(_: &File) -> bool {
        false
    }
    pub(super) fn unnamed_in(_: &Path) -> io::Result<Option<File>> {
        Ok(None)
    }
    pub(super) fn link(_: &File, _: &Path) -> io::Result<()> {
        Err(io::Error::other("unnamed files are not supported here"))
    }
    #[derive(Debug)]
    pub(super) struct Pending;
    impl Pending {
        pub(super) fn add(_: &Path) -> Pending {
            Pending
        }
    }
    pub(super) fn install() {}
}

use sys::{same_as_stdout as same_file_as_stdout, writable};

fn descriptor(path: &Path, fd: i32) -> Result<Kind, OutputError> {
    sys::dup(fd)
        .map(Kind::Descriptor)
        .map_err(|source| OutputError::NoDescriptor {
            path: path.to_path_buf(),
            fd,
            source,
        })
}

/// Removes the named temporary files of unfinished outputs when SIGINT,
/// SIGTERM, SIGHUP, SIGQUIT or SIGABRT (a failed allocation) ends the
/// process; signals the program already handles or ignores are left alone.
/// Unnamed temporary files (`O_TMPFILE`) need nothing: they vanish with the
/// process. Call once, early (the binary does); calling again does nothing.
pub fn remove_temporaries_on_signals() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(sys::install);
}

/// A temporary file on its way to becoming an output.
#[derive(Debug)]
enum Temp {
    /// Unnamed (`O_TMPFILE`): nothing to remove, whatever happens.
    Unnamed(File),
    /// Named, listed for removal by a signal, removed on drop.
    Named {
        file: File,
        path: PathBuf,
        /// Unlisted when dropped.
        _pending: sys::Pending,
    },
}

/// A name for a temporary file beside `target`: `.NAME.tmp-PID-N`.
fn temp_name(dir: &Path, target: &Path) -> PathBuf {
    use std::sync::atomic::{AtomicU64, Ordering};
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let name = target
        .file_name()
        .map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned());
    dir.join(format!(".{name}.tmp-{}-{n}", std::process::id()))
}

impl Temp {
    /// A temporary file in `dir` for `target`: unnamed where the file system allows.
    fn create(dir: &Path, target: &Path) -> io::Result<Temp> {
        if let Some(file) = sys::unnamed_in(dir)? {
            return Ok(Temp::Unnamed(file));
        }
        Temp::named(dir, target)
    }

    /// A named temporary file in `dir`, listed before it exists.
    fn named(dir: &Path, target: &Path) -> io::Result<Temp> {
        let path = temp_name(dir, target);
        let pending = sys::Pending::add(&path);
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&path)?;
        Ok(Temp::Named {
            file,
            path,
            _pending: pending,
        })
    }

    fn file(&self) -> &File {
        match self {
            Temp::Unnamed(f) | Temp::Named { file: f, .. } => f,
        }
    }

    /// Moves the finished file to `target` (replacing what is there).
    fn persist(mut self, target: &Path) -> io::Result<()> {
        match &mut self {
            Temp::Unnamed(file) => {
                // linkat cannot replace a file: name it beside the target,
                // listed for the signal handler, then rename it over.
                let path = temp_name(folder_of(target), target);
                let pending = sys::Pending::add(&path);
                sys::link(file, &path)?;
                let r = std::fs::rename(&path, target);
                if r.is_err() {
                    let _ = std::fs::remove_file(&path);
                }
                drop(pending);
                r
            }
            Temp::Named { path, .. } => {
                std::fs::rename(&*path, target)?;
                // Moved: nothing left to remove on drop.
                *path = PathBuf::new();
                Ok(())
            }
        }
    }
}

impl Drop for Temp {
    fn drop(&mut self) {
        if let Temp::Named { path, .. } = self {
            if !path.as_os_str().is_empty() {
                let _ = std::fs::remove_file(path);
            }
        }
    }
}

/// Why an input file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// Opening or reading failed.
    #[error("cannot read {}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: io::Error,
    },
    /// More bytes than the limit.
    #[error("{}: more than the {what} limit of {limit} bytes", path.display())]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// What the limit is for (`grammar file`, `mesh file`).
        what: &'static str,
        /// The limit, bytes.
        limit: u64,
    },
    /// The content is not what the reader expects (seen in its first bytes).
    #[error("{}: {message}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// Bytes read at a time by [`read_checked`].
pub const READ_CHUNK: usize = 1 << 20;

/// Reads a whole file of at most `limit` bytes; `what` names the limit in
/// the error. The bound holds for pipes and devices too (`/dev/stdin`,
/// `/dev/zero`), whose size is not known in advance.
pub fn read_limited(path: &Path, limit: u64, what: &'static str) -> Result<Vec<u8>, ReadError> {
    read_checked(path, limit, what, &mut |_, _| Ok(()))
}

/// A check of what [`read_checked`] read so far: `(bytes, new)` with `new`
/// where the latest chunk starts; an `Err` stops the read with its message.
pub type ChunkCheck<'a> = dyn FnMut(&[u8], usize) -> Result<(), String> + 'a;

/// [`read_limited`], calling `check(bytes, new)` after every chunk read
/// (`bytes`: all read so far, `new`: where the new chunk starts), which stops
/// the read with its message: a device of the wrong content fails after its
/// first chunk, not at the limit.
pub fn read_checked(
    path: &Path,
    limit: u64,
    what: &'static str,
    check: &mut ChunkCheck<'_>,
) -> Result<Vec<u8>, ReadError> {
    use std::io::Read;
    let io = |source| ReadError::Io {
        path: path.to_path_buf(),
        source,
    };
    let too_large = || ReadError::TooLarge {
        path: path.to_path_buf(),
        what,
        limit,
    };
    let mut file = File::open(path).map_err(io)?;
    let meta = file.metadata().map_err(io)?;
    if meta.is_dir() {
        return Err(io(io::Error::new(
            io::ErrorKind::IsADirectory,
            "a folder, not a file",
        )));
    }
    let size = if meta.is_file() { meta.len() } else { 0 };
    if size > limit {
        return Err(too_large());
    }
    let mut bytes = Vec::with_capacity(size as usize);
    loop {
        let start = bytes.len();
        if start as u64 > limit {
            return Err(too_large());
        }
        let room = (limit + 1 - start as u64).min(READ_CHUNK as u64) as usize;
        bytes.resize(start + room, 0);
        let mut filled = start;
        while filled < start + room {
            match file.read(&mut bytes[filled..start + room]) {
                Ok(0) => break,
                Ok(n) => filled += n,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(io(e)),
            }
        }
        bytes.truncate(filled);
        if filled == start {
            return Ok(bytes);
        }
        if filled as u64 > limit {
            return Err(too_large());
        }
        check(&bytes, start).map_err(|message| ReadError::Invalid {
            path: path.to_path_buf(),
            message,
        })?;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("sylva-output-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn entries(d: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_failed_write_leaves_nothing() {
        let d = temp_dir("fail");
        let p = d.join("x.bin");
        let r: Result<(), OutputError> = write_atomic(&p, |w| {
            w.write_all(b"half")?;
            Err(OutputError::Io(io::Error::other("stop")))
        });
        assert!(r.is_err());
        assert_eq!(entries(&d), Vec::<String>::new(), "no file left");
        write_atomic::<OutputError>(&p, |w| Ok(w.write_all(b"whole")?)).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"whole");
        // Replaced whole.
        write_atomic::<OutputError>(&p, |w| Ok(w.write_all(b"again")?)).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"again");
        assert_eq!(entries(&d), ["x.bin"]);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn named_temporary_files_are_removed_on_error_and_moved_on_commit() {
        let d = temp_dir("named");
        let target = d.join("n.bin");
        let t = Temp::named(&d, &target).unwrap();
        assert_eq!(entries(&d).len(), 1, "the named file exists while written");
        drop(t);
        assert_eq!(entries(&d), Vec::<String>::new());
        let t = Temp::named(&d, &target).unwrap();
        t.file().write_all(b"done").unwrap();
        t.persist(&target).unwrap();
        assert_eq!(entries(&d), ["n.bin"]);
        assert_eq!(std::fs::read(&target).unwrap(), b"done");
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn outputs_are_all_or_none() {
        let d = temp_dir("all");
        let (a, b) = (
            Output::check(d.join("a")).unwrap(),
            Output::check(d.join("b")).unwrap(),
        );
        let mut outs = Outputs::new();
        outs.write::<OutputError>(&a, |w| Ok(w.write_all(b"a")?))
            .unwrap();
        let e = outs.write::<OutputError>(&b, |_| Err(io::Error::other("no").into()));
        assert!(e.is_err());
        drop(outs);
        assert_eq!(entries(&d), Vec::<String>::new(), "a is not left without b");
        let mut outs = Outputs::new();
        outs.write::<OutputError>(&a, |w| Ok(w.write_all(b"a")?))
            .unwrap();
        outs.write::<OutputError>(&b, |w| Ok(w.write_all(b"b")?))
            .unwrap();
        assert_eq!(
            entries(&d),
            Vec::<String>::new(),
            "nothing before the commit"
        );
        outs.commit().unwrap();
        assert_eq!(entries(&d), ["a", "b"]);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn paths_are_checked_before_any_work() {
        let d = temp_dir("check");
        let msg = |p: PathBuf| Output::check(p).unwrap_err().to_string();
        assert!(msg(d.clone()).ends_with("is a folder, not a file"));
        assert!(msg(d.join("none/x.glb")).contains("none does not exist"));
        std::fs::write(d.join("f"), "").unwrap();
        assert!(msg(d.join("f/x.glb")).contains("does not exist"));
        assert!(msg(PathBuf::from("")).contains("is not a file path"));
        assert!(msg(d.join("dir/")).contains("is not a file path"));
        // A link to a file: the file is replaced, the link stays.
        #[cfg(unix)]
        {
            std::fs::write(d.join("real"), "old").unwrap();
            std::os::unix::fs::symlink("real", d.join("link")).unwrap();
            write_atomic::<OutputError>(&d.join("link"), |w| Ok(w.write_all(b"new")?)).unwrap();
            assert!(std::fs::symlink_metadata(d.join("link"))
                .unwrap()
                .file_type()
                .is_symlink());
            assert_eq!(std::fs::read(d.join("real")).unwrap(), b"new");
        }
        assert!(!Output::check(d.join("x.glb")).unwrap().is_direct());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn descriptors_are_written_directly() {
        let out = Output::check("-").unwrap();
        assert!(out.is_direct() && out.is_stdout());
        let out = Output::check("/dev/fd/1").unwrap();
        assert!(out.is_direct() && out.is_stdout());
        let e = Output::check("/dev/fd/999").unwrap_err().to_string();
        assert!(e.contains("descriptor 999 is not open"), "{e}");
    }

    /// The child process of `no_temporary_file_survives_a_signal`: makes a
    /// temporary file in `SYLVA_SIGNAL_DIR` (named, or unnamed when
    /// `SYLVA_SIGNAL_UNNAMED` is set) and ends by the signal in
    /// `SYLVA_SIGNAL` (0: a failed allocation). Without them it does nothing.
    #[cfg(unix)]
    #[test]
    #[ignore = "run by no_temporary_file_survives_a_signal in a child process"]
    fn signal_child() {
        let (Ok(dir), Ok(sig)) = (
            std::env::var("SYLVA_SIGNAL_DIR"),
            std::env::var("SYLVA_SIGNAL"),
        ) else {
            return;
        };
        remove_temporaries_on_signals();
        let dir = PathBuf::from(dir);
        let target = dir.join("out.glb");
        let t = if std::env::var_os("SYLVA_SIGNAL_UNNAMED").is_some() {
            Temp::create(&dir, &target).unwrap()
        } else {
            Temp::named(&dir, &target).unwrap()
        };
        t.file().write_all(b"half a file").unwrap();
        match sig.parse::<i32>().unwrap() {
            0 => std::alloc::handle_alloc_error(std::alloc::Layout::new::<[u8; 4096]>()),
            // SAFETY: raising a signal in this process.
            s => unsafe {
                libc::raise(s);
            },
        }
        panic!("still running after signal {sig}");
    }

    #[cfg(unix)]
    #[test]
    fn no_temporary_file_survives_a_signal() {
        use std::os::unix::process::ExitStatusExt;
        let cases = [
            (libc::SIGINT, libc::SIGINT, false),
            (libc::SIGTERM, libc::SIGTERM, false),
            (libc::SIGHUP, libc::SIGHUP, false),
            (0, libc::SIGABRT, false),
            (libc::SIGKILL, libc::SIGKILL, true),
            (0, libc::SIGABRT, true),
        ];
        for (raise, ends_by, unnamed) in cases {
            let d = temp_dir(&format!("signal-{raise}-{unnamed}"));
            let mut c = std::process::Command::new(std::env::current_exe().unwrap());
            c.args(["--exact", "output::tests::signal_child", "--ignored"])
                .env("SYLVA_SIGNAL_DIR", &d)
                .env("SYLVA_SIGNAL", raise.to_string())
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::null());
            if unnamed {
                c.env("SYLVA_SIGNAL_UNNAMED", "1");
            }
            let status = c.status().unwrap();
            assert_eq!(status.signal(), Some(ends_by), "{raise}: {status:?}");
            assert_eq!(
                entries(&d),
                Vec::<String>::new(),
                "signal {raise}, unnamed {unnamed}"
            );
            std::fs::remove_dir_all(&d).unwrap();
        }
    }

    #[test]
    fn reads_are_bounded_even_without_a_size() {
        let d = temp_dir("read");
        let p = d.join("g.lsys");
        std::fs::write(&p, "axiom: A\n").unwrap();
        assert_eq!(read_limited(&p, 9, "test").unwrap(), b"axiom: A\n");
        let e = read_limited(&p, 8, "test").unwrap_err().to_string();
        assert!(e.contains("limit of 8 bytes"), "{e}");
        // A device that never ends: refused at the limit, not read forever.
        let e = read_limited(Path::new("/dev/zero"), 1 << 20, "test")
            .unwrap_err()
            .to_string();
        assert!(e.contains("more than the test limit"), "{e}");
        // A check stops it at its first chunk.
        let mut calls = 0;
        let e = read_checked(Path::new("/dev/zero"), 1 << 40, "test", &mut |b, _| {
            calls += 1;
            if b[0] == 0 {
                Err("zeros".into())
            } else {
                Ok(())
            }
        })
        .unwrap_err()
        .to_string();
        assert!(e.ends_with("/dev/zero: zeros") && calls == 1, "{e}");
        let e = read_limited(&d, 10, "test").unwrap_err();
        assert!(matches!(e, ReadError::Io { .. }), "{e}");
        std::fs::remove_dir_all(&d).unwrap();
    }
}
