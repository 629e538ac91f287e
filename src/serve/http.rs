//! `tracer serve`'s HTTP/1.1 connections, with everything a client can hold bounded.
//!
//! `httparse` reads the request head; this module owns the sockets around it, because
//! the bounds are about the sockets: how many are open, how long a client may take, how
//! much of a request is read. Each request has a connection of its own (every answer
//! says `Connection: close`), so no idle connection is kept between requests.
//!
//! | what | bound | past it |
//! |---|---|---|
//! | connections open at once | [`MAX_CONNECTIONS`] | 503 at once, closed |
//! | requests being answered at once | [`MAX_ANSWERING`] | waits its turn |
//! | answers over [`LARGE_ANSWER`] bytes held in memory | one being sent | 503 |
//! | the request head (request line and header lines) | [`MAX_HEAD`] bytes, [`MAX_HEADERS`] lines | 431 |
//! | the time to send the head | [`HEAD_TIMEOUT`] from the connection | 408 |
//! | the time to send a first byte, while over half the connections are taken | [`SILENT`] | closed, unanswered |
//! | the body | the caller's cap, by its `Content-Length`, before it is read | 413 |
//! | bodies over [`SMALL`] bytes, from being read to being answered | one | 503 |
//! | the time to send the body | [`HEAD_TIMEOUT`] plus [`PER_MIB`] per MiB claimed | 408 |
//! | the time to take the answer | [`WRITE_TIMEOUT`] plus [`PER_MIB`] per MiB | closed |
//! | a refused body still arriving | [`LINGER_BYTES`] read and dropped, for [`LINGER`] | closed |
//!
//! A failed `accept` (out of file descriptors, say) waits [`ACCEPT_RETRY`] and accepts
//! again: the server never stops answering while it runs.
//!
//! **Other sites.** Binding 127.0.0.1 keeps other machines out, not other web pages: a
//! page from anywhere, open in the student's browser, may send requests to
//! `http://127.0.0.1:PORT/` (a form's POST needs no permission), or reach it under a
//! name of its own that resolves to 127.0.0.1 (DNS rebinding) and read the answers. So a
//! request must name this server in its `Host` (`127.0.0.1` or `localhost`, with this
//! port or none), and, if it has an `Origin`, come from this server's page, and, if the
//! browser says where it comes from (`Sec-Fetch-Site`), come from the same origin or
//! from the user (a typed address, a bookmark): otherwise 403.

use std::io::{Read, Write};
use std::net::{Shutdown, TcpListener, TcpStream};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, PoisonError};
use std::time::{Duration, Instant};

/// The longest request head read, in bytes: the page's requests are a few hundred, a
/// browser's rarely over 2 KiB; 16 KiB is what many servers allow.
pub const MAX_HEAD: usize = 16 << 10;

/// The most header lines a request head may have.
pub const MAX_HEADERS: usize = 64;

/// Connections open at once. One more is answered 503 and closed on the spot, without a
/// thread of its own. A browser opens six per host.
pub const MAX_CONNECTIONS: usize = 64;

/// Requests answered at once (a trace, a file, a render): the rest wait for a turn, so
/// that at most this many scenes are in memory for traces.
pub const MAX_ANSWERING: usize = 8;

/// How long a client has to send its request head, from the moment it connected. A
/// page's head arrives in one packet on loopback.
pub const HEAD_TIMEOUT: Duration = Duration::from_secs(10);

/// How long a client has to take an answer of up to 1 MiB ([`PER_MIB`] more per
/// further MiB). A browser takes the page's answers as they come.
pub const WRITE_TIMEOUT: Duration = Duration::from_secs(10);

/// After a refusal (413, 431, …) the rest of what the client sends is read and dropped,
/// up to this many bytes, so that closing the socket does not reset the connection
/// before the client reads the answer.
pub const LINGER_BYTES: u64 = 1 << 20;

/// …and for at most this long.
pub const LINGER: Duration = Duration::from_secs(1);

/// The largest body read while another is: a trace's or a file's request has none, and
/// a small scene's is read beside others. A larger one (a scene up to the cap) is read,
/// and answered, one at a time (one sent meanwhile gets 503), so the bodies in memory
/// at once are at most one cap and [`MAX_CONNECTIONS`] − 1 of these.
pub const SMALL: u64 = 64 << 10;

/// The largest answer held in memory that is sent while another is: a trace is about
/// 350 bytes an object, so this is a scene of some 3000 objects. A larger one made while
/// another is being sent gets 503 instead (the page asks again), so the answers in
/// memory at once are at most [`MAX_ANSWERING`] being made, one larger being sent, and
/// [`MAX_CONNECTIONS`] of these; no request waits for another's client to read.
pub const LARGE_ANSWER: u64 = 1 << 20;

/// The time a client has per MiB of a body, on top of [`HEAD_TIMEOUT`], or of an
/// answer, on top of [`WRITE_TIMEOUT`]: a floor of 1 MiB/s on the rate it keeps up (on
/// loopback a scene at the cap arrives in well under a second).
pub const PER_MIB: Duration = Duration::from_secs(1);

/// How long a connection may stay silent, sending not a byte, while more than half the
/// connections are taken. A browser opens connections ahead of its requests
/// (preconnect), and a page on another site can have it open many under names of their
/// own for 127.0.0.1 (`a1.localhost`, …) and send nothing: those go after this long,
/// not after [`HEAD_TIMEOUT`]. A browser whose unused connection is closed opens
/// another.
pub const SILENT: Duration = Duration::from_secs(1);

/// How long a failed `accept` waits before the next: long enough not to spin while
/// descriptors are out, short enough not to be noticed.
pub const ACCEPT_RETRY: Duration = Duration::from_millis(20);

/// The stack of a connection's thread: the main thread's 8 MiB, since a scene is parsed
/// there as on the command line (the parsers bound their nesting; this keeps the same
/// room). Only the pages used are memory.
const STACK: usize = 8 << 20;

/// A request's method: the page uses two.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// `GET`.
    Get,
    /// `POST`.
    Post,
    /// Any other (answered 405 by the page).
    Other,
}

/// A whole request, its body read.
#[derive(Debug)]
pub struct Request {
    /// Its method.
    pub method: Method,
    /// Its target as sent (`/api/trace?i=1&j=2`), not percent-decoded.
    pub target: String,
    /// Its body (empty without one).
    pub body: Vec<u8>,
}

/// What an answer carries.
pub enum Body {
    /// Bytes in memory.
    Bytes(Vec<u8>),
    /// Bytes shared with the server's state (the scene's text), not copied per answer.
    Shared(Arc<[u8]>),
    /// A file, sent from disk a piece at a time (a render's EXR can be hundreds of MB).
    File(std::fs::File, u64),
}

/// An answer.
pub struct Response {
    /// The status code.
    pub status: u16,
    /// Its `Content-Type`.
    pub content_type: &'static str,
    /// With `Content-Disposition: attachment` (the browser saves it).
    pub attachment: bool,
    /// Its body.
    pub body: Body,
}

impl Response {
    /// A JSON answer `{"error": message}`.
    pub fn error(status: u16, message: &str) -> Response {
        Response {
            status,
            content_type: "application/json",
            attachment: false,
            body: Body::Bytes(
                serde_json::json!({ "error": message })
                    .to_string()
                    .into_bytes(),
            ),
        }
    }
}

/// Accept connections on `listener` for as long as the process runs, each on a thread of
/// its own, and answer each one's request with `answer` (at most [`MAX_ANSWERING`] at
/// once). A request whose `Content-Length` passes `max_body` is refused with 413 before
/// its body is read.
pub fn serve<F>(listener: &TcpListener, max_body: usize, answer: F) -> !
where
    F: Fn(Request) -> Response + Send + Sync + 'static,
{
    let answer = Arc::new(answer);
    let port = listener.local_addr().map_or(0, |a| a.port());
    let limits = Arc::new(Limits::new(max_body, port));
    loop {
        let stream = match listener.accept() {
            Ok((stream, _)) => stream,
            // Out of descriptors or memory, or a connection gone before it was
            // accepted: wait for some to close, and accept again.
            Err(_) => {
                std::thread::sleep(ACCEPT_RETRY);
                continue;
            }
        };
        if limits.open.fetch_add(1, Ordering::AcqRel) >= MAX_CONNECTIONS {
            limits.open.fetch_sub(1, Ordering::AcqRel);
            busy(stream);
            continue;
        }
        let slot = Slot(Arc::clone(&limits));
        let (answer, limits) = (Arc::clone(&answer), Arc::clone(&limits));
        // Without a thread to be had, the closure is dropped with the stream and its
        // slot: the connection closes.
        let _ = std::thread::Builder::new()
            .name("tracer-serve".into())
            .stack_size(STACK)
            .spawn(move || {
                let _slot = slot;
                connection(stream, &limits, &*answer);
            });
    }
}

/// What the connections share.
struct Limits {
    /// The turns to be answered.
    turns: Turns,
    /// Held while a body over [`SMALL`] is read and answered.
    large_body: Mutex<()>,
    /// Held while an answer in memory over [`LARGE_ANSWER`] is sent.
    large_answer: Mutex<()>,
    /// The longest body read.
    max_body: usize,
    /// The port listened on (a `Host` may name it).
    port: u16,
    /// The connections open.
    open: AtomicUsize,
}

impl Limits {
    fn new(max_body: usize, port: u16) -> Limits {
        Limits {
            turns: Turns::new(MAX_ANSWERING),
            large_body: Mutex::new(()),
            large_answer: Mutex::new(()),
            max_body,
            port,
            open: AtomicUsize::new(0),
        }
    }

    /// Whether more than half the connections are taken: then one that has sent nothing
    /// for [`SILENT`] is closed to make room.
    fn crowded(&self) -> bool {
        self.open.load(Ordering::Acquire) > MAX_CONNECTIONS / 2
    }

    /// Whether `host` (a `Host` header's value, or an absolute target's authority)
    /// names this server: `127.0.0.1` or `localhost`, with its port or none.
    fn is_ours(&self, host: &str) -> bool {
        let (name, port) = match host.rsplit_once(':') {
            Some((name, port)) => (name, Some(port)),
            None => (host, None),
        };
        is_our_name(name) && port.is_none_or(|p| self.is_our_port(p))
    }

    /// Whether `port` is this server's, in plain digits.
    fn is_our_port(&self, port: &str) -> bool {
        !port.is_empty()
            && port.bytes().all(|b| b.is_ascii_digit())
            && port.parse::<u16>() == Ok(self.port)
    }

    /// Whether `origin` (an `Origin` header's value) is this server's page: an origin
    /// names its port unless it is HTTP's 80, so one without names another server.
    fn is_our_page(&self, origin: &str) -> bool {
        let Some(host) = origin.strip_prefix("http://") else {
            return false;
        };
        match host.rsplit_once(':') {
            Some((name, port)) => is_our_name(name) && self.is_our_port(port),
            None => self.port == 80 && self.is_ours(host),
        }
    }
}

/// Whether `name` (a host without its port) is 127.0.0.1's: the address itself or
/// `localhost`.
fn is_our_name(name: &str) -> bool {
    name == "127.0.0.1" || name.eq_ignore_ascii_case("localhost")
}

/// `m`'s lock if no one holds it, without waiting. A holder that panicked left nothing
/// half-done (each of the server's locks guards only who goes next: the session changes
/// only after a run succeeds), so its lock is taken.
pub(super) fn lock_if_free(m: &Mutex<()>) -> Option<std::sync::MutexGuard<'_, ()>> {
    match m.try_lock() {
        Ok(guard) => Some(guard),
        Err(std::sync::TryLockError::Poisoned(p)) => Some(p.into_inner()),
        Err(std::sync::TryLockError::WouldBlock) => None,
    }
}

/// One of the [`MAX_CONNECTIONS`], given back when dropped.
struct Slot(Arc<Limits>);

impl Drop for Slot {
    fn drop(&mut self) {
        self.0.open.fetch_sub(1, Ordering::AcqRel);
    }
}

/// A counting semaphore: [`MAX_ANSWERING`] turns.
struct Turns {
    free: Mutex<usize>,
    freed: Condvar,
}

impl Turns {
    fn new(n: usize) -> Turns {
        Turns {
            free: Mutex::new(n),
            freed: Condvar::new(),
        }
    }

    /// Wait for a turn, and hold it until the guard drops.
    fn take(&self) -> Turn<'_> {
        let mut free = self.free.lock().unwrap_or_else(PoisonError::into_inner);
        while *free == 0 {
            free = self
                .freed
                .wait(free)
                .unwrap_or_else(PoisonError::into_inner);
        }
        *free -= 1;
        Turn(self)
    }
}

/// A turn of [`Turns`].
struct Turn<'a>(&'a Turns);

impl Drop for Turn<'_> {
    fn drop(&mut self) {
        *self.0.free.lock().unwrap_or_else(PoisonError::into_inner) += 1;
        self.0.freed.notify_one();
    }
}

/// A connection past [`MAX_CONNECTIONS`]: 503, written without waiting (a fresh socket's
/// buffer holds it), and closed.
fn busy(stream: TcpStream) {
    let _ = stream.set_nonblocking(true);
    let _ = write_error(&stream, 503, "too many connections at once: try again");
    let _ = stream.shutdown(Shutdown::Write);
}

/// What a request head says that the server needs.
struct Head {
    method: Method,
    target: String,
    /// `Content-Length`, `u64::MAX` for one too long to read as a number.
    length: u64,
    /// `Expect: 100-continue` in an HTTP/1.1 request (HTTP/1.0 has no 100).
    expect_continue: bool,
    /// An HTTP/1.0 request (which may have no `Host`).
    http_1_0: bool,
    /// `Sec-Fetch-Mode: navigate` with `Sec-Fetch-Dest: document`: the browser is
    /// opening a page (a link followed, an address typed), not a page asking.
    navigates: bool,
    /// `Host`, if given.
    host: Option<String>,
    /// `Origin`, if given.
    origin: Option<String>,
    /// `Sec-Fetch-Site`, if given: where the browser says the request comes from.
    fetch_site: Option<String>,
}

/// Parse the head at the start of `buf`: its length and what it says once complete,
/// `None` while it is not, or the status refusing it (400, 411, 431).
fn parse_head(buf: &[u8]) -> Result<Option<(usize, Head)>, (u16, &'static str)> {
    let mut headers = [httparse::EMPTY_HEADER; MAX_HEADERS];
    let mut request = httparse::Request::new(&mut headers);
    let end = match request.parse(buf) {
        Ok(httparse::Status::Complete(end)) => end,
        Ok(httparse::Status::Partial) => return Ok(None),
        Err(httparse::Error::TooManyHeaders) => {
            return Err((431, "too many header lines"));
        }
        Err(_) => return Err((400, "malformed HTTP request")),
    };
    let method = match request.method {
        Some("GET") => Method::Get,
        Some("POST") => Method::Post,
        _ => Method::Other,
    };
    let mut length = None;
    let mut expect_continue = false;
    let (mut host, mut origin, mut fetch_site) = (None, None, None);
    let (mut mode, mut dest) = (None, None);
    let text = |v: &[u8]| String::from_utf8_lossy(v).trim().to_string();
    for h in request.headers.iter() {
        if h.name.eq_ignore_ascii_case("content-length") {
            let v = std::str::from_utf8(h.value).unwrap_or("").trim();
            if v.is_empty() || !v.bytes().all(|b| b.is_ascii_digit()) {
                return Err((400, "Content-Length is not a number"));
            }
            // All digits: a number too long for u64 is simply too long.
            let n = v.parse::<u64>().unwrap_or(u64::MAX);
            if length.is_some_and(|m| m != n) {
                return Err((400, "two different Content-Lengths"));
            }
            length = Some(n);
        } else if h.name.eq_ignore_ascii_case("transfer-encoding") {
            return Err((411, "send the body with a Content-Length, not chunked"));
        } else if h.name.eq_ignore_ascii_case("expect") {
            expect_continue = h.value.eq_ignore_ascii_case(b"100-continue");
        } else if h.name.eq_ignore_ascii_case("host") {
            if host.is_some() {
                return Err((400, "two Host headers"));
            }
            host = Some(text(h.value));
        } else if h.name.eq_ignore_ascii_case("origin") {
            if origin.is_some() {
                return Err((400, "two Origin headers"));
            }
            origin = Some(text(h.value));
        } else if h.name.eq_ignore_ascii_case("sec-fetch-mode") {
            mode = Some(text(h.value));
        } else if h.name.eq_ignore_ascii_case("sec-fetch-dest") {
            dest = Some(text(h.value));
        } else if h.name.eq_ignore_ascii_case("sec-fetch-site") {
            if fetch_site.is_some() {
                return Err((400, "two Sec-Fetch-Site headers"));
            }
            fetch_site = Some(text(h.value));
        }
    }
    // An absolute target (`GET http://127.0.0.1:8681/ HTTP/1.1`) names the host itself
    // and stands for its path.
    let mut target = request.path.unwrap_or("").to_string();
    if target
        .get(..7)
        .is_some_and(|p| p.eq_ignore_ascii_case("http://"))
    {
        let rest = &target[7..];
        let (authority, path) = rest.split_at(rest.find(['/', '?']).unwrap_or(rest.len()));
        host = Some(authority.to_string());
        target = match path.strip_prefix('?') {
            Some(query) => format!("/?{query}"),
            None if path.is_empty() => "/".into(),
            None => path.into(),
        };
    }
    Ok(Some((
        end,
        Head {
            method,
            target,
            length: length.unwrap_or(0),
            expect_continue: expect_continue && request.version == Some(1),
            http_1_0: request.version == Some(0),
            navigates: mode.as_deref() == Some("navigate") && dest.as_deref() == Some("document"),
            host,
            origin,
            fetch_site,
        },
    )))
}

/// How a read of the request ended short of it.
enum Short {
    /// The client closed the connection: nothing to answer.
    Closed,
    /// The deadline passed: 408.
    Late,
}

/// Read more of the request into `buf`, up to `limit` bytes in all, by `deadline`.
fn read_more(
    mut stream: &TcpStream,
    buf: &mut Vec<u8>,
    limit: usize,
    deadline: Instant,
) -> Result<(), Short> {
    let left = deadline.saturating_duration_since(Instant::now());
    if left.is_zero() {
        return Err(Short::Late);
    }
    stream
        .set_read_timeout(Some(left))
        .map_err(|_| Short::Closed)?;
    let old = buf.len();
    let want = (limit - old).min(64 << 10);
    buf.resize(old + want, 0);
    let got = stream.read(&mut buf[old..]);
    match got {
        Ok(0) => {
            buf.truncate(old);
            Err(Short::Closed)
        }
        Ok(n) => {
            buf.truncate(old + n);
            Ok(())
        }
        Err(e) => {
            buf.truncate(old);
            match e.kind() {
                std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut => Err(Short::Late),
                std::io::ErrorKind::Interrupted => Ok(()),
                _ => Err(Short::Closed),
            }
        }
    }
}

/// [`PER_MIB`] for each whole MiB of `bytes`.
fn per_mib(bytes: u64) -> Duration {
    PER_MIB.saturating_mul(u32::try_from(bytes >> 20).unwrap_or(u32::MAX))
}

/// Read one request from `stream` and answer it (the body of a connection's thread).
fn connection<F>(stream: TcpStream, limits: &Limits, answer: &F)
where
    F: Fn(Request) -> Response,
{
    let start = Instant::now();
    let _ = stream.set_nodelay(true);
    let mut buf = Vec::with_capacity(4096);
    let deadline = start + HEAD_TIMEOUT;
    // The head is parsed once it can be whole (a blank line has come), and when a line
    // ends (a malformed line is refused at once) if the head has doubled since the last
    // parse: not after every read, which a client sending a byte at a time would make
    // quadratic; doubling keeps the parses' work within twice the head's length.
    // Silent while crowded, for SILENT: closed, unanswered (a preconnect, say).
    while buf.is_empty() {
        let wait = (Instant::now() + SILENT).min(deadline);
        match read_more(&stream, &mut buf, MAX_HEAD, wait) {
            Ok(()) => {}
            Err(Short::Closed) => return,
            Err(Short::Late) if Instant::now() >= deadline => {
                return refuse(stream, 408, "the request head took too long");
            }
            Err(Short::Late) if limits.crowded() => return,
            Err(Short::Late) => {}
        }
    }
    let (mut scanned, mut parsed) = (0usize, 0usize);
    let (end, head) = loop {
        let from = scanned.saturating_sub(3);
        let whole = buf[from..].windows(2).any(|w| w == b"\n\n")
            || buf[from..].windows(3).any(|w| w == b"\n\r\n");
        let line_ended = buf[scanned..].iter().any(|&b| b == b'\n' || b == b'\r');
        scanned = buf.len();
        if whole || (line_ended && buf.len() >= 2 * parsed) {
            parsed = buf.len();
            match parse_head(&buf) {
                Ok(Some(done)) => break done,
                Ok(None) => {}
                Err((status, message)) => return refuse(stream, status, message),
            }
        }
        if buf.len() >= MAX_HEAD {
            return refuse(stream, 431, "the request head is too long");
        }
        match read_more(&stream, &mut buf, MAX_HEAD, deadline) {
            Ok(()) => {}
            Err(Short::Closed) => return,
            Err(Short::Late) => return refuse(stream, 408, "the request head took too long"),
        }
    };
    // Another site's page, or a name of its own for 127.0.0.1 (module docs).
    match &head.host {
        None if head.http_1_0 => {}
        None => return refuse(stream, 400, "a request names its Host"),
        Some(h) if !limits.is_ours(h) => {
            let message = format!("this server answers http://127.0.0.1:{}/ only", limits.port);
            return refuse(stream, 403, &message);
        }
        _ => {}
    }
    if head
        .origin
        .as_deref()
        .is_some_and(|o| !limits.is_our_page(o))
    {
        return refuse(stream, 403, "only the server's own page may ask it");
    }
    // `none` is the user's own (a typed address, a bookmark); a browser that sends no
    // `Sec-Fetch-Site` is judged by its `Origin` alone. A link elsewhere may open the
    // page itself (`/`, which changes nothing and which another site cannot read).
    let opens_the_page =
        head.navigates && head.method == Method::Get && head.target.split('?').next() == Some("/");
    if head
        .fetch_site
        .as_deref()
        .is_some_and(|site| !matches!(site, "same-origin" | "none") && !opens_the_page)
    {
        return refuse(stream, 403, "only the server's own page may ask it");
    }
    if head.length > limits.max_body as u64 {
        let message = format!("a scene is at most {} bytes", crate::scene::MAX_SCENE_BYTES);
        return refuse(stream, 413, &message);
    }
    // One large body at a time, from being read to being answered.
    let large_body = if head.length > SMALL {
        let Some(guard) = lock_if_free(&limits.large_body) else {
            return refuse(stream, 503, "another scene is being sent: try again");
        };
        Some(guard)
    } else {
        None
    };
    let length = head.length as usize;
    if head.expect_continue && length > buf.len() - end {
        let _ = (&stream).write_all(b"HTTP/1.1 100 Continue\r\n\r\n");
    }
    let mut body = buf.split_off(end);
    body.truncate(length);
    body.reserve_exact(length - body.len());
    let deadline = Instant::now() + HEAD_TIMEOUT + per_mib(head.length);
    while body.len() < length {
        match read_more(&stream, &mut body, length, deadline) {
            Ok(()) => {}
            Err(Short::Closed) => return,
            Err(Short::Late) => return refuse(stream, 408, "the request body took too long"),
        }
    }
    let request = Request {
        method: head.method,
        target: head.target,
        body,
    };
    let response = {
        let _turn = limits.turns.take();
        answer(request)
    };
    drop(large_body);
    // A large answer in memory while another is being sent: 503, not a wait (module
    // docs).
    let large = matches!(&response.body, Body::Bytes(b) if b.len() as u64 > LARGE_ANSWER);
    let sending = if large {
        let Some(guard) = lock_if_free(&limits.large_answer) else {
            drop(response);
            return refuse(stream, 503, "another large answer is being sent: try again");
        };
        Some(guard)
    } else {
        None
    };
    let _ = send(&stream, response);
    drop(sending);
    linger(stream);
}

/// Answer `status` with `message` and close.
fn refuse(stream: TcpStream, status: u16, message: &str) {
    let _ = stream.set_write_timeout(Some(WRITE_TIMEOUT));
    let _ = write_error(&stream, status, message);
    linger(stream);
}

/// End the connection without resetting it: close the sending side, then read and drop
/// what the client still sends (at most [`LINGER_BYTES`], for at most [`LINGER`]), so
/// that it reads the answer before it sees the connection close.
fn linger(stream: TcpStream) {
    let _ = stream.shutdown(Shutdown::Write);
    let until = Instant::now() + LINGER;
    let mut left = LINGER_BYTES;
    let mut sink = [0u8; 8192];
    while left > 0 {
        let wait = until.saturating_duration_since(Instant::now());
        if wait.is_zero() || stream.set_read_timeout(Some(wait)).is_err() {
            return;
        }
        match (&stream).read(&mut sink) {
            Ok(0) | Err(_) => return,
            Ok(n) => left = left.saturating_sub(n as u64),
        }
    }
}

/// A status's reason phrase.
fn reason(status: u16) -> &'static str {
    match status {
        200 => "OK",
        400 => "Bad Request",
        403 => "Forbidden",
        404 => "Not Found",
        405 => "Method Not Allowed",
        408 => "Request Timeout",
        411 => "Length Required",
        413 => "Content Too Large",
        431 => "Request Header Fields Too Large",
        503 => "Service Unavailable",
        _ => "Error",
    }
}

/// The head of `response`, for a body of `length` bytes.
fn head_of(response: &Response, length: u64) -> String {
    let disposition = if response.attachment {
        "Content-Disposition: attachment\r\n"
    } else {
        ""
    };
    let allow = if response.status == 405 {
        "Allow: GET, POST\r\n"
    } else {
        ""
    };
    format!(
        "HTTP/1.1 {} {}\r\nContent-Type: {}\r\nContent-Length: {length}\r\n{disposition}{allow}Connection: close\r\n\r\n",
        response.status,
        reason(response.status),
        response.content_type,
    )
}

/// Write the answer `{"error": message}` with `status`, head and body together.
fn write_error(mut stream: &TcpStream, status: u16, message: &str) -> std::io::Result<()> {
    let response = Response::error(status, message);
    let Body::Bytes(bytes) = &response.body else {
        return Ok(());
    };
    let mut all = head_of(&response, bytes.len() as u64).into_bytes();
    all.extend_from_slice(bytes);
    stream.write_all(&all)
}

/// Write `response`, by a deadline of [`WRITE_TIMEOUT`] plus [`PER_MIB`] per MiB.
fn send(mut stream: &TcpStream, response: Response) -> std::io::Result<()> {
    let length = match &response.body {
        Body::Bytes(b) => b.len() as u64,
        Body::Shared(b) => b.len() as u64,
        Body::File(_, n) => *n,
    };
    let deadline = Instant::now() + WRITE_TIMEOUT + per_mib(length);
    let mut write_all = |bytes: &[u8]| -> std::io::Result<()> {
        let mut at = 0;
        while at < bytes.len() {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err(std::io::ErrorKind::TimedOut.into());
            }
            stream.set_write_timeout(Some(left))?;
            match stream.write(&bytes[at..]) {
                Ok(0) => return Err(std::io::ErrorKind::WriteZero.into()),
                Ok(n) => at += n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
        Ok(())
    };
    write_all(head_of(&response, length).as_bytes())?;
    match response.body {
        Body::Bytes(bytes) => write_all(&bytes),
        Body::Shared(bytes) => write_all(&bytes),
        Body::File(file, n) => {
            let (mut file, mut chunk) = (file.take(n), vec![0u8; 64 << 10]);
            loop {
                match file.read(&mut chunk)? {
                    0 => return Ok(()),
                    k => write_all(&chunk[..k])?,
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_turns_let_so_many_at_once_and_no_more() {
        let limits = Limits::new(1, 8681);
        assert_eq!(*limits.turns.free.lock().unwrap(), MAX_ANSWERING);
        let (now, most) = (AtomicUsize::new(0), AtomicUsize::new(0));
        std::thread::scope(|s| {
            for _ in 0..4 * MAX_ANSWERING {
                s.spawn(|| {
                    let _turn = limits.turns.take();
                    let n = now.fetch_add(1, Ordering::SeqCst) + 1;
                    most.fetch_max(n, Ordering::SeqCst);
                    std::thread::sleep(Duration::from_millis(20));
                    now.fetch_sub(1, Ordering::SeqCst);
                });
            }
        });
        assert_eq!(most.load(Ordering::SeqCst), MAX_ANSWERING);
        assert_eq!(*limits.turns.free.lock().unwrap(), MAX_ANSWERING);
    }

    #[test]
    fn a_host_is_this_server_by_its_address_or_localhost() {
        let limits = Limits::new(1, 8681);
        for ours in ["127.0.0.1", "127.0.0.1:8681", "localhost", "LOCALHOST:8681"] {
            assert!(limits.is_ours(ours), "{ours}");
        }
        for other in [
            "",
            "127.0.0.1:8682",
            "127.0.0.1:",
            "example.com",
            "localhost.example.com:8681",
            "127.0.0.1.nip.io",
            "[::1]:8681",
            "127.0.0.1:8681:8681",
            "127.0.0.1:+8681",
            "127.0.0.1: 8681",
        ] {
            assert!(!limits.is_ours(other), "{other}");
        }
        assert!(limits.is_our_page("http://127.0.0.1:8681"));
        assert!(limits.is_our_page("http://localhost:8681"));
        assert!(!limits.is_our_page("http://127.0.0.1"));
        assert!(Limits::new(1, 80).is_our_page("http://127.0.0.1"));
        assert!(!limits.is_our_page("https://127.0.0.1:8681"));
        assert!(!limits.is_our_page("null"));
    }

    #[test]
    fn a_head_is_read_once_whole_and_refused_by_what_it_says() {
        let whole = b"POST /api/render HTTP/1.1\r\nHost: x\r\nContent-Length: 12\r\n\r\nbody";
        for cut in 0..whole.len() - 4 {
            assert!(matches!(parse_head(&whole[..cut]), Ok(None)), "{cut}");
        }
        let Ok(Some((end, head))) = parse_head(whole) else {
            panic!("a whole head")
        };
        assert_eq!(&whole[end..], b"body");
        assert_eq!(
            (head.method, head.target.as_str()),
            (Method::Post, "/api/render")
        );
        assert_eq!(head.length, 12);
        let status = |raw: &[u8]| parse_head(raw).err().map(|(s, _)| s);
        assert_eq!(status(b"GARBAGE\r\n\r\n"), Some(400));
        assert_eq!(
            status(b"GET / HTTP/1.1\r\nBad header line\r\n\r\n"),
            Some(400)
        );
        assert_eq!(
            status(b"GET / HTTP/1.1\r\nContent-Length: 1x\r\n\r\n"),
            Some(400)
        );
        assert_eq!(
            status(b"GET / HTTP/1.1\r\nContent-Length: -1\r\n\r\n"),
            Some(400)
        );
        assert_eq!(
            status(b"GET / HTTP/1.1\r\nContent-Length: 1\r\nContent-Length: 2\r\n\r\n"),
            Some(400)
        );
        assert_eq!(
            status(b"POST / HTTP/1.1\r\nTransfer-Encoding: chunked\r\n\r\n"),
            Some(411)
        );
        let many = format!(
            "GET / HTTP/1.1\r\n{}\r\n",
            "A: b\r\n".repeat(MAX_HEADERS + 1)
        );
        assert_eq!(status(many.as_bytes()), Some(431));
        let huge = b"GET / HTTP/1.1\r\nContent-Length: 99999999999999999999999\r\n\r\n";
        assert!(matches!(parse_head(huge), Ok(Some((_, h))) if h.length == u64::MAX));
    }
}
