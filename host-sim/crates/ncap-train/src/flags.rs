//! Every trainer setting as a command-line flag, in one table per config
//! type, so a setting's name is written once: the flag `--actor-lr` sets the
//! config field `actor_lr`, and the tests below check that every table
//! entry is a field of its config and every field has its entry.
//!
//! The table says what a flag's text means as JSON ([`Flag::parse`]); the
//! flags that were given form one JSON object, the last layer of
//! [`crate::config::layered`]. Nothing here knows a command-line parser: the
//! `ncap` command turns each entry into its own flag.

use serde_json::Value;

/// One trainer setting as a flag.
#[derive(Debug, Clone, Copy)]
pub struct Flag {
    /// The flag without `--`; the config field is the same name with `_`
    /// for `-` ([`Flag::field`]).
    pub name: &'static str,
    /// The value's placeholder in the help.
    pub value_name: &'static str,
    /// The help line.
    pub help: &'static str,
    /// How the text becomes the field's JSON value.
    pub value: FlagValue,
    /// Another field this flag's field is an alternative to: giving this
    /// flag sets that one to `null` (a budget in generations or in steps),
    /// and the two flags cannot both be given.
    pub clears: Option<&'static str>,
}

/// What a flag's text may be.
#[derive(Debug, Clone, Copy)]
pub enum FlagValue {
    /// A whole number (0 or more).
    Count,
    /// A finite number; NaN and infinities are refused at the flag.
    Number,
    /// A finite number that may be negative (`-1` is then a value, not a flag).
    SignedNumber,
    /// Layer widths, e.g. `64,64`.
    Widths,
    /// A name, parsed by its type (a task, an activation, a protocol).
    Named(fn(&str) -> Result<Value, String>),
}

impl Flag {
    /// The config field this flag sets.
    pub fn field(&self) -> String {
        self.name.replace('-', "_")
    }

    /// The field's JSON value for the flag's text, or why the text is not one.
    pub fn parse(&self, text: &str) -> Result<Value, String> {
        match self.value {
            FlagValue::Count => text
                .parse::<u64>()
                .map(Value::from)
                .map_err(|e| format!("{text:?} is not a whole number: {e}")),
            FlagValue::Number | FlagValue::SignedNumber => match text.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(Value::from(v)),
                Ok(_) => Err(format!("{text} is not a finite number")),
                Err(e) => Err(e.to_string()),
            },
            FlagValue::Widths => text
                .split(',')
                .map(|w| {
                    w.trim()
                        .parse::<u64>()
                        .map(Value::from)
                        .map_err(|_| format!("{w:?} is not a layer width"))
                })
                .collect::<Result<Vec<_>, _>>()
                .map(Value::Array),
            FlagValue::Named(parse) => parse(text),
        }
    }

    /// The fields given as `(flag, text)` pairs as the JSON object that is
    /// laid over a configuration (with each [`Flag::clears`] set to null).
    pub fn given<'a>(
        flags: impl IntoIterator<Item = (&'a Flag, Value)>,
    ) -> serde_json::Map<String, Value> {
        let mut out = serde_json::Map::new();
        for (flag, value) in flags {
            if let Some(other) = flag.clears {
                out.insert(other.to_owned(), Value::Null);
            }
            out.insert(flag.field(), value);
        }
        out
    }
}

/// A name parsed by its type `T` and written as `T` serialises it.
fn named<T>(text: &str) -> Result<Value, String>
where
    T: std::str::FromStr + serde::Serialize,
    T::Err: std::fmt::Display,
{
    let v: T = text.parse().map_err(|e: T::Err| e.to_string())?;
    serde_json::to_value(v).map_err(|e| e.to_string())
}

/// `--task`, with the hint for the Control Suite's `swimmer6`/`swimmer15`.
fn task(text: &str) -> Result<Value, String> {
    let t = crate::swimmer::parse_task_flag(text)?;
    serde_json::to_value(t).map_err(|e| e.to_string())
}

const fn flag(
    name: &'static str,
    value_name: &'static str,
    help: &'static str,
    value: FlagValue,
) -> Flag {
    Flag {
        name,
        value_name,
        help,
        value,
        clears: None,
    }
}

use FlagValue::{Count, Number, SignedNumber, Widths};

const JOINTS: Flag = flag("joints", "N", "Joints of the swimmer", Count);
const TASK: Flag = flag(
    "task",
    "swim|navigate",
    "The task: `swim` (default) or `navigate` (NCAP then trains its steering law with the circuit)",
    FlagValue::Named(task),
);
const SEED: Flag = flag("seed", "S", "Master seed", Count);

/// `EsConfig`'s flags.
pub const ES: &[Flag] = &[
    JOINTS,
    TASK,
    flag("population", "P", "Candidates per generation (even)", Count),
    flag("sigma", "S", "Noise standard deviation", Number),
    flag("lr", "L", "Adam learning rate", Number),
    flag("l2", "W", "L2 weight decay", Number),
    Flag {
        clears: Some("env_steps"),
        ..flag("generations", "G", "Budget in generations", Count)
    },
    Flag {
        clears: Some("generations"),
        ..flag(
            "env-steps",
            "E",
            "Budget in training environment steps, e.g. 5e7 (the paper's)",
            Number,
        )
    },
    SEED,
    flag(
        "episode-steps",
        "K",
        "Control steps per training episode",
        Count,
    ),
    flag(
        "eval-episodes",
        "K",
        "Evaluation episodes of the mean policy per generation",
        Count,
    ),
];

/// The flags PPO's and DDPG's configs share.
pub const RL: &[Flag] = &[
    JOINTS,
    TASK,
    flag(
        "env-steps",
        "E",
        "Budget in environment steps (default 5e6, the paper's)",
        Number,
    ),
    SEED,
    flag("discount", "G", "Discount factor γ", Number),
    flag("actor-lr", "L", "Adam learning rate of the actor", Number),
    flag("critic-lr", "L", "Adam learning rate of the critic", Number),
    flag("critic-hidden", "W,W", "Critic hidden widths, e.g. 64,64", Widths),
    flag(
        "critic-activation",
        "tanh|relu",
        "Critic hidden activation",
        FlagValue::Named(named::<crate::policy::Activation>),
    ),
    flag("episode-steps", "K", "Control steps per episode (the time limit)", Count),
    flag("epoch-steps", "K", "Environment steps between test evaluations", Count),
    flag("test-episodes", "K", "Test episodes per evaluation", Count),
    flag(
        "mlp-actor-input",
        "raw|normalised",
        "What an MLP actor reads: raw observations (the reference's: only the critic normalises) or normalised ones (this project's before stop 23)",
        FlagValue::Named(named::<crate::rl::MlpActorInput>),
    ),
    flag(
        "test-protocol",
        "tonic|fixed",
        "The test that draws the curve: tonic (the reference's: its own continuing episode stream; PPO samples its actions, DDPG is greedy) or fixed (the mean action on the fixed evaluation episodes)",
        FlagValue::Named(named::<crate::rl::TestProtocol>),
    ),
];

/// The flags only PPO's config has.
pub const PPO: &[Flag] = &[
    flag("segment", "K", "Environment steps per segment (on-policy batch)", Count),
    flag(
        "batch-iterations",
        "K",
        "Iterations over the full segment per update",
        Count,
    ),
    flag("trace-decay", "L", "GAE λ", Number),
    flag("ratio-clip", "E", "Ratio clip ε", Number),
    flag(
        "kl-threshold",
        "K",
        "Approximate KL above which the actor stops for this update",
        Number,
    ),
    flag(
        "ncap-action-noise",
        "S",
        "Fixed Gaussian action noise σ of the NCAP actor",
        Number,
    ),
    flag(
        "mlp-scale-head",
        "softplus|exp",
        "An MLP actor's σ head: softplus (Tonic's, σ₀ = ln 2) or exp (this project's before the correction, σ₀ = --mlp-scale-init)",
        FlagValue::Named(named::<crate::rl::gaussian::ScaleHead>),
    ),
    flag("mlp-scale-init", "S", "The exp head's initial σ", Number),
    flag(
        "mlp-log-scale-init",
        "L",
        "The softplus head's initial log_scale (Tonic's 0)",
        SignedNumber,
    ),
];

/// The flags only DDPG's config has.
pub const DDPG: &[Flag] = &[
    flag(
        "replay-size",
        "K",
        "Replay buffer capacity (transitions)",
        Count,
    ),
    flag("batch-size", "K", "Transitions per batch", Count),
    flag("batch-iterations", "K", "Batches per update", Count),
    flag(
        "steps-before-batches",
        "K",
        "Environment steps before the first update",
        Count,
    ),
    flag(
        "steps-between-batches",
        "K",
        "Environment steps between updates",
        Count,
    ),
    flag(
        "target-coeff",
        "T",
        "Polyak coefficient τ of the target networks",
        Number,
    ),
    flag(
        "exploration-noise",
        "S",
        "Gaussian exploration noise σ",
        Number,
    ),
    flag(
        "random-steps",
        "K",
        "Uniformly random actions for this many steps first",
        Count,
    ),
];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rl::{DdpgConfig, PpoConfig};
    use crate::EsConfig;

    /// Every field but the policy (which has its own flags: `--policy`,
    /// `--hidden`, …) has exactly one flag, and every flag is a field.
    fn covers(config: Value, tables: &[&[Flag]]) {
        let fields: Vec<String> = config
            .as_object()
            .unwrap()
            .keys()
            .filter(|k| *k != "policy")
            .cloned()
            .collect();
        let mut flagged: Vec<String> = tables
            .iter()
            .flat_map(|t| t.iter().map(Flag::field))
            .collect();
        flagged.sort();
        let mut want = fields.clone();
        want.sort();
        assert_eq!(flagged, want, "flags and config fields differ");
    }

    #[test]
    fn every_config_field_has_one_flag_and_every_flag_is_a_field() {
        covers(serde_json::to_value(EsConfig::default()).unwrap(), &[ES]);
        covers(
            serde_json::to_value(PpoConfig::default()).unwrap(),
            &[RL, PPO],
        );
        covers(
            serde_json::to_value(DdpgConfig::default()).unwrap(),
            &[RL, DDPG],
        );
    }

    #[test]
    fn a_flag_value_is_its_fields_json() {
        let by = |t: &[Flag], n: &str| *t.iter().find(|f| f.name == n).unwrap();
        assert_eq!(by(RL, "env-steps").parse("5e6").unwrap(), Value::from(5e6));
        assert_eq!(by(RL, "seed").parse("7").unwrap(), Value::from(7u64));
        assert_eq!(
            by(RL, "critic-hidden").parse("64, 32").unwrap(),
            serde_json::json!([64, 32])
        );
        assert_eq!(
            by(RL, "task").parse("navigate").unwrap(),
            Value::from("navigate")
        );
        assert_eq!(
            by(PPO, "mlp-log-scale-init").parse("-1.5").unwrap(),
            Value::from(-1.5)
        );
        for bad in ["nan", "inf", "x"] {
            assert!(by(RL, "discount").parse(bad).is_err(), "{bad}");
        }
        assert!(by(RL, "seed").parse("-1").is_err());
        assert!(by(RL, "critic-hidden")
            .parse("64,x")
            .unwrap_err()
            .contains("\"x\""));
        assert!(by(RL, "critic-activation").parse("sigmoid").is_err());
        assert!(by(RL, "task")
            .parse("swimmer15")
            .unwrap_err()
            .contains("--joints 14"));
    }

    #[test]
    fn a_budget_in_generations_clears_the_budget_in_steps() {
        let by = |n: &str| ES.iter().find(|f| f.name == n).unwrap();
        let given = Flag::given([(by("generations"), Value::from(3u64))]);
        assert_eq!(given["env_steps"], Value::Null);
        assert_eq!(given["generations"], Value::from(3u64));
        let c: EsConfig =
            crate::config::layered(&[&Value::Object(given)]).expect("a valid ES config");
        assert_eq!((c.generations, c.env_steps), (Some(3), None));
    }
}
