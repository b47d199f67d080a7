//! The globe experiment (see `vtex_benches::globe`): replays a camera track
//! from the whole earth to the Isle of Wight through vtex (a daemon in a child
//! process, the client library here) and through in-process bitmaps of the
//! same map, writes frames, the side-by-side of the last frame, a contact
//! sheet and a markdown report.
//!
//! `globe` runs the experiment; `globe daemon` and `globe replay` are the
//! processes it starts.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::io::Write as _;
use std::path::PathBuf;
use std::process::{Command, ExitCode, Stdio};
use std::time::{Duration, Instant};

use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use vtex_benches::bitmap::bitmap;
use vtex_benches::globe::RunResult;
use vtex_benches::globe::picture::Frame;
use vtex_benches::globe::process::{self, DaemonProcess, InProcessDaemon};
use vtex_benches::globe::replay::{self, InProcessBitmap, Lookups, Vector};
use vtex_benches::globe::report::{self, Experiment, Sharing};
use vtex_benches::globe::stream::Stream;
use vtex_client::{Filter, Settings};

#[derive(Parser, Debug)]
#[command(
    about = "The globe experiment: vector vs bitmap on a zoom from the whole earth to the Isle of Wight"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Sub>,
    #[command(flatten)]
    track: Track,
    /// Bitmap baselines, as WIDTHxHEIGHT (width = 256 × 2^k).
    #[arg(long, value_delimiter = ',', default_value = "8192x4096,8192x8192")]
    bitmaps: Vec<String>,
    /// Render processes sharing one daemon in the sharing run (0: skip it).
    #[arg(long, default_value_t = 4)]
    processes: usize,
    /// Where the report and the pictures go.
    #[arg(long, default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/globe"))]
    out: PathBuf,
    /// Where every frame goes.
    #[arg(long, default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/../target/globe"))]
    work: PathBuf,
}

/// What every process replays: the same track, the same lookups.
#[derive(Args, Debug, Clone)]
struct Track {
    /// Frames of the track.
    #[arg(long, default_value_t = 60, global = true)]
    frames: usize,
    /// Screen size, WIDTHxHEIGHT.
    #[arg(long, default_value = "640x360", global = true)]
    size: String,
    /// The filter (RenderMan's default: gaussian).
    #[arg(long, default_value = "gaussian", global = true)]
    filter: String,
    /// The texture, inside the texture root.
    #[arg(long, default_value = "world-10m.svgz", global = true)]
    texture: String,
    /// The texture root.
    #[arg(long, default_value = vtexd::config::BUNDLED_TEXTURES, global = true)]
    textures: PathBuf,
}

#[derive(Subcommand, Debug)]
enum Sub {
    /// Serve the textures until stdin closes (the experiment's daemon).
    Daemon {
        /// Rasterise the finer tiles under requested ones while idle.
        #[arg(long)]
        prefetch_finer: bool,
    },
    /// Replay streams through one texture system; prints a JSON line per stream.
    Replay(ReplayArgs),
}

#[derive(Args, Debug)]
struct ReplayArgs {
    /// `vtex` (the daemon at --endpoint), `private` (a daemon on a thread of
    /// this process) or `bitmap`.
    #[arg(long)]
    method: String,
    #[arg(long)]
    endpoint: Option<String>,
    /// For `bitmap`: WIDTHxHEIGHT.
    #[arg(long)]
    bitmap: Option<String>,
    #[arg(long, value_delimiter = ',', default_value = "reyes,ray")]
    streams: Vec<String>,
    #[arg(long, default_value = "")]
    condition: String,
    /// Write each frame here (`<dir>/<stream>/NNN.png`).
    #[arg(long)]
    frames_dir: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let outcome = match &cli.command {
        Some(Sub::Daemon { prefetch_finer }) => {
            process::serve_until_stdin_closes(cli.track.textures.clone(), *prefetch_finer)
        }
        Some(Sub::Replay(args)) => replay_command(&cli.track, args),
        None => experiment(&cli),
    };
    match outcome {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("globe: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Largest screen or bitmap side accepted.
const MAX_SIDE: u64 = 1 << 15;

fn parse_size(s: &str) -> Result<(u64, u64), String> {
    let (w, h) = s
        .split_once('x')
        .ok_or_else(|| format!("{s:?} is not WIDTHxHEIGHT"))?;
    let parse = |v: &str| v.trim().parse::<u64>().map_err(|e| format!("{s:?}: {e}"));
    let (w, h) = (parse(w)?, parse(h)?);
    if w == 0 || h == 0 || w > MAX_SIDE || h > MAX_SIDE {
        return Err(format!("{s:?}: sides are 1 to {MAX_SIDE}"));
    }
    Ok((w, h))
}

fn settings(track: &Track) -> Result<Settings, String> {
    Ok(Settings::new(
        Filter::parse(&track.filter).map_err(|e| e.to_string())?,
    ))
}

/// One replay process: builds its texture system, replays each stream,
/// prints `RESULT {json}` per stream.
fn replay_command(track: &Track, args: &ReplayArgs) -> Result<(), String> {
    let (w, h) = parse_size(&track.size)?;
    let size = (w as u32, h as u32);
    let settings = settings(track)?;
    let streams = args
        .streams
        .iter()
        .map(|s| Stream::parse(s).ok_or_else(|| format!("unknown stream {s:?}")))
        .collect::<Result<Vec<_>, _>>()?;
    let mut private = None;
    let mut built = None;
    let endpoint = match args.method.as_str() {
        "vtex" => args.endpoint.clone().ok_or("vtex needs --endpoint")?,
        "private" => {
            let daemon = InProcessDaemon::start(track.textures.clone())?;
            let endpoint = daemon.endpoint.clone();
            private = Some(daemon);
            endpoint
        }
        "bitmap" => {
            let (bw, bh) = parse_size(args.bitmap.as_deref().ok_or("bitmap needs --bitmap")?)?;
            let svg = vtex_benches::open_texture_in(&track.textures, &track.texture);
            built = Some(bitmap(&svg, svg.id ^ 0xB17A_B17A, bw, bh)?);
            String::new()
        }
        other => return Err(format!("unknown method {other:?}")),
    };
    let mut system: Box<dyn Lookups> = match built {
        Some(b) => Box::new(InProcessBitmap {
            bitmap: b,
            settings,
        }),
        None => Box::new(Vector::connect(&endpoint, &track.texture, settings)?),
    };
    let method = match args.method.as_str() {
        "bitmap" => format!("bitmap {}", args.bitmap.as_deref().unwrap_or("")),
        m => m.to_owned(),
    };
    for which in streams {
        let before = system.counters();
        let bar = if args.quiet {
            ProgressBar::hidden()
        } else {
            ProgressBar::new(track.frames as u64).with_style(
                ProgressStyle::with_template(
                    "  {prefix:<34} {bar:30} {pos}/{len} frames {elapsed}",
                )
                .expect("template"),
            )
        };
        bar.set_prefix(format!("{method} {} {}", which.name(), args.condition));
        let dir = args.frames_dir.as_ref().map(|d| d.join(which.name()));
        if let Some(d) = &dir {
            std::fs::create_dir_all(d).map_err(|e| format!("{}: {e}", d.display()))?;
        }
        let mut saved = Ok(());
        let done = replay::replay(
            system.as_mut(),
            which,
            track.frames,
            size,
            |f, frame: &Frame| {
                if let Some(d) = &dir
                    && saved.is_ok()
                {
                    saved = frame.save(&d.join(format!("{f:03}.png")));
                }
                bar.inc(1);
            },
        )?;
        saved?;
        bar.finish_and_clear();
        let after = system.counters();
        let result = RunResult {
            method: method.clone(),
            condition: args.condition.clone(),
            stream: which.name().to_owned(),
            frames: track.frames,
            lookups: done.lookups,
            batches: done.batches,
            texture_seconds: done.texture_time.as_secs_f64(),
            per_frame_seconds: done.per_frame.iter().map(Duration::as_secs_f64).collect(),
            stream_seconds: done.stream_time.as_secs_f64(),
            peak_rss_bytes: process::peak_rss_bytes(None),
            counters: after.since(&before),
        };
        println!(
            "RESULT {}",
            serde_json::to_string(&result).map_err(|e| e.to_string())?
        );
        std::io::stdout().flush().map_err(|e| e.to_string())?;
    }
    drop(system);
    drop(private);
    Ok(())
}

/// A replay child's command line.
fn replay_child(cli: &Cli, method: &str, extra: &[&str]) -> Command {
    let mut c = Command::new(std::env::current_exe().expect("this program"));
    c.arg("replay")
        .arg("--method")
        .arg(method)
        .args(extra)
        .arg("--frames")
        .arg(cli.track.frames.to_string())
        .arg("--size")
        .arg(&cli.track.size)
        .arg("--filter")
        .arg(&cli.track.filter)
        .arg("--texture")
        .arg(&cli.track.texture)
        .arg("--textures")
        .arg(&cli.track.textures)
        .stdout(Stdio::piped());
    c
}

/// Runs a child to its end; its results.
fn collect(mut command: Command) -> Result<Vec<RunResult>, String> {
    let out = command
        .output()
        .map_err(|e| format!("starting a replay: {e}"))?;
    if !out.status.success() {
        return Err(format!("a replay exited with {}", out.status));
    }
    parse_results(&out.stdout)
}

fn parse_results(stdout: &[u8]) -> Result<Vec<RunResult>, String> {
    String::from_utf8_lossy(stdout)
        .lines()
        .filter_map(|l| l.strip_prefix("RESULT "))
        .map(|j| serde_json::from_str(j).map_err(|e| e.to_string()))
        .collect()
}

fn step(text: &str) {
    eprintln!("globe: {text}");
}

/// The whole experiment.
fn experiment(cli: &Cli) -> Result<(), String> {
    let started = Instant::now();
    if cli.track.frames == 0 {
        return Err("the track needs at least one frame".into());
    }
    parse_size(&cli.track.size)?;
    settings(&cli.track)?;
    for size in &cli.bitmaps {
        let (w, _) = parse_size(size)?;
        if w < 256 || !w.is_multiple_of(256) || !(w / 256).is_power_of_two() {
            return Err(format!("bitmap {size}: the width is 256 × 2^k texels"));
        }
    }
    let frames_dir = cli.work.join("frames");
    std::fs::create_dir_all(&frames_dir).map_err(|e| e.to_string())?;
    std::fs::create_dir_all(&cli.out).map_err(|e| e.to_string())?;
    let mut runs = Vec::new();
    let mut daemon_peaks = Vec::new();

    // vtex: per stream a fresh daemon, replayed cold, then by a new
    // process against the warm daemon (the render farm's second frame
    // range); then a fresh daemon that prefetches finer tiles, cold.
    for which in Stream::ALL {
        let daemon = DaemonProcess::start(&cli.track.textures, false)?;
        let prefetching = DaemonProcess::start(&cli.track.textures, true)?;
        for (condition, daemon) in [
            ("cold daemon", &daemon),
            ("warm daemon", &daemon),
            ("cold daemon, prefetch", &prefetching),
        ] {
            step(&format!("vtex, {} stream, {condition}", which.name()));
            let dir = frames_dir.join(format!("vtex-{}", condition.replace([' ', ','], "-")));
            let mut child = replay_child(cli, "vtex", &["--endpoint", &daemon.endpoint]);
            child
                .arg("--streams")
                .arg(which.name())
                .arg("--condition")
                .arg(condition)
                .arg("--frames-dir")
                .arg(&dir);
            runs.extend(collect(child)?);
        }
        daemon_peaks.push((which.name().to_owned(), daemon.peak_rss_bytes()));
        daemon.stop()?;
        prefetching.stop()?;
    }

    // The bitmaps, both streams in one process each (the pyramid is built once).
    for size in &cli.bitmaps {
        step(&format!("bitmap {size}: rasterising, then both streams"));
        let mut child = replay_child(cli, "bitmap", &["--bitmap", size]);
        child
            .arg("--frames-dir")
            .arg(frames_dir.join(format!("bitmap-{size}")));
        runs.extend(collect(child)?);
    }

    let sharing = if cli.processes > 0 {
        Some(sharing(cli)?)
    } else {
        None
    };

    step("pictures and report");
    let pictures = report::pictures(&frames_dir, &cli.out, cli.track.frames, &cli.bitmaps)?;
    let (w, h) = parse_size(&cli.track.size)?;
    let experiment = Experiment {
        frames: cli.track.frames,
        size: (w as u32, h as u32),
        filter: cli.track.filter.clone(),
        texture: cli.track.texture.clone(),
        texture_path: cli.track.textures.join(&cli.track.texture),
        runs,
        daemon_peaks,
        sharing,
        pictures,
        wall: started.elapsed(),
        machine: report::machine(),
    };
    let text = report::markdown(&experiment);
    let path = cli.out.join("report.md");
    std::fs::write(&path, &text).map_err(|e| format!("{}: {e}", path.display()))?;
    println!("{text}");
    step(&format!(
        "wrote {} (and the pictures beside it) in {:.0} s",
        path.display(),
        started.elapsed().as_secs_f64()
    ));
    Ok(())
}

/// The same Reyes track replayed by `processes` processes at once, against
/// one daemon, then each with a private daemon.
fn sharing(cli: &Cli) -> Result<Sharing, String> {
    let n = cli.processes;
    let bar = ProgressBar::new(2 * n as u64).with_style(
        ProgressStyle::with_template("  {prefix:<34} {bar:30} {pos}/{len} processes {elapsed}")
            .expect("template"),
    );
    step(&format!(
        "sharing: {n} processes on one daemon, then {n} with private caches"
    ));
    let daemon = DaemonProcess::start(&cli.track.textures, false)?;
    bar.set_prefix("one shared daemon");
    let shared_start = Instant::now();
    let shared = run_all(
        (0..n)
            .map(|_| {
                replay_child(
                    cli,
                    "vtex",
                    &[
                        "--endpoint",
                        &daemon.endpoint,
                        "--streams",
                        "reyes",
                        "--quiet",
                        "--condition",
                        "shared daemon",
                    ],
                )
            })
            .collect(),
        &bar,
    )?;
    let shared_wall = shared_start.elapsed();
    let shared_daemon_peak = daemon.peak_rss_bytes();
    let shared_rasterised = vtex_client::Client::connect(vtex_client::Options {
        endpoint: Some(daemon.endpoint.clone()),
        ..vtex_client::Options::default()
    })
    .and_then(|c| c.daemon_stats())
    .map_err(|e| e.to_string())?
    .tiles_rasterised;
    daemon.stop()?;
    bar.set_prefix("private caches");
    let private_start = Instant::now();
    let private = run_all(
        (0..n)
            .map(|_| {
                replay_child(
                    cli,
                    "private",
                    &[
                        "--streams",
                        "reyes",
                        "--quiet",
                        "--condition",
                        "private cache",
                    ],
                )
            })
            .collect(),
        &bar,
    )?;
    let private_wall = private_start.elapsed();
    bar.finish_and_clear();
    Ok(Sharing {
        processes: n,
        shared,
        shared_wall,
        shared_rasterised,
        shared_daemon_peak,
        private,
        private_wall,
    })
}

/// Starts every command, then waits for all; their results.
fn run_all(commands: Vec<Command>, bar: &ProgressBar) -> Result<Vec<RunResult>, String> {
    let children = commands
        .into_iter()
        .map(|mut c| c.spawn().map_err(|e| e.to_string()))
        .collect::<Result<Vec<_>, _>>()?;
    let mut results = Vec::new();
    for child in children {
        let out = child.wait_with_output().map_err(|e| e.to_string())?;
        if !out.status.success() {
            return Err(format!("a replay exited with {}", out.status));
        }
        results.extend(parse_results(&out.stdout)?);
        bar.inc(1);
    }
    Ok(results)
}
