//! Golden tests of the scene rasteriser: at low levels, where resvg with a
//! transform is exact, every tile equals resvg's within 2/255 per channel
//! away from anti-aliased edges (pixels around which neither image varies by
//! more than 2/255 per channel over 3×3). On edges the two differ by design
//! (strokes thinner than a texel drawn as a faded one-texel band rather than
//! tiny-skia's hairline, polylines thinned to 1/16 texel): the share of edge
//! pixels off by more than the tolerance is bounded loosely and reported.
//! Failures write got/want/diff PNGs to target/test-output.

use std::path::Path;

use vtex_tests::{Golden, golden, textures_dir};
use vtexd::raster::{Renderer, rasterise_tile_with};
use vtexd::store::TextureStore;

const FLAT_TOLERANCE: u8 = 2;

/// Compares every tile of `levels`; returns the summary over all of them.
async fn compare(root: &Path, name: &str, levels: std::ops::RangeInclusive<u32>) -> Golden {
    let store = TextureStore::new(&vtexd::Config::new(root)).expect("store over the textures");
    let texture = store
        .open(name, [None, None])
        .await
        .expect("the texture opens");
    let side = texture.layout.tile_side();
    let mut total = Golden::default();
    for level in levels {
        let (nx, ny) = texture.layout.level_tiles(level);
        for y in 0..ny {
            for x in 0..nx {
                let got = rasterise_tile_with(Renderer::Scene, &texture, level, x, y)
                    .expect("the scene renderer rasterises the tile");
                let want = rasterise_tile_with(Renderer::Resvg, &texture, level, x, y)
                    .expect("resvg rasterises the tile");
                let tag = format!("golden-{}-L{level}-{x}-{y}", name.replace('.', "_"));
                let g = golden(&tag, side, side, &got, &want, FLAT_TOLERANCE);
                assert!(
                    g.max_flat <= FLAT_TOLERANCE,
                    "{name} level {level} tile {x},{y}: {}/255 away from edges ({g:?}); see target/test-output/{tag}-diff.png",
                    g.max_flat
                );
                total.max_flat = total.max_flat.max(g.max_flat);
                total.max_any = total.max_any.max(g.max_any);
                total.flat_pixels += g.flat_pixels;
                total.edge_pixels_over += g.edge_pixels_over;
                total.pixels += g.pixels;
            }
        }
    }
    eprintln!(
        "{name}: {} px, {:.1}% away from edges, max {}/255 there; {:.2}% of all pixels are edge pixels off by more than {FLAT_TOLERANCE}/255, max {}/255",
        total.pixels,
        100.0 * total.flat_pixels as f64 / total.pixels as f64,
        total.max_flat,
        100.0 * total.edge_pixels_over as f64 / total.pixels as f64,
        total.max_any
    );
    assert!(
        total.flat_pixels * 2 > total.pixels,
        "{name}: most pixels are away from edges"
    );
    total
}

fn corpus() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("svg")
}

#[tokio::test]
async fn world_map_matches_resvg_at_low_levels() {
    compare(&textures_dir(), "world-50m.svgz", 0..=3).await;
}

#[tokio::test]
async fn fills_match_resvg() {
    compare(&corpus(), "fills.svg", 0..=2).await;
}

#[tokio::test]
async fn strokes_match_resvg() {
    compare(&corpus(), "strokes.svg", 0..=2).await;
}

#[tokio::test]
async fn gradients_match_resvg() {
    compare(&corpus(), "gradients.svg", 0..=2).await;
}

#[tokio::test]
async fn opacity_matches_resvg() {
    compare(&corpus(), "opacity.svg", 0..=2).await;
}

#[tokio::test]
async fn transforms_match_resvg() {
    compare(&corpus(), "transforms.svg", 0..=2).await;
}

#[tokio::test]
async fn clip_paths_masks_and_patterns_match_resvg() {
    compare(&corpus(), "clip-mask.svg", 0..=2).await;
}

/// Text is set in the bundled font and converted to paths, whatever family
/// it names and whatever fonts the machine has.
#[tokio::test]
async fn text_matches_resvg() {
    let report = compare(&corpus(), "text.svg", 0..=2).await;
    // Text is drawn at all: a blank rendering would be all white.
    let store = TextureStore::new(&vtexd::Config::new(corpus())).unwrap();
    let texture = store.open("text.svg", [None, None]).await.unwrap();
    let tile = rasterise_tile_with(Renderer::Scene, &texture, 1, 0, 0).unwrap();
    let side = texture.layout.tile_side();
    vtex_tests::write_png(
        &vtex_tests::output_dir().join("text-level1-tile0-0.png"),
        side,
        side,
        &tile,
    );
    let dark = tile.chunks(4).filter(|p| p[0] < 128).count();
    assert!(dark > 2000, "text drawn ({dark} dark pixels); {report:?}");
}
