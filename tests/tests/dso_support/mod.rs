//! Helpers of the client-library tests: a daemon on its own runtime in a
//! thread (so the blocking client API and C programs can use it), the built
//! cdylib, and compiling C programs against `vtex.h`.
#![allow(dead_code)]

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Mutex, PoisonError};

use tokio::sync::oneshot;

pub const WORLD: &str = "world-110m.svgz";

/// A daemon serving the bundled textures on 127.0.0.1, port 0, on a runtime
/// of its own. Dropping it stops the daemon and joins its thread.
#[derive(Debug)]
pub struct ThreadDaemon {
    addr: SocketAddr,
    stop: Option<oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

/// The daemon settings of these tests.
pub fn test_config() -> vtexd::Config {
    let mut config = vtexd::Config::new(vtex_tests::textures_dir());
    config.raster_threads = 2;
    config
}

impl ThreadDaemon {
    pub fn start() -> ThreadDaemon {
        ThreadDaemon::with_config(test_config())
    }

    pub fn with_config(config: vtexd::Config) -> ThreadDaemon {
        ThreadDaemon::on_port(0, config)
    }

    /// On a given port (0: any free one).
    pub fn on_port(port: u16, config: vtexd::Config) -> ThreadDaemon {
        let listener =
            std::net::TcpListener::bind(("127.0.0.1", port)).expect("bind the daemon's port");
        listener
            .set_nonblocking(true)
            .expect("non-blocking listener");
        let addr = listener.local_addr().expect("local address");
        let (stop, stopped) = oneshot::channel::<()>();
        let thread = std::thread::spawn(move || {
            let runtime = tokio::runtime::Builder::new_multi_thread()
                .worker_threads(2)
                .enable_all()
                .build()
                .expect("daemon runtime");
            runtime.block_on(async move {
                let listener = tokio::net::TcpListener::from_std(listener).expect("tokio listener");
                vtexd::run(listener, config, async move {
                    let _ = stopped.await;
                })
                .await
                .expect("daemon failed");
            });
        });
        ThreadDaemon {
            addr,
            stop: Some(stop),
            thread: Some(thread),
        }
    }

    pub fn port(&self) -> u16 {
        self.addr.port()
    }

    pub fn endpoint(&self) -> String {
        format!("http://{}", self.addr)
    }

    /// Stops the daemon and waits for it.
    pub fn stop(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        if let Some(stop) = self.stop.take() {
            let _ = stop.send(());
        }
        if let Some(thread) = self.thread.take() {
            thread.join().expect("daemon thread panicked");
        }
    }
}

impl Drop for ThreadDaemon {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// A port on 127.0.0.1 that nobody listens on while this lives: a socket
/// bound to it without listening holds it, so a connection is refused, and
/// a daemon another test starts on port 0 meanwhile cannot be given it (a
/// port bound and released at once could be, and then it answers).
pub struct DeadPort {
    _held: socket2::Socket,
    pub port: u16,
}

pub fn dead_port() -> DeadPort {
    use socket2::{Domain, Protocol, SockAddr, Socket, Type};
    let socket =
        Socket::new(Domain::IPV4, Type::STREAM, Some(Protocol::TCP)).expect("a TCP socket");
    let any = std::net::SocketAddr::from(([127, 0, 0, 1], 0));
    socket.bind(&SockAddr::from(any)).expect("bind port 0");
    let port = socket
        .local_addr()
        .expect("local address")
        .as_socket()
        .expect("an IPv4 address")
        .port();
    DeadPort {
        _held: socket,
        port,
    }
}

/// The workspace's target profile folder (`target/debug`), found from the
/// running test executable (`target/debug/deps/<test>`).
pub fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    exe.parent()
        .and_then(Path::parent)
        .expect("test executable lives in <target>/<profile>/deps")
        .to_path_buf()
}

/// The folder holding the built `libvtex_client.so`.
pub fn cdylib_dir() -> PathBuf {
    let profile = profile_dir();
    for dir in [profile.join("deps"), profile.clone()] {
        if dir.join("libvtex_client.so").is_file() {
            assert_fresh(&dir.join("libvtex_client.so"));
            return dir;
        }
    }
    panic!(
        "libvtex_client.so is not in {} or its deps/ folder: build the client library \
         (cargo build -p vtex-client) before running the C-ABI tests",
        profile.display()
    );
}

/// The .so has one name for every build of the crate, so an older build can
/// be left behind by a build of other targets: refuse to test C against code
/// older than the client's sources.
fn assert_fresh(so: &Path) {
    fn newest(dir: &Path) -> Option<std::time::SystemTime> {
        std::fs::read_dir(dir)
            .ok()?
            .flatten()
            .filter_map(|e| {
                let path = e.path();
                if path.is_dir() {
                    newest(&path)
                } else {
                    e.metadata().and_then(|m| m.modified()).ok()
                }
            })
            .max()
    }
    let client = repo_root().join("client-dso");
    let sources = [client.join("src"), client.join("Cargo.toml")]
        .iter()
        .filter_map(|p| {
            if p.is_dir() {
                newest(p)
            } else {
                std::fs::metadata(p).and_then(|m| m.modified()).ok()
            }
        })
        .max();
    let built = std::fs::metadata(so).and_then(|m| m.modified()).ok();
    if let (Some(built), Some(sources)) = (built, sources) {
        assert!(
            built >= sources,
            "{} is older than the client's sources: run `cargo build -p vtex-client` (or the \
             whole `cargo test --workspace --all-targets`) so the C tests load the current code",
            so.display()
        );
    }
}

pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Compiles C sources against `vtex.h` and the built library; returns the
/// executable. Fails the test with the compiler's output if it fails.
pub fn compile_c(name: &str, sources: &[PathBuf]) -> PathBuf {
    compile_c_linking(name, sources, true)
}

/// As [`compile_c`]; `link` false leaves the library to be loaded at run
/// time with dlopen.
pub fn compile_c_linking(name: &str, sources: &[PathBuf], link: bool) -> PathBuf {
    // Tests of one binary run in parallel: compile each program once.
    static COMPILED: Mutex<Vec<(String, PathBuf)>> = Mutex::new(Vec::new());
    let mut compiled = COMPILED.lock().unwrap_or_else(PoisonError::into_inner);
    if let Some((_, exe)) = compiled.iter().find(|(n, _)| n == name) {
        return exe.clone();
    }
    let exe = compile_c_uncached(name, sources, link);
    compiled.push((name.to_owned(), exe.clone()));
    exe
}

fn compile_c_uncached(name: &str, sources: &[PathBuf], link: bool) -> PathBuf {
    let lib = cdylib_dir();
    let out_dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("c");
    std::fs::create_dir_all(&out_dir).expect("create C output folder");
    let exe = out_dir.join(name);
    let compiler = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let root = repo_root();
    let output = Command::new(&compiler)
        .args([
            "-std=c11",
            "-O1",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-ffp-contract=off",
        ])
        .arg("-I")
        .arg(root.join("client-dso/include"))
        .arg("-I")
        .arg(root.join("client-dso/shadeop"))
        .args(sources)
        .args(if link {
            vec![
                "-L".to_owned(),
                lib.display().to_string(),
                // DT_RPATH, not the default DT_RUNPATH: cargo's LD_LIBRARY_PATH
                // also names target/debug, whose libvtex_client.so is only
                // refreshed by a build of the client alone and can be stale;
                // RUNPATH would let it win over the library checked above.
                "-Wl,--disable-new-dtags".to_owned(),
                format!("-Wl,-rpath,{}", lib.display()),
                "-lvtex_client".to_owned(),
            ]
        } else {
            vec!["-ldl".to_owned()]
        })
        .args(["-lm", "-lpthread", "-o"])
        .arg(&exe)
        .output()
        .unwrap_or_else(|e| panic!("cannot run the C compiler {compiler:?}: {e}"));
    assert!(
        output.status.success(),
        "compiling {name} failed:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    exe
}

/// Runs a compiled C program; returns (success, stdout, stderr).
pub fn run_c(exe: &Path, args: &[&str]) -> (bool, String, String) {
    let output = Command::new(exe)
        .args(args)
        .env_remove("VTEX_SERVER")
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", exe.display()));
    (
        output.status.success(),
        String::from_utf8_lossy(&output.stdout).into_owned(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

/// A 16 x 16 grid of micropolygons, each one texel of `level` on the world
/// map (4096 x 2048 canvas, 256-texel tiles), starting at texel `(i0, j0)`.
pub fn texel_grid(level: u32, i0: u64, j0: u64) -> Vec<vtex_client::Quad> {
    let w = (256u64 << level) as f64;
    let h = (128u64 << level) as f64;
    let mut quads = Vec::new();
    for j in 0..16 {
        for i in 0..16 {
            let (x, y) = ((i0 + i) as f64, (j0 + j) as f64);
            quads.push([
                [x / w, y / h],
                [(x + 1.0) / w, y / h],
                [(x + 1.0) / w, (y + 1.0) / h],
                [x / w, (y + 1.0) / h],
            ]);
        }
    }
    quads
}

pub fn client(endpoint: &str) -> vtex_client::Client {
    vtex_client::Client::connect(vtex_client::Options {
        endpoint: Some(endpoint.to_owned()),
        deadline: std::time::Duration::from_secs(60),
        ..vtex_client::Options::default()
    })
    .expect("connect to the test daemon")
}
