//! Lookup cost: ns per lookup on L1 hits (a coherent batch of 256, as one
//! 16 x 16 grid, of opaque random texels; and incoherent batches over 360 MB), and the per-grid cost of a batch that misses the L1 (one
//! GetTiles round trip to a daemon whose own cache is warm).
#![allow(clippy::unwrap_used)]

use std::hint::black_box;
use std::sync::Arc;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use vtex_client::batch;
use vtex_client::cache::{Tile, TileCache};
use vtex_client::tiling::{Layout, TileKey, WrapMode};
use vtex_client::{Client, Error, Filter, Options, Quad, Settings, Texture};

/// A 16 x 16 grid of micropolygons `size` texels of `level` across (with an
/// anisotropy of `stretch` along u), starting at texel (i0, j0).
fn grid(layout: &Layout, level: u32, i0: f64, j0: f64, size: f64, stretch: f64) -> Vec<Quad> {
    let s = layout.level_size(level);
    let (w, h) = (s.width as f64, s.height as f64);
    let mut quads = Vec::with_capacity(256);
    for j in 0..16 {
        for i in 0..16 {
            let (x, y) = (i0 + i as f64 * size, j0 + j as f64 * size);
            let (dx, dy) = (size * stretch, size);
            quads.push([
                [x / w, y / h],
                [(x + dx) / w, y / h],
                [(x + dx) / w, (y + dy) / h],
                [x / w, (y + dy) / h],
            ]);
        }
    }
    quads
}

/// Turns each quad by `angle` about its centre, in texels of `level` (a
/// texel is square there; in u and v it is not).
fn turn(layout: &Layout, level: u32, quads: &mut [Quad], angle: f64) {
    let s = layout.level_size(level);
    let (w, h) = (s.width as f64, s.height as f64);
    let (sin, cos) = angle.sin_cos();
    for q in quads {
        let c = [
            q.iter().map(|p| p[0]).sum::<f64>() / 4.0 * w,
            q.iter().map(|p| p[1]).sum::<f64>() / 4.0 * h,
        ];
        for p in q.iter_mut() {
            let (x, y) = (p[0] * w - c[0], p[1] * h - c[1]);
            *p = [
                (c[0] + cos * x - sin * y) / w,
                (c[1] + sin * x + cos * y) / h,
            ];
        }
    }
}

/// An L1 holding every tile the grid needs (pseudo-random texels).
fn filled_cache(texture: &Texture, filter: Filter, quads: &[Quad]) -> TileCache {
    let cache = TileCache::new(1 << 30);
    fill(&cache, texture, filter, quads);
    cache
}

/// Puts every tile of `texture` the quads need into `cache`.
fn fill(cache: &TileCache, texture: &Texture, filter: Filter, quads: &[Quad]) {
    let layout = &texture.layout;
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    for q in quads {
        let fp =
            vtex_client::footprint::footprint(q, level0(layout), layout.max_level(), 32.0).unwrap();
        filter.touch(
            &fp,
            &vtex_client::pyramid::Pyramid::new(*layout),
            &mut |level, x, y| {
                let key = TileKey {
                    texture: texture.id,
                    level,
                    x,
                    y,
                };
                if cache.get(&key).is_none() {
                    let texels: Vec<u8> = (0..layout.tile_bytes())
                        .map(|_| {
                            state ^= state << 13;
                            state ^= state >> 7;
                            state ^= state << 17;
                            state as u8
                        })
                        .collect();
                    // Opaque, as a map is (translucent texels take a slower decode).
                    let texels: Vec<u8> = texels
                        .chunks(4)
                        .flat_map(|p| [p[0], p[1], p[2], 255])
                        .collect();
                    cache.insert(Arc::new(Tile::new(key, layout.tile_side(), texels.into())));
                }
            },
        );
    }
}

fn level0(layout: &Layout) -> (f64, f64) {
    let s = layout.level_size(0);
    (s.width as f64, s.height as f64)
}

fn world_layout() -> Layout {
    Layout::new(
        4096.0,
        2048.0,
        256,
        4,
        22,
        [WrapMode::Periodic, WrapMode::Clamp],
    )
    .unwrap()
}

fn run_batch(
    texture: &Texture,
    settings: &Settings,
    quads: &[Quad],
    out: &mut [[f32; 4]],
    cache: &TileCache,
) {
    let outcome = batch::run(texture, settings, black_box(quads), out, cache, |_| {
        Err(Error::Internal("the L1 holds every tile".into()))
    })
    .unwrap();
    black_box(outcome);
}

fn l1_hits(c: &mut Criterion) {
    let layout = world_layout();
    let texture = Texture::new(1, "bench", layout);
    // The same, black past its top and bottom edges (a decal's wrap).
    let black = Layout::new(
        4096.0,
        2048.0,
        256,
        4,
        22,
        [WrapMode::Periodic, WrapMode::Black],
    );
    let black = Texture::new(2, "bench black", black.unwrap());
    let mut group = c.benchmark_group("l1_hit_batch_of_256");
    group.throughput(Throughput::Elements(256));
    let cases = [
        ("point", Filter::Point, 1.0),
        ("bilinear", Filter::Bilinear, 1.0),
        ("trilinear", Filter::Trilinear, 1.0),
        ("box", Filter::Box, 1.0),
        ("gaussian", Filter::Gaussian, 1.0),
        ("box_aniso8", Filter::Box, 8.0),
        ("gaussian_aniso8", Filter::Gaussian, 8.0),
    ];
    let across = [
        ("bilinear_across_tiles", Filter::Bilinear, 1.0),
        ("gaussian_across_tiles", Filter::Gaussian, 1.0),
        ("bilinear_past_clamped_edge", Filter::Bilinear, 1.0),
        ("gaussian_past_clamped_edge", Filter::Gaussian, 1.0),
        ("box_past_clamped_edge", Filter::Box, 1.0),
        ("box_past_black_edge", Filter::Box, 1.0),
        ("bilinear_past_black_edge", Filter::Bilinear, 1.0),
        ("gaussian_past_black_edge", Filter::Gaussian, 1.0),
    ];
    // The anisotropic grids again, turned 30° on the texture: the box then
    // crosses more rows than the quad is wide (its cost is per row).
    let turned = [
        ("box_aniso8_turned", Filter::Box, 8.0),
        ("gaussian_aniso8_turned", Filter::Gaussian, 8.0),
    ];
    for (name, filter, stretch) in cases.into_iter().chain(across).chain(turned) {
        // Level 6, micropolygons 1.3 texels across (trilinear blends levels
        // 6 and 7) inside tile (3, 3) (aniso: stretched along u); or, as a
        // fraction of a renderer's grids do, across the corner of four tiles;
        // or across the clamped top edge (v < 0 for half of it).
        let start = if name.ends_with("across_tiles") {
            (757.5, 757.25)
        } else if name.ends_with("clamped_edge") || name.ends_with("black_edge") {
            (800.5, -10.25)
        } else {
            (800.5, 810.25)
        };
        let mut quads = grid(&layout, 6, start.0, start.1, 1.3, stretch);
        if name.ends_with("turned") {
            turn(&layout, 6, &mut quads, 30f64.to_radians());
        }
        let texture = if name.ends_with("black_edge") {
            &black
        } else {
            &texture
        };
        let cache = filled_cache(texture, filter, &quads);
        let mut out = vec![[0.0f32; 4]; quads.len()];
        let settings = Settings::new(filter);
        group.bench_function(name, |b| {
            b.iter(|| run_batch(texture, &settings, &quads, &mut out, &cache))
        });
    }
    group.finish();
}

/// Random bilinear (and gaussian) lookups over ~360 MB of L1 tiles (1,280 tiles of level 6),
/// 64 different batches of 256 taken in turn; and the bilinear ones on two textures in turn.
fn l1_hits_incoherent(c: &mut Criterion) {
    let layout = world_layout();
    let texture = Texture::new(1, "bench", layout);
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut random = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let size = layout.level_size(6);
    let (w, h) = (size.width as f64, size.height as f64);
    let (span_x, span_y) = (40.0 * 256.0, 32.0 * 256.0);
    let batches: Vec<Vec<Quad>> = (0..64)
        .map(|_| {
            (0..256)
                .map(|_| {
                    let (x, y) = (
                        random() * (span_x - 2.0) + 1.0,
                        random() * (span_y - 2.0) + 1.0,
                    );
                    [
                        [x / w, y / h],
                        [(x + 1.0) / w, y / h],
                        [(x + 1.0) / w, (y + 1.0) / h],
                        [x / w, (y + 1.0) / h],
                    ]
                })
                .collect()
        })
        .collect();
    let all: Vec<Quad> = batches.iter().flatten().copied().collect();
    let mut group = c.benchmark_group("l1_hit_incoherent_batch_of_256");
    group.throughput(Throughput::Elements(256));
    for (name, filter) in [
        ("bilinear_over_360MB", Filter::Bilinear),
        ("gaussian_over_360MB", Filter::Gaussian),
    ] {
        let cache = filled_cache(&texture, filter, &all);
        let mut out = vec![[0.0f32; 4]; 256];
        let settings = Settings::new(filter);
        let mut next = 0;
        group.bench_function(name, |b| {
            b.iter(|| {
                next = (next + 1) % batches.len();
                run_batch(&texture, &settings, &batches[next], &mut out, &cache)
            })
        });
    }
    // A shader reading two textures over the same surface (colour, bump),
    // batch by batch: the same lookups, alternately on each (720 MB of tiles).
    let bump = Texture::new(2, "bump", layout);
    let cache = TileCache::new(1 << 31);
    fill(&cache, &texture, Filter::Bilinear, &all);
    fill(&cache, &bump, Filter::Bilinear, &all);
    let mut out = vec![[0.0f32; 4]; 256];
    let settings = Settings::new(Filter::Bilinear);
    let mut next = 0;
    group.bench_function("bilinear_over_360MB_two_textures", |b| {
        b.iter(|| {
            next = (next + 1) % (2 * batches.len());
            let texture = if next % 2 == 0 { &texture } else { &bump };
            run_batch(texture, &settings, &batches[next / 2], &mut out, &cache)
        })
    });
    group.finish();
}

/// A daemon on its own runtime and thread, for the round-trip case.
fn daemon() -> String {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    listener.set_nonblocking(true).unwrap();
    let addr = listener.local_addr().unwrap();
    std::thread::spawn(move || {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .enable_all()
            .build()
            .unwrap();
        runtime.block_on(async move {
            let listener = tokio::net::TcpListener::from_std(listener).unwrap();
            let mut config = vtexd::Config::new(vtexd::config::BUNDLED_TEXTURES);
            config.max_level = 22;
            vtexd::run(listener, config, std::future::pending())
                .await
                .unwrap();
        });
    });
    format!("http://{addr}")
}

fn l1_miss(c: &mut Criterion) {
    let endpoint = daemon();
    // An L1 too small to keep anything: every grid misses and fetches its tile.
    let client = Client::connect(Options {
        endpoint: Some(endpoint),
        deadline: Duration::from_secs(60),
        cache_bytes: 1,
        ..Options::default()
    })
    .unwrap();
    let texture = client.bind("world-110m.svgz", None, None).unwrap();
    let quads = grid(&texture.layout, 6, 800.5, 810.25, 1.0, 1.0);
    let mut out = vec![[0.0f32; 4]; quads.len()];
    // Warm the daemon's cache: the bench measures the round trip, not rasterising.
    client
        .lookup_into(&texture, Filter::Bilinear, &quads, &mut out)
        .unwrap();
    let mut group = c.benchmark_group("l1_miss_grid_of_256");
    group.throughput(Throughput::Elements(256));
    group.bench_function("bilinear_one_get_tiles", |b| {
        b.iter(|| {
            client
                .lookup_into(&texture, Filter::Bilinear, black_box(&quads), &mut out)
                .unwrap()
        })
    });
    group.finish();
    let stats = client.stats().unwrap();
    assert_eq!(
        stats.get_tiles_calls, stats.batches,
        "every grid was one round trip"
    );
}

/// What a tile's tables cost once: its texels decoded (which point, bilinear
/// and trilinear lookups read once a tile has served many), and its row
/// integrals (which box lookups read).
fn tile_tables(c: &mut Criterion) {
    let layout = world_layout();
    let texture = Texture::new(1, "t", layout);
    let quads = grid(&layout, 4, 100.5, 100.25, 1.0, 1.0);
    let source = filled_cache(&texture, Filter::Bilinear, &quads[..1]);
    let key = TileKey {
        texture: texture.id,
        level: 4,
        x: 0,
        y: 0,
    };
    let texels = source.get(&key).unwrap().texels.clone();
    let fresh = || Tile::new(key, layout.tile_side(), texels.clone());
    let cache = TileCache::new(u64::MAX);
    let mut group = c.benchmark_group("tile_256x256");
    group.bench_function("decode", |b| {
        b.iter_batched(
            fresh,
            |t| {
                cache.decode(&t);
                t
            },
            criterion::BatchSize::LargeInput,
        )
    });
    group.bench_function("row_integrals", |b| {
        b.iter_batched(
            fresh,
            |t| {
                cache.integrate(&t);
                t
            },
            criterion::BatchSize::LargeInput,
        )
    });
    group.finish();
}

criterion_group!(benches, l1_hits, l1_hits_incoherent, l1_miss, tile_tables);
criterion_main!(benches);
