//! What acts on the plant besides its rotors and gravity (docs/robustness.md):
//! the wind through drag, pushes, and payloads taken on at set times. Each
//! plant step is cut where a push starts or ends or a payload comes on
//! board, so each piece is integrated under constant forcing and a push
//! delivers exactly F·d whatever the step.

use crate::wind::Wind;
use nalgebra::Vector3;
use shared_types::VehicleParams;
use shared_types::scenario::{FlightPlan, PlantModel, Push};

/// What acts over one piece of a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Forcing {
    /// Wind, world frame, m/s.
    pub wind_m_s: Vector3<f64>,
    /// Whether translational drag acts: always in the full plant; in the
    /// thesis plant only when some wind or drag is set, so that without
    /// them it stays eq. 3.42.
    pub drag: bool,
    /// Push force, world frame, N.
    pub force_n: Vector3<f64>,
    /// Push torque, body frame, N·m.
    pub torque_nm: Vector3<f64>,
}

/// A piece of a plant step: its length, forcing, and how many boarding
/// times have passed.
#[derive(Debug, Clone, Copy)]
pub(super) struct Piece {
    pub dt_s: f64,
    pub forcing: Forcing,
    pub payloads: usize,
}

#[derive(Debug, Clone)]
pub(super) struct Disturbances {
    wind: Wind,
    drag: bool,
    pushes: Vec<Push>,
    /// When payloads come on board, in time order, and the plant's vehicle
    /// with the payloads of the first n of those times on board (n = 0:
    /// none).
    boarding_s: Vec<f64>,
    vehicles: Vec<VehicleParams>,
    /// Index of the next plant step.
    step: u64,
    /// The current step's pieces and where they are cut.
    pieces: Vec<Piece>,
    cuts: Vec<f64>,
}

impl Disturbances {
    /// `None` when the flight has none: the plant then integrates exactly
    /// as without this module.
    pub fn for_flight(plan: &FlightPlan) -> Option<Self> {
        let aero = plan.wind.is_set() || plan.plant_vehicle().has_translational_drag();
        let m = &plan.mismatch;
        if !aero && plan.pushes.is_empty() && m.payloads.is_empty() {
            return None;
        }
        let mut boarding_s: Vec<f64> = m.payloads.iter().map(|p| p.at_s).collect();
        boarding_s.sort_by(f64::total_cmp);
        boarding_s.dedup();
        let before = std::iter::once(m.apply(&plan.vehicle));
        let after = boarding_s.iter().map(|&t| m.vehicle_at(&plan.vehicle, t));
        Some(Self {
            wind: Wind::for_flight(plan),
            drag: aero || plan.plant.model == PlantModel::Full,
            pushes: plan.pushes.clone(),
            vehicles: before.chain(after).collect(),
            boarding_s,
            step: 0,
            pieces: Vec::new(),
            cuts: Vec::new(),
        })
    }

    /// The plant's vehicle once the payloads of the first `n` boarding
    /// times are on board.
    pub fn vehicle(&self, n: usize) -> &VehicleParams {
        &self.vehicles[n]
    }

    /// The pieces of the current step ([`Disturbances::next_step`]).
    pub fn pieces(&self) -> &[Piece] {
        &self.pieces
    }

    /// Cuts the next plant step, of length `h`, into its pieces.
    pub fn next_step(&mut self, h: f64) {
        let t0 = self.step as f64 * h;
        self.step += 1;
        let wind_m_s = Vector3::from(self.wind.next().expect("the wind never ends"));
        let inside = |t: f64| t > t0 && t < t0 + h;
        let push_ends = self
            .pushes
            .iter()
            .flat_map(|p| [p.at_s, p.at_s + p.duration_s]);
        let boarding = self.boarding_s.iter().copied();
        self.cuts.clear();
        self.cuts.push(t0);
        self.cuts
            .extend(push_ends.chain(boarding).filter(|t| inside(*t)));
        self.cuts.push(t0 + h);
        self.cuts.sort_by(f64::total_cmp);
        self.pieces.clear();
        for w in self.cuts.windows(2) {
            let mid = 0.5 * (w[0] + w[1]);
            let mut forcing = Forcing {
                wind_m_s,
                drag: self.drag,
                force_n: Vector3::zeros(),
                torque_nm: Vector3::zeros(),
            };
            for p in self.pushes.iter().filter(|p| p.acts_at(mid)) {
                forcing.force_n += Vector3::from(p.force_n);
                forcing.torque_nm += Vector3::from(p.torque_nm);
            }
            self.pieces.push(Piece {
                dt_s: w[1] - w[0],
                forcing,
                payloads: self.boarding_s.iter().filter(|t| **t <= mid).count(),
            });
        }
    }
}

/// F_d = −K_t·v_a − K_q·|v_a|·v_a on the air-relative velocity v_a
/// (docs/robustness.md, 'Wind through drag'); the quadratic part only when
/// set, so a linear drag is computed as before it existed.
pub(super) fn drag_force(p: &VehicleParams, v_air: Vector3<f64>) -> Vector3<f64> {
    let linear = -Vector3::from(p.drag_force_n_s_m).component_mul(&v_air);
    if p.drag_quadratic_n_s2_m2 == [0.0; 3] {
        return linear;
    }
    linear - Vector3::from(p.drag_quadratic_n_s2_m2).component_mul(&v_air) * v_air.norm()
}
