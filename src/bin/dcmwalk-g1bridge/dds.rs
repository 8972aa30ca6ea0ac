//! The DDS transport (cargo feature `dds`, crate rustdds): one participant on the configured
//! domain, restricted to the configured interface address (loopback for the double: no
//! multicast leaves the machine), a best-effort reader of `rt/lowstate` and a reliable
//! writer of `rt/lowcmd`, both keep-last 1, carrying the raw XCDR1 bytes of `msg.rs` (the
//! codec is this crate's, not serde's). [`StateWait`] sleeps until the reader has a sample.
use crate::config::DdsConfig;
use crate::msg::{LOWCMD_TYPE, LOWSTATE_TYPE};
use rustdds::mio1::{Events, Interest, Poll, Token};
use rustdds::no_key::{self, DataReader, DataWriter};
use rustdds::policy::{Durability, History, Reliability};
use rustdds::{
    DomainParticipantBuilder, QosPolicies, QosPolicyBuilder, RepresentationIdentifier, TopicKind,
};
use std::time::Duration;

/// An XCDR1 little-endian payload: the 4-byte header and the body.
#[derive(Debug, Clone)]
pub struct Raw(pub Vec<u8>);

/// A payload in another representation than CDR_LE (never produced: rustdds filters by
/// `supported_encodings`).
#[derive(Debug, thiserror::Error)]
#[error("payload representation {0:?} is not CDR_LE")]
pub struct RawError(RepresentationIdentifier);

/// The adapter that hands rustdds's payload bytes over unparsed.
pub struct RawAdapter;

#[derive(Clone)]
pub struct RawDecoder;

impl no_key::DeserializerAdapter<Raw> for RawAdapter {
    type Error = RawError;
    type Decoded = Raw;
    fn supported_encodings() -> &'static [RepresentationIdentifier] {
        &[RepresentationIdentifier::CDR_LE]
    }
    fn transform_decoded(decoded: Raw) -> Raw {
        decoded
    }
}

impl no_key::DefaultDecoder<Raw> for RawAdapter {
    type Decoder = RawDecoder;
    const DECODER: RawDecoder = RawDecoder;
}

impl<'de> no_key::Decode<'de, Raw> for RawDecoder {
    type Error = RawError;
    fn decode_bytes(self, body: &'de [u8], enc: RepresentationIdentifier) -> Result<Raw, RawError> {
        if enc != RepresentationIdentifier::CDR_LE {
            return Err(RawError(enc));
        }
        let mut v = Vec::with_capacity(4 + body.len());
        v.extend_from_slice(&crate::wire::CDR_LE_HEADER);
        v.extend_from_slice(body);
        Ok(Raw(v))
    }
}

impl no_key::SerializerAdapter<Raw> for RawAdapter {
    type Error = RawError;
    fn output_encoding() -> RepresentationIdentifier {
        RepresentationIdentifier::CDR_LE
    }
    fn to_bytes(value: &Raw) -> Result<rustdds::bytes::Bytes, RawError> {
        // `value` is header + body; rustdds writes the header itself.
        Ok(rustdds::bytes::Bytes::copy_from_slice(
            value.0.get(4..).unwrap_or(&[]),
        ))
    }
}

/// Setup failure of the DDS side.
#[derive(Debug, thiserror::Error)]
#[error("DDS set-up failed ({what}): {cause}")]
pub struct DdsError {
    what: &'static str,
    cause: String,
}

fn err(what: &'static str) -> impl Fn(&dyn std::fmt::Debug) -> DdsError {
    move |e| DdsError {
        what,
        cause: format!("{e:?}"),
    }
}

/// The reader and writer of one bridge.
pub struct Dds {
    pub lowstate: DataReader<Raw, RawAdapter>,
    pub lowcmd: DataWriter<Raw, RawAdapter>,
    _participant: rustdds::DomainParticipant,
}

fn qos(reliable: bool) -> QosPolicies {
    let r = if reliable {
        Reliability::Reliable {
            max_blocking_time: rustdds::Duration::from_millis(0),
        }
    } else {
        Reliability::BestEffort
    };
    QosPolicyBuilder::new()
        .reliability(r)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 32 })
        .build()
}

impl Dds {
    pub fn open(cfg: &DdsConfig) -> Result<Self, DdsError> {
        let dp = DomainParticipantBuilder::new(cfg.domain)
            .with_only_networks([cfg.interface_ip])
            .build()
            .map_err(|e| err("participant")(&e))?;
        let t_state = dp
            .create_topic(
                cfg.lowstate_topic.clone(),
                LOWSTATE_TYPE.to_string(),
                &qos(false),
                TopicKind::NoKey,
            )
            .map_err(|e| err("lowstate topic")(&e))?;
        let t_cmd = dp
            .create_topic(
                cfg.lowcmd_topic.clone(),
                LOWCMD_TYPE.to_string(),
                &qos(true),
                TopicKind::NoKey,
            )
            .map_err(|e| err("lowcmd topic")(&e))?;
        let sub = dp
            .create_subscriber(&qos(false))
            .map_err(|e| err("subscriber")(&e))?;
        let publ = dp
            .create_publisher(&qos(true))
            .map_err(|e| err("publisher")(&e))?;
        let lowstate = sub
            .create_datareader_no_key::<Raw, RawAdapter>(&t_state, Some(qos(false)))
            .map_err(|e| err("lowstate reader")(&e))?;
        let lowcmd = publ
            .create_datawriter_no_key::<Raw, RawAdapter>(&t_cmd, Some(qos(true)))
            .map_err(|e| err("lowcmd writer")(&e))?;
        Ok(Self {
            lowstate,
            lowcmd,
            _participant: dp,
        })
    }
}

/// Sleeps until the lowstate reader has a new sample (or a timeout), through rustdds's mio 1
/// readiness: a socketpair written once per received sample and drained by every `take`.
///
/// Not rustdds's default `mio::Evented` (mio 0.6) readiness: in rustdds 0.15.1 it is a
/// `mio_extras` channel filled once per sample and never read by `take` (which drains only its
/// other queue), and `mio_extras` raises readiness only when that channel goes from empty to
/// one entry: after the first sample no readiness comes again and the reader is woken only by
/// the poll's timeout. The bridge then forwarded the 500 Hz states in bursts of 2–3 every
/// ~5 ms and dcmwalkd, ticking every 2 ms on the newest sample, saw one state in 2.7
/// (docs/g1-bridge.md "The tick period").
pub struct StateWait {
    poll: Poll,
    events: Events,
}

impl StateWait {
    /// Registers `reader` (setup).
    pub fn new(reader: &mut DataReader<Raw, RawAdapter>) -> std::io::Result<Self> {
        let poll = Poll::new()?;
        poll.registry()
            .register(reader, Token(0), Interest::READABLE)?;
        Ok(Self {
            poll,
            events: Events::with_capacity(4),
        })
    }

    /// Waits at most `timeout` for the reader's readiness; true when it came (a sample was
    /// received since the last `take`), false on the timeout or an interrupted wait.
    pub fn wait(&mut self, timeout: Duration) -> bool {
        match self.poll.poll(&mut self.events, Some(timeout)) {
            Ok(()) => !self.events.is_empty(),
            Err(_) => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A test's own domain (the Python tests use theirs; two test runs at once seldom agree).
    fn domain() -> u16 {
        200 + (std::process::id() % 30) as u16
    }

    fn config(domain: u16) -> DdsConfig {
        DdsConfig {
            domain,
            interface_ip: "127.0.0.1".parse().unwrap(),
            lowstate_topic: "rt/lowstate_waittest".into(),
            lowcmd_topic: "rt/lowcmd_waittest".into(),
        }
    }

    /// Takes every pending sample; how many.
    fn take_all(r: &mut DataReader<Raw, RawAdapter>) -> usize {
        let mut n = 0;
        while let Ok(Some(_)) = r.take_next_sample() {
            n += 1;
        }
        n
    }

    /// Every sample wakes the reader, not only the first (rustdds's mio 0.6 readiness stops
    /// after it: `StateWait`). A sample lost on the loopback (best effort) is
    /// written again, at most twice; a wait that never wakes fails the round.
    #[test]
    fn every_lowstate_sample_wakes_the_reader() {
        let cfg = config(domain());
        let mut bridge = Dds::open(&cfg).expect("bridge participant");
        let mut wait = StateWait::new(&mut bridge.lowstate).expect("register");
        let dp = DomainParticipantBuilder::new(cfg.domain)
            .with_only_networks([cfg.interface_ip])
            .build()
            .expect("robot participant");
        let topic = dp
            .create_topic(
                cfg.lowstate_topic.clone(),
                LOWSTATE_TYPE.to_string(),
                &qos(false),
                TopicKind::NoKey,
            )
            .unwrap();
        let publ = dp.create_publisher(&qos(false)).unwrap();
        let w = publ
            .create_datawriter_no_key::<Raw, RawAdapter>(&topic, Some(qos(false)))
            .unwrap();
        let sample = Raw([0u8, 1, 0, 0, 1, 2, 3, 4].to_vec());
        // Discovery: write until the first sample arrives (bounded).
        let matched = (0..300).any(|_| {
            let _ = w.write(sample.clone(), None);
            wait.wait(Duration::from_millis(100));
            take_all(&mut bridge.lowstate) > 0
        });
        assert!(matched, "the reader never matched the writer");
        for round in 0..300 {
            let woke = (0..3).any(|_| {
                w.write(sample.clone(), None).expect("write");
                let woke = wait.wait(Duration::from_secs(1));
                take_all(&mut bridge.lowstate) > 0 && woke
            });
            assert!(woke, "sample {round}: no readiness for a received sample");
        }
    }
}
