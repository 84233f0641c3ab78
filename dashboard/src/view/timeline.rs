//! What happened along a flight's time axis: the run's events for it
//! (`metrics.json`) and the handovers its telemetry shows by itself, so that
//! a live flight, whose events are not written yet, shows them too.

use crate::model::Flight;
use crate::model::quantities::controller_segments;
use shared_types::ControllerKind;
use shared_types::outputs::EventRecord;

/// A point in time worth a marker.
#[derive(Debug, Clone, PartialEq)]
pub enum TimeMark {
    /// An event of the run by its kind ("swap", "kill", …), not "fallback".
    Event { t_s: f64, kind: String },
    /// The first tick `controller` flew after another one.
    Handover { t_s: f64, controller: String },
}

impl TimeMark {
    pub fn t_s(&self) -> f64 {
        match self {
            TimeMark::Event { t_s, .. } | TimeMark::Handover { t_s, .. } => *t_s,
        }
    }
}

#[derive(Debug, Clone, Default, PartialEq)]
pub struct Timeline {
    /// In time order.
    pub marks: Vec<TimeMark>,
    /// Fallback episodes, first to last tick, s.
    pub fallback_s: Vec<(f64, f64)>,
}

/// The flight's events and handovers; fallback episodes from its events, or
/// while none are recorded, from the ticks the fallback flew.
pub fn timeline(events: &[EventRecord], flight: &Flight) -> Timeline {
    let own = events.iter().filter(|e| e.flight == flight.name);
    let mut marks: Vec<TimeMark> = own
        .clone()
        .filter(|e| e.kind != "fallback")
        .map(|e| TimeMark::Event {
            t_s: e.at_s,
            kind: e.kind.clone(),
        })
        .collect();
    let mut fallback_s: Vec<(f64, f64)> = own
        .filter(|e| e.kind == "fallback")
        .map(|e| (e.at_s, e.until_s.unwrap_or(e.at_s)))
        .collect();
    let rows = &flight.rows;
    let segments = controller_segments(rows);
    for (controller, range) in segments.iter().skip(1) {
        marks.push(TimeMark::Handover {
            t_s: rows[range.start].t_s,
            controller: controller.to_string(),
        });
    }
    if fallback_s.is_empty() {
        fallback_s = segments
            .iter()
            .filter(|(c, _)| ControllerKind::from_name(c) == Some(ControllerKind::FallbackPd))
            .map(|(_, r)| (rows[r.start].t_s, rows[r.end - 1].t_s))
            .collect();
    }
    marks.sort_by(|a, b| a.t_s().total_cmp(&b.t_s()));
    Timeline { marks, fallback_s }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{FlightKey, FlightKind};
    use shared_types::outputs::TelemetryRow;

    fn flight(controllers: &[&str]) -> Flight {
        let name = "swap/circle/lmpc";
        Flight {
            name: name.into(),
            key: FlightKey::parse(name).unwrap(),
            kind: FlightKind::Tracking,
            rows: controllers
                .iter()
                .enumerate()
                .map(|(i, c)| TelemetryRow {
                    t_s: 0.01 * i as f64,
                    controller: c.to_string(),
                    ..Default::default()
                })
                .collect(),
        }
    }

    fn event(flight: &str, at_s: f64, kind: &str, until_s: Option<f64>) -> EventRecord {
        EventRecord {
            flight: flight.into(),
            at_s,
            kind: kind.into(),
            until_s,
            ..Default::default()
        }
    }

    #[test]
    fn live_rows_alone_give_handovers_and_the_fallback_episode() {
        let f = flight(&["lmpc", "lmpc", "fallback-pd", "fallback-pd", "nmpc"]);
        let t = timeline(&[], &f);
        assert_eq!(
            t.marks,
            vec![
                TimeMark::Handover {
                    t_s: 0.02,
                    controller: "fallback-pd".into()
                },
                TimeMark::Handover {
                    t_s: 0.04,
                    controller: "nmpc".into()
                },
            ]
        );
        assert_eq!(t.fallback_s, vec![(0.02, 0.03)]);
    }

    #[test]
    fn recorded_events_of_the_flight_come_in_time_order() {
        let f = flight(&["lmpc", "lmpc", "lmpc", "nmpc"]);
        let events = [
            event("swap/circle/lmpc", 0.025, "kill", None),
            event("other/circle/lmpc", 0.0, "crash", None),
            event("swap/circle/lmpc", 0.01, "swap", None),
            event("swap/circle/lmpc", 0.025, "fallback", Some(0.05)),
        ];
        let t = timeline(&events, &f);
        let kinds: Vec<String> = t
            .marks
            .iter()
            .map(|m| match m {
                TimeMark::Event { kind, .. } => kind.clone(),
                TimeMark::Handover { controller, .. } => format!("→{controller}"),
            })
            .collect();
        assert_eq!(kinds, ["swap", "kill", "→nmpc"]);
        // The recorded episode, not one derived from the rows (none flew it here).
        assert_eq!(t.fallback_s, vec![(0.025, 0.05)]);
    }
}
