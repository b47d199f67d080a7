//! The globe experiment end to end on a short track: every process it
//! starts, the report's claims, the pictures, and frames that agree where
//! the bitmap has the resolution and differ where it has not.
#![allow(clippy::unwrap_used)]

use std::path::Path;
use std::process::Command;

use tiny_skia::Pixmap;

fn mean_difference(a: &Path, b: &Path) -> f64 {
    let (a, b) = (Pixmap::load_png(a).unwrap(), Pixmap::load_png(b).unwrap());
    assert_eq!((a.width(), a.height()), (b.width(), b.height()));
    let sum: u64 = a
        .data()
        .iter()
        .zip(b.data())
        .map(|(x, y)| x.abs_diff(*y) as u64)
        .sum();
    sum as f64 / a.data().len() as f64
}

#[test]
fn a_short_track_runs_every_method_and_reports_what_it_measured() {
    let dir = tempfile::tempdir().unwrap();
    let (out, work) = (dir.path().join("out"), dir.path().join("work"));
    let status = Command::new(env!("CARGO_BIN_EXE_globe"))
        .args([
            "--frames",
            "3",
            "--size",
            "128x72",
            "--bitmaps",
            "1024x512,1024x1024",
        ])
        .args(["--processes", "2"])
        .arg("--out")
        .arg(&out)
        .arg("--work")
        .arg(&work)
        .status()
        .unwrap();
    assert!(status.success());
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    for needle in [
        "## Reyes stream",
        "## Ray-traced stream",
        "| vtex (cold daemon) |",
        "| vtex (warm daemon) |",
        "| bitmap 1024x512 |",
        "| bitmap 1024x1024 |",
        "## Targets",
        "## Bytes on disk",
        "## Effective resolution at the last frame",
        "2 together made it rasterise",
        "each tile was rasterised once",
    ] {
        assert!(
            report.contains(needle),
            "the report lacks {needle:?}:\n{report}"
        );
    }
    // The warm replay rasterised nothing and found every tile in the daemon.
    let warm = report
        .lines()
        .find(|l| l.starts_with("| vtex (warm daemon) |"))
        .unwrap();
    let cells: Vec<&str> = warm.split('|').map(str::trim).collect();
    // | label | time | ÷ a | ÷ b | ns | lookups | batches | rasterised | L1 | daemon hit | MB | RSS |
    assert_eq!(cells[8], "0", "{warm}");
    assert_eq!(cells[10], "1.000", "{warm}");
    assert!(cells[6].parse::<u64>().unwrap() > 1000, "{warm}");
    for picture in ["figure1.png", "contact.png"] {
        assert!(Pixmap::load_png(out.join(picture)).is_ok(), "{picture}");
    }
    let frames = work.join("frames");
    for stream in ["reyes", "ray"] {
        let frame =
            |method: &str, f: u32| frames.join(method).join(stream).join(format!("{f:03}.png"));
        // The whole earth at 128 pixels: the bitmap has all the detail the
        // frame shows, and the two agree.
        let first = mean_difference(&frame("vtex-cold-daemon", 0), &frame("bitmap-1024x1024", 0));
        assert!(first < 3.0, "{stream}: frame 0 differs by {first}");
        // Over the island the bitmap is magnified thousands of times.
        let last = mean_difference(&frame("vtex-cold-daemon", 2), &frame("bitmap-1024x1024", 2));
        assert!(
            last > 2.0 * first.max(1.0),
            "{stream}: last frame differs by {last} only"
        );
        // A warm daemon serves the same tiles: the same frame.
        let same = mean_difference(&frame("vtex-cold-daemon", 2), &frame("vtex-warm-daemon", 2));
        assert_eq!(same, 0.0, "{stream}");
    }
}
