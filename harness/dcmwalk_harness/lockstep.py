"""Plant side of the lockstep protocol (ipc/README.md) over iceoryx2.

`PlantLink` owns the node and the four ports of one plant/controller pair. Create it inside a
function and `close()` it (or use it as a context manager): iceoryx2 objects kept at module level
leak shared memory. Every wait is bounded and raises `LinkTimeout` / `LinkTerminated`; a wait that
a signal other than SIGINT/SIGTERM interrupts (SIGSTOP/SIGCONT: `ListenerWaitError:
InterruptSignal`) is counted in `interrupts` and retried.
"""
import ctypes
import time

from .ipc_types import (
    CMD_FLAG_HELLO,
    DEFAULT_INSTANCE,
    MAX_PORTS,
    SUBSCRIBER_BUFFER,
    CommandBlock,
    SensorBlock,
    service_names,
)

WAIT_MODES = ("listener", "spin", "hybrid")
_SLICE_S = 0.05  # listener sleeps in slices so a termination signal is seen within one slice
# Shortest listener wait: iceoryx2 0.10's timed_wait of less than 1 us never returns (the
# socket's receive timeout truncates to 0 us, which means "block"), so a wait due in < 10 us is
# made 10 us long instead (docs/daemon.md "Stalls, signals, a dead plant").
_MIN_WAIT_S = 1e-5
TERMINATION_CHECK_EVERY = 128  # wait_one calls between signal checks when samples keep coming


class LinkTimeout(RuntimeError):
    """No sample from the peer within the bounded wait (peer dead or stalled)."""


class LinkTerminated(RuntimeError):
    """SIGINT/SIGTERM received (iceoryx2's signal handler)."""


def _iox():
    import iceoryx2 as iox

    iox.set_log_level_from_env_or(iox.LogLevel.Error)  # the 'no config file' warning is expected
    return iox


def _block_service(iox, node, name, block):
    return (
        node.service_builder(iox.ServiceName.new(name))
        .publish_subscribe(block)
        .history_size(0)
        .subscriber_max_buffer_size(SUBSCRIBER_BUFFER)
        .max_publishers(MAX_PORTS)
        .max_subscribers(MAX_PORTS)
        .enable_safe_overflow(True)
        .open_or_create()
    )


def _event_service(iox, node, name):
    return node.service_builder(iox.ServiceName.new(name)).event().open_or_create()


class _Endpoint:
    """Node plus an inbox (subscriber + listener) and an outbox (publisher + notifier)."""

    def __init__(self, node_name, instance, inbox, outbox, wait, spin_budget_s):
        if wait not in WAIT_MODES:
            raise ValueError(f"wait mode {wait!r} not in {WAIT_MODES}")
        iox = _iox()
        self._iox = iox
        self.wait_mode = wait
        self.spin_budget_s = spin_budget_s
        self.notify = wait != "spin"
        names = service_names(instance)
        self.node = iox.NodeBuilder.new().name(iox.NodeName.new(node_name)).create(iox.ServiceType.Ipc)
        # Crash leftovers of dead processes (shared memory, registrations).
        self.node.try_cleanup_dead_nodes()
        (in_name, in_event, self._in_type), (out_name, out_event, self._out_type) = [
            (names[k], names[k + "_event"], t) for k, t in (inbox, outbox)
        ]
        self._in_svc = _block_service(iox, self.node, in_name, self._in_type)
        self._out_svc = _block_service(iox, self.node, out_name, self._out_type)
        self._in_ev = _event_service(iox, self.node, in_event)
        self._out_ev = _event_service(iox, self.node, out_event)
        self.sub = self._in_svc.subscriber_builder().buffer_size(SUBSCRIBER_BUFFER).create()
        self.pub = self._out_svc.publisher_builder().max_loaned_samples(1).create()
        self.listener = self._in_ev.listener_builder().create()
        self.notifier = self._out_ev.notifier_builder().create()
        self._zero = iox.Duration.from_secs(0)
        self._calls = 0
        self._terminated = False
        self.interrupts = 0  # waits interrupted by a signal other than SIGINT/SIGTERM, retried
        self._size = ctypes.sizeof(self._in_type)

    def peers_subscribed(self) -> int:
        """Subscribers on our outgoing service (ourselves excluded: we only publish there)."""
        return self._out_svc.dynamic_config.number_of_subscribers()

    def send(self, block):
        self.pub.send_copy(block)
        if self.notify:
            self.notifier.notify()

    def take_one(self, out) -> bool:
        """Copies the oldest pending incoming sample into `out`; True when there was one."""
        s = self.sub.receive()
        if s is None:
            return False
        ctypes.memmove(ctypes.addressof(out), s.payload_ptr, self._size)
        s.delete()
        return True

    def termination_requested(self) -> bool:
        """True once SIGINT/SIGTERM was received (latched: iceoryx2 reports a request once). A
        zero-length node wait that another signal interrupts is not a termination."""
        if not self._terminated:
            try:
                self.node.wait(self._zero)
            except self._iox.NodeWaitFailure as e:
                if "TerminationRequest" in str(e):
                    self._terminated = True
        return self._terminated

    def check_termination(self):
        if self.termination_requested():
            raise LinkTerminated("termination request (SIGINT/SIGTERM)")

    def wait_one(self, out, timeout_s) -> bool:
        """Waits at most `timeout_s` for one incoming sample; False on timeout. Raises
        LinkTerminated on SIGINT/SIGTERM (checked every TERMINATION_CHECK_EVERY calls too)."""
        self._calls += 1
        if self._calls % TERMINATION_CHECK_EVERY == 0:
            self.check_termination()
        t0 = time.perf_counter()
        if self.take_one(out):
            return True
        spin = {"spin": timeout_s, "hybrid": min(self.spin_budget_s, timeout_s), "listener": 0.0}[self.wait_mode]
        n = 0
        while time.perf_counter() - t0 < spin:
            if self.take_one(out):
                return True
            n += 1
            if n % 1024 == 0:
                self.check_termination()
        if self.wait_mode == "spin":
            return False
        iox = self._iox
        while True:
            if self.take_one(out):
                return True
            left = timeout_s - (time.perf_counter() - t0)
            if left <= 0:
                return False
            try:
                self.listener.timed_wait(iox.Duration.from_secs_f64(max(min(left, _SLICE_S), _MIN_WAIT_S)))
            except iox.ListenerWaitError as e:
                # EINTR (SIGSTOP/SIGCONT or another handled signal): only SIGINT/SIGTERM end
                # the wait; otherwise count it and wait on towards the same deadline.
                if "InterruptSignal" not in str(e):
                    raise
                self.check_termination()
                self.interrupts += 1
            self.check_termination()

    def close(self):
        """Releases the ports, then the services and the node (in that order)."""
        for name in ("notifier", "listener", "pub", "sub"):
            obj = getattr(self, name, None)
            if obj is not None:
                obj.delete()
                setattr(self, name, None)
        for name in ("_in_svc", "_out_svc", "_in_ev", "_out_ev", "node"):
            setattr(self, name, None)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


class PlantLink(_Endpoint):
    """Plant end: publishes SensorBlock (+ notify), receives CommandBlock (+ listener)."""

    def __init__(self, instance=DEFAULT_INSTANCE, wait="listener", spin_budget_s=50e-6, node_name="dcmwalk-plant"):
        super().__init__(
            node_name, instance, ("command", CommandBlock), ("sensor", SensorBlock), wait, spin_budget_s
        )

    def handshake(self, hello, timeout_s, c=None) -> bool:
        """Sends `hello` (a SensorBlock flagged SENSOR_FLAG_HELLO) until the controller answers it
        (seq 0, CMD_FLAG_HELLO; the services keep no history, so it is repeated): True, with the
        answer in `c` if given; False when none came within `timeout_s`."""
        c = CommandBlock() if c is None else c
        t0 = time.perf_counter()
        while True:
            self.send(hello)
            if self.wait_one(c, 0.02) and c.seq == 0 and c.flags & CMD_FLAG_HELLO:
                return True
            if time.perf_counter() - t0 > timeout_s:
                return False


class ControllerLink(_Endpoint):
    """Controller end in Python (benchmarks, tests): receives SensorBlock, publishes CommandBlock."""

    def __init__(self, instance=DEFAULT_INSTANCE, wait="listener", spin_budget_s=50e-6, node_name="dcmwalk-py-ctrl"):
        super().__init__(
            node_name, instance, ("sensor", SensorBlock), ("command", CommandBlock), wait, spin_budget_s
        )
