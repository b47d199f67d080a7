//! Batching, shown by the daemon's own counters: a grid costs at most one
//! GetTiles; a grid the in-process cache holds costs none. And threads share
//! one client without changing any result.
#![allow(clippy::unwrap_used)]

mod dso_support;

use dso_support::{ThreadDaemon, WORLD, client, texel_grid};
use vtex_client::{Filter, Quad};

fn get_tiles_calls(c: &vtex_client::Client) -> u64 {
    c.daemon_stats().expect("daemon stats").get_tiles_calls
}

#[test]
fn a_grid_in_one_or_two_tiles_costs_one_get_tiles_and_a_repeat_costs_none() {
    let daemon = ThreadDaemon::start();
    // Level 3: texel-sized quads; the first grid lies inside tile (1, 1),
    // the second straddles the boundary between tiles (0, 1) and (1, 1).
    for (filter, (i0, j0), tiles) in [
        (Filter::Bilinear, (300, 300), 1),
        (Filter::Box, (300, 300), 1),
        (Filter::Box, (248, 300), 2),
        (Filter::Point, (600, 280), 1),
    ] {
        // A fresh client (empty L1) per case; the daemon is shared.
        let c = client(&daemon.endpoint());
        let texture = c.bind(WORLD, None, None).expect("bind");
        let quads = texel_grid(3, i0, j0);
        let before = get_tiles_calls(&c);
        let fetched_before = c.stats().unwrap().tiles_fetched;
        let first = c.lookup(&texture, filter, &quads).expect("first grid");
        assert_eq!(
            get_tiles_calls(&c) - before,
            1,
            "{filter:?} at {i0},{j0}: one round trip"
        );
        assert_eq!(c.stats().unwrap().tiles_fetched - fetched_before, tiles);
        let again = c.lookup(&texture, filter, &quads).expect("second grid");
        assert_eq!(
            get_tiles_calls(&c) - before,
            1,
            "{filter:?}: the repeat is served by L1"
        );
        assert_eq!(first, again);
        // Not a blank answer: the map has land and sea in these grids.
        assert!(first.iter().all(|p| p[3] > 0.99), "the map is opaque");
        let stats = c.stats().unwrap();
        assert_eq!((stats.get_tiles_calls, stats.batches), (1, 2), "{stats:?}");
    }
}

#[test]
fn eight_threads_get_the_same_results_as_one() {
    let daemon = ThreadDaemon::start();
    let grids: Vec<Vec<Quad>> = [(0, 0), (250, 120), (1000, 500), (2040, 1000), (700, 900)]
        .iter()
        .map(|&(i, j)| texel_grid(3, i, j))
        .chain([texel_grid(1, 500, 10), texel_grid(5, 4000, 2000)])
        .collect();
    let reference = {
        let c = client(&daemon.endpoint());
        let texture = c.bind(WORLD, None, None).unwrap();
        let mut all = Vec::new();
        for filter in Filter::ALL {
            for grid in &grids {
                all.push(c.lookup(&texture, filter, grid).unwrap());
            }
        }
        all
    };
    // A fresh client, so the threads race on misses as well as hits.
    let shared = client(&daemon.endpoint());
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..8)
            .map(|t| {
                let (shared, grids) = (&shared, &grids);
                scope.spawn(move || {
                    let texture = shared.bind(WORLD, None, None).unwrap();
                    let mut all = Vec::new();
                    for filter in Filter::ALL {
                        // Each thread walks the grids in its own order.
                        let mut mine = vec![Vec::new(); grids.len()];
                        for k in 0..grids.len() {
                            let g = (k + t) % grids.len();
                            mine[g] = shared.lookup(&texture, filter, &grids[g]).unwrap();
                        }
                        all.extend(mine);
                    }
                    all
                })
            })
            .collect();
        for h in handles {
            assert_eq!(h.join().unwrap(), reference);
        }
    });
    let stats = shared.stats().unwrap();
    assert_eq!(
        stats.lookups,
        8 * Filter::ALL.len() as u64 * grids.len() as u64 * 256
    );
    assert!(stats.get_tiles_calls <= stats.batches);
}

/// A lookup's value does not depend on the batch it is in or on what the L1
/// already holds.
#[test]
fn a_lookup_gives_the_same_value_alone_and_in_a_batch() {
    let daemon = ThreadDaemon::start();
    let mut quads = texel_grid(3, 250, 120);
    quads.truncate(64);
    quads.push([[0.2, 0.2], [0.4, 0.4], [0.6, 0.6], [0.8, 0.8]]);
    quads.push([[0.1, 0.1], [0.9, 0.1], [0.9, 0.9], [0.1, 0.9]]);
    for filter in Filter::ALL {
        let together = {
            let c = client(&daemon.endpoint());
            let texture = c.bind(WORLD, None, None).unwrap();
            c.lookup(&texture, filter, &quads).unwrap()
        };
        let c = client(&daemon.endpoint());
        let texture = c.bind(WORLD, None, None).unwrap();
        for (q, want) in quads.iter().zip(&together) {
            let alone = c.lookup(&texture, filter, &[*q]).unwrap()[0];
            assert_eq!(alone, *want, "{filter:?} {q:?}");
        }
    }
}
