//! Recursive Newton–Euler: inverse dynamics with external wrenches, `c + g`, `g`.
use super::kinematics::frame_point;
use super::Data;
use crate::model::{FrameId, Model};
use glam::DVec3;
use nalgebra::SVector;

/// Backward pass: wrenches `(f, n about r_B)` in `data.wrench` → generalized forces in `out`.
fn project<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    data: &mut Data<NJ, NV>,
    mut base: (DVec3, DVec3),
) -> SVector<f64, NV> {
    let mut out = SVector::<f64, NV>::zeros();
    let rb = data.base.r_w;
    for &k in model.topo.iter().rev() {
        let (f, n) = data.wrench[k];
        let b = &data.bodies[k];
        out[6 + k] = b.axis_w.dot(n - (b.r_w - rb).cross(f));
        match model.bodies[k].parent {
            None => {
                base.0 += f;
                base.1 += n;
            }
            Some(p) => {
                data.wrench[p].0 += f;
                data.wrench[p].1 += n;
            }
        }
    }
    for i in 0..3 {
        out[i] = base.0[i];
        out[3 + i] = base.1[i];
    }
    out
}

/// Subtracts the external wrenches `f_ext` (`[f; m]` at each frame's origin, world-aligned)
/// from the wrenches of their bodies (`base` for the base), moments about `r_B`.
fn subtract_external<const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    data: &mut Data<NJ, NV>,
    base: &mut (DVec3, DVec3),
    f_ext: &[(FrameId, SVector<f64, 6>)],
) {
    let rb = data.base.r_w;
    for (fid, w) in f_ext {
        let (_, body, p, _) = frame_point(model, data, *fid);
        let f = DVec3::new(w[0], w[1], w[2]);
        let n = DVec3::new(w[3], w[4], w[5]) + (p - rb).cross(f);
        let dst = match body {
            None => &mut *base,
            Some(k) => match data.wrench.get_mut(k) {
                Some(x) => x,
                None => &mut *base,
            },
        };
        dst.0 -= f;
        dst.1 -= n;
    }
}

/// Newton–Euler wrench `(m (a_c − g), I α + ω × I ω)` of a body, moment about `r_B`.
#[inline]
fn body_wrench(
    g_w: DVec3,
    m: f64,
    c_rel: DVec3,
    a_c: DVec3,
    alpha: DVec3,
    omega: DVec3,
    i_w: glam::DMat3,
) -> (DVec3, DVec3) {
    let f = (a_c - g_w) * m;
    let n = i_w * alpha + omega.cross(i_w * omega) + c_rel.cross(f);
    (f, n)
}

/// Inverse dynamics `τ = M qdd + c + g − Σ_k J_kᵀ F_k` into `data.tau` (all NV rows; the six base
/// rows are the base-wrench residual). `F_k = [f; m]` world-aligned, on the robot, moment about the
/// origin of frame `k`. Uses the velocities of [`super::kinematics`].
pub fn rnea<'a, const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    data: &'a mut Data<NJ, NV>,
    qdd: &SVector<f64, NV>,
    f_ext: &[(FrameId, SVector<f64, 6>)],
) -> &'a SVector<f64, NV> {
    let rb = data.base.r_w;
    let alpha_b = DVec3::new(qdd[3], qdd[4], qdd[5]);
    let a_b = DVec3::new(qdd[0], qdd[1], qdd[2]);
    // Forward: accelerations (α, a of the origin) with qdd.
    for &k in &model.topo {
        let body = &model.bodies[k];
        let (alpha_p, a_p) = match body.parent {
            None => (alpha_b, a_b),
            Some(p) => data.acc[p],
        };
        let p = data.body(body.parent);
        let b = &data.bodies[k];
        let d = b.r_w - p.r_w;
        let alpha = alpha_p + p.omega_w.cross(b.axis_w * data.qd[6 + k]) + b.axis_w * qdd[6 + k];
        let a = a_p + alpha_p.cross(d) + p.omega_w.cross(p.omega_w.cross(d));
        data.acc[k] = (alpha, a);
    }
    // Body wrenches.
    let base = {
        let b = &data.base;
        let rc = b.c_w - b.r_w;
        let a_c = a_b + alpha_b.cross(rc) + b.omega_w.cross(b.omega_w.cross(rc));
        body_wrench(
            model.gravity,
            model.base.mass,
            b.c_w - rb,
            a_c,
            alpha_b,
            b.omega_w,
            b.inertia_w,
        )
    };
    for k in 0..NJ {
        let b = &data.bodies[k];
        let (alpha, a) = data.acc[k];
        let rc = b.c_w - b.r_w;
        let a_c = a + alpha.cross(rc) + b.omega_w.cross(b.omega_w.cross(rc));
        data.wrench[k] = body_wrench(
            model.gravity,
            model.bodies[k].inertia.mass,
            b.c_w - rb,
            a_c,
            alpha,
            b.omega_w,
            b.inertia_w,
        );
    }
    let mut base = base;
    subtract_external(model, data, &mut base, f_ext);
    data.tau = project(model, data, base);
    &data.tau
}

/// [`rnea`] after [`super::centroidal()`] at the same state, by superposition: the velocity
/// terms of every body's acceleration and wrench are those at `qdd = 0`, which `centroidal`
/// formed for `c_m` and kept (`(m a_c, I α + ω × I ω + (c − r_B) × m a_c)` per body); this
/// pass adds only the parts linear in `qdd` (`α_k = α_p + s_k θ̈_k`, `a_k = a_p + α_p × d`,
/// `a_c = a_k + α_k × (c − r_k)`) and gravity. The same `τ` as [`rnea`] up to round-off, fewer
/// cross products per body; falls back to [`rnea`] when `centroidal` has not run since the last
/// [`super::kinematics`].
pub fn rnea_after_centroidal<'a, const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    data: &'a mut Data<NJ, NV>,
    qdd: &SVector<f64, NV>,
    f_ext: &[(FrameId, SVector<f64, 6>)],
) -> &'a SVector<f64, NV> {
    if !data.bias_valid {
        return rnea(model, data, qdd, f_ext);
    }
    let rb = data.base.r_w;
    let alpha_b = DVec3::new(qdd[3], qdd[4], qdd[5]);
    let a_b = DVec3::new(qdd[0], qdd[1], qdd[2]);
    let g_w = model.gravity;
    // The qdd-linear wrench part plus gravity, `(m (a_c − g), I α + (c − r_B) × m (a_c − g))`.
    let wrench = |m: f64, b: &super::BodyState, alpha: DVec3, a: DVec3, bias: (DVec3, DVec3)| {
        let f = (a + alpha.cross(b.c_w - b.r_w) - g_w) * m;
        let n = b.inertia_w * alpha + (b.c_w - rb).cross(f);
        (bias.0 + f, bias.1 + n)
    };
    let mut base = wrench(
        model.base.mass,
        &data.base,
        alpha_b,
        a_b,
        data.wrench_bias_base,
    );
    for &k in &model.topo {
        let body = &model.bodies[k];
        let (alpha_p, a_p, r_p) = match body.parent {
            None => (alpha_b, a_b, rb),
            Some(p) => (data.acc[p].0, data.acc[p].1, data.bodies[p].r_w),
        };
        let b = &data.bodies[k];
        let alpha = alpha_p + b.axis_w * qdd[6 + k];
        let a = a_p + alpha_p.cross(b.r_w - r_p);
        data.acc[k] = (alpha, a);
        data.wrench[k] = wrench(body.inertia.mass, b, alpha, a, data.wrench_bias[k]);
    }
    subtract_external(model, data, &mut base, f_ext);
    data.tau = project(model, data, base);
    &data.tau
}

/// Nonlinear effects `c(q, qd) + g(q)` (= [`rnea`] at `qdd = 0`, no external wrench) into
/// `data.nle`.
pub fn nonlinear_effects<'a, const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    data: &'a mut Data<NJ, NV>,
) -> &'a SVector<f64, NV> {
    let zero = SVector::<f64, NV>::zeros();
    let tau = *rnea(model, data, &zero, &[]);
    data.nle = tau;
    &data.nle
}

/// Generalized gravity `g(q)` (`−Σ J_cᵀ m g` over the bodies) into `data.g`.
pub fn gravity<'a, const NJ: usize, const NV: usize>(
    model: &Model<NJ>,
    data: &'a mut Data<NJ, NV>,
) -> &'a SVector<f64, NV> {
    let rb = data.base.r_w;
    let g_w = model.gravity;
    let w = |m: f64, c: DVec3| {
        let f = -g_w * m;
        (f, (c - rb).cross(f))
    };
    let base = w(model.base.mass, data.base.c_w);
    for k in 0..NJ {
        data.wrench[k] = w(model.bodies[k].inertia.mass, data.bodies[k].c_w);
    }
    data.g = project(model, data, base);
    &data.g
}
