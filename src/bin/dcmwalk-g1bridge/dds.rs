//! The DDS transport (cargo feature `dds`, crate rustdds): one participant on the configured
//! domain, restricted to the configured interface address (loopback for the double: no
//! multicast leaves the machine), a best-effort reader of `rt/lowstate` and a reliable
//! writer of `rt/lowcmd`, both keep-last 1, carrying the raw XCDR1 bytes of `msg.rs` (the
//! codec is this crate's, not serde's).
use crate::config::DdsConfig;
use crate::msg::{LOWCMD_TYPE, LOWSTATE_TYPE};
use rustdds::no_key::{self, DataReader, DataWriter};
use rustdds::policy::{Durability, History, Reliability};
use rustdds::{
    DomainParticipantBuilder, QosPolicies, QosPolicyBuilder, RepresentationIdentifier, TopicKind,
};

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
