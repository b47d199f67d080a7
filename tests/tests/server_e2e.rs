//! The daemon end to end: in-process on port 0, driven over gRPC.

use std::path::Path;
use std::sync::Arc;

use futures::StreamExt;
use tonic::Code;
use vtex_proto::pb::{self, texture_service_client::TextureServiceClient};
use vtex_proto::tiling::TileKey;
use vtex_tests::{Daemon, compare_rgba, output_dir, textures_dir, write_png};

type Client = TextureServiceClient<tonic::transport::Channel>;

async fn open(client: &mut Client, name: &str) -> Result<pb::TextureInfo, tonic::Status> {
    client
        .open(pb::OpenRequest {
            name: name.into(),
            ..Default::default()
        })
        .await
        .map(|r| r.into_inner())
}

/// Fetches tiles in one request; returns them in the order of `keys`.
async fn get_tiles(client: &mut Client, keys: &[TileKey]) -> Result<Vec<pb::Tile>, tonic::Status> {
    let request = pb::GetTilesRequest {
        keys: keys.iter().map(|&k| k.into()).collect(),
    };
    let mut stream = client.get_tiles(request).await?.into_inner();
    let mut tiles = Vec::new();
    while let Some(tile) = stream.next().await {
        tiles.push(tile?);
    }
    let position = |t: &pb::Tile| {
        keys.iter()
            .position(|k| Some(pb::TileKey::from(*k)) == t.key)
            .expect("every tile streamed back was asked for")
    };
    tiles.sort_by_key(position);
    Ok(tiles)
}

async fn stats(client: &mut Client) -> pb::StatsReply {
    client
        .stats(pb::StatsRequest {})
        .await
        .expect("Stats answers")
        .into_inner()
}

fn pixel(tile: &pb::Tile, side: usize, col: usize, row: usize) -> &[u8] {
    &tile.rgba[(row * side + col) * 4..][..4]
}

fn key(info: &pb::TextureInfo, level: u32, x: u64, y: u64) -> TileKey {
    TileKey {
        texture: info.texture_id,
        level,
        x,
        y,
    }
}

/// A folder of textures for one test, removed when dropped.
fn scratch_root(files: &[(&str, &str)]) -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("temporary folder");
    for (name, content) in files {
        let path = dir.path().join(name);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).expect("create the test's folders");
        }
        std::fs::write(path, content).expect("write the test's file");
    }
    dir
}

fn solid_svg(colour: &str) -> String {
    format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="100" height="100" viewBox="0 0 100 100"><rect width="100" height="100" fill="{colour}"/></svg>"#
    )
}

#[tokio::test]
async fn opens_the_bundled_world_map() {
    let daemon = Daemon::start(vtexd::Config::new(textures_dir())).await;
    let mut client = daemon.client().await;
    let info = open(&mut client, "world-110m.svgz").await.unwrap();
    assert_eq!((info.width, info.height), (4096.0, 2048.0));
    assert_eq!((info.tile_size, info.gutter, info.max_level), (256, 4, 24));
    assert_eq!(
        info.wrap_u(),
        pb::Wrap::Periodic,
        "the world wraps around in u"
    );
    assert_eq!(info.wrap_v(), pb::Wrap::Clamp, "and clamps at the poles");
    assert_eq!(info.format(), pb::PixelFormat::Rgba8PremultipliedSrgb);
    assert!(info.file_bytes > 50_000);
    let layout = info.layout().unwrap();
    assert_eq!(layout.level_tiles(3), (8, 4));
    // Opening again is cheap and gives the same id; an override gives another.
    assert_eq!(
        open(&mut client, "world-110m.svgz")
            .await
            .unwrap()
            .texture_id,
        info.texture_id
    );
    let clamped = client
        .open(pb::OpenRequest {
            name: "world-110m.svgz".into(),
            wrap_u: pb::Wrap::Clamp.into(),
            ..Default::default()
        })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(clamped.wrap_u(), pb::Wrap::Clamp);
    assert_ne!(clamped.texture_id, info.texture_id);
    daemon.stop().await.unwrap();
}

/// Tolerance against one render of a larger area. tiny-skia clips an edge
/// that leaves the pixmap in f32 at the pixmap's border, so a long edge can
/// land on a neighbouring 8-bit coverage step in a pixmap of another size:
/// measured on the 50m map at level 3, 1/255 on 0.07% of the bytes, all on
/// long graticule strokes. Tiles (all one size) agree with each other exactly.
const MAX_STEP: u8 = 1;
const MAX_DIFFERING: f64 = 0.002;

/// Four tiles of a level stitch into one rasterisation of their area, and
/// every tile's gutter holds its neighbours' pixels — across the antimeridian
/// too, where the periodic wrap joins the map's two ends.
#[tokio::test]
async fn tiles_stitch_and_gutters_match_neighbours() {
    let config = vtexd::Config::new(textures_dir());
    let daemon = Daemon::start(config.clone()).await;
    let mut client = daemon.client().await;
    let info = open(&mut client, "world-50m.svgz").await.unwrap();
    let layout = info.layout().unwrap();
    let (t, g, side) = (
        layout.tile_size() as usize,
        layout.gutter() as usize,
        layout.tile_side() as usize,
    );
    let level = 3; // 2048 x 1024 texels, 8 x 4 tiles
    let block = [(2, 1), (3, 1), (2, 2), (3, 2)];
    let keys: Vec<_> = block
        .iter()
        .map(|&(x, y)| key(&info, level, x, y))
        .collect();
    let tiles = get_tiles(&mut client, &keys).await.unwrap();
    assert_eq!(tiles.len(), 4);
    for tile in &tiles {
        assert_eq!(tile.side as usize, side);
        assert_eq!(tile.rgba.len(), side * side * 4);
    }

    // Interiors stitched together, against one render of the same 512² texels.
    let mut stitched = vec![0u8; 4 * t * t * 4];
    for (tile, &(x, y)) in tiles.iter().zip(&block) {
        let (ox, oy) = ((x - 2) as usize * t, (y - 1) as usize * t);
        for row in 0..t {
            let src = &tile.rgba[((row + g) * side + g) * 4..][..t * 4];
            stitched[((oy + row) * 2 * t + ox) * 4..][..t * 4].copy_from_slice(src);
        }
    }
    write_png(
        &output_dir().join("stitched-50m-level3.png"),
        2 * t as u32,
        2 * t as u32,
        &stitched,
    );
    let store = vtexd::store::TextureStore::new(&config).unwrap();
    let texture = store.open("world-50m.svgz", [None, None]).await.unwrap();
    assert_eq!(texture.id, info.texture_id);
    let reference = vtexd::raster::render_region(
        vtexd::raster::Renderer::Scene,
        &texture,
        level,
        (2 * t as u64, t as u64),
        (2 * t as u32, 2 * t as u32),
    )
    .unwrap();
    let (max, differing) = compare_rgba(
        "stitched-50m-level3",
        2 * t as u32,
        2 * t as u32,
        &stitched,
        reference.data(),
    );
    eprintln!(
        "stitched 2x2 vs one render: max step {max}/255, {differing} of {} bytes differ",
        stitched.len()
    );
    assert!(
        max <= MAX_STEP,
        "stitched tiles differ from one render by {max}/255"
    );
    assert!(
        (differing as f64) < MAX_DIFFERING * stitched.len() as f64,
        "{differing} bytes differ"
    );

    // Each tile's gutter holds the pixels of the tile beside it.
    let (mut compared, mut differing, mut max) = (0usize, 0usize, 0u8);
    for (a, &(ax, ay)) in tiles.iter().zip(&block) {
        for (b, &(bx, by)) in tiles.iter().zip(&block) {
            let (dx, dy) = (bx as i64 - ax as i64, by as i64 - ay as i64);
            if (dx, dy) == (0, 0) {
                continue;
            }
            // Pixel (c, r) of a is pixel (c - dx*T, r - dy*T) of b.
            for r in 0..side {
                for c in 0..side {
                    let (bc, br) = (c as i64 - dx * t as i64, r as i64 - dy * t as i64);
                    if (0..side as i64).contains(&bc) && (0..side as i64).contains(&br) {
                        let pa = pixel(a, side, c, r);
                        let pb = pixel(b, side, bc as usize, br as usize);
                        for (x, y) in pa.iter().zip(pb) {
                            let d = x.abs_diff(*y);
                            max = max.max(d);
                            differing += (d > 0) as usize;
                        }
                        compared += 4;
                    }
                }
            }
        }
    }
    eprintln!("gutters vs neighbours: max step {max}/255, {differing} of {compared} bytes differ");
    assert!(
        compared >= 4 * 2 * (2 * g) * side * 4,
        "the overlaps were compared ({compared} bytes)"
    );
    assert_eq!(
        (max, differing),
        (0, 0),
        "gutters differ from their neighbours' pixels"
    );

    // Across the seam: the last column of tiles and the first share texels:
    // tile 7's pixel T+k (k < 2g) is texel 8T - g + k, which is tile 0's pixel k.
    let seam = get_tiles(
        &mut client,
        &[key(&info, level, 7, 1), key(&info, level, 0, 1)],
    )
    .await
    .unwrap();
    let mut max = 0;
    for r in 0..side {
        for k in 0..2 * g {
            let (a, b) = (pixel(&seam[0], side, t + k, r), pixel(&seam[1], side, k, r));
            max = a
                .iter()
                .zip(b)
                .map(|(x, y)| x.abs_diff(*y))
                .max()
                .unwrap()
                .max(max);
        }
    }
    assert_eq!(max, 0, "the tiles beside the antimeridian differ");
    // At the pole the clamp repeats the edge row into the gutter.
    let top = &get_tiles(&mut client, &[key(&info, level, 2, 0)])
        .await
        .unwrap()[0];
    for k in 0..g {
        assert_eq!(
            &top.rgba[k * side * 4..][..side * 4],
            &top.rgba[g * side * 4..][..side * 4]
        );
    }
    daemon.stop().await.unwrap();
}

/// 32 concurrent requests for one missing tile cost one rasterisation.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn concurrent_requests_rasterise_once() {
    let daemon = Daemon::start(vtexd::Config::new(textures_dir())).await;
    let mut client = daemon.client().await;
    let info = open(&mut client, "world-50m.svgz").await.unwrap();
    let wanted = key(&info, 5, 17, 9);
    let barrier = Arc::new(tokio::sync::Barrier::new(32));
    let mut requests = Vec::new();
    for _ in 0..32 {
        let (mut client, barrier) = (daemon.client().await, barrier.clone());
        requests.push(tokio::spawn(async move {
            barrier.wait().await;
            get_tiles(&mut client, &[wanted]).await.unwrap().remove(0)
        }));
    }
    let tiles = futures::future::join_all(requests).await;
    let first = tiles[0].as_ref().unwrap();
    for tile in &tiles {
        assert_eq!(
            tile.as_ref().unwrap().rgba,
            first.rgba,
            "every requester gets the same pixels"
        );
    }
    let s = stats(&mut client).await;
    assert_eq!(s.tiles_rasterised, 1, "{s:?}");
    assert_eq!(s.cache_misses, 1, "{s:?}");
    assert_eq!(s.coalesced_waits + s.cache_hits, 31, "{s:?}");
    assert_eq!(s.in_flight, 0);
}

/// With prefetch on, a request starts the finer tiles under it: asking for
/// one of them next costs no miss, and it holds the same pixels as without
/// prefetch. Off (the default), the same request is a miss.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn prefetch_rasterises_the_finer_tiles_before_they_are_asked_for() {
    let mut results = Vec::new();
    for prefetch in [true, false] {
        let mut config = vtexd::Config::new(textures_dir());
        config.prefetch_finer = prefetch;
        config.raster_threads = 1;
        let daemon = Daemon::start(config).await;
        let mut client = daemon.client().await;
        let info = open(&mut client, "world-110m.svgz").await.unwrap();
        get_tiles(&mut client, &[key(&info, 3, 3, 1)])
            .await
            .unwrap();
        let s = stats(&mut client).await;
        // At least the first candidate is done by now; the daemon may have
        // gone on to the next ones (one at a time, while a permit is free).
        if prefetch {
            assert!(s.tiles_prefetched >= 1, "{s:?}");
        } else {
            assert_eq!(s.tiles_prefetched, 0, "{s:?}");
        }
        // The newest candidate first: the last of the four finer tiles.
        let finer = get_tiles(&mut client, &[key(&info, 4, 7, 3)])
            .await
            .unwrap()
            .remove(0);
        let s = stats(&mut client).await;
        assert_eq!(s.cache_misses, if prefetch { 1 } else { 2 }, "{s:?}");
        if prefetch {
            // Its own finer tiles are queued in turn, the other three too.
            assert!(s.tiles_prefetched >= 2, "{s:?}");
        }
        results.push(finer.rgba);
        daemon.stop().await.unwrap();
    }
    assert_eq!(
        results[0], results[1],
        "prefetched pixels are the same pixels"
    );
}

/// More tiles than the budget holds: all are delivered in one streamed reply
/// larger than gRPC's 4 MiB message limit, and the cache stays in budget.
#[tokio::test]
async fn the_cache_keeps_to_its_budget() {
    let mut config = vtexd::Config::new(textures_dir());
    let tile_bytes = (256 + 2 * 4) * (256 + 2 * 4) * 4;
    config.cache_bytes = 10 * tile_bytes as u64 + 1000;
    let daemon = Daemon::start(config).await;
    let mut client = daemon.client().await;
    let info = open(&mut client, "world-110m.svgz").await.unwrap();
    let keys: Vec<_> = (0..40).map(|i| key(&info, 4, i % 16, i / 16)).collect();
    let tiles = get_tiles(&mut client, &keys).await.unwrap();
    assert_eq!(tiles.len(), 40);
    assert!(tiles.iter().map(|t| t.rgba.len()).sum::<usize>() > 4 << 20);
    let s = stats(&mut client).await;
    assert!(s.resident_bytes <= s.budget_bytes, "{s:?}");
    assert_eq!(s.resident_tiles, 10, "{s:?}");
    assert_eq!(s.evictions, 30, "{s:?}");
    assert_eq!(s.tiles_rasterised, 40);
    // Duplicate keys in one request are served once.
    let again = get_tiles(&mut client, &[keys[39], keys[39], keys[38]])
        .await
        .unwrap();
    assert_eq!(again.len(), 2);
    assert!(
        again.iter().all(|t| t.cached),
        "the latest tiles are resident"
    );
}

#[tokio::test]
async fn names_outside_the_root_are_refused() {
    let outside = scratch_root(&[("secret.svg", &solid_svg("red"))]);
    let root = scratch_root(&[("ok.svg", &solid_svg("green")), ("notes.txt", "hello")]);
    std::os::unix::fs::symlink(
        outside.path().join("secret.svg"),
        root.path().join("link.svg"),
    )
    .unwrap();
    std::os::unix::fs::symlink(outside.path(), root.path().join("linkdir")).unwrap();
    let daemon = Daemon::start(vtexd::Config::new(root.path())).await;
    let mut client = daemon.client().await;
    let secret = outside.path().join("secret.svg");
    let cases = [
        ("../secret.svg", Code::InvalidArgument),
        ("sub/../../secret.svg", Code::InvalidArgument),
        (secret.to_str().unwrap(), Code::InvalidArgument),
        ("", Code::InvalidArgument),
        ("link.svg", Code::PermissionDenied),
        ("linkdir/secret.svg", Code::PermissionDenied),
        ("notes.txt", Code::InvalidArgument),
        ("missing.svg", Code::NotFound),
    ];
    for (name, code) in cases {
        let status = open(&mut client, name).await.unwrap_err();
        assert_eq!(status.code(), code, "{name:?}: {}", status.message());
        assert!(
            status.message().contains("texture"),
            "{name:?}: a clear message: {}",
            status.message()
        );
    }
    // And the daemon keeps serving.
    let info = open(&mut client, "ok.svg").await.unwrap();
    let tile = &get_tiles(&mut client, &[key(&info, 0, 0, 0)])
        .await
        .unwrap()[0];
    assert_eq!(&tile.rgba[..4], &[0, 128, 0, 255]);
}

#[tokio::test]
async fn malformed_and_hostile_files_are_refused() {
    let mut bomb = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
    std::io::Write::write_all(&mut bomb, &vec![b' '; 3 << 20]).unwrap();
    let root = scratch_root(&[
        ("good.svg", &solid_svg("blue")),
        (
            "broken.svg",
            "<svg xmlns=\"http://www.w3.org/2000/svg\"><rect></svg>",
        ),
        ("not-svg.svg", "<html><body>hello</body></html>"),
        (
            "bad-wrap.svg",
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="1" height="1" data-vtex-wrap="mirror"/>"#,
        ),
        (
            "escape.svg",
            r#"<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink" width="10" height="10"><image width="10" height="10" xlink:href="/etc/passwd"/></svg>"#,
        ),
    ]);
    std::fs::write(root.path().join("bomb.svgz"), bomb.finish().unwrap()).unwrap();
    std::fs::write(root.path().join("binary.svgz"), b"\x1f\x8bgarbage").unwrap();
    let mut config = vtexd::Config::new(root.path());
    config.max_file_bytes = 1 << 20;
    let daemon = Daemon::start(config).await;
    let mut client = daemon.client().await;
    for (name, code, says) in [
        ("broken.svg", Code::InvalidArgument, "not valid SVG"),
        ("not-svg.svg", Code::InvalidArgument, "not valid SVG"),
        ("binary.svgz", Code::InvalidArgument, "gzip"),
        ("bad-wrap.svg", Code::InvalidArgument, "data-vtex-wrap"),
        ("bomb.svgz", Code::ResourceExhausted, "limit"),
    ] {
        let status = open(&mut client, name).await.unwrap_err();
        assert_eq!(status.code(), code, "{name}: {}", status.message());
        assert!(
            status.message().contains(says),
            "{name}: {}",
            status.message()
        );
    }
    // The parser's own reason reaches the client.
    let broken = open(&mut client, "broken.svg").await.unwrap_err();
    assert!(broken.message().contains("rect"), "{}", broken.message());
    // An image referencing a file outside the root renders as nothing.
    let escape = open(&mut client, "escape.svg").await.unwrap();
    let tile = &get_tiles(&mut client, &[key(&escape, 0, 0, 0)])
        .await
        .unwrap()[0];
    assert!(tile.rgba.iter().all(|&b| b == 0));
    // Bad keys: unknown texture, level past the deepest, tile past the edge.
    let good = open(&mut client, "good.svg").await.unwrap();
    for (bad, code) in [
        (
            TileKey {
                texture: good.texture_id ^ 1,
                level: 0,
                x: 0,
                y: 0,
            },
            Code::NotFound,
        ),
        (key(&good, 25, 0, 0), Code::OutOfRange),
        (key(&good, 2, 4, 0), Code::OutOfRange),
        (key(&good, 24, 0, 1 << 24), Code::OutOfRange),
    ] {
        let status = get_tiles(&mut client, &[key(&good, 0, 0, 0), bad])
            .await
            .unwrap_err();
        assert_eq!(status.code(), code, "{bad:?}: {}", status.message());
    }
    let tile = &get_tiles(&mut client, &[key(&good, 0, 0, 0)])
        .await
        .unwrap()[0];
    assert_eq!(
        &tile.rgba[..4],
        &[0, 0, 255, 255],
        "the daemon keeps serving"
    );
    assert_eq!(stats(&mut client).await.raster_errors, 0);
}

#[tokio::test]
async fn a_changed_file_gets_a_new_id() {
    let root = scratch_root(&[("swatch.svg", &solid_svg("red"))]);
    let daemon = Daemon::start(vtexd::Config::new(root.path())).await;
    let mut client = daemon.client().await;
    let before = open(&mut client, "swatch.svg").await.unwrap();
    let red = &get_tiles(&mut client, &[key(&before, 1, 0, 0)])
        .await
        .unwrap()[0];
    assert_eq!(&red.rgba[..4], &[255, 0, 0, 255]);
    replace_file(&root.path().join("swatch.svg"), &solid_svg("blue"));
    let after = open(&mut client, "swatch.svg").await.unwrap();
    assert_ne!(after.texture_id, before.texture_id);
    let blue = &get_tiles(&mut client, &[key(&after, 1, 0, 0)])
        .await
        .unwrap()[0];
    assert_eq!(&blue.rgba[..4], &[0, 0, 255, 255]);
    assert!(!blue.cached);
    // The old id is gone: its cached tiles can never be served again.
    let status = get_tiles(&mut client, &[key(&before, 1, 0, 0)])
        .await
        .unwrap_err();
    assert_eq!(status.code(), Code::NotFound, "{}", status.message());
    // Same bytes written back: the id is content-derived, so the first id returns.
    replace_file(&root.path().join("swatch.svg"), &solid_svg("red"));
    assert_eq!(
        open(&mut client, "swatch.svg").await.unwrap().texture_id,
        before.texture_id
    );
}

/// Writes a file as editors do (a new file renamed over the old), so the
/// change is visible however coarse the file system's timestamps are.
fn replace_file(path: &Path, content: &str) {
    let temporary = path.with_extension("tmp");
    std::fs::write(&temporary, content).expect("write the new file");
    std::fs::rename(&temporary, path).expect("rename it over the old");
}

/// Parts the f64 scene hands to resvg are counted, so a deep tile that
/// needed one is never silently imprecise; the world map needs none.
#[tokio::test]
async fn fallback_draws_are_counted() {
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("svg");
    let daemon = Daemon::start(vtexd::Config::new(&corpus)).await;
    let mut client = daemon.client().await;
    let masked = open(&mut client, "clip-mask.svg").await.unwrap();
    get_tiles(&mut client, &[key(&masked, 0, 0, 0)])
        .await
        .unwrap();
    let after_mask = stats(&mut client).await.fallback_draws;
    assert!(
        after_mask >= 2,
        "the clip path group and the masked group: {after_mask}"
    );
    let plain = open(&mut client, "fills.svg").await.unwrap();
    get_tiles(&mut client, &[key(&plain, 2, 1, 1)])
        .await
        .unwrap();
    assert_eq!(
        stats(&mut client).await.fallback_draws,
        after_mask,
        "plain fills need no fallback"
    );
}
