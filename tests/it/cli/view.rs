//! `tetcast view`: the real binary serving on a free port, spoken to over plain TCP. The
//! HTTP contract: the scene's round trip, frames byte-identical to `tetcast render`, the
//! error codes and messages, the `Host` check, previews, series steps, cancellation, clients
//! that go away, and the exit on SIGTERM.

use crate::common;

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::bin::*;
use tetcast::io::vtu::{to_vtu_bytes, VtuEncoding};
use tetcast::io::{read_mesh, RawField};

const MESH: &str = "meshes/sphere_5k.vtu";

/// A `tetcast view` child on a free port, killed when dropped (a failing test leaves no
/// server running).
struct Server {
    child: Child,
    /// `127.0.0.1:PORT`.
    addr: String,
    stderr: Option<std::thread::JoinHandle<String>>,
}

impl Server {
    /// Start `tetcast view ARGS --port 0` and wait (at most 60 s) for its URL line.
    fn start(args: &[&str]) -> Server {
        let mut child = Command::new(BIN)
            .arg("view")
            .args(args)
            .args(["--port", "0"])
            .current_dir(root())
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("run tetcast view");
        let stdout = child.stdout.take().expect("stdout");
        let mut err = child.stderr.take().expect("stderr");
        let stderr = std::thread::spawn(move || {
            let mut s = String::new();
            let _ = err.read_to_string(&mut s);
            s
        });
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let mut lines = BufReader::new(stdout).lines();
            let first = lines.next().and_then(|l| l.ok()).unwrap_or_default();
            let _ = tx.send(first);
            for _ in lines {} // anything more on stdout would be a failure below
        });
        let mut server = Server {
            child,
            addr: String::new(),
            stderr: Some(stderr),
        };
        let line = match rx.recv_timeout(Duration::from_secs(60)) {
            Ok(l) => l,
            Err(_) => panic!("tetcast view printed no URL within 60 s"),
        };
        let addr = line
            .strip_prefix("http://")
            .and_then(|r| r.strip_suffix('/'))
            .unwrap_or_else(|| {
                let _ = server.child.kill();
                let err = server.stderr.take().map(|t| t.join().unwrap_or_default());
                panic!("not a URL line: {line:?}; stderr: {err:?}")
            });
        assert!(addr.starts_with("127.0.0.1:"), "{line}");
        server.addr = addr.to_string();
        server
    }

    /// One request with the right `Host`.
    fn request(&self, method: &str, path: &str, body: &[u8]) -> Reply {
        self.request_with(method, path, &[("Host", &self.addr)], body)
    }

    /// One request with the headers given (and `Content-Length` when there is a body).
    fn request_with(
        &self,
        method: &str,
        path: &str,
        headers: &[(&str, &str)],
        body: &[u8],
    ) -> Reply {
        let mut s = TcpStream::connect(&self.addr).expect("connect to the viewer");
        s.set_read_timeout(Some(Duration::from_secs(120))).unwrap();
        let mut head = format!("{method} {path} HTTP/1.1\r\n");
        for (k, v) in headers {
            head += &format!("{k}: {v}\r\n");
        }
        if !body.is_empty() {
            head += &format!("Content-Length: {}\r\n", body.len());
        }
        head += "\r\n";
        s.write_all(head.as_bytes()).unwrap();
        // A refused body may be cut short by the server (413): that is its right.
        let _ = s.write_all(body);
        let mut raw = Vec::new();
        let _ = s.read_to_end(&mut raw);
        Reply::parse(&raw)
    }

    fn get_json(&self, path: &str) -> serde_json::Value {
        let r = self.request("GET", path, b"");
        assert_eq!(r.status, 200, "{}", r.text());
        serde_json::from_slice(&r.body).expect("JSON")
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A response as read from the socket.
struct Reply {
    status: u16,
    headers: Vec<(String, String)>,
    body: Vec<u8>,
}

impl Reply {
    fn parse(raw: &[u8]) -> Reply {
        let end = raw
            .windows(4)
            .position(|w| w == b"\r\n\r\n")
            .unwrap_or_else(|| panic!("no HTTP head in {:?}", String::from_utf8_lossy(raw)));
        let head = String::from_utf8_lossy(&raw[..end]).into_owned();
        let mut lines = head.split("\r\n");
        let status: u16 = lines
            .next()
            .and_then(|l| l.split(' ').nth(1))
            .and_then(|c| c.parse().ok())
            .expect("status line");
        let headers = lines
            .filter_map(|l| l.split_once(':'))
            .map(|(k, v)| (k.trim().to_ascii_lowercase(), v.trim().to_string()))
            .collect::<Vec<_>>();
        let body = raw[end + 4..].to_vec();
        let r = Reply {
            status,
            headers,
            body,
        };
        if let Some(n) = r.header("content-length") {
            assert_eq!(
                n.parse::<usize>().ok(),
                Some(r.body.len()),
                "Content-Length"
            );
        }
        r
    }
    fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }
    fn text(&self) -> String {
        String::from_utf8_lossy(&self.body).into_owned()
    }
}

/// A PNG's width and height from its IHDR chunk.
fn png_size(png: &[u8]) -> (u32, u32) {
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "not a PNG");
    let be = |i: usize| u32::from_be_bytes([png[i], png[i + 1], png[i + 2], png[i + 3]]);
    (be(16), be(20))
}

/// `tetcast render MESH --scene S -o x.png -q ARGS` with `scene` written to a file; the
/// PNG's bytes.
fn cli_render(s: &Scratch, mesh: &str, scene: &serde_json::Value, args: &[&str]) -> Vec<u8> {
    let sc = s.path("cli-scene.json");
    std::fs::write(&sc, serde_json::to_vec_pretty(scene).unwrap()).unwrap();
    let out = s.path("cli.png");
    let mut a = vec![
        "render",
        mesh,
        "--scene",
        sc.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "-q",
    ];
    a.extend_from_slice(args);
    let r = run(&a);
    expect_ok(&r);
    std::fs::read(&out).unwrap()
}

/// The CLI's one-line error for `render MESH --scene FILE` with `text` as the file.
fn cli_error(s: &Scratch, text: &str) -> String {
    let sc = s.path("bad-scene.json");
    std::fs::write(&sc, text).unwrap();
    let out = s.path("bad.png");
    let r = run(&[
        "render",
        &repo(MESH),
        "--scene",
        sc.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    expect_error(&r, &[])
}

#[test]
fn view_scene_round_trip_and_frames_equal_the_cli_bytes() {
    let s = Scratch::new("view-frames");
    let srv = Server::start(&[&repo(MESH), "--scene", &repo("meshes/sphere_5k.scene.json")]);
    // A partial scene over the automatic one: the answer is the complete scene.
    let r = srv.request(
        "PUT",
        "/api/scene",
        br#"{"image": {"width": 72, "height": 56}, "camera": {"fov_y_deg": 35}}"#,
    );
    assert_eq!(r.status, 200, "{}", r.text());
    let put: serde_json::Value = serde_json::from_slice(&r.body).unwrap();
    let got = srv.get_json("/api/scene");
    assert_eq!(put, got);
    assert_eq!(got["image"]["width"], 72);
    assert_eq!(got["camera"]["fov_y_deg"], 35.0);
    // Sending the complete scene back changes nothing.
    let r = srv.request("PUT", "/api/scene", &serde_json::to_vec(&got).unwrap());
    assert_eq!(r.status, 200, "{}", r.text());
    assert_eq!(srv.get_json("/api/scene"), got);

    let frame = srv.request("GET", "/api/frame.png", b"");
    assert_eq!(frame.status, 200, "{}", frame.text());
    assert_eq!(frame.header("content-type"), Some("image/png"));
    assert_eq!(png_size(&frame.body), (72, 56));
    assert!(frame.header("x-tetcast-frame-ms").is_some());
    assert_eq!(frame.header("x-tetcast-rays"), Some("4032")); // 72 × 56, one ray each
    let cli = cli_render(&s, &repo(MESH), &got, &[]);
    assert!(
        frame.body == cli,
        "GET /api/frame.png differs from tetcast render's PNG"
    );

    // POST renders the body's scene without storing it; the same bytes as the CLI again.
    let mut other = got.clone();
    other["mode"] = serde_json::json!("mip");
    let posted = srv.request(
        "POST",
        "/api/frame.png",
        &serde_json::to_vec(&other).unwrap(),
    );
    assert_eq!(posted.status, 200, "{}", posted.text());
    assert_ne!(posted.body, frame.body);
    assert!(posted.body == cli_render(&s, &repo(MESH), &other, &[]));
    assert_eq!(
        srv.get_json("/api/scene"),
        got,
        "POST must not store its scene"
    );

    // The preview: the same camera at a quarter of each side, and its explicit scale.
    let p = srv.request("GET", "/api/frame.png?preview=1", b"");
    assert_eq!(p.status, 200, "{}", p.text());
    assert_eq!(png_size(&p.body), (18, 14));
    assert!(p.body.len() < frame.body.len());
    let p = srv.request("GET", "/api/frame.png?scale=5", b"");
    assert_eq!(png_size(&p.body), (15, 12)); // ceil(72/5), ceil(56/5)
    assert_eq!(
        srv.request("GET", "/api/frame.png?scale=0", b"").status,
        400
    );
    assert_eq!(
        srv.request("GET", "/api/frame.png?scale=17", b"").status,
        400
    );

    // The info, the steps of a mesh, the presets and a colour map.
    let info = srv.get_json("/api/info");
    assert_eq!(
        info["tets"].as_u64().map(|n| n > 1000),
        Some(true),
        "{info}"
    );
    assert!(info["fields"].as_array().is_some_and(|f| !f.is_empty()));
    let steps = srv.get_json("/api/steps");
    assert_eq!(steps["steps"].as_array().map(Vec::len), Some(1));
    let presets = srv.get_json("/api/presets");
    assert!(presets["presets"].as_array().is_some_and(|p| p.len() > 10));
    let cm = srv.get_json("/api/colormap?preset=Viridis%20(matplotlib)");
    assert_eq!(cm["colors"].as_array().map(Vec::len), Some(64));
    let page = srv.request("GET", "/", b"");
    assert_eq!(page.status, 200);
    assert!(page.text().contains("page.js"));
}

#[test]
fn view_errors_are_the_cli_messages_with_http_codes() {
    let s = Scratch::new("view-errors");
    let srv = Server::start(&[&repo(MESH), "--max-memory", "256M"]);
    let before = srv.get_json("/api/scene");
    // A scene the renderer refuses: 400 with the CLI's message (less the file name).
    for bad in [
        r#"{"camera": {"fov_y_deg": 0}}"#,
        r#"{"camera": "#,
        r#"{"transfer_function": {"preset": "Viridiss"}}"#,
        r#"{"cameraa": {}}"#,
        r#"[1, 2]"#,
    ] {
        let r = srv.request("PUT", "/api/scene", bad.as_bytes());
        assert_eq!(r.status, 400, "{bad}: {}", r.text());
        assert_eq!(r.header("content-type"), Some("text/plain; charset=utf-8"));
        let msg = r.text();
        assert_eq!(msg.lines().count(), 1, "{msg:?}");
        let cli = cli_error(&s, bad);
        assert!(
            cli.ends_with(msg.trim_end()),
            "{bad}: the viewer says {msg:?}, the CLI {cli:?}"
        );
        // The same through POST.
        assert_eq!(
            srv.request("POST", "/api/frame.png", bad.as_bytes()).status,
            400
        );
    }
    // A huge image is refused by the memory budget, not rendered.
    let r = srv.request(
        "PUT",
        "/api/scene",
        br#"{"image": {"width": 8000, "height": 8000}}"#,
    );
    assert_eq!(r.status, 400, "{}", r.text());
    assert!(r.text().contains("too large"), "{}", r.text());
    // A field the mesh lacks.
    let r = srv.request("PUT", "/api/scene", br#"{"field": "nope"}"#);
    assert_eq!(r.status, 400, "{}", r.text());
    let r = srv.request("POST", "/api/frame.png", br#"{"field": "nope"}"#);
    assert_eq!(r.status, 400, "{}", r.text());
    assert!(r.text().contains("nope"), "{}", r.text());
    // A file named by a request is never read.
    let r = srv.request(
        "PUT",
        "/api/scene",
        br#"{"surfaces": [{"path": "meshes/body_in_flow.obj"}]}"#,
    );
    assert_eq!(r.status, 400, "{}", r.text());
    // Nothing above replaced the scene.
    assert_eq!(srv.get_json("/api/scene"), before);

    // Over the body limit: 413, without reading it.
    let big = vec![b' '; (1 << 20) + 1];
    let r = srv.request("PUT", "/api/scene", &big);
    assert_eq!(r.status, 413, "{}", r.text());
    // Unknown paths, wrong methods.
    assert_eq!(srv.request("GET", "/nope", b"").status, 404);
    assert_eq!(srv.request("GET", "/api/scene/x", b"").status, 404);
    assert_eq!(srv.request("GET", "/../Cargo.toml", b"").status, 404);
    let r = srv.request("DELETE", "/api/scene", b"");
    assert_eq!(r.status, 405);
    assert_eq!(r.header("allow"), Some("GET, PUT"));
    assert_eq!(srv.request("POST", "/api/scene", b"{}").status, 405);
    assert_eq!(srv.request("PUT", "/api/frame.png", b"{}").status, 405);
    assert_eq!(srv.request("GET", "/api/frame.png?step=3", b"").status, 400);
    // A foreign Host (DNS rebinding) or Origin: 403; no Host at all: 403.
    let port = srv.addr.rsplit(':').next().unwrap().to_string();
    let evil = format!("evil.example:{port}");
    for headers in [
        vec![("Host", evil.as_str())],
        vec![
            ("Host", srv.addr.as_str()),
            ("Origin", "http://evil.example"),
        ],
        vec![],
    ] {
        let r = srv.request_with("GET", "/api/scene", &headers, b"");
        assert_eq!(r.status, 403, "{headers:?}: {}", r.text());
    }
    let own = format!("http://localhost:{port}");
    let r = srv.request_with(
        "GET",
        "/api/scene",
        &[("Host", &format!("localhost:{port}")), ("Origin", &own)],
        b"",
    );
    assert_eq!(r.status, 200);
    // Garbage instead of HTTP: 400, and the server goes on.
    let mut raw = TcpStream::connect(&srv.addr).unwrap();
    raw.write_all(b"hello\r\n\r\n").unwrap();
    let mut v = Vec::new();
    let _ = raw.read_to_end(&mut v);
    assert_eq!(Reply::parse(&v).status, 400);
    assert_eq!(srv.request("GET", "/api/steps", b"").status, 200);
}

/// A two-step `.pvd` of the 5k sphere with different fields.
fn write_series(dir: &Path) {
    let base = read_mesh(repo(MESH).as_ref()).unwrap();
    let mut pvd = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n",
    );
    for k in 0..2 {
        let mut m = base.clone();
        let vals: Vec<f64> = m
            .points
            .iter()
            .map(|p| {
                if k == 0 {
                    p[0] + p[2]
                } else {
                    p[1] * p[1] - p[2]
                }
            })
            .collect();
        m.point_fields = vec![RawField {
            name: "u".into(),
            components: 1,
            values: vals,
        }];
        m.cell_fields.clear();
        let name = format!("s_{k}.vtu");
        std::fs::write(
            dir.join(&name),
            to_vtu_bytes(&m, VtuEncoding::AppendedRaw { zlib: true }),
        )
        .unwrap();
        pvd += &format!(
            "<DataSet timestep=\"{}\" part=\"0\" file=\"{name}\"/>\n",
            k as f64
        );
    }
    pvd += "</Collection>\n</VTKFile>\n";
    std::fs::write(dir.join("s.pvd"), pvd).unwrap();
}

#[test]
fn view_series_steps_switch_and_match_the_cli() {
    let s = Scratch::new("view-series");
    write_series(&s.0);
    let pvd = s.arg("s.pvd");
    let srv = Server::start(&[&pvd]);
    let steps = srv.get_json("/api/steps");
    assert_eq!(steps["steps"][1]["index"], 1, "{steps}");
    assert_eq!(steps["steps"][1]["time"], 1.0, "{steps}");
    let r = srv.request(
        "PUT",
        "/api/scene",
        br#"{"image": {"width": 48, "height": 40}}"#,
    );
    assert_eq!(r.status, 200, "{}", r.text());
    let scene = srv.get_json("/api/scene");
    let f0 = srv.request("GET", "/api/frame.png?step=0", b"");
    let f1 = srv.request("GET", "/api/frame.png?step=1", b"");
    assert_eq!(
        (f0.status, f1.status),
        (200, 200),
        "{} {}",
        f0.text(),
        f1.text()
    );
    assert_eq!(f1.header("x-tetcast-step"), Some("1"));
    assert_ne!(f0.body, f1.body, "the steps' frames should differ");
    assert_eq!(srv.request("GET", "/api/frame.png", b"").body, f0.body);
    assert_eq!(srv.request("GET", "/api/frame.png?step=2", b"").status, 400);
    // Step 1 again (from the cache) and as `render --time-step 1` makes it.
    assert_eq!(
        srv.request("GET", "/api/frame.png?step=1", b"").body,
        f1.body
    );
    assert!(f1.body == cli_render(&s, &pvd, &scene, &["--time-step", "1"]));
    let info = srv.get_json("/api/info");
    assert_eq!(info["series"], true);
}

#[test]
fn view_survives_clients_that_go_away_and_cancels_stale_frames() {
    let srv = Server::start(&[&repo(MESH)]);
    // Closed before the request ends, after the request, in the middle of a body.
    for partial in [
        &b"GET /api/frame.png HTTP/1.1\r\nHost: "[..],
        b"GET /api/frame.png HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n",
        b"PUT /api/scene HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 100\r\n\r\n{\"ima",
    ] {
        let mut c = TcpStream::connect(&srv.addr).unwrap();
        c.write_all(partial).unwrap();
        drop(c);
    }
    let full = format!("GET /api/frame.png HTTP/1.1\r\nHost: {}\r\n\r\n", srv.addr);
    for _ in 0..3 {
        let mut c = TcpStream::connect(&srv.addr).unwrap();
        c.write_all(full.as_bytes()).unwrap();
        drop(c); // gone before the frame is written
    }
    let r = srv.request("GET", "/api/scene", b"");
    assert_eq!(r.status, 200);
    // A slow frame (2048² at 64 rays per pixel) is cancelled by a newer request of the same
    // client, which gets its frame.
    let heavy = br#"{"image": {"width": 2048, "height": 2048}, "samples_per_pixel": 64}"#;
    let addr = srv.addr.clone();
    let slow = std::thread::spawn(move || {
        let mut st = TcpStream::connect(&addr).unwrap();
        st.set_read_timeout(Some(Duration::from_secs(120))).unwrap();
        let head = format!(
            "POST /api/frame.png?client=a HTTP/1.1\r\nHost: {addr}\r\nContent-Length: {}\r\n\r\n",
            heavy.len()
        );
        st.write_all(head.as_bytes()).unwrap();
        st.write_all(heavy).unwrap();
        let mut raw = Vec::new();
        let _ = st.read_to_end(&mut raw);
        Reply::parse(&raw)
    });
    std::thread::sleep(Duration::from_millis(700));
    // Another client (another tab) is not disturbed and does not disturb it.
    let other = srv.request("GET", "/api/frame.png?client=b&preview=1", b"");
    assert_eq!(other.status, 200, "{}", other.text());
    assert!(!slow.is_finished(), "client b's frame ended client a's");
    let t0 = Instant::now();
    let newer = srv.request("GET", "/api/frame.png?client=a&preview=1", b"");
    assert_eq!(newer.status, 200, "{}", newer.text());
    let stale = slow.join().unwrap();
    assert_eq!(stale.status, 409, "{}", stale.text());
    assert!(stale.text().contains("cancelled"));
    assert!(t0.elapsed() < Duration::from_secs(60));

    // A new scene (PUT) cancels the frame of the scene it replaces.
    assert_eq!(srv.request("PUT", "/api/scene", heavy).status, 200);
    let addr = srv.addr.clone();
    let slow = std::thread::spawn(move || {
        let mut st = TcpStream::connect(&addr).unwrap();
        st.set_read_timeout(Some(Duration::from_secs(120))).unwrap();
        let head = format!("GET /api/frame.png HTTP/1.1\r\nHost: {addr}\r\n\r\n");
        st.write_all(head.as_bytes()).unwrap();
        let mut raw = Vec::new();
        let _ = st.read_to_end(&mut raw);
        Reply::parse(&raw)
    });
    std::thread::sleep(Duration::from_millis(700));
    let r = srv.request(
        "PUT",
        "/api/scene",
        br#"{"image": {"width": 32, "height": 32}}"#,
    );
    assert_eq!(r.status, 200, "{}", r.text());
    assert_eq!(slow.join().unwrap().status, 409);
    let f = srv.request("GET", "/api/frame.png", b"");
    assert_eq!(png_size(&f.body), (32, 32));
}

#[test]
fn view_exits_0_on_sigterm() {
    let mut srv = Server::start(&[&repo(MESH)]);
    assert_eq!(srv.request("GET", "/api/steps", b"").status, 200);
    let pid = srv.child.id().to_string();
    let k = Command::new("kill").args(["-TERM", &pid]).status().unwrap();
    assert!(k.success());
    let start = Instant::now();
    let status = loop {
        if let Some(st) = srv.child.try_wait().unwrap() {
            break st;
        }
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "still running after SIGTERM"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    assert_eq!(status.code(), Some(0));
    let err = srv.stderr.take().unwrap().join().unwrap();
    assert_eq!(err.lines().count(), 1, "{err:?}");
    assert!(err.contains("stopped"), "{err:?}");
}

#[test]
fn view_answers_408_to_a_request_that_trickles_in() {
    let srv = Server::start(&[&repo(MESH)]);
    let mut c = TcpStream::connect(&srv.addr).unwrap();
    c.set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    c.write_all(b"GET /api/scene HTTP/1.1\r\n").unwrap();
    let start = Instant::now();
    let mut raw = Vec::new();
    // A header byte every 300 ms: each read is quick, the whole request never ends.
    while start.elapsed() < Duration::from_secs(40) {
        if c.write_all(b"X").is_err() {
            break;
        }
        let mut buf = [0u8; 4096];
        match c.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => raw.extend_from_slice(&buf[..n]),
            Err(_) => {}
        }
        if raw.windows(4).any(|w| w == b"\r\n\r\n") {
            break;
        }
        // Meanwhile the other workers answer.
        if start.elapsed() < Duration::from_secs(2) {
            assert_eq!(srv.request("GET", "/api/steps", b"").status, 200);
        }
        std::thread::sleep(Duration::from_millis(300));
    }
    let elapsed = start.elapsed();
    assert!(
        elapsed > Duration::from_secs(5) && elapsed < Duration::from_secs(30),
        "answered after {elapsed:?}"
    );
    assert_eq!(Reply::parse(&raw).status, 408);
}
