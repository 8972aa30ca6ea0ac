"""The plant loop: one loop for every engine (engine.Engine), beside a controller over iceoryx2
in lockstep or free-running (protocol: ipc/README.md).

Each tick n (t = (n - 1) ms after the hand-over, plus the time spent holding): the engine's truth
through the sensor models into a SensorBlock (sensing.Sensing), sent; the answer with seq n
awaited (lockstep: up to --hold-after, then the safe hold; free-running: up to the deadline, a
late answer is a miss and the last one is held); its torques, evaluated on the measured state
it answered, applied with the pushes due; one step; the fall check on the state the tick sent.
Why the run ended is data (outcome.py: `end`, `fall`, `controller_status`).

The hold (no answer within --hold-after): joint damping for --hold-damping s, then the engine's
position hold of the last posture; after --hold-settle s, once the robot is at rest (or
HOLD_QUIET_MAX_S later), the current state is offered as a hello every step; a controller that
answers it takes over from that state (the held time shifts t). A stalled (not dead) controller's
late answer to tick n, received during the hold, is tick n's answer.
"""
import ctypes
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from . import ipc_types as T
from . import outcome as O
from .angles import tilt_deg
from .engine import DT
from .sensing import command_torques

# Fallen: the base-link origin below this fraction of its standing height above the soles
# (HOAP-2: 0.12 m of 0.2102 m), or the base tilted beyond FALL_TILT_DEG.
FALL_BASE_Z_FRACTION = 0.12 / 0.2102
FALL_TILT_DEG = 60.0
# The hold's "at rest" before it offers its state: base speed below these for HOLD_QUIET_S.
HOLD_QUIET_V = 0.005  # m/s
HOLD_QUIET_W = 0.05  # rad/s
HOLD_QUIET_S = 0.2
HOLD_QUIET_MAX_S = 2.0  # offer anyway this long after --hold-settle
SHUTDOWN_DRAIN_S = 0.05  # after our shutdown notice, late duplicates are counted this long


@dataclass
class LoopOptions:
    """The loop's settings (the plant CLI's flags of the same names)."""

    duration: float = 10.0
    run: str = "lockstep"  # or "free"
    deadline_us: float = 1000.0
    peer_timeout: float = 2.0
    hold_after: float = 0.2  # 0: never hold
    hold_damping: float = 0.02
    hold_kd: float = 0.05
    hold_settle: float = 0.3
    handshake_timeout: float = 30.0
    fall_stop: bool = True
    pushes: list = field(default_factory=list)  # plant.parse_push dicts
    log: str | None = None  # per-tick log (.npz)
    realtime: bool = False  # no faster than real time (a person steering); default: as fast as answered


class TickLog:
    """The per-tick log (.npz): the truth each tick sent, the torques applied, the answers."""

    def __init__(self, n_ticks, nj):
        self.d = {k: np.zeros((n_ticks,) + sh) for k, sh in (
            ("t", ()), ("q", (nj,)), ("qd", (nj,)), ("tau", (nj,)), ("r_base_w", (3,)),
            ("quat_base_w", (4,)), ("v_base_w", (3,)), ("omega_base_w", (3,)), ("wrench_r", (6,)),
            ("wrench_l", (6,)), ("contact", (2,)), ("answered", ()), ("compute_ns", ()),
            ("sole_pos_w", (2, 3)), ("sole_quat_w", (2, 4)))}

    def record(self, i, t, truth, tau, got, compute_ns):
        d = self.d
        d["t"][i] = t
        d["q"][i], d["qd"][i], d["tau"][i] = truth.q, truth.qd, tau
        d["r_base_w"][i], d["quat_base_w"][i] = truth.r_base_w, truth.quat_base_w
        d["v_base_w"][i], d["omega_base_w"][i] = truth.v_base_w, truth.omega_base_w
        d["wrench_r"][i], d["wrench_l"][i] = truth.wrench_r, truth.wrench_l  # true, not the F/T reading
        d["contact"][i] = (truth.contact_r, truth.contact_l)
        d["answered"][i] = got
        d["compute_ns"][i] = compute_ns if got else -1
        for k, (pos, quat) in enumerate(truth.sole_poses):
            d["sole_pos_w"][i, k], d["sole_quat_w"][i, k] = pos, quat

    def save(self, path, k):
        np.savez_compressed(path, **{key: v[:k] for key, v in self.d.items()})


def _say(msg):
    print(f"plant: {msg}", file=sys.stderr, flush=True)


class PlantLoop:
    """One run of `engine` (settled and released) beside the controller on `link`
    (lockstep.PlantLink); `sensing` (sensing.Sensing) makes the blocks; `summary`
    (outcome.new_summary) is filled in as it goes. `run()` returns the exit code."""

    def __init__(self, engine, link, sensing, opts, summary):
        self.e, self.link, self.sens, self.o, self.summary = engine, link, sensing, opts, summary
        self.s, self.c, self.last_cmd = T.SensorBlock(), T.CommandBlock(), T.CommandBlock()
        self.free = opts.run == "free"
        self.base_flags = T.SENSOR_FLAG_FREE_RUNNING if self.free else 0
        self.n_ticks = int(round(opts.duration / DT))
        self.answered = bytearray(self.n_ticks + 2)
        self.log = TickLog(self.n_ticks, engine.nj) if opts.log else None
        self.tau_meas, self.sat = np.zeros(engine.nj), 0
        self.may_hold = not self.free and opts.hold_after > 0
        self.t_held = 0.0  # simulated time spent holding (no controller), shifts t of the later ticks
        self.fall_base_z = FALL_BASE_Z_FRACTION * engine.base_height_flat_m
        t0 = engine.truth()
        self.ground_z = min(pos[2] for pos, _ in t0.sole_poses)
        self.contacts = (t0.contact_r, t0.contact_l)
        self.last_answer_t = 0.0

    # --- the run ----------------------------------------------------------------------------
    def handshake(self):
        """The hello until a controller answers it: True, or False (the end recorded)."""
        self.sens.fill(self.s, self.e.truth(), 0, 0.0, self.base_flags | T.SENSOR_FLAG_HELLO,
                       np.zeros(self.e.nj), 0, 0)
        t_hs = time.perf_counter()
        if not self.link.handshake(self.s, self.o.handshake_timeout, self.c):
            O.end(self.summary, O.END_HANDSHAKE, "no controller answered the handshake")
            return False
        self.summary["handshake_s"] = time.perf_counter() - t_hs
        return True

    def run(self):
        """The ticks, then the shutdown notice; returns the exit code."""
        summary = self.summary
        self.last_answer_t = time.perf_counter()
        t_loop = time.perf_counter()
        for n in range(1, self.n_ticks + 1):
            if not self.tick(n):
                break
            if self.o.realtime:
                time.sleep(max(0.0, t_loop + n * DT + self.t_held - time.perf_counter()))
        summary["interrupts"] = self.link.interrupts
        wall = time.perf_counter() - t_loop
        summary["wall_s"] = wall
        summary["ticks_per_s"] = summary["ticks"] / wall if wall > 0 else None
        if summary["end"] in (None, O.END_FELL, O.END_PEER_LOST):
            self.notify_shutdown()
        if self.log is not None:
            self.log.save(self.o.log, summary["ticks"])
        return O.end(summary, O.END_DONE)

    def tick(self, n):
        """Tick n; False when the run ends with it."""
        t = (n - 1) * DT + self.t_held
        truth = self.e.truth()
        self.sens.fill(self.s, truth, n, t, self.base_flags, self.tau_meas, self.sat, self.summary["misses"])
        self.link.send(self.s)
        got, t, truth = self.await_answer(n, t, truth)
        if self.summary["end"] is not None:
            return False
        cmd = self.take_answer(n, got)
        if cmd is None:
            return False
        self.tau_meas, self.sat = self.e.apply_torques(command_torques(cmd, self.sens.q_meas, self.sens.qd_meas))
        for push in self.o.pushes:
            if push["start"] <= t < push["start"] + push["duration"]:
                self.e.apply_push(push["force_w"], push["point_b"])
        if self.log is not None:
            self.log.record(n - 1, t, truth, self.tau_meas, got, cmd.compute_ns)
        self.e.step()
        return self.after_step(n, t, truth)

    def take_answer(self, n, got):
        """The command of tick n: its answer, or (free-running) the last one held; None when
        the controller is lost (the end recorded)."""
        summary = self.summary
        now = time.perf_counter()
        if got:
            self.answered[n] = 1
            summary["answered"] += 1
            self.last_answer_t = now
            self.last_cmd, self.c = self.c, self.last_cmd
            return self.last_cmd
        if not self.free or now - self.last_answer_t > self.o.peer_timeout:
            O.end(summary, O.END_PEER_LOST,
                  f"controller did not answer seq {n} within {self.o.peer_timeout:.3g} s: dead or stalled")
            return None
        summary["misses"] += 1
        return self.last_cmd  # zero-order hold of the last answer

    def after_step(self, n, t, truth):
        """The tick's figures and the fall check (on the state the tick sent); False on a fall."""
        summary = self.summary
        summary["ticks"] = n
        summary["sat_ticks"] += self.sat != 0
        summary["qd_limit_ticks"] += self.s.qd_limit_mask != 0
        self.count_contacts(truth)
        tilt = tilt_deg(truth.quat_base_w)
        summary["max_tilt_deg"] = max(summary["max_tilt_deg"], tilt)
        zb = float(truth.r_base_w[2])
        summary["min_base_z"] = zb if summary["min_base_z"] is None else min(summary["min_base_z"], zb)
        if self.o.fall_stop and self.fallen(truth, tilt):
            self.record_fall(t, truth, tilt, holding=False)
            return False
        return True

    def count_contacts(self, truth):
        """Touch-downs and lift-offs (contact flag changes) of either foot since the last tick."""
        now = (truth.contact_r, truth.contact_l)
        self.summary["touchdowns"] += sum(a > b for a, b in zip(now, self.contacts))
        self.summary["liftoffs"] += sum(a < b for a, b in zip(now, self.contacts))
        self.contacts = now

    def fallen(self, truth, tilt):
        return truth.r_base_w[2] - self.ground_z < self.fall_base_z or tilt > FALL_TILT_DEG

    def record_fall(self, t, truth, tilt, holding):
        self.summary["fall"] = {"t_s": t, "while_holding": holding,
                                "base_z_m": float(truth.r_base_w[2] - self.ground_z), "tilt_deg": tilt}
        what = "while holding " if holding else ""
        O.end(self.summary, O.END_FELL, f"robot fell {what}at t = {t:.3f} s")

    def notify_shutdown(self):
        """Tells the controller we stop, then counts its late duplicates for a moment."""
        s, c = self.s, self.c
        s.seq, s.flags = self.summary["ticks"] + 1, self.base_flags | T.SENSOR_FLAG_SHUTDOWN
        self.link.send(s)
        t_end = time.perf_counter()
        while time.perf_counter() - t_end < SHUTDOWN_DRAIN_S:
            if not self.link.wait_one(c, 0.01) or c.flags & T.CMD_FLAG_SHUTDOWN:
                continue
            if 0 < c.seq <= self.n_ticks and self.answered[c.seq]:
                self.summary["duplicates"] += 1

    # --- waiting for an answer --------------------------------------------------------------
    def note_status(self, c):
        """The status of the controller's last command (0 nominal, else its fault code)."""
        if not c.flags & (T.CMD_FLAG_HELLO | T.CMD_FLAG_SHUTDOWN):
            self.summary["controller_status"] = int(c.status)

    def controller_stopped(self):
        status = self.summary["controller_status"]
        self.summary["controller_shutdown"] = True
        if status == 0:
            O.end(self.summary, O.END_CONTROLLER_SHUTDOWN)
        else:
            O.end(self.summary, O.END_CONTROLLER_FAULT,
                  f"the controller stopped after a command with fault status {status} (docs/daemon.md)")

    def await_answer(self, n, t, truth):
        """Waits for the answer to tick n (the hold when it does not come in time). Returns
        (answered, t, truth): t and truth change when a hold ran and tick n was sent again."""
        summary, link, c = self.summary, self.link, self.c
        wait_s = self.o.deadline_us * 1e-6 if self.free else (
            self.o.hold_after if self.may_hold else self.o.peer_timeout)
        t_wait = time.perf_counter()
        while True:
            # Past the deadline, what already came in is still read (a zero wait): after a stall
            # of this process the answer may be waiting, and the controller was not late.
            left = wait_s - (time.perf_counter() - t_wait)
            if not link.wait_one(c, max(0.0, left)):
                if not self.may_hold:
                    return False, t, truth
                res = self.hold_until_handshake(t, n)
                if res is None:
                    return False, t, truth
                held_s, late = res
                if late is not None:
                    # A stalled controller answered tick n during the hold: that answer (for
                    # the held posture, the state of tick n) is this tick's; sending tick n
                    # again would repeat a seq it has answered. Its clock goes on from tick n
                    # (the held time is not added: its estimator integrates one tick per
                    # sample, and the held posture is the state of tick n).
                    ctypes.memmove(ctypes.addressof(c), ctypes.addressof(late), ctypes.sizeof(c))
                    return True, t, self.e.truth()
                self.t_held += held_s
                t = (n - 1) * DT + self.t_held
                truth = self.e.truth()
                self.sens.fill(self.s, truth, n, t, self.base_flags, self.tau_meas, self.sat, summary["misses"])
                link.send(self.s)
                t_wait = time.perf_counter()
                continue
            self.note_status(c)
            if c.flags & T.CMD_FLAG_SHUTDOWN:
                self.controller_stopped()
                return False, t, truth
            if c.seq == n:
                return True, t, truth
            if c.seq == 0:
                summary["hello_answers"] += 1
            elif c.seq < n and self.answered[c.seq]:
                summary["duplicates"] += 1
            elif c.seq < n:
                summary["late"] += 1
            else:
                summary["unexpected"] += 1

    # --- the hold ---------------------------------------------------------------------------
    def hold_until_handshake(self, t, n):
        """No controller answers: the hold (module docstring) until a controller answers a hello.
        Returns (the simulated seconds held, the late answer to tick n of a stalled controller
        that came back, or None); or None when the run ends (no controller within
        --peer-timeout of the offer, or a fall: recorded)."""
        self.summary["holds"] += 1
        hold = _Hold(self, t, n)
        _say(f"no answer for {self.o.hold_after:.3g} s at t = {t:.3f} s: holding, waiting for a controller")
        while True:
            if not hold.step():
                return None
            res = hold.listen()
            if res is not None:
                return res
            if hold.offered and time.perf_counter() - hold.t_offer > self.o.peer_timeout:
                O.end(self.summary, O.END_PEER_LOST,
                      f"controller dead or stalled: no answer within {self.o.peer_timeout:.3g} s "
                      f"of the offer (held {hold.k} steps)")
                return None


class _Hold:
    """One hold of a PlantLoop: the engine held step by step at real-time pace, its state offered
    as a hello once at rest."""

    def __init__(self, loop, t, n):
        self.loop, self.t, self.n = loop, t, n
        self.hs = T.SensorBlock()
        self.q_hold = loop.e.truth().q
        self.k, self.pace, self.offered, self.quiet_k, self.t_offer = 0, time.perf_counter(), False, 0, 0.0
        self.late = None  # the answer to tick n, when the controller was stalled, not dead

    def step(self):
        """One held step, its hello filled (and sent once offered); False on a fall."""
        loop, o = self.loop, self.loop.o
        if self.k * DT < o.hold_damping:
            loop.e.damp(o.hold_kd)
        elif self.k * DT - DT < o.hold_damping:
            loop.e.hold(self.q_hold)
        loop.e.step()
        self.k += 1
        loop.summary["hold_ticks"] += 1
        truth = loop.e.truth()
        t = self.t + self.k * DT
        loop.sens.fill(self.hs, truth, 0, t, loop.base_flags | T.SENSOR_FLAG_HELLO, np.zeros(loop.e.nj), 0,
                       loop.summary["misses"])
        tilt = tilt_deg(truth.quat_base_w)
        if o.fall_stop and loop.fallen(truth, tilt):
            loop.record_fall(t, truth, tilt, holding=True)
            return False
        # At rest: the base's speed below HOLD_QUIET_V / HOLD_QUIET_W since HOLD_QUIET_S.
        quiet = (np.linalg.norm(truth.v_base_w) < HOLD_QUIET_V and np.linalg.norm(truth.omega_base_w) < HOLD_QUIET_W)
        self.quiet_k = self.quiet_k + 1 if quiet else 0
        kt = self.k * DT
        settled = kt >= o.hold_damping + o.hold_settle and (
            self.quiet_k * DT >= HOLD_QUIET_S or kt >= o.hold_damping + o.hold_settle + HOLD_QUIET_MAX_S)
        if self.offered or settled:
            if not self.offered:
                self.offered, self.t_offer = True, time.perf_counter()
                (zr, zl), (fr, fl) = ((float(p[2]) for p, _ in truth.sole_poses),
                                      (float(truth.wrench_r[2]), float(truth.wrench_l[2])))
                _say(f"held {self.k} steps, offering the state (soles z {zr * 1e3:.2f} / {zl * 1e3:.2f} mm, "
                     f"normal force {fr:.1f} / {fl:.1f} N, right / left)")
            loop.link.send(self.hs)
        return True

    def listen(self):
        """Reads what came in until the pace is due: (held s, late answer or None) once a
        controller answered the hello, else None."""
        loop, c = self.loop, self.loop.c
        # Real-time pace, but never behind it by more than a step: a step slower than DT (the
        # realistic sensor models, a loaded machine) must not leave the pace in the past, where
        # the wait below would never run and no answer would be read.
        self.pace = max(self.pace + DT, time.perf_counter() - DT)
        # Every step reads what came in (a zero wait when the pace is due), so an answer is
        # seen however slow the step is.
        while loop.link.wait_one(c, max(0.0, self.pace - time.perf_counter())):
            loop.note_status(c)
            if c.seq == self.n and not c.flags & (T.CMD_FLAG_HELLO | T.CMD_FLAG_SHUTDOWN):
                self.late = T.CommandBlock.from_buffer_copy(c)
            if c.seq == 0 and c.flags & T.CMD_FLAG_HELLO:
                loop.summary["controller_status"] = 0  # a (new) controller: its own status from here
                loop.e.release()  # hand-over again: only commanded torques from here
                _say(f"controller answered the handshake after {self.k} hold steps"
                     + (f" (and tick {self.n}, late)" if self.late is not None else ""))
                return self.k * DT, self.late
        return None

