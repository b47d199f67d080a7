//! The connection to the daemon. It owns a tokio runtime of its own (the
//! renderer has none), remembers the process that made it, and puts a
//! deadline on every request.
//!
//! tokio is not fork-safe: a runtime inherited by a forked child hangs or
//! corrupts the parent's connection. So every call first checks the process
//! id; in a child it fails with [`Error::Forked`] without touching the
//! runtime, and dropping the client there leaks it instead of shutting down
//! threads that do not exist in the child.

use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

use tonic::transport::{Channel, Endpoint};
use vtex_proto::pb::texture_service_client::TextureServiceClient;
use vtex_proto::pb::{self, PixelFormat};
use vtex_proto::tiling::{Layout, TileKey, WrapMode};

use crate::batch;
use crate::cache::{CacheStats, Tile, TileCache};
use crate::error::{Error, Result};
use crate::filter::{Filter, Settings};
use crate::footprint::{DEFAULT_MAX_ANISOTROPY, Quad};
use crate::pyramid::Pyramid;

/// Where the daemon listens when neither the caller nor `VTEX_SERVER` says.
pub const DEFAULT_ENDPOINT: &str = "http://127.0.0.1:7878";
/// The environment variable naming the daemon's endpoint.
pub const ENDPOINT_VARIABLE: &str = "VTEX_SERVER";
pub const DEFAULT_DEADLINE: Duration = Duration::from_secs(5);
pub const DEFAULT_CACHE_BYTES: u64 = 256 << 20;
/// Largest message accepted from the daemon: a tile of the largest tile size
/// the contract allows, with room to spare.
const MAX_MESSAGE_BYTES: usize = 80 << 20;

/// How to connect.
#[derive(Clone, Debug)]
pub struct Options {
    /// `None`: the `VTEX_SERVER` environment variable, else [`DEFAULT_ENDPOINT`].
    pub endpoint: Option<String>,
    /// Limit on every request (and on connecting); a daemon that is down or
    /// slow gives an error within it.
    pub deadline: Duration,
    /// Budget of the in-process tile cache.
    pub cache_bytes: u64,
    /// Cap on the major/minor ratio of a footprint.
    pub max_anisotropy: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            endpoint: None,
            deadline: DEFAULT_DEADLINE,
            cache_bytes: DEFAULT_CACHE_BYTES,
            max_anisotropy: DEFAULT_MAX_ANISOTROPY,
        }
    }
}

/// The endpoint to use: the given one, else `VTEX_SERVER`, else the default;
/// `host:port` gets an `http://` scheme.
pub fn resolve_endpoint(given: Option<&str>) -> String {
    let from_env = std::env::var(ENDPOINT_VARIABLE).ok();
    let chosen = given
        .filter(|s| !s.trim().is_empty())
        .map(str::to_owned)
        .or(from_env.filter(|s| !s.trim().is_empty()))
        .unwrap_or_else(|| DEFAULT_ENDPOINT.to_owned());
    let chosen = chosen.trim();
    if chosen.contains("://") {
        chosen.to_owned()
    } else {
        format!("http://{chosen}")
    }
}

/// A texture bound on a connection: the daemon's description of it.
#[derive(Debug)]
pub struct Texture {
    /// Which connection bound it (textures are not shared between connections).
    client: u64,
    /// The wrap modes asked for when binding (wire codes), to open it again.
    wraps: (i32, i32),
    pub id: u64,
    pub name: String,
    pub layout: Layout,
    pub(crate) pyramid: Pyramid,
    /// Level 0's size in texels, the unit footprints are measured in.
    pub(crate) level0: (f64, f64),
}

impl Texture {
    /// A texture described by hand, for filtering tiles from elsewhere.
    pub fn new(id: u64, name: impl Into<String>, layout: Layout) -> Texture {
        Texture::bound(0, id, name.into(), layout)
    }

    fn bound(client: u64, id: u64, name: String, layout: Layout) -> Texture {
        let size = layout.level_size(0);
        Texture {
            client,
            wraps: (0, 0),
            id,
            name,
            layout,
            pyramid: Pyramid::new(layout),
            level0: (size.width as f64, size.height as f64),
        }
    }
}

/// Counters of one connection.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ClientStats {
    pub open_calls: u64,
    pub get_tiles_calls: u64,
    pub tiles_fetched: u64,
    pub batches: u64,
    pub lookups: u64,
    /// Lookups whose quad had a NaN or infinite coordinate (answered with
    /// transparent black).
    pub nonfinite_lookups: u64,
    pub cache: CacheStats,
}

#[derive(Debug, Default)]
struct Counters {
    open_calls: AtomicU64,
    get_tiles_calls: AtomicU64,
    tiles_fetched: AtomicU64,
    batches: AtomicU64,
    lookups: AtomicU64,
    nonfinite_lookups: AtomicU64,
}

/// A connection to the daemon; shared by all of a renderer's threads.
#[derive(Debug)]
pub struct Client {
    owner: u32,
    /// `None` only while being dropped.
    inner: Option<Inner>,
}

#[derive(Debug)]
struct Inner {
    id: u64,
    endpoint: String,
    rpc: TextureServiceClient<Channel>,
    deadline_micros: AtomicU64,
    max_anisotropy: f64,
    textures: Mutex<HashMap<(String, i32, i32), Arc<Texture>>>,
    /// Textures replaced after their file changed, kept until the client closes.
    retired: Mutex<Vec<Arc<Texture>>>,
    cache: TileCache,
    counters: Counters,
    // Declared last so it is dropped after the channel that runs on it.
    runtime: tokio::runtime::Runtime,
}

static NEXT_CLIENT: AtomicU64 = AtomicU64::new(1);

impl Client {
    /// Connects (within the deadline) to the daemon.
    pub fn connect(options: Options) -> Result<Client> {
        let endpoint = resolve_endpoint(options.endpoint.as_deref());
        let deadline = options.deadline;
        if deadline.is_zero() {
            return Err(Error::InvalidArgument(
                "the deadline must be positive".into(),
            ));
        }
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .thread_name("vtex-client")
            .enable_all()
            .build()
            .map_err(Error::Runtime)?;
        let target = Endpoint::from_shared(endpoint.clone())
            .map_err(|e| Error::InvalidArgument(format!("endpoint {endpoint:?}: {e}")))?
            .connect_timeout(deadline)
            .tcp_nodelay(true);
        let started = std::time::Instant::now();
        let connected = runtime
            .block_on(async { tokio::time::timeout(deadline, target.connect()).await })
            .map_err(|_| Error::Deadline {
                what: "connect",
                endpoint: endpoint.clone(),
                deadline,
            })
            .and_then(|result| {
                result.map_err(|e| Error::Connect {
                    endpoint: endpoint.clone(),
                    reason: chain(&e),
                })
            });
        let channel = match connected {
            Ok(channel) => channel,
            Err(e) => {
                // A plain drop would wait for a name lookup still running on
                // the blocking pool; wait at most what is left of the deadline.
                runtime.shutdown_timeout(deadline.saturating_sub(started.elapsed()));
                return Err(e);
            }
        };
        let rpc = TextureServiceClient::new(channel).max_decoding_message_size(MAX_MESSAGE_BYTES);
        Ok(Client {
            owner: std::process::id(),
            inner: Some(Inner {
                id: NEXT_CLIENT.fetch_add(1, Ordering::Relaxed),
                endpoint,
                rpc,
                deadline_micros: AtomicU64::new(micros(deadline)),
                max_anisotropy: options.max_anisotropy,
                textures: Mutex::default(),
                retired: Mutex::default(),
                cache: TileCache::new(options.cache_bytes),
                counters: Counters::default(),
                runtime,
            }),
        })
    }

    /// The connection's state, unless this process is a fork of its owner.
    fn inner(&self) -> Result<&Inner> {
        let current = std::process::id();
        if current != self.owner {
            return Err(Error::Forked {
                owner: self.owner,
                current,
            });
        }
        self.inner
            .as_ref()
            .ok_or_else(|| Error::Internal("connection used while closing".into()))
    }

    pub fn endpoint(&self) -> Result<&str> {
        Ok(&self.inner()?.endpoint)
    }

    pub fn deadline(&self) -> Result<Duration> {
        Ok(self.inner()?.deadline())
    }

    /// Changes the deadline of later requests (any thread, any time).
    pub fn set_deadline(&self, deadline: Duration) -> Result<()> {
        if deadline.is_zero() {
            return Err(Error::InvalidArgument(
                "the deadline must be positive".into(),
            ));
        }
        self.inner()?
            .deadline_micros
            .store(micros(deadline), Ordering::Relaxed);
        Ok(())
    }

    /// Binds a texture by name: one `Open` the first time, a map look-up after
    /// (a name stays bound to the same texture for the connection's life).
    /// `None` wrap modes take the texture's own.
    pub fn bind(
        &self,
        name: &str,
        wrap_u: Option<WrapMode>,
        wrap_v: Option<WrapMode>,
    ) -> Result<Arc<Texture>> {
        let inner = self.inner()?;
        let wrap = |w: Option<WrapMode>| w.map_or(pb::Wrap::Unspecified, pb::Wrap::from) as i32;
        let key = (name.to_owned(), wrap(wrap_u), wrap(wrap_v));
        if let Some(found) = lock(&inner.textures).get(&key) {
            return Ok(Arc::clone(found));
        }
        let texture = Arc::new(inner.open(name, (key.1, key.2))?);
        Ok(Arc::clone(
            lock(&inner.textures).entry(key).or_insert(texture),
        ))
    }

    /// Looks up a batch with the filter's default settings (the client's
    /// anisotropy cap, width 1, linear output): one value per quad.
    pub fn lookup_into(
        &self,
        texture: &Texture,
        filter: Filter,
        quads: &[Quad],
        out: &mut [[f32; 4]],
    ) -> Result<()> {
        let settings = Settings {
            max_anisotropy: self.inner()?.max_anisotropy,
            ..Settings::new(filter)
        };
        self.lookup_with(texture, &settings, quads, out)
    }

    /// Looks up a batch: one value per quad (premultiplied RGBA in `[0, 1]`,
    /// linear or encoded as `settings` says; transparent black for a quad
    /// with a non-finite corner). At most one `GetTiles` request, for the
    /// tiles the in-process cache lacks.
    pub fn lookup_with(
        &self,
        texture: &Texture,
        settings: &Settings,
        quads: &[Quad],
        out: &mut [[f32; 4]],
    ) -> Result<()> {
        let inner = self.inner()?;
        if texture.client != inner.id {
            return Err(Error::InvalidArgument(format!(
                "texture {:?} was bound on another connection",
                texture.name
            )));
        }
        if out.len() != quads.len() {
            return Err(Error::InvalidArgument(format!(
                "{} quads but room for {} results",
                quads.len(),
                out.len()
            )));
        }
        let c = &inner.counters;
        c.batches.fetch_add(1, Ordering::Relaxed);
        c.lookups.fetch_add(quads.len() as u64, Ordering::Relaxed);
        let outcome = batch::run(texture, settings, quads, out, &inner.cache, |keys| {
            inner.get_tiles_reopening(texture, keys)
        });
        match outcome {
            Ok(o) => {
                c.nonfinite_lookups
                    .fetch_add(o.nonfinite as u64, Ordering::Relaxed);
                Ok(())
            }
            Err(e) => {
                out.fill([0.0; 4]);
                Err(e)
            }
        }
    }

    /// The client's default cap on anisotropy (from its [`Options`]).
    pub fn max_anisotropy(&self) -> Result<f64> {
        Ok(self.inner()?.max_anisotropy)
    }

    pub fn lookup(
        &self,
        texture: &Texture,
        filter: Filter,
        quads: &[Quad],
    ) -> Result<Vec<[f32; 4]>> {
        let mut out = vec![[0.0; 4]; quads.len()];
        self.lookup_into(texture, filter, quads, &mut out)?;
        Ok(out)
    }

    pub fn stats(&self) -> Result<ClientStats> {
        let inner = self.inner()?;
        let c = &inner.counters;
        let get = |a: &AtomicU64| a.load(Ordering::Relaxed);
        Ok(ClientStats {
            open_calls: get(&c.open_calls),
            get_tiles_calls: get(&c.get_tiles_calls),
            tiles_fetched: get(&c.tiles_fetched),
            batches: get(&c.batches),
            lookups: get(&c.lookups),
            nonfinite_lookups: get(&c.nonfinite_lookups),
            cache: inner.cache.stats(),
        })
    }

    /// The daemon's counters.
    pub fn daemon_stats(&self) -> Result<pb::StatsReply> {
        self.inner()?.call("Stats", |mut rpc, deadline| async move {
            let mut request = tonic::Request::new(pb::StatsRequest {});
            request.set_timeout(deadline);
            rpc.stats(request).await.map(tonic::Response::into_inner)
        })
    }
}

impl Drop for Client {
    fn drop(&mut self) {
        if let Some(inner) = self.inner.take() {
            if std::process::id() == self.owner {
                // Joins the runtime's threads, so the library can be unloaded.
                drop(inner);
            } else {
                // The runtime's threads exist only in the parent.
                std::mem::forget(inner);
            }
        }
    }
}

impl Inner {
    /// One `Open`: the daemon's description of a texture.
    fn open(&self, name: &str, wraps: (i32, i32)) -> Result<Texture> {
        let request = pb::OpenRequest {
            name: name.to_owned(),
            wrap_u: wraps.0,
            wrap_v: wraps.1,
        };
        self.counters.open_calls.fetch_add(1, Ordering::Relaxed);
        let info = self.call("Open", |mut rpc, deadline| async move {
            let mut request = tonic::Request::new(request);
            request.set_timeout(deadline);
            rpc.open(request).await.map(tonic::Response::into_inner)
        })?;
        if info.format != PixelFormat::Rgba8PremultipliedSrgb as i32 {
            return Err(Error::Protocol(format!(
                "texture {name:?} has pixel format {}, not RGBA8 premultiplied sRGB",
                info.format
            )));
        }
        let layout = info
            .layout()
            .map_err(|e| Error::Protocol(format!("texture {name:?}: {e}")))?;
        let mut texture = Texture::bound(self.id, info.texture_id, name.to_owned(), layout);
        texture.wraps = wraps;
        Ok(texture)
    }

    /// `get_tiles`, opening the texture again when the daemon does not know
    /// its id (a restarted daemon has opened nothing yet). If the file has
    /// changed meanwhile, the new texture replaces the old binding and the
    /// batch fails: its tiles would come from different content.
    fn get_tiles_reopening(&self, texture: &Texture, keys: &[TileKey]) -> Result<Vec<Arc<Tile>>> {
        match self.get_tiles(texture, keys) {
            Err(Error::Server {
                code: tonic::Code::NotFound,
                ..
            }) => {
                let fresh = self.open(&texture.name, texture.wraps)?;
                if fresh.id == texture.id {
                    return self.get_tiles(texture, keys);
                }
                let (old, new) = (texture.id, fresh.id);
                let key = (texture.name.clone(), texture.wraps.0, texture.wraps.1);
                if let Some(old) = lock(&self.textures).insert(key, Arc::new(fresh)) {
                    // C callers may still hold the old texture's pointer.
                    lock(&self.retired).push(old);
                }
                Err(Error::Server {
                    what: "GetTiles",
                    endpoint: self.endpoint.clone(),
                    code: tonic::Code::FailedPrecondition,
                    message: format!(
                        "texture {:?} changed on the daemon (id {old:016x} is now {new:016x}); \
                         bind it again",
                        texture.name
                    ),
                })
            }
            other => other,
        }
    }

    fn deadline(&self) -> Duration {
        Duration::from_micros(self.deadline_micros.load(Ordering::Relaxed))
    }

    /// Runs one request on the runtime, from the calling thread, within the deadline.
    fn call<T, F, Fut>(&self, what: &'static str, request: F) -> Result<T>
    where
        F: FnOnce(TextureServiceClient<Channel>, Duration) -> Fut,
        Fut: Future<Output = Result<T, tonic::Status>>,
    {
        let deadline = self.deadline();
        let future = request(self.rpc.clone(), deadline);
        let answer = self
            .runtime
            .block_on(async { tokio::time::timeout(deadline, future).await });
        match answer {
            Err(_) => Err(self.deadline_error(what, deadline)),
            Ok(Err(status)) if is_timeout(&status) => Err(self.deadline_error(what, deadline)),
            Ok(Err(status)) => Err(Error::Server {
                what,
                endpoint: self.endpoint.clone(),
                code: status.code(),
                message: status_message(&status),
            }),
            Ok(Ok(value)) => Ok(value),
        }
    }

    fn deadline_error(&self, what: &'static str, deadline: Duration) -> Error {
        Error::Deadline {
            what,
            endpoint: self.endpoint.clone(),
            deadline,
        }
    }

    /// One `GetTiles` request for `keys`; every tile checked against the layout.
    fn get_tiles(&self, texture: &Texture, keys: &[TileKey]) -> Result<Vec<Arc<Tile>>> {
        self.counters
            .get_tiles_calls
            .fetch_add(1, Ordering::Relaxed);
        let request = pb::GetTilesRequest {
            keys: keys.iter().copied().map(pb::TileKey::from).collect(),
        };
        let received = self.call("GetTiles", |mut rpc, deadline| async move {
            let mut request = tonic::Request::new(request);
            request.set_timeout(deadline);
            let mut stream = rpc.get_tiles(request).await?.into_inner();
            let mut tiles = Vec::new();
            while let Some(tile) = stream.message().await? {
                tiles.push(tile);
            }
            Ok(tiles)
        })?;
        let mut wanted: HashMap<TileKey, Option<Arc<Tile>>> =
            keys.iter().map(|k| (*k, None)).collect();
        let layout = &texture.layout;
        for tile in received {
            let key = TileKey::from(tile.key.unwrap_or_default());
            let Some(slot) = wanted.get_mut(&key) else {
                return Err(Error::Protocol(format!(
                    "sent tile {key:?}, which was not asked for"
                )));
            };
            if tile.side != layout.tile_side() || tile.rgba.len() != layout.tile_bytes() {
                return Err(Error::Protocol(format!(
                    "tile {key:?} is {} texels across with {} bytes; the layout says {} and {}",
                    tile.side,
                    tile.rgba.len(),
                    layout.tile_side(),
                    layout.tile_bytes()
                )));
            }
            *slot = Some(Arc::new(Tile::new(key, tile.side, tile.rgba)));
        }
        let tiles: Vec<Arc<Tile>> = wanted.values().flatten().cloned().collect();
        if tiles.len() != keys.len() {
            return Err(Error::Protocol(format!(
                "sent {} of the {} tiles asked for",
                tiles.len(),
                keys.len()
            )));
        }
        self.counters
            .tiles_fetched
            .fetch_add(tiles.len() as u64, Ordering::Relaxed);
        Ok(tiles)
    }
}

/// tonic reports its own client-side timeout as `Cancelled` with a
/// `TimeoutExpired` cause; the daemon reports one as `DeadlineExceeded`.
fn is_timeout(status: &tonic::Status) -> bool {
    let mut cause = std::error::Error::source(status);
    while let Some(e) = cause {
        if e.is::<tonic::TimeoutExpired>() {
            return true;
        }
        cause = e.source();
    }
    status.code() == tonic::Code::DeadlineExceeded
        || (status.code() == tonic::Code::Cancelled && status.message() == "Timeout expired")
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

fn micros(d: Duration) -> u64 {
    u64::try_from(d.as_micros()).unwrap_or(u64::MAX).max(1)
}

/// An error with its causes, which tonic keeps in the source chain.
fn chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(cause) = source {
        text.push_str(": ");
        text.push_str(&cause.to_string());
        source = cause.source();
    }
    text
}

fn status_message(status: &tonic::Status) -> String {
    match std::error::Error::source(status) {
        Some(cause) if status.message().is_empty() => chain(cause),
        Some(cause) => format!("{}: {}", status.message(), chain(cause)),
        None => status.message().to_owned(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_get_a_scheme() {
        assert_eq!(resolve_endpoint(Some("10.0.0.1:99")), "http://10.0.0.1:99");
        assert_eq!(resolve_endpoint(Some("http://h:1")), "http://h:1");
    }

    #[test]
    fn nobody_listening_is_a_connect_error_within_the_deadline() {
        let port = {
            let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
            l.local_addr().unwrap().port()
        };
        let started = std::time::Instant::now();
        let err = Client::connect(Options {
            endpoint: Some(format!("127.0.0.1:{port}")),
            deadline: Duration::from_millis(500),
            ..Options::default()
        })
        .unwrap_err();
        assert!(started.elapsed() < Duration::from_millis(1500));
        assert_eq!(err.status(), crate::Status::Connect, "{err}");
        assert!(err.to_string().contains(&port.to_string()), "{err}");
    }
}
