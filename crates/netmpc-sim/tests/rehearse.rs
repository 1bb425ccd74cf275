//! `ControllerRole::rehearse` (the UDP controller node's cache warm-up before each
//! deadline) changes nothing: a controller that rehearses every sample sends the same
//! bytes and reports the same as one that does not.
use netmpc_design::artifact::DesignArtifact;
use netmpc_sim::ncs_roles::{ncs_scheme, NcsOptions};
use netmpc_sim::run::boundary_point;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

#[test]
fn rehearsal_leaves_every_command_and_report_unchanged() {
    let a = DesignArtifact::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/kothare.json"),
    )
    .unwrap();
    for opts in [NcsOptions::default(), NcsOptions::paper()] {
        let mut plain = ncs_scheme(&a, opts).unwrap();
        let mut warm = ncs_scheme(&a, opts).unwrap();
        let mut rng = StdRng::seed_from_u64(11);
        let (mut meas, mut o1, mut o2) = (Vec::new(), Vec::new(), Vec::new());
        let mut socp_steps = 0;
        for t in 0..300u64 {
            // Measurements in and beyond the sets; every fourth sample brings none, so
            // that the hold and aged-measurement branches are rehearsed too.
            let mut arrived = Vec::new();
            if t % 4 != 3 {
                let fam = if rng.random::<bool>() { &a.dd } else { &a.iod };
                let p = &fam.sets[rng.random_range(0..fam.sets.len())];
                let x = boundary_point(p, rng.random_range(0.1..1.3), &mut rng);
                plain.sensor.measure(t, &x, &mut meas);
                arrived.push(meas.clone());
            }
            warm.controller.rehearse(t);
            let mut r1 = plain.controller.step(t, &arrived, &mut o1);
            let mut r2 = warm.controller.step(t, &arrived, &mut o2);
            // Everything but the role's own timing.
            (r1.solve_ns, r2.solve_ns) = (0, 0);
            assert_eq!(o1, o2, "t = {t}: command bytes differ");
            assert_eq!(r1, r2, "t = {t}: reports differ");
            socp_steps += r1.index.is_some_and(|i| i > 0) as u32;
        }
        assert!(
            socp_steps > 20,
            "only {socp_steps} steps from a set T_i, i > 0"
        );
    }
}
