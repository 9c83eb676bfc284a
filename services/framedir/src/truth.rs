//! Ground truth of a frame: `gt/NNNNNN.json`.

use serde::de::{self, DeserializeOwned};
use serde::{Deserialize, Deserializer, Serialize};
use serde_json::{Map, Value};

/// Ground truth of one frame, in the camera optical frame (x right, y down, z forward), metres.
///
/// Serializes to the flat JSON object described in the [crate docs](crate).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GroundTruth {
    /// Unit normal of the floor, pointing up.
    pub floor_normal: [f64; 3],
    /// `d` with `floor_normal · p + d = 0` for points `p` on the floor.
    pub floor_offset_m: f64,
    /// `None` in a scene without a drill.
    #[serde(flatten)]
    pub drill: Option<DrillTruth>,
    /// The scenario's own parameters (`"distance_m"`, `"yaw_deg"`, ...), kept as they are.
    /// Must not use the keys of the other fields.
    #[serde(flatten)]
    pub params: Map<String, Value>,
}

impl GroundTruth {
    /// The message form that travels in a frame's header; `simulated` says whether a
    /// simulator made it (exact, may feed oracle boxes) or it is a recorded label.
    pub fn to_message(&self, simulated: bool) -> shared_types::messages::FrameTruth {
        use shared_types::messages::{FrameTruth, LAYOUT_VERSION};
        let mut t = FrameTruth {
            layout_version: LAYOUT_VERSION,
            valid: 1,
            simulated: simulated.into(),
            floor_normal: self.floor_normal,
            floor_offset_m: self.floor_offset_m,
            ..FrameTruth::NONE
        };
        if let Some(d) = &self.drill {
            t.has_drill = 1;
            t.bbox_xyxy_px = d.bbox_xyxy.map(|v| v as f32);
            if let Some(g) = &d.grasp {
                t.has_grasp = 1;
                t.grasp_position_m = g.position_m;
                t.chuck_axis = g.chuck_axis;
            }
        }
        t
    }
}

/// The drill in view.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DrillTruth {
    #[serde(rename = "drill")]
    pub name: String,
    /// `[x0, y0, x1, y1]` in pixels, of the visible part of the drill.
    pub bbox_xyxy: [f64; 4],
    /// `None` for a frame labelled with a box only (a real frame whose grasp is not known):
    /// it is scored on posed / refused, not on pose error.
    #[serde(flatten)]
    pub grasp: Option<GraspTruth>,
    /// 0..1.
    pub visible_fraction: f64,
}

/// Where the drill should be grasped, in the camera optical frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GraspTruth {
    #[serde(rename = "grasp_position_m")]
    pub position_m: [f64; 3],
    /// Unit vector from the body towards the chuck tip.
    pub chuck_axis: [f64; 3],
}

/// The keys of [`DrillTruth`] other than its grasp, as read.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct DrillKeys {
    #[serde(rename = "drill")]
    name: String,
    bbox_xyxy: [f64; 4],
    visible_fraction: f64,
}

pub(crate) const FLOOR_KEYS: [&str; 2] = ["floor_normal", "floor_offset_m"];
pub(crate) const DRILL_KEYS: [&str; 5] = [
    "drill",
    "bbox_xyxy",
    "grasp_position_m",
    "chuck_axis",
    "visible_fraction",
];

impl GroundTruth {
    /// Why this cannot be written so that it reads back the same, if it cannot.
    pub(crate) fn unwritable_reason(&self) -> Option<String> {
        if let Some(key) = FLOOR_KEYS
            .iter()
            .chain(&DRILL_KEYS)
            .find(|key| self.params.contains_key(**key))
        {
            return Some(format!(
                "parameter {key:?} clashes with a ground-truth field"
            ));
        }
        // serde_json writes non-finite numbers as null, which would not read back.
        let floor = [
            ("floor_normal", &self.floor_normal[..]),
            ("floor_offset_m", std::slice::from_ref(&self.floor_offset_m)),
        ];
        let drill = self.drill.iter().flat_map(|d| {
            let grasp = d.grasp.iter().flat_map(|g| {
                [
                    ("grasp_position_m", &g.position_m[..]),
                    ("chuck_axis", &g.chuck_axis[..]),
                ]
            });
            [
                ("bbox_xyxy", &d.bbox_xyxy[..]),
                (
                    "visible_fraction",
                    std::slice::from_ref(&d.visible_fraction),
                ),
            ]
            .into_iter()
            .chain(grasp)
        });
        floor.into_iter().chain(drill).find_map(|(key, numbers)| {
            let bad = numbers.iter().find(|x| !x.is_finite())?;
            Some(format!("{key} is {bad}"))
        })
    }
}

// By hand because serde's derive, with two flattened fields, silently drops drill keys
// into `None` when one of them is missing or malformed, and they end up in neither field.
impl<'de> Deserialize<'de> for GroundTruth {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let mut params = Map::<String, Value>::deserialize(deserializer)?;
        let floor_normal = take(&mut params, "floor_normal")?;
        let floor_offset_m = take(&mut params, "floor_offset_m")?;
        let drill = if DRILL_KEYS.iter().any(|key| params.contains_key(*key)) {
            let mut fields: Map<String, Value> = DRILL_KEYS
                .iter()
                .filter_map(|key| Some((key.to_string(), params.remove(*key)?)))
                .collect();
            let bad = |e: &dyn std::fmt::Display| {
                de::Error::custom(format_args!("drill ground truth: {e}"))
            };
            // The grasp is both keys or neither: one alone is a labelling mistake.
            let grasp = match (
                fields.remove("grasp_position_m"),
                fields.remove("chuck_axis"),
            ) {
                (None, None) => None,
                (Some(position_m), Some(chuck_axis)) => Some(GraspTruth {
                    position_m: serde_json::from_value(position_m)
                        .map_err(|e| bad(&format_args!("field `grasp_position_m`: {e}")))?,
                    chuck_axis: serde_json::from_value(chuck_axis)
                        .map_err(|e| bad(&format_args!("field `chuck_axis`: {e}")))?,
                }),
                (Some(_), None) => return Err(bad(&"`grasp_position_m` without `chuck_axis`")),
                (None, Some(_)) => return Err(bad(&"`chuck_axis` without `grasp_position_m`")),
            };
            let keys = DrillKeys::deserialize(Value::Object(fields)).map_err(|e| bad(&e))?;
            Some(DrillTruth {
                name: keys.name,
                bbox_xyxy: keys.bbox_xyxy,
                grasp,
                visible_fraction: keys.visible_fraction,
            })
        } else {
            None
        };
        Ok(Self {
            floor_normal,
            floor_offset_m,
            drill,
            params,
        })
    }
}

fn take<T: DeserializeOwned, E: de::Error>(
    map: &mut Map<String, Value>,
    key: &'static str,
) -> Result<T, E> {
    let value = map.remove(key).ok_or_else(|| E::missing_field(key))?;
    T::deserialize(value).map_err(|e| E::custom(format_args!("field `{key}`: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn with_drill() -> GroundTruth {
        let params =
            json!({"distance_m": 1.25, "yaw_deg": -30.0, "tags": ["a", 1], "nested": {"k": null}});
        GroundTruth {
            floor_normal: [0.0, -0.939_692_620_785_908_4, -0.342_020_143_325_668_7],
            floor_offset_m: 0.8,
            drill: Some(DrillTruth {
                name: "cordless_a".into(),
                bbox_xyxy: [210.0, 180.5, 402.25, 330.0],
                grasp: Some(GraspTruth {
                    position_m: [0.1 + 0.2, -1e-17, 0.93],
                    chuck_axis: [
                        std::f64::consts::FRAC_1_SQRT_2,
                        0.0,
                        -std::f64::consts::FRAC_1_SQRT_2,
                    ],
                }),
                visible_fraction: 0.97,
            }),
            params: params.as_object().unwrap().clone(),
        }
    }

    fn round_trip(gt: &GroundTruth) -> GroundTruth {
        serde_json::from_str(&serde_json::to_string_pretty(gt).unwrap()).unwrap()
    }

    #[test]
    fn round_trips_with_and_without_drill() {
        let gt = with_drill();
        assert_eq!(round_trip(&gt), gt);
        let mut box_only = gt.clone();
        box_only.drill.as_mut().unwrap().grasp = None;
        assert_eq!(round_trip(&box_only), box_only);
        let floor_only = GroundTruth { drill: None, ..gt };
        assert_eq!(round_trip(&floor_only), floor_only);
        let bare = GroundTruth {
            params: Map::new(),
            ..floor_only
        };
        assert_eq!(round_trip(&bare), bare);
    }

    #[test]
    fn json_keys_are_the_format() {
        let value = serde_json::to_value(with_drill()).unwrap();
        let mut keys: Vec<_> = value.as_object().unwrap().keys().cloned().collect();
        keys.sort();
        let mut expected = vec![
            "bbox_xyxy",
            "chuck_axis",
            "distance_m",
            "drill",
            "floor_normal",
            "floor_offset_m",
            "grasp_position_m",
            "nested",
            "tags",
            "visible_fraction",
            "yaw_deg",
        ];
        expected.sort();
        assert_eq!(keys, expected);
        assert_eq!(value["drill"], "cordless_a");
        assert_eq!(value["bbox_xyxy"], json!([210.0, 180.5, 402.25, 330.0]));
    }

    #[test]
    fn incomplete_or_malformed_drill_is_an_error_not_dropped() {
        let base = json!({"floor_normal": [0, -1, 0], "floor_offset_m": 1.0, "yaw_deg": 3});
        let mut partial = base.clone();
        partial["drill"] = json!("a");
        let err = serde_json::from_value::<GroundTruth>(partial).unwrap_err();
        assert!(err.to_string().contains("drill ground truth"), "{err}");

        let mut malformed = serde_json::to_value(with_drill()).unwrap();
        malformed["visible_fraction"] = json!("high");
        assert!(serde_json::from_value::<GroundTruth>(malformed).is_err());

        for key in ["grasp_position_m", "chuck_axis"] {
            let mut half = serde_json::to_value(with_drill()).unwrap();
            half.as_object_mut().unwrap().remove(key);
            let err = serde_json::from_value::<GroundTruth>(half).unwrap_err();
            assert!(err.to_string().contains("without"), "{err}");
        }
        let mut short = serde_json::to_value(with_drill()).unwrap();
        short["chuck_axis"] = json!([1.0, 0.0]);
        let err = serde_json::from_value::<GroundTruth>(short).unwrap_err();
        assert!(err.to_string().contains("chuck_axis"), "{err}");

        let gt: GroundTruth = serde_json::from_value(base).unwrap();
        assert_eq!(gt.drill, None);
        assert_eq!(gt.params.keys().collect::<Vec<_>>(), ["yaw_deg"]);
    }

    #[test]
    fn missing_floor_is_an_error() {
        let err =
            serde_json::from_value::<GroundTruth>(json!({"floor_normal": [0, -1, 0]})).unwrap_err();
        assert!(err.to_string().contains("floor_offset_m"), "{err}");
        let err = serde_json::from_value::<GroundTruth>(json!([1, 2])).unwrap_err();
        assert!(!err.to_string().is_empty());
    }

    #[test]
    fn unwritable_truth_is_detected() {
        assert_eq!(with_drill().unwritable_reason(), None);
        let mut clash = with_drill();
        clash.drill = None;
        clash.params.insert("chuck_axis".into(), json!(1));
        assert!(clash.unwritable_reason().unwrap().contains("chuck_axis"));
        let mut nan = with_drill();
        nan.drill
            .as_mut()
            .unwrap()
            .grasp
            .as_mut()
            .unwrap()
            .chuck_axis[1] = f64::NAN;
        assert_eq!(nan.unwritable_reason().unwrap(), "chuck_axis is NaN");
    }
}
