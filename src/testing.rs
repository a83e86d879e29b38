//! A real `msm serve` for integration tests: started on a free 127.0.0.1
//! port (`--port 0`) with a fresh data directory, removed again when the
//! [`Server`] is dropped (which also kills the process).
//!
//! ```no_run
//! # async fn demo() -> std::io::Result<()> {
//! use msm::testing::Server;
//!
//! let server = Server::builder().args(["--workers", "1"]).start()?;
//! let client = server.client();
//! let id = client.submit(r#"{"network": {"kind": "cubic", "spacing": 0.5},
//!     "shape": {"kind": "box", "size": [4, 1, 1]}, "material": {"youngs_modulus": 250},
//!     "scenes": [{"kind": "moduli"}]}"#).await.unwrap();
//! let result = client.wait(&id).await.unwrap().into_result().unwrap();
//! assert!(result.network.nodes > 0);
//! # Ok(())
//! # }
//! ```
//!
//! The `msm` binary is, in this order: the one given
//! ([`Builder::binary`], [`Server::with_binary`]; in this crate's own tests
//! `env!("CARGO_BIN_EXE_msm")`); the `MSM_BIN` environment variable; `msm`
//! next to the running test executable (cargo puts tests in
//! `target/<profile>/deps/` and the binary in `target/<profile>/`: the case of
//! this crate's tests, and of a workspace that builds the binary, e.g. with
//! `cargo build --bins` first); `msm` on `PATH` (`cargo install msm`).

use std::ffi::{OsStr, OsString};
use std::io::{self, BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// How long a server may take to print its address.
const START_TIMEOUT: Duration = Duration::from_secs(60);
/// How long [`Server::terminate`] waits for the process to end.
const STOP_TIMEOUT: Duration = Duration::from_secs(30);

/// How a [`Server`] is started; [`Server::builder`].
#[derive(Debug, Default)]
pub struct Builder {
    binary: Option<PathBuf>,
    data: Option<PathBuf>,
    args: Vec<OsString>,
    env: Vec<(OsString, OsString)>,
    token: Option<String>,
    stderr: Option<Stdio>,
}

impl Builder {
    /// The `msm` binary to run (see the module docs for the default).
    pub fn binary(mut self, path: impl Into<PathBuf>) -> Builder {
        self.binary = Some(path.into());
        self
    }

    /// Serve from this data directory (`--data`), created if missing and
    /// kept when the server is dropped: to restart a server on the same
    /// store. Without it the server gets a temporary directory of its own.
    pub fn data_dir(mut self, dir: impl Into<PathBuf>) -> Builder {
        self.data = Some(dir.into());
        self
    }

    /// One more argument of `msm serve` (`--workers`, `--queue`, ...).
    pub fn arg(mut self, arg: impl AsRef<OsStr>) -> Builder {
        self.args.push(arg.as_ref().to_owned());
        self
    }

    /// More arguments of `msm serve`.
    pub fn args<I, S>(mut self, args: I) -> Builder
    where
        I: IntoIterator<Item = S>,
        S: AsRef<OsStr>,
    {
        self.args
            .extend(args.into_iter().map(|a| a.as_ref().to_owned()));
        self
    }

    /// An environment variable of the server (`RUST_LOG` is `warn` unless
    /// set here).
    pub fn env(mut self, key: impl AsRef<OsStr>, value: impl AsRef<OsStr>) -> Builder {
        self.env
            .push((key.as_ref().to_owned(), value.as_ref().to_owned()));
        self
    }

    /// Start the server with this bearer token (`MSM_TOKEN`; at least 16
    /// characters): [`Server::client`] then sends it.
    pub fn token(mut self, token: impl Into<String>) -> Builder {
        let token = token.into();
        self = self.env("MSM_TOKEN", &token);
        self.token = Some(token);
        self
    }

    /// Where the server's log goes (default: nowhere).
    pub fn stderr(mut self, stderr: impl Into<Stdio>) -> Builder {
        self.stderr = Some(stderr.into());
        self
    }

    /// Start the process without waiting for it to listen (several servers
    /// starting together): then [`Starting::listening`].
    pub fn spawn(self) -> io::Result<Starting> {
        let binary = match self.binary {
            Some(b) => b,
            None => find_binary()?,
        };
        let (data, temporary) = match self.data {
            Some(d) => (d, false),
            None => (temp_dir()?, true),
        };
        let mut cmd = Command::new(&binary);
        cmd.args(["serve", "--port", "0", "--data"])
            .arg(&data)
            .args(&self.args)
            .env("RUST_LOG", "warn")
            .envs(self.env.iter().map(|(k, v)| (k, v)))
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(self.stderr.unwrap_or_else(Stdio::null));
        let child = match cmd.spawn() {
            Ok(c) => c,
            Err(e) => {
                if temporary {
                    let _ = std::fs::remove_dir_all(&data);
                }
                return Err(io::Error::new(
                    e.kind(),
                    format!("cannot start {}: {e}", binary.display()),
                ));
            }
        };
        Ok(Starting {
            server: Server {
                child,
                base: String::new(),
                data,
                temporary,
                token: self.token,
            },
        })
    }

    /// Start the server and wait until it listens.
    pub fn start(self) -> io::Result<Server> {
        self.spawn()?.listening()
    }
}

/// A server process started and not yet known to listen
/// ([`Builder::spawn`]). Dropped, it is killed.
#[derive(Debug)]
pub struct Starting {
    server: Server,
}

impl Starting {
    /// The process id.
    pub fn pid(&self) -> u32 {
        self.server.child.id()
    }

    /// Wait (at most a minute) for the first line the server prints,
    /// `msm listening on http://127.0.0.1:PORT`.
    pub fn listening(self) -> io::Result<Server> {
        let mut server = self.server;
        server.base = base_url_of(&mut server.child)?;
        Ok(server)
    }
}

/// A running `msm serve`. Dropped, it is killed (SIGKILL) and its temporary
/// data directory removed.
#[derive(Debug)]
pub struct Server {
    child: Child,
    base: String,
    data: PathBuf,
    temporary: bool,
    /// For [`Server::client`].
    #[cfg_attr(not(feature = "client"), allow(dead_code))]
    token: Option<String>,
}

impl Server {
    /// How to start one: binary, data directory, arguments, environment.
    pub fn builder() -> Builder {
        Builder::default()
    }

    /// [`Server::builder`] with this `msm` binary.
    pub fn with_binary(path: impl Into<PathBuf>) -> Builder {
        Builder::default().binary(path)
    }

    /// A server with the defaults: the binary found as the module docs say,
    /// a temporary data directory, no token.
    pub fn start() -> io::Result<Server> {
        Builder::default().start()
    }

    /// `http://127.0.0.1:PORT`.
    pub fn base(&self) -> &str {
        &self.base
    }

    /// The URL of `path` (`/jobs`) on this server.
    pub fn url(&self, path: &str) -> String {
        format!("{}{}", self.base, path)
    }

    /// The process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// The data directory the server serves from.
    pub fn data_dir(&self) -> &Path {
        &self.data
    }

    /// A client of this server, with its token if it was started with one.
    #[cfg(feature = "client")]
    pub fn client(&self) -> crate::client::Client {
        let c = crate::client::Client::new(self.base.clone());
        match &self.token {
            Some(t) => c.with_token(t.clone()),
            None => c,
        }
    }

    /// A graceful stop: SIGTERM (running jobs get `--grace-seconds`), then
    /// wait for the process to end (at most 30 s, then an error). Elsewhere
    /// than on Unix, a kill. `msm serve` installs its handler before it
    /// prints the listening line, so a SIGTERM at any moment after
    /// [`Server::start`] returns is a graceful stop.
    pub async fn terminate(&mut self) -> io::Result<ExitStatus> {
        if let Some(st) = self.child.try_wait()? {
            return Ok(st);
        }
        sigterm(&mut self.child)?;
        let t = Instant::now();
        loop {
            if let Some(st) = self.child.try_wait()? {
                return Ok(st);
            }
            if t.elapsed() > STOP_TIMEOUT {
                return Err(io::Error::new(
                    io::ErrorKind::TimedOut,
                    format!(
                        "msm serve (pid {}) did not stop within {} s of SIGTERM",
                        self.child.id(),
                        STOP_TIMEOUT.as_secs()
                    ),
                ));
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }

    /// A real kill (SIGKILL), not a graceful stop; waits for the process.
    /// A temporary data directory goes with the server.
    pub fn kill(mut self) -> io::Result<ExitStatus> {
        self.child.kill()?;
        self.child.wait()
    }

    /// The process, for what this type does not cover (signals, waits).
    pub fn child_mut(&mut self) -> &mut Child {
        &mut self.child
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        if self.temporary {
            let _ = std::fs::remove_dir_all(&self.data);
        }
    }
}

#[cfg(unix)]
fn sigterm(child: &mut Child) -> io::Result<()> {
    let pid = libc::pid_t::try_from(child.id())
        .map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, "pid out of range"))?;
    // SAFETY: kill(2) takes a pid and a signal number and touches no memory.
    if unsafe { libc::kill(pid, libc::SIGTERM) } == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

#[cfg(not(unix))]
fn sigterm(child: &mut Child) -> io::Result<()> {
    child.kill()
}

/// The base URL a starting `msm serve` prints on its first line of standard
/// output (`msm listening on http://127.0.0.1:PORT`), waited for at most a
/// minute. The rest of its standard output is read and dropped, so that the
/// server never blocks on a full pipe.
pub fn base_url_of(child: &mut Child) -> io::Result<String> {
    let stdout = child.stdout.take().ok_or_else(|| {
        io::Error::new(
            io::ErrorKind::InvalidInput,
            "the server's standard output is not piped (or was read already)",
        )
    })?;
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let mut reader = BufReader::new(stdout);
        let mut line = String::new();
        let read = reader.read_line(&mut line).map(|_| line);
        let _ = tx.send(read);
        let _ = io::copy(&mut reader, &mut io::sink());
    });
    let line = match rx.recv_timeout(START_TIMEOUT) {
        Ok(read) => read?,
        Err(_) => {
            let _ = child.kill();
            return Err(io::Error::new(
                io::ErrorKind::TimedOut,
                format!(
                    "msm serve did not listen within {} s",
                    START_TIMEOUT.as_secs()
                ),
            ));
        }
    };
    match line.trim().strip_prefix("msm listening on ") {
        Some(base) => Ok(base.to_string()),
        None => {
            // it stopped (a held lock, a bad flag): say how
            if !line.is_empty() {
                let _ = child.kill();
            }
            let status = child.wait().ok();
            Err(io::Error::other(format!(
                "msm serve did not start: first line {line:?}, exit {status:?}"
            )))
        }
    }
}

/// The `msm` binary: `MSM_BIN`, else next to the running executable (or
/// one directory up, out of cargo's `deps/`), else on `PATH`.
pub fn find_binary() -> io::Result<PathBuf> {
    let name = format!("msm{}", std::env::consts::EXE_SUFFIX);
    if let Some(p) = std::env::var_os("MSM_BIN") {
        let p = PathBuf::from(p);
        return if p.is_file() {
            Ok(p)
        } else {
            Err(io::Error::new(
                io::ErrorKind::NotFound,
                format!("MSM_BIN is {}, which is not a file", p.display()),
            ))
        };
    }
    let exe = std::env::current_exe()?;
    let near = exe
        .ancestors()
        .skip(1)
        .take(2)
        .map(|d| d.join(&name))
        .find(|p| p.is_file() && Some(p.as_path()) != Some(exe.as_path()));
    if let Some(p) = near {
        return Ok(p);
    }
    if let Some(path) = std::env::var_os("PATH") {
        if let Some(p) = std::env::split_paths(&path)
            .map(|d| d.join(&name))
            .find(|p| p.is_file())
        {
            return Ok(p);
        }
    }
    Err(io::Error::new(
        io::ErrorKind::NotFound,
        format!(
            "no msm binary: set MSM_BIN, build it next to the tests (cargo build --bins), \
             or pass it to Server::with_binary (looked next to {})",
            exe.display()
        ),
    ))
}

/// A new empty directory under the system's temporary directory.
fn temp_dir() -> io::Result<PathBuf> {
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let nanos = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    loop {
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        let dir =
            std::env::temp_dir().join(format!("msm-server-{}-{n}-{nanos:08x}", std::process::id()));
        match std::fs::create_dir(&dir) {
            Ok(()) => return Ok(dir),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
}
