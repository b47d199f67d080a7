//! The experiment's report: markdown tables of what each replay measured,
//! the targets against the measured ratios, bytes on disk, the effective
//! resolution of the last frame, and the sharing run; and its pictures.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Duration;

use tiny_skia::Pixmap;

use super::RunResult;
use super::camera::{EARTH_RADIUS_KM, camera};
use super::picture;
use super::stream::{self, Stream};

/// Texture-time targets against the bitmap: Reyes, ray-traced.
pub const REYES_TARGET: f64 = 1.2;
pub const RAY_TARGET: f64 = 1.5;

/// Altitude at which the whole Isle of Wight fills the view.
const ISLAND_VIEW_KM: f64 = 40.0;

/// The sharing run: the same Reyes track by several processes at once.
#[derive(Debug, Default)]
pub struct Sharing {
    pub processes: usize,
    pub shared: Vec<RunResult>,
    pub shared_wall: Duration,
    /// The shared daemon's own count at the end.
    pub shared_rasterised: u64,
    pub shared_daemon_peak: u64,
    pub private: Vec<RunResult>,
    pub private_wall: Duration,
}

/// The pictures written for the report.
#[derive(Debug, Default)]
pub struct Pictures {
    pub figure1: Option<PathBuf>,
    /// The frames figure 1 shows: the whole island, and the last.
    pub figure1_frames: (usize, usize),
    pub contact: Option<PathBuf>,
}

/// Everything the report says.
#[derive(Debug)]
pub struct Experiment {
    pub frames: usize,
    pub size: (u32, u32),
    pub filter: String,
    pub texture: String,
    pub texture_path: PathBuf,
    pub runs: Vec<RunResult>,
    /// Peak resident memory of each stream's daemon.
    pub daemon_peaks: Vec<(String, u64)>,
    pub sharing: Option<Sharing>,
    pub pictures: Pictures,
    pub wall: Duration,
    pub machine: String,
}

fn load(path: &Path) -> Option<Pixmap> {
    Pixmap::load_png(path).ok()
}

/// Figure 1 (the last frame, vector beside the largest bitmap) and the
/// contact sheet (six frames of the track, a row per method).
pub fn pictures(
    frames_dir: &Path,
    out: &Path,
    frames: usize,
    bitmaps: &[String],
) -> Result<Pictures, String> {
    let last = frames.saturating_sub(1);
    let frame = |method: &str, f: usize| {
        frames_dir
            .join(method)
            .join("reyes")
            .join(format!("{f:03}.png"))
    };
    let vector = "vtex-cold-daemon".to_owned();
    let methods: Vec<String> = std::iter::once(vector.clone())
        .chain(bitmaps.iter().map(|b| format!("bitmap-{b}")))
        .collect();
    let mut done = Pictures::default();
    let largest = methods.last().cloned().unwrap_or_default();
    // The last frame, and above it the frame where the whole island is in
    // view (the camera nearest 40 km up).
    let island = (0..frames)
        .min_by(|&a, &b| {
            let off = |f: usize| {
                (camera(f, frames, 1, 1).altitude_km / ISLAND_VIEW_KM)
                    .ln()
                    .abs()
            };
            off(a).total_cmp(&off(b))
        })
        .unwrap_or(last);
    let rows: Vec<Vec<Pixmap>> = [island, last]
        .iter()
        .filter_map(|&f| Some(vec![load(&frame(&vector, f))?, load(&frame(&largest, f))?]))
        .collect();
    if rows.len() == 2 {
        let path = out.join("figure1.png");
        picture::sheet(&rows, 8)
            .ok_or("figure 1 is empty")?
            .save_png(&path)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        done.figure1 = Some(path);
        done.figure1_frames = (island, last);
    }
    let picks: Vec<usize> = (0..6).map(|k| k * last / 5).collect();
    let rows: Vec<Vec<Pixmap>> = methods
        .iter()
        .map(|m| {
            picks
                .iter()
                .filter_map(|&f| load(&frame(m, f)))
                .filter_map(|p| picture::thumbnail(&p, 2))
                .collect::<Vec<_>>()
        })
        .filter(|r| !r.is_empty())
        .collect();
    if let Some(sheet) = picture::sheet(&rows, 4) {
        let path = out.join("contact.png");
        sheet
            .save_png(&path)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        done.contact = Some(path);
    }
    Ok(done)
}

/// The CPU model and core count, for the report's header.
pub fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("model name"))
                .map(|m| m.trim_start_matches([' ', '\t', ':']).to_owned())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    format!("{cpu}, {cores} cores")
}

fn mb(bytes: u64) -> String {
    format!("{:.1}", bytes as f64 / 1e6)
}

fn find<'a>(
    runs: &'a [RunResult],
    method: &str,
    condition: &str,
    stream: &str,
) -> Option<&'a RunResult> {
    runs.iter()
        .find(|r| r.method == method && r.condition == condition && r.stream == stream)
}

/// The markdown report.
pub fn markdown(e: &Experiment) -> String {
    let mut s = String::new();
    let bitmaps: Vec<&RunResult> = e
        .runs
        .iter()
        .filter(|r| r.method.starts_with("bitmap"))
        .collect();
    let _ = writeln!(
        s,
        "# The globe experiment\n\n{} frames of {}×{}, from {:.0} km over the earth to {:.0} km over the \
         Isle of Wight (lon −1.3, lat 50.67), texture `{}`, filter `{}`. Machine: {}. The whole run took {:.0} s.\n",
        e.frames,
        e.size.0,
        e.size.1,
        camera(0, e.frames, e.size.0, e.size.1).altitude_km,
        camera(e.frames.saturating_sub(1), e.frames, e.size.0, e.size.1).altitude_km,
        e.texture,
        e.filter,
        e.machine,
        e.wall.as_secs_f64()
    );
    let _ = writeln!(
        s,
        "Texture time is the time inside the texture calls (one per Reyes grid of {g}×{g} \
         micropolygons, one per bundle of {b} rays), summed over the track, one thread. vtex: the \
         daemon in its own process, the client library in the replaying process, each replay a new \
         process with an empty in-process cache; *cold* is a fresh daemon (every tile rasterised \
         during the replay), *warm* the same daemon replayed again by a new process, *prefetch* a \
         fresh daemon that rasterises the finer tiles under requested ones while a rasteriser \
         thread is idle (`vtexd --prefetch-finer`). Bitmaps: the \
         map rasterised once, mip-mapped in linear light, every tile resident in the replaying \
         process before the clock starts, read by the same batch and filter code.\n",
        g = stream::GRID,
        b = stream::BUNDLE
    );
    s.push_str(&summary(e));
    for which in Stream::ALL {
        let name = which.name();
        let title = match which {
            Stream::Reyes => "Reyes stream (grids in screen order)",
            Stream::Ray => "Ray-traced stream (one ray per pixel, shuffled, ray differentials)",
        };
        let _ = writeln!(s, "## {title}\n");
        let mut header = "| method | texture time (s) |".to_owned();
        let mut rule = "|---|---:|".to_owned();
        for b in bitmaps.iter().filter(|b| b.stream == name) {
            let _ = write!(header, " ÷ {} |", b.method);
            rule.push_str("---:|");
        }
        header.push_str(" ns/lookup | lookups | batches | tiles rasterised | L1 hit rate | daemon hit rate | tile bytes received (MB) | peak RSS (MB) |");
        rule.push_str("---:|---:|---:|---:|---:|---:|---:|---:|");
        let _ = writeln!(s, "{header}\n{rule}");
        for r in e.runs.iter().filter(|r| r.stream == name) {
            let label = r.label();
            let _ = write!(s, "| {label} | {:.3} |", r.texture_seconds);
            for b in bitmaps.iter().filter(|b| b.stream == name) {
                let _ = write!(
                    s,
                    " {:.2}× |",
                    r.texture_seconds / b.texture_seconds.max(1e-12)
                );
            }
            let vector = r.method == "vtex";
            let dash = |v: String| if vector { v } else { "—".to_owned() };
            let _ = writeln!(
                s,
                " {:.0} | {} | {} | {} | {:.4} | {} | {} | {} |",
                r.ns_per_lookup(),
                r.lookups,
                r.batches,
                dash(r.counters.tiles_rasterised.to_string()),
                r.l1_hit_rate(),
                dash(format!("{:.3}", r.daemon_hit_rate())),
                dash(mb(r.counters.wire_bytes)),
                mb(r.peak_rss_bytes),
            );
        }
        if let Some((_, peak)) = e.daemon_peaks.iter().find(|(n, _)| n == name) {
            let _ = writeln!(
                s,
                "\nThe daemon's peak RSS over the cold and the warm replay: {} MB.",
                mb(*peak)
            );
        }
        if let Some(cold) = find(&e.runs, "vtex", "cold daemon", name) {
            let _ = writeln!(
                s,
                "\nOf the cold replay's {:.3} s, the daemon spent {:.3} s rasterising {} tiles \
                 (on its own threads; the client waits for the ones a batch lacks).",
                cold.texture_seconds,
                cold.counters.daemon_raster_seconds(),
                cold.counters.tiles_rasterised
            );
            if let Some(p) = find(&e.runs, "vtex", "cold daemon, prefetch", name) {
                let _ = writeln!(
                    s,
                    "\nThe prefetching daemon rasterised {} tiles, {} of them before any request \
                     ({:+.0}% raster work), and the replay took {:.3} s.",
                    p.counters.tiles_rasterised,
                    p.counters.tiles_prefetched,
                    100.0
                        * (p.counters.tiles_rasterised as f64
                            / cold.counters.tiles_rasterised.max(1) as f64
                            - 1.0),
                    p.texture_seconds
                );
            }
        }
        s.push('\n');
    }

    // Targets.
    let _ = writeln!(s, "## Targets\n");
    let _ = writeln!(
        s,
        "| stream | target | against | vtex cold | vtex cold, prefetch | vtex warm | verdict |\n\
         |---|---:|---|---:|---:|---:|---|"
    );
    for (which, target) in [(Stream::Reyes, REYES_TARGET), (Stream::Ray, RAY_TARGET)] {
        let name = which.name();
        for b in bitmaps.iter().filter(|b| b.stream == name) {
            let ratio = |c: &str| {
                find(&e.runs, "vtex", c, name)
                    .map(|r| r.texture_seconds / b.texture_seconds.max(1e-12))
            };
            let ratios = [
                ("cold", ratio("cold daemon")),
                ("prefetch", ratio("cold daemon, prefetch")),
                ("warm", ratio("warm daemon")),
            ];
            let verdict = ratios
                .iter()
                .filter_map(|(what, r)| {
                    r.map(|r| {
                        if r <= target {
                            format!("{what} met")
                        } else {
                            format!("{what} missed by {:.2}×", r / target)
                        }
                    })
                })
                .collect::<Vec<_>>()
                .join("; ");
            let show = |r: Option<f64>| r.map_or("—".into(), |r| format!("{r:.2}×"));
            let _ = writeln!(
                s,
                "| {name} | ≤ {target}× | {} | {} | {} | {} | {verdict} |",
                b.method,
                show(ratios[0].1),
                show(ratios[1].1),
                show(ratios[2].1)
            );
        }
    }
    s.push('\n');

    // Bytes on disk.
    let _ = writeln!(s, "## Bytes on disk\n\n| what | bytes (MB) |\n|---|---:|");
    if let Ok(meta) = std::fs::metadata(&e.texture_path) {
        let _ = writeln!(
            s,
            "| `{}` (the vector texture, as served) | {} |",
            e.texture,
            mb(meta.len())
        );
    }
    if let Some(plain) = uncompressed_size(&e.texture_path) {
        let _ = writeln!(s, "| the same SVG uncompressed | {} |", mb(plain));
    }
    for b in bitmaps.iter().filter(|b| b.stream == "reyes") {
        let _ = writeln!(
            s,
            "| {} pyramid, RGBA8 tiles with gutters, uncompressed (built in {:.1} s) | {} |",
            b.method,
            b.counters.build_seconds,
            mb(b.counters.pyramid_bytes)
        );
    }
    let _ = writeln!(
        s,
        "| OpenImageIO `.tx` | not measured: OpenImageIO is not installed here |\n"
    );

    // Effective resolution at the last frame.
    let _ = writeln!(s, "## Effective resolution at the last frame\n");
    let _ = writeln!(s, "{}", effective_resolution(e));

    if let Some(sh) = &e.sharing {
        let _ = writeln!(s, "## Sharing: {} render processes at once\n", sh.processes);
        let sum = |rs: &[RunResult], f: fn(&RunResult) -> u64| rs.iter().map(f).sum::<u64>();
        let single =
            find(&e.runs, "vtex", "cold daemon", "reyes").map(|r| r.counters.tiles_rasterised);
        let _ = writeln!(
            s,
            "The Reyes track replayed by {n} processes started together.\n\n\
             | setup | wall time (s) | tiles rasterised | texture time per process (s, mean) | peak RSS per process (MB, max) |\n|---|---:|---:|---:|---:|\n\
             | one shared daemon (its peak RSS {dpeak} MB) | {:.2} | {} | {:.3} | {} |\n\
             | a private daemon in each process | {:.2} | {} | {:.3} | {} |\n",
            sh.shared_wall.as_secs_f64(),
            sh.shared_rasterised,
            mean(&sh.shared),
            mb(sh
                .shared
                .iter()
                .map(|r| r.peak_rss_bytes)
                .max()
                .unwrap_or(0)),
            sh.private_wall.as_secs_f64(),
            sum(&sh.private, |r| r.counters.tiles_rasterised),
            mean(&sh.private),
            mb(sh
                .private
                .iter()
                .map(|r| r.peak_rss_bytes)
                .max()
                .unwrap_or(0)),
            n = sh.processes,
            dpeak = mb(sh.shared_daemon_peak),
        );
        if let Some(single) = single {
            let verdict = if sh.shared_rasterised == single {
                "each tile was rasterised once"
            } else {
                "NOT each tile once"
            };
            let _ = writeln!(
                s,
                "One process alone made the daemon rasterise {single} tiles; {n} together made it \
                 rasterise {}: {verdict}. Shared ÷ private wall time: {:.2}.\n",
                sh.shared_rasterised,
                sh.shared_wall.as_secs_f64() / sh.private_wall.as_secs_f64().max(1e-12),
                n = sh.processes
            );
        }
    }

    // Per-frame texture time.
    let _ = writeln!(s, "## Texture time along the track (Reyes, ms per frame)\n");
    let reyes: Vec<&RunResult> = e.runs.iter().filter(|r| r.stream == "reyes").collect();
    let mut header = "| frame | altitude (km) |".to_owned();
    let mut rule = "|---:|---:|".to_owned();
    for r in &reyes {
        let _ = write!(
            header,
            " {}{} |",
            r.method,
            if r.condition.is_empty() {
                String::new()
            } else {
                format!(" ({})", r.condition)
            }
        );
        rule.push_str("---:|");
    }
    let _ = writeln!(s, "{header}\n{rule}");
    let step = (e.frames / 12).max(1);
    for f in (0..e.frames).step_by(step) {
        let _ = write!(
            s,
            "| {f} | {:.1} |",
            camera(f, e.frames, e.size.0, e.size.1).altitude_km
        );
        for r in &reyes {
            let _ = write!(
                s,
                " {:.1} |",
                r.per_frame_seconds.get(f).copied().unwrap_or(0.0) * 1e3
            );
        }
        s.push('\n');
    }
    s
}

/// The short table: texture time of each method on each stream, against
/// the largest bitmap.
fn summary(e: &Experiment) -> String {
    let mut s = String::new();
    let largest = e
        .runs
        .iter()
        .filter(|r| r.method.starts_with("bitmap"))
        .map(|r| r.method.clone())
        .next_back();
    let against = largest.clone().unwrap_or_default();
    let _ = writeln!(
        s,
        "## Summary\n\n| stream | method | texture time (s) | ÷ {against} | ns/lookup | tiles rasterised |\n\
         |---|---|---:|---:|---:|---:|"
    );
    for which in Stream::ALL {
        let name = which.name();
        let base = largest
            .as_deref()
            .and_then(|m| find(&e.runs, m, "", name))
            .map(|r| r.texture_seconds);
        for r in e.runs.iter().filter(|r| r.stream == name) {
            let label = r.label();
            let ratio = base.map_or("—".into(), |b| {
                format!("{:.2}×", r.texture_seconds / b.max(1e-12))
            });
            let tiles = if r.method == "vtex" {
                r.counters.tiles_rasterised.to_string()
            } else {
                "—".into()
            };
            let _ = writeln!(
                s,
                "| {name} | {label} | {:.3} | {ratio} | {:.0} | {tiles} |",
                r.texture_seconds,
                r.ns_per_lookup()
            );
        }
    }
    s.push('\n');
    s
}

fn mean(rs: &[RunResult]) -> f64 {
    rs.iter().map(|r| r.texture_seconds).sum::<f64>() / rs.len().max(1) as f64
}

/// The size of a `.svgz` once decompressed (`None` for a plain file).
fn uncompressed_size(path: &Path) -> Option<u64> {
    if path.extension().and_then(|x| x.to_str()) != Some("svgz") {
        return None;
    }
    let file = std::fs::File::open(path).ok()?;
    let mut decoder = flate2::read::GzDecoder::new(file);
    std::io::copy(&mut decoder, &mut std::io::sink()).ok()
}

/// The pixel at the centre of the last frame: how much ground it covers, and
/// how many texels of each method's finest level it spans.
fn effective_resolution(e: &Experiment) -> String {
    let last = e.frames.saturating_sub(1);
    let c = camera(last, e.frames, e.size.0, e.size.1);
    let (x, y) = (e.size.0 as f64 / 2.0, e.size.1 as f64 / 2.0);
    let p = c.hit(c.ray(x, y)).point();
    let q = c.on_tangent_plane(p, x + 1.0, y);
    let d = super::camera::sub(q, p);
    let metres = super::camera::dot(d, d).sqrt() * EARTH_RADIUS_KM * 1000.0;
    // Texels across a pixel for a level `texels` wide around the equator (at
    // the island's latitude the map's texels are narrower on the ground).
    let circumference_m = std::f64::consts::TAU * EARTH_RADIUS_KM * 1000.0;
    let lat = 50.67f64.to_radians();
    let across = |texels_around: f64| metres / (circumference_m * lat.cos() / texels_around);
    let mut s = format!(
        "The centre pixel of the last frame covers {metres:.1} m of ground.\n\n| method | finest level (texels around the equator) | texels across the pixel |\n|---|---:|---:|\n"
    );
    // vtex: deepest level 24 at tile size 256.
    let deepest = 256.0 * 2f64.powi(24);
    let needed = (circumference_m * lat.cos() / metres).log2();
    let _ = writeln!(
        s,
        "| vtex | {deepest:.3e} (level 24) | {:.0} (its filter reads level {:.1}, about 1 texel per pixel) |",
        across(deepest),
        (needed - 8.0).max(0.0)
    );
    for b in e
        .runs
        .iter()
        .filter(|r| r.method.starts_with("bitmap") && r.stream == "reyes")
    {
        let width: f64 = b
            .method
            .trim_start_matches("bitmap ")
            .split('x')
            .next()
            .and_then(|w| w.parse().ok())
            .unwrap_or(0.0);
        let _ = writeln!(s, "| {} | {width:.0} | {:.5} |", b.method, across(width));
    }
    s.push_str(
        "\nBelow 1 texel per pixel a bitmap is magnified (its texels are blurred over many pixels); vtex \
         rasterises the level the footprint needs, up to 2^32 texels across.\n",
    );
    s
}
