//! The C ABI, from a C program compiled against `vtex.h` and the built
//! library: the same values as the Rust API, documented errors, fork safety,
//! and an unreachable daemon reported within the deadline.
#![allow(clippy::unwrap_used)]

mod dso_support;

use std::time::{Duration, Instant};

use dso_support::{
    ThreadDaemon, WORLD, cdylib_dir, client, compile_c, compile_c_linking, dead_port, repo_root,
    run_c,
};
use vtex_client::{Filter, Output, Quad, Settings, footprint::quad_from_derivatives};

fn conformance() -> std::path::PathBuf {
    compile_c(
        "dso_conformance",
        &[repo_root().join("tests/c/dso_conformance.c")],
    )
}

fn f64s(words: &[&str]) -> Vec<f64> {
    words
        .iter()
        .map(|w| f64::from_bits(u64::from_str_radix(w, 16).expect("hex double")))
        .collect()
}

fn f32s(words: &[&str]) -> [f32; 4] {
    let v: Vec<f32> = words
        .iter()
        .map(|w| f32::from_bits(u32::from_str_radix(w, 16).expect("hex float")))
        .collect();
    [v[0], v[1], v[2], v[3]]
}

#[test]
fn c_program_gets_the_same_values_as_the_rust_api() {
    let daemon = ThreadDaemon::start();
    let exe = conformance();
    let (ok, stdout, stderr) = run_c(&exe, &["values", &daemon.endpoint(), WORLD]);
    assert!(ok, "C program failed:\n{stderr}\n{stdout}");

    // Group the C program's lookups into its batches, then repeat each batch
    // through the Rust API on a client of its own.
    let rust = client(&daemon.endpoint());
    let texture = rust.bind(WORLD, None, None).unwrap();
    let (mut quads, mut derivs, mut encoded) = (Vec::new(), Vec::new(), Vec::new());
    let mut stats_line = None;
    for line in stdout.lines() {
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.first() {
            Some(&"Q") => {
                let filter = Filter::parse(words[1]).unwrap();
                let q = f64s(&words[2..10]);
                let quad: Quad = [[q[0], q[1]], [q[2], q[3]], [q[4], q[5]], [q[6], q[7]]];
                quads.push((filter, quad, f32s(&words[11..15])));
            }
            Some(&"E") => {
                let filter = Filter::parse(words[1]).unwrap();
                let q = f64s(&words[2..10]);
                let quad: Quad = [[q[0], q[1]], [q[2], q[3]], [q[4], q[5]], [q[6], q[7]]];
                encoded.push((filter, quad, f32s(&words[11..15])));
            }
            Some(&"D") => {
                let filter = Filter::parse(words[1]).unwrap();
                let d = f64s(&words[2..8]);
                let quad = quad_from_derivatives([d[0], d[1]], [d[2], d[3]], [d[4], d[5]]);
                derivs.push((filter, quad, f32s(&words[9..13])));
            }
            Some(&"S") => stats_line = Some(line.to_owned()),
            _ => panic!("unexpected line {line:?}"),
        }
    }
    const FILTERS: usize = 5;
    assert_eq!(quads.len(), 3 * FILTERS * (256 + 9));
    assert_eq!(derivs.len(), FILTERS * 64);
    assert_eq!(encoded.len(), FILTERS * (256 + 9));
    let mut compared = 0;
    for (filter, quad, want) in quads.iter().chain(&derivs) {
        let got = rust.lookup(&texture, *filter, &[*quad]).unwrap()[0];
        assert_eq!(
            got.map(f32::to_bits),
            want.map(f32::to_bits),
            "{filter:?} {quad:?}: Rust {got:?}, C {want:?}"
        );
        assert!(got.iter().all(|c| c.is_finite() && (0.0..=1.0).contains(c)));
        if quad.iter().flatten().any(|x| !x.is_finite()) {
            assert_eq!(got, [0.0; 4], "a non-finite quad is transparent black");
        }
        compared += 1;
    }
    for (filter, quad, want) in &encoded {
        let settings = Settings {
            output: Output::Encoded,
            width: 2.0,
            max_anisotropy: rust.max_anisotropy().unwrap(),
            ..Settings::new(*filter)
        };
        let mut got = [[0.0f32; 4]];
        rust.lookup_with(&texture, &settings, &[*quad], &mut got)
            .unwrap();
        assert_eq!(
            got[0].map(f32::to_bits),
            want.map(f32::to_bits),
            "encoded {filter:?} {quad:?}: Rust {got:?}, C {want:?}"
        );
        compared += 1;
    }
    assert_eq!(compared, (3 * 265 + 64 + 265) * FILTERS);
    // 25 batches (15 of quads, 5 with options, 5 of derivatives), each at
    // most one GetTiles; the NaN and the infinite quad of each quad batch
    // were counted.
    let stats = stats_line.expect("stats line");
    let fields: Vec<u64> = stats
        .split_whitespace()
        .filter_map(|w| w.parse().ok())
        .collect();
    assert_eq!(fields[0], 25, "{stats}");
    assert!(fields[1] >= 1 && fields[1] <= 25, "{stats}");
    assert_eq!(fields[2], (15 + 5) * 2, "{stats}");
}

#[test]
fn c_program_sees_the_documented_errors() {
    let daemon = ThreadDaemon::start();
    let (ok, stdout, stderr) = run_c(&conformance(), &["errors", &daemon.endpoint(), WORLD]);
    assert!(ok, "C checks failed:\n{stderr}\n{stdout}");
    assert!(stdout.contains("errors: all checks held"), "{stdout}");
}

#[test]
fn forked_child_gets_an_error_and_the_parent_keeps_working() {
    let daemon = ThreadDaemon::start();
    let (ok, stdout, stderr) = run_c(&conformance(), &["fork", &daemon.endpoint(), WORLD]);
    assert!(ok, "C fork checks failed:\n{stderr}\n{stdout}");
    assert!(stdout.contains("fork: all checks held"), "{stdout}");
}

#[test]
fn c_program_reports_an_unreachable_daemon_within_the_deadline() {
    let dead = dead_port();
    let endpoint = format!("127.0.0.1:{}", dead.port);
    let started = Instant::now();
    let (ok, stdout, stderr) = run_c(&conformance(), &["unreachable", &endpoint, "1000"]);
    assert!(ok, "C checks failed:\n{stderr}\n{stdout}");
    assert!(stdout.contains("VTEX_ERR_CONNECT"), "{stdout}");
    // Process start-up included, well within the 1 s deadline plus slack.
    assert!(
        started.elapsed() < Duration::from_secs(3),
        "{:?}",
        started.elapsed()
    );
}

#[test]
fn the_library_unloads_after_close_and_loads_again() {
    let daemon = ThreadDaemon::start();
    let exe = compile_c_linking(
        "dso_unload",
        &[repo_root().join("tests/c/dso_unload.c")],
        false,
    );
    let library = cdylib_dir().join("libvtex_client.so");
    let (ok, stdout, stderr) = run_c(
        &exe,
        &[library.to_str().unwrap(), &daemon.endpoint(), WORLD],
    );
    assert!(ok, "dlopen/dlclose cycle failed:\n{stderr}\n{stdout}");
    assert!(stdout.contains("after 3 loads"), "{stdout}");
}
