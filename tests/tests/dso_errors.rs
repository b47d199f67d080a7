//! Failures of the daemon reach the renderer as a status within the deadline,
//! never as a hang.
#![allow(clippy::unwrap_used)]

mod dso_support;

use std::time::{Duration, Instant};

use dso_support::{ThreadDaemon, WORLD, client, dead_port, test_config, texel_grid};
use vtex_client::{Client, Filter, Options, Status};

fn options(endpoint: String, deadline: Duration) -> Options {
    Options {
        endpoint: Some(endpoint),
        deadline,
        ..Options::default()
    }
}

#[test]
fn nobody_listening_is_reported_within_the_deadline() {
    let dead = dead_port();
    let port = dead.port;
    let deadline = Duration::from_millis(400);
    let started = Instant::now();
    let err = Client::connect(options(format!("127.0.0.1:{port}"), deadline)).unwrap_err();
    assert!(
        started.elapsed() < deadline + Duration::from_millis(500),
        "{:?}",
        started.elapsed()
    );
    assert_eq!(err.status(), Status::Connect, "{err}");
    let message = err.to_string();
    assert!(
        message.contains(&format!("127.0.0.1:{port}")) && message.contains("refused"),
        "{message}"
    );
}

#[test]
fn a_daemon_that_never_answers_gives_a_deadline_status() {
    // Accepts connections (the kernel completes them) but never speaks.
    let silent = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let endpoint = format!("http://{}", silent.local_addr().unwrap());
    let deadline = Duration::from_millis(300);
    let started = Instant::now();
    let status = match Client::connect(options(endpoint, deadline)) {
        Err(e) => e.status(),
        Ok(c) => c.bind(WORLD, None, None).unwrap_err().status(),
    };
    let elapsed = started.elapsed();
    assert_eq!(status, Status::Deadline);
    // Connecting and the request each have the deadline; nothing waits longer.
    assert!(
        elapsed >= deadline && elapsed < 2 * deadline + Duration::from_millis(700),
        "{elapsed:?}"
    );
    drop(silent);
}

#[test]
fn a_daemon_that_goes_away_gives_a_status_within_the_deadline() {
    let daemon = ThreadDaemon::start();
    let c = Client::connect(options(daemon.endpoint(), Duration::from_millis(500))).unwrap();
    let texture = c.bind(WORLD, None, None).unwrap();
    c.lookup(&texture, Filter::Box, &texel_grid(2, 10, 10))
        .unwrap();
    daemon.stop();
    let started = Instant::now();
    let mut out = vec![[1.0f32; 4]; 256];
    let err = c
        .lookup_into(&texture, Filter::Box, &texel_grid(4, 900, 900), &mut out)
        .unwrap_err();
    assert!(
        started.elapsed() < Duration::from_millis(1500),
        "{:?}",
        started.elapsed()
    );
    assert!(
        matches!(err.status(), Status::Connect | Status::Deadline),
        "{err}"
    );
    assert!(
        out.iter().all(|p| *p == [0.0; 4]),
        "results of a failed batch are cleared"
    );
    // What the L1 holds is still served without the daemon.
    let cached = c
        .lookup(&texture, Filter::Box, &texel_grid(2, 10, 10))
        .unwrap();
    assert!(cached.iter().all(|p| p[3] > 0.99));
}

#[test]
fn unknown_textures_and_foreign_handles_are_refused() {
    let daemon = ThreadDaemon::start();
    let a = client(&daemon.endpoint());
    let err = a.bind("missing.svg", None, None).unwrap_err();
    assert_eq!(err.status(), Status::Server, "{err}");
    assert!(err.to_string().contains("missing.svg"), "{err}");
    let b = client(&daemon.endpoint());
    let theirs = b.bind(WORLD, None, None).unwrap();
    let err = a
        .lookup(&theirs, Filter::Box, &texel_grid(1, 0, 0))
        .unwrap_err();
    assert_eq!(err.status(), Status::InvalidArgument, "{err}");
    let err = Filter::parse("gauss").unwrap_err();
    assert_eq!(err.status(), Status::UnknownFilter);
}

#[test]
fn a_restarted_daemon_is_used_again_without_reconnecting_by_hand() {
    let daemon = ThreadDaemon::start();
    let port = daemon.port();
    let c = Client::connect(options(daemon.endpoint(), Duration::from_secs(30))).unwrap();
    let texture = c.bind(WORLD, None, None).unwrap();
    let first = c
        .lookup(&texture, Filter::Bilinear, &texel_grid(3, 40, 40))
        .unwrap();
    daemon.stop();
    c.set_deadline(Duration::from_millis(500)).unwrap();
    let err = c
        .lookup(&texture, Filter::Bilinear, &texel_grid(3, 1200, 600))
        .unwrap_err();
    assert!(
        matches!(err.status(), Status::Connect | Status::Deadline),
        "{err}"
    );
    // Same port, same files: the same content id, so the bound texture and
    // the L1's tiles stay valid.
    let _again = ThreadDaemon::on_port(port, test_config());
    c.set_deadline(Duration::from_secs(30)).unwrap();
    let fresh = c
        .lookup(&texture, Filter::Bilinear, &texel_grid(3, 1200, 600))
        .unwrap();
    assert!(fresh.iter().all(|p| p[3] > 0.99));
    let cached = c
        .lookup(&texture, Filter::Bilinear, &texel_grid(3, 40, 40))
        .unwrap();
    assert_eq!(cached, first);
}

#[test]
fn a_texture_whose_file_changed_is_never_mixed_with_its_old_tiles() {
    let root = tempfile::tempdir().unwrap();
    let textures = vtex_tests::textures_dir();
    std::fs::copy(
        textures.join("world-110m.svgz"),
        root.path().join("map.svgz"),
    )
    .unwrap();
    let config = || {
        let mut config = test_config();
        config.texture_root = root.path().to_path_buf();
        config
    };
    let daemon = ThreadDaemon::on_port(0, config());
    let port = daemon.port();
    let c = Client::connect(options(daemon.endpoint(), Duration::from_secs(30))).unwrap();
    let old = c.bind("map.svgz", None, None).unwrap();
    c.lookup(&old, Filter::Box, &texel_grid(2, 10, 10)).unwrap();
    daemon.stop();
    // The daemon comes back with other content under the same name.
    std::fs::copy(
        textures.join("world-50m.svgz"),
        root.path().join("map.svgz"),
    )
    .unwrap();
    let _daemon = ThreadDaemon::on_port(port, config());
    let err = c
        .lookup(&old, Filter::Box, &texel_grid(2, 500, 200))
        .unwrap_err();
    assert_eq!(err.status(), Status::Server, "{err}");
    assert!(err.to_string().contains("changed"), "{err}");
    let new = c.bind("map.svgz", None, None).unwrap();
    assert_ne!(new.id, old.id);
    let values = c
        .lookup(&new, Filter::Box, &texel_grid(2, 500, 200))
        .unwrap();
    assert!(values.iter().all(|p| p[3] > 0.99));
}
