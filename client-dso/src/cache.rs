//! The in-process tile cache (L1): shared by every thread of the renderer,
//! bounded in bytes, keyed by [`TileKey`] (whose texture part is the
//! content-derived id, so a changed file never meets stale tiles).
//!
//! A batch resolves each distinct tile once and then holds it by `Arc`, so the
//! locks and hashing here are paid per tile per batch, never per lookup.
//! Sharded to keep renderer threads off each other's locks; eviction is CLOCK
//! (second chance) over a global byte budget.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, OnceLock, PoisonError};

use bytes::Bytes;
use vtex_proto::tiling::TileKey;

use crate::filter::integral::RowIntegrals;

const SHARDS: usize = 16;

/// One tile's texels, as received.
#[derive(Debug)]
pub struct Tile {
    pub key: TileKey,
    pub side: u32,
    pub texels: Bytes,
    /// Made the first time a box lookup reads the tile, through
    /// [`TileCache::integrate`] (which counts it against the budget).
    integrals: OnceLock<RowIntegrals>,
    /// The texels decoded ([`colour::decode`]), made through
    /// [`TileCache::decode`] (which counts them against the budget) once
    /// point, bilinear and trilinear lookups have read the tile often (see
    /// [`Tile::serve`]).
    ///
    /// [`colour::decode`]: crate::colour::decode
    decoded: OnceLock<Box<[[f32; 4]]>>,
    /// Lookups batches have read from the tile while it was hot.
    served: AtomicU64,
    /// Whether every texel's alpha is 255, as a map's tiles mostly are.
    opaque: bool,
}

impl Tile {
    pub fn new(key: TileKey, side: u32, texels: Bytes) -> Tile {
        Tile {
            key,
            side,
            integrals: OnceLock::new(),
            decoded: OnceLock::new(),
            served: AtomicU64::new(0),
            opaque: texels.chunks_exact(4).all(|p| p[3] == 255),
            texels,
        }
    }

    /// Whether every texel is opaque.
    pub fn opaque(&self) -> bool {
        self.opaque
    }

    /// The tile's row integrals, if they have been made.
    pub fn integrals(&self) -> Option<&RowIntegrals> {
        self.integrals.get()
    }

    /// The tile's texels decoded, if they have been.
    pub fn decoded(&self) -> Option<&[[f32; 4]]> {
        self.decoded.get().map(|d| &d[..])
    }

    /// Counts `lookups` more read from the tile; whether the count has just
    /// reached `decode_after` (then decoding it is worth its cost).
    pub(crate) fn serve(&self, lookups: u64, decode_after: u64) -> bool {
        let before = self.served.fetch_add(lookups, Ordering::Relaxed);
        before < decode_after && before.saturating_add(lookups) >= decode_after
    }

    /// Memory the tile holds: texels, row integrals once made (32 times the
    /// texels: a box lookup's cost is then per row, not per texel), and its
    /// texels decoded once they are (4 times).
    fn bytes(&self) -> usize {
        self.texels.len()
            + std::mem::size_of::<Tile>()
            + self.integrals.get().map_or(0, RowIntegrals::bytes)
            + self
                .decoded
                .get()
                .map_or(0, |d| std::mem::size_of_val(&d[..]))
    }
}

#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct CacheStats {
    pub hits: u64,
    pub misses: u64,
    pub inserts: u64,
    pub evictions: u64,
    pub resident_tiles: u64,
    pub resident_bytes: u64,
    pub budget_bytes: u64,
}

/// [`MixHasher`]'s builder.
pub type MixHash = BuildHasherDefault<MixHasher>;

/// A multiply-rotate hash of a few integers, for maps keyed by tiles: the
/// keys come from the renderer's own lookups, not from an attacker, and
/// SipHash costs more than the rest of a lookup in such a map.
#[derive(Debug, Default)]
pub struct MixHasher(u64);

impl Hasher for MixHasher {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }

    #[inline]
    fn write_u32(&mut self, v: u32) {
        self.write_u64(v as u64);
    }

    #[inline]
    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x517C_C1B7_2722_0A95);
    }

    fn finish(&self) -> u64 {
        self.0
    }
}

#[derive(Debug)]
pub struct TileCache {
    /// Unique among the caches of the process (see [`TileCache::id`]).
    id: u64,
    shards: Box<[Mutex<Shard>]>,
    /// Evicted tiles something still held when they were evicted (a batch
    /// in flight, a thread's kept tiles): their bytes stay counted as
    /// resident until they are let go, so that what is held counts against
    /// the budget.
    held: Mutex<Vec<Arc<Tile>>>,
    budget: usize,
    resident: AtomicUsize,
    tiles: AtomicUsize,
    hits: AtomicU64,
    misses: AtomicU64,
    inserts: AtomicU64,
    evictions: AtomicU64,
}

#[derive(Debug, Default)]
struct Shard {
    index: HashMap<TileKey, usize, MixHash>,
    slots: Vec<Option<Slot>>,
    free: Vec<usize>,
    hand: usize,
}

#[derive(Debug)]
struct Slot {
    tile: Arc<Tile>,
    referenced: bool,
}

impl TileCache {
    pub fn new(budget_bytes: u64) -> Self {
        static IDS: AtomicU64 = AtomicU64::new(0);
        TileCache {
            id: IDS.fetch_add(1, Ordering::Relaxed),
            shards: (0..SHARDS).map(|_| Mutex::default()).collect(),
            held: Mutex::default(),
            budget: usize::try_from(budget_bytes).unwrap_or(usize::MAX),
            resident: AtomicUsize::new(0),
            tiles: AtomicUsize::new(0),
            hits: AtomicU64::new(0),
            misses: AtomicU64::new(0),
            inserts: AtomicU64::new(0),
            evictions: AtomicU64::new(0),
        }
    }

    /// This cache, among the caches of the process: tiles held for it
    /// elsewhere are told apart by it.
    pub fn id(&self) -> u64 {
        self.id
    }

    /// Tiles evicted so far: while it stays the same, every tile taken from
    /// the cache since is still in it.
    pub fn evictions(&self) -> u64 {
        self.evictions.load(Ordering::Relaxed)
    }

    /// Counts hits on tiles a caller took from the cache earlier and still
    /// holds (see [`TileCache::evictions`]).
    pub fn count_hits(&self, hits: u64) {
        if hits > 0 {
            self.hits.fetch_add(hits, Ordering::Relaxed);
        }
    }

    pub fn get(&self, key: &TileKey) -> Option<Arc<Tile>> {
        let found = self.get_present(key);
        if found.is_none() {
            self.misses.fetch_add(1, Ordering::Relaxed);
        }
        found
    }

    /// [`TileCache::get`] for a caller that takes another way when the tile
    /// is absent (nothing is fetched for it): an absence is not a miss.
    pub fn get_present(&self, key: &TileKey) -> Option<Arc<Tile>> {
        let mut shard = self.shard(key);
        let found = match shard.index.get(key).copied() {
            Some(at) => shard.slots[at].as_mut().map(|slot| {
                slot.referenced = true;
                Arc::clone(&slot.tile)
            }),
            None => None,
        };
        drop(shard);
        if found.is_some() {
            self.hits.fetch_add(1, Ordering::Relaxed);
        }
        found
    }

    /// Adds a tile (a tile already present is kept), then evicts down to the budget.
    pub fn insert(&self, tile: Arc<Tile>) {
        let home = shard_of(&tile.key);
        {
            let mut shard = lock(&self.shards[home]);
            if shard.index.contains_key(&tile.key) {
                return;
            }
            let bytes = tile.bytes();
            let key = tile.key;
            let slot = Some(Slot {
                tile,
                referenced: true,
            });
            let at = match shard.free.pop() {
                Some(at) => {
                    shard.slots[at] = slot;
                    at
                }
                None => {
                    shard.slots.push(slot);
                    shard.slots.len() - 1
                }
            };
            shard.index.insert(key, at);
            self.resident.fetch_add(bytes, Ordering::Relaxed);
            self.tiles.fetch_add(1, Ordering::Relaxed);
            self.inserts.fetch_add(1, Ordering::Relaxed);
        }
        self.shrink(home);
    }

    /// Makes a tile's row integrals if it has none yet, and counts them as
    /// resident: `tile` is in this cache, or was evicted from it while held
    /// (the caller holds it), so its bytes are uncounted only once it is let
    /// go, integrals included.
    pub fn integrate(&self, tile: &Tile) {
        if tile.integrals.get().is_some() {
            return;
        }
        let mut made = 0;
        tile.integrals.get_or_init(|| {
            let table = RowIntegrals::new(&tile.texels, tile.side as usize);
            made = table.bytes();
            table
        });
        if made > 0 {
            self.resident.fetch_add(made, Ordering::Relaxed);
            self.shrink(shard_of(&tile.key));
        }
    }

    /// Decodes a tile's texels if they are not yet, and counts them as
    /// resident, as [`TileCache::integrate`] counts row integrals.
    pub fn decode(&self, tile: &Tile) {
        if tile.decoded.get().is_some() {
            return;
        }
        let mut made = 0;
        tile.decoded.get_or_init(|| {
            let decoded: Box<[[f32; 4]]> = tile
                .texels
                .chunks_exact(4)
                .map(|p| crate::colour::decode([p[0], p[1], p[2], p[3]]))
                .collect();
            made = std::mem::size_of_val(&decoded[..]);
            decoded
        });
        if made > 0 {
            self.resident.fetch_add(made, Ordering::Relaxed);
            self.shrink(shard_of(&tile.key));
        }
    }

    /// Evicts down to the budget.
    fn shrink(&self, home: usize) {
        self.release_let_go();
        // Sweep the shards round-robin, one lock at a time: the first round
        // clears reference bits, the second evicts what was not used since.
        for k in 1..=2 * SHARDS {
            if self.resident.load(Ordering::Relaxed) <= self.budget {
                break;
            }
            self.evict_from(&mut lock(&self.shards[(home + k) % SHARDS]));
        }
    }

    /// Runs the clock over one shard, at most once around, until the cache fits.
    fn evict_from(&self, shard: &mut Shard) {
        let mut steps = shard.slots.len();
        while steps > 0 && self.resident.load(Ordering::Relaxed) > self.budget {
            steps -= 1;
            let at = shard.hand;
            shard.hand = (shard.hand + 1) % shard.slots.len().max(1);
            let Some(slot) = shard.slots.get_mut(at).and_then(Option::as_mut) else {
                continue;
            };
            if slot.referenced {
                slot.referenced = false;
                continue;
            }
            if let Some(slot) = shard.slots[at].take() {
                shard.index.remove(&slot.tile.key);
                shard.free.push(at);
                self.evictions.fetch_add(1, Ordering::Relaxed);
                if Arc::strong_count(&slot.tile) > 1 {
                    // Out of the index, so nothing takes a new reference;
                    // counted until the holders let it go.
                    lock_held(&self.held).push(slot.tile);
                } else {
                    self.uncount(&slot.tile);
                }
            }
        }
    }

    /// Stops counting the evicted tiles nothing holds any more.
    fn release_let_go(&self) {
        lock_held(&self.held).retain(|tile| {
            let held = Arc::strong_count(tile) > 1;
            if !held {
                self.uncount(tile);
            }
            held
        });
    }

    fn uncount(&self, tile: &Tile) {
        self.resident.fetch_sub(tile.bytes(), Ordering::Relaxed);
        self.tiles.fetch_sub(1, Ordering::Relaxed);
    }

    pub fn stats(&self) -> CacheStats {
        CacheStats {
            hits: self.hits.load(Ordering::Relaxed),
            misses: self.misses.load(Ordering::Relaxed),
            inserts: self.inserts.load(Ordering::Relaxed),
            evictions: self.evictions.load(Ordering::Relaxed),
            resident_tiles: self.tiles.load(Ordering::Relaxed) as u64,
            resident_bytes: self.resident.load(Ordering::Relaxed) as u64,
            budget_bytes: self.budget as u64,
        }
    }

    fn shard(&self, key: &TileKey) -> MutexGuard<'_, Shard> {
        lock(&self.shards[shard_of(key)])
    }
}

/// A panic elsewhere cannot leave a shard inconsistent (every update is a
/// few field writes), so a poisoned lock is still usable.
fn lock(m: &Mutex<Shard>) -> MutexGuard<'_, Shard> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

fn lock_held(m: &Mutex<Vec<Arc<Tile>>>) -> MutexGuard<'_, Vec<Arc<Tile>>> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

fn shard_of(key: &TileKey) -> usize {
    // Neighbouring tiles land in different shards.
    let mut h = key.texture ^ (key.level as u64).rotate_left(56);
    h ^= key.x.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    h ^= key.y.wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    h ^= h >> 29;
    (h.wrapping_mul(0xBF58_476D_1CE4_E5B9) >> 60) as usize % SHARDS
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tile_is_opaque_when_every_alpha_is_255() {
        let key = TileKey {
            texture: 1,
            level: 0,
            x: 0,
            y: 0,
        };
        let mut texels = vec![255u8; 4 * 16];
        assert!(Tile::new(key, 4, Bytes::from(texels.clone())).opaque());
        texels[4 * 9 + 3] = 254;
        assert!(!Tile::new(key, 4, Bytes::from(texels)).opaque());
    }

    fn tile(x: u64, bytes: usize) -> Arc<Tile> {
        Arc::new(Tile::new(
            TileKey {
                texture: 7,
                level: 3,
                x,
                y: 1,
            },
            1,
            Bytes::from(vec![x as u8; bytes]),
        ))
    }

    #[test]
    fn hits_and_misses_are_counted() {
        let cache = TileCache::new(1 << 20);
        let t = tile(1, 1000);
        assert!(cache.get(&t.key).is_none());
        cache.insert(Arc::clone(&t));
        let got = cache.get(&t.key).unwrap();
        assert!(Arc::ptr_eq(&got, &t));
        let s = cache.stats();
        assert_eq!(
            (s.hits, s.misses, s.inserts, s.resident_tiles),
            (1, 1, 1, 1)
        );
    }

    #[test]
    fn stays_within_budget_and_keeps_recently_used_tiles() {
        let per = tile(0, 10_000).bytes();
        let cache = TileCache::new((per * 10) as u64);
        for x in 0..100 {
            cache.insert(tile(x, 10_000));
            // Keep tile 0 hot: CLOCK must not evict it.
            assert!(
                cache.get(&tile(0, 0).key).is_some(),
                "tile 0 evicted at {x}"
            );
            assert!(cache.stats().resident_bytes <= (per * 10) as u64);
        }
        let s = cache.stats();
        assert_eq!(s.inserts, 100);
        assert_eq!(s.evictions, 100 - s.resident_tiles);
        assert!(s.resident_tiles >= 5, "{s:?}");
    }

    #[test]
    fn an_evicted_tile_still_held_counts_until_let_go() {
        let per = tile(0, 10_000).bytes();
        let cache = TileCache::new((per * 4) as u64);
        let held = tile(0, 10_000);
        cache.insert(Arc::clone(&held));
        for x in 1..20 {
            cache.insert(tile(x, 10_000));
        }
        assert!(cache.get(&held.key).is_none(), "evicted");
        let s = cache.stats();
        assert!(s.resident_bytes >= per as u64, "{s:?}");
        assert_eq!(Arc::strong_count(&held), 2, "the cache keeps it counted");
        let weak = Arc::downgrade(&held);
        drop(held);
        cache.insert(tile(100, 10_000));
        assert!(
            weak.upgrade().is_none(),
            "let go once nothing else holds it"
        );
        assert!(cache.stats().resident_bytes <= (per * 4) as u64);
    }

    /// A square tile of 16² pixels (varied texels) at `x`.
    fn square(x: u64) -> Arc<Tile> {
        let side = 16usize;
        let texels: Vec<u8> = (0..side * side * 4).map(|k| (k * 37 % 256) as u8).collect();
        let key = TileKey {
            texture: 7,
            level: 3,
            x,
            y: 1,
        };
        Arc::new(Tile::new(key, side as u32, Bytes::from(texels)))
    }

    /// A table `make` makes of a tile counts against the budget from when it
    /// is made (`table` bytes, once however often it is made; `check` looks
    /// at the first), and is let go with its tile: two more tiles with
    /// tables do not fit, and making the last evicts.
    fn table_counts_against_the_budget(
        table: usize,
        make: impl Fn(&TileCache, &Tile),
        check: impl Fn(&Tile),
    ) {
        let plain = square(0).bytes();
        let cache = TileCache::new((3 * plain + 2 * table) as u64);
        let a = square(0);
        cache.insert(Arc::clone(&a));
        assert_eq!(cache.stats().resident_bytes, plain as u64);
        make(&cache, &a);
        make(&cache, &a);
        check(&a);
        assert_eq!(
            cache.stats().resident_bytes,
            (plain + table) as u64,
            "made once, counted once"
        );
        drop(a);
        for x in 1..3 {
            let t = square(x);
            cache.insert(Arc::clone(&t));
            make(&cache, &t);
        }
        let s = cache.stats();
        assert!(s.evictions >= 1, "{s:?}");
        assert!(s.resident_bytes <= (3 * plain + 2 * table) as u64, "{s:?}");
    }

    #[test]
    fn row_integrals_count_against_the_budget() {
        let t = square(0);
        let table = RowIntegrals::new(&t.texels, 16).bytes();
        table_counts_against_the_budget(table, TileCache::integrate, |t| {
            assert!(t.integrals().is_some())
        });
    }

    /// Decoded texels are each texel's `decode`, four times the texels.
    #[test]
    fn decoded_texels_count_against_the_budget() {
        table_counts_against_the_budget(16 * 16 * 16, TileCache::decode, |t| {
            let got = t.decoded().unwrap();
            assert_eq!(got.len(), 16 * 16);
            for (p, d) in t.texels.chunks_exact(4).zip(got) {
                let want = crate::colour::decode([p[0], p[1], p[2], p[3]]);
                assert_eq!(d.map(f32::to_bits), want.map(f32::to_bits));
            }
        });
    }

    /// `serve` says so once, when the count reaches the threshold.
    #[test]
    fn serve_says_once_when_the_threshold_is_reached() {
        let t = tile(0, 16);
        let said: Vec<bool> = [3, 3, 3, 100, 5].iter().map(|&n| t.serve(n, 9)).collect();
        assert_eq!(said, [false, false, true, false, false]);
        assert!(tile(1, 16).serve(20, 9), "reached in one step");
    }

    #[test]
    fn shared_by_threads() {
        let cache = TileCache::new(u64::MAX);
        std::thread::scope(|scope| {
            for t in 0..8u64 {
                let cache = &cache;
                scope.spawn(move || {
                    for x in 0..200 {
                        cache.insert(tile(t * 1000 + x, 16));
                        assert!(cache.get(&tile(t * 1000 + x, 0).key).is_some());
                    }
                });
            }
        });
        assert_eq!(cache.stats().resident_tiles, 1600);
    }
}
