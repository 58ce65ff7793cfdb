//! The web face (`--ui`, docs/web.md): a page served by the emulator itself
//! that shows the brick (LCD from the segment map, outputs, sensors,
//! battery, speaker, IR traffic, download progress, time) and sends button
//! presses, sensor values and speed changes back as session commands.
//!
//! HTTP and WebSocket come from axum on a one-thread tokio runtime of their
//! own; the session thread only updates a small shared state and puts JSON
//! messages on a broadcast channel. Every request's `Host` (and `Origin`,
//! when a browser sends one; always for the WebSocket) must name this server,
//! so another web site cannot drive the brick.

use std::net::{IpAddr, SocketAddr};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::{Request, State};
use axum::http::{header, HeaderMap, StatusCode};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use futures_util::{SinkExt, StreamExt};
use rcx::lcd::GLASS_BYTES;
use rcx::{Button, Event, MotorPort, SensorSpec};
use serde_json::{json, Value};
use tokio::sync::broadcast;

use crate::cli::RunArgs;
use crate::session::{Command, Commands, Flow, Frontend, View, CLICK_HOLD, STATES_PER_MS};
use crate::Failure;

/// The page, its script and style, embedded in the binary.
const INDEX_HTML: &str = include_str!("web/index.html");
const APP_JS: &str = include_str!("web/app.js");
const STYLE_CSS: &str = include_str!("web/style.css");

/// At most one LCD message per this much wall time (merged at `--speed max`).
pub const LCD_MIN_INTERVAL: Duration = Duration::from_millis(20);
/// Time, outputs and sensors are sent this often (wall time).
const TICK_INTERVAL: Duration = Duration::from_millis(100);
/// Messages a slow tab may fall behind before it gets a fresh snapshot.
const CHANNEL_CAPACITY: usize = 1024;
/// IR packets and events kept for a tab that opens later.
const RECENT: usize = 100;
/// Event messages (buttons, power, faults, sounds) a page gets per tick
/// interval; the rest are counted in the tick (`skipped`), so a firmware
/// that switches a sensor's power every millisecond cannot flood a tab.
const EVENTS_PER_TICK: u32 = 40;
/// The longest step a page may ask for: 10 s of emulated time.
const MAX_STEP_MS: f64 = 10_000.0;

/// What a newly opened tab is shown first.
#[derive(Default)]
struct Snapshot {
    lcd: Value,
    tick: Value,
    progress: Value,
    packets: std::collections::VecDeque<Value>,
    events: std::collections::VecDeque<Value>,
}

impl Snapshot {
    fn message(&self) -> String {
        json!({
            "t": "snapshot",
            "lcd": self.lcd,
            "tick": self.tick,
            "progress": self.progress,
            "packets": self.packets,
            "events": self.events,
        })
        .to_string()
    }
}

/// State shared between the session thread and the server.
struct Shared {
    tx: broadcast::Sender<Arc<str>>,
    snapshot: Mutex<Snapshot>,
    clients: AtomicUsize,
    commands: Commands,
    hosts: HostCheck,
    face: String,
}

/// Which `Host` and `Origin` values name this server.
#[derive(Clone, Debug)]
pub struct HostCheck {
    port: u16,
    addr: IpAddr,
}

impl HostCheck {
    /// A check for a server bound to `addr:port`.
    pub fn new(addr: IpAddr, port: u16) -> HostCheck {
        HostCheck { addr, port }
    }

    /// True when `host` (a `Host` header value) names this server: a
    /// loopback name or the bound address with the port; with a wildcard
    /// bind, any IP literal with the port (never a DNS name, which another
    /// site could point here).
    pub fn host_ok(&self, host: &str) -> bool {
        let Some((name, port)) = host.rsplit_once(':') else {
            return false;
        };
        if port.parse::<u16>() != Ok(self.port) {
            return false;
        }
        if name == "localhost" {
            return true;
        }
        let ip = name
            .strip_prefix('[')
            .and_then(|n| n.strip_suffix(']'))
            .unwrap_or(name);
        match ip.parse::<IpAddr>() {
            Ok(ip) => ip.is_loopback() || ip == self.addr || self.addr.is_unspecified(),
            Err(_) => false,
        }
    }

    /// True when `origin` (an `Origin` header value) is a page of this server.
    pub fn origin_ok(&self, origin: &str) -> bool {
        origin
            .strip_prefix("http://")
            .is_some_and(|host| self.host_ok(host))
    }
}

fn header_str(headers: &HeaderMap, name: header::HeaderName) -> Option<&str> {
    headers.get(name).and_then(|v| v.to_str().ok())
}

/// Refuse requests whose Host or Origin is not this server.
async fn guard(State(shared): State<Arc<Shared>>, req: Request, next: Next) -> Response {
    let headers = req.headers();
    let host_ok = header_str(headers, header::HOST).is_some_and(|h| shared.hosts.host_ok(h));
    let origin = header_str(headers, header::ORIGIN);
    let origin_ok = origin.is_none_or(|o| shared.hosts.origin_ok(o));
    let ws = req.uri().path() == "/ws";
    if !host_ok || !origin_ok || (ws && origin.is_none()) {
        log::warn!(
            "web face: refused {} {} (Host {:?}, Origin {:?})",
            req.method(),
            req.uri().path(),
            header_str(headers, header::HOST),
            origin
        );
        return (
            StatusCode::FORBIDDEN,
            "this page only answers its own origin\n",
        )
            .into_response();
    }
    next.run(req).await
}

fn asset(kind: &'static str, body: String) -> Response {
    (
        [
            (header::CONTENT_TYPE, kind),
            (header::CACHE_CONTROL, "no-store"),
        ],
        body,
    )
        .into_response()
}

async fn index(State(shared): State<Arc<Shared>>) -> Response {
    asset(
        "text/html; charset=utf-8",
        INDEX_HTML.replace("<!--LCD-->", &shared.face),
    )
}

async fn app_js() -> Response {
    asset("text/javascript; charset=utf-8", APP_JS.to_string())
}

async fn style_css() -> Response {
    asset("text/css; charset=utf-8", STYLE_CSS.to_string())
}

async fn lcd_svg(State(shared): State<Arc<Shared>>) -> Response {
    asset("image/svg+xml", shared.face.clone())
}

async fn favicon() -> StatusCode {
    StatusCode::NO_CONTENT
}

async fn ws(upgrade: WebSocketUpgrade, State(shared): State<Arc<Shared>>) -> Response {
    upgrade.on_upgrade(move |socket| client(socket, shared))
}

/// One tab: the snapshot, then every message; its commands to the session.
async fn client(socket: WebSocket, shared: Arc<Shared>) {
    let n = shared.clients.fetch_add(1, Ordering::SeqCst) + 1;
    log::info!("web face: a page connected ({n} open)");
    let mut rx = shared.tx.subscribe();
    let (mut sink, mut stream) = socket.split();
    let first = shared
        .snapshot
        .lock()
        .map(|s| s.message())
        .unwrap_or_default();
    if sink.send(Message::Text(first.into())).await.is_ok() {
        loop {
            tokio::select! {
                m = rx.recv() => match m {
                    Ok(text) => {
                        if sink.send(Message::Text(text.as_ref().into())).await.is_err() {
                            break;
                        }
                    }
                    Err(broadcast::error::RecvError::Lagged(_)) => {
                        let again = shared.snapshot.lock().map(|s| s.message()).unwrap_or_default();
                        if sink.send(Message::Text(again.into())).await.is_err() {
                            break;
                        }
                    }
                    Err(broadcast::error::RecvError::Closed) => break,
                },
                m = stream.next() => match m {
                    Some(Ok(Message::Text(t))) => command(&shared, t.as_str()),
                    Some(Ok(Message::Close(_))) | Some(Err(_)) | None => break,
                    Some(Ok(_)) => {}
                },
            }
        }
    }
    let n = shared.clients.fetch_sub(1, Ordering::SeqCst) - 1;
    log::info!("web face: a page closed ({n} open)");
}

/// A page's command (JSON), checked; anything malformed is ignored with a log line.
fn command(shared: &Shared, text: &str) {
    match parse_command(text) {
        Ok(c) => {
            log::debug!("web face: {c:?}");
            shared.commands.send(c);
        }
        Err(why) => log::warn!("web face: ignored a command ({why}): {text:.80}"),
    }
}

/// Parse a page's command: `{"cmd": "press", "button": "run"}` and the like
/// (docs/web.md lists them).
pub fn parse_command(text: &str) -> Result<Command, String> {
    let v: Value = serde_json::from_str(text).map_err(|e| e.to_string())?;
    let button = || {
        v["button"]
            .as_str()
            .and_then(Button::from_name)
            .ok_or("no such button")
    };
    Ok(match v["cmd"].as_str().ok_or("no cmd")? {
        "press" => Command::Press(button()?),
        "release" => Command::Release(button()?),
        "click" => Command::Click(button()?, CLICK_HOLD),
        "sensor" => {
            let input = v["input"]
                .as_u64()
                .filter(|i| (1..=3).contains(i))
                .ok_or("input must be 1–3")?;
            let spec: SensorSpec = v["spec"]
                .as_str()
                .ok_or("no spec")?
                .parse()
                .map_err(|e: rcx::sensor::SensorSpecError| e.to_string())?;
            Command::Sensor(input as u8, spec)
        }
        "battery" => {
            let mv = v["mv"]
                .as_u64()
                .filter(|mv| *mv <= 20_000)
                .ok_or("mv must be 0–20000")?;
            Command::Battery(mv as u32)
        }
        "speed" => Command::Speed(v["speed"].as_str().ok_or("no speed")?.parse()?),
        "pause" => Command::Pause(v["on"].as_bool().ok_or("on must be true or false")?),
        "step" => {
            let ms = v["ms"]
                .as_f64()
                .filter(|ms| *ms > 0.0 && *ms <= MAX_STEP_MS)
                .ok_or("ms must be above 0 and at most 10000")?;
            Command::Step(((ms * STATES_PER_MS as f64).round() as u64).max(1))
        }
        "reset" => Command::Reset,
        other => return Err(format!("unknown cmd {other:?}")),
    })
}

/// The web face as a session front end.
pub struct WebFace {
    shared: Arc<Shared>,
    lcd: Option<([u8; GLASS_BYTES], bool)>,
    lcd_sent: Option<Instant>,
    tick_sent: Option<Instant>,
    last_tick: Value,
    progress: Option<rcx_link::DownloadProgress>,
    resets: u32,
    /// LCD messages sent (for the merging figure in the log).
    lcd_messages: u64,
    /// Wall clock (ms since 1970) when an LCD change not yet sent was first seen.
    lcd_seen: Option<f64>,
    /// Shortest wall time between two LCD messages so far.
    lcd_min_gap: Option<Duration>,
    /// Event messages sent in this tick interval, and those left out so far.
    events_in_tick: u32,
    events_skipped: u64,
}

/// Start the web face if `--ui` asks for it; prints the URL.
pub fn open(args: &RunArgs, commands: Commands) -> Result<Option<WebFace>, Failure> {
    if !args.ui {
        return Ok(None);
    }
    let addr = SocketAddr::new(args.ui_addr, args.ui_port);
    let listener = std::net::TcpListener::bind(addr)
        .and_then(|l| l.set_nonblocking(true).map(|()| l))
        .map_err(|e| Failure::new(format!("cannot serve the web face on {addr}: {e}")))?;
    let bound = listener
        .local_addr()
        .map_err(|e| Failure::new(format!("cannot serve the web face on {addr}: {e}")))?;
    let (tx, _) = broadcast::channel(CHANNEL_CAPACITY);
    let shared = Arc::new(Shared {
        tx,
        snapshot: Mutex::new(Snapshot::default()),
        clients: AtomicUsize::new(0),
        commands,
        hosts: HostCheck::new(bound.ip(), bound.port()),
        face: crate::face::svg(&[0; GLASS_BYTES], false),
    });
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_io()
        .enable_time()
        .build()
        .map_err(|e| Failure::new(format!("cannot start the web face: {e}")))?;
    let app = Router::new()
        .route("/", get(index))
        .route("/app.js", get(app_js))
        .route("/style.css", get(style_css))
        .route("/lcd.svg", get(lcd_svg))
        .route("/favicon.ico", get(favicon))
        .route("/ws", get(ws))
        .layer(middleware::from_fn_with_state(shared.clone(), guard))
        .with_state(shared.clone());
    std::thread::Builder::new()
        .name("web-face".into())
        .spawn(move || {
            runtime.block_on(async move {
                match tokio::net::TcpListener::from_std(listener) {
                    Ok(l) => {
                        if let Err(e) = axum::serve(l, app).await {
                            log::error!("web face stopped: {e}");
                        }
                    }
                    Err(e) => log::error!("web face cannot listen: {e}"),
                }
            })
        })
        .map_err(|e| Failure::new(format!("cannot start the web face: {e}")))?;
    let shown = match bound.ip() {
        ip if ip.is_unspecified() => SocketAddr::new(IpAddr::from([127, 0, 0, 1]), bound.port()),
        _ => bound,
    };
    eprintln!("rcx-emu: the brick's face is at http://{shown}/");
    Ok(Some(WebFace {
        shared,
        lcd: None,
        lcd_sent: None,
        tick_sent: None,
        last_tick: Value::Null,
        progress: None,
        resets: 0,
        lcd_messages: 0,
        lcd_min_gap: None,
        lcd_seen: None,
        events_in_tick: 0,
        events_skipped: 0,
    }))
}

/// The wall clock in ms since 1970 (the page compares it with `Date.now()`
/// to measure how long an LCD change took to reach it).
fn unix_ms() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64() * 1000.0)
}

fn keep(list: &mut std::collections::VecDeque<Value>, v: Value) {
    if list.len() >= RECENT {
        list.pop_front();
    }
    list.push_back(v);
}

impl WebFace {
    fn send(&self, v: &Value) {
        if self.shared.clients.load(Ordering::Relaxed) > 0 {
            let _ = self.shared.tx.send(Arc::from(v.to_string()));
        }
    }

    fn tick(&self, view: &View<'_>) -> Value {
        let board = view.rcx.board();
        let motors: Vec<Value> = [MotorPort::A, MotorPort::B, MotorPort::C]
            .iter()
            .map(|&p| {
                let s = board.motor().state(p);
                json!({ "port": p.name(), "mode": s.mode.name(), "duty": s.duty })
            })
            .collect();
        let sensors: Vec<Value> = (1..=3u8)
            .map(|i| {
                json!({
                    "spec": board.sensor(i).unwrap_or_default().to_string(),
                    "powered": board.sensor_powered(i),
                })
            })
            .collect();
        let buttons: Vec<Value> = Button::ALL
            .iter()
            .map(|&b| json!({ "button": b.name(), "pressed": board.pressed(b) }))
            .collect();
        json!({
            "t": "tick",
            "state": view.rcx.now(),
            "speed": view.speed.to_string(),
            "paused": view.paused,
            "motors": motors,
            "sensors": sensors,
            "buttons": buttons,
            "battery": board.battery_mv(),
            "sound": board.speaker().playing(),
            "pages": self.shared.clients.load(Ordering::Relaxed),
            "skipped": self.events_skipped,
            "lcd_messages": self.lcd_messages,
            "lcd_min_gap_ms": self.lcd_min_gap.map(|g| g.as_secs_f64() * 1000.0),
        })
    }
}

impl Frontend for WebFace {
    fn watched(&self) -> bool {
        true
    }

    fn update(&mut self, view: &View<'_>) -> Result<Flow, Failure> {
        let now = Instant::now();
        let Ok(mut snap) = self.shared.snapshot.lock() else {
            return Ok(Flow::Go);
        };
        if view.resets != self.resets {
            self.resets = view.resets;
            snap.events.clear();
            snap.packets.clear();
            drop(snap);
            self.send(&json!({ "t": "reset" }));
            self.lcd = None;
            self.tick_sent = None;
            snap = match self.shared.snapshot.lock() {
                Ok(s) => s,
                Err(_) => return Ok(Flow::Go),
            };
        }
        let lcd = view.rcx.board().lcd();
        let current = (lcd.ram(), lcd.enabled());
        let merged = self.lcd_sent.is_some_and(|t| now - t < LCD_MIN_INTERVAL);
        if self.lcd != Some(current) && self.lcd_seen.is_none() {
            // When the change was first seen (within a slice of the write).
            self.lcd_seen = Some(unix_ms());
        }
        if self.lcd != Some(current) && !merged {
            let m = json!({
                "t": "lcd",
                "seen_ms": self.lcd_seen.take(),
                "state": view.rcx.now(),
                "ram": current.0.to_vec(),
                "on": current.1,
                "text": lcd.text(),
            });
            log::trace!("web face: LCD {m}");
            snap.lcd = m.clone();
            self.send(&m);
            self.lcd = Some(current);
            if let Some(t) = self.lcd_sent {
                let gap = now - t;
                self.lcd_min_gap = Some(self.lcd_min_gap.map_or(gap, |g| g.min(gap)));
            }
            self.lcd_sent = Some(now);
            self.lcd_messages += 1;
        }
        for e in view.fresh {
            // The LCD, outputs, sensor power and IR frames are shown from the
            // board and the decoded packets instead.
            if matches!(
                e.event,
                Event::Lcd { .. }
                    | Event::Motor { .. }
                    | Event::IrTx { .. }
                    | Event::IrRx { .. }
                    | Event::SensorPower { .. }
            ) {
                continue;
            }
            if self.events_in_tick >= EVENTS_PER_TICK {
                self.events_skipped += 1;
                continue;
            }
            self.events_in_tick += 1;
            let m = match &e.event {
                Event::Sound { freq } => json!({ "t": "sound", "state": e.state, "freq": freq }),
                _ => {
                    let mut v = e.to_json();
                    v["t"] = json!("event");
                    keep(&mut snap.events, v.clone());
                    v
                }
            };
            self.send(&m);
        }
        if !view.packets.is_empty() {
            let list: Vec<Value> = view
                .packets
                .iter()
                .map(|p| {
                    let dir = match p.dir {
                        rcx_link::Dir::Host => "host",
                        rcx_link::Dir::Brick => "brick",
                    };
                    json!({ "state": p.state, "dir": dir, "text": p.text })
                })
                .collect();
            for p in &list {
                keep(&mut snap.packets, p.clone());
            }
            self.send(&json!({ "t": "ir", "packets": list }));
        }
        if self.progress.as_ref() != Some(view.progress) && view.progress.kind.is_some() {
            let p = view.progress;
            let m = json!({
                "t": "progress",
                "line": p.status_line(),
                "bytes": p.bytes,
                "total": p.total,
                "finished": p.finished,
            });
            snap.progress = m.clone();
            self.send(&m);
            self.progress = Some(p.clone());
        }
        if self.tick_sent.is_none_or(|t| now - t >= TICK_INTERVAL) {
            let tick = self.tick(view);
            self.tick_sent = Some(now);
            self.events_in_tick = 0;
            // The time always moves; send when a page is open or something else changed.
            if self.shared.clients.load(Ordering::Relaxed) > 0 || tick != self.last_tick {
                snap.tick = tick.clone();
                self.send(&tick);
                self.last_tick = tick;
            }
        } else if view.paused != self.last_tick["paused"].as_bool().unwrap_or(false)
            || view.speed.to_string() != self.last_tick["speed"].as_str().unwrap_or("")
        {
            let tick = self.tick(view);
            snap.tick = tick.clone();
            self.send(&tick);
            self.last_tick = tick;
            self.tick_sent = Some(now);
        }
        Ok(Flow::Go)
    }

    fn finish(&mut self, _view: &View<'_>) -> Result<(), Failure> {
        log::debug!("web face: {} LCD messages sent", self.lcd_messages);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn host_and_origin_must_name_this_server() {
        let h = HostCheck::new(IpAddr::from([127, 0, 0, 1]), 8400);
        for ok in [
            "127.0.0.1:8400",
            "localhost:8400",
            "[::1]:8400",
            "127.0.0.2:8400",
        ] {
            assert!(h.host_ok(ok), "{ok}");
        }
        for bad in [
            "evil.example:8400",
            "127.0.0.1:80",
            "127.0.0.1",
            "10.0.0.1:8400",
            "",
        ] {
            assert!(!h.host_ok(bad), "{bad}");
        }
        assert!(h.origin_ok("http://localhost:8400"));
        assert!(!h.origin_ok("http://evil.example:8400"));
        assert!(!h.origin_ok("https://localhost:8400"));
        assert!(!h.origin_ok("null"));
        let any = HostCheck::new(IpAddr::from([0, 0, 0, 0]), 9000);
        assert!(any.host_ok("192.0.2.7:9000"));
        assert!(!any.host_ok("rebound.example:9000"), "never a DNS name");
    }

    #[test]
    fn page_commands_parse_and_bad_ones_are_refused() {
        assert_eq!(
            parse_command(r#"{"cmd":"press","button":"run"}"#),
            Ok(Command::Press(Button::Run))
        );
        assert_eq!(
            parse_command(r#"{"cmd":"sensor","input":2,"spec":"light:40"}"#),
            Ok(Command::Sensor(2, SensorSpec::Light(40.0)))
        );
        assert_eq!(
            parse_command(r#"{"cmd":"step","ms":20}"#),
            Ok(Command::Step(20 * STATES_PER_MS))
        );
        assert_eq!(
            parse_command(r#"{"cmd":"speed","speed":"max"}"#),
            Ok(Command::Speed(rcx_link::Speed::Max))
        );
        for bad in [
            "",
            "[]",
            r#"{"cmd":"press","button":"stop"}"#,
            r#"{"cmd":"sensor","input":4,"spec":"light:40"}"#,
            r#"{"cmd":"step","ms":-1}"#,
            r#"{"cmd":"step","ms":1e300}"#,
            r#"{"cmd":"speed","speed":"0"}"#,
            r#"{"cmd":"battery","mv":1e12}"#,
            r#"{"cmd":"quit"}"#,
        ] {
            assert!(parse_command(bad).is_err(), "{bad}");
        }
    }
}
