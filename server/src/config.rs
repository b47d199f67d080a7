//! Daemon settings, and the command line that sets them.

use std::net::SocketAddr;
use std::path::PathBuf;

use vtex_proto::tiling::{self, MAX_LEVEL_LIMIT};

/// The bundled textures of this checkout: the default texture root, so that
/// `cargo run --release` serves the world maps with no set-up.
pub const BUNDLED_TEXTURES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../textures");

/// Everything `run` needs besides the listener.
#[derive(Clone, Debug)]
pub struct Config {
    /// Folder of the SVG textures; requests cannot name anything outside it.
    pub texture_root: PathBuf,
    /// Memory budget of the tile cache, in bytes.
    pub cache_bytes: u64,
    /// Deepest level served.
    pub max_level: u32,
    /// Rasterisations that may run at once, each on a blocking thread.
    pub raster_threads: usize,
    /// Tile side in texels, gutter excluded.
    pub tile_size: u32,
    /// Texels each tile carries from its neighbours on every side.
    pub gutter: u32,
    /// Tiles are rasterised `2^supersample` times finer on each axis and
    /// averaged in linear light (0: drawn at their own level).
    pub supersample: u32,
    /// Largest texture file accepted, in bytes (also the limit after gzip
    /// decompression of an .svgz).
    pub max_file_bytes: u64,
    /// Rasterise the four finer tiles under each requested tile ahead of
    /// any request, while a rasteriser thread is idle (a zooming camera
    /// then finds its next level ready).
    pub prefetch_finer: bool,
}

impl Config {
    /// Defaults for a texture root.
    pub fn new(texture_root: impl Into<PathBuf>) -> Config {
        Config {
            texture_root: texture_root.into(),
            cache_bytes: 1024 << 20,
            max_level: 24,
            raster_threads: std::thread::available_parallelism().map_or(2, |n| n.get()),
            tile_size: tiling::DEFAULT_TILE_SIZE,
            gutter: tiling::DEFAULT_GUTTER,
            supersample: 0,
            max_file_bytes: 256 << 20,
            prefetch_finer: false,
        }
    }
}

/// vtexd: serves rasterised tiles of SVG textures to renderers.
#[derive(Debug, clap::Parser)]
#[command(name = "vtexd", version, about)]
pub struct Args {
    /// Folder of SVG/SVGZ textures [default: the bundled textures/ folder].
    #[arg(long, value_name = "DIR")]
    pub textures: Option<PathBuf>,
    /// Address to listen on (gRPC).
    #[arg(long, default_value = "127.0.0.1:7878")]
    pub listen: SocketAddr,
    /// Memory budget of the shared tile cache, in MiB.
    #[arg(long, default_value_t = 1024)]
    pub cache_mib: u64,
    /// Deepest level served (level L is tile-size * 2^L texels across).
    #[arg(long, default_value_t = 24, value_parser = clap::value_parser!(u32).range(0..=MAX_LEVEL_LIMIT as i64))]
    pub max_level: u32,
    /// Rasteriser threads [default: one per core].
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub raster_threads: Option<u32>,
    /// Tile side in texels, gutter excluded.
    #[arg(long, default_value_t = tiling::DEFAULT_TILE_SIZE, value_parser = clap::value_parser!(u32).range(8..=tiling::MAX_TILE_SIZE as i64))]
    pub tile_size: u32,
    /// Gutter in texels on each side of a tile.
    #[arg(long, default_value_t = tiling::DEFAULT_GUTTER, value_parser = clap::value_parser!(u32).range(0..=64))]
    pub gutter: u32,
    /// Anti-alias tiles in linear light: rasterise 2^N times finer on each
    /// axis and average (about 4^N times the raster time; 0: off).
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u32).range(0..=crate::raster::MAX_SUPERSAMPLE_LOG2 as i64))]
    pub supersample: u32,
    /// Largest texture file accepted, in MiB (after decompression for .svgz).
    #[arg(long, default_value_t = 256)]
    pub max_file_mib: u64,
    /// Rasterise the finer tiles under requested ones while a rasteriser
    /// thread is idle, ahead of any request.
    #[arg(long)]
    pub prefetch_finer: bool,
}

impl Args {
    pub fn config(&self) -> Config {
        let mut config = Config::new(
            self.textures
                .clone()
                .unwrap_or_else(|| BUNDLED_TEXTURES.into()),
        );
        config.cache_bytes = self.cache_mib.saturating_mul(1 << 20);
        config.max_level = self.max_level;
        if let Some(threads) = self.raster_threads {
            config.raster_threads = threads as usize;
        }
        config.tile_size = self.tile_size;
        config.gutter = self.gutter;
        config.supersample = self.supersample;
        config.max_file_bytes = self.max_file_mib.saturating_mul(1 << 20);
        config.prefetch_finer = self.prefetch_finer;
        config
    }
}
