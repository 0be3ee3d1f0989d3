//! The HTTP side: axum routes, multipart parsing, JSON errors, and a server on its own thread.
use crate::error::ServeError;
use crate::service::{GraspService, Upload};
use axum::extract::multipart::MultipartRejection;
use axum::extract::rejection::QueryRejection;
use axum::extract::{DefaultBodyLimit, Multipart, Query, State};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use std::net::SocketAddr;
use std::sync::Arc;

/// The largest request accepted: a 1024 x 1024 float depth TIFF and its PNG are about 8 MB.
pub const MAX_UPLOAD_BYTES: usize = 64 << 20;

#[derive(Debug, serde::Deserialize)]
struct GraspQuery {
    top_n: Option<usize>,
}

fn error(status: u16, message: String) -> Response {
    let code = StatusCode::from_u16(status).unwrap_or(StatusCode::INTERNAL_SERVER_ERROR);
    (code, Json(serde_json::json!({ "error": message }))).into_response()
}

/// [`error`] for a request whose body may not have been read to its end (not multipart, or an
/// upload refused part way): hyper then closes the connection after the answer, so the answer
/// says so (`Connection: close`). Without it a client that keeps connections alive sent its next
/// request on the closed one and saw "peer disconnected" instead of an answer (a flaky
/// `serve_cli` test under load, stop 28).
fn refusal_closing(status: u16, message: String) -> Response {
    let mut r = error(status, message);
    r.headers_mut().insert(axum::http::header::CONNECTION, axum::http::HeaderValue::from_static("close"));
    r
}

/// `POST /grasps` and `GET /health` on `service`.
pub fn router(service: Arc<GraspService>, max_upload_bytes: usize) -> Router {
    Router::new()
        .route("/health", get(health))
        .route("/grasps", post(grasps))
        .layer(DefaultBodyLimit::max(max_upload_bytes))
        .with_state(service)
}

async fn health(State(service): State<Arc<GraspService>>) -> Response {
    Json(service.health()).into_response()
}

/// What every refused upload is told it should have sent.
const EXPECTED: &str =
    "expected a multipart/form-data body with the files \"rgb\" (colour PNG) and \"depth\" \
                        (float32 TIFF in metres, or 16-bit PNG / integer TIFF in millimetres)";

async fn grasps(
    State(service): State<Arc<GraspService>>,
    query: Result<Query<GraspQuery>, QueryRejection>,
    multipart: Result<Multipart, MultipartRejection>,
) -> Response {
    // axum's own rejections are plain text; a client gets the same JSON error for every refusal.
    let multipart = match multipart {
        Ok(m) => m,
        Err(e) => return refusal_closing(400, format!("{}: {EXPECTED}", e.body_text())),
    };
    // The body is read before the query is judged: answering while the client still sends its
    // upload closes the connection under it, and the client sees a broken pipe, not the 400.
    let upload = read_upload(multipart).await;
    let Ok(Query(query)) = query else {
        return error(400, "the query takes only top_n, a whole number of at least 1".into());
    };
    let upload = match upload {
        Ok(u) => u,
        Err(e) => return refusal_closing(e.status(), e.to_string()),
    };
    if query.top_n == Some(0) {
        return error(400, "top_n must be at least 1".into());
    }
    // The network blocks for tens of milliseconds: off the async workers.
    match tokio::task::spawn_blocking(move || service.predict(&upload, query.top_n)).await {
        Ok(Ok(out)) => Json(out).into_response(),
        Ok(Err(e)) => error(e.status(), e.to_string()),
        Err(e) => error(500, format!("the prediction failed: {e}")),
    }
}

async fn read_upload(mut multipart: Multipart) -> Result<Upload, ServeError> {
    let bad =
        |e: axum::extract::multipart::MultipartError| ServeError::BadRequest(format!("multipart body: {e}"));
    let mut up = Upload::default();
    let (mut has_rgb, mut has_depth) = (false, false);
    // An unknown field is refused after the whole body is read (see `grasps`).
    let mut unknown = None;
    while let Some(field) = multipart.next_field().await.map_err(bad)? {
        let name = field.name().unwrap_or_default().to_string();
        let file = field.file_name().map_or_else(|| name.clone(), str::to_string);
        let bytes = field.bytes().await.map_err(bad)?.to_vec();
        match name.as_str() {
            "rgb" => (up.rgb, up.rgb_name, has_rgb) = (bytes, file, true),
            "depth" => (up.depth, up.depth_name, has_depth) = (bytes, file, true),
            other => {
                unknown.get_or_insert_with(|| other.to_string());
            }
        }
    }
    if let Some(other) = unknown {
        return Err(ServeError::BadRequest(format!("unknown field {other:?}: {EXPECTED}")));
    }
    match (has_rgb, has_depth) {
        (true, true) => Ok(up),
        (false, _) => Err(ServeError::BadRequest(format!("no \"rgb\" file: {EXPECTED}"))),
        (_, false) => Err(ServeError::BadRequest(format!("no \"depth\" file: {EXPECTED}"))),
    }
}

/// A running server: its address, and the thread that runs it until [`Server::stop`].
#[derive(Debug)]
pub struct Server {
    addr: SocketAddr,
    shutdown: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<std::io::Result<()>>>,
}

/// Binds `addr` (port 0: any free port) and serves on a background thread; returns once the
/// socket is listening, so a client may connect at once.
pub fn start(
    service: Arc<GraspService>,
    addr: SocketAddr,
    max_upload_bytes: usize,
) -> Result<Server, ServeError> {
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|source| ServeError::Bind { addr, source })?;
    let listener = runtime
        .block_on(tokio::net::TcpListener::bind(addr))
        .map_err(|source| ServeError::Bind { addr, source })?;
    let bound = listener.local_addr().map_err(|source| ServeError::Bind { addr, source })?;
    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    let app = router(service, max_upload_bytes);
    let thread = std::thread::spawn(move || {
        runtime.block_on(async move {
            axum::serve(listener, app)
                .with_graceful_shutdown(async move {
                    let _ = rx.await;
                })
                .await
        })
    });
    Ok(Server { addr: bound, shutdown: Some(tx), thread: Some(thread) })
}

impl Server {
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Serves until the process ends (the `grasp serve` command).
    pub fn join(mut self) -> Result<(), ServeError> {
        self.wait()
    }

    /// Stops accepting, lets open requests finish, and waits for the thread.
    pub fn stop(mut self) -> Result<(), ServeError> {
        if let Some(tx) = self.shutdown.take() {
            let _ = tx.send(());
        }
        self.wait()
    }

    fn wait(&mut self) -> Result<(), ServeError> {
        let Some(t) = self.thread.take() else { return Ok(()) };
        let addr = self.addr;
        match t.join() {
            Ok(r) => r.map_err(|source| ServeError::Bind { addr, source }),
            Err(_) => Err(ServeError::ServerThread { addr }),
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        if let Some(tx) = self.shutdown.take() {
            let _ = tx.send(());
        }
    }
}
