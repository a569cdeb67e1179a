//! `cogstereo serve` through the binary: the first stderr line, the loopback rule and its
//! refusal, the token with --allow-remote, and a missing source.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod kb_support;

use kb_support::{bin, fails, s, write_png};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Child, Stdio};

/// A running `serve`, killed when dropped.
struct Server {
    child: Child,
    url: String,
    stderr: BufReader<std::process::ChildStderr>,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn start(args: &[&str]) -> Server {
    let mut child = bin()
        .arg("serve")
        .args(args)
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mut first = String::new();
    stderr.read_line(&mut first).unwrap();
    let url = first
        .trim_end()
        .strip_prefix("listening on ")
        .unwrap_or_else(|| panic!("first stderr line: {first:?}"))
        .to_string();
    Server { child, url, stderr }
}

/// `GET path` over plain HTTP/1.1: the status code and the body.
fn get(url: &str, path: &str) -> (u16, String) {
    get_with(url, path, "")
}

/// `GET path` with `headers` (each line ending in CRLF).
fn get_with(url: &str, path: &str, headers: &str) -> (u16, String) {
    let host = url.strip_prefix("http://").unwrap();
    let mut stream = TcpStream::connect(host).unwrap();
    write!(
        stream,
        "GET {path} HTTP/1.1\r\nHost: {host}\r\n{headers}Connection: close\r\n\r\n"
    )
    .unwrap();
    let mut reply = String::new();
    stream.read_to_string(&mut reply).unwrap();
    let status = reply.split(' ').nth(1).unwrap().parse().unwrap();
    let body = reply.split("\r\n\r\n").nth(1).unwrap_or_default().to_string();
    (status, body)
}

/// A folder with a pair and where the knowledge base goes: `serve --kb KB --left L --right R`
/// and then `extra`.
struct Setup {
    _dir: tempfile::TempDir,
    kb: std::path::PathBuf,
    args: Vec<String>,
}

fn setup(extra: &[&str]) -> Setup {
    let dir = tempfile::tempdir().unwrap();
    let (l, r) = (dir.path().join("l.png"), dir.path().join("r.png"));
    write_png(&l, 64, 48, 1);
    write_png(&r, 64, 48, 2);
    let kb = dir.path().join("k.db");
    let mut args: Vec<String> = ["--kb", s(&kb), "--left", s(&l), "--right", s(&r)]
        .iter()
        .map(|a| a.to_string())
        .collect();
    args.extend(extra.iter().map(|a| a.to_string()));
    Setup { _dir: dir, kb, args }
}

impl Setup {
    fn args(&self) -> Vec<&str> {
        self.args.iter().map(String::as_str).collect()
    }
}

/// The token a server wrote to `--token-file`, as the header a script sends.
fn token_header(file: &std::path::Path) -> String {
    let token = std::fs::read_to_string(file).unwrap();
    format!("X-Cogstereo-Token: {}\r\n", token.trim())
}

#[test]
fn serves_a_pair_on_loopback_and_says_where_first() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("token");
    let setup = setup(&["--addr", "127.0.0.1:0", "--token-file", s(&file)]);
    let kb = &setup.kb;
    let server = start(&setup.args());
    assert!(server.url.starts_with("http://127.0.0.1:"), "{}", server.url);
    let (status, body) = get(&server.url, "/api/health");
    assert_eq!(status, 200);
    assert!(body.contains(r#"{"status":"ok"}"#), "{body}");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        assert_eq!(std::fs::metadata(&file).unwrap().permissions().mode() & 0o777, 0o600);
    }
    // Even on loopback, what shows the source or the knowledge base needs the token.
    assert_eq!(get(&server.url, "/api/frames/0/detections").0, 401);
    assert_eq!(
        get_with(&server.url, "/api/frames/0/detections", &token_header(&file)).0,
        200
    );
    assert_eq!(get(&server.url, "/assets/../../etc/passwd").0, 404);
    assert!(kb.exists(), "the knowledge base is created");
}

#[test]
fn another_address_is_refused_without_allow_remote() {
    let setup = setup(&["--addr", "0.0.0.0:0"]);
    let kb = &setup.kb;
    let err = fails(&[&["serve"], setup.args().as_slice()].concat());
    assert!(
        err.contains("0.0.0.0:0") && err.contains("not a loopback") && err.contains("--allow-remote"),
        "{err}"
    );
    assert!(!kb.exists(), "refused before anything is opened");
}

#[test]
fn with_allow_remote_every_request_needs_the_token() {
    let setup = setup(&["--addr", "0.0.0.0:0", "--allow-remote", "--token", "tok123"]);
    let mut server = start(&setup.args());
    let mut second = String::new();
    server.stderr.read_line(&mut second).unwrap();
    assert!(second.contains("?token=tok123"), "{second}");
    let port = server.url.rsplit(':').next().unwrap().to_string();
    let local = format!("http://127.0.0.1:{port}");
    assert_eq!(get(&local, "/api/health").0, 401);
    assert_eq!(get(&local, "/").0, 401);
    assert_eq!(get(&local, "/api/health?token=nope").0, 401);
    assert_eq!(get(&local, "/api/health?token=tok123").0, 200);
}

#[test]
fn a_missing_source_is_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let kb = dir.path().join("k.db");
    let err = fails(&["serve", "--kb", s(&kb), "--addr", "127.0.0.1:0"]);
    assert!(err.contains("give a SOURCE"), "{err}");
    let err = fails(&[
        "serve",
        "--kb",
        s(&kb),
        s(&dir.path().join("nothing")),
        "--addr",
        "127.0.0.1:0",
    ]);
    assert!(err.contains("nothing"), "{err}");
}

#[test]
fn the_source_may_be_named_with_dash_dash_source() {
    let dir = tempfile::tempdir().unwrap();
    for side in ["left", "right"] {
        std::fs::create_dir(dir.path().join(side)).unwrap();
        for i in 0..3 {
            write_png(&dir.path().join(side).join(format!("{i:03}.png")), 64, 48, i + 1);
        }
    }
    let kb = dir.path().join("k.db");
    let folder = s(dir.path());
    let file = dir.path().join("token");
    let server = start(&[
        "--kb",
        s(&kb),
        "--source",
        folder,
        "--addr",
        "127.0.0.1:0",
        "--token-file",
        s(&file),
    ]);
    let auth = token_header(&file);
    let (status, body) = get_with(&server.url, "/api/source", &auth);
    assert_eq!(status, 200);
    assert!(
        body.contains(r#""kind":"left/right folder""#) && body.contains(r#""frames":3"#),
        "{body}"
    );
    assert_eq!(get_with(&server.url, "/api/frames/2/detections", &auth).0, 200);
    // Both spellings at once is clap's usage error, not a guess.
    let out = bin()
        .args(["serve", "--kb", s(&kb), folder, "--source", folder])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("--source") && err.contains("cannot be used with"), "{err}");
    // --help says so.
    let help = bin().args(["serve", "--help"]).output().unwrap();
    let help = String::from_utf8_lossy(&help.stdout);
    assert!(
        help.contains("--source <SOURCE>") && help.contains("[SOURCE]"),
        "{help}"
    );
}
