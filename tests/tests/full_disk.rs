//! armd writing its run onto a disk that fills (a 512 KiB tmpfs): what is on
//! disk stays whole. Every telemetry row has every column, the rows on disk are
//! the rows armd says it wrote, and summary.json, the histograms, the replay
//! page and run.mcap are each whole or absent, never empty or cut.
use inchworm_tests::{latest_run, Station};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// A small tmpfs, unmounted when dropped.
/// (The mount point, and the folder it is in, removed after the unmount.)
struct SmallDisk(PathBuf, #[allow(dead_code)] tempfile::TempDir);

impl SmallDisk {
    fn mount(size: &str) -> SmallDisk {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("disk");
        std::fs::create_dir(&path).unwrap();
        let ok = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(&path)
            .status()
            .expect("mount");
        assert!(ok.success(), "this test mounts a tmpfs (it runs as root)");
        SmallDisk(path, dir)
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg("-l").arg(&self.0).status();
    }
}

fn files(dir: &Path) -> Vec<(String, u64)> {
    let mut out: Vec<(String, u64)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                e.metadata().unwrap().len(),
            )
        })
        .collect();
    out.sort();
    out
}

#[test]
fn on_a_full_disk_the_records_on_disk_stay_whole() {
    let disk = SmallDisk::mount("512k");
    let mut station = Station::start("full-disk", "default", "default", &disk.0);
    let started = Instant::now();
    loop {
        let s = station.status();
        if !s["output_fault"].is_null() {
            println!(
                "status: output_fault {}, records_unwritten {}",
                s["output_fault"], s["records_unwritten"]
            );
            break;
        }
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "the disk never filled: {s}"
        );
        std::thread::sleep(Duration::from_millis(200));
    }
    let (_, err) = station.terminate_daemon();
    let run = std::fs::canonicalize(latest_run(&disk.0)).unwrap();
    let listing = files(&run);
    println!("run folder {}: {listing:?}", run.display());
    for (name, len) in &listing {
        assert!(
            *len > 0,
            "{name} is left empty on the full disk: {listing:?}"
        );
        assert!(!name.ends_with(".new"), "an aside file is left: {name}");
    }

    // Whole rows, and as many as armd says it wrote.
    let csv = std::fs::read_to_string(run.join("telemetry.csv")).unwrap();
    let mut lines = csv.lines();
    let columns = lines.next().expect("a header").split(',').count();
    let rows: Vec<&str> = lines.collect();
    assert!(csv.ends_with('\n'), "the last row is cut");
    for (i, row) in rows.iter().enumerate() {
        assert_eq!(row.split(',').count(), columns, "row {i} is torn: {row}");
    }
    let said = err
        .lines()
        .find(|l| l.contains("telemetry rows ("))
        .unwrap_or_else(|| panic!("armd said no row count: {err}"));
    println!("{said}; {} rows on disk of {columns} columns", rows.len());
    let count: usize = said
        .split(" telemetry rows")
        .next()
        .and_then(|h| h.rsplit(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no count in {said}"));
    assert_eq!(
        rows.len(),
        count,
        "armd says {count} rows, the file holds {}",
        rows.len()
    );

    // Each of these is whole or absent.
    if let Ok(text) = std::fs::read_to_string(run.join("summary.json")) {
        serde_json::from_str::<serde_json::Value>(&text).expect("summary.json is whole JSON");
    }
    for (name, _) in &listing {
        if name.ends_with(".hgrm") {
            let text = std::fs::read_to_string(run.join(name)).unwrap();
            assert!(text.contains("#[Buckets"), "{name} is cut: {text}");
        }
        if name == "walk.html" {
            let text = std::fs::read_to_string(run.join(name)).unwrap();
            assert!(text.trim_end().ends_with("</html>"), "walk.html is cut");
        }
        if name == "run.mcap" {
            // A finished MCAP file ends with the magic it starts with.
            let bytes = std::fs::read(run.join(name)).unwrap();
            let magic = b"\x89MCAP0\r\n";
            assert!(
                bytes.starts_with(magic) && bytes.ends_with(magic),
                "run.mcap is cut ({} bytes)",
                bytes.len()
            );
        }
    }
    drop(disk);
}
