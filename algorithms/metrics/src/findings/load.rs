//! The thesis's conclusion on computational load (docs/thesis.md,
//! 'Conclusions'): FBL+LMPC "may be preferable" for its considerably lower
//! load, and NMPC in real time on conventional hardware "is very hard" —
//! set against each controller's measured compute per tick as a share of
//! its sample time.

use shared_types::ControllerKind;
use shared_types::outputs::RunMetrics;

/// The attitude-controller service's compute per tick, over the flights a
/// controller started.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerLoad {
    pub controller: ControllerKind,
    pub flights: usize,
    /// The shortest sample time it flew at, s: the tightest deadline.
    pub ts_s: f64,
    /// Median over its flights of each flight's median, µs.
    pub median_us: f64,
    /// The largest of its flights' p99, µs.
    pub p99_us: f64,
    /// `p99_us` over the sample time at which that p99 was measured.
    pub p99_share: f64,
}

/// One per MPC that flew, in [`ControllerKind::MPC`] order.
pub fn load(m: &RunMetrics) -> Vec<ControllerLoad> {
    // (controller, sample time) of every flight, by name.
    let flights = m
        .tracking
        .iter()
        .map(|t| (t.flight.as_str(), t.controller.as_str(), t.ts_s))
        .chain(
            m.attitude
                .iter()
                .map(|a| (a.flight.as_str(), a.controller.as_str(), a.ts_s)),
        );
    let mut per: Vec<(ControllerKind, f64, f64, f64)> = Vec::new();
    for (flight, controller, ts_s) in flights {
        let Some(kind) = ControllerKind::from_name(controller) else {
            continue;
        };
        let compute = m
            .services
            .iter()
            .find(|s| s.flight == flight)
            .and_then(|s| s.services.get("attitude-mpc"));
        if let Some(c) = compute.filter(|_| ts_s > 0.0) {
            per.push((kind, ts_s, c.compute_us.median, c.compute_us.p99));
        }
    }
    ControllerKind::MPC
        .into_iter()
        .filter_map(|kind| {
            let mine: Vec<_> = per.iter().filter(|p| p.0 == kind).collect();
            let worst = mine.iter().max_by(|a, b| a.3.total_cmp(&b.3))?;
            let medians: Vec<f64> = mine.iter().map(|p| p.2).collect();
            Some(ControllerLoad {
                controller: kind,
                flights: mine.len(),
                ts_s: mine.iter().map(|p| p.1).fold(f64::INFINITY, f64::min),
                median_us: crate::percentiles(&medians).median,
                p99_us: worst.3,
                p99_share: worst.3 / (worst.1 * 1e6),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::outputs::{FlightServices, ServiceMetrics, TrackingMetrics};

    fn flight(
        name: &str,
        controller: &str,
        median: f64,
        p99: f64,
    ) -> (TrackingMetrics, FlightServices) {
        let t = TrackingMetrics {
            flight: name.into(),
            controller: controller.into(),
            ts_s: 0.01,
            ..Default::default()
        };
        let mut s = FlightServices {
            flight: name.into(),
            ..Default::default()
        };
        let mut mpc = ServiceMetrics::default();
        mpc.compute_us.median = median;
        mpc.compute_us.p99 = p99;
        s.services.insert("attitude-mpc".into(), mpc);
        (t, s)
    }

    #[test]
    fn each_mpc_gets_its_median_and_worst_p99_against_its_deadline() {
        let mut m = RunMetrics::default();
        for (n, c, med, p99) in [
            ("a/lmpc", "lmpc", 2.0, 5.0),
            ("b/lmpc", "lmpc", 4.0, 9.0),
            ("a/nmpc", "nmpc", 20.0, 100.0),
            ("a/fallback", "fallback-pd", 1.0, 1.0),
        ] {
            let (t, s) = flight(n, c, med, p99);
            m.tracking.push(t);
            m.services.push(s);
        }
        let l = load(&m);
        assert_eq!(l.len(), 2, "MPCs only: {l:?}");
        assert_eq!((l[0].controller, l[0].flights), (ControllerKind::Lmpc, 2));
        assert_eq!(l[0].p99_us, 9.0);
        assert!((l[0].median_us - 3.0).abs() < 1e-12);
        assert!((l[1].p99_share - 100.0 / 10_000.0).abs() < 1e-12);
    }
}
