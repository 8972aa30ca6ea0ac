"""Why a plant run ended: the `end` field of the plant's SUMMARY (a string constant below), its
exit code, and the fall as data (`fall`: {t_s, while_holding, base_z_m, tilt_deg} or None).
Readers branch on these fields, never on the `error` text (which is for people)."""

END_DONE = "done"  # --duration reached
END_CONTROLLER_SHUTDOWN = "controller_shutdown"  # the controller stopped, its last command nominal
END_CONTROLLER_FAULT = "controller_fault"  # the controller stopped after a command with a fault status
END_PEER_LOST = "peer_lost"  # the controller stopped answering (dead or stalled)
END_HANDSHAKE = "handshake_timeout"  # no controller answered the handshake
END_FELL = "fell"  # the robot fell (base too low or too tilted)
END_SIGNAL = "signal"  # SIGINT / SIGTERM
END_SETUP = "setup_error"  # bad arguments, plant config, robot model or engine setting
END_ERROR = "error"  # an unexpected exception (its traceback on stderr)

EXIT = {
    END_DONE: 0, END_CONTROLLER_SHUTDOWN: 0, END_ERROR: 1, END_SETUP: 2, END_PEER_LOST: 3,
    END_HANDSHAKE: 4, END_FELL: 5, END_CONTROLLER_FAULT: 6, END_SIGNAL: 130,
}
EXIT_OK, EXIT_USAGE, EXIT_PEER, EXIT_HANDSHAKE, EXIT_FELL, EXIT_CONTROLLER_FAULT, EXIT_SIGNAL = (
    EXIT[END_DONE], EXIT[END_SETUP], EXIT[END_PEER_LOST], EXIT[END_HANDSHAKE], EXIT[END_FELL],
    EXIT[END_CONTROLLER_FAULT], EXIT[END_SIGNAL])
ENDS = tuple(EXIT)


def new_summary(**fields):
    """The summary of a run before it starts (counters at zero, `end` None until it ends)."""
    s = {"ticks": 0, "answered": 0, "duplicates": 0, "late": 0, "unexpected": 0, "misses": 0,
         "hello_answers": 0, "sat_ticks": 0, "qd_limit_ticks": 0, "min_base_z": None, "max_tilt_deg": 0.0,
         "controller_shutdown": False, "controller_status": 0, "holds": 0, "hold_ticks": 0, "interrupts": 0,
         "touchdowns": 0, "liftoffs": 0, "end": None, "fall": None, "exit": EXIT_OK, "error": None}
    s.update(fields)
    return s


def end(summary, reason, error=None):
    """Records why the run ended (first reason wins); returns its exit code."""
    if summary.get("end") is None:
        summary["end"] = reason
        summary["exit"] = EXIT[reason]
        if error is not None:
            summary["error"] = error
    return summary["exit"]


def fell_at(summary):
    """The simulated time of the fall (s) of a plant summary, or None."""
    fall = (summary or {}).get("fall")
    return None if fall is None else fall["t_s"]
