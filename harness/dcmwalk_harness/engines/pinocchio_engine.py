"""An independent engine: Pinocchio's rigid-body dynamics (CRBA, NLE, frame Jacobians and
biases of the `pin` wheel, none of dcmwalk's own code) with rigid unilateral sole contacts on the
ground z = 0 (engine.Engine; `python -m dcmwalk_harness.pin_plant` runs it in the plant loop).

Dynamics each 1 ms tick, semi-implicit Euler (`pin.integrate`):

    M a + h = [0; τ] + J_pᵀ f_push + Σ_k J_kᵀ F_k,    J_k a + J̇_k v = −K_d J_k v − K_p e_k   (k in contact)

`F_k` is the world-aligned wrench on the robot at sole frame k (conventions.md), `e_k` the
position/orientation drift of the sole from where it touched down. Contacts are unilateral: a
sole whose normal force comes out negative is released (solve again without it); a free sole at
or below z = 0 moving down touches down (a sole that touches and would pull in the same tick
stays free: a soft landing approaches the ground over a few ticks). No friction or CoP limit is
imposed: a test checks the wrenches the plant needed against the sole and μ instead.

Supported: settle mode "stand" (placed: the soles' mean on z = 0), pushes, the effort clip. Not
modelled (refused with EngineError): terrain boxes, the perturbations, a position hold (the
loop runs it with --hold-after 0)."""
import numpy as np

from .. import robot as robot_description
from .. import urdf as U
from ..engine import DT, EngineError, Perturbation, Truth, saturation

K_P, K_D = 625.0, 50.0  # contact drift feedback [1/s², 1/s]


def _check_supported(setup):
    if setup.terrain:
        raise EngineError("pinocchio: the engine has the ground plane only, no terrain boxes (--no-terrain)")
    pert, nominal = setup.perturbation, Perturbation(seed=setup.perturbation.seed)
    bad = [k for k in ("mass_scale", "base_mass_scale", "com_offset_m", "friction", "solver_iterations",
                       "solver_tolerance", "joint_viscous_damping", "joint_coulomb_friction")
           if getattr(pert, k) != getattr(nominal, k)]
    if bad:
        raise EngineError(f"pinocchio: perturbation {', '.join(bad)} is not modelled by this engine")


class PinocchioEngine:
    """The robot as Pinocchio's free-flyer model with rigid unilateral sole contacts."""

    name = "pinocchio"
    dt = DT
    settle_modes = ("stand",)
    can_hold = False

    def __init__(self, setup):
        import pinocchio as pin

        _check_supported(setup)
        self.pin = pin
        urdf = setup.urdf or robot_description.urdf_path(setup.robot)
        self.model = pin.buildModelFromUrdf(urdf, pin.JointModelFreeFlyer())
        self.model.gravity.linear = np.array(setup.facts.gravity_w())
        self.data = self.model.createData()
        self.names, self.effort_limit, self.vel_limit = U.joint_limits(urdf)
        if tuple(self.names) != setup.facts.joint_order:
            raise EngineError(f"pinocchio: {urdf}: joints {self.names} differ from {setup.facts.path}'s model")
        self.nj = len(self.names)
        joints = [self.model.joints[self.model.getJointId(n)] for n in self.names]
        self.iq = np.array([j.idx_q for j in joints])  # dcmwalk joint k -> Pinocchio q / v index
        self.iv = np.array([j.idx_v for j in joints])
        self.lower = self.model.lowerPositionLimit[self.iq].copy()
        self.upper = self.model.upperPositionLimit[self.iq].copy()
        self.fid = [self.model.getFrameId(f) for f in setup.facts.feet]
        self.lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        self.base_height_flat_m = setup.facts.base_height_flat_m
        self.mass = float(pin.computeTotalMass(self.model))
        self.q, self.v = pin.neutral(self.model), np.zeros(self.model.nv)
        self.anchor = [None, None]
        self.wrench = [np.zeros(6), np.zeros(6)]
        self.tau = np.zeros(self.nj)
        self.f_push = np.zeros(6)  # generalized force of the push on the free-flyer coordinates

    def _pose(self, k):
        m = self.data.oMf[self.fid[k]]
        return m.translation.copy(), m.rotation.copy()

    # --- phases -----------------------------------------------------------------------------
    def settle(self, q0, settle_s, mode):
        """'stand': the joints at q0, the base upright, the soles' mean height on z = 0, both
        soles in contact where they are."""
        if mode != "stand":
            raise EngineError(f"pinocchio: settle mode {mode!r} (modes: stand)")
        pin = self.pin
        self.q = pin.neutral(self.model)
        self.q[self.iq] = q0
        self.v = np.zeros(self.model.nv)
        pin.framesForwardKinematics(self.model, self.data, self.q)
        self.q[2] -= np.mean([self.data.oMf[f].translation[2] for f in self.fid])
        pin.framesForwardKinematics(self.model, self.data, self.q)
        self.anchor = [self._pose(k) for k in range(2)]
        return 0.0

    def release(self):
        self.tau = np.zeros(self.nj)

    def hold(self, q_hold):
        raise EngineError("pinocchio: the engine has no position hold (run the loop with --hold-after 0)")

    def damp(self, kd):
        self.tau, _ = saturation(-kd * self.v[self.iv], self.effort_limit)

    def apply_torques(self, tau):
        tau_c, sat = saturation(tau, self.effort_limit)
        self.tau = tau_c
        return tau_c, sat

    def apply_push(self, force_w, point_b):
        """The free-flyer's velocity is in the base frame (v_B, ω_B at the base origin), so a
        world force f at base point p acts as [Rᵀf; p × Rᵀf] on its coordinates."""
        rot = self.pin.Quaternion(self.q[3:7]).toRotationMatrix()
        f_b = rot.T @ np.asarray(force_w, float)
        self.f_push = self.f_push + np.concatenate([f_b, np.cross(np.asarray(point_b, float), f_b)])

    # --- the dynamics -----------------------------------------------------------------------
    def _solve(self, tau_full, active):
        """KKT solve: (a, [F_k]) for the active contacts."""
        pin, model, data = self.pin, self.model, self.data
        nv = model.nv
        M = np.triu(data.M) + np.triu(data.M, 1).T
        n = nv + 6 * len(active)
        kkt = np.zeros((n, n))
        rhs = np.zeros(n)
        kkt[:nv, :nv] = M
        rhs[:nv] = tau_full - data.nle
        for i, k in enumerate(active):
            f = self.fid[k]
            J = pin.getFrameJacobian(model, data, f, self.lwa)
            gamma = pin.getFrameClassicalAcceleration(model, data, f, self.lwa).vector
            vel = pin.getFrameVelocity(model, data, f, self.lwa).vector
            p, R = self._pose(k)
            p0, R0 = self.anchor[k]
            e = np.concatenate([p - p0, pin.log3(R @ R0.T)])
            r = slice(nv + 6 * i, nv + 6 * i + 6)
            kkt[r, :nv] = J
            kkt[:nv, r] = -J.T
            rhs[r] = -gamma - K_D * vel - K_P * e
        sol = np.linalg.solve(kkt, rhs)
        return sol[:nv], [sol[nv + 6 * i: nv + 6 * i + 6] for i in range(len(active))]

    def _touch_down(self):
        """A free sole at or below the ground, moving down, is anchored where it is (z = 0)."""
        for k in range(2):
            if self.anchor[k] is None:
                p, R = self._pose(k)
                vz = self.pin.getFrameVelocity(self.model, self.data, self.fid[k], self.lwa).linear[2]
                if p[2] <= 0.0 and vz <= 0.0:
                    self.anchor[k] = (np.array([p[0], p[1], 0.0]), R)

    def step(self):
        pin, model, data = self.pin, self.model, self.data
        q, v = self.q, self.v
        pin.crba(model, data, q)
        pin.nonLinearEffects(model, data, q, v)
        pin.computeJointJacobians(model, data, q)
        pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
        pin.updateFramePlacements(model, data)
        self._touch_down()
        tau_full = np.zeros(model.nv)
        tau_full[self.iv] = self.tau
        tau_full[:6] += self.f_push
        while True:
            active = [k for k in range(2) if self.anchor[k] is not None]
            a, forces = self._solve(tau_full, active)
            pulled = [k for k, f in zip(active, forces) if f[2] < 0.0]
            if not pulled:
                break
            for k in pulled:  # unilateral: a sole that would pull the ground lets go
                self.anchor[k] = None
        self.wrench = [np.zeros(6), np.zeros(6)]
        for k, f in zip(active, forces):
            self.wrench[k] = f
        self.v = v + DT * a
        self.q = pin.integrate(model, q, DT * self.v)
        self.f_push = np.zeros(6)

    def truth(self):
        pin = self.pin
        q, v = self.q, self.v
        rot = pin.Quaternion(q[3:7]).toRotationMatrix()
        pin.framesForwardKinematics(self.model, self.data, q)
        soles = []
        for k in range(2):
            p, R = self._pose(k)
            soles.append((p, pin.Quaternion(R).coeffs().copy()))
        contact = [int(a is not None) for a in self.anchor]
        return Truth(q=q[self.iq].copy(), qd=v[self.iv].copy(), r_base_w=q[:3].copy(), quat_base_w=q[3:7].copy(),
                     v_base_w=rot @ v[:3], omega_base_w=rot @ v[3:6], wrench_r=self.wrench[0].copy(),
                     wrench_l=self.wrench[1].copy(), contact_r=contact[0], contact_l=contact[1], sole_poses=soles)

    def close(self):
        pass
