//! Replaying a stream through a texture system and timing only the texture
//! calls: what a renderer's texture time is.

use std::sync::Arc;
use std::time::{Duration, Instant};

use vtex_client::{Client, Options, Quad, Settings, Texture, batch};

use serde::{Deserialize, Serialize};

use super::camera::camera;
use super::picture::Frame;
use super::stream::{self, Stream};
use crate::bitmap::Bitmap;

/// A texture system: one call per batch.
pub trait Lookups {
    fn lookup(&mut self, quads: &[Quad], out: &mut [[f32; 4]]) -> Result<(), String>;
    /// Its counters now (and the daemon's, where there is one).
    fn counters(&self) -> Counters;
}

/// Counters of a texture system (and of its daemon, where there is one),
/// read before and after a replay; a result holds their difference.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct Counters {
    pub l1_hits: u64,
    pub l1_misses: u64,
    pub get_tiles_calls: u64,
    pub tiles_fetched: u64,
    /// Tile texels received from the daemon (the payload of the messages).
    pub wire_bytes: u64,
    /// As the daemon counted them.
    pub tiles_rasterised: u64,
    /// Of those, rasterised ahead of any request (a prefetching daemon).
    pub tiles_prefetched: u64,
    pub daemon_hits: u64,
    pub daemon_misses: u64,
    pub daemon_raster_micros: u64,
    /// The bitmap's pyramid: time to build it and its texels (not counts:
    /// kept as they are by [`Counters::since`]).
    pub build_seconds: f64,
    pub pyramid_bytes: u64,
}

impl Counters {
    /// What happened between `before` and `self`.
    pub fn since(&self, before: &Counters) -> Counters {
        Counters {
            l1_hits: self.l1_hits - before.l1_hits,
            l1_misses: self.l1_misses - before.l1_misses,
            get_tiles_calls: self.get_tiles_calls - before.get_tiles_calls,
            tiles_fetched: self.tiles_fetched - before.tiles_fetched,
            wire_bytes: self.wire_bytes - before.wire_bytes,
            tiles_rasterised: self.tiles_rasterised - before.tiles_rasterised,
            tiles_prefetched: self.tiles_prefetched - before.tiles_prefetched,
            daemon_hits: self.daemon_hits - before.daemon_hits,
            daemon_misses: self.daemon_misses - before.daemon_misses,
            daemon_raster_micros: self.daemon_raster_micros - before.daemon_raster_micros,
            build_seconds: self.build_seconds,
            pyramid_bytes: self.pyramid_bytes,
        }
    }

    pub fn daemon_raster_seconds(&self) -> f64 {
        self.daemon_raster_micros as f64 / 1e6
    }
}

/// vtex: the client library in this process, tiles from a daemon.
#[derive(Debug)]
pub struct Vector {
    pub client: Client,
    pub texture: Arc<Texture>,
    pub settings: Settings,
}

impl Vector {
    pub fn connect(endpoint: &str, texture: &str, settings: Settings) -> Result<Vector, String> {
        let client = Client::connect(Options {
            endpoint: Some(endpoint.to_owned()),
            // A cold daemon rasterises a batch's tiles before it answers.
            deadline: Duration::from_secs(120),
            // Every tile of the track stays cached, as a render's would.
            cache_bytes: 4 << 30,
            ..Options::default()
        })
        .map_err(|e| e.to_string())?;
        let texture = client
            .bind(texture, None, None)
            .map_err(|e| e.to_string())?;
        Ok(Vector {
            client,
            texture,
            settings,
        })
    }
}

impl Lookups for Vector {
    fn lookup(&mut self, quads: &[Quad], out: &mut [[f32; 4]]) -> Result<(), String> {
        self.client
            .lookup_with(&self.texture, &self.settings, quads, out)
            .map_err(|e| e.to_string())
    }

    fn counters(&self) -> Counters {
        let mine = self.client.stats().unwrap_or_default();
        let daemon = self.client.daemon_stats().unwrap_or_default();
        Counters {
            l1_hits: mine.cache.hits,
            l1_misses: mine.cache.misses,
            get_tiles_calls: mine.get_tiles_calls,
            tiles_fetched: mine.tiles_fetched,
            wire_bytes: mine.tiles_fetched * self.texture.layout.tile_bytes() as u64,
            tiles_rasterised: daemon.tiles_rasterised,
            tiles_prefetched: daemon.tiles_prefetched,
            daemon_hits: daemon.cache_hits,
            daemon_misses: daemon.cache_misses,
            daemon_raster_micros: daemon.raster_micros,
            ..Counters::default()
        }
    }
}

/// The bitmap baseline: every tile resident in this process.
#[derive(Debug)]
pub struct InProcessBitmap {
    pub bitmap: Bitmap,
    pub settings: Settings,
}

impl Lookups for InProcessBitmap {
    fn lookup(&mut self, quads: &[Quad], out: &mut [[f32; 4]]) -> Result<(), String> {
        batch::run(
            &self.bitmap.texture,
            &self.settings,
            quads,
            out,
            &self.bitmap.cache,
            |_| {
                Err(vtex_client::Error::Internal(
                    "a bitmap holds every tile".into(),
                ))
            },
        )
        .map(|_| ())
        .map_err(|e| e.to_string())
    }

    fn counters(&self) -> Counters {
        let cache = self.bitmap.cache.stats();
        Counters {
            l1_hits: cache.hits,
            l1_misses: cache.misses,
            build_seconds: self.bitmap.build_time.as_secs_f64(),
            pyramid_bytes: self.bitmap.bytes,
            ..Counters::default()
        }
    }
}

/// What a replay measured.
#[derive(Clone, Debug, Default)]
pub struct Replayed {
    /// Time inside the texture calls, over the whole track.
    pub texture_time: Duration,
    /// Texture time of each frame.
    pub per_frame: Vec<Duration>,
    /// Time spent making the stream (the scene's own work, not texturing).
    pub stream_time: Duration,
    pub lookups: u64,
    pub batches: u64,
}

/// Replays `stream` over a `frames`-frame track on a `width` × `height`
/// screen; `frame_done` gets each shaded frame.
pub fn replay(
    lookups: &mut dyn Lookups,
    which: Stream,
    frames: usize,
    (width, height): (u32, u32),
    mut frame_done: impl FnMut(usize, &Frame),
) -> Result<Replayed, String> {
    let mut done = Replayed::default();
    let mut out = Vec::new();
    for f in 0..frames {
        let started = Instant::now();
        let cam = camera(f, frames, width, height);
        let batches = stream::frame(which, &cam, f);
        done.stream_time += started.elapsed();
        let mut image = Frame::new(width, height);
        let mut frame_time = Duration::ZERO;
        for b in &batches {
            out.clear();
            out.resize(b.quads.len(), [0.0f32; 4]);
            let started = Instant::now();
            lookups.lookup(&b.quads, &mut out)?;
            frame_time += started.elapsed();
            for ((pixel, lambert), value) in b.pixels.iter().zip(&b.lambert).zip(&out) {
                image.shade(*pixel, *value, *lambert);
            }
            done.lookups += b.quads.len() as u64;
            done.batches += 1;
        }
        done.texture_time += frame_time;
        done.per_frame.push(frame_time);
        frame_done(f, &image);
    }
    Ok(done)
}
