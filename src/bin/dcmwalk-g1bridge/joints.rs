//! Joint order ↔ Unitree motor index, by name: the description's joints (URDF order, the order
//! of the iceoryx2 blocks) against the `[motors]` table of the interface file.
use crate::msg::N_MOTORS;
use std::collections::BTreeMap;

/// The mapping does not cover the robot or is not one-to-one.
#[derive(Debug, PartialEq, thiserror::Error)]
pub enum MapError {
    #[error("joint `{0}` of the robot has no motor index in [motors]")]
    Missing(String),
    #[error("[motors] names `{0}`, which is not a joint of the robot")]
    Unknown(String),
    #[error("[motors] `{joint}` = {index}: the messages have motors 0..{max}")]
    OutOfRange {
        joint: String,
        index: usize,
        max: usize,
    },
    #[error("[motors]: `{a}` and `{b}` both have motor index {index}")]
    Duplicate { a: String, b: String, index: usize },
}

/// `motor[j]`: the motor slot of joint `j`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointMap<const NJ: usize> {
    pub motor: [usize; NJ],
}

impl<const NJ: usize> JointMap<NJ> {
    /// From the joint names (joint order) and the name → index table (setup).
    pub fn new(names: &[String; NJ], table: &BTreeMap<String, usize>) -> Result<Self, MapError> {
        if let Some(n) = table.keys().find(|n| !names.contains(n)) {
            return Err(MapError::Unknown(n.clone()));
        }
        let mut motor = [0usize; NJ];
        let mut owner: [Option<usize>; N_MOTORS] = [None; N_MOTORS];
        for (j, name) in names.iter().enumerate() {
            let &index = table
                .get(name)
                .ok_or_else(|| MapError::Missing(name.clone()))?;
            if index >= N_MOTORS {
                return Err(MapError::OutOfRange {
                    joint: name.clone(),
                    index,
                    max: N_MOTORS,
                });
            }
            if let Some(k) = owner[index] {
                return Err(MapError::Duplicate {
                    a: names[k].clone(),
                    b: name.clone(),
                    index,
                });
            }
            owner[index] = Some(j);
            motor[j] = index;
        }
        Ok(Self { motor })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names() -> [String; 3] {
        ["a".into(), "b".into(), "c".into()]
    }
    fn table(v: &[(&str, usize)]) -> BTreeMap<String, usize> {
        v.iter().map(|(n, i)| (n.to_string(), *i)).collect()
    }

    #[test]
    fn maps_by_name_not_by_order() {
        let m = JointMap::new(&names(), &table(&[("c", 0), ("a", 7), ("b", 3)])).unwrap();
        assert_eq!(m.motor, [7, 3, 0]);
    }

    #[test]
    fn bad_tables_are_named() {
        let n = names();
        assert_eq!(
            JointMap::new(&n, &table(&[("a", 0), ("b", 1)])),
            Err(MapError::Missing("c".into()))
        );
        assert_eq!(
            JointMap::new(&n, &table(&[("a", 0), ("b", 1), ("c", 2), ("d", 3)])),
            Err(MapError::Unknown("d".into()))
        );
        assert_eq!(
            JointMap::new(&n, &table(&[("a", 0), ("b", 35), ("c", 2)])),
            Err(MapError::OutOfRange {
                joint: "b".into(),
                index: 35,
                max: 35
            })
        );
        assert_eq!(
            JointMap::new(&n, &table(&[("a", 4), ("b", 4), ("c", 2)])),
            Err(MapError::Duplicate {
                a: "a".into(),
                b: "b".into(),
                index: 4
            })
        );
    }
}
