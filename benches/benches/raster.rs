//! One tile's rasterisation on the 10m world map, at levels 0, 4, 8 and 12,
//! over the Isle of Wight (lon -1.3, lat 50.67) and over open ocean.
//!
//! `cargo bench -p vtex-benches --bench raster`

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use vtex_benches::{ISLE_OF_WIGHT, OPEN_OCEAN, open_texture, tile_at};
use vtexd::raster::rasterise_tile;

fn raster(c: &mut Criterion) {
    let texture = open_texture("world-10m.svgz");
    let mut group = c.benchmark_group("raster_tile_10m");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for (place, lon_lat) in [("isle_of_wight", ISLE_OF_WIGHT), ("open_ocean", OPEN_OCEAN)] {
        for level in [0u32, 4, 8, 12] {
            let (x, y) = tile_at(&texture.layout, level, lon_lat);
            group.bench_with_input(
                BenchmarkId::new(place, level),
                &(level, x, y),
                |b, &(level, x, y)| {
                    b.iter(|| black_box(rasterise_tile(&texture, level, x, y).expect("tile")))
                },
            );
        }
    }
    group.finish();
}

criterion_group!(benches, raster);
criterion_main!(benches);
