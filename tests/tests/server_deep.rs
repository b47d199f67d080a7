//! Deep zoom: at levels 16 to 32, edges land within 1/8 texel of where the
//! file's f64 numbers put them, adjacent tiles agree on their gutters, and
//! nothing vanishes.

use std::path::Path;
use std::sync::Arc;

use vtex_tests::{output_dir, textures_dir, write_png};
use vtexd::raster::rasterise_tile;
use vtexd::store::{Texture, TextureStore};

const EIGHTH: f64 = 0.125;

async fn open(root: &Path, name: &str, max_level: u32) -> Arc<Texture> {
    let mut config = vtexd::Config::new(root);
    config.max_level = max_level;
    TextureStore::new(&config)
        .expect("store over the test's root")
        .open(name, [None, None])
        .await
        .expect("the test's texture opens")
}

fn scratch(name: &str, svg: &str) -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("temporary folder");
    std::fs::write(dir.path().join(name), svg).expect("write the test's SVG");
    dir
}

/// Where a light-to-dark (or dark-to-light) transition lies along one row
/// (`horizontal`) or column of the tile holding texel `(x, y)`, measured as
/// the summed share of the first colour: exact for a straight edge crossing
/// the line once. Returns the measured and the pixel span's texel range.
fn measure(
    texture: &Texture,
    level: u32,
    (x, y): (f64, f64),
    horizontal: bool,
) -> (f64, (f64, f64)) {
    let layout = &texture.layout;
    let t = layout.tile_size() as f64;
    let (tx, ty) = ((x / t).floor() as u64, (y / t).floor() as u64);
    let tile = rasterise_tile(texture, level, tx, ty).expect("tile rasterises");
    let side = layout.tile_side() as usize;
    let (ox, oy) = layout.tile_origin(tx, ty);
    let (line, origin) = if horizontal {
        ((y.floor() as i64 - oy) as usize, ox as f64)
    } else {
        ((x.floor() as i64 - ox) as usize, oy as f64)
    };
    let red = |k: usize| {
        let (c, r) = if horizontal { (k, line) } else { (line, k) };
        tile[(r * side + c) * 4] as f64 / 255.0
    };
    let first_is_light = red(0) > 0.5;
    let sum: f64 = (0..side)
        .map(|k| if first_is_light { red(k) } else { 1.0 - red(k) })
        .sum();
    (origin + sum, (origin, origin + side as f64))
}

/// A near-vertical edge between 1000.123456 (top) and 1000.654321 (bottom) on
/// a 4096 × 2048 canvas: f32 holds these to 6e-5 units, 2^(L−4) texels per
/// unit make that 19 texels at level 24.
#[tokio::test]
async fn edges_stay_within_an_eighth_of_a_texel() {
    let svg = r##"<svg xmlns="http://www.w3.org/2000/svg" width="4096" height="2048" viewBox="0 0 4096 2048">
        <rect width="4096" height="2048" fill="#fff"/>
        <path d="M1000.123456 0 L1000.654321 2048 L4096 2048 L4096 0 Z" fill="#000"/></svg>"##;
    let root = scratch("edge.svg", svg);
    let texture = open(root.path(), "edge.svg", 32).await;
    for level in [16, 20, 24, 28, 32] {
        let s = texture.layout.level_size(level).width as f64 / 4096.0;
        let mut worst: f64 = 0.0;
        for k in 0..8 {
            // Rows at several heights, each through its texel's centre.
            let y_texel = (1024.0 + k as f64 * 100.0) * s;
            let y_centre = y_texel.floor() + 0.5;
            let edge =
                |y_units: f64| (1000.123456 + (1000.654321 - 1000.123456) * y_units / 2048.0) * s;
            let truth = edge(y_centre / s);
            let (measured, (lo, hi)) = measure(&texture, level, (truth, y_centre), true);
            assert!(
                lo + 1.0 < truth && truth < hi - 1.0,
                "the edge lies inside the measured tile"
            );
            worst = worst.max((measured - truth).abs());
        }
        eprintln!("level {level}: edge within {worst:.4} texel of its f64 position");
        assert!(
            worst <= EIGHTH,
            "level {level}: the edge is {worst} texels off"
        );
    }
}

/// A 0.01-unit square at x = 10^6 on a canvas 2^21 units wide, at level 28,
/// where it spans 328 texels.
#[tokio::test]
async fn a_detail_far_from_the_origin_renders_right() {
    let svg = r##"<svg xmlns="http://www.w3.org/2000/svg" width="2097152" height="2097152" viewBox="0 0 2097152 2097152">
        <rect width="2097152" height="2097152" fill="#fff"/>
        <path d="M1000000.003 1000000.003 h0.01 v0.01 h-0.01 z" fill="#000"/></svg>"##;
    let root = scratch("far.svg", svg);
    let texture = open(root.path(), "far.svg", 32).await;
    let level = 28;
    let s = texture.layout.level_size(level).width as f64 / 2097152.0;
    let (lo, hi) = (1000000.003 * s, 1000000.013 * s);
    assert!(
        hi - lo > 256.0,
        "the square spans more than a tile ({} texels)",
        hi - lo
    );
    let middle = ((lo + hi) / 2.0).floor() + 0.5;
    for (edge, horizontal) in [(lo, true), (hi, true), (lo, false), (hi, false)] {
        let at = if horizontal {
            (edge, middle)
        } else {
            (middle, edge)
        };
        let (measured, _) = measure(&texture, level, at, horizontal);
        assert!(
            (measured - edge).abs() <= EIGHTH,
            "edge at {edge}: measured {measured}"
        );
    }
    // The whole square: dark inside, light outside, one tile at its centre.
    let t = texture.layout.tile_size() as f64;
    let (tx, ty) = ((middle / t) as u64, (middle / t) as u64);
    let tile = rasterise_tile(&texture, level, tx, ty).unwrap();
    let (ox, oy) = texture.layout.tile_origin(tx, ty);
    let side = texture.layout.tile_side() as usize;
    for r in 0..side {
        for c in 0..side {
            let (x, y) = ((ox + c as i64) as f64 + 0.5, (oy + r as i64) as f64 + 0.5);
            let inside = x > lo + 1.0 && x < hi - 1.0 && y > lo + 1.0 && y < hi - 1.0;
            let outside = x < lo - 1.0 || x > hi + 1.0 || y < lo - 1.0 || y > hi + 1.0;
            let v = tile[(r * side + c) * 4];
            assert!(!inside || v == 0, "pixel {c},{r} inside the square is {v}");
            assert!(
                !outside || v == 255,
                "pixel {c},{r} outside the square is {v}"
            );
        }
    }
}

/// Where the Isle of Wight's coast is in the 10m map (lon, lat).
const WIGHT_COAST: (f64, f64) = (-1.2955, 50.5755);

/// A 2×2 block of tiles of the world map at `level` around a place.
fn block(texture: &Texture, level: u32, (lon, lat): (f64, f64)) -> [(u64, u64, Vec<u8>); 4] {
    let (x, y) = texture
        .layout
        .uv_to_texel(level, (lon + 180.0) / 360.0, (90.0 - lat) / 180.0);
    let t = texture.layout.tile_size() as f64;
    let (tx, ty) = ((x / t).round() as u64 - 1, (y / t).round() as u64 - 1);
    [(0, 0), (1, 0), (0, 1), (1, 1)].map(|(i, j)| {
        (
            tx + i,
            ty + j,
            rasterise_tile(texture, level, tx + i, ty + j).expect("tile rasterises"),
        )
    })
}

#[tokio::test]
async fn deep_tiles_of_the_world_map_are_whole_and_agree() {
    let texture = open(&textures_dir(), "world-10m.svgz", 24).await;
    let layout = texture.layout;
    let (t, g, side) = (
        layout.tile_size() as usize,
        layout.gutter() as usize,
        layout.tile_side() as usize,
    );
    for level in [16, 20, 24] {
        let tiles = block(&texture, level, WIGHT_COAST);
        // Nothing vanishes: the ocean and the land cover every texel.
        for (x, y, rgba) in &tiles {
            assert!(
                rgba.chunks(4).all(|p| p[3] == 255),
                "level {level} tile {x},{y} has holes"
            );
        }
        // Gutters hold the neighbours' pixels exactly.
        for (ax, ay, a) in &tiles {
            for (bx, by, b) in &tiles {
                let (dx, dy) = (*bx as i64 - *ax as i64, *by as i64 - *ay as i64);
                if (dx, dy) == (0, 0) {
                    continue;
                }
                for r in 0..side as i64 {
                    for c in 0..side as i64 {
                        let (bc, br) = (c - dx * t as i64, r - dy * t as i64);
                        if (0..side as i64).contains(&bc) && (0..side as i64).contains(&br) {
                            let pa = &a[(r as usize * side + c as usize) * 4..][..4];
                            let pb = &b[(br as usize * side + bc as usize) * 4..][..4];
                            assert_eq!(
                                pa, pb,
                                "level {level}: tile {ax},{ay} pixel {c},{r} vs tile {bx},{by}"
                            );
                        }
                    }
                }
            }
        }
        // Stitched interiors, for people to look at.
        let mut image = vec![0u8; 4 * t * t * 4];
        for (k, (_, _, rgba)) in tiles.iter().enumerate() {
            let (ox, oy) = ((k % 2) * t, (k / 2) * t);
            for row in 0..t {
                image[((oy + row) * 2 * t + ox) * 4..][..t * 4]
                    .copy_from_slice(&rgba[((row + g) * side + g) * 4..][..t * 4]);
            }
        }
        write_png(
            &output_dir().join(format!("wight-10m-level{level}.png")),
            2 * t as u32,
            2 * t as u32,
            &image,
        );
    }
    // Open ocean (away from the 10° graticule) at the deepest level, drawn.
    let (x, y) = layout.uv_to_texel(24, (180.0 - 125.3) / 360.0, (90.0 + 37.7) / 180.0);
    let centre =
        rasterise_tile(&texture, 24, (x / t as f64) as u64, (y / t as f64) as u64).unwrap();
    assert!(
        centre.chunks(4).all(|p| p == [0xa9, 0xcf, 0xe8, 255]),
        "ocean at level 24"
    );
}

/// `vector-effect="non-scaling-stroke"`: the width is texels of the level
/// being drawn, at every level; a plain stroke scales with the level.
#[tokio::test]
async fn non_scaling_strokes_keep_their_width_in_texels() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("svg");
    let texture = open(&root, "non-scaling.svg", 24).await;
    for level in [0, 4, 12, 20] {
        let s = texture.layout.level_size(level).width as f64 / 256.0;
        // The darkness summed across a row is the stroke's width in texels.
        let width_at = |x_units: f64, half_window: f64| {
            let x = x_units * s;
            let t = texture.layout.tile_size() as f64;
            let tx = (x / t) as u64;
            let tile = rasterise_tile(&texture, level, tx, 0).unwrap();
            let side = texture.layout.tile_side() as usize;
            let row = texture.layout.gutter() as usize + 7;
            let ox = texture.layout.tile_origin(tx, 0).0 as f64;
            (0..side)
                .filter(|&c| (ox + c as f64 + 0.5 - x).abs() < half_window)
                .map(|c| 1.0 - tile[(row * side + c) * 4] as f64 / 255.0)
                .sum::<f64>()
        };
        let (fixed, scaled) = (width_at(100.5, 8.0), width_at(180.5, 2.0 * s + 8.0));
        eprintln!(
            "level {level}: non-scaling {fixed:.3} texels, scaling {scaled:.3} (expected 2 and {})",
            2.0 * s
        );
        assert!(
            (fixed - 2.0).abs() < 0.05,
            "level {level}: non-scaling stroke is {fixed} texels"
        );
        if 2.0 * s < 200.0 {
            assert!(
                (scaled - 2.0 * s).abs() < 0.05 * s.max(1.0),
                "level {level}: scaling stroke is {scaled} texels"
            );
        }
    }
}

/// Stripes a quarter texel wide, black and white: the plain tile blends
/// their anti-aliased edges in sRGB, the supersampled one averages light, so
/// its texels are half light (sRGB code 188), not the encoded mean (128).
#[tokio::test]
async fn supersampled_tiles_average_sub_texel_detail_in_linear_light() {
    let mut svg = String::from(
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="256" height="256" data-vtex-wrap="clamp clamp"><rect width="256" height="256" fill="#fff"/>"##,
    );
    for i in 0..512 {
        svg.push_str(&format!(
            r##"<rect x="{}" y="0" width="0.25" height="256" fill="#000"/>"##,
            i as f64 * 0.5
        ));
    }
    svg.push_str("</svg>");
    let dir = scratch("stripes.svg", &svg);
    let texture = open(dir.path(), "stripes.svg", 4).await;
    let side = texture.layout.tile_side() as usize;
    let centre = |tile: &[u8]| {
        let at = ((side / 2) * side + side / 2) * 4;
        tile[at]
    };
    let plain = rasterise_tile(&texture, 0, 0, 0).unwrap();
    let fine = vtexd::raster::rasterise_tile_supersampled(&texture, 0, 0, 0, 2).unwrap();
    let code = centre(&fine);
    assert!((186..=190).contains(&code), "supersampled: {code}");
    // Away from the edges of the canvas, every texel is the same half light.
    let g = texture.layout.gutter() as usize;
    for j in g + 2..side - g - 2 {
        for i in g + 2..side - g - 2 {
            let at = (j * side + i) * 4;
            assert_eq!(fine[at], code, "texel {i},{j}");
            assert_eq!(fine[at + 3], 255);
        }
    }
    let plain = centre(&plain);
    assert!(
        plain < 150,
        "the plain tile averages encoded values: {plain}"
    );
}
