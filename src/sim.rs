//! A plant made of the model itself (no simulator): forward dynamics over dcmwalk's own CRBA,
//! NLE and Jacobians with rigid bilateral contacts at the frames the caller names, semi-implicit
//! Euler. Used by the closed-loop self-consistency tests (`tests/integration/controller_loop.rs`: not an
//! independent oracle, the controller and this plant share the rigid-body code) and to record
//! walking states for the benchmarks. Setup-class code: it allocates (dense KKT solve) and is
//! never called from the tick.
//!
//! [`ModelPlant::qdd_on_ground`] adds a ground for the feet the caller does not hold: a free
//! foot that comes down onto it becomes a rigid contact there and carries a force (so a
//! controller that waits for a measured touch-down, `control.gains.descent`, gets one), and
//! leaves it when the solve would pull on it. [`ModelPlant::qdd`] alone has no ground: its
//! contacts are exactly the frames named.

use crate::model::{FrameId, Model};
use crate::rbd::{
    crba, frame_bias_acceleration, frame_jacobian, frame_placement, frame_velocity, kinematics,
    nonlinear_effects, Data, RobotState,
};
use glam::{DQuat, DVec3};
use nalgebra::{DMatrix, DVector, SMatrix, SVector};

/// `M q̈ + h = [0; τ] + Σ J_kᵀ F_k`, `J_k q̈ = −J̇_k q̇ − k_d J_k q̇` at each contact frame.
pub struct ModelPlant<const NJ: usize, const NV: usize> {
    pub data: Data<NJ, NV>,
    /// Velocity feedback of the contact constraint [1/s] (removes the drift of a touch-down
    /// with residual velocity).
    pub k_d: f64,
    /// Contact wrenches of the last solve, world-aligned at each contact frame.
    pub last_wrenches: Vec<(FrameId, SVector<f64, 6>)>,
    /// The ground of [`Self::qdd_on_ground`] (flat at z = 0 unless set).
    pub ground: Ground,
    /// The free feet standing on the ground since they met it ([`Self::qdd_on_ground`]).
    pub on_ground: Vec<FrameId>,
}

/// The ground's height along x (m): `z0` before the first tread, each tread's `z` from its
/// `x_from` on (treads in ascending `x_from`; none: a flat floor at `z0`). A step the plan does
/// not know is one tread the plan does not have.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Ground {
    pub z0: f64,
    /// `(x_from, z)` of each tread (m).
    pub treads: Vec<(f64, f64)>,
}

impl Ground {
    /// A floor at `z` (m).
    pub fn flat(z: f64) -> Self {
        Self {
            z0: z,
            treads: Vec::new(),
        }
    }

    /// A floor at `z0` that is `z1` from `x_edge` on (m).
    pub fn step(x_edge: f64, z0: f64, z1: f64) -> Self {
        Self {
            z0,
            treads: vec![(x_edge, z1)],
        }
    }

    /// The height under `x` (m).
    pub fn height_at(&self, x: f64) -> f64 {
        self.treads
            .iter()
            .take_while(|(x_from, _)| *x_from <= x)
            .last()
            .map_or(self.z0, |(_, z)| *z)
    }
}

impl<const NJ: usize, const NV: usize> ModelPlant<NJ, NV> {
    pub fn new(model: &Model<NJ>) -> Self {
        Self {
            data: Data::new(model),
            k_d: 50.0,
            last_wrenches: Vec::new(),
            ground: Ground::flat(0.0),
            on_ground: Vec::new(),
        }
    }

    /// [`Self::qdd`] with the `held` frames rigid (the caller's, e.g. the controller's support)
    /// and the `free` ones on [`Self::ground`] where they have met it: a free frame whose origin
    /// moves down at or below the ground's height under it becomes a rigid contact from that
    /// step on (it lands: the contact's velocity feedback `k_d` stops it), and leaves the
    /// ground when the solve gives it a negative normal force (the system is then solved
    /// without it). A frame in `held` is never on the ground (`held` wins). The wrenches of
    /// [`Self::last_wrenches`] are those of the frames in contact, ground ones included.
    pub fn qdd_on_ground(
        &mut self,
        model: &Model<NJ>,
        state: &RobotState<NJ>,
        tau: &SVector<f64, NJ>,
        held: &[FrameId],
        free: &[FrameId],
    ) -> Option<SVector<f64, NV>> {
        kinematics(model, &mut self.data, state);
        self.on_ground
            .retain(|f| free.contains(f) && !held.contains(f));
        for &f in free.iter().filter(|f| !held.contains(f)) {
            let r = frame_placement(model, &self.data, f).0;
            let v_z = frame_velocity(model, &self.data, f)[2];
            if !self.on_ground.contains(&f) && r.z <= self.ground.height_at(r.x) && v_z < 0.0 {
                self.on_ground.push(f);
            }
        }
        loop {
            let mut contacts = held.to_vec();
            contacts.extend_from_slice(&self.on_ground);
            let qdd = self.qdd(model, state, tau, &contacts)?;
            let pulled = self.last_wrenches[held.len()..]
                .iter()
                .position(|(_, w)| w[2] < 0.0);
            match pulled {
                Some(k) => {
                    self.on_ground.remove(k);
                }
                None => return Some(qdd),
            }
        }
    }

    /// Generalized acceleration under joint torques `tau` with `contacts` rigid; `None` when the
    /// KKT system is singular.
    pub fn qdd(
        &mut self,
        model: &Model<NJ>,
        state: &RobotState<NJ>,
        tau: &SVector<f64, NJ>,
        contacts: &[FrameId],
    ) -> Option<SVector<f64, NV>> {
        let d = &mut self.data;
        kinematics(model, d, state);
        crba(model, d);
        let h = *nonlinear_effects(model, d);
        let n = NV + 6 * contacts.len();
        let mut kkt = DMatrix::<f64>::zeros(n, n);
        let mut rhs = DVector::<f64>::zeros(n);
        kkt.view_mut((0, 0), (NV, NV)).copy_from(&d.mass_matrix);
        for i in 0..NV {
            rhs[i] = -h[i] + if i >= 6 { tau[i - 6] } else { 0.0 };
        }
        for (k, &f) in contacts.iter().enumerate() {
            let mut j = SMatrix::<f64, 6, NV>::zeros();
            frame_jacobian(model, d, f, &mut j);
            let b = frame_bias_acceleration(model, d, f);
            let v = frame_velocity(model, d, f);
            for r in 0..6 {
                for c in 0..NV {
                    kkt[(NV + 6 * k + r, c)] = j[(r, c)];
                    kkt[(c, NV + 6 * k + r)] = -j[(r, c)];
                }
                rhs[NV + 6 * k + r] = -b[r] - self.k_d * v[r];
            }
        }
        let sol = kkt.lu().solve(&rhs)?;
        self.last_wrenches.clear();
        for (k, &f) in contacts.iter().enumerate() {
            let w = SVector::<f64, 6>::from_iterator((0..6).map(|r| sol[NV + 6 * k + r]));
            self.last_wrenches.push((f, w));
        }
        Some(SVector::<f64, NV>::from_iterator((0..NV).map(|i| sol[i])))
    }
}

/// One semi-implicit Euler step of `state` with `qdd` over `dt` (base orientation by the
/// exponential map of the world angular velocity).
pub fn integrate<const NJ: usize, const NV: usize>(
    state: &mut RobotState<NJ>,
    qdd: &SVector<f64, NV>,
    dt: f64,
) {
    let a = DVec3::new(qdd[0], qdd[1], qdd[2]);
    let alpha = DVec3::new(qdd[3], qdd[4], qdd[5]);
    state.v_base_w += dt * a;
    state.omega_base_w += dt * alpha;
    for j in 0..NJ {
        state.theta_dot[j] += dt * qdd[6 + j];
    }
    state.r_base_w += dt * state.v_base_w;
    let dq = DQuat::from_scaled_axis(state.omega_base_w * dt);
    state.quat_base_w = (dq * state.quat_base_w).normalize();
    state.theta += dt * state.theta_dot;
}
