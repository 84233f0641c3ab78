//! `quadmpc serve [DIR]`: the browser dashboard and its HTTP API.
//!
//! - `GET /` and the page's files: the WebAssembly build of the dashboard
//!   (`scripts/build-web.sh`), from the web directory;
//! - `GET /api/runs`: the runs under DIR ([`RunSummary`] list);
//! - `GET /api/runs/{id}`: its metrics.json;
//! - `GET /api/runs/{id}/telemetry/{flight}`: a flight's CSV;
//! - `GET /api/sweeps`: the sweep directories under DIR (those with
//!   summary.json and rows.csv; [`SweepListing`] list);
//! - `GET /api/sweeps/{id}`: its summary and rows as one
//!   [`SweepData`](quadmpc_dashboard::model::sweep::SweepData) object;
//! - `GET /ws/live`: WebSocket of the live run ([`LiveMessage`] text frames);
//! - `POST /api/swap` `{"controller": "nmpc"}`: ask the live run to swap its MPC;
//! - with `--foxglove-port`, the live run for Foxglove on a port of its own
//!   ([`foxglove`], loopback only).
//!
//! An unknown run, sweep or flight is 404, a malformed request 400. Paths of
//! requests are only compared with directory entries that exist, never
//! joined onto the disk, and every file is read only if it resolves into the
//! canonical DIR (or web directory): a symlink out of them is 403, so nothing
//! outside is served. What [`guard`] refuses (a foreign Origin, a non-loopback
//! Host on a loopback bind, a POST without the token) is 403 or 401.

pub mod foxglove;
pub mod guard;
mod live;
pub mod runs;

use anyhow::{Context, Result};
use axum::Router;
use axum::body::Bytes;
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::{Path as UrlPath, State};
use axum::http::{HeaderMap, StatusCode, Uri, header};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use guard::Guard;
use live::{LiveHub, LiveReader};
use quadmpc_dashboard::model::sweep::SweepListing;
use runs::{RunsDir, Unreadable};
use shared_types::ControllerKind;
use shared_types::api::{LiveMessage, RunSummary, SwapBody};
use std::net::{IpAddr, SocketAddr};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use tokio::net::TcpListener;
use tokio::sync::{Notify, broadcast};

/// Where `scripts/build-web.sh` puts the page when nothing else is said.
const DEFAULT_WEB_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../dashboard/web/dist");

/// An HTTP error with a message that says what was wrong.
#[derive(Debug, Clone)]
pub enum ApiError {
    BadRequest(String),
    /// Exists, but is not served (it leads outside the served directory).
    Forbidden(String),
    NotFound(String),
    /// The request is fine but the server's state does not allow it (no live run).
    Conflict(String),
    Unavailable(String),
    Internal(String),
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let (status, message) = match self {
            ApiError::BadRequest(m) => (StatusCode::BAD_REQUEST, m),
            ApiError::Forbidden(m) => (StatusCode::FORBIDDEN, m),
            ApiError::NotFound(m) => (StatusCode::NOT_FOUND, m),
            ApiError::Conflict(m) => (StatusCode::CONFLICT, m),
            ApiError::Unavailable(m) => (StatusCode::SERVICE_UNAVAILABLE, m),
            ApiError::Internal(m) => (StatusCode::INTERNAL_SERVER_ERROR, m),
        };
        (
            status,
            [(header::CONTENT_TYPE, "text/plain; charset=utf-8")],
            format!("{message}\n"),
        )
            .into_response()
    }
}

/// What `quadmpc serve` serves.
#[derive(Debug, Clone)]
pub struct Config {
    /// A directory of run directories, or one run directory.
    pub runs_dir: PathBuf,
    /// The built page (`index.html`, `quadmpc_dashboard.js`, `quadmpc_dashboard_bg.wasm`).
    pub web_dir: PathBuf,
    /// What every request that changes something must carry; required to
    /// listen beyond loopback.
    pub token: Option<String>,
}

impl Config {
    /// The web directory: `QUADMPC_WEB_DIR`, else where `scripts/build-web.sh` builds it in this source tree.
    pub fn default_web_dir() -> PathBuf {
        std::env::var_os("QUADMPC_WEB_DIR")
            .map(PathBuf::from)
            .unwrap_or_else(|| PathBuf::from(DEFAULT_WEB_DIR))
    }

    /// The token and where it came from: `token_file`, else
    /// `QUADMPC_SERVE_TOKEN`, else (only when `bind` is not loopback) a fresh
    /// one (`None`: made here).
    pub fn token_for(
        bind: IpAddr,
        token_file: Option<&Path>,
    ) -> Result<Option<(String, Option<String>)>> {
        let given = match token_file {
            Some(file) => Some(
                std::fs::read_to_string(file)
                    .with_context(|| format!("cannot read the token file {}", file.display()))?
                    .trim()
                    .to_string(),
            ),
            None => std::env::var(guard::TOKEN_ENV).ok(),
        };
        if let Some(token) = given {
            let from = token_file
                .map_or_else(|| guard::TOKEN_ENV.to_string(), |f| f.display().to_string());
            guard::validate_token(&token).map_err(|e| anyhow::anyhow!("{e} (from {from})"))?;
            return Ok(Some((token, Some(from))));
        }
        if bind.is_loopback() {
            return Ok(None);
        }
        let token = guard::generate_token().context("cannot make a token from /dev/urandom")?;
        Ok(Some((token, None)))
    }
}

#[derive(Clone)]
struct AppState {
    runs: Arc<RunsDir>,
    web_dir: Arc<PathBuf>,
    live: Arc<LiveHub>,
}

/// `quadmpc serve`: binds, prints the address, serves until Ctrl-C or SIGTERM.
pub fn main(
    dir: &Path,
    bind: IpAddr,
    port: u16,
    web_dir: Option<&Path>,
    token_file: Option<&Path>,
    foxglove_port: Option<u16>,
) -> Result<()> {
    if !dir.is_dir() {
        anyhow::bail!(
            "{} is not a directory (give a directory of runs, or one run directory)",
            dir.display()
        );
    }
    if let Some(p) = foxglove_port
        && !bind.is_loopback()
    {
        let p = if p == 0 { "PORT".into() } else { p.to_string() };
        anyhow::bail!(
            "refusing --foxglove-port with --bind {bind}: the Foxglove WebSocket protocol has no authentication, so that endpoint is served on {host} only; to reach it from another machine, keep --bind on loopback and use an SSH tunnel (ssh -L {p}:{host}:{p} THIS-HOST, then connect Foxglove to ws://localhost:{p}), or leave out --foxglove-port",
            host = foxglove::HOST,
        );
    }
    let token = Config::token_for(bind, token_file)?;
    let config = Config {
        runs_dir: dir.to_path_buf(),
        web_dir: web_dir
            .map(Path::to_path_buf)
            .unwrap_or_else(Config::default_web_dir),
        token: token.as_ref().map(|(t, _)| t.clone()),
    };
    if !config.web_dir.join("index.html").is_file() {
        eprintln!(
            "serve: warning: the browser dashboard is not built ({} has no index.html): run scripts/build-web.sh; the API works without it",
            config.web_dir.display()
        );
    }
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("cannot start the async runtime")?;
    runtime.block_on(async {
        let addr = SocketAddr::new(bind, port);
        let listener = TcpListener::bind(addr)
            .await
            .with_context(|| format!("cannot listen on {addr}"))?;
        let local = listener.local_addr()?;
        let foxglove = match foxglove_port {
            Some(p) => Some(foxglove::Server::start(p).await?),
            None => None,
        };
        // Before the address line, which is what scripts wait for.
        match &token {
            Some((token, None)) => eprintln!(
                "serve: POST requests need this token; open the page as http://{local}/?{}={token}",
                guard::TOKEN_PARAM
            ),
            Some((_, Some(from))) => eprintln!(
                "serve: POST requests need the token from {from}; the page takes it as its '{}' query parameter",
                guard::TOKEN_PARAM
            ),
            None => {}
        }
        if let Some(f) = &foxglove {
            eprintln!(
                "serve: the live run for Foxglove on ws://{}:{} (in Foxglove: Open connection → Foxglove WebSocket)",
                foxglove::HOST,
                f.port()
            );
        }
        eprintln!("serve: runs under {} on http://{local}/", dir.display());
        // Ctrl-C and SIGTERM end the server through the live reader: iceoryx2
        // owns those signals in a process that uses it.
        serve_with(listener, config, foxglove, std::future::pending()).await
    })
}

/// Serves on `listener` until `shutdown` completes or the process gets
/// SIGINT/SIGTERM (which the live reader sees).
pub async fn serve(
    listener: TcpListener,
    config: Config,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> Result<()> {
    serve_with(listener, config, None, shutdown).await
}

/// As [`serve`], and the live run to the `foxglove` server too (stopped at the end).
pub async fn serve_with(
    listener: TcpListener,
    config: Config,
    foxglove: Option<foxglove::Server>,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> Result<()> {
    let loopback = listener.local_addr()?.ip().is_loopback();
    if !loopback && config.token.is_none() {
        anyhow::bail!(
            "refusing to listen on {} without a token: anyone who reaches it could swap a live flight's controller",
            listener.local_addr()?
        );
    }
    let guard = Arc::new(Guard {
        token: config.token.clone(),
        loopback,
    });
    let runs = RunsDir::new(config.runs_dir.clone());
    let reader_ended = Arc::new(Notify::new());
    let reader = LiveReader::spawn(
        runs.clone(),
        foxglove.as_ref().map(foxglove::Server::feed),
        reader_ended.clone(),
    );
    let state = AppState {
        runs: Arc::new(runs),
        web_dir: Arc::new(config.web_dir.canonicalize().unwrap_or(config.web_dir)),
        live: reader.hub.clone(),
    };
    let app = router(state).layer(axum::middleware::from_fn_with_state(guard, guard::check));
    let result = axum::serve(listener, app)
        .with_graceful_shutdown(async move {
            tokio::select! {
                () = shutdown => {}
                () = reader_ended.notified() => {}
            }
        })
        .await
        .context("the HTTP server failed");
    // Joins the reader thread, which leaves any live namespace.
    tokio::task::spawn_blocking(move || drop(reader))
        .await
        .context("cannot stop the live reader")?;
    if let Some(f) = foxglove {
        f.stop().await;
    }
    result
}

fn router(state: AppState) -> Router {
    Router::new()
        .route("/api/runs", get(list_runs))
        .route("/api/runs/{id}", get(run_metrics))
        .route("/api/runs/{id}/telemetry/{flight}", get(run_telemetry))
        .route("/api/sweeps", get(list_sweeps))
        .route("/api/sweeps/{id}", get(sweep_data))
        .route("/api/swap", post(swap))
        .route("/ws/live", get(live_socket))
        .fallback(get(page_file))
        .with_state(state)
}

async fn list_runs(State(s): State<AppState>) -> Result<Response, ApiError> {
    let summaries: Vec<RunSummary> =
        blocking(move || Ok(s.runs.list().iter().map(|r| r.summary()).collect())).await?;
    Ok(json(serde_json::to_string(&summaries).expect("plain data")))
}

async fn run_metrics(
    State(s): State<AppState>,
    UrlPath(id): UrlPath<String>,
) -> Result<Response, ApiError> {
    let text = blocking(move || s.runs.find(&id)?.metrics_json()).await?;
    Ok(json(text))
}

async fn run_telemetry(
    State(s): State<AppState>,
    UrlPath((id, flight)): UrlPath<(String, String)>,
) -> Result<Response, ApiError> {
    let text = blocking(move || s.runs.find(&id)?.telemetry(&flight)).await?;
    Ok(([(header::CONTENT_TYPE, "text/csv; charset=utf-8")], text).into_response())
}

async fn list_sweeps(State(s): State<AppState>) -> Result<Response, ApiError> {
    let listings: Vec<SweepListing> =
        blocking(move || Ok(s.runs.sweeps().iter().map(|d| d.listing()).collect())).await?;
    Ok(json(serde_json::to_string(&listings).expect("plain data")))
}

async fn sweep_data(
    State(s): State<AppState>,
    UrlPath(id): UrlPath<String>,
) -> Result<Response, ApiError> {
    let text = blocking(move || s.runs.find_sweep(&id)?.data_json()).await?;
    Ok(json(text))
}

async fn swap(State(s): State<AppState>, body: Bytes) -> Result<Response, ApiError> {
    let request: SwapBody = serde_json::from_slice(&body).map_err(|e| {
        ApiError::BadRequest(format!(
            "the body must be JSON like {{\"controller\": \"nmpc\"}}: {e}"
        ))
    })?;
    let kind = ControllerKind::from_name(&request.controller)
        .filter(|k| ControllerKind::MPC.contains(k))
        .ok_or_else(|| {
            ApiError::BadRequest(format!(
                "unknown controller '{}' (expected one of: {})",
                request.controller,
                ControllerKind::mpc_names()
            ))
        })?;
    let message = s.live.swap(kind).await?;
    Ok((
        StatusCode::ACCEPTED,
        [(header::CONTENT_TYPE, "text/plain; charset=utf-8")],
        format!("{message}\n"),
    )
        .into_response())
}

async fn live_socket(State(s): State<AppState>, upgrade: WebSocketUpgrade) -> Response {
    upgrade.on_upgrade(move |socket| stream_live(socket, s.live))
}

/// Sends the live run to one client until it leaves. A client that reads
/// too slowly loses batches (it learns how many ticks from `dropped`); it
/// never holds up the reader, the other clients or the loop.
async fn stream_live(mut socket: WebSocket, hub: Arc<LiveHub>) {
    let (so_far, mut events) = hub.subscribe();
    let mut last_tick: Option<(String, u64)> = None;
    for m in so_far {
        if send_live(&mut socket, &m, &mut last_tick).await.is_err() {
            return;
        }
    }
    loop {
        tokio::select! {
            incoming = socket.recv() => match incoming {
                // The client says nothing the server needs; it may only leave.
                Some(Ok(Message::Close(_))) | Some(Err(_)) | None => return,
                Some(Ok(_)) => {}
            },
            event = events.recv() => match event {
                Ok(m) => if send_live(&mut socket, &m, &mut last_tick).await.is_err() { return },
                Err(broadcast::error::RecvError::Lagged(_)) => {}
                Err(broadcast::error::RecvError::Closed) => return,
            },
        }
    }
}

/// Sends one message; rows go in tick order, each once, and `dropped`
/// counts the ticks this client has not seen since its previous rows.
async fn send_live(
    socket: &mut WebSocket,
    m: &LiveMessage,
    last_tick: &mut Option<(String, u64)>,
) -> Result<(), axum::Error> {
    let text = match m {
        LiveMessage::Rows { flight, rows, .. } => {
            let after = match last_tick {
                Some((f, t)) if f == flight => Some(*t),
                _ => None,
            };
            let rows: Vec<_> = rows
                .iter()
                .filter(|r| after.is_none_or(|t| r.tick > t))
                .cloned()
                .collect();
            let Some(newest) = rows.last().map(|r| r.tick) else {
                return Ok(());
            };
            let mut dropped = 0;
            let mut expected = after.map(|t| t + 1);
            for r in &rows {
                if let Some(e) = expected {
                    dropped += r.tick.saturating_sub(e);
                }
                expected = Some(r.tick + 1);
            }
            *last_tick = Some((flight.clone(), newest));
            serde_json::to_string(&LiveMessage::Rows {
                flight: flight.clone(),
                rows,
                dropped,
            })
        }
        other => serde_json::to_string(other),
    }
    .expect("plain data");
    socket.send(Message::Text(text.into())).await
}

/// A file of the page, from the web directory; its gzip-compressed copy
/// (`<file>.gz`, as scripts/build-web.sh writes beside the wasm) when the
/// client takes gzip: the 10.4 MB wasm is 3.2 MB on the wire.
async fn page_file(
    State(s): State<AppState>,
    uri: Uri,
    request: HeaderMap,
) -> Result<Response, ApiError> {
    let path = uri.path().to_string();
    let takes_gzip = request
        .get_all(header::ACCEPT_ENCODING)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
        .any(|coding| {
            let mut parts = coding.split(';').map(str::trim);
            let name = parts.next().unwrap_or_default();
            // `gzip;q=0` refuses it.
            let refused = parts.any(|p| p.replace(' ', "") == "q=0");
            name.eq_ignore_ascii_case("gzip") && !refused
        });
    blocking(move || {
        let relative = path.trim_start_matches('/');
        let relative = if relative.is_empty() { "index.html" } else { relative };
        let Some(file) = web_file(&s.web_dir, relative) else {
            if relative == "index.html" {
                return Err(ApiError::Unavailable(format!(
                    "the browser dashboard is not built ({} has no index.html): run scripts/build-web.sh",
                    s.web_dir.display()
                )));
            }
            return Err(ApiError::NotFound(format!("no such page or file: /{relative}")));
        };
        let compressed = takes_gzip
            .then(|| web_file(&s.web_dir, &format!("{relative}.gz")))
            .flatten();
        let read = |f: &Path| {
            runs::read_bytes_inside(&s.web_dir, f).map_err(|e| match e {
                Unreadable::NotFound => ApiError::NotFound(format!("no such page or file: /{relative}")),
                Unreadable::Outside(_) => ApiError::Forbidden(format!("/{relative} leads outside the web directory")),
                Unreadable::Io(e) => ApiError::Internal(format!("cannot read {}: {e}", f.display())),
            })
        };
        let bytes = read(compressed.as_deref().unwrap_or(&file))?;
        let content_type = match file.extension().and_then(|e| e.to_str()) {
            Some("html") => "text/html; charset=utf-8",
            Some("js") => "text/javascript; charset=utf-8",
            Some("wasm") => "application/wasm",
            Some("css") => "text/css; charset=utf-8",
            Some("json") => "application/json",
            _ => "application/octet-stream",
        };
        // A rebuilt page must not be mixed with a cached half of the old one.
        let mut response = ([(header::CONTENT_TYPE, content_type), (header::CACHE_CONTROL, "no-cache")], bytes).into_response();
        let headers = response.headers_mut();
        headers.insert(header::VARY, header::HeaderValue::from_static("accept-encoding"));
        if compressed.is_some() {
            headers.insert(header::CONTENT_ENCODING, header::HeaderValue::from_static("gzip"));
        }
        Ok(response)
    })
    .await
}

/// The file `relative` names inside `web_dir`, found one directory entry at a
/// time (so `..`, absolute paths and symlinks out of it are never followed).
fn web_file(web_dir: &Path, relative: &str) -> Option<PathBuf> {
    let mut at = web_dir.to_path_buf();
    let segments: Vec<&str> = relative.split('/').collect();
    for (i, segment) in segments.iter().enumerate() {
        let entry = std::fs::read_dir(&at)
            .ok()?
            .flatten()
            .find(|e| e.file_name().to_str() == Some(*segment))?;
        let kind = entry.file_type().ok()?;
        let last = i + 1 == segments.len();
        if (last && !kind.is_file()) || (!last && !kind.is_dir()) {
            return None;
        }
        at = entry.path();
    }
    Some(at)
}

fn json(text: String) -> Response {
    ([(header::CONTENT_TYPE, "application/json")], text).into_response()
}

/// File-system work off the async threads.
async fn blocking<T: Send + 'static>(
    f: impl FnOnce() -> Result<T, ApiError> + Send + 'static,
) -> Result<T, ApiError> {
    tokio::task::spawn_blocking(f)
        .await
        .map_err(|e| ApiError::Internal(format!("request failed: {e}")))?
}
