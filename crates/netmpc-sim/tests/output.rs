//! `trace.csv` header exactness and row format, and `summary.json` fields.
use netmpc_sim::engine::StepRecord;
use netmpc_sim::output::{trace_header, Summary, TraceWriter};
use netmpc_sim::roles::{ActuatorReport, ControllerReport};
use std::sync::{Arc, Mutex};

#[test]
fn header_is_exact() {
    assert_eq!(
        trace_header(5, 2),
        "k,t,x0,x1,x2,x3,x4,u0,u1,tau_sc,tau_ca,data_loss,feedback_loss,family,set_index,branch,certified,solve_ns,tx_bits"
    );
    assert_eq!(
        trace_header(1, 1),
        "k,t,x0,u0,tau_sc,tau_ca,data_loss,feedback_loss,family,set_index,branch,certified,solve_ns,tx_bits"
    );
}

struct Sink(Arc<Mutex<Vec<u8>>>);
impl std::io::Write for Sink {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0.lock().unwrap().extend_from_slice(b);
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

#[test]
fn rows_follow_the_header() {
    let buf = Arc::new(Mutex::new(Vec::new()));
    let mut w = TraceWriter::new(Box::new(Sink(buf.clone())), 2, 1, 0.01).unwrap();
    let c = ControllerReport {
        branch: "1.1.3.2b",
        family: Some("dd"),
        index: Some(7),
        certified: true,
        solve_ns: 1234,
        ..Default::default()
    };
    let none = ControllerReport {
        branch: "1.2.idle",
        ..Default::default()
    };
    let a = ActuatorReport::default();
    for (t, rep) in [(0u64, &c), (1, &none), (15, &none)] {
        w.write(&StepRecord {
            t,
            time: t as f64 * 0.01,
            x: &[0.5, -0.25],
            u: &[0.125],
            tau_sc: 3,
            tau_ca: -1,
            data_loss: false,
            feedback_loss: true,
            controller: rep,
            actuator: &a,
            controller_ns: 99,
            tx_bits: 96,
            sc_bits: 224,
            escaped: false,
            input_ratio: 0.1,
            pldi_valid: None,
        })
        .unwrap();
    }
    w.flush().unwrap();
    drop(w);
    let text = String::from_utf8(buf.lock().unwrap().clone()).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], trace_header(2, 1));
    // No sentinels: the age before the first packet and the missing set are empty.
    assert_eq!(
        lines[1],
        "0,0,0.5,-0.25,0.125,3,,0,1,dd,7,1.1.3.2b,1,1234,96"
    );
    assert_eq!(
        lines[2],
        "1,0.01,0.5,-0.25,0.125,3,,0,1,none,,1.2.idle,0,0,96"
    );
    // t = k T_c exactly: 15 * 0.01 is 0.15, not 0.15000000000000002.
    assert!(lines[3].starts_with("15,0.15,"), "{}", lines[3]);
    for l in &lines {
        assert_eq!(l.split(',').count(), lines[0].split(',').count());
    }
}

#[test]
fn summary_has_the_documented_fields() {
    let s = Summary {
        pldi_validity_violations: Some(0),
        ..Default::default()
    };
    let v = serde_json::to_value(&s).unwrap();
    for k in [
        "steps",
        "input_violations",
        "max_input_ratio",
        "escapes",
        "uncertified_steps",
        "data_loss_steps",
        "feedback_loss_steps",
        "iae",
        "ise",
        "final_index",
        "controller_step_ns",
        "bits_per_step",
        "pldi_validity_violations",
    ] {
        assert!(v.get(k).is_some(), "missing {k}");
    }
    for k in ["p50", "p99", "max"] {
        assert!(
            v["controller_step_ns"].get(k).is_some(),
            "missing controller_step_ns.{k}"
        );
    }
    let back: Summary = serde_json::from_value(v).unwrap();
    assert_eq!(back, s);
}

#[test]
fn decimal_time_has_no_float_noise() {
    use netmpc_sim::output::decimal_time;
    assert_eq!(format!("{}", 3.0 * 0.05), "0.15000000000000002");
    assert_eq!(decimal_time(3, 0.05), "0.15");
    assert_eq!(decimal_time(0, 0.01), "0");
    assert_eq!(decimal_time(100, 0.01), "1");
    assert_eq!(decimal_time(7, 0.1), "0.7");
    assert_eq!(decimal_time(123_456_789, 0.001), "123456.789");
    assert_eq!(decimal_time(3, 2.5), "7.5");
    assert_eq!(decimal_time(2, 1e-7), "0.0000002");
    assert_eq!(decimal_time(4, 250.0), "1000");
    // Every value parses back to the nearest double of k * T (an exact decimal).
    for k in [1u64, 3, 17, 999, 1_000_001] {
        for tc in [0.01, 0.05, 0.1, 0.003, 1.0 / 3.0] {
            let v: f64 = decimal_time(k, tc).parse().unwrap();
            assert!(
                (v - k as f64 * tc).abs() <= 1e-12 * (k as f64 * tc).max(1.0),
                "{k} {tc}"
            );
        }
    }
}
