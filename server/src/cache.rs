//! The shared tile cache: one per daemon, for every client.
//!
//! - Single-flight: the first request for a missing tile starts its
//!   rasterisation as a task of its own; every request that arrives while it
//!   runs waits for that result. A requester that goes away does not cancel
//!   the work, and no tile is rasterised twice while it stays cached.
//! - Budget: resident bytes never exceed the budget. Eviction is CLOCK: a hit
//!   sets the tile's reference bit (an atomic store, no lock); the hand, under
//!   the one mutex taken only when a tile is inserted, clears set bits and
//!   evicts the first tile whose bit is clear.
//! - Rasterisation runs on tokio's blocking threads, at most `raster_threads`
//!   at once.
//! - Prefetch (optional): a request for a tile starts the four finer tiles
//!   under it, one at a time and only while a rasteriser permit is free, so
//!   it never delays a requested tile that is not already waiting.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use bytes::Bytes;
use dashmap::DashMap;
use dashmap::mapref::entry::Entry;
use tokio::sync::{OwnedSemaphorePermit, Semaphore, watch};
use vtex_proto::tiling::TileKey;

use crate::raster::{RasterError, rasterise_tile_counting_fallbacks};
use crate::stats::Stats;
use crate::store::Texture;

/// The outcome a waiter receives: the tile's bytes or why there are none.
type Shared = Option<Result<Bytes, TileError>>;

/// Why a tile could not be produced.
#[derive(Clone, Debug, thiserror::Error)]
pub enum TileError {
    #[error(transparent)]
    Raster(#[from] RasterError),
    #[error("the rasteriser failed: {0}")]
    Crashed(String),
}

#[derive(Debug)]
enum Slot {
    Ready(Arc<Resident>),
    Pending(watch::Receiver<Shared>),
}

#[derive(Debug)]
struct Resident {
    rgba: Bytes,
    referenced: AtomicBool,
}

/// The CLOCK ring and the byte count it guards.
#[derive(Debug, Default)]
struct Clock {
    ring: VecDeque<TileKey>,
    resident_bytes: u64,
}

/// A tile as a request receives it.
#[derive(Clone, Debug)]
pub struct Fetched {
    pub rgba: Bytes,
    /// The cache already held it.
    pub cached: bool,
}

/// Tiles worth rasterising before anyone asks, newest last.
#[derive(Debug)]
struct Prefetch {
    /// One prefetch at a time: the rest of the machine is the renderers'.
    permit: Arc<Semaphore>,
    queue: Mutex<VecDeque<(Arc<Texture>, TileKey)>>,
}

/// Prefetch candidates kept; older ones are dropped (the camera moved on).
const PREFETCH_QUEUE: usize = 256;

#[derive(Debug)]
pub struct TileCache {
    budget_bytes: u64,
    slots: DashMap<TileKey, Slot>,
    clock: Mutex<Clock>,
    raster_permits: Arc<Semaphore>,
    prefetch: Option<Prefetch>,
    stats: Arc<Stats>,
}

impl TileCache {
    pub fn new(budget_bytes: u64, raster_threads: usize, stats: Arc<Stats>) -> TileCache {
        TileCache {
            budget_bytes,
            slots: DashMap::new(),
            clock: Mutex::default(),
            raster_permits: Arc::new(Semaphore::new(raster_threads.max(1))),
            prefetch: None,
            stats,
        }
    }

    /// With `on`, requests start the finer tiles under them (see the module doc).
    pub fn prefetching_finer(mut self, on: bool) -> TileCache {
        self.prefetch = on.then(|| Prefetch {
            permit: Arc::new(Semaphore::new(1)),
            queue: Mutex::default(),
        });
        self
    }

    pub fn budget_bytes(&self) -> u64 {
        self.budget_bytes
    }

    /// Resident tiles and their bytes.
    pub fn resident(&self) -> (u64, u64) {
        let clock = self.lock_clock();
        (clock.ring.len() as u64, clock.resident_bytes)
    }

    /// The tile for `key` of `texture`: from the cache, from a rasterisation
    /// already running, or from a new one. Once it is there, the finer tiles
    /// under it are queued for prefetch (when prefetching).
    pub async fn get(
        self: &Arc<Self>,
        texture: &Arc<Texture>,
        key: TileKey,
    ) -> Result<Fetched, TileError> {
        let fetched = self.get_or_rasterise(texture, key).await;
        if fetched.is_ok() {
            self.prefetch_finer(texture, key);
        }
        fetched
    }

    async fn get_or_rasterise(
        self: &Arc<Self>,
        texture: &Arc<Texture>,
        key: TileKey,
    ) -> Result<Fetched, TileError> {
        let mut pending = match self.slots.get(&key).as_deref() {
            Some(Slot::Ready(tile)) => return Ok(self.hit(tile)),
            Some(Slot::Pending(rx)) => {
                self.stats.coalesced_waits.inc();
                rx.clone()
            }
            None => match self.slots.entry(key) {
                // Another request got here between the two lookups.
                Entry::Occupied(slot) => match slot.get() {
                    Slot::Ready(tile) => return Ok(self.hit(tile)),
                    Slot::Pending(rx) => {
                        self.stats.coalesced_waits.inc();
                        rx.clone()
                    }
                },
                Entry::Vacant(slot) => {
                    self.stats.cache_misses.inc();
                    let (tx, rx) = watch::channel(None);
                    slot.insert(Slot::Pending(rx.clone()));
                    tokio::spawn(self.clone().fill(texture.clone(), key, tx, None));
                    rx
                }
            },
        };
        let outcome = pending
            .wait_for(Option::is_some)
            .await
            .map_err(|_| TileError::Crashed("rasterisation task ended without a result".into()))?;
        match outcome.as_ref() {
            Some(Ok(rgba)) => Ok(Fetched {
                rgba: rgba.clone(),
                cached: false,
            }),
            Some(Err(e)) => Err(e.clone()),
            None => unreachable!("wait_for returned on Some"),
        }
    }

    fn hit(&self, tile: &Resident) -> Fetched {
        self.stats.cache_hits.inc();
        tile.referenced.store(true, Ordering::Relaxed);
        Fetched {
            rgba: tile.rgba.clone(),
            cached: true,
        }
    }

    /// Queues the (up to) four tiles one level finer under `key`, then
    /// starts what the queue allows.
    fn prefetch_finer(self: &Arc<Self>, texture: &Arc<Texture>, key: TileKey) {
        let Some(prefetch) = &self.prefetch else {
            return;
        };
        let level = key.level + 1;
        if level > texture.layout.max_level() {
            return;
        }
        let (tiles_x, tiles_y) = texture.layout.level_tiles(level);
        {
            let mut queue = prefetch.queue.lock().unwrap_or_else(|p| p.into_inner());
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                let finer = TileKey {
                    level,
                    x: 2 * key.x + dx,
                    y: 2 * key.y + dy,
                    ..key
                };
                if finer.x < tiles_x && finer.y < tiles_y && !self.slots.contains_key(&finer) {
                    if queue.len() == PREFETCH_QUEUE {
                        queue.pop_front();
                    }
                    queue.push_back((texture.clone(), finer));
                }
            }
        }
        self.pump_prefetch();
    }

    /// Starts the newest queued prefetch that is still needed, if the
    /// prefetch permit and a rasteriser permit are both free right now.
    fn pump_prefetch(self: &Arc<Self>) {
        let Some(prefetch) = &self.prefetch else {
            return;
        };
        let Ok(prefetching) = prefetch.permit.clone().try_acquire_owned() else {
            return;
        };
        let Ok(permit) = self.raster_permits.clone().try_acquire_owned() else {
            return;
        };
        loop {
            let next = prefetch
                .queue
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .pop_back();
            let Some((texture, key)) = next else {
                return;
            };
            if let Entry::Vacant(slot) = self.slots.entry(key) {
                let (tx, rx) = watch::channel(None);
                slot.insert(Slot::Pending(rx));
                self.stats.tiles_prefetched.inc();
                tokio::spawn(
                    self.clone()
                        .rasterise(texture, key, tx, permit, Some(prefetching)),
                );
                return;
            }
        }
    }

    /// Rasterises one tile once a permit is free, publishes it to the cache
    /// and to every waiter.
    async fn fill(
        self: Arc<Self>,
        texture: Arc<Texture>,
        key: TileKey,
        tx: watch::Sender<Shared>,
        prefetching: Option<OwnedSemaphorePermit>,
    ) {
        match self.raster_permits.clone().acquire_owned().await {
            Ok(permit) => self.rasterise(texture, key, tx, permit, prefetching).await,
            Err(closed) => {
                self.stats.raster_errors.inc();
                self.slots.remove(&key);
                tx.send_replace(Some(Err(TileError::Crashed(closed.to_string()))));
            }
        }
    }

    /// Rasterises one tile holding a permit, publishes it to the cache and to
    /// every waiter.
    async fn rasterise(
        self: Arc<Self>,
        texture: Arc<Texture>,
        key: TileKey,
        tx: watch::Sender<Shared>,
        permit: OwnedSemaphorePermit,
        prefetching: Option<OwnedSemaphorePermit>,
    ) {
        self.stats.in_flight.inc();
        let started = Instant::now();
        let job = tokio::task::spawn_blocking(move || {
            let _permits = (permit, prefetching);
            rasterise_tile_counting_fallbacks(&texture, key.level, key.x, key.y)
        });
        let outcome = match job.await {
            Ok(Ok((rgba, fallbacks))) => {
                if fallbacks > 0 {
                    self.stats.fallback_draws.add(fallbacks as u64);
                    tracing::debug!(?key, fallbacks, "parts drawn by resvg");
                }
                Ok(Bytes::from(rgba))
            }
            Ok(Err(e)) => Err(TileError::from(e)),
            Err(join) => Err(TileError::Crashed(join.to_string())),
        };
        self.stats
            .raster_micros
            .add(started.elapsed().as_micros() as u64);
        self.stats.in_flight.dec();
        match &outcome {
            Ok(rgba) => {
                self.stats.tiles_rasterised.inc();
                self.insert(key, rgba.clone());
            }
            Err(e) => {
                self.stats.raster_errors.inc();
                tracing::warn!(?key, error = %e, "tile failed");
                self.slots.remove(&key);
            }
        }
        tx.send_replace(Some(outcome));
        self.pump_prefetch();
    }

    /// Makes a finished tile resident, evicting others to stay in budget. A
    /// tile larger than the whole budget is handed to its waiters, not kept.
    fn insert(&self, key: TileKey, rgba: Bytes) {
        let bytes = rgba.len() as u64;
        let mut clock = self.lock_clock();
        if bytes > self.budget_bytes {
            self.slots.remove(&key);
            return;
        }
        // Each pass over the ring clears the bits it sees, so two passes evict.
        let mut budget_for_hand = 2 * clock.ring.len() + 1;
        while clock.resident_bytes + bytes > self.budget_bytes && budget_for_hand > 0 {
            budget_for_hand -= 1;
            let Some(victim) = clock.ring.pop_front() else {
                break;
            };
            let second_chance = match self.slots.get(&victim).as_deref() {
                Some(Slot::Ready(tile)) => tile.referenced.swap(false, Ordering::Relaxed),
                _ => false,
            };
            if second_chance {
                clock.ring.push_back(victim);
            } else if let Some((_, Slot::Ready(tile))) = self.slots.remove(&victim) {
                clock.resident_bytes -= tile.rgba.len() as u64;
                self.stats.evictions.inc();
            }
        }
        if clock.resident_bytes + bytes > self.budget_bytes {
            self.slots.remove(&key);
            return;
        }
        clock.resident_bytes += bytes;
        clock.ring.push_back(key);
        self.slots.insert(
            key,
            Slot::Ready(Arc::new(Resident {
                rgba,
                referenced: AtomicBool::new(false),
            })),
        );
    }

    fn lock_clock(&self) -> std::sync::MutexGuard<'_, Clock> {
        // The clock's invariants hold between statements; a panic elsewhere
        // cannot leave it half-updated, so a poisoned lock is still usable.
        self.clock.lock().unwrap_or_else(|p| p.into_inner())
    }
}
