//! Statistical tests of the channel models: delay bounds and distribution, Bernoulli
//! loss within a binomial confidence interval, Gilbert-Elliott burst lengths, duplicates,
//! windows, and the transport's delivery order.
use netmpc_sim::channel::{
    ChannelModel, ChannelSpec, DelayDist, DelaySpec, Link, LinkModel, LossSpec, SimChannel, Window,
};
use netmpc_sim::engine::SimTransport;
use netmpc_sim::roles::Transport;

fn spec(delay: DelayDist, hold: u32, loss: LossSpec, duplicate: f64) -> ChannelSpec {
    ChannelSpec {
        base: Link::Model(LinkModel {
            delay: DelaySpec { dist: delay, hold },
            loss,
            duplicate,
        }),
        windows: vec![],
    }
}

/// |k - n p| <= 4.5 sigma (two-sided, false alarm ~ 7e-6).
fn assert_binomial(k: u64, n: u64, p: f64, what: &str) {
    let mean = n as f64 * p;
    let sd = (n as f64 * p * (1.0 - p)).sqrt();
    assert!(
        (k as f64 - mean).abs() <= 4.5 * sd,
        "{what}: {k} of {n}, expected {mean:.1} +- {:.1}",
        4.5 * sd
    );
}

#[test]
fn uniform_delays_stay_in_bounds_and_cover_them() {
    let mut c = ChannelModel::new(
        spec(
            DelayDist::Uniform { min: 2, max: 7 },
            1,
            LossSpec::None,
            0.0,
        ),
        11,
    );
    let n = 60_000u64;
    let mut counts = [0u64; 10];
    for t in 0..n {
        let d = c.decide(t).delay.expect("no loss");
        assert!((2..=7).contains(&d), "delay {d}");
        counts[d as usize] += 1;
    }
    for (d, k) in counts.iter().enumerate().take(8).skip(2) {
        assert_binomial(*k, n, 1.0 / 6.0, &format!("delay {d}"));
    }
}

#[test]
fn discrete_delays_follow_their_weights() {
    let dist = DelayDist::Discrete {
        values: vec![0, 5, 9],
        weights: vec![1.0, 2.0, 1.0],
    };
    let mut c = ChannelModel::new(spec(dist, 1, LossSpec::None, 0.0), 5);
    let n = 40_000u64;
    let (mut k0, mut k5, mut k9) = (0, 0, 0);
    for t in 0..n {
        match c.decide(t).delay {
            Some(0) => k0 += 1,
            Some(5) => k5 += 1,
            Some(9) => k9 += 1,
            other => panic!("unexpected {other:?}"),
        }
    }
    assert_binomial(k0, n, 0.25, "0");
    assert_binomial(k5, n, 0.5, "5");
    assert_binomial(k9, n, 0.25, "9");
}

#[test]
fn bernoulli_loss_rate_within_binomial_interval() {
    for (p, seed) in [(0.05, 1u64), (0.3, 2), (0.9, 3)] {
        let mut c = ChannelModel::new(
            spec(DelayDist::Fixed(1), 1, LossSpec::Bernoulli { p }, 0.0),
            seed,
        );
        let n = 50_000u64;
        let lost = (0..n).filter(|t| c.decide(*t).delay.is_none()).count() as u64;
        assert_binomial(lost, n, p, &format!("loss p = {p}"));
    }
}

#[test]
fn gilbert_elliott_bursts_have_geometric_lengths() {
    // loss only in Bad: bursts of consecutive losses have mean 1/p_bg, and the loss rate
    // is the stationary Bad probability p_gb/(p_gb + p_bg).
    let (p_gb, p_bg) = (0.02, 0.25);
    let loss = LossSpec::GilbertElliott {
        p_gb,
        p_bg,
        loss_good: 0.0,
        loss_bad: 1.0,
    };
    let mut c = ChannelModel::new(spec(DelayDist::Fixed(0), 1, loss, 0.0), 9);
    let n = 400_000u64;
    let mut bursts = Vec::new();
    let mut run = 0u64;
    let mut lost = 0u64;
    for t in 0..n {
        if c.decide(t).delay.is_none() {
            run += 1;
            lost += 1;
        } else if run > 0 {
            bursts.push(run);
            run = 0;
        }
    }
    let mean = bursts.iter().sum::<u64>() as f64 / bursts.len() as f64;
    // Geometric(p_bg): mean 4, sd sqrt(1-p)/p = 3.46; ~ 2900 bursts: sd of mean ~ 0.064.
    assert!((mean - 1.0 / p_bg).abs() < 0.35, "mean burst {mean}");
    let rate = lost as f64 / n as f64;
    let pi_bad = p_gb / (p_gb + p_bg);
    assert!((rate - pi_bad).abs() < 0.01, "loss rate {rate} vs {pi_bad}");
    // Bursts are geometric: P(len = 1) = p_bg.
    let ones = bursts.iter().filter(|b| **b == 1).count() as u64;
    assert_binomial(ones, bursts.len() as u64, p_bg, "bursts of length 1");
}

#[test]
fn duplicates_occur_at_their_rate() {
    let mut c = ChannelModel::new(
        spec(
            DelayDist::Uniform { min: 0, max: 4 },
            1,
            LossSpec::None,
            0.2,
        ),
        4,
    );
    let n = 30_000u64;
    let dups = (0..n).filter(|t| c.decide(*t).duplicate.is_some()).count() as u64;
    assert_binomial(dups, n, 0.2, "duplicates");
}

#[test]
fn windows_apply_only_inside() {
    let spec = ChannelSpec {
        base: Link::Model(LinkModel::ideal()),
        windows: vec![Window {
            from: 100,
            until: 200,
            link: Link::Model(LinkModel {
                delay: DelaySpec {
                    dist: DelayDist::Uniform { min: 5, max: 9 },
                    hold: 1,
                },
                loss: LossSpec::Bernoulli { p: 0.5 },
                duplicate: 0.0,
            }),
        }],
    };
    let mut c = ChannelModel::new(spec, 3);
    let mut lost_inside = 0;
    for t in 0..300 {
        let f = c.decide(t);
        if (100..200).contains(&t) {
            match f.delay {
                Some(d) => assert!((5..=9).contains(&d)),
                None => lost_inside += 1,
            }
        } else {
            assert_eq!(f.delay, Some(0), "t = {t}");
        }
    }
    assert!(lost_inside > 20 && lost_inside < 80, "{lost_inside}");
}

#[test]
fn transport_delivers_by_delay_and_reorders_under_jitter() {
    let mut ch = SimChannel::new(
        spec(
            DelayDist::Uniform { min: 0, max: 5 },
            1,
            LossSpec::None,
            0.0,
        ),
        8,
    );
    let mut got: Vec<(u64, u64)> = Vec::new(); // (sent, received)
    let mut buf = Vec::new();
    for t in 0..2000u64 {
        ch.send(t, &t.to_le_bytes());
        buf.clear();
        ch.recv(t, &mut buf);
        assert_eq!(buf.len(), ch.last_delivered_sent_ticks().len());
        for (d, s) in buf.iter().zip(ch.last_delivered_sent_ticks()) {
            let sent = u64::from_le_bytes(d[..8].try_into().unwrap());
            assert_eq!(sent, *s);
            assert!(t >= sent && t - sent <= 5, "delivered after {}", t - sent);
            got.push((sent, t));
        }
    }
    // Everything sent early enough arrived exactly once.
    let mut sent: Vec<u64> = got.iter().map(|g| g.0).collect();
    sent.sort();
    sent.dedup();
    assert_eq!(sent.len(), got.len());
    assert!(sent.len() >= 1995);
    // Jitter reorders: some packet arrives after a later-sent one.
    let reordered = got.windows(2).filter(|w| w[1].0 < w[0].0).count();
    assert!(reordered > 100, "{reordered} reorderings");
    // Delay 0 is delivered in the same tick.
    let mut zero = SimChannel::new(ChannelSpec::ideal(), 1);
    zero.send(7, b"x");
    let mut b = Vec::new();
    zero.recv(7, &mut b);
    assert_eq!(b, vec![b"x".to_vec()]);
}

#[test]
fn held_delays_make_the_age_follow_the_draw() {
    // With a delay held for 50 samples the newest delivered packet's age reaches the
    // largest delays; with i.i.d. delays it almost never does.
    let age_max = |hold: u32| {
        let mut ch = SimChannel::new(
            spec(
                DelayDist::Uniform { min: 0, max: 20 },
                hold,
                LossSpec::None,
                0.0,
            ),
            2,
        );
        let mut newest: Option<u64> = None;
        let mut big = 0;
        let mut b = Vec::new();
        for t in 0..20_000u64 {
            ch.send(t, b"p");
            b.clear();
            ch.recv(t, &mut b);
            for s in ch.last_delivered_sent_ticks() {
                newest = Some(newest.map_or(*s, |o: u64| o.max(*s)));
            }
            if newest.is_some_and(|s| t - s >= 15) {
                big += 1;
            }
        }
        big
    };
    assert!(age_max(50) > 1000, "held: {}", age_max(50));
    assert!(age_max(1) < 50, "iid: {}", age_max(1));
}
