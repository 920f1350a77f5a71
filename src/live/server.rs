//! The live session's page and WebSocket on one port. Each connection has a
//! thread of its own: it reads the request head by hand (bounded in size and
//! time), serves the page, or checks the token and the page's Origin and
//! upgrades to a WebSocket. The simulation's loop never waits on a client: it
//! takes their messages from a bounded queue and leaves the latest state where
//! each client's thread picks it up.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tungstenite::protocol::{Role, WebSocketConfig};
use tungstenite::{Message, WebSocket};

/// The page, with everything it needs inside it.
const PAGE: &str = include_str!("page.html");

/// The largest request head and WebSocket message a client may send, bytes.
const MAX_HEAD: usize = 8 * 1024;
pub const MAX_MESSAGE: usize = 4 * 1024;
/// At most this many clients at once; more are turned away.
const MAX_CLIENTS: usize = 16;
/// Messages a client may send per second before the rest are dropped.
pub const MAX_RATE: f64 = 400.0;
/// How long a client may take to send its request head.
const HEAD_TIMEOUT: Duration = Duration::from_secs(3);

/// What a client's thread hands the loop.
#[derive(Debug)]
pub enum Input {
    /// A client connected (its id).
    Joined(u64),
    /// A text message from a client.
    Text(u64, String),
    /// A message refused before it was read.
    Bad(u64, Bad),
    /// A client left (closed, or its connection broke).
    Left(u64),
}

/// Why a message was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Bad {
    /// Not one of the page's messages, or a value out of range.
    Malformed,
    /// A binary message (the page sends text).
    Binary,
    /// Larger than [`MAX_MESSAGE`]: the connection is closed.
    Oversized,
    /// A frame that breaks the WebSocket protocol: the connection is closed.
    Protocol,
}

/// What every client's thread shares with the loop.
pub struct Hub {
    /// The latest state, numbered: a client sends it when the number moves.
    state: Mutex<(u64, Arc<str>)>,
    /// The scene, sent first to each client (with its id).
    scene: Mutex<Arc<str>>,
    inputs: SyncSender<Input>,
    clients: AtomicU64,
    next_id: AtomicU64,
    /// Connections refused: a missing or wrong token, a foreign Origin, another
    /// path, too many clients.
    pub refused: AtomicU64,
    /// Messages past a client's rate, dropped in its own thread.
    pub flood: AtomicU64,
    /// Messages the loop's queue had no room for.
    pub dropped: AtomicU64,
    pub stop: AtomicBool,
}

impl Hub {
    /// Publishes a new state to every client.
    pub fn publish(&self, state: String) {
        if let Ok(mut s) = self.state.lock() {
            s.0 += 1;
            s.1 = state.into();
        }
    }

    pub fn set_scene(&self, scene: String) {
        if let Ok(mut s) = self.scene.lock() {
            *s = scene.into();
        }
    }

    fn latest(&self) -> (u64, Arc<str>) {
        match self.state.lock() {
            Ok(s) => (s.0, s.1.clone()),
            Err(_) => (0, Arc::from("")),
        }
    }

    /// A client's arrival or departure: the loop must hear it (a hand that left
    /// lets go), so the client's thread waits for room.
    fn send_surely(&self, input: Input) {
        if self.inputs.send(input).is_err() {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    fn send(&self, input: Input) {
        match self.inputs.try_send(input) {
            Ok(()) => {}
            // The loop is behind: what it cannot take is dropped, not queued.
            Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {
                self.dropped.fetch_add(1, Ordering::Relaxed);
            }
        }
    }
}

/// The listening server: its address, token and the hub.
pub struct Server {
    pub addr: SocketAddr,
    pub token: String,
    pub hub: Arc<Hub>,
    pub inputs: Receiver<Input>,
}

/// A random token of 32 hex digits from the system's generator.
fn token() -> Result<String, String> {
    let mut bytes = [0u8; 16];
    getrandom::fill(&mut bytes).map_err(|e| format!("no random token: {e}"))?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

/// Whether two strings are equal, in time that does not depend on where they
/// differ.
fn same(a: &str, b: &str) -> bool {
    a.len() == b.len() && a.bytes().zip(b.bytes()).fold(0u8, |d, (x, y)| d | (x ^ y)) == 0
}

impl Server {
    /// Listens on `addr` (port 0: one the system picks) and serves in threads.
    pub fn start(addr: SocketAddr) -> Result<Server, String> {
        let listener = TcpListener::bind(addr).map_err(|e| format!("--bind/--port {addr}: {e}"))?;
        let addr = listener
            .local_addr()
            .map_err(|e| format!("the server's address: {e}"))?;
        let token = token()?;
        let (tx, rx) = std::sync::mpsc::sync_channel(4096);
        let hub = Arc::new(Hub {
            state: Mutex::new((0, Arc::from(""))),
            scene: Mutex::new(Arc::from("")),
            inputs: tx,
            clients: AtomicU64::new(0),
            next_id: AtomicU64::new(1),
            refused: AtomicU64::new(0),
            flood: AtomicU64::new(0),
            dropped: AtomicU64::new(0),
            stop: AtomicBool::new(false),
        });
        let (h, t) = (hub.clone(), token.clone());
        std::thread::Builder::new()
            .name("live-accept".into())
            .spawn(move || accept(listener, addr, &t, h))
            .map_err(|e| format!("the server's thread: {e}"))?;
        Ok(Server {
            addr,
            token,
            hub,
            inputs: rx,
        })
    }

    /// The URL to open: the page with the session's token (on this machine's
    /// loopback when the server listens on every address).
    pub fn url(&self) -> String {
        let mut at = self.addr;
        if at.ip().is_unspecified() {
            at.set_ip(std::net::IpAddr::V4(std::net::Ipv4Addr::LOCALHOST));
        }
        format!("http://{at}/?token={}", self.token)
    }
}

fn accept(listener: TcpListener, addr: SocketAddr, token: &str, hub: Arc<Hub>) {
    for stream in listener.incoming() {
        if hub.stop.load(Ordering::Relaxed) {
            return;
        }
        let Ok(stream) = stream else {
            // Out of descriptors, say: wait rather than spin.
            std::thread::sleep(Duration::from_millis(20));
            continue;
        };
        if hub.clients.load(Ordering::Relaxed) as usize >= MAX_CLIENTS {
            refuse(
                &hub,
                &stream,
                "503 Service Unavailable",
                b"too many clients\n",
            );
            continue;
        }
        hub.clients.fetch_add(1, Ordering::Relaxed);
        let (h, token) = (hub.clone(), token.to_string());
        let spawned = std::thread::Builder::new()
            .name("live-client".into())
            .spawn(move || {
                serve(stream, addr, &token, &h);
                h.clients.fetch_sub(1, Ordering::Relaxed);
            });
        if spawned.is_err() {
            hub.clients.fetch_sub(1, Ordering::Relaxed);
        }
    }
}

/// Turns a connection away, counted.
fn refuse(hub: &Hub, s: &TcpStream, status: &str, why: &[u8]) {
    hub.refused.fetch_add(1, Ordering::Relaxed);
    let _ = respond(s, status, "text/plain", why);
}

fn respond(mut s: &TcpStream, status: &str, kind: &str, body: &[u8]) -> std::io::Result<()> {
    let head = format!(
        "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\nContent-Security-Policy: default-src 'self'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; connect-src 'self'; img-src 'self' data:\r\nConnection: close\r\n\r\n",
        body.len()
    );
    s.write_all(head.as_bytes())?;
    s.write_all(body)?;
    s.flush()
}

/// A request head: the target and the headers that matter.
struct Head {
    method: String,
    path: String,
    query: String,
    host: Option<String>,
    origin: Option<String>,
    upgrade: bool,
    key: Option<String>,
}

/// Reads a request head (up to the blank line), bounded in size and time; the
/// bytes read after it are returned too.
fn read_head(stream: &mut TcpStream) -> Option<(Head, Vec<u8>)> {
    stream.set_read_timeout(Some(HEAD_TIMEOUT)).ok()?;
    let started = Instant::now();
    let mut buf = Vec::with_capacity(1024);
    let mut chunk = [0u8; 1024];
    let end = loop {
        if let Some(i) = buf.windows(4).position(|w| w == b"\r\n\r\n") {
            break i + 4;
        }
        if buf.len() > MAX_HEAD || started.elapsed() > HEAD_TIMEOUT {
            return None;
        }
        let n = stream.read(&mut chunk).ok()?;
        if n == 0 {
            return None;
        }
        buf.extend_from_slice(&chunk[..n]);
    };
    let text = std::str::from_utf8(&buf[..end]).ok()?;
    let mut lines = text.split("\r\n");
    let mut first = lines.next()?.split(' ');
    let method = first.next()?.to_string();
    let target = first.next()?;
    let (path, query) = target.split_once('?').unwrap_or((target, ""));
    let mut head = Head {
        method,
        path: path.to_string(),
        query: query.to_string(),
        host: None,
        origin: None,
        upgrade: false,
        key: None,
    };
    for line in lines {
        let Some((name, value)) = line.split_once(':') else {
            continue;
        };
        let value = value.trim().to_string();
        match name.trim().to_ascii_lowercase().as_str() {
            "host" => head.host = Some(value),
            "origin" => head.origin = Some(value),
            "upgrade" => head.upgrade = value.eq_ignore_ascii_case("websocket"),
            "sec-websocket-key" => head.key = Some(value),
            _ => {}
        }
    }
    Some((head, buf[end..].to_vec()))
}

/// The value of `name` in a query string.
fn query_value<'a>(query: &'a str, name: &str) -> Option<&'a str> {
    query
        .split('&')
        .filter_map(|kv| kv.split_once('='))
        .find(|(k, _)| *k == name)
        .map(|(_, v)| v)
}

/// Whether `origin` is this server's own page: `http://` and this server's
/// address (the browser sends the page's origin; another site's page sends its
/// own). Off the loopback, the address the page was reached at, when it is an
/// address and not a name: a name can be pointed here by another site (DNS
/// rebinding), an address cannot.
fn own_origin(origin: &str, host: Option<&str>, addr: SocketAddr) -> bool {
    let Some(rest) = origin.strip_prefix("http://") else {
        return false;
    };
    let port = addr.port();
    let ours = [
        format!("127.0.0.1:{port}"),
        format!("localhost:{port}"),
        format!("[::1]:{port}"),
        addr.to_string(),
    ];
    let reached =
        host.is_some_and(|h| h == rest && h.parse::<SocketAddr>().is_ok_and(|a| a.port() == port));
    ours.iter().any(|o| o == rest) || (reached && !addr.ip().is_loopback())
}

fn serve(mut stream: TcpStream, addr: SocketAddr, token: &str, hub: &Hub) {
    // A client that never reads its answer holds its thread this long at most.
    let _ = stream.set_write_timeout(Some(Duration::from_secs(5)));
    let Some((head, rest)) = read_head(&mut stream) else {
        let _ = respond(&stream, "400 Bad Request", "text/plain", b"bad request\n");
        return;
    };
    let given = query_value(&head.query, "token").unwrap_or("");
    let token_ok = same(given, token);
    match (head.method.as_str(), head.path.as_str(), head.upgrade) {
        ("GET", "/", false) if token_ok => {
            let _ = respond(
                &stream,
                "200 OK",
                "text/html; charset=utf-8",
                PAGE.as_bytes(),
            );
        }
        // A browser asks for an icon; there is none, and that is no refusal.
        ("GET", "/favicon.ico", false) => {
            let _ = respond(&stream, "204 No Content", "text/plain", b"");
        }
        ("GET", "/", false) => {
            refuse(
                hub,
                &stream,
                "403 Forbidden",
                b"open the URL cobot live printed: it carries the session's token\n",
            );
        }
        ("GET", "/ws", true) => {
            let origin_ok = head
                .origin
                .as_deref()
                .is_none_or(|o| own_origin(o, head.host.as_deref(), addr));
            let Some(key) = head.key.as_deref().filter(|_| token_ok && origin_ok) else {
                let why: &[u8] = if !token_ok {
                    b"no session token, or the wrong one\n"
                } else if !origin_ok {
                    b"this page's Origin is not the session's\n"
                } else {
                    b"not a WebSocket request\n"
                };
                refuse(hub, &stream, "403 Forbidden", why);
                return;
            };
            let accept = tungstenite::handshake::derive_accept_key(key.as_bytes());
            let reply = format!("HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Accept: {accept}\r\n\r\n");
            if stream.write_all(reply.as_bytes()).is_err() {
                return;
            }
            let config = WebSocketConfig::default()
                .max_message_size(Some(MAX_MESSAGE))
                .max_frame_size(Some(MAX_MESSAGE))
                .max_write_buffer_size(1 << 20);
            let ws = WebSocket::from_partially_read(stream, rest, Role::Server, Some(config));
            client(ws, hub);
        }
        _ => {
            let _ = respond(&stream, "404 Not Found", "text/plain", b"not found\n");
        }
    }
}

/// One WebSocket client: its messages to the loop (within the rate allowed),
/// the latest state to it whenever there is a new one.
fn client(mut ws: WebSocket<TcpStream>, hub: &Hub) {
    let id = hub.next_id.fetch_add(1, Ordering::Relaxed);
    // Short reads, so that one thread both reads and sends.
    if ws
        .get_mut()
        .set_read_timeout(Some(Duration::from_millis(4)))
        .is_err()
        || ws
            .get_mut()
            .set_write_timeout(Some(Duration::from_secs(2)))
            .is_err()
    {
        return;
    }
    let _ = ws.get_mut().set_nodelay(true);
    let scene = hub
        .scene
        .lock()
        .map(|s| s.clone())
        .unwrap_or_else(|_| Arc::from(""));
    let hello = format!("{{\"type\":\"hello\",\"you\":{id},\"scene\":{scene}}}");
    if ws.send(Message::text(hello)).is_err() {
        return;
    }
    hub.send_surely(Input::Joined(id));
    let mut sent = 0u64;
    // A token bucket: MAX_RATE messages a second, a second's worth at most.
    let mut allowance = MAX_RATE;
    let mut last = Instant::now();
    let why = loop {
        if hub.stop.load(Ordering::Relaxed) {
            let _ = ws.close(None);
            let _ = ws.flush();
            break None;
        }
        match ws.read() {
            Ok(Message::Close(_)) => break None,
            Ok(msg) => {
                let now = Instant::now();
                allowance =
                    (allowance + now.duration_since(last).as_secs_f64() * MAX_RATE).min(MAX_RATE);
                last = now;
                if allowance < 1.0 {
                    // Past the rate: counted here, never queued.
                    hub.flood.fetch_add(1, Ordering::Relaxed);
                } else {
                    allowance -= 1.0;
                    match msg {
                        Message::Text(t) => hub.send(Input::Text(id, t.as_str().to_string())),
                        Message::Binary(_) => hub.send(Input::Bad(id, Bad::Binary)),
                        _ => {}
                    }
                }
            }
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(tungstenite::Error::Capacity(_)) => break Some(Bad::Oversized),
            // A page that went away without closing is no bad message.
            Err(tungstenite::Error::Protocol(
                tungstenite::error::ProtocolError::ResetWithoutClosingHandshake,
            )) => break None,
            Err(tungstenite::Error::Protocol(_) | tungstenite::Error::Utf8(_)) => {
                break Some(Bad::Protocol)
            }
            Err(_) => break None,
        }
        let (n, state) = hub.latest();
        if n != sent && !state.is_empty() {
            sent = n;
            match ws.send(Message::text(state.to_string())) {
                Ok(()) => {}
                Err(tungstenite::Error::Io(e))
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) => {}
                Err(_) => break None,
            }
        }
    };
    if let Some(why) = why {
        hub.send_surely(Input::Bad(id, why));
    }
    hub.send_surely(Input::Left(id));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_session_s_own_page_is_its_origin() {
        let addr: SocketAddr = "127.0.0.1:8123".parse().unwrap();
        for (origin, host, ours) in [
            ("http://127.0.0.1:8123", Some("127.0.0.1:8123"), true),
            ("http://localhost:8123", Some("localhost:8123"), true),
            ("http://127.0.0.1:8124", Some("127.0.0.1:8123"), false),
            ("https://127.0.0.1:8123", None, false),
            ("http://evil.example", Some("evil.example"), false),
            // A name pointed at the loopback by another site is not the session's.
            ("http://evil.example:8123", Some("evil.example:8123"), false),
            ("null", None, false),
        ] {
            assert_eq!(own_origin(origin, host, addr), ours, "{origin}");
        }
        // Bound to every address: the page as reached at this machine's
        // address, but not at a name (which another site could point here).
        let every: SocketAddr = "0.0.0.0:8123".parse().unwrap();
        for (origin, host, ours) in [
            ("http://192.168.1.5:8123", Some("192.168.1.5:8123"), true),
            ("http://127.0.0.1:8123", Some("127.0.0.1:8123"), true),
            ("http://192.168.1.5:8123", Some("192.168.1.6:8123"), false),
            ("http://evil.example:8123", Some("evil.example:8123"), false),
            ("http://[fe80::1]:8123", Some("[fe80::1]:8123"), true),
        ] {
            assert_eq!(own_origin(origin, host, every), ours, "{origin}");
        }
    }

    #[test]
    fn tokens_compare_whole() {
        assert!(same("abc", "abc"));
        assert!(!same("abc", "abd"));
        assert!(!same("abc", "ab"));
        let t = token().unwrap();
        assert_eq!(t.len(), 32);
        assert_ne!(t, token().unwrap());
    }
}
