//! Structural checks of the scalar fields of a design (part of the `structure` check):
//! sampling time, network constants, delay bounds, and the dimensions of the matrices that
//! `DesignArtifact::check_structure` does not cover. A failure here means the design
//! cannot be used at all (no certificate would mean anything), so `load_verified`
//! refuses it even under `--unverified`.
use crate::artifact::{DesignArtifact, FamilyId};
use crate::matrix::Mat;

/// `Err` names the field and the reason.
pub fn check_scalars(a: &DesignArtifact) -> Result<(), String> {
    let md = &a.model;
    crate::model::check_sampling_time(md.sampling_time)
        .map_err(|e| format!("model.sampling_time = {e}"))?;
    let net = &md.network;
    if net.mati < 2 {
        return Err(format!(
            "model.network.mati = {} must be >= 2: tau_max >= 1 and (24) 2 tau_max <= mati",
            net.mati
        ));
    }
    if net.tau_c_max >= net.mati {
        return Err(format!(
            "model.network.tau_c_max = {} must be below mati = {} (a command older than mati is never used)",
            net.tau_c_max, net.mati
        ));
    }
    if a.tau_max > net.mati {
        return Err(format!(
            "tau_max = {} must not exceed mati = {}",
            a.tau_max, net.mati
        ));
    }
    let n = md.vertices[0].phi.nrows();
    for id in [FamilyId::Dd, FamilyId::Iod] {
        let f = a.family(id);
        let name = id.as_str();
        if f.delay_bound >= net.mati {
            return Err(format!(
                "{name}.delay_bound = {} must be below mati = {}",
                f.delay_bound, net.mati
            ));
        }
        if f.certified_delay_margin > f.delay_bound {
            return Err(format!(
                "{name}.certified_delay_margin = {} exceeds {name}.delay_bound = {}",
                f.certified_delay_margin, f.delay_bound
            ));
        }
        if f.terminal.delay >= net.mati {
            return Err(format!(
                "{name}.terminal.delay = {} must be below mati = {}",
                f.terminal.delay, net.mati
            ));
        }
        if !f.synthesis_margin.is_finite() || f.synthesis_margin < 0.0 {
            return Err(format!(
                "{name}.synthesis_margin = {} must be finite and >= 0",
                f.synthesis_margin
            ));
        }
        if let Some(d) = &f.increment_shape {
            square(d, n, &format!("{name}.increment_shape"))?;
        }
        let t = &f.terminal;
        for (m, what) in [(&t.lk_p, "lk_p"), (&t.lk_s, "lk_s"), (&t.lk_r, "lk_r")] {
            if let Some(m) = m {
                square(m, n, &format!("{name}.terminal.{what}"))?;
            }
        }
        if let Some(e) = t.eps {
            if !e.is_finite() {
                return Err(format!("{name}.terminal.eps = {e} is not finite"));
            }
        }
    }
    Ok(())
}

fn square(m: &Mat, n: usize, what: &str) -> Result<(), String> {
    if m.nrows() != n || m.ncols() != n {
        return Err(format!(
            "{what} is {}x{}, expected {n}x{n}",
            m.nrows(),
            m.ncols()
        ));
    }
    if m.iter().any(|v| !v.is_finite()) {
        return Err(format!("{what} holds a non-finite number"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::certify::analytic::analytic_design;
    use crate::certify::{certify, CertifySettings};

    fn structure_error(edit: impl Fn(&mut DesignArtifact)) -> String {
        let mut a = analytic_design(3);
        edit(&mut a);
        let r = certify(&a, &CertifySettings::default().with_samples(10));
        let c = r.get("structure").expect("a structure check");
        assert!(!c.holds());
        c.detail.clone()
    }

    #[test]
    fn analytic_design_passes() {
        assert_eq!(check_scalars(&analytic_design(3)), Ok(()));
    }

    #[test]
    fn bad_scalars_are_structure_failures() {
        let e = structure_error(|a| a.model.sampling_time = -0.1);
        assert!(e.contains("sampling_time = -0.1"), "{e}");
        let e = structure_error(|a| a.model.sampling_time = 0.0);
        assert!(e.contains("sampling_time"), "{e}");
        let e = structure_error(|a| a.model.sampling_time = f64::NAN);
        assert!(e.contains("sampling_time"), "{e}");
        // absurd but positive: `duration / T_c` would overflow the step count
        let e = structure_error(|a| a.model.sampling_time = 1e-300);
        assert!(e.contains("sampling_time = 1e-300 s is outside"), "{e}");
        let e = structure_error(|a| a.model.sampling_time = 5e-10);
        assert!(e.contains("sampling_time = 5e-10 s is outside"), "{e}");
        let e = structure_error(|a| a.model.sampling_time = 2e6);
        assert!(e.contains("sampling_time = 2e6 s is outside"), "{e}");
        for ok in [
            crate::model::SAMPLING_TIME_MIN,
            1.0,
            crate::model::SAMPLING_TIME_MAX,
        ] {
            let mut a = analytic_design(3);
            a.model.sampling_time = ok;
            assert_eq!(check_scalars(&a), Ok(()), "T_c = {ok}");
        }
        let e = structure_error(|a| a.tau_max = 1000);
        assert!(e.contains("tau_max = 1000"), "{e}");
        let e = structure_error(|a| a.model.network.mati = 1);
        assert!(e.contains("mati = 1"), "{e}");
        let e = structure_error(|a| a.model.network.tau_c_max = 7);
        assert!(e.contains("tau_c_max = 7"), "{e}");
        let e = structure_error(|a| a.dd.certified_delay_margin = a.dd.delay_bound + 1);
        assert!(e.contains("certified_delay_margin"), "{e}");
        let e = structure_error(|a| a.dd.increment_shape = Some(Mat::identity(3, 3)));
        assert!(e.contains("increment_shape is 3x3"), "{e}");
        let e = structure_error(|a| a.iod.synthesis_margin = -1.0);
        assert!(e.contains("synthesis_margin"), "{e}");
    }

    /// A one-input ball is the interval [-r, r]: its increment containment is
    /// enumerated exactly (certified), not sampled.
    #[test]
    fn one_dimensional_ball_increment_is_certified() {
        let mut a = analytic_design(3);
        a.model.input = crate::model::InputSet::Ball { u_radius: 1.0 };
        let r = certify(&a, &CertifySettings::default().with_samples(10));
        let c = r.get("dd.increment.contains").expect("claim");
        assert_eq!(
            c.status,
            crate::artifact::ClaimStatus::Certified,
            "{}",
            c.detail
        );
        let d = r.get("dd.delay_robust").expect("claim");
        assert_eq!(
            d.status,
            crate::artifact::ClaimStatus::Certified,
            "{}",
            d.detail
        );
    }
}
