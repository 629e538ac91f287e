//! `tracer serve`: the lecture as an interactive page on `127.0.0.1`.
//!
//! The server renders the scene once (every stage, as `tracer --stage all` does, its
//! diagrams as PNG and SVG) into a private scratch directory, and serves one page: the
//! render, zoomable to single pixels, and beside it the trace of the pixel under the
//! pointer, which the server computes with the same code as `tracer --pixel I,J --json`
//! ([`crate::run::pixel_trace_json`]). The page computes nothing of the lecture itself; it
//! shows the trace's numbers in the trace's own order, and the stage figures the server
//! draws for the pixel. Its editor sends the scene's text back: the server checks and
//! renders it as the command line would, and answers a bad scene with the command line's
//! own message.
//!
//! **Safety.** It binds `127.0.0.1` only. A request body is read up to [`MAX_BODY`]
//! bytes (a scene's cap, [`crate::scene::MAX_SCENE_BYTES`], plus room for the form),
//! and a larger one is refused with 413 before it is read; the scene caps are the
//! command line's. One render runs at a time: a second request to render while one runs
//! gets 503. Only the files the last render wrote are served, by name from a list, so no
//! path reaches outside the run's directory. Malformed HTTP gets 400 and the server goes
//! on; the connections, their requests' heads and bodies, and the time a client may take
//! are bounded ([`http`]). Ctrl-C (SIGINT) removes the scratch directory with every file
//! in it and ends with exit 130, as any run does ([`crate::output::temporaries`]).

pub mod http;

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, PoisonError};

use crate::error::{Error, Result};
use crate::output::temporaries;
use crate::precision::PrecisionChoice;
use crate::run::Config;
use crate::scene::PixelAt;
use crate::stages::Stage;
use http::{Body, Method, Request, Response};

/// The page, its script and its style, served as they are (no build step, nothing
/// fetched from elsewhere).
const PAGE: &str = include_str!("page.html");
const SCRIPT: &str = include_str!("page.js");
const STYLE: &str = include_str!("page.css");

/// The largest request body read: a scene at its cap, plus 64 KiB.
pub const MAX_BODY: usize = crate::scene::MAX_SCENE_BYTES + (64 << 10);

/// `tracer serve`'s settings.
#[derive(Clone, Debug)]
pub struct ServeConfig {
    /// The scene file (`.toml` or `.iv`); `None` for the embedded default.
    pub scene: Option<PathBuf>,
    /// The port on 127.0.0.1; 0 lets the system choose one (the URL printed says which).
    pub port: u16,
}

/// What the server holds: the scene's text and name, and the last good render.
struct Session {
    /// How the scene's messages name it: its path, as on the command line.
    name: String,
    /// The scene's text as the last good render read it (shared with the answers that
    /// send it, not copied for each).
    text: Arc<[u8]>,
    /// The files that render wrote, by name relative to [`Shared::out`].
    files: Vec<String>,
    /// The image size of that render.
    resolution: [u32; 2],
    /// Renders so far (the page reloads its image when it changes).
    version: u64,
    /// The last good render's directory, `render-<version>` in the scratch directory: a
    /// render writes into a new one, and the session moves to it only when it succeeds.
    dir: PathBuf,
    /// That render's one-line summary.
    summary: String,
    /// The scene's warnings (a colour above 1, skipped `.iv` nodes), each at its file,
    /// line and column, as the command line prints them on stderr.
    warnings: Vec<String>,
}

/// The state the workers share.
struct Shared {
    session: Mutex<Session>,
    /// Held while a render runs; a second render asks `try_lock` and gets 503.
    rendering: Mutex<()>,
    /// Held while a pixel's figures are drawn; a second asks `try_lock` and gets 503.
    drawing: Mutex<()>,
    /// The scratch directory: each render in a directory of its own
    /// ([`Session::dir`]), a pixel's figures in `pixel/`.
    root: PathBuf,
}

/// Run `tracer serve` until Ctrl-C: print the URL on stdout, then answer requests.
pub fn run(config: &ServeConfig) -> Result<()> {
    let (name, text) = match &config.scene {
        None => (
            crate::scene::DEFAULT_SCENE_NAME.to_string(),
            crate::scene::DEFAULT_SCENE.as_bytes().to_vec(),
        ),
        Some(path) => (
            path.display().to_string(),
            crate::scene::read_capped(path, crate::scene::MAX_SCENE_BYTES)?,
        ),
    };
    // What a killed server (SIGKILL: no cleanup) left, as `tracer figures` clears it.
    temporaries::remove_stale_scratch(&std::env::temp_dir());
    let scratch = temporaries::scratch_dir().map_err(|e| {
        Error::Input(format!(
            "error: tracer serve: cannot make its scratch directory: {e}"
        ))
    })?;
    let root = scratch.path().to_path_buf();
    let dir = root.join("render-1");
    let first = render(&name, &text, &dir)?;
    let shared = Arc::new(Shared {
        session: Mutex::new(Session {
            name,
            text: text.into(),
            files: first.files,
            resolution: first.resolution,
            version: 1,
            dir,
            summary: first.summary,
            warnings: first.warnings,
        }),
        rendering: Mutex::new(()),
        drawing: Mutex::new(()),
        root,
    });
    let listener = std::net::TcpListener::bind(("127.0.0.1", config.port)).map_err(|e| {
        Error::Input(format!(
            "error: tracer serve: cannot listen on 127.0.0.1:{}: {e}",
            config.port
        ))
    })?;
    let port = listener.local_addr().map_or(config.port, |a| a.port());
    println!("tracer serve: http://127.0.0.1:{port}/ (Ctrl-C stops it)");
    // The scratch directory goes with the process: Ctrl-C's handler removes it
    // ([`crate::output::temporaries`]), and `serve` answers until then.
    let _scratch = scratch;
    http::serve(&listener, MAX_BODY, move |request| {
        reply_to(&shared, request)
    })
}

/// A finished render: its files, size, summary line and warnings.
struct Rendered {
    files: Vec<String>,
    resolution: [u32; 2],
    summary: String,
    warnings: Vec<String>,
}

/// The settings of the server's runs: every stage, diagrams as PNG and SVG.
fn run_config(name: &str, text: &[u8], out: &Path) -> Config {
    Config {
        stage: Stage::All,
        stage_given: true,
        scene_text: Some((name.to_string(), text.to_vec())),
        out: out.to_path_buf(),
        out_given: true,
        figures: (true, true),
        ..Config::default()
    }
}

/// Check and render the scene `text` into `out`, as `tracer --scene NAME --stage all
/// --figures png,svg --out OUT` would; a bad scene is the command line's error.
fn render(name: &str, text: &[u8], out: &Path) -> Result<Rendered> {
    let config = run_config(name, text, out);
    let prepared = crate::run::prepare(&config)?;
    let summary = crate::run::run(&config)?;
    let files = summary
        .written
        .iter()
        .filter_map(|p| p.strip_prefix(out).ok())
        .map(|p| p.to_string_lossy().into_owned())
        .collect();
    Ok(Rendered {
        files,
        resolution: prepared.scene.camera.resolution,
        summary: summary.line,
        warnings: summary.warnings,
    })
}

/// A JSON answer.
fn json_reply(status: u16, v: &serde_json::Value) -> Response {
    bytes_reply(status, "application/json", v.to_string().into_bytes())
}

/// An answer of `bytes`.
fn bytes_reply(status: u16, content_type: &'static str, bytes: Vec<u8>) -> Response {
    Response {
        status,
        content_type,
        attachment: false,
        body: Body::Bytes(bytes),
    }
}

/// The query's value of `key` in a URL's `?a=1&b=2`.
fn query<'u>(url: &'u str, key: &str) -> Option<&'u str> {
    let (_, q) = url.split_once('?')?;
    q.split('&')
        .filter_map(|kv| kv.split_once('='))
        .find(|(k, _)| *k == key)
        .map(|(_, v)| v)
}

/// The settings of a trace request: `precision` (f32, f64, auto) and `pixel_at`
/// (center, corner).
fn trace_config(session: &Session, out: &Path, url: &str) -> std::result::Result<Config, String> {
    let precision = match query(url, "precision").unwrap_or("auto") {
        "auto" => PrecisionChoice::Auto,
        "f32" => PrecisionChoice::F32,
        "f64" => PrecisionChoice::F64,
        other => return Err(format!("precision must be auto, f32 or f64, not {other:?}")),
    };
    let pixel_at = match query(url, "pixel_at").unwrap_or("center") {
        "center" => PixelAt::Center,
        "corner" => PixelAt::Corner,
        other => return Err(format!("pixel_at must be center or corner, not {other:?}")),
    };
    Ok(Config {
        precision,
        pixel_at,
        stage: Stage::All,
        ..run_config(&session.name, &session.text, out)
    })
}

/// The pixel `(i, j)` of a request's `i` and `j`.
fn pixel_of(url: &str) -> std::result::Result<(u32, u32), String> {
    let get = |k: &str| {
        query(url, k)
            .and_then(|v| v.parse::<u32>().ok())
            .ok_or_else(|| format!("`{k}` must be a pixel index, a whole number ≥ 0"))
    };
    Ok((get("i")?, get("j")?))
}

/// Answer one request (every connection's, [`http::serve`]).
fn reply_to(shared: &Shared, request: Request) -> Response {
    let url = request.target.as_str();
    let path = url.split('?').next().unwrap_or("");
    use Method::{Get, Post};
    match (request.method, path) {
        (Get, "/") => bytes_reply(200, "text/html; charset=utf-8", PAGE.as_bytes().to_vec()),
        (Get, "/page.js") => bytes_reply(
            200,
            "text/javascript; charset=utf-8",
            SCRIPT.as_bytes().to_vec(),
        ),
        (Get, "/page.css") => {
            bytes_reply(200, "text/css; charset=utf-8", STYLE.as_bytes().to_vec())
        }
        (Get, "/api/state") => {
            let s = shared
                .session
                .lock()
                .unwrap_or_else(PoisonError::into_inner);
            json_reply(
                200,
                &serde_json::json!({
                    "scene": crate::scene::printable(&s.name, 200),
                    "resolution": s.resolution,
                    "files": s.files,
                    "version": s.version,
                    "summary": s.summary,
                    "warnings": s.warnings,
                }),
            )
        }
        // The scene's text, as the last good render read it (apart from the state: it
        // can be as long as the scene's cap, and is sent without a copy).
        (Get, "/api/scene") => {
            let s = shared
                .session
                .lock()
                .unwrap_or_else(PoisonError::into_inner);
            Response {
                status: 200,
                content_type: "text/plain; charset=utf-8",
                attachment: false,
                body: Body::Shared(Arc::clone(&s.text)),
            }
        }
        (Get, "/api/trace" | "/api/trace.json") => {
            let (config, (i, j)) = {
                let s = shared
                    .session
                    .lock()
                    .unwrap_or_else(PoisonError::into_inner);
                match (trace_config(&s, &s.dir, url), pixel_of(url)) {
                    (Ok(c), Ok(p)) => (c, p),
                    (Err(m), _) | (_, Err(m)) => return Response::error(400, &m),
                }
            };
            let mut reply = match crate::run::pixel_trace_json(&config, i, j) {
                // With the newline `--pixel I,J --json` ends its line with.
                Ok(json) => bytes_reply(200, "application/json", format!("{json}\n").into_bytes()),
                Err(e) => Response::error(400, &e.to_string()),
            };
            // `/api/trace.json` is the download for a submission.
            reply.attachment = path == "/api/trace.json";
            reply
        }
        (Get, "/api/figures") => figures(shared, url),
        (Post, "/api/render") => {
            let text = request.body;
            let Some(_one) = http::lock_if_free(&shared.rendering) else {
                return Response::error(503, "a render is running: try again when it is done");
            };
            let (name, version) = {
                let s = shared
                    .session
                    .lock()
                    .unwrap_or_else(PoisonError::into_inner);
                (s.name.clone(), s.version)
            };
            let dir = shared.root.join(format!("render-{}", version + 1));
            match render(&name, &text, &dir) {
                Ok(r) => {
                    let mut s = shared
                        .session
                        .lock()
                        .unwrap_or_else(PoisonError::into_inner);
                    (s.text, s.files, s.resolution) = (text.into(), r.files, r.resolution);
                    (s.summary, s.warnings) = (r.summary, r.warnings);
                    s.version += 1;
                    let old = std::mem::replace(&mut s.dir, dir);
                    // A file being sent from the old directory is still read to its end.
                    let _ = std::fs::remove_dir_all(old);
                    json_reply(
                        200,
                        &serde_json::json!({ "ok": true, "version": s.version }),
                    )
                }
                // The scene's error, exactly as the command line prints it; the last good
                // render stays, and whatever the failed one wrote goes.
                Err(e) => {
                    let _ = std::fs::remove_dir_all(&dir);
                    json_reply(
                        200,
                        &serde_json::json!({ "ok": false, "error": e.to_string(), "exit_code": e.exit_code() }),
                    )
                }
            }
        }
        (Get, _) if path.starts_with("/files/") => {
            let name = &path["/files/".len()..];
            let s = shared
                .session
                .lock()
                .unwrap_or_else(PoisonError::into_inner);
            // A render's file, by its list; a pixel's figure, by a plain name in `pixel/`.
            let file = if s.files.iter().any(|f| f == name) {
                s.dir.join(name)
            } else if let Some(f) = name.strip_prefix("pixel/").filter(|f| is_plain_name(f)) {
                shared.root.join("pixel").join(f)
            } else {
                return Response::error(404, "no such file among the run's outputs");
            };
            drop(s);
            // Sent from disk a piece at a time: an open file is read to its end even if
            // the next render removes it meanwhile.
            match std::fs::File::open(file).and_then(|f| Ok((f.metadata()?.len(), f))) {
                Ok((length, f)) => Response {
                    status: 200,
                    content_type: content_type(name),
                    attachment: false,
                    body: Body::File(f, length),
                },
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                    Response::error(404, "no such file among the run's outputs")
                }
                // Out of descriptors, say: the file is there, but cannot be sent now.
                Err(e) => Response::error(503, &format!("cannot open it now ({e}): try again")),
            }
        }
        (Get | Post, _) => Response::error(404, "no such page"),
        _ => Response::error(405, "only GET and POST"),
    }
}

/// A file name with no directory part and nothing but letters, digits, `.`, `_`, `-`,
/// not starting with a dot.
fn is_plain_name(name: &str) -> bool {
    !name.is_empty()
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'))
}

fn content_type(name: &str) -> &'static str {
    match name.rsplit('.').next() {
        Some("png") => "image/png",
        Some("svg") => "image/svg+xml",
        Some("json") => "application/json",
        Some("exr") => "image/x-exr",
        Some("md") | Some("txt") => "text/plain; charset=utf-8",
        _ => "application/octet-stream",
    }
}

/// The stage figures of pixel `(i, j)`: the stages that mark a pixel's ray (camera,
/// rays, slab3d), run with `--pixel I,J` into `pixel/` of the scratch directory, their
/// SVG names returned. One pixel at a time; another asked meanwhile gets 503.
fn figures(shared: &Shared, url: &str) -> Response {
    let (i, j) = match pixel_of(url) {
        Ok(p) => p,
        Err(m) => return Response::error(400, &m),
    };
    // One pixel's figures at a time, and none waiting: a worker waiting here could not
    // answer a trace.
    let Some(_one) = http::lock_if_free(&shared.drawing) else {
        return Response::error(503, "another pixel's figures are being drawn: try again");
    };
    let (name, text) = {
        let s = shared
            .session
            .lock()
            .unwrap_or_else(PoisonError::into_inner);
        (s.name.clone(), Arc::clone(&s.text))
    };
    let out = shared.root.join("pixel");
    let mut names = Vec::new();
    for stage in [Stage::Camera, Stage::Rays, Stage::Slab3d] {
        // `--pixel` prints its trace too; the server's runs keep stdout for the URL.
        let config = Config {
            stage,
            pixel: vec![(i, j)],
            figures: (false, true),
            quiet_traces: true,
            ..run_config(&name, &text, &out)
        };
        match crate::run::run(&config) {
            Ok(summary) => names.extend(
                summary
                    .written
                    .iter()
                    .filter(|p| p.extension().is_some_and(|e| e == "svg"))
                    .filter_map(|p| p.file_name())
                    .map(|f| format!("pixel/{}", f.to_string_lossy())),
            ),
            Err(e) => return Response::error(400, &e.to_string()),
        }
    }
    json_reply(
        200,
        &serde_json::json!({ "pixel": [i, j], "figures": names }),
    )
}
