mod common;
use common::*;
use dcmwalk::controller::{Controller, ControllerConfig, Scenario};
use dcmwalk::plan::Support;

fn run(scenario: Scenario, legs: (f64, f64, f64), robust: bool, limits: bool) {
    let model = hoap2();
    let s0 = crouch_state(&model, legs);
    let mut cfg = ControllerConfig {
        scenario,
        ..Default::default()
    };
    if robust {
        cfg.control.gains = dcmwalk::control::Gains::robust();
    }
    cfg.control.gains.joint_limits = limits;
    let mut c: Controller<NJ, NV> = Controller::new(model.clone(), cfg, &s0).expect("setup");
    let mut s = s0;
    let (r_sole, l_sole) = (
        model.frame_id("r_sole").unwrap(),
        model.frame_id("l_sole").unwrap(),
    );
    let mut plant = ModelPlant::new(&model);
    let dt = 1e-3;
    let n = ((c.plan().unwrap().duration() + 0.5) / dt) as usize;
    let mut vmax = [0.0f64; NJ];
    let mut vt = [0.0f64; NJ];
    let mut tmax = [0.0f64; NJ];
    let mut qmin = [f64::MAX; NJ];
    let mut qmax = [f64::MIN; NJ];
    let (mut smin, mut nscaled, mut nunmet, mut nclamp, mut emax, mut dcme) =
        (1.0f64, 0, 0, 0, 0.0f64, 0.0f64);
    for k in 0..n {
        let t = k as f64 * dt;
        if let Err(e) = c.tick(t, &s) {
            eprintln!("tick error at {t}: {e}");
            break;
        }
        let r = *c.report();
        for j in 0..NJ {
            if s.theta_dot[j].abs() > vmax[j] {
                vmax[j] = s.theta_dot[j].abs();
                vt[j] = t;
            }
            tmax[j] = tmax[j].max(r.tau[j].abs());
            qmin[j] = qmin[j].min(s.theta[j]);
            qmax[j] = qmax[j].max(s.theta[j]);
        }
        smin = smin.min(r.limits.swing_scale);
        if r.limits.swing_scale < 1.0 {
            nscaled += 1;
        }
        if r.limits.accel_unmet != 0 {
            nunmet += 1;
        }
        if r.limits.torque_clamped != 0 {
            nclamp += 1;
        }
        emax = emax.max(r.swing_error_m);
        dcme = dcme.max((r.r_dcm_w - r.r_dcm_des_w).norm());
        let contacts: &[_] = match r.support {
            Support::Both => &[r_sole, l_sole],
            Support::Right => &[r_sole],
            Support::Left => &[l_sole],
        };
        let Some(qdd) = plant.qdd(&model, &s, &r.tau, contacts) else {
            eprintln!("kkt fail {t}");
            break;
        };
        integrate(&mut s, &qdd, dt);
    }
    eprintln!("duration {:.3}", c.plan().unwrap().duration());
    eprintln!("{scenario:?} robust={robust} limits={limits}: min scale {smin:.3} scaled ticks {nscaled} unmet {nunmet} clamped {nclamp} max swing err {emax:.4} max dcm err {dcme:.4}");
    for j in 0..12 {
        eprintln!(
            "{:>18} v {:6.2} at {:5.3}  tau {:5.2}  q [{:7.1} {:7.1}] lim [{:7.1} {:7.1}]",
            model.joint_names[j],
            vmax[j],
            vt[j],
            tmax[j],
            qmin[j].to_degrees(),
            qmax[j].to_degrees(),
            model.lower[j].to_degrees(),
            model.upper[j].to_degrees()
        );
    }
}

#[test]
fn probe() {
    run(Scenario::Flat, (-30.0, 60.0, -30.0), true, false);
    run(Scenario::Flat, (-30.0, 60.0, -30.0), true, true);
    run(Scenario::Stairs, (-35.0, 70.0, -35.0), true, true);
}

#[test]
fn plan_probe() {
    use dcmwalk::control::limits::JointLimits;
    use dcmwalk::control::plan_limits::plan_joint_use;
    let model = hoap2();
    for (scenario, legs) in [
        (Scenario::Flat, (-30.0, 60.0, -30.0)),
        (Scenario::Stairs, (-35.0, 70.0, -35.0)),
    ] {
        let s0 = crouch_state(&model, legs);
        let cfg = ControllerConfig {
            scenario,
            ..Default::default()
        };
        let c: Controller<NJ, NV> = Controller::new(model.clone(), cfg, &s0).expect("setup");
        let lim = JointLimits {
            lower: model.lower,
            upper: model.upper,
            velocity: model.velocity,
            effort: model.effort,
        };
        let u = plan_joint_use::<NJ, NV>(&model, c.plan().unwrap(), &s0, &lim).unwrap();
        eprintln!(
            "{scenario:?} plan: steps {:?}",
            u.step_speed_ratio
                .iter()
                .map(|x| format!("{x:.2}"))
                .collect::<Vec<_>>()
        );
        for j in 0..12 {
            let (v, p) = (u.speed[j], u.position[j]);
            eprintln!(
                "{:>16} v {:6.2} at {:5.3} step {}  pos {:7.1} ratio {:.3} at {:5.3}",
                model.joint_names[j],
                v.value,
                v.t,
                v.step,
                p.value.to_degrees(),
                p.ratio,
                p.t
            );
        }
    }
}

#[test]
fn fit_probe() {
    use dcmwalk::control::limits::JointLimits;
    use dcmwalk::control::plan_limits::plan_joint_use;
    use dcmwalk::plan::{InitialFeet, LegReach, Preset, WalkConfig};
    let model = hoap2();
    for (preset, legs) in [
        (Preset::PaperFlat, (-30.0, 60.0, -30.0)),
        (Preset::PaperStairs, (-35.0, 70.0, -35.0)),
    ] {
        let s0 = crouch_state(&model, legs);
        let cfg = ControllerConfig {
            scenario: if preset == Preset::PaperFlat {
                Scenario::Flat
            } else {
                Scenario::Stairs
            },
            ..Default::default()
        };
        let c: Controller<NJ, NV> = Controller::new(model.clone(), cfg, &s0).expect("setup");
        let plan0 = c.plan().unwrap().clone();
        let lim = JointLimits {
            lower: model.lower,
            upper: model.upper,
            velocity: model.velocity,
            effort: model.effort,
        };
        let walk = WalkConfig::preset(preset);
        let mut d = dcmwalk::rbd::Data::<NJ, NV>::new(&model);
        dcmwalk::rbd::kinematics(&model, &mut d, &s0);
        dcmwalk::rbd::com(&model, &mut d);
        let rc = na(d.r_com_w);
        let fs = plan0.footsteps();
        let _ = fs;
        let sole = hoap2_sole();
        let reach = LegReach::from_model::<NJ, NV>(&model, &s0, &sole).unwrap();
        let (l, r) = (
            na(dcmwalk::rbd::frame_placement(&model, &d, model.frame_id("l_sole").unwrap()).0),
            na(dcmwalk::rbd::frame_placement(&model, &d, model.frame_id("r_sole").unwrap()).0),
        );
        let z_bar = rc.z - 0.5 * (l.z + r.z);
        let mut resolved = walk
            .resolve(&InitialFeet::new(l, r), z_bar, &reach)
            .unwrap();
        for pass in 0..6 {
            let plan = resolved.plan(&rc).unwrap().unwrap();
            let u = plan_joint_use::<NJ, NV>(&model, &plan, &s0, &lim).unwrap();
            let (j, p) = u.worst_speed();
            let (jp, pp) = u.worst_position();
            if pass == 3 {
                for j in 0..12 {
                    let v = u.speed[j];
                    let sm = plan.sample(v.t);
                    eprintln!(
                        "     {:>14} {:6.2} t {:.3} step {} {:?} swing {:?}",
                        model.joint_names[j],
                        v.value,
                        v.t,
                        v.step,
                        sm.support,
                        plan.swings()
                            .get(v.step.wrapping_sub(1))
                            .map(|w| (w.t_lift, w.t_touch))
                    );
                }
            }
            eprintln!("{preset:?} pass {pass}: dur {:.3} worst speed {} {:.3} step {} | pos {} {:.3} {:.1}deg | steps {:?}", plan.duration(), model.joint_names[j], p.ratio, p.step, model.joint_names[jp], pp.ratio, pp.value.to_degrees(), u.step_speed_ratio.iter().map(|x| format!("{x:.2}")).collect::<Vec<_>>());
            for (k, t) in resolved.timing.iter_mut().enumerate() {
                let r = u.step_speed_ratio.get(k + 1).copied().unwrap_or(0.0);
                if r > 0.85 {
                    let t_ss = t.t_step - t.t_ds;
                    t.t_step = t.t_ds + ((t_ss * r / 0.85 * 100.0).ceil() / 100.0).max(t_ss + 0.01);
                }
            }
            eprintln!(
                "   t_steps {:?}",
                resolved
                    .timing
                    .iter()
                    .map(|t| format!("{:.2}", t.t_step))
                    .collect::<Vec<_>>()
            );
        }
    }
}
