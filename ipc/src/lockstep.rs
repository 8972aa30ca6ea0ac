//! Controller side of the lockstep protocol (`ipc/README.md`): setup opens the node and the four
//! services and removes dead nodes' leftovers (allocates, returns `SetupError`); the per-tick
//! [`ControllerPort::wait_sensor`] / [`ControllerPort::send_command`] do not allocate and return
//! a [`LinkError`] status instead of failing.
use crate::blocks::*;
use core::time::Duration;
use iceoryx2::node::NodeWaitFailure;
use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use std::time::Instant;

/// How a side waits for the other's sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WaitMode {
    /// Sleep in an iceoryx2 event listener (the sender notifies after each sample).
    Listener,
    /// Busy-poll the subscriber (no notifications). Use only with a core to spare.
    Spin,
    /// Busy-poll for `spin_budget`, then sleep in the listener (the sender notifies).
    Hybrid,
}

impl WaitMode {
    /// Parses `listener`, `spin` or `hybrid` (the CLI spelling shared with the Python plant).
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "listener" => Some(Self::Listener),
            "spin" => Some(Self::Spin),
            "hybrid" => Some(Self::Hybrid),
            _ => None,
        }
    }
    /// Whether the sender of a sample notifies the peer's listener in this mode.
    pub fn notifies(self) -> bool {
        self != Self::Spin
    }
}

/// Setup parameters of one side.
#[derive(Debug, Clone)]
pub struct LockstepConfig {
    /// Instance name separating concurrent pairs (service names `dcmwalk/<instance>/...`).
    pub instance: String,
    /// iceoryx2 node name (diagnostics only).
    pub node_name: String,
    /// Waiting strategy.
    pub wait: WaitMode,
    /// Busy-poll time before sleeping in `Hybrid` mode.
    pub spin_budget: Duration,
}

impl Default for LockstepConfig {
    fn default() -> Self {
        Self {
            instance: DEFAULT_INSTANCE.to_string(),
            node_name: "dcmwalk-controller".to_string(),
            wait: WaitMode::Listener,
            spin_budget: Duration::from_micros(50),
        }
    }
}

/// Setup failure, naming the service or port and the iceoryx2 cause.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    #[error("invalid name {name:?}: {cause}")]
    Name { name: String, cause: String },
    #[error("cannot create the iceoryx2 node: {0}")]
    Node(String),
    #[error("cannot open or create service {service:?}: {cause}")]
    Service { service: String, cause: String },
    #[error("cannot create the {port} port of {service:?}: {cause}")]
    Port {
        port: &'static str,
        service: String,
        cause: String,
    },
}

/// Per-tick link status (no allocation, `Copy`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkError {
    /// No sample within the bounded wait: the peer is late, stopped or dead.
    Timeout,
    /// SIGINT/SIGTERM received (iceoryx2's signal handler).
    Terminated,
    /// The subscriber failed to receive.
    Receive,
    /// The publisher could not loan a sample.
    Loan,
    /// The publisher could not send.
    Send,
    /// The notifier failed.
    Notify,
    /// The listener failed.
    Wait,
}

impl core::fmt::Display for LinkError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let s = match self {
            Self::Timeout => {
                "no sample from the peer within the bounded wait (peer dead or stalled)"
            }
            Self::Terminated => "termination signal received",
            Self::Receive => "subscriber receive failed",
            Self::Loan => "publisher loan failed",
            Self::Send => "publisher send failed",
            Self::Notify => "notifier failed",
            Self::Wait => "listener wait failed",
        };
        f.write_str(s)
    }
}

type Ipc = iceoryx2::service::ipc::Service;

/// The iceoryx2 node of [`open_node`] (for a plant or a test written in Rust).
pub type IpcNode = Node<Ipc>;

/// True when SIGINT or SIGTERM was received since the last call (iceoryx2's handler; it reports
/// a request once: callers latch it). A zero-length `Node::wait` that another signal interrupts
/// (`NodeWaitFailure::Interrupt`) is not a termination request.
pub fn termination_requested(node: &Node<Ipc>) -> bool {
    matches!(
        node.wait(Duration::ZERO),
        Err(NodeWaitFailure::TerminationRequest)
    )
}

fn service_name(name: &str) -> Result<ServiceName, SetupError> {
    ServiceName::new(name).map_err(|e| SetupError::Name {
        name: name.to_string(),
        cause: format!("{e:?}"),
    })
}

fn service_err(service: &str) -> impl Fn(&dyn core::fmt::Debug) -> SetupError + '_ {
    move |e| SetupError::Service {
        service: service.to_string(),
        cause: format!("{e:?}"),
    }
}

fn port_err<'a>(
    port: &'static str,
    service: &'a str,
) -> impl Fn(&dyn core::fmt::Debug) -> SetupError + 'a {
    move |e| SetupError::Port {
        port,
        service: service.to_string(),
        cause: format!("{e:?}"),
    }
}

/// Node with dead-node cleanup done (setup). iceoryx2 logs errors only, unless
/// `IOX2_LOG_LEVEL` says otherwise (its "no config file" warning is expected here).
pub fn open_node(node_name: &str) -> Result<Node<Ipc>, SetupError> {
    set_log_level_from_env_or(LogLevel::Error);
    let name = NodeName::new(node_name).map_err(|e| SetupError::Name {
        name: node_name.to_string(),
        cause: format!("{e:?}"),
    })?;
    let node = NodeBuilder::new()
        .name(&name)
        .create::<Ipc>()
        .map_err(|e| SetupError::Node(format!("{e:?}")))?;
    // Crash leftovers (shared memory, service registrations of dead processes).
    let _ = node.try_cleanup_dead_nodes();
    Ok(node)
}

/// Opens (or creates) a block service with the settings both sides use.
pub fn open_block_service<T: core::fmt::Debug + ZeroCopySend>(
    node: &Node<Ipc>,
    name: &str,
) -> Result<iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, T, ()>, SetupError>
{
    node.service_builder(&service_name(name)?)
        .publish_subscribe::<T>()
        .history_size(0)
        .subscriber_max_buffer_size(SUBSCRIBER_BUFFER)
        .max_publishers(MAX_PORTS)
        .max_subscribers(MAX_PORTS)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| service_err(name)(&e))
}

/// Opens (or creates) an event service with default settings.
pub fn open_event_service(
    node: &Node<Ipc>,
    name: &str,
) -> Result<iceoryx2::service::port_factory::event::PortFactory<Ipc>, SetupError> {
    node.service_builder(&service_name(name)?)
        .event()
        .open_or_create()
        .map_err(|e| service_err(name)(&e))
}

/// Generic receive side: subscriber + listener with the bounded wait of a [`WaitMode`].
pub struct Inbox<T: core::fmt::Debug + ZeroCopySend + Copy + 'static> {
    sub: Subscriber<Ipc, T, ()>,
    listener: Listener<Ipc>,
    interrupts: core::cell::Cell<u64>,
}

/// Generic send side: publisher + notifier.
pub struct Outbox<T: core::fmt::Debug + ZeroCopySend + Copy + 'static> {
    publisher: Publisher<Ipc, T, ()>,
    notifier: Notifier<Ipc>,
}

impl<T: core::fmt::Debug + ZeroCopySend + Copy + 'static> Inbox<T> {
    /// Subscriber on `service`, listener on `event` (setup).
    pub fn open(node: &Node<Ipc>, service: &str, event: &str) -> Result<Self, SetupError> {
        let ps = open_block_service::<T>(node, service)?;
        let sub = ps
            .subscriber_builder()
            .buffer_size(SUBSCRIBER_BUFFER)
            .create()
            .map_err(|e| port_err("subscriber", service)(&e))?;
        let ev = open_event_service(node, event)?;
        let listener = ev
            .listener_builder()
            .create()
            .map_err(|e| port_err("listener", event)(&e))?;
        Ok(Self {
            sub,
            listener,
            interrupts: core::cell::Cell::new(0),
        })
    }

    /// Waits interrupted by a signal other than SIGINT/SIGTERM (e.g. SIGSTOP/SIGCONT) and
    /// retried so far.
    pub fn interrupts(&self) -> u64 {
        self.interrupts.get()
    }

    /// Copies every pending sample into `out` in arrival order (the newest wins); true when
    /// there was at least one.
    pub fn drain(&self, out: &mut T) -> Result<bool, LinkError> {
        let mut got = false;
        loop {
            match self.sub.receive() {
                Ok(Some(sample)) => {
                    *out = *sample;
                    got = true;
                }
                Ok(None) => return Ok(got),
                Err(_) => return Err(LinkError::Receive),
            }
        }
    }

    /// Takes the oldest pending sample into `out`; true when there was one.
    pub fn take_one(&self, out: &mut T) -> Result<bool, LinkError> {
        match self.sub.receive() {
            Ok(Some(sample)) => {
                *out = *sample;
                Ok(true)
            }
            Ok(None) => Ok(false),
            Err(_) => Err(LinkError::Receive),
        }
    }

    /// Waits at most `timeout` for one sample (the oldest pending) into `out`. Bounded in every
    /// mode; checks SIGINT/SIGTERM through `node`. No allocation.
    pub fn wait_one(
        &self,
        node: &Node<Ipc>,
        out: &mut T,
        mode: WaitMode,
        spin_budget: Duration,
        timeout: Duration,
    ) -> Result<(), LinkError> {
        let t0 = Instant::now();
        if self.take_one(out)? {
            return Ok(());
        }
        let spin_for = match mode {
            WaitMode::Spin => timeout,
            WaitMode::Hybrid => spin_budget.min(timeout),
            WaitMode::Listener => Duration::ZERO,
        };
        let mut n: u32 = 0;
        while t0.elapsed() < spin_for {
            if self.take_one(out)? {
                return Ok(());
            }
            n = n.wrapping_add(1);
            if n.is_multiple_of(4096) && termination_requested(node) {
                return Err(LinkError::Terminated);
            }
            core::hint::spin_loop();
        }
        if mode == WaitMode::Spin {
            return Err(LinkError::Timeout);
        }
        // Sleep in the listener in slices, so a termination signal is seen within one slice.
        const SLICE: Duration = Duration::from_millis(50);
        const MIN_SLICE: Duration = Duration::from_micros(10);
        loop {
            if self.take_one(out)? {
                return Ok(());
            }
            let elapsed = t0.elapsed();
            if elapsed >= timeout {
                return Err(LinkError::Timeout);
            }
            // iceoryx2 0.10: a timed_wait of less than 1 µs never returns (the socket's receive
            // timeout truncates to 0 µs = block), so the shortest slice is 10 µs.
            let slice = (timeout - elapsed).clamp(MIN_SLICE, SLICE);
            match self.listener.timed_wait(|_| {}, slice) {
                Ok(_) => {}
                // EINTR: SIGSTOP/SIGCONT, or any handled signal. Only SIGINT/SIGTERM end the
                // wait; any other interruption is counted and the wait goes on (same deadline).
                Err(ListenerWaitError::InterruptSignal) if !termination_requested(node) => {
                    self.interrupts.set(self.interrupts.get().wrapping_add(1));
                }
                Err(ListenerWaitError::InterruptSignal) => return Err(LinkError::Terminated),
                Err(_) => return Err(LinkError::Wait),
            }
            if termination_requested(node) {
                return Err(LinkError::Terminated);
            }
        }
    }
}

impl<T: core::fmt::Debug + ZeroCopySend + Copy + 'static> Outbox<T> {
    /// Publisher on `service`, notifier on `event` (setup).
    pub fn open(node: &Node<Ipc>, service: &str, event: &str) -> Result<Self, SetupError> {
        let ps = open_block_service::<T>(node, service)?;
        let publisher = ps
            .publisher_builder()
            .max_loaned_samples(1)
            .create()
            .map_err(|e| port_err("publisher", service)(&e))?;
        let ev = open_event_service(node, event)?;
        let notifier = ev
            .notifier_builder()
            .create()
            .map_err(|e| port_err("notifier", event)(&e))?;
        Ok(Self {
            publisher,
            notifier,
        })
    }

    /// Publishes a copy of `value`; notifies the peer's listener when `notify`. No allocation.
    pub fn send(&self, value: &T, notify: bool) -> Result<(), LinkError> {
        let sample = self.publisher.loan_uninit().map_err(|_| LinkError::Loan)?;
        let sample = sample.write_payload(*value);
        sample.send().map_err(|_| LinkError::Send)?;
        if notify {
            self.notifier.notify().map_err(|_| LinkError::Notify)?;
        }
        Ok(())
    }
}

/// The controller's end of one plant/controller pair.
pub struct ControllerPort {
    // Field order = drop order: ports before the node.
    sensor: Inbox<SensorBlock>,
    command: Outbox<CommandBlock>,
    node: Node<Ipc>,
    wait: WaitMode,
    spin_budget: Duration,
    calls: core::cell::Cell<u32>,
    terminated: core::cell::Cell<bool>,
}

/// `wait_sensor` checks for SIGINT/SIGTERM every this many calls even when samples keep
/// arriving (a lockstep peer answers at once, so the waits themselves never reach the check).
pub const TERMINATION_CHECK_EVERY: u32 = 128;

impl ControllerPort {
    /// Creates the node (dead-node cleanup first), opens or creates the four services and the
    /// ports: subscriber + listener on the sensor side, publisher + notifier on the command side.
    pub fn open(cfg: &LockstepConfig) -> Result<Self, SetupError> {
        let names = ServiceNames::new(&cfg.instance);
        let node = open_node(&cfg.node_name)?;
        let sensor = Inbox::open(&node, &names.sensor, &names.sensor_event)?;
        let command = Outbox::open(&node, &names.command, &names.command_event)?;
        Ok(Self {
            sensor,
            command,
            node,
            wait: cfg.wait,
            spin_budget: cfg.spin_budget,
            calls: core::cell::Cell::new(0),
            terminated: core::cell::Cell::new(false),
        })
    }

    /// Waits at most `timeout` for the next sensor sample (the oldest pending one) into `out`.
    pub fn wait_sensor(&self, out: &mut SensorBlock, timeout: Duration) -> Result<(), LinkError> {
        let n = self.calls.get().wrapping_add(1);
        self.calls.set(n);
        if n.is_multiple_of(TERMINATION_CHECK_EVERY) && self.terminated() {
            return Err(LinkError::Terminated);
        }
        let r = self
            .sensor
            .wait_one(&self.node, out, self.wait, self.spin_budget, timeout);
        if r == Err(LinkError::Terminated) {
            self.terminated.set(true);
        }
        r
    }

    /// Takes the newest pending sensor sample without waiting (free-running mode: older ones
    /// are superseded); true when there was one.
    pub fn poll_latest_sensor(&self, out: &mut SensorBlock) -> Result<bool, LinkError> {
        self.sensor.drain(out)
    }

    /// True once SIGINT/SIGTERM was received (iceoryx2's handler; latched).
    pub fn terminated(&self) -> bool {
        if !self.terminated.get() && termination_requested(&self.node) {
            self.terminated.set(true);
        }
        self.terminated.get()
    }

    /// Sensor waits interrupted by a signal other than SIGINT/SIGTERM and retried so far.
    pub fn interrupts(&self) -> u64 {
        self.sensor.interrupts()
    }

    /// Sends `cmd` (its `seq` must be the sensor `seq` it answers) and notifies in
    /// listener/hybrid mode.
    pub fn send_command(&self, cmd: &CommandBlock) -> Result<(), LinkError> {
        self.command.send(cmd, self.wait.notifies())
    }

    /// Answers a handshake sample: seq 0, `CMD_FLAG_HELLO`, zero damping.
    pub fn answer_hello(&self) -> Result<(), LinkError> {
        let cmd = CommandBlock {
            flags: CMD_FLAG_HELLO,
            ..CommandBlock::default()
        };
        self.send_command(&cmd)
    }

    /// Tells the plant the controller stops (`CMD_FLAG_SHUTDOWN`, zero damping).
    pub fn send_shutdown(&self, seq: u64) -> Result<(), LinkError> {
        let cmd = CommandBlock {
            seq,
            flags: CMD_FLAG_SHUTDOWN,
            ..CommandBlock::default()
        };
        self.send_command(&cmd)
    }

    /// The iceoryx2 node (for termination checks).
    pub fn node(&self) -> &Node<Ipc> {
        &self.node
    }
}
