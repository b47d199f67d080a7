//! Fetches a block of tiles from a running vtexd and stitches their interiors
//! into one PNG, to look at what the daemon serves.
//!
//! cargo run --release --example fetch_tiles -- [ENDPOINT] NAME LEVEL X Y COLUMNS ROWS OUT.png
//! e.g. cargo run --release --example fetch_tiles -- world-10m.svgz 6 30 10 4 3 europe.png

use std::error::Error;

use futures::StreamExt;
use vtex_proto::pb::{self, texture_service_client::TextureServiceClient};
use vtex_proto::tiling::TileKey;

#[tokio::main]
async fn main() -> Result<(), Box<dyn Error>> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let endpoint = if args.first().is_some_and(|a| a.starts_with("http")) {
        args.remove(0)
    } else {
        "http://127.0.0.1:7878".to_owned()
    };
    let [name, level, x0, y0, columns, rows, out] = <[String; 7]>::try_from(args)
        .map_err(|_| "usage: fetch_tiles [ENDPOINT] NAME LEVEL X Y COLUMNS ROWS OUT.png")?;
    let (level, x0, y0): (u32, u64, u64) = (level.parse()?, x0.parse()?, y0.parse()?);
    let (columns, rows): (u64, u64) = (columns.parse()?, rows.parse()?);

    let mut client = TextureServiceClient::connect(endpoint).await?;
    let info = client
        .open(pb::OpenRequest {
            name,
            ..Default::default()
        })
        .await?
        .into_inner();
    let layout = info.layout()?;
    let keys: Vec<pb::TileKey> = (0..rows)
        .flat_map(|j| (0..columns).map(move |i| (i, j)))
        .map(|(i, j)| {
            TileKey {
                texture: info.texture_id,
                level,
                x: x0 + i,
                y: y0 + j,
            }
            .into()
        })
        .collect();
    let started = std::time::Instant::now();
    let mut stream = client
        .get_tiles(pb::GetTilesRequest { keys })
        .await?
        .into_inner();

    let (t, g, side) = (
        layout.tile_size() as usize,
        layout.gutter() as usize,
        layout.tile_side() as usize,
    );
    let (width, height) = (columns as usize * t, rows as usize * t);
    let mut image = vec![0u8; width * height * 4];
    let mut received = 0;
    while let Some(tile) = stream.next().await {
        let tile = tile?;
        let key = tile.key.ok_or("tile without key")?;
        let (ox, oy) = ((key.x - x0) as usize * t, (key.y - y0) as usize * t);
        for row in 0..t {
            let src = &tile.rgba[((row + g) * side + g) * 4..][..t * 4];
            image[((oy + row) * width + ox) * 4..][..t * 4].copy_from_slice(src);
        }
        received += 1;
    }
    let size = tiny_skia::IntSize::from_wh(width as u32, height as u32).ok_or("empty block")?;
    tiny_skia::Pixmap::from_vec(image, size)
        .ok_or("image size")?
        .save_png(&out)?;
    eprintln!(
        "{received} tiles of level {level} in {:.2?} -> {out}",
        started.elapsed()
    );
    Ok(())
}
