//! Run records: a restarted armd never writes over an earlier run, and a full
//! disk is reported at once while the loop goes on.
use inchworm_tests::{assert_histogram_files, latest_run, text, Station};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn run_folders(out: &Path) -> Vec<PathBuf> {
    let mut folders: Vec<PathBuf> = std::fs::read_dir(out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().unwrap() != "latest")
        .collect();
    folders.sort();
    folders
}

#[test]
fn a_restarted_daemon_writes_a_new_run_folder_and_keeps_the_old_one() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let mut first = Station::start("records", "default", "default", &out);
    let (status, stderr) = first.terminate_daemon();
    assert!(status.success(), "{stderr}");
    drop(first);
    let [earlier] = run_folders(&out).try_into().expect("one run folder");
    let earlier_telemetry = std::fs::read(earlier.join("telemetry.csv")).unwrap();
    assert!(!earlier_telemetry.is_empty());

    // The same instance and the same --out: a restart.
    let mut second = Station::start("records", "default", "default", &out);
    let (status, stderr) = second.terminate_daemon();
    assert!(status.success(), "{stderr}");
    let folders = run_folders(&out);
    assert_eq!(folders.len(), 2, "{folders:?}");
    assert_eq!(
        std::fs::read(earlier.join("telemetry.csv")).unwrap(),
        earlier_telemetry,
        "the earlier run's telemetry is untouched"
    );
    assert_eq!(
        std::fs::canonicalize(latest_run(&out)).unwrap(),
        std::fs::canonicalize(&folders[1]).unwrap(),
        "latest points at the newer run"
    );
    assert_histogram_files(&earlier);
    assert_histogram_files(&latest_run(&out));
}

/// A tmpfs of a few hundred KiB, unmounted when dropped.
struct TinyDisk {
    path: PathBuf,
}

impl TinyDisk {
    fn mount(path: &Path, size: &str) -> Result<TinyDisk, String> {
        std::fs::create_dir_all(path).unwrap();
        let out = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(path)
            .output()
            .map_err(|e| format!("cannot run mount: {e}"))?;
        if !out.status.success() {
            return Err(format!("mount -t tmpfs failed: {}", text(&out.stderr)));
        }
        Ok(TinyDisk {
            path: path.to_path_buf(),
        })
    }
}

impl Drop for TinyDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.path).status();
    }
}

#[test]
fn a_full_disk_is_reported_at_once_and_the_loop_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let mount_point = dir.path().join("tiny");
    let disk = match TinyDisk::mount(&mount_point, "256k") {
        Ok(disk) => disk,
        Err(reason) => {
            // Mounting needs root (CAP_SYS_ADMIN); the unit test on /dev/full in
            // daemon/src/telemetry.rs still covers the writer.
            eprintln!("skipped: no tiny filesystem for the full-disk test: {reason}");
            return;
        }
    };
    let mut station = Station::start("fulldisk", "default", "default", &disk.path);

    // 1 kHz of ~450-byte rows fills 256 KiB in well under a second.
    let start = Instant::now();
    let faulted = loop {
        let s = station.status();
        if !s["output_fault"].is_null() {
            break s;
        }
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "no output fault in the status: {s}"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    let fault = faulted["output_fault"].as_str().unwrap();
    assert!(fault.contains("No space left on device"), "{fault}");
    assert!(fault.contains("telemetry.csv"), "{fault}");

    // The loop keeps running and the unwritten records keep being counted (waited for: a
    // loaded host may hold the status back for a while; a stuck loop never gets there).
    let later = station.wait_status(Duration::from_secs(30), |s| {
        s["tick"].as_u64() > faulted["tick"].as_u64()
            && s["records_unwritten"].as_u64() > faulted["records_unwritten"].as_u64()
    });
    assert_eq!(later["phase"], "idle");

    let (status, stderr) = station.terminate_daemon();
    assert_eq!(status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("armd: fault: cannot write"),
        "the fault is logged when it happens: {stderr}"
    );
    // The figures reach the terminal whatever the disk does.
    for figure in inchworm_tests::FIGURES {
        assert!(
            stderr
                .lines()
                .any(|l| l.starts_with(&format!("armd: {figure} "))),
            "latency line for {figure} missing: {stderr}"
        );
    }
    assert!(stderr.contains("telemetry records not written"), "{stderr}");
    eprintln!("armd's last words on a full disk:\n{stderr}");
}
