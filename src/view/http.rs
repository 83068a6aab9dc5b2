//! The viewer's HTTP/1.1 server: a small synchronous server on [`std::net`] with every
//! resource bounded, one request per connection (`Connection: close`).
//!
//! - A fixed number of worker threads ([`Limits::workers`]) take accepted connections from a
//!   queue of [`Limits::queue`] places; a connection that finds the queue full is answered
//!   `503` at once by the accepting thread.
//! - The request line and headers are at most [`Limits::header_bytes`] (`431` over), the body
//!   at most [`Limits::body_bytes`] (`413` over, refused from its `Content-Length` before it
//!   is read); a body needs a `Content-Length` (`411` for a chunked one).
//! - Receiving the whole request may take at most [`Limits::read_timeout`] (`408` after it,
//!   however slowly the bytes trickle in), sending the whole response at most
//!   [`Limits::write_timeout`]; a client that goes away mid-response only ends its own
//!   connection.
//!
//! The handler sees a parsed [`Request`] and returns a [`Response`]; it never sees a
//! malformed request (`400`).

use std::io::{Read, Write};
use std::net::{Shutdown, TcpListener, TcpStream};
use std::sync::mpsc::{sync_channel, Receiver, TrySendError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The bounds of the server.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    /// Threads that handle requests (at least 1).
    pub workers: usize,
    /// Accepted connections waiting for a worker.
    pub queue: usize,
    /// Most bytes of the request line and headers together.
    pub header_bytes: usize,
    /// Most bytes of a request body.
    pub body_bytes: usize,
    /// Longest time to receive a request, from the connection's first byte on.
    pub read_timeout: Duration,
    /// Longest time to send a response.
    pub write_timeout: Duration,
}

impl Default for Limits {
    /// 4 workers, 32 waiting connections, 16 KiB of headers, 1 MiB of body, 10 s to receive
    /// a request, 30 s to send a response.
    fn default() -> Limits {
        Limits {
            workers: 4,
            queue: 32,
            header_bytes: 16 << 10,
            body_bytes: 1 << 20,
            read_timeout: Duration::from_secs(10),
            write_timeout: Duration::from_secs(30),
        }
    }
}

/// One parsed request.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Request {
    /// `GET`, `PUT`, … as sent (HTTP methods are case-sensitive).
    pub method: String,
    /// The path, percent-decoded, without the query (`/api/scene`).
    pub path: String,
    /// The query's `key=value` pairs in order, percent-decoded (`+` is a space).
    pub query: Vec<QueryPair>,
    /// The `Host` header, if sent.
    pub host: Option<String>,
    /// The `Origin` header, if sent (browsers send it with cross-origin and non-GET
    /// requests).
    pub origin: Option<String>,
    /// The body (empty without `Content-Length`).
    pub body: Vec<u8>,
}

/// One `key=value` of a query string.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct QueryPair {
    /// The key.
    pub key: String,
    /// The value (empty for a bare `key`).
    pub value: String,
}

impl Request {
    /// The value of the last `key` in the query.
    pub fn query_value(&self, key: &str) -> Option<&str> {
        self.query
            .iter()
            .rev()
            .find(|p| p.key == key)
            .map(|p| p.value.as_str())
    }
}

/// A response: status, content type, extra headers, body.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Response {
    /// The status code.
    pub status: u16,
    /// The `Content-Type`.
    pub content_type: &'static str,
    /// Headers besides `Content-Type`, `Content-Length`, `Connection` and the fixed
    /// security headers.
    pub headers: Vec<Header>,
    /// The body.
    pub body: Vec<u8>,
}

/// One response header.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Header {
    /// The name (`X-Tetcast-Frame-Ms`).
    pub name: String,
    /// The value (one line).
    pub value: String,
}

impl Response {
    /// A `text/plain` response: `message` and a newline.
    pub fn text(status: u16, message: &str) -> Response {
        Response {
            status,
            content_type: "text/plain; charset=utf-8",
            headers: Vec::new(),
            body: format!("{}\n", crate::text::one_line(message)).into_bytes(),
        }
    }

    /// A JSON response of `value`, pretty-printed.
    pub fn json(value: &serde_json::Value) -> Response {
        let body = serde_json::to_vec_pretty(value).unwrap_or_else(|_| b"null".to_vec());
        Response {
            status: 200,
            content_type: "application/json",
            headers: Vec::new(),
            body,
        }
    }

    /// A `200` response of `body` with its content type.
    pub fn bytes(content_type: &'static str, body: Vec<u8>) -> Response {
        Response {
            status: 200,
            content_type,
            headers: Vec::new(),
            body,
        }
    }

    /// Add a header.
    pub fn with_header(mut self, name: &str, value: String) -> Response {
        self.headers.push(Header {
            name: name.to_string(),
            value: crate::text::one_line(&value),
        });
        self
    }
}

/// The reason phrase of a status code.
fn reason(status: u16) -> &'static str {
    match status {
        200 => "OK",
        400 => "Bad Request",
        403 => "Forbidden",
        404 => "Not Found",
        405 => "Method Not Allowed",
        408 => "Request Timeout",
        409 => "Conflict",
        411 => "Length Required",
        413 => "Content Too Large",
        431 => "Request Header Fields Too Large",
        500 => "Internal Server Error",
        503 => "Service Unavailable",
        505 => "HTTP Version Not Supported",
        _ => "Status",
    }
}

/// The request handler.
pub type Handler = dyn Fn(&Request) -> Response + Send + Sync;

/// Serve `listener` with `handler` under `limits` until accepting fails (it never returns
/// otherwise).
pub fn serve(listener: TcpListener, limits: Limits, handler: Arc<Handler>) -> std::io::Result<()> {
    let (tx, rx) = sync_channel::<TcpStream>(limits.queue.max(1));
    let rx = Arc::new(Mutex::new(rx));
    for _ in 0..limits.workers.max(1) {
        let rx = Arc::clone(&rx);
        let handler = Arc::clone(&handler);
        std::thread::spawn(move || worker(&rx, limits, &*handler));
    }
    loop {
        let (stream, _) = match listener.accept() {
            Ok(s) => s,
            // A connection reset before it was accepted, or too many open files for the
            // moment: go on with the next one.
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::ConnectionAborted
                        | std::io::ErrorKind::ConnectionReset
                        | std::io::ErrorKind::Interrupted
                ) =>
            {
                continue
            }
            Err(e) if e.raw_os_error().is_some_and(|c| c == 24 || c == 23) => {
                std::thread::sleep(Duration::from_millis(50));
                continue;
            }
            Err(e) => return Err(e),
        };
        match tx.try_send(stream) {
            Ok(()) => {}
            Err(TrySendError::Full(mut s)) => {
                let _ = s.set_write_timeout(Some(Duration::from_secs(1)));
                let r = Response::text(503, "the viewer is busy: try again");
                let _ = write_response(&mut s, &r, Duration::from_secs(1));
                let _ = s.shutdown(Shutdown::Both);
            }
            Err(TrySendError::Disconnected(_)) => {
                return Err(std::io::Error::other("the viewer's workers stopped"))
            }
        }
    }
}

/// A worker: connections from the queue, one request each.
fn worker(rx: &Mutex<Receiver<TcpStream>>, limits: Limits, handler: &Handler) {
    loop {
        let next = match rx.lock() {
            Ok(r) => r.recv(),
            Err(p) => p.into_inner().recv(),
        };
        let Ok(stream) = next else { return };
        connection(stream, limits, handler);
    }
}

/// One connection: read the request, answer it, close.
fn connection(mut stream: TcpStream, limits: Limits, handler: &Handler) {
    let _ = stream.set_nodelay(true);
    let response = match read_request(&mut stream, &limits) {
        Ok(req) => match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| handler(&req))) {
            Ok(r) => r,
            Err(_) => Response::text(500, "internal error while answering the request"),
        },
        Err(Refusal::Gone) => return,
        Err(Refusal::Status(code, msg)) => Response::text(code, &msg),
    };
    if write_response(&mut stream, &response, limits.write_timeout).is_err() {
        return; // the client went away
    }
    linger(&mut stream);
}

/// After the response, stop sending and discard what the client still sends (a body that
/// was refused) for a moment, so that it reads the response instead of a reset.
fn linger(stream: &mut TcpStream) {
    let _ = stream.shutdown(Shutdown::Write);
    let _ = stream.set_read_timeout(Some(Duration::from_millis(500)));
    let mut buf = [0u8; 16 << 10];
    let mut left: usize = 4 << 20;
    while left > 0 {
        match stream.read(&mut buf) {
            Ok(0) | Err(_) => break,
            Ok(n) => left = left.saturating_sub(n),
        }
    }
}

/// Why a request gets no handler.
enum Refusal {
    /// The client closed the connection, or sent nothing in time: nothing to answer.
    Gone,
    /// Answer with this status and message.
    Status(u16, String),
}

/// Read one request from `stream`.
fn read_request(stream: &mut TcpStream, limits: &Limits) -> Result<Request, Refusal> {
    let timeout = |e: &std::io::Error| {
        matches!(
            e.kind(),
            std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
        )
    };
    let deadline = Instant::now() + limits.read_timeout;
    // Each read waits at most until the deadline; none is left: `TimedOut`.
    let read = |stream: &mut TcpStream, into: &mut [u8]| -> std::io::Result<usize> {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Err(std::io::ErrorKind::TimedOut.into());
        }
        stream.set_read_timeout(Some(left))?;
        stream.read(into)
    };
    let mut buf: Vec<u8> = Vec::with_capacity(2048);
    let mut chunk = [0u8; 4096];
    let head_end = loop {
        if let Some(i) = find(&buf, b"\r\n\r\n") {
            break i;
        }
        if buf.len() > limits.header_bytes {
            return Err(Refusal::Status(
                431,
                format!("the request's headers exceed {} bytes", limits.header_bytes),
            ));
        }
        match read(stream, &mut chunk) {
            Ok(0) => return Err(Refusal::Gone),
            Ok(n) => buf.extend_from_slice(&chunk[..n]),
            Err(e) if timeout(&e) && !buf.is_empty() => {
                return Err(Refusal::Status(
                    408,
                    "the request was not sent in time".into(),
                ))
            }
            Err(_) => return Err(Refusal::Gone),
        }
    };
    if head_end > limits.header_bytes {
        return Err(Refusal::Status(
            431,
            format!("the request's headers exceed {} bytes", limits.header_bytes),
        ));
    }
    let head = std::str::from_utf8(&buf[..head_end])
        .map_err(|_| Refusal::Status(400, "the request's headers are not UTF-8".into()))?;
    let mut lines = head.split("\r\n");
    let line = lines.next().unwrap_or("");
    let mut parts = line.split(' ');
    let (Some(method), Some(target), Some(version), None) =
        (parts.next(), parts.next(), parts.next(), parts.next())
    else {
        return Err(Refusal::Status(400, "malformed request line".into()));
    };
    if !matches!(version, "HTTP/1.1" | "HTTP/1.0") {
        return Err(Refusal::Status(
            505,
            format!("{}: give HTTP/1.1", crate::text::short(version)),
        ));
    }
    if method.is_empty() || !method.bytes().all(|b| b.is_ascii_uppercase()) {
        return Err(Refusal::Status(400, "malformed request method".into()));
    }
    let mut host = None;
    let mut origin = None;
    let mut length: Option<u64> = None;
    for l in lines {
        let Some((name, value)) = l.split_once(':') else {
            return Err(Refusal::Status(400, "malformed header line".into()));
        };
        let value = value.trim();
        match name.trim().to_ascii_lowercase().as_str() {
            "host" => host = Some(value.to_string()),
            "origin" => origin = Some(value.to_string()),
            "content-length" => {
                let n: u64 = value
                    .parse()
                    .map_err(|_| Refusal::Status(400, "malformed Content-Length".into()))?;
                if length.is_some_and(|m| m != n) {
                    return Err(Refusal::Status(
                        400,
                        "two different Content-Length headers".into(),
                    ));
                }
                length = Some(n);
            }
            "transfer-encoding" => {
                return Err(Refusal::Status(
                    411,
                    "send the body with a Content-Length (chunked bodies are not read)".into(),
                ))
            }
            _ => {}
        }
    }
    let length = length.unwrap_or(0);
    if length > limits.body_bytes as u64 {
        return Err(Refusal::Status(
            413,
            format!(
                "the body of {length} bytes exceeds the limit of {} bytes",
                limits.body_bytes
            ),
        ));
    }
    let length = length as usize; // at most `body_bytes`
    let mut body = buf[head_end + 4..].to_vec();
    if body.len() > length {
        body.truncate(length); // one request per connection: anything after it is ignored
    }
    while body.len() < length {
        let want = (length - body.len()).min(chunk.len());
        match read(stream, &mut chunk[..want]) {
            Ok(0) => return Err(Refusal::Gone),
            Ok(n) => body.extend_from_slice(&chunk[..n]),
            Err(e) if timeout(&e) => {
                return Err(Refusal::Status(
                    408,
                    "the request's body was not sent in time".into(),
                ))
            }
            Err(_) => return Err(Refusal::Gone),
        }
    }
    let (path, query) = target.split_once('?').unwrap_or((target, ""));
    let path =
        percent_decode(path, false).ok_or_else(|| Refusal::Status(400, "malformed path".into()))?;
    let query = query
        .split('&')
        .filter(|p| !p.is_empty())
        .map(|p| {
            let (k, v) = p.split_once('=').unwrap_or((p, ""));
            Some(QueryPair {
                key: percent_decode(k, true)?,
                value: percent_decode(v, true)?,
            })
        })
        .collect::<Option<Vec<_>>>()
        .ok_or_else(|| Refusal::Status(400, "malformed query".into()))?;
    Ok(Request {
        method: method.to_string(),
        path,
        query,
        host,
        origin,
        body,
    })
}

/// The first position of `needle` in `hay`.
fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

/// `%XX` decoded (and `+` as a space in a query); `None` for a bad escape or bytes that are
/// not UTF-8.
fn percent_decode(s: &str, plus_is_space: bool) -> Option<String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'%' => {
                let hex = b.get(i + 1..i + 3)?;
                let v = u8::from_str_radix(std::str::from_utf8(hex).ok()?, 16).ok()?;
                out.push(v);
                i += 3;
            }
            b'+' if plus_is_space => {
                out.push(b' ');
                i += 1;
            }
            c => {
                out.push(c);
                i += 1;
            }
        }
    }
    String::from_utf8(out).ok()
}

/// Write `r` with its length, `Connection: close` and the fixed headers: no caching, no
/// content sniffing, no framing by other sites, and a content security policy allowing only
/// this server's own scripts, styles and images.
fn write_response(stream: &mut TcpStream, r: &Response, limit: Duration) -> std::io::Result<()> {
    let mut head = format!(
        "HTTP/1.1 {} {}\r\nContent-Type: {}\r\nContent-Length: {}\r\nConnection: close\r\nCache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\nX-Frame-Options: DENY\r\nContent-Security-Policy: default-src 'self'; img-src 'self' blob: data:; frame-ancestors 'none'\r\n",
        r.status,
        reason(r.status),
        r.content_type,
        r.body.len()
    );
    for h in &r.headers {
        head.push_str(&h.name);
        head.push_str(": ");
        head.push_str(&h.value);
        head.push_str("\r\n");
    }
    head.push_str("\r\n");
    let deadline = Instant::now() + limit;
    for part in [head.as_bytes(), &r.body] {
        for piece in part.chunks(64 << 10) {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err(std::io::ErrorKind::TimedOut.into());
            }
            stream.set_write_timeout(Some(left))?;
            stream.write_all(piece)?;
        }
    }
    stream.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percent_decoding() {
        assert_eq!(percent_decode("a%20b+c", true).as_deref(), Some("a b c"));
        assert_eq!(percent_decode("a+b", false).as_deref(), Some("a+b"));
        assert_eq!(percent_decode("%zz", true), None);
        assert_eq!(percent_decode("%4", true), None);
        assert_eq!(percent_decode("%ff", true), None); // not UTF-8
    }
}
