//! What every trainer's configuration shares: the policy to train, the
//! validation error type, and the way flags override a JSON config file.
//!
//! Each algorithm's settings are one serde struct with the paper's defaults
//! (`EsConfig`, `PpoConfig`, `DdpgConfig`). Every way of setting them is one
//! layering ([`layered`]): the defaults, then JSON objects with the same
//! field names laid over them in order (for `ncap train`: the `--config`
//! file, then the flags that were given; for a grid: the budget, the cell,
//! the seed). The result validates itself before anything runs. So a flag,
//! a config field and a grid field can never mean three things.

use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::swimmer::{Scenario, Task};

/// A configuration value that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid configuration: `{field}` {message}")]
pub struct ConfigError {
    /// The field (as flag and config key).
    pub field: &'static str,
    /// What is wrong.
    pub message: String,
}

/// A [`ConfigError`] for `field`.
pub fn bad(field: &'static str, message: impl Into<String>) -> ConfigError {
    ConfigError {
        field,
        message: message.into(),
    }
}

/// `v` must be a finite number > 0.
pub fn positive(field: &'static str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(bad(
            field,
            format!("= {} must be a finite number > 0", number(v)),
        ))
    }
}

/// A number for a message: as written when it is of an ordinary size, in
/// exponent form when very small or large (`1e-300`, not 300 digits).
pub fn number(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-4..1e15).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// `v` must lie in `[lo, hi]` (finite).
pub fn within(field: &'static str, v: f64, lo: f64, hi: f64) -> Result<(), ConfigError> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(bad(
            field,
            format!(
                "= {} must lie in [{}, {}]",
                number(v),
                number(lo),
                number(hi)
            ),
        ))
    }
}

/// A configuration that has passed its checks. Trainers take only this, so
/// nothing trains on a configuration nobody checked, and nothing checks one
/// twice: parse, validate once (`EsConfig::validated` and its kin), then
/// pass the proof along.
#[derive(Debug, Clone, PartialEq)]
pub struct Valid<C>(C);

impl<C> Valid<C> {
    /// `c` if `check` accepts it (each config's `validated` calls this with
    /// its own `validate`).
    pub(crate) fn checked(
        c: C,
        check: impl FnOnce(&C) -> Result<(), ConfigError>,
    ) -> Result<Self, ConfigError> {
        check(&c)?;
        Ok(Valid(c))
    }

    /// The configuration.
    pub fn into_inner(self) -> C {
        self.0
    }
}

impl<C> std::ops::Deref for Valid<C> {
    type Target = C;
    fn deref(&self) -> &C {
        &self.0
    }
}

/// `task` on a swimmer of `joints` joints, if the swimmer generator and the
/// host controller both support that count ([`ncap_sim::joints::Joints`]).
pub fn check_scenario(task: Task, joints: usize) -> Result<Scenario, ConfigError> {
    Scenario::checked(task, joints).map_err(|e| bad("joints", format!("= {e}")))
}

// Which policy to train: one config per family, generated from the list
// of families in `crate::family`.
pub use crate::family::{MlpConfig, NcapConfig, PolicyConfig};

/// Lay the JSON object `layer` over the JSON object `base`: objects merge
/// field by field, except `policy`, which a layer replaces whole (a policy
/// of another family must not inherit the old family's fields). Every
/// other value, `null` included, replaces what was there.
pub fn lay_over(base: &mut serde_json::Value, layer: &serde_json::Value) {
    if let (serde_json::Value::Object(b), serde_json::Value::Object(l)) = (base, layer) {
        for (k, v) in l {
            match b.get_mut(k) {
                Some(slot) if slot.is_object() && v.is_object() && k != "policy" => {
                    lay_over(slot, v)
                }
                _ => {
                    b.insert(k.clone(), v.clone());
                }
            }
        }
    }
}

/// The one configuration layering, used by the `ncap train` commands and
/// the experiment runner alike: `T`'s defaults, then each layer in order
/// (a config file, a grid's budget and cell, the flags that were given),
/// later layers winning ([`lay_over`]). Returns the JSON, for callers that
/// check it before typing it ([`typed`]); a layer that is not a JSON object
/// is refused.
pub fn layered_json<T: Default + Serialize>(
    layers: &[&serde_json::Value],
) -> Result<serde_json::Value, String> {
    let mut value = serde_json::to_value(T::default()).map_err(|e| e.to_string())?;
    for layer in layers {
        if !layer.is_object() {
            return Err(format!(
                "settings must be a JSON object of fields, not {}",
                json_kind(layer)
            ));
        }
        lay_over(&mut value, layer);
    }
    Ok(value)
}

/// [`layered_json`], typed: unknown fields and wrong types are refused by
/// `T`, with the field named.
pub fn layered<T: Default + Serialize + DeserializeOwned>(
    layers: &[&serde_json::Value],
) -> Result<T, String> {
    typed(layered_json::<T>(layers)?)
}

/// Deserialise a configuration, naming the field (a dotted path) at fault.
pub fn typed<T: DeserializeOwned>(value: serde_json::Value) -> Result<T, String> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let field = e.path().to_string();
        if field == "." {
            e.into_inner().to_string()
        } else {
            format!("field `{field}`: {}", e.into_inner())
        }
    })
}

fn json_kind(v: &serde_json::Value) -> &'static str {
    match v {
        serde_json::Value::Null => "null",
        serde_json::Value::Bool(_) => "a boolean",
        serde_json::Value::Number(_) => "a number",
        serde_json::Value::String(_) => "a string",
        serde_json::Value::Array(_) => "an array",
        serde_json::Value::Object(_) => "an object",
    }
}

/// Parameters of an MLP critic from `inputs` through `hidden` to one value.
pub fn critic_params(inputs: usize, hidden: &[usize]) -> u64 {
    let mut sizes = vec![inputs];
    sizes.extend_from_slice(hidden);
    sizes.push(1);
    sizes
        .windows(2)
        .map(|w| (w[0] as u64) * (w[1] as u64) + w[1] as u64)
        .sum()
}

/// Check a run's estimated outputs and buffers against the readers' limits
/// ([`crate::limits::RunFootprint`]).
pub fn check_footprint(f: &crate::limits::RunFootprint) -> Result<(), ConfigError> {
    f.check().map_err(|(field, message)| bad(field, message))
}

/// The first field (a dotted path) where two configurations differ, with
/// both values.
pub fn first_difference(
    want: &serde_json::Value,
    found: &serde_json::Value,
    at: &str,
) -> Option<(String, String, String)> {
    use serde_json::Value;
    match (want, found) {
        (Value::Object(a), Value::Object(b)) => {
            let mut keys: Vec<&String> = a.keys().chain(b.keys()).collect();
            keys.sort();
            keys.dedup();
            keys.into_iter().find_map(|k| {
                let path = if at.is_empty() {
                    k.clone()
                } else {
                    format!("{at}.{k}")
                };
                match (a.get(k), b.get(k)) {
                    (Some(x), Some(y)) => first_difference(x, y, &path),
                    (x, y) => Some((
                        path,
                        x.map_or("(absent)".into(), Value::to_string),
                        y.map_or("(absent)".into(), Value::to_string),
                    )),
                }
            })
        }
        _ if want == found => None,
        _ => Some((at.to_owned(), want.to_string(), found.to_string())),
    }
}

/// Check MLP widths ([`crate::limits::check_widths`]) as config field `field`.
pub fn check_widths(field: &'static str, widths: &[usize]) -> Result<(), ConfigError> {
    crate::limits::check_widths(widths).map_err(|m| bad(field, m))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::Activation;
    use ncap_core::{Init, Sharing, SignConstraint};
    use serde::Deserialize;

    #[derive(Debug, Deserialize, Serialize, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct Demo {
        a: u32,
        b: f64,
        policy: PolicyConfig,
    }

    impl Default for Demo {
        fn default() -> Demo {
            Demo {
                a: 1,
                b: 2.0,
                policy: PolicyConfig::Ncap(NcapConfig {
                    sharing: Sharing::Shared,
                    signs: SignConstraint::Constrained,
                    init: Init::Constant,
                }),
            }
        }
    }

    #[test]
    fn later_layers_win_and_a_policy_is_replaced_whole() {
        let file = serde_json::json!({"b": 3.5, "policy": {"kind": "mlp", "hidden": [8], "activation": "relu"}});
        let flags = serde_json::json!({"a": 7});
        let d: Demo = layered(&[&file, &flags]).unwrap();
        assert_eq!((d.a, d.b), (7, 3.5));
        assert_eq!(d.policy, PolicyConfig::mlp(&[8], Activation::Relu));
        // A later policy does not inherit the MLP's fields.
        let ncap = serde_json::json!({"policy": {"kind": "ncap", "sharing": "unshared", "signs": "constrained", "init": "uniform"}});
        let d: Demo = layered(&[&file, &ncap]).unwrap();
        assert_eq!(
            d.policy,
            PolicyConfig::Ncap(NcapConfig {
                sharing: Sharing::Unshared,
                signs: SignConstraint::Constrained,
                init: Init::Uniform
            })
        );
        // No layers: the defaults.
        assert_eq!(layered::<Demo>(&[]).unwrap(), Demo::default());
    }

    #[test]
    fn objects_merge_field_by_field() {
        let mut base = serde_json::json!({"x": {"p": 1, "q": 2}, "policy": {"kind": "ncap", "init": "constant"}});
        lay_over(
            &mut base,
            &serde_json::json!({"x": {"q": 3}, "policy": {"kind": "dense"}}),
        );
        assert_eq!(
            base,
            serde_json::json!({"x": {"p": 1, "q": 3}, "policy": {"kind": "dense"}})
        );
    }

    #[test]
    fn unknown_fields_and_non_objects_are_named() {
        let err = layered::<Demo>(&[&serde_json::json!({"c": 1})]).unwrap_err();
        assert!(err.contains("unknown field `c`"), "{err}");
        let bad =
            serde_json::json!({"policy": {"kind": "mlp", "hidden": [2], "activation": "sigmoid"}});
        let err = layered::<Demo>(&[&bad]).unwrap_err();
        assert!(err.contains("policy"), "{err}");
        let err = layered::<Demo>(&[&serde_json::json!([1, 2])]).unwrap_err();
        assert!(err.contains("not an array"), "{err}");
    }
}
