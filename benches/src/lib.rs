//! Support code of the benchmarks: the bundled textures and places on the map.
#![forbid(unsafe_code)]

pub mod bitmap;
pub mod globe;
pub mod oiio;
pub mod plot;

use std::sync::Arc;

use vtex_proto::tiling::Layout;
use vtexd::store::{Texture, TextureStore};

/// (longitude, latitude) of the Isle of Wight, the end of the sketch's zoom.
pub const ISLE_OF_WIGHT: (f64, f64) = (-1.3, 50.67);
/// (longitude, latitude) in the South Pacific, far from any coast.
pub const OPEN_OCEAN: (f64, f64) = (-130.0, -40.0);

/// Opens a bundled texture with the daemon's default settings.
pub fn open_texture(name: &str) -> Arc<Texture> {
    open_texture_in(std::path::Path::new(vtexd::config::BUNDLED_TEXTURES), name)
}

/// Opens a texture of a texture root with the daemon's default settings.
pub fn open_texture_in(root: &std::path::Path, name: &str) -> Arc<Texture> {
    let config = vtexd::Config::new(root);
    let store = TextureStore::new(&config).expect("bundled textures");
    let runtime = tokio::runtime::Builder::new_current_thread()
        .build()
        .expect("runtime");
    runtime
        .block_on(store.open(name, [None, None]))
        .expect("open bundled texture")
}

/// The tile of `level` holding a place of the equirectangular world map.
pub fn tile_at(layout: &Layout, level: u32, (lon, lat): (f64, f64)) -> (u64, u64) {
    let (u, v) = ((lon + 180.0) / 360.0, (90.0 - lat) / 180.0);
    let (x, y) = layout.uv_to_texel(level, u, v);
    let t = layout.tile_size() as f64;
    ((x / t) as u64, (y / t) as u64)
}
