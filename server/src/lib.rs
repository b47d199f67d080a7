//! vtexd, the vtex daemon: holds SVG textures and one rasterised tile cache
//! shared by every renderer process that talks to it.
//!
//! Layout, one job per file:
//! - [`config`]: settings and the command line.
//! - [`store`]: texture names → parsed SVG trees with content-derived ids.
//! - [`scene`]: a texture's geometry in f64 with a spatial index, built once;
//!   [`source`] recovers the file's own f64 numbers that usvg holds in f32.
//! - [`geom`], [`draw`]: clipping to a tile in f64, and drawing with tiny-skia.
//! - [`raster`]: one tile of one level → premultiplied RGBA8, with wrapped gutters.
//! - [`cache`]: the shared tile cache (budget, CLOCK eviction, single-flight).
//! - [`service`]: the gRPC `TextureService`; errors become `Status` there.
//! - counters: [`stats`].
//!
//! `main` parses options and calls [`run`], which tests call too.
#![forbid(unsafe_code)]

pub mod cache;
pub mod config;
pub mod draw;
pub mod geom;
pub mod raster;
pub mod scene;
pub mod service;
pub mod source;
pub mod stats;
pub mod store;

use std::future::Future;
use std::sync::Arc;

pub use config::Config;
use tokio::net::TcpListener;
use vtex_proto::pb::texture_service_server::TextureServiceServer;
use vtex_proto::tiling::{Layout, WrapMode};

/// Why the daemon could not start or stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum ServerError {
    #[error("invalid settings: {0}")]
    Config(String),
    #[error(transparent)]
    Io(#[from] std::io::Error),
    #[error("gRPC transport: {0}")]
    Transport(#[from] tonic::transport::Error),
}

/// Accepted connections with Nagle's algorithm off: a tile request is small
/// and waits for its answer, and batching it costs tens of milliseconds.
fn incoming(
    listener: TcpListener,
) -> impl futures::Stream<Item = std::io::Result<tokio::net::TcpStream>> {
    use futures::StreamExt;
    tokio_stream::wrappers::TcpListenerStream::new(listener).map(|stream| {
        let stream = stream?;
        stream.set_nodelay(true)?;
        Ok(stream)
    })
}

/// Serves `TextureService` on `listener` until `shutdown` completes, then
/// finishes the requests in progress and returns.
pub async fn run(
    listener: TcpListener,
    config: Config,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> Result<(), ServerError> {
    Layout::new(
        1.0,
        1.0,
        config.tile_size,
        config.gutter,
        config.max_level,
        [WrapMode::Clamp; 2],
    )
    .map_err(|e| ServerError::Config(e.to_string()))?;
    if config.raster_threads == 0 {
        return Err(ServerError::Config(
            "raster threads must be at least 1".into(),
        ));
    }
    let store = Arc::new(store::TextureStore::new(&config)?);
    let stats = Arc::new(stats::Stats::default());
    let cache = Arc::new(
        cache::TileCache::new(config.cache_bytes, config.raster_threads, stats.clone())
            .prefetching_finer(config.prefetch_finer),
    );
    let service = service::TextureService::new(store.clone(), cache, stats);
    tracing::info!(
        address = %listener.local_addr()?,
        textures = %store.root().display(),
        cache_mib = config.cache_bytes >> 20,
        max_level = config.max_level,
        raster_threads = config.raster_threads,
        "vtexd serving"
    );
    tonic::transport::Server::builder()
        .add_service(TextureServiceServer::new(service))
        .serve_with_incoming_shutdown(incoming(listener), shutdown)
        .await?;
    tracing::info!("vtexd stopped");
    Ok(())
}
