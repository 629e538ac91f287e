//! `tracer serve`: the page's numbers are `tracer --pixel I,J --json`'s, a bad scene is
//! the command line's error, and the server holds against path traversal, malformed
//! HTTP, oversized bodies, bursts and concurrent clients, and stops cleanly on Ctrl-C.
//! The browser tests (headless Chromium through ChromeDriver) are `tests/serve_browser.rs`.

mod common;

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Child, Command, Stdio};

use common::{repo, stderr, stdout, tracer};

/// A running `tracer serve`, killed when dropped.
pub struct Served {
    child: Child,
    /// The port on 127.0.0.1.
    port: u16,
    /// Its stdout, kept open (the URL line is read from it).
    _stdout: BufReader<std::process::ChildStdout>,
}

impl Served {
    /// Start `tracer serve --port 0` with `args` in `dir`, and wait for its URL.
    fn start(dir: &Path, args: &[&str]) -> Served {
        let mut command = Command::new(env!("CARGO_BIN_EXE_tracer"));
        command.arg("serve").args(["--port", "0"]).args(args);
        Served::start_command(dir, command)
    }

    /// Start `tracer serve --port 0 --scene scenes/tiny.toml` in `dir`.
    fn tiny(dir: &Path) -> Served {
        Served::start(
            dir,
            &["--scene", repo("scenes/tiny.toml").to_str().unwrap()],
        )
    }

    /// Start `command` (a `tracer serve --port 0`, perhaps through a shell that `exec`s
    /// it) in `dir`, and wait for its URL.
    fn start_command(dir: &Path, mut command: Command) -> Served {
        let mut child = command
            .current_dir(dir)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("tracer serve starts");
        let mut line = String::new();
        let mut out = BufReader::new(child.stdout.take().unwrap());
        out.read_line(&mut line).unwrap();
        let port = line
            .split("http://127.0.0.1:")
            .nth(1)
            .and_then(|rest| rest.split('/').next())
            .and_then(|p| p.parse().ok())
            .unwrap_or_else(|| panic!("no URL in {line:?}"));
        Served {
            child,
            port,
            _stdout: out,
        }
    }
}

impl Drop for Served {
    /// Ctrl-C, as a user stops it (it removes its scratch directory); killed only if it
    /// is still running a few seconds later.
    fn drop(&mut self) {
        let _ = Command::new("kill")
            .args(["-INT", &self.child.id().to_string()])
            .status();
        for _ in 0..50 {
            if matches!(self.child.try_wait(), Ok(Some(_))) {
                return;
            }
            std::thread::sleep(std::time::Duration::from_millis(100));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Send `raw` (a whole request) and read the whole answer: status and body.
fn send(port: u16, raw: &[u8]) -> (u16, Vec<u8>) {
    send_then(port, raw, true)
}

/// [`send`], closing the sending side after the request if `half_close` (a server
/// waiting for more of a malformed request sees its end; ChromeDriver takes it for a
/// client gone).
fn send_then(port: u16, raw: &[u8], half_close: bool) -> (u16, Vec<u8>) {
    let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
    // A hung server fails the test instead of hanging it.
    s.set_read_timeout(Some(std::time::Duration::from_secs(30)))
        .unwrap();
    s.write_all(raw).unwrap();
    if half_close {
        let _ = s.shutdown(std::net::Shutdown::Write);
    }
    // Up to the end of the body its Content-Length gives (ChromeDriver keeps the
    // connection open), or to the end of the stream.
    let mut answer = Vec::new();
    let mut buf = [0u8; 1 << 16];
    loop {
        let n = s.read(&mut buf).unwrap_or(0);
        if n == 0 {
            break;
        }
        answer.extend_from_slice(&buf[..n]);
        if let Some(k) = answer.windows(4).position(|w| w == b"\r\n\r\n") {
            let head = String::from_utf8_lossy(&answer[..k]).to_string();
            let length = head.lines().find_map(|l| {
                let (name, value) = l.split_once(':')?;
                if name.eq_ignore_ascii_case("content-length") {
                    value.trim().parse::<usize>().ok()
                } else {
                    None
                }
            });
            if length.is_some_and(|len| answer.len() >= k + 4 + len) {
                break;
            }
        }
    }
    let text = String::from_utf8_lossy(&answer);
    let status = text
        .split(' ')
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    let body = match answer.windows(4).position(|w| w == b"\r\n\r\n") {
        Some(k) => answer[k + 4..].to_vec(),
        None => Vec::new(),
    };
    (status, body)
}

/// Send `raw` and read the answer's status line only (not the rest of a refused
/// request).
fn status_of(port: u16, raw: &[u8]) -> u16 {
    let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
    s.set_read_timeout(Some(std::time::Duration::from_secs(30)))
        .unwrap();
    s.write_all(raw).unwrap();
    let mut line = String::new();
    let _ = BufReader::new(s).read_line(&mut line);
    line.split(' ')
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0)
}

fn get(port: u16, path: &str) -> (u16, Vec<u8>) {
    send(
        port,
        format!("GET {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n").as_bytes(),
    )
}

fn post(port: u16, path: &str, body: &[u8]) -> (u16, Vec<u8>) {
    let mut raw = format!(
        "POST {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\nContent-Length: {}\r\n\r\n",
        body.len()
    )
    .into_bytes();
    raw.extend_from_slice(body);
    send(port, &raw)
}

fn json(body: &[u8]) -> serde_json::Value {
    serde_json::from_slice(body)
        .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(body)))
}

#[test]
fn the_trace_is_the_command_lines_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let scene = repo("scenes/default.toml");
    let s = Served::start(dir.path(), &["--scene", scene.to_str().unwrap()]);
    for (i, j, precision, at) in [
        (0, 0, "auto", "center"),
        (320, 240, "f32", "center"),
        (100, 300, "f64", "corner"),
        (639, 479, "f64", "center"),
    ] {
        let (status, body) = get(
            s.port,
            &format!("/api/trace?i={i}&j={j}&precision={precision}&pixel_at={at}"),
        );
        assert_eq!(status, 200, "{}", String::from_utf8_lossy(&body));
        let pixel = format!("{i},{j}");
        let o = tracer(
            dir.path(),
            &[
                "--scene",
                scene.to_str().unwrap(),
                "--pixel",
                &pixel,
                "--json",
                "--precision",
                precision,
                "--pixel-at",
                at,
                "--out",
                "cli",
            ],
        );
        assert!(o.status.success(), "{}", stderr(&o));
        assert_eq!(
            String::from_utf8_lossy(&body),
            stdout(&o),
            "pixel ({i}, {j})"
        );
    }
    // A pixel outside the image is the command line's error.
    let (status, body) = get(s.port, "/api/trace?i=640&j=0");
    assert_eq!(status, 400);
    assert!(
        json(&body)["error"]
            .as_str()
            .unwrap()
            .contains("outside the 640 × 480 image")
    );
    // The state lists the run's files, and each is served.
    let state = json(&get(s.port, "/api/state").1);
    assert_eq!(state["resolution"], serde_json::json!([640, 480]));
    let files = state["files"].as_array().unwrap();
    assert!(
        files.iter().any(|f| f == "render.png") && files.iter().any(|f| f == "sphere.cases.svg")
    );
    let (status, png) = get(s.port, "/files/render.png");
    assert_eq!(status, 200);
    assert!(png.starts_with(b"\x89PNG"));
    // The figures of a pixel: SVGs drawn with its ray marked, each served.
    let (status, body) = get(s.port, "/api/figures?i=320&j=240");
    assert_eq!(status, 200);
    let figures = json(&body)["figures"].as_array().unwrap().clone();
    assert!(figures.len() >= 3, "{figures:?}");
    for f in figures {
        let (status, svg) = get(s.port, &format!("/files/{}", f.as_str().unwrap()));
        assert_eq!(status, 200);
        assert!(String::from_utf8_lossy(&svg).contains("<svg"), "{f}");
    }
}

#[test]
fn every_iv_example_is_served_and_its_traces_are_the_command_lines() {
    let mut examples: Vec<_> = std::fs::read_dir(repo("scenes/iv"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "iv"))
        .collect();
    examples.sort();
    assert!(examples.len() >= 10, "{examples:?}");
    for scene in examples {
        let dir = tempfile::tempdir().unwrap();
        let name = scene.to_str().unwrap();
        let s = Served::start(dir.path(), &["--scene", name]);
        let state = json(&get(s.port, "/api/state").1);
        assert_eq!(state["scene"], name, "{name}");
        let [w, h] = [0, 1].map(|k| state["resolution"][k].as_u64().unwrap());
        // The centre, where the objects are, and a pixel off it.
        for (i, j) in [(w / 2, h / 2), (w / 3, 2 * h / 3)] {
            let (status, body) = get(s.port, &format!("/api/trace?i={i}&j={j}"));
            assert_eq!(status, 200, "{name}: {}", String::from_utf8_lossy(&body));
            let pixel = format!("{i},{j}");
            let o = tracer(
                dir.path(),
                &["--scene", name, "--pixel", &pixel, "--json", "--out", "cli"],
            );
            assert!(o.status.success(), "{name}: {}", stderr(&o));
            assert_eq!(
                String::from_utf8_lossy(&body),
                stdout(&o),
                "{name} ({i}, {j})"
            );
        }
        let (status, body) = get(s.port, &format!("/api/figures?i={}&j={}", w / 2, h / 2));
        assert_eq!(status, 200, "{name}: {}", String::from_utf8_lossy(&body));
        assert!(
            json(&body)["figures"].as_array().unwrap().len() >= 3,
            "{name}"
        );
        assert_eq!(get(s.port, "/files/render.png").0, 200, "{name}");
    }
}

#[test]
fn a_bad_scene_is_the_command_lines_error_and_the_last_render_stays() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(repo("scenes/tiny.toml"), dir.path().join("mine.toml")).unwrap();
    let s = Served::start(dir.path(), &["--scene", "mine.toml"]);
    let before = json(&get(s.port, "/api/state").1);
    let bad = "[camera]\neye = [0, 0, 1]\ncoi = [0, 0, 1]\n";
    let answer = json(&post(s.port, "/api/render", bad.as_bytes()).1);
    assert_eq!(answer["ok"], false);
    // The command line on a file of that text, under the same name.
    let cli_dir = tempfile::tempdir().unwrap();
    std::fs::write(cli_dir.path().join("mine.toml"), bad).unwrap();
    let o = tracer(cli_dir.path(), &["--scene", "mine.toml", "--out", "o"]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(answer["error"].as_str().unwrap(), stderr(&o).trim_end());
    assert_eq!(answer["exit_code"], 2);
    assert!(!cli_dir.path().join("o").exists());
    // Nothing the user had is lost: the last good render and its text stay.
    let after = json(&get(s.port, "/api/state").1);
    assert_eq!(before, after);
    assert_eq!(get(s.port, "/files/render.png").0, 200);
    // A good scene renders, and the state moves on.
    let good = std::fs::read_to_string(repo("scenes/default.toml")).unwrap();
    let answer = json(&post(s.port, "/api/render", good.as_bytes()).1);
    assert_eq!(answer["ok"], true, "{answer}");
    let state = json(&get(s.port, "/api/state").1);
    assert_eq!(state["version"], 2);
    let (status, text) = get(s.port, "/api/scene");
    assert_eq!(
        (status, String::from_utf8_lossy(&text)),
        (200, good.as_str().into())
    );
    assert_eq!(state["resolution"], serde_json::json!([640, 480]));
    assert_eq!(state["warnings"], serde_json::json!([]));
    // A scene's warnings are the command line's, at their line and column.
    let bright = good.replacen("color = [0.85, 0.18, 0.15]", "color = [1.5, 0.18, 0.15]", 1);
    assert_ne!(bright, good);
    assert_eq!(
        json(&post(s.port, "/api/render", bright.as_bytes()).1)["ok"],
        true
    );
    std::fs::write(cli_dir.path().join("mine.toml"), &bright).unwrap();
    let o = tracer(
        cli_dir.path(),
        &["--scene", "mine.toml", "--stage", "camera", "--out", "o"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let warning = json(&get(s.port, "/api/state").1)["warnings"][0]
        .as_str()
        .unwrap()
        .to_string();
    assert!(
        warning.contains("mine.toml:") && warning.contains("above 1"),
        "{warning}"
    );
    assert!(stderr(&o).contains(&warning), "{}", stderr(&o));
}

#[test]
fn it_serves_nothing_outside_the_run_and_holds_against_bad_requests() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("secret.txt"), "not for the page").unwrap();
    let s = Served::tiny(dir.path());
    for path in [
        "/files/../secret.txt",
        "/files/%2e%2e/secret.txt",
        "/files/pixel/../../secret.txt",
        "/files//etc/passwd",
        "/files/pixel/.lock",
        "/files/",
        "/files/pixel/",
        "/../../etc/passwd",
        "/api/nothing",
    ] {
        let (status, body) = get(s.port, path);
        assert_eq!(status, 404, "{path}: {}", String::from_utf8_lossy(&body));
        assert!(!String::from_utf8_lossy(&body).contains("not for the page"));
    }
    assert_eq!(
        send(
            s.port,
            b"DELETE / HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n"
        )
        .0,
        405
    );
    // Malformed HTTP: 400, and the server goes on; a burst of them too.
    assert_eq!(send(s.port, b"GARBAGE\r\n\r\n").0, 400);
    for k in 0..200 {
        let junk: &[u8] = match k % 4 {
            0 => b"GET\r\n\r\n",
            1 => b"\x00\x01\x02\xff\r\n\r\n",
            2 => b"GET / HTTP/1.1\r\nBad header line\r\n\r\n",
            _ => b"",
        };
        let _ = send(s.port, junk);
    }
    assert_eq!(get(s.port, "/").0, 200);
    // Bad query values are 400 with the reason.
    for q in [
        "i=x&j=0",
        "i=0",
        "i=0&j=0&precision=f16",
        "i=0&j=0&pixel_at=edge",
        "i=-1&j=0",
    ] {
        assert_eq!(get(s.port, &format!("/api/trace?{q}")).0, 400, "{q}");
    }
    // An oversized body is refused by its length, before it is read.
    let big = format!(
        "POST /api/render HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\nContent-Length: {}\r\n\r\n",
        tracer::serve::MAX_BODY + 1
    );
    assert_eq!(status_of(s.port, big.as_bytes()), 413);
    // On any request, a claimed length past any allocation (2⁶³ bytes aborted the process
    // of the HTTP crate used before; 2⁶⁴ − 1 panicked a worker), or past a u64: 413, and
    // the server goes on.
    for length in [
        "9223372036854775807",
        "18446744073709551615",
        "99999999999999999999999999",
    ] {
        for path in ["/api/state", "/api/render"] {
            let raw = format!(
                "GET {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: {length}\r\n\r\n"
            );
            assert_eq!(status_of(s.port, raw.as_bytes()), 413, "{path} {length}");
        }
    }
    for _ in 0..10 {
        let raw =
            "GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 18446744073709551615\r\n\r\n";
        assert_eq!(status_of(s.port, raw.as_bytes()), 413);
    }
    assert_eq!(get(s.port, "/api/state").0, 200);
    // Twelve clients that send half a scene and wait hold connections of their own, not
    // the turns to be answered: the page is still answered.
    let stalled: Vec<TcpStream> = (0..12)
        .map(|_| {
            let mut c = TcpStream::connect(("127.0.0.1", s.port)).unwrap();
            c.write_all(
                b"POST /api/render HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 5000\r\n\r\n[camera",
            )
            .unwrap();
            c
        })
        .collect();
    std::thread::sleep(std::time::Duration::from_millis(200));
    assert_eq!(get(s.port, "/api/state").0, 200);
    assert_eq!(get(s.port, "/api/trace?i=1&j=1").0, 200);
    drop(stalled);
    // Concurrent clients get the same traces.
    let expected = get(s.port, "/api/trace?i=3&j=2").1;
    let port = s.port;
    let threads: Vec<_> = (0..8)
        .map(|_| {
            std::thread::spawn(move || {
                (0..20)
                    .map(|_| get(port, "/api/trace?i=3&j=2"))
                    .collect::<Vec<_>>()
            })
        })
        .collect();
    for t in threads {
        for (status, body) in t.join().unwrap() {
            assert_eq!(status, 200);
            assert_eq!(body, expected);
        }
    }
}

/// Send `raw` on `c` a byte every 200 ms from another thread, until the server closes
/// or 40 s pass, and read the answer: its status, and the time from `start` it took.
fn dribble(c: TcpStream, raw: &'static [u8], start: std::time::Instant) -> (u16, f64) {
    let mut w = c.try_clone().unwrap();
    let writer = std::thread::spawn(move || {
        for b in raw.iter().cycle().take(200) {
            if w.write_all(std::slice::from_ref(b)).is_err() {
                return;
            }
            std::thread::sleep(std::time::Duration::from_millis(200));
        }
    });
    let (status, _) = answer_of(c);
    let took = start.elapsed().as_secs_f64();
    let _ = writer.join();
    (status, took)
}

#[test]
fn a_client_sending_slowly_gets_408_at_its_deadline_not_at_its_last_byte() {
    use tracer::serve::http::HEAD_TIMEOUT;
    let dir = tempfile::tempdir().unwrap();
    let s = Served::tiny(dir.path());
    let port = s.port;
    // A head that keeps coming, a byte every 200 ms (a deadline renewed by each read
    // would never end it), and a body likewise after a head sent at once.
    let head = std::thread::spawn(move || {
        let start = std::time::Instant::now();
        dribble(
            connect(port),
            b"GET /api/state HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Pad: aaaa",
            start,
        )
    });
    let mut c = connect(port);
    c.write_all(b"POST /api/render HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 5000\r\n\r\n")
        .unwrap();
    let (body_status, body_took) = dribble(c, b"# a comment\n", std::time::Instant::now());
    let (head_status, head_took) = head.join().unwrap();
    // The deadline, and a margin for the machine's load.
    let limit = HEAD_TIMEOUT.as_secs_f64() + 3.0;
    assert_eq!(head_status, 408);
    assert!(
        head_took >= HEAD_TIMEOUT.as_secs_f64() && head_took < limit,
        "{head_took} s"
    );
    assert_eq!(body_status, 408);
    assert!(
        body_took >= HEAD_TIMEOUT.as_secs_f64() && body_took < limit,
        "{body_took} s"
    );
    assert_eq!(get(port, "/api/state").0, 200);
}

#[test]
fn another_sites_page_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let s = Served::tiny(dir.path());
    let port = s.port;
    let state = |host: &str| {
        let raw = format!("GET /api/state HTTP/1.1\r\n{host}Connection: close\r\n\r\n");
        send(port, raw.as_bytes()).0
    };
    // This server by its address or by localhost, with its port or none.
    for host in [
        format!("Host: 127.0.0.1:{port}\r\n"),
        "Host: 127.0.0.1\r\n".into(),
        format!("Host: LocalHost:{port}\r\n"),
    ] {
        assert_eq!(state(&host), 200, "{host}");
    }
    // A name a page elsewhere gave 127.0.0.1 (DNS rebinding), another port, or none.
    for (host, status) in [
        ("Host: rebind.example.com\r\n".to_string(), 403),
        (format!("Host: rebind.example.com:{port}\r\n"), 403),
        ("Host: 127.0.0.1:1\r\n".into(), 403),
        ("Host: 127.0.0.1.example.com\r\n".into(), 403),
        (String::new(), 400),
    ] {
        assert_eq!(state(&host), status, "{host:?}");
    }
    // An absolute target names the host itself.
    let raw = format!("GET http://127.0.0.1:{port}/api/state HTTP/1.1\r\nHost: x\r\n\r\n");
    assert_eq!(send(port, raw.as_bytes()).0, 200);
    let raw = "GET http://rebind.example.com/api/state HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n";
    assert_eq!(send(port, raw.as_bytes()).0, 403);
    // A form on another site posting a scene: 403, and nothing is rendered.
    let scene = std::fs::read(repo("scenes/tiny.toml")).unwrap();
    let render = |origin: &str| {
        let mut raw = format!(
            "POST /api/render HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nOrigin: {origin}\r\nContent-Type: text/plain\r\nContent-Length: {}\r\n\r\n",
            scene.len()
        )
        .into_bytes();
        raw.extend_from_slice(&scene);
        send(port, &raw)
    };
    for origin in [
        "http://evil.example",
        "null",
        "https://127.0.0.1",
        &format!("http://127.0.0.1:{port}.evil.example"),
    ] {
        assert_eq!(render(origin).0, 403, "{origin}");
    }
    assert_eq!(json(&get(port, "/api/state").1)["version"], 1);
    // The page's own.
    let (status, body) = render(&format!("http://127.0.0.1:{port}"));
    assert_eq!(
        (status, json(&body)["ok"].clone()),
        (200, serde_json::json!(true))
    );
    assert_eq!(json(&get(port, "/api/state").1)["version"], 2);
    // HEAD is not served, and the answer says what is.
    let raw = "HEAD / HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n";
    let mut c = connect(port);
    c.write_all(raw.as_bytes()).unwrap();
    let (status, text) = answer_of(c);
    assert_eq!(status, 405);
    assert!(text.contains("\r\nAllow: GET, POST\r\n"), "{text}");
}

#[test]
fn large_bodies_are_read_and_answered_one_at_a_time_and_no_longer() {
    use tracer::serve::http::SMALL;
    let dir = tempfile::tempdir().unwrap();
    let s = Served::tiny(dir.path());
    let port = s.port;
    // tiny.toml with a comment to make it over SMALL bytes.
    let mut scene = std::fs::read_to_string(repo("scenes/tiny.toml")).unwrap();
    scene.push_str(&format!("# {}\n", "x".repeat(SMALL as usize)));
    let head = format!(
        "POST /api/render HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: {}\r\n\r\n",
        scene.len()
    );
    // While one is half sent, another gets 503.
    let mut first = connect(port);
    first.write_all(head.as_bytes()).unwrap();
    first.write_all(&scene.as_bytes()[..1000]).unwrap();
    std::thread::sleep(std::time::Duration::from_millis(300));
    let mut raw = head.clone().into_bytes();
    raw.extend_from_slice(scene.as_bytes());
    let (status, body) = send(port, &raw);
    assert_eq!(status, 503, "{}", String::from_utf8_lossy(&body));
    // Once it is all sent, it renders.
    first.write_all(&scene.as_bytes()[1000..]).unwrap();
    let (status, text) = answer_of(first);
    assert_eq!(status, 200, "{text}");
    assert!(text.contains("\"ok\":true"), "{text}");
    // A large body read whole, its client neither reading the answer nor closing (the
    // server lingers for it): the next large body is read all the same.
    let big = "render.png";
    let mut stuck = connect(port);
    let get_head = format!(
        "GET /files/{big} HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: {}\r\n\r\n",
        scene.len()
    );
    stuck.write_all(get_head.as_bytes()).unwrap();
    stuck.write_all(scene.as_bytes()).unwrap();
    std::thread::sleep(std::time::Duration::from_millis(300));
    let (status, body) = send(port, &raw);
    assert_eq!(status, 200, "{}", String::from_utf8_lossy(&body));
    drop(stuck);
}

#[cfg(target_os = "linux")]
#[test]
fn an_answer_not_taken_is_given_up_at_its_deadline() {
    use tracer::serve::http::{PER_MIB, WRITE_TIMEOUT};
    let dir = tempfile::tempdir().unwrap();
    // The default scene, whose float images are 6 MB: more than the sockets'
    // buffers hold for a client that reads nothing.
    let s = Served::start(dir.path(), &[]);
    let pid = s.child.id();
    let state = json(&get(s.port, "/api/state").1);
    let (status, first) = get(s.port, "/files/rays.error.exr");
    assert_eq!(status, 200, "{state}");
    let size = first.len() as u64;
    assert!(size > 5 << 20, "{size} bytes");
    std::thread::sleep(tracer::serve::http::LINGER + std::time::Duration::from_millis(500));
    let idle = threads(pid);
    let mut c = connect(s.port);
    let start = std::time::Instant::now();
    c.write_all(b"GET /files/rays.error.exr HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
        .unwrap();
    assert!(eventually(5, || threads(pid) > idle));
    let deadline = WRITE_TIMEOUT + PER_MIB * (size >> 20) as u32;
    assert!(
        eventually(deadline.as_secs() + 10, || threads(pid) <= idle),
        "still sending after {:?}",
        start.elapsed()
    );
    // It waited for the client that long (the buffers did not take it all).
    assert!(start.elapsed() >= WRITE_TIMEOUT, "{:?}", start.elapsed());
    drop(c);
    assert_eq!(get(s.port, "/api/state").0, 200);
}

#[cfg(target_os = "linux")]
#[test]
fn the_scenes_text_is_sent_without_a_copy_per_client() {
    let dir = tempfile::tempdir().unwrap();
    let s = Served::tiny(dir.path());
    let pid = s.child.id();
    let rss = || {
        let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
        status
            .lines()
            .find_map(|l| l.strip_prefix("VmRSS:"))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
            .unwrap()
            << 10
    };
    // A scene of 8 MiB (a comment of quotes, which JSON would double).
    let mut scene = std::fs::read_to_string(repo("scenes/tiny.toml")).unwrap();
    scene.push_str(&format!("# {}\n", "\"".repeat(8 << 20)));
    let (status, body) = post(s.port, "/api/render", scene.as_bytes());
    assert_eq!(status, 200, "{}", String::from_utf8_lossy(&body));
    std::thread::sleep(std::time::Duration::from_millis(500));
    let before = rss();
    // Twenty clients ask for it and read nothing.
    let clients: Vec<TcpStream> = (0..20)
        .map(|_| {
            let mut c = connect(s.port);
            c.write_all(b"GET /api/scene HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
                .unwrap();
            c
        })
        .collect();
    std::thread::sleep(std::time::Duration::from_millis(1000));
    let grown = rss().saturating_sub(before);
    // Copies would be 20 × 8 MiB; each connection holds its stack and buffers.
    assert!(grown < 32 << 20, "{} MiB more for 20 clients", grown >> 20);
    // And the state, which every page asks for, stays small.
    let (_, state) = get(s.port, "/api/state");
    assert!(state.len() < 64 << 10, "{} bytes", state.len());
    drop(clients);
    let (status, text) = get(s.port, "/api/scene");
    assert_eq!((status, text.len()), (200, scene.len()));
}

#[cfg(target_os = "linux")]
#[test]
fn a_large_answer_not_taken_holds_up_no_other_and_is_cut_at_its_deadline() {
    use tracer::serve::http::{LARGE_ANSWER, PER_MIB, WRITE_TIMEOUT};
    let dir = tempfile::tempdir().unwrap();
    // 20 000 spheres in a row, behind one another from the eye, at a small size: the
    // trace of a pixel lists every object, several MB of it.
    let mut scene = String::from(
        "[camera]\neye = [0, 0, 10]\ncoi = [0, 0, 0]\nup = [0, 1, 0]\nfov_y = 40\nresolution = [16, 12]\n",
    );
    for k in 0..20_000 {
        scene.push_str(&format!(
            "[[sphere]]\ncenter = [{}, 0, -{k}]\nradius = 0.25\ncolor = [0.5, 0.5, 0.5]\n",
            (k % 7) as f64 * 0.1
        ));
    }
    std::fs::write(dir.path().join("many.toml"), &scene).unwrap();
    let s = Served::start(dir.path(), &["--scene", "many.toml"]);
    let port = s.port;
    let (status, trace) = get(port, "/api/trace?i=8&j=6");
    assert_eq!(status, 200);
    let size = trace.len() as u64;
    // Large, and more than the sockets' buffers hold for a client that reads nothing.
    let need = LARGE_ANSWER.max(5 << 20);
    assert!(size > need, "{size} bytes");
    // A client that asks for it and reads nothing.
    let mut stuck = connect(port);
    stuck
        .write_all(b"GET /api/trace?i=8&j=6 HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    // Meanwhile another large answer is 503 at once (the page asks again), and the page's
    // small answers go on.
    let start = std::time::Instant::now();
    let (status, body) = get(port, "/api/trace?i=3&j=3");
    let shown = String::from_utf8_lossy(&body[..body.len().min(300)]).into_owned();
    assert_eq!(status, 503, "{shown}");
    assert_eq!(get(port, "/api/state").0, 200);
    assert_eq!(get(port, "/").0, 200);
    assert!(start.elapsed().as_secs_f64() < 5.0, "{:?}", start.elapsed());
    drop(stuck);
    // A client that reads it slowly, 16 KiB every half second (a write deadline renewed
    // by each write would never end it): given up at the answer's deadline, its thread
    // ended, while the client still reads what the kernel had queued.
    assert!(eventually(10, || get(port, "/api/trace?i=8&j=6").0 == 200));
    let pid = s.child.id();
    std::thread::sleep(tracer::serve::http::LINGER + std::time::Duration::from_millis(500));
    let idle = threads(pid);
    let start = std::time::Instant::now();
    let reader = std::thread::spawn(move || {
        let mut slow = connect(port);
        slow.write_all(b"GET /api/trace?i=8&j=6 HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
            .unwrap();
        let mut buf = vec![0u8; 16 << 10];
        let begun = std::time::Instant::now();
        while begun.elapsed().as_secs() < 40 {
            match slow.read(&mut buf) {
                Ok(0) | Err(_) => return,
                Ok(_) => std::thread::sleep(std::time::Duration::from_millis(500)),
            }
        }
    });
    assert!(eventually(5, || threads(pid) > idle));
    let deadline = (WRITE_TIMEOUT + PER_MIB * (size >> 20) as u32).as_secs_f64();
    assert!(eventually(deadline as u64 + 10, || threads(pid) <= idle));
    let took = start.elapsed().as_secs_f64();
    assert!(took >= deadline - 1.0, "{took} s, deadline {deadline} s");
    assert!(
        !reader.is_finished(),
        "the client had all of it within {took} s"
    );
    drop(reader);
}

#[test]
fn a_request_from_another_site_by_its_browsers_word_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let s = Served::tiny(dir.path());
    let port = s.port;
    let with = |header: &str| {
        let raw = format!(
            "GET /api/figures?i=1&j=1 HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n{header}Connection: close\r\n\r\n"
        );
        send(port, raw.as_bytes()).0
    };
    // An <img> on another site's page: the browser says cross-site (or same-site, for
    // another port of localhost), and sends no Origin.
    for (header, status) in [
        ("Sec-Fetch-Site: cross-site\r\n", 403),
        ("Sec-Fetch-Site: same-site\r\n", 403),
        ("Sec-Fetch-Site: same-origin\r\n", 200),
        ("Sec-Fetch-Site: none\r\n", 200),
        ("", 200),
        ("Sec-Fetch-Site: none\r\nSec-Fetch-Site: none\r\n", 400),
        // An origin names its port: one without is another server's (port 80's).
        ("Origin: http://127.0.0.1\r\n", 403),
        ("Origin: http://localhost\r\n", 403),
        (&format!("Origin: http://localhost:{port}\r\n"), 200),
        (
            &format!("Origin: http://evil.example\r\nOrigin: http://127.0.0.1:{port}\r\n"),
            400,
        ),
        // A link elsewhere opens the page itself, not anything else.
        (
            "Sec-Fetch-Site: cross-site\r\nSec-Fetch-Mode: navigate\r\nSec-Fetch-Dest: document\r\n",
            403,
        ),
    ] {
        assert_eq!(with(header), status, "{header:?}");
    }
    let navigate = |path: &str| {
        let raw = format!(
            "GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nSec-Fetch-Site: cross-site\r\nSec-Fetch-Mode: navigate\r\nSec-Fetch-Dest: document\r\n\r\n"
        );
        send(port, raw.as_bytes()).0
    };
    assert_eq!(navigate("/"), 200);
    assert_eq!(navigate("/?from=notes"), 200);
    assert_eq!(navigate("/api/state"), 403);
    assert_eq!(navigate("/files/render.png"), 403);
    // An <iframe> is not a page opened: 403.
    let raw = format!(
        "GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nSec-Fetch-Site: cross-site\r\nSec-Fetch-Mode: navigate\r\nSec-Fetch-Dest: iframe\r\n\r\n"
    );
    assert_eq!(send(port, raw.as_bytes()).0, 403);
    // HTTP/1.0 may leave out the Host (no browser does); HTTP/1.1 may not.
    assert_eq!(send(port, b"GET /api/state HTTP/1.0\r\n\r\n").0, 200);
    assert_eq!(send(port, b"GET /api/state HTTP/1.1\r\n\r\n").0, 400);
    // A head with bare CRs for line ends is malformed at once, not after the deadline.
    let start = std::time::Instant::now();
    let mut c = connect(port);
    c.write_all(b"GET / HTTP/1.1\rHost: 127.0.0.1\r\r").unwrap();
    assert_eq!(answer_of(c).0, 400);
    assert!(start.elapsed().as_secs_f64() < 5.0, "{:?}", start.elapsed());
}

/// A raw connection to the server on `port`, its reads bounded by 30 s.
fn connect(port: u16) -> TcpStream {
    let c = TcpStream::connect(("127.0.0.1", port)).unwrap();
    c.set_read_timeout(Some(std::time::Duration::from_secs(30)))
        .unwrap();
    c
}

/// Everything the server sends on `c` until it closes: its status and whole answer.
fn answer_of(mut c: TcpStream) -> (u16, String) {
    let mut answer = Vec::new();
    let _ = c.read_to_end(&mut answer);
    let text = String::from_utf8_lossy(&answer).into_owned();
    let status = text
        .split(' ')
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    (status, text)
}

/// How many threads the process `pid` has now.
#[cfg(target_os = "linux")]
fn threads(pid: u32) -> usize {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    status
        .lines()
        .find_map(|l| l.strip_prefix("Threads:"))
        .and_then(|n| n.trim().parse().ok())
        .unwrap()
}

/// Poll `ok` every 50 ms for up to `seconds`: whether it came true.
fn eventually(seconds: u64, mut ok: impl FnMut() -> bool) -> bool {
    let until = std::time::Instant::now() + std::time::Duration::from_secs(seconds);
    while std::time::Instant::now() < until {
        if ok() {
            return true;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    ok()
}

#[cfg(target_os = "linux")]
#[test]
fn what_a_client_holds_is_bounded_and_given_back() {
    use tracer::serve::http::{HEAD_TIMEOUT, MAX_CONNECTIONS, MAX_HEAD, SILENT};
    let dir = tempfile::tempdir().unwrap();
    let s = Served::tiny(dir.path());
    let pid = s.child.id();
    assert_eq!(get(s.port, "/").0, 200);
    // Once that request's connection has lingered its last (at most a second).
    std::thread::sleep(tracer::serve::http::LINGER + std::time::Duration::from_millis(500));
    let idle_threads = threads(pid);
    // A header line that never ends: 431 once the head passes its cap, not a buffer
    // that grows with what the client sends.
    let mut c = connect(s.port);
    c.write_all(b"GET / HTTP/1.1\r\nX-Long: ").unwrap();
    let line = vec![b'a'; 4 * MAX_HEAD];
    // The server may stop reading (and close) before all of it is written.
    let _ = c.write_all(&line);
    assert_eq!(answer_of(c).0, 431);
    // So does a head of many short lines.
    let mut c = connect(s.port);
    let _ = c.write_all(format!("GET / HTTP/1.1\r\n{}", "A: b\r\n".repeat(MAX_HEAD)).as_bytes());
    assert_eq!(answer_of(c).0, 431);
    // Fifty bodies refused by their length: each connection is answered 413 and closed,
    // and its thread ends (the HTTP crate used before kept both, for good).
    for _ in 0..50 {
        let mut c = connect(s.port);
        let raw =
            "POST /api/render HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 99999999999\r\n\r\n";
        c.write_all(raw.as_bytes()).unwrap();
        let (status, _) = answer_of(c);
        assert_eq!(status, 413);
    }
    assert!(
        eventually(5, || threads(pid) <= idle_threads),
        "{} threads after the refusals, {idle_threads} before",
        threads(pid)
    );
    // Connections that send a byte of a head and wait, to the cap: one more is answered
    // 503 at once, while the page waits for them...
    let start = std::time::Instant::now();
    let idle: Vec<TcpStream> = (0..MAX_CONNECTIONS)
        .map(|_| {
            let mut c = connect(s.port);
            c.write_all(b"G").unwrap();
            c
        })
        .collect();
    // (each is being read once its thread runs)
    assert!(eventually(10, || threads(pid) >= idle_threads + MAX_CONNECTIONS));
    let (status, text) = answer_of(connect(s.port));
    assert_eq!(status, 503, "{text}");
    // ...until their time to send a head is up: then each is answered 408 and closed,
    // and the page is answered again.
    for c in idle {
        let (status, text) = answer_of(c);
        assert_eq!(status, 408, "{text}");
    }
    assert!(start.elapsed() >= HEAD_TIMEOUT);
    assert!(eventually(5, || get(s.port, "/api/state").0 == 200));
    assert!(eventually(5, || threads(pid) <= idle_threads));
    // Connections that send nothing at all (a browser's preconnects, which another
    // site's page can have it open under names of their own for 127.0.0.1), to the cap:
    // while more than half the connections are taken, silent ones are closed, unanswered,
    // after SILENT, not after HEAD_TIMEOUT: the page is answered again within seconds,
    // while they are all still open on this side.
    let start = std::time::Instant::now();
    let silent: Vec<TcpStream> = (0..MAX_CONNECTIONS).map(|_| connect(s.port)).collect();
    assert!(eventually(10, || get(s.port, "/api/state").0 == 200));
    let took = start.elapsed();
    assert!(took >= SILENT && took < HEAD_TIMEOUT / 2, "{took:?}");
    // Those closed were closed without a word; the rest, once no longer crowded, wait
    // for their head as any connection does.
    let (closed, answered): (Vec<_>, Vec<_>) = silent
        .into_iter()
        .map(answer_of)
        .partition(|(status, _)| *status == 0);
    assert!(
        closed.len() >= MAX_CONNECTIONS / 2 - 1,
        "{} closed",
        closed.len()
    );
    assert!(closed.iter().all(|(_, text)| text.is_empty()));
    assert!(
        answered.iter().all(|(status, _)| *status == 408),
        "{answered:?}"
    );
    assert!(eventually(5, || threads(pid) <= idle_threads));
}

#[cfg(target_os = "linux")]
#[test]
fn out_of_file_descriptors_it_waits_and_answers_again() {
    let dir = tempfile::tempdir().unwrap();
    let mut command = Command::new("sh");
    // 40 descriptors: room for the render of a tiny scene and a few connections.
    command.args([
        "-c",
        "ulimit -n 40 && exec \"$0\" serve --port 0 --scene \"$1\"",
        env!("CARGO_BIN_EXE_tracer"),
        repo("scenes/tiny.toml").to_str().unwrap(),
    ]);
    let s = Served::start_command(dir.path(), command);
    assert_eq!(get(s.port, "/api/state").0, 200);
    // More connections than descriptors: those past the limit wait unaccepted, and the
    // server waits between failed accepts instead of spinning on them.
    let pid = s.child.id();
    let open = || {
        std::fs::read_dir(format!("/proc/{pid}/fd"))
            .unwrap()
            .count()
    };
    // The CPU time it has used, in clock ticks (fields 14 and 15 of /proc/PID/stat).
    let cpu = || {
        let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap();
        // The fields after the command's name, from the 3rd (the state) on.
        let f: Vec<&str> = stat[stat.rfind(')').unwrap() + 2..].split(' ').collect();
        f[14 - 3].parse::<u64>().unwrap() + f[15 - 3].parse::<u64>().unwrap()
    };
    let held: Vec<TcpStream> = (0..80).map(|_| connect(s.port)).collect();
    assert!(
        eventually(5, || open() >= 38),
        "{} descriptors open",
        open()
    );
    let used = cpu();
    std::thread::sleep(std::time::Duration::from_millis(1000));
    let spent = cpu() - used;
    // A second of failed accepts: a spinning loop spends ~100 ticks, the waits ~0.
    assert!(
        spent < 20,
        "{spent} clock ticks over a second out of descriptors"
    );
    drop(held);
    // Once they close, it accepts and answers again (the HTTP crate used before ended
    // its accepting thread at the first failed accept, and answered nothing more).
    assert!(eventually(10, || get(s.port, "/api/state").0 == 200));
    assert_eq!(get(s.port, "/api/trace?i=1&j=1").0, 200);
}

#[test]
fn one_render_at_a_time() {
    let dir = tempfile::tempdir().unwrap();
    let s = Served::tiny(dir.path());
    // A render that takes a while (the default scene at 1024 × 768, every stage), and
    // others sent while it runs: those get 503, or render after it.
    let slow = std::fs::read_to_string(repo("scenes/default.toml"))
        .unwrap()
        .replace("resolution = [640, 480]", "resolution = [1024, 768]");
    assert!(slow.contains("[1024, 768]"));
    let port = s.port;
    let body = slow.clone();
    let first = std::thread::spawn(move || post(port, "/api/render", body.as_bytes()));
    std::thread::sleep(std::time::Duration::from_millis(150));
    let statuses: Vec<u16> = (0..3)
        .map(|_| post(port, "/api/render", slow.as_bytes()).0)
        .collect();
    assert_eq!(first.join().unwrap().0, 200);
    assert!(statuses.contains(&503), "{statuses:?}");
    assert!(
        statuses.iter().all(|&c| c == 503 || c == 200),
        "{statuses:?}"
    );
    // Traces are answered meanwhile and after.
    assert_eq!(get(port, "/api/trace?i=5&j=5").0, 200);
}

#[cfg(unix)]
#[test]
fn ctrl_c_stops_it_and_leaves_nothing_behind() {
    let dir = tempfile::tempdir().unwrap();
    let s = Served::start(dir.path(), &[]);
    let pid = s.child.id();
    let prefix = format!(".tracer-{pid}-");
    let scratch = || {
        std::fs::read_dir(std::env::temp_dir())
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
            .count()
    };
    assert_eq!(scratch(), 1, "its scratch directory, while it runs");
    assert_eq!(get(s.port, "/api/state").0, 200);
    let mut s = s;
    let killed = Command::new("kill")
        .args(["-INT", &pid.to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let status = s.child.wait().unwrap();
    assert_eq!(status.code(), Some(130));
    assert_eq!(scratch(), 0, "its scratch directory is removed");
    assert!(
        std::fs::read_dir(dir.path()).unwrap().next().is_none(),
        "nothing in its working directory"
    );
}

/// A WebDriver request to ChromeDriver on `port`: the JSON answer's `value`.
fn webdriver(
    port: u16,
    method: &str,
    path: &str,
    body: Option<serde_json::Value>,
) -> serde_json::Value {
    let body = body.map(|b| b.to_string()).unwrap_or_default();
    let raw = format!(
        "{method} {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    );
    let (status, answer) = send_then(port, raw.as_bytes(), false);
    let v = json(&answer);
    assert_eq!(status, 200, "{method} {path}: {v}");
    v["value"].clone()
}

/// The trace's quantities as the page lists them: (path, value) of every leaf (a value
/// that is not an object, or a list of such), in order.
fn leaves(v: &serde_json::Value, path: &str, out: &mut Vec<(String, serde_json::Value)>) {
    let leaf = |v: &serde_json::Value| match v {
        serde_json::Value::Object(_) => false,
        serde_json::Value::Array(items) => !items.iter().any(|x| x.is_object() || x.is_array()),
        _ => true,
    };
    let mut at = |key: String, x: &serde_json::Value| {
        let p = if path.is_empty() {
            key
        } else {
            format!("{path}.{key}")
        };
        if leaf(x) {
            out.push((p, x.clone()));
        } else {
            leaves(x, &p, out);
        }
    };
    match v {
        serde_json::Value::Object(map) => map.iter().for_each(|(k, x)| at(k.clone(), x)),
        serde_json::Value::Array(items) => items
            .iter()
            .enumerate()
            .for_each(|(k, x)| at(k.to_string(), x)),
        _ => {}
    }
}

/// The same value: numbers by value (JavaScript writes 4.0 as 4), the rest alike.
fn same(a: &serde_json::Value, b: &serde_json::Value) -> bool {
    match (a, b) {
        (serde_json::Value::Number(x), serde_json::Value::Number(y)) => x.as_f64() == y.as_f64(),
        (serde_json::Value::Array(x), serde_json::Value::Array(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(p, q)| same(p, q))
        }
        _ => a == b,
    }
}

/// Standard base64, as WebDriver's screenshots are sent.
fn base64(text: &str) -> Vec<u8> {
    let value = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        _ => 63,
    };
    let digits: Vec<u8> = text
        .bytes()
        .filter(|c| c.is_ascii_alphanumeric() || *c == b'+' || *c == b'/')
        .collect();
    let mut out = Vec::new();
    for chunk in digits.chunks(4) {
        let n = chunk
            .iter()
            .enumerate()
            .fold(0u32, |n, (k, &c)| n | u32::from(value(c)) << (18 - 6 * k));
        out.extend_from_slice(&n.to_be_bytes()[1..chunk.len()]);
    }
    out
}

/// Where a program is, from `PATH`.
fn on_path(name: &str) -> Option<std::path::PathBuf> {
    std::env::split_paths(&std::env::var_os("PATH")?)
        .map(|d| d.join(name))
        .find(|p| p.is_file())
}

/// ChromeDriver on a free port, killed when dropped.
struct Driver {
    child: Child,
    port: u16,
}

impl Drop for Driver {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A WebDriver session, ended when dropped (a failing test leaves no browser behind).
struct Session {
    driver: u16,
    id: String,
}

impl Drop for Session {
    fn drop(&mut self) {
        let raw = format!(
            "DELETE /session/{} HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\nContent-Length: 0\r\n\r\n",
            self.id
        );
        let _ = send_then(self.driver, raw.as_bytes(), false);
    }
}

/// The element `css` selects: its WebDriver reference, and the id in it.
fn find(driver: u16, session: &str, css: &str) -> (serde_json::Value, String) {
    let element = webdriver(
        driver,
        "POST",
        &format!("/session/{session}/element"),
        Some(serde_json::json!({"using": "css selector", "value": css})),
    );
    let id = element
        .as_object()
        .and_then(|o| o.values().next())
        .and_then(|v| v.as_str());
    let id = id
        .unwrap_or_else(|| panic!("no element {css}: {element}"))
        .to_string();
    (element, id)
}

/// Run a script in the page and return its value.
fn script(driver: u16, session: &str, js: &str, args: serde_json::Value) -> serde_json::Value {
    webdriver(
        driver,
        "POST",
        &format!("/session/{session}/execute/sync"),
        Some(serde_json::json!({"script": js, "args": args})),
    )
}

/// Wait (up to 30 s) for a script to return something truthy (not null, false, 0 or "").
fn wait_for(driver: u16, session: &str, js: &str) -> serde_json::Value {
    for _ in 0..300 {
        let v = script(driver, session, js, serde_json::json!([]));
        let truthy = !(v.is_null() || v == false || v == 0 || v == "");
        if truthy {
            return v;
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    let page = script(
        driver,
        session,
        "return document.getElementById('figures').innerHTML.slice(0, 3000) + ' / ' + Array.from(document.querySelectorAll('#figures img')).map(i => i.complete + ':' + i.naturalWidth).join(',');",
        serde_json::json!([]),
    );
    panic!(
        "the page never gave {js}; it shows:\n{}",
        page.as_str().unwrap_or("")
    );
}

#[test]
#[ignore = "needs headless Chromium and ChromeDriver (apt-get install chromium chromium-driver); .ci/run installs them and runs it with --ignored"]
fn in_a_browser_the_page_shows_the_traces_numbers_and_the_scenes_errors() {
    let (Some(chromium), Some(chromedriver)) = (on_path("chromium"), on_path("chromedriver"))
    else {
        panic!(
            "no headless Chromium: this test needs `chromium` and `chromedriver` on PATH \
             (Debian: apt-get install chromium chromium-driver; .ci/run installs them)"
        );
    };
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(repo("scenes/default.toml"), dir.path().join("scene.toml")).unwrap();
    let served = Served::start(dir.path(), &["--scene", "scene.toml"]);
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let driver = Driver {
        child: Command::new(&chromedriver)
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("chromedriver starts"),
        port,
    };
    let d = driver.port;
    for _ in 0..100 {
        if TcpStream::connect(("127.0.0.1", d)).is_ok() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    let session = webdriver(
        d,
        "POST",
        "/session",
        Some(serde_json::json!({"capabilities": {"alwaysMatch": {
            "goog:chromeOptions": {
                "binary": chromium,
                "args": ["--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=2400,1400"]
            },
            "goog:loggingPrefs": {"browser": "ALL"}
        }}})),
    )["sessionId"]
        .as_str()
        .unwrap()
        .to_string();
    let _ends = Session {
        driver: d,
        id: session.clone(),
    };
    let url = format!("http://127.0.0.1:{}/", served.port);
    webdriver(
        d,
        "POST",
        &format!("/session/{session}/url"),
        Some(serde_json::json!({ "url": url })),
    );
    wait_for(
        d,
        &session,
        "const r = document.getElementById('render'); return r.complete && r.naturalWidth;",
    );
    // Zoom 1: the whole 640 × 480 image on the page.
    script(
        d,
        &session,
        "const z = document.getElementById('zoom'); z.value = 1; z.dispatchEvent(new Event('input'));",
        serde_json::json!([]),
    );
    let (element, eid) = find(d, &session, "#render");
    let rect = webdriver(
        d,
        "GET",
        &format!("/session/{session}/element/{eid}/rect"),
        None,
    );
    let (w, h) = (
        rect["width"].as_f64().unwrap(),
        rect["height"].as_f64().unwrap(),
    );
    assert_eq!((w, h), (640.0, 480.0));
    let (i, j) = (330u32, 250u32);
    // A click on the pixel's centre, by the pointer (offsets from the image's centre).
    let (x, y) = (i as f64 + 0.5 - w / 2.0, (479 - j) as f64 + 0.5 - h / 2.0);
    webdriver(
        d,
        "POST",
        &format!("/session/{session}/actions"),
        Some(
            serde_json::json!({"actions": [{"type": "pointer", "id": "mouse",
            "parameters": {"pointerType": "mouse"},
            "actions": [
                {"type": "pointerMove", "origin": element, "x": x.floor() as i64, "y": y.floor() as i64},
                {"type": "pointerDown", "button": 0},
                {"type": "pointerUp", "button": 0}
            ]}]}),
        ),
    );
    let shown = |pixel: (u32, u32)| {
        wait_for(
            d,
            &session,
            &format!(
                "return document.getElementById('trace').dataset.pixel === '{},{}';",
                pixel.0, pixel.1
            ),
        );
        script(
            d,
            &session,
            "return Array.from(document.querySelectorAll('#trace [data-path]')).map(e => [e.dataset.path, e.dataset.json]);",
            serde_json::json!([]),
        )
    };
    let check = |pixel: (u32, u32), on_page: serde_json::Value| {
        let p = format!("{},{}", pixel.0, pixel.1);
        let o = tracer(
            dir.path(),
            &[
                "--scene",
                "scene.toml",
                "--pixel",
                &p,
                "--json",
                "--out",
                "cli",
            ],
        );
        assert!(o.status.success(), "{}", stderr(&o));
        let mut expected = Vec::new();
        leaves(
            &serde_json::from_str(stdout(&o).trim()).unwrap(),
            "",
            &mut expected,
        );
        let got: Vec<(String, serde_json::Value)> = on_page
            .as_array()
            .unwrap()
            .iter()
            .map(|e| {
                (
                    e[0].as_str().unwrap().to_string(),
                    serde_json::from_str(e[1].as_str().unwrap()).unwrap(),
                )
            })
            .collect();
        // Every quantity, by its path (on the page in its JSON's order; the parsed
        // value here keeps no order).
        let expected: std::collections::BTreeMap<_, _> = expected.into_iter().collect();
        let got_map: std::collections::BTreeMap<_, _> = got.iter().cloned().collect();
        assert_eq!(got_map.len(), got.len(), "a path shown twice");
        assert_eq!(
            got_map.keys().collect::<Vec<_>>(),
            expected.keys().collect::<Vec<_>>(),
            "the page's quantities"
        );
        for (p, v) in &got_map {
            assert!(
                same(v, &expected[p]),
                "{p}: the page shows {v}, the trace has {}",
                expected[p]
            );
        }
        // The page's first quantity is the trace's first: the pixel.
        assert_eq!(got[0].0, "pixel");
        expected.len()
    };
    let fields = check((i, j), shown((i, j)));
    assert!(fields > 50, "{fields} quantities");
    let ms = script(
        d,
        &session,
        "return document.getElementById('trace').dataset.ms;",
        serde_json::json!([]),
    );
    eprintln!("click to trace shown: {ms} ms; {fields} quantities");
    // The arrow keys move the pixel.
    webdriver(
        d,
        "POST",
        &format!("/session/{session}/actions"),
        Some(
            serde_json::json!({"actions": [{"type": "key", "id": "keyboard",
            "actions": [{"type": "keyDown", "value": "\u{E014}"}, {"type": "keyUp", "value": "\u{E014}"}]}]}),
        ),
    );
    check((i + 1, j), shown((i + 1, j)));
    // The figures of the clicked pixel are drawn and shown.
    wait_for(
        d,
        &session,
        "return document.querySelectorAll('#figures img').length >= 3 && Array.from(document.querySelectorAll('#figures img')).every(i => i.complete && i.naturalWidth > 0);",
    );
    // A screenshot, not blank; kept where TRACER_SERVE_SCREENSHOT says (docs/serve.md).
    let png = base64(
        webdriver(d, "GET", &format!("/session/{session}/screenshot"), None)
            .as_str()
            .unwrap(),
    );
    let image = image::load_from_memory(&png).unwrap().to_rgb8();
    let colours: std::collections::HashSet<[u8; 3]> = image.pixels().map(|p| p.0).collect();
    assert!(
        colours.len() > 200,
        "a screenshot of {} colours",
        colours.len()
    );
    if let Some(path) = std::env::var_os("TRACER_SERVE_SCREENSHOT") {
        std::fs::write(path, &png).unwrap();
    }
    // An invalid scene in the editor: the page shows the command line's error.
    let bad = "[camera]\neye = [0, 0, 1]\ncoi = [0, 0, 1]\n";
    script(
        d,
        &session,
        "document.getElementById('scene').value = arguments[0];",
        serde_json::json!([bad]),
    );
    let (_, bid) = find(d, &session, "#render-button");
    webdriver(
        d,
        "POST",
        &format!("/session/{session}/element/{bid}/click"),
        Some(serde_json::json!({})),
    );
    let shown_error = wait_for(
        d,
        &session,
        "return document.getElementById('scene-error').textContent;",
    );
    let cli = tempfile::tempdir().unwrap();
    std::fs::write(cli.path().join("scene.toml"), bad).unwrap();
    let o = tracer(cli.path(), &["--scene", "scene.toml", "--out", "o"]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(shown_error.as_str().unwrap(), stderr(&o).trim_end());
    // No error in the browser's console.
    let log = webdriver(
        d,
        "POST",
        &format!("/session/{session}/se/log"),
        Some(serde_json::json!({"type": "browser"})),
    );
    let severe: Vec<_> = log
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["level"] == "SEVERE")
        .collect();
    assert!(severe.is_empty(), "console errors: {severe:?}");
}

#[test]
fn the_bounds_docs_serve_md_states_are_the_servers() {
    use tracer::serve::http::*;
    let page = std::fs::read_to_string(repo("docs/serve.md")).unwrap();
    let row = |what: &str| {
        page.lines()
            .find(|l| l.trim_start().starts_with(&format!("| {what} |")))
            .unwrap_or_else(|| panic!("no row {what:?} in docs/serve.md"))
            .to_string()
    };
    let (kib, mib) = (|n: u64| n >> 10, |n: u64| n >> 20);
    let secs = |d: std::time::Duration| d.as_secs_f64();
    let cases: Vec<(String, String)> = vec![
        (
            "connections open at once".into(),
            format!("| {MAX_CONNECTIONS} | 503"),
        ),
        (
            "requests not naming this server, or from another site's page".into(),
            "| 403 |".into(),
        ),
        (
            "requests answered at once (traces, files, renders)".into(),
            format!("| {MAX_ANSWERING} | wait"),
        ),
        (
            format!(
                "answers over {} MiB held in memory (a trace of some 3000 objects)",
                mib(LARGE_ANSWER)
            ),
            "| one being sent | 503".into(),
        ),
        (
            "a request head (request line and header lines)".into(),
            format!("| {} KiB, {MAX_HEADERS} lines | 431", kib(MAX_HEAD as u64)),
        ),
        (
            "the time to send a first byte, while more than half the connections are taken".into(),
            format!("| {} s | closed, unanswered |", secs(SILENT)),
        ),
        (
            "the time to send the head".into(),
            format!("| {} s from connecting | 408", secs(HEAD_TIMEOUT)),
        ),
        (
            "a body".into(),
            format!(
                "| {} MiB + {} KiB,",
                mib(tracer::scene::MAX_SCENE_BYTES as u64),
                kib((tracer::serve::MAX_BODY - tracer::scene::MAX_SCENE_BYTES) as u64)
            ),
        ),
        (
            format!(
                "bodies over {} KiB, from being read to being answered",
                kib(SMALL)
            ),
            "| one at a time | 503 |".into(),
        ),
        (
            "the time to send a body".into(),
            format!(
                "| {} s + {} s per MiB | 408",
                secs(HEAD_TIMEOUT),
                secs(PER_MIB)
            ),
        ),
        (
            "the time to take an answer".into(),
            format!(
                "| {} s + {} s per MiB |",
                secs(WRITE_TIMEOUT),
                secs(PER_MIB)
            ),
        ),
        (
            "a refused body still arriving".into(),
            format!(
                "| {} MiB read and dropped, for {} s |",
                mib(LINGER_BYTES),
                secs(LINGER)
            ),
        ),
        (
            "a failed accept (out of file descriptors)".into(),
            format!("| waits {} ms |", ACCEPT_RETRY.as_millis()),
        ),
    ];
    for (what, says) in cases {
        let line = row(&what);
        assert!(line.contains(&says), "{what}: {line:?} lacks {says:?}");
    }
}
