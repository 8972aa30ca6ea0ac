//! MCAP telemetry writer (non-RT thread; it may allocate): the records of the tick ring become
//! an MCAP file that Foxglove opens (docs/telemetry.md).
//!
//! Channels (JSON encoding, JSON-schema schemas; `log_time` = plant time in ns):
//! - `/tick` (`dcmwalk.Tick`): one message per record, the CSV columns of [`header`] as keys
//!   with the same text values (`null` for an empty cell), so the CSV and the MCAP hold the same
//!   numbers and a column added to the CSV appears here too.
//! - `/state` (`dcmwalk.State`): per record, the base pose and the joint positions.
//! - `/tf` (`foxglove.FrameTransforms`): every `every_3d` records, `world → base_link` and one
//!   transform per URDF joint (parent link → child link) from forward kinematics of `/state`.
//! - `/scene/markers` (`foxglove.SceneUpdate`): every `every_3d` records, CoM / DCM / desired
//!   DCM / desired and reference VRP spheres and the commanded foot forces as arrows.
//! - `/scene/footsteps`, `/scene/terrain` (`foxglove.SceneUpdate`): planned footsteps, landed
//!   footsteps (measured sole at each touch-down), stairs boxes; and `/robot_description`
//!   (`std_msgs/msg/String`, the URDF text, what Foxglove's URDF layer reads from a topic):
//!   at the first record, then once per second of plant time (so a seek finds them), landed
//!   footsteps also at each touch-down.
//!
//! The URDF is also attached (MCAP attachment, `application/xml`); a `dcmwalk.run` metadata
//! record holds the setup, a `dcmwalk.writer` one the count of records written and the writer
//! thread's CPU time.

use crate::csv::{header, row};
use crate::record::Record;
use dcmwalk::control::distribution::SoleRect;
use dcmwalk::geom::{to_glam, to_na};
use dcmwalk::model::{FrameId, Model, ModelError};
use dcmwalk::plan::walk_config::{LegReach, WalkError};
use dcmwalk::plan::{Footstep, InitialFeet, Side, StairBox, Support, WalkConfig};
use dcmwalk::rbd::{centroidal, frame_placement, kinematics, Data, RobotState};
use dcmwalk::robot::Feet;
use glam::{DMat3, DQuat, DVec3};
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::{Seek, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// An MCAP writer that cannot start, with the cause named.
#[derive(Debug, thiserror::Error)]
pub enum McapSetupError {
    #[error("telemetry URDF {path}: {source}")]
    ReadUrdf {
        path: std::path::PathBuf,
        source: std::io::Error,
    },
    #[error("telemetry URDF: {0}")]
    ParseUrdf(#[from] urdf_rs::UrdfError),
    #[error("telemetry URDF joint {joint}: {source}")]
    Joint { joint: String, source: ModelError },
    #[error("telemetry: {0}")]
    Model(#[from] ModelError),
    #[error("telemetry: {0}")]
    Walk(#[from] WalkError),
    #[error("telemetry.mcap_3d_every must be >= 1")]
    Decimation,
    #[error("telemetry MCAP: {0}")]
    Mcap(#[from] mcap::McapError),
}

/// What the daemon's setup gives the writer besides the robot: the walk as configured, the
/// 3-D decimation and the effective config's text (`--print-config`).
pub struct RunFacts<'a> {
    pub walk: &'a WalkConfig,
    pub every_3d: u32,
    pub config_toml: String,
}

/// What the writer needs besides the records (built at setup, moved into the thread).
pub struct Setup<const NJ: usize> {
    pub model: Model<NJ>,
    /// URDF text (attached and published) and its file name.
    pub urdf: String,
    pub urdf_name: String,
    pub footsteps: Vec<Footstep>,
    pub boxes: Vec<StairBox>,
    pub sole: SoleRect,
    /// 3-D channels (`/tf`, `/scene/markers`) every this many records (≥ 1).
    pub every_3d: u32,
    /// Free-form setup facts for the `dcmwalk.run` metadata record.
    pub metadata: BTreeMap<String, String>,
}

impl<const NJ: usize> Setup<NJ> {
    /// From the daemon's setup: the URDF file `path` (the model's), the robot spec's feet, the
    /// plan's footsteps, the stairs boxes (same definition as the plant's, from the initial
    /// soles of `state0`).
    pub fn from_daemon<const NV: usize>(
        run: RunFacts<'_>,
        path: &std::path::Path,
        model: &Model<NJ>,
        feet: &Feet,
        footsteps: &[Footstep],
        state0: &RobotState<NJ>,
    ) -> Result<Self, McapSetupError> {
        let urdf = std::fs::read_to_string(path).map_err(|source| McapSetupError::ReadUrdf {
            path: path.to_path_buf(),
            source,
        })?;
        // The walk's terrain, resolved as the controller resolves it (from the hand-over soles).
        let mut data = Data::<NJ, NV>::new(model);
        kinematics(model, &mut data, state0);
        centroidal(model, &mut data);
        // The feet of the robot the daemon runs (its spec's).
        let [right, left] = feet
            .frames
            .map(|f| to_na(frame_placement(model, &data, f).0));
        let initial = InitialFeet::new(left, right);
        let z_bar = dcmwalk::geom::z_bar(data.r_com_w.z, [right.z, left.z]);
        let reach = LegReach::from_model::<NJ, NV>(model, feet, state0)?;
        let boxes = run
            .walk
            .resolve(&initial, (z_bar, model.g()), &reach)?
            .terrain;
        let mut metadata = BTreeMap::new();
        metadata.insert("walk".into(), format!("{:?}", run.walk));
        metadata.insert("urdf".into(), path.display().to_string());
        metadata.insert("config_toml".into(), run.config_toml);
        Ok(Self {
            model: model.clone(),
            urdf,
            urdf_name: path
                .file_name()
                .map_or("robot.urdf".into(), |n| n.to_string_lossy().into_owned()),
            footsteps: footsteps.to_vec(),
            boxes,
            sole: feet.contact.sole,
            every_3d: run.every_3d,
            metadata,
        })
    }
}

/// URDF joints as (parent, child) frame ids of the model: every link is a model frame.
fn urdf_joints<const NJ: usize>(
    model: &Model<NJ>,
    urdf: &str,
) -> Result<Vec<(FrameId, FrameId)>, McapSetupError> {
    let robot = urdf_rs::read_from_string(urdf)?;
    robot
        .joints
        .iter()
        .map(|j| {
            let f = |name: &str| {
                model
                    .frame_id(name)
                    .map_err(|source| McapSetupError::Joint {
                        joint: j.name.clone(),
                        source,
                    })
            };
            Ok((f(&j.parent.link)?, f(&j.child.link)?))
        })
        .collect()
}

/// Minimal JSON schemas of the Foxglove messages as written here (Foxglove recognises the
/// schema by its name; the schema documents the fields for other readers).
const TIME: &str =
    r#"{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}}"#;
const VEC3: &str = r#"{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}}"#;
const QUAT: &str = r#"{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}}"#;
const COLOR: &str = r#"{"type":"object","properties":{"r":{"type":"number"},"g":{"type":"number"},"b":{"type":"number"},"a":{"type":"number"}}}"#;

fn pose_schema() -> String {
    format!(r#"{{"type":"object","properties":{{"position":{VEC3},"orientation":{QUAT}}}}}"#)
}

fn frame_transforms_schema() -> String {
    format!(
        r#"{{"title":"foxglove.FrameTransforms","type":"object","properties":{{"transforms":{{"type":"array","items":{{"type":"object","properties":{{"timestamp":{TIME},"parent_frame_id":{{"type":"string"}},"child_frame_id":{{"type":"string"}},"translation":{VEC3},"rotation":{QUAT}}}}}}}}}}}"#
    )
}

fn scene_update_schema() -> String {
    let pose = pose_schema();
    let sphere = format!(
        r#"{{"type":"object","properties":{{"pose":{pose},"size":{VEC3},"color":{COLOR}}}}}"#
    );
    let arrow = format!(
        r#"{{"type":"object","properties":{{"pose":{pose},"shaft_length":{{"type":"number"}},"shaft_diameter":{{"type":"number"}},"head_length":{{"type":"number"}},"head_diameter":{{"type":"number"}},"color":{COLOR}}}}}"#
    );
    let empty = r#"{"type":"array","items":{"type":"object"}}"#;
    format!(
        r#"{{"title":"foxglove.SceneUpdate","type":"object","properties":{{"deletions":{empty},"entities":{{"type":"array","items":{{"type":"object","properties":{{"timestamp":{TIME},"frame_id":{{"type":"string"}},"id":{{"type":"string"}},"lifetime":{TIME},"frame_locked":{{"type":"boolean"}},"metadata":{empty},"arrows":{{"type":"array","items":{arrow}}},"cubes":{{"type":"array","items":{sphere}}},"spheres":{{"type":"array","items":{sphere}}},"cylinders":{empty},"lines":{empty},"triangles":{empty},"texts":{empty},"models":{empty}}}}}}}}}}}"#
    )
}

fn tick_schema<const NJ: usize>() -> String {
    let mut props = String::new();
    for (i, c) in header::<NJ>().split(',').enumerate() {
        if i > 0 {
            props.push(',');
        }
        let _ = write!(props, r#""{c}":{{"type":["number","null"]}}"#);
    }
    format!(
        r#"{{"title":"dcmwalk.Tick","description":"One controller tick: the telemetry CSV columns (docs/telemetry.md)","type":"object","properties":{{{props}}}}}"#
    )
}

fn state_schema() -> String {
    format!(
        r#"{{"title":"dcmwalk.State","description":"Base pose (world, base -> world) and joint positions [rad], model joint order","type":"object","properties":{{"seq":{{"type":"integer"}},"base":{},"q":{{"type":"array","items":{{"type":"number"}}}}}}}}"#,
        pose_schema()
    )
}

const STRING_SCHEMA: &str =
    r#"{"title":"std_msgs/msg/String","type":"object","properties":{"data":{"type":"string"}}}"#;

/// A JSON number, `null` when not finite.
fn num(out: &mut String, x: f64) {
    if x.is_finite() {
        let _ = write!(out, "{x:?}");
    } else {
        out.push_str("null");
    }
}

fn vec3(out: &mut String, v: DVec3) {
    out.push_str("{\"x\":");
    num(out, v.x);
    out.push_str(",\"y\":");
    num(out, v.y);
    out.push_str(",\"z\":");
    num(out, v.z);
    out.push('}');
}

fn quat(out: &mut String, q: DQuat) {
    out.push_str("{\"x\":");
    num(out, q.x);
    out.push_str(",\"y\":");
    num(out, q.y);
    out.push_str(",\"z\":");
    num(out, q.z);
    out.push_str(",\"w\":");
    num(out, q.w);
    out.push('}');
}

fn pose(out: &mut String, p: DVec3, q: DQuat) {
    out.push_str("{\"position\":");
    vec3(out, p);
    out.push_str(",\"orientation\":");
    quat(out, q);
    out.push('}');
}

fn time(out: &mut String, ns: u64) {
    let _ = write!(
        out,
        "{{\"sec\":{},\"nsec\":{}}}",
        ns / 1_000_000_000,
        ns % 1_000_000_000
    );
}

type Rgba = [f64; 4];
const BLACK: Rgba = [0.0, 0.0, 0.0, 1.0];
const BLUE: Rgba = [0.12, 0.47, 0.71, 1.0];
const LIGHT_BLUE: Rgba = [0.55, 0.75, 0.95, 0.8];
const RED: Rgba = [0.84, 0.15, 0.16, 1.0];
const ORANGE: Rgba = [1.0, 0.5, 0.05, 0.9];
const GREY: Rgba = [0.6, 0.6, 0.6, 1.0];

fn color(out: &mut String, c: Rgba) {
    let _ = write!(
        out,
        "{{\"r\":{:?},\"g\":{:?},\"b\":{:?},\"a\":{:?}}}",
        c[0], c[1], c[2], c[3]
    );
}

/// Sphere / cube primitive: axis-aligned box or ball of `size` at `p`.
fn shape(out: &mut String, p: DVec3, size: DVec3, c: Rgba) {
    out.push_str("{\"pose\":");
    pose(out, p, DQuat::IDENTITY);
    out.push_str(",\"size\":");
    vec3(out, size);
    out.push_str(",\"color\":");
    color(out, c);
    out.push('}');
}

/// One scene entity in world with its spheres, cubes and arrows already written as JSON lists.
fn entity(out: &mut String, ns: u64, id: &str, arrows: &str, cubes: &str, spheres: &str) {
    out.push_str("{\"timestamp\":");
    time(out, ns);
    let _ = write!(
        out,
        ",\"frame_id\":\"world\",\"id\":\"{id}\",\"lifetime\":{{\"sec\":0,\"nsec\":0}},\"frame_locked\":false,\"metadata\":[],\"arrows\":[{arrows}],\"cubes\":[{cubes}],\"spheres\":[{spheres}],\"cylinders\":[],\"lines\":[],\"triangles\":[],\"texts\":[],\"models\":[]}}"
    );
}

fn v(x: &nalgebra::Vector3<f64>) -> DVec3 {
    to_glam(x)
}

struct Channels {
    tick: u16,
    state: u16,
    tf: u16,
    markers: u16,
    footsteps: u16,
    terrain: u16,
    robot: u16,
}

/// The writer: an MCAP file plus the forward-kinematics buffers of the 3-D channels.
pub struct McapLog<W: Write + Seek, const NJ: usize, const NV: usize> {
    w: mcap::Writer<W>,
    ch: Channels,
    seq: [u32; 7],
    setup: Setup<NJ>,
    joints: Vec<(FrameId, FrameId)>,
    data: Data<NJ, NV>,
    placements: Vec<(DVec3, DMat3)>,
    landed: Vec<(Side, DVec3)>,
    last_support: Option<Support>,
    next_static_ns: u64,
    n: u64,
    buf: String,
    line: String,
    cols: Vec<String>,
}

fn io_err(e: mcap::McapError) -> std::io::Error {
    std::io::Error::other(e)
}

impl<W: Write + Seek, const NJ: usize, const NV: usize> McapLog<W, NJ, NV> {
    /// Starts the file: header, schemas, channels, URDF attachment, run metadata.
    pub fn new(out: W, setup: Setup<NJ>) -> Result<Self, McapSetupError> {
        let joints = urdf_joints(&setup.model, &setup.urdf)?;
        if setup.every_3d == 0 {
            return Err(McapSetupError::Decimation);
        }
        let e = McapSetupError::Mcap;
        let mut w = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .profile("")
            .library(concat!("dcmwalkd ", env!("CARGO_PKG_VERSION")))
            .create(out)
            .map_err(e)?;
        let none = BTreeMap::new();
        let channel = |w: &mut mcap::Writer<W>, schema: &str, data: &str, topic: &str| {
            let id = w.add_schema(schema, "jsonschema", data.as_bytes())?;
            w.add_channel(id, topic, "json", &none)
        };
        let su = scene_update_schema();
        let ch = (|| {
            Ok::<_, mcap::McapError>(Channels {
                tick: channel(&mut w, "dcmwalk.Tick", &tick_schema::<NJ>(), "/tick")?,
                state: channel(&mut w, "dcmwalk.State", &state_schema(), "/state")?,
                tf: channel(
                    &mut w,
                    "foxglove.FrameTransforms",
                    &frame_transforms_schema(),
                    "/tf",
                )?,
                markers: channel(&mut w, "foxglove.SceneUpdate", &su, "/scene/markers")?,
                footsteps: channel(&mut w, "foxglove.SceneUpdate", &su, "/scene/footsteps")?,
                terrain: channel(&mut w, "foxglove.SceneUpdate", &su, "/scene/terrain")?,
                robot: channel(
                    &mut w,
                    "std_msgs/msg/String",
                    STRING_SCHEMA,
                    "/robot_description",
                )?,
            })
        })()
        .map_err(e)?;
        w.attach(&mcap::Attachment {
            log_time: 0,
            create_time: 0,
            name: setup.urdf_name.clone(),
            media_type: "application/xml".into(),
            data: Cow::Borrowed(setup.urdf.as_bytes()),
        })
        .map_err(e)?;
        w.write_metadata(&mcap::records::Metadata {
            name: "dcmwalk.run".into(),
            metadata: setup.metadata.clone(),
        })
        .map_err(e)?;
        let data = Data::new(&setup.model);
        let nf = joints.len();
        Ok(Self {
            w,
            ch,
            seq: [0; 7],
            joints,
            data,
            placements: vec![(DVec3::ZERO, DMat3::IDENTITY); nf],
            setup,
            landed: Vec::new(),
            last_support: None,
            next_static_ns: 0,
            n: 0,
            buf: String::with_capacity(1 << 14),
            line: String::with_capacity(4096),
            cols: header::<NJ>().split(',').map(String::from).collect(),
        })
    }

    fn put(&mut self, which: usize, channel: u16, ns: u64) -> std::io::Result<()> {
        self.seq[which] += 1;
        let h = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: self.seq[which],
            log_time: ns,
            publish_time: ns,
        };
        self.w
            .write_to_known_channel(&h, self.buf.as_bytes())
            .map_err(io_err)
    }

    /// Writes one record's messages.
    pub fn record(&mut self, r: &Record<NJ>) -> std::io::Result<()> {
        let t = &r.tick;
        let ns = if t.t_sim.is_finite() && t.t_sim > 0.0 {
            (t.t_sim * 1e9).round() as u64
        } else {
            0
        };
        // /tick: the CSV row as a JSON object.
        row(r, &mut self.line);
        self.buf.clear();
        self.buf.push('{');
        for (i, (c, x)) in self.cols.iter().zip(self.line.split(',')).enumerate() {
            if i > 0 {
                self.buf.push(',');
            }
            let finite = x.parse::<f64>().is_ok_and(f64::is_finite);
            let _ = write!(self.buf, "\"{c}\":{}", if finite { x } else { "null" });
        }
        self.buf.push('}');
        self.put(0, self.ch.tick, ns)?;
        // /state.
        let q_b = DQuat::from_array(t.quat_base_w);
        let q_b = if q_b.is_finite() && q_b.length() > 0.0 {
            q_b.normalize()
        } else {
            DQuat::IDENTITY
        };
        let r_b = DVec3::from_array(t.r_base_w);
        self.buf.clear();
        let _ = write!(self.buf, "{{\"seq\":{},\"base\":", t.seq);
        pose(&mut self.buf, r_b, q_b);
        self.buf.push_str(",\"q\":[");
        for (j, x) in t.q.iter().enumerate() {
            if j > 0 {
                self.buf.push(',');
            }
            num(&mut self.buf, *x);
        }
        self.buf.push_str("]}");
        self.put(1, self.ch.state, ns)?;
        let p = &t.report;
        // Touch-down: single support → both; the landing foot is the one that swung.
        if let (Some(Support::Left), Support::Both) = (self.last_support, p.support) {
            self.landed.push((Side::Right, v(&p.r_sole_right_w)));
            self.write_footsteps(ns)?;
        } else if let (Some(Support::Right), Support::Both) = (self.last_support, p.support) {
            self.landed.push((Side::Left, v(&p.r_sole_left_w)));
            self.write_footsteps(ns)?;
        }
        self.last_support = Some(p.support);
        if ns >= self.next_static_ns {
            self.next_static_ns = ns + 1_000_000_000;
            self.write_statics(ns)?;
        }
        if self.n.is_multiple_of(self.setup.every_3d as u64) {
            self.write_tf(ns, r_b, q_b, r)?;
            self.write_markers(ns, r)?;
        }
        self.n += 1;
        Ok(())
    }

    fn write_tf(&mut self, ns: u64, r_b: DVec3, q_b: DQuat, r: &Record<NJ>) -> std::io::Result<()> {
        let state = RobotState {
            r_base_w: r_b,
            quat_base_w: q_b,
            theta: nalgebra::SVector::from(r.tick.q),
            ..RobotState::default()
        };
        kinematics(&self.setup.model, &mut self.data, &state);
        for (k, (parent, child)) in self.joints.iter().enumerate() {
            let (p_p, r_p) = frame_placement(&self.setup.model, &self.data, *parent);
            let (p_c, r_c) = frame_placement(&self.setup.model, &self.data, *child);
            let rt = r_p.transpose();
            self.placements[k] = (rt * (p_c - p_p), rt * r_c);
        }
        self.buf.clear();
        self.buf.push_str("{\"transforms\":[");
        let base = self.setup.model.base_link.clone();
        self.transform(ns, "world", &base, r_b, q_b);
        let robot = &self.setup.model;
        for (k, (parent, child)) in self.joints.iter().enumerate() {
            let (t, rot) = self.placements[k];
            self.buf.push(',');
            let pn = &robot.frames[parent.index()].name;
            let cn = &robot.frames[child.index()].name;
            write_transform(
                &mut self.buf,
                ns,
                pn,
                cn,
                t,
                DQuat::from_mat3(&rot).normalize(),
            );
        }
        self.buf.push_str("]}");
        self.put(2, self.ch.tf, ns)
    }

    fn transform(&mut self, ns: u64, parent: &str, child: &str, t: DVec3, q: DQuat) {
        write_transform(&mut self.buf, ns, parent, child, t, q);
    }

    fn write_markers(&mut self, ns: u64, r: &Record<NJ>) -> std::io::Result<()> {
        let p = &r.tick.report;
        let ball = DVec3::splat(0.015);
        let mut spheres = String::new();
        for (i, (x, c)) in [
            (p.r_com_w, BLACK),
            (p.r_dcm_w, BLUE),
            (p.r_dcm_des_w, LIGHT_BLUE),
            (p.r_vrp_des_w, RED),
            (p.r_vrp_ref_w, ORANGE),
        ]
        .iter()
        .enumerate()
        {
            if i > 0 {
                spheres.push(',');
            }
            shape(&mut spheres, v(x), ball, *c);
        }
        // Commanded contact forces at the soles, 2 mm per newton.
        let mut arrows = String::new();
        for (f, at, c) in [
            (&p.f_right_w, p.r_sole_right_w, RED),
            (&p.f_left_w, p.r_sole_left_w, BLUE),
        ] {
            let f = DVec3::new(f[0], f[1], f[2]);
            let len = f.length() * 0.002;
            if !(len.is_finite() && len > 1e-4) {
                continue;
            }
            if !arrows.is_empty() {
                arrows.push(',');
            }
            arrows.push_str("{\"pose\":");
            pose(
                &mut arrows,
                v(&at),
                DQuat::from_rotation_arc(DVec3::X, f.normalize()),
            );
            let _ = write!(
                arrows,
                ",\"shaft_length\":{:?},\"shaft_diameter\":0.006,\"head_length\":0.015,\"head_diameter\":0.012,\"color\":",
                (len - 0.015).max(0.0)
            );
            color(&mut arrows, c);
            arrows.push('}');
        }
        self.buf.clear();
        self.buf.push_str("{\"deletions\":[],\"entities\":[");
        entity(&mut self.buf, ns, "markers", &arrows, "", &spheres);
        self.buf.push_str("]}");
        self.put(3, self.ch.markers, ns)
    }

    /// Sole rectangle of a footstep at `r` as a flat box (2 mm thick, top at the sole plane).
    fn sole_box(&self, out: &mut String, r: DVec3, c: Rgba) {
        let s = &self.setup.sole;
        let centre = r + DVec3::new(0.5 * (s.x_min + s.x_max), 0.5 * (s.y_min + s.y_max), -0.001);
        let size = DVec3::new(s.x_max - s.x_min, s.y_max - s.y_min, 0.002);
        shape(out, centre, size, c);
    }

    fn write_footsteps(&mut self, ns: u64) -> std::io::Result<()> {
        let side_color = |s: Side, a: f64| match s {
            Side::Left => [BLUE[0], BLUE[1], BLUE[2], a],
            Side::Right => [RED[0], RED[1], RED[2], a],
        };
        let mut planned = String::new();
        for (i, f) in self.setup.footsteps.iter().enumerate() {
            if i > 0 {
                planned.push(',');
            }
            self.sole_box(&mut planned, v(&f.r_sole_w), side_color(f.side, 0.25));
        }
        let mut landed = String::new();
        for (i, (side, r)) in self.landed.iter().enumerate() {
            if i > 0 {
                landed.push(',');
            }
            self.sole_box(&mut landed, *r, side_color(*side, 0.8));
        }
        self.buf.clear();
        self.buf.push_str("{\"deletions\":[],\"entities\":[");
        entity(&mut self.buf, ns, "planned", "", &planned, "");
        self.buf.push(',');
        entity(&mut self.buf, ns, "landed", "", &landed, "");
        self.buf.push_str("]}");
        self.put(4, self.ch.footsteps, ns)
    }

    fn write_statics(&mut self, ns: u64) -> std::io::Result<()> {
        self.write_footsteps(ns)?;
        let mut cubes = String::new();
        for (i, b) in self.setup.boxes.iter().enumerate() {
            if i > 0 {
                cubes.push(',');
            }
            let c = v(&b.centre_w) + DVec3::new(0.0, 0.0, 0.5 * b.height);
            shape(
                &mut cubes,
                c,
                DVec3::new(b.size[0], b.size[1], b.height),
                GREY,
            );
        }
        self.buf.clear();
        self.buf.push_str("{\"deletions\":[],\"entities\":[");
        entity(&mut self.buf, ns, "terrain", "", &cubes, "");
        self.buf.push_str("]}");
        self.put(5, self.ch.terrain, ns)?;
        self.buf.clear();
        self.buf.push_str("{\"data\":");
        self.buf
            .push_str(&serde_json::to_string(&self.setup.urdf).unwrap_or_default());
        self.buf.push('}');
        self.put(6, self.ch.robot, ns)
    }

    /// Writes the summary metadata and the index; returns the records written.
    pub fn finish(mut self) -> std::io::Result<u64> {
        let mut m = BTreeMap::new();
        m.insert("records".to_string(), self.n.to_string());
        m.insert("every_3d".to_string(), self.setup.every_3d.to_string());
        m.insert("thread_cpu_s".to_string(), format!("{:.6}", thread_cpu_s()));
        self.w
            .write_metadata(&mcap::records::Metadata {
                name: "dcmwalk.writer".into(),
                metadata: m,
            })
            .map_err(io_err)?;
        self.w.finish().map_err(io_err)?;
        Ok(self.n)
    }
}

/// CPU time of the calling thread (s): the writer's cost, reported in `dcmwalk.writer`.
fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the clock id is a constant of the platform.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc == 0 {
        ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
    } else {
        f64::NAN
    }
}

fn write_transform(out: &mut String, ns: u64, parent: &str, child: &str, t: DVec3, q: DQuat) {
    out.push_str("{\"timestamp\":");
    time(out, ns);
    let _ = write!(
        out,
        ",\"parent_frame_id\":\"{parent}\",\"child_frame_id\":\"{child}\",\"translation\":"
    );
    vec3(out, t);
    out.push_str(",\"rotation\":");
    quat(out, q);
    out.push('}');
}

/// The thread body: drains the ring into `out` until `stop` (then drains the rest).
pub fn run<W: Write + Seek, const NJ: usize, const NV: usize>(
    out: W,
    setup: Setup<NJ>,
    mut rx: rtrb::Consumer<Record<NJ>>,
    stop: Arc<AtomicBool>,
) -> std::io::Result<u64> {
    let mut log = McapLog::<W, NJ, NV>::new(out, setup).map_err(std::io::Error::other)?;
    loop {
        let done = stop.load(Ordering::Acquire);
        while let Ok(r) = rx.pop() {
            log.record(&r)?;
        }
        if done {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    log.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use dcmwalk::controller::TickReport;
    use dcmwalk::model::HOAP2_NV;
    use dcmwalk::runtime::TickRecord;

    const NJ: usize = dcmwalk::model::HOAP2_NJ;
    const URDF: &str = include_str!("../../../models/hoap2.urdf");

    fn setup() -> Setup<NJ> {
        Setup {
            model: Model::from_urdf_str(URDF).unwrap(),
            urdf: URDF.to_string(),
            urdf_name: "hoap2.urdf".into(),
            footsteps: vec![Footstep::new(
                Side::Left,
                nalgebra::Vector3::new(0.1, 0.039, 0.0),
            )],
            boxes: vec![],
            sole: dcmwalk::robot::RobotDescription::hoap2()
                .unwrap()
                .foot_contact()
                .unwrap()
                .sole,
            every_3d: 2,
            metadata: BTreeMap::new(),
        }
    }

    fn rec(k: u64, support: Support) -> Record<NJ> {
        let mut report = TickReport {
            support,
            ..Default::default()
        };
        report.r_com_w.x = 0.01 * k as f64;
        report.foot_right.cop_margin_m = Some(0.02);
        Record {
            tick: TickRecord {
                seq: k + 1,
                t_sim: k as f64 * 1e-3,
                report,
                r_base_w: [0.02, -0.01, 0.3],
                quat_base_w: base_quat().to_array(),
                q: joints(),
                ..TickRecord::default()
            },
            compute_ns: 1000 + k,
            ..Record::default()
        }
    }

    /// A tilted, yawed base and bent joints: the transform test is not about the zero posture.
    fn base_quat() -> DQuat {
        DQuat::from_euler(glam::EulerRot::ZYX, 0.3, -0.1, 0.05)
    }

    fn joints() -> [f64; NJ] {
        std::array::from_fn(|j| 0.07 * (j as f64 + 1.0) * if j % 2 == 0 { 1.0 } else { -1.0 })
    }

    /// Synthetic records through the writer, read back with the crate's reader: message counts
    /// per channel, the `/tick` JSON equals the CSV row, and `/tf` reproduces forward kinematics
    /// (the base → r_sole chain composed from the published joint transforms lands where
    /// `frame_placement` puts the sole).
    #[test]
    fn synthetic_records_read_back() {
        let mut cur = std::io::Cursor::new(Vec::new());
        let mut log = McapLog::<_, NJ, HOAP2_NV>::new(&mut cur, setup()).unwrap();
        let n = 10u64;
        for k in 0..n {
            let s = if (3..6).contains(&k) {
                Support::Left
            } else {
                Support::Both
            };
            log.record(&rec(k, s)).unwrap();
        }
        assert_eq!(log.finish().unwrap(), n);
        let bytes = cur.into_inner();
        let mut counts = BTreeMap::<String, u64>::new();
        let mut ticks = Vec::new();
        let mut tf = None;
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            *counts.entry(m.channel.topic.clone()).or_default() += 1;
            let j: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
            if m.channel.topic == "/tick" {
                ticks.push(j);
            } else if m.channel.topic == "/tf" && tf.is_none() {
                tf = Some(j);
            }
        }
        assert_eq!(counts["/tick"], n);
        assert_eq!(counts["/state"], n);
        assert_eq!(counts["/tf"], n / 2);
        assert_eq!(counts["/scene/markers"], n / 2);
        // Statics once (t = 0 < 1 s) plus the touch-down at k = 6: two footstep messages.
        assert_eq!(counts["/scene/footsteps"], 2);
        assert_eq!(counts["/robot_description"], 1);
        let mut line = String::new();
        row(&rec(7, Support::Both), &mut line);
        let cols: Vec<_> = header::<NJ>().split(',').map(String::from).collect();
        for (c, x) in cols.iter().zip(line.split(',')) {
            let got = &ticks[7][c.as_str()];
            match x.parse::<f64>() {
                Ok(x) if x.is_finite() => assert_eq!(got.as_f64(), Some(x), "{c}"),
                _ => assert!(got.is_null(), "{c}: {got}"),
            }
        }
        assert_eq!(ticks[7]["cop_margin_r"].as_f64(), Some(0.02));
        // Compose world → base_link → … → r_sole from /tf and compare with the FK oracle.
        let tf = tf.unwrap();
        let mut parent_of = BTreeMap::new();
        for t in tf["transforms"].as_array().unwrap() {
            let g = |k: &str| t["translation"][k].as_f64().unwrap();
            let h = |k: &str| t["rotation"][k].as_f64().unwrap();
            let pose = (
                DVec3::new(g("x"), g("y"), g("z")),
                DQuat::from_xyzw(h("x"), h("y"), h("z"), h("w")),
            );
            parent_of.insert(
                t["child_frame_id"].as_str().unwrap().to_string(),
                (t["parent_frame_id"].as_str().unwrap().to_string(), pose),
            );
        }
        let (mut p, mut q) = (DVec3::ZERO, DQuat::IDENTITY);
        let mut frame = "r_sole".to_string();
        while let Some((parent, (t, r))) = parent_of.get(&frame) {
            p = *t + *r * p;
            q = *r * q;
            frame = parent.clone();
        }
        assert_eq!(frame, "world");
        let s = setup();
        let mut data = Data::<NJ, HOAP2_NV>::new(&s.model);
        let state = RobotState {
            r_base_w: DVec3::new(0.02, -0.01, 0.3),
            quat_base_w: base_quat(),
            theta: nalgebra::SVector::from(joints()),
            ..RobotState::default()
        };
        kinematics(&s.model, &mut data, &state);
        let (p_ref, r_ref) = frame_placement(&s.model, &data, s.model.frame_id("r_sole").unwrap());
        assert!((p - p_ref).length() < 1e-12, "{p} vs {p_ref}");
        assert!(
            DMat3::from_quat(q).abs_diff_eq(r_ref, 1e-12),
            "{q} vs {r_ref}"
        );
    }

    #[test]
    fn zero_decimation_is_refused() {
        let mut s = setup();
        s.every_3d = 0;
        let e = McapLog::<_, NJ, HOAP2_NV>::new(std::io::Cursor::new(Vec::new()), s)
            .err()
            .unwrap();
        assert!(e.to_string().contains("mcap_3d_every"), "{e}");
    }
}
