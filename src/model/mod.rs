//! URDF → immutable [`Model`] (setup only; may allocate and fail).
//!
//! Joint order = order of the revolute (or continuous) joints in the URDF file
//! (docs/conventions.md). Body `k` (0-based) is the link moved by joint `k`; the base (root
//! link) is stored apart in [`Model::base`]. Fixed joints are merged: the child link's inertia is
//! added to the moving body it hangs from (as Pinocchio does) and the child becomes a named
//! [`Frame`] (parent body + fixed placement). Every link is a frame (a moving link's frame has
//! identity placement). A link on a fixed joint may be massless or a point mass (zero rotational
//! inertia). `continuous` joints are treated as revolute with infinite position limits;
//! prismatic, floating, planar and spherical joints are refused. The root link is the floating
//! base, whatever its name. Which `NJ` a URDF needs: [`urdf_joint_count`],
//! [`dispatch_joint_count!`] (docs/robots.md).
use glam::{DMat3, DVec3};
use std::collections::HashMap;
use std::path::Path;

/// Number of actuated joints of the HOAP-2 model (models/hoap2.urdf).
pub const HOAP2_NJ: usize = 20;
/// Number of generalized velocities of the HOAP-2 model (6 + 20).
pub const HOAP2_NV: usize = HOAP2_NJ + 6;
/// The HOAP-2 model type (its workspace type is `rbd::Hoap2Data`).
pub type Hoap2Model = Model<HOAP2_NJ>;

/// Calls `f::<NJ, NV>(args…)` for the compiled joint count `NJ = n` (`NV = NJ + 6`):
/// `Ok(f(…))`, or `Err(`[`ModelError::UnsupportedJointCount`]`)` listing the supported counts.
/// `dispatch_joint_count!(@list)` is the list of counts. The sizes: HOAP-2 (20), its 25-joint
/// variant, Bolt (6), Unitree G1 29 dof, Talos reduced (32); adding a size is one `[NJ NV]` pair
/// in the `@table` rule. `dispatch_joint_count!(in [NJ NV] …; n, f(args…))` dispatches over
/// the given sizes only (e.g. those a generic function compiles for: the controller needs
/// `NV >= 18`, so not Bolt's 6 joints).
#[macro_export]
macro_rules! dispatch_joint_count {
    (@table $($rest:tt)*) => {
        $crate::dispatch_joint_count!(@go [6 12] [20 26] [25 31] [29 35] [32 38] ; $($rest)*)
    };
    (@go $([$nj:literal $nv:literal])* ; list) => { [$($nj),*] };
    (@go $([$nj:literal $nv:literal])* ; $n:expr, $f:ident $args:tt) => {
        match $n {
            $($nj => Ok($f::<$nj, $nv> $args),)*
            found => Err($crate::model::ModelError::UnsupportedJointCount {
                found,
                supported: vec![$($nj),*],
            }),
        }
    };
    (@list) => { $crate::dispatch_joint_count!(@table list) };
    (in $([$nj:literal $nv:literal])* ; $n:expr, $f:ident $args:tt) => {
        $crate::dispatch_joint_count!(@go $([$nj $nv])* ; $n, $f $args)
    };
    ($n:expr, $f:ident $args:tt) => {
        $crate::dispatch_joint_count!(@table $n, $f $args)
    };
}

/// Joint counts with a compiled instantiation (see [`dispatch_joint_count!`]).
pub const SUPPORTED_JOINT_COUNTS: [usize; 5] = dispatch_joint_count!(@list);

/// Why a URDF could not become a [`Model`].
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("cannot read URDF file {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("URDF parse error: {0}")]
    Parse(String),
    #[error("wrong number of revolute joints: found {found}, expected {expected}")]
    JointCount { found: usize, expected: usize },
    #[error(
        "{found} revolute joints: no compiled instantiation for this count (supported joint \
         counts: {supported:?}; add one in dispatch_joint_count!, src/model/mod.rs)"
    )]
    UnsupportedJointCount { found: usize, supported: Vec<usize> },
    #[error("frame '{name}' already exists in the model")]
    DuplicateFrame { name: String },
    #[error("joint '{joint}' has unsupported type {kind} (only revolute, continuous and fixed)")]
    UnsupportedJointType { joint: String, kind: String },
    #[error("joint '{joint}' names link '{link}', which does not exist")]
    MissingLink { joint: String, link: String },
    #[error("link '{link}' is defined more than once")]
    DuplicateLink { link: String },
    #[error("joint '{joint}' is defined more than once")]
    DuplicateJoint { joint: String },
    #[error("link '{link}' is the child of more than one joint")]
    MultipleParents { link: String },
    #[error("no single root link: roots found {roots:?}")]
    NoSingleRoot { roots: Vec<String> },
    #[error("link '{link}' is not reachable from the root (kinematic loop)")]
    KinematicLoop { link: String },
    #[error("link '{link}' has non-positive mass {mass}")]
    NonPositiveMass { link: String, mass: f64 },
    #[error("link '{link}' has an inertia tensor that is not positive definite")]
    InertiaNotPositiveDefinite { link: String },
    #[error("joint '{joint}' has a zero or non-finite axis")]
    InvalidAxis { joint: String },
    #[error("frame '{name}' does not exist in the model")]
    UnknownFrame { name: String },
    #[error("joint '{name}' does not exist in the model")]
    UnknownJoint { name: String },
}

/// Inertial parameters of one rigid body, in its body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyInertia {
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in body coordinates (m).
    pub com_b: DVec3,
    /// Rotational inertia about the CoM in body axes (kg·m²).
    pub inertia_com_b: DMat3,
}

/// One moving body (the link after joint `k`, with its fixed children merged).
#[derive(Debug, Clone)]
pub struct Body {
    /// Name of the URDF link.
    pub link: String,
    /// Parent body: `None` = base, `Some(k)` = body of joint `k`.
    pub parent: Option<usize>,
    /// Joint origin in the parent body frame (m).
    pub origin_translation: DVec3,
    /// Rotation parent body frame → joint frame at θ = 0 (from the URDF rpy + merged fixed joints).
    pub origin_rotation: DMat3,
    /// Unit joint axis in this body's frame.
    pub axis: DVec3,
    /// Merged inertia of this body.
    pub inertia: BodyInertia,
}

/// Index of a frame in its model (only [`Model::frame_id`] makes one).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct FrameId(usize);

impl FrameId {
    /// Position of the frame in [`Model::frames`].
    pub fn index(self) -> usize {
        self.0
    }
}

/// A named frame fixed to a body.
#[derive(Debug, Clone)]
pub struct Frame {
    pub name: String,
    /// `None` = base, `Some(k)` = body of joint `k`.
    pub body: Option<usize>,
    /// Frame origin in the body frame (m).
    pub translation: DVec3,
    /// Rotation body frame → frame.
    pub rotation: DMat3,
}

/// Gravity of a model loaded from a URDF (world, m/s²): standard gravity along −z, as
/// Pinocchio's `Model::gravity` default. A robot spec may set another ([`Model::gravity`]).
pub const STANDARD_GRAVITY_W: DVec3 = DVec3::new(0.0, 0.0, -9.81);

/// Kinematic/dynamic model with `NJ` revolute joints and a floating base: plain data with public
/// fields (as Pinocchio's `Model`), built at setup (URDF load, [`Model::add_frame`], a robot
/// spec's gravity) and then only read: every algorithm takes `&Model`. Nothing derived is
/// cached in it ([`Model::total_mass`] sums the bodies), so no field can go stale.
#[derive(Debug, Clone)]
pub struct Model<const NJ: usize> {
    /// Name of the root link.
    pub base_link: String,
    /// Merged inertia of the base.
    pub base: BodyInertia,
    /// Moving bodies, indexed by joint.
    pub bodies: [Body; NJ],
    /// Joint names, in joint order.
    pub joint_names: [String; NJ],
    /// Lower / upper position limits (rad), velocity (rad/s) and effort (N·m) limits.
    pub lower: [f64; NJ],
    pub upper: [f64; NJ],
    pub velocity: [f64; NJ],
    pub effort: [f64; NJ],
    /// Joint armature [kg·m²]: each joint's rotor inertia reflected through its gear (a
    /// joint-space diagonal inertia, Pinocchio's `model.armature`); zero from a URDF, which has
    /// none; a robot description's `[armature]` sets it (docs/robots.md).
    pub armature: [f64; NJ],
    /// Joint indices ordered parents first (the order of every forward recursion).
    pub topo: [usize; NJ],
    /// All frames (every link, including merged fixed links).
    pub frames: Vec<Frame>,
    /// Gravity in world (m/s²): every algorithm's `g` (RNEA, gravity, the controller's wrench
    /// demand and ω_X, the planner, the estimator). [`STANDARD_GRAVITY_W`] from a URDF.
    pub gravity: DVec3,
}

fn rpy_to_mat(rpy: [f64; 3]) -> DMat3 {
    DMat3::from_rotation_z(rpy[2]) * DMat3::from_rotation_y(rpy[1]) * DMat3::from_rotation_x(rpy[0])
}

fn vec3(v: [f64; 3]) -> DVec3 {
    DVec3::new(v[0], v[1], v[2])
}

/// `m (|d|² E − d dᵀ)`: inertia of a point mass `m` at `d` about the origin.
pub(crate) fn point_inertia(m: f64, d: DVec3) -> DMat3 {
    let d2 = d.length_squared();
    DMat3::from_cols(
        DVec3::new(d2 - d.x * d.x, -d.y * d.x, -d.z * d.x),
        DVec3::new(-d.x * d.y, d2 - d.y * d.y, -d.z * d.y),
        DVec3::new(-d.x * d.z, -d.y * d.z, d2 - d.z * d.z),
    ) * m
}

/// Positive definiteness of a symmetric 3×3 matrix (leading principal minors).
fn is_pos_def(i: &DMat3) -> bool {
    let a = i.to_cols_array_2d();
    let m1 = a[0][0];
    let m2 = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    let m3 = i.determinant();
    m1.is_finite() && m1 > 0.0 && m2 > 0.0 && m3 > 0.0
}

/// Sum of inertias (each: mass, CoM, inertia about its CoM, all in one frame).
fn combine(parts: &[BodyInertia]) -> BodyInertia {
    let mass: f64 = parts.iter().map(|p| p.mass).sum();
    let com = if mass > 0.0 {
        parts.iter().map(|p| p.com_b * p.mass).sum::<DVec3>() / mass
    } else {
        DVec3::ZERO
    };
    let inertia = parts
        .iter()
        .map(|p| p.inertia_com_b + point_inertia(p.mass, p.com_b - com))
        .fold(DMat3::ZERO, |a, b| a + b);
    BodyInertia {
        mass,
        com_b: com,
        inertia_com_b: inertia,
    }
}

impl<const NJ: usize> Model<NJ> {
    /// Read and build a model from a URDF file.
    pub fn from_urdf_file(path: impl AsRef<Path>) -> Result<Self, ModelError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| ModelError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_urdf_str(&text)
    }

    /// Build a model from URDF text.
    pub fn from_urdf_str(text: &str) -> Result<Self, ModelError> {
        let robot =
            urdf_rs::read_from_string(text).map_err(|e| ModelError::Parse(e.to_string()))?;
        Self::from_robot(&robot)
    }

    /// Adds a frame `name` fixed to frame `parent` at `translation` (m, in `parent`'s axes) and
    /// `rotation` (parent frame → new frame), e.g. a sole frame the URDF lacks (setup).
    pub fn add_frame(
        &mut self,
        name: &str,
        parent: FrameId,
        translation: DVec3,
        rotation: DMat3,
    ) -> Result<FrameId, ModelError> {
        if self.frame_id(name).is_ok() {
            return Err(ModelError::DuplicateFrame {
                name: name.to_string(),
            });
        }
        let p = self
            .frame(parent)
            .ok_or_else(|| ModelError::UnknownFrame {
                name: format!("#{}", parent.0),
            })?
            .clone();
        self.frames.push(Frame {
            name: name.to_string(),
            body: p.body,
            translation: p.translation + p.rotation * translation,
            rotation: p.rotation * rotation,
        });
        Ok(FrameId(self.frames.len() - 1))
    }

    fn from_robot(robot: &urdf_rs::Robot) -> Result<Self, ModelError> {
        let link_idx = index_links(robot)?;
        let graph = JointGraph::new(robot, &link_idx)?;
        if graph.n_moving != NJ {
            return Err(ModelError::JointCount {
                found: graph.n_moving,
                expected: NJ,
            });
        }
        let link_inertia = link_inertias(robot, &graph)?;
        let tree = Tree::walk(robot, &link_idx, &graph, &link_inertia)?;
        tree.into_model(robot, graph.root)
    }

    /// Frame by name (every link of the URDF is a frame).
    pub fn frame_id(&self, name: &str) -> Result<FrameId, ModelError> {
        self.frames
            .iter()
            .position(|f| f.name == name)
            .map(FrameId)
            .ok_or_else(|| ModelError::UnknownFrame {
                name: name.to_string(),
            })
    }

    /// The frame behind an id (`None` only for an id made by another, larger model).
    #[inline]
    pub fn frame(&self, id: FrameId) -> Option<&Frame> {
        self.frames.get(id.0)
    }

    /// Index of a joint by name.
    pub fn joint_index(&self, name: &str) -> Result<usize, ModelError> {
        self.joint_names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| ModelError::UnknownJoint {
                name: name.to_string(),
            })
    }

    /// Total mass (kg), including merged fixed links: the base's and every body's.
    pub fn total_mass(&self) -> f64 {
        self.base.mass + self.bodies.iter().map(|b| b.inertia.mass).sum::<f64>()
    }

    /// Gravity's magnitude along world −z (m/s²): the `g` of ω_X = sqrt(g / z̄) (3) and of
    /// the weight (the method takes gravity along −z; a robot spec checks it is).
    pub fn g(&self) -> f64 {
        -self.gravity.z
    }
}

/// Number of moving (revolute or continuous) joints of a URDF file: the `NJ` to load it with.
pub fn urdf_file_joint_count(path: impl AsRef<Path>) -> Result<usize, ModelError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|source| ModelError::Io {
        path: path.display().to_string(),
        source,
    })?;
    urdf_joint_count(&text)
}

/// Number of moving (revolute or continuous) joints of URDF text (after the same checks of the
/// joint graph as the loader).
pub fn urdf_joint_count(text: &str) -> Result<usize, ModelError> {
    let robot = urdf_rs::read_from_string(text).map_err(|e| ModelError::Parse(e.to_string()))?;
    let link_idx = index_links(&robot)?;
    Ok(JointGraph::new(&robot, &link_idx)?.n_moving)
}

/// Links by name; refuses a name defined twice.
fn index_links(robot: &urdf_rs::Robot) -> Result<HashMap<&str, usize>, ModelError> {
    let mut link_idx = HashMap::new();
    for (i, l) in robot.links.iter().enumerate() {
        if link_idx.insert(l.name.as_str(), i).is_some() {
            return Err(ModelError::DuplicateLink {
                link: l.name.clone(),
            });
        }
    }
    Ok(link_idx)
}

/// The joint graph of a URDF: per link its parent joint and child joints, per joint its
/// moving-joint index (`None` = fixed), and the single root link.
struct JointGraph {
    parent_joint: Vec<Option<usize>>,
    children: Vec<Vec<usize>>,
    moving_index: Vec<Option<usize>>,
    n_moving: usize,
    root: usize,
}

impl JointGraph {
    /// Checks joint names, types and links, one parent per link, one root.
    fn new(robot: &urdf_rs::Robot, link_idx: &HashMap<&str, usize>) -> Result<Self, ModelError> {
        use urdf_rs::JointType as JT;
        let mut joint_names_seen: HashMap<&str, ()> = HashMap::new();
        let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
        let mut moving_index: Vec<Option<usize>> = vec![None; robot.joints.len()];
        let mut n_moving = 0usize;
        for (ji, j) in robot.joints.iter().enumerate() {
            if joint_names_seen.insert(j.name.as_str(), ()).is_some() {
                return Err(ModelError::DuplicateJoint {
                    joint: j.name.clone(),
                });
            }
            match j.joint_type {
                JT::Revolute | JT::Continuous => {
                    moving_index[ji] = Some(n_moving);
                    n_moving += 1;
                }
                JT::Fixed => {}
                ref other => {
                    return Err(ModelError::UnsupportedJointType {
                        joint: j.name.clone(),
                        kind: format!("{other:?}").to_lowercase(),
                    })
                }
            }
            let find = |name: &str| {
                link_idx
                    .get(name)
                    .copied()
                    .ok_or_else(|| ModelError::MissingLink {
                        joint: j.name.clone(),
                        link: name.to_string(),
                    })
            };
            let p = find(&j.parent.link)?;
            let c = find(&j.child.link)?;
            if parent_joint[c].is_some() {
                return Err(ModelError::MultipleParents {
                    link: j.child.link.clone(),
                });
            }
            parent_joint[c] = Some(ji);
            children[p].push(ji);
        }
        let roots: Vec<usize> = (0..robot.links.len())
            .filter(|&i| parent_joint[i].is_none())
            .collect();
        if roots.len() != 1 {
            return Err(ModelError::NoSingleRoot {
                roots: roots.iter().map(|&i| robot.links[i].name.clone()).collect(),
            });
        }
        Ok(Self {
            parent_joint,
            children,
            moving_index,
            n_moving,
            root: roots[0],
        })
    }
}

/// Per-link inertia in its own link frame, validated (a zero mass, or a zero rotational inertia,
/// only on a link hanging from a fixed joint).
fn link_inertias(
    robot: &urdf_rs::Robot,
    graph: &JointGraph,
) -> Result<Vec<BodyInertia>, ModelError> {
    let mut link_inertia = Vec::with_capacity(robot.links.len());
    for (i, l) in robot.links.iter().enumerate() {
        let m = l.inertial.mass.value;
        let attached_fixed =
            graph.parent_joint[i].is_some_and(|ji| graph.moving_index[ji].is_none());
        if !(m > 0.0 || (m == 0.0 && attached_fixed)) {
            return Err(ModelError::NonPositiveMass {
                link: l.name.clone(),
                mass: m,
            });
        }
        let t = &l.inertial.inertia;
        let i_urdf = DMat3::from_cols(
            DVec3::new(t.ixx, t.ixy, t.ixz),
            DVec3::new(t.ixy, t.iyy, t.iyz),
            DVec3::new(t.ixz, t.iyz, t.izz),
        );
        // A point mass (zero rotational inertia) is allowed on a fixed joint (Talos's camera
        // frames): it only adds mass and a parallel-axis term to its moving body.
        let point_mass_on_fixed = attached_fixed && i_urdf == DMat3::ZERO;
        if m > 0.0 && !is_pos_def(&i_urdf) && !point_mass_on_fixed {
            return Err(ModelError::InertiaNotPositiveDefinite {
                link: l.name.clone(),
            });
        }
        let r = rpy_to_mat(l.inertial.origin.rpy.0);
        link_inertia.push(BodyInertia {
            mass: m,
            com_b: vec3(l.inertial.origin.xyz.0),
            inertia_com_b: r * i_urdf * r.transpose(),
        });
    }
    Ok(link_inertia)
}

/// Where a link sits: its body (`None` = base) and its placement in that body's frame.
struct Place {
    body: Option<usize>,
    t: DVec3,
    r: DMat3,
}

/// The bodies of a URDF after merging its fixed joints, from [`Tree::walk`].
struct Tree<const NJ: usize> {
    /// Per link (`None` = not reached from the root).
    place: Vec<Option<Place>>,
    topo: Vec<usize>,
    bodies: Vec<Option<Body>>,
    /// Lower, upper, velocity, effort per joint.
    limits: Vec<[f64; 4]>,
    names: Vec<String>,
    /// Inertias merged into each body, slot 0 = base, `k + 1` = body `k`.
    parts: Vec<Vec<BodyInertia>>,
}

impl<const NJ: usize> Tree<NJ> {
    /// Breadth-first traversal from the root: each link → (body, placement in body), each
    /// moving joint → a body, each link's inertia → its body.
    fn walk(
        robot: &urdf_rs::Robot,
        link_idx: &HashMap<&str, usize>,
        graph: &JointGraph,
        link_inertia: &[BodyInertia],
    ) -> Result<Self, ModelError> {
        let mut tree = Tree {
            place: (0..robot.links.len()).map(|_| None).collect(),
            topo: Vec::with_capacity(NJ),
            bodies: (0..NJ).map(|_| None).collect(),
            limits: vec![[0.0f64; 4]; NJ],
            names: vec![String::new(); NJ],
            parts: vec![Vec::new(); NJ + 1],
        };
        tree.place[graph.root] = Some(Place {
            body: None,
            t: DVec3::ZERO,
            r: DMat3::IDENTITY,
        });
        let mut queue = std::collections::VecDeque::from([graph.root]);
        while let Some(li) = queue.pop_front() {
            let (pb, pt, pr) = match &tree.place[li] {
                Some(p) => (p.body, p.t, p.r),
                None => continue,
            };
            // Merge this link's inertia into its body (expressed in body coordinates).
            let li_in = &link_inertia[li];
            tree.parts[pb.map_or(0, |k| k + 1)].push(BodyInertia {
                mass: li_in.mass,
                com_b: pt + pr * li_in.com_b,
                inertia_com_b: pr * li_in.inertia_com_b * pr.transpose(),
            });
            for &ji in &graph.children[li] {
                let j = &robot.joints[ji];
                let c = link_idx[j.child.link.as_str()];
                let ot = pt + pr * vec3(j.origin.xyz.0);
                let or = pr * rpy_to_mat(j.origin.rpy.0);
                tree.place[c] = Some(match graph.moving_index[ji] {
                    None => Place {
                        body: pb,
                        t: ot,
                        r: or,
                    },
                    Some(k) => tree.add_body(j, k, pb, ot, or)?,
                });
                queue.push_back(c);
            }
        }
        if let Some(i) = tree.place.iter().position(|p| p.is_none()) {
            return Err(ModelError::KinematicLoop {
                link: robot.links[i].name.clone(),
            });
        }
        Ok(tree)
    }

    /// Body `k` of moving joint `j` (parent body `parent`, origin `(ot, or)` in it); returns
    /// the place of its child link (the body's own frame).
    fn add_body(
        &mut self,
        j: &urdf_rs::Joint,
        k: usize,
        parent: Option<usize>,
        ot: DVec3,
        or: DMat3,
    ) -> Result<Place, ModelError> {
        let a = vec3(j.axis.xyz.0);
        let n = a.length();
        if !(n.is_finite() && n > 0.0) {
            return Err(ModelError::InvalidAxis {
                joint: j.name.clone(),
            });
        }
        self.bodies[k] = Some(Body {
            link: j.child.link.clone(),
            parent,
            origin_translation: ot,
            origin_rotation: or,
            axis: a / n,
            inertia: BodyInertia {
                mass: 0.0,
                com_b: DVec3::ZERO,
                inertia_com_b: DMat3::ZERO,
            },
        });
        let (lower, upper) = if j.joint_type == urdf_rs::JointType::Continuous {
            (f64::NEG_INFINITY, f64::INFINITY)
        } else {
            (j.limit.lower, j.limit.upper)
        };
        self.limits[k] = [lower, upper, j.limit.velocity, j.limit.effort];
        self.names[k] = j.name.clone();
        self.topo.push(k);
        Ok(Place {
            body: Some(k),
            t: DVec3::ZERO,
            r: DMat3::IDENTITY,
        })
    }

    /// The model: merged inertias, frames (every link), fixed-size arrays.
    fn into_model(self, robot: &urdf_rs::Robot, root: usize) -> Result<Model<NJ>, ModelError> {
        let Tree {
            place,
            topo,
            bodies,
            limits,
            names,
            parts,
        } = self;
        let count_error = || ModelError::JointCount {
            found: topo.len(),
            expected: NJ,
        };
        let base = combine(&parts[0]);
        let mut bodies_out = Vec::with_capacity(NJ);
        for (k, b) in bodies.into_iter().enumerate() {
            let Some(mut b) = b else {
                return Err(ModelError::KinematicLoop {
                    link: names[k].clone(),
                });
            };
            b.inertia = combine(&parts[k + 1]);
            bodies_out.push(b);
        }
        let frames = robot
            .links
            .iter()
            .zip(place.iter())
            .filter_map(|(l, p)| {
                p.as_ref().map(|p| Frame {
                    name: l.name.clone(),
                    body: p.body,
                    translation: p.t,
                    rotation: p.r,
                })
            })
            .collect();
        let bodies: [Body; NJ] = bodies_out.try_into().map_err(|_| count_error())?;
        let topo_arr: [usize; NJ] = topo.clone().try_into().map_err(|_| count_error())?;
        Ok(Model {
            base_link: robot.links[root].name.clone(),
            base,
            bodies,
            joint_names: std::array::from_fn(|k| names[k].clone()),
            lower: std::array::from_fn(|k| limits[k][0]),
            upper: std::array::from_fn(|k| limits[k][1]),
            velocity: std::array::from_fn(|k| limits[k][2]),
            effort: std::array::from_fn(|k| limits[k][3]),
            armature: [0.0; NJ],
            topo: topo_arr,
            frames,
            gravity: STANDARD_GRAVITY_W,
        })
    }
}
