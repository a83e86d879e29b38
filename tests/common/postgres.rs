//! A real PostgreSQL for the shared-store tests: `initdb` in a temporary
//! directory and `pg_ctl` on a free 127.0.0.1 port, from the machine's
//! PostgreSQL binaries (on PATH, or under /usr/lib/postgresql/*/bin). As root
//! the server runs as the `postgres` user (PostgreSQL refuses root). Stopped
//! (immediately) and removed when dropped.

use std::path::{Path, PathBuf};
use std::process::Command;

pub struct Postgres {
    dir: PathBuf,
    bin: PathBuf,
    pub port: u16,
    /// The server's options, to start it again the same way.
    opts: String,
}

/// The directory holding initdb and pg_ctl.
fn bin_dir() -> PathBuf {
    if let Ok(out) = Command::new("sh")
        .args(["-c", "command -v pg_ctl"])
        .output()
    {
        let p = String::from_utf8_lossy(&out.stdout).trim().to_string();
        if !p.is_empty() {
            let p = std::fs::canonicalize(&p).unwrap_or_else(|_| PathBuf::from(&p));
            return p.parent().unwrap().to_path_buf();
        }
    }
    let mut found: Vec<PathBuf> = std::fs::read_dir("/usr/lib/postgresql")
        .expect(
            "PostgreSQL binaries (pg_ctl on PATH or /usr/lib/postgresql): .ci/run installs them",
        )
        .filter_map(|e| e.ok().map(|e| e.path().join("bin")))
        .filter(|p| p.join("pg_ctl").exists())
        .collect();
    found.sort();
    found.pop().expect("pg_ctl under /usr/lib/postgresql/*/bin")
}

fn is_root() -> bool {
    Command::new("id")
        .arg("-u")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")
        .unwrap_or(false)
}

/// Run a PostgreSQL program, as `postgres` when this process is root.
fn pg(bin: &Path, program: &str, args: &[&str]) -> std::process::Output {
    let exe = bin.join(program);
    let out = if is_root() {
        Command::new("runuser")
            .args(["-u", "postgres", "--"])
            .arg(&exe)
            .args(args)
            .output()
    } else {
        Command::new(&exe).args(args).output()
    }
    .unwrap_or_else(|e| panic!("cannot run {}: {e}", exe.display()));
    assert!(
        out.status.success(),
        "{program} {args:?} failed: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

impl Postgres {
    /// A server for tests: no fsync (a test's data need not survive a
    /// power cut).
    pub fn start(name: &str) -> Postgres {
        Postgres::start_with(name, false)
    }

    /// A server with PostgreSQL's default durability (fsync, synchronous
    /// commit), for benchmarks that compare stores.
    pub fn start_durable(name: &str) -> Postgres {
        Postgres::start_with(name, true)
    }

    fn start_with(name: &str, durable: bool) -> Postgres {
        let bin = bin_dir();
        let dir = std::env::temp_dir().join(format!("msm-pg-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        if is_root() {
            assert!(Command::new("chown")
                .args(["-R", "postgres:postgres"])
                .arg(&dir)
                .status()
                .unwrap()
                .success());
        }
        let data = dir.join("data");
        let d = data.to_str().unwrap();
        pg(
            &bin,
            "initdb",
            &[
                "-D",
                d,
                "--auth=trust",
                "--username=msm",
                "-E",
                "UTF8",
                "--no-sync",
                "--no-instructions",
            ],
        );
        let port = free_port();
        let fast = if durable {
            ""
        } else {
            " -c fsync=off -c synchronous_commit=off -c full_page_writes=off"
        };
        let opts = format!(
            "-c listen_addresses=127.0.0.1 -p {port} -k {}{fast} -c max_connections=200",
            dir.display()
        );
        let pg = Postgres {
            dir,
            bin,
            port,
            opts,
        };
        pg.start_again();
        pg
    }

    /// Start the server (again, after [`Postgres::stop`] or
    /// [`Postgres::kill`]: then it recovers from its log), and wait until it
    /// accepts connections.
    pub fn start_again(&self) {
        let data = self.dir.join("data");
        let log = self.dir.join("log");
        pg(
            &self.bin,
            "pg_ctl",
            &[
                "-D",
                data.to_str().unwrap(),
                "-o",
                &self.opts,
                "-l",
                log.to_str().unwrap(),
                "-w",
                "-t",
                "60",
                "start",
            ],
        );
    }

    /// Stop the server as an operator would (`pg_ctl stop -m fast`: the
    /// sessions are ended, then it shuts down cleanly).
    pub fn stop(&self) {
        let data = self.dir.join("data");
        pg(
            &self.bin,
            "pg_ctl",
            &["-D", data.to_str().unwrap(), "-m", "fast", "-w", "stop"],
        );
    }

    /// Kill the server as a crash would: SIGKILL to the postmaster and to
    /// every process it started, none of them told; the next start recovers.
    pub fn kill(&self) {
        let pid_file = self.dir.join("data").join("postmaster.pid");
        let text = std::fs::read_to_string(&pid_file).expect("postmaster.pid");
        let postmaster: u32 = text.lines().next().unwrap().trim().parse().unwrap();
        // its children, by their parent in /proc/<pid>/stat
        let mut pids = vec![postmaster.to_string()];
        for e in std::fs::read_dir("/proc").unwrap().flatten() {
            let Ok(stat) = std::fs::read_to_string(e.path().join("stat")) else {
                continue;
            };
            // pid (comm) state ppid ...
            let after = &stat[stat.rfind(')').map_or(0, |i| i + 1)..];
            let ppid = after.split_whitespace().nth(1);
            if ppid == Some(postmaster.to_string().as_str()) {
                pids.push(e.file_name().to_string_lossy().into_owned());
            }
        }
        let status = Command::new("kill")
            .arg("-KILL")
            .args(&pids)
            .status()
            .unwrap();
        assert!(status.success(), "kill -KILL {pids:?}");
        // gone: the port is free again
        let t = std::time::Instant::now();
        while std::net::TcpStream::connect(("127.0.0.1", self.port)).is_ok() {
            assert!(
                t.elapsed().as_secs() < 30,
                "the killed server still listens"
            );
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
    }

    /// The database address for `msm serve --store`.
    pub fn url(&self) -> String {
        format!("postgres://msm@127.0.0.1:{}/postgres", self.port)
    }

    /// A client for the test's own queries.
    pub async fn client(&self) -> tokio_postgres::Client {
        let (client, conn) = tokio_postgres::connect(&self.url(), tokio_postgres::NoTls)
            .await
            .unwrap();
        tokio::spawn(conn);
        client
    }
}

impl Drop for Postgres {
    fn drop(&mut self) {
        let data = self.dir.join("data");
        let exe = self.bin.join("pg_ctl");
        let args = [
            "-D",
            data.to_str().unwrap(),
            "-m",
            "immediate",
            "-w",
            "stop",
        ];
        let _ = if is_root() {
            Command::new("runuser")
                .args(["-u", "postgres", "--"])
                .arg(&exe)
                .args(args)
                .output()
        } else {
            Command::new(&exe).args(args).output()
        };
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}
