//! `grasp bench-serve`: requests per second and latency percentiles of `POST /grasps`, measured
//! with a real HTTP client against a server this process starts on loopback. The request count
//! is bounded and nothing leaves 127.0.0.1.
use crate::error::ServeError;
use crate::http::{start, MAX_UPLOAD_BYTES};
use crate::service::GraspService;
use grasp_net::bench::percentile;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// The most requests one run may send.
pub const MAX_REQUESTS: usize = 10_000;
/// The most client threads.
pub const MAX_CONCURRENCY: usize = 16;

#[derive(Clone, Debug)]
pub struct BenchServeConfig {
    pub rgb: PathBuf,
    pub depth: PathBuf,
    /// Timed requests (at most [`MAX_REQUESTS`]).
    pub requests: usize,
    /// Client threads sending at once (at most [`MAX_CONCURRENCY`]).
    pub concurrency: usize,
    /// Untimed requests first (model warm-up, allocator).
    pub warmup: usize,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct LatencyMs {
    pub mean: f64,
    pub p50: f64,
    pub p90: f64,
    pub p99: f64,
    pub max: f64,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct BenchServeReport {
    pub url: String,
    pub requests: usize,
    pub concurrency: usize,
    pub warmup: usize,
    pub wall_s: f64,
    pub requests_per_s: f64,
    /// Client-side: from sending the request to reading the whole answer.
    pub latency_ms: LatencyMs,
    /// Server-side network time (`ms` of the answers), median.
    pub predict_ms_median: f64,
    pub request_bytes: usize,
    pub threads: i32,
}

/// A `multipart/form-data` body of file fields `(field, file name, bytes)`: the content type
/// (with its boundary) and the bytes.
pub fn multipart_body(parts: &[(&str, &str, &[u8])]) -> (String, Vec<u8>) {
    let boundary = "grasp-rs-boundary-7d1f0a9c3e";
    let mut body = Vec::new();
    for (field, file, bytes) in parts {
        body.extend_from_slice(
            format!(
                "--{boundary}\r\nContent-Disposition: form-data; name=\"{field}\"; filename=\"{file}\"\r\n\
                 Content-Type: application/octet-stream\r\n\r\n"
            )
            .as_bytes(),
        );
        body.extend_from_slice(bytes);
        body.extend_from_slice(b"\r\n");
    }
    body.extend_from_slice(format!("--{boundary}--\r\n").as_bytes());
    (format!("multipart/form-data; boundary={boundary}"), body)
}

/// The two files of an RGB-D pair as a request body (field names `rgb` and `depth`).
pub fn rgbd_body(rgb: &Path, depth: &Path) -> Result<(String, Vec<u8>), ServeError> {
    let read = |p: &Path| std::fs::read(p).map_err(|e| ServeError::io(p, e));
    let name = |p: &Path| p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let (r, d) = (read(rgb)?, read(depth)?);
    Ok(multipart_body(&[("rgb", &name(rgb), &r), ("depth", &name(depth), &d)]))
}

/// A client that reports HTTP errors as answers (their JSON says why) rather than failing.
pub fn client() -> ureq::Agent {
    ureq::Agent::config_builder().http_status_as_error(false).build().into()
}

/// Posts a body made by [`multipart_body`] to `url`; the status and the answer's text.
pub fn post(
    agent: &ureq::Agent,
    url: &str,
    content_type: &str,
    body: &[u8],
) -> Result<(u16, String), ServeError> {
    let fail = |e: ureq::Error| ServeError::Bench(format!("POST {url}: {e}"));
    let mut resp = agent.post(url).header("Content-Type", content_type).send(body).map_err(fail)?;
    let status = resp.status().as_u16();
    let text = resp.body_mut().with_config().limit(64 << 20).read_to_string().map_err(fail)?;
    Ok((status, text))
}

fn timed_request(agent: &ureq::Agent, url: &str, ct: &str, body: &[u8]) -> Result<(f64, f64), ServeError> {
    let t = Instant::now();
    let (status, text) = post(agent, url, ct, body)?;
    let ms = 1e3 * t.elapsed().as_secs_f64();
    if status != 200 {
        return Err(ServeError::Bench(format!("POST {url} answered {status}: {text}")));
    }
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| ServeError::Bench(format!("POST {url}: not JSON: {e}")))?;
    Ok((ms, v["ms"].as_f64().unwrap_or(f64::NAN)))
}

/// Starts `service` on 127.0.0.1 (a free port), sends the warm-up and then the timed requests
/// from `concurrency` threads, and stops the server.
pub fn bench_serve(
    service: Arc<GraspService>,
    cfg: &BenchServeConfig,
) -> Result<BenchServeReport, ServeError> {
    let requests = cfg.requests.clamp(1, MAX_REQUESTS);
    let concurrency = cfg.concurrency.clamp(1, MAX_CONCURRENCY).min(requests);
    let (ct, body) = rgbd_body(&cfg.rgb, &cfg.depth)?;
    let server = start(service, ([127, 0, 0, 1], 0).into(), MAX_UPLOAD_BYTES)?;
    let url = format!("http://{}/grasps", server.addr());
    let agent = client();
    for _ in 0..cfg.warmup {
        timed_request(&agent, &url, &ct, &body)?;
    }
    let started = Instant::now();
    let results: Vec<Result<Vec<(f64, f64)>, ServeError>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..concurrency)
            .map(|k| {
                // Thread k sends requests k, k + C, k + 2C, ...: `requests` in all.
                let n = (requests + concurrency - 1 - k) / concurrency;
                let (url, ct, body) = (&url, &ct, &body);
                s.spawn(move || {
                    let agent = client();
                    (0..n).map(|_| timed_request(&agent, url, ct, body)).collect::<Result<Vec<_>, _>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|_| Err(ServeError::Bench("a client thread panicked".into()))))
            .collect()
    });
    let wall_s = started.elapsed().as_secs_f64();
    server.stop()?;
    let mut latency = Vec::with_capacity(requests);
    let mut server_ms = Vec::with_capacity(requests);
    for r in results {
        for (client_ms, predict_ms) in r? {
            latency.push(client_ms);
            server_ms.push(predict_ms);
        }
    }
    latency.sort_by(f64::total_cmp);
    server_ms.sort_by(f64::total_cmp);
    Ok(BenchServeReport {
        url,
        requests,
        concurrency,
        warmup: cfg.warmup,
        wall_s,
        requests_per_s: requests as f64 / wall_s,
        latency_ms: LatencyMs {
            mean: latency.iter().sum::<f64>() / latency.len() as f64,
            p50: percentile(&latency, 0.5),
            p90: percentile(&latency, 0.9),
            p99: percentile(&latency, 0.99),
            max: latency.last().copied().unwrap_or(f64::NAN),
        },
        predict_ms_median: percentile(&server_ms, 0.5),
        request_bytes: body.len(),
        threads: tch::get_num_threads(),
    })
}

#[cfg(test)]
mod tests {
    use super::multipart_body;

    #[test]
    fn multipart_body_frames_each_file_with_its_field_name() {
        let (ct, body) = multipart_body(&[("rgb", "a.png", b"\x89PNG"), ("depth", "d.tiff", b"II*\0")]);
        let boundary = ct.strip_prefix("multipart/form-data; boundary=").expect("a multipart type");
        let text = String::from_utf8_lossy(&body);
        assert_eq!(text.matches(&format!("--{boundary}\r\n")).count(), 2);
        assert!(text.ends_with(&format!("--{boundary}--\r\n")));
        assert!(
            text.contains("name=\"rgb\"; filename=\"a.png\"")
                && text.contains("name=\"depth\"; filename=\"d.tiff\"")
        );
        // The file bytes are framed by the blank line after the headers and the CRLF before the next.
        assert!(body.windows(10).any(|w| w == b"\r\n\r\nII*\0\r\n"));
    }
}
