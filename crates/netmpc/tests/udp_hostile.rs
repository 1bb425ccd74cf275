//! Hostile datagrams from a third socket at a running plant node: wrong key, replays of
//! old captured packets, in-window copies, truncated packets, random bytes and packets
//! of the wrong kind. All are rejected (or dropped as duplicates) and counted by reason,
//! none is applied, and the node runs to completion.
#[path = "udp_common.rs"]
mod common;
use common::*;
use netmpc_core::codec::{
    decode_full, encode_command, encode_measurement, Command, EncodeOptions, Expect, Measurement,
    Packet,
};
use netmpc_net::mac::{Blake3Mac, Key, DOMAIN_CONTROL};
use std::net::UdpSocket;
use std::time::Duration;

fn command(auth: &Blake3Mac, t: u32, u: f64) -> Vec<u8> {
    let c = Command::<f64, 1>::new(t, &[u]).unwrap();
    let mut b = vec![0u8; 64];
    let n = encode_command(&c, &EncodeOptions::default().seq(Some(t)), auth, &mut b).unwrap();
    b.truncate(n);
    b
}

#[test]
fn hostile_datagrams_are_rejected_counted_and_never_applied() {
    let dir = tmp("hostile");
    let design = small_design(&dir);
    let key = Key([0x5a; 32]);
    let key_path = dir.join("key");
    key.save(&key_path).unwrap();
    let good = Blake3Mac::for_domain(&key, DOMAIN_CONTROL);
    let wrong = Blake3Mac::for_domain(&Key([0xa5; 32]), DOMAIN_CONTROL);

    let ctl = UdpSocket::bind("127.0.0.1:0").unwrap();
    ctl.set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    let evil = UdpSocket::bind("127.0.0.1:0").unwrap();
    let ready = dir.join("plant.ready");
    let mut child = std::process::Command::new(BIN)
        .args(["node", "plant", "--listen", "127.0.0.1:0", "--speed", "5"])
        .args(["--preroll", "0.3", "--hold-limit", "100000", "--key"])
        .arg(&key_path)
        .arg("--design")
        .arg(&design)
        .arg("--scenario")
        .arg(fixture("small-scenario.toml"))
        .arg("--controller")
        .arg(ctl.local_addr().unwrap().to_string())
        .arg("--out")
        .arg(dir.join("plant"))
        .arg("--ready-file")
        .arg(&ready)
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    let plant: std::net::SocketAddr = loop {
        if let Ok(t) = std::fs::read_to_string(&ready) {
            let v: serde_json::Value = serde_json::from_str(&t).unwrap();
            break v["addr"].as_str().unwrap().parse().unwrap();
        }
        assert!(t0.elapsed() < Duration::from_secs(30), "plant not ready");
        std::thread::sleep(Duration::from_millis(10));
    };

    let (mut wrong_key, mut old, mut copies, mut truncated, mut random, mut kind) =
        (0u64, 0u64, 0u64, 0u64, 0u64, 0u64);
    let mut captured: Vec<Vec<u8>> = Vec::new();
    let mut rng = 0x1234_5678_9abc_def0u64;
    let mut next = || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        rng
    };
    let mut buf = [0u8; 256];
    let mut last = 0u32;
    while t0.elapsed() < Duration::from_secs(30) {
        let Ok((n, _)) = ctl.recv_from(&mut buf) else {
            if child.try_wait().unwrap().is_some() {
                break;
            }
            continue;
        };
        let Ok((_, Packet::Measurement(m))) =
            decode_full::<f64, 2, 1, _>(&buf[..n], &Expect::measurement(2), &good)
        else {
            continue;
        };
        let t = m.stamp;
        last = t;
        // The legitimate controller: +0.3 before sample 250, -0.3 from then on.
        let u = if t < 250 { 0.3 } else { -0.3 };
        let legit = command(&good, t, u);
        ctl.send_to(&legit, plant).unwrap();
        captured.push(legit.clone());
        if (300..500).contains(&t) {
            // Wrong key, inadmissible value: would show as an input violation.
            evil.send_to(&command(&wrong, t, 0.9), plant).unwrap();
            wrong_key += 1;
            // Replay of a packet captured more than the window (128 samples) ago.
            evil.send_to(&captured[(t - 200) as usize], plant).unwrap();
            old += 1;
            // A copy of the packet just sent: inside the window, dropped as duplicate.
            if t % 10 == 0 {
                evil.send_to(&legit, plant).unwrap();
                copies += 1;
            }
            // Truncated.
            let cut = (next() as usize) % legit.len();
            evil.send_to(&legit[..cut], plant).unwrap();
            truncated += 1;
            // Random bytes (first nibble never the codec magic 0xA, never the sync "N").
            let len = 1 + (next() as usize) % 64;
            let mut junk: Vec<u8> = (0..len).map(|_| next() as u8).collect();
            if junk[0] >> 4 == 0xA || junk[0] == b'N' {
                junk[0] = 0x17;
            }
            evil.send_to(&junk, plant).unwrap();
            random += 1;
            // Authentic but the wrong kind (a measurement sent to the actuator).
            let meas = Measurement::<f64, 2>::new(t, &[0.0, 0.0]).unwrap();
            let mut mb = vec![0u8; 64];
            let k = encode_measurement(&meas, &EncodeOptions::default(), &good, &mut mb).unwrap();
            evil.send_to(&mb[..k], plant).unwrap();
            kind += 1;
        }
    }
    let st = child.wait().unwrap();
    assert!(st.success(), "the plant node failed: {st}");
    assert!(last >= 590, "the plant stopped early at sample {last}");
    assert_eq!(wrong_key, 200);

    let c = json(&dir.join("plant/counters-plant.json"));
    let get = |k: &str| c[k].as_u64().unwrap_or(0);
    assert_eq!(get("rejected_bad_mac"), wrong_key);
    assert_eq!(get("rejected_replay"), old);
    assert_eq!(get("duplicate"), copies);
    assert_eq!(get("rejected_malformed"), truncated + random);
    assert_eq!(get("rejected_wrong_kind"), kind);

    // None applied: u is -0.3 from shortly after sample 250 to the end (0.9 and the
    // replayed +0.3 never appear), and no input violation.
    let rows = trace(&dir.join("plant/trace.csv"));
    assert!(rows.len() >= 590);
    for r in &rows {
        let t: f64 = r["t"].parse().unwrap();
        let u: f64 = r["u0"].parse().unwrap();
        assert!(u.abs() <= 0.3 + 1e-6, "t = {t}: u = {u}");
        if t >= 2.6 {
            assert!((u + 0.3).abs() < 1e-6, "t = {t}: u = {u}");
        }
    }
    let s = json(&dir.join("plant/summary.json"));
    assert_eq!(s["input_violations"], 0);
    let _ = std::fs::remove_dir_all(&dir);
}
