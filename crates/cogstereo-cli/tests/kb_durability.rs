//! Durability of `cogstereo learn`, process against process:
//! - a learn killed with SIGKILL at a random point leaves every earlier session intact and no
//!   partial session;
//! - two learns of different labels into one file at the same moment both succeed.
//!
//! To land kills inside the transaction, the learns run with the test hook
//! `COGSTEREO_TEST_LEARN_PAUSE_MS` (see `commands/learn.rs`): it sleeps after each sample row is
//! written, inside the transaction, and prints a marker on stderr when the transaction has begun.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod kb_support;

use cogstereo_store::KnowledgeBase;
use kb_support::{export, images, learn, s, Rng};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

const PAUSE_ENV: &str = "COGSTEREO_TEST_LEARN_PAUSE_MS";
const PAUSE_MARKER: &str = "cogstereo-test: inside the learn transaction";
/// Sleep after each sample row, inside the transaction.
const PAUSE_MS: u64 = 20;
/// Samples of each killed session: the transaction lasts about SAMPLES x PAUSE_MS.
const SAMPLES: u32 = 8;
const KILLS: u32 = 10;

fn spawn_learn(kb: &Path, label: &str, imgs: &[PathBuf], pause_ms: u64) -> Child {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_cogstereo"));
    cmd.args(["learn", "--kb", s(kb), "--label", label])
        .args(imgs.iter().map(|p| s(p)))
        .env(PAUSE_ENV, pause_ms.to_string())
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    cmd.spawn().expect("cannot start cogstereo learn")
}

/// Forwards the child's stderr lines; the receiver learns when the marker appears.
fn watch_stderr(child: &mut Child) -> mpsc::Receiver<String> {
    let (tx, rx) = mpsc::channel();
    let stderr = child.stderr.take().expect("stderr is piped");
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    rx
}

fn seed() -> u64 {
    match std::env::var("KB_KILL_SEED") {
        Ok(s) => s.parse().expect("KB_KILL_SEED is a number"),
        Err(_) => std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos() as u64)
            .unwrap_or(1),
    }
}

#[test]
fn sigkill_mid_learn_leaves_earlier_sessions_and_no_partial_one() {
    let dir = tempfile::tempdir().unwrap();
    let kb = dir.path().join("kb.db");
    let early = images(dir.path(), "early", 3);
    learn(&kb, "early", &early, &[]);
    learn(&kb, "early", &early[..2], &["--negative"]);
    learn(&kb, "second", &early[1..], &[]);
    let baseline = export(&kb)["entities"].clone();
    let victims = images(dir.path(), "victim", SAMPLES);

    let seed = seed();
    eprintln!("kill points from KB_KILL_SEED={seed}");
    let mut rng = Rng(seed);
    let (mut inside, mut completed) = (0, 0);
    for i in 0..KILLS {
        let label = format!("victim {i}");
        let mut child = spawn_learn(&kb, &label, &victims, PAUSE_MS);
        let lines = watch_stderr(&mut child);
        // Even rounds kill inside the transaction, after the marker; odd rounds at a random time
        // from the start, which may land before, inside or after it.
        let marked = i % 2 == 0;
        if marked {
            let deadline = Instant::now() + Duration::from_secs(30);
            loop {
                let left = deadline.saturating_duration_since(Instant::now());
                match lines.recv_timeout(left) {
                    Ok(l) if l == PAUSE_MARKER => break,
                    Ok(_) => continue,
                    Err(e) => panic!("round {i}: no marker from learn ({e}); seed {seed}"),
                }
            }
            std::thread::sleep(Duration::from_millis(rng.below(PAUSE_MS * u64::from(SAMPLES - 2))));
        } else {
            std::thread::sleep(Duration::from_millis(rng.below(PAUSE_MS * u64::from(SAMPLES) + 300)));
        }
        child.kill().expect("cannot SIGKILL learn");
        let status = child.wait().unwrap();

        // The file opens read-write (integrity check included) and holds every earlier session.
        let store = KnowledgeBase::open(&kb).unwrap_or_else(|e| panic!("round {i}: {e}; seed {seed}"));
        drop(store);
        let now = export(&kb);
        let entities = now["entities"].as_array().unwrap();
        for e in baseline.as_array().unwrap() {
            assert!(
                entities.contains(e),
                "round {i}: an earlier session changed; seed {seed}"
            );
        }
        // The victim is absent or whole.
        let victim: Vec<_> = entities.iter().filter(|e| e["label"] == label.as_str()).collect();
        match victim.as_slice() {
            [] => {
                if marked {
                    inside += 1;
                }
            }
            [e] => {
                let sessions = e["sessions"].as_array().unwrap();
                assert_eq!(sessions.len(), 1, "round {i}; seed {seed}");
                assert_eq!(
                    sessions[0]["samples"].as_array().unwrap().len(),
                    SAMPLES as usize,
                    "round {i}"
                );
                assert_eq!(sessions[0]["node"]["samples"], SAMPLES, "round {i}");
                assert!(
                    !marked,
                    "round {i}: killed inside the transaction, yet committed ({status}); seed {seed}"
                );
                completed += 1;
            }
            _ => panic!("round {i}: the label twice; seed {seed}"),
        }
    }
    eprintln!("{inside} kills inside the transaction, {completed} learns completed before the kill");
    assert_eq!(inside, KILLS / 2, "every marked kill rolled back");
    // The file still learns.
    learn(&kb, "after", &early, &[]);
}

#[test]
fn two_processes_learn_into_one_file_at_once() {
    for round in 0..3 {
        let dir = tempfile::tempdir().unwrap();
        // A fresh file each round: both processes also race to create it.
        let kb = dir.path().join("shared.db");
        let left = images(dir.path(), "left", 4);
        let right = images(dir.path(), "right", 4);
        // Each holds its write transaction ~200 ms, so the two overlap and one waits.
        let mut a = spawn_learn(&kb, "left", &left, 50);
        let mut b = spawn_learn(&kb, "right", &right, 50);
        let (la, lb) = (watch_stderr(&mut a), watch_stderr(&mut b));
        let (sa, sb) = (a.wait().unwrap(), b.wait().unwrap());
        let errors: Vec<String> = la
            .try_iter()
            .chain(lb.try_iter())
            .filter(|l| l != PAUSE_MARKER)
            .collect();
        assert!(sa.success() && sb.success(), "round {round}: {sa} {sb}: {errors:?}");
        let store = KnowledgeBase::open_read_only(&kb).unwrap();
        let labels: Vec<(String, usize)> = store
            .stored_cognizers()
            .unwrap()
            .into_iter()
            .map(|c| (c.label, c.nodes.len()))
            .collect();
        assert_eq!(
            labels,
            [("left".to_string(), 1), ("right".to_string(), 1)],
            "round {round}"
        );
        assert_eq!(store.stats().unwrap().samples, 8);
    }
}
