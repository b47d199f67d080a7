//! What accuracy costs in time: every filter on several scenes, through the
//! batch path a renderer calls, on the vector texture (tiles rasterised by
//! the daemon's rasteriser) and on a bitmap baseline (an 8192 × 4096
//! rasterisation of the same SVG, mip-mapped, cut into the same tiles, read by
//! the same code). Errors are against `reference` on the vector texture.
//!
//! `cargo bench -p vtex-benches --bench filters` writes
//! `docs/filter-study/{study.md, vector.svg, vector.png, bitmap.svg, bitmap.png}`
//! (and `oiio.svg`, `oiio.png` where OpenImageIO ran),
//! prints the table, and leaves each scene's pictures (128 × 128, one per
//! filter and method) in `target/filter-study/`. `VTEX_STUDY_SCENES=country,earth`
//! runs only the named scenes. Where OpenImageIO is installed
//! (`benches/scripts/install-oiio.sh`), its TextureSystem is timed on the same
//! lookups in the same run (`vtex_benches::oiio`).
//!
//! Timing: L1 hits (every tile already in the in-process cache), batches of
//! 256 lookups (a 16 × 16 grid of micropolygons each), one thread, footprint
//! math included; the median of 9 runs of at least 30 ms. "Shuffled" runs the
//! same lookups in batches of 256 drawn at random from the whole screen.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use vtex_benches::oiio::{self, Oiio};
use vtex_benches::plot::{self, Point, Series};
use vtex_client::cache::{Tile, TileCache};
use vtex_client::colour::{self, Output};
use vtex_client::tiling::TileKey;
use vtex_client::{Error, Filter, Quad, Settings, Texture, batch};
use vtexd::raster::{rasterise_tile, rasterise_tile_supersampled};
use vtexd::store::TextureStore;

/// Lookups per side of the screen: 128 × 128 = 64 grids of 16 × 16.
const SCREEN: usize = 128;
/// Level of the bitmap's finest image: 8192 × 4096 texels.
const BITMAP_LEVEL: u32 = 5;
const FILTERS: [Filter; 5] = [
    Filter::Point,
    Filter::Bilinear,
    Filter::Trilinear,
    Filter::Box,
    Filter::Gaussian,
];

/// A view of a texture: the screen's centre in canvas units (0..1 across
/// the width), one pixel's size in the same units, and the stretch and
/// rotation of the pixel's footprint (a tilted plane).
struct Scene {
    name: &'static str,
    file: &'static str,
    bundled: bool,
    center: (f64, f64),
    pixel: f64,
    stretch: f64,
    angle_degrees: f64,
}

/// A place on the equirectangular world map, in canvas units (the height
/// is half the width).
fn lon_lat(lon: f64, lat: f64) -> (f64, f64) {
    ((lon + 180.0) / 360.0, (90.0 - lat) / 360.0)
}

fn scenes() -> Vec<Scene> {
    let world = |name, place: (f64, f64), degrees_across: f64, stretch, angle| Scene {
        name,
        file: "world-10m.svgz",
        bundled: true,
        center: lon_lat(place.0, place.1),
        pixel: degrees_across / 360.0 / SCREEN as f64,
        stretch,
        angle_degrees: angle,
    };
    let scene = |name, file, center, pixel, stretch| Scene {
        name,
        file,
        bundled: false,
        center,
        pixel,
        stretch,
        angle_degrees: 0.0,
    };
    vec![
        // The whole earth 512 pixels across: 128 pixels see a quarter of it.
        world("earth", (10.0, 30.0), 90.0, 1.0, 0.0),
        world("country", (-2.5, 53.5), 12.0, 1.0, 0.0),
        world("country 8:1", (-2.5, 53.5), 12.0, 8.0, 30.0),
        world("coastline", (-1.3, 50.67), 0.5, 1.0, 0.0),
        scene(
            "zone plate",
            "zone-plate.svg",
            (0.5, 0.25),
            1.0 / 256.0,
            1.0,
        ),
        scene(
            "zone plate 4:1",
            "zone-plate.svg",
            (0.5, 0.25),
            1.0 / 256.0,
            4.0,
        ),
        scene(
            "thin lines",
            "thin-lines.svg",
            (0.2, 0.25),
            3.0 / 2048.0,
            1.0,
        ),
        scene(
            "small text",
            "small-text.svg",
            (0.3, 0.2),
            1.5 / 2048.0,
            1.0,
        ),
    ]
}

/// The screen's quads as 64 batches (16 × 16 grids in screen order).
fn grids(scene: &Scene, aspect: f64) -> Vec<Vec<Quad>> {
    let (s, c) = scene.angle_degrees.to_radians().sin_cos();
    let e1 = [
        scene.pixel * scene.stretch * c,
        scene.pixel * scene.stretch * s,
    ];
    let e2 = [-scene.pixel * s, scene.pixel * c];
    // Canvas units to uv: v spans `aspect` canvas units (height / width).
    let uv = |x: f64, y: f64| {
        let half = SCREEN as f64 / 2.0;
        let (dx, dy) = (x - half, y - half);
        [
            scene.center.0 + dx * e1[0] + dy * e2[0],
            (scene.center.1 + dx * e1[1] + dy * e2[1]) / aspect,
        ]
    };
    let mut batches = Vec::new();
    for gy in 0..SCREEN / 16 {
        for gx in 0..SCREEN / 16 {
            let mut quads = Vec::with_capacity(256);
            for j in 0..16 {
                for i in 0..16 {
                    let (x, y) = ((gx * 16 + i) as f64, (gy * 16 + j) as f64);
                    quads.push([
                        uv(x, y),
                        uv(x + 1.0, y),
                        uv(x + 1.0, y + 1.0),
                        uv(x, y + 1.0),
                    ]);
                }
            }
            batches.push(quads);
        }
    }
    batches
}

/// The same lookups in batches of 256 drawn at random.
fn shuffled(batches: &[Vec<Quad>]) -> Vec<Vec<Quad>> {
    let mut all: Vec<Quad> = batches.iter().flatten().copied().collect();
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    for k in (1..all.len()).rev() {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        all.swap(k, (state % (k as u64 + 1)) as usize);
    }
    all.chunks(256).map(<[Quad]>::to_vec).collect()
}

/// A source of tiles for the batch: the vector texture rasterises the ones
/// the L1 lacks (as the daemon would), the bitmap has them all.
enum Source {
    Vector(Arc<vtexd::store::Texture>),
    /// Tiles anti-aliased in linear light: 4 × 4 sub-texels per texel.
    Supersampled(Arc<vtexd::store::Texture>),
    Bitmap,
}

/// Sub-texels per texel side of the supersampled tiles: 2^SUPERSAMPLE.
const SUPERSAMPLE: u32 = 2;

fn run_all(
    texture: &Texture,
    settings: &Settings,
    batches: &[Vec<Quad>],
    cache: &TileCache,
    source: &Source,
) -> Vec<[f32; 4]> {
    let mut results = Vec::with_capacity(batches.len() * 256);
    let mut out = vec![[0.0f32; 4]; 256];
    for quads in batches {
        let out = &mut out[..quads.len()];
        batch::run(texture, settings, quads, out, cache, |keys| {
            fetch(source, keys)
        })
        .unwrap();
        results.extend_from_slice(out);
    }
    results
}

fn fetch(source: &Source, keys: &[TileKey]) -> vtex_client::error::Result<Vec<Arc<Tile>>> {
    match source {
        Source::Vector(svg) => Ok(keys
            .iter()
            .map(|k| {
                let texels = rasterise_tile(svg, k.level, k.x, k.y).expect("tile");
                Arc::new(Tile::new(*k, svg.layout.tile_side(), texels.into()))
            })
            .collect()),
        Source::Supersampled(svg) => Ok(keys
            .iter()
            .map(|k| {
                let texels =
                    rasterise_tile_supersampled(svg, k.level, k.x, k.y, SUPERSAMPLE).expect("tile");
                Arc::new(Tile::new(*k, svg.layout.tile_side(), texels.into()))
            })
            .collect()),
        Source::Bitmap => Err(Error::Internal("the bitmap L1 holds every tile".into())),
    }
}

/// Median ns per lookup over 9 runs of at least 30 ms (tiles already cached).
fn time_lookups(
    texture: &Texture,
    settings: &Settings,
    batches: &[Vec<Quad>],
    cache: &TileCache,
) -> f64 {
    let lookups: usize = batches.iter().map(Vec::len).sum();
    let mut out = vec![[0.0f32; 4]; 256];
    let mut pass = || {
        for quads in batches {
            let out = &mut out[..quads.len()];
            batch::run(
                texture,
                settings,
                std::hint::black_box(quads),
                out,
                cache,
                |_| Err(Error::Internal("warm".into())),
            )
            .unwrap();
            std::hint::black_box(&out);
        }
    };
    let mut runs = Vec::new();
    for _ in 0..9 {
        let start = Instant::now();
        let mut passes = 0;
        while start.elapsed() < Duration::from_millis(30) {
            pass();
            passes += 1;
        }
        runs.push(start.elapsed().as_nanos() as f64 / (passes * lookups) as f64);
    }
    runs.sort_by(f64::total_cmp);
    runs[runs.len() / 2]
}

#[derive(Clone, Copy, Debug, Default)]
struct Errors {
    rmse: f64,
    max: f64,
}

impl Errors {
    /// Against the reference, on sRGB-encoded premultiplied values (what a
    /// display shows; stricter in the darks than linear).
    fn of(got: &[[f32; 4]], reference: &[[f32; 4]]) -> Errors {
        let (mut sum, mut max) = (0.0f64, 0.0f64);
        for (g, r) in got.iter().zip(reference) {
            let (g, r) = (
                colour::finish(*g, Output::Encoded),
                colour::finish(*r, Output::Encoded),
            );
            for k in 0..4 {
                let d = (g[k] - r[k]) as f64;
                sum += d * d;
                max = max.max(d.abs());
            }
        }
        Errors {
            rmse: (sum / (4 * got.len()) as f64).sqrt(),
            max,
        }
    }

    fn psnr(&self) -> f64 {
        if self.rmse > 0.0 {
            20.0 * (1.0 / self.rmse).log10()
        } else {
            f64::INFINITY
        }
    }
}

struct Row {
    scene: &'static str,
    filter: Filter,
    vector_ns: f64,
    vector_shuffled_ns: f64,
    vector: Errors,
    supersampled: Errors,
    bitmap_ns: f64,
    bitmap: Errors,
}

/// OpenImageIO on a scene's lookups, over a `.tx` of the bitmap's image.
struct OiioRun {
    scene: &'static str,
    mode: oiio::Mode,
    ns: f64,
    /// The same lookups in the shuffled batches.
    shuffled_ns: f64,
    errors: Errors,
}

/// The OpenImageIO mode that does what a vtex filter does.
fn oiio_mode(filter: Filter) -> oiio::Mode {
    match filter {
        Filter::Point => oiio::Mode::Closest,
        Filter::Bilinear => oiio::Mode::Bilinear,
        Filter::Trilinear => oiio::Mode::Trilinear,
        _ => oiio::Mode::Aniso,
    }
}

/// The bitmap baseline of a texture: its level `BITMAP_LEVEL` rendered as one
/// image, mip-mapped and cut into the texture's tiles.
/// With `oiio`, also a `.tx` of the same image for OpenImageIO.
fn bitmap_of(
    svg: &vtexd::store::Texture,
    id: u64,
    oiio: Option<&Oiio>,
    name: &str,
) -> (Texture, TileCache, Option<PathBuf>) {
    let size = svg.layout.level_size(BITMAP_LEVEL);
    let Some(oiio) = oiio else {
        let b = vtex_benches::bitmap::bitmap(svg, id, size.width, size.height).unwrap();
        return (b.texture, b.cache, None);
    };
    let (b, image) =
        vtex_benches::bitmap::bitmap_and_image(svg, id, size.width, size.height).unwrap();
    let tx = oiio
        .make_texture(&image, name)
        .unwrap_or_else(|e| panic!("OpenImageIO texture of {name}: {e}"));
    (b.texture, b.cache, Some(tx))
}

fn open(scene: &Scene) -> Arc<vtexd::store::Texture> {
    let root: PathBuf = if scene.bundled {
        vtexd::config::BUNDLED_TEXTURES.into()
    } else {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes")
    };
    let store = TextureStore::new(&vtexd::Config::new(root)).unwrap();
    tokio::runtime::Builder::new_current_thread()
        .build()
        .unwrap()
        .block_on(store.open(scene.file, [None, None]))
        .expect("open scene")
}

fn main() {
    // `cargo bench` passes `--bench`; `cargo test --benches` does not: then
    // run nothing (the study takes minutes).
    if !std::env::args().any(|a| a == "--bench") {
        println!("filters study: run with `cargo bench -p vtex-benches --bench filters`");
        return;
    }
    let out_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/filter-study");
    std::fs::create_dir_all(&out_dir).unwrap();
    let mut rows = Vec::new();
    let mut oiio_runs = Vec::new();
    let mut bitmaps: Vec<(&str, Texture, TileCache, Option<PathBuf>)> = Vec::new();
    let oiio_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/oiio");
    let oiio = Oiio::find(&oiio_dir);
    match &oiio {
        Ok(_) => eprintln!("OpenImageIO {} found: timed in this run", Oiio::version()),
        Err(why) => eprintln!("OpenImageIO not used: {why}"),
    }
    let only = std::env::var("VTEX_STUDY_SCENES").ok();
    for (index, scene) in scenes().iter().enumerate() {
        if only
            .as_ref()
            .is_some_and(|o| !o.split(',').any(|n| n == scene.name))
        {
            continue;
        }
        let started = Instant::now();
        let svg = open(scene);
        let layout = svg.layout;
        let aspect = layout.height() / layout.width();
        let texture = Texture::new(svg.id, scene.file, layout);
        let batches = grids(scene, aspect);
        let mixed = shuffled(&batches);
        let cache = TileCache::new(u64::MAX / 2);
        let source = Source::Vector(Arc::clone(&svg));
        // The supersampled tiles get their own id: they are other pixels.
        let fine_texture = Texture::new(svg.id ^ 0x5005, scene.file, layout);
        let fine_cache = TileCache::new(u64::MAX / 2);
        let fine_source = Source::Supersampled(Arc::clone(&svg));
        // The truth: the reference over supersampled tiles.
        let reference = run_all(
            &fine_texture,
            &Settings::new(Filter::Reference),
            &batches,
            &fine_cache,
            &fine_source,
        );
        let pictures = Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/filter-study");
        std::fs::create_dir_all(&pictures).unwrap();
        let picture = |name: &str, values: &[[f32; 4]]| {
            let file = pictures.join(format!(
                "{}-{name}.png",
                scene.name.replace([' ', ':'], "_")
            ));
            save_screen(&file, values);
        };
        picture("reference", &reference);
        if !bitmaps.iter().any(|(f, ..)| *f == scene.file) {
            // One bitmap per file, kept for the scenes that share it.
            bitmaps.retain(|(f, ..)| scenes()[index..].iter().any(|s| s.file == *f));
            let name = scene.file.split('.').next().unwrap_or("texture");
            let (t, c, tx) = bitmap_of(&svg, svg.id ^ 0xB17A, oiio.as_ref().ok(), name);
            bitmaps.push((scene.file, t, c, tx));
        }
        let (_, bitmap_texture, bitmap_cache, tx) =
            bitmaps.iter().find(|(f, ..)| *f == scene.file).unwrap();
        if let (Ok(oiio), Some(tx)) = (&oiio, tx) {
            for mode in oiio::Mode::ALL {
                let time = |batches: &[Vec<Quad>]| {
                    oiio.time(tx, mode, layout.wrap(), batches)
                        .unwrap_or_else(|e| panic!("OpenImageIO {}: {e}", mode.name()))
                };
                let timed = time(&batches);
                picture(&format!("oiio-{}", mode.name()), &timed.linear);
                oiio_runs.push(OiioRun {
                    scene: scene.name,
                    mode,
                    ns: timed.ns,
                    shuffled_ns: time(&mixed).ns,
                    errors: Errors::of(&timed.linear, &reference),
                });
            }
        }
        for filter in FILTERS {
            let settings = Settings::new(filter);
            let vector = run_all(&texture, &settings, &batches, &cache, &source);
            let bitmap = run_all(
                bitmap_texture,
                &settings,
                &batches,
                bitmap_cache,
                &Source::Bitmap,
            );
            picture(filter.name(), &vector);
            picture(&format!("bitmap-{}", filter.name()), &bitmap);
            rows.push(Row {
                scene: scene.name,
                filter,
                vector_ns: time_lookups(&texture, &settings, &batches, &cache),
                vector_shuffled_ns: time_lookups(&texture, &settings, &mixed, &cache),
                vector: Errors::of(&vector, &reference),
                supersampled: Errors::of(
                    &run_all(
                        &fine_texture,
                        &settings,
                        &batches,
                        &fine_cache,
                        &fine_source,
                    ),
                    &reference,
                ),
                bitmap_ns: time_lookups(bitmap_texture, &settings, &batches, bitmap_cache),
                bitmap: Errors::of(&bitmap, &reference),
            });
        }
        eprintln!(
            "{:>15}: {} tiles in the vector L1, {:.1} s",
            scene.name,
            cache.stats().resident_tiles,
            started.elapsed().as_secs_f64()
        );
    }
    let report = report(&rows, oiio.as_ref().err().map(String::as_str), &oiio_runs);
    println!("{report}");
    std::fs::write(out_dir.join("study.md"), &report).unwrap();
    for (name, vector) in [("vector", true), ("bitmap", false)] {
        let svg = plot_of(&rows, vector);
        std::fs::write(out_dir.join(format!("{name}.svg")), &svg).unwrap();
        std::fs::write(out_dir.join(format!("{name}.png")), png_of(&svg)).unwrap();
    }
    if !oiio_runs.is_empty() {
        let svg = oiio_plot(&oiio_runs);
        std::fs::write(out_dir.join("oiio.svg"), &svg).unwrap();
        std::fs::write(out_dir.join("oiio.png"), png_of(&svg)).unwrap();
    }
    eprintln!("wrote {}", out_dir.display());
}

fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_owned())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    format!("{cpu}, {cores} cores available, one thread used")
}

/// OpenImageIO 2.4 on a 2-core machine of this kind (1 thread, warm cache,
/// CPU ns per lookup), as measured for the project; the closest filter here.
const OIIO: [(&str, Filter, &str, f64); 5] = [
    ("closest", Filter::Point, "74–86", 80.0),
    ("one-level bilinear", Filter::Bilinear, "~140", 140.0),
    ("trilinear", Filter::Trilinear, "263–313", 288.0),
    ("anisotropic, ratio 1", Filter::Box, "~285", 285.0),
    ("anisotropic, ratio 8", Filter::Box, "~2,500", 2500.0),
];

fn report(rows: &[Row], oiio_missing: Option<&str>, oiio_runs: &[OiioRun]) -> String {
    let mut md = String::new();
    writeln!(md, "Machine: {}.\n", machine()).unwrap();
    writeln!(
        md,
        "Errors against `reference` on the vector texture with 4×4-supersampled tiles (the SVG's \
         light, integrated), on sRGB-encoded premultiplied RGBA in [0,1] (×255: 8-bit steps). \
         \"vector\": the daemon's tiles as drawn (tiny-skia anti-aliases in sRGB); \"4×4 tiles\": \
         tiles rasterised 4×4 finer and averaged in linear light (16× the raster cost, same \
         lookup cost); \"bitmap\": an 8192×4096 rasterisation, mip-mapped in linear light. \
         ns per lookup with every tile in the L1, batches of 256.\n"
    )
    .unwrap();
    writeln!(
        md,
        "| scene | filter | vector ns | shuffled ns | RMSE ×255 | max ×255 | PSNR dB | \
         4×4 tiles: RMSE ×255 | PSNR dB | bitmap ns | RMSE ×255 | max ×255 | PSNR dB | \
         vector ÷ bitmap time |"
    )
    .unwrap();
    writeln!(
        md,
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    )
    .unwrap();
    for r in rows {
        writeln!(
            md,
            "| {} | {} | {:.1} | {:.1} | {:.2} | {:.1} | {:.1} | {:.2} | {:.1} | {:.1} | {:.2} | {:.1} | {:.1} | {:.2} |",
            r.scene,
            r.filter.name(),
            r.vector_ns,
            r.vector_shuffled_ns,
            r.vector.rmse * 255.0,
            r.vector.max * 255.0,
            r.vector.psnr(),
            r.supersampled.rmse * 255.0,
            r.supersampled.psnr(),
            r.bitmap_ns,
            r.bitmap.rmse * 255.0,
            r.bitmap.max * 255.0,
            r.bitmap.psnr(),
            r.vector_ns / r.bitmap_ns,
        )
        .unwrap();
    }
    writeln!(
        md,
        "\nPer filter, over all scenes (geometric mean of ns per lookup):\n"
    )
    .unwrap();
    writeln!(md, "| filter | vector ns | bitmap ns | vector ÷ bitmap |").unwrap();
    writeln!(md, "|---|---:|---:|---:|").unwrap();
    for f in FILTERS {
        let of = |pick: fn(&Row) -> f64| geomean(rows.iter().filter(|r| r.filter == f).map(pick));
        let (v, b) = (of(|r| r.vector_ns), of(|r| r.bitmap_ns));
        writeln!(md, "| {} | {v:.1} | {b:.1} | {:.2} |", f.name(), v / b).unwrap();
    }
    if !oiio_runs.is_empty() {
        oiio_report(&mut md, rows, oiio_runs);
        return md;
    }
    writeln!(
        md,
        "\nAgainst OpenImageIO 2.4 (not measured in this run: {}; its figures are the ones \
         measured for the project on a 2-core machine of this kind, 1 thread, warm cache). vtex: \
         the country scenes, coherent.\n",
        oiio_missing.unwrap_or("no scene ran it")
    )
    .unwrap();
    writeln!(
        md,
        "| OpenImageIO | its ns | vtex filter | vtex ns | OIIO ÷ vtex |"
    )
    .unwrap();
    writeln!(md, "|---|---:|---|---:|---:|").unwrap();
    for (name, filter, quoted, ns) in OIIO {
        let scene = if name.ends_with('8') {
            "country 8:1"
        } else {
            "country"
        };
        for f in if filter == Filter::Box {
            vec![Filter::Box, Filter::Gaussian]
        } else {
            vec![filter]
        } {
            if let Some(r) = rows.iter().find(|r| r.scene == scene && r.filter == f) {
                writeln!(
                    md,
                    "| {name} | {quoted} | {} ({scene}) | {:.1} | {:.1}× |",
                    f.name(),
                    r.vector_ns,
                    ns / r.vector_ns
                )
                .unwrap();
            }
        }
    }
    md
}

/// The table of OpenImageIO's runs beside vtex's on the same lookups.
fn oiio_report(md: &mut String, rows: &[Row], runs: &[OiioRun]) {
    writeln!(
        md,
        "\nAgainst OpenImageIO {}, measured in this run on the same lookups: its TextureSystem \
         (one thread, warm cache, one `texture()` call per lookup with the quad's centre and its \
         two edges as derivatives, anisotropy capped at 32 as vtex's) over a `.tx` of the \
         bitmap's image (64 × 64 tiles, 8 bits, levels box-filtered in the stored sRGB values, \
         as `maketx` makes them; it filters the stored values). RMSE against the same \
         reference. \"aniso\" runs bilinear probes; OpenImageIO's default, smart-bicubic \
         probes, is in the last table.\n",
        Oiio::version()
    )
    .unwrap();
    writeln!(
        md,
        "| scene | vtex filter | vector ns | shuffled ns | RMSE ×255 | bitmap ns | RMSE ×255 | \
         OpenImageIO | its ns | shuffled ns | RMSE ×255 | OIIO ÷ vector time | shuffled | \
         OIIO ÷ bitmap time |"
    )
    .unwrap();
    writeln!(
        md,
        "|---|---|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|"
    )
    .unwrap();
    let run =
        |scene: &str, mode: oiio::Mode| runs.iter().find(|r| r.scene == scene && r.mode == mode);
    for r in rows {
        let Some(o) = run(r.scene, oiio_mode(r.filter)) else {
            continue;
        };
        writeln!(
            md,
            "| {} | {} | {:.1} | {:.1} | {:.2} | {:.1} | {:.2} | {} | {:.1} | {:.1} | {:.2} | \
             {:.1}× | {:.1}× | {:.1}× |",
            r.scene,
            r.filter.name(),
            r.vector_ns,
            r.vector_shuffled_ns,
            r.vector.rmse * 255.0,
            r.bitmap_ns,
            r.bitmap.rmse * 255.0,
            o.mode.name(),
            o.ns,
            o.shuffled_ns,
            o.errors.rmse * 255.0,
            o.ns / r.vector_ns,
            o.shuffled_ns / r.vector_shuffled_ns,
            o.ns / r.bitmap_ns
        )
        .unwrap();
    }
    writeln!(
        md,
        "\nPer filter, over the scenes both ran (geometric means):\n"
    )
    .unwrap();
    writeln!(
        md,
        "| vtex filter | vtex ns | shuffled ns | OpenImageIO | its ns | shuffled ns | \
         OIIO ÷ vtex time | shuffled |"
    )
    .unwrap();
    writeln!(md, "|---|---:|---:|---|---:|---:|---:|---:|").unwrap();
    for f in FILTERS {
        let pairs: Vec<(&Row, &OiioRun)> = rows
            .iter()
            .filter(|r| r.filter == f)
            .filter_map(|r| run(r.scene, oiio_mode(f)).map(|o| (r, o)))
            .collect();
        if pairs.is_empty() {
            continue;
        }
        let mean = |pick: fn(&(&Row, &OiioRun)) -> f64| geomean(pairs.iter().map(pick));
        let (v, vs) = (mean(|p| p.0.vector_ns), mean(|p| p.0.vector_shuffled_ns));
        let (o, os) = (mean(|p| p.1.ns), mean(|p| p.1.shuffled_ns));
        writeln!(
            md,
            "| {} | {v:.1} | {vs:.1} | {} | {o:.1} | {os:.1} | {:.1}× | {:.1}× |",
            f.name(),
            oiio_mode(f).name(),
            o / v,
            os / vs
        )
        .unwrap();
    }
    writeln!(
        md,
        "\nOpenImageIO's default (anisotropic, smart-bicubic probes) against vtex's `gaussian`:\n"
    )
    .unwrap();
    writeln!(
        md,
        "| scene | gaussian ns | RMSE ×255 | aniso-bicubic ns | RMSE ×255 | OIIO ÷ vtex time |"
    )
    .unwrap();
    writeln!(md, "|---|---:|---:|---:|---:|---:|").unwrap();
    for r in rows.iter().filter(|r| r.filter == Filter::Gaussian) {
        if let Some(o) = run(r.scene, oiio::Mode::AnisoBicubic) {
            writeln!(
                md,
                "| {} | {:.1} | {:.2} | {:.1} | {:.2} | {:.1}× |",
                r.scene,
                r.vector_ns,
                r.vector.rmse * 255.0,
                o.ns,
                o.errors.rmse * 255.0,
                o.ns / r.vector_ns
            )
            .unwrap();
        }
    }
}

fn geomean(values: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v.ln(), n + 1));
    (sum / n.max(1) as f64).exp()
}

/// OpenImageIO's runs: error against time, one series per mode.
fn oiio_plot(runs: &[OiioRun]) -> String {
    const COLOURS: [&str; 5] = ["#1b9e77", "#d95f02", "#7570b3", "#e7298a", "#66a61e"];
    let series: Vec<Series> = oiio::Mode::ALL
        .iter()
        .zip(COLOURS)
        .map(|(&mode, colour)| Series {
            name: mode.name().into(),
            colour: colour.into(),
            points: runs
                .iter()
                .filter(|r| r.mode == mode)
                .map(|r| Point {
                    x: r.ns,
                    y: 255.0 * r.errors.rmse,
                    label: r.scene.into(),
                })
                .collect(),
        })
        .collect();
    let title = format!(
        "OpenImageIO {} (bitmap's .tx): error against reference vs time",
        Oiio::version()
    );
    plot::scatter_svg(
        &title,
        "ns per lookup (warm cache, one texture() call each)",
        "RMSE (8-bit steps)",
        &series,
    )
}

fn plot_of(rows: &[Row], vector: bool) -> String {
    const COLOURS: [&str; 5] = ["#1b9e77", "#d95f02", "#7570b3", "#e7298a", "#66a61e"];
    let series: Vec<Series> = FILTERS
        .iter()
        .zip(COLOURS)
        .map(|(&f, colour)| Series {
            name: f.name().into(),
            colour: colour.into(),
            points: rows
                .iter()
                .filter(|r| r.filter == f)
                .map(|r| Point {
                    x: if vector { r.vector_ns } else { r.bitmap_ns },
                    y: 255.0 * if vector { r.vector.rmse } else { r.bitmap.rmse },
                    label: r.scene.into(),
                })
                .collect(),
        })
        .collect();
    let title = if vector {
        "Vector texture: error against reference vs time"
    } else {
        "Bitmap baseline (8192 × 4096): error against reference vs time"
    };
    plot::scatter_svg(
        title,
        "ns per lookup (L1 hits, batches of 256)",
        "RMSE (8-bit steps)",
        &series,
    )
}

/// The screen (values in batch order: 16 × 16 grids in screen order) as an
/// sRGB PNG over black.
fn save_screen(path: &Path, values: &[[f32; 4]]) {
    let mut pixmap = tiny_skia::Pixmap::new(SCREEN as u32, SCREEN as u32).unwrap();
    let grids_across = SCREEN / 16;
    for (k, v) in values.iter().enumerate() {
        let (grid, within) = (k / 256, k % 256);
        let x = (grid % grids_across) * 16 + within % 16;
        let y = (grid / grids_across) * 16 + within / 16;
        let e = colour::finish(*v, Output::Encoded);
        let at = (y * SCREEN + x) * 4;
        let px = &mut pixmap.data_mut()[at..at + 4];
        for c in 0..3 {
            px[c] = (e[c] * 255.0).round() as u8;
        }
        px[3] = 255;
    }
    pixmap.save_png(path).unwrap();
}

fn png_of(svg: &str) -> Vec<u8> {
    let mut options = usvg::Options::default();
    options
        .fontdb_mut()
        .load_font_data(include_bytes!("../../server/fonts/DejaVuSans.ttf").to_vec());
    let tree = usvg::Tree::from_str(svg, &options).expect("plot SVG");
    let size = tree.size().to_int_size();
    let mut pixmap = tiny_skia::Pixmap::new(size.width(), size.height()).unwrap();
    resvg::render(
        &tree,
        tiny_skia::Transform::identity(),
        &mut pixmap.as_mut(),
    );
    pixmap.encode_png().unwrap()
}
