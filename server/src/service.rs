//! The gRPC `TextureService`, and the one place where errors become `Status`.

use std::collections::{HashMap, HashSet};
use std::pin::Pin;
use std::sync::Arc;

use futures::stream::{FuturesUnordered, StreamExt};
use tonic::{Request, Response, Status};
use vtex_proto::pb::{self, texture_service_server};
use vtex_proto::tiling::TileKey;

use crate::cache::{TileCache, TileError};
use crate::stats::Stats;
use crate::store::{StoreError, Texture, TextureStore};

/// Most tile keys one `GetTiles` may carry.
pub const MAX_KEYS_PER_REQUEST: usize = 1 << 16;
/// Tiles buffered per stream ahead of a slow reader.
const STREAM_BUFFER: usize = 32;

#[derive(Debug, Clone)]
pub struct TextureService {
    store: Arc<TextureStore>,
    cache: Arc<TileCache>,
    stats: Arc<Stats>,
}

impl TextureService {
    pub fn new(
        store: Arc<TextureStore>,
        cache: Arc<TileCache>,
        stats: Arc<Stats>,
    ) -> TextureService {
        TextureService {
            store,
            cache,
            stats,
        }
    }

    /// Checks every key and resolves its texture before any work starts.
    fn resolve_keys(&self, keys: Vec<pb::TileKey>) -> Result<Vec<(Arc<Texture>, TileKey)>, Status> {
        if keys.len() > MAX_KEYS_PER_REQUEST {
            return Err(Status::invalid_argument(format!(
                "{} tile keys in one request; at most {MAX_KEYS_PER_REQUEST}",
                keys.len()
            )));
        }
        let mut textures: HashMap<u64, Arc<Texture>> = HashMap::new();
        let mut seen = HashSet::with_capacity(keys.len());
        let mut resolved = Vec::with_capacity(keys.len());
        for key in keys {
            let key = TileKey::from(key);
            if !seen.insert(key) {
                continue;
            }
            let texture = match textures.get(&key.texture) {
                Some(t) => t.clone(),
                None => {
                    let t = self.store.get(key.texture)?;
                    textures.insert(key.texture, t.clone());
                    t
                }
            };
            if !texture.layout.contains(&key) {
                let (nx, ny) = texture
                    .layout
                    .level_tiles(key.level.min(texture.layout.max_level()));
                return Err(Status::out_of_range(format!(
                    "tile (level {}, x {}, y {}) of {:?}: levels go to {}, and that level has {nx} x {ny} tiles",
                    key.level,
                    key.x,
                    key.y,
                    texture.name,
                    texture.layout.max_level()
                )));
            }
            resolved.push((texture, key));
        }
        Ok(resolved)
    }
}

type TileStream = Pin<Box<dyn futures::Stream<Item = Result<pb::Tile, Status>> + Send>>;

#[tonic::async_trait]
impl texture_service_server::TextureService for TextureService {
    async fn open(
        &self,
        request: Request<pb::OpenRequest>,
    ) -> Result<Response<pb::TextureInfo>, Status> {
        self.stats.open_calls.inc();
        let request = request.into_inner();
        let wrap = |w: i32| {
            pb::Wrap::try_from(w)
                .map(pb::Wrap::mode)
                .map_err(|_| Status::invalid_argument(format!("unknown wrap mode {w}")))
        };
        let texture = self
            .store
            .open(
                &request.name,
                [wrap(request.wrap_u)?, wrap(request.wrap_v)?],
            )
            .await?;
        let layout = &texture.layout;
        let [wrap_u, wrap_v] = layout.wrap();
        Ok(Response::new(pb::TextureInfo {
            texture_id: texture.id,
            name: texture.name.clone(),
            width: layout.width(),
            height: layout.height(),
            tile_size: layout.tile_size(),
            gutter: layout.gutter(),
            max_level: layout.max_level(),
            wrap_u: pb::Wrap::from(wrap_u).into(),
            wrap_v: pb::Wrap::from(wrap_v).into(),
            format: pb::PixelFormat::Rgba8PremultipliedSrgb.into(),
            file_bytes: texture.file_bytes,
        }))
    }

    type GetTilesStream = TileStream;

    async fn get_tiles(
        &self,
        request: Request<pb::GetTilesRequest>,
    ) -> Result<Response<TileStream>, Status> {
        self.stats.get_tiles_calls.inc();
        let work = self.resolve_keys(request.into_inner().keys)?;
        self.stats.tiles_requested.add(work.len() as u64);
        let (tx, rx) = tokio::sync::mpsc::channel(STREAM_BUFFER);
        let (cache, stats) = (self.cache.clone(), self.stats.clone());
        tokio::spawn(async move {
            // Every tile starts at once (bounded by the rasteriser pool) and is
            // sent the moment it is ready.
            let mut pending: FuturesUnordered<_> = work
                .into_iter()
                .map(|(texture, key)| {
                    let cache = cache.clone();
                    async move {
                        (
                            key,
                            cache.get(&texture, key).await,
                            texture.layout.tile_side(),
                        )
                    }
                })
                .collect();
            while let Some((key, outcome, side)) = pending.next().await {
                let message = outcome
                    .map(|tile| pb::Tile {
                        key: Some(key.into()),
                        side,
                        rgba: tile.rgba,
                        cached: tile.cached,
                    })
                    .map_err(Status::from);
                let failed = message.is_err();
                if tx.send(message).await.is_err() {
                    break; // the client went away; rasterisations already started finish into the cache
                }
                if failed {
                    break;
                }
                stats.tiles_sent.inc();
            }
        });
        Ok(Response::new(Box::pin(
            tokio_stream::wrappers::ReceiverStream::new(rx),
        )))
    }

    async fn stats(
        &self,
        _: Request<pb::StatsRequest>,
    ) -> Result<Response<pb::StatsReply>, Status> {
        let (resident_tiles, resident_bytes) = self.cache.resident();
        Ok(Response::new(pb::StatsReply {
            resident_tiles,
            resident_bytes,
            budget_bytes: self.cache.budget_bytes(),
            textures_loaded: self.store.len() as u64,
            ..self.stats.reply()
        }))
    }
}

impl From<StoreError> for Status {
    fn from(error: StoreError) -> Status {
        let message = error.to_string();
        match error {
            StoreError::BadName(_)
            | StoreError::NotSvg(_)
            | StoreError::Malformed { .. }
            | StoreError::Layout { .. } => Status::invalid_argument(message),
            StoreError::OutsideRoot(_) => Status::permission_denied(message),
            StoreError::NotFound(_) | StoreError::UnknownId(_) => Status::not_found(message),
            StoreError::TooLarge { .. } => Status::resource_exhausted(message),
            StoreError::Io { .. } => Status::unavailable(message),
        }
    }
}

impl From<TileError> for Status {
    fn from(error: TileError) -> Status {
        Status::internal(error.to_string())
    }
}
