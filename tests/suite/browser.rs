//! The live page in a real browser: headless Chromium (Debian's package,
//! installed where missing) loads the page a session prints, a pointer drag
//! is sent as real input through the DevTools protocol
//! (`Input.dispatchMouseEvent`, not events the page makes for itself), the
//! session's recorded log shows the cobot moved, and a screenshot of the page
//! shows the floor plan where the scene puts it.

use crate::common::cli::tmp;
use crate::common::live::Live;
use serde_json::{json, Value};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use tungstenite::{Message, WebSocket};

const CANDIDATES: &[&str] = &["chromium", "chromium-browser", "google-chrome"];

fn chromium() -> Option<String> {
    CANDIDATES.iter().find_map(|c| {
        Command::new("sh")
            .args(["-c", &format!("command -v {c}")])
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    })
}

/// Headless Chromium with its DevTools protocol on a port of its choosing,
/// killed by its process id when dropped.
struct Browser {
    child: Child,
    ws: WebSocket<TcpStream>,
    next: u64,
    session: Option<String>,
    profile: std::path::PathBuf,
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.profile);
    }
}

impl Browser {
    fn start(exe: &str, profile: std::path::PathBuf) -> Browser {
        use std::io::BufRead;
        let mut child = Command::new(exe)
            .args([
                "--headless=new",
                "--no-sandbox",
                "--disable-gpu",
                "--no-first-run",
                "--no-default-browser-check",
                "--disable-extensions",
                "--remote-debugging-address=127.0.0.1",
                "--remote-debugging-port=0",
                "--window-size=1000,700",
                "--force-device-scale-factor=1",
                &format!("--user-data-dir={}", profile.display()),
                "about:blank",
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("chromium starts");
        let err = std::io::BufReader::new(child.stderr.take().unwrap());
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for line in err.lines().map_while(Result::ok) {
                if let Some(url) = line.split("DevTools listening on ").nth(1) {
                    let _ = tx.send(url.trim().to_string());
                }
            }
        });
        let url = rx
            .recv_timeout(Duration::from_secs(60))
            .expect("chromium prints its DevTools address");
        let (ws, _) = tungstenite::connect(url.as_str()).expect("the DevTools socket");
        let ws = match ws.into_inner() {
            tungstenite::stream::MaybeTlsStream::Plain(s) => {
                WebSocket::from_raw_socket(s, tungstenite::protocol::Role::Client, None)
            }
            _ => unreachable!("a plain ws:// address"),
        };
        ws.get_ref()
            .set_read_timeout(Some(Duration::from_secs(30)))
            .unwrap();
        Browser {
            child,
            ws,
            next: 1,
            session: None,
            profile,
        }
    }

    /// A DevTools command and its result (events in between are skipped).
    fn call(&mut self, method: &str, params: Value) -> Value {
        let id = self.next;
        self.next += 1;
        let mut msg = json!({"id": id, "method": method, "params": params});
        if let Some(s) = &self.session {
            msg["sessionId"] = json!(s);
        }
        self.ws.send(Message::text(msg.to_string())).unwrap();
        loop {
            let Message::Text(t) = self.ws.read().expect("a DevTools answer") else {
                continue;
            };
            let v: Value = serde_json::from_str(&t).unwrap();
            if v["id"] == json!(id) {
                assert!(v.get("error").is_none(), "{method}: {v}");
                return v["result"].clone();
            }
        }
    }

    /// Opens `url` in a new page and talks to that page from here on.
    fn open(&mut self, url: &str) {
        let target = self.call("Target.createTarget", json!({"url": url}));
        let attached = self.call(
            "Target.attachToTarget",
            json!({"targetId": target["targetId"], "flatten": true}),
        );
        self.session = Some(attached["sessionId"].as_str().unwrap().to_string());
        self.call("Runtime.enable", json!({}));
    }

    /// Opens a live session's page and waits until it has drawn a state.
    fn show(&mut self, live: &Live) {
        self.open(&format!(
            "http://127.0.0.1:{}/?token={}",
            live.port, live.token
        ));
        let deadline = Instant::now() + Duration::from_secs(30);
        while self.eval("!!(window.cobotView && cobotView.state())") != json!(true) {
            assert!(Instant::now() < deadline, "the page never showed a state");
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// Evaluates a JavaScript expression in the page; its JSON value.
    fn eval(&mut self, expr: &str) -> Value {
        let r = self.call(
            "Runtime.evaluate",
            json!({"expression": expr, "returnByValue": true}),
        );
        r["result"]["value"].clone()
    }

    fn mouse(&mut self, kind: &str, x: f64, y: f64) {
        self.call(
            "Input.dispatchMouseEvent",
            json!({"type": kind, "x": x, "y": y, "button": "left",
                   "buttons": if kind == "mouseReleased" { 0 } else { 1 }, "clickCount": 1}),
        );
    }
}

/// The page's pixel of a floor point (its own transform, asked of the page).
fn pixel(b: &mut Browser, p: [f64; 2]) -> [f64; 2] {
    let v = b.eval(&format!("cobotView.toPixel({}, {})", p[0], p[1]));
    [v[0].as_f64().unwrap(), v[1].as_f64().unwrap()]
}

/// Whether any pixel within `r` of `at` passes `test`.
fn near(img: &(u32, u32, Vec<u8>), at: [f64; 2], r: i64, test: impl Fn(&[u8]) -> bool) -> bool {
    let (w, h, px) = img;
    for dy in -r..=r {
        for dx in -r..=r {
            let (x, y) = (at[0].round() as i64 + dx, at[1].round() as i64 + dy);
            if x < 0 || y < 0 || x >= *w as i64 || y >= *h as i64 {
                continue;
            }
            let i = ((y as u32 * w + x as u32) * 4) as usize;
            if test(&px[i..i + 4]) {
                return true;
            }
        }
    }
    false
}

fn decode(png_bytes: &[u8]) -> (u32, u32, Vec<u8>) {
    let mut d = png::Decoder::new(std::io::Cursor::new(png_bytes));
    d.set_transformations(png::Transformations::ALPHA | png::Transformations::EXPAND);
    let mut r = d.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size().unwrap()];
    let info = r.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgba, "{info:?}");
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

#[test]
fn a_real_browser_drags_the_cobot_and_shows_the_floor_plan() {
    crate::common::apt::install(&["chromium"], || chromium().is_some());
    let exe = chromium().unwrap();
    let dir = tmp("live-browser");
    let live = Live::start(
        &dir,
        &[
            "study_walls",
            "--csv",
            "live.csv",
            "--json",
            "--max-force",
            "40",
        ],
        Duration::from_secs(150),
    );
    let mut b = Browser::start(&exe, dir.join("profile"));
    b.show(&live);
    let state = b.eval("cobotView.state()");
    let hand = [
        state["hand"][0].as_f64().unwrap(),
        state["hand"][1].as_f64().unwrap(),
    ];
    let start = pixel(&mut b, hand);
    let metre = pixel(&mut b, [hand[0] + 1.0, hand[1]])[0] - start[0];
    assert!(metre > 50.0, "{metre} pixels to the metre");
    // A drag, real mouse input: 1.6 m right and 0.3 m up in 3 s, for B past
    // the box, into the wall round it.
    b.mouse("mousePressed", start[0], start[1]);
    let to = |i: f64| [start[0] + metre * 1.6 * i, start[1] - metre * 0.3 * i];
    for i in 1..=60 {
        let p = to(i as f64 / 60.0);
        b.mouse("mouseMoved", p[0], p[1]);
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(500));
    // Paused mid-drag, so that the state read is the state drawn: the
    // screenshot shows the wall (red) and the cobot (dark) where they are.
    b.eval("document.getElementById('pause').click()");
    std::thread::sleep(Duration::from_millis(300));
    let shot = b.call("Page.captureScreenshot", json!({"format": "png"}));
    let end = to(1.0);
    b.mouse("mouseReleased", end[0], end[1]);
    use base64::Engine;
    let png_bytes = base64::engine::general_purpose::STANDARD
        .decode(shot["data"].as_str().unwrap())
        .unwrap();
    let img = decode(&png_bytes);
    let now = b.eval("cobotView.state()");
    let scene = b.eval("cobotView.scene()");
    let wall = &scene["walls"][0];
    let n = wall.as_array().unwrap().len();
    let red = |p: &[u8]| p[0] > 180 && p[1] < 120 && p[2] < 120;
    let dark = |p: &[u8]| p[0] < 90 && p[1] < 90 && p[2] < 90;
    let (mut walls_seen, mut sampled) = (0, 0);
    for k in (0..n).step_by(n / 8) {
        sampled += 1;
        let q = [wall[k][0].as_f64().unwrap(), wall[k][1].as_f64().unwrap()];
        let at = pixel(&mut b, q);
        if near(&img, at, 2, red) {
            walls_seen += 1;
        }
    }
    let (c, theta) = (
        [
            now["config"][0].as_f64().unwrap(),
            now["config"][1].as_f64().unwrap(),
        ],
        now["config"][2].as_f64().unwrap(),
    );
    let mut body_seen = 0;
    let outline = scene["outline"].as_array().unwrap();
    for v in outline {
        let (x, y) = (v[0].as_f64().unwrap(), v[1].as_f64().unwrap());
        let q = [
            c[0] + theta.cos() * x - theta.sin() * y,
            c[1] + theta.sin() * x + theta.cos() * y,
        ];
        let at = pixel(&mut b, q);
        if near(&img, at, 3, dark) {
            body_seen += 1;
        }
    }
    if std::env::var_os("COBOT_BLESS").is_some() {
        let docs = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/docs/figures/live_study_walls.png"
        );
        std::fs::write(docs, &png_bytes).unwrap();
    }
    std::fs::write(dir.join("page.png"), &png_bytes).unwrap();
    drop(b);
    live.interrupt();
    let (out, code) = live.wait();
    assert_eq!(code, Some(0), "{out}");
    println!(
        "browser: {}x{} screenshot, {walls_seen} of {sampled} wall points red, {body_seen} of {} chassis corners dark; the cobot at x = {:.3} m",
        img.0,
        img.1,
        outline.len(),
        c[0]
    );
    // A point under the cobot (pressed against the wall) may be hidden.
    assert!(
        walls_seen + 1 >= sampled,
        "{walls_seen} of {sampled} wall points drawn red"
    );
    assert_eq!(body_seen, outline.len(), "the chassis's corners drawn");
    // The recorded log: the drag pulled, and the cobot moved with it.
    let log = std::fs::read_to_string(dir.join("study_walls-live.force.csv")).unwrap();
    let pull = log
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            v[1]
        })
        .fold(0.0, f64::max);
    let csv = std::fs::read_to_string(dir.join("live.csv")).unwrap();
    let last = csv.lines().last().unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let x = last
        .split(',')
        .nth(header.iter().position(|h| *h == "x").unwrap())
        .unwrap();
    let x: f64 = x.parse().unwrap();
    println!("browser: the drag pulled with up to {pull:.1} N; the cobot went to x = {x:.3} m");
    assert!(pull > 5.0, "the drag pulled with {pull} N");
    assert!(x > 0.5, "the cobot moved to x = {x}");
}

/// The page draws each cobot's body where the session's state puts it: the
/// jib's boom from its pivot to the cart, an arm's links, a payload on its rope.
#[test]
fn the_page_draws_the_jib_an_arm_and_a_payload() {
    crate::common::apt::install(&["chromium"], || chromium().is_some());
    let exe = chromium().unwrap();
    for world in ["jib_wall", "arm3_line", "jib_load"] {
        let dir = tmp(&format!("live-browser-{world}"));
        let live = Live::start(&dir, &[world], Duration::from_secs(120));
        let mut b = Browser::start(&exe, dir.join("profile"));
        b.show(&live);
        // Paused, so that the state drawn is the state read.
        b.eval("document.getElementById('pause').click()");
        std::thread::sleep(Duration::from_millis(400));
        let state = b.eval("cobotView.state()");
        let scene = b.eval("cobotView.scene()");
        let shot = b.call("Page.captureScreenshot", json!({"format": "png"}));
        use base64::Engine;
        let bytes = base64::engine::general_purpose::STANDARD
            .decode(shot["data"].as_str().unwrap())
            .unwrap();
        std::fs::write(dir.join("page.png"), &bytes).unwrap();
        let img = decode(&bytes);
        let point = |v: &Value| [v[0].as_f64().unwrap(), v[1].as_f64().unwrap()];
        let body: Vec<[f64; 2]> = match scene["body"].as_str().unwrap() {
            "boom" => vec![point(&scene["pivot"]), point(&state["config"])],
            "chain" => state["links"]
                .as_array()
                .unwrap()
                .iter()
                .map(point)
                .collect(),
            other => panic!("{world}: a {other} body"),
        };
        // The joints (the handle's dot, 6 px, covers the last: its rim is
        // looked for) and the strokes between them, at their midpoints.
        let mids: Vec<[f64; 2]> = body
            .windows(2)
            .map(|w| [(w[0][0] + w[1][0]) / 2.0, (w[0][1] + w[1][1]) / 2.0])
            .collect();
        let dark = |p: &[u8]| p[0] < 90 && p[1] < 90 && p[2] < 90;
        for (q, r) in body
            .iter()
            .map(|q| (q, 8))
            .chain(mids.iter().map(|q| (q, 2)))
        {
            let at = pixel(&mut b, *q);
            assert!(
                near(&img, at, r, dark),
                "{world}: nothing drawn at {q:?} ({at:?})"
            );
        }
        if world == "jib_load" {
            let load = point(&state["payload"]);
            let at = pixel(&mut b, load);
            let brown = |p: &[u8]| p[0] > 150 && p[1] > 90 && p[1] < 150 && p[2] < 90;
            assert!(near(&img, at, 3, brown), "{world}: no payload at {load:?}");
        }
        println!(
            "browser: {world}: {} joints and {} strokes drawn",
            body.len(),
            mids.len()
        );
        drop(b);
        live.interrupt();
        let (out, code) = live.wait();
        assert_eq!(code, Some(0), "{world}: {out}");
    }
}
