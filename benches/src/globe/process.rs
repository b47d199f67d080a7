//! The processes of the experiment: the daemon as a child (serving until its
//! stdin closes, so it never outlives the run), a daemon on a thread of this
//! process (a private cache), and peak memory read from `/proc`.

use std::io::{BufRead, Write};
use std::path::PathBuf;
use std::process::{Child, ChildStdin, Command, Stdio};

/// Serves `textures` on a loopback port chosen by the system; writes
/// `listening ADDR` on stdout, then serves until stdin reaches its end.
/// The whole job of `globe daemon`.
pub fn serve_until_stdin_closes(textures: PathBuf, prefetch_finer: bool) -> Result<(), String> {
    let runtime = tokio::runtime::Runtime::new().map_err(|e| e.to_string())?;
    runtime.block_on(async {
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
            .await
            .map_err(|e| e.to_string())?;
        let address = listener.local_addr().map_err(|e| e.to_string())?;
        println!("listening {address}");
        std::io::stdout().flush().map_err(|e| e.to_string())?;
        let stdin_closed = async {
            let _ = tokio::task::spawn_blocking(|| {
                let mut sink = String::new();
                while std::io::stdin().read_line(&mut sink).is_ok_and(|n| n > 0) {
                    sink.clear();
                }
            })
            .await;
        };
        let mut config = vtexd::Config::new(textures);
        config.prefetch_finer = prefetch_finer;
        vtexd::run(listener, config, stdin_closed)
            .await
            .map_err(|e| e.to_string())
    })
}

/// A daemon in a child process (this program's `daemon` command).
#[derive(Debug)]
pub struct DaemonProcess {
    child: Child,
    stdin: Option<ChildStdin>,
    pub endpoint: String,
}

impl DaemonProcess {
    pub fn start(
        textures: &std::path::Path,
        prefetch_finer: bool,
    ) -> Result<DaemonProcess, String> {
        let exe = std::env::current_exe().map_err(|e| e.to_string())?;
        let mut child = Command::new(exe);
        child.arg("daemon").arg("--textures").arg(textures);
        if prefetch_finer {
            child.arg("--prefetch-finer");
        }
        let mut child = child
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .env("RUST_LOG", "warn")
            .spawn()
            .map_err(|e| format!("starting the daemon: {e}"))?;
        let stdin = child.stdin.take();
        let stdout = child.stdout.take().ok_or("the daemon's stdout")?;
        let mut line = String::new();
        std::io::BufReader::new(stdout)
            .read_line(&mut line)
            .map_err(|e| e.to_string())?;
        let address = line
            .trim()
            .strip_prefix("listening ")
            .ok_or_else(|| format!("the daemon said {line:?}"))?;
        Ok(DaemonProcess {
            endpoint: format!("http://{address}"),
            child,
            stdin,
        })
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Peak resident memory so far.
    pub fn peak_rss_bytes(&self) -> u64 {
        peak_rss_bytes(Some(self.child.id()))
    }

    /// Closes its stdin and waits for it to finish.
    pub fn stop(mut self) -> Result<(), String> {
        self.stdin.take();
        let status = self.child.wait().map_err(|e| e.to_string())?;
        if status.success() {
            Ok(())
        } else {
            Err(format!("the daemon exited with {status}"))
        }
    }
}

impl Drop for DaemonProcess {
    fn drop(&mut self) {
        self.stdin.take();
        let _ = self.child.wait();
    }
}

/// A daemon on a thread of this process: a cache private to it.
#[derive(Debug)]
pub struct InProcessDaemon {
    pub endpoint: String,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl InProcessDaemon {
    pub fn start(textures: PathBuf) -> Result<InProcessDaemon, String> {
        let runtime = tokio::runtime::Runtime::new().map_err(|e| e.to_string())?;
        let listener = runtime
            .block_on(tokio::net::TcpListener::bind("127.0.0.1:0"))
            .map_err(|e| e.to_string())?;
        let address = listener.local_addr().map_err(|e| e.to_string())?;
        let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
        let thread = std::thread::spawn(move || {
            let served =
                runtime.block_on(vtexd::run(listener, vtexd::Config::new(textures), async {
                    let _ = stopped.await;
                }));
            if let Err(e) = served {
                eprintln!("in-process daemon: {e}");
            }
        });
        Ok(InProcessDaemon {
            endpoint: format!("http://{address}"),
            stop: Some(stop),
            thread: Some(thread),
        })
    }
}

impl Drop for InProcessDaemon {
    fn drop(&mut self) {
        if let Some(stop) = self.stop.take() {
            let _ = stop.send(());
        }
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// Peak resident memory (`VmHWM`) of a process (`None`: this one); 0 where
/// `/proc` does not say.
pub fn peak_rss_bytes(pid: Option<u32>) -> u64 {
    let path = match pid {
        Some(pid) => format!("/proc/{pid}/status"),
        None => "/proc/self/status".to_owned(),
    };
    std::fs::read_to_string(path)
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("VmHWM:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
        })
        .map_or(0, |kb| kb * 1024)
}

#[cfg(test)]
mod tests {
    #[test]
    fn this_process_has_a_peak() {
        let peak = super::peak_rss_bytes(None);
        assert!(peak > 1 << 20, "{peak}");
        assert!(peak < 1 << 40);
    }
}
