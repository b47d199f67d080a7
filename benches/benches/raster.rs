//! One tile's rasterisation on the 10m world map (945k points), over the Isle
//! of Wight (lon -1.3, lat 50.67) and over open ocean, at levels 0 to 24: the
//! scene renderer against plain resvg with a transform, in the same run; and
//! the scene renderer's tiles supersampled 4 × 4 (`vtexd --supersample 2`).
//!
//! `cargo bench -p vtex-benches --bench raster`

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use vtex_benches::{ISLE_OF_WIGHT, OPEN_OCEAN, open_texture, tile_at};
use vtexd::raster::{Renderer, rasterise_tile_supersampled, rasterise_tile_with};

const LEVELS: [u32; 7] = [0, 4, 8, 12, 16, 20, 24];

fn raster(c: &mut Criterion) {
    let texture = open_texture("world-10m.svgz");
    for (renderer, name) in [(Renderer::Scene, "scene"), (Renderer::Resvg, "resvg")] {
        let mut group = c.benchmark_group(format!("raster_10m_{name}"));
        group
            .sample_size(10)
            .warm_up_time(Duration::from_millis(300))
            .measurement_time(Duration::from_secs(2));
        for (place, lon_lat) in [("isle_of_wight", ISLE_OF_WIGHT), ("open_ocean", OPEN_OCEAN)] {
            for level in LEVELS {
                let (x, y) = tile_at(&texture.layout, level, lon_lat);
                group.bench_with_input(
                    BenchmarkId::new(place, level),
                    &(level, x, y),
                    |b, &(level, x, y)| {
                        b.iter(|| {
                            black_box(
                                rasterise_tile_with(renderer, &texture, level, x, y).expect("tile"),
                            )
                        })
                    },
                );
            }
        }
        group.finish();
    }
    // Tiles anti-aliased in linear light (`vtexd --supersample 2`).
    let mut group = c.benchmark_group("raster_10m_scene_supersampled_4x4");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2));
    for level in [4, 8, 16] {
        let (x, y) = tile_at(&texture.layout, level, ISLE_OF_WIGHT);
        group.bench_with_input(
            BenchmarkId::new("isle_of_wight", level),
            &(level, x, y),
            |b, &(level, x, y)| {
                b.iter(|| {
                    black_box(rasterise_tile_supersampled(&texture, level, x, y, 2).expect("tile"))
                })
            },
        );
    }
    group.finish();
}

criterion_group!(benches, raster);
criterion_main!(benches);
