//! The web face (`--ui`) in a real browser: Debian's `chromium` driven by
//! `chromedriver` over WebDriver, against the `rcx-emu` binary. Without
//! them these tests print `SKIPPED: …` (and fail under `CI=true`). The
//! Host/Origin checks and the `--lcd-png` goldens need no browser.
//!
//! Goldens: `crates/rcx-emu/tests/data/lcd/*.png`; re-bless after a
//! deliberate change of the drawing with
//! `RCX_BLESS=1 cargo test --release -p rcx-emu --test web lcd_png`.

use std::io::{BufRead, BufReader};
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use rcx_suite::{skip, which, BRICKOS_SREC};
use serde_json::{json, Value};

const W3C_ELEMENT: &str = "element-6066-11e4-a52e-4f735466cecf";

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// One browser test at a time: two cores are shared with the emulator.
fn serial() -> MutexGuard<'static, ()> {
    ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner())
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rcx-emu-web-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free port")
}

/// Wait until `f` gives `Some`, up to `limit`.
fn wait_for<T>(limit: Duration, mut f: impl FnMut() -> Option<T>) -> Option<T> {
    let t0 = Instant::now();
    loop {
        if let Some(v) = f() {
            return Some(v);
        }
        if t0.elapsed() > limit {
            return None;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// A running `rcx-emu --ui …`, its stderr collected; killed on drop.
struct Emu {
    child: Child,
    url: String,
    log: Arc<Mutex<String>>,
}

impl Emu {
    fn start(args: &[&str]) -> Emu {
        let mut child = Command::new(env!("CARGO_BIN_EXE_rcx-emu"))
            .args(["--ui", "--ui-port", "0"])
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start rcx-emu");
        let log = Arc::new(Mutex::new(String::new()));
        let (tx, rx) = mpsc::channel();
        let stderr = child.stderr.take().expect("stderr");
        let sink = log.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if let Some(url) = line.strip_prefix("rcx-emu: the brick's face is at ") {
                    let _ = tx.send(url.to_string());
                }
                if let Ok(mut l) = sink.lock() {
                    l.push_str(&line);
                    l.push('\n');
                }
            }
        });
        let url = rx
            .recv_timeout(Duration::from_secs(20))
            .unwrap_or_else(|_| panic!("no URL from rcx-emu: {}", log.lock().unwrap()));
        Emu { child, url, log }
    }

    fn log(&self) -> String {
        self.log.lock().map(|l| l.clone()).unwrap_or_default()
    }

    /// SIGTERM, and wait for the exit (the events file is complete then).
    fn stop(&mut self) {
        // SAFETY: signalling our own child.
        unsafe {
            libc::kill(self.child.id() as i32, libc::SIGTERM);
        }
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_secs(10) {
            if let Ok(Some(status)) = self.child.try_wait() {
                assert!(status.success(), "rcx-emu: {status:?}\n{}", self.log());
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        panic!("rcx-emu did not stop on SIGTERM");
    }
}

impl Drop for Emu {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// chromedriver with one headless chromium session.
struct Browser {
    driver: Child,
    base: String,
    session: String,
    _profile: PathBuf,
}

impl Browser {
    /// `None` (after SKIPPED, a failure under CI) without chromium/chromedriver.
    fn open(name: &str) -> Option<Browser> {
        let (Some(chromium), Some(driver)) = (
            which("chromium").or_else(|| which("chromium-browser")),
            which("chromedriver"),
        ) else {
            skip("chromium and chromedriver are not installed (Debian packages chromium, chromium-driver)");
            return None;
        };
        let port = free_port();
        let driver = Command::new(driver)
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("start chromedriver");
        let base = format!("http://127.0.0.1:{port}");
        let ready = wait_for(Duration::from_secs(20), || {
            let v: Value = ureq::get(&format!("{base}/status"))
                .call()
                .ok()?
                .into_json()
                .ok()?;
            v["value"]["ready"].as_bool().filter(|r| *r)
        });
        assert!(ready.is_some(), "chromedriver did not start");
        let profile = temp_dir(&format!("profile-{name}"));
        let caps = json!({
            "capabilities": { "alwaysMatch": {
                "browserName": "chrome",
                "goog:chromeOptions": {
                    "binary": chromium,
                    "args": ["--headless=new", "--no-sandbox", "--disable-gpu",
                             "--disable-dev-shm-usage", "--window-size=1200,900",
                             format!("--user-data-dir={}", profile.display())],
                },
                "goog:loggingPrefs": { "browser": "ALL" },
            }}
        });
        let mut b = Browser {
            driver,
            base,
            session: String::new(),
            _profile: profile,
        };
        let v = b.post("/session", caps);
        b.session = v["sessionId"]
            .as_str()
            .unwrap_or_else(|| panic!("no WebDriver session: {v}"))
            .to_string();
        Some(b)
    }

    fn post(&self, path: &str, body: Value) -> Value {
        let url = format!("{}{}", self.base, path);
        match ureq::post(&url).send_json(body) {
            Ok(r) => r.into_json::<Value>().expect("JSON")["value"].clone(),
            Err(ureq::Error::Status(code, r)) => {
                panic!(
                    "WebDriver {path}: {code} {}",
                    r.into_string().unwrap_or_default()
                )
            }
            Err(e) => panic!("WebDriver {path}: {e}"),
        }
    }

    fn get(&self, path: &str) -> Value {
        let url = format!("{}{}", self.base, path);
        ureq::get(&url)
            .call()
            .unwrap_or_else(|e| panic!("WebDriver {path}: {e}"))
            .into_json::<Value>()
            .expect("JSON")["value"]
            .clone()
    }

    fn s(&self, path: &str) -> String {
        format!("/session/{}{}", self.session, path)
    }

    fn goto(&self, url: &str) {
        self.post(&self.s("/url"), json!({ "url": url }));
    }

    /// Run `script` (a function body) in the page and return its value.
    fn js(&self, script: &str) -> Value {
        self.post(
            &self.s("/execute/sync"),
            json!({ "script": script, "args": [] }),
        )
    }

    fn click(&self, css: &str) {
        let el = self.post(
            &self.s("/element"),
            json!({ "using": "css selector", "value": css }),
        );
        let id = el[W3C_ELEMENT].as_str().expect("element id").to_string();
        self.post(&self.s(&format!("/element/{id}/click")), json!({}));
    }

    /// Browser console entries at level SEVERE (errors) since the last call.
    fn console_errors(&self) -> Vec<String> {
        let v = self.post(&self.s("/se/log"), json!({ "type": "browser" }));
        v.as_array()
            .map(|a| {
                a.iter()
                    .filter(|e| e["level"] == "SEVERE")
                    .map(|e| e["message"].as_str().unwrap_or("").to_string())
                    .collect()
            })
            .unwrap_or_default()
    }

    fn wait_js(&self, what: &str, limit: Duration, script: &str) -> Value {
        wait_for(limit, || {
            let v = self.js(script);
            (!v.is_null() && v != json!(false)).then_some(v)
        })
        .unwrap_or_else(|| panic!("timed out waiting for {what}"))
    }

    /// Open the face and wait for its WebSocket.
    fn open_face(&self, url: &str) {
        self.goto(url);
        self.wait_js(
            "the page to connect",
            Duration::from_secs(20),
            "return window.rcx && window.rcx.connected && window.rcx.tick !== null;",
        );
    }

    /// A PNG of the page as the browser draws it.
    fn screenshot(&self) -> Vec<u8> {
        use base64::Engine;
        let v = self.get(&self.s("/screenshot"));
        base64::engine::general_purpose::STANDARD
            .decode(v.as_str().expect("base64 PNG"))
            .expect("a PNG")
    }

    /// Names of the segments the page shows lit.
    fn lit_segments(&self) -> Vec<String> {
        let v = self.js(
            "return Array.from(document.querySelectorAll('#lcd .seg.on')).map(e => e.id.replace('seg-', ''));",
        );
        let mut names: Vec<String> = v
            .as_array()
            .expect("list")
            .iter()
            .map(|s| s.as_str().unwrap_or("").to_string())
            .collect();
        names.sort();
        names
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        if !self.session.is_empty() {
            let _ = ureq::delete(&format!("{}/session/{}", self.base, self.session)).call();
        }
        let _ = self.driver.kill();
        let _ = self.driver.wait();
    }
}

fn read_events(path: &Path) -> Vec<Value> {
    std::fs::read_to_string(path)
        .unwrap_or_default()
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect()
}

/// The segment names lit in a 9-byte LCD RAM as the events file has it.
fn segments_of_event(e: &Value) -> Vec<String> {
    let hex = e["ram"].as_str().expect("ram");
    let mut ram = [0u8; 9];
    for (i, b) in ram.iter_mut().enumerate() {
        *b = u8::from_str_radix(&hex[2 * i..2 * i + 2], 16).expect("hex");
    }
    let mut names: Vec<String> = if e["on"] == json!(true) {
        rcx::lcd::segments_of(&ram)
            .iter()
            .map(|s| s.to_string())
            .collect()
    } else {
        Vec::new()
    };
    names.sort();
    names
}

/// Pause from the page, let the merged LCD message through, and compare
/// the page's lit segments with the emulator's LCD RAM (its last `lcd`
/// event once it has stopped).
fn assert_dom_matches_lcd_ram(b: &Browser, emu: &mut Emu, events: &Path) {
    b.click("#pause");
    b.wait_js(
        "the pause",
        Duration::from_secs(10),
        "return window.rcx.tick.paused;",
    );
    std::thread::sleep(Duration::from_millis(300));
    let dom = b.lit_segments();
    emu.stop();
    let ev = read_events(events);
    let last = ev
        .iter()
        .rev()
        .find(|e| e["kind"] == "lcd")
        .expect("an lcd event");
    assert_eq!(
        dom,
        segments_of_event(last),
        "page vs LCD RAM {}",
        last["ram"]
    );
    assert!(!dom.is_empty(), "something is lit");
}

#[test]
fn page_loads_clean_and_its_run_button_presses_run() {
    let _one = serial();
    let Some(b) = Browser::open("run") else {
        return;
    };
    let dir = temp_dir("run");
    let events = dir.join("events.jsonl");
    let mut emu = Emu::start(&[
        "--ir",
        "none",
        "--speed",
        "1",
        "--events",
        events.to_str().unwrap(),
    ]);
    b.open_face(&emu.url);
    let segs = b.js("return document.querySelectorAll('#lcd [data-byte]').length;");
    assert!(
        segs.as_u64().unwrap_or(0) > 60,
        "the glass has every segment: {segs}"
    );
    b.click("[data-button=run]");
    b.wait_js(
        "the Run press in the page's event list",
        Duration::from_secs(10),
        "return Array.from(document.querySelectorAll('#events li')).some(li => li.textContent.includes('button run down'));",
    );
    // the release follows at least 50 ms later: stop only once it is out too
    b.wait_js(
        "the Run release in the page's event list",
        Duration::from_secs(10),
        "return Array.from(document.querySelectorAll('#events li')).some(li => li.textContent.includes('button run up'));",
    );
    let errors = b.console_errors();
    assert!(errors.is_empty(), "console errors: {errors:?}");
    emu.stop();
    let ev = read_events(&events);
    let presses: Vec<&Value> = ev
        .iter()
        .filter(|e| e["kind"] == "button" && e["button"] == "run")
        .collect();
    assert_eq!(presses.len(), 2, "down and up: {presses:?}");
    assert_eq!(presses[0]["pressed"], json!(true));
    let held = presses[1]["state"].as_u64().unwrap() - presses[0]["state"].as_u64().unwrap();
    assert!(
        held >= 50 * 16_000,
        "a click is held at least 50 ms: {held}"
    );
}

#[test]
fn lit_segments_equal_the_lcd_ram_for_brickos_idle() {
    let _one = serial();
    if !Path::new(BRICKOS_SREC).exists() {
        skip("brickOS is not installed (Debian package brickos)");
        return;
    }
    let Some(b) = Browser::open("idle") else {
        return;
    };
    let dir = temp_dir("idle");
    let events = dir.join("events.jsonl");
    let mut emu = Emu::start(&[
        "--ir",
        "none",
        "--speed",
        "1",
        "--firmware",
        BRICKOS_SREC,
        "--events",
        events.to_str().unwrap(),
    ]);
    b.open_face(&emu.url);
    // brickOS draws its idle screen within its first second.
    b.wait_js(
        "brickOS's idle screen",
        Duration::from_secs(20),
        "return window.rcx.tick.state > 24000000;",
    );
    assert_dom_matches_lcd_ram(&b, &mut emu, &events);
    let errors = b.console_errors();
    assert!(errors.is_empty(), "console errors: {errors:?}");
}

/// The number brickOS's `lcd_int` shows, from the LCD text `[  42 ] …`.
fn shown_number(text: &str) -> Option<i64> {
    let field = text.strip_prefix('[')?.split(']').next()?;
    field.replace([' ', '.'], "").parse().ok()
}

/// Whether dll, the cross compiler and the brickOS kit are here (else SKIPPED).
fn have_brickos_kit() -> bool {
    for t in ["dll", "h8300-hms-gcc", "make"] {
        if which(t).is_none() {
            skip(&format!(
                "{t} is not installed (Debian packages brickos, gcc-h8300-hms, make)"
            ));
            return false;
        }
    }
    if !Path::new(BRICKOS_SREC).exists() || !Path::new("/usr/lib/brickos/Makefile.user").exists() {
        skip("brickOS and its kit are not installed (Debian package brickos)");
        return false;
    }
    true
}

/// Build tests/data/brickos/light.c into `dir/light.lx` with the kit's Makefile rules.
fn build_light(dir: &Path) {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    std::fs::copy(
        here.join("../../tests/data/brickos/light.c"),
        dir.join("light.c"),
    )
    .unwrap();
    std::fs::copy(
        here.join("../../tests/data/brickos/Makefile"),
        dir.join("Makefile"),
    )
    .unwrap();
    let made = Command::new("make")
        .args(["NODEPS=1", "light.lx"])
        .current_dir(dir)
        .output()
        .expect("make");
    assert!(
        made.status.success(),
        "make light.lx: {}",
        String::from_utf8_lossy(&made.stderr)
    );
}

/// `dll -e light.lx` into the brick on the pty at `link`.
fn run_light(dir: &Path, link: &Path) {
    // dll loses sync when its host process gets no CPU for > 70 ms inside a
    // packet (docs/ir-link.md, "dll and host stalls"), which a browser on a
    // 2-core machine can cause: run it again, as a user would.
    let mut last = String::new();
    for attempt in 1..=3 {
        let dll = Command::new("dll")
            .arg(format!("--tty={}", link.display()))
            .args(["-e", "light.lx"])
            .current_dir(dir)
            .output()
            .expect("dll");
        if dll.status.success() {
            return;
        }
        last = String::from_utf8_lossy(&dll.stderr).into_owned();
        eprintln!("dll attempt {attempt} failed (host stall?): {last}");
    }
    panic!("dll failed three times: {last}");
}

#[test]
fn light_slider_changes_what_a_brickos_program_reads() {
    let _one = serial();
    if !have_brickos_kit() {
        return;
    }
    let Some(b) = Browser::open("light") else {
        return;
    };
    let dir = temp_dir("light");
    build_light(&dir);
    let events = dir.join("events.jsonl");
    let link = dir.join("rcx");
    let mut emu = Emu::start(&[
        "--ir",
        &format!("pty:{}", link.display()),
        "--speed",
        "10",
        "--firmware",
        BRICKOS_SREC,
        "--events",
        events.to_str().unwrap(),
    ]);
    b.open_face(&emu.url);
    b.wait_js(
        "brickOS to boot",
        Duration::from_secs(20),
        "return window.rcx.tick.state > 24000000;",
    );
    run_light(&dir, &link);
    b.wait_js(
        "the download in the page",
        Duration::from_secs(10),
        "return document.getElementById('progress').textContent.includes('done');",
    );
    let set_light = |pct: u32| {
        b.js(&format!(
            "const box = document.querySelector('.sensor[data-input=\"1\"]');
             const sel = box.querySelector('select');
             if (sel.value !== 'light') {{ sel.value = 'light'; sel.dispatchEvent(new Event('change')); }}
             const r = box.querySelector('input[type=range]');
             r.value = {pct}; r.dispatchEvent(new Event('input'));
             return true;"
        ));
    };
    for pct in [20i64, 75] {
        set_light(pct as u32);
        // light:P is LEGO's percentage; brickOS's LIGHT() = 147 - raw/7 of it
        let raw = rcx::SensorSpec::Light(pct as f64).raw(0, 0, true);
        let want = 147 - i64::from(raw) / 7;
        let shown = wait_for(Duration::from_secs(20), || {
            let text = b.js("return window.rcx.lcd.text;");
            shown_number(text.as_str()?).filter(|n| (n - want).abs() <= 2)
        });
        if shown.is_none() {
            let page = b.js("return window.rcx.lcd.text;");
            emu.stop();
            let ev = read_events(&events);
            let lcd: Vec<&Value> = ev.iter().filter(|e| e["kind"] == "lcd").collect();
            panic!(
                "the program does not show about {want} (light:{pct}): page LCD {page}, emulator's last LCD events {:?}\n{}",
                &lcd[lcd.len().saturating_sub(3)..],
                emu.log()
            );
        }
    }
    if let Some(path) = std::env::var_os("RCX_SCREENSHOT") {
        // The README's picture (docs/web.md):
        // `RCX_SCREENSHOT=$PWD/docs/web-face.png cargo test --release -p rcx-emu --test web light_slider`.
        std::fs::write(&path, b.screenshot()).expect("write the screenshot");
    }
    // The running program's display, segment for segment.
    assert_dom_matches_lcd_ram(&b, &mut emu, &events);
    let errors = b.console_errors();
    assert!(errors.is_empty(), "console errors: {errors:?}");
}

#[test]
fn sound_is_muted_until_the_toggle_and_then_plays_tones() {
    let _one = serial();
    let Some(b) = Browser::open("sound") else {
        return;
    };
    let mut emu = Emu::start(&["--ir", "none", "--speed", "1"]);
    b.open_face(&emu.url);
    assert_eq!(
        b.js("return window.rcx.sound.enabled;"),
        json!(false),
        "muted by default"
    );
    b.click("#sound");
    assert_eq!(b.js("return window.rcx.sound.enabled;"), json!(true));
    assert_eq!(
        b.js("return document.getElementById('sound').getAttribute('aria-pressed');"),
        json!("true")
    );
    // A reset powers the brick on again: the open ROM's power-on beep.
    b.click("#reset");
    let heard = b.wait_js(
        "a tone through Web Audio",
        Duration::from_secs(10),
        "return window.rcx.sound.heard.length > 0 && window.rcx.sound.heard;",
    );
    let f = heard[0].as_f64().unwrap();
    assert!((100.0..20_000.0).contains(&f), "{heard}");
    assert_eq!(b.js("return window.rcx.sound.context;"), json!("running"));
    b.click("#sound");
    assert_eq!(b.js("return window.rcx.sound.enabled;"), json!(false));
    let errors = b.console_errors();
    assert!(errors.is_empty(), "console errors: {errors:?}");
    emu.stop();
}

#[test]
fn two_tabs_stay_live_and_a_closed_tab_leaves_nothing() {
    let _one = serial();
    let Some(b) = Browser::open("tabs") else {
        return;
    };
    let mut emu = Emu::start(&["--ir", "none", "--speed", "1"]);
    b.open_face(&emu.url);
    let first = b.get(&b.s("/window")).as_str().unwrap().to_string();
    let second = b.post(&b.s("/window/new"), json!({ "type": "tab" }))["handle"]
        .as_str()
        .unwrap()
        .to_string();
    b.post(&b.s("/window"), json!({ "handle": second }));
    b.open_face(&emu.url);
    assert!(
        wait_for(Duration::from_secs(5), || emu
            .log()
            .contains("(2 open)")
            .then_some(()))
        .is_some(),
        "{}",
        emu.log()
    );
    for handle in [&first, &second, &first, &second] {
        b.post(&b.s("/window"), json!({ "handle": handle }));
        let t0 = b.js("return window.rcx.tick.state;").as_u64().unwrap();
        b.wait_js(
            "time to move on in this tab",
            Duration::from_secs(5),
            &format!("return window.rcx.tick.state > {t0};"),
        );
    }
    // Close the second tab: the server forgets it.
    b.post(&b.s("/window"), json!({ "handle": second }));
    ureq::delete(&format!("{}{}", b.base, b.s("/window")))
        .call()
        .expect("close tab");
    assert!(
        wait_for(Duration::from_secs(5), || emu
            .log()
            .contains("closed (1 open)")
            .then_some(()))
        .is_some(),
        "{}",
        emu.log()
    );
    b.post(&b.s("/window"), json!({ "handle": first }));
    let t0 = b.js("return window.rcx.tick.state;").as_u64().unwrap();
    b.wait_js(
        "the first tab to stay live",
        Duration::from_secs(5),
        &format!("return window.rcx.tick.state > {t0};"),
    );
    emu.stop();
}

/// An HTTP request to the face with these headers; the status code.
fn status_with(url: &str, headers: &[(&str, &str)]) -> u16 {
    let mut req = ureq::get(url);
    for (k, v) in headers {
        req = req.set(k, v);
    }
    match req.call() {
        Ok(r) => r.status(),
        Err(ureq::Error::Status(code, _)) => code,
        Err(e) => panic!("{url}: {e}"),
    }
}

#[test]
fn only_its_own_origin_may_load_or_drive_the_face() {
    let _one = serial();
    let emu = Emu::start(&["--ir", "none", "--speed", "1"]);
    let url = emu.url.clone();
    assert!(
        url.starts_with("http://127.0.0.1:"),
        "loopback by default: {url}"
    );
    let host = url
        .trim_start_matches("http://")
        .trim_end_matches('/')
        .to_string();
    assert_eq!(status_with(&url, &[]), 200);
    assert_eq!(status_with(&format!("{url}app.js"), &[]), 200);
    assert_eq!(status_with(&url, &[("Host", "evil.example")]), 403);
    assert_eq!(status_with(&url, &[("Origin", "http://evil.example")]), 403);
    assert_eq!(
        status_with(&url, &[("Origin", &format!("http://{host}"))]),
        200
    );
    // The WebSocket: another site's page is refused, the face's own is served.
    let ws = format!("ws://{host}/ws");
    let try_ws = |origin: Option<&str>| {
        use tungstenite::client::IntoClientRequest;
        let mut req = ws.as_str().into_client_request().unwrap();
        if let Some(o) = origin {
            req.headers_mut().insert("Origin", o.parse().unwrap());
        }
        tungstenite::connect(req)
    };
    for bad in [Some("http://evil.example"), None] {
        match try_ws(bad) {
            Err(tungstenite::Error::Http(r)) => assert_eq!(r.status(), 403, "{bad:?}"),
            other => panic!("{bad:?} was not refused: {:?}", other.map(|_| ())),
        }
    }
    let (mut socket, _) = try_ws(Some(&format!("http://{host}"))).expect("own origin");
    let first = socket.read().expect("snapshot");
    let v: Value = serde_json::from_str(first.to_text().unwrap()).unwrap();
    assert_eq!(v["t"], "snapshot");
    // A malformed command is ignored, and the face keeps serving.
    socket
        .send(tungstenite::Message::text(
            "{\"cmd\":\"press\",\"button\":\"nope\"}",
        ))
        .unwrap();
    socket.send(tungstenite::Message::text("not json")).unwrap();
    let next = socket.read().expect("a message after bad commands");
    assert!(next.is_text());
    drop(socket);
    assert!(
        wait_for(Duration::from_secs(5), || emu
            .log()
            .contains("ignored a command")
            .then_some(()))
        .is_some(),
        "{}",
        emu.log()
    );
}

/// Decoded RGBA pixels of a PNG.
fn pixels(png: &[u8]) -> (u32, u32, Vec<u8>) {
    let p = resvg::tiny_skia::Pixmap::decode_png(png).expect("a PNG");
    (p.width(), p.height(), p.data().to_vec())
}

/// `--lcd-png` after a run must match the committed golden (pixels).
fn check_lcd_png(name: &str, args: &[&str]) {
    let dir = temp_dir(&format!("png-{name}"));
    let out = dir.join("lcd.png");
    let run = Command::new(env!("CARGO_BIN_EXE_rcx-emu"))
        .args(args)
        .arg("--lcd-png")
        .arg(&out)
        .output()
        .expect("run rcx-emu");
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let got = std::fs::read(&out).expect("the picture");
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("tests/data/lcd/{name}.png"));
    if std::env::var_os("RCX_BLESS").is_some() {
        std::fs::create_dir_all(golden.parent().unwrap()).unwrap();
        std::fs::write(&golden, &got).unwrap();
        eprintln!("blessed {}", golden.display());
        return;
    }
    let want = std::fs::read(&golden).unwrap_or_else(|e| {
        panic!(
            "{}: {e} (RCX_BLESS=1 cargo test --release -p rcx-emu --test web lcd_png makes it)",
            golden.display()
        )
    });
    assert!(
        pixels(&got) == pixels(&want),
        "{} differs from {} (re-bless with RCX_BLESS=1 after a deliberate change)",
        out.display(),
        golden.display()
    );
}

#[test]
fn lcd_png_of_the_open_rom_matches_its_golden() {
    check_lcd_png("open-rom-3s", &["--for", "3s"]);
}

#[test]
fn lcd_png_of_brickos_matches_its_golden() {
    if !Path::new(BRICKOS_SREC).exists() {
        skip("brickOS is not installed (Debian package brickos)");
        return;
    }
    check_lcd_png("brickos-2s", &["--firmware", BRICKOS_SREC, "--for", "2s"]);
}

/// CPU seconds (user + system) the process `pid` has used.
fn cpu_seconds(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).expect("/proc stat");
    // Fields after the command name (which is in parentheses).
    let rest = &stat[stat.rfind(')').expect("stat") + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap();
    // SAFETY: sysconf has no preconditions.
    ticks / unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as f64
}

/// The benchmark command for the web face's cost (not a timed test; run it
/// by name):
///
/// `RCX_WEB_BENCH_SECS=120 cargo test --release -p rcx-emu --test web -- --ignored web_face_cost --nocapture`
///
/// 1. brickOS at `--speed 1`: the emulator's CPU over the interval with no
///    page, then with one page open; prints both and the difference in % of
///    one core (the goal is at most 5 %).
/// 2. brickOS showing a changing number at `--speed max` with a page open:
///    the LCD messages the page got and the shortest wall-time gap between
///    two (the goal is at least 20 ms).
#[test]
#[ignore]
fn web_face_cost() {
    let _one = serial();
    if !Path::new(BRICKOS_SREC).exists() {
        skip("brickOS is not installed (Debian package brickos)");
        return;
    }
    let secs: u64 = std::env::var("RCX_WEB_BENCH_SECS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(120);
    let interval = Duration::from_secs(secs);
    let emu = Emu::start(&["--ir", "none", "--speed", "1", "--firmware", BRICKOS_SREC]);
    let pid = emu.child.id();
    std::thread::sleep(Duration::from_secs(2));
    let c0 = cpu_seconds(pid);
    std::thread::sleep(interval);
    let idle = (cpu_seconds(pid) - c0) / interval.as_secs_f64();
    let Some(b) = Browser::open("bench") else {
        return;
    };
    b.open_face(&emu.url);
    std::thread::sleep(Duration::from_secs(2));
    let c1 = cpu_seconds(pid);
    std::thread::sleep(interval);
    let open = (cpu_seconds(pid) - c1) / interval.as_secs_f64();
    println!(
        "web face at --speed 1 over {secs} s: no page {:.2} % of a core, one page {:.2} %, the page costs {:.2} %",
        idle * 100.0,
        open * 100.0,
        (open - idle) * 100.0
    );
    drop(emu);
    // At max a running program's display (the running man, the number)
    // changes far more often than a page can show: the updates are merged.
    if !have_brickos_kit() {
        return;
    }
    let dir = temp_dir("bench");
    build_light(&dir);
    let link = dir.join("rcx");
    let ir = format!("pty:{}", link.display());
    // Paced first (a change reaches the page at once), then at max (merged).
    let emu = Emu::start(&[
        "--ir",
        &ir,
        "--speed",
        "10",
        "--firmware",
        BRICKOS_SREC,
        "--sensor",
        "1=rotation:3",
    ]);
    std::thread::sleep(Duration::from_secs(1));
    run_light(&dir, &link);
    b.open_face(&emu.url);
    for speed in ["1", "max"] {
        b.click(&format!("button.speed[data-speed=\"{speed}\"]"));
        b.js("const r = window.rcx; r.lcdCount = 0; r.lcdMinGap = null; r.lcdLast = null; r.lcdMaxLatency = null; r.lcdLatencies = []; return true;");
        let t0 = b.js("return [window.rcx.tick.state, window.rcx.tick.lcd_messages];");
        std::thread::sleep(Duration::from_secs(secs.min(20)));
        let v = b.js(
            "const l = window.rcx.lcdLatencies.slice().sort((a, b) => a - b);
             return [window.rcx.lcdCount, window.rcx.tick.lcd_messages, window.rcx.tick.lcd_min_gap_ms,
                     window.rcx.tick.state, window.rcx.lcdMaxLatency,
                     l.length ? l[Math.floor(l.length / 2)] : null, l.length ? l[Math.floor(l.length * 0.95)] : null];",
        );
        println!(
            "web face at --speed {speed} over {} s, a brickOS program animating the LCD: the page got {} LCD messages (the emulator sent {}; shortest gap between two sent in the whole run {:.1} ms); from a change seen to the page: median {:.1} ms, 95th percentile {:.1} ms, longest {:.1} ms; {:.1} s emulated",
            secs.min(20),
            v[0],
            v[1].as_u64().unwrap_or(0) - t0[1].as_u64().unwrap_or(0),
            v[2].as_f64().unwrap_or(f64::NAN),
            v[5].as_f64().unwrap_or(f64::NAN),
            v[6].as_f64().unwrap_or(f64::NAN),
            v[4].as_f64().unwrap_or(f64::NAN),
            (v[3].as_f64().unwrap_or(0.0) - t0[0].as_f64().unwrap_or(0.0)) / 16e6
        );
    }
}
