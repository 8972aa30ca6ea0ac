//! URDF text for the loader's tests: a link with a given `<inertial>` element, a joint (origin
//! 0.2 m above its parent's, axis y, limits ±1 rad), a robot of such parts.

/// `<link name>` holding `inertial` (an `<inertial>…</inertial>` element, or "" for none).
pub fn link(name: &str, inertial: &str) -> String {
    format!(r#"<link name="{name}">{inertial}</link>"#)
}

/// A joint of `kind` from `parent` to `child`, 0.2 m up, axis y, limits ±1 rad, 9 N·m, 5 rad/s.
pub fn joint(name: &str, kind: &str, parent: &str, child: &str) -> String {
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>
<origin xyz="0 0 0.2" rpy="0 0 0"/><axis xyz="0 1 0"/>
<limit lower="-1" upper="1" effort="9" velocity="5"/></joint>"#
    )
}

/// The robot `t` made of `parts` (links and joints) in order.
pub fn robot(parts: &[String]) -> String {
    format!(
        r#"<?xml version="1.0"?><robot name="t">{}</robot>"#,
        parts.concat()
    )
}
