//! Headless Chromium (Debian's `chromium` package) driven by its command line:
//! `--dump-dom` for the page's DOM after it ran, `--screenshot` for a PNG,
//! `--enable-logging=stderr` for the console. A missing browser is installed
//! once with apt-get when this runs as root (`debian_tool`); otherwise the test
//! that needs it fails, saying what to install.
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The browser: `$CHROMIUM`, else `chromium` on the PATH, else installed with
/// apt-get when running as root. Panics with what to install.
pub fn chromium() -> PathBuf {
    if let Some(p) = std::env::var_os("CHROMIUM") {
        return PathBuf::from(p);
    }
    crate::debian_tool::find_or_install("chromium", "chromium").unwrap_or_else(|| {
        panic!(
            "headless Chromium is needed for this test and was not found: install Debian's \
             `chromium` package (apt-get install -y chromium; .ci/run does this), or set \
             CHROMIUM to the browser's path"
        )
    })
}

/// What one headless run of a page gave.
pub struct PageRun {
    /// The serialised DOM (empty for a screenshot run).
    pub dom: String,
    /// The page's console lines (`CONSOLE` entries of Chromium's log).
    pub console: Vec<String>,
}

/// What the browser offers the page for 3D.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Graphics {
    /// WebGL through the software renderer (SwiftShader): no GPU needed.
    SoftwareWebGl,
    /// No WebGL at all (`--disable-3d-apis`), as in a browser with it turned off.
    NoWebGl,
}

impl Graphics {
    fn flags(self) -> &'static [&'static str] {
        match self {
            Graphics::SoftwareWebGl => &["--use-angle=swiftshader", "--enable-unsafe-swiftshader"],
            Graphics::NoWebGl => &["--disable-3d-apis"],
        }
    }
}

/// Runs `url` for `virtual_ms` of virtual time, then does `action`. Virtual
/// time stands still while a request is open, so a page that streams must end
/// its stream (the live view's `?messages=N`) for the run to finish.
fn run(
    url: &str,
    virtual_ms: u64,
    window: (u32, u32),
    graphics: Graphics,
    action: &[String],
) -> PageRun {
    let profile = tempfile::tempdir().expect("profile folder");
    let mut cmd = Command::new(chromium());
    cmd.args([
        "--headless",
        "--no-sandbox",
        "--no-first-run",
        "--disable-extensions",
        "--disable-background-networking",
        "--hide-scrollbars",
        "--enable-logging=stderr",
        "--v=0",
    ])
    .args(graphics.flags())
    .arg(format!("--user-data-dir={}", profile.path().display()))
    .arg(format!("--window-size={},{}", window.0, window.1));
    cmd.arg(format!("--virtual-time-budget={virtual_ms}"));
    cmd.args(action).arg(url);
    cmd.stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let mut child = cmd
        .spawn()
        .unwrap_or_else(|e| panic!("starting {}: {e}", chromium().display()));
    // Drain both pipes while waiting: a dumped DOM is megabytes (the page
    // embeds its run), far beyond a pipe's buffer, and a browser blocked on
    // a full pipe never exits.
    let drain = |mut pipe: Box<dyn std::io::Read + Send>| {
        std::thread::spawn(move || {
            let mut bytes = Vec::new();
            let _ = pipe.read_to_end(&mut bytes);
            bytes
        })
    };
    let stdout = drain(Box::new(child.stdout.take().expect("piped stdout")));
    let stderr = drain(Box::new(child.stderr.take().expect("piped stderr")));
    let start = Instant::now();
    let limit = Duration::from_secs(120);
    while child.try_wait().expect("try_wait").is_none() {
        if start.elapsed() > limit {
            let _ = child.kill();
            panic!("chromium did not finish {url} within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let dom = stdout.join().expect("stdout reader");
    let stderr = stderr.join().expect("stderr reader");
    let stderr = String::from_utf8_lossy(&stderr);
    PageRun {
        dom: String::from_utf8_lossy(&dom).into_owned(),
        console: stderr
            .lines()
            .filter(|l| l.contains(":CONSOLE"))
            .map(str::to_string)
            .collect(),
    }
}

/// The DOM of `url` after `virtual_ms`, and its console (WebGL by software).
pub fn dump_dom(url: &str, virtual_ms: u64, window: (u32, u32)) -> PageRun {
    dump_dom_with(url, virtual_ms, window, Graphics::SoftwareWebGl)
}

/// The DOM of `url` after `virtual_ms` with `graphics`, and its console.
pub fn dump_dom_with(
    url: &str,
    virtual_ms: u64,
    window: (u32, u32),
    graphics: Graphics,
) -> PageRun {
    run(
        url,
        virtual_ms,
        window,
        graphics,
        &["--dump-dom".to_string()],
    )
}

/// A PNG of `url` after `virtual_ms`, written to `png`, and the console (WebGL by software).
pub fn screenshot(url: &str, virtual_ms: u64, window: (u32, u32), png: &Path) -> PageRun {
    screenshot_with(url, virtual_ms, window, Graphics::SoftwareWebGl, png)
}

/// A PNG of `url` after `virtual_ms` with `graphics`, written to `png`, and the console.
pub fn screenshot_with(
    url: &str,
    virtual_ms: u64,
    window: (u32, u32),
    graphics: Graphics,
    png: &Path,
) -> PageRun {
    let run = run(
        url,
        virtual_ms,
        window,
        graphics,
        &[format!("--screenshot={}", png.display())],
    );
    assert!(png.exists(), "chromium wrote no screenshot of {url}");
    run
}

/// The JSON the walk page keeps in `<pre id="probe">`, read from a dumped DOM.
pub fn probe(dom: &str) -> serde_json::Value {
    let start = dom
        .find("id=\"probe\"")
        .and_then(|i| dom[i..].find('>').map(|j| i + j + 1))
        .unwrap_or_else(|| {
            panic!(
                "no #probe in the page's DOM:\n{}",
                &dom[..dom.len().min(2000)]
            )
        });
    let end = start + dom[start..].find("</pre>").expect("</pre> after #probe");
    let text = dom[start..end]
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&amp;", "&");
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("#probe is not JSON ({e}): {text}"))
}

/// An RGB(A) picture, decoded.
pub struct Picture {
    pub width: u32,
    pub height: u32,
    channels: usize,
    bytes: Vec<u8>,
}

impl Picture {
    pub fn read(path: &Path) -> Picture {
        let data =
            std::fs::read(path).unwrap_or_else(|e| panic!("reading {}: {e}", path.display()));
        let mut decoder = png::Decoder::new(std::io::Cursor::new(data));
        decoder.set_transformations(png::Transformations::EXPAND);
        let mut reader = decoder.read_info().expect("a PNG");
        let mut bytes = vec![0; reader.output_buffer_size().expect("a size")];
        let info = reader.next_frame(&mut bytes).expect("one frame");
        let channels = match info.color_type {
            png::ColorType::Rgb => 3,
            png::ColorType::Rgba => 4,
            other => panic!("{}: colour type {other:?}", path.display()),
        };
        Picture {
            width: info.width,
            height: info.height,
            channels,
            bytes,
        }
    }

    pub fn rgb(&self, x: u32, y: u32) -> [u8; 3] {
        let i = (y as usize * self.width as usize + x as usize) * self.channels;
        [self.bytes[i], self.bytes[i + 1], self.bytes[i + 2]]
    }

    /// Pixels in the rectangle (x, y, w, h) for which `test` holds.
    pub fn count(&self, rect: [u32; 4], test: impl Fn([u8; 3]) -> bool) -> usize {
        let [x0, y0, w, h] = rect;
        let mut n = 0;
        for y in y0..(y0 + h).min(self.height) {
            for x in x0..(x0 + w).min(self.width) {
                n += test(self.rgb(x, y)) as usize;
            }
        }
        n
    }
}

/// The walk page's link colour (#e8833a) under its lighting: orange, not red or yellow.
pub fn is_link_orange([r, g, b]: [u8; 3]) -> bool {
    let (r, g, b) = (r as i32, g as i32, b as i32);
    r > 110 && r - g > 35 && g - b > 20 && r - g < 150
}
