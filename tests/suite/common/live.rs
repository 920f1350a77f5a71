//! A `cobot live` session under test: started as a process with a time bound,
//! its URL read from what it prints, WebSocket clients that speak to it, and
//! the process stopped by its id.

use std::io::{BufRead, BufReader, Read};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use tungstenite::{Message, WebSocket};

/// A live session's process and where it serves.
pub struct Live {
    pub child: Child,
    pub port: u16,
    pub token: String,
    pub dir: std::path::PathBuf,
    out: BufReader<std::process::ChildStdout>,
    /// What it writes to stderr, read as it goes (a full pipe would stall it).
    err: std::sync::Arc<std::sync::Mutex<String>>,
    started: Instant,
    /// The process is killed past this, whatever the test does.
    bound: Duration,
}

impl Live {
    /// `cobot live ARGS` in `dir`; returns once it printed its URL.
    pub fn start(dir: &std::path::Path, args: &[&str], bound: Duration) -> Live {
        std::fs::create_dir_all(dir).unwrap();
        let mut child = Command::new(env!("CARGO_BIN_EXE_cobot"))
            .arg("live")
            .args(args)
            .current_dir(dir)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("cobot live starts");
        let out = BufReader::new(child.stdout.take().unwrap());
        // The URL comes on stderr; the rest of stderr is kept as it comes (a
        // full pipe would stall the session).
        let err = std::sync::Arc::new(std::sync::Mutex::new(String::new()));
        let (tx, rx) = std::sync::mpsc::channel();
        {
            let (err, pipe) = (err.clone(), child.stderr.take().unwrap());
            std::thread::spawn(move || {
                for line in BufReader::new(pipe).lines().map_while(Result::ok) {
                    if let Some(u) = line.trim().strip_prefix("open ") {
                        let _ = tx.send(u.to_string());
                    }
                    let mut e = err.lock().unwrap();
                    e.push_str(&line);
                    e.push('\n');
                }
            });
        }
        let started = Instant::now();
        let Ok(url) = rx.recv_timeout(bound) else {
            let _ = child.kill();
            let _ = child.wait();
            panic!("cobot live printed no URL: {}", err.lock().unwrap());
        };
        let rest = url
            .strip_prefix("http://127.0.0.1:")
            .expect("served on 127.0.0.1");
        let (port, token) = rest.split_once("/?token=").expect("a token in the URL");
        Live {
            child,
            port: port.parse().unwrap(),
            token: token.to_string(),
            dir: dir.to_path_buf(),
            out,
            err,
            started,
            bound,
        }
    }

    pub fn origin(&self) -> String {
        format!("http://127.0.0.1:{}", self.port)
    }

    /// A WebSocket client with `token` and `origin` (`None`: no header).
    pub fn connect(
        &self,
        token: Option<&str>,
        origin: Option<&str>,
    ) -> Result<WebSocket<TcpStream>, tungstenite::Error> {
        use tungstenite::client::IntoClientRequest;
        let url = match token {
            Some(t) => format!("ws://127.0.0.1:{}/ws?token={t}", self.port),
            None => format!("ws://127.0.0.1:{}/ws", self.port),
        };
        let mut req = url.into_client_request()?;
        if let Some(o) = origin {
            req.headers_mut().insert("Origin", o.parse().unwrap());
        }
        let stream = TcpStream::connect(("127.0.0.1", self.port))?;
        stream.set_read_timeout(Some(Duration::from_secs(5)))?;
        let (mut ws, _) = tungstenite::client(req, stream).map_err(|e| match e {
            tungstenite::HandshakeError::Failure(e) => e,
            tungstenite::HandshakeError::Interrupted(_) => {
                tungstenite::Error::Io(std::io::ErrorKind::WouldBlock.into())
            }
        })?;
        ws.get_mut()
            .set_read_timeout(Some(Duration::from_millis(2)))?;
        Ok(ws)
    }

    /// The driver's client: connected as the page would be.
    pub fn driver(&self) -> Client {
        let ws = self
            .connect(Some(&self.token), Some(&self.origin()))
            .unwrap();
        Client::new(ws)
    }

    /// Waits for the process to end (killing it past the bound), and returns
    /// what it printed after the URL and its exit code.
    pub fn wait(mut self) -> (String, Option<i32>) {
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                let mut rest = String::new();
                self.out.read_to_string(&mut rest).unwrap();
                std::thread::sleep(Duration::from_millis(50));
                let err = self.err.lock().unwrap().clone();
                return (format!("{rest}{err}"), status.code());
            }
            if self.started.elapsed() > self.bound {
                let _ = self.child.kill();
                let _ = self.child.wait();
                panic!(
                    "cobot live ran past {:?}: killed; it said: {}",
                    self.bound,
                    self.err.lock().unwrap()
                );
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Ends the session as Ctrl-C does (SIGINT to its process id).
    pub fn interrupt(&self) {
        // SAFETY: kill(2) on the id of a child this test started and has not
        // reaped; a signal to a process that already ended is harmless.
        unsafe {
            libc::kill(self.child.id() as libc::pid_t, libc::SIGINT);
        }
    }
}

impl Drop for Live {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// A client that reads the session's messages as it goes.
pub struct Client {
    pub ws: WebSocket<TcpStream>,
    pub you: u64,
    pub scene: serde_json::Value,
    pub state: Option<serde_json::Value>,
}

impl Client {
    pub fn new(mut ws: WebSocket<TcpStream>) -> Client {
        let deadline = Instant::now() + Duration::from_secs(10);
        loop {
            assert!(Instant::now() < deadline, "no hello");
            if let Ok(Message::Text(t)) = ws.read() {
                let v: serde_json::Value = serde_json::from_str(&t).unwrap();
                if v["type"] == "hello" {
                    return Client {
                        ws,
                        you: v["you"].as_u64().unwrap(),
                        scene: v["scene"].clone(),
                        state: None,
                    };
                }
            }
        }
    }

    /// Reads what has arrived; the latest state is kept.
    pub fn drain(&mut self) -> bool {
        loop {
            match self.ws.read() {
                Ok(Message::Text(t)) => {
                    let v: serde_json::Value = serde_json::from_str(&t).unwrap();
                    if v["type"] == "state" {
                        self.state = Some(v);
                    }
                }
                Ok(_) => {}
                Err(tungstenite::Error::Io(e))
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) =>
                {
                    return true
                }
                Err(_) => return false,
            }
        }
    }

    /// Waits for a first state.
    pub fn first_state(&mut self) -> serde_json::Value {
        let deadline = Instant::now() + Duration::from_secs(10);
        while self.state.is_none() {
            assert!(Instant::now() < deadline, "no state");
            self.drain();
        }
        self.state.clone().unwrap()
    }

    pub fn send(&mut self, v: serde_json::Value) {
        self.ws.send(Message::text(v.to_string())).unwrap();
    }

    /// Drags the pointer along `path(s)` for `seconds` of wall time, sending
    /// its place every 10 ms, then lets go.
    pub fn drag(&mut self, seconds: f64, path: impl Fn(f64) -> [f64; 2]) {
        let start = Instant::now();
        loop {
            let s = start.elapsed().as_secs_f64();
            if s > seconds {
                break;
            }
            let p = path(s);
            self.send(serde_json::json!({"type": "drag", "x": p[0], "y": p[1]}));
            self.drain();
            std::thread::sleep(Duration::from_millis(10));
        }
        self.send(serde_json::json!({"type": "release"}));
    }
}
