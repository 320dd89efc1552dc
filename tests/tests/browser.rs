//! The report page of the default job rendered by a real browser: Debian's Chromium, headless,
//! takes a screenshot of `report.html`, and the plan view must be on it, drawn.
//!
//! Chromium is required: `apt-get install -y chromium` (`.ci/run` installs it), or name the
//! binary in `ROBCAL_CHROMIUM`. Without it this test fails; it never skips.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use robcal::html::plan::PLAN_COLOURS;
use robcal::job::Job;

/// Screenshot size (px): wide enough for the page, tall enough for all of it.
const WIDTH: usize = 1280;
const HEIGHT: usize = 12000;

/// The Chromium binary: `ROBCAL_CHROMIUM`, else `chromium` on the PATH.
fn chromium() -> PathBuf {
    if let Some(p) = std::env::var_os("ROBCAL_CHROMIUM") {
        return PathBuf::from(p);
    }
    std::env::var_os("PATH")
        .iter()
        .flat_map(std::env::split_paths)
        .map(|d| d.join("chromium"))
        .find(|p| p.is_file())
        .unwrap_or_else(|| {
            panic!(
                "no `chromium` on the PATH: the browser check of report.html needs Debian's \
                 Chromium (apt-get update && apt-get install -y chromium) or ROBCAL_CHROMIUM"
            )
        })
}

/// Renders `page` headless into `png` (the README's flags), killed after two minutes.
fn screenshot(page: &Path, png: &Path) {
    let profile = tempfile::tempdir().unwrap();
    let binary = chromium();
    let mut child = Command::new(&binary)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .arg(format!("--window-size={WIDTH},{HEIGHT}"))
        .arg(format!("--screenshot={}", png.display()))
        .arg(format!("file://{}", page.display()))
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {}: {e}", binary.display()));
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("chromium did not finish the screenshot in 120 s");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(status.success(), "chromium failed: {status}");
}

/// The screenshot as RGB rows.
struct Image {
    width: usize,
    height: usize,
    rgb: Vec<[u8; 3]>,
}

impl Image {
    fn read(path: &Path) -> Image {
        let file = std::io::BufReader::new(std::fs::File::open(path).expect("screenshot"));
        let mut decoder = png::Decoder::new(file);
        decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
        let mut reader = decoder.read_info().expect("a PNG");
        let mut buf = vec![0; reader.output_buffer_size().expect("frame size")];
        let info = reader.next_frame(&mut buf).expect("a frame");
        let channels = info.color_type.samples();
        assert!(
            channels >= 3,
            "a colour screenshot, not {:?}",
            info.color_type
        );
        let (width, height) = (info.width as usize, info.height as usize);
        let rgb = (0..height)
            .flat_map(|y| {
                let row = &buf[y * info.line_size..];
                (0..width).map(move |x| {
                    let p = &row[x * channels..];
                    [p[0], p[1], p[2]]
                })
            })
            .collect();
        Image { width, height, rgb }
    }

    fn at(&self, x: usize, y: usize) -> [u8; 3] {
        self.rgb[y * self.width + x]
    }

    /// Every pixel of exactly `colour`, as (x, y).
    fn find(&self, colour: [u8; 3]) -> Vec<(usize, usize)> {
        (0..self.height)
            .flat_map(|y| (0..self.width).map(move |x| (x, y)))
            .filter(|&(x, y)| self.at(x, y) == colour)
            .collect()
    }
}

fn rgb(hex: &str) -> [u8; 3] {
    let v = u32::from_str_radix(hex.trim_start_matches('#'), 16).unwrap();
    [(v >> 16) as u8, (v >> 8) as u8, v as u8]
}

#[test]
fn chromium_draws_the_plan_view() {
    let job_file = robcal_tests::workspace_root().join("configs/jobs/irb2000-virtual.toml");
    let job = Job::read(&job_file).unwrap();
    let out = robcal_tests::run_into_temp(&job_file);
    let png = out.join("report.png");
    screenshot(&out.join("report.html"), &png);
    let image = Image::read(&png);
    assert_eq!((image.width, image.height), (WIDTH, HEIGHT));
    // The calibration points' colour is the plan view's alone: where it is, the view is.
    let calibration = image.find(rgb(PLAN_COLOURS[0]));
    assert!(
        calibration.len() >= 1000,
        "{}: only {} pixels of calibration points",
        png.display(),
        calibration.len()
    );
    let (x0, x1) = calibration
        .iter()
        .fold((usize::MAX, 0), |(lo, hi), &(x, _)| (lo.min(x), hi.max(x)));
    let (y0, y1) = calibration
        .iter()
        .fold((usize::MAX, 0), |(lo, hi), &(_, y)| (lo.min(y), hi.max(y)));
    // Both views of a region side by side, and the five regions' rows one under the other.
    let half = WIDTH / 2;
    assert!(
        calibration.iter().any(|&(x, _)| x < half) && calibration.iter().any(|&(x, _)| x > half),
        "{}: calibration points in only one column of views",
        png.display()
    );
    let rows = job.volumes.len() - 1;
    assert!(
        y1 - y0 >= rows * 400,
        "{}: calibration points only between rows {y0} and {y1}",
        png.display()
    );
    // Inside that area: the views' backgrounds, grid and the held-out markers are drawn.
    let area = (y0..=y1).flat_map(|y| (x0..=x1).map(move |x| (x, y)));
    let (mut drawn, mut total) = (0usize, 0usize);
    for (x, y) in area {
        total += 1;
        drawn += usize::from(image.at(x, y) != [255, 255, 255]);
    }
    assert!(
        drawn * 4 >= total,
        "{}: the plan view is mostly blank ({drawn} of {total} pixels drawn)",
        png.display()
    );
    let held_out = image
        .find(rgb(PLAN_COLOURS[1]))
        .into_iter()
        .filter(|&(x, y)| (x0..=x1).contains(&x) && (y0..=y1).contains(&y))
        .count();
    assert!(
        held_out >= 200,
        "{}: {held_out} pixels of held-out markers",
        png.display()
    );
    println!("screenshot: {}", png.display());
}
